"""Process hygiene of a live node: garbage-collector pauses, thread names, thread CPU.

* :func:`settle_heap` runs once after start-up (torch, rclpy and the warm-up tick leave
  hundreds of thousands of long-lived objects): one full collection, then
  :func:`gc.freeze` moves every survivor to the permanent generation, so later
  collections never scan them again. Before this, an oldest-generation collection
  walked all of them while holding the GIL, a pause of tens of milliseconds in the
  middle of a tick.
* :class:`GcWatch` times every collection (``gc.callbacks``) so ``/diagnostics`` shows
  how many there were and how long they paused the process.
* :func:`name_thread` sets the OS name of the calling thread (Linux), so ``top -H``,
  ``py-spy`` and ``importance bench --live`` tell the tick thread from the executor.
"""

from __future__ import annotations

import collections
import ctypes
import ctypes.util
import gc
import sys
import time
from typing import Any

WINDOW = 1000  # collections whose pauses are summarised
_PR_SET_NAME = 15  # linux/prctl.h


def settle_heap() -> int:
    """Collect everything once, then freeze the survivors; returns the frozen count."""
    gc.collect()
    gc.freeze()
    return gc.get_freeze_count()


def name_thread(name: str) -> bool:
    """Give the calling OS thread ``name`` (at most 15 bytes); False where unsupported."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        return int(libc.prctl(_PR_SET_NAME, name.encode()[:15], 0, 0, 0)) == 0
    except (OSError, AttributeError):
        return False


class GcWatch:
    """Counts and times the collector's passes while installed (see module docstring)."""

    def __init__(self, frozen: int = 0) -> None:
        self.frozen = frozen  # objects frozen by settle_heap (counting them walks them all)
        self.collections = [0, 0, 0]
        self.pauses_ms: collections.deque[float] = collections.deque(maxlen=WINDOW)
        self.total_ms = 0.0
        self._started: float | None = None

    def _callback(self, phase: str, info: dict[str, Any]) -> None:
        if phase == "start":
            self._started = time.perf_counter()
        elif self._started is not None:
            pause = (time.perf_counter() - self._started) * 1e3
            self._started = None
            generation = int(info.get("generation", 0))
            self.collections[min(max(generation, 0), 2)] += 1
            self.pauses_ms.append(pause)
            self.total_ms += pause

    def install(self) -> GcWatch:
        if self._callback not in gc.callbacks:
            gc.callbacks.append(self._callback)
        return self

    def remove(self) -> None:
        if self._callback in gc.callbacks:
            gc.callbacks.remove(self._callback)

    def values(self) -> dict[str, str]:
        """``/diagnostics`` key-values: collections by generation, total and max pause."""
        pauses = list(self.pauses_ms)
        return {
            "gc_collections": "/".join(str(n) for n in self.collections),
            "gc_pause_ms_total": f"{self.total_ms:.2f}",
            "gc_pause_ms_max": f"{max(pauses):.2f}" if pauses else "0.00",
            "gc_frozen_objects": str(self.frozen),
        }
