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

import math
from dataclasses import dataclass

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
    # Carry the last valid heading forward (a stop keeps its heading), the fallback before
    # any: it is entry 0 of the headings gathered from, so one gather picks either.
    ar = torch.arange(traj.shape[-2], device=traj.device).expand_as(norm)
    last = torch.cummax(torch.where(norm > 1e-2, ar, -1), dim=-1).values
    choices = torch.cat([fallback[..., None, :], unit], dim=-2)
    return choices.gather(-2, (last + 1)[..., None].expand_as(unit))


def _sat_gap(
    o: tuple[torch.Tensor, ...], e: tuple[torch.Tensor, ...], lo: torch.Tensor,
    wo: torch.Tensor, ego_half: tuple[float, float],
) -> torch.Tensor:  # fmt: skip
    """The separating-axis gap from broadcastable components.

    :param o: object ``(x, y, heading x, heading y)``; ``e``: the ego's; ``lo``, ``wo``:
        object half length and half width.
    """
    # Components, fused multiply-adds and in-place updates: the largest tensors of a tick.
    (px, py, ox, oy), (qx, qy, ex, ey) = o, e
    cx, cy = px - qx, py - qy
    cos = torch.addcmul(ox * ex, oy, ey).abs_()
    sin = torch.addcmul(ox * ey, oy, ex, value=-1.0).abs_()
    le, we = ego_half
    # Separation along the ego's long and short axes, then the object's.
    gap = torch.addcmul(cx * ex, cy, ey).abs_().sub_(torch.addcmul(lo * cos, wo, sin)).sub_(le)
    side = torch.addcmul(cy * ex, cx, ey, value=-1.0).abs_()
    torch.maximum(gap, side.sub_(torch.addcmul(lo * sin, wo, cos)).sub_(we), out=gap)
    along = torch.addcmul(cx * ox, cy, oy).abs_()
    torch.maximum(gap, along.sub_(torch.add(cos * le, sin, alpha=we)).sub_(lo), out=gap)
    side = torch.addcmul(cy * ox, cx, oy, value=-1.0).abs_()
    return torch.maximum(gap, side.sub_(sin.mul_(le).add_(cos, alpha=we)).sub_(wo), out=gap)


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
    o = tuple(t[:, :, None, :, i] for t in (obj, obj_dir) for i in (0, 1))
    e = tuple(t[None, None, :, :, i] for t in (ego, ego_dir) for i in (0, 1))
    lo, wo = obj_half[:, 0, None, None, None], obj_half[:, 1, None, None, None]
    return _sat_gap(o, e, lo, wo, ego_half)


def footprint_index(gap: torch.Tensor, static: torch.Tensor, cfg: EstimatorConfig) -> torch.Tensor:
    """(M, Vo, Ve) first waypoint with the gap under the variant's margin, K when none."""
    pc = cfg.perturbation
    n_k = gap.shape[-1]
    margin = torch.where(static, pc.static_gap, pc.moving_gap)[:, :, None, None]
    close = gap < margin
    ar = torch.arange(n_k, device=gap.device)
    return torch.where(close, ar, n_k).amin(-1)


def first_true(mask: torch.Tensor, none: int) -> torch.Tensor:
    """Index of the first True along the last dim of ``mask``, ``none`` where there is none.

    The same as ``where(mask, arange(K), none).amin(-1)``, a third of its cost: torch's max
    along a dim returns the first maximal index, and its min over a short trailing dim of
    integers is slow.
    """
    hit, index = mask.max(dim=-1)
    return torch.where(hit, index, none)


def interaction_raw(
    single: torch.Tensor, times: torch.Tensor, cfg: EstimatorConfig
) -> torch.Tensor:
    """(M,) interaction score in (0, 1] from the (M, P, K) gaps of the single pairs."""
    ic = cfg.interaction
    risk = single.clamp(min=0.0).div_(-ic.gap_scale).sub_(times / ic.time_scale)
    return torch.exp(risk.amax(dim=(1, 2)))


