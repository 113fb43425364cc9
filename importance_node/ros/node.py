"""``EstimatorNode``: subscribe, assemble one tick per LiDAR sweep, run it, publish.

Threads: the executor (a ``SingleThreadedExecutor``, see :mod:`.main`) runs only short
callbacks: deserialise and store a message in the :class:`~msg_adapters.assembly.
TickAssembler`, and a housekeeping timer (every 0.2 s at most: stale LiDAR,
``/diagnostics``). The tick runs in a thread of its own, woken by the callbacks:

1. take the oldest ready sweep with the odometry/objects nearest to its stamp;
2. turn them into a ``TickInput`` (:func:`msg_adapters.assembly.assemble`);
3. run ``ImportanceEstimator.step``;
4. publish ``~/objects``, ``~/markers``, ``~/ego_plan``.

So no tick ever waits behind the executor, and no input waits behind a tick. (The
``MultiThreadedExecutor`` used before re-submitted every queued callback to its pool on each
pass of its main loop until a worker started it, so its main thread spun at 100 % CPU
holding the GIL that the tick needed; see docs/live.md.)

When a sweep cannot be ticked (stale or missing input, malformed message, unknown frame)
nothing is published except a marker DELETEALL, and ``/diagnostics`` says why. Every LiDAR
message is counted as ticked, rejected, skipped or still waiting.
"""

from __future__ import annotations

import dataclasses
import threading
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from importance_msgs.msg import ObjectImportanceArray
from nav_msgs.msg import Odometry, Path
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, JumpThreshold, TimeJump
from rclpy.clock_type import ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from sensor_msgs.msg import PointCloud2
from visualization_msgs.msg import MarkerArray

from importance_node.core.types import InvalidInputError
from importance_node.estimator import ImportanceEstimator
from importance_node.parameters import ESTIMATOR_PREFIX, estimator_config, node_settings
from importance_node.ros import qos
from importance_node.ros.cdr import MalformedMessageError, decoder_for, direct_decoder
from importance_node.ros.diagnostics import (
    LidarStats,
    TickStats,
    diagnostic_array,
    input_status,
    lidar_values,
    tick_status,
)
from importance_node.ros.graph import PeerCheck, drop_event_handlers
from importance_node.ros.parameters import declare_all
from importance_node.ros.raw import RawMessage, decoded
from importance_node.ros.runtime import (
    GcWatch,
    HeapPolicy,
    TickGc,
    hold_heap,
    name_thread,
    settle_heap,
    thread_page_faults,
)
from importance_node.ros.warmup import warmed_up
from msg_adapters.assembly import AssemblyRules, InputStats, Synced, TickAssembler, assemble
from msg_adapters.detections import get_adapter
from msg_adapters.importance import (
    clear_markers,
    ego_plan_path,
    marker_array_from_result,
)
from msg_adapters.importance_cdr import object_importance_array_cdr
from msg_adapters.tick import TickConfig

HOUSEKEEPING_PERIOD_S = 0.2  # at most: an executor pass per sweep costs ~0.4 ms of CPU
PEER_CHECK_PERIOD_S = 2.0  # type and QoS mismatches with peers, from the graph (graph.py)
IDLE_WAIT_S = 0.05  # the tick thread re-checks at least this often (max_wait deadlines)
STOP_TIMEOUT_S = 2.0


