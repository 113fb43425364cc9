"""Tick latency and throughput of the estimator, batched against the reference.

Synthetic ticks from :func:`importance_node.testing.scenarios.random_tick`; each case runs
a few warm-up ticks, then ``repeats`` timed ticks cycling over ``scenes`` different
scenes of the same size. Wall time per :meth:`ImportanceEstimator.step` call gives
p50/p99 latency and throughput (ticks per second from the mean latency); process CPU
time is reported beside it because shared machines inflate wall time.

The garbage collector runs as in the node (:class:`importance_node.collector.TickGc`):
the heap frozen after the warm-up ticks, then collections between the timed ticks only,
so a tick's time is the estimator's, not a collection that falls due inside it. The C
heap is held as in the node (:func:`importance_node.heap.hold_heap`).
"""

from __future__ import annotations

import gc
import os
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np
import torch

from importance_node.collector import GcWatch, TickGc, settle_heap
from importance_node.core.config import EstimatorConfig, preset_config
from importance_node.estimator import ImportanceEstimator
from importance_node.heap import hold_heap
from importance_node.testing.reference import ReferenceEstimator
from importance_node.testing.scenarios import random_tick

FULL_OBJECTS = (8, 32, 64, 128)
FULL_POINTS = (30_000, 60_000, 120_000)


@dataclass(frozen=True)
class Case:
    """One measured configuration and its results [ms, ticks/s]."""

    implementation: str
    threads: int
    objects: int
    points: int
    ticks: int
    p50_ms: float
    p99_ms: float
    mean_ms: float
    cpu_p50_ms: float
    cpu_p99_ms: float
    throughput_hz: float


def measure(
    implementation: str,
    threads: int,
    objects: int,
    points: int,
    repeats: int,
    scenes: int = 4,
    warmup: int = 2,
    config: EstimatorConfig | None = None,
) -> Case:
    """Time ``repeats`` ticks of one implementation with ``threads`` torch threads."""
    torch.set_num_threads(threads)
    hold_heap()  # as the node does before its warm-up
    ticks = [random_tick(1000 + s, n_objects=objects, n_points=points) for s in range(scenes)]
    cls = ReferenceEstimator if implementation == "reference" else ImportanceEstimator
    base = config or preset_config("paper")  # what the reference implements
    est = cls(base.replace_flat(torch_threads=threads))
    for k in range(warmup):
        est.step(ticks[k % scenes])
    wall, cpu = [], []
    settle_heap()
    collector = TickGc(GcWatch()).take_over()
    try:
        for k in range(repeats):
            tick = ticks[k % scenes]
            c0, w0 = time.process_time(), time.perf_counter()
            est.step(tick)
            wall.append(time.perf_counter() - w0)
            cpu.append(time.process_time() - c0)
            collector.between_ticks()
    finally:
        collector.release()
        gc.unfreeze()
    w = np.array(wall) * 1e3
    return Case(
        implementation=implementation,
        threads=threads,
        objects=objects,
        points=points,
        ticks=repeats,
        p50_ms=float(np.percentile(w, 50)),
        p99_ms=float(np.percentile(w, 99)),
        mean_ms=float(w.mean()),
        cpu_p50_ms=float(np.percentile(np.array(cpu) * 1e3, 50)),
        cpu_p99_ms=float(np.percentile(np.array(cpu) * 1e3, 99)),
        throughput_hz=float(1e3 / w.mean()),
    )


def run_grid(
    objects: tuple[int, ...],
    points: tuple[int, ...],
    threads: tuple[int, ...],
    repeats: int,
    reference_repeats: int,
    reference: bool = True,
    on_case: Callable[[Case], None] | None = None,
    config: EstimatorConfig | None = None,
) -> list[Case]:
    """All cases of the grid, batched first then the reference (fewer repeats).

    :param config: the estimator configuration timed (default: the defaults).
    """
    cases: list[Case] = []
    for n_thr in threads:
        for n_obj in objects:
            for n_pts in points:
                todo = [("batched", repeats, 2)] + (
                    [("reference", reference_repeats, 1)] if reference else []
                )
                for impl, n_rep, n_warm in todo:
                    case = measure(impl, n_thr, n_obj, n_pts, n_rep, warmup=n_warm, config=config)
                    cases.append(case)
                    if on_case is not None:
                        on_case(cases[-1])
    return cases


def all_cores() -> int:
    return (
        len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    )


def format_table(cases: list[Case]) -> str:
    """A fixed-width table; the speed-up is reference p50 over batched p50."""
    ref = {(c.threads, c.objects, c.points): c for c in cases if c.implementation == "reference"}
    head = (f"{'impl':9} {'thr':>3} {'objs':>4} {'points':>7} {'p50 ms':>8} {'p99 ms':>8} "
            f"{'cpu p50':>8} {'cpu p99':>8} {'ticks/s':>8} {'speed-up':>8}")  # fmt: skip
    lines = [head, "-" * len(head)]
    for c in cases:
        r = ref.get((c.threads, c.objects, c.points))
        up = f"{r.p50_ms / c.p50_ms:7.1f}x" if r and c.implementation == "batched" else ""
        lines.append(
            f"{c.implementation:9} {c.threads:>3} {c.objects:>4} {c.points:>7} "
            f"{c.p50_ms:8.2f} {c.p99_ms:8.2f} {c.cpu_p50_ms:8.2f} {c.cpu_p99_ms:8.2f} "
            f"{c.throughput_hz:8.1f} {up:>8}"
        )
    return "\n".join(lines)


def to_json(cases: list[Case]) -> dict[str, object]:
    return {
        "torch": torch.__version__,
        "cpus": all_cores(),
        "cases": [asdict(c) for c in cases],
    }
