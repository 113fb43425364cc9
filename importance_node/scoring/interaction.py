"""Footprint-aware conflicts and the continuous interaction score (beyond the paper).

The paper (and the authors' code) call a pair of trajectories conflicting when the box
*centres* come closer than 1.0 m (static object) or 2.5 m (moving): two 4.6 m cars whose
centres pass 3 m apart collide without counting, and a car 1.1 m beside a parked one
does. Here the distance is between the two oriented footprints instead:

* :func:`footprint_gap`: the separating-axis gap of two rectangles (the largest
  separation over the four edge normals: exact when they overlap or face each other,
  a lower bound at a corner) for every (object variant, ego variant, waypoint);
* :func:`footprint_index`: a pair conflicts at the *first* waypoint where the gap is
  under ``perturbation.static_gap`` / ``moving_gap`` (first contact, not the deepest);
* :func:`interaction_raw`: ``max exp(-max(gap, 0) / gap_scale - t / time_scale)`` over
  the waypoints of the factual pair and every *single* perturbation (the object's own
  variants against the plan, the ego's against the forecast), i.e. how close and how soon
  the ego and the object come in any one counterfactual. It is finite and continuous for
  every object, so objects with no conflict and no removal effect still rank (no ties
  at zero), and it is the footprint-and-time quantity the notion of importance rests on.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import torch

from importance_node.core.batch import ScoringInput
from importance_node.core.config import EstimatorConfig
from importance_node.scoring.perturbation import earliest_conflicts, pick_earliest


def directions(traj: torch.Tensor, start: torch.Tensor, fallback: torch.Tensor) -> torch.Tensor:
    """Unit heading at each sample of (..., K, 2) ``traj`` from its displacement.

    :param start: (..., 2) position before sample 0; ``fallback``: (..., 2) unit heading
        used while (and until) the trajectory has not moved 1 cm in a step.
    """
    prev = torch.cat([start[..., None, :], traj[..., :-1, :]], dim=-2)
    step = traj - prev
    norm = torch.linalg.vector_norm(step, dim=-1)
    unit = step / norm.clamp(min=1e-9)[..., None]
    # Carry the last valid heading forward (a stop keeps its heading).
    ar = torch.arange(traj.shape[-2], device=traj.device).expand_as(norm)
    last = torch.cummax(torch.where(norm > 1e-2, ar, -1), dim=-1).values
    picked = unit.gather(-2, last.clamp(min=0)[..., None].expand_as(unit))
    return torch.where((last >= 0)[..., None], picked, fallback[..., None, :])


def footprint_gap(
    obj: torch.Tensor,
    obj_dir: torch.Tensor,
    obj_half: torch.Tensor,
    ego: torch.Tensor,
    ego_dir: torch.Tensor,
    ego_half: tuple[float, float],
) -> torch.Tensor:
    """Separating-axis gap [m] (negative: overlap) of object and ego footprints.

    :param obj: (M, Vo, K, 2) centres; ``obj_dir``: (M, Vo, K, 2) unit headings;
        ``obj_half``: (M, 2) half length, half width.
    :param ego: (Ve, K, 2) centres; ``ego_dir``: (Ve, K, 2); ``ego_half``: half sizes.
    :returns: (M, Vo, Ve, K).
    """
    # Components instead of (..., 2) reductions: torch sums over a size-2 axis are slow.
    cx = obj[:, :, None, :, 0] - ego[None, None, :, :, 0]
    cy = obj[:, :, None, :, 1] - ego[None, None, :, :, 1]
    ox, oy = obj_dir[:, :, None, :, 0], obj_dir[:, :, None, :, 1]
    ex, ey = ego_dir[None, None, :, :, 0], ego_dir[None, None, :, :, 1]
    cos = (ox * ex + oy * ey).abs()
    sin = (ox * ey - oy * ex).abs()
    lo, wo = obj_half[:, 0, None, None, None], obj_half[:, 1, None, None, None]
    le, we = ego_half
    gap = (cx * ex + cy * ey).abs() - le - (lo * cos + wo * sin)
    gap = torch.maximum(gap, (cy * ex - cx * ey).abs() - we - (lo * sin + wo * cos))
    gap = torch.maximum(gap, (cx * ox + cy * oy).abs() - lo - (le * cos + we * sin))
    return torch.maximum(gap, (cy * ox - cx * oy).abs() - wo - (le * sin + we * cos))


def footprint_index(gap: torch.Tensor, static: torch.Tensor, cfg: EstimatorConfig) -> torch.Tensor:
    """(M, Vo, Ve) first waypoint with the gap under the variant's margin, K when none."""
    pc = cfg.perturbation
    n_k = gap.shape[-1]
    margin = torch.where(static, pc.static_gap, pc.moving_gap)[:, :, None, None]
    close = gap < margin
    ar = torch.arange(n_k, device=gap.device)
    return torch.where(close, ar, n_k).amin(-1)


