"""Track coasting: objects that left the object list for a moment, predicted.

A detector misses an object now and then, usually for a few frames in a row. A tracking
front-end keeps such a track for a short while and predicts it instead of forgetting it
at once; :class:`CoastedTracks` does that for the estimator (``tracking.coast_s``,
:class:`~importance_node.core.config.TrackingConfig`). It keeps, per id, the last state
the estimator scored (box, class and the velocity it used, in the world frame) and, for
an id missing from a later tick, predicts its box at that velocity with the heading kept
(constant velocity; no velocity known: it stays where it was). An id that comes back is
observed again and replaces its prediction; a track not seen for more than ``coast_s``
is dropped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from importance_node.core.config import TrackingConfig
from importance_node.core.geometry import ego_to_world, rotate_to_ego, world_to_ego
from importance_node.core.types import (
    XY,
    BoxIndex,
    EgoState,
    FloatArray,
    ImportanceResult,
    ObjectClass,
    Objects,
    PoseIndex,
    TickInput,
)
from importance_node.core.validation import CleanTick


@dataclass(frozen=True)
class Coasted:
    """The tracks coasted at one tick.

    :param objects: their predicted boxes (ego frame) and velocities (ego axes, NaN rows
        where none was known), as rows to score beside the tick's own objects.
    :param unseen_s: (C,) seconds since each was last in the object list (> 0).
    """

    objects: Objects
    unseen_s: FloatArray

    @staticmethod
    def empty() -> Coasted:
        return Coasted(Objects.empty(), np.zeros(0))


# A track's last scored state: stamp, class and, world frame, [x, y, z, length, width,
# height, yaw, vx, vy] (Python floats: this is touched per object and tick).
_Row = tuple[int, int, list[float]]


class CoastedTracks:
    """The last scored state of every id and the predictions of those gone missing."""

    def __init__(self, cfg: TrackingConfig) -> None:
        self.cfg = cfg
        self._last: dict[str, _Row] = {}

    def reset(self) -> None:
        self._last.clear()

    def __len__(self) -> int:
        return len(self._last)

    def observe(
        self, stamp_ns: int, ids: list[str], classes: list[int], boxes: FloatArray,
        velocities: FloatArray, ego: EgoState,
    ) -> None:  # fmt: skip
        """Remember the scored objects of a tick: ego-frame ``boxes`` (M, 7) and the
        ego-axis ``velocities`` (M, 2) the estimator used (NaN rows: unknown)."""
        if self.cfg.coast_s <= 0.0 or not ids:
            return
        yaw = float(ego.pose[PoseIndex.YAW])
        world = boxes.copy()
        world[:, XY] = ego_to_world(boxes[:, XY], ego.pose)
        world[:, BoxIndex.Z] += ego.z
        world[:, BoxIndex.YAW] += yaw
        vel = rotate_to_ego(velocities, -yaw)  # ego axes -> world axes
        rows = np.concatenate([world, vel], axis=1).tolist()
        for oid, cls, row in zip(ids, classes, rows, strict=True):
            self._last[oid] = (stamp_ns, cls, row)

    def predict(
        self, stamp_ns: int, present: set[str], ego: EgoState, max_range: float
    ) -> Coasted:
        """The tracks missing from a tick at ``stamp_ns`` (ids not in ``present``), last
        seen at most ``coast_s`` before it and predicted within ``max_range`` of the ego;
        tracks older than that are dropped."""
        limit_ns = round(self.cfg.coast_s * 1e9)
        ids: list[str] = []
        rows: list[list[float]] = []
        unseen: list[float] = []
        classes: list[int] = []
        for oid in [k for k in self._last if k not in present]:
            t, cls, row = self._last[oid]
            age_ns = stamp_ns - t
            if age_ns > limit_ns or age_ns <= 0:
                del self._last[oid]
                continue
            dt = age_ns * 1e-9
            x, y, vx, vy = row[0], row[1], row[7], row[8]
            moves = math.isfinite(vx) and math.isfinite(vy)
            ids.append(oid)
            classes.append(cls)
            rows.append([x + vx * dt, y + vy * dt, *row[2:]] if moves else row)
            unseen.append(dt)
        if not ids:
            return Coasted.empty()
        return self._in_ego_frame(ids, classes, np.array(rows), np.array(unseen), ego, max_range)

    @staticmethod
    def _in_ego_frame(
        ids: list[str], classes: list[int], world: FloatArray, unseen: FloatArray,
        ego: EgoState, max_range: float,
    ) -> Coasted:  # fmt: skip
        yaw = float(ego.pose[PoseIndex.YAW])
        boxes = world[:, :7].copy()
        boxes[:, XY] = world_to_ego(world[:, XY], ego.pose)
        boxes[:, BoxIndex.Z] -= ego.z
        boxes[:, BoxIndex.YAW] = (world[:, BoxIndex.YAW] - yaw + math.pi) % (2 * math.pi) - math.pi
        vel = rotate_to_ego(world[:, 7:9], yaw)
        # A prediction that left the input range ends its track (as a real one would be
        # skipped there): it is not an input the estimator could refuse.
        keep = np.hypot(boxes[:, BoxIndex.X], boxes[:, BoxIndex.Y]) <= max_range
        objects = Objects(
            ids=tuple(i for i, k in zip(ids, keep, strict=True) if k),
            classes=np.array(classes, dtype=np.int64)[keep],
            boxes=boxes[keep],
            velocities=vel[keep],
        )
        return Coasted(objects, unseen[keep])


def with_coasted(
    tick: TickInput, clean: CleanTick, coasted: Coasted
) -> tuple[TickInput, CleanTick]:
    """``tick`` and its checked form with the coasted tracks appended as objects.

    Their rows need no second check: they are predictions of objects that passed it, and
    :meth:`CoastedTracks.predict` keeps them within the input range.
    """
    extra = coasted.objects
    if not len(extra):
        return tick, clean
    obj = tick.objects
    objects = Objects(
        ids=obj.ids + extra.ids,
        classes=np.concatenate([obj.classes, extra.classes]),
        boxes=np.concatenate([obj.boxes, extra.boxes]),
        velocities=np.concatenate([obj.velocities, extra.velocities]),
    )
    checked = replace(
        clean,
        classes=clean.classes + [ObjectClass(int(c)) for c in extra.classes],
        boxes=np.concatenate([clean.boxes, extra.boxes]),
        velocities=np.concatenate([clean.velocities, extra.velocities]),
        skipped=clean.skipped + [None] * len(extra),
    )
    return replace(tick, objects=objects), checked


def scored_boxes(objects: Objects, result: ImportanceResult) -> dict[str, FloatArray]:
    """The ego-frame box of every object ``result`` scored, by id: the input's own and
    the coasted tracks' predicted ones."""
    boxes = dict(zip(objects.ids, objects.boxes, strict=True))
    boxes.update(zip(result.coasted.ids, result.coasted.boxes, strict=True))
    return boxes
