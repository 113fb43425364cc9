"""Offline replay of a bag through the node's adapters and the estimator, without DDS.

The bag is read with rosbags' ``AnyReader`` (its own message definitions, falling back to
:func:`importance_lab.bag.typestore.typestore`). Ticks are rebuilt as the node builds them: one
per LiDAR sweep in arrival order, the odometry and object list nearest in header stamp
within the sync tolerance (:func:`msg_adapters.sync.select_nearest`), messages whose stamp
is not newer than their topic's previous one dropped, the latest route received before the
sweep, all turned into a ``TickInput`` by
:func:`msg_adapters.tick.prepare_tick` and fed to ``ImportanceEstimator.step``. A sweep the
node would drop (no odometry within tolerance, no objects within tolerance when
``require_objects``, or input the adapters reject) is dropped
here too and its reason kept in :attr:`Replay.notes`.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rosbags.highlevel import AnyReader

from importance_lab.bag.typestore import typestore
from importance_lab.evaluation.errors import BagReadError, MissingTopicError
from importance_lab.evaluation.records import (
    FrameOutputs,
    ObjectOutput,
    ScoreDetails,
    as_float32,
)
from importance_node.core.config import EstimatorConfig
from importance_node.core.types import ImportanceResult, InvalidInputError, TickInput
from importance_node.estimator import ImportanceEstimator
from importance_node.parameters import all_defaults, node_settings
from msg_adapters.sync import select_nearest
from msg_adapters.tick import TickConfig, prepare_tick
from msg_adapters.time import header_ns


@dataclass(frozen=True)
class ReplaySettings:
    """Topics and synchronisation, taken from the node's parameters."""

    lidar_topic: str
    odometry_topic: str
    objects_topic: str
    route_topic: str
    sync_tolerance_ns: int
    require_objects: bool
    tick: TickConfig

    @staticmethod
    def from_node(values: Mapping[str, Any] | None = None) -> ReplaySettings:
        """From node parameter values (defaults when None), parsed as the node parses them.

        :raises ValueError: an invalid parameter value (named).
        """
        s = node_settings(values if values is not None else all_defaults())
        return ReplaySettings(
            s.lidar_topic, s.odometry_topic, s.objects_topic, s.route_topic,
            s.sync_tolerance_ns, s.require_objects, s.tick,
        )  # fmt: skip


@dataclass
class Replay:
    """Outputs at the requested stamps, the frames kept for pictures, and drop reasons."""

    outputs: FrameOutputs = field(default_factory=dict)
    frames: dict[int, tuple[TickInput, ImportanceResult]] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    ticks: int = 0


@dataclass
class _Stream:
    stamps: list[int] = field(default_factory=list)
    messages: list[Any] = field(default_factory=list)


def frame_outputs(tick: TickInput, result: ImportanceResult) -> dict[str, ObjectOutput]:
    """Per object id: distance from the tick's box, and the estimator's scores."""
    boxes = dict(zip(tick.objects.ids, tick.objects.boxes, strict=True))
    out = {}
    for s in result.scores:
        box = boxes[s.id]
        out[s.id] = ObjectOutput(
            distance=math.hypot(float(box[0]), float(box[1])),
            importance=as_float32(s.importance),
            removal_raw=float(s.removal_raw),
            perturbation_raw=float(s.perturbation_raw),
            details=ScoreDetails(
                removal=float(s.removal),
                perturbation=float(s.perturbation),
                proximity=float(s.proximity),
                interaction=float(s.interaction),
                interaction_raw=float(s.interaction_raw),
                cause=s.cause.name.lower(),
                time_to_conflict=float(s.time_to_conflict),
            ),
        )
    return out


