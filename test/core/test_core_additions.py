"""The additions beyond the paper (config switches, off by default): footprint conflicts,
speed-up delta, interaction score and tie-break, yielding to crossing objects, queue,
turning forecasts."""

import math

import numpy as np
import pytest
import torch

from importance_node.core.config import EstimatorConfig, HistoryConfig, preset_config
from importance_node.core.history import ObjectHistories
from importance_node.core.types import Cause, ObjectClass
from importance_node.estimator import ImportanceEstimator
from importance_node.scoring.combine import along_queue
from importance_node.scoring.interaction import (
    directions,
    footprint_gap,
    footprint_index,
    footprints,
    maybe_close,
)
from importance_node.scoring.perturbation import arc
from importance_node.testing.scenarios import PEDESTRIAN, Actor, make_tick

# Each addition is tested switched on over the paper's method.
PAPER = preset_config("paper")
IMPROVED = {
    "planner.yield_to_crossing": True,
    "perturbation.conflict_geometry": "footprint",
    "perturbation.speed_up_delta": 1.5,
    "perturbation.turn_forecast": True,
    "interaction.enabled": True,
    "interaction.queue": True,
    "pedestrian.method": "counterfactual",
    "interaction.attention_range": 25.0,
}


def _gap(obj_xy, obj_yaw, ego_xy=(0.0, 0.0), ego_yaw=0.0, obj_half=(2.3, 0.95)):
    def d(yaw):
        return torch.tensor([[math.cos(yaw), math.sin(yaw)]], dtype=torch.float64)

    obj = torch.tensor([[[obj_xy]]], dtype=torch.float64)  # (1, 1, 1, 2)
    ego = torch.tensor([[ego_xy]], dtype=torch.float64)  # (1, 1, 2)
    gap = footprint_gap(obj, d(obj_yaw)[None, None], torch.tensor([obj_half], dtype=torch.float64),
                        ego, d(ego_yaw)[None], (2.45, 1.05))  # fmt: skip
    return float(gap.flatten()[0])


def test_footprint_gap_is_exact_face_to_face_and_negative_on_overlap():
    assert _gap((10.0, 0.0), 0.0) == pytest.approx(10.0 - 2.3 - 2.45)  # one behind the other
    assert _gap((0.0, 3.0), 0.0) == pytest.approx(3.0 - 0.95 - 1.05)  # side by side
    assert _gap((2.0, 0.5), 0.0) < 0.0
    # crossing at right angles: the object's half width now faces the ego's front
    assert _gap((5.0, 0.0), math.pi / 2) == pytest.approx(5.0 - 0.95 - 2.45)


def test_footprint_conflict_counts_cars_whose_centres_pass_3_m_apart():
    # Ego at 8 m/s overtakes a car 2.6 m to its left (forecasts only, no perturbation):
    # the footprints pass 2.6 - 0.95 - 1.05 = 0.6 m apart, the centres 2.6 m (> 2.5 m).
    car = Actor("c", 20.0, 2.6, velocity=(3.0, 0.0), n_points=0)
    tick = make_tick([car], ego_speed=8.0)
    plain = PAPER.replace_flat(**{"perturbation.perturb_objects": False,
                                              "perturbation.perturb_ego": False})  # fmt: skip
    centre = ImportanceEstimator(plain).step(tick).scores[0]
    foot = plain.replace_flat(**{"perturbation.conflict_geometry": "footprint",
                                 "perturbation.moving_gap": 0.8})  # fmt: skip
    footprint = ImportanceEstimator(foot).step(tick).scores[0]
    assert centre.conflict_index == -1
    assert footprint.conflict_index >= 0  # gap 0.6 m < 0.8 m once they are level


def test_speed_up_delta_moves_a_stopped_car_into_the_ego_path():
    # A stopped car waiting at the side, facing across the ego's path 12 m ahead.
    car = Actor("c", 12.0, 5.0, yaw=-math.pi / 2, velocity=(0.0, 0.0), n_points=0)
    tick = make_tick([car], ego_speed=6.0)
    paper = ImportanceEstimator(PAPER).step(tick).scores[0]
    cfg = PAPER.replace_flat(**{"perturbation.speed_up_delta": 3.0})
    delta = ImportanceEstimator(cfg).step(tick).scores[0]
    assert paper.object_variant != Cause.OBJECT_SPEED_UP
    assert delta.conflict_index >= 0 and delta.object_variant == Cause.OBJECT_SPEED_UP


