"""The gravbal suite for a full ROS 2 Jazzy install (ros2 launch is not available from PyPI, so
``gravbal up`` does the same without it; this file is not exercised by the tests here).

    ros2 launch gravbal_analysis gravbal.launch.py [params_file:=FILE] [output_dir:=DIR]

Starts the nodes of config/gravbal.yaml: the analyser, the recorder, a balancer and a simulator
per robot. Each simulator holds its trajectory until its balancer and the recorder subscribe.
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    default_params = os.path.join(get_package_share_directory('gravbal_analysis'), 'config',
                                  'gravbal.yaml')
    params = LaunchConfiguration('params_file')
    output_dir = LaunchConfiguration('output_dir')
    nodes = [
        Node(package='gravbal_analysis', executable='analyser', name='analyser',
             parameters=[params], output='screen'),
        Node(package='gravbal_analysis', executable='recorder', name='recorder',
             parameters=[params, {'output_dir': output_dir}], output='screen'),
    ]
    for robot in ('puma560', 'delta'):
        nodes += [
            Node(package='gravbal_analysis', executable='balancer', name='balancer',
                 namespace=robot, parameters=[params], output='screen'),
            Node(package='gravbal_sim', executable='sim', name='sim', namespace=robot,
                 parameters=[params, {'wait_for_subscribers': 2}], output='screen'),
        ]
    return LaunchDescription([
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='node parameters (config/gravbal.yaml)'),
        DeclareLaunchArgument('output_dir', default_value='bags',
                              description="where the recorder's bag directory goes"),
        *nodes,
    ])
