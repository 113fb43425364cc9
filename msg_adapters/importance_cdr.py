"""``importance_msgs/ObjectImportanceArray`` straight to CDR bytes, for ``publish(bytes)``.

Building the rclpy message runs the Python ``__init__`` and property setters of 12 objects
per scored object (about 1.2 ms for 76 objects) before rclpy serialises it again; packing
the same fields (:func:`~msg_adapters.importance.importance_rows`) takes a tenth of that.
The bytes are those rclpy's own serialisation gives for
:func:`~msg_adapters.importance.object_importance_array_from_result` (little-endian plain
CDR), except that alignment padding is zero here (Fast CDR leaves whatever its buffer
held); values rclpy would refuse are refused too.
"""

from __future__ import annotations

import math
import struct

from importance_node.core.types import ImportanceResult, Objects
from msg_adapters.importance import importance_rows

_HEADER = b"\x00\x01\x00\x00"  # CDR little endian, no options
_F32_MAX = 3.4028234663852886e38
_OBJECT = struct.Struct("<10dfB3xffB3xff")  # pose, size, importance ... unseen_s


def _check_f32(name: str, value: float) -> None:
    if not math.isnan(value) and not math.isinf(value) and abs(value) > _F32_MAX:
        raise ValueError(f"{name} {value} does not fit a float32 field")


class _Writer:
    def __init__(self) -> None:
        self.parts: list[bytes] = []
        self.pos = 0  # offset in the CDR body (alignment is relative to it)

    def put(self, data: bytes) -> None:
        self.parts.append(data)
        self.pos += len(data)

    def align(self, size: int) -> None:
        if pad := -self.pos % size:
            self.put(bytes(pad))

    def string(self, text: str) -> None:
        data = text.encode()
        self.align(4)
        self.put(struct.pack("<I", len(data) + 1) + data + b"\x00")


def object_importance_array_cdr(
    result: ImportanceResult, objects: Objects, frame_id: str
) -> bytes:
    """The serialised ``ObjectImportanceArray`` of ``result`` (see the module docstring).

    :raises ValueError: for a value that does not fit its field (as rclpy would).
    """
    out = _Writer()
    sec, nanosec = divmod(int(result.stamp_ns), 1_000_000_000)
    out.put(struct.pack("<iI", sec, nanosec))
    out.string(frame_id)
    threshold = float(result.threshold)
    _check_f32("threshold", threshold)
    out.align(4)
    out.put(struct.pack("<f", threshold))
    rows = list(importance_rows(result, objects))
    out.put(struct.pack("<I", len(rows)))
    for ident, cls, pose, size, imp, important, removal, pert, cause, ttc, unseen in rows:
        out.string(ident)
        out.put(struct.pack("<B", cls))
        out.align(8)
        for name, value in (("importance", imp), ("removal_score", removal),
                            ("perturbation_score", pert), ("time_to_conflict", ttc),
                            ("unseen_s", unseen)):  # fmt: skip
            _check_f32(name, value)
        out.put(_OBJECT.pack(*pose, *size, imp, important, removal, pert, cause, ttc, unseen))
    return _HEADER + b"".join(out.parts)
