"""``HudNode``: the estimator's output (and the alert) pushed to a browser page.

Wiring only: subscriptions to ``objects_topic``, ``ego_plan_topic`` and ``alert_topic``;
each message becomes a JSON message (:mod:`importance_node.consumers.hud_frames`) pushed
by :class:`importance_node.consumers.hud_server.HudServer` to every open page. A 50 ms
check in the server's loop thread tells the pages when the estimator fell silent for
``stale_timeout`` (the page also times out by itself), and ``/diagnostics`` says where
the page is served and what became of every message received: shown, or rejected with
the reason (``received == shown + rejected`` per input); a message that breaks its
handling is rejected with the error, the node goes on.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from importance_msgs.msg import ImportanceAlert, ObjectImportanceArray
from nav_msgs.msg import Path
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.node import Node

from importance_node.consumers.accounting import InputCount, newer
from importance_node.consumers.hud_frames import alert_entry, encode, plan_points, tick_message
from importance_node.consumers.hud_server import HudServer
from importance_node.consumers.parameters import HUD_PARAMETERS, hud_settings
from importance_node.consumers.wire import stamp_ns
from importance_node.ros import qos
from importance_node.ros.diagnostics import status as diagnostic_status
from importance_node.ros.parameters import declare_specs

CHECK_PERIOD_S = 0.05
DIAGNOSTICS_PERIOD_S = 1.0
INPUTS = ("objects", "ego_plan", "alert")


class HudNode(Node):
    """The reference driver display (see the module docstring)."""

    def __init__(self, node_name: str = "importance_hud", **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        self._values = declare_specs(self, HUD_PARAMETERS)
        self._settings = s = hud_settings(self._values)
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._lock = threading.Lock()
        self._seq = 0
        self._plan: Path | None = None
        self._alert: dict[str, Any] | None = None
        self._last_tick_s: float | None = None
        self._last_stamp_ns: int | None = None
        self._stale = True
        self._last_diagnostics = 0.0
        self._counts = {name: InputCount(name) for name in INPUTS}
        self._objects = {"objects_received": 0, "objects_unplaced": 0}
        self._server = HudServer(s.host, s.port, self._greeting, s.allowed_hosts, s.token)
        self.create_subscription(ObjectImportanceArray, s.objects_topic, self._on_objects,
                                 qos.OUTPUT)  # fmt: skip
        self.create_subscription(Path, s.ego_plan_topic, self._on_plan, qos.OUTPUT)
        self.create_subscription(ImportanceAlert, s.alert_topic, self._on_alert, qos.ALERT)
        self._pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", qos.OUTPUT)
        # In the server's loop, not the executor: an executor wake-up costs ~0.8 ms of Python
        # (1.6 % CPU at 20 Hz, measured idle), and the tick's callback would wait behind it.
        self._server.every(CHECK_PERIOD_S, self._housekeeping)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        # The one line a user needs: where to point the browser.
        urls = self._server.access.urls() if s.token else [self._server.url]
        self.get_logger().info(f"HUD at {', '.join(urls)} (objects from {s.objects_topic})")

    @property
    def url(self) -> str:
        return self._server.url

    def _now_s(self) -> float:
        return self._steady.now().nanoseconds * 1e-9

    def _greeting(self) -> list[str]:
        with self._lock:
            s = self._settings
            hello = {"type": "hello", "stale_timeout": s.stale_timeout_s,
                     "view_range": s.view_range_m, "max_labels": s.max_labels}  # fmt: skip
            stale = self._stale
        return [encode(hello)] + ([encode({"type": "stale"})] if stale else [])

    def _on_objects(self, msg: ObjectImportanceArray) -> None:
        self._account("objects", self._show_tick, msg)

    def _on_plan(self, msg: Path) -> None:
        self._account("ego_plan", self._show_plan, msg)

    def _on_alert(self, msg: ImportanceAlert) -> None:
        self._account("alert", self._show_alert, msg)

    def _account(self, name: str, show: Callable[[Any], str | None], msg: Any) -> None:
        """``show(msg)``, counted as shown or (with its reason or error) rejected."""
        count = self._counts[name]
        with self._lock:
            count.arrived()
        try:
            reason = show(msg)
        except Exception as err:  # never lost, never fatal: counted with the error
            reason = f"error: {type(err).__name__}: {err}"
            self.get_logger().error(f"{name} message rejected: {reason}",
                                    throttle_duration_sec=10.0)  # fmt: skip
        with self._lock:
            if reason is None:
                count.show()
            else:
                count.reject(reason)

    def _show_tick(self, msg: ObjectImportanceArray) -> str | None:
        received_ms = time.time() * 1e3
        stamp = stamp_ns(msg.header)
        with self._lock:
            # After "no data" any stamp starts afresh (a bag played again goes back).
            reason = None if self._stale else newer(stamp, self._last_stamp_ns)
            if reason is not None:
                return reason
            message = tick_message(msg, self._plan, self._alert, self._seq + 1, received_ms,
                                   self._settings.max_labels)  # fmt: skip
            text = encode(message)  # here, so that a failure is counted, not lost in the loop
            self._seq += 1
            self._last_tick_s, self._stale = self._now_s(), False
            self._last_stamp_ns = stamp
            self._objects["objects_received"] += len(message["objects"])
            self._objects["objects_unplaced"] += message["unplaced"]
        self._server.send_stamped(text)  # stamped sent_ms in the server's loop
        return None

    def _show_plan(self, msg: Path) -> str | None:
        stamp = stamp_ns(msg.header)
        with self._lock:
            last = self._last_stamp_ns
            if not self._stale and last is not None and stamp < last:
                return f"out of date: stamp {(last - stamp) / 1e6:.1f} ms before the last tick's"
            self._plan = msg
        if stamp == last:  # the tick already went out with the previous plan: update it
            self._server.send(encode({"type": "plan", "plan": plan_points(msg)}))
        return None

    def _show_alert(self, msg: ImportanceAlert) -> str | None:
        try:
            entry = alert_entry(msg)
        except ValueError as err:  # a level this page cannot show
            return str(err)
        text = encode({"type": "alert", "alert": entry})
        with self._lock:
            self._alert = entry
        self._server.send(text)
        return None

    def _housekeeping(self) -> None:
        now = self._now_s()
        with self._lock:
            since = self._last_tick_s
            newly_stale = (not self._stale and since is not None
                           and now - since > self._settings.stale_timeout_s)  # fmt: skip
            if newly_stale:
                self._stale = True
            due = now - self._last_diagnostics >= DIAGNOSTICS_PERIOD_S
        if newly_stale:
            self._server.send(encode({"type": "stale"}))
        if due:
            self._publish_diagnostics(now)

    def _publish_diagnostics(self, now: float) -> None:
        """In the server's loop thread (which also keeps the refusal counts)."""
        server = self._server
        with self._lock:
            self._last_diagnostics = now
            stale, ticks = self._stale, self._seq
            counts = self._counts.values()
            counted = {k: v for c in counts for k, v in c.values().items()}
            balanced = all(c.balanced for c in counts)
            rejected = sum(c.rejected for c in counts)
            objects = dict(self._objects)
        values = {"url": server.address, "pages_connected": str(server.clients),
                  "ticks": str(ticks), "objects_topic": self._settings.objects_topic,
                  "balanced": str(balanced), **counted,
                  **{k: str(v) for k, v in objects.items()},
                  "refused_requests": str(server.refused),
                  "last_refusal": server.last_refusal}  # fmt: skip
        array = DiagnosticArray(status=[diagnostic_status(
            f"{self.get_name()}: hud",
            DiagnosticStatus.WARN if stale else DiagnosticStatus.OK,
            f"{'no data' if stale else 'live'}; page at {server.address}"
            + (f"; {rejected} messages rejected" if rejected else ""),
            values, hardware_id="importance_hud",
        )])  # fmt: skip
        if not self.context.ok():
            return  # stopping: rclpy's signal handler shut the context down before us
        array.header.stamp = self.get_clock().now().to_msg()
        try:
            self._pub_diag.publish(array)
        except Exception:
            if self.context.ok():
                raise  # else: the context went down between the check and the publish

    def _on_set_parameters(self, parameters: list[Any]) -> SetParametersResult:
        values = dict(self._values)
        values.update({p.name: p.value for p in parameters if p.name in values})
        try:
            settings = hud_settings(values)
        except (ValueError, TypeError) as err:
            return SetParametersResult(successful=False, reason=str(err))
        with self._lock:
            self._values, self._settings = values, settings
        # Open pages take the new display settings.
        self._server.send(encode({"type": "hello", "stale_timeout": settings.stale_timeout_s,
                                  "view_range": settings.view_range_m,
                                  "max_labels": settings.max_labels}))  # fmt: skip
        return SetParametersResult(successful=True)

    def destroy_node(self) -> None:
        self._server.close()
        super().destroy_node()


DESCRIPTION = """\
Driver HUD in the browser: serves one page on host:port (default http://127.0.0.1:8765/)
and pushes every estimator tick to it over a WebSocket (/ws).

inputs: /importance_estimator/objects (importance_msgs/ObjectImportanceArray),
        /importance_estimator/ego_plan (nav_msgs/Path),
        /importance_alert/alert (importance_msgs/ImportanceAlert)
output: the page; /diagnostics
"""
EPILOG = """\
ROS arguments go after --ros-args, e.g.
  hud --ros-args --params-file config/hud.yaml -p port:=8080
every parameter, its unit and default: config/hud.yaml (share/importance_node/config)
"""


def main(args: list[str] | None = None) -> int:
    """``ros2 run importance_node hud``; 2 when the parameters are invalid at start."""
    from importance_node.ros.main import run_node

    return run_node("hud", DESCRIPTION, EPILOG, HudNode, args)


if __name__ == "__main__":
    import sys

    sys.exit(main())
