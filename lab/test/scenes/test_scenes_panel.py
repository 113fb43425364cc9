"""Label version 3 without SUMO: the panel's kinds and thresholds, its file, the fit to
HOIST's statistics, relabelling from features, the statistics table and Fleiss' kappa."""

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from importance_lab.bag.labels import LabelRow, format_labels, read_labels
from importance_lab.cli import main
from importance_lab.scenes.ground_truth import fit as fit_mod
from importance_lab.scenes.ground_truth.features import FAR, ObjectFeatures, SceneFeatures
from importance_lab.scenes.ground_truth.panel import (
    DEFAULT_PANEL_FILE,
    FITTED_PANELS,
    CounterfactualWatcher,
    FeatureTable,
    Panel,
    RiskWatcher,
    SituationalWatcher,
    default_panel,
    load_panel,
)
from importance_lab.scenes.index import SceneRecord, features_path, index_csv, read_index
from importance_lab.scenes.relabel import relabel
from importance_lab.scenes.stats import (
    bin_standard_errors,
    fleiss_kappa,
    histogram,
    report,
    within_hoist,
)

BINS = 12  # 6 s in 0.5 s bins


def _obj(
    cls="vehicle",
    distance=10.0,
    dev=0.0,
    dev_from_s=1.0,
    gap=FAR,
    ttc=FAR,
    situation=None,
    path_gap=FAR,
    lon=5.0,
) -> ObjectFeatures:
    ramp = [dev if (b + 1) * 0.5 >= dev_from_s else 0.0 for b in range(BINS)]
    kind = "pedestrian" if cls == "pedestrian" else "car"
    return ObjectFeatures(
        "x",
        kind,
        distance,
        {"remove": (ramp, [0.0] * BINS)},
        [gap] * BINS,
        [gap] * BINS,
        {b: [ttc] * BINS for b in ("0", "0.5", "1")},
        situation or {},
        [path_gap] * BINS,
        [10.0 if path_gap < FAR else FAR] * BINS,
        {"lon": lon, "lat": 0.0, "rel_yaw": 0.0, "speed": 5.0},
    )


def _scene(name, objects, speed=8.0, accel=0.0) -> SceneFeatures:
    return SceneFeatures(name, 6.0, speed, accel, {str(i + 1): o for i, o in enumerate(objects)})


def test_counterfactual_watcher_horizon_tolerance_radius_and_top_k():
    scene = _scene(
        "s",
        [
            _obj(dev=5.0, distance=5.0),
            _obj(dev=3.0, distance=8.0),
            _obj(dev=2.0, distance=9.0),
            _obj(dev=5.0, dev_from_s=4.0),  # only beyond a 3 s horizon
            _obj(dev=5.0, distance=45.0),  # outside the radius
            _obj(dev=0.5),  # below the tolerance
        ],
    )
    t = FeatureTable([scene])
    a = CounterfactualWatcher("a", 3.0, 1.0, 1.0, top_k=2, radius_m=30.0, watch_one_m=0.0)
    assert a.marks(t).tolist() == [True, True, False, False, False, False]
    wide = replace(a, top_k=5, horizon_s=5.0)
    assert wide.marks(t).tolist() == [True, True, True, True, False, False]


def test_situational_watcher_roles():
    scene = _scene(
        "s",
        [
            _obj(situation={"leader_gap": 12.0}),  # 1.5 s headway at 8 m/s
            _obj(situation={"merging_dist": 6.0}),
            _obj(situation={"crossing_ego_dist": 30.0}),
            _obj(situation={"follower_gap": 4.0}),  # the ego does not brake
            _obj(
                situation={
                    "junction_ego_dist": 16.0,  # ego there in 2 s
                    "junction_foe_dist": 20.0,
                    "junction_foe_speed": 10.0,  # foe there in 2 s
                    "junction_ego_yields": 1.0,
                }
            ),
            _obj(),
        ],
    )
    a = SituationalWatcher("s", 2.0, 5.0, 10.0, 4.0, 1.0, 20.0, 1.0, 6.0, 2.0, 0.0,
                           ahead_headway_s=0.0, ahead_min_gap_m=0.0, path_look_s=3.0,
                           path_m=0.0, top_k=9, watch_one_m=0.0)  # fmt: skip
    assert a.marks(FeatureTable([scene])).tolist() == [True, True, False, False, True, False]
    braking = replace(scene, ego_accel=-2.5)
    assert a.marks(FeatureTable([braking])).tolist()[3]
    assert replace(a, follower_close_m=5.0).marks(FeatureTable([scene])).tolist()[3]
    beside = _scene("b", [_obj(gap=0.8), _obj(gap=3.0)])
    assert replace(a, close_m=1.0).marks(FeatureTable([beside])).tolist() == [True, False]
    strict = replace(a, leader_headway_s=1.0, leader_min_gap_m=5.0, top_k=1)
    # top_k 1: only the nearest of those it attends to (the merging car at 6 m)
    assert strict.marks(FeatureTable([scene])).tolist() == [False, True] + [False] * 4


