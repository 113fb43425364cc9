"""``autoware_perception_msgs/TrackedObjects`` (1.12/1.13): UUID ids, twist in the object frame.

The real package is not installable from PyPI; ``interfaces/autoware_perception_msgs``
re-declares the types used here wire-identically (same RIHS01 hashes), built only where the
real package is absent. The converter reads attributes only. Conventions
(docs/interfaces.md): ``object_id.uuid`` is 16 bytes -> 32 lowercase hex digits; the
class is the classification with the highest probability; ``kinematics`` pose is the box
centre; the twist is in the **object frame** and is rotated by the object yaw into the
header frame; ``shape`` BOUNDING_BOX uses ``dimensions`` (x = length), CYLINDER
``dimensions.x`` as the diameter, POLYGON the footprint's extent (object frame) and
``dimensions.z`` as the height.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from importance_node.core.types import ObjectClass
from msg_adapters.detections.base import (
    Converted,
    DetectionAdapter,
    FramedObjects,
    RejectedObjectError,
    assemble,
    centre_box,
    convert_all,
    is_finite,
)
from msg_adapters.time import header_ns

# ObjectClassification labels: CAR=1, TRUCK=2, BUS=3, TRAILER=4, MOTORCYCLE=5, BICYCLE=6,
# PEDESTRIAN=7; UNKNOWN=0 and ANIMAL/HAZARD/OVER_/UNDER_DRIVABLE (8..11) stay UNKNOWN.
LABELS = {
    **dict.fromkeys((1, 2, 3, 4, 5), ObjectClass.VEHICLE),
    6: ObjectClass.CYCLIST,
    7: ObjectClass.PEDESTRIAN,
}
BOUNDING_BOX, CYLINDER, POLYGON = 0, 1, 2


def uuid_hex(uuid: Any) -> str:
    """32 hex digits of a 16-byte ``unique_identifier_msgs/UUID``."""
    raw = bytes(int(b) & 0xFF for b in uuid.uuid)
    if len(raw) != 16:
        raise RejectedObjectError(f"UUID has {len(raw)} bytes, expected 16")
    return raw.hex()


def _size(shape: Any) -> tuple[float, float, float]:
    d = shape.dimensions
    kind = int(shape.type)
    if kind == BOUNDING_BOX:
        return float(d.x), float(d.y), float(d.z)
    if kind == CYLINDER:
        return float(d.x), float(d.x), float(d.z)
    if kind == POLYGON and len(shape.footprint.points) >= 3:
        xy = np.array([(p.x, p.y) for p in shape.footprint.points], dtype=np.float64)
        extent = xy.max(axis=0) - xy.min(axis=0)
        return float(extent[0]), float(extent[1]), float(d.z)
    raise RejectedObjectError(f"unsupported shape type {kind}")


def _class(classification: Any) -> ObjectClass:
    best = max(classification, key=lambda c: float(c.probability), default=None)
    if best is None:
        return ObjectClass.UNKNOWN
    return LABELS.get(int(best.label), ObjectClass.UNKNOWN)


def _convert_object(index: int, obj: Any) -> Converted:
    kinematics = obj.kinematics
    pose = kinematics.pose_with_covariance.pose
    box = centre_box(pose, _size(obj.shape), lift=0.0)
    v = kinematics.twist_with_covariance.twist.linear
    if is_finite(v.x, v.y):
        c, s = math.cos(box[6]), math.sin(box[6])  # object frame -> header frame
        velocity = np.array([c * v.x - s * v.y, s * v.x + c * v.y], dtype=np.float64)
    else:
        velocity = np.full(2, np.nan)
    return uuid_hex(obj.object_id), _class(obj.classification), box, velocity


def framed_objects_from_tracked_objects(msg: Any) -> FramedObjects:
    """Boxes and header-frame ground velocities of a ``TrackedObjects`` message."""
    items, rejected = convert_all(msg.objects, _convert_object)
    return assemble(msg.header.frame_id, header_ns(msg), items, rejected)


REVERSE_LABELS = {ObjectClass.VEHICLE: 1, ObjectClass.CYCLIST: 6, ObjectClass.PEDESTRIAN: 7}


def tracked_objects_from_framed_objects(objects: FramedObjects) -> Any:
    """``TrackedObjects`` in Autoware conventions (centre poses, BOUNDING_BOX shapes, twist
    in the object frame, UUIDs from decimal ids); NaN velocities are written as 0."""
    from autoware_perception_msgs.msg import (  # rclpy classes, on demand
        ObjectClassification,
        TrackedObject,
        TrackedObjects,
    )

    from msg_adapters.frames import quaternion_from_yaw
    from msg_adapters.time import stamp_from_ns

    msg = TrackedObjects()
    msg.header.frame_id = objects.frame_id
    msg.header.stamp = stamp_from_ns(objects.stamp_ns)
    for ident, cls, box, vel in zip(
        objects.ids, objects.classes, objects.boxes, objects.velocities, strict=True
    ):
        obj = TrackedObject(existence_probability=1.0)
        obj.object_id.uuid = list(int(ident).to_bytes(16, "big"))
        label = REVERSE_LABELS.get(ObjectClass(int(cls)), 0)
        obj.classification = [ObjectClassification(label=label, probability=1.0)]
        pose = obj.kinematics.pose_with_covariance.pose
        pose.position.x, pose.position.y, pose.position.z = (float(v) for v in box[:3])
        q = quaternion_from_yaw(float(box[6]))
        pose.orientation.x, pose.orientation.y = q[0], q[1]
        pose.orientation.z, pose.orientation.w = q[2], q[3]
        vx, vy = np.nan_to_num(vel)
        c, s = math.cos(box[6]), math.sin(box[6])  # header frame -> object frame
        twist = obj.kinematics.twist_with_covariance.twist
        twist.linear.x, twist.linear.y = float(c * vx + s * vy), float(-s * vx + c * vy)
        obj.shape.type = BOUNDING_BOX
        obj.shape.dimensions.x, obj.shape.dimensions.y = float(box[3]), float(box[4])
        obj.shape.dimensions.z = float(box[5])
        msg.objects.append(obj)
    return msg


ADAPTER = DetectionAdapter(
    name="autoware_perception_msgs",
    msg_type="autoware_perception_msgs/msg/TrackedObjects",
    convert=framed_objects_from_tracked_objects,
)
