"""Operator interface, message conversions, bag record/replay/analysis (quad-bag) for the quadrotor graph."""
import os

from setuptools import find_packages, setup

package_name = 'quad_msgs_tools'
# The workspace files live next to the packages, in <repo>/ros2_ws (realpath: the package folder
# may be a symlink in a colcon workspace's src/; a copied folder has no ros2_ws next to it).
WS = os.path.join(os.path.dirname(os.path.dirname(os.path.realpath(__file__))), 'ros2_ws')


def ws_tree(folder):
    """data_files entries installing every file under ros2_ws/<folder> (sub-folders kept) to
    share/quad_msgs_tools/<folder>; source paths relative to the working directory."""
    top = os.path.join(WS, folder)
    if not os.path.isdir(top):
        raise SystemExit(f'{package_name}: {top} is missing; link the package folder into the '
                         'workspace (ln -s), do not copy it (see docs/install.md)')
    out = []
    for root, dirs, files in os.walk(top):
        dirs.sort()
        files = sorted(f for f in files if not f.startswith('.'))
        if files:
            dest = os.path.normpath(os.path.join('share', package_name, folder,
                                                 os.path.relpath(root, top)))
            out.append((dest, [os.path.relpath(os.path.join(root, f)) for f in files]))
    return out


setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        *ws_tree('config'),          # parameter files, graph files, vehicles/
        *ws_tree('scenarios'),       # timetables, missions/, profiles/
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='quad-fbw developers',
    maintainer_email='dev@quad-fbw.invalid',
    description='Operator interface, message conversions, bag record/replay/analysis (quad-bag) for the quadrotor graph.',
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            'quad-bag=quad_msgs_tools.bag.cli:main',
            'recorder=quad_msgs_tools.bag.recorder_node:main',
            'replayer=quad_msgs_tools.bag.replayer_node:main',
            'joystick=quad_msgs_tools.operator.joystick_node:main',
            'waypoints=quad_msgs_tools.operator.waypoints_node:main',
            'goal=quad_msgs_tools.operator.goal_node:main',
            'scenario=quad_msgs_tools.operator.scenario_node:main',
            'live_view=quad_msgs_tools.live_view_node:main',
            'run_graph=quad_msgs_tools.graph:main',
            'fly=quad_msgs_tools.fly:main',
        ],
    },
)