def _situational(**kw):
    base = dict(leader_headway_s=0.0, leader_min_gap_m=0.0, merging_m=0.0, junction_s=0.0,
                junction_window_s=0.0, crossing_m=0.0, follower_brake_mps2=9.0,
                follower_gap_m=0.0, follower_close_m=0.0, close_m=0.0, ahead_headway_s=0.0,
                ahead_min_gap_m=0.0, path_look_s=3.0, path_m=0.0, top_k=9,
                watch_one_m=0.0)  # fmt: skip
    return SituationalWatcher("s", **{**base, **kw})


def test_situational_nearest_vehicle_on_the_route_ahead_in_any_lane_and_path_entry():
    scene = _scene(
        "s",
        [
            _obj(situation={"route_ahead_dist": 18.0}),  # next lane, 18 m along the route
            _obj(situation={"route_ahead_dist": 30.0}),  # farther along the route
            _obj(path_gap=0.5, lon=12.0),  # steps onto the ego's path in front
            _obj(path_gap=0.5, lon=-6.0),  # behind the ego: its path is not ahead of it
            _obj(path_gap=3.0, lon=12.0),  # stays 3 m off the path
        ],
    )
    t = FeatureTable([scene])
    # 2 s headway at 8 m/s = 16 m < 18 m; a 20 m minimum gap reaches it
    assert not _situational(ahead_headway_s=2.0).marks(t).any()
    near = _situational(ahead_headway_s=2.0, ahead_min_gap_m=20.0).marks(t)
    assert near.tolist() == [True, False, False, False, False]  # only the nearest one
    assert _situational(ahead_headway_s=5.0).marks(t).tolist()[:2] == [True, False]
    assert _situational(path_m=1.0).marks(t).tolist() == [False, False, True, False, False]


def test_every_annotator_watches_at_least_the_most_relevant_object():
    scene = _scene(
        "s",
        [
            _obj(distance=9.0, lon=-9.0),  # behind: watch distance 19 m
            _obj(distance=14.0, lon=14.0),  # in front
            _obj(distance=30.0, situation={"route_ahead_dist": 12.0}),  # on the route, 12 m
        ],
    )
    empty = _scene("e", [_obj(distance=45.0, lon=45.0)])
    t = FeatureTable([scene, empty])
    assert t.watch_distance.tolist() == [19.0, 14.0, 12.0, 45.0]
    assert not _situational().marks(t).any()
    assert _situational(watch_one_m=20.0).marks(t).tolist() == [False, False, True, False]
    risk = RiskWatcher("r", 3.0, 0.5, 1.5, 0.5, 0.0, 9, watch_one_m=50.0)
    assert risk.marks(t).tolist() == [False, False, True, True]
    # someone who already watches an object adds nothing
    busy = _scene("b", [_obj(ttc=1.0, distance=20.0), _obj(distance=5.0)])
    assert risk.marks(FeatureTable([busy])).tolist() == [True, False]
    cf = CounterfactualWatcher("c", 3.0, 1.0, 1.0, top_k=2, radius_m=30.0, watch_one_m=13.0)
    assert cf.marks(t).tolist() == [False, False, True, False]


