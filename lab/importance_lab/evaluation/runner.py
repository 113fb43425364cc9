"""Finding labelled bags, running scene jobs (in worker processes), collecting failures.

A job is one (bag, estimator variant) replay. Every failure (unreadable bag, missing or
mismatched labels file, labelled id missing from its frame, ...) becomes a
:class:`JobOutcome` with the error's class name and message: it is printed, counted in
the exit status, and the scene is left out of every table (all variants alike, so rows
stay comparable), never silently.
"""

from __future__ import annotations

import multiprocessing
import multiprocessing.context
import sys
import time
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from importance_lab.bag.labels import SceneLabels, labels_path_for, read_labels
from importance_lab.distributed import Executor, Outcome, Progress, run_all
from importance_lab.evaluation import cache
from importance_lab.evaluation.errors import BagReadError, LabelsMismatchError
from importance_lab.evaluation.methods import ObjectRecord
from importance_lab.evaluation.records import scene_records
from importance_lab.evaluation.replay import ReplaySettings, replay_bag
from importance_lab.evaluation.tables import FULL
from importance_lab.evaluation.variants import variant_config
from importance_lab.perception.bag import association_for
from importance_node.core.config import EstimatorConfig
from importance_node.core.types import ImportanceResult, TickInput


@dataclass(frozen=True)
class Job:
    bag: Path
    variant: str
    config_flat: dict[str, Any]
    keep_frames: bool = False
    settings: ReplaySettings = field(default_factory=ReplaySettings.from_node)
    cache: Path | None = None


@dataclass(frozen=True)
class JobOutcome:
    bag: Path
    variant: str
    records: list[ObjectRecord] = field(default_factory=list)
    frames: dict[int, tuple[TickInput, ImportanceResult]] = field(default_factory=dict)
    error: str | None = None
    notes: tuple[str, ...] = ()
    ticks: int = 0
    seconds: float = 0.0


def find_bags(paths: Iterable[Path]) -> list[Path]:
    """Bag folders (with ``metadata.yaml``) named directly or found one level below.

    A named path that is neither a bag nor holds any is returned as is, so that the
    replay reports it as unreadable instead of it vanishing.
    """
    bags: list[Path] = []
    for path in map(Path, paths):
        if (path / "metadata.yaml").is_file():
            bags.append(path)
            continue
        found = sorted(p.parent for p in path.glob("*/metadata.yaml")) if path.is_dir() else []
        bags.extend(found or [path])
    return list(dict.fromkeys(bags))


def load_scene_labels(bag: Path) -> SceneLabels:
    """The validated labels of ``bag`` (its scene = its folder name)."""
    path = labels_path_for(bag)
    if not path.is_file():
        raise LabelsMismatchError(f"{bag}: no labels file {path}")
    return read_labels(path, expected_scene=bag.name)


def run_job(job: Job) -> JobOutcome:
    """One replay; every expected failure comes back as an outcome with its error name."""
    start = time.perf_counter()
    key = None
    try:
        if not job.bag.exists():
            raise BagReadError(f"{job.bag}: no such bag folder")
        labels = load_scene_labels(job.bag)
        if job.cache is not None and not job.keep_frames:
            key = cache.job_key(job.bag, job.variant, job.config_flat, job.settings)
            hit = cache.load(job.cache, key)
            if hit is not None:
                return JobOutcome(job.bag, job.variant, hit[0], ticks=hit[1], notes=("cached",))
        config = variant_config(EstimatorConfig.from_flat(job.config_flat), job.variant)
        replay = replay_bag(job.bag, config, set(labels.stamps), job.settings, job.keep_frames)
        association = association_for(job.bag)
        records = scene_records(labels, replay.outputs, str(job.bag), association)
    except Exception as exc:  # reported by name in the output and the exit status
        return JobOutcome(job.bag, job.variant, error=f"{type(exc).__name__}: {exc}",
                          seconds=time.perf_counter() - start)  # fmt: skip
    if key is not None and job.cache is not None:
        cache.store(job.cache, key, records, replay.ticks)
    return JobOutcome(
        job.bag, job.variant, records, replay.frames, None, tuple(replay.notes),
        replay.ticks, time.perf_counter() - start,
    )  # fmt: skip


def _describe(outcome: JobOutcome) -> str:
    state = (
        "FAILED " + (outcome.error or "") if outcome.error else f"{len(outcome.records)} objects"
    )
    took = "cached" if "cached" in outcome.notes else f"{outcome.seconds:.1f} s"
    return f"{outcome.bag.name} {outcome.variant}: {state} ({outcome.ticks} ticks, {took})"


