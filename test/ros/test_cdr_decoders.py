"""The node's CDR decoders (importance_node.ros.cdr): every input type round-trips against
rclpy's own serialisation, the adapters see the same objects either way, and malformed
bytes are rejected with a clear error."""

from __future__ import annotations

import array
import dataclasses
import math
from typing import Any

import numpy as np
import pytest
from autoware_perception_msgs.msg import TrackedObject, TrackedObjects
from geometry_msgs.msg import Point32
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import PointCloud2
from vision_msgs.msg import Detection3D, Detection3DArray, ObjectHypothesisWithPose

from importance_node.core.types import ObjectClass
from importance_node.ros import cdr
from importance_node.ros.cdr import CdrDecoder, MalformedMessageError, decoder_for
from msg_adapters.detections import FramedObjects, get_adapter
from msg_adapters.detections.derived_objects import object_array_from_framed_objects
from msg_adapters.odometry import ego_state_from_odometry
from msg_adapters.pointcloud import pointcloud2_from_points, read_points

RNG = np.random.default_rng(3)


def _objects() -> Any:
    n = 70
    boxes = np.column_stack([RNG.uniform(-40, 40, (n, 3)), RNG.uniform(0.5, 5, (n, 3)),
                             RNG.uniform(-3, 3, n)])  # fmt: skip
    framed = FramedObjects(
        frame_id="map",
        stamp_ns=12_345_678_901,
        ids=tuple(str(4_000_000_000 + i) for i in range(n)),
        classes=RNG.choice([int(c) for c in ObjectClass], n).astype(np.int64),
        boxes=boxes,
        velocities=RNG.normal(0, 5, (n, 2)),
    )
    msg = object_array_from_framed_objects(framed)
    msg.objects[3].polygon.points = [Point32(x=1.0, y=2.0, z=3.0), Point32(x=-1.0)]
    msg.objects[5].shape.type, msg.objects[5].shape.dimensions = 3, [1.7, 0.4]  # a cylinder
    return msg


def _odometry() -> Odometry:
    msg = Odometry()
    msg.header.frame_id, msg.child_frame_id = "map", "ego_vehicle"
    msg.header.stamp.sec, msg.header.stamp.nanosec = 17, 250_000_000
    msg.pose.pose.position.x, msg.pose.pose.position.y = 101.5, -33.25
    msg.pose.pose.orientation.z, msg.pose.pose.orientation.w = 0.6, 0.8
    msg.pose.covariance = [float(i) for i in range(36)]
    msg.twist.twist.linear.x, msg.twist.twist.angular.z = 8.5, 0.125
    return msg


def _cloud() -> PointCloud2:
    points = RNG.normal(0, 20, (5000, 4)).astype(np.float32)
    points[7, 1] = np.nan
    return pointcloud2_from_points(points, "ego_vehicle/lidar", 1_700_000_000_123_456_789)


def _detections() -> Detection3DArray:
    msg = Detection3DArray()
    msg.header.frame_id = "map"
    for i in range(3):
        det = Detection3D()
        det.id = f"track-{i}"
        det.bbox.center.position.x = 3.0 * i
        det.bbox.size.x, det.bbox.size.y, det.bbox.size.z = 4.0, 2.0, 1.5
        hyp = ObjectHypothesisWithPose()
        hyp.hypothesis.class_id, hyp.hypothesis.score = "car", 0.5 + 0.1 * i
        det.results = [hyp]
        msg.detections.append(det)
    return msg


def _tracked() -> TrackedObjects:
    msg = TrackedObjects()
    msg.header.frame_id = "map"
    obj = TrackedObject()
    obj.object_id.uuid = list(range(16))
    obj.existence_probability = 0.75
    obj.kinematics.pose_with_covariance.pose.position.x = 12.0
    obj.shape.dimensions.x, obj.shape.dimensions.y, obj.shape.dimensions.z = 4.0, 1.8, 1.5
    msg.objects = [obj]
    return msg


def _plain(value: Any) -> Any:
    """A field value comparable across rclpy and rosbags (arrays -> lists, messages ->
    dicts of their fields)."""
    if hasattr(value, "get_fields_and_field_types"):
        return {k: _plain(getattr(value, k)) for k in value.get_fields_and_field_types()}
    if hasattr(value, "__msgtype__"):
        return {k: _plain(getattr(value, k)) for k in value.__dataclass_fields__
                if k != "__msgtype__" and not k.isupper()}  # fmt: skip
    if isinstance(value, np.ndarray | array.array):
        return [_plain(v) for v in value.tolist()]
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, float) and math.isnan(value):
        return "nan"
    return value


