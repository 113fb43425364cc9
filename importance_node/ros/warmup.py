"""One synthetic tick before the first real sweep (lazy torch and cache initialisation)."""

from __future__ import annotations

import numpy as np

from importance_node.core.types import EgoState, Objects, TickInput
from importance_node.estimator import ImportanceEstimator


def warmed_up(estimator: ImportanceEstimator) -> ImportanceEstimator:
    """Run one synthetic tick (a car 15 m ahead) so the first real sweep is not slowed by
    lazy initialisation (torch kernels, caches); the estimator is reset afterwards."""
    rng = np.random.default_rng(0)
    box = np.array([[15.0, 0.0, 0.75, 4.5, 1.9, 1.5, 0.0]])
    inside = box[0, :3] + rng.uniform(-0.4, 0.4, (50, 3)) * box[0, 3:6]
    tick = TickInput(
        stamp_ns=0,
        points=inside.astype(np.float32),
        ego=EgoState(pose=np.zeros(3), speed=5.0),
        objects=Objects(("warm-up",), np.array([1]), box, np.zeros((1, 2))),
    )
    estimator.step(tick)
    estimator.reset()
    return estimator
