"""Messages kept serialised until a tick needs them.

Odometry and object lists arrive at twice the LiDAR rate or more, and an object list of 64
objects takes milliseconds to deserialise in rclpy; most are never paired with a sweep.
The node stores them as received (CDR bytes) with only their header stamp read, and the
tick thread deserialises the ones a sweep is paired with (:mod:`.cdr`).
"""

from __future__ import annotations

from collections.abc import Callable
from types import SimpleNamespace
from typing import Any

# CDR encapsulation identifiers (first two bytes): plain CDR big / little endian.
_ENDIAN = {b"\x00\x00": "big", b"\x00\x01": "little"}


class RawMessage:
    """A serialised message whose type starts with ``std_msgs/Header``.

    ``header.stamp`` is read from the bytes at once (so the tick assembler can order it);
    :meth:`decode` deserialises the whole message with ``decode``, once.

    :raises ValueError: when the bytes are too short or not plain CDR.
    """

    def __init__(self, raw: bytes, decode: Callable[[bytes], Any]) -> None:
        byteorder = _ENDIAN.get(bytes(raw[:2]))
        if byteorder is None or len(raw) < 12:
            raise ValueError(f"not a CDR message with a header ({len(raw)} bytes)")
        sec = int.from_bytes(raw[4:8], byteorder, signed=True)  # type: ignore[arg-type]
        nanosec = int.from_bytes(raw[8:12], byteorder)  # type: ignore[arg-type]
        self.header = SimpleNamespace(stamp=SimpleNamespace(sec=sec, nanosec=nanosec))
        self._raw, self._decode = raw, decode
        self._msg: Any | None = None

    def decode(self) -> Any:
        """The deserialised message (the decoder raises on malformed bytes)."""
        if self._msg is None:
            self._msg = self._decode(self._raw)
            self._raw = b""
        return self._msg


def decoded(msg: Any) -> Any:
    """``msg`` deserialised if it is a :class:`RawMessage`, else ``msg``."""
    return msg.decode() if isinstance(msg, RawMessage) else msg
