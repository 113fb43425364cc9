"""``ObjectImportanceArray`` packed straight to CDR (msg_adapters.importance_cdr) equals
rclpy's serialisation of the message the node used to build: same length, same bytes
outside the alignment padding, the same fields read back by rclpy and by rosbags."""

from __future__ import annotations

import math
import struct
from dataclasses import replace
from typing import Any

import numpy as np
import pytest
from importance_msgs.msg import ObjectImportanceArray
from rclpy.serialization import deserialize_message, serialize_message

from importance_node.core.types import Cause, ImportanceResult, ObjectClass, Objects, ObjectScore
from importance_node.typestore import typestore
from msg_adapters.importance import object_importance_array_from_result
from msg_adapters.importance_cdr import object_importance_array_cdr

RNG = np.random.default_rng(11)
COASTED_BOX = np.array([12.5, -3.0, 0.8, 4.4, 1.9, 1.5, 0.2])


def _case(n: int) -> tuple[ImportanceResult, Objects]:
    ids = tuple(str(RNG.integers(0, 2**32)) if i % 3 else f"uuid-{i:04x}-é" for i in range(n))
    boxes = np.column_stack([RNG.uniform(-50, 50, (n, 3)), RNG.uniform(0.3, 9, (n, 3)),
                             RNG.uniform(-math.pi, math.pi, n)])  # fmt: skip
    objects = Objects(ids, RNG.integers(0, 4, n), boxes, np.zeros((n, 2)))
    scores = []
    for i, ident in enumerate(ids):
        cause = Cause(int(RNG.integers(0, len(Cause))))
        scores.append(ObjectScore(
            id={1: "not-in-objects", 2: "coasted"}.get(i, ident),
            object_class=ObjectClass(int(i % 4)), unseen_s=0.35 if i == 2 else 0.0,
            importance=float(RNG.uniform()), important=bool(i % 2), removal=float(RNG.uniform()),
            perturbation=float(RNG.uniform()), removal_raw=1.0, perturbation_raw=-3.0,
            proximity=0.0, cause=cause, conflict_index=3,
            time_to_conflict=float(RNG.uniform(0, 8)) if i % 4 else math.nan, distance=9.0,
        ))  # fmt: skip
    coasted = Objects(("coasted",), np.ones(1, np.int64), COASTED_BOX[None], np.ones((1, 2)))
    result = ImportanceResult(stamp_ns=1_700_000_123_456_789_012, scores=tuple(scores),
                              ego_plan=np.zeros((16, 2)), plan_dt=0.25,
                              threshold=0.65, coasted=coasted)  # fmt: skip
    return result, objects


def test_a_coasted_track_is_published_with_its_predicted_box_and_unseen_s() -> None:
    result, objects = _case(4)
    msg = object_importance_array_from_result(result, objects, "ego")
    item = msg.objects[2]
    assert item.id == "coasted" and item.unseen_s == pytest.approx(0.35)
    assert [item.pose.position.x, item.pose.position.y, item.size.x] == pytest.approx(
        [COASTED_BOX[0], COASTED_BOX[1], COASTED_BOX[3]]
    )
    assert all(o.unseen_s == 0.0 for i, o in enumerate(msg.objects) if i != 2)


def _fields(msg: object) -> list[object]:
    out: list[object] = []
    for name in msg.get_fields_and_field_types():  # type: ignore[attr-defined]
        value = getattr(msg, name)
        if hasattr(value, "get_fields_and_field_types"):
            out.extend(_fields(value))
        elif isinstance(value, list):
            out.extend(_fields(v) for v in value)
        else:
            out.append("nan" if isinstance(value, float) and math.isnan(value) else value)
    return out


@pytest.mark.parametrize("n", [0, 1, 7, 76])
def test_packed_bytes_equal_rclpy_serialisation(n: int) -> None:
    result, objects = _case(n)
    msg = object_importance_array_from_result(result, objects, "ego_vehicle")
    theirs = bytes(serialize_message(msg))
    ours = object_importance_array_cdr(result, objects, "ego_vehicle")
    assert len(ours) == len(theirs)
    back = deserialize_message(ours, ObjectImportanceArray)
    assert _fields(back) == _fields(deserialize_message(theirs, ObjectImportanceArray))
    # Every byte but the padding (which Fast CDR leaves uninitialised) is the same: the
    # differing ones are all zero here.
    assert all(ours[i] == 0 for i in range(len(ours)) if ours[i] != theirs[i])
    rosbags: Any = typestore().deserialize_cdr(ours, "importance_msgs/msg/ObjectImportanceArray")
    assert [o.id for o in rosbags.objects] == [o.id for o in msg.objects]
    assert rosbags.header.stamp.nanosec == msg.header.stamp.nanosec


def test_values_rclpy_would_refuse_are_refused() -> None:
    result, objects = _case(2)
    huge = replace(result, scores=(replace(result.scores[0], importance=1e39),))
    with pytest.raises(ValueError, match="importance 1e\\+39 does not fit a float32"):
        object_importance_array_cdr(huge, objects, "ego_vehicle")
    with pytest.raises(struct.error):
        object_importance_array_cdr(replace(result, stamp_ns=2**70), objects, "ego_vehicle")
