"""The HUD's JSON messages, built from the estimator's and the alert node's messages.

Duck-typed (no rclpy). Whatever a message holds, the result is strict JSON a browser
parses: a non-finite number (or one out of the field's sense, e.g. a negative size)
becomes ``null``, which the page shows as unknown; text is cut to what a display holds
and loses control and format characters (a bidi override cannot reorder the page).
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
import unicodedata
from typing import Any

from importance_node.consumers.names import cause_name, cause_words, class_words, unseen_words
from importance_node.consumers.wire import plan_xy, stamp_ns

LEVEL_NAMES = ("NONE", "ADVISORY", "CAUTION", "WARNING", "STALE")
# What a display holds [characters]; longer text is cut and ends with an ellipsis.
MAX_ID_CHARS = 24
MAX_FRAME_CHARS = 48
MAX_ALERT_CHARS = 200
MAX_PLAN_POINTS = 1000  # the first ones (nearest along the plan)
MAX_SIZE_M = 100.0  # a box side beyond this is not an object the view can draw
MAX_TTC_S = 999.0  # a time to conflict beyond this is no conflict to show
_DROP = {"Cc", "Cf", "Co", "Cs", "Zl", "Zp"}  # control, format (bidi), private, separators


def finite(value: float, low: float = -math.inf, high: float = math.inf) -> float | None:
    """``value`` when finite and within [low, high], else None (unknown)."""
    v = float(value)
    return v if math.isfinite(v) and low <= v <= high else None


def display_text(value: str, limit: int) -> str:
    """``value`` without control/format characters, at most ``limit`` characters."""
    text = "".join(c for c in str(value)[: limit * 4] if unicodedata.category(c) not in _DROP)
    return text if len(text) <= limit else text[: limit - 1] + "\u2026"


def _yaw(q: Any) -> float:
    yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
    return yaw if math.isfinite(yaw) else 0.0


def object_entry(item: Any) -> dict[str, Any]:
    """One ``ObjectImportance``; ``x``/``y`` None = no position (listed, not drawn)."""
    p = item.pose.position
    x, y = finite(p.x), finite(p.y)
    placed = x is not None and y is not None
    object_class, cause = int(item.object_class), int(item.cause)
    return {
        "id": display_text(item.id, MAX_ID_CHARS),
        "class_words": class_words(object_class),
        "x": x if placed else None,
        "y": y if placed else None,
        "yaw": _yaw(item.pose.orientation),
        "length": finite(item.size.x, 0.0, MAX_SIZE_M),
        "width": finite(item.size.y, 0.0, MAX_SIZE_M),
        "importance": finite(item.importance, 0.0, 1.0),
        "important": bool(item.important),
        "cause": cause,
        "cause_name": cause_name(cause),
        "cause_words": cause_words(cause, object_class),
        "ttc": finite(item.time_to_conflict, 0.0, MAX_TTC_S),
        "unseen_words": unseen_words(finite(item.unseen_s, 0.0, MAX_TTC_S) or 0.0),
    }


def alert_entry(alert: Any) -> dict[str, Any]:
    """One ``ImportanceAlert``. :raises ValueError: for a level the page cannot show."""
    level = int(alert.level)
    if not 0 <= level < len(LEVEL_NAMES):
        raise ValueError(f"unknown alert level: {level}")
    return {
        "level": level,
        "level_name": LEVEL_NAMES[level],
        "text": display_text(alert.text, MAX_ALERT_CHARS),
        "object_id": display_text(alert.object_id, MAX_ID_CHARS),
        "ttc": finite(alert.time_to_conflict, 0.0, MAX_TTC_S),
        "stamp_ms": stamp_ns(alert.header) / 1e6,
    }


def plan_points(path: Any) -> list[tuple[float, float]]:
    """The plan's finite points, at most :data:`MAX_PLAN_POINTS`."""
    return plan_xy(path)[:MAX_PLAN_POINTS]


def _rank(entry: dict[str, Any]) -> float:
    importance = entry["importance"]
    return -importance if importance is not None else math.inf


def tick_message(
    msg: Any, plan: Any | None, alert: dict[str, Any] | None, seq: int, received_ms: float,
    max_labels: int,
) -> dict[str, Any]:  # fmt: skip
    """The ``tick`` message of one ``ObjectImportanceArray``: every object is in
    ``objects`` (``unplaced`` counts those without a finite position, not drawn)."""
    objects = [object_entry(item) for item in msg.objects]
    important = sorted((o for o in objects if o["important"]), key=_rank)
    stamp = stamp_ns(msg.header)
    same_plan = plan is not None and stamp_ns(plan.header) == stamp
    return {
        "type": "tick",
        "seq": seq,
        "stamp_ms": stamp / 1e6,
        "received_ms": received_ms,
        "frame_id": display_text(msg.header.frame_id, MAX_FRAME_CHARS),
        "threshold": finite(msg.threshold),
        "objects": objects,
        "unplaced": sum(1 for o in objects if o["x"] is None),
        "labelled": important[:max_labels],
        "plan": plan_points(plan) if plan is not None else [],
        "plan_is_current": same_plan,
        "alert": alert,
    }


def encode(message: dict[str, Any]) -> str:
    """JSON text; raises ValueError on a non-finite number (none should be left)."""
    return json.dumps(message, allow_nan=False, separators=(",", ":"))
