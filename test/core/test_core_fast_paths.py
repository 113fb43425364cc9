"""Fast forms of the scoring stage equal their plain forms bit for bit.

Each test keeps the plain form a fast path replaced (dense matrices, argmin over a short
trailing dim, tensor indexing) and checks the fast one against it on random inputs with
many ties, so a speed change that alters any result fails here.
"""

import math

import numpy as np
import pytest
import torch

from importance_node.core.config import EstimatorConfig, PerturbationConfig
from importance_node.core.types import TickInput
from importance_node.core.validation import clean_tick
from importance_node.estimator import ImportanceEstimator
from importance_node.planner.idm import along_path, distinct_rows, nearest_kept
from importance_node.planner.segments import nearest_segment
from importance_node.scoring.interaction import directions, first_true, queue_order
from importance_node.scoring.perturbation import (
    LANE_LEFT,
    LANE_RIGHT,
    SPEED_UP,
    _segment_directions,
    earliest_conflicts,
    ego_variants,
    lane_change_offsets,
    object_variants,
    pick_earliest,
    variant_codes,
)
from importance_node.testing.scenarios import random_tick


def _gen(seed: int) -> torch.Generator:
    return torch.Generator().manual_seed(seed)


@pytest.mark.parametrize("seed", range(4))
def test_nearest_kept_equals_the_dense_masked_minimum(seed):
    g = _gen(seed)
    for _ in range(200):
        n = int(torch.randint(1, 60, (1,), generator=g))
        n_rows = int(torch.randint(1, 12, (1,), generator=g))
        s = torch.randint(0, 8, (n,), generator=g).to(torch.float64) * 0.5  # ties
        removed = torch.rand(n_rows, n, generator=g) < torch.rand(n_rows, 1, generator=g)
        rows, slots = torch.nonzero(removed, as_tuple=True)
        order = torch.randperm(len(rows), generator=g)
        s_min, nearest = nearest_kept(s, rows[order], slots[order], n_rows)
        dense = torch.where(removed, math.inf, s[None])
        kept = dense.isfinite().any(1)
        assert torch.equal(s_min, dense.amin(1))
        assert torch.equal(nearest[kept], torch.argmin(dense, dim=1)[kept])


def test_first_true_equals_the_masked_index_minimum():
    g = _gen(0)
    mask = torch.rand(300, 20, generator=g) < torch.rand(300, 1, generator=g) * 0.3
    plain = torch.where(mask, torch.arange(20), 20).amin(-1)
    assert torch.equal(first_true(mask, 20), plain)
    assert (plain == 20).any() and (plain < 20).any()


def _earliest_plain(objects, static, usable, ego, cfg):
    """The broadcast form: (M, Vo, Ve, K, 2) differences, argmin over the last dim."""
    n_k = objects.shape[2]
    diff = objects[:, :, None] - ego[None, None]
    dist = torch.sqrt((diff * diff).sum(-1))
    k_min = torch.argmin(dist, dim=-1)
    d_min = dist.gather(-1, k_min[..., None]).squeeze(-1)
    tau = torch.where(static, cfg.static_distance, cfg.moving_distance)[:, :, None]
    return pick_earliest(torch.where(d_min < tau, k_min, n_k), usable, n_k)


@pytest.mark.parametrize("seed", range(4))
def test_earliest_conflicts_equal_the_broadcast_form(seed):
    g = _gen(seed)
    cfg = PerturbationConfig()
    n_obj, n_ov, n_ev, n_k = 30, 5, 5, 20
    # coarse grids: equal distances (ties) along a trajectory are common
    objects = (torch.randint(-12, 12, (n_obj, n_ov, n_k, 2), generator=g) * 0.5).double()
    ego = (torch.randint(-12, 12, (n_ev, n_k, 2), generator=g) * 0.5).double()
    static = torch.rand(n_obj, n_ov, generator=g) < 0.5
    usable = torch.rand(n_obj, generator=g) < 0.9
    fast = earliest_conflicts(objects, static, usable, ego, cfg)
    plain = _earliest_plain(objects, static, usable, ego, cfg)
    for a, b in zip(fast, plain, strict=True):
        assert torch.equal(a, b)
    assert (fast[0] < n_k).any() and (fast[0] == n_k).any()


