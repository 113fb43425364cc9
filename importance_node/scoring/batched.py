"""All counterfactuals of a tick as tensors: one planner batch, one conflict tensor."""

from __future__ import annotations

import numpy as np
import torch

from importance_node.core.batch import RawScores, Scene
from importance_node.core.config import EstimatorConfig
from importance_node.planner.base import ObservationBatch, Planner
from importance_node.scoring.interaction import find_conflicts, queue_order
from importance_node.scoring.membership import box_membership
from importance_node.scoring.perturbation import (
    ego_variants,
    object_variants,
    variant_codes,
)


def removal_batch(
    scene: Scene, config: EstimatorConfig, device: torch.device
) -> tuple[ObservationBatch, torch.Tensor]:
    """The factual observation plus one without each visible object's points.

    :returns: the batch and (M,) bool, which objects got a removal row.
    """

    def as_t(a: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(a, dtype=torch.float64, device=device)

    points, boxes = as_t(scene.points), as_t(scene.boxes)
    rc = config.removal
    if rc.ground_points:
        obj, pt = box_membership(points, boxes, rc.margin, rc.grid_cell)
    else:
        z = scene.points[:, 2]
        above = np.flatnonzero(z > config.planner.ground_clearance)
        obj, pt = box_membership(as_t(scene.points[above]), boxes, rc.margin, rc.grid_cell)
        pt = torch.from_numpy(above).to(device)[pt]
    n_obj = boxes.shape[0]
    counts = torch.bincount(obj, minlength=n_obj)
    visible = counts >= rc.min_points if rc.enabled else torch.zeros_like(counts, dtype=torch.bool)
    cf = torch.cat([torch.tensor([-1], device=device), torch.nonzero(visible).flatten()])
    batch = ObservationBatch(
        points=points,
        member_object=obj,
        member_point=pt,
        cf_object=cf,
        path=as_t(scene.path),
        path_step=scene.path_step,
        ego_speed=scene.speed,
        boxes=boxes,
        velocities=as_t(scene.velocities),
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
    cf_plans = torch.full((n_obj, *plans.shape[1:]), float("nan"), dtype=plans.dtype)
    raw[visible] = dev[rows[visible] - 1]
    cf_plans[visible.cpu()] = plans[rows[visible]].cpu()
    return raw, cf_plans


def score_batched(
    scene: Scene, config: EstimatorConfig, planner: Planner, device: torch.device
) -> RawScores:
    """Raw removal and perturbation results for every object of ``scene``."""
    batch, visible = removal_batch(scene, config, device)
    plans = planner.plan(batch)
    raw, cf_plans = removal_scores(plans, batch, visible, config.removal.norm == "squared")
    plan = plans[0]
    pc = config.perturbation
    n_obj, n_k = scene.boxes.shape[0], plan.shape[0]
    nan_traj = torch.full((n_obj, n_k, 2), float("nan"), dtype=torch.float64)
    index = torch.full((n_obj,), -1, dtype=torch.int64)
    o_code = e_code = c_o = c_e = torch.zeros(n_obj, dtype=torch.int64)
    o_traj, e_traj = nan_traj, nan_traj.clone()
    inter = None
    if pc.enabled and n_obj:
        times = config.planner.dt * torch.arange(1, n_k + 1, dtype=torch.float64, device=device)
        o_codes, e_codes = variant_codes(pc, pc.perturb_objects), variant_codes(pc, pc.perturb_ego)
        objs, static = object_variants(
            batch.boxes[:, :2],
            batch.velocities,
            torch.as_tensor(scene.headings, device=device),
            times,
            o_codes,
            pc,
            None if scene.yaw_rates is None else torch.as_tensor(scene.yaw_rates, device=device),
        )
        egos = ego_variants(plan, scene.speed, e_codes, pc, batch.path, scene.path_step, times)
        usable = torch.as_tensor(scene.has_velocity, device=device)
        picked, inter = find_conflicts(
            objs, static, usable, egos, scene, batch.path, times, config
        )
        idx, ov, ev, name_o, name_e = picked
        index = torch.where(usable, idx, -1).cpu()
        o_code = torch.as_tensor(o_codes)[ov.cpu()]
        e_code = torch.as_tensor(e_codes)[ev.cpu()]
        c_o = torch.as_tensor(o_codes)[name_o.cpu()]
        c_e = torch.as_tensor(e_codes)[name_e.cpu()]
        hit = (index >= 0) & (index < n_k)
        rows = torch.arange(n_obj, device=device)
        o_traj = torch.where(hit[:, None, None], objs[rows, ov].cpu(), nan_traj)
        e_traj = torch.where(hit[:, None, None], egos[ev].cpu(), nan_traj)
    return RawScores(
        plan=plan.cpu().numpy(),
        removal_raw=raw.cpu().numpy(),
        removal_plans=cf_plans.numpy(),
        conflict_index=index.numpy(),
        object_code=np.asarray(o_code.numpy(), dtype=np.int64),
        ego_code=np.asarray(e_code.numpy(), dtype=np.int64),
        cause_object_code=np.asarray(c_o.numpy(), dtype=np.int64),
        cause_ego_code=np.asarray(c_e.numpy(), dtype=np.int64),
        object_traj=o_traj.numpy(),
        ego_traj=e_traj.numpy(),
        interaction_raw=None if inter is None else inter.cpu().numpy(),
        queue=queue_order(scene, config) if config.interaction.queue else None,
    )
