"""Virtual annotators: turn factual and counterfactual futures into mark counts.

An annotator marks an object when, within the annotator's horizon,

* **the ego's driving changes**: in one of the object's own counterfactuals (removed,
  braking hard, speeding up, changing lanes, stepping out), the ego's position differs
  from the factual rollout by more than ``path_tol_m`` or its speed by more than
  ``speed_tol_mps`` at some step; or
* **it comes into conflict with the ego**: in the factual rollout, in one of the ego's
  counterfactuals (hard brake, speed-up, lane changes) or in one of the object's own,
  the gap between the two footprints drops below ``gap_m``, or the constant-velocity
  time to collision drops below ``ttc_s``.

Different annotators have different horizons, margins and tolerances, like people who
look further ahead or keep more distance; the mark count per object then feeds the
paper's protocol unchanged (:mod:`importance_lab.label_rule`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from importance_lab.footprint import corners
from importance_lab.scenes.ground_truth.rollouts import Rollout
from importance_lab.scenes.sim import STEP_S

FloatArray = npt.NDArray[np.float64]
TTC_MAX_S = 3.0
TTC_STEP_S = 0.1
TTC_SAMPLE_EVERY = 5  # evaluate the TTC every 5 rollout steps (0.25 s)


@dataclass(frozen=True)
class Annotator:
    """One virtual annotator's thresholds (horizon [s], gap [m], TTC [s], tolerances)."""

    name: str
    horizon_s: float
    gap_m: float
    ttc_s: float
    path_tol_m: float
    speed_tol_mps: float


DEFAULT_ANNOTATORS: tuple[Annotator, ...] = (
    Annotator("a1_short_tight", 3.0, 0.5, 1.0, 1.5, 1.5),
    Annotator("a2", 4.0, 0.75, 1.5, 1.0, 1.0),
    Annotator("a3", 5.0, 1.0, 2.0, 0.75, 1.0),
    Annotator("a4_long_cautious", 6.0, 1.25, 2.5, 0.5, 0.75),
    Annotator("a5_wide_margin", 4.0, 1.5, 1.5, 2.0, 2.0),
    Annotator("a6_ttc_watcher", 5.0, 0.5, 3.0, 1.0, 0.5),
    Annotator("a7_far_sighted", 6.0, 2.0, 1.0, 1.5, 1.5),
)


def _overlap(ca: FloatArray, cb: FloatArray) -> npt.NDArray[np.bool_]:
    """Separating-axis test of two convex quads, (..., 4, 2) each."""
    result = np.ones(ca.shape[:-2], dtype=bool)
    for quad in (ca, cb):
        for i in range(2):
            edge = quad[..., i + 1, :] - quad[..., i, :]
            axis = np.stack([-edge[..., 1], edge[..., 0]], axis=-1)[..., None, :]
            pa = np.sum(ca * axis, axis=-1)
            pb = np.sum(cb * axis, axis=-1)
            sep = (pa.max(-1) < pb.min(-1)) | (pb.max(-1) < pa.min(-1))
            result &= ~sep
    return result


def _point_segment(p: FloatArray, a: FloatArray, b: FloatArray) -> FloatArray:
    ab = b - a
    denom = np.maximum(np.sum(ab * ab, axis=-1), 1e-12)
    t = np.clip(np.sum((p - a) * ab, axis=-1) / denom, 0.0, 1.0)
    return np.asarray(np.linalg.norm(a + t[..., None] * ab - p, axis=-1))


def rect_gap(a: FloatArray, b: FloatArray) -> FloatArray:
    """Distance between two footprints (0 when they overlap), for (..., 5) boxes."""
    ca, cb = corners(a), corners(b)
    best = np.full(ca.shape[:-2], np.inf)
    for p_quad, e_quad in ((ca, cb), (cb, ca)):
        for i in range(4):
            a0, a1 = e_quad[..., i, :], e_quad[..., (i + 1) % 4, :]
            for j in range(4):
                best = np.minimum(best, _point_segment(p_quad[..., j, :], a0, a1))
    gap = np.where(_overlap(ca, cb), 0.0, best)
    nan = np.isnan(a).any(-1) | np.isnan(b).any(-1)
    return np.where(nan, np.nan, gap)


def _boxes(traj: FloatArray, length: float, width: float) -> FloatArray:
    size = np.broadcast_to([length, width], (*traj.shape[:-1], 2))
    return np.concatenate([traj[..., :3], size], axis=-1)


