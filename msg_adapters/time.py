"""``builtin_interfaces/Time`` <-> integer nanoseconds."""

from __future__ import annotations

from typing import Any

from builtin_interfaces.msg import Time

NS_PER_S = 1_000_000_000


def ns_from_stamp(stamp: Any) -> int:
    """Integer nanoseconds of a ``builtin_interfaces/Time`` (rclpy or rosbags object).

    :raises ValueError: for a negative ``sec`` or a ``nanosec`` outside ``[0, 1e9)``.
    """
    sec = int(stamp.sec)
    nanosec = int(stamp.nanosec)
    if sec < 0 or not 0 <= nanosec < NS_PER_S:
        raise ValueError(f"invalid stamp sec={sec} nanosec={nanosec}")
    return sec * NS_PER_S + nanosec


def stamp_from_ns(stamp_ns: int) -> Time:
    """``builtin_interfaces/Time`` for integer nanoseconds (>= 0)."""
    if stamp_ns < 0:
        raise ValueError(f"negative stamp {stamp_ns} ns")
    sec, nanosec = divmod(int(stamp_ns), NS_PER_S)
    return Time(sec=sec, nanosec=nanosec)


def header_ns(msg: Any) -> int:
    """Stamp [ns] of ``msg.header``."""
    return ns_from_stamp(msg.header.stamp)