def _progress(stream: TextIO, done: int, total: int, outcome: JobOutcome) -> None:
    stream.write(f"[{done}/{total}] {_describe(outcome)}\n")
    stream.flush()


def _one_thread() -> None:
    """Workers share the cores: one torch thread each instead of each taking them all."""
    import torch

    torch.set_num_threads(1)


def _worker_context() -> multiprocessing.context.BaseContext:
    """Workers forked from a server that imported this module and nothing else: forking
    the caller itself copies its threads' locks (``make demo`` runs a DDS player, the HUD's
    browser and ROS threads meanwhile), and a worker then waited forever on an import lock
    a thread held at the fork."""
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload([__name__])
    return context


def worker_pool(workers: int) -> ProcessPoolExecutor:
    """``workers`` processes, one torch thread each, forked from the server (above)."""
    return ProcessPoolExecutor(
        max_workers=workers, initializer=_one_thread, mp_context=_worker_context()
    )


def run_jobs(
    jobs: list[Job],
    workers: int = 1,
    stream: TextIO | None = None,
    func: Callable[[Job], JobOutcome] = run_job,
    executor: Executor | None = None,
) -> list[JobOutcome]:
    """Run jobs (``workers`` > 1: in worker processes; ``executor``: as its tasks, e.g. on
    Ray), showing progress, in job order."""
    stream = stream or sys.stderr
    if executor is not None:
        return _run_on(executor, jobs, stream, func)
    outcomes: dict[int, JobOutcome] = {}
    if workers <= 1 or len(jobs) <= 1:
        for i, job in enumerate(jobs):
            outcomes[i] = func(job)
            _progress(stream, i + 1, len(jobs), outcomes[i])
    else:
        with worker_pool(workers) as pool:
            futures = {pool.submit(func, job): i for i, job in enumerate(jobs)}
            for future in as_completed(futures):
                i = futures[future]
                outcomes[i] = future.result()
                _progress(stream, len(outcomes), len(jobs), outcomes[i])
    return [outcomes[i] for i in range(len(jobs))]


def _run_on(
    executor: Executor, jobs: list[Job], stream: TextIO, func: Callable[[Job], JobOutcome]
) -> list[JobOutcome]:
    """Jobs as executor tasks; a task lost with its worker (retries spent) or raising past
    :func:`run_job` becomes a failed outcome like any other."""
    progress, failed, done = Progress(len(jobs), stream, "replays"), 0, 0

    def outcome_of(job: Job, got: Outcome) -> JobOutcome:
        if got.ok and isinstance(got.value, JobOutcome):
            return got.value
        return JobOutcome(job.bag, job.variant, error=f"task {got.name} failed: {got.error}")

    def show(i: int, got: Outcome) -> None:
        nonlocal failed, done
        outcome = outcome_of(jobs[i], got)
        done, failed = done + 1, failed + (outcome.error is not None)
        progress.show(done, min(executor.slots, len(jobs) - done), failed, _describe(outcome))

    tasks = [(f"{j.bag.name} {j.variant}", func, (j,)) for j in jobs]
    got = run_all(executor, tasks, show)
    return [outcome_of(j, g) for j, g in zip(jobs, got, strict=True)]


@dataclass
class Collected:
    """Records per variant over the scenes that succeeded in every variant."""

    records: dict[str, list[ObjectRecord]]
    failures: list[str]
    frames: dict[str, dict[int, tuple[TickInput, ImportanceResult]]]
    scenes: list[str]


def collect(outcomes: list[JobOutcome]) -> Collected:
    """Group outcomes; a scene failing in any variant is left out of all (and listed)."""
    failed = {o.bag for o in outcomes if o.error}
    failures = [f"{o.bag} [{o.variant}] {o.error}" for o in outcomes if o.error]
    records: dict[str, list[ObjectRecord]] = {}
    frames: dict[str, dict[int, tuple[TickInput, ImportanceResult]]] = {}
    for o in sorted((o for o in outcomes if o.bag not in failed), key=lambda o: str(o.bag)):
        records.setdefault(o.variant, []).extend(o.records)
        if o.variant == FULL and o.frames:
            frames[o.bag.name] = o.frames
    scenes = sorted({o.bag.name for o in outcomes if o.bag not in failed})
    return Collected(records, failures, frames, scenes)
