"""``ObjectArray`` CDR bytes straight to FramedObjects (msg_adapters.detections.
derived_objects_cdr) equals rosbags' decoding followed by the generic adapter, bit for bit,
rejections worded alike; malformed bytes are rejected by both."""

from __future__ import annotations

import math

import numpy as np
import pytest
from derived_object_msgs.msg import Object, ObjectArray
from geometry_msgs.msg import Point32
from rclpy.serialization import serialize_message
from rosbags.serde import SerdeError

from importance_node.typestore import typestore
from msg_adapters.detections.base import FramedObjects
from msg_adapters.detections.derived_objects import framed_objects_from_object_array
from msg_adapters.detections.derived_objects_cdr import (
    MalformedObjectArrayError,
    framed_objects_from_cdr,
)

NAME = "derived_object_msgs/msg/ObjectArray"


def _generic(raw: bytes) -> FramedObjects:
    return framed_objects_from_object_array(typestore().deserialize_cdr(raw, NAME))


def _same(a: FramedObjects, b: FramedObjects) -> None:
    assert (a.frame_id, a.stamp_ns, a.ids, a.rejected) == (
        b.frame_id,
        b.stamp_ns,
        b.ids,
        b.rejected,
    )
    for field in ("classes", "boxes", "velocities"):
        x, y = getattr(a, field), getattr(b, field)
        assert x.dtype == y.dtype and x.shape == y.shape, field
        assert x.tobytes() == y.tobytes(), field  # bit for bit, NaNs included


def _object(rng: np.random.Generator, i: int, odd: bool) -> Object:
    o = Object()
    o.header.frame_id = "map" if i % 4 else f"sensor_{i}_é"
    o.id = int(rng.integers(0, 2**32)) if i % 7 else 5  # some duplicate ids
    o.object_classified = bool(i % 5)
    o.classification = int(rng.integers(0, 12))
    q = rng.normal(size=4) * (1.0 if i % 3 else 1e-3)  # not normalised: the adapter does
    o.pose.position.x, o.pose.position.y, o.pose.position.z = rng.uniform(-80, 80, 3).tolist()
    o.pose.orientation.x, o.pose.orientation.y, o.pose.orientation.z, o.pose.orientation.w = (
        q.tolist()
    )
    o.twist.linear.x, o.twist.linear.y = rng.uniform(-15, 15, 2).tolist()
    o.polygon.points = [Point32(x=1.0, y=2.0, z=3.0)] * int(rng.integers(0, 3))
    o.shape.type = 1 if i % 6 else 3
    o.shape.dimensions = rng.uniform(0.3, 6.0, 3 if o.shape.type == 1 else 2).tolist()
    o.shape.polygon.points = [Point32()] * int(i % 2)
    o.classification_age = i
    if odd:  # each way the generic path rejects or special-cases an object
        kind = i % 8
        if kind == 0:
            o.twist.linear.x = math.nan
        elif kind == 1:
            o.pose.orientation.x = o.pose.orientation.y = o.pose.orientation.z = 0.0
            o.pose.orientation.w = 0.0
        elif kind == 2:
            o.pose.position.y = math.inf
        elif kind == 3:
            o.shape.type = 2
        elif kind == 4:
            o.shape.dimensions = [2.0]
        elif kind == 5:
            o.shape.dimensions = [1.0, 0.0, 2.0]
        elif kind == 6:
            o.pose.orientation.w = math.nan
        else:
            o.twist.linear.y = -math.inf
    return o


def _array(seed: int, n: int, odd: bool = False) -> bytes:
    rng = np.random.default_rng(seed)
    msg = ObjectArray()
    msg.header.frame_id = "map"
    msg.header.stamp.sec, msg.header.stamp.nanosec = 1_700_000_000 + seed, 123_456_789
    msg.objects = [_object(rng, i, odd and i % 3 == 0) for i in range(n)]
    return bytes(serialize_message(msg))


@pytest.mark.parametrize("n", [0, 1, 7, 85, 300])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_cdr_path_equals_rosbags_and_the_generic_adapter(seed: int, n: int) -> None:
    raw = _array(seed, n)
    _same(framed_objects_from_cdr(raw), _generic(raw))


@pytest.mark.parametrize("seed", range(6))
def test_rejections_and_special_cases_are_the_generic_paths(seed: int) -> None:
    raw = _array(seed, 40, odd=True)
    ours, theirs = framed_objects_from_cdr(raw), _generic(raw)
    _same(ours, theirs)
    assert len(ours.rejected) >= 5 and any("duplicate id" in r for r in ours.rejected)
    assert np.isnan(ours.velocities).any()


def test_big_endian_cdr_reads_the_same() -> None:
    store = typestore()
    msg = store.deserialize_cdr(_array(4, 20), NAME)
    little = store.serialize_cdr(msg, NAME)
    big = store.serialize_cdr(msg, NAME, little_endian=False)
    assert big[1] == 0 and little[1] == 1
    _same(framed_objects_from_cdr(bytes(big)), framed_objects_from_cdr(bytes(little)))


def _rejected_by_rosbags(raw: bytes) -> bool:
    try:
        _generic(raw)
    except (SerdeError, IndexError, KeyError, TypeError, ValueError):
        return True
    return False


def test_malformed_bytes_are_rejected_by_both() -> None:
    raw = _array(5, 12)
    cases: dict[str, bytes] = {
        "empty": b"",
        "encapsulation": b"\x00\x02" + raw[2:],
        "cut in the header": raw[:10],
        **{f"cut at {k}": raw[:k] for k in range(20, len(raw) - 4, 37)},
        "string without terminator": raw[:12] + b"x" + raw[13:],
        "huge count": raw[:16] + b"\xff\xff\xff\x7f" + raw[20:],
    }
    for label, data in cases.items():
        assert _rejected_by_rosbags(data), label  # the case is malformed for rosbags too
        with pytest.raises(MalformedObjectArrayError):
            framed_objects_from_cdr(data)


def test_an_object_without_dimensions_is_rejected_alone() -> None:
    # rclpy leaves 4 unused bytes after such a list, which rosbags takes for a size
    # mismatch of the whole message; the list is read, the object rejected as the generic
    # adapter words it.
    msg = ObjectArray()
    msg.objects = [Object(), Object()]
    msg.objects[0].shape.type, msg.objects[0].shape.dimensions = 1, []
    msg.objects[1].shape.type, msg.objects[1].shape.dimensions = 1, [4.0, 2.0, 1.5]
    msg.objects[1].pose.orientation.w, msg.objects[1].id = 1.0, 9
    raw = bytes(serialize_message(msg))
    assert _rejected_by_rosbags(raw)
    framed = framed_objects_from_cdr(raw)
    assert framed.ids == ("9",)
    assert framed.rejected == ("object #0: unsupported shape type 1 with dimensions []",)
