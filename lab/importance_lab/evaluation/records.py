"""Turning one scene's per-object outputs at its annotation frames into labelled records.

Both sources, the offline replay and a recording of what the node published, reduce to
``{stamp_ns: {object_id: ObjectOutput}}``; :func:`scene_records` joins that with the
labels, drops ignored objects (paper rule) and raises :class:`MissingFrameError` /
:class:`MissingObjectError` naming the scene, stamp and ids that are not there.

A bag perturbed by a perception profile (:mod:`importance_lab.perception`) publishes other
ids than its labels name; its association (true id -> published id, None when missed)
joins them. A labelled object missed at its annotation frame is scored under the last id
perception published it with when the estimator's result there still holds that id (a
coasted track, ``tracking.coast_s``); otherwise it becomes a record scored 0 (``detected``
False), never a dropped one.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from importance_lab.bag.labels import SceneLabels
from importance_lab.evaluation.errors import MissingFrameError, MissingObjectError
from importance_lab.evaluation.methods import ObjectRecord


@dataclass(frozen=True)
class ScoreDetails:
    """The rest of an object's verdict (offline replay only), for records and the gallery.

    :param removal: / ``perturbation`` / ``proximity`` / ``interaction``: live-normalised
        components in [0, 1]; ``interaction_raw`` the raw interaction score (0 when off).
    :param cause: the :class:`~importance_node.core.types.Cause` name, lower case.
    :param time_to_conflict: [s], NaN when no conflict.
    :param unseen_s: 0, or for a coasted track the seconds since perception last
        published it (its box predicted).
    """

    removal: float
    perturbation: float
    proximity: float
    interaction: float
    interaction_raw: float
    cause: str
    time_to_conflict: float
    unseen_s: float = 0.0


@dataclass(frozen=True)
class ObjectOutput:
    """What the estimator said about one object at one frame.

    :param distance: [m] ground-plane distance of the box centre from the ego origin.
    :param importance: as published (float32 on the wire).
    :param removal_raw: plan deviation [m], NaN without LiDAR points; None if unknown.
    :param perturbation_raw: ``-index`` of the earliest conflict; None if unknown.
    """

    distance: float
    importance: float
    removal_raw: float | None = None
    perturbation_raw: float | None = None
    details: ScoreDetails | None = None


FrameOutputs = dict[int, dict[str, ObjectOutput]]
# stamp of an object list -> true id -> published id (None: missed by perception)
Association = dict[int, dict[str, str | None]]
# labelled id -> (published id at the annotation frame, last published id up to it)
Published = dict[str, tuple[str | None, str | None]]


# What a missed object "gets": nothing was computed for it (distance unknown, NaN scores).
MISSED = ObjectOutput(distance=math.nan, importance=0.0, removal_raw=math.nan,
                      perturbation_raw=math.nan)  # fmt: skip


def as_float32(value: float) -> float:
    """The value a float32 message field carries (how the node publishes importance)."""
    return float(np.float32(value))


def _published_ids(labels: SceneLabels, association: Association | None,
                   source: str) -> dict[int, Published]:  # fmt: skip
    """Per annotation stamp: labelled id -> (the id its object was published under, None
    when missed; the last id it was published under up to then, None if never)."""
    if association is None:
        return {s: {r.object_id: (r.object_id, r.object_id) for r in labels.rows}
                for s in labels.stamps}  # fmt: skip
    if not association:
        raise MissingObjectError(f"{source}: the perception association is empty")
    stamps = sorted(association)
    out = {}
    for s in labels.stamps:
        # the object list the node paired with the sweep: the nearest in time
        nearest = min(stamps, key=lambda t: abs(t - s))
        ids = association[nearest]
        unknown = sorted({r.object_id for r in labels.rows if r.annotation_stamp_ns == s}
                         - set(ids))  # fmt: skip
        if unknown:
            raise MissingObjectError(
                f"{source}: labelled object(s) {', '.join(unknown)} of scene {labels.scene} "
                f"are not in the perception association at {nearest}"
            )
        earlier = [association[t] for t in reversed(stamps) if t <= nearest]
        out[s] = {k: (v, _last_published(k, earlier)) for k, v in ids.items()}
    return out


def _last_published(true_id: str, lists: list[dict[str, str | None]]) -> str | None:
    """The id ``true_id`` was last published under in ``lists`` (newest first)."""
    return next((ids[true_id] for ids in lists if ids.get(true_id) is not None), None)


def _seen_as(ids: tuple[str | None, str | None], frame: dict[str, ObjectOutput]) -> str | None:
    """The id a labelled object is scored under at its annotation frame: the one it was
    published under there, else (missed there) its last one if the estimator still
    coasts that track; None when neither (the object is scored 0)."""
    now, last = ids
    if now is not None:
        return now
    return last if last is not None and last in frame else None


def scene_records(
    labels: SceneLabels, outputs: FrameOutputs, source: str,
    association: Association | None = None,
) -> list[ObjectRecord]:  # fmt: skip
    """Labelled, not-ignored objects of one scene with their outputs, in labels order.

    :param source: bag or recording path, for the error messages.
    :param association: of a perturbed bag (None: ids are the labels' ids).
    :raises MissingFrameError: an annotation stamp without outputs.
    :raises MissingObjectError: labelled ids absent from their frame (all listed).
    """
    missing_frames = [s for s in labels.stamps if s not in outputs]
    if missing_frames:
        raise MissingFrameError(
            f"{source}: no result at annotation stamp(s) {missing_frames} of scene "
            f"{labels.scene} (no LiDAR sweep with that header stamp was processed)"
        )
    published = _published_ids(labels, association, source)
    absent = [
        f"{r.object_id}@{r.annotation_stamp_ns}"
        for r in labels.rows
        if (p := published[r.annotation_stamp_ns][r.object_id][0]) is not None
        and p not in outputs[r.annotation_stamp_ns]
    ]
    if absent:
        raise MissingObjectError(
            f"{source}: labelled object(s) {', '.join(absent)} of scene {labels.scene} "
            "are not among the objects of their annotation frame"
        )
    records = []
    for r in labels.rows:
        label = r.label
        if label is None:
            continue
        frame = outputs[r.annotation_stamp_ns]
        seen_as = _seen_as(published[r.annotation_stamp_ns][r.object_id], frame)
        out = MISSED if seen_as is None else frame[seen_as]
        extra = dataclasses.asdict(out.details) if out.details is not None else {}
        records.append(
            ObjectRecord(
                scene=labels.scene,
                stamp_ns=r.annotation_stamp_ns,
                object_id=r.object_id,
                object_class=r.object_class,
                label=label,
                distance=out.distance,
                importance=out.importance,
                removal_raw=out.removal_raw,
                perturbation_raw=out.perturbation_raw,
                marks=r.marks,
                annotators=r.annotators,
                detected=seen_as is not None,
                **extra,
            )
        )
    return records
