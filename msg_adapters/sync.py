"""Approximate time synchronisation by header stamp (our own; no message_filters here).

A tick is computed for each LiDAR sweep from the odometry and objects whose stamps are
nearest to the sweep's stamp, within a tolerance. On a tie the earlier message wins. The
live node and the offline replay both select with :func:`select_nearest`, so they pick the
same messages whenever the live node has seen the candidates on both sides of the stamp.
"""

from __future__ import annotations

import bisect
from collections.abc import Sequence
from typing import Generic, TypeVar

T = TypeVar("T")


def select_nearest(stamps: Sequence[int], stamp_ns: int, tolerance_ns: int) -> int | None:
    """Index into sorted ``stamps`` nearest to ``stamp_ns`` within ``tolerance_ns``.

    :return: the index, or None when no stamp is within the tolerance.
    """
    right = bisect.bisect_left(stamps, stamp_ns)
    best: int | None = None
    for index in (right - 1, right):
        if 0 <= index < len(stamps):
            gap = abs(stamps[index] - stamp_ns)
            if gap <= tolerance_ns and (best is None or gap < abs(stamps[best] - stamp_ns)):
                best = index
    return best


class StampedBuffer(Generic[T]):
    """Messages sorted by stamp, keeping those within ``horizon_ns`` of the newest.

    A message with a stamp already held replaces the older one (as message_filters does).
    """

    def __init__(self, horizon_ns: int) -> None:
        self.horizon_ns = horizon_ns
        self._stamps: list[int] = []
        self._items: list[T] = []

    def __len__(self) -> int:
        return len(self._stamps)

    def add(self, stamp_ns: int, item: T) -> None:
        index = bisect.bisect_left(self._stamps, stamp_ns)
        if index < len(self._stamps) and self._stamps[index] == stamp_ns:
            self._items[index] = item
        else:
            self._stamps.insert(index, stamp_ns)
            self._items.insert(index, item)
        cut = bisect.bisect_left(self._stamps, self._stamps[-1] - self.horizon_ns)
        del self._stamps[:cut], self._items[:cut]

    def nearest(self, stamp_ns: int, tolerance_ns: int) -> tuple[int, T] | None:
        """``(stamp, item)`` nearest to ``stamp_ns`` within the tolerance, else None."""
        index = select_nearest(self._stamps, stamp_ns, tolerance_ns)
        return None if index is None else (self._stamps[index], self._items[index])

    def newest_stamp(self) -> int | None:
        return self._stamps[-1] if self._stamps else None

    def gap_to_nearest(self, stamp_ns: int) -> int | None:
        """|stamp difference| [ns] to the nearest held message, None when empty."""
        index = select_nearest(self._stamps, stamp_ns, 1 << 62)
        return None if index is None else abs(self._stamps[index] - stamp_ns)

    def clear(self) -> None:
        self._stamps.clear()
        self._items.clear()
