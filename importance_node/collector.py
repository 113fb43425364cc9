"""The garbage collector of a process that ticks: who runs it, when, and what it cost.

ROS-free (the live node, ``importance_node.ros.runtime``, and ``importance bench`` use it).

* :func:`settle_heap`: one full collection, then :func:`gc.freeze` moves every survivor
  to the permanent generation, so later collections never scan them again (torch, rclpy
  and a warm-up tick leave hundreds of thousands of long-lived objects; an
  oldest-generation collection walked all of them while holding the GIL, a pause of tens
  of milliseconds in the middle of a tick).
* :class:`TickGc` takes the collector over from the interpreter: automatic collection is
  off (it would run at whichever allocation crosses a threshold, often inside a tick),
  and the ticking thread calls :meth:`TickGc.between_ticks` after each tick: the young
  generation is collected there once the interpreter's first threshold is crossed, and
  what survives is promoted to the permanent generation at once. Older generations then
  stay empty, so no pass ever walks the messages and histories a node keeps for a few
  sweeps (tens of thousands of objects at 20 Hz: 5-12 ms per pass when they aged through
  the generations). They are freed by reference counting; the only garbage a promotion
  could keep is a reference cycle among promoted objects, which a tick does not create
  (``test/ros/test_node_gc.py``) and :meth:`TickGc.idle_sweep` collects in a full pass
  once no sweep came for a second.
* :class:`GcWatch` times every collection (``gc.callbacks``), by generation, with the
  tick it followed and where it ran (``between`` ticks, the ``idle`` full pass, or
  ``tick``/``other`` if one ever runs elsewhere).
"""

from __future__ import annotations

import collections
import gc
import threading
import time
from dataclasses import dataclass
from typing import Any

WINDOW = 1000  # collections whose pauses are summarised
LOG_WINDOW = 400  # collections listed one by one on /diagnostics (gc_log)
# The interpreter's gc.isenabled() before the first TickGc took over, then one entry per
# policy holding it (TickGc.take_over / release).
_OWNERS: list[bool] = []
_OWNERS_LOCK = threading.Lock()


def settle_heap() -> int:
    """Collect everything once, then freeze the survivors; returns the frozen count."""
    gc.collect()
    gc.freeze()
    return gc.get_freeze_count()


@dataclass(frozen=True)
class Collection:
    """One pass of the collector: after which sweep, which generation, how long, where."""

    sweep_ns: int  # stamp of the last sweep the tick thread started (-1: none yet)
    generation: int
    ms: float
    where: str  # "between" (ticks), "idle" (the full pass, TickGc), "tick" or "other"
    collected: int

    def text(self) -> str:
        return f"{self.sweep_ns}:{self.generation}:{self.ms:.3f}:{self.where}:{self.collected}"


class GcWatch:
    """Counts and times the collector's passes while installed (see module docstring).

    The node tells it which sweep is being ticked (:meth:`in_tick`) and :class:`TickGc`
    when it collects, so each pass is logged with its place."""

    def __init__(self, frozen: int = 0) -> None:
        self.frozen = frozen  # objects frozen by settle_heap (counting them walks them all)
        self.collections = [0, 0, 0]
        self.pauses_ms: collections.deque[float] = collections.deque(maxlen=WINDOW)
        self.log: collections.deque[Collection] = collections.deque(maxlen=LOG_WINDOW)
        self.total_ms = 0.0
        self.idle_max_ms = 0.0  # the full passes TickGc.idle_sweep runs with no sweep due
        self.sweep_ns = -1
        self.place = "other"  # where a collection starting now runs
        self._tick_thread: int | None = None
        self._started: float | None = None

    def in_tick(self, sweep_ns: int | None) -> None:
        """The calling thread starts ticking ``sweep_ns``; ``None``: it finished the tick."""
        if sweep_ns is None:
            self.at("other")
        else:
            self.sweep_ns = sweep_ns
            self.at("tick")

    def at(self, place: str) -> None:
        """Collections in the calling thread from now on run at ``place``."""
        self._tick_thread, self.place = threading.get_ident(), place

    def _callback(self, phase: str, info: dict[str, Any]) -> None:
        if phase == "start":
            self._started = time.perf_counter()
        elif self._started is not None:
            pause = (time.perf_counter() - self._started) * 1e3
            self._started = None
            generation = min(max(int(info.get("generation", 0)), 0), 2)
            where = self.place if threading.get_ident() == self._tick_thread else "other"
            self.collections[generation] += 1
            if where == "idle":
                self.idle_max_ms = max(self.idle_max_ms, pause)
            else:
                self.pauses_ms.append(pause)
            self.total_ms += pause
            self.log.append(Collection(self.sweep_ns, generation, pause, where,
                                       int(info.get("collected", 0))))  # fmt: skip

    def install(self) -> GcWatch:
        if self._callback not in gc.callbacks:
            gc.callbacks.append(self._callback)
        return self

    def remove(self) -> None:
        if self._callback in gc.callbacks:
            gc.callbacks.remove(self._callback)

    def values(self) -> dict[str, str]:
        """``/diagnostics`` key-values: collections by generation, the total pause, the
        worst pause while sweeps came (every collection but the idle full passes) and
        the worst idle one, the worst pause outside the between-ticks slot, and the last
        :data:`LOG_WINDOW` collections (``sweep_ns:generation:ms:where:collected``, space
        separated)."""
        pauses = list(self.pauses_ms)
        log = list(self.log)
        elsewhere = [c.ms for c in log if c.where in ("tick", "other")]
        return {
            "gc_collections": "/".join(str(n) for n in self.collections),
            "gc_pause_ms_total": f"{self.total_ms:.2f}",
            "gc_pause_ms_max": f"{max(pauses):.2f}" if pauses else "0.00",
            "gc_pause_ms_max_idle": f"{self.idle_max_ms:.2f}",
            "gc_pause_ms_max_outside_between": f"{max(elsewhere):.2f}" if elsewhere else "0.00",
            "gc_frozen_objects": str(self.frozen),
            "gc_log": " ".join(c.text() for c in log),
        }


