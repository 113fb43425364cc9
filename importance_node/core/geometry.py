"""Planar geometry of one tick: frames, the ego's reference path, box membership.

All functions are pure numpy (float64) and work in the ego frame (x forward, y left)
unless a name says ``world``.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from importance_node.core.types import FloatArray

IntArray = npt.NDArray[np.int64]

# Highest curvature the heading-following path assumes [1/m] (a 5 m turning radius).
MAX_CURVATURE = 0.2


def world_to_ego(xy: FloatArray, pose: FloatArray) -> FloatArray:
    """Map (N, 2) world points into the ego frame given the ego ``[x, y, yaw]``.

    The ego frame: origin at the pose, axes turned by its yaw only (x forward, y left).
    """
    return rotate_to_ego(xy - pose[:2], float(pose[2]))


def ego_to_world(xy: FloatArray, pose: FloatArray) -> FloatArray:
    """Map (N, 2) ego-frame points into the world frame given the ego ``[x, y, yaw]``."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return np.stack(
        [pose[0] + c * xy[:, 0] - s * xy[:, 1], pose[1] + s * xy[:, 0] + c * xy[:, 1]], axis=1
    )


def rotate_to_ego(vec: FloatArray, pose_yaw: float) -> FloatArray:
    """Rotate (N, 2) world-axis vectors into ego axes."""
    c, s = math.cos(pose_yaw), math.sin(pose_yaw)
    return np.stack([c * vec[:, 0] + s * vec[:, 1], -s * vec[:, 0] + c * vec[:, 1]], axis=1)


def resample_polyline(vertices: FloatArray, length: float, step: float) -> FloatArray:
    """Points every ``step`` metres along ``vertices`` from its start, extended straight.

    :param vertices: (V, 2), V >= 2, consecutive vertices distinct.
    :returns: (S, 2) with S = ceil(length / step) + 1; point i at arclength ``i * step``.
    """
    seg = np.diff(vertices, axis=0)
    seg_len = np.hypot(seg[:, 0], seg[:, 1])
    cum = np.concatenate([[0.0], np.cumsum(seg_len)])
    n = (math.ceil(length / step)) + 1
    s = np.arange(n, dtype=np.float64) * step
    out = np.stack([np.interp(s, cum, vertices[:, 0]), np.interp(s, cum, vertices[:, 1])], 1)
    beyond = s > cum[-1]
    if np.any(beyond):
        direction = seg[-1] / seg_len[-1]
        out[beyond] = vertices[-1] + (s[beyond] - cum[-1])[:, None] * direction
    return out


def heading_path(speed: float, yaw_rate: float, length: float, step: float) -> FloatArray:
    """Constant-curvature path from the ego origin along its heading and yaw rate.

    The curvature is ``yaw_rate / max(speed, 1 m/s)`` clipped to :data:`MAX_CURVATURE`.
    """
    kappa = float(np.clip(yaw_rate / max(abs(speed), 1.0), -MAX_CURVATURE, MAX_CURVATURE))
    s = np.arange((math.ceil(length / step)) + 1, dtype=np.float64) * step
    if abs(kappa) < 1e-6:
        return np.stack([s, np.zeros_like(s)], axis=1)
    return np.stack([np.sin(kappa * s) / kappa, (1.0 - np.cos(kappa * s)) / kappa], axis=1)


def route_path(
    route_ego: FloatArray, length: float, step: float, max_offset: float, join: float
) -> FloatArray | None:
    """Path from the ego origin onto the route ahead, or None if the route is too far.

    :param route_ego: (R, 2) route polyline in the ego frame, in driving order.
    :param max_offset: [m] the route is ignored if its nearest point is farther.
    :param join: [m] the path joins the route this far beyond the ego's projection.
    """
    keep = np.concatenate([[True], np.any(np.diff(route_ego, axis=0) != 0.0, axis=1)])
    r = route_ego[keep]
    if len(r) < 2:
        return None
    a, b = r[:-1], r[1:]
    ab = b - a
    t = np.clip(-(a * ab).sum(1) / (ab * ab).sum(1), 0.0, 1.0)
    foot = a + t[:, None] * ab
    dist = np.hypot(foot[:, 0], foot[:, 1])
    i = int(np.argmin(dist))
    if dist[i] > max_offset:
        return None
    seg_len = np.hypot(ab[:, 0], ab[:, 1])
    cum = np.concatenate([[0.0], np.cumsum(seg_len)])
    s_foot = cum[i] + t[i] * seg_len[i]
    ahead = r[1:][cum[1:] >= s_foot + max(join, 1e-3)]
    if len(ahead) == 0:
        # Route ends here: continue along its last direction.
        ahead = (r[-1] + ab[-1] / seg_len[-1] * max(join, 1.0))[None, :]
    vertices = np.concatenate([np.zeros((1, 2)), ahead], axis=0)
    keep = np.concatenate([[True], np.any(np.diff(vertices, axis=0) != 0.0, axis=1)])
    vertices = vertices[keep]
    if len(vertices) < 2:
        return None
    return resample_polyline(vertices, length, step)


