"""Player + node + probe over DDS, written once (live evaluation, ``bench --live``, tests).

A :class:`Session` starts child processes (the ``estimator`` node, ``importance play``,
``importance record``), each in its own process session with its output in
``<logs>/<name>.log``, and stops them in order with SIGINT, then SIGTERM, then SIGKILL (only
its own children, by pid). A :class:`Probe` is an rclpy node in this process, in a context
of its own, spinning in a thread: it sees the graph, the first arrival of every sweep, the
node's results and ``/diagnostics``, all on this process' monotonic clock.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from types import TracebackType
from typing import IO, Any

NODE_NAME = "importance_estimator"
RESULT_TOPIC = f"/{NODE_NAME}/objects"
LIDAR_TOPIC = "/carla/ego_vehicle/lidar"
READY_TIMEOUT_S = 60.0  # cold start of the node imports torch
STOP_TIMEOUT_S = 10.0
BIN = Path(sys.executable).parent


class SessionError(RuntimeError):
    """A DDS run that did not complete (process failed, not ready, result missing)."""


def tool_command(name: str, module: str) -> list[str]:
    """The console script next to this Python, else ``python -m module``."""
    exe = BIN / name
    return [str(exe)] if exe.exists() else [sys.executable, "-m", module]


def estimator_command(params_files: Sequence[Path] = (), ros_args: Sequence[str] = (),
                      node_name: str = NODE_NAME) -> list[str]:  # fmt: skip
    """``estimator --ros-args -r __node:=NAME --params-file ... ros_args``."""
    files = [a for f in params_files for a in ("--params-file", str(f))]
    return [*tool_command("estimator", "importance_node.ros.main"), "--ros-args",
            "-r", f"__node:={node_name}", *files, *ros_args]  # fmt: skip


# What the estimator subscribes to by default: a player feeding it waits for each.
NODE_INPUTS = (LIDAR_TOPIC, "/carla/ego_vehicle/odometry", "/carla/ego_vehicle/objects",
               "/clock")  # fmt: skip


def play_command(bag: Path, rate: float = 1.0, clock: bool = True,
                 topics: Sequence[str] = (), wait_for_subscribers: float = 10.0,
                 delay: float = 0.0,
                 wait_for_topics: Sequence[str] = ()) -> list[str]:  # fmt: skip
    """``importance play BAG --rate R [--clock] [--topics ...] ...``."""
    cmd = [*tool_command("importance", "importance_lab.cli"), "play", str(bag),
           "--rate", str(rate), "--wait-for-subscribers", str(wait_for_subscribers),
           "--delay", str(delay)]  # fmt: skip
    if wait_for_topics:
        cmd += ["--wait-for-topics", *wait_for_topics]
    if clock:
        cmd.append("--clock")
    if topics:
        cmd += ["--topics", *topics]
    return cmd


def record_command(out: Path, topics: Sequence[str]) -> list[str]:
    return [
        *tool_command("importance", "importance_lab.cli"),
        "record",
        str(out),
        "--topics",
        *topics,
    ]


def header_ns(msg: Any) -> int:
    stamp = msg.header.stamp
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


class Probe:
    """Watches the graph, the sweeps, the node's results and ``/diagnostics``."""

    def __init__(self, result_topic: str = RESULT_TOPIC, lidar_topic: str | None = LIDAR_TOPIC,
                 name: str = "importance_probe") -> None:  # fmt: skip
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from importance_msgs.msg import ObjectImportanceArray
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from sensor_msgs.msg import PointCloud2

        from importance_lab.dds import qos

        self._rclpy = rclpy
        self.context = Context()
        rclpy.init(context=self.context)
        self.node: Any = rclpy.create_node(name, context=self.context)
        self.result_topic = result_topic
        self._lock = threading.Lock()
        self.sweeps: dict[int, float] = {}
        self.results: dict[int, tuple[float, Any]] = {}
        # The writers' own times (DDS source timestamps, system clock [ns]) of each sweep
        # (the player's) and each result (the node's): sweep-to-publish without this
        # process' scheduling in it.
        self.sweeps_written: dict[int, int] = {}
        self.results_written: dict[int, int] = {}
        self.diagnostics: list[Any] = []
        sub = self.node.create_subscription
        # A callback of two parameters gets the message info too (rclpy's Subscription
        # checks the signature; its create_subscription annotation names only one).
        with_info: Any = self._on_result
        sub(ObjectImportanceArray, result_topic, with_info, qos.PROBE)
        sub(DiagnosticArray, "/diagnostics", self._on_diagnostics, qos.PROBE)
        if lidar_topic:
            with_info = self._on_sweep
            sub(PointCloud2, lidar_topic, with_info, qos.SENSOR, raw=True)
        self._executor = SingleThreadedExecutor(context=self.context)
        self._executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        try:
            self._executor.spin()
        except Exception:  # the context was shut down by close()
            return

    def _on_result(self, msg: Any, info: dict[str, int]) -> None:
        now = time.monotonic()
        stamp = header_ns(msg)
        with self._lock:
            self.results.setdefault(stamp, (now, msg))
            self.results_written.setdefault(stamp, int(info["source_timestamp"]))

    def _on_sweep(self, raw: bytes, info: dict[str, int]) -> None:
        # The stamp sits right after the 4-byte CDR header: no need to decode the cloud.
        now = time.monotonic()
        sec = int.from_bytes(raw[4:8], "little", signed=True)
        nanosec = int.from_bytes(raw[8:12], "little")
        stamp = sec * 1_000_000_000 + nanosec
        with self._lock:
            self.sweeps.setdefault(stamp, now)
            self.sweeps_written.setdefault(stamp, int(info["source_timestamp"]))

    def _on_diagnostics(self, msg: Any) -> None:
        with self._lock:
            self.diagnostics.append(msg)
            del self.diagnostics[:-200]

    def seen(self, stamp_ns: int) -> bool:
        with self._lock:
            return stamp_ns in self.results

    def reset(self) -> None:
        with self._lock:
            self.sweeps.clear()
            self.results.clear()
            self.sweeps_written.clear()
            self.results_written.clear()
            self.diagnostics.clear()

    def subscribers(self, topic: str) -> int:
        return int(self.node.count_subscribers(topic))

    def publishers(self, topic: str) -> int:
        return int(self.node.count_publishers(topic))

    def status_values(self, suffix: str) -> dict[str, str]:
        """Key-values of the newest ``/diagnostics`` status whose name ends with ``suffix``."""
        with self._lock:
            arrays = list(self.diagnostics)
        for array in reversed(arrays):
            for status in array.status:
                if status.name.endswith(suffix):
                    return {kv.key: kv.value for kv in status.values}
        return {}

    def close(self) -> None:
        self._executor.shutdown()
        self.node.destroy_node()
        self._rclpy.shutdown(context=self.context)
        self._thread.join(timeout=5.0)


