"""Process hygiene of the node (importance_node.ros.runtime): collector pauses counted and
timed, the heap frozen after start-up, the tick thread named for the OS."""

from __future__ import annotations

import gc
import sys
import threading
from pathlib import Path

import pytest

from importance_node.ros.runtime import GcWatch, name_thread, settle_heap


def test_gc_watch_counts_and_times_collections() -> None:
    watch = GcWatch(frozen=7).install()
    try:
        gc.collect(0)
        gc.collect(2)
    finally:
        watch.remove()
    gc.collect(1)  # not watched any more
    assert watch.collections[0] >= 1 and watch.collections[2] >= 1
    values = watch.values()
    assert values["gc_collections"].count("/") == 2
    assert float(values["gc_pause_ms_total"]) > 0.0
    assert float(values["gc_pause_ms_max"]) <= float(values["gc_pause_ms_total"])
    assert values["gc_frozen_objects"] == "7"
    assert watch._callback not in gc.callbacks


def test_settle_heap_freezes_what_exists() -> None:
    keep = [[i] for i in range(1000)]
    try:
        frozen = settle_heap()
        assert frozen == gc.get_freeze_count() >= len(keep)
    finally:
        gc.unfreeze()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="prctl is Linux only")
def test_name_thread_sets_the_os_name() -> None:
    seen: list[str] = []

    def run() -> None:
        assert name_thread("tick-for-a-test-too-long")
        tid = threading.get_native_id()
        seen.append(Path(f"/proc/self/task/{tid}/comm").read_text().strip())

    thread = threading.Thread(target=run)
    thread.start()
    thread.join()
    assert seen == ["tick-for-a-test"]  # the kernel keeps 15 bytes
