"""Default ego planner: follow the reference path, IDM speed against the LiDAR corridor.

The planner reads the sweep so that removing an object's points can change its plan:
the nearest non-ground point inside the ego's swept corridor is the IDM leader; its
speed along the path is taken from the object whose grown box holds the point (static
if none). All B observations of a batch are planned together: the corridor is cut once
and each row's leader is a masked minimum over the corridor points it keeps.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TypeVar

import numpy as np
import numpy.typing as npt
import torch

from importance_node.core.config import PlannerConfig
from importance_node.planner.base import ObservationBatch
from importance_node.planner.segments import nearest_segment
from importance_node.planner.yielding import with_foes

# Devices whose memory is the host's: there a rollout runs on host numbers, since a tensor
# op costs microseconds of overhead and a rollout is ~100 substeps of ~15 tiny ops
# (measured on the CPU: 20 leaders 1.3 ms as numpy arrays, 4.5 ms as tensors), and the
# corridor's first scan over every point is numpy's (no copy: the tensor is the array).
HOST_ROLLOUT_DEVICES = ("cpu",)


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
    n_seg = min(math.ceil(s_max / path_step) + 1, path.shape[0] - 1)
    a, ab = path[:n_seg], path[1 : n_seg + 1] - path[:n_seg]
    lo = path[: n_seg + 1].amin(0) - half
    hi = path[: n_seg + 1].amax(0) + half
    # Most selective test first (lateral band), the rest on the survivors only.
    if points.device.type in HOST_ROLLOUT_DEVICES:  # numpy: 60 % of torch's time
        y_host = points.numpy()[:, 1]
        band = (y_host >= float(lo[1])) & (y_host <= float(hi[1]))
        idx = torch.from_numpy(np.flatnonzero(band))
    else:
        y = points[:, 1]
        idx = torch.nonzero((y >= lo[1]) & (y <= hi[1])).flatten()
    # Gathers by index_select: tensor indexing costs several times as much.
    p = points.index_select(0, idx)
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    keep = (z > cfg.ground_clearance) & (z < cfg.max_obstacle_height)
    keep &= (x >= lo[0]) & (x <= hi[0])
    keep &= ~((x.abs() < front) & (y.abs() < 0.5 * cfg.ego_width))
    kept = torch.nonzero(keep).flatten()
    idx = idx.index_select(0, kept)
    seg_len = torch.linalg.vector_norm(ab, dim=1)
    seg, dist, t = nearest_segment(p.index_select(0, kept)[:, :2], a, ab, seg_len, half)
    s = seg.to(points.dtype) * path_step + t * seg_len.index_select(0, seg)
    near = torch.nonzero((dist <= half) & (s > front) & (s <= s_max)).flatten()
    seg = seg.index_select(0, near)
    tangent = ab.index_select(0, seg) / seg_len.index_select(0, seg)[:, None]
    return idx.index_select(0, near), s.index_select(0, near), tangent


FloatArray = npt.NDArray[np.float64]
Num = TypeVar("Num", float, FloatArray, torch.Tensor)
Bound = Callable[[Num, float], Num]


def desired_speed(cfg: PlannerConfig, speed: float) -> float:
    """[m/s] the IDM's desired speed for an ego now at ``speed``."""
    v_des = max(cfg.target_speed, speed) if cfg.keep_current_speed else cfg.target_speed
    return min(v_des, cfg.max_speed)


@dataclass(frozen=True, slots=True)
class IdmConstants:
    """What every IDM substep needs, computed once per rollout."""

    h: float  # [s] substep
    sqrt_ab: float  # 2 sqrt(a b) [m/s^2]
    v_des: float
    min_gap: float
    headway: float
    max_accel: float
    max_decel: float
    exponent: float

    @staticmethod
    def of(cfg: PlannerConfig, v_des: float) -> IdmConstants:
        sqrt_ab = 2.0 * math.sqrt(cfg.max_accel * cfg.comfort_decel)
        return IdmConstants(
            cfg.dt / cfg.substeps, sqrt_ab, v_des, cfg.min_gap, cfg.headway,
            cfg.max_accel, cfg.max_decel, cfg.exponent,
        )  # fmt: skip


