"""One scene's SUMO world restarted at its annotation frame, and futures without objects.

Every future is a fresh start of SUMO from the saved state (as the labeller's rollouts
are, :mod:`importance_lab.scenes.ground_truth.rollouts`): the factual one as saved, a
counterfactual with a set of the scene's objects removed at the annotation frame. The
ego keeps being driven by SUMO's car-following and lane-change model, so it reacts to
what is left. Road users farther than the labeller's rollout radius from the ego are
left out of every future alike (they cannot reach the ego within the horizon); road
users that are not objects of the scene (beyond the bag's object radius, or entering
later from the route files) stay in every future: only the scene's objects are ranked.
"""

from __future__ import annotations

import math
from collections.abc import Collection
from dataclasses import dataclass

import libsumo as ts
import numpy as np
import numpy.typing as npt

from importance_lab.scenes import sim
from importance_lab.scenes.ground_truth.annotators import rect_gap
from importance_lab.scenes.ground_truth.rollouts import (
    Rollout,
    Tracked,
    Variant,
    prune_state,
    roll,
)
from importance_lab.scenes.sim import EGO_ID, STEP_S, ActorState, SceneError
from importance_lab.scenes.sumo_state import SavedState, StateError

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Deviation:
    """How far a counterfactual ego future departs from the factual one.

    :param mean_position: / ``max_position``: ego position difference [m], mean and max
        over the horizon. :param mean_speed: mean absolute speed difference [m/s].
    :param min_gap: smallest footprint gap [m] of the counterfactual ego to the factual
        futures of all the scene's objects (the real world still has them).
    """

    mean_position: float
    max_position: float
    mean_speed: float
    min_gap: float

    @staticmethod
    def mean(items: Collection[Deviation]) -> Deviation:
        rows = np.array([[d.mean_position, d.max_position, d.mean_speed, d.min_gap]
                         for d in items], dtype=np.float64)  # fmt: skip
        m = rows.mean(axis=0)
        return Deviation(float(m[0]), float(m[1]), float(m[2]), float(m[3]))


def _boxes(traj: FloatArray, length: float, width: float) -> FloatArray:
    size = np.broadcast_to([length, width], (traj.shape[0], 2))
    return np.concatenate([traj[:, :3], size], axis=1)


class World:
    """The saved state of one scene in the running libsumo (one per process at a time).

    :raises StateError: SUMO refuses the saved files, the restored time differs from the
        annotation frame, or the ego or an object of the scene is not in the state.
    """

    def __init__(self, saved: SavedState, horizon_s: float) -> None:
        self.saved, self.steps = saved, round(horizon_s / STEP_S)
        try:
            sim.start(saved.net, saved.routes, saved.additional, saved.seed, state=saved.state)
        except SceneError as exc:
            raise StateError(f"{saved.scene}: SUMO refused the saved state or its inputs "
                             f"({exc})") from exc  # fmt: skip
        if abs(sim.time_s() - saved.time_s) > 1e-6:
            raise StateError(f"{saved.scene}: the state restores SUMO time {sim.time_s():.3f} "
                             f"s, the annotation frame is at {saved.time_s:.3f} s")  # fmt: skip
        if not sim.ego_present():
            raise StateError(f"{saved.scene}: the saved state has no ego ({EGO_ID!r})")
        present = set(ts.vehicle.getIDList()) | set(ts.person.getIDList())
        absent = [f"{i} ({o.sumo_id})" for i, o in saved.objects.items()
                  if o.sumo_id not in present]  # fmt: skip
        if absent:
            raise StateError(f"{saved.scene}: object(s) {', '.join(absent)} of the annotation "
                             "frame are not in the saved state")  # fmt: skip
        self.objects: dict[str, ActorState] = {
            i: sim.actor_state(o.sumo_id, o.person) for i, o in saved.objects.items()
        }
        ego = sim.vehicle_state(EGO_ID)
        self.ego_size = ego.length, ego.width
        keep = {o.sumo_id for o in saved.objects.values()}
        self.state = prune_state(saved.state, keep)
        tracked = [Tracked(a) for a in self.objects.values()]
        self.factual = roll(self.state, Variant("factual"), tracked, self.steps)
        self._seen: dict[frozenset[str], Deviation] = {}

    def future(self, removed: Collection[str]) -> Rollout:
        """The future with the scene's objects ``removed`` (bag ids) taken out."""
        unknown = sorted(set(removed) - set(self.objects))
        if unknown:
            raise StateError(f"{self.saved.scene}: unknown object id(s) {', '.join(unknown)}")
        changes = [Variant("remove", self.objects[i].sumo_id, self.objects[i].is_person)
                   for i in sorted(removed, key=id_order)]  # fmt: skip
        return roll(self.state, Variant("factual"), [], self.steps, also=changes)

    def deviation(self, removed: Collection[str]) -> Deviation:
        """:class:`Deviation` of the future without ``removed`` (each set run once)."""
        key = frozenset(removed)
        if key not in self._seen:
            self._seen[key] = self.compare(self.future(key))
        return self._seen[key]

    def compare(self, cf: Rollout) -> Deviation:
        """``cf``'s ego against the factual ego and the factual objects."""
        f, c = self.factual.ego, cf.ego
        ok = np.isfinite(f[:, 0]) & np.isfinite(c[:, 0])
        if not ok.any():
            raise StateError(f"{self.saved.scene}: the ego left the simulation at once")
        pos = np.hypot(c[ok, 0] - f[ok, 0], c[ok, 1] - f[ok, 1])
        speed = np.abs(c[ok, 3] - f[ok, 3])
        ego = _boxes(c, *self.ego_size)
        gap = math.inf
        for a in self.objects.values():
            g = rect_gap(ego, _boxes(self.factual.objects[a.sumo_id], a.length, a.width))
            if np.isfinite(g).any():
                gap = min(gap, float(np.nanmin(g)))
        return Deviation(float(pos.mean()), float(pos.max()), float(speed.mean()), gap)

    @staticmethod
    def close() -> None:
        sim.close()


def id_order(object_id: str) -> tuple[int, str]:
    """Bag ids are numbers; order them as numbers, any other text after them."""
    return (int(object_id), "") if object_id.isdigit() else (2**63, object_id)