def test_risk_watcher_ttc_buffer_and_gap():
    scene = _scene("s", [_obj(ttc=1.2), _obj(gap=0.4), _obj(ttc=2.5), _obj()])
    t = FeatureTable([scene])
    a = RiskWatcher("r", 3.0, 0.5, 1.5, 0.5, 0.0, 9, watch_one_m=0.0)
    assert a.marks(t).tolist() == [True, True, False, False]
    b = RiskWatcher("r", 3.0, 0.0, 3.0, 0.1, 0.0, 9, watch_one_m=0.0)
    assert b.marks(t).tolist() == [True, False, True, False]
    # gap_cf (what-if rollouts) equals the factual gap in these objects
    assert replace(b, what_if_gap_m=0.5).marks(t).tolist() == [True, True, True, False]
    with pytest.raises(ValueError, match="buffer_m"):
        replace(a, buffer_m=0.7).marks(t)


def test_top_k_is_per_scene():
    scenes = [_scene(f"s{i}", [_obj(dev=4.0), _obj(dev=3.0)]) for i in range(3)]
    t = FeatureTable(scenes)
    a = CounterfactualWatcher("a", 3.0, 1.0, 1.0, top_k=1, radius_m=50.0, watch_one_m=0.0)
    assert a.marks(t).tolist() == [True, False] * 3


def test_top_k_gives_equal_scores_to_the_nearer_object_whatever_the_listing():
    # two pedestrians on one crossing: the same crossing distance, so the same score
    crossing = {"crossing_ego_dist": 20.0}
    near = _obj("pedestrian", distance=30.0, situation=crossing)
    far = _obj("pedestrian", distance=31.0, situation=crossing)
    a = SituationalWatcher("s", *([1.0] * 14), top_k=1, watch_one_m=0.0)
    a = replace(a, crossing_m=25.0)
    for objects, marked in (([near, far], [True, False]), ([far, near], [False, True])):
        assert a.marks(FeatureTable([_scene("s", objects)])).tolist() == marked


def test_relabelling_the_bundled_bags_reproduces_their_labels(repo_root, tmp_path):
    bags = repo_root / "bags"
    for path in bags.iterdir():
        if path.name == "index.csv" or path.name.endswith((".labels.csv", ".gt.json")):
            (tmp_path / path.name).write_bytes(path.read_bytes())
    assert relabel(tmp_path, default_panel()) == len(read_index(bags / "index.csv"))
    for path in sorted(tmp_path.iterdir()):
        assert path.read_bytes() == (bags / path.name).read_bytes(), path.name


def test_panel_file_round_trip_and_errors(tmp_path):
    panel = default_panel()
    assert panel.n >= 7 and len({a.kind for a in panel.annotators}) >= 3
    assert panel.label_version == 3 and panel.important_threshold() == math.floor(0.6 * panel.n)
    assert FITTED_PANELS[3] == panel.digest()
    path = tmp_path / "p.yaml"
    path.write_text(panel.to_yaml())
    assert load_panel(path) == panel
    assert load_panel(DEFAULT_PANEL_FILE) == panel
    path.write_text(panel.to_yaml().replace("kind: risk", "kind: psychic", 1))
    with pytest.raises(ValueError, match="unknown kind 'psychic'"):
        load_panel(path)
    with pytest.raises(ValueError, match=">= 7 annotators of >= 3 kinds"):
        Panel(panel.annotators[:3])


def test_a_label_version_names_one_fitted_panel(tmp_path):
    panel = default_panel()
    path = tmp_path / "p.yaml"
    edited = replace(panel, annotators=(replace(panel.annotators[0], top_k=9),
                                        *panel.annotators[1:]))  # fmt: skip
    path.write_text(edited.to_yaml())
    with pytest.raises(ValueError, match="label_version 3 is the fitted panel"):
        load_panel(path)  # a refit or edit cannot pass for version 3's labels
    path.write_text(replace(edited, label_version=4).to_yaml())
    assert load_panel(path).label_version == 4
    path.write_text(replace(panel, label_version=2).to_yaml())
    with pytest.raises(ValueError, match="earlier definitions"):
        load_panel(path)
    path.write_text(panel.to_yaml().replace("label_version: 3\n", ""))
    with pytest.raises(ValueError, match="must name its label_version"):
        load_panel(path)


