"""Which LiDAR points lie in which object's grown box, as (object, point) tensors."""

from __future__ import annotations

import torch

from importance_node.core import geometry


def box_membership(
    points: torch.Tensor, boxes: torch.Tensor, margin: float, cell: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """Pairs ``(obj, pt)`` with point ``pt`` strictly inside box ``obj`` grown by ``margin``.

    The grid prefilter and the exact test are index bookkeeping, done in numpy on the
    host (:func:`importance_node.core.geometry.box_membership`); the pairs come back as
    int64 tensors on ``points.device``.

    :param points: (N, 3) float64 ego-frame points [m].
    :param boxes: (M, 7) float64 boxes ``[x, y, z, l, w, h, yaw]`` (centre) [m, rad].
    """
    obj, pt = geometry.box_membership(points.cpu().numpy(), boxes.cpu().numpy(), margin, cell)
    return torch.from_numpy(obj).to(points.device), torch.from_numpy(pt).to(points.device)
