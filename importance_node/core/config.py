"""Estimator configuration: frozen dataclasses, flat-mappable with dotted keys.

Every leaf is a ``bool``, ``int``, ``float``, ``str`` or a tuple of ``str`` so that the
ROS node can declare each key of :meth:`EstimatorConfig.to_flat` as a parameter and a
YAML file can mirror the keys one for one. The paper's settings follow the authors' code
(docs/paper_code_facts.md); the paper's text variants are options. Units: metres,
seconds, m/s, m/s^2 unless a key says otherwise.

Paper ablations as configurations (all other keys at their defaults):

* removal only: ``perturbation.enabled = False``
* perturbations only: ``removal.enabled = False``
* without hard stop: ``perturbation.hard_stop = False``
* without speed-up: ``perturbation.speed_up = False``
* without lane change: ``perturbation.lane_change = False``
* without ego perturbations: ``perturbation.perturb_ego = False``
* without index weighting: ``perturbation.index_weighting = False``

Additions beyond the paper. The defaults are the estimator the node ships: the additions
the development sets kept are on; yielding and turning forecasts are built but off (each
decided on the development sets, docs/evaluation.md). The paper's method is the preset
``paper`` (:data:`PRESETS`, :func:`preset_values`), selectable as the node's ``preset``
parameter and ``importance eval --preset``; the lab's ablation table has one row per
switch:

* ``perturbation.conflict_geometry = "footprint"`` (on): conflicts by oriented-box gap
  (``static_gap`` / ``moving_gap``) at first contact instead of centre distance;
* ``perturbation.speed_up_delta > 0`` (1.5 m/s): the speed-up adds this speed, so a
  stopped agent (object or ego) sped up actually moves (the ego along its path);
* ``interaction.enabled`` (on, ``weight`` 1): a continuous footprint / time closeness
  score joins the max, so no object ties at zero (:mod:`importance_node.scoring.interaction`);
* ``interaction.queue`` (on): importance passes along a queue in the ego's lane;
* ``interaction.attention_range > 0`` (25 m): the perturbation score fades with the
  object's distance (``exp(-(d / attention_range)^2)``);
* ``pedestrian.method = "max"`` (``proximity_range`` 10 m): pedestrians take the larger
  of the counterfactual and the proximity score;
* ``planner.yield_to_crossing`` (off): the planner also stops for objects whose forecast
  crosses its path ahead of it (junction foes), not only for points in its corridor;
* ``perturbation.turn_forecast`` (off): objects turning (yaw rate from their history) are
  forecast on a circle arc instead of a straight line.

Input handling, for every method and preset alike: ``history`` (velocities where the
source gives none) and ``tracking.coast_s`` (an object missing from the object list for
a moment is scored as a predicted, coasted track; docs/perception_noise.md).
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from importance_node.core.config_meta import check_ranges, param
from importance_node.core.flat import FlatValue, build, coerce, flatten

PLANNER_KINDS = ("idm", "torchscript")
_SHA256 = re.compile(r"[0-9a-fA-F]{64}")
REMOVAL_NORMS = ("frobenius", "squared")
CONFLICT_GEOMETRIES = ("centre", "footprint")
PEDESTRIAN_METHODS = ("proximity", "counterfactual", "max")
CLASS_NAMES = ("unknown", "vehicle", "pedestrian", "cyclist")
COMBINER_KINDS = ("rule", "learned")


def _one_of(section: str, name: str, value: str, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise ValueError(f"{section}.{name} must be one of {allowed}, got {value!r}")


@dataclass(frozen=True)
class PlannerConfig:
    """Ego planner: route/heading following with IDM speed control against the LiDAR.

    IDM values from PDM-Closed (min gap 1 m, headway 1.5 s, a_max 1.5, b 3.0) with the
    usual exponent 4 (PDM-Lite, HighwayEnv); ``max_decel`` caps braking (CARLA cars brake
    at about 8 m/s^2) so a sudden obstacle still stops the plan.
    """

    kind: str = param("idm", "ego planner: idm (rule-based) or torchscript (a model file)")
    model_path: str = param(
        "",
        "TorchScript planner file for kind torchscript; a model file is code, load only "
        "trusted files",
        read_only=True,
    )
    model_sha256: str = param(
        "",
        "SHA-256 (64 hex digits) the model file must have, checked before it is loaded; "
        "'' = no pin",
        read_only=True,
    )
    steps: int = param(20, "plan length", "waypoints", 1, 200)
    dt: float = param(0.25, "waypoint spacing", "s", 0.0, 5.0, open_low=True)
    target_speed: float = param(8.0, "cruise speed", "m/s", 0.0, 100.0, open_low=True)
    keep_current_speed: bool = param(True, "start the plan from the ego's current speed")
    max_speed: float = param(30.0, "speed cap of the plan", "m/s", 0.0, 100.0, open_low=True)
    max_accel: float = param(1.5, "IDM maximum acceleration", "m/s^2", 0.0, 20.0, open_low=True)
    comfort_decel: float = param(
        3.0, "IDM comfortable deceleration", "m/s^2", 0.0, 20.0, open_low=True
    )
    max_decel: float = param(8.0, "braking cap", "m/s^2", 0.0, 50.0, open_low=True)
    min_gap: float = param(1.0, "IDM standstill gap", "m", 0.0, 50.0)
    headway: float = param(1.5, "IDM time headway", "s", 0.0, 10.0, open_low=True)
    exponent: float = param(4.0, "IDM acceleration exponent", "", 0.0, 16.0, open_low=True)
    substeps: int = param(5, "integration substeps per waypoint", "", 1, 100)
    ego_length: float = param(4.9, "ego box length", "m", 0.0, 30.0, open_low=True)
    ego_width: float = param(2.1, "ego box width", "m", 0.0, 10.0, open_low=True)
    corridor_margin: float = param(
        0.3, "lateral margin of the LiDAR corridor around the ego box", "m", 0.0, 10.0
    )
    range: float = param(60.0, "corridor length ahead", "m", 0.0, 500.0, open_low=True)
    ground_clearance: float = param(0.3, "points at or below are ground", "m", 0.0, 5.0)
    max_obstacle_height: float = param(
        2.5, "points above are ignored (must exceed ground_clearance)", "m", 0.0, 20.0,
        open_low=True,
    )  # fmt: skip
    path_step: float = param(1.0, "reference path resolution", "m", 0.0, 20.0, open_low=True)
    route_max_offset: float = param(
        10.0, "a route farther from the ego is ignored", "m", 0.0, 500.0, open_low=True
    )
    route_join_distance: float = param(
        3.0, "distance over which the plan joins the route", "m", 0.0, 100.0
    )
    yield_to_crossing: bool = param(
        False, "also stop for objects whose forecast crosses the plan (yield to crossing)"
    )
    yield_margin: float = param(
        1.0, "lateral margin around the plan for a crossing object", "m", 0.0, 20.0
    )
    yield_time: float = param(
        1.0, "time window around the ego's arrival at a crossing", "s", 0.0, 10.0
    )

    def __post_init__(self) -> None:
        s = "planner"
        _one_of(s, "kind", self.kind, PLANNER_KINDS)
        if self.kind == "torchscript" and not self.model_path:
            raise ValueError(
                "planner.model_path must name a TorchScript file for kind=torchscript"
            )
        if self.model_sha256 and not _SHA256.fullmatch(self.model_sha256):
            raise ValueError(
                f"planner.model_sha256 must be 64 hex digits or '', got {self.model_sha256!r}"
            )
        if self.max_obstacle_height <= self.ground_clearance:
            raise ValueError("planner.max_obstacle_height must exceed planner.ground_clearance")
        check_ranges(self, "planner")


@dataclass(frozen=True)
class RemovalConfig:
    """Removal counterfactual: drop the points in each object's box grown by ``margin``.

    ``ground_points``: whether ground returns (``z <= planner.ground_clearance``) inside
    a grown box count as the object's points. The authors' box test (1 m margin on every
    axis, from the actor's origin) includes them; the default here does not, because
    then every object on a visible road would count as LiDAR-visible (an occluded car
    would get a removal score) and the planner ignores ground returns anyway.
    """

    enabled: bool = param(True, "removal counterfactual on/off")
    margin: float = param(1.0, "growth of each object's box for point removal", "m", 0.0, 10.0)
    min_points: int = param(1, "points an object needs for a removal score", "points", 1, 10**6)
    ground_points: bool = param(False, "count ground returns inside a grown box")
    norm: str = param("frobenius", "plan-change norm: frobenius or squared")
    grid_cell: float = param(2.0, "point grid cell size", "m", 0.0, 50.0, open_low=True)

    def __post_init__(self) -> None:
        _one_of("removal", "norm", self.norm, REMOVAL_NORMS)
        check_ranges(self, "removal")


@dataclass(frozen=True)
class PerturbationConfig:
    """Object and ego trajectory perturbations and the conflict test.

    ``hard_stop_index`` is the waypoint the stopped agent is frozen at (the authors'
    code: 1, i.e. 0.5 s; the paper's text: 0). ``static_speed`` separates a static agent
    (threshold ``static_distance``) from a moving one (``moving_distance``); 0.8 m/s is
    the authors' 0.2 m per 0.25 s step. Distances are between centres, as in their code.
    """

    enabled: bool = param(True, "perturbation counterfactuals on/off")
    perturb_objects: bool = param(True, "perturb the objects' trajectories")
    perturb_ego: bool = param(True, "perturb the ego's plan")
    hard_stop: bool = param(True, "hard-stop perturbation")
    speed_up: bool = param(True, "speed-up perturbation")
    lane_change: bool = param(True, "lane-change perturbations")
    index_weighting: bool = param(True, "weight conflicts by how early they happen")
    speed_up_factor: float = param(
        1.25, "speed factor of the speed-up perturbation", "", 0.0, 10.0, open_low=True
    )
    hard_stop_index: int = param(1, "waypoint a stopped agent is frozen at", "index", 0, 200)
    lane_width: float = param(3.0, "lateral shift of a lane change", "m", 0.0, 10.0, open_low=True)
    lane_change_angle_deg: float = param(
        45.0, "heading change of a lane change", "deg", 0.0, 90.0, open_low=True, open_high=True
    )
    lane_change_delay: float = param(0.2, "delay before a lane change starts", "s", 0.0, 10.0)
    static_distance: float = param(
        1.0, "conflict distance to a static agent", "m", 0.0, 20.0, open_low=True
    )
    moving_distance: float = param(
        2.5, "conflict distance to a moving agent", "m", 0.0, 20.0, open_low=True
    )
    static_speed: float = param(0.8, "agents slower than this are static", "m/s", 0.0, 20.0)
    min_heading_speed: float = param(
        0.5, "below this speed the heading comes from the box, not the velocity", "m/s",
        0.0, 20.0,
    )  # fmt: skip
    conflict_geometry: str = param(
        "footprint", "conflict test: centre (box centres, the paper's) or footprint (box gap)"
    )
    static_gap: float = param(
        0.3, "footprint conflict gap to a static agent (conflict_geometry footprint)", "m",
        -5.0, 10.0,
    )  # fmt: skip
    moving_gap: float = param(
        0.5, "footprint conflict gap to a moving agent (conflict_geometry footprint)", "m",
        -5.0, 10.0,
    )  # fmt: skip
    speed_up_delta: float = param(
        1.5, "speed the speed-up adds (moves stopped agents); 0 = factor only", "m/s",
        0.0, 20.0,
    )  # fmt: skip
    turn_forecast: bool = param(False, "forecast turning objects on an arc (history yaw rate)")
    max_yaw_rate: float = param(
        0.6, "cap of the forecast yaw rate", "rad/s", 0.0, 5.0, open_low=True
    )

    def __post_init__(self) -> None:
        _one_of("perturbation", "conflict_geometry", self.conflict_geometry, CONFLICT_GEOMETRIES)
        check_ranges(self, "perturbation")


@dataclass(frozen=True)
class PedestrianConfig:
    """Pedestrians (and, as in the authors' code, cyclists): by proximity (the paper), by
    the counterfactuals, or the larger of the two (the default)."""

    method: str = param("max", "pedestrian score: proximity, counterfactual or max")
    classes: tuple[str, ...] = param(
        ("pedestrian", "cyclist"), f"classes scored like pedestrians, of {CLASS_NAMES}"
    )
    proximity_range: float = param(
        10.0, "distance at which the proximity score reaches 0", "m", 0.0, 500.0, open_low=True
    )

    def __post_init__(self) -> None:
        _one_of("pedestrian", "method", self.method, PEDESTRIAN_METHODS)
        for name in self.classes:
            _one_of("pedestrian", "classes", name, CLASS_NAMES)
        check_ranges(self, "pedestrian")


@dataclass(frozen=True)
class InteractionConfig:
    """The interaction score (:mod:`importance_node.scoring.interaction`).

    ``importance = max(removal, perturbation * attention, weight * interaction) +
    tie_break * exp(-d / tie_break_distance)``: the last term only orders objects the rest
    scores alike. ``attention = exp(-(d / attention_range)^2)`` (1 when
    ``attention_range`` is 0, as in the paper): a what-if conflict with an object far away
    matters less to a driver than the same one nearby; the removal score needs no such
    discount (a far object changes the plan only when it matters, e.g. the leader).
    ``queue``: an object queued ahead in the ego's lane (centre within ``queue_lateral``
    of the path, heading along it) keeps at least ``queue_decay`` times the importance
    of the queued object behind it (the ego's leader passes its leader's braking on).
    """

    enabled: bool = param(True, "interaction score (continuous closeness) on/off")
    weight: float = param(1.0, "weight of the interaction score in the max", "", 0.0, 1.0)
    gap_scale: float = param(
        2.0, "footprint gap scale of the closeness", "m", 0.0, 100.0, open_low=True
    )
    time_scale: float = param(3.0, "time scale of the closeness", "s", 0.0, 100.0, open_low=True)
    tie_break: float = param(1e-3, "weight of the distance tie-break term", "", 0.0, 0.1)
    tie_break_distance: float = param(
        30.0, "distance scale of the tie-break term", "m", 0.0, 1000.0, open_low=True
    )
    attention_range: float = param(
        25.0, "distance scale of the attention on the perturbation score (0: off)", "m",
        0.0, 1000.0,
    )  # fmt: skip
    queue: bool = param(True, "importance passes along a queue ahead in the ego's lane")
    queue_decay: float = param(0.8, "share of importance kept per queued object", "", 0.0, 1.0)
    queue_lateral: float = param(
        1.75, "lateral distance from the path of a queued object", "m", 0.0, 20.0, open_low=True
    )

    def __post_init__(self) -> None:
        check_ranges(self, "interaction")


@dataclass(frozen=True)
class NormalizationConfig:
    """Live normalisation constants (calibrated offline by ``importance calibrate``).

    removal -> ``clip(raw / removal_max, 0, 1)``; perturbation ->
    ``clip((raw - perturbation_min) / (perturbation_max - perturbation_min), 0, 1)``.
    """

    removal_max: float = param(
        30.0, "raw removal score mapped to 1 (calibrated)", "", 0.0, 1e6, open_low=True
    )
    perturbation_min: float = param(
        -20.0, "raw perturbation score mapped to 0 (calibrated)", "", -1e6, 1e6
    )
    perturbation_max: float = param(
        0.0, "raw perturbation score mapped to 1 (> perturbation_min)", "", -1e6, 1e6
    )

    def __post_init__(self) -> None:
        check_ranges(self, "normalization")
        if self.perturbation_max <= self.perturbation_min:
            raise ValueError("normalization.perturbation_max must exceed perturbation_min")


@dataclass(frozen=True)
class HistoryConfig:
    """Object histories keyed by id for velocity when the source gives none."""

    length: int = param(5, "entries kept per object id", "ticks", 2, 1000)
    max_age: float = param(1.0, "older entries are dropped", "s", 0.0, 60.0, open_low=True)

    def __post_init__(self) -> None:
        check_ranges(self, "history")


@dataclass(frozen=True)
class TrackingConfig:
    """Track coasting, as the tracking front-end of a driving stack does it.

    An object that leaves the object list is kept for up to ``coast_s`` after it was
    last in it: its box is predicted at its last velocity (constant velocity, heading
    kept), it owns no LiDAR points (no removal score), and it is scored like any other
    object with ``ObjectScore.unseen_s`` > 0. An id that comes back takes over its track
    again. 0 switches coasting off (the object is gone when the list drops it).
    """

    coast_s: float = param(
        0.7, "an object missing from the object list is kept, predicted, this long (0: off)",
        "s", 0.0, 5.0,
    )  # fmt: skip

    def __post_init__(self) -> None:
        check_ranges(self, "tracking")


@dataclass(frozen=True)
class InputConfig:
    """Input plausibility limits: objects beyond them are skipped with a reason."""

    max_range: float = param(150.0, "objects farther are skipped", "m", 0.0, 1e4, open_low=True)
    max_box_size: float = param(
        40.0, "objects with a larger box side are skipped", "m", 0.0, 1000.0, open_low=True
    )
    max_speed: float = param(80.0, "objects faster are skipped", "m/s", 0.0, 1000.0, open_low=True)

    def __post_init__(self) -> None:
        check_ranges(self, "input")


@dataclass(frozen=True)
class RoadConfig:
    """The road relation (:mod:`importance_node.scoring.road`), off by default.

    A vehicle on the route ahead (any lane), oncoming into it or entering it within
    ``entering_horizon`` scores at least ``*_weight * exp(-route distance / range)`` (an
    entering one also ``* exp(-time to the route / time_scale)``); one behind the ego or
    unrelated to the route has its interaction score scaled by ``unrelated_scale``. For
    related vehicles ``route_attention`` lifts the attention on the perturbation score
    towards 1; ``queue_range > 0`` fades what the queue passes on with route distance.
    """

    enabled: bool = param(False, "road relation score for vehicles on/off")
    on_route_lateral: float = param(
        5.0, "centre distance from the route line counted as on it (any lane)", "m",
        0.0, 50.0, open_low=True,
    )  # fmt: skip
    oncoming_lateral: float = param(
        9.0, "centre distance from the route line of oncoming traffic", "m", 0.0, 50.0,
        open_low=True,
    )  # fmt: skip
    min_speed: float = param(1.0, "slower objects count as standing", "m/s", 0.0, 20.0)
    ahead_range: float = param(
        80.0, "route length ahead the relation looks at", "m", 0.0, 1000.0, open_low=True
    )
    behind_range: float = param(30.0, "route length behind the ego", "m", 0.0, 1000.0)
    max_route_offset: float = param(
        10.0, "the route is ignored when the ego is farther from it", "m", 0.0, 100.0,
        open_low=True,
    )  # fmt: skip
    entering_horizon: float = param(
        5.0, "forecast horizon of an object entering the route", "s", 0.0, 30.0, open_low=True
    )
    range: float = param(
        30.0, "route distance scale of the relation score", "m", 0.0, 1000.0, open_low=True
    )
    time_scale: float = param(
        3.0, "time scale of an entering object's score", "s", 0.0, 100.0, open_low=True
    )
    ahead_weight: float = param(0.5, "score of a vehicle on the route at the ego", "", 0.0, 1.0)
    oncoming_weight: float = param(0.5, "score of an oncoming vehicle at the ego", "", 0.0, 1.0)
    entering_weight: float = param(0.6, "score of a vehicle entering now", "", 0.0, 1.0)
    unrelated_scale: float = param(
        1.0, "factor on the interaction score of unrelated vehicles", "", 0.0, 1.0
    )
    route_attention: float = param(
        1.0, "lifts the attention on a related vehicle's perturbation score to 1", "", 0.0, 1.0
    )
    queue_range: float = param(
        40.0, "route distance scale of what the queue passes on (0: not faded)", "m", 0.0, 1000.0
    )

    def __post_init__(self) -> None:
        check_ranges(self, "road")
        if self.oncoming_lateral < self.on_route_lateral:
            raise ValueError("road.oncoming_lateral must exceed (or equal) road.on_route_lateral")


@dataclass(frozen=True)
class CombinerConfig:
    """How an object's scores become its importance.

    ``rule`` (the default): the hand-set combination of :mod:`importance_node.scoring.combine`
    (the max of the counterfactual scores, pedestrians' proximity, the queue, the road
    relation when ``road.enabled``, the tie-break). ``learned``: a monotone logistic model
    over the same per-object features and the road relation
    (:mod:`importance_node.scoring.learned`), its weights and its flag threshold read
    from ``file`` (docs/combiner.md); ``threshold`` then applies to the rule only.
    """

    kind: str = param("rule", "combiner: rule (hand-set max) or learned (fitted model file)")
    file: str = param(
        "", "learned combiner's parameter file; '' = the installed config/combiner.yaml"
    )

    def __post_init__(self) -> None:
        _one_of("combiner", "kind", self.kind, COMBINER_KINDS)


@dataclass(frozen=True)
class EstimatorConfig:
    """The whole estimator configuration; see the module docstring for ablations.

    ``torch_threads``: torch intra-op threads set when an estimator is built (0 leaves
    torch's setting). The batched tensors are small, so one thread is fastest; more
    threads only add synchronisation, badly so on a busy machine (``importance bench``).
    """

    device: str = param("cpu", "torch device: cpu, cuda or cuda:N")
    torch_threads: int = param(
        1, "torch intra-op threads set by the estimator; 0 = leave torch's", "", 0, 256
    )
    threshold: float = param(
        0.5, "importance at or above which an object is important (calibrated)", "", 0.0, 1.0
    )
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    removal: RemovalConfig = field(default_factory=RemovalConfig)
    perturbation: PerturbationConfig = field(default_factory=PerturbationConfig)
    pedestrian: PedestrianConfig = field(default_factory=PedestrianConfig)
    interaction: InteractionConfig = field(default_factory=InteractionConfig)
    normalization: NormalizationConfig = field(default_factory=NormalizationConfig)
    history: HistoryConfig = field(default_factory=HistoryConfig)
    tracking: TrackingConfig = field(default_factory=TrackingConfig)
    input: InputConfig = field(default_factory=InputConfig)
    road: RoadConfig = field(default_factory=RoadConfig)
    combiner: CombinerConfig = field(default_factory=CombinerConfig)

    def __post_init__(self) -> None:
        if not (self.device == "cpu" or self.device.startswith("cuda")):
            raise ValueError(f"device must be 'cpu' or 'cuda[:N]', got {self.device!r}")
        check_ranges(self, "")

    def to_flat(self) -> dict[str, FlatValue]:
        """All leaves as ``{"section.name": value}`` (tuples become lists)."""
        return flatten(self, "")

    @classmethod
    def from_flat(cls, values: Mapping[str, Any]) -> EstimatorConfig:
        """Build from dotted keys; missing keys keep defaults, unknown keys raise."""
        return cls().replace_flat(values)

    def replace_flat(
        self, values: Mapping[str, Any] | None = None, /, **kwargs: Any
    ) -> EstimatorConfig:
        """A copy with the given dotted keys changed (``replace_flat(**{"a.b": 1})``)."""
        merged = {**(values or {}), **kwargs}
        defaults = self.to_flat()
        unknown = sorted(set(merged) - set(defaults))
        if unknown:
            raise ValueError(f"unknown configuration keys: {', '.join(unknown)}")
        flat = dict(defaults)
        for key, value in merged.items():
            flat[key] = coerce(key, value, defaults[key])
        built: EstimatorConfig = build(type(self), flat, "")
        return built


# The paper's method (the authors' code): every addition off, the settings the shipped
# estimator tunes back at the paper's values. Applied over the defaults and calibration.
PRESETS: dict[str, dict[str, FlatValue]] = {
    "paper": {
        "perturbation.conflict_geometry": "centre",
        "perturbation.speed_up_delta": 0.0,
        "perturbation.turn_forecast": False,
        "planner.yield_to_crossing": False,
        "interaction.enabled": False,
        "interaction.weight": 0.5,
        "interaction.attention_range": 0.0,
        "interaction.queue": False,
        "pedestrian.method": "proximity",
        "pedestrian.proximity_range": 20.0,
        "road.enabled": False,
        "combiner.kind": "rule",
        "tracking.coast_s": 0.0,
    },
}


def preset_values(name: str) -> dict[str, FlatValue]:
    """The flat keys preset ``name`` sets (``""``: none, the shipped estimator).

    :raises ValueError: for an unknown preset.
    """
    if name == "":
        return {}
    if name not in PRESETS:
        raise ValueError(f"preset must be '' or one of {sorted(PRESETS)}, got {name!r}")
    return dict(PRESETS[name])


def preset_config(name: str) -> EstimatorConfig:
    """:class:`EstimatorConfig` defaults with preset ``name`` applied (``"paper"``: the
    paper's method)."""
    return EstimatorConfig().replace_flat(preset_values(name))
