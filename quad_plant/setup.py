"""Nonlinear quadrotor plant: Newton-Euler rigid body, blade-element/momentum rotors, DC motors; plant_sim node."""
import glob
import os

from setuptools import find_packages, setup

package_name = 'quad_plant'
# The vehicle description files (<repo>/ros2_ws/config/vehicles/*.yaml) are installed to
# share/quad_plant/vehicles. realpath: the package folder may be a symlink in a workspace's src/.
CONFIG = os.path.join(os.path.dirname(os.path.dirname(os.path.realpath(__file__))),
                      'ros2_ws', 'config')
if not os.path.isdir(CONFIG):
    raise SystemExit(f'{package_name}: {CONFIG} is missing; link the package folder into the '
                     'workspace (ln -s), do not copy it (see docs/install.md)')
VEHICLE_FILES = sorted(os.path.relpath(f) for f in glob.glob(os.path.join(CONFIG, 'vehicles',
                                                                          '*.yaml')))

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/vehicles', VEHICLE_FILES),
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