def maybe_close(
    objs: torch.Tensor,
    egos: torch.Tensor,
    obj_half: torch.Tensor,
    ego_half: tuple[float, float],
    margin: float,
) -> torch.Tensor:
    """(M,) bool: objects whose variants may come within ``margin`` of an ego variant.

    A bound, never a guess: the separating-axis gap at any waypoint is at least the
    centre distance over sqrt 2 (the larger of its two components along the ego's axes)
    less the ego's half length and the object's half diagonal, and the centre distance
    is at least the distance between the two trajectories' bounding boxes.
    """
    lo_o, hi_o = objs.amin(dim=(1, 2)), objs.amax(dim=(1, 2))  # (M, 2)
    lo_e, hi_e = egos.amin(dim=(0, 1)), egos.amax(dim=(0, 1))  # (2,)
    sep = torch.maximum(lo_o - hi_e, lo_e - hi_o).clamp(min=0.0)
    bound = torch.linalg.vector_norm(sep, dim=1) / math.sqrt(2.0)
    bound = bound - max(ego_half) - torch.linalg.vector_norm(obj_half, dim=1)
    return bound < margin


@dataclass(frozen=True)
class Footprints:
    """Footprint results of a tick: gaps of the single pairs, first contacts of all."""

    single: torch.Tensor  # (M, Vo + Ve - 1, K): object variants vs plan, forecast vs ego's
    index: torch.Tensor | None  # (M, Vo, Ve) first-contact waypoint, K when none


