"""Track coasting (``tracking.coast_s``): an object missing from the object list for a
short while is scored with a predicted box, flagged, and dropped after ``coast_s``."""

import dataclasses
import math

import numpy as np
import pytest

from importance_node.core.coasting import scored_boxes
from importance_node.core.config import EstimatorConfig, preset_config
from importance_node.core.types import EgoState, Objects, TickInput
from importance_node.estimator import ImportanceEstimator
from importance_node.testing.reference import ReferenceEstimator
from importance_node.testing.scenarios import Actor, make_tick

S = 1_000_000_000
LEAD = Actor("lead", 15.0, 0.0, velocity=(3.0, 0.0))
FAR = Actor("far", 40.0, 20.0)


def _config(coast_s: float) -> EstimatorConfig:
    return EstimatorConfig().replace_flat({"tracking.coast_s": coast_s})


def _without(tick: TickInput, oid: str, stamp_ns: int, ego: EgoState | None = None):
    """``tick`` at ``stamp_ns`` with ``oid`` dropped from the object list (its LiDAR
    points stay: perception missed it, the sensor did not)."""
    obj = tick.objects
    keep = [i for i, k in enumerate(obj.ids) if k != oid]
    objects = Objects(
        ids=tuple(obj.ids[i] for i in keep),
        classes=obj.classes[keep],
        boxes=obj.boxes[keep],
        velocities=obj.velocities[keep],
    )
    return dataclasses.replace(tick, stamp_ns=stamp_ns, objects=objects, ego=ego or tick.ego)


def _by_id(result):
    return {s.id: s for s in result.scores}


def test_missing_object_is_scored_with_a_predicted_box_and_flagged():
    est = ImportanceEstimator(_config(0.5))
    tick = make_tick([LEAD, FAR], ego_speed=10.0, stamp_ns=S)
    first = _by_id(est.step(tick))
    assert first["lead"].unseen_s == 0.0 and not first["lead"].coasted
    assert math.isfinite(first["lead"].removal_raw)  # its points are its own when listed
    result = est.step(_without(tick, "lead", S + 300_000_000))
    lead = _by_id(result)["lead"]
    assert lead.coasted and lead.unseen_s == pytest.approx(0.3)
    assert [s.id for s in result.scores] == ["far", "lead"]  # listed ones first
    # constant velocity, heading kept: 15 m + 3 m/s * 0.3 s
    box = scored_boxes(_without(tick, "lead", 0).objects, result)["lead"]
    assert box[:2] == pytest.approx([15.9, 0.0]) and box[6] == pytest.approx(0.0)
    assert result.coasted.velocities[0] == pytest.approx([3.0, 0.0])
    assert lead.distance == pytest.approx(15.9)
    assert math.isnan(lead.removal_raw) and lead.removal == 0.0  # no LiDAR points its own
    assert lead.importance > 0.0 and lead.conflict_index >= 0  # scored like any object
    assert result.explanations["lead"].removal_plan is None


def test_prediction_follows_the_ego_frame():
    est = ImportanceEstimator(_config(0.5))
    tick = make_tick([LEAD], stamp_ns=S)
    est.step(tick)
    # the ego drove 2 m east and turned left by 90 degrees; world velocity (3, 0)
    ego = EgoState(pose=np.array([2.0, 0.0, math.pi / 2]), speed=8.0)
    result = est.step(_without(tick, "lead", S + 500_000_000, ego))
    box = result.coasted.boxes[0]
    assert box[:2] == pytest.approx([0.0, -(15.0 + 1.5 - 2.0)])
    assert box[6] == pytest.approx(-math.pi / 2)
    assert result.coasted.velocities[0] == pytest.approx([0.0, -3.0])


def test_coasting_ends_after_coast_s():
    est = ImportanceEstimator(_config(0.3))
    tick = make_tick([LEAD, FAR], stamp_ns=S)
    est.step(tick)
    assert "lead" in _by_id(est.step(_without(tick, "lead", S + 300_000_000)))  # == coast_s
    gone = est.step(_without(tick, "lead", S + 400_000_000))
    assert [s.id for s in gone.scores] == ["far"] and len(gone.coasted) == 0
    assert len(est.coasting) == 1  # only "far" is left to coast
    # gone for good: it does not come back as a prediction later
    assert "lead" not in _by_id(est.step(_without(tick, "lead", S + 450_000_000)))