class EstimatorNode(Node):
    """The live object-importance node (see the module docstring)."""

    def __init__(self, node_name: str = "importance_estimator", **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        self._values = declare_all(self)
        self._settings = node_settings(self._values)
        # Before the warm-up: its ticks then leave the heap mapped for the live ones.
        self._heap = hold_heap() if self._settings.hold_heap else HeapPolicy(False, "off")
        self._estimator = warmed_up(ImportanceEstimator(estimator_config(self._values)))
        self._next_estimator: ImportanceEstimator | None = None
        self._lock = threading.Condition()
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        s = self._settings
        self._stats = {
            "lidar": InputStats("lidar", s.lidar_topic),
            "odometry": InputStats("odometry", s.odometry_topic),
            "objects": InputStats("objects", s.objects_topic, required=s.require_objects),
            "route": InputStats("route", s.route_topic or "(none)", required=False, latched=True),
        }
        self._assembler = TickAssembler(AssemblyRules.of(s), self._stats, self._on_event)
        self._lidar = LidarStats(s.lidar_period_ns)
        self._ticks = TickStats()
        self._frame = s.ego_frame or "ego_vehicle"
        self._markers_shown = False
        self._last_sweep_ros_ns: int | None = None
        self._last_diagnostics = 0.0
        self._stopping = False
        self._decoders = self._make_decoders()
        # Everything built so far lives as long as the node: out of the collector's way
        # (before the node shows in the graph: a stop signal may follow at once). From
        # here on the tick thread runs the collector, between ticks (collector.TickGc).
        self._gc = GcWatch(frozen=settle_heap()).install()
        self._tick_gc = TickGc(self._gc).take_over()
        self._create_io()
        # rclpy's per-entity event handlers cost every executor pass; the graph is checked
        # for the same mismatches every PEER_CHECK_PERIOD_S instead.
        drop_event_handlers(self)
        self._peers = PeerCheck(self)
        self._peer_problems: list[str] = []
        self._last_peer_check = -PEER_CHECK_PERIOD_S
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._jump_handle = self.get_clock().create_jump_callback(
            JumpThreshold(min_forward=None, min_backward=Duration(nanoseconds=-1),
                          on_clock_change=False),
            post_callback=self._on_clock_jump,
        )  # fmt: skip
        self._thread = threading.Thread(target=self._tick_loop, name="tick", daemon=True)
        self._thread.start()
        self.get_logger().info(
            f"ticking on {s.lidar_topic} with {s.odometry_topic} and {s.objects_topic} "
            f"({s.detections_type})"
        )

    def _make_decoders(self) -> dict[str, Any]:
        # Every input arrives serialised and is decoded by rosbags' CDR decoders (cdr.py),
        # the cloud at once (so its deserialisation is measured), odometry and objects only
        # once a sweep is paired with them (raw.py).
        # An object list the adapter reads from its bytes skips the message objects.
        adapter = get_adapter(self._settings.detections_type)
        objects_type = adapter.message_class()
        decoders, kinds = {}, []
        for name, cls in (("lidar", PointCloud2), ("odometry", Odometry),
                          ("objects", objects_type)):  # fmt: skip
            direct = direct_decoder(adapter, cls) if name == "objects" else None
            decoders[name], kind = (direct, "adapter") if direct else decoder_for(cls)
            kinds.append(f"{name} {kind}")
        self.get_logger().info(f"decoders: {', '.join(kinds)}")
        return decoders

    def _create_io(self) -> None:
        s = self._settings
        objects_type = get_adapter(s.detections_type).message_class()
        self.create_subscription(PointCloud2, s.lidar_topic, self._on_lidar, qos.SENSOR, raw=True)
        self.create_subscription(Odometry, s.odometry_topic, self._on_odometry, qos.SENSOR_DEEP,
                                 raw=True)  # fmt: skip
        self.create_subscription(objects_type, s.objects_topic, self._on_objects,
                                 qos.SENSOR_DEEP, raw=True)  # fmt: skip
        if s.route_topic:
            self.create_subscription(Path, s.route_topic, self._on_route, qos.LATCHED)
        self._pub_objects = self.create_publisher(ObjectImportanceArray, "~/objects", qos.OUTPUT)
        self._pub_markers = self.create_publisher(MarkerArray, "~/markers", qos.OUTPUT)
        self._pub_plan = self.create_publisher(Path, "~/ego_plan", qos.OUTPUT)
        self._pub_diagnostics = self.create_publisher(DiagnosticArray, "/diagnostics", qos.OUTPUT)
        # Often enough for /diagnostics' period and to see an input go stale in a fifth
        # of its timeout.
        period = min(HOUSEKEEPING_PERIOD_S, s.diagnostics_period_s, s.stale_timeout_s / 5)
        self.create_timer(period, self._housekeeping, clock=self._steady)

    @staticmethod
    def _now_s() -> float:
        # The steady clock the housekeeping timer runs on (CLOCK_MONOTONIC, as rcl's),
        # without building an rclpy Time per call (several per message).
        return time.monotonic()

    def destroy_node(self) -> None:
        """Stop the tick thread (it finishes the tick it is in), then the node."""
        with self._lock:
            self._stopping = True
            self._lock.notify_all()
        self._thread.join(timeout=STOP_TIMEOUT_S)
        self._tick_gc.release()
        self._gc.remove()
        super().destroy_node()

    # -- events of the assembler (called with the lock held) -----------------------------

    def _on_event(self, kind: str, message: str) -> None:
        if kind == "reset":
            self.get_logger().warning(f"time jump: {message}")
        elif kind == "skip":
            self.get_logger().warning(f"not ticked: {message}", throttle_duration_sec=2.0)
        else:
            self.get_logger().warning(f"rejected {message}", throttle_duration_sec=2.0)

    def _on_clock_jump(self, jump: TimeJump) -> None:
        with self._lock:
            self._assembler.reset(f"clock jumped back {-jump.delta.nanoseconds / 1e9:.3f} s")
            self._last_sweep_ros_ns = None
            self._lock.notify_all()

    # -- input callbacks: store, wake the tick -------------------------------------------

    def _on_lidar(self, raw: bytes) -> None:
        started, reason = time.perf_counter(), ""
        try:
            msg = self._decoders["lidar"](raw)
        except MalformedMessageError as err:  # counted, never raised into the executor
            msg, reason = None, f"cannot deserialise: {err}"
        decode_ms = (time.perf_counter() - started) * 1e3
        ros_now = self.get_clock().now().nanoseconds
        with self._lock:
            now = self._now_s()
            if msg is None:
                self._stats["lidar"].arrived(now, None)
                self._stats["lidar"].reject(reason)
                return
            if self._assembler.add_sweep(msg, now, decode_ms):
                self._lidar.stamp(self._assembler.waiting[-1].stamp_ns)
                self._last_sweep_ros_ns = ros_now
                self._ticks.stale = ""
                self._lock.notify_all()

    def _on_stamped(self, name: str, raw: bytes) -> None:
        try:
            msg = RawMessage(raw, self._decoders[name])
        except ValueError as err:
            with self._lock:
                self._stats[name].arrived(self._now_s(), None)
                self._stats[name].reject(f"cannot deserialise: {err}")
            return
        with self._lock:
            if self._assembler.add(name, msg, self._now_s()):
                self._lock.notify_all()

    def _on_odometry(self, raw: bytes) -> None:
        self._on_stamped("odometry", raw)

    def _on_objects(self, raw: bytes) -> None:
        self._on_stamped("objects", raw)

    def _on_route(self, msg: Path) -> None:
        with self._lock:
            self._assembler.set_route(msg, self._now_s())

    # -- the tick thread -----------------------------------------------------------------

    def _next(self) -> tuple[Synced, Any] | None:
        """Block until a sweep is ready (None when stopping); with the lock held."""
        while not self._stopping:
            now = self._now_s()
            if self._assembler.has_work(now):
                synced = self._assembler.take_ready(now)
                if self._assembler.reset_reason:
                    self._estimator.reset()
                    self._assembler.reset_reason = ""
                if self._next_estimator is not None:
                    self._estimator, self._next_estimator = self._next_estimator, None
                if synced is not None:
                    return synced, self._settings
            deadline = self._assembler.deadline()
            wait = IDLE_WAIT_S if deadline is None else min(IDLE_WAIT_S, deadline - now)
            if not self._assembler.waiting:  # what the executor allocated meanwhile
                self._tick_gc.idle_sweep(self._stats["lidar"].silence(now))
            self._lock.wait(timeout=max(wait, 0.001))
        return None

    def _tick_loop(self) -> None:
        name_thread("tick")
        while True:
            with self._lock:
                job = self._next()
            if job is None:
                return
            self._gc.in_tick(job[0].sweep.stamp_ns)
            try:
                self._tick(*job)
            except Exception as err:  # a closing context, or a bug: never kill the thread
                if self._stopping:
                    return
                self.get_logger().error(f"tick failed: {type(err).__name__}: {err}")
            finally:
                self._gc.in_tick(None)
            # Published: the young collection, now rather than at whichever allocation of
            # the next tick crosses a threshold.
            self._tick_gc.between_ticks()

    @staticmethod
    def _decoded(synced: Synced) -> Synced:
        """The synced set with odometry and objects deserialised.

        :raises InvalidInputError: for bytes that do not deserialise.
        """
        try:
            return dataclasses.replace(
                synced, odometry=decoded(synced.odometry), objects=decoded(synced.objects)
            )
        except Exception as err:  # rclpy raises its own error types for malformed CDR
            raise InvalidInputError(f"cannot deserialise: {type(err).__name__}: {err}") from err

    def _tick(self, synced: Synced, settings: Any) -> None:
        stages = {"decode": synced.sweep.decode_ms}
        cpu_start, faults_start = time.thread_time(), thread_page_faults()
        clock = time.perf_counter()
        stages["wait"] = (self._now_s() - synced.sweep.arrival_s) * 1e3
        try:
            synced = self._decoded(synced)
            stages["decode"] += (time.perf_counter() - clock) * 1e3
            clock = time.perf_counter()
            prepared = assemble(synced, TickConfig.of(settings))
            stages["adapters"] = (time.perf_counter() - clock) * 1e3
            clock = time.perf_counter()
            result = self._estimator.step(prepared.tick)
            stages["estimator"] = (time.perf_counter() - clock) * 1e3
        except InvalidInputError as err:
            reason = str(err) if synced.problem else f"rejected input: {err}"
            self._fail(synced, reason)
            return
        except Exception as err:  # a bug in one tick must not stop the node
            self.get_logger().error(f"tick failed: {type(err).__name__}: {err}")
            self._fail(synced, f"estimator error: {type(err).__name__}: {err}")
            return
        clock = time.perf_counter()
        frame, objects = prepared.ego_frame, prepared.tick.objects
        # The result goes out as CDR bytes packed directly (importance_cdr.py): building the
        # rclpy message first cost about four times as much.
        outputs: list[tuple[Any, Any]] = [
            (self._pub_objects, object_importance_array_cdr(result, objects, frame))
        ]
        # Markers and the plan are for viewers: built only while someone listens (a marker
        # array of 64 objects costs about as much as the estimator).
        markers = settings.publish_markers and self._pub_markers.get_subscription_count() > 0
        if markers:
            outputs.append((self._pub_markers, marker_array_from_result(result, objects, frame)))
        if self._pub_plan.get_subscription_count() > 0:
            outputs.append((self._pub_plan, ego_plan_path(result, frame)))
        stages["outputs"] = (time.perf_counter() - clock) * 1e3
        clock = time.perf_counter()
        for publisher, msg in outputs:
            publisher.publish(msg)
        stages["publish"] = (time.perf_counter() - clock) * 1e3
        cpu_ms = (time.thread_time() - cpu_start) * 1e3
        faults = thread_page_faults() - faults_start
        now_ros = self.get_clock().now().nanoseconds
        with self._lock:
            self._markers_shown = self._markers_shown or markers
            self._frame = frame
            self._assembler.ticked()
            self._lidar.nonfinite_points += prepared.nonfinite_points
            t = self._ticks
            t.ok, t.last_problem = True, ""
            t.latency_ms.append((self._now_s() - synced.sweep.arrival_s) * 1e3)
            t.stamp_to_publish_ms.append((now_ros - synced.sweep.stamp_ns) / 1e6)
            for name, value in stages.items():
                t.stages_ms[name].append(value)
            t.cpu_ms.append(cpu_ms)
            t.page_faults.append(faults)
            t.notes = "; ".join((*prepared.notes, *result.diagnostics))[:500]

    def _fail(self, synced: Synced, reason: str) -> None:
        """Publish nothing misleading: clear the markers, say why on /diagnostics."""
        with self._lock:
            self._assembler.skip(synced.sweep, reason)
            self._ticks.problem(reason)
        self._clear_markers(synced.sweep.stamp_ns)
        self._publish_diagnostics()

    def _clear_markers(self, stamp_ns: int) -> None:
        if self._markers_shown and self._settings.publish_markers:
            self._pub_markers.publish(clear_markers(self._frame, stamp_ns))
        self._markers_shown = False

    # -- housekeeping (executor thread): stale LiDAR, /diagnostics -------------------------

    def _lidar_stale(self, now: float) -> str:
        """Why the LiDAR counts as stale now, or ``""``; with the lock held.

        Stale after one expected period plus the sync tolerance without a sweep, measured
        on the node's clock (sim time under ``use_sim_time``, so a slowed replay is not
        stale); before the first sweep, after ``stale_timeout`` of steady time."""
        s = self._settings
        if self._last_sweep_ros_ns is None:
            silence = self._stats["lidar"].silence(now)
            if self._stats["lidar"].received == 0 and silence > s.stale_timeout_s:
                return "no lidar message yet"
            return ""
        ros_now = self.get_clock().now().nanoseconds
        gap_ns = ros_now - self._last_sweep_ros_ns
        limit_ns = s.lidar_period_ns + s.sync_tolerance_ns
        if gap_ns > limit_ns:
            return f"lidar silent for {gap_ns / 1e9:.3f} s (stale, > {limit_ns / 1e9:.3f} s)"
        return ""

    def _housekeeping(self) -> None:
        now = self._now_s()
        if now - self._last_peer_check >= PEER_CHECK_PERIOD_S:
            self._last_peer_check = now
            problems = self._peers.check()
            with self._lock:
                self._peer_problems = problems
        with self._lock:
            stale = self._lidar_stale(now)
            newly_stale = bool(stale) and not self._ticks.stale
            self._ticks.stale = stale
            due = now - self._last_diagnostics >= self._settings.diagnostics_period_s
        if newly_stale:
            self.get_logger().warning(stale)
            self._clear_markers(self.get_clock().now().nanoseconds)
        if newly_stale or due:
            self._publish_diagnostics()

    def _publish_diagnostics(self) -> None:
        now = self._now_s()
        with self._lock:
            prefix = self.get_name()
            stale_s = self._settings.stale_timeout_s
            waiting = len(self._assembler.waiting)
            extra = {
                "lidar": lidar_values(
                    self._stats["lidar"], self._lidar, self._assembler.tally, waiting
                )
            }
            statuses = [
                input_status(s, now, stale_s, prefix, extra.get(name))
                for name, s in self._stats.items()
            ]
            peers = {"peer_mismatches": "; ".join(self._peer_problems) or "none"}
            statuses.append(tick_status(self._ticks, self._assembler.tally, prefix,
                                        {**self._gc.values(), **peers,
                                         "heap": self._heap.text}))  # fmt: skip
            self._last_diagnostics = now
        array = diagnostic_array(statuses)
        array.header.stamp = self.get_clock().now().to_msg()
        self._pub_diagnostics.publish(array)

    # -- parameters ------------------------------------------------------------------------

    def _on_set_parameters(self, parameters: list[Any]) -> SetParametersResult:
        values = dict(self._values)
        values.update({p.name: p.value for p in parameters if p.name in values})
        try:
            settings = node_settings(values)
            estimator = None
            if any(p.name.startswith(ESTIMATOR_PREFIX) for p in parameters):
                estimator = warmed_up(ImportanceEstimator(estimator_config(values)))
        except (ValueError, TypeError) as err:
            return SetParametersResult(successful=False, reason=str(err))
        with self._lock:
            self._values, self._settings = values, settings
            self._assembler.rules = AssemblyRules.of(settings)
            self._lidar.expected_period_ns = settings.lidar_period_ns
            if estimator is not None:
                self._next_estimator = estimator
        return SetParametersResult(successful=True)