def pair_list(
    n_obj: int, n_ov: int, n_ev: int, near: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """(P,) object-variant rows (``m * Vo + v``) and ego variants of the pairs evaluated.

    First every object's single pairs, object-major (its variants against the plan, then
    its forecast against the other ego variants), then the double pairs of ``near`` objects.
    """
    dev = near.device
    m = torch.arange(n_obj, device=dev)[:, None]
    zeros = torch.zeros(max(n_ov, n_ev), dtype=torch.int64, device=dev)
    single_v = torch.cat([torch.arange(n_ov, device=dev), zeros[: n_ev - 1]])
    single_e = torch.cat([zeros[:n_ov], torch.arange(1, n_ev, device=dev)])
    rows = [(m * n_ov + single_v).flatten()]
    egos = [single_e.expand(n_obj, -1).flatten()]
    if n_ov > 1 and n_ev > 1:
        v = torch.arange(1, n_ov, device=dev)[None, :, None]
        e = torch.arange(1, n_ev, device=dev)[None, None, :]
        rows.append((near[:, None, None] * n_ov + v).expand(-1, -1, n_ev - 1).flatten())
        egos.append(e.expand(near.shape[0], n_ov - 1, -1).flatten())
    return torch.cat(rows), torch.cat(egos)


def footprints(
    objs: torch.Tensor,
    static: torch.Tensor,
    boxes: torch.Tensor,
    headings: torch.Tensor,
    egos: torch.Tensor,
    ego_fallback: torch.Tensor,
    cfg: EstimatorConfig,
    search: bool,
) -> Footprints:
    """The footprint gaps of the single pairs and, with ``search``, every pair's first
    contact (gap under ``static_gap`` / ``moving_gap``; :func:`footprint_index`).

    All pairs are one flat (P, K) batch (:func:`pair_list`): one pass of the gap formula
    without broadcasting. Double pairs (both perturbed) are evaluated only for objects
    :func:`maybe_close` cannot rule out; the others cannot come within either margin, so
    their first contact is "none", as the full (M, Vo, Ve, K) tensor would give.

    :param objs: (M, Vo, K, 2) object variants; ``static``: (M, Vo) bool; ``boxes``:
        (M, 7); ``headings``: (M, 2) current unit headings.
    :param egos: (Ve, K, 2) ego variants (from the origin); ``ego_fallback``: (2,) unit
        heading of the ego (the path's first direction).
    """
    n_obj, n_ov, n_k, _ = objs.shape
    n_ev = egos.shape[0]
    # float32 from here: the gaps are the tick's largest tensors and memory-bound; its
    # 1e-5 m rounding at 100 m is far below the margins (tenths of a metre).
    objs, boxes, headings = objs.float(), boxes.float(), headings.float()
    egos, ego_fallback = egos.float(), ego_fallback.float()
    pos = boxes[:, :2]
    obj_dir = directions(
        objs, pos[:, None].expand(-1, n_ov, -1), headings[:, None].expand(-1, n_ov, -1)
    )
    ego_dir = directions(egos, torch.zeros_like(egos[:, 0]), ego_fallback[None].expand(n_ev, -1))
    half = 0.5 * boxes[:, 3:5]
    e_half = (0.5 * cfg.planner.ego_length, 0.5 * cfg.planner.ego_width)
    pc = cfg.perturbation
    near = torch.zeros(0, dtype=torch.int64, device=objs.device)
    if search and n_ov > 1 and n_ev > 1:
        margin = max(pc.static_gap, pc.moving_gap)
        near = torch.nonzero(maybe_close(objs[:, 1:], egos[1:], half, e_half, margin)).flatten()
    rows, ego_of = pair_list(n_obj, n_ov, n_ev, near)
    # (4, rows, K) components: x, y, heading x, heading y; gathered per pair, contiguous
    o = torch.cat([objs, obj_dir], -1).view(n_obj * n_ov, n_k, 4).permute(2, 0, 1)
    e = torch.cat([egos, ego_dir], -1).permute(2, 0, 1)
    o_p, e_p = o.index_select(1, rows), e.index_select(1, ego_of)
    h = half.index_select(0, rows // n_ov)
    gap = _sat_gap(tuple(o_p), tuple(e_p), h[:, 0:1], h[:, 1:2], e_half)  # (P, K)
    n_single = n_obj * (n_ov + n_ev - 1)
    single = gap[:n_single].view(n_obj, n_ov + n_ev - 1, n_k)
    if not search:
        return Footprints(single, None)
    margin_p = torch.where(static.reshape(-1).index_select(0, rows), pc.static_gap,
                           pc.moving_gap)  # fmt: skip
    first = first_true(gap < margin_p[:, None], n_k)
    index = torch.full((n_obj * n_ov * n_ev,), n_k, dtype=torch.int64, device=gap.device)
    index.scatter_(0, rows * n_ev + ego_of, first)
    return Footprints(single, index.view(n_obj, n_ov, n_ev))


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
    if not (footprint or cfg.interaction.enabled):
        return earliest_conflicts(objs, static, usable, egos, cfg.perturbation), None
    dt = objs.dtype
    start = path[1] - path[0]
    fallback = start / torch.linalg.vector_norm(start).clamp(min=1e-9)
    fp = footprints(objs, static, boxes, headings, egos, fallback, cfg, footprint)
    if fp.index is not None:
        picked = pick_earliest(fp.index, usable, objs.shape[2])
    else:
        picked = earliest_conflicts(objs, static, usable, egos, cfg.perturbation)
    inter = (
        interaction_raw(fp.single, times.to(fp.single.dtype), cfg).to(dt)
        if cfg.interaction.enabled
        else None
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
    # Norms as sqrt(x * x + y * y): what np.linalg.norm sums over two, at a sixth of its cost.
    dx, dy = boxes[:, 0:1] - path[None, :, 0], boxes[:, 1:2] - path[None, :, 1]
    d = np.sqrt(dx * dx + dy * dy)
    foot = np.argmin(d, axis=1)
    lateral = d[np.arange(len(boxes)), foot]
    s = foot * scene.path_step
    tangent = path[np.minimum(foot + 1, len(path) - 1)] - path[np.maximum(foot - 1, 0)]
    length = np.sqrt(tangent[:, 0] * tangent[:, 0] + tangent[:, 1] * tangent[:, 1])
    tangent /= np.maximum(length[:, None], 1e-9)
    aligned = (tangent * scene.headings).sum(axis=1) > np.cos(np.pi / 4)
    pl = cfg.planner
    queued = (lateral < cfg.interaction.queue_lateral) & aligned
    queued &= (s > 0.5 * pl.ego_length) & (s < pl.range)
    idx = np.flatnonzero(queued)
    return np.asarray(idx[np.argsort(s[idx], kind="stable")], dtype=np.int64)