def ttc_series(
    ego: FloatArray, obj: FloatArray, ego_size: tuple[float, float], obj_size: tuple[float, float]
) -> FloatArray:
    """Constant-velocity time to collision [s] at every step (inf when none within 3 s).

    Evaluated every :data:`TTC_SAMPLE_EVERY` steps and held in between.
    """
    steps = ego.shape[0]
    k = np.arange(0, steps, TTC_SAMPLE_EVERY)
    tau = np.arange(TTC_STEP_S, TTC_MAX_S + 1e-9, TTC_STEP_S)

    def extrapolate(traj: FloatArray) -> FloatArray:
        t = traj[k]
        vx, vy = t[:, 3] * np.cos(t[:, 2]), t[:, 3] * np.sin(t[:, 2])
        out = np.repeat(t[:, None, :3], tau.size, axis=1)
        out[..., 0] += vx[:, None] * tau
        out[..., 1] += vy[:, None] * tau
        return out

    ea = _boxes(extrapolate(ego), *ego_size)
    ob = _boxes(extrapolate(obj), *obj_size)
    hit = _overlap(corners(ea), corners(ob))
    hit &= ~(np.isnan(ea).any(-1) | np.isnan(ob).any(-1))
    first = np.where(hit.any(axis=1), tau[np.argmax(hit, axis=1)], np.inf)
    return np.repeat(first, TTC_SAMPLE_EVERY)[:steps]


@dataclass(frozen=True)
class Conflict:
    """Per-step footprint gap [m] and TTC [s] of one object in one rollout."""

    gap: FloatArray
    ttc: FloatArray


def conflict(
    rollout: Rollout, sid: str, ego_size: tuple[float, float], obj_size: tuple[float, float]
) -> Conflict:
    obj = rollout.objects[sid]
    gap = rect_gap(_boxes(rollout.ego[:, :3], *ego_size), _boxes(obj[:, :3], *obj_size))
    return Conflict(gap, ttc_series(rollout.ego, obj, ego_size, obj_size))


def ego_deviation(factual: Rollout, other: Rollout) -> tuple[FloatArray, FloatArray]:
    """Per-step ego position [m] and speed [m/s] difference; inf where only one exists."""
    fe, oe = factual.ego, other.ego
    pos = np.linalg.norm(fe[:, :2] - oe[:, :2], axis=1)
    speed = np.abs(fe[:, 3] - oe[:, 3])
    one = np.isnan(fe[:, 0]) != np.isnan(oe[:, 0])
    both = np.isnan(fe[:, 0]) & np.isnan(oe[:, 0])
    pos = np.where(one, np.inf, np.where(both, 0.0, pos))
    speed = np.where(one, np.inf, np.where(both, 0.0, speed))
    return pos, speed


@dataclass
class Evidence:
    """Everything an annotator looks at for one object."""

    conflicts: list[Conflict]
    deviations: list[tuple[FloatArray, FloatArray]]


def gather(
    factual: Rollout,
    counterfactuals: Sequence[Rollout],
    sizes: dict[str, tuple[float, float]],
    ego_size: tuple[float, float],
) -> dict[str, Evidence]:
    """Per tracked object id, the conflicts and ego deviations relevant to it."""
    ev = {sid: Evidence([], []) for sid in factual.objects}
    shared = [factual] + [r for r in counterfactuals if r.variant.target is None]
    for r in shared:
        for sid in ev:
            ev[sid].conflicts.append(conflict(r, sid, ego_size, sizes[sid]))
    for r in counterfactuals:
        target = r.variant.target
        if target is None or target not in ev:
            continue
        sid = target
        ev[sid].deviations.append(ego_deviation(r.baseline or factual, r))
        if r.variant.name != "remove":
            ev[sid].conflicts.append(conflict(r, sid, ego_size, sizes[sid]))
    return ev


def marks(annotator: Annotator, evidence: Evidence) -> bool:
    """Whether the annotator marks the object."""
    n = max(1, round(annotator.horizon_s / STEP_S))
    for pos, speed in evidence.deviations:
        if np.any(pos[:n] > annotator.path_tol_m) or np.any(speed[:n] > annotator.speed_tol_mps):
            return True
    for c in evidence.conflicts:
        gap = c.gap[:n]
        if np.any(gap[np.isfinite(gap)] < annotator.gap_m) or np.any(c.ttc[:n] < annotator.ttc_s):
            return True
    return False


def mark_counts(evidence: dict[str, Evidence], annotators: Sequence[Annotator]) -> dict[str, int]:
    """Object id -> number of annotators who marked it."""
    return {sid: sum(marks(a, ev) for a in annotators) for sid, ev in evidence.items()}
