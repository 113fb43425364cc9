"""Frozen inputs and outputs of one estimator tick.

Frames and units (REP 103):

* **world frame**: the odometry frame (``map`` for CARLA), x east, y north, z up [m].
* **ego frame**: origin at the ego's odometry pose (``base_link``/``ego_vehicle``),
  x forward, y left, z up [m]. Everything an estimator tick consumes is in the ego frame
  except the ego pose and the route, which are in the world frame.
* time stamps are integer nanoseconds; durations in seconds.

Object boxes are 3D oriented boxes ``[x, y, z, length, width, height, yaw]`` with
``(x, y, z)`` the **box centre** (not the bottom), sizes full extents, ``yaw`` [rad]
about z in the ego frame. Velocities are the object's ground velocity (relative to the
world, not to the ego) expressed in ego-frame axes [m/s].
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


class InvalidInputError(ValueError):
    """A tick input the estimator refuses; the message says which field and why."""


class ObjectClass(IntEnum):
    """Object classes; values equal ``importance_msgs/ObjectImportance`` constants."""

    UNKNOWN = 0
    VEHICLE = 1
    PEDESTRIAN = 2
    CYCLIST = 3


class Cause(IntEnum):
    """What produced an object's score; values equal ``importance_msgs`` constants."""

    NONE = 0
    REMOVAL = 1
    OBJECT_FORECAST = 2
    OBJECT_HARD_STOP = 3
    OBJECT_SPEED_UP = 4
    OBJECT_LANE_CHANGE_LEFT = 5
    OBJECT_LANE_CHANGE_RIGHT = 6
    EGO_HARD_STOP = 7
    EGO_SPEED_UP = 8
    EGO_LANE_CHANGE_LEFT = 9
    EGO_LANE_CHANGE_RIGHT = 10
    PROXIMITY = 11
    ROUTE_AHEAD = 12
    ROUTE_ONCOMING = 13
    ROUTE_ENTERING = 14


class BoxIndex(IntEnum):
    """Columns of an object box array of shape (M, 7)."""

    X = 0
    Y = 1
    Z = 2
    LENGTH = 3
    WIDTH = 4
    HEIGHT = 5
    YAW = 6


# The planar position columns of a box or a pose: ``array[..., XY]`` is ``[x, y]``.
XY = slice(BoxIndex.X, BoxIndex.Y + 1)


class PoseIndex(IntEnum):
    """Columns of a planar pose ``[x, y, yaw]``."""

    X = 0
    Y = 1
    YAW = 2


@dataclass(frozen=True)
class EgoState:
    """The ego's state at the tick.

    :param pose: (3,) ``[x, y, yaw]`` of the ego frame in the world frame [m, m, rad].
    :param speed: [m/s] forward speed (signed; negative when reversing).
    :param yaw_rate: [rad/s] about z.
    :param z: [m] height of the ego frame origin in the world frame.
    """

    pose: FloatArray
    speed: float
    yaw_rate: float = 0.0
    z: float = 0.0


@dataclass(frozen=True)
class Objects:
    """The objects of one tick, all arrays aligned with ``ids``.

    :param ids: M unique object ids as strings (uint32 ids and UUIDs are stringified).
    :param classes: (M,) int64 :class:`ObjectClass` values.
    :param boxes: (M, 7) float64, see :class:`BoxIndex`, in the ego frame.
    :param velocities: (M, 2) float64 ground velocity in ego axes [m/s]; rows of NaN where
        the source gives no velocity (the estimator then uses its own history).
    """

    ids: tuple[str, ...]
    classes: npt.NDArray[np.int64]
    boxes: FloatArray
    velocities: FloatArray

    @staticmethod
    def empty() -> Objects:
        return Objects(
            ids=(),
            classes=np.zeros(0, dtype=np.int64),
            boxes=np.zeros((0, 7)),
            velocities=np.zeros((0, 2)),
        )

    def __len__(self) -> int:
        return len(self.ids)


@dataclass(frozen=True)
class TickInput:
    """Everything one tick needs; the estimator reads no clock and no global state.

    :param stamp_ns: stamp of the LiDAR sweep the tick is computed from [ns].
    :param points: (N, 3) or (N, 4) float32 LiDAR points ``x, y, z[, intensity]`` in the
        ego frame [m]. N may be 0.
    :param ego: ego state at ``stamp_ns``.
    :param objects: objects at ``stamp_ns``.
    :param route: optional (R, 2) float64 polyline of the ego's route in the world frame [m].
    """

    stamp_ns: int
    points: npt.NDArray[np.float32]
    ego: EgoState
    objects: Objects
    route: FloatArray | None = None


