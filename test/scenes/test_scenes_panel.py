"""Label version 2 without SUMO: the panel's kinds and thresholds, its file, the fit to
HOIST's statistics, relabelling from features, the statistics table and Fleiss' kappa."""

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from importance_lab.cli import main
from importance_lab.scenes.ground_truth import fit as fit_mod
from importance_lab.scenes.ground_truth.features import FAR, ObjectFeatures, SceneFeatures
from importance_lab.scenes.ground_truth.panel import (
    DEFAULT_PANEL_FILE,
    CounterfactualWatcher,
    FeatureTable,
    Panel,
    RiskWatcher,
    SituationalWatcher,
    default_panel,
    load_panel,
)
from importance_lab.scenes.index import (
    LabelRow,
    SceneRecord,
    features_path,
    index_csv,
    labels_csv,
    read_index,
    read_labels,
)
from importance_lab.scenes.relabel import relabel
from importance_lab.scenes.stats import fleiss_kappa, histogram, report, within_hoist

BINS = 12  # 6 s in 0.5 s bins


def _obj(
    cls="vehicle",
    distance=10.0,
    dev=0.0,
    dev_from_s=1.0,
    gap=FAR,
    ttc=FAR,
    situation=None,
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
    a = CounterfactualWatcher("a", 3.0, 1.0, 1.0, top_k=2, radius_m=30.0)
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
    a = SituationalWatcher("s", 2.0, 5.0, 10.0, 4.0, 1.0, 20.0, 1.0, 6.0, 2.0, 0.0, top_k=9)
    assert a.marks(FeatureTable([scene])).tolist() == [True, True, False, False, True, False]
    braking = replace(scene, ego_accel=-2.5)
    assert a.marks(FeatureTable([braking])).tolist()[3]
    assert replace(a, follower_close_m=5.0).marks(FeatureTable([scene])).tolist()[3]
    beside = _scene("b", [_obj(gap=0.8), _obj(gap=3.0)])
    assert replace(a, close_m=1.0).marks(FeatureTable([beside])).tolist() == [True, False]
    strict = replace(a, leader_headway_s=1.0, leader_min_gap_m=5.0, top_k=1)
    # top_k 1: only the nearest of those it attends to (the merging car at 6 m)
    assert strict.marks(FeatureTable([scene])).tolist() == [False, True] + [False] * 4


def test_risk_watcher_ttc_buffer_and_gap():
    scene = _scene("s", [_obj(ttc=1.2), _obj(gap=0.4), _obj(ttc=2.5), _obj()])
    t = FeatureTable([scene])
    a = RiskWatcher("r", 3.0, 0.5, 1.5, 0.5, 0.0, 9)
    assert a.marks(t).tolist() == [True, True, False, False]
    b = RiskWatcher("r", 3.0, 0.0, 3.0, 0.1, 0.0, 9)
    assert b.marks(t).tolist() == [True, False, True, False]
    # gap_cf (what-if rollouts) equals the factual gap in these objects
    assert replace(b, what_if_gap_m=0.5).marks(t).tolist() == [True, True, True, False]
    with pytest.raises(ValueError, match="buffer_m"):
        replace(a, buffer_m=0.7).marks(t)


def test_top_k_is_per_scene():
    scenes = [_scene(f"s{i}", [_obj(dev=4.0), _obj(dev=3.0)]) for i in range(3)]
    t = FeatureTable(scenes)
    a = CounterfactualWatcher("a", 3.0, 1.0, 1.0, top_k=1, radius_m=50.0)
    assert a.marks(t).tolist() == [True, False] * 3


def test_panel_file_round_trip_and_errors(tmp_path):
    panel = default_panel()
    assert panel.n >= 7 and len({a.kind for a in panel.annotators}) >= 3
    assert panel.label_version == 2 and panel.important_threshold() == math.floor(0.6 * panel.n)
    path = tmp_path / "p.yaml"
    path.write_text(panel.to_yaml())
    assert load_panel(path) == panel
    assert load_panel(DEFAULT_PANEL_FILE) == panel
    path.write_text(panel.to_yaml().replace("kind: risk", "kind: psychic", 1))
    with pytest.raises(ValueError, match="unknown kind 'psychic'"):
        load_panel(path)
    with pytest.raises(ValueError, match=">= 7 annotators of >= 3 kinds"):
        Panel(panel.annotators[:3])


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
    before = fit_mod.score_group(start, "a", groups["a"]).loss
    panel, scores = fit_mod.fit_panel(groups, trials=150, refine=150, seed=1, log=lambda _: None)
    start_mean = fit_mod.score_group(start, "a", groups["a"]).mean
    assert scores[0].loss < before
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
        (folder / f"{s.scene}.labels.csv").write_text(labels_csv(rows))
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
        rows = read_labels(tmp_path / f"{s.scene}.labels.csv")
        expected = panel.mark_counts(s)
        assert {r.object_id: r.marks for r in rows} == expected
        assert {r.label_version for r in rows} == {2} and {r.annotators for r in rows} == {9}
    rec = read_index(tmp_path / "index.csv")
    assert {r.label_version for r in rec} == {2}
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