def test_a_reappearing_id_takes_over_its_track():
    est = ImportanceEstimator(_config(0.5))
    tick = make_tick([LEAD, FAR], stamp_ns=S)
    est.step(tick)
    est.step(_without(tick, "lead", S + 200_000_000))
    moved = dataclasses.replace(LEAD, x=17.0)
    back = _by_id(est.step(make_tick([moved, FAR], stamp_ns=S + 300_000_000)))
    assert back["lead"].unseen_s == 0.0 and back["lead"].distance == pytest.approx(17.0)
    assert math.isfinite(back["lead"].removal_raw)
    again = est.step(_without(tick, "lead", S + 400_000_000))
    lead = _by_id(again)["lead"]
    assert lead.unseen_s == pytest.approx(0.1)  # from the new sighting, not the first
    assert again.coasted.boxes[0][0] == pytest.approx(17.3)


def test_without_a_known_velocity_it_stays_where_it_was():
    est = ImportanceEstimator(_config(0.5))
    tick = make_tick([Actor("still", 12.0, 4.0, velocity=None)], stamp_ns=S)
    est.step(tick)
    result = est.step(_without(tick, "still", S + 200_000_000))
    assert result.coasted.boxes[0][:2] == pytest.approx([12.0, 4.0])
    assert np.isnan(result.coasted.velocities[0]).all()
    assert np.isnan(_by_id(result)["still"].perturbation_raw)  # not evaluated, as before


def test_coasting_disabled_gives_the_object_list_only():
    est = ImportanceEstimator(_config(0.0))
    tick = make_tick([LEAD, FAR], stamp_ns=S)
    est.step(tick)
    result = est.step(_without(tick, "lead", S + 100_000_000))
    assert [s.id for s in result.scores] == ["far"] and len(result.coasted) == 0
    assert len(est.coasting) == 0


def test_coasting_changes_nothing_while_every_object_is_listed():
    ticks = [make_tick([LEAD, FAR], stamp_ns=S + k * 100_000_000, seed=k) for k in range(4)]
    off, on = ImportanceEstimator(_config(0.0)), ImportanceEstimator(_config(0.5))
    for tick in ticks:
        a, b = off.step(tick), on.step(tick)
        assert repr(a.scores) == repr(b.scores)  # repr: NaN fields compare equal
        assert np.array_equal(a.ego_plan, b.ego_plan)


def test_a_stamp_going_back_resets_the_tracks_with_the_histories():
    est = ImportanceEstimator(_config(0.5))
    tick = make_tick([LEAD, FAR], stamp_ns=2 * S)
    est.step(tick)
    result = est.step(_without(tick, "lead", S))
    assert any("histories reset" in d for d in result.diagnostics)
    assert [s.id for s in result.scores] == ["far"]


def test_prediction_beyond_the_input_range_ends_the_track():
    cfg = _config(1.0).replace_flat({"input.max_range": 20.0})
    est = ImportanceEstimator(cfg)
    near = Actor("near", 8.0, 4.0)
    tick = make_tick([Actor("leaving", 19.5, 0.0, velocity=(5.0, 0.0)), near], stamp_ns=S)
    est.step(tick)
    result = est.step(_without(tick, "leaving", S + 200_000_000))
    assert "leaving" not in _by_id(result)
    assert not any("skipped" in d for d in result.diagnostics)  # not refused: ended


def test_the_reference_scorer_agrees_on_a_coasted_object():
    cfg = preset_config("paper").replace_flat({"tracking.coast_s": 0.5})
    tick = make_tick([LEAD, FAR], stamp_ns=S)
    fast, slow = ImportanceEstimator(cfg), ReferenceEstimator(cfg)
    fast.step(tick)
    slow.step(tick)
    missing = _without(tick, "lead", S + 200_000_000)
    a, b = _by_id(fast.step(missing))["lead"], _by_id(slow.step(missing))["lead"]
    assert a.coasted and b.coasted
    for name in ("importance", "perturbation_raw", "distance"):
        assert getattr(a, name) == pytest.approx(getattr(b, name), abs=1e-6)
    assert math.isnan(a.removal_raw) and math.isnan(b.removal_raw)
