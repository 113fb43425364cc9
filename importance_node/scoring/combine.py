"""From raw counterfactual results to normalised scores, importance and cause."""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from importance_node.core.batch import BoolArray, IntArray, RawScores
from importance_node.core.config import EstimatorConfig
from importance_node.core.types import Cause, FloatArray
from importance_node.scoring.learned import (
    COUNTERFACTUAL,
    FEATURES,
    PAIR,
    QUEUE,
    FeatureInputs,
    LearnedCombiner,
    features,
)
from importance_node.scoring.perturbation import pair_cause
from importance_node.scoring.road import RoadRelation


@dataclass(frozen=True)
class Combined:
    """Per-object (M,) arrays of the final scores."""

    importance: FloatArray
    removal: FloatArray
    perturbation: FloatArray
    perturbation_raw: FloatArray
    proximity: FloatArray
    causes: list[Cause]
    interaction: FloatArray | None = None
    features: FloatArray | None = None  # (M, F) of the learned combiner, else None


def perturbation_raw(index: IntArray, steps: int, index_weighting: bool) -> FloatArray:
    """``-index`` of the earliest conflict, ``-K`` for none, NaN where not evaluated.

    Without index weighting every conflict scores 0 (the maximum), as in the ablation.
    """
    hit = (index >= 0) & (index < steps)
    value = 0.0 - index.astype(np.float64) if index_weighting else np.zeros(len(index))
    out = np.where(hit, value, -float(steps))
    return np.where(index < 0, np.nan, out)


def normalize(
    removal_raw: FloatArray, pert_raw: FloatArray, config: EstimatorConfig
) -> tuple[FloatArray, FloatArray]:
    """Live normalisation with the fixed constants of ``config.normalization``."""
    nc = config.normalization
    removal = np.clip(np.nan_to_num(removal_raw, nan=0.0) / nc.removal_max, 0.0, 1.0)
    span = nc.perturbation_max - nc.perturbation_min
    pert = np.clip((pert_raw - nc.perturbation_min) / span, 0.0, 1.0)
    return removal, np.nan_to_num(pert, nan=0.0)


def along_queue(
    importance: FloatArray, queue: IntArray, decay: float
) -> tuple[FloatArray, BoolArray]:
    """Each queued object keeps at least ``decay`` x the importance of the one behind it;
    also which objects took their importance from the queue."""
    out = importance.copy()
    for behind, ahead in itertools.pairwise(queue.tolist()):
        out[ahead] = max(out[ahead], decay * out[behind])
    return out, np.asarray(out > importance, dtype=bool)


def combine(
    raw: RawScores, distance: FloatArray, is_pedestrian: BoolArray, config: EstimatorConfig,
    road: RoadRelation | None = None, learned: Learned | None = None,
) -> Combined:  # fmt: skip
    """importance = max(normalised removal, normalised perturbation); pedestrians per
    ``pedestrian.method`` (proximity ``clip(1 - d / proximity_range, 0, 1)``).

    With ``interaction.attention_range`` the perturbation score fades with distance; with
    ``interaction.enabled`` the weighted interaction score joins the max and the
    tie-break term is added (see :class:`~importance_node.core.config.InteractionConfig`).
    With ``road`` (``road.enabled``) a vehicle's value is
    :meth:`~importance_node.scoring.road.RoadRelation.vehicle_value`. With ``learned``
    (``combiner.kind = learned``) the model of :mod:`importance_node.scoring.learned`
    replaces all of this (see :func:`combine_learned`).
    """
    steps = raw.plan.shape[0]
    p_raw = perturbation_raw(raw.conflict_index, steps, config.perturbation.index_weighting)
    removal, pert = normalize(raw.removal_raw, p_raw, config)
    ic = config.interaction
    attention = (
        np.exp(-np.square(distance / ic.attention_range)) if ic.attention_range > 0 else 1.0
    )
    # The plan change of a removal needs no discount: a far object changes the plan only
    # when it matters (e.g. the leader); a conflict in a what-if far away is less pressing.
    effect = np.maximum(removal, pert * attention)
    counterfactual = effect
    inter = None
    if ic.enabled and raw.interaction_raw is not None:
        inter = ic.weight * np.nan_to_num(raw.interaction_raw, nan=0.0)
        counterfactual = np.maximum(counterfactual, inter)
    proximity = np.clip(1.0 - distance / config.pedestrian.proximity_range, 0.0, 1.0)
    if learned is not None:
        parts = _Parts(
            removal, pert, p_raw, proximity, inter, np.broadcast_to(attention, pert.shape)
        )
        return combine_learned(raw, parts, distance, is_pedestrian, config, learned)
    method = config.pedestrian.method
    ped_value = proximity if method == "proximity" else counterfactual
    if method == "max":
        ped_value = np.maximum(counterfactual, proximity)
    vehicle = counterfactual
    if road is not None:
        vehicle = road.vehicle_value(np.maximum(removal, road.attention(attention) * pert), inter)
    importance = np.where(is_pedestrian, ped_value, vehicle)
    queued = np.zeros(len(importance), dtype=bool)
    if raw.queue is not None and len(raw.queue) > 1:
        before = importance
        importance, queued = along_queue(importance, raw.queue, config.interaction.queue_decay)
        if road is not None:
            importance, queued = road.fade_queue(before, importance)
    if ic.enabled:
        # Orders objects the rest scores alike (e.g. far ones): nearer first.
        importance = np.minimum(
            importance + ic.tie_break * np.exp(-distance / ic.tie_break_distance), 1.0
        )
    causes = []
    for i in range(len(importance)):
        by_proximity = is_pedestrian[i] and method != "counterfactual"
        if importance[i] <= 0.0:
            causes.append(Cause.NONE)
        elif by_proximity and (method == "proximity" or proximity[i] >= counterfactual[i]):
            causes.append(Cause.PROXIMITY)
        elif queued[i]:
            causes.append(Cause.PROXIMITY)  # passed on along the queue ahead
        elif road is not None and not is_pedestrian[i] and road.decides(i, effect, inter):
            causes.append(road.cause(i))  # the road relation alone
        elif inter is not None and inter[i] > effect[i]:
            causes.append(Cause.PROXIMITY)  # closeness in time and footprint
        elif removal[i] >= pert[i]:
            causes.append(Cause.REMOVAL)
        else:
            causes.append(pair_cause(int(raw.cause_object_code[i]), int(raw.cause_ego_code[i])))
    return Combined(importance, removal, pert, p_raw, proximity, causes, inter)