def test_speed_up_delta_moves_a_stopped_ego_along_its_path():
    from importance_node.scoring.perturbation import SPEED_UP, ego_variants

    cfg = PAPER.replace_flat(**{"perturbation.speed_up_delta": 2.0}).perturbation
    plan = torch.zeros((20, 2), dtype=torch.float64)
    path = torch.stack([torch.arange(100.0), torch.zeros(100)], 1).to(torch.float64)
    times = 0.25 * torch.arange(1, 21, dtype=torch.float64)
    fast = ego_variants(plan, 0.0, [SPEED_UP], cfg, path, 1.0, times)[0]
    assert torch.allclose(fast[:, 0], 2.0 * times) and torch.all(fast[:, 1] == 0)
    assert torch.all(ego_variants(plan, 0.0, [SPEED_UP], cfg)[0] == 0)  # paper: stays


def _random_tick(seed: int):
    rng = np.random.default_rng(seed)
    actors = []
    for i in range(12):
        ped = i % 4 == 0
        actors.append(
            Actor(
                f"o{i}",
                float(rng.uniform(-30, 60)),
                float(rng.uniform(-25, 25)),
                yaw=float(rng.uniform(-3, 3)),
                velocity=tuple(rng.uniform(-4, 4, 2)),
                size=PEDESTRIAN if ped else (4.6, 1.9, 1.5),
                cls=ObjectClass.PEDESTRIAN if ped else ObjectClass.VEHICLE,
                n_points=int(rng.integers(0, 200)),
            )
        )
    return make_tick(actors, ego_speed=float(rng.uniform(0, 10)), seed=seed)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_interaction_gives_every_object_a_distinct_finite_score(seed):
    tick = _random_tick(seed)
    paper = ImportanceEstimator(PAPER).step(tick).scores
    ours = ImportanceEstimator(PAPER.replace_flat(IMPROVED)).step(tick).scores
    values = [s.importance for s in ours]
    assert all(math.isfinite(v) and 0.0 < v <= 1.0 for v in values)
    assert len(set(values)) == len(values)  # no ties
    assert sum(s.importance == 0.0 for s in paper) > 0  # the paper ties at zero here
    for s in ours:
        assert 0.0 < s.interaction_raw <= 1.0 and s.interaction <= s.importance


def test_far_pedestrians_still_rank_by_interaction():
    near = Actor("near", 25.0, 4.0, velocity=(0.0, -1.4), size=PEDESTRIAN,
                 cls=ObjectClass.PEDESTRIAN, n_points=0)  # fmt: skip
    far = Actor("far", 45.0, 12.0, velocity=(0.0, 0.0), size=PEDESTRIAN,
                cls=ObjectClass.PEDESTRIAN, n_points=0)  # fmt: skip
    tick = make_tick([near, far], ego_speed=8.0)
    paper = ImportanceEstimator(PAPER).step(tick).scores
    assert paper[0].importance == paper[1].importance == 0.0  # both beyond 20 m
    ours = ImportanceEstimator(PAPER.replace_flat(IMPROVED)).step(tick).scores
    assert ours[0].importance > ours[1].importance > 0.0


def test_planner_yields_to_a_car_crossing_ahead_and_removal_shows_it():
    # A car 25 m ahead, 12 m to the right, driving left across the ego's path at 8 m/s.
    foe = Actor("foe", 25.0, -12.0, yaw=math.pi / 2, velocity=(0.0, 8.0), n_points=200)
    tick = make_tick([foe], ego_speed=8.0)
    paper = ImportanceEstimator(PAPER).step(tick)
    cfg = PAPER.replace_flat(**{"planner.yield_to_crossing": True})
    yielding = ImportanceEstimator(cfg).step(tick)
    assert yielding.ego_plan[-1, 0] < paper.ego_plan[-1, 0] - 5.0  # it slows for the foe
    assert yielding.ego_plan[-1, 0] < 25.0 - 0.95 - 2.45  # and stops short of its path
    assert yielding.scores[0].removal_raw > paper.scores[0].removal_raw + 5.0


