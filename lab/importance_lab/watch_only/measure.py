"""Measuring scenes and sets: every method's top-k futures of each scene, then the means.

For each scene, the candidates are the objects the estimator scored at the annotation
frame (the objects of the bag's object list there). For ``k`` in the chosen values and
``k`` = the number of objects the estimator flagged important (``flagged``: every method
keeps as many, so they compare at the same budget; ours keeps its flagged set), each
method keeps its top-k candidates and the rest are removed. ``everything`` keeps them
all: a restoration of its own, whose deviation must come out 0 (a sanity check of the
restorations, never assumed). A scene that cannot be measured is reported by name and the
others are still measured.
"""

from __future__ import annotations

import csv
import sys
import tempfile
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import TextIO

from importance_lab.evaluation.replay import ReplaySettings
from importance_lab.evaluation.runner import find_bags, worker_pool
from importance_lab.scenes.index import read_index
from importance_lab.scenes.sumo_state import StateError, load_bundle
from importance_lab.watch_only import rankings as rk
from importance_lab.watch_only.world import Deviation, World, id_order
from importance_node.core.config import EstimatorConfig

METHODS = ("ours", "inverse_distance", "random", "oracle", "everything")
FLAGGED, ALL = "flagged", "all"


@dataclass(frozen=True)
class Options:
    """:param ks: the top-k budgets (besides ``flagged``). :param draws: random draws."""

    horizon_s: float = 5.0
    ks: tuple[int, ...] = (1, 2, 3, 4, 5)
    draws: int = 3
    seed: int = 0

    def __post_init__(self) -> None:
        if self.horizon_s < 0.5 or self.draws < 1 or not self.ks or min(self.ks) < 0:
            raise ValueError("need horizon >= 0.5 s, draws >= 1 and ks >= 0")


@dataclass
class SceneResult:
    """One scene: ``rows[(method, k)]`` with k a number, ``flagged`` or ``all``."""

    scene: str
    objects: int
    flagged: int
    factual_min_gap: float
    rows: dict[tuple[str, str], Deviation]


@dataclass
class SetResult:
    name: str
    network: str
    scenes: list[SceneResult] = field(default_factory=list)
    failures: list[str] = field(default_factory=list)

    def mean(self, method: str, k: str) -> Deviation | None:
        got = [s.rows[(method, k)] for s in self.scenes if (method, k) in s.rows]
        return Deviation.mean(got) if got else None


def measure_world(
    world: World,
    candidates: Sequence[str],
    methods: dict[str, list[rk.Ranking]],
    options: Options,
    flagged: int,
) -> dict[tuple[str, str], Deviation]:
    """Every method's deviations on one world; a method with several rankings (random
    draws) gets their mean. Rankings must order exactly ``candidates``."""
    budgets = [(str(k), k) for k in options.ks] + [(FLAGGED, flagged)]
    rows: dict[tuple[str, str], Deviation] = {}
    for method, draws in methods.items():
        for r in draws:
            if sorted(r) != sorted(candidates):
                raise ValueError(f"the {method} ranking does not order the scene's objects")
        for label, k in budgets:
            rows[(method, label)] = Deviation.mean(
                [world.deviation(set(candidates) - set(r[:k])) for r in draws]
            )
    rows[("everything", ALL)] = world.compare(world.future(()))
    return rows


# bag, annotation stamp -> the estimator's scores there
Scorer = Callable[[Path, int], rk.Scores]


def estimator_scorer(config: EstimatorConfig, settings: ReplaySettings) -> Scorer:
    """The estimator replayed as ``importance eval`` replays it."""
    return partial(rk.estimator_scores, config=config, settings=settings)


def measure_scene(bag: Path, options: Options, scorer: Scorer) -> SceneResult:
    """One scene (its bag and the saved state beside it).

    :raises StateError: / :class:`RankingError` / a bag read error: the scene is unusable.
    """
    with tempfile.TemporaryDirectory(prefix="watch-only-") as tmp:
        saved = load_bundle(bag.parent, bag.name, Path(tmp))
        scores = scorer(bag, saved.stamp_ns)
        candidates = rk.by_score({i: 0.0 for i in scores.importance})
        unknown = sorted(set(candidates) - set(saved.objects), key=id_order)
        if unknown:
            raise StateError(f"{bag.name}: the estimator scored object id(s) "
                             f"{', '.join(unknown)}, which the saved state does not "
                             "name")  # fmt: skip
        world = World(saved, options.horizon_s)
        try:
            methods = {
                "ours": [rk.ours(scores)],
                "inverse_distance": [rk.inverse_distance(scores)],
                "random": rk.random_draws(candidates, bag.name, options.seed, options.draws),
                "oracle": [rk.oracle(world, candidates)],
            }
            rows = measure_world(world, candidates, methods, options, len(scores.flagged))
            factual_gap = world.compare(world.factual).min_gap
        finally:
            world.close()
    return SceneResult(bag.name, len(candidates), len(scores.flagged), factual_gap, rows)


