"""The HUD's JSON messages, built from the estimator's and the alert node's messages.

Duck-typed (no rclpy); NaN becomes ``null`` because browsers' ``JSON.parse`` rejects NaN.
Message types sent to the page:

* ``hello``: display settings, once per connection;
* ``tick``: one per estimator tick: objects (ego frame), the most important ones to
  label (``labelled``), the ego plan, the latest alert, timestamps;
* ``plan``: the ego plan of the tick just sent (the estimator publishes it right after
  the objects);
* ``alert``: a new alert (also between ticks, e.g. STALE);
* ``stale``: the estimator fell silent; the page shows "no data".
"""

from __future__ import annotations

import json
import math
from typing import Any

from importance_node.consumers.names import cause_name, cause_words, class_words
from importance_node.consumers.wire import plan_xy, stamp_ns

LEVEL_NAMES = ("NONE", "ADVISORY", "CAUTION", "WARNING", "STALE")


def _finite(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def _yaw(q: Any) -> float:
    yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
    return yaw if math.isfinite(yaw) else 0.0


def object_entry(item: Any) -> dict[str, Any]:
    p = item.pose.position
    return {
        "id": str(item.id),
        "class_words": class_words(int(item.object_class)),
        "x": float(p.x),
        "y": float(p.y),
        "yaw": _yaw(item.pose.orientation),
        "length": float(item.size.x),
        "width": float(item.size.y),
        "importance": _finite(float(item.importance)) or 0.0,
        "important": bool(item.important),
        "cause": int(item.cause),
        "cause_name": cause_name(int(item.cause)),
        "cause_words": cause_words(int(item.cause)),
        "ttc": _finite(float(item.time_to_conflict)),
    }


def alert_entry(alert: Any) -> dict[str, Any]:
    level = int(alert.level)
    return {
        "level": level,
        "level_name": LEVEL_NAMES[level] if 0 <= level < len(LEVEL_NAMES) else str(level),
        "text": str(alert.text),
        "object_id": str(alert.object_id),
        "ttc": _finite(float(alert.time_to_conflict)),
        "stamp_ms": stamp_ns(alert.header) / 1e6,
    }


def tick_message(
    msg: Any, plan: Any | None, alert: dict[str, Any] | None, seq: int, received_ms: float,
    max_labels: int,
) -> dict[str, Any]:  # fmt: skip
    """The ``tick`` message of one ``ObjectImportanceArray``."""
    objects = [o for o in (object_entry(item) for item in msg.objects)
               if math.isfinite(o["x"]) and math.isfinite(o["y"])]  # fmt: skip
    important = sorted((o for o in objects if o["important"]), key=lambda o: -o["importance"])
    stamp = stamp_ns(msg.header)
    same_plan = plan is not None and stamp_ns(plan.header) == stamp
    return {
        "type": "tick",
        "seq": seq,
        "stamp_ms": stamp / 1e6,
        "received_ms": received_ms,
        "frame_id": str(msg.header.frame_id),
        "threshold": float(msg.threshold),
        "objects": objects,
        "labelled": important[:max_labels],
        "plan": plan_xy(plan) if plan is not None else [],
        "plan_is_current": same_plan,
        "alert": alert,
    }


def encode(message: dict[str, Any]) -> str:
    """JSON text; raises ValueError on a non-finite number (none should be left)."""
    return json.dumps(message, allow_nan=False, separators=(",", ":"))
