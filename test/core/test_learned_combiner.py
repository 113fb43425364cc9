"""The learned combiner (scoring/learned.py, ``combiner.kind = learned``): its numpy
evaluation, monotonicity, the file it reads, the cause it names, and that ``rule`` (the
default) is untouched."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from importance_node.core.batch import RawScores
from importance_node.core.config import EstimatorConfig
from importance_node.core.types import Cause, ObjectClass
from importance_node.estimator import ImportanceEstimator, flag_threshold
from importance_node.scoring.combine import Learned, _Parts, combine_learned
from importance_node.scoring.learned import (
    FEATURES,
    MONOTONE,
    NAMES,
    FeatureInputs,
    LearnedCombiner,
    features,
    load_combiner,
)
from importance_node.scoring.road import Relation, RoadRelation
from importance_node.testing.scenarios import PEDESTRIAN, Actor, make_tick

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = ROOT / "config" / "combiner.yaml"
ROUTE = np.c_[np.linspace(-60.0, 200.0, 261), np.zeros(261)]
ACTORS = [
    Actor("leader", 12.0, 0.0, velocity=(2.0, 0.0)),
    Actor("far_ahead", 45.0, 0.0, velocity=(6.0, 0.0)),
    Actor("oncoming", 35.0, 6.0, yaw=np.pi, velocity=(-8.0, 0.0)),
    Actor("parked_off", 20.0, 25.0),
    Actor("walker", 8.0, 3.0, size=PEDESTRIAN, cls=ObjectClass.PEDESTRIAN),
]


def _weights(**given: float) -> np.ndarray:
    return np.array([given.get(n, 0.0) for n in NAMES])


def _file(tmp_path: Path, body: dict) -> Path:
    path = tmp_path / "combiner.yaml"
    path.write_text(yaml.safe_dump({"combiner": body}))
    return path


def _body(**change: object) -> dict:
    body: dict = {"version": 1, "threshold": 0.4, "bias": -2.0,
                  "weights": {n: 0.5 for n in NAMES}}  # fmt: skip
    body.update(change)
    return body


def _raw(m: int, steps: int = 20) -> RawScores:
    """Raw scores of ``m`` objects with no conflict, queued front to back 0, 1, 2."""
    nan = np.full((m, steps, 2), np.nan)
    codes = np.zeros(m, dtype=np.int64)
    return RawScores(np.zeros((steps, 2)), np.zeros(m), nan, np.full(m, steps), codes, codes,
                     codes, codes, nan, nan, np.zeros(m), np.array([2, 1, 0]))  # fmt: skip


def _inputs(m: int, rng: np.random.Generator) -> tuple[FeatureInputs, RoadRelation]:
    removal, pert, inter = rng.uniform(0, 1, m), rng.uniform(0, 1, m), rng.uniform(0, 1, m)
    attention = rng.uniform(0.1, 1.0, m)
    cf = np.maximum(np.maximum(removal, pert * attention), inter)
    ped = rng.uniform(size=m) < 0.3
    queued = np.maximum(cf, rng.uniform(0, 1, m))
    distance, proximity, speed = rng.uniform(0, 60, m), rng.uniform(0, 1, m), rng.uniform(0, 20, m)
    x = FeatureInputs(removal, pert, attention, inter, cf, queued, distance, proximity, ped, speed)
    relation = rng.integers(0, 5, m)
    entering = np.where(relation == Relation.ENTERING, 1.5, np.inf)
    road = RoadRelation(relation, np.zeros(m), np.ones(m), rng.uniform(-10, 60, m),
                        entering_time=entering)  # fmt: skip
    return x, road


def test_importance_is_the_logistic_of_the_weighted_features_by_hand() -> None:
    x = FeatureInputs(
        removal=np.array([0.6]), perturbation=np.array([0.5]), attention=np.array([0.8]),
        interaction=np.array([0.3]), counterfactual=np.array([0.6]), queued=np.array([0.7]),
        distance=np.array([10.0]), proximity=np.array([0.0]), is_pedestrian=np.array([False]),
        speed=np.array([7.5]),
    )  # fmt: skip
    road = RoadRelation(np.array([Relation.AHEAD]), np.zeros(1), np.ones(1), np.array([15.0]))
    feats = features(x, road)[0]
    by_name = dict(zip(NAMES, feats, strict=True))
    assert by_name["perturbation"] == pytest.approx(0.4)
    assert by_name["perturbation_far"] == pytest.approx(0.1)
    assert by_name["queue"] == pytest.approx(0.7)
    assert by_name["closeness"] == pytest.approx(np.exp(-0.5))
    assert by_name["speed"] == pytest.approx(0.5)
    assert by_name["route_ahead"] == pytest.approx(np.exp(-0.5))  # range 30 m
    assert by_name["route_oncoming"] == by_name["unrelated"] == by_name["pedestrian"] == 0.0
    model = LearnedCombiner(_weights(removal=2.0, route_ahead=1.0, speed=-0.4), -1.5, 0.5)
    z = -1.5 + 2.0 * 0.6 + 1.0 * np.exp(-0.5) - 0.4 * 0.5
    assert model.importance(feats[None])[0] == pytest.approx(1.0 / (1.0 + np.exp(-z)), rel=1e-12)


def test_raising_a_monotone_feature_never_lowers_importance() -> None:
    rng = np.random.default_rng(3)
    x, road = _inputs(200, rng)
    feats = features(x, road)
    w = np.where(MONOTONE, rng.uniform(0, 3, len(NAMES)), rng.normal(0, 2, len(NAMES)))
    model = LearnedCombiner(w, -2.0, 0.5)
    base = model.importance(feats)
    for i, f in enumerate(FEATURES):
        if not f.monotone:
            continue
        raised = feats.copy()
        raised[:, i] += rng.uniform(0.0, 0.5, len(feats))
        assert np.all(model.importance(raised) >= base), f.name


def test_more_removal_effect_never_lowers_the_estimators_importance(tmp_path: Path) -> None:
    """End to end: the estimator's importance of an object, through the features."""
    rng = np.random.default_rng(5)
    x, road = _inputs(50, rng)
    model = LearnedCombiner(np.where(MONOTONE, 1.0, -0.5), -2.0, 0.5)
    raw = _raw(50)
    cfg = EstimatorConfig()

    def run(removal: np.ndarray) -> np.ndarray:
        parts = _Parts(removal, x.perturbation, np.zeros(50), x.proximity, x.interaction,
                       x.attention)  # fmt: skip
        learned = Learned(model, road, x.speed)
        return combine_learned(raw, parts, x.distance, x.is_pedestrian, cfg, learned).importance

    assert np.all(run(x.removal + 0.3) >= run(x.removal))


