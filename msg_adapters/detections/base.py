"""Shared part of the detection adapters: framed objects, ego transform, registry.

Object lists of perception stacks -> :class:`FramedObjects` -> ego-frame :class:`Objects`.

Each supported message family is one :class:`DetectionAdapter` in a small registry keyed by
the node's ``detections_type`` parameter. An adapter only turns the message into boxes
(centre, full extents, yaw) and velocities **in the message's header frame**; moving them
into the ego frame is shared (:meth:`FramedObjects.to_ego`). A new family (e.g.
``autoware_perception_msgs/TrackedObjects``: UUID ids, twist in the object frame, to be
rotated by the object yaw) is one more converter plus :func:`register_adapter`.

Objects that cannot be converted (bad shape, non-finite pose, duplicate id) are left out and
their reasons returned in ``rejected``, so the node can report them.
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from importance_node.core.types import ObjectClass, Objects
from msg_adapters.frames import RigidTransform, rotation_from_quaternion, yaw_from_rotation

FloatArray = npt.NDArray[np.float64]


class RejectedObjectError(ValueError):
    """One object of a message that cannot be used; the message says why."""


@dataclass(frozen=True)
class FramedObjects:
    """Objects of one message, in its header frame.

    :param frame_id: frame of the boxes and velocities.
    :param stamp_ns: header stamp [ns].
    :param ids: M unique string ids.
    :param classes: (M,) int64 :class:`ObjectClass` values.
    :param boxes: (M, 7) ``[x, y, z, length, width, height, yaw]``, box centre [m, rad].
    :param velocities: (M, 2) ground velocity in ``frame_id`` axes [m/s]; NaN rows = unknown.
    :param rejected: one reason per object left out.
    """

    frame_id: str
    stamp_ns: int
    ids: tuple[str, ...]
    classes: npt.NDArray[np.int64]
    boxes: FloatArray
    velocities: FloatArray
    rejected: tuple[str, ...] = ()

    def to_ego(self, transform: RigidTransform) -> Objects:
        """The objects in the ego frame, given the transform ``frame_id`` -> ego."""
        if not self.ids:
            return Objects.empty()
        boxes = self.boxes.copy()
        boxes[:, :3] = transform.apply(self.boxes[:, :3])
        heading = np.stack(
            [np.cos(self.boxes[:, 6]), np.sin(self.boxes[:, 6]), np.zeros(len(self.ids))], 1
        )
        rotated = heading @ transform.rotation.T
        boxes[:, 6] = np.arctan2(rotated[:, 1], rotated[:, 0])
        v3 = np.column_stack([self.velocities, np.zeros(len(self.ids))])
        velocities = (v3 @ transform.rotation.T)[:, :2]  # NaN rows stay NaN
        return Objects(self.ids, self.classes.copy(), boxes, np.ascontiguousarray(velocities))


# One converted object: id, class, box (7,), velocity (2,).
Converted = tuple[str, ObjectClass, FloatArray, FloatArray]


def assemble(
    frame_id: str, stamp_ns: int, items: list[Converted], rejected: list[str]
) -> FramedObjects:
    seen: set[str] = set()
    kept: list[Converted] = []
    for item in items:
        if item[0] in seen:
            rejected.append(f"object {item[0]}: duplicate id, later copy dropped")
            continue
        seen.add(item[0])
        kept.append(item)
    return FramedObjects(
        frame_id=frame_id,
        stamp_ns=stamp_ns,
        ids=tuple(k[0] for k in kept),
        classes=np.array([int(k[1]) for k in kept], dtype=np.int64),
        boxes=np.array([k[2] for k in kept], dtype=np.float64).reshape(-1, 7),
        velocities=np.array([k[3] for k in kept], dtype=np.float64).reshape(-1, 2),
        rejected=tuple(rejected),
    )


def centre_box(pose: Any, size: tuple[float, float, float], lift: float) -> FloatArray:
    """Box ``[x, y, z, l, w, h, yaw]`` for a pose, lifted by ``lift`` [m] along its up axis."""
    p, q = pose.position, pose.orientation
    rotation = rotation_from_quaternion(q.x, q.y, q.z, q.w)
    up = rotation[:, 2].tolist()
    centre = [float(p.x) + up[0] * lift, float(p.y) + up[1] * lift, float(p.z) + up[2] * lift]
    box = np.array([*centre, *size, yaw_from_rotation(rotation)], dtype=np.float64)
    if not np.isfinite(box).all():
        raise RejectedObjectError(f"non-finite box {box.tolist()}")
    if min(size) <= 0.0:
        raise RejectedObjectError(f"non-positive size {list(size)}")
    return box


def convert_all(
    objects: Any, convert: Callable[[int, Any], Converted]
) -> tuple[list[Converted], list[str]]:
    items: list[Converted] = []
    rejected: list[str] = []
    for index, obj in enumerate(objects):
        try:
            items.append(convert(index, obj))
        except (RejectedObjectError, ValueError) as err:
            rejected.append(f"object #{index}: {err}")
    return items, rejected


@dataclass(frozen=True)
class DetectionAdapter:
    """How one message family becomes :class:`FramedObjects`.

    :param name: value of the ``detections_type`` parameter.
    :param msg_type: full ROS type name, ``pkg/msg/Name``.
    :param convert: message -> :class:`FramedObjects`.
    :param from_cdr: optional CDR bytes -> the same :class:`FramedObjects` as ``convert``
        of the deserialised message, for a node that receives the bytes; usable where the
        installed types have the fields of ``cdr_layout`` (``pkg/Name`` -> field -> type).
    """

    name: str
    msg_type: str
    convert: Callable[[Any], FramedObjects]
    from_cdr: Callable[[bytes], FramedObjects] | None = None
    cdr_layout: Mapping[str, Mapping[str, str]] = field(default_factory=dict)

    def message_class(self) -> type:
        """The rclpy message class (imported on demand).

        :raises ValueError: when the message package is not installed.
        """
        package, _, name = self.msg_type.split("/")
        try:
            cls: type = getattr(importlib.import_module(f"{package}.msg"), name)
        except (ImportError, AttributeError) as err:
            raise ValueError(
                f"detections_type {self.name!r} needs {self.msg_type}, which is not "
                f"installed: {err}"
            ) from err
        return cls


_ADAPTERS: dict[str, DetectionAdapter] = {}


def register_adapter(adapter: DetectionAdapter) -> None:
    """Make ``adapter`` selectable by its name."""
    _ADAPTERS[adapter.name] = adapter


def get_adapter(name: str) -> DetectionAdapter:
    """The adapter for a ``detections_type`` value.

    :raises ValueError: for an unknown name, listing the known ones.
    """
    if name not in _ADAPTERS:
        raise ValueError(f"unknown detections_type {name!r}; supported: {sorted(_ADAPTERS)}")
    return _ADAPTERS[name]


def adapter_names() -> list[str]:
    return sorted(_ADAPTERS)


def is_finite(*values: float) -> bool:
    return all(math.isfinite(float(v)) for v in values)
