"""``AlertNode``: the estimator's objects in, one ``ImportanceAlert`` per tick out.

Wiring only; the logic is :class:`importance_node.consumers.alert_logic.AlertLogic`.
Subscribes to ``objects_topic`` (``/importance_estimator/objects``), publishes
``~/alert`` (``/importance_alert/alert``) once per new tick, STALE when the estimator
falls silent (checked every 50 ms on the steady clock, repeated every
``diagnostics_period``), and its status on ``/diagnostics``, with what became of every
message received (``objects.received == objects.shown + objects.rejected``, the last
rejection's reason: a duplicate or older stamp, or the error that broke its handling).
"""

from __future__ import annotations

import math
import threading
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from importance_msgs.msg import ImportanceAlert, ObjectImportanceArray
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.node import Node

from importance_node.consumers.accounting import InputCount
from importance_node.consumers.alert_logic import CHECK_PERIOD_S, Alert, AlertLogic, Level
from importance_node.consumers.parameters import ALERT_PARAMETERS, alert_settings
from importance_node.consumers.wire import tick_from_array
from importance_node.ros import qos
from importance_node.ros.diagnostics import status as diagnostic_status
from importance_node.ros.parameters import declare_specs
from msg_adapters.time import stamp_from_ns

F32_MAX = 3.4028234663852886e38


def _f32(value: float) -> float:
    """``value`` for a float32 field: beyond its range it is infinite (rclpy refuses it)."""
    return value if not abs(value) > F32_MAX else math.copysign(math.inf, value)


def alert_message(alert: Alert) -> ImportanceAlert:
    """The wire form of an :class:`Alert`."""
    msg = ImportanceAlert(level=int(alert.level), text=alert.text[:200])
    msg.header.stamp = stamp_from_ns(alert.stamp_ns)
    msg.header.frame_id = alert.frame_id
    obj = alert.object
    msg.time_to_conflict = msg.distance = msg.bearing = math.nan
    if obj is not None:
        msg.object_id, msg.object_class, msg.cause = obj.id, obj.object_class, obj.cause
        msg.time_to_conflict = _f32(obj.time_to_conflict)
        msg.distance, msg.bearing = _f32(obj.distance), obj.bearing
        msg.importance = obj.importance
    return msg


class AlertNode(Node):
    """The reference alert consumer (see the module docstring)."""

    def __init__(self, node_name: str = "importance_alert", **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        self._values = declare_specs(self, ALERT_PARAMETERS)
        self._settings = alert_settings(self._values)
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._lock = threading.Lock()
        self._logic = AlertLogic(self._settings.logic, self._now_s())
        self._counts = {"ticks": 0, "alerts": 0, "level_changes": 0, "stale_episodes": 0}
        self._input = InputCount("objects")
        self._last: Alert = self._logic.stale_alert()
        self._last_repeat = self._last_diagnostics = -math.inf
        topic = self._settings.objects_topic
        self.create_subscription(ObjectImportanceArray, topic, self._on_objects, qos.OUTPUT)
        self._pub = self.create_publisher(ImportanceAlert, "~/alert", qos.ALERT)
        self._pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", qos.OUTPUT)
        self.create_timer(CHECK_PERIOD_S, self._housekeeping, clock=self._steady)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.get_logger().info(f"alerting on {topic} -> {self._pub.topic_name}")

    def _now_s(self) -> float:
        return self._steady.now().nanoseconds * 1e-9

    def _on_objects(self, msg: ObjectImportanceArray) -> None:
        """One alert per new tick; any other message is rejected with the reason."""
        with self._lock:
            self._input.arrived()
            try:
                reason = self._tick(msg)
            except Exception as err:  # never lost, never fatal: counted with the error
                reason = f"error: {type(err).__name__}: {err}"
                self.get_logger().error(f"tick rejected: {reason}", throttle_duration_sec=10.0)
            if reason is None:
                self._input.show()
            else:
                self._input.reject(reason)

    def _tick(self, msg: ObjectImportanceArray) -> str | None:
        """Under the lock: the alert of ``msg``, or why it has none."""
        tick = tick_from_array(msg)
        reason = self._logic.refusal(tick.stamp_ns)
        if reason is not None:
            return reason
        alert = self._logic.update(tick, self._now_s())
        assert alert is not None  # refusal() said it is new
        self._counts["ticks"] += 1
        self._emit(alert)
        return None

    def _emit(self, alert: Alert) -> None:
        """Publish (under the lock) and keep the counters."""
        if alert.level != self._last.level:
            self._counts["level_changes"] += 1
        self._counts["alerts"] += 1
        self._last = alert
        self._pub.publish(alert_message(alert))

    def _housekeeping(self) -> None:
        now = self._now_s()
        period = self._settings.diagnostics_period_s
        with self._lock:
            alert = self._logic.check(now)
            if alert is not None:
                self._counts["stale_episodes"] += 1
                self.get_logger().warning(alert.text)
                self._emit(alert)
                self._last_repeat = now
                self._publish_diagnostics()
            elif self._last.level is Level.STALE and now - self._last_repeat >= period:
                self._emit(self._last)  # keep saying it: a late joiner must not see silence
                self._last_repeat = now
            if now - self._last_diagnostics >= period:
                self._publish_diagnostics()

    def _publish_diagnostics(self) -> None:
        """Under the lock."""
        self._last_diagnostics = self._now_s()
        stale = self._last.level is Level.STALE
        values = {"level": self._last.level.name, "object_id": self._last.object.id
                  if self._last.object else "", "active_objects": str(self._last.active),
                  "input": self._settings.objects_topic,
                  **{k: str(v) for k, v in self._counts.items()},
                  **self._input.values(), "balanced": str(self._input.balanced)}  # fmt: skip
        array = DiagnosticArray(status=[diagnostic_status(
            f"{self.get_name()}: alert",
            DiagnosticStatus.ERROR if stale else DiagnosticStatus.OK,
            ("estimator silent: " if stale else "alerting: ") + self._last.text,
            values, hardware_id="importance_alert",
        )])  # fmt: skip
        array.header.stamp = self.get_clock().now().to_msg()
        self._pub_diag.publish(array)

    def _on_set_parameters(self, parameters: list[Any]) -> SetParametersResult:
        values = dict(self._values)
        values.update({p.name: p.value for p in parameters if p.name in values})
        try:
            settings = alert_settings(values)
        except (ValueError, TypeError) as err:
            return SetParametersResult(successful=False, reason=str(err))
        with self._lock:
            self._values, self._settings = values, settings
            self._logic.config = settings.logic
        return SetParametersResult(successful=True)


DESCRIPTION = """\
Driver alerts from the importance estimator's output: one per tick, with hysteresis and a
time-to-conflict ladder (NONE / ADVISORY / CAUTION / WARNING), STALE when it falls silent.

input:  /importance_estimator/objects (importance_msgs/ObjectImportanceArray; objects_topic)
output: ~/alert = /importance_alert/alert (importance_msgs/ImportanceAlert), /diagnostics
"""
EPILOG = """\
ROS arguments go after --ros-args, e.g.
  alert --ros-args --params-file config/alert.yaml -p warning_ttc:=2.5
every parameter, its unit and default: config/alert.yaml (share/importance_node/config)
"""


def main(args: list[str] | None = None) -> int:
    """``ros2 run importance_node alert``; 2 when the parameters are invalid at start."""
    from importance_node.ros.main import run_node

    return run_node("alert", DESCRIPTION, EPILOG, AlertNode, args)


if __name__ == "__main__":
    import sys

    sys.exit(main())
