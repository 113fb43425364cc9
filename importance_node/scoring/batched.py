"""All counterfactuals of a tick as tensors: one planner batch, one conflict tensor.

Host and device meet at two edges only. :func:`to_device` takes the tick's arrays onto
the configured device in one copy (with the removal membership pairs, which the grid test
finds on the host, :func:`removal_members`); :func:`to_host` brings every result back in
one. Everything between (removal batch, planner, plan deviations, perturbations,
conflict search) is torch on that device, with no copy or sync to the host.
"""

from __future__ import annotations

import numpy as np
import torch

from importance_node.core import geometry
from importance_node.core.batch import IntArray, RawScores, ScoringInput
from importance_node.core.config import EstimatorConfig
from importance_node.planner.base import ObservationBatch, Planner
from importance_node.scoring.interaction import find_conflicts, queue_order
from importance_node.scoring.perturbation import (
    ego_variants,
    object_variants,
    variant_codes,
)

# Arrays start at multiples of 8 bytes in a packed buffer, so every dtype can view its part.
_ALIGN = 8


def to_device(arrays: dict[str, np.ndarray], device: torch.device) -> dict[str, torch.Tensor]:
    """The arrays as tensors on ``device``: one host-to-device copy (none on the CPU)."""
    if device.type == "cpu":
        return {name: torch.as_tensor(a) for name, a in arrays.items()}
    return unpack_tensors(pack_arrays(arrays).to(device), arrays)


def to_host(tensors: dict[str, torch.Tensor]) -> dict[str, np.ndarray]:
    """The tensors as numpy arrays: one device-to-host copy (none on the CPU)."""
    if all(t.device.type == "cpu" for t in tensors.values()):
        return {name: t.numpy() for name, t in tensors.items()}
    return unpack_arrays(pack_tensors(tensors).cpu().numpy(), tensors)


