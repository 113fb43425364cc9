"""Start the consumers (alert, hud) and the estimator as processes, as a user would.

Used by the browser tests, ``importance hud-bench`` and ``make demo``. Each child logs to
its own file and runs in its own session (see :mod:`importance_lab.evaluation.live`).
"""

from __future__ import annotations

import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path
from typing import IO

from importance_lab.evaluation.live import LiveRunError, _start, _stop

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
CONFIG = ROOT / "config"
READY_TIMEOUT_S = 30.0


class Stack:
    """Named child processes with their logs; :meth:`close` stops them in reverse order."""

    def __init__(self, logs: Path) -> None:
        self.logs = logs
        logs.mkdir(parents=True, exist_ok=True)
        self.procs: dict[str, subprocess.Popen[bytes]] = {}
        self._handles: list[IO[bytes]] = []

    def start(self, name: str, module: str, args: list[str]) -> subprocess.Popen[bytes]:
        """Run the console script ``name`` of this environment (what ``make env`` installs:
        ``estimator``, ``alert``, ``hud``), else ``python -m module``."""
        exe = BIN / name
        cmd = [str(exe)] if exe.is_file() else [sys.executable, "-m", module]
        proc, handle = _start([*cmd, *args], self.logs / f"{name}.log")
        self.procs[name] = proc
        self._handles.append(handle)
        return proc

    def stop(self, name: str) -> None:
        proc = self.procs.pop(name, None)
        if proc is not None:
            _stop(proc, name)

    def log(self, name: str) -> str:
        path = self.logs / f"{name}.log"
        return path.read_text(errors="replace") if path.exists() else ""

    def close(self) -> None:
        for name in reversed(list(self.procs)):
            self.stop(name)
        for handle in self._handles:
            handle.close()


def free_port(host: str = "127.0.0.1") -> int:
    with socket.socket() as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


def ros_params(files: list[Path], overrides: dict[str, object]) -> list[str]:
    args = ["--ros-args"]
    for f in files:
        args += ["--params-file", str(f)]
    for key, value in overrides.items():
        args += ["-p", f"{key}:={value}"]
    return args


def start_estimator(stack: Stack, params: list[Path] | None = None) -> None:
    files = params if params is not None else [CONFIG / "estimator.yaml",
                                               CONFIG / "calibration.yaml"]  # fmt: skip
    stack.start("estimator", "importance_node.ros.main", ros_params(files, {}))


def start_alert(stack: Stack, overrides: dict[str, object] | None = None) -> None:
    stack.start("alert", "importance_node.ros.alert_node",
                ros_params([CONFIG / "alert.yaml"], overrides or {}))  # fmt: skip


def start_hud(stack: Stack, port: int, overrides: dict[str, object] | None = None) -> str:
    """Start the HUD node on ``port``; returns its URL once the page is served."""
    params = ros_params([CONFIG / "hud.yaml"], {"port": port, **(overrides or {})})
    stack.start("hud", "importance_node.ros.hud_node", params)
    url = f"http://127.0.0.1:{port}/"
    wait_for_page(url, stack, "hud")
    return url


def wait_for_page(url: str, stack: Stack, name: str, timeout: float = READY_TIMEOUT_S) -> None:
    deadline = time.monotonic() + timeout
    while True:
        proc = stack.procs[name]
        if proc.poll() is not None:
            raise LiveRunError(f"{name} exited with {proc.returncode}:\n{stack.log(name)[-2000:]}")
        try:
            with urllib.request.urlopen(url, timeout=1.0) as response:
                if response.status == 200:
                    return
        except (urllib.error.URLError, OSError):
            pass
        if time.monotonic() > deadline:
            raise LiveRunError(f"{name} did not serve {url} within {timeout:.0f} s")
        time.sleep(0.1)
