"""Every parameter of the node: the schema, defaults and validation (ROS-free).

The node declares them (:mod:`importance_node.ros.parameters`); offline replays read the
same schema, so a bag replayed offline is ticked with exactly the node's settings.

Two groups:

* node parameters (:data:`NODE_PARAMETERS`): topics, frames, LiDAR mount, synchronisation;
  topics and ``detections_type`` are read-only (fixed at start), the rest can change at
  run time;
* ``estimator.<key>`` for every key of ``EstimatorConfig().to_flat()``, changeable at run
  time (except the model file, :class:`~importance_node.core.config_meta.ParamInfo`'s
  ``read_only``); a change builds a new :class:`EstimatorConfig` (its validation is the
  check) and a new estimator (object histories restart).

Resolved defaults: the ``estimator.*`` defaults are ``EstimatorConfig``'s (the shipped
estimator), overlaid with the calibration file named by ``calibration_file``
(:func:`load_calibration`; by default the installed
``share/importance_node/config/calibration.yaml``, found with ament_index_python, else
the source tree's), then with the preset named by ``preset`` (``paper``: the paper's
method, :data:`importance_node.core.config.PRESETS`). Values given explicitly
(``--params-file``, ``-p``) still win, as for any ROS default. So ``ros2 run
importance_node estimator`` without arguments runs the shipped estimator calibrated, and
``importance eval`` / ``calibrate`` resolve the same way (:func:`resolved_values`).

``config/estimator.yaml`` mirrors these names and defaults one for one, except the
calibrated constants (:data:`CALIBRATED_KEYS`), which it lists as comments with their code
defaults so that it never overrides the calibration.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from importance_node.core.config import EstimatorConfig, preset_values
from importance_node.core.settings import DETECTION_TYPES, NodeSettings
from importance_node.package_files import config_file
from importance_node.params_file import read_params

ESTIMATOR_PREFIX = "estimator."


@dataclass(frozen=True)
class Spec:
    """One node parameter: default, description with unit, whether it is fixed at start."""

    default: Any
    description: str
    read_only: bool = False


NODE_PARAMETERS: dict[str, Spec] = {
    "lidar_topic": Spec("/carla/ego_vehicle/lidar", "sensor_msgs/PointCloud2 input", True),
    "odometry_topic": Spec("/carla/ego_vehicle/odometry", "nav_msgs/Odometry input", True),
    "objects_topic": Spec("/carla/ego_vehicle/objects", "object list input", True),
    "route_topic": Spec("/carla/ego_vehicle/waypoints", "nav_msgs/Path route; '' = none", True),
    "detections_type": Spec(
        "derived_object_msgs", f"object message family, one of {list(DETECTION_TYPES)}", True
    ),
    "ego_frame": Spec("", "ego frame id; '' = the odometry's child_frame_id"),
    "lidar.frame_id": Spec("ego_vehicle/lidar", "frame id of the LiDAR clouds"),
    "lidar.mount_xyz": Spec([0.0, 0.0, 2.4], "[m] LiDAR position in the ego frame"),
    "lidar.mount_rpy": Spec([0.0, 0.0, 0.0], "[rad] LiDAR roll, pitch, yaw in the ego frame"),
    "lidar.use_intensity": Spec(True, "pass the intensity field on to the estimator"),
    "lidar.rate": Spec(
        10.0, "[Hz] expected sweep rate: stale after 1/rate + sync.tolerance, gaps counted"
    ),
    "sync.tolerance": Spec(0.05, "[s] max |stamp difference| of odometry/objects to a sweep"),
    "sync.max_wait": Spec(0.2, "[s] how long a sweep waits for later odometry/objects"),
    "sync.queue": Spec(
        3, "sweeps kept for their tick; beyond, the oldest is dropped (1 = newest only)"
    ),
    "sync.time_jump_reset": Spec(
        2.0, "[s] a stamp step back, or forward beyond this, resets buffers once confirmed"
    ),
    "stale_timeout": Spec(1.0, "[s] an input silent this long is reported stale"),
    "require_objects": Spec(True, "skip a sweep that has no objects message in tolerance"),
    "publish_markers": Spec(True, "publish ~/markers"),
    "diagnostics_period": Spec(1.0, "[s] period of /diagnostics"),
    "hold_heap": Spec(
        True,
        "keep freed C heap memory mapped for the next tick (glibc; importance_node.heap)",
        True,
    ),
    "preset": Spec(
        "",
        "estimator preset over the defaults and the calibration: '' = the shipped "
        "estimator, 'paper' = the paper's method",
        True,
    ),
    "calibration_file": Spec(
        "",
        "parameter file whose estimator.* values become the defaults; '' = the installed "
        "config/calibration.yaml, 'none' = no calibration",
        True,
    ),
}
CALIBRATION_PARAMETER = "calibration_file"
PRESET_PARAMETER = "preset"
#: Keys of a calibration file that record where its constants come from (data for people
#: and for ``importance eval``'s overlap warning; no node declares them).
PROVENANCE_PREFIX = "calibration."
#: The keys ``importance calibrate`` fits (config/estimator.yaml leaves them to it).
CALIBRATED_KEYS = (
    "estimator.threshold",
    "estimator.normalization.removal_max",
    "estimator.normalization.perturbation_min",
    "estimator.normalization.perturbation_max",
)

DEFAULT_NODE_NAME = "importance_estimator"
POSITIVE = ("lidar.rate", "sync.tolerance", "sync.max_wait", "sync.time_jump_reset",
            "stale_timeout", "diagnostics_period")  # fmt: skip


def all_defaults() -> dict[str, Any]:
    """Every parameter name -> default (node parameters, then ``estimator.*``)."""
    values = {name: spec.default for name, spec in NODE_PARAMETERS.items()}
    for key, value in EstimatorConfig().to_flat().items():
        values[ESTIMATOR_PREFIX + key] = list(value) if isinstance(value, tuple) else value
    return values


@dataclass(frozen=True)
class Calibration:
    """The calibration the defaults come from.

    :param path: the file, or ``None`` when uncalibrated.
    :param values: its ``estimator.*`` values (typed and validated).
    :param note: one line for the start log.
    """

    path: Path | None
    values: dict[str, Any] = field(default_factory=dict)
    note: str = ""


def installed_calibration() -> Path | None:
    """The installed (else the source tree's) ``config/calibration.yaml``, or ``None``."""
    return config_file("calibration.yaml")


def load_calibration(setting: str, node: str = DEFAULT_NODE_NAME) -> Calibration:
    """The calibration named by the ``calibration_file`` parameter.

    :param setting: ``''`` (installed default), ``'none'``, or a path.
    :param node: the node's name, for files keyed by name rather than ``/**``.
    :raises ValueError: an explicit file that is missing, has no section for the node,
        or holds anything but valid ``estimator.*`` values.
    """
    if setting.strip().lower() == "none":
        return Calibration(None, {}, "calibration: none (calibration_file:=none), uncalibrated")
    path = installed_calibration() if setting == "" else Path(setting).expanduser()
    if path is None:
        return Calibration(None, {}, "calibration: no config/calibration.yaml installed, "
                                     "uncalibrated")  # fmt: skip
    if not path.is_file():
        raise ValueError(f"calibration_file: {path} does not exist")
    try:
        given = read_params(path, node)
    except OSError as exc:
        raise ValueError(f"calibration_file: {exc}") from exc
    given = without_provenance(given)
    others = sorted(k for k in given if not k.startswith(ESTIMATOR_PREFIX))
    if others:
        raise ValueError(f"calibration_file {path}: holds non-estimator keys {others}")
    try:
        config = EstimatorConfig.from_flat(
            {k[len(ESTIMATOR_PREFIX) :]: v for k, v in given.items()}
        )
    except ValueError as exc:
        raise ValueError(f"calibration_file {path}: {exc}") from exc
    flat = config.to_flat()
    values = {k: flat[k[len(ESTIMATOR_PREFIX) :]] for k in sorted(given)}
    shown = ", ".join(f"{k[len(ESTIMATOR_PREFIX) :]}={v:.6g}" for k, v in values.items()
                      if isinstance(v, float))  # fmt: skip
    return Calibration(path, values, f"calibration: {path} ({shown})")


def without_provenance(values: Mapping[str, Any]) -> dict[str, Any]:
    """``values`` without a calibration file's provenance keys (:data:`PROVENANCE_PREFIX`)."""
    return {k: v for k, v in values.items() if not k.startswith(PROVENANCE_PREFIX)}


def preset_defaults(name: str) -> dict[str, Any]:
    """The ``estimator.*`` values preset ``name`` sets (raises ValueError if unknown)."""
    try:
        values = preset_values(str(name))
    except ValueError as exc:
        raise ValueError(f"{PRESET_PARAMETER}: {exc}") from exc
    return {ESTIMATOR_PREFIX + k: v for k, v in values.items()}


def estimator_defaults(calibration: Calibration, preset: str) -> dict[str, Any]:
    """The ``estimator.*`` defaults the node declares: the code's, then the calibration's,
    then the preset's (explicit values still override them all)."""
    values = {k: v for k, v in all_defaults().items() if k.startswith(ESTIMATOR_PREFIX)}
    values.update(calibration.values)
    values.update(preset_defaults(preset))
    return {k: list(v) if isinstance(v, tuple) else v for k, v in values.items()}


def resolved_values(
    given: Mapping[str, Any], node: str = DEFAULT_NODE_NAME
) -> tuple[dict[str, Any], Calibration]:
    """Every parameter as the node resolves it: defaults, then the calibration named by
    ``given`` (or the installed one), then the preset named by ``given``, then ``given``
    itself (a calibration file's provenance keys in ``given`` are ignored, as ROS does).

    :raises ValueError: an undeclared key in ``given``, a bad calibration or preset.
    """
    given = without_provenance(given)
    values = all_defaults()
    unknown = sorted(set(given) - set(values))
    if unknown:
        raise ValueError(f"parameters the node does not declare: {', '.join(unknown)}")
    calibration = load_calibration(str(given.get(CALIBRATION_PARAMETER, "")), node)
    values.update(estimator_defaults(calibration, str(given.get(PRESET_PARAMETER, ""))))
    values.update(given)
    return values, calibration


def node_settings(values: Mapping[str, Any]) -> NodeSettings:
    """Typed node settings from parameter values.

    :raises ValueError: with the parameter's name and the reason.
    """
    for name in POSITIVE:
        v = float(values[name])
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be a finite number > 0, got {values[name]!r}")
    if values["detections_type"] not in DETECTION_TYPES:
        raise ValueError(f"detections_type must be one of {list(DETECTION_TYPES)}")
    xyz, rpy = (_triple(values, name) for name in ("lidar.mount_xyz", "lidar.mount_rpy"))
    if not values["lidar.frame_id"]:
        raise ValueError("lidar.frame_id must not be empty")
    if int(values["sync.queue"]) < 1:
        raise ValueError(f"sync.queue must be at least 1, got {values['sync.queue']}")
    return NodeSettings(
        lidar_topic=values["lidar_topic"],
        odometry_topic=values["odometry_topic"],
        objects_topic=values["objects_topic"],
        route_topic=values["route_topic"],
        detections_type=values["detections_type"],
        lidar_frame=values["lidar.frame_id"],
        lidar_mount_xyz=xyz,
        lidar_mount_rpy=rpy,
        ego_frame=values["ego_frame"],
        use_intensity=bool(values["lidar.use_intensity"]),
        lidar_period_ns=round(1e9 / float(values["lidar.rate"])),
        sync_tolerance_ns=round(float(values["sync.tolerance"]) * 1e9),
        sync_max_wait_s=float(values["sync.max_wait"]),
        sync_queue=int(values["sync.queue"]),
        time_jump_reset_ns=round(float(values["sync.time_jump_reset"]) * 1e9),
        stale_timeout_s=float(values["stale_timeout"]),
        require_objects=bool(values["require_objects"]),
        publish_markers=bool(values["publish_markers"]),
        diagnostics_period_s=float(values["diagnostics_period"]),
        hold_heap=bool(values["hold_heap"]),
    )


def _triple(values: Mapping[str, Any], name: str) -> tuple[float, float, float]:
    given = list(values[name])
    if len(given) != 3 or not all(math.isfinite(float(v)) for v in given):
        raise ValueError(f"{name} must have 3 numbers, all finite, got {given}")
    x, y, z = (float(v) for v in given)
    return x, y, z


def estimator_config(values: Mapping[str, Any]) -> EstimatorConfig:
    """:class:`EstimatorConfig` from the ``estimator.*`` values (raises ValueError)."""
    flat = {
        k[len(ESTIMATOR_PREFIX) :]: v for k, v in values.items() if k.startswith(ESTIMATOR_PREFIX)
    }
    return EstimatorConfig.from_flat(flat)
