# mypy: disallow-untyped-calls=False
"""A TorchScript planner file is code: its path is fixed at start and it can be pinned by
SHA-256 (issue 14)."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest
import rclpy
import torch
from rclpy.parameter import Parameter
from rclpy.utilities import try_shutdown
from ros_test_process import run_estimator

from importance_node.core.config import EstimatorConfig
from importance_node.estimator import ImportanceEstimator

pytestmark = [pytest.mark.ros, pytest.mark.timeout(90)]


class _Straight(torch.nn.Module):
    def forward(self, points, keep, path, ego_speed):  # type: ignore[no-untyped-def]
        t = 0.25 * torch.arange(1, 21, dtype=torch.float64)
        x = (ego_speed * t).expand(keep.shape[0], -1)
        return torch.stack([x, torch.zeros_like(x)], dim=-1)


class _Other(torch.nn.Module):
    def forward(self, points, keep, path, ego_speed):  # type: ignore[no-untyped-def]
        t = 0.25 * torch.arange(1, 21, dtype=torch.float64)
        x = (ego_speed * t).expand(keep.shape[0], -1)
        return torch.stack([x, torch.ones_like(x)], dim=-1)


def _save(module: torch.nn.Module, path: Path) -> str:
    torch.jit.script(module).save(str(path))
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_pinned_model_loads_and_a_mismatch_is_refused(tmp_path: Path) -> None:
    model = tmp_path / "planner.pt"
    digest = _save(_Straight(), model)
    keys = {"planner.kind": "torchscript", "planner.model_path": str(model)}
    ImportanceEstimator(EstimatorConfig().replace_flat(keys, **{"planner.model_sha256": digest}))
    wrong = "0" * 64
    with pytest.raises(ValueError, match=r"planner\.model_sha256: .* not the pinned 0{64}"):
        ImportanceEstimator(
            EstimatorConfig().replace_flat(keys, **{"planner.model_sha256": wrong})
        )
    with pytest.raises(ValueError, match="64 hex digits"):
        EstimatorConfig().replace_flat(keys, **{"planner.model_sha256": "abc"})


def test_node_refuses_to_start_on_a_pin_mismatch(tmp_path: Path) -> None:
    model = tmp_path / "planner.pt"
    _save(_Straight(), model)
    args = [
        "-p", "estimator.planner.kind:=torchscript",
        "-p", f"estimator.planner.model_path:={model}",
        "-p", f"estimator.planner.model_sha256:={'ab' * 32}",
    ]  # fmt: skip
    proc = run_estimator(args)
    assert proc.returncode == 2, proc.stderr[-1000:]
    assert "invalid parameters: planner.model_sha256" in proc.stderr
    assert "refusing to load it" in proc.stderr


def test_model_path_is_fixed_at_start_and_a_swapped_file_is_refused(tmp_path: Path) -> None:
    from importance_node.ros.node import EstimatorNode

    model = tmp_path / "planner.pt"
    digest = _save(_Straight(), model)
    rclpy.init()
    try:
        node = EstimatorNode(
            parameter_overrides=[
                Parameter("estimator.planner.model_path", value=str(model)),
                Parameter("estimator.planner.model_sha256", value=digest),
            ]
        )
        for name in ("estimator.planner.model_path", "estimator.planner.model_sha256"):
            assert node.describe_parameter(name).read_only
            (result,) = node.set_parameters([Parameter(name, value=str(tmp_path / "evil.pt"))])
            assert not result.successful and "read-only" in result.reason, result.reason
        assert node.get_parameter("estimator.planner.model_path").value == str(model)
        # The file is swapped on disk: switching to the model at run time is refused.
        _save(_Other(), model)
        kind = Parameter("estimator.planner.kind", value="torchscript")
        (result,) = node.set_parameters([kind])
        assert not result.successful and "planner.model_sha256" in result.reason
        assert node.get_parameter("estimator.planner.kind").value == "idm"
        _save(_Straight(), model)  # the pinned file back: accepted
        (result,) = node.set_parameters([kind])
        assert result.successful, result.reason
        node.destroy_node()
    finally:
        try_shutdown()