class Session:
    """Child processes of one DDS run (see the module docstring); a context manager."""

    def __init__(self, logs: Path, env: dict[str, str] | None = None) -> None:
        from importance_node.package_files import use_dds_profile

        self.logs = Path(logs)
        self.logs.mkdir(parents=True, exist_ok=True)
        use_dds_profile()  # the player's participant too must carry 1 MB samples
        self.env = env
        self.procs: dict[str, subprocess.Popen[bytes]] = {}
        self._handles: list[IO[bytes]] = []

    def __enter__(self) -> Session:
        return self

    def __exit__(self, kind: type[BaseException] | None, value: BaseException | None,
                 trace: TracebackType | None) -> None:  # fmt: skip
        self.close()

    def start(self, name: str, cmd: Sequence[str]) -> subprocess.Popen[bytes]:
        handle = (self.logs / f"{name}.log").open("wb")
        self._handles.append(handle)
        # own session: a Ctrl-C at the terminal reaches us, and we stop children in order
        proc = subprocess.Popen(list(cmd), stdout=handle, stderr=subprocess.STDOUT,
                                start_new_session=True, env=self.env)  # fmt: skip
        self.procs[name] = proc
        return proc

    def log(self, name: str) -> str:
        path = self.logs / f"{name}.log"
        return path.read_text(errors="replace") if path.exists() else ""

    def wait(self, condition: Callable[[], bool], timeout: float, what: str,
             may_exit: Sequence[str] = ()) -> None:  # fmt: skip
        """Poll ``condition`` until true; a child exiting is an error, except players
        (``player*``, ``<scene>.player*``, which end by design) and ``may_exit``."""
        deadline = time.monotonic() + timeout
        while not condition():
            for name, proc in self.procs.items():
                player = name.rsplit(".", 1)[-1].startswith("player")
                if proc.poll() is not None and not player and name not in may_exit:
                    raise SessionError(f"{name} exited with {proc.returncode} while {what}")
            if time.monotonic() > deadline:
                raise SessionError(f"timed out after {timeout:.0f} s {what}")
            time.sleep(0.05)

    def play(self, cmd: Sequence[str], timeout: float = 3600.0, name: str = "player") -> None:
        """Run the player to its end; raises when it fails."""
        proc = self.start(name, cmd)
        self.wait(lambda: proc.poll() is not None, timeout, "playing")
        if proc.returncode != 0:
            raise SessionError(f"{name} exited with {proc.returncode}: {self.log(name)[-2000:]}")

    def stop(self, name: str, timeout: float = STOP_TIMEOUT_S) -> int:
        """SIGINT, then SIGTERM, then SIGKILL, waiting ``timeout`` each; the exit code."""
        proc = self.procs[name]
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            if proc.poll() is not None:
                break
            proc.send_signal(sig)
            try:
                proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                continue
        code = proc.wait(timeout=timeout)
        return int(code)

    def close(self) -> dict[str, int]:
        """Stop every child still running, players first; exit codes by name."""

        def rank(name: str) -> int:  # names may carry a prefix: "<scene>.player"
            role = name.rsplit(".", 1)[-1]
            return 0 if role.startswith("player") else 1 if role == "node" else 2

        order = sorted(self.procs, key=rank)
        codes = {name: self.stop(name) for name in order}
        for handle in self._handles:
            handle.close()
        self._handles.clear()
        return codes
