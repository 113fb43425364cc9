"""ROS 2 parameter files (``--params-file``) <-> flat :class:`EstimatorConfig` keys.

The node declares every key of ``EstimatorConfig.to_flat()`` as a parameter of the same
dotted name; a params file nests them (``normalization: {removal_max: ...}``), which ROS
flattens back with dots. Reading accepts either form under ``<node name>`` or ``/**``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from importance_node.core.config import EstimatorConfig

NODE_NAME = "importance_estimator"


def _flatten(tree: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    flat: dict[str, Any] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(_flatten(value, name + "."))
        else:
            flat[name] = value
    return flat


def read_params(path: Path, node: str = NODE_NAME) -> dict[str, Any]:
    """All ``ros__parameters`` of ``node`` (or ``/**``) in the file, as flat dotted keys.

    :raises ValueError: when the file has no ``ros__parameters`` for that node.
    """
    tree = yaml.safe_load(Path(path).read_text()) or {}
    merged: dict[str, Any] = {}
    for name in ("/**", node, f"/{node}"):
        section = tree.get(name) if isinstance(tree, dict) else None
        if isinstance(section, dict) and isinstance(section.get("ros__parameters"), dict):
            merged.update(_flatten(section["ros__parameters"]))
    if not merged:
        raise ValueError(f"{path}: no '{node}: ros__parameters:' (or '/**') section")
    return merged


def estimator_overrides(params: dict[str, Any]) -> dict[str, Any]:
    """The subset of ``params`` that are :class:`EstimatorConfig` keys (others are the
    node's own, e.g. topic names)."""
    known = EstimatorConfig().to_flat()
    return {k: v for k, v in params.items() if k in known}


def config_from_params(path: Path | None, node: str = NODE_NAME) -> EstimatorConfig:
    """Defaults, overridden by the estimator keys of a params file when one is given."""
    if path is None:
        return EstimatorConfig()
    return EstimatorConfig.from_flat(estimator_overrides(read_params(path, node)))


def write_params(path: Path, values: dict[str, Any], comment: str, node: str = NODE_NAME) -> Path:
    """Write flat ``values`` as a nested ``--params-file`` YAML with a leading comment."""
    nested: dict[str, Any] = {}
    for key, value in sorted(values.items()):
        *parents, leaf = key.split(".")
        level = nested
        for part in parents:
            level = level.setdefault(part, {})
        level[leaf] = value
    text = yaml.safe_dump({node: {"ros__parameters": nested}}, sort_keys=True)
    header = "".join(f"# {line}\n" for line in comment.splitlines())
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(header + text)
    return path
