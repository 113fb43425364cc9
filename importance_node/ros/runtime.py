"""Process hygiene of a live node: garbage-collector pauses, thread names, thread CPU.

* The collector (:mod:`importance_node.collector`): :func:`settle_heap` once after
  start-up; :class:`TickGc` runs it from the tick thread between ticks (automatic
  collection off); :class:`GcWatch` logs every collection with its sweep, generation,
  pause and place, for ``/diagnostics`` (``gc_log``).
* The C heap (:mod:`importance_node.heap`): :func:`hold_heap` before the warm-up keeps
  freed memory mapped, so a tick does not fault in again the pages the last one freed;
  :func:`thread_page_faults` counts them per tick (``tick_page_faults``).
* :func:`name_thread` sets the OS name of the calling thread (Linux), so ``top -H``,
  ``py-spy`` and ``importance bench --live`` tell the tick thread from the executor.
"""

from __future__ import annotations

import sys

from importance_node.collector import Collection, GcWatch, TickGc, settle_heap
from importance_node.heap import HeapPolicy, hold_heap, libc, thread_page_faults

__all__ = [
    "Collection",
    "GcWatch",
    "HeapPolicy",
    "TickGc",
    "hold_heap",
    "name_thread",
    "settle_heap",
    "thread_page_faults",
]

_PR_SET_NAME = 15  # linux/prctl.h


def name_thread(name: str) -> bool:
    """Give the calling OS thread ``name`` (at most 15 bytes); False where unsupported."""
    if not sys.platform.startswith("linux"):
        return False
    prctl = getattr(libc(), "prctl", None)
    return prctl is not None and int(prctl(_PR_SET_NAME, name.encode()[:15], 0, 0, 0)) == 0
