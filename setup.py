from glob import glob
import os

from setuptools import find_packages, setup

package_name = 'wheel_loader_kinematics'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['data/*.yaml']},
    data_files=[
        ('share/ament_index/resource_index/packages',
            ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        (os.path.join('share', package_name, 'config'),
            glob(os.path.join('config', '*.yaml'))),
        (os.path.join('share', package_name, 'launch'),
            glob(os.path.join('launch', '*.launch.py'))),
        (os.path.join('share', package_name, 'urdf'),
            glob(os.path.join('urdf', '*.xacro'))),
        (os.path.join('share', package_name, 'rviz'),
            glob(os.path.join('rviz', '*.rviz'))),
        (os.path.join('share', package_name, 'foxglove'),
            glob(os.path.join('foxglove', '*.json'))),
    ],
    install_requires=['setuptools'],
    python_requires='>=3.10',
    zip_safe=True,
    maintainer='Wheel Loader Kinematics Maintainers',
    maintainer_email='maintainers@example.com',
    description=(
        'Compound closed-vector-loop kinematics of the wheel loader front-end working '
        'mechanism (Li, Liu & Frimpong 2015): forward/reverse kinematics, ROS 2 node, '
        'rosbag2 record/replay.'
    ),
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'wheel-loader-kinematics = wheel_loader_kinematics.cli:main',
            'kinematics_node = wheel_loader_kinematics.node:main',
            'commander = wheel_loader_kinematics.commander:main',
            'bag_recorder = wheel_loader_kinematics.bag:recorder_main',
            'bag_player = wheel_loader_kinematics.bag:player_main',
        ],
    },
)
