"""Launch the importance estimator with the installed parameter and calibration files.

    ros2 launch importance_node estimator.launch.py use_sim_time:=true
    ros2 launch importance_node estimator.launch.py params_file:=/path/to/my.yaml \
        detections_type:=vision_msgs objects_topic:=/carla/ego_vehicle/detections3d

The node takes its calibrated defaults (``importance calibrate`` output: live normalization
constants and threshold) from its ``calibration_file`` parameter, by default the installed
``config/calibration.yaml``, exactly as ``ros2 run`` does; ``calibration_file:=/path/to/c.yaml``
uses another one, ``calibration_file:=none`` none. The parameter file does not set the
calibrated keys, so it never overrides the calibration.

``use_sim_time`` defaults to true because the CARLA bridge and ``importance play --clock``
publish ``/clock``.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription


def generate_launch_description() -> LaunchDescription:
    config = os.path.join(get_package_share_directory("importance_node"), "config")
    arguments = [
        DeclareLaunchArgument("params_file", default_value=os.path.join(config, "estimator.yaml")),
        # The installed calibration, named explicitly (what the node's '' default finds).
        DeclareLaunchArgument(
            "calibration_file", default_value=os.path.join(config, "calibration.yaml")
        ),
        DeclareLaunchArgument("use_sim_time", default_value="true"),
        DeclareLaunchArgument("detections_type", default_value="derived_object_msgs"),
        DeclareLaunchArgument("objects_topic", default_value="/carla/ego_vehicle/objects"),
    ]
    node = Node(
        package="importance_node",
        executable="estimator",
        name="importance_estimator",
        output="screen",
        parameters=[
            LaunchConfiguration("params_file"),
            {
                "calibration_file": LaunchConfiguration("calibration_file"),
                "use_sim_time": LaunchConfiguration("use_sim_time"),
                "detections_type": LaunchConfiguration("detections_type"),
                "objects_topic": LaunchConfiguration("objects_topic"),
            },
        ],
    )
    return LaunchDescription([*arguments, node])
