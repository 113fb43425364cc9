"""Object position histories keyed by id, for velocity when the source gives none."""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from importance_node.core.config import HistoryConfig
from importance_node.core.types import FloatArray


class ObjectHistories:
    """The last ``length`` world positions of every object, by id.

    Like the authors' code the history is updated before it is read, so it includes the
    current position. An id not seen for more than ``max_age`` seconds is dropped.
    """

    def __init__(self, cfg: HistoryConfig) -> None:
        self.cfg = cfg
        self._tracks: dict[str, deque[tuple[int, float, float]]] = {}
        self.last_stamp_ns: int | None = None

    def reset(self) -> None:
        self._tracks.clear()
        self.last_stamp_ns = None

    def __len__(self) -> int:
        return len(self._tracks)

    def update(self, stamp_ns: int, ids: list[str], world_xy: FloatArray) -> None:
        """Append the positions (M, 2) [m] of ``ids`` at ``stamp_ns``; drop stale ids."""
        for oid, (x, y) in zip(ids, world_xy.tolist(), strict=True):
            track = self._tracks.get(oid)
            if track is None:
                track = self._tracks[oid] = deque(maxlen=self.cfg.length)
            track.append((stamp_ns, x, y))
        max_age_ns = int(self.cfg.max_age * 1e9)
        stale = [k for k, t in self._tracks.items() if stamp_ns - t[-1][0] > max_age_ns]
        for oid in stale:
            del self._tracks[oid]
        self.last_stamp_ns = stamp_ns

    def velocity(self, oid: str) -> FloatArray | None:
        """Mean world velocity [m/s] over the track, or None with fewer than 2 entries."""
        track = self._tracks.get(oid)
        if track is None or len(track) < 2:
            return None
        (t0, x0, y0), (t1, x1, y1) = track[0], track[-1]
        span = (t1 - t0) * 1e-9
        if span <= 0.0:
            return None
        return np.array([(x1 - x0) / span, (y1 - y0) / span])

    def yaw_rate(self, oid: str, min_travel: float = 0.3) -> float | None:
        """Heading change rate [rad/s] of the track (first half vs second half of it), or
        None with fewer than 3 entries or less than ``min_travel`` metres in a half."""
        track = self._tracks.get(oid)
        if track is None or len(track) < 3:
            return None
        (t0, x0, y0), (_, xm, ym), (t1, x1, y1) = track[0], track[len(track) // 2], track[-1]
        # Python floats: this runs per object and tick, where numpy's overhead dominates.
        ax, ay, bx, by = float(xm - x0), float(ym - y0), float(x1 - xm), float(y1 - ym)
        if min(math.hypot(ax, ay), math.hypot(bx, by)) < min_travel:
            return None
        turn = math.atan2(ax * by - ay * bx, ax * bx + ay * by)
        span = 0.5 * (t1 - t0) * 1e-9
        return turn / span if span > 0.0 else None
