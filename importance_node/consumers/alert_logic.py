"""The alert a driver can live with, from the estimator's per-tick object importance.

ROS-free and clock-free: the node (:mod:`importance_node.ros.alert_node`) and the offline
flicker count (``importance alerts``) feed the same :class:`AlertLogic`.

Per object, a small state machine:

* **raise** after ``raise_ticks`` consecutive ticks with importance >= ``on_threshold``;
* **clear** after ``clear_ticks`` consecutive ticks with importance < ``off_threshold``
  (an object missing from a tick counts as importance 0); in between, nothing changes;
* while raised, the **level** comes from the time-to-conflict ladder: TTC <=
  ``warning_ttc`` -> WARNING, <= ``caution_ttc`` -> CAUTION, otherwise (or no conflict)
  ADVISORY. A higher level is taken at once (urgency must not wait); a lower one only
  after ``clear_ticks`` consecutive ticks that all ask for less, and then the highest of
  them (so a TTC hopping across a rung does not flicker).

Each object has one state, so it holds at most one active alert. Per tick the logic
returns one :class:`Alert`: the most urgent object (level, then the shorter TTC, then the
higher importance), or NONE when no object is raised. When no tick arrived for
``expected_period + stale_margin`` (or none ever did) it returns STALE, never "all clear",
and forgets every object (after an outage the hysteresis starts afresh). A tick not newer
than the last one gets no alert (:meth:`AlertLogic.refusal` says why), except the first
after an outage: a replayed bag starts again in the past.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from enum import IntEnum
from itertools import pairwise

from importance_node.consumers.accounting import newer
from importance_node.consumers.names import bearing_words, cause_words, class_words, unseen_words

# The node checks for silence this often [s]; with stale_margin <= MAX_STALE_MARGIN a
# silent estimator is reported within 300 ms of the tick it missed.
CHECK_PERIOD_S = 0.05
MAX_STALE_MARGIN_S = 0.3 - CHECK_PERIOD_S


class Level(IntEnum):
    """Alert levels; values equal ``importance_msgs/ImportanceAlert`` LEVEL_* constants."""

    NONE = 0
    ADVISORY = 1
    CAUTION = 2
    WARNING = 3
    STALE = 4


@dataclass(frozen=True)
class AlertConfig:
    """Thresholds of the alert logic (see the module docstring); validated on creation.

    :raises ValueError: naming the field and the reason.
    """

    on_threshold: float = 0.5
    off_threshold: float = 0.35
    raise_ticks: int = 2
    clear_ticks: int = 5
    caution_ttc: float = 4.0
    warning_ttc: float = 2.0
    expected_period: float = 0.1
    stale_margin: float = 0.2

    def __post_init__(self) -> None:
        if not (0.0 <= self.off_threshold < self.on_threshold <= 1.0):
            raise ValueError(
                "need 0 <= off_threshold < on_threshold <= 1, got "
                f"off_threshold={self.off_threshold}, on_threshold={self.on_threshold}"
            )
        for name in ("raise_ticks", "clear_ticks"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
        if not (0.0 < self.warning_ttc <= self.caution_ttc < math.inf):
            raise ValueError(
                "need 0 < warning_ttc <= caution_ttc (finite) [s], got "
                f"warning_ttc={self.warning_ttc}, caution_ttc={self.caution_ttc}"
            )
        if not (0.0 < self.expected_period < math.inf):
            raise ValueError(f"expected_period must be > 0 [s], got {self.expected_period}")
        if not (0.0 < self.stale_margin <= MAX_STALE_MARGIN_S):
            raise ValueError(
                f"stale_margin must be in (0, {MAX_STALE_MARGIN_S:.2f}] [s] so that STALE "
                f"comes within 300 ms of a missed tick, got {self.stale_margin}"
            )

    @property
    def stale_after_s(self) -> float:
        """Silence [s] after the last tick that makes the output STALE."""
        return self.expected_period + self.stale_margin


@dataclass(frozen=True)
class AlertObject:
    """What the alert needs of one ``ObjectImportance`` (box centre in the ego frame)."""

    id: str
    object_class: int
    importance: float
    cause: int
    time_to_conflict: float
    x: float
    y: float
    unseen_s: float = 0.0  # > 0: a coasted track, its position predicted

    @property
    def distance(self) -> float:
        return math.hypot(self.x, self.y)

    @property
    def bearing(self) -> float:
        """[rad] atan2(y, x): 0 ahead, positive to the left."""
        return math.atan2(self.y, self.x)


@dataclass(frozen=True)
class Tick:
    """One estimator output: its stamp, ego frame and objects."""

    stamp_ns: int
    frame_id: str
    objects: tuple[AlertObject, ...]


@dataclass(frozen=True)
class Alert:
    """The one alert of a tick (or of a silence, for STALE)."""

    level: Level
    stamp_ns: int
    frame_id: str
    text: str
    object: AlertObject | None = None
    active: int = 0  # objects raised at this tick


@dataclass
class _Track:
    level: Level = Level.NONE
    above: int = 0
    below: int = 0
    lower: int = 0  # consecutive ticks asking for a lower level
    lower_best: Level = Level.NONE  # the highest level those ticks asked for
    last: AlertObject | None = None


def ladder(time_to_conflict: float, config: AlertConfig) -> Level:
    """The level of a raised object from its time to conflict (NaN = no conflict)."""
    if math.isfinite(time_to_conflict) and time_to_conflict <= config.warning_ttc:
        return Level.WARNING
    if math.isfinite(time_to_conflict) and time_to_conflict <= config.caution_ttc:
        return Level.CAUTION
    return Level.ADVISORY


def _metres(distance: float) -> str:
    if not math.isfinite(distance):
        return "distance unknown"
    return f"{distance:.0f} m" if distance < 1000 else "over 999 m"


def alert_text(level: Level, obj: AlertObject | None, active: int = 0) -> str:
    """Short text for a display or speech."""
    if level is Level.STALE:
        return "NO DATA: importance estimator silent"
    if obj is None or level is Level.NONE:
        return "no alert"
    text = (
        f"{level.name}: {class_words(obj.object_class)} {bearing_words(obj.bearing)} "
        f"{_metres(obj.distance)}, {cause_words(obj.cause, obj.object_class)}"
    )
    if math.isfinite(obj.time_to_conflict):
        ttc = obj.time_to_conflict
        text += f", conflict in {ttc:.1f} s" if ttc < 100 else ", conflict in over 99 s"
    if obj.unseen_s > 0.0:
        text += f", {unseen_words(obj.unseen_s)}"
    if active > 1:
        text += f" (+{active - 1} more)"
    return text


@dataclass
class AlertLogic:
    """Per-object hysteresis and the TTC ladder; one :class:`Alert` per tick."""

    config: AlertConfig
    started_s: float
    tracks: dict[str, _Track] = field(default_factory=dict)
    last_stamp_ns: int | None = None
    last_frame: str = ""
    last_arrival_s: float | None = None
    stale: bool = False

    def refusal(self, stamp_ns: int) -> str | None:
        """Why a tick stamped ``stamp_ns`` gets no alert (a duplicate or an older stamp),
        or None. After an outage (STALE) any stamp starts afresh: a bag played again
        goes back in time, and its ticks must not be refused until they catch up."""
        return None if self.stale else newer(stamp_ns, self.last_stamp_ns)

    def update(self, tick: Tick, now_s: float) -> Alert | None:
        """The alert of a new tick; None for a tick :meth:`refusal` refuses, so a tick
        yields at most one alert."""
        if self.refusal(tick.stamp_ns) is not None:
            return None
        self.last_stamp_ns, self.last_frame = tick.stamp_ns, tick.frame_id
        self.last_arrival_s, self.stale = now_s, False
        seen = {o.id: o for o in tick.objects}
        for oid in seen.keys() | self.tracks.keys():
            track = self.tracks.setdefault(oid, _Track())
            self._step(track, seen.get(oid))
            if track.level is Level.NONE and oid not in seen and not track.above:
                del self.tracks[oid]
        return self._alert(tick)

    def check(self, now_s: float) -> Alert | None:
        """STALE when the estimator fell silent (returned once per outage), else None."""
        since = self.last_arrival_s if self.last_arrival_s is not None else self.started_s
        if self.stale or now_s - since <= self.config.stale_after_s:
            return None
        self.stale = True
        self.tracks.clear()
        return self.stale_alert()

    def stale_alert(self) -> Alert:
        return Alert(Level.STALE, self.last_stamp_ns or 0, self.last_frame,
                     alert_text(Level.STALE, None))  # fmt: skip

    def levels(self) -> dict[str, Level]:
        """Current level of every object that has a track (NONE included)."""
        return {oid: t.level for oid, t in self.tracks.items()}

    def _step(self, track: _Track, obj: AlertObject | None) -> None:
        cfg = self.config
        importance = obj.importance if obj is not None else 0.0
        if obj is not None:
            track.last = obj
        if importance >= cfg.on_threshold:
            track.above, track.below = track.above + 1, 0
        elif importance < cfg.off_threshold or not math.isfinite(importance):
            track.above, track.below = 0, track.below + 1
        else:
            track.above = track.below = 0
        if track.level is Level.NONE:
            if track.above >= cfg.raise_ticks and obj is not None:
                track.level = ladder(obj.time_to_conflict, cfg)
            return
        if track.below >= cfg.clear_ticks:
            track.level, track.lower, track.lower_best = Level.NONE, 0, Level.NONE
            return
        wanted = ladder(obj.time_to_conflict if obj is not None else math.nan, cfg)
        if wanted >= track.level:
            track.level, track.lower, track.lower_best = wanted, 0, Level.NONE
            return
        track.lower += 1
        track.lower_best = max(track.lower_best, wanted)
        if track.lower >= cfg.clear_ticks:
            track.level, track.lower, track.lower_best = track.lower_best, 0, Level.NONE

    def _alert(self, tick: Tick) -> Alert:
        raised = [t for t in self.tracks.values() if t.level is not Level.NONE and t.last]
        if not raised:
            return Alert(Level.NONE, tick.stamp_ns, tick.frame_id, alert_text(Level.NONE, None))
        top = max(raised, key=_urgency)
        assert top.last is not None
        text = alert_text(top.level, top.last, len(raised))
        return Alert(top.level, tick.stamp_ns, tick.frame_id, text, top.last, len(raised))


def _urgency(track: _Track) -> tuple[int, float, float]:
    obj = track.last
    assert obj is not None
    ttc = obj.time_to_conflict if math.isfinite(obj.time_to_conflict) else math.inf
    return int(track.level), -ttc, obj.importance


def count_changes(levels: Iterable[Level]) -> int:
    """Level changes along one object's per-tick levels."""
    return sum(1 for a, b in pairwise(levels) if a != b)