def test_fit_panel_command_writes_a_new_version(tmp_path, capsys):
    scenes = _synthetic_scenes(np.random.default_rng(5), 12)
    _write_folder(tmp_path, scenes, default_panel())
    out = tmp_path / "fitted.yaml"
    cmd = ["scenes", "fit-panel", str(tmp_path), "--out", str(out), "--trials", "20"]
    assert main([*cmd, "--refine", "20"]) == 0
    fitted = load_panel(out)
    assert fitted.label_version == max(FITTED_PANELS) + 1
    assert "--label-version 4" in fitted.provenance and "worst bin" in capsys.readouterr().out


def test_histogram_kappa_and_hoist_bounds():
    assert histogram([0, 1, 1, 2, 5]) == pytest.approx((20.0, 40.0, 20.0, 20.0))
    assert fleiss_kappa([0, 0, 9, 9], 9) == pytest.approx(1.0)
    assert fleiss_kappa([4, 5, 4, 5], 9) < 0.0  # raters split on every object
    # textbook two-category example: kappa from the definition
    m, n = np.array([2, 5, 0, 3]), 5
    agree = (m * (m - 1) + (n - m) * (n - m - 1)) / (n * (n - 1))
    p = m.sum() / (m.size * n)
    pe = p * p + (1 - p) ** 2
    assert fleiss_kappa(m, n) == pytest.approx((agree.mean() - pe) / (1 - pe))
    assert within_hoist((8.8, 44.9, 32.2, 13.9), 1.57)
    assert not within_hoist((8.8, 44.9, 32.2, 13.9), 1.9)
    assert not within_hoist((15.0, 40.0, 32.2, 12.8), 1.57)
    # binomial SE at HOIST's shares: 40 scenes, 44.9 % -> 7.9 points
    assert bin_standard_errors(40)[1] == pytest.approx(100 * math.sqrt(0.449 * 0.551 / 40))


def _synthetic_scenes(rng, count):
    """Scenes whose objects have graded effects, so that thresholds move the counts."""
    scenes = []
    for i in range(count):
        objs = []
        for j in range(int(rng.integers(3, 12))):
            dist = float(rng.uniform(3, 50))
            objs.append(
                _obj(
                    "pedestrian" if rng.random() < 0.15 else "vehicle",
                    distance=dist,
                    dev=float(rng.exponential(1.5)) * (1 if rng.random() < 0.5 else 0),
                    dev_from_s=float(rng.uniform(0.5, 5.0)),
                    gap=float(rng.uniform(0.0, 6.0)),
                    ttc=float(rng.exponential(3.0)),
                    situation={"leader_gap": dist} if j == 0 else {},
                )
            )
        scenes.append(_scene(f"scene_9_{i:03d}", objs))
    return scenes


def test_fit_moves_the_distribution_to_hoist():
    rng = np.random.default_rng(3)
    groups = {"a": FeatureTable(_synthetic_scenes(rng, 60))}
    start = fit_mod.make_panel(fit_mod._random(np.random.default_rng(0)))
    before = fit_mod.score_group(start, "a", groups["a"])
    panel, scores = fit_mod.fit_panel(groups, trials=150, refine=150, seed=1, log=lambda _: None)
    start_mean = before.mean
    assert fit_mod.total_loss(scores) < fit_mod.total_loss([before])
    assert scores[0].worst_bin < before.worst_bin
    assert abs(scores[0].mean - 1.57) < abs(start_mean - 1.57)
    again, _ = fit_mod.fit_panel(groups, trials=150, refine=150, seed=1, log=lambda _: None)
    assert again == panel  # deterministic for a seed


def _write_folder(folder, scenes, panel):
    records = []
    for s in scenes:
        counts = panel.mark_counts(s)
        rows = [
            LabelRow(s.scene, 1, oid, o.object_class.replace("car", "vehicle"), 0, 5, 1)
            for oid, o in s.objects.items()
        ]
        (folder / f"{s.scene}.labels.csv").write_text(format_labels(rows))
        features_path(folder, s.scene).write_text(json.dumps(s.to_json()))
        records.append(
            SceneRecord(s.scene, "grid", 9, 0, "turn", 1, 1.6, 3, 3, 0, 0, len(rows), 0, 0, 5,
                        32, 512, 1)
        )  # fmt: skip
        assert counts
    (folder / "index.csv").write_text(index_csv(records))


