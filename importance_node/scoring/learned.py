"""The learned combiner: a monotone logistic model over per-object features.

``importance = 1 / (1 + exp(-(bias + sum_i weight_i * feature_i)))`` over the features
of :data:`FEATURES`, all computed each tick from what the rule combiner already has (the
normalised counterfactual scores, the interaction score, distance, class, speed, the
queue) and the road relation (:mod:`importance_node.scoring.road`). A feature marked
``monotone`` has a weight >= 0 (checked when the file is read), so raising it never lowers
the importance: more removal effect, an earlier conflict, closer interaction, relevance to
the route. The class, speed and "unrelated to the route" features may take either sign.

An object's cause names its largest positive contribution ``weight_i * feature_i`` among
the features that stand for a counterfactual or a road relation (:attr:`Feature.cause`);
none positive: :attr:`~importance_node.core.types.Cause.NONE`.

The parameter file (``config/combiner.yaml``, written by ``importance combiner fit``):

.. code-block:: yaml

    combiner:
      version: 1
      threshold: 0.4   # the published flag: importance >= threshold
      bias: -3.0
      weights: {removal: 2.0, perturbation: 1.5, ...}   # every name of FEATURES
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from importance_node.core.types import Cause, FloatArray
from importance_node.scoring.road import Relation, RoadRelation

VERSION = 1
CLOSENESS_RANGE = 20.0  # [m] distance scale of the closeness feature
SPEED_SCALE = 15.0  # [m/s] speed mapped to 1 by the speed feature

# Cause sources other than a fixed Cause: the earliest conflict's pair, or whichever of
# removal / perturbation / interaction gave the counterfactual max.
PAIR = "pair"
COUNTERFACTUAL = "counterfactual"
QUEUE = "queue"  # PROXIMITY when the queue raised it, else as COUNTERFACTUAL


@dataclass(frozen=True)
class Feature:
    """One input of the model: its name (the file's key), whether its weight must be >= 0,
    what it names as the cause (a :class:`Cause`, :data:`PAIR`, :data:`COUNTERFACTUAL`,
    :data:`QUEUE`, or None: it never names the cause), and what it is, in words."""

    name: str
    monotone: bool
    cause: Cause | str | None
    text: str


FEATURES: tuple[Feature, ...] = (
    Feature("removal", True, Cause.REMOVAL, "normalised removal score"),
    Feature("perturbation", True, PAIR, "normalised perturbation score x attention"),
    Feature("perturbation_far", True, PAIR, "normalised perturbation score x (1 - attention)"),
    Feature("interaction", True, Cause.PROXIMITY, "interaction score (0 when off)"),
    Feature("counterfactual", True, COUNTERFACTUAL,
            "max(removal, perturbation, interaction): the rule's vehicle score"),
    Feature("queue", True, QUEUE,
            "the counterfactual max after the queue ahead passed importance on"),
    Feature("closeness", True, Cause.PROXIMITY, f"exp(-distance / {CLOSENESS_RANGE:g} m)"),
    Feature("pedestrian_proximity", True, Cause.PROXIMITY,
            "pedestrians and cyclists: clip(1 - distance / proximity_range, 0, 1)"),
    Feature("pedestrian", False, None, "1 for pedestrians and cyclists"),
    Feature("speed", False, None, f"min(object speed / {SPEED_SCALE:g} m/s, 1)"),
    Feature("route_ahead", True, Cause.ROUTE_AHEAD, "on the route ahead: exp(-s / range)"),
    Feature("route_oncoming", True, Cause.ROUTE_ONCOMING,
            "oncoming on the route: exp(-s / range)"),
    Feature("route_entering", True, Cause.ROUTE_ENTERING,
            "entering the route: exp(-s / range - t / time_scale)"),
    Feature("unrelated", False, None, "vehicle behind the ego or off the route"),
)  # fmt: skip
NAMES: tuple[str, ...] = tuple(f.name for f in FEATURES)
MONOTONE = np.array([f.monotone for f in FEATURES])


@dataclass(frozen=True)
class FeatureInputs:
    """What the features are made of, per object (M,), as the rule combiner has them.

    :param perturbation: normalised perturbation score (no attention).
    :param attention: its attention factor in (0, 1].
    :param counterfactual: ``max(removal, perturbation x attention, interaction)``.
    :param queued: ``counterfactual`` after the queue passed importance along it.
    """

    removal: FloatArray
    perturbation: FloatArray
    attention: FloatArray
    interaction: FloatArray
    counterfactual: FloatArray
    queued: FloatArray
    distance: FloatArray
    proximity: FloatArray
    is_pedestrian: np.ndarray
    speed: FloatArray


def features(x: FeatureInputs, road: RoadRelation) -> FloatArray:
    """The (M, len(FEATURES)) feature matrix, columns in :data:`FEATURES` order."""
    ped = np.asarray(x.is_pedestrian, dtype=np.float64)
    rel = road.relation
    closeness = road.closeness()
    unrelated = ((rel == Relation.NONE) | (rel == Relation.BEHIND)) & ~x.is_pedestrian
    columns = [
        x.removal,
        x.perturbation * x.attention,
        x.perturbation * (1.0 - x.attention),
        x.interaction,
        x.counterfactual,
        x.queued,
        np.exp(-x.distance / CLOSENESS_RANGE),
        ped * x.proximity,
        ped,
        np.minimum(x.speed / SPEED_SCALE, 1.0),
        np.where(rel == Relation.AHEAD, closeness, 0.0),
        np.where(rel == Relation.ONCOMING, closeness, 0.0),
        np.where(rel == Relation.ENTERING, closeness, 0.0),
        unrelated.astype(np.float64),
    ]
    return np.stack([np.asarray(c, dtype=np.float64) for c in columns], axis=1)


@dataclass(frozen=True)
class LearnedCombiner:
    """The model of one parameter file: ``weights`` in :data:`FEATURES` order."""

    weights: FloatArray
    bias: float
    threshold: float
    source: str = ""

    def contributions(self, feats: FloatArray) -> FloatArray:
        """(M, F) ``weight_i * feature_i``."""
        return np.asarray(feats * self.weights[None, :])

    def importance(self, feats: FloatArray) -> FloatArray:
        """(M,) the model's importance in (0, 1)."""
        z = self.bias + self.contributions(feats).sum(axis=1)
        return np.asarray(1.0 / (1.0 + np.exp(-z)))

    def top_feature(self, contributions: FloatArray) -> int:
        """Index of the largest positive contribution among features that name a cause,
        -1 when none is positive."""
        named = np.array([f.cause is not None for f in FEATURES])
        c = np.where(named, contributions, 0.0)
        i = int(np.argmax(c))
        return i if c[i] > 0.0 else -1

    def to_yaml(self, provenance: dict[str, Any] | None = None) -> str:
        body: dict[str, Any] = {"version": VERSION, **(provenance or {})}
        weights = {n: float(w) for n, w in zip(NAMES, self.weights, strict=True)}
        body |= {"threshold": float(self.threshold), "bias": float(self.bias), "weights": weights}
        return str(yaml.safe_dump({"combiner": body}, sort_keys=False))


def _number(path: Path, key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ValueError(f"{path}: combiner.{key} must be a finite number, got {value!r}")
    return float(value)


def load_combiner(path: Path) -> LearnedCombiner:
    """Read a parameter file.

    :raises ValueError: naming the file and the key that is missing, unknown or wrong.
    """
    try:
        tree = yaml.safe_load(Path(path).read_text())
    except OSError as exc:
        raise ValueError(f"{path}: cannot read the combiner file: {exc}") from exc
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not a YAML file: {exc}") from exc
    body = tree.get("combiner") if isinstance(tree, dict) else None
    if not isinstance(body, dict):
        raise ValueError(f"{path}: no 'combiner:' mapping")
    for key in ("version", "threshold", "bias", "weights"):
        if key not in body:
            raise ValueError(f"{path}: combiner.{key} is missing")
    if body["version"] != VERSION:
        raise ValueError(f"{path}: combiner.version must be {VERSION}, got {body['version']!r}")
    threshold = _number(path, "threshold", body["threshold"])
    if not 0.0 < threshold < 1.0:
        raise ValueError(f"{path}: combiner.threshold must be in (0, 1), got {threshold!r}")
    weights = body["weights"]
    if not isinstance(weights, dict):
        raise ValueError(f"{path}: combiner.weights must map feature names to numbers")
    missing = [n for n in NAMES if n not in weights]
    unknown = sorted(set(weights) - set(NAMES))
    if missing or unknown:
        what = "missing" if missing else "unknown"
        raise ValueError(f"{path}: combiner.weights.{(missing or unknown)[0]} is {what}")
    values = np.array([_number(path, f"weights.{n}", weights[n]) for n in NAMES])
    for f, w in zip(FEATURES, values, strict=True):
        if f.monotone and w < 0.0:
            raise ValueError(f"{path}: combiner.weights.{f.name} must be >= 0 (monotone), got {w}")
    bias = _number(path, "bias", body["bias"])
    return LearnedCombiner(values, bias, threshold, str(path))
