"""The label-version-3 panel: virtual annotators of three kinds, each with its own thresholds.

HOIST asked its annotators to mark the objects they would watch out for to drive the ego
safely if they took control at the last frame. The panel models three kinds of people
doing that, from the simulator's knowledge (:mod:`.features`), never from the
estimator's:

* **counterfactual** (``CounterfactualWatcher``): imagines, over a human-scale horizon,
  what each object could do (vanish, brake hard, speed up, change lanes, step out) and
  marks those whose action would make the ego drive differently (position or speed
  beyond its tolerances); they watch at most ``top_k`` objects at once (the largest
  effects) within ``radius_m``;
* **situational** (``SituationalWatcher``): attends to what SUMO's driver model of the ego
  attends to: its leader (within a time headway), a vehicle about to enter its lane,
  junction foes arriving about when the ego does, pedestrians on crossings its route
  crosses, the follower while the ego brakes, a follower that is very close, whatever is
  right beside the ego (footprint gap below ``close_m``), the nearest vehicle on the
  ego's route ahead in any lane (within a headway), and any road user in front that
  enters, crosses or stands on the ego's path within ``path_look_s``;
* **risk** (``RiskWatcher``): marks objects whose footprint, grown by a safety buffer and
  extrapolated at constant velocity and heading together with the ego's, comes within
  ``ttc_s`` of a collision (reaction margin) or within ``gap_m`` in the factual future
  up to ``look_s``, or within ``what_if_gap_m`` if the ego or the object did something
  sudden (the ego's and the object's own counterfactual rollouts).

Every annotator also always watches at least one object (``watch_one_m``): in a scene
where it marks nothing, it marks the object the ego meets first
(:attr:`FeatureTable.watch_distance`) if that is within ``watch_one_m``.

Marks per object = how many annotators mark it; the paper's rule then applies
(important if marks >= floor(0.6 N), unimportant if marks <= floor(0.2 N)). Every
annotator's marks are computed on a :class:`FeatureTable` (one row per object of any
number of scenes) with numpy, so a panel can be evaluated on thousands of objects in
milliseconds (used by the fit, :mod:`.fit`).

This module must not import the estimator, planner or scoring packages.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Sequence
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import yaml

from importance_lab.label_rule import important_threshold
from importance_lab.scenes.ground_truth.features import BIN_S, FAR, TTC_BUFFERS, SceneFeatures

LABEL_VERSION = 3
# Label versions: 1 = seven counterfactual annotators (no panel file); 2 = the first fit of
# this panel (9 annotators, 3 kinds, ground-truth features v1); 3 = this panel refitted
# with the path / route-ahead features and "watch at least one" (features v2). A version
# names one fitted panel: a panel file claiming a version listed here must carry exactly
# the parameters fitted for it (:func:`panel_digest`), so refitted labels can never pass
# for, and be mixed with, the labels of an earlier fit. Give a refit a new version.
FITTED_PANELS = {3: "0672b871a958dac4"}
FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
CF_VARIANTS = ("remove", "brake", "speed_up", "lane_left", "lane_right", "step_out")
SITUATION_KEYS = (
    "leader_gap",
    "follower_gap",
    "merging_dist",
    "junction_ego_dist",
    "junction_foe_dist",
    "junction_foe_speed",
    "junction_ego_yields",
    "crossing_ego_dist",
    "route_ahead_dist",
)
GEOMETRY_KEYS = ("lon", "lat", "rel_yaw", "speed")


class FeatureTable:
    """Features of many scenes as flat arrays: one row per labelled object."""

    def __init__(self, scenes: Sequence[SceneFeatures]) -> None:
        self.scenes = list(scenes)
        rows = [(i, oid, f) for i, s in enumerate(self.scenes) for oid, f in s.objects.items()]
        self.scene = np.array([r[0] for r in rows], dtype=np.int64)
        self.ids = [r[1] for r in rows]
        objs = [r[2] for r in rows]
        n_bins = max((len(o.gap_factual) for o in objs), default=1)
        m = len(objs)
        self.n_bins = n_bins
        self.person = np.array([o.object_class == "pedestrian" for o in objs], dtype=bool)
        self.distance = np.array([o.distance for o in objs], dtype=np.float64)
        self.cf_pos = np.zeros((m, len(CF_VARIANTS), n_bins))
        self.cf_speed = np.zeros((m, len(CF_VARIANTS), n_bins))
        self.gap_f = np.full((m, n_bins), FAR)
        self.gap_cf = np.full((m, n_bins), FAR)
        self.ttc = np.full((m, len(TTC_BUFFERS), n_bins), FAR)
        self.sit = {k: np.full(m, FAR) for k in SITUATION_KEYS}
        self.path_gap = np.full((m, n_bins), FAR)
        self.path_s = np.full((m, n_bins), FAR)
        self.geo = {k: np.zeros(m) for k in GEOMETRY_KEYS}
        for j, o in enumerate(objs):
            for v, (pos, speed) in o.cf.items():
                self.cf_pos[j, CF_VARIANTS.index(v), : len(pos)] = pos
                self.cf_speed[j, CF_VARIANTS.index(v), : len(speed)] = speed
            self.gap_f[j, : len(o.gap_factual)] = o.gap_factual
            self.gap_cf[j, : len(o.gap_cf)] = o.gap_cf
            for b, buf in enumerate(TTC_BUFFERS):
                series = o.ttc.get(f"{buf:g}", [])
                self.ttc[j, b, : len(series)] = series
            for key, value in o.situation.items():
                if key in self.sit:
                    self.sit[key][j] = value
            self.path_gap[j, : len(o.path_gap)] = o.path_gap
            self.path_s[j, : len(o.path_s)] = o.path_s
            for key in GEOMETRY_KEYS:
                self.geo[key][j] = o.geometry.get(key, 0.0)
        self.ego_speed = np.array([s.ego_speed for s in self.scenes])[self.scene]
        self.ego_accel = np.array([s.ego_accel for s in self.scenes])[self.scene]
        self.watch_distance = self._watch_distance()

    def _watch_distance(self) -> FloatArray:
        """How far [m] the ego has to go to meet each object, the order in which a driver
        would name "the one to watch": a vehicle on its route ahead (any lane) by driving
        distance, else an object in front by distance, else (behind or beside) its
        distance plus 10 m."""
        ahead = np.minimum(self.sit["route_ahead_dist"], self.sit["leader_gap"])
        front = np.where(self.geo["lon"] > 0.0, self.distance, self.distance + 10.0)
        out: FloatArray = np.minimum(ahead, front)
        return out

    def __len__(self) -> int:
        return len(self.ids)

    def bin_of(self, seconds: float) -> int:
        """Index of the bin that ends at ``seconds`` (clipped to the rollout length)."""
        return min(max(round(seconds / BIN_S) - 1, 0), self.n_bins - 1)

    def top_k(self, score: FloatArray, k: int) -> BoolArray:
        """Rows with a positive score among the ``k`` highest of their scene; equal scores
        go to the nearer object first (two pedestrians on one crossing share its distance).

        A tie left to row order would depend on how the objects are listed: generation
        lists them by distance and SUMO id, a features file by bag id, and ``scenes
        relabel`` of a generated set then moved a mark between two such pedestrians.
        """
        order = np.lexsort((self.distance, -score, self.scene))
        ranked_scene = self.scene[order]
        first = np.r_[0, np.flatnonzero(np.diff(ranked_scene)) + 1]
        start = np.repeat(first, np.diff(np.r_[first, ranked_scene.size]))
        rank = np.empty_like(order)
        rank[order] = np.arange(order.size) - start
        return (score > 0) & (rank < k)

    def at_least_one(self, marked: BoolArray, within_m: float) -> BoolArray:
        """``marked``, plus, in every scene where nothing is marked, the object with the
        smallest :attr:`watch_distance` if that is within ``within_m`` (a person watching
        the road always watches at least the most relevant object near the ego)."""
        if within_m <= 0.0 or not marked.size:
            return marked
        n_scenes = len(self.scenes)
        has = np.bincount(self.scene[marked], minlength=n_scenes) > 0
        score = np.where(self.watch_distance <= within_m, 1.0 / (1.0 + self.watch_distance), 0)
        first = self.top_k(score, 1)
        return marked | (first & ~has[self.scene])


@dataclass(frozen=True)
class CounterfactualWatcher:
    """Marks objects whose own counterfactual would change the ego's driving."""

    name: str
    horizon_s: float
    path_tol_m: float
    speed_tol_mps: float
    top_k: int
    radius_m: float
    watch_one_m: float
    kind: str = "counterfactual"

    def marks(self, t: FeatureTable) -> BoolArray:
        b = t.bin_of(self.horizon_s)
        effect = np.maximum(
            t.cf_pos[:, :, b] / self.path_tol_m, t.cf_speed[:, :, b] / self.speed_tol_mps
        ).max(axis=1)
        score = np.where((effect > 1.0) & (t.distance <= self.radius_m), effect, 0.0)
        return t.at_least_one(t.top_k(score, self.top_k), self.watch_one_m)


