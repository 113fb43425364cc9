"""Estimator configuration: frozen dataclasses, flat-mappable with dotted keys.

Every leaf is a ``bool``, ``int``, ``float``, ``str`` or a tuple of ``str`` so that the
ROS node can declare each key of :meth:`EstimatorConfig.to_flat` as a parameter and a
YAML file can mirror the keys one for one. Defaults follow the authors' code
(``paper_official_code.md``); the paper's text variants are options. Units: metres,
seconds, m/s, m/s^2 unless a key says otherwise.

Paper ablations as configurations (all other keys at their defaults):

* removal only: ``perturbation.enabled = False``
* perturbations only: ``removal.enabled = False``
* without hard stop: ``perturbation.hard_stop = False``
* without speed-up: ``perturbation.speed_up = False``
* without lane change: ``perturbation.lane_change = False``
* without ego perturbations: ``perturbation.perturb_ego = False``
* without index weighting: ``perturbation.index_weighting = False``

Additions beyond the paper, each off by default (so the defaults are the paper's method;
``config/improved.yaml`` switches them on, :mod:`importance_lab.evaluation.variants` has
one ablation row per switch):

* ``perturbation.conflict_geometry = "footprint"``: conflicts by oriented-box gap
  (``static_gap`` / ``moving_gap``) at first contact instead of centre distance;
* ``perturbation.speed_up_delta > 0``: the speed-up adds this speed, so a stopped agent
  (object or ego) sped up actually moves (the ego along its path);
* ``interaction.enabled``: a continuous footprint / time closeness score joins the max,
  so no object ties at zero (:mod:`importance_node.scoring.interaction`);
* ``planner.yield_to_crossing``: the planner also stops for objects whose forecast
  crosses its path ahead of it (junction foes), not only for points in its corridor;
* ``perturbation.turn_forecast``: objects turning (yaw rate from their history) are
  forecast on a circle arc instead of a straight line;
* ``interaction.queue``: importance passes along a queue in the ego's lane.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from importance_node.core.flat import FlatValue, build, coerce, flatten

PLANNER_KINDS = ("idm", "torchscript")
REMOVAL_NORMS = ("frobenius", "squared")
CONFLICT_GEOMETRIES = ("centre", "footprint")
PEDESTRIAN_METHODS = ("proximity", "counterfactual", "max")
CLASS_NAMES = ("unknown", "vehicle", "pedestrian", "cyclist")


def _positive(section: str, name: str, value: float) -> None:
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{section}.{name} must be a finite number > 0, got {value!r}")


def _non_negative(section: str, name: str, value: float) -> None:
    if not (math.isfinite(value) and value >= 0):
        raise ValueError(f"{section}.{name} must be a finite number >= 0, got {value!r}")


def _one_of(section: str, name: str, value: str, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise ValueError(f"{section}.{name} must be one of {allowed}, got {value!r}")


_PLANNER_POSITIVE = (
    "dt",
    "target_speed",
    "max_speed",
    "max_accel",
    "comfort_decel",
    "max_decel",
    "headway",
    "exponent",
    "ego_length",
    "ego_width",
    "range",
    "path_step",
    "route_max_offset",
    "max_obstacle_height",
)


@dataclass(frozen=True)
class PlannerConfig:
    """Ego planner: route/heading following with IDM speed control against the LiDAR.

    IDM values from PDM-Closed (min gap 1 m, headway 1.5 s, a_max 1.5, b 3.0) with the
    usual exponent 4 (PDM-Lite, HighwayEnv); ``max_decel`` caps braking (CARLA cars brake
    at about 8 m/s^2) so a sudden obstacle still stops the plan.
    """

    kind: str = "idm"
    model_path: str = ""
    steps: int = 20
    dt: float = 0.25
    target_speed: float = 8.0
    keep_current_speed: bool = True
    max_speed: float = 30.0
    max_accel: float = 1.5
    comfort_decel: float = 3.0
    max_decel: float = 8.0
    min_gap: float = 1.0
    headway: float = 1.5
    exponent: float = 4.0
    substeps: int = 5
    ego_length: float = 4.9
    ego_width: float = 2.1
    corridor_margin: float = 0.3
    range: float = 60.0
    ground_clearance: float = 0.3
    max_obstacle_height: float = 2.5
    path_step: float = 1.0
    route_max_offset: float = 10.0
    route_join_distance: float = 3.0
    yield_to_crossing: bool = False
    yield_margin: float = 1.0
    yield_time: float = 1.0

    def __post_init__(self) -> None:
        s = "planner"
        _one_of(s, "kind", self.kind, PLANNER_KINDS)
        if self.kind == "torchscript" and not self.model_path:
            raise ValueError(
                "planner.model_path must name a TorchScript file for kind=torchscript"
            )
        for name in ("steps", "substeps"):
            if getattr(self, name) < 1:
                raise ValueError(f"planner.{name} must be >= 1, got {getattr(self, name)}")
        for name in _PLANNER_POSITIVE:
            _positive(s, name, getattr(self, name))
        for name in ("min_gap", "corridor_margin", "ground_clearance", "route_join_distance",
                     "yield_margin", "yield_time"):  # fmt: skip
            _non_negative(s, name, getattr(self, name))
        if self.max_obstacle_height <= self.ground_clearance:
            raise ValueError("planner.max_obstacle_height must exceed planner.ground_clearance")


@dataclass(frozen=True)
class RemovalConfig:
    """Removal counterfactual: drop the points in each object's box grown by ``margin``.

    ``ground_points``: whether ground returns (``z <= planner.ground_clearance``) inside
    a grown box count as the object's points. The authors' box test (1 m margin on every
    axis, from the actor's origin) includes them; the default here does not, because
    then every object on a visible road would count as LiDAR-visible (an occluded car
    would get a removal score) and the planner ignores ground returns anyway.
    """

    enabled: bool = True
    margin: float = 1.0
    min_points: int = 1
    ground_points: bool = False
    norm: str = "frobenius"
    grid_cell: float = 2.0

    def __post_init__(self) -> None:
        _non_negative("removal", "margin", self.margin)
        _positive("removal", "grid_cell", self.grid_cell)
        _one_of("removal", "norm", self.norm, REMOVAL_NORMS)
        if self.min_points < 1:
            raise ValueError(f"removal.min_points must be >= 1, got {self.min_points}")


@dataclass(frozen=True)
class PerturbationConfig:
    """Object and ego trajectory perturbations and the conflict test.

    ``hard_stop_index`` is the waypoint the stopped agent is frozen at (the authors'
    code: 1, i.e. 0.5 s; the paper's text: 0). ``static_speed`` separates a static agent
    (threshold ``static_distance``) from a moving one (``moving_distance``); 0.8 m/s is
    the authors' 0.2 m per 0.25 s step. Distances are between centres, as in their code.
    """

    enabled: bool = True
    perturb_objects: bool = True
    perturb_ego: bool = True
    hard_stop: bool = True
    speed_up: bool = True
    lane_change: bool = True
    index_weighting: bool = True
    speed_up_factor: float = 1.25
    hard_stop_index: int = 1
    lane_width: float = 3.0
    lane_change_angle_deg: float = 45.0
    lane_change_delay: float = 0.2
    static_distance: float = 1.0
    moving_distance: float = 2.5
    static_speed: float = 0.8
    min_heading_speed: float = 0.5
    conflict_geometry: str = "centre"
    static_gap: float = 0.3
    moving_gap: float = 0.5
    speed_up_delta: float = 0.0
    turn_forecast: bool = False
    max_yaw_rate: float = 0.6

    def __post_init__(self) -> None:
        s = "perturbation"
        for name in ("speed_up_factor", "lane_width", "static_distance", "moving_distance"):
            _positive(s, name, getattr(self, name))
        _positive(s, "max_yaw_rate", self.max_yaw_rate)
        for name in ("lane_change_delay", "static_speed", "min_heading_speed", "speed_up_delta"):
            _non_negative(s, name, getattr(self, name))
        _one_of(s, "conflict_geometry", self.conflict_geometry, CONFLICT_GEOMETRIES)
        for name in ("static_gap", "moving_gap"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"perturbation.{name} must be finite")
        if not 0.0 < self.lane_change_angle_deg < 90.0:
            raise ValueError("perturbation.lane_change_angle_deg must be in (0, 90)")
        if self.hard_stop_index < 0:
            raise ValueError("perturbation.hard_stop_index must be >= 0")


@dataclass(frozen=True)
class PedestrianConfig:
    """Pedestrians (and, as in the authors' code, cyclists) scored by proximity."""

    method: str = "proximity"
    classes: tuple[str, ...] = ("pedestrian", "cyclist")
    proximity_range: float = 20.0

    def __post_init__(self) -> None:
        _one_of("pedestrian", "method", self.method, PEDESTRIAN_METHODS)
        for name in self.classes:
            _one_of("pedestrian", "classes", name, CLASS_NAMES)
        _positive("pedestrian", "proximity_range", self.proximity_range)


@dataclass(frozen=True)
class InteractionConfig:
    """The interaction score (:mod:`importance_node.scoring.interaction`), off by default.

    ``importance = max(counterfactual, weight * interaction) + tie_break * exp(-d /
    tie_break_distance)``: the last term only orders objects the rest scores alike.
    ``queue``: an object queued ahead in the ego's lane (centre within ``queue_lateral``
    of the path, heading along it) keeps at least ``queue_decay`` times the importance
    of the queued object behind it (the ego's leader passes its leader's braking on).
    """

    enabled: bool = False
    weight: float = 0.5
    gap_scale: float = 2.0
    time_scale: float = 3.0
    tie_break: float = 1e-3
    tie_break_distance: float = 30.0
    queue: bool = False
    queue_decay: float = 0.8
    queue_lateral: float = 1.75

    def __post_init__(self) -> None:
        _positive("interaction", "queue_lateral", self.queue_lateral)
        if not 0.0 <= self.queue_decay <= 1.0:
            raise ValueError("interaction.queue_decay must be in [0, 1]")
        for name in ("gap_scale", "time_scale", "tie_break_distance"):
            _positive("interaction", name, getattr(self, name))
        for name in ("weight", "tie_break"):
            _non_negative("interaction", name, getattr(self, name))
        if self.weight > 1.0 or self.tie_break > 0.1:
            raise ValueError("interaction.weight must be <= 1 and tie_break <= 0.1")


@dataclass(frozen=True)
class NormalizationConfig:
    """Live normalisation constants (calibrated offline by ``importance calibrate``).

    removal -> ``clip(raw / removal_max, 0, 1)``; perturbation ->
    ``clip((raw - perturbation_min) / (perturbation_max - perturbation_min), 0, 1)``.
    """

    removal_max: float = 30.0
    perturbation_min: float = -20.0
    perturbation_max: float = 0.0

    def __post_init__(self) -> None:
        _positive("normalization", "removal_max", self.removal_max)
        if not (math.isfinite(self.perturbation_min) and math.isfinite(self.perturbation_max)):
            raise ValueError("normalization.perturbation_min/max must be finite")
        if self.perturbation_max <= self.perturbation_min:
            raise ValueError("normalization.perturbation_max must exceed perturbation_min")


@dataclass(frozen=True)
class HistoryConfig:
    """Object histories keyed by id for velocity when the source gives none."""

    length: int = 5
    max_age: float = 1.0

    def __post_init__(self) -> None:
        if self.length < 2:
            raise ValueError(f"history.length must be >= 2, got {self.length}")
        _positive("history", "max_age", self.max_age)


@dataclass(frozen=True)
class InputConfig:
    """Input plausibility limits: objects beyond them are skipped with a reason."""

    max_range: float = 150.0
    max_box_size: float = 40.0
    max_speed: float = 80.0

    def __post_init__(self) -> None:
        for name in ("max_range", "max_box_size", "max_speed"):
            _positive("input", name, getattr(self, name))


@dataclass(frozen=True)
class EstimatorConfig:
    """The whole estimator configuration; see the module docstring for ablations.

    ``torch_threads``: torch intra-op threads set when an estimator is built (0 leaves
    torch's setting). The batched tensors are small, so one thread is fastest; more
    threads only add synchronisation, badly so on a busy machine (``importance bench``).
    """

    device: str = "cpu"
    torch_threads: int = 1
    threshold: float = 0.5
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    removal: RemovalConfig = field(default_factory=RemovalConfig)
    perturbation: PerturbationConfig = field(default_factory=PerturbationConfig)
    pedestrian: PedestrianConfig = field(default_factory=PedestrianConfig)
    interaction: InteractionConfig = field(default_factory=InteractionConfig)
    normalization: NormalizationConfig = field(default_factory=NormalizationConfig)
    history: HistoryConfig = field(default_factory=HistoryConfig)
    input: InputConfig = field(default_factory=InputConfig)

    def __post_init__(self) -> None:
        if not (self.device == "cpu" or self.device.startswith("cuda")):
            raise ValueError(f"device must be 'cpu' or 'cuda[:N]', got {self.device!r}")
        if self.torch_threads < 0:
            raise ValueError(
                f"torch_threads must be >= 0 (0: leave torch's), got {self.torch_threads}"
            )
        if not (math.isfinite(self.threshold) and 0.0 <= self.threshold <= 1.0):
            raise ValueError(f"threshold must be in [0, 1], got {self.threshold!r}")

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