def idm_step(
    v: Num,
    x: Num,
    lead: Num,
    v_lead: Num,
    c: IdmConstants,
    at_least: Bound[Num],
    at_most: Bound[Num],
) -> tuple[Num, Num, Num]:
    """One IDM substep (trapezoidal position update): the only one.

    Written once for Python floats (``at_least=max``, ``at_most=min``), numpy arrays
    (``np.maximum`` / ``np.minimum``) and tensors (``torch.clamp_min`` /
    ``torch.clamp_max``), with the same operations in the same order, so every caller
    integrates identically.

    :param v: ego speed [m/s]; ``x``: distance travelled [m]; ``lead``: the leader's
        position along the path [m] (``inf`` for a free road); ``v_lead``: its speed.
    :returns: the new ``(v, x, lead)``.
    """
    gap = at_least(lead - x, 1e-3)
    s_star = c.min_gap + at_least(v * c.headway + v * (v - v_lead) / c.sqrt_ab, 0.0)
    acc = c.max_accel * (1.0 - (v / c.v_des) ** c.exponent - (s_star / gap) ** 2)
    acc = at_most(at_least(acc, -c.max_decel), c.max_accel)
    v_new = at_least(v + acc * c.h, 0.0)
    return v_new, x + 0.5 * (v + v_new) * c.h, lead + v_lead * c.h


def rollout_floats(
    gap0: float, v_lead: float, speed: float, v_des: float, cfg: PlannerConfig
) -> list[float]:
    """One IDM rollout in Python floats: distance [m] at each waypoint time."""
    c = IdmConstants.of(cfg, v_des)
    v, x, lead, out = speed, 0.0, gap0, []
    for step in range(cfg.steps * cfg.substeps):
        v, x, lead = idm_step(v, x, lead, v_lead, c, max, min)
        if (step + 1) % cfg.substeps == 0:
            out.append(x)
    return out


def rollout_arrays(
    gap0: FloatArray, v_lead: FloatArray, speed: float, v_des: float, cfg: PlannerConfig
) -> FloatArray:
    """All rows at once in host arrays: (R,) gaps and leader speeds -> (R, K) distances."""
    c = IdmConstants.of(cfg, v_des)
    v, x, lead = np.full_like(gap0, speed), np.zeros_like(gap0), gap0
    out = []
    for step in range(cfg.steps * cfg.substeps):
        v, x, lead = idm_step(v, x, lead, v_lead, c, np.maximum, np.minimum)
        if (step + 1) % cfg.substeps == 0:
            out.append(x)
    return np.stack(out, axis=1)


def rollout_tensors(
    gap0: torch.Tensor, v_lead: torch.Tensor, speed: float, v_des: float, cfg: PlannerConfig
) -> torch.Tensor:
    """All rows at once on their device: (R,) gaps and leader speeds -> (R, K) distances."""
    c = IdmConstants.of(cfg, v_des)
    v, x, lead = torch.full_like(gap0, speed), torch.zeros_like(gap0), gap0
    out = []
    for step in range(cfg.steps * cfg.substeps):
        v, x, lead = idm_step(v, x, lead, v_lead, c, torch.clamp_min, torch.clamp_max)
        if (step + 1) % cfg.substeps == 0:
            out.append(x)
    return torch.stack(out, dim=1)


# Up to SCALAR_ROWS distinct leaders a host rollout uses Python floats, cheaper still.
SCALAR_ROWS = 8


def idm_rollout(
    gap0: torch.Tensor, v_lead: torch.Tensor, speed: float, cfg: PlannerConfig
) -> torch.Tensor:
    """Distance travelled along the path at each waypoint time, IDM against a leader.

    Rows that share a leader (gap and speed) share a rollout: most removals do not
    change the leader, so a batch of B rows usually needs a handful of rollouts. On an
    accelerator they run as tensors on it; on the CPU as host numbers (no copy: the
    tensors already live there).

    :param gap0: (B,) initial bumper-to-obstacle gap [m], ``inf`` for a free road.
    :param v_lead: (B,) leader speed along the path [m/s] (>= 0), constant.
    :returns: (B, K) float64 distance [m] at times ``(k + 1) * dt``, on ``gap0``'s device.
    """
    v_des = desired_speed(cfg, speed)
    if gap0.device.type not in HOST_ROLLOUT_DEVICES:
        rows = torch.stack([gap0, v_lead], dim=1).to(torch.float64)
        unique, inverse = torch.unique(rows, dim=0, return_inverse=True)
        return rollout_tensors(unique[:, 0], unique[:, 1], speed, v_des, cfg)[inverse]
    unique, inverse = distinct_rows(gap0.to(torch.float64), v_lead.to(torch.float64))
    if len(unique) <= SCALAR_ROWS:
        floats = [rollout_floats(g, vl, speed, v_des, cfg) for g, vl in unique]
        dist = torch.tensor(floats, dtype=torch.float64)
    else:
        host = np.array(unique, dtype=np.float64)
        dist = torch.from_numpy(rollout_arrays(host[:, 0], host[:, 1], speed, v_des, cfg))
    return dist[inverse]


