"""Fitting the learned combiner (evaluation/combiner_fit.py): weights recovered from a
synthetic set, monotone weights bounded at 0, the threshold placed on other scenes, and
the file it writes read back by the estimator's loader."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from importance_lab.evaluation.combiner_fit import Samples, fit_combiner, fit_weights
from importance_node.scoring.learned import MONOTONE, NAMES, load_combiner

TRUE = {"removal": 4.0, "route_ahead": 2.5, "speed": -1.5}


def _samples(n: int, seed: int, scene: str) -> Samples:
    rng = np.random.default_rng(seed)
    x = rng.uniform(0.0, 1.0, (n, len(NAMES)))
    z = -3.0 + sum(w * x[:, NAMES.index(k)] for k, w in TRUE.items())
    y = (rng.uniform(size=n) < 1.0 / (1.0 + np.exp(-z))).astype(np.int64)
    return Samples(x, y, (scene,))


def test_fit_recovers_the_weights_of_a_synthetic_set() -> None:
    s = _samples(20000, 1, "train")
    w, b = fit_weights(s.x, s.y, l2=0.0)
    got = dict(zip(NAMES, w, strict=True))
    for name, value in TRUE.items():
        assert got[name] == pytest.approx(value, abs=0.35), name
    assert b == pytest.approx(-3.0, abs=0.35)
    others = [abs(v) for k, v in got.items() if k not in TRUE]
    assert max(others) < 0.3


def test_monotone_weights_stay_non_negative_when_the_data_point_the_other_way() -> None:
    s = _samples(5000, 2, "train")
    flipped = Samples(s.x, 1 - s.y, s.scenes)  # removal now lowers the odds
    w, _ = fit_weights(flipped.x, flipped.y)
    assert np.all(w[MONOTONE] >= 0.0)
    assert w[NAMES.index("removal")] == 0.0
    assert w[NAMES.index("speed")] > 0.5  # free to take either sign


def test_threshold_from_calibration_scenes_and_the_file_round_trips(tmp_path: Path) -> None:
    model = fit_combiner(_samples(3000, 3, "train"), _samples(1000, 4, "cal"))
    assert 0.0 < model.threshold < 1.0
    path = tmp_path / "combiner.yaml"
    path.write_text(model.to_yaml({"fitted_by": "test"}))
    back = load_combiner(path)
    assert np.array_equal(back.weights, model.weights)
    assert (back.bias, back.threshold) == (model.bias, model.threshold)


def test_fitting_and_calibration_scenes_must_differ() -> None:
    with pytest.raises(ValueError, match="share scenes: same"):
        fit_combiner(_samples(500, 5, "same"), _samples(500, 6, "same"))
    one_class = Samples(np.zeros((10, len(NAMES))), np.zeros(10, dtype=np.int64), ("a",))
    with pytest.raises(ValueError, match="important and unimportant"):
        fit_weights(one_class.x, one_class.y)
