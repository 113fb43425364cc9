"""Words for the ``CAUSE_*`` and ``CLASS_*`` constants of ``importance_msgs/ObjectImportance``.

For consumers (displays, speech, logs): the message carries numbers, a driver reads words.
This module is the one table of those words: the alert text and the HUD page (which gets
them in its JSON and has no table of its own) both take them from here. The tables are
keyed by the constants' values and tested against the generated message class, so they
cannot drift from the ``.msg`` file. Unknown values (a newer estimator) get a readable
fallback instead of an exception.

A cause says what would bring the object into conflict with the ego, phrased for who acts:
a vehicle changes lane, a pedestrian steps out, a cyclist swerves (the estimator's "lane
change" of an object is a sideways move to the object's own left or right, whatever the
object is). The ego's own manoeuvres address the driver ("you").
"""

from __future__ import annotations

import math
from typing import NamedTuple

# CLASS_* value -> (constant suffix, word)
CLASSES: dict[int, tuple[str, str]] = {
    0: ("UNKNOWN", "object"),
    1: ("VEHICLE", "vehicle"),
    2: ("PEDESTRIAN", "pedestrian"),
    3: ("CYCLIST", "cyclist"),
}
VEHICLE, PEDESTRIAN, CYCLIST = 1, 2, 3


class Cause(NamedTuple):
    """A cause's constant suffix and its words (completing "<object> <where>, ...") for a
    vehicle, a pedestrian, a cyclist and any other class."""

    name: str
    vehicle: str
    pedestrian: str
    cyclist: str
    other: str

    @classmethod
    def same(cls, name: str, words: str) -> Cause:
        """A cause phrased alike for every class (nothing the object does)."""
        return cls(name, words, words, words, words)

    def words(self, object_class: int) -> str:
        by_class = {VEHICLE: self.vehicle, PEDESTRIAN: self.pedestrian, CYCLIST: self.cyclist}
        return by_class.get(object_class, self.other)


# CAUSE_* value -> its words
CAUSES: dict[int, Cause] = {
    0: Cause.same("NONE", "no conflict"),
    1: Cause.same("REMOVAL", "shapes your path"),
    2: Cause("OBJECT_FORECAST", "if it keeps going", "if they keep walking",
             "if they keep riding", "if it keeps moving"),
    3: Cause("OBJECT_HARD_STOP", "if it brakes hard", "if they stop suddenly",
             "if they brake hard", "if it stops suddenly"),
    4: Cause("OBJECT_SPEED_UP", "if it speeds up", "if they start running",
             "if they speed up", "if it speeds up"),
    5: Cause("OBJECT_LANE_CHANGE_LEFT", "if it changes lane to the left",
             "if they step out to their left", "if they swerve to their left",
             "if it moves to its left"),
    6: Cause("OBJECT_LANE_CHANGE_RIGHT", "if it changes lane to the right",
             "if they step out to their right", "if they swerve to their right",
             "if it moves to its right"),
    7: Cause.same("EGO_HARD_STOP", "if you brake hard"),
    8: Cause.same("EGO_SPEED_UP", "if you speed up"),
    9: Cause.same("EGO_LANE_CHANGE_LEFT", "if you change lane to the left"),
    10: Cause.same("EGO_LANE_CHANGE_RIGHT", "if you change lane to the right"),
    11: Cause.same("PROXIMITY", "close to you"),
    12: Cause("ROUTE_AHEAD", "on your route ahead", "on your route ahead",
              "on your route ahead", "on your route ahead"),
    13: Cause("ROUTE_ONCOMING", "coming towards you on your route",
              "coming towards you on your route", "coming towards you on your route",
              "coming towards you on your route"),
    14: Cause("ROUTE_ENTERING", "about to enter your route", "about to step onto your route",
              "about to ride onto your route", "about to enter your route"),
}  # fmt: skip

# Eight 45-degree sectors, counter-clockwise from straight ahead (bearing > 0 = left).
_SECTORS = ("ahead", "ahead-left", "left", "behind-left", "behind", "behind-right", "right",
            "ahead-right")  # fmt: skip


def class_name(value: int) -> str:
    """``CLASS_*`` constant name without the prefix, e.g. ``"PEDESTRIAN"``."""
    return CLASSES[value][0] if value in CLASSES else f"CLASS_{value}"


def class_words(value: int) -> str:
    """The class as a word, e.g. ``"pedestrian"``; ``"object"`` for unknown values."""
    return CLASSES[value][1] if value in CLASSES else "object"


def cause_name(value: int) -> str:
    """``CAUSE_*`` constant name without the prefix, e.g. ``"OBJECT_HARD_STOP"``."""
    return CAUSES[value].name if value in CAUSES else f"CAUSE_{value}"


def cause_words(value: int, object_class: int = 0) -> str:
    """The cause in words for an object of ``object_class`` (a ``CLASS_*`` value), e.g.
    ``"if they step out to their left"`` for a pedestrian's ``OBJECT_LANE_CHANGE_LEFT``."""
    return CAUSES[value].words(object_class) if value in CAUSES else f"unknown cause {value}"


def bearing_words(bearing_rad: float) -> str:
    """Direction of a bearing in the ego frame (0 = ahead, positive = left) in words."""
    if not math.isfinite(bearing_rad):
        return "somewhere"
    sector = round(math.degrees(bearing_rad) / 45.0) % len(_SECTORS)
    return _SECTORS[sector]


def unseen_words(unseen_s: float) -> str:
    """What a coasted track is in words (``ObjectScore.unseen_s`` > 0), e.g. ``"not seen
    for 0.3 s, predicted"``; ``""`` for an object in the current object list."""
    if not unseen_s > 0.0:
        return ""
    return f"not seen for {unseen_s:.1f} s, predicted"