def test_the_cause_names_the_largest_contribution() -> None:
    model = LearnedCombiner(_weights(removal=3.0, route_oncoming=2.0, speed=5.0), -1.0, 0.5)
    feats = np.zeros((3, len(NAMES)))
    feats[0, NAMES.index("removal")], feats[0, NAMES.index("route_oncoming")] = 0.9, 0.5
    feats[1, NAMES.index("removal")], feats[1, NAMES.index("route_oncoming")] = 0.1, 0.9
    feats[2, NAMES.index("speed")] = 1.0  # speed names no cause
    contributions = model.contributions(feats)
    named = [model.top_feature(c) for c in contributions]
    assert [NAMES[i] if i >= 0 else None for i in named] == ["removal", "route_oncoming", None]


def test_estimator_with_learned_combiner_publishes_its_causes_and_threshold(
    tmp_path: Path,
) -> None:
    weights = {n: 0.0 for n in NAMES} | {"route_ahead": 4.0, "pedestrian_proximity": 4.0}
    path = _file(tmp_path, _body(weights=weights, threshold=0.3))
    cfg = EstimatorConfig().replace_flat({"combiner.kind": "learned", "combiner.file": str(path)})
    result = ImportanceEstimator(cfg).step(make_tick(ACTORS, route=ROUTE))
    got = {s.id: s for s in result.scores}
    assert result.threshold == 0.3 == flag_threshold(cfg)
    assert got["far_ahead"].cause == Cause.ROUTE_AHEAD
    assert got["walker"].cause == Cause.PROXIMITY
    assert got["parked_off"].cause == Cause.NONE  # no feature raised it
    assert got["far_ahead"].importance > got["parked_off"].importance
    assert all(s.important == (s.importance >= 0.3) for s in result.scores)


