"""Process hygiene of the node (importance_node.ros.runtime): collector pauses counted and
timed, the heap frozen after start-up, freed C heap kept mapped, the tick thread named
for the OS."""

from __future__ import annotations

import gc
import mmap
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from importance_node.ros.runtime import GcWatch, name_thread, settle_heap, thread_page_faults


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


# Blocks above glibc's default mmap threshold, allocated, written and freed together
# repeatedly (a tick's sweep and its columns); it prints the minor faults of the loop
# before and after hold_heap, in a fresh interpreter so no earlier test set the policy.
_FAULTS_SCRIPT = """
import numpy as np
from importance_node.heap import hold_heap, thread_page_faults

def loop():
    start = thread_page_faults()
    for _ in range(20):
        blocks = [np.ones(3 * 1024 * 1024 // 8) for _ in range(3)]
        del blocks
    return thread_page_faults() - start

before = loop()
policy = hold_heap()
loop()  # the first pass maps the heap
print(before, loop(), policy.applied, policy.text)
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt")
def test_hold_heap_stops_freed_blocks_faulting_in_again() -> None:
    out = subprocess.run(
        [sys.executable, "-c", _FAULTS_SCRIPT], capture_output=True, text=True, check=True
    ).stdout.split(maxsplit=3)
    before, after, applied, text = int(out[0]), int(out[1]), out[2], out[3]
    assert applied == "True", text
    assert "mmap threshold 32 MiB" in text
    # 20 x 3 blocks of 768 pages: faulted in again under the default policy.
    assert before >= 20 * 700
    assert after < 200


def test_a_tick_counts_its_page_faults() -> None:
    # Fresh anonymous pages (not the heap, which an earlier test's node may hold mapped).
    with mmap.mmap(-1, 8 * 1024 * 1024) as block:
        start = thread_page_faults()
        for offset in range(0, len(block), mmap.PAGESIZE):
            block[offset] = 1
        assert thread_page_faults() - start >= 1000  # 2048 pages written
