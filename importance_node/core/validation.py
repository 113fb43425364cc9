"""Input checks of one tick: reject what cannot be scored, skip what one object spoils.

Tick-level problems (wrong shapes, a non-finite ego state or route) raise
:class:`InvalidInputError`; non-finite LiDAR rows are dropped and reported; an object
with a bad box, an implausible size or position, or a duplicated id is skipped with a
reason in its score, so the rest of the tick is still scored.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np

from importance_node.core.config import InputConfig
from importance_node.core.geometry import world_to_ego
from importance_node.core.types import FloatArray, InvalidInputError, ObjectClass, TickInput


@dataclass(frozen=True)
class CleanTick:
    """A checked tick: finite float64 arrays and per-object skip reasons."""

    points: FloatArray
    route_ego: FloatArray | None
    classes: list[ObjectClass]
    boxes: FloatArray
    velocities: FloatArray
    skipped: list[str | None]
    diagnostics: list[str]


def _check_array(name: str, value: object, ndim: int, cols: tuple[int, ...] | None) -> None:
    if not isinstance(value, np.ndarray):
        raise InvalidInputError(f"{name} must be a numpy array, got {type(value).__name__}")
    if value.ndim != ndim or (cols is not None and value.shape[-1] not in cols):
        raise InvalidInputError(f"{name} has shape {value.shape}, expected {ndim}-D {cols}")
    if not np.issubdtype(value.dtype, np.number):
        raise InvalidInputError(f"{name} has non-numeric dtype {value.dtype}")


def _check_ego(tick: TickInput) -> None:
    if not isinstance(tick.stamp_ns, int | np.integer):
        raise InvalidInputError(f"stamp_ns must be an int, got {type(tick.stamp_ns).__name__}")
    _check_array("ego.pose", tick.ego.pose, 1, (3,))
    if not np.all(np.isfinite(tick.ego.pose)):
        raise InvalidInputError(f"ego.pose is not finite: {tick.ego.pose}")
    for name in ("speed", "yaw_rate", "z"):
        if not np.isfinite(getattr(tick.ego, name)):
            raise InvalidInputError(f"ego.{name} is not finite: {getattr(tick.ego, name)}")


def _clean_points(tick: TickInput, diagnostics: list[str]) -> FloatArray:
    _check_array("points", tick.points, 2, (3, 4))
    pts = np.asarray(tick.points[:, :3], dtype=np.float64)
    if np.isfinite(pts.sum()):  # fast path: one reduction instead of a row mask
        return np.ascontiguousarray(pts)
    finite = np.isfinite(pts).all(axis=1)
    if not finite.all():
        diagnostics.append(f"dropped {int((~finite).sum())} non-finite LiDAR points")
        pts = pts[finite]
    return np.ascontiguousarray(pts)


def _clean_route(tick: TickInput, diagnostics: list[str]) -> FloatArray | None:
    if tick.route is None:
        return None
    _check_array("route", tick.route, 2, (2,))
    if not np.all(np.isfinite(tick.route)):
        raise InvalidInputError("route contains non-finite coordinates")
    if len(tick.route) < 2:
        diagnostics.append("route has fewer than 2 points: following the heading")
        return None
    return world_to_ego(np.asarray(tick.route, dtype=np.float64), tick.ego.pose)


def _check_objects(tick: TickInput) -> None:
    obj = tick.objects
    n = len(obj.ids)
    _check_array("objects.boxes", obj.boxes, 2, (7,))
    _check_array("objects.velocities", obj.velocities, 2, (2,))
    _check_array("objects.classes", obj.classes, 1, None)
    for name, arr in (
        ("boxes", obj.boxes),
        ("velocities", obj.velocities),
        ("classes", obj.classes),
    ):
        if len(arr) != n:
            raise InvalidInputError(f"objects.{name} has {len(arr)} rows for {n} ids")


def _box_reasons(boxes: FloatArray, ids: tuple[str, ...], cfg: InputConfig) -> list[str | None]:
    """Per object, why it cannot be scored (None if it can); vectorised checks."""
    counts = Counter(ids)
    with np.errstate(invalid="ignore"):
        size = boxes[:, 3:6]
        finite = np.asarray(np.isfinite(boxes).all(axis=1), dtype=bool)
        non_positive = np.asarray((size <= 0.0).any(axis=1), dtype=bool)
        too_big = np.asarray((size > cfg.max_box_size).any(axis=1), dtype=bool)
        too_far = np.asarray(np.hypot(boxes[:, 0], boxes[:, 1]) > cfg.max_range, dtype=bool)
    reasons: list[str | None] = []
    for i, oid in enumerate(ids):
        if not isinstance(oid, str) or not oid:
            reasons.append("empty or non-string id")
        elif counts[oid] > 1:
            reasons.append(f"duplicate id {oid!r} in this tick")
        elif not finite[i]:
            reasons.append("box is not finite")
        elif non_positive[i]:
            reasons.append(f"box has a non-positive size {size[i].tolist()}")
        elif too_big[i]:
            reasons.append(f"box size {size[i].tolist()} exceeds input.max_box_size")
        elif too_far[i]:
            reasons.append(f"box centre beyond input.max_range ({cfg.max_range} m)")
        else:
            reasons.append(None)
    return reasons


def clean_tick(tick: TickInput, cfg: InputConfig) -> CleanTick:
    """Check ``tick``; raise :class:`InvalidInputError` on tick-level problems."""
    diagnostics: list[str] = []
    _check_ego(tick)
    points = _clean_points(tick, diagnostics)
    route = _clean_route(tick, diagnostics)
    _check_objects(tick)
    obj = tick.objects
    boxes = np.asarray(obj.boxes, dtype=np.float64)
    vel = np.array(obj.velocities, dtype=np.float64)
    skipped = _box_reasons(boxes, obj.ids, cfg)
    bad_vel = ~np.isnan(vel).any(1) & (
        ~np.isfinite(vel).all(1) | (np.hypot(vel[:, 0], vel[:, 1]) > cfg.max_speed)
    )
    if bad_vel.any():
        diagnostics.append(f"{int(bad_vel.sum())} implausible velocities treated as unknown")
        vel[bad_vel] = np.nan
    vel[np.isnan(vel).any(1)] = np.nan
    known = {int(c) for c in ObjectClass}
    classes = []
    for value in obj.classes.tolist():
        if value in known:
            classes.append(ObjectClass(value))
        else:
            diagnostics.append(f"unknown object class {value}: treated as UNKNOWN")
            classes.append(ObjectClass.UNKNOWN)
    n_skip = sum(r is not None for r in skipped)
    if n_skip:
        diagnostics.append(f"skipped {n_skip} objects (see their skipped reason)")
    return CleanTick(points, route, classes, boxes, vel, skipped, diagnostics)
