"""The estimator entry point: one call per LiDAR tick, ROS-free.

Stages of :meth:`ImportanceEstimator.step` (names as in ``timings_ms``):

1. ``validate``: check the input (:mod:`importance_node.core.validation`);
2. ``history``: update object histories by id, derive velocities and headings;
3. ``path``: the ego's reference path (route if usable, else heading and yaw rate);
4. ``score``: all counterfactuals at once (removal planner batch, perturbation
   conflict tensor; :func:`importance_node.scoring.batched.score_batched`);
5. ``combine``: normalise, combine, threshold, build the result.

No clock is read unless a ``timer`` callable is injected, and no global random state is
used, so the same inputs give the same result.

Conventions (see also :mod:`importance_node.core.config`):

* plan waypoint k (0-based) is at ``(k + 1) * planner.dt``; every object and ego variant
  is sampled at the same times, and ``time_to_conflict = (conflict_index + 1) * dt``;
* a conflict is a closest approach (argmin over k, the authors' choice) of box centres
  under ``perturbation.static_distance`` / ``moving_distance``; the perturbation score is
  ``-index`` of the earliest one over all (object variant x ego variant) pairs;
* the cause names the earliest *single* perturbation (object variant against the plan,
  or ego variant against the forecast), see ``ObjectScore.object_variant`` /
  ``ego_variant`` for the pair that set the index;
* ``distance`` is from the ego origin to the box centre (2D); pedestrians and cyclists
  (``pedestrian.classes``, as in the authors' code) score ``clip(1 - d / range, 0, 1)``;
* objects with no velocity from the source get one from their history (2+ sightings);
  until then they get no perturbation score (NaN raw), as the authors skip them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import torch

from importance_node.core.batch import BoolArray, RawScores, ScoringInput
from importance_node.core.coasting import Coasted, CoastedTracks, with_coasted
from importance_node.core.config import EstimatorConfig
from importance_node.core.geometry import ego_to_world, heading_path, rotate_to_ego, route_path
from importance_node.core.history import ObjectHistories
from importance_node.core.types import (
    XY,
    BoxIndex,
    Cause,
    Explanation,
    FloatArray,
    ImportanceResult,
    ObjectClass,
    ObjectScore,
    PoseIndex,
    TickInput,
)
from importance_node.core.validation import CleanTick, clean_tick
from importance_node.package_files import config_file
from importance_node.planner import Planner, make_planner
from importance_node.planner.idm import path_length
from importance_node.scoring.batched import score_batched
from importance_node.scoring.combine import Combined, Learned, combine
from importance_node.scoring.learned import LearnedCombiner, load_combiner
from importance_node.scoring.perturbation import EGO_CAUSES, OBJECT_CAUSES
from importance_node.scoring.road import road_relation

COMBINER_FILE = "combiner.yaml"
CLASS_BY_NAME = {
    "unknown": ObjectClass.UNKNOWN,
    "vehicle": ObjectClass.VEHICLE,
    "pedestrian": ObjectClass.PEDESTRIAN,
    "cyclist": ObjectClass.CYCLIST,
}


class _Stopwatch:
    def __init__(self, timer: Callable[[], float] | None) -> None:
        self.timer = timer
        self.timings: dict[str, float] = {}
        self._last = timer() if timer else 0.0

    def lap(self, name: str) -> None:
        if self.timer is not None:
            now = self.timer()
            self.timings[name] = (now - self._last) * 1e3
            self._last = now


class ImportanceEstimator:
    """Per-object importance by counterfactual reasoning, one tick at a time.

    :param config: estimator configuration (defaults if None).
    :param timer: optional clock in seconds (e.g. ``time.perf_counter``) for stage timings.
    """

    def __init__(
        self, config: EstimatorConfig | None = None, timer: Callable[[], float] | None = None
    ) -> None:
        self.config = config or EstimatorConfig()
        if self.config.device.startswith("cuda") and not torch.cuda.is_available():
            raise ValueError(f"device: {self.config.device!r} requested but CUDA is not available")
        self.device = torch.device(self.config.device)
        if self.config.torch_threads > 0:
            # Process-wide: the estimator is the torch user of the node's process.
            torch.set_num_threads(self.config.torch_threads)
        self.timer = timer
        self.planner: Planner = make_planner(self.config)
        self.histories = ObjectHistories(self.config.history)
        self.coasting = CoastedTracks(self.config.tracking)
        self.learned = learned_combiner(self.config)

    @property
    def threshold(self) -> float:
        """The published flag's threshold: the learned combiner's file's, else
        ``config.threshold``."""
        return self.config.threshold if self.learned is None else self.learned.threshold

    def reset(self) -> None:
        """Forget all object histories and coasted tracks."""
        self.histories.reset()
        self.coasting.reset()

    def step(self, tick: TickInput) -> ImportanceResult:
        """Score every object of ``tick``; raises InvalidInputError on a bad tick."""
        watch = _Stopwatch(self.timer)
        clean = clean_tick(tick, self.config.input)  # 1. validate
        self._check_stamp(tick, clean)
        coasted = self.coasting.predict(
            tick.stamp_ns, set(tick.objects.ids), tick.ego, self.config.input.max_range
        )
        tick, clean = with_coasted(tick, clean, coasted)
        watch.lap("validate")
        valid = [i for i, r in enumerate(clean.skipped) if r is None]
        inputs = self._scoring_input(tick, clean, valid, len(coasted.unseen_s))  # 2., 3.
        watch.lap("history_path")
        raw = self.score(inputs)  # 4. score
        watch.lap("score")
        result = self._result(tick, clean, valid, raw, inputs, coasted)  # 5. combine
        watch.lap("combine")
        return ImportanceResult(**{**result.__dict__, "timings_ms": watch.timings})

    def _check_stamp(self, tick: TickInput, clean: CleanTick) -> None:
        """Reset histories and tracks on a stamp not after the previous tick's."""
        last = self.histories.last_stamp_ns
        if last is not None and tick.stamp_ns <= last:
            clean.diagnostics.append("stamp not after the previous tick: histories reset")
            self.reset()

    def score(self, inputs: ScoringInput) -> RawScores:
        """Stage 4, batched (``importance_node.testing.reference`` loops)."""
        with torch.no_grad():
            return score_batched(inputs, self.config, self.planner, self.device)

    def _velocities(
        self, tick: TickInput, clean: CleanTick, valid: list[int], n_coasted: int
    ) -> tuple[FloatArray, BoolArray]:
        """(M, 2) ego-axis velocities (0 where unknown) and (M,) known flags.

        The last ``n_coasted`` objects of ``tick`` are coasted tracks: their velocity is
        the one they were last scored with, and they add nothing to the histories."""
        ids = [tick.objects.ids[i] for i in valid]
        seen = [j for j, i in enumerate(valid) if i < len(tick.objects) - n_coasted]
        pose = tick.ego.pose
        self.histories.update(
            tick.stamp_ns,
            [ids[j] for j in seen],
            ego_to_world(clean.boxes[valid][seen][:, XY], pose),
        )
        vel = clean.velocities[valid].copy()
        for j in np.flatnonzero(np.isnan(vel[seen]).any(axis=1)).tolist():  # unknown ones
            world = self.histories.velocity(ids[seen[j]])
            if world is not None:
                vel[seen[j]] = rotate_to_ego(world[None], float(pose[PoseIndex.YAW]))[0]
        self.coasting.observe(
            tick.stamp_ns, [ids[j] for j in seen], [int(clean.classes[valid[j]]) for j in seen],
            clean.boxes[valid][seen], vel[seen], tick.ego,
        )  # fmt: skip
        known: BoolArray = np.asarray(~np.isnan(vel).any(axis=1), dtype=bool)
        if (~known).any():
            clean.diagnostics.append(
                f"{int((~known).sum())} objects without velocity yet: no perturbation score"
            )
        return np.where(known[:, None], vel, 0.0), known

    def _scoring_input(
        self, tick: TickInput, clean: CleanTick, valid: list[int], n_coasted: int = 0
    ) -> ScoringInput:
        cfg = self.config.planner
        vel, known = self._velocities(tick, clean, valid, n_coasted)
        boxes = clean.boxes[valid]
        speed = np.hypot(vel[:, 0], vel[:, 1])
        yaw = np.stack([np.cos(boxes[:, BoxIndex.YAW]), np.sin(boxes[:, BoxIndex.YAW])], axis=1)
        moving = speed > self.config.perturbation.min_heading_speed
        headings = np.where(moving[:, None], vel / np.maximum(speed, 1e-9)[:, None], yaw)
        ego_speed = max(float(tick.ego.speed), 0.0)
        length = path_length(cfg, ego_speed)
        path = None
        if clean.route_ego is not None:
            path = route_path(
                clean.route_ego,
                length,
                cfg.path_step,
                cfg.route_max_offset,
                cfg.route_join_distance,
            )
            if path is None:
                clean.diagnostics.append("route too far from the ego: following the heading")
        if path is None:
            path = heading_path(ego_speed, float(tick.ego.yaw_rate), length, cfg.path_step)
        rates = self._yaw_rates(tick, valid) if self.config.perturbation.turn_forecast else None
        own = None
        if n_coasted:
            own = np.array([i < len(tick.objects) - n_coasted for i in valid], dtype=bool)
        return ScoringInput(
            clean.points, path, cfg.path_step, ego_speed, boxes, vel, known, headings, rates,
            own,
        )  # fmt: skip

    def _yaw_rates(self, tick: TickInput, valid: list[int]) -> FloatArray:
        """(M,) clamped history yaw rates, 0 where a track is too short or too slow."""
        limit = self.config.perturbation.max_yaw_rate
        rates = [self.histories.yaw_rate(tick.objects.ids[i]) for i in valid]
        return np.clip(np.array([r or 0.0 for r in rates], dtype=np.float64), -limit, limit)

    def _combine(self, clean: CleanTick, valid: list[int], raw: RawScores,
                 distance: FloatArray, inputs: ScoringInput) -> Combined:  # fmt: skip
        """Stage 5's scores: the road relation when ``road.enabled`` or the learned combiner
        needs it, then :func:`~importance_node.scoring.combine.combine`."""
        cfg = self.config
        ped_classes = {CLASS_BY_NAME[n] for n in cfg.pedestrian.classes}
        is_ped = np.array([clean.classes[i] in ped_classes for i in valid], dtype=bool)
        road = None
        if cfg.road.enabled:
            road = road_relation(inputs, clean.route_ego, is_ped, cfg.road)
        if self.learned is None:
            return combine(raw, distance, is_ped, cfg, road)
        relation = (
            road if road is not None else road_relation(inputs, clean.route_ego, is_ped, cfg.road)
        )
        speed = np.hypot(inputs.velocities[:, 0], inputs.velocities[:, 1])
        return combine(raw, distance, is_ped, cfg, road, Learned(self.learned, relation, speed))

    def _result(
        self, tick: TickInput, clean: CleanTick, valid: list[int], raw: RawScores,
        inputs: ScoringInput, coasted: Coasted,
    ) -> ImportanceResult:  # fmt: skip
        cfg = self.config
        distance = np.hypot(clean.boxes[valid, BoxIndex.X], clean.boxes[valid, BoxIndex.Y])
        comb = self._combine(clean, valid, raw, distance, inputs)
        cols = _Columns.of(raw, comb, distance, cfg)
        scores: list[ObjectScore] = []
        explanations: dict[str, Explanation] = {}
        slot = {i: j for j, i in enumerate(valid)}
        first_coasted = len(tick.objects) - len(coasted.unseen_s)
        for i, oid in enumerate(tick.objects.ids):
            if i not in slot:
                scores.append(_skipped_score(oid, clean, i))
                continue
            j = slot[i]
            score = cols.score(oid, clean.classes[i], j, comb.causes[j], self.threshold)
            if i >= first_coasted:
                score = replace(score, unseen_s=float(coasted.unseen_s[i - first_coasted]))
            scores.append(score)
            explanations[oid] = cols.explanation(raw, j)
        return ImportanceResult(
            stamp_ns=int(tick.stamp_ns),
            scores=tuple(scores),
            ego_plan=raw.plan,
            plan_dt=cfg.planner.dt,
            threshold=self.threshold,
            explanations=explanations,
            diagnostics=tuple(clean.diagnostics),
            coasted=coasted.objects,
        )