@dataclass(frozen=True)
class SituationalWatcher:
    """Marks what SUMO's driver model of the ego attends to (see :mod:`.features`)."""

    name: str
    leader_headway_s: float
    leader_min_gap_m: float
    merging_m: float
    junction_s: float
    junction_window_s: float
    crossing_m: float
    follower_brake_mps2: float
    follower_gap_m: float
    follower_close_m: float
    close_m: float
    ahead_headway_s: float
    ahead_min_gap_m: float
    path_look_s: float
    path_m: float
    top_k: int
    watch_one_m: float
    kind: str = "situational"

    def marks(self, t: FeatureTable) -> BoolArray:
        s, v = t.sit, np.maximum(t.ego_speed, 0.1)
        leader = s["leader_gap"] <= np.maximum(self.leader_min_gap_m, self.leader_headway_s * v)
        merging = s["merging_dist"] <= self.merging_m
        ego_t = s["junction_ego_dist"] / np.maximum(t.ego_speed, 1.0)
        foe_t = s["junction_foe_dist"] / np.maximum(s["junction_foe_speed"], 0.5)
        junction = (
            (s["junction_ego_dist"] < FAR)
            & (ego_t <= self.junction_s)
            & (np.abs(foe_t - ego_t) <= self.junction_window_s)
        )
        crossing = s["crossing_ego_dist"] <= self.crossing_m
        follower = (s["follower_gap"] <= self.follower_gap_m) & (
            t.ego_accel <= -self.follower_brake_mps2
        )
        follower |= s["follower_gap"] <= self.follower_close_m  # tailgating: always watched
        nearest = np.minimum.reduce(
            [s["leader_gap"], s["merging_dist"], s["junction_ego_dist"], s["crossing_ego_dist"],
             s["follower_gap"], t.gap_f[:, 0]]
        )  # fmt: skip
        close = t.gap_f[:, 0] <= self.close_m  # right beside the ego now
        # the nearest vehicle on the ego's route ahead, in any lane, within a headway
        reach = np.maximum(self.ahead_min_gap_m, self.ahead_headway_s * v)
        ahead_d = np.where(s["route_ahead_dist"] <= reach, s["route_ahead_dist"], FAR)
        ahead = t.top_k(np.where(ahead_d < FAR, 1.0 / (1.0 + ahead_d), 0.0), 1)
        # a road user in front that enters (crosses, stands on) the ego's path soon
        b = t.bin_of(self.path_look_s)
        on_path = (t.path_gap[:, b] <= self.path_m) & (t.geo["lon"] > 0.0)
        hit = leader | merging | junction | crossing | follower | close | ahead | on_path
        nearest = np.minimum(nearest, t.watch_distance)
        marked = t.top_k(np.where(hit, 1.0 / (1.0 + nearest), 0.0), self.top_k)
        return t.at_least_one(marked, self.watch_one_m)


