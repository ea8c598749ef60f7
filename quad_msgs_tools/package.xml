<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>quad_msgs_tools</name>
  <version>0.1.0</version>
  <description>Operator interface, message conversions, bag record/replay/analysis (quad-bag) for the quadrotor graph.</description>
  <maintainer email="dev@quad-fbw.invalid">quad-fbw developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-websockets</exec_depend>
  <exec_depend>python3-protobuf</exec_depend>
  <!-- foxglove-sdk (import foxglove; live_view only) has no rosdep key: pip install foxglove-sdk -->
  <!-- rosbags (PyPI; it brings lz4 and backports.zstd): rosdep installs it with pip -->
  <exec_depend>python3-rosbags-pip</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>domain_coordinator</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
