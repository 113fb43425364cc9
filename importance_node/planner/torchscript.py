"""A learned waypoint model plugged in as a planner (``planner.kind = "torchscript"``).

The TorchScript module's ``forward`` must accept ``(points, keep, path, ego_speed)``:

* ``points``: (N, 3) float64 ego-frame LiDAR points [m];
* ``keep``: (B, N) bool, row b keeps point n (row 0 is the factual sweep);
* ``path``: (S, 2) float64 reference path in the ego frame [m];
* ``ego_speed``: (1,) float64 [m/s];

and return (B, K, 2) ego waypoints [m], waypoint k at ``(k + 1) * planner.dt``.
"""

from __future__ import annotations

import torch

from importance_node.core.config import PlannerConfig
from importance_node.planner.base import ObservationBatch


class TorchScriptPlanner:
    """Runs a scripted waypoint model on the dense keep masks of the batch."""

    def __init__(self, cfg: PlannerConfig, device: str) -> None:
        self.cfg = cfg
        try:
            self.model = torch.jit.load(cfg.model_path, map_location=device)
        except (OSError, RuntimeError, ValueError) as exc:
            raise ValueError(f"planner.model_path: cannot load {cfg.model_path!r}: {exc}") from exc
        self.model.eval()

    def plan(self, batch: ObservationBatch) -> torch.Tensor:
        dev = batch.points.device
        speed = torch.full((1,), batch.ego_speed, dtype=torch.float64, device=dev)
        with torch.no_grad():
            out = self.model(batch.points, batch.keep_mask(), batch.path, speed)
        expected = (batch.size, self.cfg.steps, 2)
        if not isinstance(out, torch.Tensor) or tuple(out.shape) != expected:
            shape = tuple(out.shape) if isinstance(out, torch.Tensor) else type(out).__name__
            raise RuntimeError(f"planner model returned {shape}, expected {expected}")
        out = out.to(torch.float64)
        if not bool(torch.isfinite(out).all()):
            raise RuntimeError("planner model returned non-finite waypoints")
        return out
