"""``vision_msgs/Detection3DArray`` (4.1.1): string ids, no velocity, usually sensor frame.

The class is the hypothesis with the highest score, mapped by name (``car``, ``pedestrian``,
...; unknown names -> UNKNOWN). Velocities are unknown (NaN): the estimator derives them
from its own history of the ids. Detections with an empty ``id`` are untracked: they get an
id unique to this message (``untracked-<stamp>-<index>``) so that no history is ever
attached to them by mistake.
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
)
from msg_adapters.time import header_ns

CLASS_NAMES: dict[str, ObjectClass] = {
    **dict.fromkeys(
        ("car", "truck", "bus", "van", "vehicle", "motorcycle", "motorbike", "trailer"),
        ObjectClass.VEHICLE,
    ),
    **dict.fromkeys(("pedestrian", "person", "walker"), ObjectClass.PEDESTRIAN),
    **dict.fromkeys(("bicycle", "bike", "cyclist", "rider"), ObjectClass.CYCLIST),
}


def object_class_from_results(results: Any) -> ObjectClass:
    """Class of the best-scoring hypothesis (UNKNOWN when there is none)."""
    best = max(results, key=lambda r: float(r.hypothesis.score), default=None)
    if best is None:
        return ObjectClass.UNKNOWN
    return CLASS_NAMES.get(str(best.hypothesis.class_id).strip().lower(), ObjectClass.UNKNOWN)


def framed_objects_from_detection3d_array(msg: Any) -> FramedObjects:
    """Boxes of a ``Detection3DArray`` in its header frame, velocities unknown."""
    frame_id, stamp_ns = msg.header.frame_id, header_ns(msg)

    def convert(index: int, det: Any) -> Converted:
        own_frame = det.header.frame_id
        if own_frame and own_frame != frame_id:
            raise RejectedObjectError(f"frame {own_frame!r} differs from the array's {frame_id!r}")
        size = (float(det.bbox.size.x), float(det.bbox.size.y), float(det.bbox.size.z))
        box = centre_box(det.bbox.center, size, lift=0.0)
        ident = str(det.id) or f"untracked-{stamp_ns}-{index}"
        return ident, object_class_from_results(det.results), box, np.full(2, np.nan)

    items, rejected = convert_all(msg.detections, convert)
    return assemble(frame_id, stamp_ns, items, rejected)


ADAPTER = DetectionAdapter(
    name="vision_msgs",
    msg_type="vision_msgs/msg/Detection3DArray",
    convert=framed_objects_from_detection3d_array,
)


REVERSE_CLASS_NAMES = {
    ObjectClass.UNKNOWN: "unknown",
    ObjectClass.VEHICLE: "car",
    ObjectClass.PEDESTRIAN: "pedestrian",
    ObjectClass.CYCLIST: "bicycle",
}


def detection3d_array_from_framed_objects(objects: FramedObjects) -> Any:
    """``Detection3DArray`` with one hypothesis (score 1) per object; velocities dropped."""
    from vision_msgs.msg import Detection3D, Detection3DArray, ObjectHypothesisWithPose

    from msg_adapters.frames import quaternion_from_yaw
    from msg_adapters.time import stamp_from_ns

    msg = Detection3DArray()
    msg.header.frame_id = objects.frame_id
    msg.header.stamp = stamp_from_ns(objects.stamp_ns)
    for ident, cls, box in zip(objects.ids, objects.classes, objects.boxes, strict=True):
        det = Detection3D(header=msg.header, id=ident)
        hypothesis = ObjectHypothesisWithPose()
        hypothesis.hypothesis.class_id = REVERSE_CLASS_NAMES[ObjectClass(int(cls))]
        hypothesis.hypothesis.score = 1.0
        det.results.append(hypothesis)
        c = det.bbox.center
        c.position.x, c.position.y, c.position.z = (float(v) for v in box[:3])
        q = quaternion_from_yaw(float(box[6]))
        c.orientation.x, c.orientation.y, c.orientation.z, c.orientation.w = q
        det.bbox.size.x, det.bbox.size.y, det.bbox.size.z = (float(v) for v in box[3:6])
        msg.detections.append(det)
    return msg
