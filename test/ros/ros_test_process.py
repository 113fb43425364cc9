"""The estimator started as its own process, from this checkout (``python -m
importance_node.ros.main``), for tests of what a start does."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
ESTIMATOR = [sys.executable, "-m", "importance_node.ros.main"]


def estimator_env() -> dict[str, str]:
    """This process' environment with the checkout first on ``PYTHONPATH``."""
    path = os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])
    return {**os.environ, "PYTHONPATH": path}


def run_estimator(
    ros_args: Sequence[str], timeout: float = 60.0
) -> subprocess.CompletedProcess[str]:
    """Start the estimator with ``--ros-args ros_args`` and wait for it to exit."""
    return subprocess.run(
        [*ESTIMATOR, "--ros-args", *ros_args], capture_output=True, text=True,
        timeout=timeout, env=estimator_env(), check=False,
    )  # fmt: skip