def test_distinct_rows_are_torch_unique_rows_in_its_order():
    g = _gen(0)
    a = torch.randint(0, 4, (50,), generator=g).double()
    b = torch.randint(0, 3, (50,), generator=g).double()
    a[::7] = math.inf
    unique, inverse = distinct_rows(a, b)
    expected, expected_inverse = torch.unique(torch.stack([a, b], 1), dim=0, return_inverse=True)
    assert torch.equal(torch.tensor(unique, dtype=torch.float64), expected)
    assert torch.equal(inverse, expected_inverse)


def test_along_path_equals_tensor_indexing():
    g = _gen(1)
    path = torch.cumsum(torch.rand(40, 2, generator=g, dtype=torch.float64), 0)
    dist = torch.rand(7, 20, generator=g, dtype=torch.float64) * 50.0 - 5.0
    seg = torch.floor(dist / 1.0).clamp(0, path.shape[0] - 2).to(torch.int64)
    frac = (dist / 1.0 - seg.to(dist.dtype))[..., None]
    plain = path[seg] + frac * (path[seg + 1] - path[seg])
    assert torch.equal(along_path(path, 1.0, dist), plain)


def _nearest_plain(p, a, ab, seg_len):
    """Every point against every segment (same formulas), lowest segment on ties."""
    ap = p[:, None, :] - a[None]
    t = ((ap * ab[None]).sum(-1) / (seg_len * seg_len)[None]).clamp(0.0, 1.0)
    d = torch.linalg.vector_norm(ap - t[..., None] * ab[None], dim=-1)
    seg = torch.argmin(d, dim=1)
    rows = torch.arange(len(p))
    return seg, d[rows, seg], t[rows, seg]


@pytest.mark.parametrize("seed", range(3))
def test_nearest_segment_equals_all_segments_near_the_path(seed):
    g = _gen(seed)
    angle = torch.cumsum(torch.randn(60, generator=g, dtype=torch.float64) * 0.05, 0)
    path = torch.cat([torch.zeros(1, 2, dtype=torch.float64),
                      torch.cumsum(torch.stack([angle.cos(), angle.sin()], 1), 0)])  # fmt: skip
    a, ab = path[:-1], path[1:] - path[:-1]
    seg_len = torch.linalg.vector_norm(ab, dim=1)
    half = 1.35
    foot = path[torch.randint(0, 61, (2000,), generator=g)]
    p = foot + (torch.rand(2000, 2, generator=g, dtype=torch.float64) - 0.5) * 2.0 * half
    p[:200] = path[torch.randint(0, 61, (200,), generator=g)]  # ties at shared vertices
    seg, dist, t = nearest_segment(p, a, ab, seg_len, half)
    near = dist <= half  # exact there (the docstring's promise)
    ref_seg, ref_dist, ref_t = _nearest_plain(p, a, ab, seg_len)
    assert near.sum() > 1000
    assert torch.equal(seg[near], ref_seg[near])
    assert torch.equal(dist[near], ref_dist[near])
    assert torch.equal(t[near], ref_t[near])


def _lane_change_plain(plan, speed, side, cfg):
    """One side at a time, with tensor indexing (the form shared lane changes replaced)."""
    poly = torch.cat([torch.zeros_like(plan[:1]), plan], dim=0)
    seg = poly[1:] - poly[:-1]
    seg_len = torch.linalg.vector_norm(seg, dim=1)
    cum = torch.cat([torch.zeros_like(seg_len[:1]), torch.cumsum(seg_len, 0)])
    s0 = torch.full_like(cum[1:], speed * cfg.lane_change_delay)
    lon, lat = lane_change_offsets(cum[1:], s0, cfg)
    i = (torch.searchsorted(cum, lon, right=True) - 1).clamp(0, seg.shape[0] - 1)
    direction = _segment_directions(seg, seg_len)[i]
    normal = torch.stack([-direction[:, 1], direction[:, 0]], dim=1)
    return poly[i] + (lon - cum[i])[:, None] * direction + side * lat[:, None] * normal


@pytest.mark.parametrize("seed", range(3))
def test_ego_variants_equal_one_side_at_a_time(seed):
    g = _gen(seed)
    cfg = PerturbationConfig()
    steps = torch.rand(20, 2, generator=g, dtype=torch.float64) * torch.tensor([2.0, 0.4])
    steps[5:8] = 0.0  # a stop: zero-length segments
    plan = torch.cumsum(steps, 0)
    path = torch.stack([torch.arange(90.0, dtype=torch.float64), torch.zeros(90)], 1)
    times = 0.25 * torch.arange(1, 21, dtype=torch.float64)
    codes = variant_codes(cfg, True)
    egos = ego_variants(plan, 6.0, codes, cfg, path, 1.0, times)
    for v, code in enumerate(codes):
        if code in (LANE_LEFT, LANE_RIGHT):
            side = 1.0 if code == LANE_LEFT else -1.0
            assert torch.equal(egos[v], _lane_change_plain(plan, 6.0, side, cfg))
    poly = torch.cat([torch.zeros_like(plan[:1]), plan], dim=0)
    s = torch.cumsum(torch.linalg.vector_norm(poly[1:] - poly[:-1], dim=1), 0)
    sped = along_path(path, 1.0, cfg.speed_up_factor * s + cfg.speed_up_delta * times)
    assert torch.equal(egos[codes.index(SPEED_UP)], sped)


