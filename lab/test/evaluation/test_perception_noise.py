"""``importance scenes perturb --perception-noise``: the bag transform is deterministic,
honours its profile's rates, refuses bad profiles clearly, and the evaluation scores a
missed object 0 instead of dropping it (or under its coasted track)."""

from __future__ import annotations

import itertools
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml
from rosbags.highlevel import AnyReader

from importance_lab.bag.contract import TOPIC_OBJECTS
from importance_lab.bag.labels import LabelRow, SceneLabels
from importance_lab.cli import main
from importance_lab.evaluation import methods as m
from importance_lab.evaluation.records import ObjectOutput, ScoreDetails, scene_records
from importance_lab.evaluation.runner import Job, run_job
from importance_lab.evaluation.tables import build_table
from importance_lab.perception.bag import perturb_bag, perturb_folder
from importance_lab.perception.noise import (
    GHOST_ID_BASE,
    ObjectFrame,
    ObjectState,
    PerceptionNoise,
)
from importance_lab.perception.profile import (
    ProfileError,
    bundled_profiles,
    load_profile,
    parse_profile,
)
from importance_node.core.config import EstimatorConfig
from importance_node.typestore import typestore

BUNDLED = load_profile("centerpoint_nuscenes")


def _quiet(**changes: object):
    """A profile without any noise, then ``changes`` (dotted groups as dataclasses)."""
    p = replace(
        BUNDLED, position_sigma_long_m=0.0, position_sigma_lat_m=0.0, heading_sigma_rad=0.0,
        velocity_sigma_mps=0.0, id_switch_rate_hz=0.0, latency_s=0.0,
        missed=replace(BUNDLED.missed, rate_near=0.0, rate_far=0.0),
        false_positives=replace(BUNDLED.false_positives, rate_hz=0.0),
    )  # fmt: skip
    return replace(p, **changes)


def _frames(objects: int = 200, steps: int = 400, spacing: float = 3.0) -> list[ObjectFrame]:
    """Objects on a line 5 m from the ego (so near rates apply), 20 Hz."""
    out = []
    for k in range(steps):
        objs = tuple(
            ObjectState(i + 1, 5.0, spacing * i - 300.0, 0.0, 0.0, 2.0, 0.0, 4.5, 1.9, 1.5, 6)
            for i in range(objects)
        )
        out.append(ObjectFrame(k * 50_000_000, (0.0, 0.0), objs))
    return out


ROUTE = np.c_[np.linspace(-100, 100, 201), np.zeros(201)]


def test_bundled_profiles_load_and_name_their_source():
    assert {"centerpoint_nuscenes", "degraded"} <= set(bundled_profiles())
    for name in bundled_profiles():
        assert load_profile(name).source


def test_miss_rate_is_honoured_and_misses_come_in_bursts():
    p = _quiet(missed=replace(BUNDLED.missed, rate_near=0.2, rate_far=0.2, correlation_s=0.5))
    noisy = PerceptionNoise(p, 7, "s").apply(_frames(), ROUTE)
    missed = np.array([[v is None for v in f.association.values()] for f in noisy])
    assert abs(missed.mean() - 0.2) < 0.02
    # consecutive frames agree far more often than independent draws would (0.68)
    agree = (missed[1:] == missed[:-1]).mean()
    assert agree > 0.85


def test_miss_rate_grows_with_distance():
    p = _quiet(missed=replace(BUNDLED.missed, rate_near=0.0, rate_far=1.0, near_m=10, far_m=50))
    frames = _frames(objects=50, steps=20)
    near = [replace(f, objects=tuple(replace(o, x=5.0, y=0.0) for o in f.objects)) for f in frames]
    far = [replace(f, objects=tuple(replace(o, x=60.0, y=0.0) for o in f.objects)) for f in frames]
    assert all(v is not None for f in PerceptionNoise(p, 1, "s").apply(near, ROUTE)
               for v in f.association.values())  # fmt: skip
    assert all(v is None for f in PerceptionNoise(p, 1, "s").apply(far, ROUTE)
               for v in f.association.values())  # fmt: skip


def test_pose_and_velocity_errors_have_the_profile_spread():
    p = _quiet(position_sigma_long_m=0.5, position_sigma_lat_m=0.2, heading_sigma_rad=0.1,
               velocity_sigma_mps=0.3, error_correlation_s=0.2)  # fmt: skip
    frames = _frames(objects=300, steps=200)
    noisy = PerceptionNoise(p, 3, "s").apply(frames, ROUTE)
    truth = {(f.stamp_ns, o.id): o for f in frames for o in f.objects}
    err = np.array([
        (o.x - t.x, o.y - t.y, o.yaw - t.yaw, o.vx - t.vx, o.vy - t.vy)
        for f in noisy for o in f.objects for t in [truth[(f.stamp_ns, o.id)]]
    ])  # fmt: skip
    # yaw 0: x is longitudinal, y lateral
    np.testing.assert_allclose(err.std(axis=0), [0.5, 0.2, 0.1, 0.3, 0.3], rtol=0.06)
    np.testing.assert_allclose(err.mean(axis=0), 0.0, atol=0.02)