def box_aabb(boxes: FloatArray, margin: float) -> FloatArray:
    """(M, 4) ``[xmin, ymin, xmax, ymax]`` of the boxes grown by ``margin``."""
    c, s = np.abs(np.cos(boxes[:, 6])), np.abs(np.sin(boxes[:, 6]))
    length, width = boxes[:, 3] + 2.0 * margin, boxes[:, 4] + 2.0 * margin
    hx = 0.5 * (length * c + width * s)
    hy = 0.5 * (length * s + width * c)
    return np.stack([boxes[:, 0] - hx, boxes[:, 1] - hy, boxes[:, 0] + hx, boxes[:, 1] + hy], 1)


def in_box(points: FloatArray, box: FloatArray, margin: float) -> npt.NDArray[np.bool_]:
    """Which (N, 3) points lie strictly inside one box grown by ``margin`` on every side."""
    c, s = math.cos(box[6]), math.sin(box[6])
    dx, dy = points[:, 0] - box[0], points[:, 1] - box[1]
    lx, ly = c * dx + s * dy, -s * dx + c * dy
    inside: npt.NDArray[np.bool_] = (
        (np.abs(lx) < 0.5 * box[3] + margin)
        & (np.abs(ly) < 0.5 * box[4] + margin)
        & (np.abs(points[:, 2] - box[2]) < 0.5 * box[5] + margin)
    )
    return inside


def _expand_ranges(starts: IntArray, lengths: IntArray) -> IntArray:
    """Concatenate ``arange(s, s + n)`` for every (s, n) without a Python loop."""
    total = int(lengths.sum())
    if total == 0:
        return np.zeros(0, dtype=np.int64)
    offsets = np.cumsum(lengths) - lengths
    return np.arange(total, dtype=np.int64) - np.repeat(offsets - starts, lengths)


def box_membership(
    points: FloatArray, boxes: FloatArray, margin: float, cell: float
) -> tuple[IntArray, IntArray]:
    """(object, point) pairs with the point strictly inside the box grown by ``margin``.

    A grid prefilter keeps the cost proportional to the points near objects: points are
    bucketed into square cells of about ``cell`` metres over the union of the boxes'
    AABBs (a stable sort of small integer keys, i.e. a radix sort); each object then
    collects the points of the cells its AABB overlaps, one contiguous run of the sorted
    points per grid column, and the exact oriented-box test (:func:`in_box`) runs on
    those candidate pairs as one vectorised expression.

    :param points: (N, 3) float64 ego-frame points; ``boxes``: (M, 7) box centres.
    :returns: ``(obj, pt)`` int64 arrays of equal length (no particular order).
    """
    empty = np.zeros(0, dtype=np.int64)
    if len(boxes) == 0 or len(points) == 0:
        return empty, empty
    aabb = box_aabb(boxes, margin)
    lo, hi = aabb[:, :2].min(0), aabb[:, 2:].max(0)
    # Contiguous columns: every scan and gather below reads one coordinate.
    x, y, z = np.ascontiguousarray(points[:, :3].T)
    inside = np.nonzero((x >= lo[0]) & (x <= hi[0]) & (y >= lo[1]) & (y <= hi[1]))[0]
    if len(inside) == 0:
        return empty, empty
    # Keep the grid below 128 x 128 so cell keys fit int16 (radix sort).
    size = max(cell, float((hi - lo).max()) / 127.0)
    nx, ny = (np.floor((hi - lo) / size).astype(np.int64) + 1).tolist()
    # Per axis with take (a fancy row-and-column index costs three times as much).
    i = np.floor((x.take(inside) - lo[0]) / size).astype(np.int64)
    j = np.floor((y.take(inside) - lo[1]) / size).astype(np.int64)
    np.clip(i, 0, nx - 1, out=i)
    np.clip(j, 0, ny - 1, out=j)
    key = (i * ny + j).astype(np.int16)
    order = inside[np.argsort(key, kind="stable")]
    bounds = np.concatenate([[0], np.cumsum(np.bincount(key, minlength=nx * ny))])
    top = [nx - 1, ny - 1]
    lo_ij = np.clip(np.floor((aabb[:, :2] - lo) / size).astype(np.int64), 0, top)
    hi_ij = np.clip(np.floor((aabb[:, 2:] - lo) / size).astype(np.int64), 0, top)
    cols = hi_ij[:, 0] - lo_ij[:, 0] + 1
    obj_of_run = np.repeat(np.arange(len(boxes), dtype=np.int64), cols)
    col = _expand_ranges(lo_ij[:, 0], cols)
    run_start = bounds[col * ny + lo_ij[obj_of_run, 1]]
    lengths = bounds[col * ny + hi_ij[obj_of_run, 1] + 1] - run_start
    pt = np.take(order, _expand_ranges(run_start, lengths))
    obj = np.repeat(obj_of_run, lengths)
    # Contiguous per-axis arrays and tiny per-object tables keep the gathers cheap.
    c, s = np.cos(boxes[:, 6]).take(obj), np.sin(boxes[:, 6]).take(obj)
    dx = x.take(pt) - boxes[:, 0].take(obj)
    dy = y.take(pt) - boxes[:, 1].take(obj)
    dz = z.take(pt) - boxes[:, 2].take(obj)
    half = 0.5 * boxes[:, 3:6] + margin
    hit = np.abs(c * dx + s * dy) < half[:, 0].take(obj)
    hit &= np.abs(-s * dx + c * dy) < half[:, 1].take(obj)
    hit &= np.abs(dz) < half[:, 2].take(obj)
    return obj[hit], pt[hit]