class TickGc:
    """The collector run by the tick thread between ticks (see the module docstring).

    :meth:`take_over` switches automatic collection off (remembering the interpreter's
    state and thresholds, restored by :meth:`release`). :meth:`between_ticks` then
    collects the youngest generation once the interpreter's first threshold is crossed
    and promotes what survived it to the permanent generation (:func:`gc.freeze`), so no
    later pass walks it again. What a tick keeps (the newest messages, the histories) is
    freed by reference counting when dropped; a reference cycle formed among promoted
    objects could only be collected by a full pass, which :meth:`idle_sweep` runs once the
    node has had no sweep for ``full_after_idle_s``.
    """

    def __init__(self, watch: GcWatch, full_after_idle_s: float = 1.0) -> None:
        self.watch = watch
        self.full_after_idle_s = full_after_idle_s
        self.thresholds = gc.get_threshold()
        self._ticked_since_sweep = False
        self._holding = False

    def take_over(self) -> TickGc:
        """Switch automatic collection off (once per policy; the first of several
        policies in one process, e.g. two nodes in a test, remembers the interpreter's
        state, the last one released restores it)."""
        if not self._holding:
            with _OWNERS_LOCK:
                if not _OWNERS:
                    _OWNERS.append(gc.isenabled())
                    gc.disable()
                _OWNERS.append(True)
            self._holding = True
            self.thresholds = gc.get_threshold()
        return self

    def release(self) -> None:
        if self._holding:
            with _OWNERS_LOCK:
                _OWNERS.pop()
                if len(_OWNERS) == 1 and _OWNERS.pop():
                    gc.enable()
            self._holding = False

    def due(self) -> bool:
        """Whether the young generation has grown past the interpreter's first threshold."""
        limit = self.thresholds[0]
        return limit > 0 and gc.get_count()[0] >= limit

    def collect_young(self) -> int | None:
        """Collect the young generation if due and promote its survivors; returns 0 when
        it ran, None otherwise."""
        if not self.due():
            return None
        self.watch.at("between")
        try:
            gc.collect(0)
            gc.freeze()
        finally:
            self.watch.at("other")
        return 0

    def between_ticks(self) -> int | None:
        """After a published tick: :meth:`collect_young`."""
        self._ticked_since_sweep = True
        return self.collect_young()

    def idle_sweep(self, idle_s: float) -> int | None:
        """While no sweep came for ``idle_s`` seconds: once ``full_after_idle_s`` is
        reached, one full pass over everything (cycles among promoted objects), then
        everything is promoted again; returns 2 when it ran. At most one per pause
        between ticks. Otherwise the young collection, if due."""
        if idle_s < self.full_after_idle_s or not self._ticked_since_sweep:
            return self.collect_young()
        self.watch.at("idle")
        try:
            gc.unfreeze()
            self.watch.frozen = settle_heap()
        finally:
            self.watch.at("other")
        self._ticked_since_sweep = False
        return 2
