"""The HUD's JSON: browser-parsable (no NaN), important objects labelled first, words."""

from __future__ import annotations

import json
import math

from geometry_msgs.msg import PoseStamped
from importance_msgs.msg import ImportanceAlert, ObjectImportance, ObjectImportanceArray
from nav_msgs.msg import Path

from importance_node.consumers.hud_frames import alert_entry, encode, tick_message
from msg_adapters.time import stamp_from_ns

STAMP = 1_700_000_000_123_000_000


def _array() -> ObjectImportanceArray:
    msg = ObjectImportanceArray(threshold=0.4)
    msg.header.stamp, msg.header.frame_id = stamp_from_ns(STAMP), "ego_vehicle"
    rows = [("a", 0.5, 11, math.nan), ("b", 0.9, 3, 1.25), ("c", 0.1, 0, math.nan),
            ("d", math.nan, 0, math.nan)]  # fmt: skip
    for oid, importance, cause, ttc in rows:
        item = ObjectImportance(id=oid, object_class=1, importance=importance,
                                important=importance >= 0.4, cause=cause,
                                time_to_conflict=ttc)  # fmt: skip
        item.pose.position.x, item.pose.orientation.w = 5.0, 1.0
        msg.objects.append(item)
    return msg


def test_tick_message_is_strict_json_with_words_and_labels() -> None:
    plan = Path()
    plan.header.stamp = stamp_from_ns(STAMP)
    plan.poses = [PoseStamped(), PoseStamped()]
    plan.poses[1].pose.position.x = 3.0
    text = encode(tick_message(_array(), plan, None, 7, 1.0, max_labels=5))
    frame = json.loads(text)
    assert "NaN" not in text
    assert frame["stamp_ms"] == STAMP / 1e6 and frame["seq"] == 7 and frame["plan_is_current"]
    assert [o["id"] for o in frame["labelled"]] == ["b", "a"]
    top = frame["labelled"][0]
    assert (top["cause_words"], top["cause_name"], top["ttc"]) == (
        "if it brakes hard", "OBJECT_HARD_STOP", 1.25)  # fmt: skip
    assert frame["labelled"][1]["ttc"] is None and frame["labelled"][1]["class_words"] == "vehicle"
    assert next(o for o in frame["objects"] if o["id"] == "d")["importance"] == 0.0
    assert frame["plan"] == [[0.0, 0.0], [3.0, 0.0]]


def test_labels_are_capped_and_alerts_carry_their_level_name() -> None:
    frame = tick_message(_array(), None, None, 1, 1.0, max_labels=1)
    assert [o["id"] for o in frame["labelled"]] == ["b"] and frame["plan"] == []
    alert = ImportanceAlert(level=ImportanceAlert.LEVEL_STALE, text="NO DATA")
    alert.time_to_conflict = math.nan
    entry = alert_entry(alert)
    assert entry["level_name"] == "STALE" and entry["ttc"] is None
    json.loads(encode({"alert": entry}))
