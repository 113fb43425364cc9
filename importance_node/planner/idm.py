"""Default ego planner: follow the reference path, IDM speed against the LiDAR corridor.

The planner reads the sweep so that removing an object's points can change its plan:
the nearest non-ground point inside the ego's swept corridor is the IDM leader; its
speed along the path is taken from the object whose grown box holds the point (static
if none). All B observations of a batch are planned together: the corridor is cut once
and each row's leader is a masked minimum over the corridor points it keeps.
"""

from __future__ import annotations

import math

import torch

from importance_node.core.config import PlannerConfig
from importance_node.planner.base import ObservationBatch


def path_length(cfg: PlannerConfig, speed: float) -> float:
    """[m] path length that covers the corridor and the fastest reachable plan."""
    horizon = cfg.steps * cfg.dt
    v_top = max(speed, cfg.target_speed) + cfg.max_accel * horizon
    return max(cfg.range + cfg.ego_length, v_top * horizon) + 2.0 * cfg.path_step


def corridor_points(
    points: torch.Tensor, path: torch.Tensor, path_step: float, cfg: PlannerConfig
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Non-ground points inside the swept corridor ahead of the ego's front.

    :returns: ``(idx, s, tangent)``: (C,) int64 point indices, (C,) arclength of each
        point's foot on the path [m] and (C, 2) unit path direction there.
    """
    front, half = 0.5 * cfg.ego_length, 0.5 * cfg.ego_width + cfg.corridor_margin
    s_max = front + cfg.range
    n_seg = min((math.ceil(s_max / path_step)) + 1, path.shape[0] - 1)
    a, b = path[:n_seg], path[1 : n_seg + 1]
    lo = torch.minimum(a, b).min(0).values - half
    hi = torch.maximum(a, b).max(0).values + half
    x, y, z = points[:, 0], points[:, 1], points[:, 2]
    body = (x.abs() < front) & (y.abs() < 0.5 * cfg.ego_width)
    keep = (z > cfg.ground_clearance) & (z < cfg.max_obstacle_height) & ~body
    keep &= (x >= lo[0]) & (x <= hi[0]) & (y >= lo[1]) & (y <= hi[1])
    idx = torch.nonzero(keep).flatten()
    p = points[idx, :2]
    ab = b - a
    seg_len = torch.linalg.vector_norm(ab, dim=1)
    ap = p[:, None, :] - a[None]
    t = ((ap * ab[None]).sum(-1) / (seg_len * seg_len)[None]).clamp(0.0, 1.0)
    foot = a[None] + t[..., None] * ab[None]
    dist = torch.linalg.vector_norm(p[:, None, :] - foot, dim=-1)
    seg = torch.argmin(dist, dim=1) if len(idx) else torch.zeros_like(idx)
    rows = torch.arange(len(idx), device=points.device)
    s = seg.to(points.dtype) * path_step + t[rows, seg] * seg_len[seg]
    near = (dist[rows, seg] <= half) & (s > front) & (s <= s_max)
    tangent = ab[seg] / seg_len[seg, None]
    return idx[near], s[near], tangent[near]


def idm_rollout(
    gap0: torch.Tensor, v_lead: torch.Tensor, speed: float, cfg: PlannerConfig
) -> torch.Tensor:
    """Distance travelled along the path at each waypoint time, IDM against a leader.

    :param gap0: (B,) initial bumper-to-obstacle gap [m], ``inf`` for a free road.
    :param v_lead: (B,) leader speed along the path [m/s] (>= 0), constant.
    :returns: (B, K) distance [m] at times ``(k + 1) * dt``.
    """
    v_des = max(cfg.target_speed, speed) if cfg.keep_current_speed else cfg.target_speed
    v_des = min(v_des, cfg.max_speed)
    h = cfg.dt / cfg.substeps
    sqrt_ab = 2.0 * math.sqrt(cfg.max_accel * cfg.comfort_decel)
    v = torch.full_like(gap0, speed)
    x = torch.zeros_like(gap0)
    lead = gap0.clone()
    out = []
    for step in range(cfg.steps * cfg.substeps):
        gap = (lead - x).clamp(min=1e-3)
        s_star = cfg.min_gap + (v * cfg.headway + v * (v - v_lead) / sqrt_ab).clamp(min=0.0)
        acc = cfg.max_accel * (1.0 - (v / v_des) ** cfg.exponent - (s_star / gap) ** 2)
        acc = acc.clamp(-cfg.max_decel, cfg.max_accel)
        v_new = (v + acc * h).clamp(min=0.0)
        x = x + 0.5 * (v + v_new) * h
        lead = lead + v_lead * h
        v = v_new
        if (step + 1) % cfg.substeps == 0:
            out.append(x)
    return torch.stack(out, dim=1)


def along_path(path: torch.Tensor, path_step: float, dist: torch.Tensor) -> torch.Tensor:
    """Positions at arclengths ``dist`` (any shape) on a uniformly spaced path, (..., 2)."""
    seg = torch.floor(dist / path_step).clamp(0, path.shape[0] - 2).to(torch.int64)
    frac = (dist / path_step - seg.to(dist.dtype))[..., None]
    return path[seg] + frac * (path[seg + 1] - path[seg])


class IdmPlanner:
    """Batched path-following IDM planner (see module docstring)."""

    def __init__(self, cfg: PlannerConfig) -> None:
        self.cfg = cfg

    def leaders(self, batch: ObservationBatch) -> tuple[torch.Tensor, torch.Tensor]:
        """(B,) gap to the nearest kept corridor point [m] (inf if none) and its speed."""
        cfg = self.cfg
        idx, s, tangent = corridor_points(batch.points, batch.path, batch.path_step, cfg)
        dev, n_obj = batch.points.device, batch.boxes.shape[0]
        if len(idx) == 0:
            inf = torch.full((batch.size,), math.inf, dtype=batch.path.dtype, device=dev)
            return inf, torch.zeros_like(inf)
        slot = torch.full((batch.points.shape[0],), -1, dtype=torch.int64, device=dev)
        slot[idx] = torch.arange(len(idx), device=dev)
        pair_slot = slot[batch.member_point]
        sel = pair_slot >= 0
        c_slot, c_obj = pair_slot[sel], batch.member_object[sel]
        # Owner: the lowest-index object whose grown box holds the point.
        owner = torch.full((len(idx),), n_obj, dtype=torch.int64, device=dev)
        owner = owner.scatter_reduce(0, c_slot, c_obj, reduce="amin")
        removed = torch.zeros((batch.size, len(idx)), dtype=torch.bool, device=dev)
        rows = batch.row_of_object()[c_obj]
        hit = rows >= 0
        removed[rows[hit], c_slot[hit]] = True
        s_kept = torch.where(removed, torch.full_like(s, math.inf)[None], s[None])
        nearest = torch.argmin(s_kept, dim=1)
        s_min = s_kept.gather(1, nearest[:, None]).squeeze(1)
        vel = torch.cat([batch.velocities, torch.zeros_like(batch.velocities[:1])], 0)
        v_lead = (vel[owner[nearest]] * tangent[nearest]).sum(1).clamp(min=0.0)
        return s_min - 0.5 * cfg.ego_length, torch.where(s_min.isinf(), 0.0, v_lead)

    def plan(self, batch: ObservationBatch) -> torch.Tensor:
        gap, v_lead = self.leaders(batch)
        dist = idm_rollout(gap, v_lead, max(batch.ego_speed, 0.0), self.cfg)
        return along_path(batch.path, batch.path_step, dist)