def distinct_rows(
    a: torch.Tensor, b: torch.Tensor
) -> tuple[list[tuple[float, float]], torch.Tensor]:
    """The distinct ``(a, b)`` pairs of two (B,) host tensors, ascending as
    ``torch.unique(dim=0)`` sorts them, and each row's position among them.

    A dict over the rows' numbers costs a tenth of ``torch.unique(dim=0)`` (~0.3 ms) at
    batch sizes of a tick; the order is the same, so the rollouts see the same arrays.
    """
    rows = list(zip(a.tolist(), b.tolist(), strict=True))
    unique = sorted(set(rows))
    rank = {row: i for i, row in enumerate(unique)}
    return unique, torch.tensor([rank[row] for row in rows], dtype=torch.int64)


def along_path(path: torch.Tensor, path_step: float, dist: torch.Tensor) -> torch.Tensor:
    """Positions at arclengths ``dist`` (any shape) on a uniformly spaced path, (..., 2)."""
    seg = torch.floor(dist / path_step).clamp(0, path.shape[0] - 2).to(torch.int64)
    frac = (dist / path_step - seg.to(dist.dtype))[..., None]
    # index_select: tensor indexing costs several times as much
    flat = seg.reshape(-1)
    start = path.index_select(0, flat).view(*seg.shape, 2)
    end = path.index_select(0, flat + 1).view(*seg.shape, 2)
    return start + frac * (end - start)


def nearest_kept(
    s: torch.Tensor, rows: torch.Tensor, slots: torch.Tensor, n_rows: int
) -> tuple[torch.Tensor, torch.Tensor]:
    """Per batch row, the nearest corridor point it keeps: (B,) its ``s`` (inf if none)
    and (B,) its index (arbitrary if none).

    Row ``rows[k]`` removes point ``slots[k]`` (each pair once). The same as the minimum
    (first minimal index) of ``where(removed, inf, s)`` along the points, without that
    dense (B, C) matrix (the planner's costliest tensors): a row that keeps the nearest
    point of all has it; only the rows that remove it (its owners' rows, a few) search
    their own points.
    """
    n, dev = s.shape[0], s.device
    best_s, best = torch.min(s, dim=0)
    blind = rows.index_select(0, torch.nonzero(slots == best).flatten())  # distinct rows
    own_row = torch.full((n_rows,), -1, dtype=torch.int64, device=dev)
    own_row.index_copy_(0, blind, torch.arange(len(blind), device=dev))
    r = own_row.index_select(0, rows)
    sel = torch.nonzero(r >= 0).flatten()
    removed = torch.zeros(len(blind) * n, dtype=torch.bool, device=dev)
    removed.index_fill_(0, r.index_select(0, sel) * n + slots.index_select(0, sel), True)
    own_s, own = torch.where(removed.view(-1, n), math.inf, s[None]).min(dim=1)
    s_min = best_s.expand(n_rows).clone().index_copy_(0, blind, own_s)
    nearest = best.expand(n_rows).clone().index_copy_(0, blind, own)
    return s_min, nearest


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
        # Gathers by index_select: tensor indexing costs several times as much.
        slot = torch.full((batch.points.shape[0],), -1, dtype=torch.int64, device=dev)
        slot.index_copy_(0, idx, torch.arange(len(idx), device=dev))
        pair_slot = slot.index_select(0, batch.member_point)
        sel = torch.nonzero(pair_slot >= 0).flatten()
        c_slot = pair_slot.index_select(0, sel)
        c_obj = batch.member_object.index_select(0, sel)
        # Owner: the lowest-index object whose grown box holds the point.
        owner = torch.full((len(idx),), n_obj, dtype=torch.int64, device=dev)
        owner = owner.scatter_reduce(0, c_slot, c_obj, reduce="amin")
        rows = batch.row_of_object().index_select(0, c_obj)
        hit = torch.nonzero(rows >= 0).flatten()
        s_min, nearest = nearest_kept(
            s, rows.index_select(0, hit), c_slot.index_select(0, hit), batch.size
        )
        static = torch.zeros((1, 2), dtype=batch.velocities.dtype, device=dev)
        vel = torch.cat([batch.velocities, static], 0)  # row M: no owner, static
        lead_vel = vel.index_select(0, owner.index_select(0, nearest))
        v_lead = (lead_vel * tangent.index_select(0, nearest)).sum(1).clamp(min=0.0)
        return s_min - 0.5 * cfg.ego_length, torch.where(s_min.isinf(), 0.0, v_lead)

    def plan(self, batch: ObservationBatch) -> torch.Tensor:
        gap, v_lead = self.leaders(batch)
        if self.cfg.yield_to_crossing:
            gap, v_lead = with_foes(batch, gap, v_lead, self.cfg)
        dist = idm_rollout(gap, v_lead, max(batch.ego_speed, 0.0), self.cfg)
        return along_path(batch.path, batch.path_step, dist)
