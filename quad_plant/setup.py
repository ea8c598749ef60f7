"""Nonlinear quadrotor plant: Newton-Euler rigid body, blade-element/momentum rotors, DC motors; plant_sim node."""
from setuptools import find_packages, setup

package_name = 'quad_plant'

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
    description='Nonlinear quadrotor plant: Newton-Euler rigid body, blade-element/momentum rotors, DC motors; plant_sim node.',
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            'plant_sim=quad_plant.plant_node:main',
            'open_loop_demo=quad_plant.open_loop_demo_node:main',
        ],
    },
)