class _BagTicks:
    """The bag's messages grouped the way the node consumes them."""

    def __init__(self, reader: AnyReader, settings: ReplaySettings, stop_ns: int) -> None:
        self.settings = settings
        topics = {c.topic for c in reader.connections}
        for needed in (settings.lidar_topic, settings.odometry_topic):
            if needed not in topics:
                raise MissingTopicError(f"{reader.paths[0]}: no topic {needed} in the bag")
        self.odometry, self.objects = _Stream(), _Stream()
        self.clouds: list[tuple[int, Any]] = []  # (bag time, cloud)
        self.routes: list[tuple[int, Any]] = []
        self.dropped: list[str] = []
        wanted = {settings.lidar_topic, settings.odometry_topic, settings.objects_topic}
        for conn, t_ns, raw in reader.messages():
            if conn.topic in wanted:
                self._add(conn.topic, t_ns, reader.deserialize(raw, conn.msgtype), stop_ns)
            elif settings.route_topic and conn.topic == settings.route_topic:
                self.routes.append((t_ns, reader.deserialize(raw, conn.msgtype)))

    def _add(self, topic: str, t_ns: int, msg: Any, stop_ns: int) -> None:
        """Keep a message as the node would: stamps must increase per topic (the node
        rejects a stamp not newer than the newest it holds)."""
        stamp = header_ns(msg)
        if topic == self.settings.lidar_topic:
            if self.clouds and stamp <= header_ns(self.clouds[-1][1]):
                self.dropped.append(f"{topic} {stamp}: stamp not newer than the last sweep")
            elif stamp <= stop_ns:
                self.clouds.append((t_ns, msg))
            return
        stream = self.odometry if topic == self.settings.odometry_topic else self.objects
        if stream.stamps and stamp <= stream.stamps[-1]:
            self.dropped.append(f"{topic} {stamp}: stamp not newer than the last message")
            return
        stream.stamps.append(stamp)
        stream.messages.append(msg)

    def _nearest(self, stream: _Stream, stamp_ns: int) -> Any | None:
        index = select_nearest(stream.stamps, stamp_ns, self.settings.sync_tolerance_ns)
        return None if index is None else stream.messages[index]

    def ticks(self, notes: list[str]) -> Iterator[TickInput]:
        """Tick inputs in arrival order; dropped sweeps noted with their reason."""
        notes.extend(self.dropped)
        for t_ns, cloud in self.clouds:
            stamp = header_ns(cloud)
            odom = self._nearest(self.odometry, stamp)
            if odom is None:
                notes.append(f"sweep {stamp}: no odometry within tolerance, dropped")
                continue
            objects = self._nearest(self.objects, stamp)
            if objects is None and self.settings.require_objects:
                notes.append(f"sweep {stamp}: no objects within tolerance, dropped")
                continue
            routes = [m for t, m in self.routes if t <= t_ns]
            try:
                prepared = prepare_tick(
                    cloud, objects, odom, routes[-1] if routes else None, self.settings.tick
                )
            except InvalidInputError as err:
                notes.append(f"sweep {stamp}: {err}")
                continue
            notes.extend(f"sweep {stamp}: {n}" for n in prepared.notes)
            yield prepared.tick


def replay_bag(
    bag: Path,
    config: EstimatorConfig,
    stamps: set[int],
    settings: ReplaySettings | None = None,
    keep_frames: bool = False,
) -> Replay:
    """Run the estimator over the bag's sweeps up to the last requested stamp.

    :param stamps: annotation stamps [ns] whose outputs are returned.
    :param keep_frames: also keep the tick input and result at those stamps (pictures).
    :raises BagReadError: the bag cannot be opened or decoded.
    :raises MissingTopicError: the bag lacks the LiDAR or odometry topic.
    """
    settings = settings or ReplaySettings.from_node()
    replay = Replay()
    try:
        with AnyReader([Path(bag)], default_typestore=typestore()) as reader:
            source = _BagTicks(reader, settings, max(stamps) if stamps else -1)
    except MissingTopicError:
        raise
    except Exception as exc:  # rosbags raises many unrelated types for broken bags
        raise BagReadError(f"{bag}: cannot read bag: {type(exc).__name__}: {exc}") from exc
    estimator = ImportanceEstimator(config)
    for tick in source.ticks(replay.notes):
        try:
            result = estimator.step(tick)
        except InvalidInputError as err:  # the node reports these and goes on
            replay.notes.append(f"sweep {tick.stamp_ns}: estimator refused the tick: {err}")
            continue
        replay.ticks += 1
        if tick.stamp_ns in stamps:
            replay.outputs[tick.stamp_ns] = frame_outputs(tick, result)
            if keep_frames:
                replay.frames[tick.stamp_ns] = (tick, result)
    return replay