def interaction_raw(gap: torch.Tensor, times: torch.Tensor, cfg: EstimatorConfig) -> torch.Tensor:
    """(M,) interaction score in (0, 1] over the factual and single-perturbation pairs."""
    ic = cfg.interaction
    single = torch.cat([gap[:, :, 0], gap[:, 0, 1:]], dim=1)  # (M, Vo + Ve - 1, K)
    risk = -single.clamp(min=0.0) / ic.gap_scale - times / ic.time_scale
    return torch.exp(risk.amax(dim=(1, 2)))


def footprints(
    objs: torch.Tensor,
    pos: torch.Tensor,
    headings: torch.Tensor,
    boxes: torch.Tensor,
    egos: torch.Tensor,
    ego_fallback: torch.Tensor,
    cfg: EstimatorConfig,
) -> torch.Tensor:
    """The (M, Vo, Ve, K) footprint gaps of every object variant against every ego one.

    :param objs: (M, Vo, K, 2) object variants; ``pos``: (M, 2) current centres;
        ``headings``: (M, 2) current unit headings; ``boxes``: (M, 7).
    :param egos: (Ve, K, 2) ego variants (from the origin); ``ego_fallback``: (2,) unit
        heading of the ego (the path's first direction).
    """
    n_ov = objs.shape[1]
    obj_dir = directions(
        objs, pos[:, None].expand(-1, n_ov, -1), headings[:, None].expand(-1, n_ov, -1)
    )
    n_ev = egos.shape[0]
    ego_dir = directions(egos, torch.zeros_like(egos[:, 0]), ego_fallback[None].expand(n_ev, -1))
    half = 0.5 * boxes[:, 3:5]
    pl = cfg.planner
    return footprint_gap(
        objs, obj_dir, half, egos, ego_dir, (0.5 * pl.ego_length, 0.5 * pl.ego_width)
    )


def find_conflicts(
    objs: torch.Tensor,
    static: torch.Tensor,
    usable: torch.Tensor,
    egos: torch.Tensor,
    boxes: torch.Tensor,
    headings: torch.Tensor,
    path: torch.Tensor,
    times: torch.Tensor,
    cfg: EstimatorConfig,
) -> tuple[tuple[torch.Tensor, ...], torch.Tensor | None]:
    """The conflict search of ``perturbation.conflict_geometry`` and, when
    ``interaction.enabled``, the (M,) interaction score (None otherwise).

    :returns: the five tensors of :func:`~.perturbation.earliest_conflicts`, and the score.
    """
    footprint = cfg.perturbation.conflict_geometry == "footprint"
    gap = None
    if footprint or cfg.interaction.enabled:
        dt = objs.dtype
        start = path[1] - path[0]
        fallback = start / torch.linalg.vector_norm(start).clamp(min=1e-9)
        gap = footprints(
            objs,
            boxes[:, :2].to(dt),
            headings.to(dt),
            boxes.to(dt),
            egos,
            fallback,
            cfg,
        )
    if footprint and gap is not None:
        picked = pick_earliest(footprint_index(gap, static, cfg), usable, objs.shape[2])
    else:
        picked = earliest_conflicts(objs, static, usable, egos, cfg.perturbation)
    inter = (
        interaction_raw(gap, times, cfg) if cfg.interaction.enabled and gap is not None else None
    )
    return picked, inter


def queue_order(scene: ScoringInput, cfg: EstimatorConfig) -> npt.NDArray[np.int64]:
    """Indices of the objects queued ahead in the ego's lane, nearest first.

    Queued: centre within ``interaction.queue_lateral`` of the path, ahead of the ego's
    front and within the planner's range, heading within 45 deg of the path's direction.
    """
    path, boxes = scene.path, scene.boxes
    if len(boxes) == 0 or len(path) < 2:
        return np.zeros(0, dtype=np.int64)
    d = np.linalg.norm(boxes[:, None, :2] - path[None], axis=2)
    foot = np.argmin(d, axis=1)
    lateral = d[np.arange(len(boxes)), foot]
    s = foot * scene.path_step
    tangent = path[np.minimum(foot + 1, len(path) - 1)] - path[np.maximum(foot - 1, 0)]
    tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-9)
    aligned = (tangent * scene.headings).sum(axis=1) > np.cos(np.pi / 4)
    pl = cfg.planner
    queued = (lateral < cfg.interaction.queue_lateral) & aligned
    queued &= (s > 0.5 * pl.ego_length) & (s < pl.range)
    idx = np.flatnonzero(queued)
    return np.asarray(idx[np.argsort(s[idx], kind="stable")], dtype=np.int64)
