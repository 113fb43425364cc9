"""Per-key metadata of the estimator configuration: description, unit, range, read-only.

Each field of the config dataclasses is declared with :func:`param`, which stores the
metadata on the ``dataclasses.field``. That one declaration is used three ways: the
config's own range check (:func:`check_ranges`, called by every ``__post_init__``), the
ROS parameter descriptors (``importance_node.ros.parameters``: description, unit and a
``floating_point_range`` / ``integer_range``) and :func:`parameter_info`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

_META = "importance_param"


@dataclass(frozen=True)
class ParamInfo:
    """What one configuration key means.

    :param description: what it does (no unit, no range: those are fields).
    :param unit: e.g. ``"m"``, ``"m/s^2"``, ``"s"``; ``""`` when unitless.
    :param low: smallest value (``None``: unbounded or not numeric).
    :param high: largest value.
    :param open_low: ``low`` itself is excluded (``> low``).
    :param open_high: ``high`` itself is excluded (``< high``).
    :param read_only: fixed at start (the node refuses a change at run time).
    """

    description: str
    unit: str = ""
    low: float | None = None
    high: float | None = None
    open_low: bool = False
    open_high: bool = False
    read_only: bool = False

    def interval(self) -> str:
        """The range as text, e.g. ``"(0, 5]"``; ``""`` without one."""
        if self.low is None or self.high is None:
            return ""
        return (
            f"{'(' if self.open_low else '['}{_num(self.low)}, "
            f"{_num(self.high)}{')' if self.open_high else ']'}"
        )

    def contains(self, value: float) -> bool:
        if self.low is None or self.high is None:
            return True
        if not math.isfinite(value):
            return False
        above = value > self.low if self.open_low else value >= self.low
        below = value < self.high if self.open_high else value <= self.high
        return above and below

    def text(self) -> str:
        """One line for ``ros2 param describe``: description [unit], range."""
        out = self.description
        if self.unit:
            out += f" [{self.unit}]"
        if self.interval():
            out += f"; range {self.interval()}"
        if self.read_only:
            out += "; fixed at start"
        return out


def _num(value: float) -> str:
    return str(int(value)) if float(value).is_integer() else repr(value)


def param(
    default: Any,
    description: str,
    unit: str = "",
    low: float | None = None,
    high: float | None = None,
    *,
    open_low: bool = False,
    open_high: bool = False,
    read_only: bool = False,
) -> Any:
    """A dataclass field with its :class:`ParamInfo`."""
    info = ParamInfo(description, unit, low, high, open_low, open_high, read_only)
    return dataclasses.field(default=default, metadata={_META: info})


def field_info(f: dataclasses.Field[Any]) -> ParamInfo | None:
    info = f.metadata.get(_META)
    return info if isinstance(info, ParamInfo) else None


def check_ranges(obj: Any, section: str) -> None:
    """Raise ``ValueError`` when a numeric field is outside its declared range."""
    for f in dataclasses.fields(obj):
        info = field_info(f)
        value = getattr(obj, f.name)
        if info is None or isinstance(value, bool) or not isinstance(value, int | float):
            continue
        if not info.contains(value):
            key = f"{section}.{f.name}" if section else f.name
            unit = f" [{info.unit}]" if info.unit else ""
            raise ValueError(f"{key} must be in {info.interval()}{unit}, got {value!r}")


def parameter_info(cls: type[Any], prefix: str = "") -> dict[str, ParamInfo]:
    """Dotted key -> :class:`ParamInfo` for every leaf of config dataclass ``cls``.

    :raises TypeError: when a leaf was declared without :func:`param`.
    """
    out: dict[str, ParamInfo] = {}
    instance = cls()
    for f in dataclasses.fields(cls):
        key = prefix + f.name
        value = getattr(instance, f.name)
        if dataclasses.is_dataclass(value):
            out.update(parameter_info(type(value), key + "."))
            continue
        info = field_info(f)
        if info is None:
            raise TypeError(f"configuration key {key} has no description (use param())")
        out[key] = info
    return out
