"""Suite-wide environment: a private ROS domain and log folder per test run.

``ROS_DOMAIN_ID`` is chosen per run so parallel runs on one machine (two developers, CI
beside a demo) never hear each other; it is set before any test imports rclpy and is
inherited by the processes the tests start.
"""

from __future__ import annotations

import os
import random
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _private_domain() -> int:
    # 1..101 stay clear of the default 0; Fast DDS allows domain ids up to 232 on Linux.
    return random.SystemRandom().randint(1, 101)


os.environ.setdefault("ROS_DOMAIN_ID", str(_private_domain()))
os.environ.setdefault("ROS_LOG_DIR", str(ROOT / "build" / "roslog"))
os.environ.setdefault("MPLBACKEND", "Agg")
# Discovery stays on this host: no multicast onto other networks.
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


@pytest.fixture(scope="session")
def repo_root() -> Path:
    """The repository root, resolved from this file rather than the working directory."""
    return ROOT
