"""Bookkeeping behind ``/diagnostics``: input rates, staleness, tick latency and stage times,
and what became of every sweep (``received == ticked + rejected + skipped + waiting``)."""

from __future__ import annotations

import collections
import math
from dataclasses import dataclass, field

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from msg_adapters.assembly import InputStats, Tally

__all__ = ["InputStats", "LidarStats", "TickStats", "input_status", "tick_status"]

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR
WINDOW = 1000  # ticks whose latencies and stage times are summarised
# Where a tick's time goes, in order: decode = deserialising the cloud (in its callback),
# wait = arrival to the start of its tick, adapters = messages -> TickInput, estimator,
# outputs = building the result messages, publish = handing them to DDS.
STAGES = ("decode", "wait", "adapters", "estimator", "outputs", "publish")


def _window() -> collections.deque[float]:
    return collections.deque(maxlen=WINDOW)


@dataclass
class LidarStats:
    """What the stamps say about the sweeps that did not arrive, and NaN/Inf points."""

    expected_period_ns: int
    missing: int = 0  # sweeps absent between consecutive stamps, at the expected period
    nonfinite_points: int = 0
    previous_ns: int | None = None

    def stamp(self, stamp_ns: int) -> None:
        if self.previous_ns is not None and stamp_ns > self.previous_ns:
            gap = stamp_ns - self.previous_ns
            self.missing += max(0, round(gap / self.expected_period_ns) - 1)
        self.previous_ns = stamp_ns


@dataclass
class TickStats:
    """Outcome of the ticks: latencies and stage times [ms] of the last ones, last problem."""

    last_problem: str = ""
    ok: bool = True
    latency_ms: collections.deque[float] = field(default_factory=_window)
    stamp_to_publish_ms: collections.deque[float] = field(default_factory=_window)
    stages_ms: dict[str, collections.deque[float]] = field(
        default_factory=lambda: {s: _window() for s in STAGES}
    )
    cpu_ms: collections.deque[float] = field(default_factory=_window)  # tick thread CPU
    page_faults: collections.deque[float] = field(default_factory=_window)  # tick thread, minor
    notes: str = ""
    stale: str = ""

    def problem(self, reason: str) -> None:
        """Record why nothing is published."""
        self.last_problem = reason
        self.ok = False


def summary(values: collections.deque[float]) -> str:
    """``mean a / p50 b / p95 c / p99 d / max e`` of ``values``, or ``n/a``."""
    if not values:
        return "n/a"
    ordered = sorted(values)

    def pct(q: float) -> float:
        return ordered[min(len(ordered) - 1, int(q * len(ordered)))]

    return (
        f"mean {sum(ordered) / len(ordered):.2f} / p50 {pct(0.5):.2f} / p95 {pct(0.95):.2f} "
        f"/ p99 {pct(0.99):.2f} / max {ordered[-1]:.2f}"
    )


def input_status(
    stats: InputStats, now: float, stale_s: float, prefix: str, extra: dict[str, str] | None = None
) -> DiagnosticStatus:
    silence = stats.silence(now)
    level, message = OK, "receiving"
    if stats.latched:  # published once (e.g. the route): silence is normal
        message = f"latched, {stats.received} received" if stats.received else "none received"
    elif silence > stale_s:
        level = ERROR if stats.required else WARN
        message = "no message yet" if math.isinf(silence) else f"silent for {silence:.1f} s"
    elif stats.last_reason and stats.rejected:
        level, message = WARN, f"last rejected: {stats.last_reason}"
    values = {
        "topic": stats.topic,
        "rate_hz": f"{stats.rate(now):.2f}",
        "seconds_since_last": "inf" if math.isinf(silence) else f"{silence:.3f}",
        "received": str(stats.received),
        "rejected": str(stats.rejected),
        "last_rejection": stats.last_reason,
        "last_stamp_ns": str(stats.last_stamp_ns),
        **(extra or {}),
    }
    return status(f"{prefix}: input {stats.name}", level, message, values)


def lidar_values(
    stats: InputStats, lidar: LidarStats, tally: Tally, waiting: int
) -> dict[str, str]:
    """Extra key-values of the LiDAR input: expected vs received rate, every sweep's fate."""
    expected_hz = 1e9 / lidar.expected_period_ns
    return {
        "expected_rate_hz": f"{expected_hz:.2f}",
        "missing_by_stamp": str(lidar.missing),
        "ticked": str(tally.ticked),
        "skipped": str(tally.skipped),
        "waiting": str(waiting),
        "balanced": str(tally.balanced(stats, waiting)),
        "last_skip": tally.last_skip,
        "nonfinite_points_dropped": str(lidar.nonfinite_points),
        "resets": str(tally.resets),
        "last_reset": tally.last_reset,
    }


def tick_status(
    stats: TickStats, tally: Tally, prefix: str, extra: dict[str, str] | None = None
) -> DiagnosticStatus:
    level = OK if stats.ok and not stats.stale else ERROR
    message = "publishing" if stats.ok else f"not publishing: {stats.last_problem}"
    if stats.stale:
        message = f"not publishing: {stats.stale}"
    values = {
        "ticks": str(tally.ticked),
        "skipped_or_rejected": str(tally.skipped),
        "last_problem": stats.last_problem,
        "tick_latency_ms": summary(stats.latency_ms),
        "stamp_to_publish_ms": summary(stats.stamp_to_publish_ms),
        "estimator_ms": summary(stats.stages_ms["estimator"]),
        **{f"stage_ms.{name}": summary(values) for name, values in stats.stages_ms.items()},
        # CPU of the tick thread from taking the sweep to publishing (the stages above are
        # wall time: they include waiting for the CPU and the GIL).
        "tick_cpu_ms": summary(stats.cpu_ms),
        # Minor page faults of the tick thread per tick: ~0 while the heap holds (heap.py).
        "tick_page_faults": summary(stats.page_faults),
        "last_notes": stats.notes,
        "last_reset": tally.last_reset,
        **(extra or {}),
    }
    return status(f"{prefix}: tick", level, message, values)


# Free text (notes, reasons) is cut for display; these values are data a tool parses
# (every collection of the last LOG_WINDOW), so they go out whole (about 16 kB at most).
WHOLE_VALUES = frozenset({"gc_log"})
TEXT_LIMIT = 500


def status(
    name: str,
    level: int,
    message: str,
    values: dict[str, str],
    hardware_id: str = "importance_estimator",
) -> DiagnosticStatus:
    """One status of any node of this package, free text cut at :data:`TEXT_LIMIT`."""
    out = DiagnosticStatus(level=level, name=name, message=message[:TEXT_LIMIT])
    out.hardware_id = hardware_id
    out.values = [
        KeyValue(key=k, value=v if k in WHOLE_VALUES else v[:TEXT_LIMIT])
        for k, v in values.items()
    ]
    return out


def diagnostic_array(statuses: list[DiagnosticStatus]) -> DiagnosticArray:
    return DiagnosticArray(status=statuses)
