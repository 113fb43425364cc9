"""Offline replay of a bag through the node's adapters and the estimator, without DDS.

The bag is read with rosbags' ``AnyReader`` (its own message definitions, falling back to
:func:`importance_node.typestore.typestore`). Ticks are assembled exactly as the node
assembles them: the bag's messages, in bag order, go into the node's
:class:`msg_adapters.assembly.TickAssembler` (bag time standing in for the node's
arrival clock), and every sweep it hands back becomes a ``TickInput``
(:func:`msg_adapters.assembly.assemble`) fed to ``ImportanceEstimator.step``. A sweep
the node would not tick (no odometry within tolerance, no objects within tolerance when
``require_objects``, input the adapters reject, a stamp going backwards) is not ticked here
either, and its reason is kept in :attr:`Replay.notes`.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rosbags.highlevel import AnyReader

from importance_lab.evaluation.errors import BagReadError, MissingTopicError
from importance_lab.evaluation.records import (
    FrameOutputs,
    ObjectOutput,
    ScoreDetails,
    as_float32,
)
from importance_node.core.coasting import scored_boxes
from importance_node.core.config import EstimatorConfig
from importance_node.core.types import ImportanceResult, InvalidInputError, TickInput
from importance_node.estimator import ImportanceEstimator
from importance_node.parameters import all_defaults, node_settings
from importance_node.typestore import typestore
from msg_adapters.assembly import AssemblyRules, TickAssembler, assemble
from msg_adapters.tick import TickConfig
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
    rules: AssemblyRules = field(default_factory=AssemblyRules)

    @staticmethod
    def from_node(values: Mapping[str, Any] | None = None) -> ReplaySettings:
        """From node parameter values (defaults when None), parsed as the node parses them.

        :raises ValueError: an invalid parameter value (named).
        """
        s = node_settings(values if values is not None else all_defaults())
        return ReplaySettings(
            s.lidar_topic, s.odometry_topic, s.objects_topic, s.route_topic,
            s.sync_tolerance_ns, s.require_objects, TickConfig.of(s), AssemblyRules.of(s),
        )  # fmt: skip


@dataclass
class Replay:
    """Outputs at the requested stamps, the frames kept for pictures, and drop reasons."""

    outputs: FrameOutputs = field(default_factory=dict)
    frames: dict[int, tuple[TickInput, ImportanceResult]] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    ticks: int = 0


def frame_outputs(tick: TickInput, result: ImportanceResult) -> dict[str, ObjectOutput]:
    """Per object id: distance from the tick's box, and the estimator's scores."""
    boxes = scored_boxes(tick.objects, result)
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
                unseen_s=float(s.unseen_s),
            ),
        )
    return out


class _BagTicks:
    """The bag's messages, in bag order, as the node receives them."""

    def __init__(self, reader: AnyReader, settings: ReplaySettings, stop_ns: int) -> None:
        self.settings = settings
        topics = {c.topic for c in reader.connections}
        for needed in (settings.lidar_topic, settings.odometry_topic):
            if needed not in topics:
                raise MissingTopicError(f"{reader.paths[0]}: no topic {needed} in the bag")
        self.stop_ns = stop_ns
        self.messages: list[tuple[str, int, Any]] = []
        wanted = {settings.lidar_topic, settings.odometry_topic, settings.objects_topic}
        if settings.route_topic:
            wanted.add(settings.route_topic)
        for conn, t_ns, raw in reader.messages():
            if conn.topic in wanted:
                self.messages.append((conn.topic, t_ns, reader.deserialize(raw, conn.msgtype)))

    def _feed(self, assembler: TickAssembler, topic: str, t_ns: int, msg: Any) -> None:
        s, now = self.settings, t_ns / 1e9
        if topic == s.lidar_topic:
            # Sweeps after the last requested stamp are not needed (and not ticked).
            if _stamp_or_none(msg) is None or header_ns(msg) <= self.stop_ns:
                assembler.add_sweep(msg, now)
        elif topic == s.odometry_topic:
            assembler.add("odometry", msg, now)
        elif topic == s.objects_topic:
            assembler.add("objects", msg, now)
        else:
            assembler.set_route(msg, now)

    def ticks(self, notes: list[str]) -> Iterator[tuple[bool, TickInput]]:
        """``(reset first, tick)`` in the node's order; sweeps not ticked noted with why."""
        assembler = TickAssembler(self.settings.rules, listener=lambda _, m: notes.append(m))
        now = 0.0
        for topic, t_ns, msg in self.messages:
            self._feed(assembler, topic, t_ns, msg)
            now = t_ns / 1e9
            while (synced := assembler.take_ready(now)) is not None:
                yield from self._tick(assembler, synced, notes)
        while (synced := assembler.take_ready(now, force=True)) is not None:
            yield from self._tick(assembler, synced, notes)

    def _tick(self, assembler: TickAssembler, synced: Any,
              notes: list[str]) -> Iterator[tuple[bool, TickInput]]:  # fmt: skip
        reset, assembler.reset_reason = bool(assembler.reset_reason), ""
        try:
            prepared = assemble(synced, self.settings.tick)
        except InvalidInputError as err:
            assembler.skip(synced.sweep, str(err))
            return
        assembler.ticked()
        notes.extend(f"sweep {synced.sweep.stamp_ns}: {n}" for n in prepared.notes)
        yield reset, prepared.tick