def test_id_switch_and_false_positive_rates_are_honoured():
    fp = replace(BUNDLED.false_positives, rate_hz=4.0, lifetime_s=0.5)
    p = _quiet(id_switch_rate_hz=0.5, false_positives=fp)
    frames = _frames(objects=100, steps=400)
    noisy = PerceptionNoise(p, 5, "s").apply(frames, ROUTE)
    switches = sum(
        a.association[k] != b.association[k]
        for a, b in itertools.pairwise(noisy) for k in a.association
    )  # fmt: skip
    seconds = 100 * 399 * 0.05
    assert abs(switches / seconds - 0.5) < 0.05
    ghosts = [sum(o.id >= GHOST_ID_BASE for o in f.objects) for f in noisy]
    assert abs(np.mean(ghosts) - 4.0 * 0.5) < 0.3  # births x lifetime alive at a time
    ghost = next(o for f in noisy for o in f.objects if o.id >= GHOST_ID_BASE)
    assert abs(ghost.y) <= fp.lateral_m + 1e-9  # near the route (the x axis)


def test_latency_delays_the_content_not_the_stamp():
    p = _quiet(latency_s=0.1)
    frames = [replace(f, objects=tuple(replace(o, x=float(k)) for o in f.objects))
              for k, f in enumerate(_frames(objects=2, steps=10))]  # fmt: skip
    noisy = PerceptionNoise(p, 0, "s").apply(frames, ROUTE)
    assert [f.stamp_ns for f in noisy] == [f.stamp_ns for f in frames]
    assert [f.objects[0].x for f in noisy] == [0.0, 0.0, 0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]


def test_each_object_has_its_own_stream():
    p = load_profile("degraded")
    frames = _frames(objects=5, steps=30)
    fewer = [replace(f, objects=f.objects[:3]) for f in frames]
    a = PerceptionNoise(p, 9, "s").apply(frames, ROUTE)
    b = PerceptionNoise(p, 9, "s").apply(fewer, ROUTE)
    for fa, fb in zip(a, b, strict=True):
        kept = {o.id: o for o in fa.objects if o.id < GHOST_ID_BASE and o.id <= 3}
        assert kept == {o.id: o for o in fb.objects if o.id < GHOST_ID_BASE and o.id <= 3}


def _objects_raw(bag: Path) -> list[bytes]:
    with AnyReader([bag], default_typestore=typestore()) as reader:
        return [bytes(d) for c, _, d in reader.messages() if c.topic == TOPIC_OBJECTS]


def _other_raw(bag: Path) -> list[tuple[str, int, bytes]]:
    with AnyReader([bag], default_typestore=typestore()) as reader:
        return [(c.topic, t, bytes(d)) for c, t, d in reader.messages()
                if c.topic != TOPIC_OBJECTS]  # fmt: skip


def test_transform_is_deterministic_and_touches_only_the_object_list(scene_bag, tmp_path):
    p = load_profile("degraded")
    a = perturb_bag(scene_bag, tmp_path / "a" / scene_bag.name, p, seed=4)
    b = perturb_bag(scene_bag, tmp_path / "b" / scene_bag.name, p, seed=4)
    c = perturb_bag(scene_bag, tmp_path / "c" / scene_bag.name, p, seed=5)
    assert a == b and a != c
    assert _objects_raw(tmp_path / "a" / scene_bag.name) == _objects_raw(
        tmp_path / "b" / scene_bag.name
    )
    assert _objects_raw(tmp_path / "a" / scene_bag.name) != _objects_raw(scene_bag)
    assert _other_raw(tmp_path / "a" / scene_bag.name) == _other_raw(scene_bag)


def _write_profile(path: Path, **changes: object) -> Path:
    data = yaml.safe_load(Path(__file__).parents[2].joinpath(
        "importance_lab/perception/profiles/centerpoint_nuscenes.yaml").read_text())  # fmt: skip
    for key, value in changes.items():
        target = data
        *parents, last = key.split(".")
        for part in parents:
            target = target[part]
        if value is _DELETE:
            del target[last]
        else:
            target[last] = value
    path.write_text(yaml.safe_dump(data))
    return path


_DELETE = object()


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"latency": 0.1}, "unknown key(s) ['latency']"),
        ({"missed.rate_near": _DELETE}, "missing key(s) ['missed.rate_near']"),
        ({"missed.rate_far": 1.5}, "missed.rate_far = 1.5 is outside [0, 1]"),
        ({"heading_sigma_rad": "small"}, "heading_sigma_rad must be a number"),
        ({"velocity_sigma_mps": float("nan")}, "velocity_sigma_mps = nan is outside"),
        ({"false_positives.range_m": [50.0, 5.0]}, "is not [near, far]"),
        ({"id_switches": 0.1}, "id_switches must be a mapping"),
    ],
)
def test_bad_profile_files_are_refused_by_key(tmp_path, changes, message):
    path = _write_profile(tmp_path / "p.yaml", **changes)
    with pytest.raises(ProfileError) as err:
        load_profile(path)
    assert message in str(err.value) and str(path) in str(err.value)


