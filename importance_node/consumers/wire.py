"""Read the estimator's published messages into the consumers' plain types.

Duck-typed on the ``importance_msgs`` / ``nav_msgs`` fields, so this module needs neither
rclpy nor the generated message classes (tests and offline tools pass real messages).
"""

from __future__ import annotations

import math
from typing import Any

from importance_node.consumers.alert_logic import AlertObject, Tick


def stamp_ns(header: Any) -> int:
    """``std_msgs/Header`` stamp as integer nanoseconds."""
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def alert_object(item: Any) -> AlertObject:
    """One ``ObjectImportance`` as an :class:`AlertObject`: an importance that is not a
    number in [0, 1] reads as 0 (never raises), a time to conflict that is not a finite
    number >= 0 as NaN (no conflict), a non-finite position stays NaN (distance unknown),
    an ``unseen_s`` that is not a finite number >= 0 as 0 (a listed object)."""
    p = item.pose.position
    importance = float(item.importance)
    ttc = float(item.time_to_conflict)
    unseen = float(item.unseen_s)
    return AlertObject(
        id=str(item.id),
        object_class=int(item.object_class),
        importance=importance if 0.0 <= importance <= 1.0 else 0.0,
        cause=int(item.cause),
        time_to_conflict=ttc if 0.0 <= ttc < math.inf else math.nan,
        x=float(p.x),
        y=float(p.y),
        unseen_s=unseen if 0.0 <= unseen < math.inf else 0.0,
    )


def tick_from_array(msg: Any) -> Tick:
    """An ``ObjectImportanceArray`` as a :class:`Tick`."""
    objects = tuple(alert_object(o) for o in msg.objects)
    return Tick(stamp_ns(msg.header), str(msg.header.frame_id), objects)


def plan_xy(path: Any) -> list[tuple[float, float]]:
    """``nav_msgs/Path`` poses as (x, y) pairs; non-finite points left out."""
    points = [(float(p.pose.position.x), float(p.pose.position.y)) for p in path.poses]
    return [(x, y) for x, y in points if math.isfinite(x) and math.isfinite(y)]
