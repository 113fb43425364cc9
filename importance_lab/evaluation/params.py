"""ROS 2 parameter files (``--params-file``) <-> flat :class:`EstimatorConfig` keys.

The node (:mod:`importance_node.parameters`) declares its own parameters (topics,
sync, LiDAR mount) and ``estimator.<key>`` for every key of ``EstimatorConfig.to_flat()``;
a params file nests them (``estimator: {normalization: {removal_max: ...}}``), which ROS
flattens back with dots. Reading accepts either form under ``<node name>`` or ``/**``, and
the values are turned into settings by the node's own functions.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from importance_node.core.config import EstimatorConfig
from importance_node.parameters import ESTIMATOR_PREFIX, all_defaults, estimator_config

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


def node_values(paths: list[Path] | None, node: str = NODE_NAME) -> dict[str, Any]:
    """Every node parameter (:func:`~importance_node.parameters.all_defaults`) with the
    files' values applied in order, as ``--params-file`` does.

    :raises ValueError: a key the node does not declare (a typo would be ignored by ROS).
    """
    values = all_defaults()
    for path in paths or []:
        given = read_params(path, node)
        unknown = sorted(set(given) - set(values))
        if unknown:
            raise ValueError(f"{path}: parameters the node does not declare: {', '.join(unknown)}")
        values.update(given)
    return values


def config_from_params(paths: list[Path] | None, node: str = NODE_NAME) -> EstimatorConfig:
    """The estimator configuration the node would run with these params files."""
    return estimator_config(node_values(paths, node))


def write_params(path: Path, values: dict[str, Any], comment: str, node: str = NODE_NAME) -> Path:
    """Write flat :class:`EstimatorConfig` ``values`` as the node's ``estimator.*``
    parameters in a nested ``--params-file`` YAML with a leading comment."""
    nested: dict[str, Any] = {}
    for key, value in sorted(values.items()):
        *parents, leaf = (ESTIMATOR_PREFIX + key).split(".")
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