def test_unreadable_profiles_are_refused(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [unclosed\n")
    with pytest.raises(ProfileError, match="not valid YAML"):
        load_profile(bad)
    with pytest.raises(ProfileError, match="no perception profile 'nonesuch'"):
        load_profile("nonesuch")
    with pytest.raises(ProfileError, match="must be a mapping"):
        parse_profile([1, 2], "list.yaml")


def test_cli_reports_a_bad_profile(tmp_path, capsys, scene_bag):
    path = _write_profile(tmp_path / "p.yaml", **{"missed.near_m": -1})
    code = main(["scenes", "perturb", str(scene_bag.parent), str(tmp_path / "out"),
                 "--perception-noise", str(path)])  # fmt: skip
    assert code == 2
    assert "missed.near_m = -1 is outside" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def _records(bag: Path):
    outcome = run_job(Job(bag, "full", EstimatorConfig().to_flat()))
    assert outcome.error is None, outcome.error
    return outcome.records


def test_missed_objects_are_scored_zero_not_dropped(scene_bag, tmp_path):
    clean = _records(scene_bag)
    every = _quiet(missed=replace(BUNDLED.missed, rate_near=1.0, rate_far=1.0))
    perturb_folder(scene_bag.parent, tmp_path / "all_missed", every, 0, log=lambda _: None)
    missed = _records(tmp_path / "all_missed" / scene_bag.name)
    assert [r.object_id for r in missed] == [r.object_id for r in clean]
    assert all(not r.detected and r.importance == 0.0 for r in missed)
    table = build_table("all", {"full": missed})
    for row in table.rows:
        assert row.y_true.size == len(clean) and not row.y_score.any()


def test_switched_ids_are_joined_back_to_their_labels(scene_bag, tmp_path):
    clean = _records(scene_bag)
    perturb_folder(scene_bag.parent, tmp_path / "switched", _quiet(id_switch_rate_hz=100.0), 0,
                   log=lambda _: None)  # fmt: skip
    sidecar = json.loads((tmp_path / "switched" / f"{scene_bag.name}.perception.json").read_text())
    last = sidecar["association"][max(sidecar["association"], key=int)]
    assert all(str(v) != k for k, v in last.items())  # every track got a fresh id
    switched = _records(tmp_path / "switched" / scene_bag.name)
    assert [(r.object_id, r.distance) for r in switched] == [
        (r.object_id, r.distance) for r in clean
    ]
    assert all(r.detected for r in switched)


def test_inverse_distance_scores_a_missed_object_zero():
    recs = [
        m.ObjectRecord("s", 0, "1", "vehicle", 1, 5.0, 0.9),
        m.ObjectRecord("s", 0, "2", "vehicle", 0, 20.0, 0.1),
        m.ObjectRecord("s", 0, "3", "vehicle", 1, math.nan, 0.0, detected=False),
    ]
    np.testing.assert_array_equal(m.scored(m.inverse_distance, recs), [1.0, 0.0, 0.0])
    np.testing.assert_array_equal(m.scored(m.everything_important, recs), [1.0, 1.0, 0.0])


def test_a_missed_object_is_scored_under_its_coasted_track():
    """Missed at its annotation frame: scored under the last id perception published it
    with when the result there holds that id (coasted); else 0, never dropped."""
    rows = tuple(
        LabelRow("s", 300, oid, "vehicle", marks, 4)
        for oid, marks in (("1", 4), ("2", 0), ("3", 4), ("4", 0))
    )
    labels = SceneLabels(Path("s.labels.csv"), "s", rows)
    association = {
        100: {"1": "11", "2": "12", "3": None, "4": "14"},
        200: {"1": "21", "2": "12", "3": None, "4": None},  # "1" switched its id to 21
        300: {"1": None, "2": None, "3": None, "4": None},  # perception missed them all
    }
    coasted = ScoreDetails(0.0, 0.4, 0.0, 0.1, 0.1, "object_hard_stop", 2.0, unseen_s=0.1)
    outputs = {300: {"21": ObjectOutput(12.0, 0.8, math.nan, -8.0, coasted),
                     "11": ObjectOutput(30.0, 0.2, math.nan, -20.0)}}  # fmt: skip
    recs = {r.object_id: r for r in scene_records(labels, outputs, "s", association)}
    assert list(recs) == ["1", "2", "3", "4"]
    one = recs["1"]  # its last id (21, not 11) is coasted at the annotation frame
    assert one.detected and one.importance == 0.8 and one.distance == 12.0
    assert one.unseen_s == 0.1
    for oid in ("2", "4"):  # last ids 12 and 14: no longer coasted there
        assert not recs[oid].detected and recs[oid].importance == 0.0
    assert not recs["3"].detected  # never published
    # the baselines see the coasted track too (Inverse Distance by its predicted box)
    np.testing.assert_array_equal(
        m.scored(m.everything_important, list(recs.values())), [1.0, 0.0, 0.0, 0.0]
    )