@dataclass(frozen=True)
class ObjectScore:
    """The estimator's verdict on one object.

    ``removal_raw`` is the plan deviation [m] (NaN when the object had no LiDAR point in
    its grown box, so no removal score, or removal is disabled); ``perturbation_raw`` is
    ``-index`` of the earliest conflict, ``-K`` when none (the authors' convention, before
    normalisation), NaN when the perturbations were not evaluated (disabled, or no
    velocity known for the object yet).
    ``removal`` and ``perturbation`` are the live-normalised scores in [0, 1].
    ``skipped`` holds a reason when the object could not be scored (its scores are then 0
    and ``importance`` is 0).
    ``conflict_index`` is the waypoint index of the earliest conflict (-1 when none) and
    ``time_to_conflict`` its time ``(index + 1) * plan_dt`` [s] (NaN when none);
    ``distance`` is the 2D distance from the ego origin to the box centre [m].
    ``object_variant`` / ``ego_variant`` name the two members of the conflicting pair
    (``OBJECT_FORECAST`` / ``NONE`` for the unperturbed ones; ``NONE`` when no conflict).
    ``interaction`` is the weighted interaction score that enters the max, in [0, 1] (0
    when ``interaction.enabled`` is off), ``interaction_raw`` its raw value (0 when off).
    ``unseen_s`` is 0 for an object of the tick's object list; > 0 for a coasted track
    (``tracking.coast_s``): the seconds since it was last in the list, its box predicted
    at its last velocity and no LiDAR points its own (no removal score).
    """

    id: str
    object_class: ObjectClass
    importance: float
    important: bool
    removal: float
    perturbation: float
    removal_raw: float
    perturbation_raw: float
    proximity: float
    cause: Cause
    conflict_index: int
    time_to_conflict: float
    distance: float
    skipped: str | None = None
    object_variant: Cause = Cause.NONE
    ego_variant: Cause = Cause.NONE
    interaction: float = 0.0
    interaction_raw: float = 0.0
    unseen_s: float = 0.0

    @property
    def coasted(self) -> bool:
        """True for a track kept while missing from the object list (predicted box)."""
        return self.unseen_s > 0.0


@dataclass(frozen=True)
class Explanation:
    """Trajectories behind one object's score, in the ego frame [m].

    :param removal_plan: (K, 2) ego plan with the object's points removed, or None.
    :param object_trajectory: (K, 2) the object variant that conflicted, or None.
    :param ego_trajectory: (K, 2) the ego variant that conflicted, or None.
    """

    removal_plan: FloatArray | None = None
    object_trajectory: FloatArray | None = None
    ego_trajectory: FloatArray | None = None


@dataclass(frozen=True)
class ImportanceResult:
    """Output of one tick.

    :param stamp_ns: the input's stamp.
    :param scores: one :class:`ObjectScore` per input object, in input order, then one
        per coasted track (``unseen_s`` > 0), in the order of ``coasted``.
    :param ego_plan: (K, 2) factual ego plan in the ego frame [m], waypoint k at
        ``(k + 1) * dt``.
    :param plan_dt: [s] waypoint spacing.
    :param threshold: importance threshold used for ``important``.
    :param explanations: per object id, the trajectories behind its score.
    :param diagnostics: human-readable notes about rejected or skipped input.
    :param timings_ms: stage name -> wall time [ms], measured by the caller-supplied timer
        only if one was passed to the estimator (the core reads no clock otherwise).
    :param coasted: the coasted tracks' predicted boxes (ego frame) and velocities, for
        a publisher that needs their boxes (the input objects do not have them).
    """

    stamp_ns: int
    scores: tuple[ObjectScore, ...]
    ego_plan: FloatArray
    plan_dt: float
    threshold: float
    explanations: dict[str, Explanation] = field(default_factory=dict)
    diagnostics: tuple[str, ...] = ()
    timings_ms: dict[str, float] = field(default_factory=dict)
    coasted: Objects = field(default_factory=Objects.empty)
