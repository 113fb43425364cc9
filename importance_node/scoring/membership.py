"""Which LiDAR points lie in which object's grown box, as (object, point) pairs."""

from __future__ import annotations

import torch

from importance_node.core.geometry import box_aabb, membership_candidates


def box_membership(
    points: torch.Tensor, boxes: torch.Tensor, margin: float, cell: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """Pairs ``(obj, pt)`` with point ``pt`` strictly inside box ``obj`` grown by ``margin``.

    A grid prefilter (numpy) proposes candidate pairs; the exact oriented-box test runs on
    the pairs as one tensor expression, so the cost follows the number of points near
    objects rather than points x objects.

    :param points: (N, 3) float64 ego-frame points [m].
    :param boxes: (M, 7) float64 boxes ``[x, y, z, l, w, h, yaw]`` (centre) [m, rad].
    :returns: two (P,) int64 tensors on ``points.device`` (no particular order).
    """
    cand_obj, cand_pt = membership_candidates(
        points[:, :2].cpu().numpy(), box_aabb(boxes.cpu().numpy(), margin), cell
    )
    obj = torch.from_numpy(cand_obj).to(points.device)
    pt = torch.from_numpy(cand_pt).to(points.device)
    b = boxes[obj]
    p = points[pt]
    c, s = torch.cos(b[:, 6]), torch.sin(b[:, 6])
    dx, dy = p[:, 0] - b[:, 0], p[:, 1] - b[:, 1]
    inside = (
        ((c * dx + s * dy).abs() < 0.5 * b[:, 3] + margin)
        & ((c * dy - s * dx).abs() < 0.5 * b[:, 4] + margin)
        & ((p[:, 2] - b[:, 2]).abs() < 0.5 * b[:, 5] + margin)
    )
    return obj[inside], pt[inside]