def _stamp_or_none(msg: Any) -> int | None:
    try:
        return header_ns(msg)
    except (ValueError, AttributeError, TypeError):
        return None


def _open(bag: Path, settings: ReplaySettings, stop_ns: int) -> _BagTicks:
    try:
        with AnyReader([Path(bag)], default_typestore=typestore()) as reader:
            return _BagTicks(reader, settings, stop_ns)
    except MissingTopicError:
        raise
    except Exception as exc:  # rosbags raises many unrelated types for broken bags
        raise BagReadError(f"{bag}: cannot read bag: {type(exc).__name__}: {exc}") from exc


def _run(source: _BagTicks, config: EstimatorConfig, notes: list[str],
         estimator: ImportanceEstimator | None = None,
         ) -> Iterator[tuple[TickInput, ImportanceResult]]:  # fmt: skip
    """The estimator (a new one of ``config`` unless given) over the source's ticks as
    the node runs it (a time jump resets it)."""
    estimator = estimator or ImportanceEstimator(config)
    for reset, tick in source.ticks(notes):
        if reset:  # a time jump in the bag: the node starts over, so do we
            estimator.reset()
        try:
            result = estimator.step(tick)
        except InvalidInputError as err:  # the node reports these and goes on
            notes.append(f"sweep {tick.stamp_ns}: estimator refused the tick: {err}")
            continue
        yield tick, result


def replay_ticks(
    bag: Path,
    config: EstimatorConfig,
    settings: ReplaySettings | None = None,
    notes: list[str] | None = None,
    estimator: ImportanceEstimator | None = None,
) -> Iterator[tuple[TickInput, ImportanceResult]]:
    """Every tick of the bag as the node would run it: (tick input, result) in order.

    Dropped sweeps and refused ticks are appended to ``notes`` with their reason.
    ``estimator``: run this one (built with ``config``) instead of a new one.

    :raises BagReadError: the bag cannot be opened or decoded.
    :raises MissingTopicError: the bag lacks the LiDAR or odometry topic.
    """
    notes = notes if notes is not None else []
    source = _open(bag, settings or ReplaySettings.from_node(), 2**63 - 1)
    yield from _run(source, config, notes, estimator)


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
    source = _open(bag, settings, max(stamps) if stamps else -1)
    for tick, result in _run(source, config, replay.notes):
        replay.ticks += 1
        if tick.stamp_ns in stamps:
            replay.outputs[tick.stamp_ns] = frame_outputs(tick, result)
            if keep_frames:
                replay.frames[tick.stamp_ns] = (tick, result)
    return replay
