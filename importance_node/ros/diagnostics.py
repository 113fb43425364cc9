"""Bookkeeping behind ``/diagnostics``: input rates, staleness, tick latency, rejections."""

from __future__ import annotations

import collections
import math
from dataclasses import dataclass, field

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR
RATE_WINDOW_S = 5.0


@dataclass
class InputStats:
    """Arrivals and rejections of one input, on the steady clock [s]."""

    name: str
    topic: str
    required: bool = True
    latched: bool = False
    arrivals: collections.deque[float] = field(default_factory=collections.deque)
    received: int = 0
    rejected: int = 0
    last_reason: str = ""
    last_stamp_ns: int | None = None

    def arrived(self, now: float, stamp_ns: int | None) -> None:
        self.received += 1
        self.arrivals.append(now)
        self.last_stamp_ns = stamp_ns
        while self.arrivals and self.arrivals[0] < now - RATE_WINDOW_S:
            self.arrivals.popleft()

    def reject(self, reason: str) -> None:
        self.rejected += 1
        self.last_reason = reason

    def rate(self, now: float) -> float:
        recent = [t for t in self.arrivals if t >= now - RATE_WINDOW_S]
        if len(recent) < 2:
            return 0.0
        return (len(recent) - 1) / max(recent[-1] - recent[0], 1e-9)

    def silence(self, now: float) -> float:
        """Seconds since the last message (inf when none came yet)."""
        return now - self.arrivals[-1] if self.arrivals else math.inf


@dataclass
class TickStats:
    """Outcome of the ticks: latencies [ms] of the last ones and why the last one failed."""

    ticks: int = 0
    skipped: int = 0
    last_problem: str = ""
    ok: bool = True
    latency_ms: collections.deque[float] = field(
        default_factory=lambda: collections.deque(maxlen=100)
    )
    stamp_to_publish_ms: collections.deque[float] = field(
        default_factory=lambda: collections.deque(maxlen=100)
    )
    compute_ms: collections.deque[float] = field(
        default_factory=lambda: collections.deque(maxlen=100)
    )
    notes: str = ""
    last_reset: str = ""

    def problem(self, reason: str, sweep: bool = True) -> None:
        """Record why nothing is published; ``sweep``: a LiDAR sweep was not ticked."""
        self.skipped += int(sweep)
        self.last_problem = reason
        self.ok = False


def _summary(values: collections.deque[float]) -> str:
    if not values:
        return "n/a"
    ordered = sorted(values)
    p95 = ordered[min(len(ordered) - 1, int(0.95 * len(ordered)))]
    return f"mean {sum(ordered) / len(ordered):.1f} / p95 {p95:.1f} / max {ordered[-1]:.1f}"


def input_status(stats: InputStats, now: float, stale_s: float, prefix: str) -> DiagnosticStatus:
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
    }
    return _status(f"{prefix}: input {stats.name}", level, message, values)


def tick_status(stats: TickStats, prefix: str) -> DiagnosticStatus:
    level = OK if stats.ok else ERROR
    message = "publishing" if stats.ok else f"not publishing: {stats.last_problem}"
    values = {
        "ticks": str(stats.ticks),
        "skipped_or_rejected": str(stats.skipped),
        "last_problem": stats.last_problem,
        "tick_latency_ms": _summary(stats.latency_ms),
        "stamp_to_publish_ms": _summary(stats.stamp_to_publish_ms),
        "estimator_ms": _summary(stats.compute_ms),
        "last_notes": stats.notes,
        "last_reset": stats.last_reset,
    }
    return _status(f"{prefix}: tick", level, message, values)


def _status(name: str, level: int, message: str, values: dict[str, str]) -> DiagnosticStatus:
    status = DiagnosticStatus(level=level, name=name, message=message[:500])
    status.hardware_id = "importance_estimator"
    status.values = [KeyValue(key=k, value=v[:500]) for k, v in values.items()]
    return status


def diagnostic_array(statuses: list[DiagnosticStatus]) -> DiagnosticArray:
    return DiagnosticArray(status=statuses)
