"""``EstimatorNode``: subscribe, keep the latest inputs, tick once per LiDAR sweep, publish.

Wiring only. Callbacks adapt the stamp and store the message (:mod:`.inputs`); the tick runs
in its own mutually exclusive callback group (woken by a guard condition), so input
callbacks keep draining under a ``MultiThreadedExecutor`` while the estimator works:

1. take the pending sweep with the odometry/objects nearest to its stamp;
2. turn them into a ``TickInput`` (:func:`msg_adapters.tick.prepare_tick`);
3. run ``ImportanceEstimator.step``;
4. publish ``~/objects``, ``~/markers``, ``~/ego_plan``.

When a sweep cannot be ticked (stale or missing input, malformed message, unknown frame)
nothing is published except a marker DELETEALL, and ``/diagnostics`` says why.
"""

from __future__ import annotations

import math
import threading
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from importance_msgs.msg import ObjectImportanceArray
from nav_msgs.msg import Odometry, Path
from rcl_interfaces.msg import SetParametersResult
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.node import Node
from sensor_msgs.msg import PointCloud2
from visualization_msgs.msg import MarkerArray

from importance_node.core.types import (
    ImportanceResult,
    InvalidInputError,
)
from importance_node.estimator import ImportanceEstimator
from importance_node.parameters import ESTIMATOR_PREFIX, estimator_config, node_settings
from importance_node.ros import qos
from importance_node.ros.diagnostics import (
    InputStats,
    TickStats,
    diagnostic_array,
    input_status,
    tick_status,
)
from importance_node.ros.inputs import InputCache, Synced
from importance_node.ros.parameters import declare_all
from importance_node.ros.warmup import warmed_up
from msg_adapters.detections import get_adapter
from msg_adapters.importance import (
    clear_markers,
    ego_plan_path,
    marker_array_from_result,
    object_importance_array_from_result,
)
from msg_adapters.tick import PreparedTick, prepare_tick
from msg_adapters.time import header_ns

HOUSEKEEPING_PERIOD_S = 0.05