@dataclass(frozen=True)
class RiskWatcher:
    """Marks objects on a collision course (constant-velocity TTC with a buffer) or close."""

    name: str
    look_s: float
    buffer_m: float
    ttc_s: float
    gap_m: float
    what_if_gap_m: float
    top_k: int
    watch_one_m: float
    kind: str = "risk"

    def marks(self, t: FeatureTable) -> BoolArray:
        b = t.bin_of(self.look_s)
        if self.buffer_m not in TTC_BUFFERS:
            raise ValueError(f"{self.name}: buffer_m must be one of {TTC_BUFFERS}")
        ttc = t.ttc[:, TTC_BUFFERS.index(self.buffer_m), b]
        gap = t.gap_f[:, b]
        # what if I sped up or braked, or it braked / sped up / cut in: the footprints
        # come this close in one of those rollouts
        hit = (ttc < self.ttc_s) | (gap < self.gap_m) | (t.gap_cf[:, b] < self.what_if_gap_m)
        marked = t.top_k(np.where(hit, 1.0 / (0.1 + np.minimum(ttc, gap)), 0.0), self.top_k)
        return t.at_least_one(marked, self.watch_one_m)


Annotator = CounterfactualWatcher | SituationalWatcher | RiskWatcher
KIND_CLASSES: dict[str, type[Any]] = {
    "counterfactual": CounterfactualWatcher,
    "situational": SituationalWatcher,
    "risk": RiskWatcher,
}


