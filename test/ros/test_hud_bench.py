# mypy: disallow-untyped-calls=False
"""``importance hud-bench`` runs end to end (a few ticks) and accounts for every tick."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from importance_lab.hud.bench import run_bench

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(120)]


def test_bench_measures_every_published_tick(repo_root: Path, tmp_path: Path) -> None:
    params = [repo_root / "config" / "estimator.yaml", repo_root / "config" / "calibration.yaml"]
    result = run_bench([repo_root / "bags" / "scene_1_002"], params, ticks=8, rate_hz=10.0,
                       logs=tmp_path, warmup=2)  # fmt: skip
    assert result.published == 8 and result.received == 8
    assert result.drawn + result.superseded == result.received and result.drawn > 0
    assert math.isfinite(result.p99_ms) and 0.0 < result.p50_ms <= result.p99_ms <= result.max_ms
    assert result.objects_mean > 0 and result.scenes == ["scene_1_002"]
