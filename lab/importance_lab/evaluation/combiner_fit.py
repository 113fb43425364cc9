"""Fitting the learned combiner (:mod:`importance_node.scoring.learned`) on labelled bags.

The features of every labelled, not-ignored object at its annotation frame are collected
by replaying the bags as the node runs them (:func:`scene_features`); the weights are the
L2-regularised logistic regression of the labels on them, monotone features' weights
bounded at 0 (``scipy.optimize`` L-BFGS-B); the flag threshold is the F1-best one of the
fitted model on separate calibration bags (:func:`~importance_lab.evaluation.calibrate.
f1_threshold`, as ``importance calibrate`` places it). Labels are the scenes' panel
labels, never an estimator output.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

from importance_lab.evaluation.cache import job_key
from importance_lab.evaluation.calibrate import f1_threshold
from importance_lab.evaluation.replay import ReplaySettings, replay_ticks
from importance_lab.evaluation.runner import find_bags, load_scene_labels
from importance_node.core.config import EstimatorConfig
from importance_node.core.types import FloatArray
from importance_node.estimator import ImportanceEstimator
from importance_node.scoring.combine import Combined
from importance_node.scoring.learned import FEATURES, MONOTONE, NAMES, LearnedCombiner

L2 = 1e-2  # weight penalty: chosen by leave-one-set-out fits on the development sets


class FeatureEstimator(ImportanceEstimator):
    """The estimator with a zero-weight learned combiner, keeping each tick's features
    (the features do not depend on the weights)."""

    def __init__(self, config: EstimatorConfig) -> None:
        super().__init__(config.replace_flat({"combiner.kind": "rule"}))
        self.learned = LearnedCombiner(np.zeros(len(FEATURES)), 0.0, 0.5)
        self.last: FloatArray | None = None

    def _combine(self, *args, **kwargs) -> Combined:  # type: ignore[no-untyped-def]
        comb = super()._combine(*args, **kwargs)
        self.last = comb.features
        return comb


@dataclass(frozen=True)
class Samples:
    """Features (N, F) and labels (N,) of labelled objects, and the scenes they are from."""

    x: FloatArray
    y: np.ndarray
    scenes: tuple[str, ...]


def scene_features(bag: Path, config: EstimatorConfig,
                   settings: ReplaySettings | None = None) -> Samples:  # fmt: skip
    """The features of ``bag``'s labelled objects at their annotation frames.

    :raises ValueError: when a labelled object is not among its frame's scored objects.
    """
    labels = load_scene_labels(bag)
    stamps = set(labels.stamps)
    estimator = FeatureEstimator(config)
    rows: dict[int, dict[str, FloatArray]] = {}
    for tick, result in replay_ticks(bag, config, settings, estimator=estimator):
        if tick.stamp_ns in stamps and estimator.last is not None:
            scored = [s.id for s in result.scores if s.skipped is None]
            rows[tick.stamp_ns] = dict(zip(scored, estimator.last, strict=True))
    x, y = [], []
    for r in labels.rows:
        if r.label is None:
            continue
        frame = rows.get(r.annotation_stamp_ns, {})
        if r.object_id not in frame:
            raise ValueError(f"{bag}: labelled object {r.object_id} was not scored at "
                             f"{r.annotation_stamp_ns}")  # fmt: skip
        x.append(frame[r.object_id])
        y.append(r.label)
    return Samples(np.array(x).reshape(-1, len(FEATURES)), np.array(y, dtype=np.int64),
                   (labels.scene,))  # fmt: skip


def cached_features(bag: Path, config: EstimatorConfig, cache: Path | None) -> Samples:
    """:func:`scene_features`, kept in ``cache`` (keyed as ``importance eval --cache``
    keys a replay: bag, labels, configuration, settings and code)."""
    if cache is None:
        return scene_features(bag, config)
    key = job_key(bag, "combiner_features", config.to_flat(), ReplaySettings.from_node())
    path = Path(cache) / f"{key}.npz"
    if path.is_file():
        with np.load(path) as data:
            return Samples(data["x"], data["y"], (str(data["scene"]),))
    got = scene_features(bag, config)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.npz")
    np.savez(tmp, x=got.x, y=got.y, scene=got.scenes[0])
    tmp.replace(path)  # whole entries only
    return got


def collect(paths: Iterable[Path], config: EstimatorConfig, cache: Path | None = None) -> Samples:
    """:func:`scene_features` of every bag under ``paths``, stacked."""
    parts = [cached_features(bag, config, cache) for bag in find_bags(paths)]
    if not parts:
        raise ValueError("no labelled bags found")
    return Samples(np.concatenate([p.x for p in parts]), np.concatenate([p.y for p in parts]),
                   tuple(s for p in parts for s in p.scenes))  # fmt: skip


def fit_weights(x: FloatArray, y: np.ndarray, l2: float = L2) -> tuple[FloatArray, float]:
    """Logistic regression weights (monotone ones >= 0) and bias.

    :raises ValueError: when the labels are all one class.
    """
    if y.min() == y.max():
        raise ValueError("the fitting set needs important and unimportant objects")
    n, f = x.shape

    def loss(theta: FloatArray) -> tuple[float, FloatArray]:
        w, b = theta[:f], theta[f]
        z = x @ w + b
        # log(1 + exp(z)) - y z, written stably; its gradient is (sigmoid(z) - y)
        value = np.logaddexp(0.0, z) - y * z
        p = 1.0 / (1.0 + np.exp(-z))
        grad = np.concatenate([x.T @ (p - y), [np.sum(p - y)]]) / n
        grad[:f] += 2.0 * l2 * w
        return float(value.mean() + l2 * (w @ w)), grad

    bounds = [(0.0, None) if m else (None, None) for m in MONOTONE] + [(None, None)]
    got = minimize(loss, np.zeros(f + 1), jac=True, method="L-BFGS-B", bounds=bounds)
    if not got.success:
        raise ValueError(f"the fit did not converge: {got.message}")
    return np.asarray(got.x[:f]), float(got.x[f])


def fit_combiner(train: Samples, calibration: Samples) -> LearnedCombiner:
    """Weights on ``train``, the threshold on ``calibration`` (kept apart).

    :raises ValueError: when the two share a scene.
    """
    shared = sorted(set(train.scenes) & set(calibration.scenes))
    if shared:
        raise ValueError(f"fitting and calibration sets share scenes: {', '.join(shared)}")
    w, b = fit_weights(train.x, train.y)
    model = LearnedCombiner(w, b, 0.5)
    threshold = f1_threshold(calibration.y.astype(bool), model.importance(calibration.x))
    return LearnedCombiner(w, b, threshold)


def describe(model: LearnedCombiner) -> str:
    """The weights, one per line, for the command's output."""
    lines = [f"bias {model.bias:+.3f}, threshold {model.threshold:.3f}"]
    lines += [f"  {n:22s} {w:+.3f}" for n, w in zip(NAMES, model.weights, strict=True)]
    return "\n".join(lines)
