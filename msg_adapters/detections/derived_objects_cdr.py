"""``derived_object_msgs/ObjectArray`` straight from its CDR bytes to :class:`FramedObjects`.

The generic path deserialises the list into about 20 Python objects per object (rosbags'
generated decoder) and converts them one by one (:mod:`.derived_objects`): about 2 ms of
the tick for 80 objects. Here one pass over the bytes finds where each object's fields
lie (strings and sequences make the layout variable), and every number is then read and
converted for all objects at once with numpy. The operations are those of
:func:`.derived_objects.framed_objects_from_object_array`, in the same order, so the
result is the same bit for bit (``test/adapters/test_derived_objects_cdr.py``); an object
the generic path would reject is handed to it, so the reason is worded the same.

Layout (``LAYOUT``; plain CDR, either byte order, each primitive aligned to its size
from the start of the payload, strings and sequences prefixed by a ``uint32`` count):
``Header`` {int32 sec, uint32 nanosec, string frame_id}, ``Object[]``; per object
``Header``, uint32 id, uint8 detection_level, bool object_classified, ``Pose`` (7 float64),
``Twist`` and ``Accel`` (6 float64 each), ``Polygon`` (Point32[]), ``SolidPrimitive``
{uint8 type, float64[<=3] dimensions, Polygon}, uint8 classification, uint8
classification_certainty, uint32 classification_age. A node uses this only where the
installed message classes have exactly these fields (``DetectionAdapter.cdr_layout``,
checked by ``importance_node.ros.cdr.direct_decoder``). Bytes after
the message are ignored, as rclpy's deserialiser does: Fast CDR reserves 8-byte alignment
for an empty float64 sequence but writes none, so rclpy's bytes of a list with an object
without shape dimensions end in unused bytes (rosbags takes them for a size mismatch and
rejects the whole list).
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import struct
from types import SimpleNamespace

import numpy as np

from importance_node.core.types import InvalidInputError, ObjectClass
from msg_adapters.detections.base import FramedObjects, RejectedObjectError
from msg_adapters.detections.derived_objects import ADAPTER as GENERIC
from msg_adapters.detections.derived_objects import CLASSIFICATION, _convert_object, _size

LAYOUT: dict[str, dict[str, str]] = {
    "derived_object_msgs/ObjectArray": {
        "header": "std_msgs/Header",
        "objects": "sequence<derived_object_msgs/Object>",
    },
    "derived_object_msgs/Object": {
        "header": "std_msgs/Header", "id": "uint32", "detection_level": "uint8",
        "object_classified": "boolean", "pose": "geometry_msgs/Pose",
        "twist": "geometry_msgs/Twist", "accel": "geometry_msgs/Accel",
        "polygon": "geometry_msgs/Polygon", "shape": "shape_msgs/SolidPrimitive",
        "classification": "uint8", "classification_certainty": "uint8",
        "classification_age": "uint32",
    },
    "std_msgs/Header": {"stamp": "builtin_interfaces/Time", "frame_id": "string"},
    "builtin_interfaces/Time": {"sec": "int32", "nanosec": "uint32"},
    "geometry_msgs/Pose": {"position": "geometry_msgs/Point",
                           "orientation": "geometry_msgs/Quaternion"},
    "geometry_msgs/Point": {"x": "double", "y": "double", "z": "double"},
    "geometry_msgs/Quaternion": {"x": "double", "y": "double", "z": "double", "w": "double"},
    "geometry_msgs/Twist": {"linear": "geometry_msgs/Vector3",
                            "angular": "geometry_msgs/Vector3"},
    "geometry_msgs/Accel": {"linear": "geometry_msgs/Vector3",
                            "angular": "geometry_msgs/Vector3"},
    "geometry_msgs/Vector3": {"x": "double", "y": "double", "z": "double"},
    "geometry_msgs/Polygon": {"points": "sequence<geometry_msgs/Point32>"},
    "geometry_msgs/Point32": {"x": "float", "y": "float", "z": "float"},
    "shape_msgs/SolidPrimitive": {"type": "uint8", "dimensions": "sequence<double, 3>",
                                  "polygon": "geometry_msgs/Polygon"},
}  # fmt: skip
_POSE_TWIST = 10  # float64 read per object: pose (position, orientation), twist linear
_MOTION_BYTES = 19 * 8  # pose, twist and accel


class MalformedObjectArrayError(InvalidInputError):
    """Bytes that are not a CDR ``derived_object_msgs/ObjectArray``; the message says why."""


class _Reader:
    """Positions in the payload (after the 4-byte encapsulation header), aligned as CDR."""

    def __init__(self, raw: bytes) -> None:
        if len(raw) < 4 or raw[0] != 0 or raw[1] not in (0, 1):
            raise MalformedObjectArrayError("invalid or unsupported CDR encapsulation")
        self.order = "<" if raw[1] == 1 else ">"
        self.payload = memoryview(raw)[4:]
        self.u32 = struct.Struct(self.order + "I").unpack_from
        self.i32 = struct.Struct(self.order + "i").unpack_from
        self.pos = 0

    def align(self, size: int) -> int:
        self.pos = (self.pos + size - 1) & -size
        return self.pos

    def count(self) -> int:
        value: int = self.u32(self.payload, self.align(4))[0]
        self.pos += 4
        return value

    def skip(self, size: int) -> None:
        self.pos += size
        if self.pos > len(self.payload):
            raise MalformedObjectArrayError(f"ends inside a field at offset {self.pos}")

    def string(self) -> str:
        size, start = self.count(), self.pos
        self.skip(size)
        if size < 1 or self.payload[self.pos - 1] != 0:
            raise MalformedObjectArrayError(f"string without terminator at offset {start}")
        return bytes(self.payload[start : self.pos - 1]).decode()

    def byte(self) -> int:
        value = self.payload[self.pos]
        self.pos += 1
        return value

    def doubles(self, n: int) -> tuple[float, ...]:
        if n == 0:  # no alignment before an empty sequence's (absent) elements
            return ()
        start = self.align(8)
        self.skip(8 * n)
        return struct.unpack_from(f"{self.order}{n}d", self.payload, start)

    def polygon(self) -> None:
        self.skip(12 * self.count())


@dataclasses.dataclass
class _Parsed:
    """Per object, in order: what is read one by one (the rest is read at ``motion``)."""

    ids: list[int] = dataclasses.field(default_factory=list)
    classified: list[int] = dataclasses.field(default_factory=list)
    motion: list[int] = dataclasses.field(default_factory=list)  # offsets of pose, twist
    classification: list[int] = dataclasses.field(default_factory=list)
    types: list[int] = dataclasses.field(default_factory=list)
    dims: list[tuple[float, ...]] = dataclasses.field(default_factory=list)


def _object(reader: _Reader, out: _Parsed) -> None:
    """Read one object into ``out``; the reader then stands after it."""
    reader.count(), reader.count()  # stamp
    reader.string()  # frame_id: decoded so a malformed one is rejected as rosbags does
    out.ids.append(reader.count())
    reader.skip(1)  # detection_level
    out.classified.append(reader.byte())
    out.motion.append(reader.align(8))
    reader.skip(_MOTION_BYTES)
    reader.polygon()
    out.types.append(reader.byte())
    out.dims.append(reader.doubles(reader.count()))
    reader.polygon()
    out.classification.append(reader.byte())
    reader.skip(1)  # classification_certainty
    reader.count()  # classification_age


def _sizes(types: list[int], dimensions: list[tuple[float, ...]]) -> tuple[np.ndarray, np.ndarray]:
    """Full (length, width, height) per object, by the generic adapter's ``_size``, and
    which shapes it accepts."""
    sizes = np.zeros((len(types), 3))
    valid = np.zeros(len(types), dtype=bool)
    for i, (kind, dims) in enumerate(zip(types, dimensions, strict=True)):
        with contextlib.suppress(RejectedObjectError):  # worded by _rejections later
            sizes[i], valid[i] = _size(SimpleNamespace(type=kind, dimensions=dims)), True
    return sizes, valid


def _view(motion: list[float], classified: int, classification: int, object_id: int,
          shape_type: int, dims: tuple[float, ...]) -> SimpleNamespace:  # fmt: skip
    """The fields ``_convert_object`` reads, for an object it has to word the rejection of."""
    p = SimpleNamespace(x=motion[0], y=motion[1], z=motion[2])
    q = SimpleNamespace(x=motion[3], y=motion[4], z=motion[5], w=motion[6])
    return SimpleNamespace(
        id=object_id, object_classified=bool(classified), classification=classification,
        pose=SimpleNamespace(position=p, orientation=q),
        twist=SimpleNamespace(linear=SimpleNamespace(x=motion[7], y=motion[8], z=motion[9])),
        shape=SimpleNamespace(type=shape_type, dimensions=list(dims)),
    )  # fmt: skip


def _boxes(motion: np.ndarray, sizes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centre boxes ``[x, y, z, l, w, h, yaw]`` and which quaternions normalise, with
    ``rotation_from_quaternion`` / ``centre_box``'s operations, elementwise."""
    q = motion[:, 3:7]
    with np.errstate(all="ignore"):  # rejected objects may overflow; they are flagged
        norm = np.sqrt(np.vecdot(q, q))  # what q.dot(q) gives, row by row
        ok = np.isfinite(norm) & (norm >= 1e-9)
        x, y, z, w = (q[:, k] / np.where(ok, norm, 1.0) for k in range(4))
        lift = sizes[:, 2] / 2.0
        centre = [motion[:, 0] + 2 * (x * z + y * w) * lift,
                  motion[:, 1] + 2 * (y * z - x * w) * lift,
                  motion[:, 2] + (1 - 2 * (x * x + y * y)) * lift]  # fmt: skip
        r10, r00 = (2 * (x * y + z * w)).tolist(), (1 - 2 * (y * y + z * z)).tolist()
    yaw = [math.atan2(a, b) for a, b in zip(r10, r00, strict=True)]
    return np.column_stack([*centre, sizes, yaw]), ok


