"""The road relation: how an object stands to the ego's route, as a driver reads it.

From inputs the estimator already has (the route or the ego's heading path, object boxes
and velocities, all in the ego frame), each object is one of:

- ``AHEAD``: on the route ahead of the ego, in any lane (centre within
  ``on_route_lateral`` of the route line), not driving against it;
- ``ONCOMING``: ahead, within ``oncoming_lateral``, driving against the route's direction;
- ``ENTERING``: off the route now, its constant-velocity forecast reaches the route ahead
  of the ego within ``entering_horizon`` (joining or crossing it at a junction);
- ``BEHIND``: along the route behind the ego (moving away, or following it);
- ``NONE``: none of these (parked off the route, a parallel street, a side road it does
  not enter).

The relation gives vehicles without a counterfactual conflict a score of their own
(``weight * exp(-route distance / range)``, times ``exp(-t / time_scale)`` for the time
``t`` an entering object needs to reach the route), and scales the interaction score of
unrelated vehicles (``BEHIND`` / ``NONE``) by ``unrelated_scale``: closeness to an object
the ego's route never meets is no reason to watch it. See
:class:`~importance_node.core.config.RoadConfig`.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from importance_node.core.batch import IntArray, ScoringInput
from importance_node.core.config import RoadConfig
from importance_node.core.geometry import resample_polyline
from importance_node.core.types import BoxIndex, Cause, FloatArray

LINE_STEP = 1.0  # [m] spacing of the route line the objects are projected on
FORECAST_STEP = 0.25  # [s] step of the entering forecast


class Relation(IntEnum):
    NONE = 0
    AHEAD = 1
    ONCOMING = 2
    ENTERING = 3
    BEHIND = 4


# relation -> the cause an object scored by it is published with
RELATION_CAUSE = {
    Relation.AHEAD: Cause.ROUTE_AHEAD,
    Relation.ONCOMING: Cause.ROUTE_ONCOMING,
    Relation.ENTERING: Cause.ROUTE_ENTERING,
}


@dataclass(frozen=True)
class RoadRelation:
    """Per-object (M,) relation, its score in [0, 1] and the interaction factor.

    :param route_distance: [m] signed arc length from the ego to the object's projection
        (to the entry point for ``ENTERING``), negative behind.
    :param entering_time: [s] when an ``ENTERING`` object reaches the route (inf for
        the others); ``range`` and ``time_scale`` are ``RoadConfig``'s (for
        :meth:`closeness`).
    """

    relation: IntArray
    score: FloatArray
    interaction_factor: FloatArray
    route_distance: FloatArray
    route_attention: float = 0.0
    queue_range: float = 0.0
    entering_time: FloatArray | None = None
    range: float = 30.0
    time_scale: float = 3.0

    def closeness(self) -> FloatArray:
        """(M,) the relation score without its weights: ``exp(-s / range)`` for ``AHEAD``
        and ``ONCOMING``, ``exp(-s / range - t / time_scale)`` for ``ENTERING``, else 0."""
        s = np.maximum(np.nan_to_num(self.route_distance, nan=0.0), 0.0)
        t = self.entering_time if self.entering_time is not None else np.inf
        related = (self.relation == Relation.AHEAD) | (self.relation == Relation.ONCOMING)
        entering = self.relation == Relation.ENTERING
        decay = np.exp(-s / self.range)
        out = np.where(related, decay, 0.0)
        with np.errstate(over="ignore"):
            return np.asarray(
                np.where(entering, decay * np.exp(-np.asarray(t) / self.time_scale), out)
            )

    def attention(self, attention: FloatArray | float) -> FloatArray:
        """The attention on the perturbation score: for related vehicles lifted towards 1
        by ``route_attention`` (a what-if conflict on the ego's route is not a far one)."""
        related = (self.relation != Relation.NONE) & (self.relation != Relation.BEHIND)
        lifted = attention + self.route_attention * (1.0 - np.asarray(attention))
        return np.asarray(np.where(related, lifted, attention))

    def fade_queue(self, before: FloatArray, after: FloatArray) -> tuple[FloatArray, np.ndarray]:
        """What the queue passed on, faded by ``exp(-route distance / queue_range)`` (0:
        not faded), and which objects still took their importance from it."""
        if self.queue_range <= 0.0:
            return after, np.asarray(after > before)
        fade = np.exp(-np.maximum(np.nan_to_num(self.route_distance, nan=0.0), 0.0)
                      / self.queue_range)  # fmt: skip
        out = np.asarray(before + (after - before) * fade)
        return out, np.asarray(out > before)

    def vehicle_value(self, effect: FloatArray, interaction: FloatArray | None) -> FloatArray:
        """``max(effect, factor * interaction, score)``: a vehicle's importance before the
        queue and the tie-break."""
        value = np.maximum(effect, self.score)
        if interaction is not None:
            value = np.maximum(value, self.interaction_factor * interaction)
        return np.asarray(value)

    def decides(self, i: int, effect: FloatArray, interaction: FloatArray | None) -> bool:
        """Whether object ``i``'s vehicle value is its relation score."""
        inter = 0.0 if interaction is None else self.interaction_factor[i] * interaction[i]
        return bool(self.score[i] > 0.0 and self.score[i] >= max(effect[i], inter))

    def cause(self, i: int) -> Cause:
        return RELATION_CAUSE.get(Relation(int(self.relation[i])), Cause.PROXIMITY)


def _line(route_ego: FloatArray | None, path: FloatArray,
          cfg: RoadConfig) -> tuple[FloatArray, FloatArray]:  # fmt: skip
    """Points every :data:`LINE_STEP` along the route from ``behind_range`` behind the ego
    to ``ahead_range`` ahead, and their signed arc length from the ego's projection; the
    ego's reference path when there is no route (behind it: straight back)."""
    if route_ego is not None and len(route_ego) >= 2:
        keep = np.concatenate([[True], np.any(np.diff(route_ego, axis=0) != 0.0, axis=1)])
        r = route_ego[keep]
        if len(r) >= 2:
            seg = np.diff(r, axis=0)
            seg_len = np.hypot(seg[:, 0], seg[:, 1])
            cum = np.concatenate([[0.0], np.cumsum(seg_len)])
            t = np.clip(-(r[:-1] * seg).sum(1) / (seg * seg).sum(1), 0.0, 1.0)
            foot = r[:-1] + t[:, None] * seg
            i = int(np.argmin(np.hypot(foot[:, 0], foot[:, 1])))
            if float(np.hypot(*foot[i])) <= cfg.max_route_offset:
                s_ego = cum[i] + t[i] * seg_len[i]
                start = max(s_ego - cfg.behind_range, 0.0)
                s = np.arange(start, s_ego + cfg.ahead_range + LINE_STEP, LINE_STEP)
                pts = np.stack([np.interp(s, cum, r[:, 0]), np.interp(s, cum, r[:, 1])], 1)
                beyond = s > cum[-1]
                if beyond.any():  # the route ends: straight on along its last direction
                    pts[beyond] = r[-1] + (s[beyond] - cum[-1])[:, None] * seg[-1] / seg_len[-1]
                return pts, s - s_ego
    ahead = resample_polyline(path, cfg.ahead_range, LINE_STEP) if len(path) >= 2 else path
    # behind the ego the road goes on along its heading (the path starts at the ego)
    back = np.arange(-np.floor(cfg.behind_range / LINE_STEP), 0.0) * LINE_STEP
    pts = np.concatenate([np.stack([back, np.zeros_like(back)], 1), ahead])
    return pts, np.concatenate([back, np.arange(len(ahead), dtype=np.float64) * LINE_STEP])


def _nearest(line: FloatArray, xy: FloatArray) -> tuple[IntArray, FloatArray]:
    """Index of the nearest line point and the distance to it, for (..., 2) points."""
    d = np.hypot(xy[..., None, 0] - line[:, 0], xy[..., None, 1] - line[:, 1])
    idx = np.argmin(d, axis=-1)
    return idx, np.take_along_axis(d, idx[..., None], axis=-1)[..., 0]


def road_relation(
    inputs: ScoringInput, route_ego: FloatArray | None, is_pedestrian: np.ndarray,
    cfg: RoadConfig,
) -> RoadRelation:  # fmt: skip
    """The relation of each of the ``inputs``' objects to the route (pedestrians:
    ``NONE``, score 0, factor 1: they keep their own scoring)."""
    m = len(inputs.boxes)
    line, s_line = _line(route_ego, inputs.path, cfg)
    relation = np.full(m, Relation.NONE, dtype=np.int64)
    score, factor, dist = np.zeros(m), np.ones(m), np.full(m, np.nan)
    if m == 0 or len(line) < 2:
        return RoadRelation(relation, score, factor, dist, cfg.route_attention, cfg.queue_range,
                            np.full(m, np.inf), cfg.range, cfg.time_scale)  # fmt: skip
    xy = inputs.boxes[:, [BoxIndex.X, BoxIndex.Y]]
    idx, lateral = _nearest(line, xy)
    tangent = np.gradient(line, axis=0)
    tangent /= np.maximum(np.hypot(tangent[:, 0], tangent[:, 1]), 1e-9)[:, None]
    vel = np.where(inputs.has_velocity[:, None], inputs.velocities, 0.0)
    along = (vel * tangent[idx]).sum(1)
    moving = np.hypot(vel[:, 0], vel[:, 1]) > cfg.min_speed
    ahead = s_line[idx]
    # an object at the line's end is beyond it, not on it (the line is only a window)
    inside = (idx > 0) | (s_line[0] >= 0.0)
    inside &= idx < len(line) - 1
    against = moving & (along < -cfg.min_speed)
    on = inside & (ahead > 0.0) & (lateral <= cfg.on_route_lateral) & ~against
    oncoming = inside & (ahead > 0.0) & (lateral <= cfg.oncoming_lateral) & against
    behind = inside & (ahead <= 0.0) & (lateral <= cfg.oncoming_lateral)
    entering, t_enter, s_enter = _entering(line, s_line, xy, vel, lateral, moving, cfg)
    entering &= ~(on | oncoming)
    relation[behind] = Relation.BEHIND
    relation[entering] = Relation.ENTERING
    relation[oncoming] = Relation.ONCOMING
    relation[on] = Relation.AHEAD
    dist = np.where(entering & ~(on | oncoming), s_enter, ahead)
    decay = np.exp(-np.maximum(dist, 0.0) / cfg.range)
    score = np.select(
        [on, oncoming, entering],
        [cfg.ahead_weight * decay, cfg.oncoming_weight * decay,
         cfg.entering_weight * decay * np.exp(-t_enter / cfg.time_scale)],
        0.0,
    )  # fmt: skip
    unrelated = (relation == Relation.NONE) | (relation == Relation.BEHIND)
    factor = np.where(unrelated, cfg.unrelated_scale, 1.0)
    ped = np.asarray(is_pedestrian, dtype=bool)
    relation[ped], score[ped], factor[ped] = Relation.NONE, 0.0, 1.0
    t_enter = np.where(relation == Relation.ENTERING, t_enter, np.inf)
    return RoadRelation(relation, score, factor, dist, cfg.route_attention, cfg.queue_range,
                        t_enter, cfg.range, cfg.time_scale)  # fmt: skip


def _entering(
    line: FloatArray, s_line: FloatArray, xy: FloatArray, vel: FloatArray,
    lateral: FloatArray, moving: np.ndarray, cfg: RoadConfig,
) -> tuple[np.ndarray, FloatArray, FloatArray]:  # fmt: skip
    """Which objects' straight forecasts reach the route ahead of the ego, when [s] and
    where (arc length [m]); only objects now off it and moving."""
    m = len(xy)
    t_enter, s_enter = np.full(m, np.inf), np.full(m, np.nan)
    candidates = np.flatnonzero(moving & (lateral > cfg.on_route_lateral))
    ahead_line = line[s_line > 0.0]
    if candidates.size == 0 or len(ahead_line) == 0:
        return np.zeros(m, dtype=bool), t_enter, s_enter
    s_ahead = s_line[s_line > 0.0]
    times = np.arange(1, int(cfg.entering_horizon / FORECAST_STEP) + 1) * FORECAST_STEP
    future = xy[candidates, None, :] + vel[candidates, None, :] * times[None, :, None]
    idx, d = _nearest(ahead_line, future)  # (C, T)
    reach = d <= cfg.on_route_lateral
    first = np.argmax(reach, axis=1)
    hit = reach[np.arange(len(candidates)), first]
    rows = candidates[hit]
    t_enter[rows] = times[first[hit]]
    s_enter[rows] = s_ahead[idx[hit, first[hit]]]
    entering = np.zeros(m, dtype=bool)
    entering[rows] = True
    return entering, t_enter, s_enter
