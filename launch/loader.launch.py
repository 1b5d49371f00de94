"""
The wheel loader as a ROS robot: kinematics_node, robot_state_publisher, RViz.

    ros2 launch wheel_loader_kinematics loader.launch.py mechanism:=loader_5t
    ros2 launch wheel_loader_kinematics loader.launch.py namespace:=loader1 rviz:=true

Arguments: ``mechanism`` (a built-in description or a YAML file, given to
kinematics_node's ``mechanism`` parameter and to the URDF generator),
``namespace`` (of both nodes) and ``rviz`` (start rviz2 with the shipped
rviz/loader.rviz; off by default).  kinematics_node publishes joint_states
(the URDF's joints) and robot_description (the URDF, transient local);
robot_state_publisher gets the URDF generated from the same description
(wheel_loader_kinematics.urdf) as its parameter, turns joint_states into TF,
and republishes the URDF on robot_state_publisher/robot_description (remapped:
one publisher of robot_description, the same text).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

PACKAGE = 'wheel_loader_kinematics'

#: Launch arguments: name -> (default, description).
ARGUMENTS = {
    'mechanism': ('li2015', 'built-in description (li2015, loader_5t) or a YAML file'),
    'namespace': ('', 'namespace of kinematics_node and robot_state_publisher'),
    'rviz': ('false', 'start rviz2 with rviz/loader.rviz'),
}


def _nodes(context, *args, **kwargs):
    """Start the nodes with the URDF of the chosen description."""
    from wheel_loader_kinematics.urdf import robot_description

    mechanism = LaunchConfiguration('mechanism').perform(context)
    namespace = LaunchConfiguration('namespace').perform(context)
    rviz_config = os.path.join(get_package_share_directory(PACKAGE), 'rviz', 'loader.rviz')
    return [
        Node(package=PACKAGE, executable='kinematics_node', name='kinematics_node',
             namespace=namespace, output='screen',
             parameters=[{'mechanism': mechanism}]),
        Node(package='robot_state_publisher', executable='robot_state_publisher',
             name='robot_state_publisher', namespace=namespace, output='screen',
             parameters=[{'robot_description': robot_description(mechanism)}],
             remappings=[('robot_description', 'robot_state_publisher/robot_description')]),
        Node(package='rviz2', executable='rviz2', name='rviz2', namespace=namespace,
             arguments=['-d', rviz_config], output='screen',
             condition=IfCondition(LaunchConfiguration('rviz'))),
    ]


def generate_launch_description():
    """Declare the arguments and start the nodes."""
    return LaunchDescription([
        *(DeclareLaunchArgument(name, default_value=default, description=text)
          for name, (default, text) in ARGUMENTS.items()),
        OpaqueFunction(function=_nodes),
    ])