@dataclass(frozen=True)
class Learned:
    """The learned combiner's inputs beyond the rule's: the model, the road relation
    (computed whether or not ``road.enabled``) and the (M,) object speeds [m/s]."""

    model: LearnedCombiner
    road: RoadRelation
    speed: FloatArray


@dataclass(frozen=True)
class _Parts:
    """The normalised scores both combiners start from."""

    removal: FloatArray
    perturbation: FloatArray
    perturbation_raw: FloatArray
    proximity: FloatArray
    interaction: FloatArray | None
    attention: FloatArray


def combine_learned(
    raw: RawScores, parts: _Parts, distance: FloatArray, is_pedestrian: BoolArray,
    config: EstimatorConfig, learned: Learned,
) -> Combined:  # fmt: skip
    """importance = the learned model over :func:`~importance_node.scoring.learned.features`;
    each cause names the feature that contributed most (its counterfactual or relation)."""
    inter = parts.interaction if parts.interaction is not None else np.zeros(len(distance))
    effect = np.maximum(parts.removal, parts.perturbation * parts.attention)
    counterfactual = np.maximum(effect, inter)
    queued = counterfactual
    if raw.queue is not None and len(raw.queue) > 1:
        queued, _ = along_queue(counterfactual, raw.queue, config.interaction.queue_decay)
    x = FeatureInputs(parts.removal, parts.perturbation, parts.attention, inter,
                      counterfactual, queued, distance, parts.proximity,
                      np.asarray(is_pedestrian, dtype=bool), learned.speed)  # fmt: skip
    feats = features(x, learned.road)
    model = learned.model
    importance = model.importance(feats)
    contributions = model.contributions(feats)
    causes = []
    for i in range(len(importance)):
        top = model.top_feature(contributions[i])
        source = FEATURES[top].cause if top >= 0 else Cause.NONE
        if source == QUEUE:  # passed on along the queue ahead, else its own max
            source = Cause.PROXIMITY if queued[i] > counterfactual[i] else COUNTERFACTUAL
        if source == COUNTERFACTUAL:  # whichever of the three gave the max
            source = Cause.PROXIMITY if inter[i] > effect[i] else (
                Cause.REMOVAL if parts.removal[i] >= parts.perturbation[i] * parts.attention[i]
                else PAIR)  # fmt: skip
        if source == PAIR:
            source = pair_cause(int(raw.cause_object_code[i]), int(raw.cause_ego_code[i]))
        assert isinstance(source, Cause)  # every feature's source resolves to a Cause
        causes.append(source)
    return Combined(importance, parts.removal, parts.perturbation, parts.perturbation_raw,
                    parts.proximity, causes, parts.interaction, feats)  # fmt: skip