def test_object_lane_changes_equal_one_side_at_a_time():
    g = _gen(2)
    cfg = PerturbationConfig()
    n = 25
    pos = torch.randn(n, 2, generator=g, dtype=torch.float64) * 20.0
    vel = torch.randn(n, 2, generator=g, dtype=torch.float64) * 5.0
    vel[:4] = 0.0
    heading = vel / torch.linalg.vector_norm(vel, dim=1).clamp(min=1e-9)[:, None]
    heading[:4] = torch.tensor([1.0, 0.0], dtype=torch.float64)
    times = 0.25 * torch.arange(1, 21, dtype=torch.float64)
    codes = variant_codes(cfg, True)
    trajs, _ = object_variants(pos, vel, heading, times, codes, cfg)
    speed = torch.linalg.vector_norm(vel, dim=1)
    normal = torch.stack([-heading[:, 1], heading[:, 0]], dim=1)
    for v, code in enumerate(codes):
        if code in (LANE_LEFT, LANE_RIGHT):
            side = 1.0 if code == LANE_LEFT else -1.0
            s = speed[:, None] * times[None]
            lon, lat = lane_change_offsets(s, (speed * cfg.lane_change_delay)[:, None], cfg)
            plain = (pos[:, None] + lon[..., None] * heading[:, None]
                     + side * lat[..., None] * normal[:, None])  # fmt: skip
            assert torch.equal(trajs[:, v], plain)


def _directions_plain(traj, start, fallback):
    """The last valid heading by where(...) over a gather of the clamped index."""
    prev = torch.cat([start[..., None, :], traj[..., :-1, :]], dim=-2)
    step = traj - prev
    norm = torch.linalg.vector_norm(step, dim=-1)
    unit = step / norm.clamp(min=1e-9)[..., None]
    ar = torch.arange(traj.shape[-2]).expand_as(norm)
    last = torch.cummax(torch.where(norm > 1e-2, ar, -1), dim=-1).values
    picked = unit.gather(-2, last.clamp(min=0)[..., None].expand_as(unit))
    return torch.where((last >= 0)[..., None], picked, fallback[..., None, :])


def test_directions_equal_the_masked_gather():
    g = _gen(3)
    steps = torch.randn(30, 5, 20, 2, generator=g) * (torch.rand(30, 5, 20, 1, generator=g) > 0.4)
    traj = torch.cumsum(steps, dim=2)  # float32, as the footprint search runs
    start = torch.randn(30, 5, 2, generator=g)
    start[:10] = traj[:10, :, 0]  # no first step: the fallback holds until one comes
    fallback = torch.nn.functional.normalize(torch.randn(30, 5, 2, generator=g), dim=-1)
    assert torch.equal(directions(traj, start, fallback), _directions_plain(traj, start, fallback))


def _queue_plain(scene, cfg):
    """queue_order with np.linalg.norm (the form the explicit norms replaced)."""
    path, boxes = scene.path, scene.boxes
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
    return idx[np.argsort(s[idx], kind="stable")]


def test_queue_order_equals_the_linalg_norm_form():
    cfg = EstimatorConfig()
    estimator = ImportanceEstimator(cfg)
    queues = 0
    for seed in range(8):
        tick = random_tick(seed, n_objects=40, n_points=2000)
        if seed % 2:  # a curving route
            x = np.linspace(-10.0, 90.0, 50)
            route = np.stack([x, 0.004 * np.clip(x, 0.0, None) ** 2], 1)
            tick = TickInput(tick.stamp_ns, tick.points, tick.ego, tick.objects, route=route)
        clean = clean_tick(tick, cfg.input)
        valid = [i for i, r in enumerate(clean.skipped) if r is None]
        scene = estimator._scoring_input(tick, clean, valid)
        expected = _queue_plain(scene, cfg)
        assert np.array_equal(queue_order(scene, cfg), expected)
        queues += len(expected) > 1
    assert queues >= 3
