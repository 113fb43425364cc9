"""The methods compared: each orders a scene's objects, most important first.

* ``ours``: the estimator's live importance at the annotation frame (what ``importance
  eval`` scores as "ours, live"), from a replay of the scene's bag;
* ``inverse_distance``: nearest first (box centre to ego origin, as in ``importance eval``);
* ``random``: a seeded shuffle (several draws, averaged);
* ``oracle``: by single-object influence, each object's own removal measured in SUMO
  (:meth:`World.deviation`): the best a ranking of single objects can do, a floor for the
  others up to interactions between objects.

Ties are broken by object id, so every ranking is reproducible.
"""

from __future__ import annotations

import zlib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from importance_lab.evaluation.replay import ReplaySettings, frame_outputs, replay_bag
from importance_lab.watch_only.world import World, id_order
from importance_node.core.config import EstimatorConfig

Ranking = list[str]


class RankingError(RuntimeError):
    """The estimator gave no usable output for the scene's annotation frame."""


@dataclass(frozen=True)
class Scores:
    """The estimator at the annotation frame: per object id its importance, distance [m]
    and whether it published the object as important."""

    importance: dict[str, float]
    distance: dict[str, float]
    flagged: frozenset[str]


def estimator_scores(
    bag: Path, stamp_ns: int, config: EstimatorConfig, settings: ReplaySettings
) -> Scores:
    """Replay ``bag`` through the estimator (as ``importance eval``) up to ``stamp_ns``:
    the scores of the objects listed there (a coasted track, ``unseen_s > 0``, is the
    estimator's prediction of an object the list no longer holds, not one SUMO can keep
    or remove at that frame).

    :raises RankingError: no result at that stamp. :raises BagReadError: unreadable bag.
    """
    replay = replay_bag(bag, config, {stamp_ns}, settings, keep_frames=True)
    if stamp_ns not in replay.frames:
        why = f" ({replay.notes[-1]})" if replay.notes else ""
        raise RankingError(f"{bag}: the estimator gave no result at the annotation stamp "
                           f"{stamp_ns}{why}")  # fmt: skip
    tick, result = replay.frames[stamp_ns]
    listed = {s.id for s in result.scores if s.unseen_s == 0.0}
    out = {i: o for i, o in frame_outputs(tick, result).items() if i in listed}
    return Scores(
        {i: o.importance for i, o in out.items()},
        {i: o.distance for i, o in out.items()},
        frozenset(s.id for s in result.scores if s.important and s.id in listed),
    )


def by_score(scores: Mapping[str, float]) -> Ranking:
    """Highest score first, ties by object id."""
    return sorted(scores, key=lambda i: (-scores[i], id_order(i)))


def ours(scores: Scores) -> Ranking:
    return by_score(scores.importance)


def inverse_distance(scores: Scores) -> Ranking:
    return by_score({i: -d for i, d in scores.distance.items()})


def random_draws(objects: list[str], scene: str, seed: int, draws: int) -> list[Ranking]:
    """``draws`` shuffles of the objects, seeded by ``seed`` and the scene's name."""
    rng = np.random.default_rng([seed, zlib.crc32(scene.encode())])
    base = sorted(objects, key=id_order)
    return [[base[j] for j in rng.permutation(len(base))] for _ in range(draws)]


def oracle(world: World, objects: list[str]) -> Ranking:
    """By the ego's position deviation when that object alone is removed (then speed)."""
    influence = {i: world.deviation({i}) for i in objects}
    return sorted(objects, key=lambda i: (-influence[i].mean_position,
                                          -influence[i].mean_speed, id_order(i)))  # fmt: skip