@pytest.mark.parametrize("make", [_objects, _odometry, _cloud, _detections, _tracked])
def test_round_trip_against_rclpy_serialisation(make: Any) -> None:
    msg = make()
    raw = bytes(serialize_message(msg))
    decode, kind = decoder_for(type(msg))
    assert kind == "rosbags"
    assert _plain(decode(raw)) == _plain(deserialize_message(raw, type(msg)))


def test_adapters_see_the_same_objects_either_way() -> None:
    msg = _objects()
    raw = bytes(serialize_message(msg))
    adapter = get_adapter("derived_object_msgs")
    ours = adapter.convert(CdrDecoder(type(msg))(raw))
    theirs = adapter.convert(deserialize_message(raw, type(msg)))
    assert ours.ids == theirs.ids and ours.rejected == theirs.rejected
    np.testing.assert_array_equal(ours.boxes, theirs.boxes)
    np.testing.assert_array_equal(ours.velocities, theirs.velocities)
    np.testing.assert_array_equal(ours.classes, theirs.classes)


def test_cloud_points_and_odometry_are_identical() -> None:
    cloud = _cloud()
    raw = bytes(serialize_message(cloud))
    ours, dropped = read_points(CdrDecoder(PointCloud2)(raw))
    theirs, dropped_too = read_points(deserialize_message(raw, PointCloud2))
    assert dropped == dropped_too == 1
    np.testing.assert_array_equal(ours, theirs)
    odom = bytes(serialize_message(_odometry()))
    a = ego_state_from_odometry(CdrDecoder(Odometry)(odom))
    b = ego_state_from_odometry(deserialize_message(odom, Odometry))
    np.testing.assert_array_equal(a.pose, b.pose)
    assert (a.speed, a.yaw_rate) == (b.speed, b.yaw_rate)


@pytest.mark.parametrize(
    ("mangle", "says"),
    [
        (lambda raw: raw[: len(raw) // 2], "sequence length"),  # truncated
        (lambda raw: b"\x07\x07" + raw[2:], "encapsulation"),  # not CDR
        (lambda raw: raw[:3], "encapsulation"),  # too short for a header
        (lambda raw: raw + bytes(64), "size mismatch"),  # trailing garbage
    ],
)
def test_malformed_bytes_raise_a_clear_error(mangle: Any, says: str) -> None:
    raw = bytes(serialize_message(_cloud()))
    with pytest.raises(
        MalformedMessageError, match=f"not a CDR sensor_msgs/msg/PointCloud2.*{says}"
    ):
        CdrDecoder(PointCloud2)(mangle(raw))


def test_huge_declared_length_is_rejected_not_allocated() -> None:
    raw = bytearray(serialize_message(_detections()))
    raw[4 + 8 : 4 + 12] = (2**31 - 1).to_bytes(4, "little")  # the frame_id's length
    with pytest.raises(MalformedMessageError):
        CdrDecoder(Detection3DArray)(bytes(raw))


def test_without_a_matching_definition_rclpy_decodes(monkeypatch: pytest.MonkeyPatch) -> None:
    msg = _objects()
    cdr._store.cache_clear()
    monkeypatch.setattr(cdr, "_share_dirs", lambda package: [])  # derived_object_msgs: unknown
    try:
        decode, kind = decoder_for(type(msg))
        assert kind == "rclpy"
        raw = bytes(serialize_message(msg))
        assert _plain(decode(raw)) == _plain(msg)
        with pytest.raises(MalformedMessageError, match="derived_object_msgs/msg/ObjectArray"):
            decode(raw[:40])
    finally:
        cdr._store.cache_clear()


def test_the_object_list_is_read_from_its_bytes_only_where_the_layout_matches() -> None:
    from derived_object_msgs.msg import ObjectArray

    adapter = get_adapter("derived_object_msgs")
    direct = cdr.direct_decoder(adapter, ObjectArray)
    assert direct is not None
    raw = bytes(serialize_message(_objects()))
    ours, theirs = direct(raw), adapter.convert(decoder_for(ObjectArray)[0](raw))
    assert ours.ids == theirs.ids and ours.boxes.tobytes() == theirs.boxes.tobytes()
    # Installed types with other fields (another version of the package): not used.
    changed = {**adapter.cdr_layout, "shape_msgs/SolidPrimitive": {"type": "uint8"}}
    other = dataclasses.replace(adapter, cdr_layout=changed)
    assert cdr.direct_decoder(other, ObjectArray) is None
    assert cdr.direct_decoder(get_adapter("vision_msgs"), Detection3DArray) is None
