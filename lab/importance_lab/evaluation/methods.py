"""The method rows of the paper's tables, computed from per-object records.

A :class:`ObjectRecord` is one labelled (not ignored) object at its annotation frame with
what the estimator (or the node) said about it. Each method turns the pooled list of
records of one table into one score per object:

* ``ours_live``: the importance the node publishes (live normalization, float32 as on the
  wire).
* ``ours_pooled``: the paper's dataset-pooled normalization of the raw scores
  (``RS / max RS``, min-max ``VS``, ``IS = max``, over the table's object set), with the
  authors' pedestrian inverse-distance fallback in the all-objects table
  (``get_consensus_score.py``; every labelled object counts as "in view").
* ``inverse_distance``: min-max of ``-distance`` (box centre to ego origin, ground plane).
* ``everything``: 1 for every object.
* ablation rows: ``ours_pooled`` on the records of an estimator run with one
  :class:`EstimatorConfig` switch changed (see :mod:`importance_lab.evaluation.variants`).

Object classes: the tables follow the authors' split, pedestrians-like = pedestrian and
cyclist (their bicycles are walkers), vehicles = vehicle and unknown.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
PEDESTRIAN_LIKE = frozenset({"pedestrian", "cyclist"})
# The authors' removal_distance_score sentinel for non-pedestrians (they use pixels; the
# value only has to dwarf every real distance, so metres work the same).
FAR_SENTINEL = 10000.0
PED_WEIGHT = 0.35 / 0.65


@dataclass(frozen=True)
class ObjectRecord:
    """One labelled object at its annotation frame.

    :param label: 1 important, 0 not (ignored objects never become records).
    :param object_class: label class, one of ``labels.CLASSES``.
    :param distance: [m] ground-plane distance of the box centre from the ego origin.
    :param importance: published importance in [0, 1] (float32-rounded).
    :param removal_raw: plan deviation [m]; NaN when the object had no LiDAR point.
        None when the source (a recording of the node) does not carry it.
    :param perturbation_raw: ``-index`` of the earliest conflict, ``-K`` when none; None
        when not available.
    :param marks: / ``annotators``: the label's marks out of N annotators.
    :param removal: ... ``time_to_conflict``: the rest of the verdict
        (:class:`~importance_lab.evaluation.records.ScoreDetails`); None from a recording.
    :param detected: False when perception missed the object at its annotation frame (a
        perturbed bag): no method saw it, so every method scores it 0 (:func:`scored`).
    """

    scene: str
    stamp_ns: int
    object_id: str
    object_class: str
    label: int
    distance: float
    importance: float
    removal_raw: float | None = None
    perturbation_raw: float | None = None
    marks: int | None = None
    annotators: int | None = None
    removal: float | None = None
    perturbation: float | None = None
    proximity: float | None = None
    interaction: float | None = None
    interaction_raw: float | None = None
    cause: str | None = None
    time_to_conflict: float | None = None
    unseen_s: float | None = None
    detected: bool = True


def scored(
    scorer: Callable[[list[ObjectRecord]], FloatArray], records: list[ObjectRecord]
) -> FloatArray:
    """``scorer`` over the detected records; 0 for the missed ones (kept, never dropped)."""
    seen = [i for i, r in enumerate(records) if r.detected]
    if len(seen) == len(records):
        return np.asarray(scorer(records), dtype=np.float64)
    out = np.zeros(len(records))
    if seen:
        out[seen] = scorer([records[i] for i in seen])
    return out


def minmax(values: FloatArray) -> FloatArray:
    """``(v - min) / (max - min)``; all zeros when the values are constant (no ranking)."""
    span = float(values.max() - values.min()) if values.size else 0.0
    if span <= 0.0:
        return np.zeros_like(values)
    return np.asarray((values - values.min()) / span)


def has_raw(records: list[ObjectRecord]) -> bool:
    """True when every record carries both raw scores (offline replay)."""
    return all(r.removal_raw is not None and r.perturbation_raw is not None for r in records)


def importance_score(records: list[ObjectRecord]) -> FloatArray:
    """IS = max(RS / max RS, minmax VS) over the records, raw scores pooled (paper), and
    the weighted interaction score where the records carry one (0 in the paper's method).

    A NaN raw score means the component was not computed for that object (no LiDAR point
    for removal, or the counterfactual switched off by an ablation); it contributes 0 and
    takes no part in the pooled max / min-max.
    """
    rs = np.array([r.removal_raw for r in records], dtype=np.float64)
    vs = np.array([r.perturbation_raw for r in records], dtype=np.float64)
    # The weighted interaction score (an addition, in [0, 1] already) joins the max as is.
    inter = np.array([r.interaction or 0.0 for r in records], dtype=np.float64)
    rs_norm, vs_norm = np.zeros_like(rs), np.zeros_like(vs)
    finite = np.isfinite(rs)
    rs_max = float(rs[finite].max()) if finite.any() else 0.0
    if rs_max > 0.0:
        rs_norm[finite] = rs[finite] / rs_max
    finite = np.isfinite(vs)
    vs_norm[finite] = minmax(vs[finite])
    return np.asarray(np.maximum(np.maximum(rs_norm, vs_norm), np.nan_to_num(inter)))


def pedestrian_fallback(records: list[ObjectRecord], score: FloatArray) -> FloatArray:
    """The authors' Table I rule: a pedestrian whose IS is below its distance term gets
    ``0.35/0.65 * minmax(-distance)`` (min-max over all objects) instead."""
    distance = np.array([r.distance for r in records], dtype=np.float64)
    pedestrian = np.array([r.object_class in PEDESTRIAN_LIKE for r in records])
    removal_distance = np.where(pedestrian, -distance, -FAR_SENTINEL)
    ped = minmax(removal_distance) * PED_WEIGHT
    closeness = minmax(-distance)
    return np.where(ped > score, closeness * PED_WEIGHT, score)


def ours_pooled(records: list[ObjectRecord], with_pedestrians: bool) -> FloatArray:
    """Pooled-normalized importance; the pedestrian fallback only where both classes mix."""
    score = importance_score(records)
    return pedestrian_fallback(records, score) if with_pedestrians else score


def ours_live(records: list[ObjectRecord]) -> FloatArray:
    return np.array([r.importance for r in records], dtype=np.float32).astype(np.float64)


def inverse_distance(records: list[ObjectRecord]) -> FloatArray:
    return minmax(-np.array([r.distance for r in records], dtype=np.float64))


def everything_important(records: list[ObjectRecord]) -> FloatArray:
    return np.ones(len(records))


def labels_of(records: list[ObjectRecord]) -> npt.NDArray[np.int64]:
    return np.array([r.label for r in records], dtype=np.int64)


def subset(records: list[ObjectRecord], split: str) -> list[ObjectRecord]:
    """Records of one split: ``all``, ``vehicles`` or ``pedestrians``."""
    if split == "all":
        return list(records)
    if split == "pedestrians":
        return [r for r in records if r.object_class in PEDESTRIAN_LIKE]
    if split == "vehicles":
        return [r for r in records if r.object_class not in PEDESTRIAN_LIKE]
    raise ValueError(f"unknown split {split!r}; use all, vehicles or pedestrians")
