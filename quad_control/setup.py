"""Control layers 1-3 of the hybrid fly-by-wire controller: angle cascade with mixer, height automaton, position PDT1."""
from setuptools import find_packages, setup

package_name = 'quad_control'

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
    description='Control layers 1-3 of the hybrid fly-by-wire controller: angle cascade with mixer, height automaton, position PDT1.',
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            'angle_controller=quad_control.angle_node:main',
            'height_controller=quad_control.height_node:main',
            'position_controller=quad_control.position_node:main',
            'design=quad_control.core.design.report:main',
        ],
    },
)
