# mypy: disallow-untyped-calls=False
"""In-process harness: the estimator node spinning in a thread, a probe node that feeds it.

Stamps are synthetic (no sim time): each sweep gets a fresh stamp 100 ms after the last.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import rclpy
from derived_object_msgs.msg import ObjectArray
from diagnostic_msgs.msg import DiagnosticArray
from importance_msgs.msg import ObjectImportanceArray
from nav_msgs.msg import Odometry, Path
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from ros_test_scene import (
    LIDAR,
    OBJECTS,
    ODOM,
    ROUTE,
    T0,
    ego_at,
    objects_at,
    sweep_points,
)
from sensor_msgs.msg import PointCloud2
from visualization_msgs.msg import MarkerArray

from importance_node.ros import qos
from importance_node.ros.node import EstimatorNode
from msg_adapters.detections.derived_objects import object_array_from_framed_objects
from msg_adapters.odometry import odometry_from_ego_state
from msg_adapters.pointcloud import pointcloud2_from_points
from msg_adapters.time import header_ns

NODE = "/importance_estimator"


class Harness:
    """Feeds an in-process :class:`EstimatorNode` and collects what it publishes."""

    def __init__(self, overrides: dict[str, Any], objects_type: type = ObjectArray) -> None:
        params = [Parameter(k, value=v) for k, v in overrides.items()]
        self.node = EstimatorNode(parameter_overrides=params)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()
        self.probe = rclpy.create_node("probe")
        self.outputs: list[ObjectImportanceArray] = []
        self.markers: list[MarkerArray] = []
        self.diagnostics: list[DiagnosticArray] = []
        sub = self.probe.create_subscription
        sub(ObjectImportanceArray, f"{NODE}/objects", self.outputs.append, qos.OUTPUT)
        sub(MarkerArray, f"{NODE}/markers", self.markers.append, qos.OUTPUT)
        sub(DiagnosticArray, "/diagnostics", self.diagnostics.append, qos.OUTPUT)
        pub = self.probe.create_publisher
        self.pubs = {
            LIDAR: pub(PointCloud2, LIDAR, 10),
            ODOM: pub(Odometry, ODOM, 10),
            OBJECTS: pub(objects_type, overrides.get("objects_topic", OBJECTS), 10),
            ROUTE: pub(Path, ROUTE, qos.LATCHED),
        }
        self.spinner = SingleThreadedExecutor()
        self.spinner.add_node(self.probe)
        self.stamp = T0
        self.rng = np.random.default_rng(0)
        self.wait_until(lambda: all(p.get_subscription_count() for p in self.pubs.values()), 10)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.probe.destroy_node()

    def spin(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.spinner.spin_once(timeout_sec=0.02)

    def wait_until(self, predicate: Callable[[], Any], timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if predicate():
                return True
            self.spinner.spin_once(timeout_sec=0.02)
        return bool(predicate())

    # -- inputs -------------------------------------------------------------------------

    def next_stamp(self) -> int:
        self.stamp += 100_000_000
        return self.stamp

    def good_cloud(self, stamp: int) -> PointCloud2:
        return pointcloud2_from_points(sweep_points(stamp, self.rng), "ego_vehicle/lidar", stamp)

    def send(
        self,
        stamp: int,
        cloud: PointCloud2 | None = None,
        odom: Odometry | bool | None = True,
        objects: ObjectArray | bool | None = True,
    ) -> None:
        """Publish odometry and objects at ``stamp`` (unless False), then the cloud."""
        if odom is True:
            odom = odometry_from_ego_state(ego_at(stamp), stamp, "map", "ego_vehicle")
        if objects is True:
            objects = object_array_from_framed_objects(objects_at(stamp))
        if odom:
            self.pubs[ODOM].publish(odom)
        if objects:
            self.pubs[OBJECTS].publish(objects)
        self.spin(0.02)
        self.pubs[LIDAR].publish(cloud if cloud is not None else self.good_cloud(stamp))

    # -- outputs ------------------------------------------------------------------------

    def output_at(self, stamp: int) -> ObjectImportanceArray | None:
        return next((m for m in self.outputs if header_ns(m) == stamp), None)

    def wait_output(self, stamp: int, timeout: float = 5.0) -> ObjectImportanceArray | None:
        self.wait_until(lambda: self.output_at(stamp) is not None, timeout)
        return self.output_at(stamp)

    def statuses(self, suffix: str) -> list[Any]:
        """Every received DiagnosticStatus whose name ends with ``suffix``."""
        return [s for a in self.diagnostics for s in a.status if s.name.endswith(suffix)]

    def wait_status(self, suffix: str, text: str, timeout: float = 5.0) -> Any | None:
        """The first status (received from now on) whose message or values mention ``text``."""
        start = len(self.diagnostics)

        def find() -> Any | None:
            for array in self.diagnostics[start:]:
                for s in array.status:
                    blob = s.message + " ".join(kv.value for kv in s.values)
                    if s.name.endswith(suffix) and text in blob:
                        return s
            return None

        self.wait_until(lambda: find() is not None, timeout)
        return find()
