# mypy: disallow-untyped-calls=False
"""The node's collector: no cyclic garbage per tick, collections only between ticks, each
one accounted by sweep (importance_node.ros.runtime.TickGc, GcWatch)."""

from __future__ import annotations

import gc
import time
from collections.abc import Iterator

import numpy as np
import pytest
import rclpy
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from rclpy.utilities import try_shutdown
from ros_test_scene import T0, ego_at, objects_at, sweep_points

from importance_node.ros import diagnostics
from importance_node.ros.node import EstimatorNode
from importance_node.ros.runtime import GcWatch, TickGc
from msg_adapters.assembly import Tally
from msg_adapters.detections.derived_objects import object_array_from_framed_objects
from msg_adapters.odometry import odometry_from_ego_state
from msg_adapters.pointcloud import pointcloud2_from_points

pytestmark = [pytest.mark.ros, pytest.mark.timeout(90)]
PERIOD_NS = 100_000_000


@pytest.fixture(scope="module")
def node() -> Iterator[EstimatorNode]:
    """A node whose callbacks the test calls itself (no executor: nothing else runs
    Python code in this process while the ticks go)."""
    rclpy.init()
    params = [Parameter("use_sim_time", value=False), Parameter("sync.max_wait", value=0.5)]
    n = EstimatorNode(parameter_overrides=params)
    yield n
    n.destroy_node()
    try_shutdown()


def _feed(node: EstimatorNode, stamps: list[int], rng: np.random.Generator) -> None:
    """The executor's part of each sweep (deserialise and store), then its tick."""
    for stamp in stamps:
        odom: Odometry = odometry_from_ego_state(ego_at(stamp), stamp, "map", "ego_vehicle")
        objects = object_array_from_framed_objects(objects_at(stamp))
        cloud = pointcloud2_from_points(sweep_points(stamp, rng), "ego_vehicle/lidar", stamp)
        ticked = node._assembler.tally.ticked
        node._on_odometry(serialize_message(odom))
        node._on_objects(serialize_message(objects))
        node._on_lidar(serialize_message(cloud))
        end = time.monotonic() + 20.0
        while node._assembler.tally.ticked == ticked and time.monotonic() < end:
            time.sleep(0.005)
        assert node._assembler.tally.ticked == ticked + 1, node._ticks.last_problem
        node._publish_diagnostics()  # the housekeeping timer's work, every sweep here


def test_ticks_create_no_cyclic_garbage(node: EstimatorNode) -> None:
    rng = np.random.default_rng(0)
    stamps = [T0 + i * PERIOD_NS for i in range(40)]
    _feed(node, stamps[:5], rng)  # first ticks: lazily built caches and decoders
    gc.collect()
    before = len(gc.garbage)
    gc.set_debug(gc.DEBUG_SAVEALL)
    try:
        _feed(node, stamps[5:], rng)
        gc.collect()
        found = gc.garbage[before:]
        kinds = sorted({type(o).__name__ for o in found})
    finally:
        gc.set_debug(0)
        del gc.garbage[before:]
    # Every object in a reference cycle the ticks left behind: none may exist (an
    # exception kept with its traceback, a closure over itself, a parent link...).
    assert not found, f"{len(found)} objects in cycles after 35 ticks: {kinds[:20]}"


def test_the_node_runs_the_collector_between_ticks_only(node: EstimatorNode) -> None:
    assert not gc.isenabled()  # automatic collection would run wherever allocation crosses
    rng = np.random.default_rng(1)
    start = T0 + 40 * PERIOD_NS  # right after the first test's sweeps
    # Allocate enough between the ticks that young collections fall due.
    garbage_makers = []
    # The first test's last tick counts as ticked before its between-ticks collection
    # runs: let that one land before the log is cleared.
    time.sleep(0.3)
    node._gc.log.clear()
    for i in range(8):
        garbage_makers.append([[j] for j in range(800)])
        _feed(node, [start + i * PERIOD_NS], rng)
    log = list(node._gc.log)
    assert log, "no collection ran between 8 ticks that allocated 8 x 800 containers"
    assert {c.where for c in log} <= {"between"}, log
    assert all(c.sweep_ns >= start for c in log)
    values = node._gc.values()
    assert values["gc_pause_ms_max_outside_between"] == "0.00"
    first = values["gc_log"].split()[0].split(":")
    assert int(first[0]) == log[0].sweep_ns and int(first[1]) == log[0].generation


