"""Declaration of every parameter of :mod:`importance_node.parameters` on an rclpy node."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor, ParameterType

from importance_node.core.config import EstimatorConfig
from importance_node.parameters import ESTIMATOR_PREFIX, NODE_PARAMETERS, Spec, all_defaults


def _descriptor(name: str, value: Any, description: str, read_only: bool) -> Any:
    kind = {
        bool: ParameterType.PARAMETER_BOOL,
        int: ParameterType.PARAMETER_INTEGER,
        float: ParameterType.PARAMETER_DOUBLE,
        str: ParameterType.PARAMETER_STRING,
    }.get(type(value))
    if isinstance(value, list):
        kind = (
            ParameterType.PARAMETER_DOUBLE_ARRAY
            if value and isinstance(value[0], float)
            else ParameterType.PARAMETER_STRING_ARRAY
        )
    return ParameterDescriptor(name=name, type=kind, description=description, read_only=read_only)


def declare_specs(node: Any, specs: Mapping[str, Spec]) -> dict[str, Any]:
    """Declare each :class:`Spec` on ``node``; returns name -> current value."""
    for name, spec in specs.items():
        node.declare_parameter(
            name, spec.default, _descriptor(name, spec.default, spec.description, spec.read_only)
        )
    return {name: node.get_parameter(name).value for name in specs}


def declare_all(node: Any) -> dict[str, Any]:
    """Declare every estimator node parameter on ``node``; returns name -> current value."""
    declare_specs(node, NODE_PARAMETERS)
    for key, value in EstimatorConfig().to_flat().items():
        name = ESTIMATOR_PREFIX + key
        default = list(value) if isinstance(value, tuple) else value
        node.declare_parameter(
            name, default, _descriptor(name, default, "estimator: see core/config.py", False)
        )
    return {name: node.get_parameter(name).value for name in all_defaults()}
