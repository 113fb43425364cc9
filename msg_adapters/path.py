"""``nav_msgs/Path`` <-> (R, 2) polylines (the route in, the ego plan out)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path

from msg_adapters.frames import quaternion_from_yaw
from msg_adapters.time import stamp_from_ns

FloatArray = npt.NDArray[np.float64]


def polyline_from_path(msg: Any) -> FloatArray:
    """(R, 2) float64 ``x, y`` [m] of the poses of a path, in ``msg.header.frame_id``.

    Poses with a non-finite coordinate and exact consecutive duplicates are dropped (the
    CARLA waypoint publisher leaves each pose's own header empty; only ``pose`` is read).
    """
    xy = np.array(
        [(p.pose.position.x, p.pose.position.y) for p in msg.poses], dtype=np.float64
    ).reshape(-1, 2)
    xy = xy[np.isfinite(xy).all(axis=1)]
    if len(xy) > 1:
        keep = np.ones(len(xy), dtype=bool)
        keep[1:] = np.any(np.diff(xy, axis=0) != 0.0, axis=1)
        xy = xy[keep]
    return xy


def path_from_polyline(
    xy: npt.ArrayLike, frame_id: str, stamp_ns: int, *, start_at_origin: bool = False
) -> Path:
    """Path through (K, 2) points, each pose facing the next point.

    :param start_at_origin: prepend ``(0, 0)`` (the ego origin, for plans in the ego frame).
    """
    pts = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    if start_at_origin:
        pts = np.vstack([np.zeros((1, 2)), pts])
    msg = Path()
    msg.header.frame_id = frame_id
    msg.header.stamp = stamp_from_ns(stamp_ns)
    yaw = 0.0
    for k, (x, y) in enumerate(pts):
        if k + 1 < len(pts):
            dx, dy = pts[k + 1] - pts[k]
            yaw = math.atan2(dy, dx) if (dx or dy) else yaw
        pose = PoseStamped()
        pose.header = msg.header
        pose.pose.position.x, pose.pose.position.y = float(x), float(y)
        q = quaternion_from_yaw(yaw)
        pose.pose.orientation.z, pose.pose.orientation.w = q[2], q[3]
        msg.poses.append(pose)
    return msg