def test_tick_gc_collects_the_young_generation_and_promotes_its_survivors() -> None:
    saved, enabled = gc.get_threshold(), gc.isenabled()
    watch = GcWatch().install()
    policy = TickGc(watch)
    try:
        gc.set_threshold(100, 3, 2)
        policy.take_over()
        assert not gc.isenabled()
        gc.collect()
        watch.log.clear()  # that one ran outside the policy ("other")
        assert policy.between_ticks() is None  # nothing allocated yet
        keep, seen = [], []
        for _ in range(12):
            keep.append([[i] for i in range(150)])  # > threshold 0 containers
            seen.append(policy.between_ticks())
        assert seen == [0] * 12
        # Survivors were promoted: the older generations stay empty, so no later pass
        # walks what the ticks keep; the kept lists are still alive and reachable.
        assert gc.get_objects(1) == [] and gc.get_objects(2) == []
        assert gc.get_freeze_count() >= 12 * 151
        assert all(c.where == "between" and c.generation == 0 for c in watch.log)
        # Garbage in a cycle is found while young, before it could be promoted.
        cycle: list[object] = [[i] for i in range(150)]
        cycle.append(cycle)
        del cycle
        collected = len(watch.log)
        assert policy.between_ticks() == 0
        assert watch.log[collected].collected >= 151
    finally:
        policy.release()
        watch.remove()
        gc.set_threshold(*saved)
        gc.unfreeze()
    assert gc.isenabled() == enabled  # given back as found


def test_tick_gc_collects_promoted_cycles_in_a_full_pass_once_idle() -> None:
    watch = GcWatch().install()
    policy = TickGc(watch, full_after_idle_s=1.0).take_over()
    try:
        gc.collect()
        assert policy.idle_sweep(5.0) != 2  # no tick since the start-up pass
        old: list[object] = [[i] for i in range(800)]
        assert policy.between_ticks() == 0  # promoted while alive
        old.append(old)  # then it becomes a cycle and is dropped: only a full pass sees it
        del old
        assert policy.idle_sweep(0.2) != 2  # sweeps still coming: no full pass
        assert policy.idle_sweep(1.5) == 2
        full = [c for c in watch.log if c.where == "idle"]
        assert len(full) == 1 and full[0].generation == 2 and full[0].collected >= 801
        assert float(watch.values()["gc_pause_ms_max_idle"]) == pytest.approx(full[0].ms, abs=0.01)
        assert policy.idle_sweep(5.0) != 2  # once per pause between ticks
        assert watch.frozen > 0  # counted by the full pass
    finally:
        policy.release()
        watch.remove()
        gc.unfreeze()


def test_two_policies_give_the_collector_back_when_the_last_one_is_released() -> None:
    enabled = gc.isenabled()
    first, second = TickGc(GcWatch()).take_over(), TickGc(GcWatch()).take_over()
    try:
        first.release()
        assert not gc.isenabled()  # the second still runs it between its ticks
    finally:
        second.release()
        first.release()  # twice: no effect
    assert gc.isenabled() == enabled


def test_diagnostics_carry_the_whole_gc_log_and_cut_free_text() -> None:
    # 400 logged collections are ~12 kB: cut like free text, the last ones would be lost
    # and the last one left half-written for whoever parses it.
    log = " ".join(f"{100_000_000_000 + n}:0:0.012:between:0" for n in range(400))
    stats = diagnostics.TickStats(notes="x" * 900)
    status = diagnostics.tick_status(stats, Tally(), "importance_estimator", {"gc_log": log})
    values = {kv.key: kv.value for kv in status.values}
    assert values["gc_log"] == log
    assert all(len(item.split(":")) == 5 for item in values["gc_log"].split())
    assert len(values["last_notes"]) == diagnostics.TEXT_LIMIT


def test_the_node_holds_the_heap_and_counts_page_faults_per_tick(node: EstimatorNode) -> None:
    rng = np.random.default_rng(2)
    node._ticks.page_faults.clear()
    _feed(node, [T0 + (60 + i) * PERIOD_NS for i in range(10)], rng)
    status = diagnostics.tick_status(node._ticks, node._assembler.tally, "n",
                                     {"heap": node._heap.text})  # fmt: skip
    values = {kv.key: kv.value for kv in status.values}
    assert node._heap.applied, node._heap.text
    assert values["heap"].startswith("freed memory kept")
    # One count per tick, from the tick thread (the policy's effect: test_node_runtime.py).
    assert len(node._ticks.page_faults) == 10 and min(node._ticks.page_faults) >= 0
    assert values["tick_page_faults"].startswith("mean ")