def framed_objects_from_cdr(raw: bytes) -> FramedObjects:
    """Boxes (centre) and world velocities of a serialised ``ObjectArray``.

    :raises MalformedObjectArrayError: for bytes that are not such a message.
    """
    reader, parsed = _Reader(raw), _Parsed()
    try:
        sec, nanosec = reader.i32(reader.payload, 0)[0], reader.u32(reader.payload, 4)[0]
        reader.pos = 8
        frame_id = reader.string()
        for _ in range(reader.count()):
            _object(reader, parsed)
    except (struct.error, IndexError, UnicodeDecodeError) as err:
        raise MalformedObjectArrayError(f"ends or breaks at offset {reader.pos}: {err}") from err
    data = np.frombuffer(reader.payload, dtype=np.uint8)
    at = np.asarray(parsed.motion, dtype=np.int64)[:, None] + np.arange(8 * _POSE_TWIST)
    motion = data[at].view(reader.order + "f8").astype(np.float64).reshape(-1, _POSE_TWIST)
    sizes, shape_ok = _sizes(parsed.types, parsed.dims)
    boxes, quaternion_ok = _boxes(motion, sizes)
    good = shape_ok & quaternion_ok & np.isfinite(boxes).all(axis=1) & (sizes.min(axis=1) > 0)
    velocities = motion[:, 7:9].copy()
    velocities[~np.isfinite(velocities).all(axis=1)] = np.nan
    unknown = int(ObjectClass.UNKNOWN)
    classes = [int(CLASSIFICATION.get(c, unknown)) if k else unknown
               for c, k in zip(parsed.classification, parsed.classified, strict=True)]  # fmt: skip
    keep, duplicates = _first_of_each_id(parsed.ids, np.flatnonzero(good).tolist())
    return FramedObjects(
        frame_id=frame_id,
        stamp_ns=sec * 1_000_000_000 + nanosec,
        ids=tuple(str(parsed.ids[i]) for i in keep),
        classes=np.array([classes[i] for i in keep], dtype=np.int64),
        boxes=boxes[keep].reshape(-1, 7),
        velocities=velocities[keep].reshape(-1, 2),
        rejected=(*_rejections(parsed, motion, np.flatnonzero(~good).tolist()), *duplicates),
    )


def _rejections(parsed: _Parsed, motion: np.ndarray, flagged: list[int]) -> list[str]:
    """Why each flagged object is left out, in the generic adapter's words."""
    out = []
    for i in flagged:
        view = _view(motion[i].tolist(), parsed.classified[i], parsed.classification[i],
                     parsed.ids[i], parsed.types[i], parsed.dims[i])  # fmt: skip
        try:
            _convert_object(i, view)
        except (InvalidInputError, ValueError) as err:
            out.append(f"object #{i}: {err}")
        else:  # the checks here and the generic adapter's disagree: a bug, not an input
            raise AssertionError(f"object #{i} flagged here, accepted by the generic adapter")
    return out


def _first_of_each_id(ids: list[int], good: list[int]) -> tuple[list[int], list[str]]:
    """The good objects kept (the first of each id) and the later copies' reasons."""
    seen: set[int] = set()
    keep, duplicates = [], []
    for i in good:
        if ids[i] in seen:
            duplicates.append(f"object {ids[i]}: duplicate id, later copy dropped")
            continue
        seen.add(ids[i])
        keep.append(i)
    return keep, duplicates


ADAPTER = dataclasses.replace(GENERIC, from_cdr=framed_objects_from_cdr, cdr_layout=LAYOUT)
