"""A learned waypoint model plugged in as a planner (``planner.kind = "torchscript"``).

The TorchScript module's ``forward`` must accept ``(points, keep, path, ego_speed)``:

* ``points``: (N, 3) float64 ego-frame LiDAR points [m];
* ``keep``: (B, N) bool, row b keeps point n (row 0 is the factual sweep);
* ``path``: (S, 2) float64 reference path in the ego frame [m];
* ``ego_speed``: (1,) float64 [m/s];

and return (B, K, 2) ego waypoints [m], waypoint k at ``(k + 1) * planner.dt``.

A TorchScript file is code: loading it can run whatever the file's author wrote, with the
node's rights. So ``planner.model_path`` is fixed at start (a read-only parameter), and
``planner.model_sha256`` pins the file: the file is read once, its SHA-256 checked, and
only those checked bytes are given to ``torch.jit.load`` (no second open that a swapped
file could win).
"""

from __future__ import annotations

import hashlib
import io

import torch

from importance_node.core.config import PlannerConfig
from importance_node.planner.base import ObservationBatch


def read_model(path: str, sha256: str) -> bytes:
    """The model file's bytes, checked against the pin ``sha256`` ('' = no pin).

    :raises ValueError: when unreadable or when its SHA-256 differs from the pin (the
        model is then not loaded at all).
    """
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as exc:
        raise ValueError(f"planner.model_path: cannot load {path!r}: {exc}") from exc
    if sha256:
        digest = hashlib.sha256(data).hexdigest()
        if digest != sha256.lower():
            raise ValueError(
                f"planner.model_sha256: {path!r} has SHA-256 {digest}, not the pinned "
                f"{sha256.lower()}; refusing to load it (a model file is code)"
            )
    return data


class TorchScriptPlanner:
    """Runs a scripted waypoint model on the dense keep masks of the batch."""

    def __init__(self, cfg: PlannerConfig, device: str) -> None:
        self.cfg = cfg
        data = read_model(cfg.model_path, cfg.model_sha256)
        try:
            self.model = torch.jit.load(io.BytesIO(data), map_location=device)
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
