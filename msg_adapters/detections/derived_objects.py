"""``derived_object_msgs/ObjectArray`` (CARLA ROS bridge ``/carla/ego_vehicle/objects``).

CARLA conventions (docs/interfaces.md): frame ``map``; ``pose`` is the **bottom centre**
of the box, so the centre is lifted by half the height along the box's up axis; ``twist``
linear is the ground velocity in the header frame; ``shape`` is a BOX with full extents.
``detection_level`` is never set by the bridge (always DETECTED although twist is filled),
so it is not used to discard the twist; a non-finite twist makes the velocity unknown.
"""

from __future__ import annotations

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

# derived_object_msgs/Object CLASSIFICATION_* -> ObjectClass. Motorcycles move like vehicles;
# bikes are cyclists; unknown sizes, barriers and signs stay UNKNOWN.
CLASSIFICATION = {
    4: ObjectClass.PEDESTRIAN,
    5: ObjectClass.CYCLIST,
    6: ObjectClass.VEHICLE,
    7: ObjectClass.VEHICLE,
    8: ObjectClass.VEHICLE,
    9: ObjectClass.VEHICLE,
}
BOX, CYLINDER = 1, 3


def _size(shape: Any) -> tuple[float, float, float]:
    """Full ``(length, width, height)`` [m] of a BOX or CYLINDER ``SolidPrimitive``."""
    dims = [float(d) for d in shape.dimensions]
    if int(shape.type) == BOX and len(dims) >= 3:
        return dims[0], dims[1], dims[2]
    if int(shape.type) == CYLINDER and len(dims) >= 2:  # [height, radius]
        return 2.0 * dims[1], 2.0 * dims[1], dims[0]
    raise RejectedObjectError(f"unsupported shape type {int(shape.type)} with dimensions {dims}")


def _convert_object(index: int, obj: Any) -> Converted:
    size = _size(obj.shape)
    box = centre_box(obj.pose, size, lift=size[2] / 2.0)
    v = obj.twist.linear
    velocity = np.array([v.x, v.y], float) if is_finite(v.x, v.y) else np.full(2, np.nan)
    classified = bool(obj.object_classified)
    object_class = CLASSIFICATION.get(int(obj.classification), ObjectClass.UNKNOWN)
    return str(int(obj.id)), object_class if classified else ObjectClass.UNKNOWN, box, velocity


def framed_objects_from_object_array(msg: Any) -> FramedObjects:
    """Boxes (centre) and world velocities of an ``ObjectArray`` in its header frame."""
    items, rejected = convert_all(msg.objects, _convert_object)
    return assemble(msg.header.frame_id, header_ns(msg), items, rejected)


ADAPTER = DetectionAdapter(
    name="derived_object_msgs",
    msg_type="derived_object_msgs/msg/ObjectArray",
    convert=framed_objects_from_object_array,
)


REVERSE_CLASSIFICATION = {
    ObjectClass.UNKNOWN: 0,
    ObjectClass.PEDESTRIAN: 4,
    ObjectClass.CYCLIST: 5,
    ObjectClass.VEHICLE: 6,
}


def object_array_from_framed_objects(objects: FramedObjects) -> Any:
    """``ObjectArray`` in CARLA conventions (bottom-centre poses, BOX shapes, twist in the
    header frame) for objects with decimal uint32 ids; NaN velocities are written as 0."""
    from derived_object_msgs.msg import Object, ObjectArray  # rclpy classes, on demand

    from msg_adapters.frames import quaternion_from_yaw
    from msg_adapters.time import stamp_from_ns

    msg = ObjectArray()
    msg.header.frame_id = objects.frame_id
    msg.header.stamp = stamp_from_ns(objects.stamp_ns)
    for ident, cls, box, vel in zip(
        objects.ids, objects.classes, objects.boxes, objects.velocities, strict=True
    ):
        obj = Object(header=msg.header, id=int(ident), object_classified=True)
        obj.classification = REVERSE_CLASSIFICATION[ObjectClass(int(cls))]
        obj.classification_certainty = 255
        obj.pose.position.x, obj.pose.position.y = float(box[0]), float(box[1])
        obj.pose.position.z = float(box[2] - box[5] / 2.0)
        q = quaternion_from_yaw(float(box[6]))
        obj.pose.orientation.x, obj.pose.orientation.y = q[0], q[1]
        obj.pose.orientation.z, obj.pose.orientation.w = q[2], q[3]
        vel = np.nan_to_num(vel)
        obj.twist.linear.x, obj.twist.linear.y = float(vel[0]), float(vel[1])
        obj.shape.type = BOX
        obj.shape.dimensions = [float(box[3]), float(box[4]), float(box[5])]
        msg.objects.append(obj)
    return msg
