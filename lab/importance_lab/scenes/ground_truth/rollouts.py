"""Ground truth from the simulator: factual and counterfactual futures of one frame.

At the annotation frame the SUMO state is saved; every rollout restores it, applies one
change and steps the true simulation forward (the ego keeps being driven by SUMO's IDM
driver, so it reacts to the change). Every counterfactual is compared against a factual
rollout restored from the same state, never against the original run.

Changes (``Variant.name``):

* per vehicle or cyclist: ``remove``, ``brake`` (hard stop at 8 m/s^2), ``speed_up``
  (target 1.25 v + 1.5 m/s, ignoring its leader and lights), ``lane_left`` /
  ``lane_right`` (forced change to an adjacent lane it may use);
* per pedestrian: ``remove`` and ``step_out`` (it walks 2.5 m at 1.4 m/s straight toward
  the nearest point of the ego's factual path; the ego is not told, as with a pedestrian
  who steps off the kerb unexpectedly; computed from the factual rollout);
* ego: ``ego_brake``, ``ego_speed_up``, ``ego_lane_left``, ``ego_lane_right``.

This module must not import the estimator, planner or scoring packages.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import libsumo as ts
import numpy as np
import numpy.typing as npt

from importance_lab.scenes import sim
from importance_lab.scenes.sim import EGO_ID, STEP_S, ActorState, SceneError

FloatArray = npt.NDArray[np.float64]
HARD_DECEL = 8.0  # [m/s^2]
STEP_OUT_DISTANCE = 2.5  # [m]
STEP_OUT_SPEED = 1.4  # [m/s]
VEHICLE_VARIANTS = ("remove", "brake", "speed_up", "lane_left", "lane_right")
PERSON_VARIANTS = ("remove", "step_out")
EGO_VARIANTS = ("ego_brake", "ego_speed_up", "ego_lane_left", "ego_lane_right")
# Road users farther than this from the ego are left out of every rollout: within a 6 s
# horizon they cannot reach the labelled objects (50 m) or the ego, and the cost of a
# simulation step grows with the road users on the whole network (a large city network
# otherwise costs several times a small grid per scene).
ROLLOUT_RADIUS_M = 200.0


@dataclass(frozen=True)
class Variant:
    """One counterfactual: ``name`` applied to ``target`` (a SUMO id; None for the ego)."""

    name: str
    target: str | None = None
    person: bool = False


@dataclass
class Rollout:
    """A future of ``T`` steps after the annotation frame (step k at ``(k + 1) * dt``).

    :param ego: (T, 4) ego ``x, y, yaw, speed`` (box centre, world frame); NaN rows once
        the ego has left the simulation.
    :param objects: SUMO id -> (T, 4) the same for each tracked object; NaN while absent.
    """

    variant: Variant
    ego: FloatArray
    objects: dict[str, FloatArray]
    baseline: Rollout | None = None  # the factual rollout this one is compared against


@dataclass(frozen=True)
class Tracked:
    """An object at the annotation frame whose future is followed."""

    state: ActorState

    @property
    def sumo_id(self) -> str:
        return self.state.sumo_id


def _fast_row(sid: str, is_person: bool, length: float) -> list[float]:
    """``x, y, yaw, speed`` of the box centre with three TraCI reads (what
    :func:`sim.actor_state` gives, without the values a rollout does not need)."""
    domain = ts.person if is_person else ts.vehicle
    x, y = domain.getPosition(sid)
    yaw = sim.sumo_yaw(domain.getAngle(sid))
    return [x - 0.5 * length * math.cos(yaw), y - 0.5 * length * math.sin(yaw), yaw,
            domain.getSpeed(sid)]  # fmt: skip


def roll(
    state_file: Path,
    variant: Variant,
    tracked: Sequence[Tracked],
    steps: int,
    also: Sequence[Variant] = (),
) -> Rollout:
    """Restore ``state_file``, apply ``variant`` (and the changes ``also``, e.g. several
    removals) and step ``steps`` times."""
    sim.restore(state_file)
    for v in (variant, *also):
        if v.name != "factual":
            _apply(v)
    ego = np.full((steps, 4), np.nan)
    ego_length = ts.vehicle.getLength(EGO_ID) if EGO_ID in ts.vehicle.getIDList() else 0.0
    objs = {t.sumo_id: np.full((steps, 4), np.nan) for t in tracked}
    persons = set(ts.person.getIDList())
    vehicles = set(ts.vehicle.getIDList())
    for k in range(steps):
        sim.step()
        if k == 0:
            persons = set(ts.person.getIDList())
            vehicles = set(ts.vehicle.getIDList())
        for t in tracked:
            sid = t.sumo_id
            present = sid in persons if t.state.is_person else sid in vehicles
            # an id may have left the simulation since the id sets were refreshed
            if present:
                with contextlib.suppress(ts.TraCIException):
                    objs[sid][k] = _fast_row(sid, t.state.is_person, t.state.length)
        if EGO_ID in vehicles:
            with contextlib.suppress(ts.TraCIException):
                ego[k] = _fast_row(EGO_ID, False, ego_length)
        if k % 20 == 19:  # arrivals are rare; refresh the id sets once a second
            persons = set(ts.person.getIDList())
            vehicles = set(ts.vehicle.getIDList())
    return Rollout(variant, ego, objs)


def _apply(variant: Variant) -> None:
    vid = EGO_ID if variant.target is None else variant.target
    name = variant.name.removeprefix("ego_")
    if name == "remove":
        if variant.person:
            ts.person.remove(vid)
        else:
            ts.vehicle.remove(vid)
    elif name == "brake":
        ts.vehicle.setDecel(vid, HARD_DECEL)
        ts.vehicle.setSpeed(vid, 0.0)
    elif name == "speed_up":
        ts.vehicle.setSpeedMode(vid, 6)  # keep accel/decel limits, ignore leader and lights
        ts.vehicle.setSpeed(vid, 1.25 * ts.vehicle.getSpeed(vid) + 1.5)
    elif name in ("lane_left", "lane_right"):
        target = adjacent_lane(vid, +1 if name == "lane_left" else -1)
        if target is None:
            raise ValueError(f"{vid} has no usable lane for {name}")
        ts.vehicle.setLaneChangeMode(vid, 0)
        ts.vehicle.changeLane(vid, target, 10.0)
    else:
        raise ValueError(f"unknown counterfactual {variant.name}")


def adjacent_lane(vid: str, side: int) -> int | None:
    """Index of the lane left (+1) or right (-1) of the vehicle that its class may use."""
    lane = ts.vehicle.getLaneID(vid)
    if not lane or lane.startswith(":"):
        return None
    edge = ts.vehicle.getRoadID(vid)
    target = ts.vehicle.getLaneIndex(vid) + side
    if not 0 <= target < ts.edge.getLaneNumber(edge):
        return None
    vclass = ts.vehicle.getVehicleClass(vid)
    allowed = ts.lane.getAllowed(f"{edge}_{target}")
    disallowed = ts.lane.getDisallowed(f"{edge}_{target}")
    if vclass in disallowed or (allowed and vclass not in allowed):
        return None
    return int(target)


def variants_for(obj: ActorState) -> list[Variant]:
    """The counterfactuals that apply to one object at the saved state."""
    if obj.is_person:
        return [Variant(n, obj.sumo_id, person=True) for n in PERSON_VARIANTS]
    out = [Variant(n, obj.sumo_id) for n in VEHICLE_VARIANTS[:3]]
    for name, side in (("lane_left", 1), ("lane_right", -1)):
        if adjacent_lane(obj.sumo_id, side) is not None:
            out.append(Variant(name, obj.sumo_id))
    return out


def ego_variants() -> list[Variant]:
    out = [Variant("ego_brake"), Variant("ego_speed_up")]
    for name, side in (("ego_lane_left", 1), ("ego_lane_right", -1)):
        if adjacent_lane(EGO_ID, side) is not None:
            out.append(Variant(name))
    return out


def step_out(factual: Rollout, person: ActorState) -> Rollout | None:
    """The ``step_out`` future of a pedestrian, from the factual rollout.

    :returns: None when the ego's factual path passes farther than 12 m from it.
    """
    path = factual.ego[:, :2][np.all(np.isfinite(factual.ego[:, :2]), axis=1)]
    if path.shape[0] == 0:
        return None
    p0 = np.array([person.x, person.y])
    d = np.linalg.norm(path - p0, axis=1)
    j = int(np.argmin(d))
    if d[j] > 12.0 or d[j] < 1e-6:
        return None
    u = (path[j] - p0) / d[j]
    steps = factual.ego.shape[0]
    s = np.minimum(STEP_OUT_SPEED * STEP_S * np.arange(1, steps + 1), STEP_OUT_DISTANCE)
    traj = np.empty((steps, 4))
    traj[:, :2] = p0 + s[:, None] * u
    traj[:, 2] = math.atan2(u[1], u[0])
    traj[:, 3] = np.where(s < STEP_OUT_DISTANCE, STEP_OUT_SPEED, 0.0)
    return Rollout(Variant("step_out", person.sumo_id, True), factual.ego, {person.sumo_id: traj})


def all_rollouts(
    state_file: Path,
    tracked: Sequence[Tracked],
    cf_ids: set[str],
    steps: int,
) -> tuple[Rollout, list[Rollout], float]:
    """The factual rollout and every counterfactual one for the saved state.

    Every rollout is a fresh start of SUMO from the state file (:func:`sim.restore`); a
    second factual rollout at the end checks that restorations agree.

    :param tracked: objects whose futures are followed in every rollout.
    :param cf_ids: ids of the objects that get their own counterfactuals.
    :returns: ``(factual, counterfactuals, mismatch)``: the factual rollout, the
        counterfactuals (each with ``baseline`` = the factual), and the largest position
        difference [m] between the two factual rollouts (0 when restorations agree).
    """
    sim.restore(state_file)
    plans: list[Variant] = ego_variants()
    for t in tracked:
        if t.sumo_id in cf_ids:
            plans += [v for v in variants_for(t.state) if v.name != "step_out"]
    state_file = prune_state(state_file, {t.sumo_id for t in tracked})
    factual = roll(state_file, Variant("factual"), tracked, steps)
    out = []
    for v in plans:
        try:
            r = roll(state_file, v, tracked, steps)
        except (ts.TraCIException, ValueError) as exc:
            raise SceneError(f"counterfactual {v.name} of {v.target or 'the ego'}: {exc}") from exc
        r.baseline = factual
        out.append(r)
    for t in tracked:
        if t.sumo_id in cf_ids and t.state.is_person:
            step = step_out(factual, t.state)
            if step is not None:
                step.baseline = factual
                out.append(step)
    check = roll(state_file, Variant("factual"), tracked, steps)
    return factual, out, rollout_difference(factual, check)


def prune_state(state_file: Path, keep: set[str], radius: float = ROLLOUT_RADIUS_M) -> Path:
    """The restored simulation with every road user (except the ego and ``keep``) farther
    than ``radius`` from the ego removed, saved beside ``state_file``; every rollout starts
    from it (all the same, so counterfactuals still compare like with like)."""
    if EGO_ID not in ts.vehicle.getIDList():
        return state_file
    ex, ey = ts.vehicle.getPosition(EGO_ID)
    for domain in (ts.vehicle, ts.person):
        for sid in domain.getIDList():
            if sid == EGO_ID or sid in keep:
                continue
            x, y = domain.getPosition(sid)
            if math.hypot(x - ex, y - ey) > radius:
                domain.remove(sid)
    out = state_file.with_name(state_file.stem + ".near.xml")
    sim.save_state(out)
    return out


def rollout_difference(a: Rollout, b: Rollout) -> float:
    """Largest position difference [m] between two rollouts (inf if presence differs)."""
    worst = 0.0
    for x, y in [(a.ego, b.ego)] + [(a.objects[k], b.objects[k]) for k in a.objects]:
        if not np.array_equal(np.isnan(x[:, 0]), np.isnan(y[:, 0])):
            return math.inf
        ok = ~np.isnan(x[:, 0])
        if ok.any():
            worst = max(worst, float(np.max(np.abs(x[ok, :2] - y[ok, :2]))))
    return worst
