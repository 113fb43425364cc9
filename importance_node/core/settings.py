"""The node's settings as typed values (ROS-free).

:func:`importance_node.parameters.node_settings` builds them from parameter values; the
message layer turns them into its own configuration (``msg_adapters.tick.TickConfig.of``,
``msg_adapters.assembly.AssemblyRules.of``), so the runtime above the adapters never
imports them.
"""

from __future__ import annotations

from dataclasses import dataclass

#: The object message families the node reads (``detections_type``), one adapter each in
#: ``msg_adapters.detections`` (a test checks that the two lists agree).
DETECTION_TYPES = ("autoware_perception_msgs", "derived_object_msgs", "vision_msgs")


@dataclass(frozen=True)
class NodeSettings:
    """Node parameters as typed values; times in ns or s as named, angles in rad.

    :param lidar_mount_xyz: [m] LiDAR position in the ego frame.
    :param lidar_mount_rpy: [rad] LiDAR roll, pitch, yaw in the ego frame.
    :param ego_frame: ego frame id; ``""`` = the odometry's ``child_frame_id``.
    """

    lidar_topic: str
    odometry_topic: str
    objects_topic: str
    route_topic: str
    detections_type: str
    lidar_frame: str
    lidar_mount_xyz: tuple[float, float, float]
    lidar_mount_rpy: tuple[float, float, float]
    ego_frame: str
    use_intensity: bool
    lidar_period_ns: int
    sync_tolerance_ns: int
    sync_max_wait_s: float
    sync_queue: int
    time_jump_reset_ns: int
    stale_timeout_s: float
    require_objects: bool
    publish_markers: bool
    diagnostics_period_s: float
    hold_heap: bool = True
