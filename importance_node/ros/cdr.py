"""CDR bytes of the node's inputs -> message objects, with rosbags' generated decoders.

rclpy deserialises into its message classes field by field, running each class'
Python ``__init__`` and property setters: a 76-object ``ObjectArray`` takes about 4.5 ms.
rosbags' CDR decoders (generated code, numpy arrays for primitive sequences, the point
buffer of a cloud as a view on the received bytes) take about 1 ms for the same list and
give the very objects the offline replay (``importance_lab.evaluation.replay``) feeds to
the same adapters, so live and offline ticks see identical messages.

Definitions come from the ``.msg`` files of the installed packages the rclpy classes were
built from (``share/<pkg>/msg``, found through the ament index or this Python's prefix),
and from rosbags' ROS 2 Jazzy store for packages without them. A type whose definition is
found nowhere is decoded by rclpy (:func:`decoder_for` says which).
"""

from __future__ import annotations

import importlib
import os
import sys
from collections.abc import Callable
from functools import cache
from pathlib import Path
from typing import Any

from rosbags.serde import SerdeError
from rosbags.typesys import Stores, TypesysError, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from msg_adapters.detections import DetectionAdapter

Decoder = Callable[[bytes], Any]


class MalformedMessageError(ValueError):
    """Bytes that are not a CDR message of the expected type; the message says why."""


def type_name(msg_class: type) -> str:
    """``pkg/msg/Name`` of an rclpy message class."""
    return f"{msg_class.__module__.split('.')[0]}/msg/{msg_class.__name__}"


def _share_dirs(package: str) -> list[Path]:
    """``share/<package>/msg`` folders: the ament index first, then this Python's prefix."""
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    prefixes.append(sys.prefix)
    candidates = [Path(p) / "share" / package / "msg" for p in prefixes]
    return [c for c in candidates if c.is_dir()]


def _classes(msg_class: type) -> dict[str, type]:
    """``pkg/msg/Name`` -> rclpy class of ``msg_class`` and of every type its fields use."""
    out: dict[str, type] = {}
    todo = [msg_class]
    while todo:
        cls = todo.pop()
        name = type_name(cls)
        if name in out:
            continue
        out[name] = cls
        for slot in getattr(cls, "SLOT_TYPES", ()):
            inner = getattr(slot, "value_type", slot)  # sequences and arrays: the element
            namespaces = getattr(inner, "namespaces", None)
            if namespaces:  # a message type (rosidl_parser NamespacedType)
                module = importlib.import_module(".".join(namespaces))
                todo.append(getattr(module, inner.name))
    return out


@cache
def _store(packages: tuple[str, ...]) -> Typestore:
    """A store of ``packages``: their installed definitions, else rosbags' Jazzy ones."""
    installed: dict[str, Any] = {}
    missing = []
    for package in packages:
        dirs = _share_dirs(package)
        if not dirs:
            missing.append(package)
        for path in sorted(dirs[0].glob("*.msg")) if dirs else ():
            installed.update(get_types_from_msg(path.read_text(), f"{package}/msg/{path.stem}"))
    store = get_typestore(Stores.EMPTY)
    store.register(installed)
    if missing:
        jazzy = get_typestore(Stores.ROS2_JAZZY)
        prefixes = tuple(f"{p}/msg/" for p in missing)
        store.register({n: d for n, d in jazzy.fielddefs.items() if n.startswith(prefixes)})
    return store


def _same_fields(store: Typestore, classes: dict[str, type]) -> bool:
    """Whether every type has the rclpy class' field names, in order."""
    for name, cls in classes.items():
        if name not in store.fielddefs:
            return False
        ours = [field for field, _ in store.fielddefs[name][1]]
        theirs = list(cls.get_fields_and_field_types())  # type: ignore[attr-defined]
        if [f for f in ours if f != "structure_needs_at_least_one_member"] != theirs:
            return False
    return True


class CdrDecoder:
    """Decodes one message type from CDR bytes (see the module docstring).

    :raises KeyError: when no definition of the type (and of the types it uses) with the
        rclpy class' fields is known (:func:`decoder_for` then falls back to rclpy).
    """

    def __init__(self, msg_class: type) -> None:
        self.name = type_name(msg_class)
        classes = _classes(msg_class)
        self.store = _store(tuple(sorted({n.split("/")[0] for n in classes})))
        if not _same_fields(self.store, classes):
            raise KeyError(f"no definition of {self.name} that matches its rclpy class")
        self.store.get_msgdef(self.name)

    def __call__(self, raw: bytes) -> Any:
        """The message of ``raw``.

        :raises MalformedMessageError: for bytes that are not a CDR ``self.name``.
        """
        try:
            return self.store.deserialize_cdr(raw, self.name)
        except (SerdeError, IndexError, KeyError, TypeError) as err:
            raise MalformedMessageError(
                f"not a CDR {self.name} ({len(raw)} bytes): {err}"
            ) from err


def _rclpy_decoder(msg_class: type) -> Decoder:
    from rclpy.serialization import deserialize_message

    def decode(raw: bytes) -> Any:
        try:
            return deserialize_message(raw, msg_class)
        except Exception as err:  # rclpy raises its own error types for malformed CDR
            raise MalformedMessageError(
                f"not a CDR {type_name(msg_class)} ({len(raw)} bytes): {type(err).__name__}: {err}"
            ) from err

    return decode


def decoder_for(msg_class: type) -> tuple[Decoder, str]:
    """A decoder of ``msg_class`` and which one it is (``"rosbags"`` or ``"rclpy"``)."""
    try:
        return CdrDecoder(msg_class), "rosbags"
    except (KeyError, TypesysError):
        return _rclpy_decoder(msg_class), "rclpy"


def direct_decoder(adapter: DetectionAdapter, msg_class: type) -> Decoder | None:
    """The adapter's own reader of the bytes (:attr:`DetectionAdapter.from_cdr`, giving
    :class:`~msg_adapters.detections.FramedObjects`) where the installed ``msg_class`` and
    the types it uses have exactly the fields of its ``cdr_layout``; else None."""
    if adapter.from_cdr is None:
        return None
    classes = {name.replace("/msg/", "/"): cls for name, cls in _classes(msg_class).items()}
    for name, fields in adapter.cdr_layout.items():
        cls = classes.get(name)
        if cls is None or cls.get_fields_and_field_types() != dict(fields):  # type: ignore[attr-defined]
            return None
    return adapter.from_cdr