@dataclass(frozen=True)
class Panel:
    annotators: tuple[Annotator, ...]
    label_version: int = LABEL_VERSION
    provenance: str = ""

    def __post_init__(self) -> None:
        kinds = {a.kind for a in self.annotators}
        if len(self.annotators) < 7 or len(kinds) < 3:
            raise ValueError("a panel needs >= 7 annotators of >= 3 kinds")
        names = [a.name for a in self.annotators]
        if len(set(names)) != len(names):
            raise ValueError(f"annotator names must be unique: {names}")

    @property
    def n(self) -> int:
        return len(self.annotators)

    def mark_matrix(self, table: FeatureTable) -> BoolArray:
        """(objects, annotators) marks."""
        if not len(table):
            return np.zeros((0, self.n), dtype=bool)
        return np.stack([a.marks(table) for a in self.annotators], axis=1)

    def mark_counts(self, scene: SceneFeatures) -> dict[str, int]:
        """Object id -> number of annotators who mark it, for one scene."""
        table = FeatureTable([scene])
        counts = self.mark_matrix(table).sum(axis=1)
        return {oid: int(c) for oid, c in zip(table.ids, counts, strict=True)}

    def important_threshold(self) -> int:
        return important_threshold(self.n)

    def digest(self) -> str:
        """Short fingerprint of the annotators' parameters (not the provenance)."""
        body = json.dumps([asdict(a) for a in self.annotators], sort_keys=True)
        return hashlib.sha256(body.encode()).hexdigest()[:16]

    def to_yaml(self) -> str:
        body = {
            "label_version": self.label_version,
            "provenance": self.provenance,
            "annotators": [asdict(a) for a in self.annotators],
        }
        return str(yaml.safe_dump(body, sort_keys=False))


def load_panel(path: Path) -> Panel:
    """Read a panel YAML (as written by :meth:`Panel.to_yaml`).

    :raises ValueError: naming the file on an unknown kind, missing or extra fields.
    """
    data = yaml.safe_load(Path(path).read_text())
    if not isinstance(data, dict) or "annotators" not in data:
        raise ValueError(f"{path}: not a panel file (no 'annotators')")
    out = []
    for i, item in enumerate(data["annotators"]):
        kind = item.get("kind")
        cls = KIND_CLASSES.get(kind)
        if cls is None:
            raise ValueError(f"{path}: annotator {i} has unknown kind {kind!r}")
        names = {f.name for f in fields(cls)}
        if set(item) != names:
            raise ValueError(
                f"{path}: annotator {i} ({kind}) needs fields {sorted(names)}, got {sorted(item)}"
            )
        out.append(cls(**item))
    if "label_version" not in data:
        raise ValueError(f"{path}: a panel file must name its label_version")
    panel = Panel(tuple(out), int(data["label_version"]), str(data.get("provenance", "")))
    check_version(panel, str(path))
    return panel


def check_version(panel: Panel, where: str) -> None:
    """Refuse a panel whose label version names another panel's labels.

    :raises ValueError: for versions of earlier definitions (< 3, another panel structure)
        and for a version of :data:`FITTED_PANELS` with parameters other than its fit's.
    """
    v = panel.label_version
    if v < 3:
        raise ValueError(f"{where}: label versions 1 and 2 are earlier definitions; "
                         "a panel of this kind needs label_version >= 3")  # fmt: skip
    want = FITTED_PANELS.get(v)
    if want is not None and panel.digest() != want:
        raise ValueError(
            f"{where}: label_version {v} is the fitted panel {want}, but these parameters "
            f"are {panel.digest()}; give a refitted or edited panel a label_version of its "
            f"own (not one of {sorted(FITTED_PANELS)}) so its labels cannot be mixed with "
            "another panel's"
        )


DEFAULT_PANEL_FILE = Path(__file__).with_name("panel_v3.yaml")


def default_panel() -> Panel:
    """The fitted panel shipped with the package (``panel_v3.yaml``, written by the fit)."""
    return load_panel(DEFAULT_PANEL_FILE)
