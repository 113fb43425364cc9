"""The node's input cache keeps a burst of sweeps for their ticks, in order, and says
which sweep it drops when more arrive than ``sync.queue`` (pure, no rclpy spinning)."""

from __future__ import annotations

import pytest

from importance_node.parameters import all_defaults, node_settings
from importance_node.ros.diagnostics import InputStats
from importance_node.ros.inputs import InputCache

MS = 1_000_000


def _cache(queue: int) -> tuple[InputCache, dict[str, InputStats]]:
    settings = node_settings({**all_defaults(), "sync.queue": queue})
    stats = {n: InputStats(n, f"/{n}") for n in ("lidar", "odometry", "objects")}
    return InputCache(settings, stats), stats


def _feed_inputs(cache: InputCache, stamps: list[int]) -> None:
    for stamp in stamps:
        for name in ("odometry", "objects"):
            cache.add_stamped(name, object(), stamp, now=0.0)


def test_a_burst_of_sweeps_is_ticked_in_order() -> None:
    cache, stats = _cache(queue=3)
    for k in range(3):
        cache.add_cloud(object(), (100 + k) * 100 * MS, now=0.0)
    _feed_inputs(cache, [(100 + k) * 100 * MS for k in range(3)])
    ticked = []
    while cache.has_work(now=0.01):
        synced = cache.take_ready(now=0.01)
        assert synced is not None and not synced.problem
        ticked.append(synced.sweep.stamp_ns)
    assert ticked == [10_000 * MS, 10_100 * MS, 10_200 * MS]
    assert stats["lidar"].rejected == 0


@pytest.mark.parametrize("queue", [1, 2, 3])
def test_sweeps_beyond_the_queue_are_dropped_with_a_reason(queue: int) -> None:
    cache, stats = _cache(queue)
    stamps = [(100 + k) * 100 * MS for k in range(5)]
    for stamp in stamps:
        cache.add_cloud(object(), stamp, now=0.0)
    _feed_inputs(cache, stamps)
    ticked = []
    while (synced := cache.take_ready(now=0.01)) is not None:
        ticked.append(synced.sweep.stamp_ns)
    assert ticked == stamps[-queue:], "the newest sweeps are kept"
    assert stats["lidar"].rejected == len(stamps) - queue
    assert f"{stamps[-queue - 1]} dropped: {queue} newer sweeps" in stats["lidar"].last_reason


def test_queue_must_hold_a_sweep() -> None:
    with pytest.raises(ValueError, match=r"sync\.queue must be at least 1"):
        node_settings({**all_defaults(), "sync.queue": 0})
