"""Navigation layer and hybrid executive: fly-by-wire, position sequencing, Ho-Cook planner, LQT, looping."""
from setuptools import find_packages, setup

package_name = 'quad_navigation'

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
    description='Navigation layer and hybrid executive: fly-by-wire, position sequencing, Ho-Cook planner, LQT, looping.',
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            'executive=quad_navigation.executive_node:main',
            'navigation=quad_navigation.navigation_node:main',
            'looping=quad_navigation.looping_node:main',
            'state_estimator=quad_navigation.state_estimator_node:main',
            'quad-sweep=quad_navigation.sweep_cli:main',
        ],
    },
)
