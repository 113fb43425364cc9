"""Ego planners behind one batched interface (:class:`Planner`)."""

from __future__ import annotations

from importance_node.core.config import EstimatorConfig
from importance_node.planner.base import ObservationBatch, Planner
from importance_node.planner.idm import IdmPlanner

__all__ = ["IdmPlanner", "ObservationBatch", "Planner", "make_planner"]


def make_planner(config: EstimatorConfig) -> Planner:
    """The planner ``config.planner.kind`` names."""
    if config.planner.kind == "torchscript":
        from importance_node.planner.torchscript import TorchScriptPlanner

        return TorchScriptPlanner(config.planner, config.device)
    return IdmPlanner(config.planner)
