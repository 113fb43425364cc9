"""Files this package installs under ``share/importance_node/config`` (ROS-free lookup).

A colcon install finds them through the ament index; a source checkout (``make``, an
editable install) uses the repository's ``config/`` folder.
"""

from __future__ import annotations

import os
from pathlib import Path

PACKAGE = "importance_node"
SOURCE_CONFIG = Path(__file__).resolve().parent.parent / "config"
DDS_PROFILE = "fastdds_large_samples.xml"


def config_file(name: str) -> Path | None:
    """``share/importance_node/config/<name>`` of the ament index, else the source tree's."""
    try:
        from ament_index_python.packages import get_package_share_directory

        share = Path(get_package_share_directory(PACKAGE)) / "config" / name
        if share.is_file():
            return share
    except (ImportError, LookupError, OSError, ValueError):
        pass  # no ament index (plain venv): fall back to the source tree
    source = SOURCE_CONFIG / name
    return source if source.is_file() else None


def use_dds_profile() -> None:
    """Point Fast DDS at the package's profile for 1 MB clouds (larger shared-memory
    segments and socket buffers), unless the user chose a profile or another RMW; call it
    before the first DDS participant of the process is created."""
    rmw = os.environ.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    profile = config_file(DDS_PROFILE)
    if rmw == "rmw_fastrtps_cpp" and profile is not None:
        os.environ.setdefault("FASTRTPS_DEFAULT_PROFILES_FILE", str(profile))
