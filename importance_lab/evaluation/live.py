"""One scene through the running node over DDS: player, node and recorder as processes.

For each bag: start ``importance record`` on the node's result topic and the ``estimator``
node (``importance_node.ros.main`` with the given ``--params-file`` list), wait until the
node subscribes to the LiDAR topic and the recorder to the node's results (seen from a
small rclpy monitor in this process), play the bag with ``importance play``, wait until
the result stamped with the scene's last annotation frame has been published, then stop
recorder and node with SIGINT. Each child's output goes to ``logs/<scene>.<role>.log``.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from importance_lab.evaluation.replay import ReplaySettings

NODE_NAME = "importance_estimator"
RESULT_TOPIC = f"/{NODE_NAME}/objects"
READY_TIMEOUT_S = 60.0  # cold start of the node imports torch
STOP_TIMEOUT_S = 10.0


class LiveRunError(RuntimeError):
    """A DDS run that did not complete (process failed, not ready, result missing)."""


@dataclass(frozen=True)
class LiveScene:
    """Outcome of one scene's DDS run."""

    scene: str
    recording: Path
    results_seen: int
    seconds: float


class Monitor:
    """An rclpy node in this process that watches the graph and the node's results."""

    def __init__(self, result_topic: str = RESULT_TOPIC, other_subscribers: int = 0) -> None:
        """:param other_subscribers: subscribers of the results besides this monitor and
        the recorder (e.g. the alert and hud nodes), so readiness still waits for the
        recorder."""
        import rclpy
        from importance_msgs.msg import ObjectImportanceArray
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor

        from importance_lab.dds import qos

        self._rclpy = rclpy
        self.context = Context()
        rclpy.init(context=self.context)
        self.node: Any = rclpy.create_node("importance_demo_monitor", context=self.context)
        self.stamps: set[int] = set()
        self._lock = threading.Lock()
        self.node.create_subscription(ObjectImportanceArray, result_topic, self._on_result,
                                      qos.PROBE)  # fmt: skip
        self.result_topic = result_topic
        self.other_subscribers = other_subscribers
        self._executor = SingleThreadedExecutor(context=self.context)
        self._executor.add_node(self.node)
        self._thread = threading.Thread(target=self._executor.spin, daemon=True)
        self._thread.start()

    def _on_result(self, msg: object) -> None:
        stamp = msg.header.stamp  # type: ignore[attr-defined]
        with self._lock:
            self.stamps.add(int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec))

    def seen(self, stamp_ns: int) -> bool:
        with self._lock:
            return stamp_ns in self.stamps

    def reset(self) -> None:
        with self._lock:
            self.stamps.clear()

    def ready(self, lidar_topic: str) -> bool:
        """The node listens to the LiDAR and the recorder (besides us) to the results."""
        node_ready = self.node.count_subscribers(lidar_topic) >= 1
        expected = 2 + self.other_subscribers
        return bool(node_ready and self.node.count_subscribers(self.result_topic) >= expected)

    def close(self) -> None:
        self._executor.shutdown()
        self.node.destroy_node()
        self._rclpy.shutdown(context=self.context)


def _start(cmd: list[str], log: Path) -> tuple[subprocess.Popen[bytes], IO[bytes]]:
    handle = log.open("wb")
    # own session: a Ctrl-C at the terminal reaches us, and we stop children in order
    return subprocess.Popen(cmd, stdout=handle, stderr=subprocess.STDOUT,
                            start_new_session=True), handle  # fmt: skip


def _stop(proc: subprocess.Popen[bytes], name: str) -> None:
    """SIGINT (clean bag close), then SIGTERM, then SIGKILL; only this child's pid."""
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
        if proc.poll() is not None:
            return
        proc.send_signal(sig)
        try:
            proc.wait(timeout=STOP_TIMEOUT_S)
            return
        except subprocess.TimeoutExpired:
            continue
    raise LiveRunError(f"{name} (pid {proc.pid}) did not stop")


def _wait(condition: Callable[[], bool], timeout: float, procs: dict[str, subprocess.Popen[bytes]],
          what: str) -> None:  # fmt: skip
    deadline = time.monotonic() + timeout
    while not condition():
        for name, proc in procs.items():
            if proc.poll() is not None and name != "player":
                raise LiveRunError(f"{name} exited with {proc.returncode} while {what}")
        if time.monotonic() > deadline:
            raise LiveRunError(f"timed out after {timeout:.0f} s {what}")
        time.sleep(0.05)


def run_scene(
    bag: Path, last_stamp_ns: int, out: Path, params_files: list[Path], monitor: Monitor,
    settings: ReplaySettings, rate: float = 1.0,
) -> LiveScene:  # fmt: skip
    """Play one bag through the node and record what it publishes (see module doc).

    :raises LiveRunError: a child failed, the graph never got ready, or no result came for
        ``last_stamp_ns``.
    """
    start = time.perf_counter()
    recording, logs = out / "recordings" / bag.name, out / "logs"
    logs.mkdir(parents=True, exist_ok=True)
    recording.parent.mkdir(parents=True, exist_ok=True)
    py = [sys.executable, "-m"]
    ros_args = [a for f in params_files for a in ("--params-file", str(f))]
    topics = [t for t in (settings.lidar_topic, settings.odometry_topic, settings.objects_topic,
                          settings.route_topic) if t]  # fmt: skip
    procs: dict[str, subprocess.Popen[bytes]] = {}
    handles: list[IO[bytes]] = []
    monitor.reset()
    try:
        for name, cmd in (
            ("recorder", [*py, "importance_lab.cli", "record", str(recording), "--topics",
                          monitor.result_topic]),
            ("node", [*py, "importance_node.ros.main", "--ros-args", "-r",
                      f"__node:={NODE_NAME}", *ros_args]),
        ):  # fmt: skip
            procs[name], handle = _start(cmd, logs / f"{bag.name}.{name}.log")
            handles.append(handle)
        _wait(lambda: monitor.ready(settings.lidar_topic), READY_TIMEOUT_S, procs,
              "waiting for the node and the recorder to subscribe")  # fmt: skip
        play = [*py, "importance_lab.cli", "play", str(bag), "--rate", str(rate), "--topics",
                *topics, "--wait-for-subscribers", "10"]  # fmt: skip
        procs["player"], handle = _start(play, logs / f"{bag.name}.player.log")
        handles.append(handle)
        _wait(lambda: procs["player"].poll() is not None, 3600.0, procs, "playing")
        if procs["player"].returncode != 0:
            raise LiveRunError(f"player exited with {procs['player'].returncode}")
        what = f"waiting for the node's result at the annotation stamp {last_stamp_ns}"
        _wait(lambda: monitor.seen(last_stamp_ns), 30.0, procs, what)
        time.sleep(0.3)  # the recorder got the same sample; let it write it
    finally:
        for name in ("player", "node", "recorder"):
            if name in procs:
                _stop(procs[name], name)
        for handle in handles:
            handle.close()
    if procs["recorder"].returncode not in (0, -signal.SIGINT):
        raise LiveRunError(f"recorder exited with {procs['recorder'].returncode}")
    return LiveScene(bag.name, recording, len(monitor.stamps), time.perf_counter() - start)


def ros_environment(log_dir: Path) -> None:
    """A private DDS domain on this host for the demo's processes (unless one is set)."""
    if "ROS_DOMAIN_ID" not in os.environ:
        # 1..101: clear of the default 0, so a demo never hears other runs on this host
        os.environ["ROS_DOMAIN_ID"] = str(random.SystemRandom().randint(1, 101))
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("ROS_LOG_DIR", str(log_dir))
