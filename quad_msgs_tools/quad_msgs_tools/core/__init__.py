"""ROS-free core: numpy/scipy/stdlib only; never imports rclpy or *_msgs."""