def networks_of(folder: Path) -> dict[str, str]:
    """Scene -> its network, from the folder's ``index.csv`` (empty without one)."""
    index = Path(folder) / "index.csv"
    return {r.scene: r.network for r in read_index(index)} if index.is_file() else {}


def by_network(result: SetResult, networks: dict[str, str]) -> list[SetResult]:
    """The set split by network kind (``<set>/<network>``) when it holds several; scenes
    the index does not list go to ``<set>/unindexed``."""
    kinds = sorted({networks.get(s.scene, "") for s in result.scenes}
                   | {networks.get(f.split(": ", 1)[0], "") for f in result.failures})  # fmt: skip
    if len(kinds) <= 1:
        result.network = kinds[0] if kinds else ""
        return [result]
    out = []
    for kind in kinds:
        part = SetResult(f"{result.name}/{kind or 'unindexed'}", kind)
        part.scenes = [s for s in result.scenes if networks.get(s.scene, "") == kind]
        part.failures = [f for f in result.failures
                         if networks.get(f.split(": ", 1)[0], "") == kind]  # fmt: skip
        out.append(part)
    return out


def measure_set(
    folder: Path,
    options: Options,
    scorer: Scorer,
    stream: TextIO | None = None,
    workers: int = 1,
) -> SetResult:
    """Every bag of ``folder``; each failure is kept by scene name, the rest measured.

    :param workers: scenes measured at once, each in a worker process with its own SUMO
        (``scorer`` must then pickle); results are in bag order whatever the count.
    """
    stream = stream or sys.stderr
    out = SetResult(Path(folder).name, "")
    bags = find_bags([folder])
    if workers > 1 and len(bags) > 1:
        with worker_pool(workers) as pool:
            futures = [pool.submit(measure_scene, bag, options, scorer) for bag in bags]
            outcomes = (_outcome(future.result) for future in futures)
            _collect(out, bags, outcomes, stream)
    else:
        outcomes = (_outcome(partial(measure_scene, bag, options, scorer)) for bag in bags)
        _collect(out, bags, outcomes, stream)
    return out


def _outcome(get: Callable[[], SceneResult]) -> SceneResult | Exception:
    try:
        return get()
    except Exception as exc:  # reported by name, counted in the exit status
        return exc


def _collect(
    out: SetResult,
    bags: Sequence[Path],
    outcomes: Iterable[SceneResult | Exception],
    stream: TextIO,
) -> None:
    for n, (bag, got) in enumerate(zip(bags, outcomes, strict=True), 1):
        if isinstance(got, Exception):
            out.failures.append(f"{bag.name}: {type(got).__name__}: {got}")
            stream.write(f"[{n}/{len(bags)}] {bag.name}: FAILED {out.failures[-1]}\n")
        else:
            out.scenes.append(got)
            stream.write(f"[{n}/{len(bags)}] {bag.name}: {got.objects} objects, "
                         f"{got.flagged} flagged\n")  # fmt: skip
        stream.flush()


def write_scene_rows(sets: Sequence[SetResult], path: Path) -> None:
    """Every scene's deviations, one row per (scene, method, k)."""
    with path.open("w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["set", "scene", "objects", "flagged", "method", "k", "mean_position_m",
                    "max_position_m", "mean_speed_mps", "min_gap_m",
                    "factual_min_gap_m"])  # fmt: skip
        for s in sets:
            for r in s.scenes:
                for (method, k), d in r.rows.items():
                    w.writerow([s.name, r.scene, r.objects, r.flagged, method, k,
                                f"{d.mean_position:.6g}", f"{d.max_position:.6g}",
                                f"{d.mean_speed:.6g}", f"{d.min_gap:.6g}",
                                f"{r.factual_min_gap:.6g}"])  # fmt: skip
