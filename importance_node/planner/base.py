"""The planner interface: a batch of observations of one tick in, a batch of plans out."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import torch


@dataclass(frozen=True)
class ObservationBatch:
    """B observations of one tick that share the sweep and differ in removed points.

    Row 0 is the factual observation; row ``b >= 1`` lacks the points of object
    ``cf_object[b]`` (those in its grown box). Removal is stored sparsely as membership
    pairs, so no (B, N) mask is built unless a planner asks for one.

    :param points: (N, 3) float64 ego-frame LiDAR points [m] (finite).
    :param member_object: (P,) int64 object index of each membership pair.
    :param member_point: (P,) int64 point index of each membership pair.
    :param cf_object: (B,) int64 removed object per row, -1 for the factual row.
    :param path: (S, 2) float64 reference path in the ego frame, uniformly spaced by
        ``path_step``, ``path[0]`` at the ego origin [m].
    :param path_step: [m] spacing of ``path``.
    :param ego_speed: [m/s] current ego speed (>= 0).
    :param boxes: (M, 7) float64 object boxes (centre) in the ego frame.
    :param velocities: (M, 2) float64 object ground velocities in ego axes [m/s], zero
        where unknown.
    """

    points: torch.Tensor
    member_object: torch.Tensor
    member_point: torch.Tensor
    cf_object: torch.Tensor
    path: torch.Tensor
    path_step: float
    ego_speed: float
    boxes: torch.Tensor
    velocities: torch.Tensor

    @property
    def size(self) -> int:
        return int(self.cf_object.shape[0])

    def keep_mask(self) -> torch.Tensor:
        """(B, N) bool, True where row b keeps point n (dense; for learned planners)."""
        keep = torch.ones(
            (self.size, self.points.shape[0]), dtype=torch.bool, device=self.points.device
        )
        row_of_object = self.row_of_object()
        rows = row_of_object[self.member_object]
        sel = rows >= 0
        keep[rows[sel], self.member_point[sel]] = False
        return keep

    def row_of_object(self) -> torch.Tensor:
        """(M,) int64 batch row that removes each object, -1 where none does."""
        rows = torch.full((self.boxes.shape[0],), -1, dtype=torch.int64, device=self.points.device)
        cf = self.cf_object
        sel = cf >= 0
        rows[cf[sel]] = torch.nonzero(sel).flatten()
        return rows


class Planner(Protocol):
    """Plans every observation of a batch at once."""

    def plan(self, batch: ObservationBatch) -> torch.Tensor:
        """(B, K, 2) float64 ego waypoints in the ego frame; waypoint k at (k + 1) * dt."""
        ...
