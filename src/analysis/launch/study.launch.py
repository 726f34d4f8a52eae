"""Launch the study's graph on a full ROS 2 install: ``ros2 launch analysis study.launch.py``.

The same four processes and parameters the ``experiment`` command starts: planner,
controller, sim (lockstep) and recorder, each with config/study.yaml. Drive it with
``experiment`` (or set parameters by hand and call /sim/start_flight).
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description() -> LaunchDescription:
    """Planner, controller, sim and recorder with the study's parameter file."""
    config = os.path.join(get_package_share_directory('analysis'), 'config', 'study.yaml')
    output = LaunchConfiguration('output')
    return LaunchDescription([
        DeclareLaunchArgument('output', default_value='results/bags/study.mcap',
                              description='MCAP bag the recorder writes'),
        Node(package='pareto_planner', executable='planner', name='planner',
             parameters=[config], output='screen'),
        Node(package='altitude_lqr', executable='controller', name='controller',
             parameters=[config], output='screen'),
        Node(package='quad_sim', executable='sim', name='sim',
             parameters=[config], output='screen'),
        Node(package='analysis', executable='recorder', name='recorder',
             parameters=[config, {'output': output}], output='screen'),
    ])