@pytest.mark.parametrize(
    ("body", "key"),
    [
        ({"version": 1, "threshold": 0.4, "bias": 0.0}, "combiner.weights is missing"),
        (_body(threshold=1.5), "combiner.threshold"),
        (_body(bias="x"), "combiner.bias"),
        (_body(weights={n: 0.5 for n in NAMES[1:]}), "combiner.weights.removal is missing"),
        (_body(weights={n: 0.5 for n in NAMES} | {"colour": 1.0}), "weights.colour is unknown"),
        (_body(weights={n: 0.5 for n in NAMES} | {"removal": -1.0}), "removal must be >= 0"),
        (_body(version=7), "combiner.version"),
    ],
)  # fmt: skip
def test_a_broken_file_is_refused_naming_file_and_key(
    tmp_path: Path, body: dict, key: str
) -> None:
    path = _file(tmp_path, body)
    with pytest.raises(ValueError, match=re.escape(key)) as err:
        load_combiner(path)
    assert str(path) in str(err.value)
    cfg = EstimatorConfig().replace_flat({"combiner.kind": "learned", "combiner.file": str(path)})
    with pytest.raises(ValueError, match=re.escape(key)):
        ImportanceEstimator(cfg)


def test_a_missing_or_unreadable_file_is_refused(tmp_path: Path) -> None:
    missing = tmp_path / "nope.yaml"
    cfg = EstimatorConfig().replace_flat(
        {"combiner.kind": "learned", "combiner.file": str(missing)}
    )
    with pytest.raises(ValueError, match=re.escape(f"combiner.file: {missing} does not exist")):
        ImportanceEstimator(cfg)
    (tmp_path / "bad.yaml").write_text("combiner: [unclosed")
    with pytest.raises(ValueError, match=r"bad\.yaml: not a YAML file"):
        load_combiner(tmp_path / "bad.yaml")
    with pytest.raises(ValueError, match=r"combiner\.kind must be one of"):
        EstimatorConfig().replace_flat({"combiner.kind": "neural"})


def test_the_shipped_file_loads_with_monotone_weights() -> None:
    model = load_combiner(SHIPPED)
    assert np.all(model.weights[MONOTONE] >= 0.0)
    assert 0.0 < model.threshold < 1.0
    cfg = EstimatorConfig().replace_flat({"combiner.kind": "learned"})  # '' = the installed one
    installed = ImportanceEstimator(cfg).learned
    assert installed is not None and np.array_equal(installed.weights, model.weights)
    assert (installed.bias, installed.threshold) == (model.bias, model.threshold)


def test_rule_is_the_default_and_computes_no_features() -> None:
    est = ImportanceEstimator()
    assert est.config.combiner.kind == "rule" and est.learned is None
    assert est.threshold == est.config.threshold
    tick = make_tick(ACTORS, route=ROUTE)
    first = est.step(tick)
    est.reset()
    again = ImportanceEstimator(EstimatorConfig().replace_flat({"combiner.file": "/nowhere"}))
    second = again.step(tick)  # the file is not read for the rule
    assert [(s.importance, s.cause) for s in first.scores] == [
        (s.importance, s.cause) for s in second.scores
    ]