def test_planner_does_not_yield_to_a_car_that_crosses_long_after_the_ego():
    slow = Actor("slow", 12.0, -30.0, yaw=math.pi / 2, velocity=(0.0, 2.0), n_points=0)
    tick = make_tick([slow], ego_speed=8.0)
    cfg = PAPER.replace_flat(**{"planner.yield_to_crossing": True})
    assert np.allclose(ImportanceEstimator(cfg).step(tick).ego_plan,
                       ImportanceEstimator(PAPER).step(tick).ego_plan)  # fmt: skip


def test_queue_passes_importance_on_and_queue_order_follows_the_lane():
    out, queued = along_queue(np.array([0.9, 0.0, 0.5, 0.1]), np.array([0, 1, 3]), 0.8)
    assert out == pytest.approx([0.9, 0.72, 0.5, 0.576]) and queued.tolist() == [
        False, True, False, True]  # fmt: skip
    lead = Actor("lead", 12.0, 0.0, velocity=(2.0, 0.0))
    second = Actor("second", 22.0, 0.3, velocity=(2.0, 0.0), n_points=0)
    aside = Actor("aside", 22.0, 6.0, velocity=(2.0, 0.0), n_points=0)
    tick = make_tick([lead, second, aside], ego_speed=5.0)
    flat = {"interaction.enabled": True, "interaction.queue": True}
    s = ImportanceEstimator(PAPER.replace_flat(flat)).step(tick).scores
    assert s[1].importance >= 0.8 * s[0].importance - 1e-9
    assert s[1].importance > s[2].importance


def test_arc_forecast_and_history_yaw_rate():
    times = torch.tensor([math.pi], dtype=torch.float64)  # half a turn at 1 rad/s
    pos = arc(torch.zeros((1, 2), dtype=torch.float64), torch.tensor([[2.0, 0.0]],
              dtype=torch.float64), torch.tensor([1.0], dtype=torch.float64), times)  # fmt: skip
    assert pos[0, 0].tolist() == pytest.approx([0.0, 4.0], abs=1e-9)  # radius 2, left turn
    hist = ObjectHistories(HistoryConfig(length=5))
    for k in range(5):  # on a circle of radius 10 m at 5 m/s: 0.5 rad/s
        a = 0.5 * 0.1 * k
        hist.update(k * 100_000_000, ["x"], np.array([[10 * math.sin(a), 10 - 10 * math.cos(a)]]))
    assert hist.yaw_rate("x") == pytest.approx(0.5, rel=0.05)


