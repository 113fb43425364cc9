"""``rotation_from_quaternion`` is computed in Python floats for speed; it must stay bit for
bit the numpy formula it replaced (live and offline ticks compare exactly)."""

from __future__ import annotations

import numpy as np
import pytest

from importance_node.core.types import InvalidInputError
from msg_adapters.frames import rotation_from_quaternion


def _numpy_formula(x: float, y: float, z: float, w: float) -> np.ndarray:
    q = np.array([x, y, z, w], dtype=np.float64)
    x, y, z, w = q / float(np.linalg.norm(q))
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def test_bit_for_bit_the_numpy_formula() -> None:
    rng = np.random.default_rng(5)
    yaw_only = [[0, 0, 0.3826834323650898, 0.9238795325112867], [0, 0, 0, 1]]
    quats = np.vstack([rng.normal(size=(3000, 4)), rng.normal(size=(500, 4)) * 1e-4, yaw_only])
    for q in quats:
        ours = rotation_from_quaternion(*map(float, q))
        assert ours.tobytes() == _numpy_formula(*map(float, q)).tobytes()


@pytest.mark.parametrize("q", [(0.0, 0.0, 0.0, 0.0), (float("nan"), 0.0, 0.0, 1.0),
                               (float("inf"), 0.0, 0.0, 1.0)])  # fmt: skip
def test_invalid_quaternions_still_rejected(q: tuple[float, ...]) -> None:
    with pytest.raises(InvalidInputError, match="invalid quaternion"):
        rotation_from_quaternion(*q)
