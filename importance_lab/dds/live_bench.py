"""Measure the live node on a replayed bag: ticks per second and LiDAR-to-result latency.

    python -m importance_lab.dds.live_bench BAG [--rate 1 4] [--lidar-topic T]

For each rate the bag is played by ``importance play --clock`` into a fresh ``estimator``
process (``use_sim_time``). A probe node in this process subscribes to the LiDAR topic and
to ``~/objects``; it reports

* ``ticks_per_s``: results received per second of wall time between the first and the last
  LiDAR sweep (sweeps that arrive while a tick runs are dropped by the node, so at high rates
  this is the sustained maximum);
* ``latency_ms``: for each result, its arrival at the probe minus the arrival of the sweep
  with the same stamp at the probe (both on this process' monotonic clock; this leaves out
  the DDS transfer of the cloud itself, about 1 ms on one host);
* the node's own ``stamp_to_publish_ms`` from ``/diagnostics`` (sim time minus sweep stamp).
"""

from __future__ import annotations

import argparse
import json
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from importance_msgs.msg import ObjectImportanceArray
from rclpy.executors import SingleThreadedExecutor
from rclpy.utilities import try_shutdown
from sensor_msgs.msg import PointCloud2

from importance_lab.dds import qos
from msg_adapters.time import header_ns

BIN = Path(sys.executable).parent


def _spin_until(executor: Any, done: Any, timeout: float) -> None:
    end = time.monotonic() + timeout
    while not done() and time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)


def measure(bag: Path, rate: float, lidar_topic: str) -> dict[str, Any]:
    """One play of ``bag`` at ``rate`` into a fresh estimator; see the module docstring."""
    node = subprocess.Popen(
        [str(BIN / "estimator"), "--ros-args", "-p", "use_sim_time:=true",
         "-p", "diagnostics_period:=0.5"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    probe = rclpy.create_node("replay_bench_probe")
    sweeps: dict[int, float] = {}
    results: dict[int, float] = {}
    diagnostics: list[DiagnosticArray] = []

    def first_arrival(store: dict[int, float]) -> Any:
        def callback(msg: Any) -> None:
            store.setdefault(header_ns(msg), time.monotonic())

        return callback

    probe.create_subscription(PointCloud2, lidar_topic, first_arrival(sweeps), qos.SENSOR)
    probe.create_subscription(
        ObjectImportanceArray, "/importance_estimator/objects", first_arrival(results), qos.PROBE
    )
    probe.create_subscription(DiagnosticArray, "/diagnostics", diagnostics.append, qos.PROBE)
    executor = SingleThreadedExecutor()
    executor.add_node(probe)
    try:
        _spin_until(executor, lambda: probe.count_publishers("/diagnostics") > 0, 60)
        player = subprocess.Popen(
            [str(BIN / "importance"), "play", str(bag), "--clock", "--rate", str(rate),
             "--wait-for-subscribers", "10", "--delay", "1.0"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )  # fmt: skip
        _spin_until(executor, lambda: player.poll() is not None, 600)
        _spin_until(executor, lambda: False, 1.5)  # let the last results and diagnostics in
    finally:
        node.send_signal(signal.SIGINT)
        node.wait(timeout=20)
        probe.destroy_node()
    return _summary(rate, sweeps, results, diagnostics)


def _summary(
    rate: float, sweeps: dict[int, float], results: dict[int, float], diagnostics: list[Any]
) -> dict[str, Any]:
    window = max(sweeps.values()) - min(sweeps.values()) if len(sweeps) > 1 else float("nan")
    latency = np.array([1e3 * (t - sweeps[s]) for s, t in results.items() if s in sweeps])
    node_view: dict[str, str] = {}
    lidar: dict[str, str] = {}
    for array in diagnostics[::-1]:
        tick = [s for s in array.status if s.name.endswith(": tick")]
        if tick:
            node_view = {kv.key: kv.value for kv in tick[0].values}
            lidar = next(
                {kv.key: kv.value for kv in s.values}
                for s in array.status
                if s.name.endswith(": input lidar")
            )
            break
    return {
        "rate": rate,
        "sweeps_seen": len(sweeps),
        "results": len(results),
        "ticks_per_s": round(len(results) / window, 2) if window > 0 else None,
        "latency_ms": {
            "p50": round(float(np.percentile(latency, 50)), 1) if latency.size else None,
            "p95": round(float(np.percentile(latency, 95)), 1) if latency.size else None,
            "max": round(float(latency.max()), 1) if latency.size else None,
        },
        "node_stamp_to_publish_ms": node_view.get("stamp_to_publish_ms"),
        "node_tick_latency_ms": node_view.get("tick_latency_ms"),
        "node_estimator_ms": node_view.get("estimator_ms"),
        "node_not_ticked": node_view.get("skipped_or_rejected"),
        "node_last_problem": node_view.get("last_problem"),
        "node_lidar_received": lidar.get("received"),
        "node_lidar_rejected": lidar.get("rejected"),
        "node_lidar_last_rejection": lidar.get("last_rejection"),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("bag", type=Path)
    parser.add_argument("--rate", type=float, nargs="+", default=[1.0])
    parser.add_argument("--lidar-topic", default="/carla/ego_vehicle/lidar")
    args = parser.parse_args(argv)
    rclpy.init()
    try:
        for rate in args.rate:
            print(json.dumps(measure(args.bag, rate, args.lidar_topic)))
    finally:
        try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
