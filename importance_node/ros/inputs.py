"""The node's input cache: latest messages by stamp, the sweep waiting for its tick.

Pure Python (no rclpy), guarded by the caller's lock. Stamps that go backwards are
rejected with a reason, except a jump back of at least ``time_jump_reset`` (a bag played
again, a simulator restart), which clears everything so the estimator can start over.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Any

from importance_node.parameters import NodeSettings
from importance_node.ros.diagnostics import InputStats
from msg_adapters.sync import StampedBuffer

SYNCED = ("odometry", "objects")


@dataclass(frozen=True)
class Sweep:
    """A LiDAR message waiting for its tick; ``arrival_s`` on the steady clock."""

    msg: Any
    stamp_ns: int
    arrival_s: float


@dataclass(frozen=True)
class Synced:
    """The messages chosen for one sweep; ``problem`` says why it cannot be ticked."""

    sweep: Sweep
    odometry: Any | None
    objects: Any | None
    route: Any | None
    problem: str = ""


class InputCache:
    """Latest inputs, by stamp, of one node."""

    def __init__(self, settings: NodeSettings, stats: dict[str, InputStats]) -> None:
        self.settings = settings
        self.stats = stats
        horizon = max(2_000_000_000, 4 * settings.sync_tolerance_ns)
        self.buffers: dict[str, StampedBuffer[Any]] = {n: StampedBuffer(horizon) for n in SYNCED}
        self.route: Any | None = None
        self.pending: Sweep | None = None
        # Sweeps superseded by a newer one before their inputs were complete, oldest first:
        # ticked next with what is at hand. Sweeps can reach the node in bursts, and DDS
        # does not order messages across topics, so a burst may overtake its odometry.
        self.due: deque[Sweep] = deque()
        self.last_cloud_ns: int | None = None
        self.reset_reason = ""

    def reset(self, reason: str) -> None:
        for buffer in self.buffers.values():
            buffer.clear()
        self.pending = None
        self.due.clear()
        self.last_cloud_ns = None
        self.reset_reason = reason

    def _accept(self, name: str, stamp_ns: int, newest: int | None) -> bool:
        if newest is None or stamp_ns > newest:
            return True
        back = newest - stamp_ns
        if back >= self.settings.time_jump_reset_ns:
            self.reset(f"{name} stamp jumped back {back / 1e9:.2f} s: inputs cleared")
            return True
        reason = "repeated stamp" if back == 0 else f"stamp {back / 1e6:.1f} ms older"
        self.stats[name].reject(f"out-of-order: {reason} than the newest {name} message")
        return False

    def add_cloud(self, msg: Any, stamp_ns: int, now: float) -> bool:
        """Store a sweep; returns True when it became the pending sweep."""
        self.stats["lidar"].arrived(now, stamp_ns)
        if not self._accept("lidar", stamp_ns, self.last_cloud_ns):
            return False
        if self.pending is not None:
            self.due.append(self.pending)
            if len(self.due) >= self.settings.sync_queue:
                dropped = self.due.popleft()
                self.stats["lidar"].reject(
                    f"sweep {dropped.stamp_ns} dropped: {self.settings.sync_queue} newer "
                    "sweeps came before its tick"
                )
        self.pending = Sweep(msg, stamp_ns, now)
        self.last_cloud_ns = stamp_ns
        return True

    def add_stamped(self, name: str, msg: Any, stamp_ns: int, now: float) -> bool:
        """Store odometry/objects; returns True when a sweep is waiting for it."""
        self.stats[name].arrived(now, stamp_ns)
        buffer = self.buffers[name]
        if not self._accept(name, stamp_ns, buffer.newest_stamp()):
            return False
        buffer.add(stamp_ns, msg)
        return self.pending is not None

    def set_route(self, msg: Any, now: float) -> None:
        self.stats["route"].arrived(now, None)
        self.route = msg

    def _covered(self, name: str, stamp_ns: int) -> bool:
        newest = self.buffers[name].newest_stamp()
        return newest is not None and newest >= stamp_ns

    def has_work(self, now: float) -> bool:
        """Whether :meth:`take_ready` would return a sweep now."""
        if self.due:
            return True
        sweep = self.pending
        if sweep is None:
            return False
        return now - sweep.arrival_s >= self.settings.sync_max_wait_s or all(
            self._covered(n, sweep.stamp_ns) for n in SYNCED
        )

    def take_ready(self, now: float) -> Synced | None:
        """The next sweep to tick with its odometry and objects: a superseded sweep at
        once, else the pending one once both inputs are known on both sides of its stamp
        or it has waited ``sync.max_wait``; None while it keeps waiting."""
        if not self.has_work(now):
            return None
        if self.due:
            sweep = self.due.popleft()
        elif self.pending is not None:  # always, given has_work(); narrows the type
            sweep, self.pending = self.pending, None
        else:
            return None
        chosen: dict[str, Any] = {}
        problems: list[str] = []
        for name in SYNCED:
            found = self.buffers[name].nearest(sweep.stamp_ns, self.settings.sync_tolerance_ns)
            chosen[name] = None if found is None else found[1]
            if found is None and (name == "odometry" or self.settings.require_objects):
                problems.append(self._missing(name, sweep.stamp_ns))
        return Synced(
            sweep, chosen["odometry"], chosen["objects"], self.route, "; ".join(problems)
        )

    def _missing(self, name: str, stamp_ns: int) -> str:
        gap = self.buffers[name].gap_to_nearest(stamp_ns)
        tolerance_ms = self.settings.sync_tolerance_ns / 1e6
        if gap is None:
            return f"no {name} received (stale)"
        return (
            f"{name} stale: nearest is {gap / 1e6:.0f} ms from the sweep (> {tolerance_ms:.0f} ms)"
        )