def _layout(nbytes: list[int]) -> list[int]:
    """Byte offsets of consecutive parts, each aligned to :data:`_ALIGN`."""
    offsets, pos = [], 0
    for n in nbytes:
        offsets.append(pos)
        pos += -(-n // _ALIGN) * _ALIGN
    return [*offsets, pos]


def pack_arrays(arrays: dict[str, np.ndarray]) -> torch.Tensor:
    """All arrays' bytes in one (host) uint8 tensor, laid out by :func:`_layout`."""
    parts = [np.ascontiguousarray(a).reshape(-1).view(np.uint8) for a in arrays.values()]
    offsets = _layout([p.size for p in parts])
    buffer = np.zeros(offsets[-1], dtype=np.uint8)
    for part, start in zip(parts, offsets, strict=False):
        buffer[start : start + part.size] = part
    return torch.from_numpy(buffer)


def unpack_tensors(buffer: torch.Tensor, like: dict[str, np.ndarray]) -> dict[str, torch.Tensor]:
    """Views into a :func:`pack_arrays` buffer (on any device), shaped and typed as ``like``."""
    offsets = _layout([a.nbytes for a in like.values()])
    out = {}
    for (name, a), start in zip(like.items(), offsets, strict=False):
        dtype = torch.from_numpy(np.empty(0, dtype=a.dtype)).dtype
        out[name] = buffer[start : start + a.nbytes].view(dtype).view(a.shape)
    return out


def pack_tensors(tensors: dict[str, torch.Tensor]) -> torch.Tensor:
    """All tensors' bytes in one uint8 tensor on their device, laid out by :func:`_layout`."""
    parts = [t.contiguous().view(-1).view(torch.uint8) for t in tensors.values()]
    offsets = _layout([p.numel() for p in parts])
    device = next(iter(tensors.values())).device
    buffer = torch.zeros(offsets[-1], dtype=torch.uint8, device=device)
    for part, start in zip(parts, offsets, strict=False):
        buffer[start : start + part.numel()] = part
    return buffer


def unpack_arrays(buffer: np.ndarray, like: dict[str, torch.Tensor]) -> dict[str, np.ndarray]:
    """Arrays in a (host) :func:`pack_tensors` buffer, shaped and typed as ``like``."""
    sizes = [t.numel() * t.element_size() for t in like.values()]
    out = {}
    for (name, t), start, size in zip(like.items(), _layout(sizes), sizes, strict=False):
        dtype = torch.empty(0, dtype=t.dtype).numpy().dtype
        out[name] = buffer[start : start + size].view(dtype).reshape(tuple(t.shape))
    return out


def removal_members(inputs: ScoringInput, config: EstimatorConfig) -> tuple[IntArray, IntArray]:
    """``(obj, pt)`` pairs of every point in an object's grown box (ground kept or not).

    Index bookkeeping on the host (:func:`importance_node.core.geometry.box_membership`);
    the pairs then travel with the rest of the tick.
    """
    rc = config.removal
    if rc.ground_points:
        obj, pt = geometry.box_membership(inputs.points, inputs.boxes, rc.margin, rc.grid_cell)
    else:
        above = np.flatnonzero(inputs.points[:, 2] > config.planner.ground_clearance)
        # take(axis=0): the same rows as points[above] at a quarter of the cost
        kept = inputs.points.take(above, axis=0)
        obj, pt = geometry.box_membership(kept, inputs.boxes, rc.margin, rc.grid_cell)
        pt = above[pt]
    if inputs.own_points is not None and not inputs.own_points.all():
        owned = inputs.own_points[obj]
        obj, pt = obj[owned], pt[owned]
    return obj, pt


def removal_batch(
    inputs: ScoringInput, t: dict[str, torch.Tensor], config: EstimatorConfig
) -> tuple[ObservationBatch, torch.Tensor]:
    """The factual observation plus one without each visible object's points.

    :param t: the tick's tensors (:func:`to_device`).
    :returns: the batch and (M,) bool, which objects got a removal row.
    """
    rc = config.removal
    obj, boxes = t["member_object"], t["boxes"]
    counts = torch.bincount(obj, minlength=boxes.shape[0])
    visible = counts >= rc.min_points if rc.enabled else torch.zeros_like(counts, dtype=torch.bool)
    factual = torch.full((1,), -1, dtype=torch.int64, device=obj.device)
    batch = ObservationBatch(
        points=t["points"],
        member_object=obj,
        member_point=t["member_point"],
        cf_object=torch.cat([factual, torch.nonzero(visible).flatten()]),
        path=t["path"],
        path_step=inputs.path_step,
        ego_speed=inputs.speed,
        boxes=boxes,
        velocities=t["velocities"],
    )
    return batch, visible


def removal_scores(
    plans: torch.Tensor, batch: ObservationBatch, visible: torch.Tensor, squared: bool
) -> tuple[torch.Tensor, torch.Tensor]:
    """(M,) plan deviation (NaN if no row) and (M, K, 2) counterfactual plans (NaN)."""
    n_obj = batch.boxes.shape[0]
    rows = batch.row_of_object()
    diff = plans[1:] - plans[:1]
    sq = (diff * diff).sum(dim=(1, 2))
    dev = sq if squared else torch.sqrt(sq)
    raw = torch.full((n_obj,), float("nan"), dtype=plans.dtype, device=plans.device)
    cf_plans = torch.full(
        (n_obj, *plans.shape[1:]), float("nan"), dtype=plans.dtype, device=plans.device
    )
    # index_select / index_copy_: tensor indexing costs several times as much
    vis = torch.nonzero(visible).flatten()
    vis_rows = rows.index_select(0, vis)
    raw.index_copy_(0, vis, dev.index_select(0, vis_rows - 1))
    cf_plans.index_copy_(0, vis, plans.index_select(0, vis_rows))
    return raw, cf_plans


def score_batched(
    inputs: ScoringInput, config: EstimatorConfig, planner: Planner, device: torch.device
) -> RawScores:
    """Raw removal and perturbation results for every object of ``inputs``."""
    pc = config.perturbation
    o_codes, e_codes = variant_codes(pc, pc.perturb_objects), variant_codes(pc, pc.perturb_ego)
    obj, pt = removal_members(inputs, config)
    t = to_device(
        {
            "points": inputs.points.astype(np.float64, copy=False),
            "boxes": inputs.boxes.astype(np.float64, copy=False),
            "path": inputs.path.astype(np.float64, copy=False),
            "velocities": inputs.velocities.astype(np.float64, copy=False),
            "headings": inputs.headings.astype(np.float64, copy=False),
            "has_velocity": inputs.has_velocity.astype(np.bool_, copy=False),
            "member_object": obj,
            "member_point": pt,
            "object_codes": np.asarray(o_codes, dtype=np.int64),
            "ego_codes": np.asarray(e_codes, dtype=np.int64),
            **(
                {}
                if inputs.yaw_rates is None
                else {"yaw_rates": inputs.yaw_rates.astype(np.float64, copy=False)}
            ),
        },
        device,
    )
    batch, visible = removal_batch(inputs, t, config)
    plans = planner.plan(batch)
    raw, cf_plans = removal_scores(plans, batch, visible, config.removal.norm == "squared")
    plan = plans[0]
    n_obj, n_k = inputs.boxes.shape[0], plan.shape[0]
    nan_traj = torch.full((n_obj, n_k, 2), float("nan"), dtype=torch.float64, device=device)
    index = torch.full((n_obj,), -1, dtype=torch.int64, device=device)
    o_code = e_code = c_o = c_e = torch.zeros(n_obj, dtype=torch.int64, device=device)
    o_traj, e_traj = nan_traj, nan_traj.clone()
    inter = None
    if pc.enabled and n_obj:
        times = config.planner.dt * torch.arange(1, n_k + 1, dtype=torch.float64, device=device)
        objs, static = object_variants(
            batch.boxes[:, :2],
            batch.velocities,
            t["headings"],
            times,
            o_codes,
            pc,
            t.get("yaw_rates"),
        )
        egos = ego_variants(plan, inputs.speed, e_codes, pc, batch.path, inputs.path_step, times)
        usable = t["has_velocity"]
        picked, inter = find_conflicts(
            objs, static, usable, egos, t["boxes"], t["headings"], batch.path, times, config
        )
        idx, ov, ev, name_o, name_e = picked
        index = torch.where(usable, idx, -1)
        o_table, e_table = t["object_codes"], t["ego_codes"]
        o_code, e_code = o_table.index_select(0, ov), e_table.index_select(0, ev)
        c_o, c_e = o_table.index_select(0, name_o), e_table.index_select(0, name_e)
        hit = (index >= 0) & (index < n_k)
        rows = torch.arange(n_obj, device=device)
        picked_obj = objs.reshape(-1, n_k, 2).index_select(0, rows * objs.shape[1] + ov)
        o_traj = torch.where(hit[:, None, None], picked_obj, nan_traj)
        e_traj = torch.where(hit[:, None, None], egos.index_select(0, ev), nan_traj)
    results = {
        "plan": plan,
        "removal_raw": raw,
        "removal_plans": cf_plans,
        "conflict_index": index,
        "object_code": o_code,
        "ego_code": e_code,
        "cause_object_code": c_o,
        "cause_ego_code": c_e,
        "object_traj": o_traj,
        "ego_traj": e_traj,
    }
    if inter is not None:
        results["interaction_raw"] = inter
    queue = queue_order(inputs, config) if config.interaction.queue else None
    return RawScores(**to_host(results), queue=queue)