class EstimatorNode(Node):
    """The live object-importance node (see the module docstring)."""

    def __init__(self, node_name: str = "importance_estimator", **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        self._values = declare_all(self)
        self._settings = node_settings(self._values)
        self._estimator = warmed_up(ImportanceEstimator(estimator_config(self._values)))
        self._next_estimator: ImportanceEstimator | None = None
        self._lock = threading.Lock()
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        s = self._settings
        self._stats = {
            "lidar": InputStats("lidar", s.lidar_topic),
            "odometry": InputStats("odometry", s.odometry_topic),
            "objects": InputStats("objects", s.objects_topic, required=s.require_objects),
            "route": InputStats("route", s.route_topic or "(none)", required=False, latched=True),
        }
        self._ticks = TickStats()
        self._cache = InputCache(s, self._stats)
        self._frame = s.tick.ego_frame or "ego_vehicle"
        self._markers_shown = False
        self._silence_reported = False
        self._last_diagnostics = 0.0
        self._create_io()
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.get_logger().info(
            f"ticking on {s.lidar_topic} with {s.odometry_topic} and {s.objects_topic} "
            f"({s.detections_type})"
        )

    def _create_io(self) -> None:
        s = self._settings
        inputs, tick = MutuallyExclusiveCallbackGroup(), MutuallyExclusiveCallbackGroup()
        objects_type = get_adapter(s.detections_type).message_class()
        subscriptions: list[tuple[Any, str, Any, Any]] = [
            (PointCloud2, s.lidar_topic, self._on_lidar, qos.SENSOR),
            (Odometry, s.odometry_topic, self._on_odometry, qos.SENSOR_DEEP),
            (objects_type, s.objects_topic, self._on_objects, qos.SENSOR_DEEP),
        ]
        if s.route_topic:
            subscriptions.append((Path, s.route_topic, self._on_route, qos.LATCHED))
        for msg_type, topic, callback, profile in subscriptions:
            self.create_subscription(msg_type, topic, callback, profile, callback_group=inputs)
        self._pub_objects = self.create_publisher(ObjectImportanceArray, "~/objects", qos.OUTPUT)
        self._pub_markers = self.create_publisher(MarkerArray, "~/markers", qos.OUTPUT)
        self._pub_plan = self.create_publisher(Path, "~/ego_plan", qos.OUTPUT)
        self._pub_diagnostics = self.create_publisher(DiagnosticArray, "/diagnostics", qos.OUTPUT)
        self._wake = self.create_guard_condition(self._tick, callback_group=tick)
        self.create_timer(
            HOUSEKEEPING_PERIOD_S, self._housekeeping, callback_group=tick, clock=self._steady
        )

    def _now_s(self) -> float:
        return self._steady.now().nanoseconds * 1e-9

    # -- input callbacks: stamp, store, wake the tick ------------------------------------

    def _stamp(self, name: str, msg: Any) -> int | None:
        try:
            return header_ns(msg)
        except ValueError as err:
            with self._lock:
                self._stats[name].reject(str(err))
            return None

    def _on_lidar(self, msg: PointCloud2) -> None:
        stamp = self._stamp("lidar", msg)
        if stamp is None:
            return
        with self._lock:
            self._silence_reported = False
            wake = self._cache.add_cloud(msg, stamp, self._now_s())
        if wake:
            self._wake.trigger()

    def _on_stamped(self, name: str, msg: Any) -> None:
        stamp = self._stamp(name, msg)
        if stamp is None:
            return
        with self._lock:
            wake = self._cache.add_stamped(name, msg, stamp, self._now_s())
        if wake:
            self._wake.trigger()

    def _on_odometry(self, msg: Odometry) -> None:
        self._on_stamped("odometry", msg)

    def _on_objects(self, msg: Any) -> None:
        self._on_stamped("objects", msg)

    def _on_route(self, msg: Path) -> None:
        with self._lock:
            self._cache.set_route(msg, self._now_s())

    # -- the tick ------------------------------------------------------------------------

    def _tick(self) -> None:
        # Superseded sweeps and the newest one may all be ready: tick them in order.
        for _ in range(self._settings.sync_queue):
            self._tick_once()
            with self._lock:
                if not self._cache.has_work(self._now_s()):
                    return

    def _tick_once(self) -> None:
        with self._lock:
            synced = self._cache.take_ready(self._now_s())
            if self._cache.reset_reason:
                self._estimator.reset()
                self._ticks.last_reset = self._cache.reset_reason
                self._cache.reset_reason = ""
            if self._next_estimator is not None:
                self._estimator, self._next_estimator = self._next_estimator, None
            settings = self._settings
        if synced is None:
            return
        if synced.problem:
            self._fail(synced.problem, synced.sweep.stamp_ns)
            return
        try:
            prepared = prepare_tick(
                synced.sweep.msg, synced.objects, synced.odometry, synced.route, settings.tick
            )
            started = time.perf_counter()
            result = self._estimator.step(prepared.tick)
            compute_ms = (time.perf_counter() - started) * 1e3
        except InvalidInputError as err:
            self._fail(f"rejected input: {err}", synced.sweep.stamp_ns)
            return
        except Exception as err:  # a bug in one tick must not stop the node
            self.get_logger().error(f"tick failed: {type(err).__name__}: {err}")
            self._fail(f"estimator error: {type(err).__name__}: {err}", synced.sweep.stamp_ns)
            return
        self._publish(result, prepared, synced, compute_ms)

    def _publish(
        self, result: ImportanceResult, prepared: PreparedTick, synced: Synced, compute_ms: float
    ) -> None:
        frame, objects = prepared.ego_frame, prepared.tick.objects
        self._pub_objects.publish(object_importance_array_from_result(result, objects, frame))
        if self._settings.publish_markers:
            self._pub_markers.publish(marker_array_from_result(result, objects, frame))
            self._markers_shown = True
        self._pub_plan.publish(ego_plan_path(result, frame))
        now_ros = self.get_clock().now().nanoseconds
        with self._lock:
            self._frame = frame
            t = self._ticks
            t.ticks += 1
            t.ok, t.last_problem = True, ""
            t.latency_ms.append((self._now_s() - synced.sweep.arrival_s) * 1e3)
            t.stamp_to_publish_ms.append((now_ros - synced.sweep.stamp_ns) / 1e6)
            t.compute_ms.append(compute_ms)
            t.notes = "; ".join((*prepared.notes, *result.diagnostics))[:500]

    def _fail(self, reason: str, stamp_ns: int) -> None:
        """Publish nothing misleading: clear the markers, say why on /diagnostics."""
        self.get_logger().warning(
            f"sweep {stamp_ns} not ticked: {reason}", throttle_duration_sec=2.0
        )
        with self._lock:
            self._ticks.problem(reason)
        self._clear_markers(stamp_ns)
        self._publish_diagnostics()

    def _clear_markers(self, stamp_ns: int) -> None:
        if self._markers_shown and self._settings.publish_markers:
            self._pub_markers.publish(clear_markers(self._frame, stamp_ns))
        self._markers_shown = False

    # -- housekeeping: waiting sweeps, silent inputs, /diagnostics --------------------------

    def _housekeeping(self) -> None:
        now = self._now_s()
        with self._lock:
            # Also catches a wake-up lost while the tick group was busy.
            work = self._cache.has_work(now)
            lidar_silence = self._stats["lidar"].silence(now)
            stale_s = self._settings.stale_timeout_s
        if work:
            self._tick()
        if lidar_silence > stale_s and not self._silence_reported:
            self._silence_reported = True
            what = (
                "no lidar message yet"
                if math.isinf(lidar_silence)
                else (f"lidar silent for {lidar_silence:.1f} s (stale)")
            )
            with self._lock:
                self._ticks.problem(what, sweep=False)
            self._clear_markers(self.get_clock().now().nanoseconds)
        if now - self._last_diagnostics >= self._settings.diagnostics_period_s:
            self._publish_diagnostics()

    def _publish_diagnostics(self) -> None:
        now = self._now_s()
        with self._lock:
            prefix = self.get_name()
            stale_s = self._settings.stale_timeout_s
            statuses = [input_status(s, now, stale_s, prefix) for s in self._stats.values()]
            statuses.append(tick_status(self._ticks, prefix))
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
            self._cache.settings = settings
            if estimator is not None:
                self._next_estimator = estimator
        return SetParametersResult(successful=True)