def test_attention_fades_far_conflicts_but_leaves_near_ones():
    # Two cars crossing the ego's path at the same time to conflict, one near, one far
    # ahead; removal and perturbation score them alike, attention ranks the near one up.
    near = Actor("near", 8.0, -3.0, yaw=math.pi / 2, velocity=(0.0, 1.0), n_points=0)
    far = Actor("far", 40.0, 0.0, velocity=(0.0, 0.0), n_points=0)
    tick = make_tick([near, far], ego_speed=10.0)
    plain = PAPER.replace_flat(**{"perturbation.conflict_geometry": "footprint"})
    base = ImportanceEstimator(plain).step(tick).scores
    cfg = plain.replace_flat(**{"interaction.attention_range": 25.0})
    faded = ImportanceEstimator(cfg).step(tick).scores
    assert base[1].importance > 0.0  # the far car conflicts
    factor = math.exp(-((faded[1].distance / 25.0) ** 2))
    assert faded[1].importance == pytest.approx(base[1].importance * factor)
    assert faded[0].importance == pytest.approx(
        base[0].importance * math.exp(-((faded[0].distance / 25.0) ** 2))
    )
    assert faded[0].importance > faded[1].importance
    off = ImportanceEstimator(plain.replace_flat(**{"interaction.attention_range": 0.0}))
    assert [s.importance for s in off.step(tick).scores] == [s.importance for s in base]


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_pruned_footprint_search_equals_the_full_pair_tensor(seed):
    # Double pairs are computed only where a bound cannot rule contact out; the index
    # must be the one of the full (M, Vo, Ve, K) gap tensor.
    g = torch.Generator().manual_seed(seed)
    n_obj, n_ov, n_ev, n_k = 40, 5, 5, 20
    objs = torch.randn(n_obj, 1, 1, 2, generator=g, dtype=torch.float64) * 12.0
    objs = objs + torch.cumsum(torch.randn(n_obj, n_ov, n_k, 2, generator=g,
                                           dtype=torch.float64), dim=2)  # fmt: skip
    egos = torch.cumsum(torch.rand(n_ev, n_k, 2, generator=g, dtype=torch.float64), dim=1)
    boxes = torch.zeros(n_obj, 7, dtype=torch.float64)
    boxes[:, :2] = objs[:, 0, 0]
    boxes[:, 3], boxes[:, 4] = 4.6, 1.9
    headings = torch.tensor([[1.0, 0.0]], dtype=torch.float64).expand(n_obj, -1)
    static = torch.rand(n_obj, n_ov, generator=g) < 0.3
    cfg = PAPER.replace_flat(**{"perturbation.moving_gap": 2.0})
    fallback = torch.tensor([1.0, 0.0], dtype=torch.float64)
    fp = footprints(objs, static, boxes, headings, egos, fallback, cfg, search=True)
    # the search runs in float32 (interaction module): the full tensor too, for equality
    objs, boxes, headings, egos = objs.float(), boxes.float(), headings.float(), egos.float()
    fallback = fallback.float()
    obj_dir = directions(objs, boxes[:, None, :2].expand(-1, n_ov, -1),
                         headings[:, None].expand(-1, n_ov, -1))  # fmt: skip
    ego_dir = directions(egos, torch.zeros_like(egos[:, 0]), fallback[None].expand(n_ev, -1))
    half, e_half = 0.5 * boxes[:, 3:5], (2.45, 1.05)
    full = footprint_gap(objs, obj_dir, half, egos, ego_dir, e_half)
    expected = footprint_index(full, static, cfg)
    assert fp.index is not None and torch.equal(fp.index, expected)
    single = torch.cat([full[:, :, 0], full[:, 0, 1:]], dim=1)
    assert torch.equal(fp.single, single)
    assert (expected[:, 1:, 1:] < n_k).any()  # double pairs in contact are found
    pruned = ~maybe_close(objs[:, 1:], egos[1:], half, e_half, 2.0)
    assert pruned.any() and not pruned.all()  # and the bound skipped some objects


def test_defaults_are_the_shipped_estimator_and_paper_is_a_preset():
    # the additions the development sets kept are on, yielding and turning forecasts off
    shipped = {
        "perturbation.conflict_geometry": "footprint",
        "perturbation.speed_up_delta": 1.5,
        "interaction.enabled": True,
        "interaction.weight": 1.0,
        "interaction.attention_range": 25.0,
        "interaction.queue": True,
        "pedestrian.method": "max",
        "pedestrian.proximity_range": 10.0,
        "planner.yield_to_crossing": False,
        "perturbation.turn_forecast": False,
        "tracking.coast_s": 0.7,
    }
    defaults = EstimatorConfig().to_flat()
    assert {k: defaults[k] for k in shipped} == shipped
    paper = PAPER.to_flat()
    assert {k for k in defaults if defaults[k] != paper[k]} == {
        k for k, v in shipped.items() if PAPER.to_flat()[k] != v
    }
    assert paper["perturbation.conflict_geometry"] == "centre"
    assert paper["interaction.enabled"] is False and paper["pedestrian.method"] == "proximity"
    assert paper["tracking.coast_s"] == 0.0  # the paper forgets a missed object at once
    with pytest.raises(ValueError, match="preset"):
        preset_config("paperr")