def combiner_path(setting: str) -> Path:
    """The file ``combiner.file`` names: '' = the installed ``config/combiner.yaml``.

    :raises ValueError: when there is no such file.
    """
    path = config_file(COMBINER_FILE) if setting == "" else Path(setting).expanduser()
    if path is None:
        raise ValueError(f"combiner.file: no config/{COMBINER_FILE} installed; name a file")
    if not path.is_file():
        raise ValueError(f"combiner.file: {path} does not exist")
    return path


def learned_combiner(config: EstimatorConfig) -> LearnedCombiner | None:
    """The model of ``combiner.file`` when ``combiner.kind`` is ``learned``, else None.

    :raises ValueError: naming the file and the key when it is missing or broken.
    """
    if config.combiner.kind != "learned":
        return None
    return load_combiner(combiner_path(config.combiner.file))


def flag_threshold(config: EstimatorConfig) -> float:
    """The threshold an estimator of ``config`` flags objects at (:attr:`ImportanceEstimator.
    threshold`), without building one.

    :raises ValueError: a missing or broken combiner file.
    """
    learned = learned_combiner(config)
    return config.threshold if learned is None else learned.threshold


class _Columns:
    """The per-object results as Python lists, converted once per tick (a conversion per
    object and field costs more than the whole combine stage)."""

    def __init__(self, **columns: list[Any]) -> None:
        self.c = columns

    @staticmethod
    def of(raw: RawScores, comb: Combined, distance: FloatArray, cfg: EstimatorConfig) -> _Columns:
        steps = raw.plan.shape[0]
        index = raw.conflict_index
        hit = (index >= 0) & (index < steps)
        dt = cfg.planner.dt
        zeros = np.zeros(len(index))
        return _Columns(
            importance=comb.importance.tolist(),
            removal=comb.removal.tolist(),
            perturbation=comb.perturbation.tolist(),
            removal_raw=np.asarray(raw.removal_raw, dtype=np.float64).tolist(),
            perturbation_raw=comb.perturbation_raw.tolist(),
            proximity=comb.proximity.tolist(),
            index=np.where(hit, index, -1).tolist(),
            ttc=np.where(hit, (index + 1) * dt, np.nan).tolist(),
            distance=np.asarray(distance, dtype=np.float64).tolist(),
            object_code=np.where(hit, raw.object_code, -1).tolist(),
            ego_code=np.where(hit, raw.ego_code, -1).tolist(),
            interaction=(zeros if comb.interaction is None else comb.interaction).tolist(),
            interaction_raw=(
                zeros if raw.interaction_raw is None else raw.interaction_raw
            ).tolist(),
            has_plan=(~np.isnan(raw.removal_raw)).tolist(),
            hit=hit.tolist(),
        )

    def score(self, oid: str, cls: ObjectClass, j: int, cause: Cause, thr: float) -> ObjectScore:
        c = self.c
        importance = c["importance"][j]
        o_code, e_code = c["object_code"][j], c["ego_code"][j]
        return ObjectScore(
            id=oid,
            object_class=cls,
            importance=importance,
            important=importance >= thr and importance > 0.0,
            removal=c["removal"][j],
            perturbation=c["perturbation"][j],
            removal_raw=c["removal_raw"][j],
            perturbation_raw=c["perturbation_raw"][j],
            proximity=c["proximity"][j],
            cause=cause,
            conflict_index=c["index"][j],
            time_to_conflict=c["ttc"][j],
            distance=c["distance"][j],
            object_variant=OBJECT_CAUSES[o_code] if o_code >= 0 else Cause.NONE,
            ego_variant=EGO_CAUSES[e_code] if e_code >= 0 else Cause.NONE,
            interaction=c["interaction"][j],
            interaction_raw=c["interaction_raw"][j],
        )

    def explanation(self, raw: RawScores, j: int) -> Explanation:
        # The arrays hold NaN rows exactly where there is no removal row / no conflict.
        hit = self.c["hit"][j]
        return Explanation(
            removal_plan=raw.removal_plans[j] if self.c["has_plan"][j] else None,
            object_trajectory=raw.object_traj[j] if hit else None,
            ego_trajectory=raw.ego_traj[j] if hit else None,
        )


def _skipped_score(oid: str, clean: CleanTick, i: int) -> ObjectScore:
    box = clean.boxes[i]
    x, y = box[BoxIndex.X], box[BoxIndex.Y]
    dist = float(np.hypot(x, y)) if np.isfinite(x) and np.isfinite(y) else float("nan")
    return ObjectScore(
        id=str(oid),
        object_class=clean.classes[i],
        importance=0.0,
        important=False,
        removal=0.0,
        perturbation=0.0,
        removal_raw=float("nan"),
        perturbation_raw=float("nan"),
        proximity=0.0,
        cause=Cause.NONE,
        conflict_index=-1,
        time_to_conflict=float("nan"),
        distance=dist,
        skipped=clean.skipped[i],
    )