def test_relabel_and_stats_from_features(tmp_path, capsys):
    scenes = _synthetic_scenes(np.random.default_rng(5), 8)
    panel = default_panel()
    _write_folder(tmp_path, scenes, panel)
    assert relabel(tmp_path, panel) == 8
    for s in scenes:
        rows = read_labels(tmp_path / f"{s.scene}.labels.csv").rows
        expected = panel.mark_counts(s)
        assert {r.object_id: r.marks for r in rows} == expected
        assert {r.label_version for r in rows} == {3} and {r.annotators for r in rows} == {9}
    rec = read_index(tmp_path / "index.csv")
    assert {r.label_version for r in rec} == {3}
    text = report([tmp_path, tmp_path], panel)
    assert "HOIST, human annotators" in text and "| all |" in text
    assert "counterfactual vs risk" in text and "share marked per annotator" in text
    assert main(["scenes", "stats", str(tmp_path)]) == 0
    assert "Fleiss kappa" in capsys.readouterr().out


def test_relabel_refuses_a_folder_without_features(tmp_path):
    scenes = _synthetic_scenes(np.random.default_rng(5), 2)
    _write_folder(tmp_path, scenes, default_panel())
    features_path(tmp_path, scenes[1].scene).unlink()
    before = (tmp_path / "index.csv").read_text()
    with pytest.raises(FileNotFoundError, match="regenerate"):
        relabel(tmp_path, default_panel())
    assert (tmp_path / "index.csv").read_text() == before


def test_fit_objective_is_per_network_kind():
    ok = fit_mod.GroupScore("grid", (8.8, 44.9, 32.2, 13.9), 1.57, 64, 4, 0.0)
    off = fit_mod.GroupScore("city", (30.0, 40.0, 20.0, 10.0), 1.1, 40, 3, 21.2)
    pooled_ok = fit_mod.total_loss([ok])
    both = fit_mod.total_loss([ok, off])
    # the worst kind's worst bin counts in full, its mean outside the bounds on top
    assert both >= 21.2 + 20.0 * (1.57 - 1.1 - fit_mod.MEAN_SLACK)
    assert pooled_ok < 2.0  # only the pedestrian share (6.2 % vs 7.0 %) and ties


def test_path_features_and_ego_frame():
    from importance_lab.scenes.ground_truth.features import ego_frame, path_features
    from importance_lab.scenes.ground_truth.rollouts import Rollout, Variant
    from importance_lab.scenes.sim import ActorState

    steps = 120  # 6 s; the ego drives east at 10 m/s from x = 0
    t = np.arange(1, steps + 1) * 0.05
    ego_traj = np.stack([10 * t, 0 * t, 0 * t, 10 + 0 * t], axis=1)
    # a pedestrian at (30, 6) walking south at 1.5 m/s: on the path (y = 0) after 4 s
    ped = np.stack([30 + 0 * t, 6 - 1.5 * t, -np.pi / 2 + 0 * t, 1.5 + 0 * t], axis=1)
    factual = Rollout(Variant("factual"), ego_traj, {"p": ped})
    ego = ActorState("ego", "car", 0.0, 0.0, 0.0, 0.0, 10.0, 4.8, 2.2, 1.5)
    gaps, s = path_features(factual, ego, ped, 12)
    assert gaps[0] == pytest.approx(6.0 - 1.5 * 0.5, abs=0.01)  # after 0.5 s
    assert gaps[-1] == pytest.approx(0.0, abs=1e-6) and s[-1] == pytest.approx(30.0)
    assert gaps[7] == pytest.approx(0.0, abs=1e-6)  # bin 7 ends at 4 s
    person = ActorState("p", "pedestrian", 30.0, 6.0, 0.0, -np.pi / 2, 1.5, 0.5, 0.6, 1.8)
    geo = ego_frame(ego, person)
    assert geo["lon"] == 30.0 and geo["lat"] == 6.0
    assert geo["rel_yaw"] == pytest.approx(-np.pi / 2, abs=1e-4) and geo["speed"] == 1.5


def test_features_of_the_first_format_are_refused_naming_why():
    data = _scene("s", [_obj()]).to_json()
    data["format_version"] = 1
    with pytest.raises(ValueError, match="regenerate"):
        SceneFeatures.from_json(data)
    assert SceneFeatures.from_json(_scene("s", [_obj()]).to_json()) == _scene("s", [_obj()])
