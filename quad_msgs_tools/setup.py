"""Operator interface, message conversions, bag record/replay/analysis (quad-bag) for the quadrotor graph."""
from setuptools import find_packages, setup

package_name = 'quad_msgs_tools'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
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
        ],
    },
)
