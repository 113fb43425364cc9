# mypy: disallow-untyped-calls=False
"""A bag played by ``importance play`` into the running ``estimator`` gives, for every sweep,
the scores the core computes directly from the bag's (rosbags-deserialized) messages."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from importance_msgs.msg import ObjectImportanceArray
from rclpy.executors import SingleThreadedExecutor
from rclpy.utilities import try_shutdown
from ros_test_scene import LIDAR, read_bag, scene_messages, write_bag
from sensor_msgs.msg import PointCloud2

from importance_node.estimator import ImportanceEstimator
from importance_node.parameters import estimator_config, resolved_values
from importance_node.ros import qos
from msg_adapters.tick import PreparedTick, TickConfig
from msg_adapters.time import header_ns

pytestmark = [pytest.mark.ros, pytest.mark.timeout(90)]
ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
N_SWEEPS = 6


def _command(name: str) -> list[str]:
    exe = BIN / name
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "importance_lab.cli"]


def _output(process: subprocess.Popen[bytes]) -> str:
    return process.stdout.read().decode() if process.stdout else ""


def _offline(
    bag: Path, only: set[int] | None = None
) -> dict[int, list[tuple[str, float, bool, int]]]:
    """The core's scores per sweep, run on ``only`` these sweeps (all when None)."""
    # the node's own defaults: the installed calibration over EstimatorConfig()
    estimator = ImportanceEstimator(estimator_config(resolved_values({})[0]))
    out = {}
    for prepared in _ticks(bag):
        if only is not None and prepared.tick.stamp_ns not in only:
            continue
        result = estimator.step(prepared.tick)
        out[result.stamp_ns] = [
            (s.id, float(np.float32(s.importance)), s.important, int(s.cause))
            for s in result.scores
        ]
    return out


def _ticks(bag: Path) -> Iterator[PreparedTick]:
    from ros_test_scene import offline_ticks

    return offline_ticks(list(read_bag(bag)), TickConfig(), tolerance_ns=50_000_000)


def test_played_bag_matches_core_on_every_sweep(tmp_path: Path) -> None:
    bag = tmp_path / "scene"
    write_bag(bag, scene_messages(N_SWEEPS))
    expected = _offline(bag)
    assert len(expected) == N_SWEEPS

    env = dict(os.environ, PYTHONUNBUFFERED="1")
    node_cmd = [
        *(_command("estimator") if (BIN / "estimator").exists() else
          [sys.executable, "-m", "importance_node.ros.main"]),
        "--ros-args", "--params-file", str(ROOT / "config" / "estimator.yaml"),
        "-p", "use_sim_time:=true", "-p", "diagnostics_period:=0.5",
    ]  # fmt: skip
    node = subprocess.Popen(node_cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    rclpy.init()
    probe = rclpy.create_node("replay_probe")
    live: dict[int, ObjectImportanceArray] = {}
    arrivals: dict[int, float] = {}
    done: dict[int, float] = {}
    diagnostics: list[DiagnosticArray] = []

    def on_objects(msg: ObjectImportanceArray) -> None:
        live[header_ns(msg)] = msg
        done[header_ns(msg)] = time.monotonic()

    def on_cloud(msg: PointCloud2) -> None:
        arrivals[header_ns(msg)] = time.monotonic()

    probe.create_subscription(ObjectImportanceArray, "/importance_estimator/objects", on_objects,
                              qos.OUTPUT)  # fmt: skip
    probe.create_subscription(PointCloud2, LIDAR, on_cloud, qos.SENSOR)
    probe.create_subscription(DiagnosticArray, "/diagnostics", diagnostics.append, 10)
    spinner = SingleThreadedExecutor()
    spinner.add_node(probe)
    player = None
    try:
        deadline = time.monotonic() + 30
        while probe.count_publishers("/importance_estimator/objects") == 0:
            assert node.poll() is None, _output(node)
            assert time.monotonic() < deadline, "estimator did not come up"
            spinner.spin_once(timeout_sec=0.1)
        player = subprocess.Popen(
            [*_command("importance"), "play", str(bag), "--clock", "--rate", "0.3",
             "--wait-for-subscribers", "10", "--delay", "1.0"],
            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        )  # fmt: skip
        deadline = time.monotonic() + 40
        while player.poll() is None and time.monotonic() < deadline:
            spinner.spin_once(timeout_sec=0.05)
        assert player.wait(timeout=20) == 0, _output(player)
        # Two diagnostics periods more, so the last report counts every sweep.
        settle = time.monotonic() + 1.5
        while time.monotonic() < settle:
            spinner.spin_once(timeout_sec=0.05)
    finally:
        node.send_signal(signal.SIGINT)
        code = node.wait(timeout=15)
        log = _output(node)
        if player is not None and player.poll() is None:
            player.kill()
        probe.destroy_node()
        try_shutdown()
    assert code == 0, log
    assert set(live) <= set(expected), log
    # A sweep can miss its tick (best-effort delivery loses it, or it reaches the node in a
    # burst of more than sync.queue sweeps); the node must say so, never silently.
    lidar = _status_values(diagnostics, "input lidar")
    ticks = _status_values(diagnostics, "tick")
    received, rejected = int(lidar["received"]), int(lidar["rejected"])
    assert received == len(live) + rejected + int(ticks["skipped_or_rejected"]), (lidar, ticks)
    assert len(live) >= N_SWEEPS // 2, (sorted(live), lidar, log)
    # Every sweep the node ticked matches the core run over the same sequence of sweeps.
    expected = _offline(bag, only=set(live))
    for stamp, scores in expected.items():
        msg = live[stamp]
        got = [(o.id, float(o.importance), o.important, o.cause) for o in msg.objects]
        assert [g[0] for g in got] == [s[0] for s in scores]
        np.testing.assert_array_equal([g[1] for g in got], [s[1] for s in scores])
        assert [g[2:] for g in got] == [s[2:] for s in scores]
    latency = [1e3 * (done[s] - arrivals[s]) for s in done if s in arrivals]
    print(f"\nLiDAR arrival -> result arrival at the probe [ms]: {np.round(latency, 1)}")


def _status_values(arrays: list[DiagnosticArray], name: str) -> dict[str, str]:
    statuses = [st for msg in arrays for st in msg.status if name in st.name]
    assert statuses, f"no /diagnostics status named {name!r}"
    return {kv.key: kv.value for kv in statuses[-1].values}


def test_estimator_refuses_invalid_parameters_at_start() -> None:
    cmd = [str(BIN / "estimator")] if (BIN / "estimator").exists() else [
        sys.executable, "-m", "importance_node.ros.main"]  # fmt: skip
    done = subprocess.run(
        [*cmd, "--ros-args", "-p", "sync.tolerance:=-1.0"],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert done.returncode == 2
    assert "sync.tolerance must be a finite number > 0" in done.stderr
