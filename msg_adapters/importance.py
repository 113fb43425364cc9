""":class:`ImportanceResult` -> ``importance_msgs/ObjectImportanceArray``, markers, ego plan.

Everything is in the ego frame at the LiDAR stamp. Markers (RViz and Foxglove):

* one ``DELETEALL`` (empty ns) first, so nothing of the previous tick survives;
* ``importance/box``: CUBE per object, green (0) -> red (1) by importance, opaque when
  important;
* ``importance/label``: TEXT_VIEW_FACING ``<id> <class> <score> <cause>`` above each box;
* ``importance/ego_plan``: LINE_STRIP of the factual plan from the ego origin;
* ``importance/counterfactual``: LINE_STRIP of the trajectory behind each important
  object's score (removal plan, or the conflicting object/ego variant).

Only types 1, 4 and 9 are used (Foxglove has no ARROW_STRIP); markers with non-finite
values are skipped because RViz rejects them.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import numpy.typing as npt
from geometry_msgs.msg import Point
from importance_msgs.msg import ObjectImportance, ObjectImportanceArray
from nav_msgs.msg import Path
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from importance_node.core.coasting import scored_boxes
from importance_node.core.types import (
    Cause,
    Explanation,
    ImportanceResult,
    Objects,
    ObjectScore,
)
from msg_adapters.frames import quaternion_from_yaw
from msg_adapters.path import path_from_polyline
from msg_adapters.time import stamp_from_ns

FloatArray = npt.NDArray[np.float64]
NS_BOX, NS_LABEL = "importance/box", "importance/label"
NS_PLAN, NS_COUNTERFACTUAL = "importance/ego_plan", "importance/counterfactual"


# Causes whose score comes from a perturbed future that conflicts with the ego plan: only
# these have a conflict time. A removal or proximity score has none, even when some
# perturbation also conflicted (its time would describe a cause the message does not name).
PERTURBATION_CAUSES = frozenset(
    c for c in Cause if c not in (Cause.NONE, Cause.REMOVAL, Cause.PROXIMITY)
)


def message_time_to_conflict(score: ObjectScore) -> float:
    """The published ``time_to_conflict``: NaN unless the cause is a conflicting perturbation."""
    value = float(score.time_to_conflict)
    if Cause(score.cause) not in PERTURBATION_CAUSES or not math.isfinite(value):
        return math.nan
    return value


# One published object: id, class, pose (x, y, z, qx, qy, qz, qw), size (x, y, z),
# importance, important, removal, perturbation, cause, time_to_conflict, unseen_s.
Row = tuple[str, int, tuple[float, ...], tuple[float, ...], float, bool, float, float, int,
            float, float]  # fmt: skip
NO_POSE = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)  # message defaults (identity orientation)
NO_SIZE = (0.0, 0.0, 0.0)


def importance_rows(result: ImportanceResult, objects: Objects) -> Iterator[Row]:
    """The fields of every published ``ObjectImportance``, in ``result.scores`` order."""
    boxes = scored_boxes(objects, result)
    for score in result.scores:
        box = boxes.get(score.id)
        pose: tuple[float, ...] = NO_POSE
        size: tuple[float, ...] = NO_SIZE
        if box is not None:
            pose = (*map(float, box[:3]), *quaternion_from_yaw(float(box[6])))
            size = tuple(map(float, box[3:6]))
        yield (
            score.id, int(score.object_class), pose, size, float(score.importance),
            bool(score.important), float(score.removal), float(score.perturbation),
            int(score.cause), message_time_to_conflict(score), float(score.unseen_s),
        )  # fmt: skip


def object_importance_array_from_result(
    result: ImportanceResult, objects: Objects, frame_id: str
) -> ObjectImportanceArray:
    """One ``ObjectImportance`` per input object (boxes from ``objects``, same order)."""
    msg = ObjectImportanceArray()
    msg.header.frame_id = frame_id
    msg.header.stamp = stamp_from_ns(result.stamp_ns)
    msg.threshold = float(result.threshold)
    rows = importance_rows(result, objects)
    for ident, cls, pose, size, imp, important, removal, pert, cause, ttc, unseen in rows:
        item = ObjectImportance(id=ident, object_class=cls)
        p, o = item.pose.position, item.pose.orientation
        p.x, p.y, p.z, o.x, o.y, o.z, o.w = pose
        item.size.x, item.size.y, item.size.z = size
        item.importance, item.important = imp, important
        item.removal_score, item.perturbation_score = removal, pert
        item.cause, item.time_to_conflict, item.unseen_s = cause, ttc, unseen
        msg.objects.append(item)
    return msg


def importance_colour(importance: float, important: bool) -> ColorRGBA:
    """Green (0) to red (1); alpha 0.9 when important, 0.35 otherwise."""
    v = min(max(float(importance), 0.0), 1.0) if math.isfinite(importance) else 0.0
    return ColorRGBA(r=v, g=1.0 - v, b=0.0, a=0.9 if important else 0.35)


def _marker(ns: str, ident: int, kind: int, frame_id: str, stamp_ns: int) -> Marker:
    m = Marker(ns=ns, id=ident, type=kind, action=Marker.ADD)
    m.header.frame_id = frame_id
    m.header.stamp = stamp_from_ns(stamp_ns)
    m.pose.orientation.w = 1.0
    return m


def _line(ns: str, ident: int, xy: FloatArray, frame_id: str, stamp_ns: int) -> Marker | None:
    pts = np.vstack([np.zeros((1, 2)), np.asarray(xy, dtype=np.float64).reshape(-1, 2)])
    if len(pts) < 2 or not np.isfinite(pts).all():
        return None
    m = _marker(ns, ident, Marker.LINE_STRIP, frame_id, stamp_ns)
    m.scale.x = 0.15
    m.points = [Point(x=float(x), y=float(y), z=0.1) for x, y in pts]
    return m


def _object_markers(
    index: int, score: ObjectScore, box: FloatArray, frame_id: str, stamp_ns: int
) -> Iterator[Marker]:
    if not np.isfinite(box).all():
        return
    cube = _marker(NS_BOX, index, Marker.CUBE, frame_id, stamp_ns)
    cube.pose.position.x, cube.pose.position.y, cube.pose.position.z = map(float, box[:3])
    q = quaternion_from_yaw(float(box[6]))
    o = cube.pose.orientation
    o.x, o.y, o.z, o.w = q
    cube.scale.x, cube.scale.y, cube.scale.z = map(float, box[3:6])
    cube.color = importance_colour(score.importance, score.important)
    yield cube
    text = _marker(NS_LABEL, index, Marker.TEXT_VIEW_FACING, frame_id, stamp_ns)
    text.pose.position.x, text.pose.position.y = float(box[0]), float(box[1])
    text.pose.position.z = float(box[2] + box[5] / 2.0 + 0.8)
    text.scale.z = 0.6
    text.color = ColorRGBA(r=1.0, g=1.0, b=1.0, a=1.0)
    cause = Cause(score.cause).name.lower()
    text.text = f"{score.id} {score.object_class.name.lower()} {score.importance:.2f} {cause}"
    if score.skipped:
        text.text += f" (skipped: {score.skipped})"
    yield text


def _counterfactual(explanation: Explanation | None) -> FloatArray | None:
    if explanation is None:
        return None
    for xy in (
        explanation.removal_plan,
        explanation.object_trajectory,
        explanation.ego_trajectory,
    ):
        if xy is not None and len(xy):
            return xy
    return None


def marker_array_from_result(
    result: ImportanceResult, objects: Objects, frame_id: str
) -> MarkerArray:
    """Markers of one tick, replacing every marker of the previous one."""
    stamp = result.stamp_ns
    clear = Marker(action=Marker.DELETEALL)
    clear.header.frame_id = frame_id
    clear.header.stamp = stamp_from_ns(stamp)
    markers = [clear]
    boxes = scored_boxes(objects, result)
    plan = _line(NS_PLAN, 0, result.ego_plan, frame_id, stamp)
    if plan is not None:
        plan.color = ColorRGBA(r=0.1, g=0.5, b=1.0, a=1.0)
        markers.append(plan)
    for index, score in enumerate(result.scores):
        if score.id in boxes:
            markers.extend(_object_markers(index, score, boxes[score.id], frame_id, stamp))
        xy = _counterfactual(result.explanations.get(score.id)) if score.important else None
        line = None if xy is None else _line(NS_COUNTERFACTUAL, index, xy, frame_id, stamp)
        if line is not None:
            line.color = ColorRGBA(r=1.0, g=0.3, b=0.0, a=0.9)
            markers.append(line)
    return MarkerArray(markers=markers)


def clear_markers(frame_id: str, stamp_ns: int) -> MarkerArray:
    """A lone DELETEALL: removes stale markers when no valid tick can be published."""
    clear = Marker(action=Marker.DELETEALL)
    clear.header.frame_id = frame_id
    clear.header.stamp = stamp_from_ns(stamp_ns)
    return MarkerArray(markers=[clear])


def ego_plan_path(result: ImportanceResult, frame_id: str) -> Path:
    """``nav_msgs/Path`` of the factual ego plan, starting at the ego origin."""
    return path_from_polyline(result.ego_plan, frame_id, result.stamp_ns, start_at_origin=True)
