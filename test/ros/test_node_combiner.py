# mypy: disallow-untyped-calls=False
"""The learned combiner's file (``estimator.combiner.*``, docs/combiner.md): a broken file
stops the start with a message naming file and key, and a change to it at run time is
refused with that reason while the node keeps its estimator."""

from __future__ import annotations

from pathlib import Path

import pytest
import rclpy
from rclpy.parameter import Parameter
from rclpy.utilities import try_shutdown
from ros_test_process import run_estimator

pytestmark = [pytest.mark.ros, pytest.mark.timeout(90)]
BROKEN = "combiner:\n  version: 1\n  threshold: 0.4\n  bias: 0.0\n  weights: {removal: 1.0}\n"


def test_node_refuses_to_start_on_a_broken_combiner_file(tmp_path: Path) -> None:
    path = tmp_path / "combiner.yaml"
    path.write_text(BROKEN)
    args = ["-p", "estimator.combiner.kind:=learned", "-p", f"estimator.combiner.file:={path}"]
    proc = run_estimator(args)
    assert proc.returncode == 2, proc.stderr[-1000:]
    assert f"invalid parameters: {path}: combiner.weights.perturbation is missing" in proc.stderr


def test_a_broken_file_at_run_time_is_refused_and_the_node_keeps_its_estimator(
    tmp_path: Path,
) -> None:
    from importance_node.ros.node import EstimatorNode

    path = tmp_path / "combiner.yaml"
    path.write_text(BROKEN)
    rclpy.init()
    try:
        node = EstimatorNode(
            parameter_overrides=[Parameter("estimator.combiner.file", value=str(path))]
        )
        before = node._estimator
        kind = Parameter("estimator.combiner.kind", value="learned")
        (result,) = node.set_parameters([kind])
        assert not result.successful
        assert f"{path}: combiner.weights.perturbation is missing" in result.reason
        assert node.get_parameter("estimator.combiner.kind").value == "rule"
        assert node._estimator is before and node._next_estimator is None
        (result,) = node.set_parameters([Parameter("estimator.combiner.file", value="")])
        assert result.successful, result.reason
        (result,) = node.set_parameters([kind])  # the installed file
        assert result.successful, result.reason
        node.destroy_node()
    finally:
        try_shutdown()
