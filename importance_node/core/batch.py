"""The scoring stage's input and output: one tick's valid objects as plain arrays."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from importance_node.core.types import FloatArray

BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.int64]


@dataclass(frozen=True)
class ScoringInput:
    """What the counterfactual scoring needs, for the M objects that were not skipped.

    :param points: (N, 3) float64 finite ego-frame LiDAR points [m].
    :param path: (S, 2) reference path in the ego frame, spaced ``path_step`` [m].
    :param speed: [m/s] ego speed, >= 0.
    :param boxes: (M, 7) boxes (centre) in the ego frame.
    :param velocities: (M, 2) ground velocities in ego axes [m/s], 0 where unknown.
    :param has_velocity: (M,) whether a velocity (source or history) is known.
    :param headings: (M, 2) unit directions each object's lane change starts from.
    :param yaw_rates: (M,) heading rates from the histories [rad/s] (0 where unknown),
        None unless ``perturbation.turn_forecast``.
    :param own_points: (M,) False for an object that owns no LiDAR points (a coasted
        track: what its predicted box holds is not known to be it): no removal
        counterfactual, and no point in its box takes its speed as the planner's
        leader; None: every object owns the points in its box.
    """

    points: FloatArray
    path: FloatArray
    path_step: float
    speed: float
    boxes: FloatArray
    velocities: FloatArray
    has_velocity: BoolArray
    headings: FloatArray
    yaw_rates: FloatArray | None = None
    own_points: BoolArray | None = None


@dataclass(frozen=True)
class RawScores:
    """Per-object raw counterfactual results, aligned with :class:`ScoringInput` objects.

    :param plan: (K, 2) factual ego plan.
    :param removal_raw: (M,) plan deviation [m]; NaN without a removal counterfactual.
    :param removal_plans: (M, K, 2) counterfactual plans (NaN rows where none).
    :param conflict_index: (M,) earliest conflict index, K when none, -1 when the
        perturbations were not evaluated for the object.
    :param object_code: (M,) variant code of the conflicting object trajectory.
    :param ego_code: (M,) variant code of the conflicting ego trajectory.
    :param cause_object_code: (M,) object variant code of the pair the cause names.
    :param cause_ego_code: (M,) ego variant code of the pair the cause names.
    :param object_traj: (M, K, 2) the conflicting object trajectory (NaN if none).
    :param ego_traj: (M, K, 2) the conflicting ego trajectory (NaN if none).
    :param interaction_raw: (M,) interaction score in (0, 1], None when switched off.
    :param queue: indices of the objects queued ahead in the ego's lane, nearest first,
        None unless ``interaction.queue``.
    """

    plan: FloatArray
    removal_raw: FloatArray
    removal_plans: FloatArray
    conflict_index: IntArray
    object_code: IntArray
    ego_code: IntArray
    cause_object_code: IntArray
    cause_ego_code: IntArray
    object_traj: FloatArray
    ego_traj: FloatArray
    interaction_raw: FloatArray | None = None
    queue: IntArray | None = None
