"""``nav_msgs/Odometry`` <-> :class:`EgoState` and the ego frame as a rigid transform.

REP 105 / CARLA: ``pose`` is the ego pose in ``header.frame_id`` (the world frame),
``twist`` is in ``child_frame_id`` (the vehicle frame), so ``twist.linear.x`` is the signed
forward speed.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from nav_msgs.msg import Odometry

from importance_node.core.types import EgoState, InvalidInputError
from msg_adapters.frames import RigidTransform, quaternion_from_yaw, yaw_from_quaternion
from msg_adapters.time import stamp_from_ns


def _finite(label: str, *values: float) -> None:
    if not all(math.isfinite(float(v)) for v in values):
        raise InvalidInputError(f"odometry {label} is not finite: {[float(v) for v in values]}")


def ego_state_from_odometry(msg: Any) -> EgoState:
    """Ego state: planar pose ``[x, y, yaw]`` in the world frame [m, m, rad], forward speed
    [m/s], yaw rate [rad/s] and height ``z`` [m].

    :raises InvalidInputError: for non-finite values or an invalid orientation.
    """
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    v, w = msg.twist.twist.linear, msg.twist.twist.angular
    _finite("position", p.x, p.y, p.z)
    _finite("twist", v.x, w.z)
    yaw = yaw_from_quaternion(q)
    return EgoState(
        pose=np.array([float(p.x), float(p.y), yaw]),
        speed=float(v.x),
        yaw_rate=float(w.z),
        z=float(p.z),
    )


def ego_frame_transform(ego: EgoState) -> RigidTransform:
    """The 3D transform from world coordinates into the (yaw-only) ego frame of ``ego``.

    The same frame as :func:`importance_node.core.geometry.world_to_ego` (which maps
    planar points for the core), with the height ``ego.z`` and as a transform that
    composes with sensor mounts and message frames.
    """
    x, y, yaw = (float(c) for c in ego.pose)
    return RigidTransform.planar(x, y, ego.z, yaw).inverse()


def odometry_from_ego_state(
    ego: EgoState, stamp_ns: int, frame_id: str = "map", child_frame_id: str = "ego_vehicle"
) -> Odometry:
    """Odometry message for ``ego`` (used to write bags and in round-trip tests)."""
    msg = Odometry()
    msg.header.frame_id = frame_id
    msg.header.stamp = stamp_from_ns(stamp_ns)
    msg.child_frame_id = child_frame_id
    pose = msg.pose.pose
    pose.position.x, pose.position.y, pose.position.z = (
        float(ego.pose[0]),
        float(ego.pose[1]),
        float(ego.z),
    )
    qx, qy, qz, qw = quaternion_from_yaw(float(ego.pose[2]))
    pose.orientation.x, pose.orientation.y = qx, qy
    pose.orientation.z, pose.orientation.w = qz, qw
    msg.twist.twist.linear.x = float(ego.speed)
    msg.twist.twist.angular.z = float(ego.yaw_rate)
    return msg
