# mypy: disallow-untyped-calls=False
"""The node runs with the calibrated defaults however it is started, renamed or not
(issue 13): ``calibration_file`` ('' = the installed config/calibration.yaml)."""

from __future__ import annotations

import subprocess
import time
from pathlib import Path

import pytest
import rclpy
from rclpy.parameter_client import AsyncParameterClient
from rclpy.utilities import try_shutdown
from ros_test_process import ESTIMATOR, estimator_env

from importance_node.parameters import installed_calibration
from importance_node.params_file import read_params
from importance_node.ros.parameters import declare_all

pytestmark = [pytest.mark.ros, pytest.mark.timeout(90)]
ROOT = Path(__file__).resolve().parents[2]
SHIPPED = read_params(ROOT / "config" / "calibration.yaml", "importance_estimator")
THRESHOLD = SHIPPED["estimator.threshold"]
REMOVAL_MAX = SHIPPED["estimator.normalization.removal_max"]


def _declared(*ros_args: str) -> dict[str, object]:
    node = rclpy.create_node("importance_estimator", cli_args=["--ros-args", *ros_args])
    try:
        return declare_all(node)
    finally:
        node.destroy_node()


def test_calibration_is_the_default_however_the_node_is_started(tmp_path: Path) -> None:
    assert installed_calibration() is not None
    assert THRESHOLD != 0.5 and REMOVAL_MAX != 30.0  # the uncalibrated defaults
    estimator_yaml = str(ROOT / "config" / "estimator.yaml")
    rclpy.init()
    try:
        for args in ([], ["-r", "__node:=other"], ["--params-file", estimator_yaml]):
            values = _declared(*args)
            assert values["estimator.threshold"] == pytest.approx(THRESHOLD), args
            assert values["estimator.normalization.removal_max"] == pytest.approx(REMOVAL_MAX)
        # explicit values still win; 'none' turns the calibration off
        values = _declared("-p", "estimator.threshold:=0.7")
        assert values["estimator.threshold"] == pytest.approx(0.7)
        assert values["estimator.normalization.removal_max"] == pytest.approx(REMOVAL_MAX)
        values = _declared("-p", "calibration_file:=none")
        assert values["estimator.threshold"] == 0.5
        assert values["estimator.normalization.removal_max"] == 30.0
        # the paper preset replaces the additions, not the calibrated constants
        values = _declared("-p", "preset:=paper")
        assert values["estimator.interaction.enabled"] is False
        assert values["estimator.perturbation.conflict_geometry"] == "centre"
        assert values["estimator.threshold"] == pytest.approx(THRESHOLD)
        mine = tmp_path / "mine.yaml"
        mine.write_text("/**:\n  ros__parameters:\n    estimator:\n      threshold: 0.35\n")
        values = _declared("-r", "__node:=renamed", "-p", f"calibration_file:={mine}")
        assert values["estimator.threshold"] == pytest.approx(0.35)
        assert values["estimator.normalization.removal_max"] == 30.0
    finally:
        try_shutdown()


def _get(client: AsyncParameterClient, node: rclpy.node.Node, names: list[str]) -> list[float]:
    future = client.get_parameters(names)
    # The services are advertised when the node is built, but answered only once its
    # executor spins, after the start-up warm-up tick (slow on a cold clone).
    rclpy.spin_until_future_complete(node, future, timeout_sec=60.0)
    response = future.result()
    assert response is not None, "no answer from the node's parameter service"
    return [v.double_value for v in response.values]


@pytest.mark.slow
def test_plain_run_and_renamed_run_report_calibrated_values() -> None:
    env = estimator_env()
    names = ["estimator.threshold", "estimator.normalization.removal_max"]
    rclpy.init()
    probe = rclpy.create_node("calibration_probe")
    try:
        for node_name, extra in (("importance_estimator", []), ("other", ["-r", "__node:=other"])):
            cmd = list(ESTIMATOR)
            if extra:
                cmd += ["--ros-args", *extra]
            proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE,
                                    stderr=subprocess.STDOUT, text=True)  # fmt: skip
            try:
                client = AsyncParameterClient(probe, node_name)
                assert client.wait_for_services(timeout_sec=60.0), f"/{node_name} never came up"
                threshold, removal_max = _get(client, probe, names)
                assert threshold == pytest.approx(THRESHOLD)
                assert removal_max == pytest.approx(REMOVAL_MAX)
            finally:
                proc.terminate()
                out, _ = proc.communicate(timeout=20)
            assert f"calibration: {installed_calibration()} (" in out, out[-2000:]
            assert f"threshold={THRESHOLD:.6g}" in out
            time.sleep(0.2)
    finally:
        probe.destroy_node()
        try_shutdown()
