"""Reading ROS 2 parameter files (``--params-file`` YAML) without ROS.

A file nests parameters (``estimator: {normalization: {removal_max: ...}}``), which ROS
flattens back with dots; a section applies to a node when keyed by the node's name
(``importance_estimator``, ``/importance_estimator``) or by the wildcard ``/**``, which
survives renaming the node (``__node:=other``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

WILDCARD = "/**"


def flatten(tree: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested mapping -> dotted keys."""
    flat: dict[str, Any] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(flatten(value, name + "."))
        else:
            flat[name] = value
    return flat


def read_params(path: Path, node: str) -> dict[str, Any]:
    """All ``ros__parameters`` for ``node`` (``/**`` first, then the node's own name, as
    ROS applies them), as flat dotted keys.

    :raises ValueError: when the file has no section for that node or is not YAML.
    :raises OSError: when it cannot be read.
    """
    try:
        tree = yaml.safe_load(Path(path).read_text()) or {}
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not a YAML parameter file: {exc}") from exc
    merged: dict[str, Any] = {}
    bare = node.lstrip("/")
    for name in (WILDCARD, bare, f"/{bare}"):
        section = tree.get(name) if isinstance(tree, dict) else None
        if isinstance(section, dict) and isinstance(section.get("ros__parameters"), dict):
            merged.update(flatten(section["ros__parameters"]))
    if not merged:
        raise ValueError(f"{path}: no '/**:' (or '{bare}:') section with ros__parameters")
    return merged
