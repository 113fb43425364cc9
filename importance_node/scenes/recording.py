"""Write one clip as a rosbag2 MCAP bag with the CARLA bridge's topics and frames.

Topics (see the project contract): ``/clock``; ``/carla/ego_vehicle/odometry`` (20 Hz,
``map`` -> ``ego_vehicle``, twist in the vehicle frame); ``/carla/ego_vehicle/objects``
(20 Hz ObjectArray in ``map``, ego excluded, pose at the bottom centre of the box, twist
in the map frame); ``/carla/ego_vehicle/lidar`` (10 Hz, ``ego_vehicle/lidar``, x y z
intensity float32); ``/carla/ego_vehicle/detections3d`` (10 Hz, sensor frame, objects
with at least ``min_hits`` LiDAR returns); ``/carla/ego_vehicle/waypoints`` (once,
TRANSIENT_LOCAL). The ego frame origin is the ego's footprint centre on the ground; the
LiDAR sits ``mount_height`` above it with no rotation.

The bag is written to a temporary folder beside the target and renamed into place only
when complete, so a failure never leaves a partial bag behind.
"""

from __future__ import annotations

import math
import os
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import StoragePlugin, Writer

from importance_node.bagio import typestore
from importance_node.scenes.lidar import LidarModel, boxes_to_sensor
from importance_node.scenes.messages import BagWriter, Frame, Sweep, message_time, sensor_pose

TOPIC_CLOCK = "/clock"
TOPIC_LIDAR = "/carla/ego_vehicle/lidar"
TOPIC_ODOM = "/carla/ego_vehicle/odometry"
TOPIC_OBJECTS = "/carla/ego_vehicle/objects"
TOPIC_DETECTIONS = "/carla/ego_vehicle/detections3d"
TOPIC_ROUTE = "/carla/ego_vehicle/waypoints"


def _qos(durability: QosDurability) -> list[Qos]:
    zero = QosTime(0, 0)
    return [
        Qos(
            QosHistory.KEEP_LAST,
            10,
            QosReliability.RELIABLE,
            durability,
            zero,
            zero,
            QosLiveliness.AUTOMATIC,
            zero,
            False,
        )
    ]


def scan(frame: Frame, lidar: LidarModel, rng: np.random.Generator) -> Sweep:
    """Cast one sweep from the frame's ego pose against every actor's box."""
    boxes = np.array([a.box() for a in frame.actors]).reshape(-1, 7)
    local = boxes_to_sensor(boxes, sensor_pose(frame.ego, lidar.config.mount_height))
    points, hit = lidar.scan_with_hits(local, rng)
    counts = np.bincount(hit[hit >= 0], minlength=len(frame.actors))
    return Sweep(
        frame.stamp_ns, points, {a.sumo_id: int(counts[i]) for i, a in enumerate(frame.actors)}
    )


def write_bag(
    path: Path,
    frames: Sequence[Frame],
    sweeps: Sequence[Sweep],
    route: npt.NDArray[np.float64],
    ids: dict[str, int],
    min_hits: int,
    mount_height: float,
) -> None:
    """Write the clip to the bag folder ``path`` atomically.

    :raises FileExistsError: when ``path`` exists.
    """
    if path.exists():
        raise FileExistsError(f"bag {path} already exists")
    # The bag is built as <parent>/.partial-<pid>/<name>/ so that its storage file already
    # has its final name (rosbags names it after the folder), then renamed into place.
    staging = path.parent / f".partial-{os.getpid()}"
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir(parents=True)
    try:
        _write(staging / path.name, frames, sweeps, route, BagWriter(ids, min_hits, mount_height))
        os.replace(staging / path.name, path)
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def _write(
    path: Path,
    frames: Sequence[Frame],
    sweeps: Sequence[Sweep],
    route: npt.NDArray[np.float64],
    bw: BagWriter,
) -> None:
    store = typestore()
    by_stamp = {s.stamp_ns: s for s in sweeps}
    volatile, latched = _qos(QosDurability.VOLATILE), _qos(QosDurability.TRANSIENT_LOCAL)
    age: dict[str, int] = {}
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {
            name: w.add_connection(topic, mtype, typestore=store, offered_qos_profiles=q)
            for name, topic, mtype, q in (
                ("clock", TOPIC_CLOCK, "rosgraph_msgs/msg/Clock", volatile),
                ("route", TOPIC_ROUTE, "nav_msgs/msg/Path", latched),
                ("odom", TOPIC_ODOM, "nav_msgs/msg/Odometry", volatile),
                ("objects", TOPIC_OBJECTS, "derived_object_msgs/msg/ObjectArray", volatile),
                ("lidar", TOPIC_LIDAR, "sensor_msgs/msg/PointCloud2", volatile),
                ("dets", TOPIC_DETECTIONS, "vision_msgs/msg/Detection3DArray", volatile),
            )
        }

        def put(name: str, stamp: int, msg: Any) -> None:
            w.write(conns[name], stamp, store.serialize_cdr(msg, msg.__msgtype__))

        clock_t = store.types["rosgraph_msgs/msg/Clock"]
        for i, f in enumerate(frames):
            put("clock", f.stamp_ns, clock_t(clock=message_time(store.types, f.stamp_ns)))
            if i == 0:
                put("route", f.stamp_ns, bw.route(f.stamp_ns, route))
            put("odom", f.stamp_ns, bw.odometry(f, _yaw_rate(frames, i)))
            put("objects", f.stamp_ns, bw.objects(f, age))
            sweep = by_stamp.get(f.stamp_ns)
            if sweep is not None:
                put("lidar", f.stamp_ns, bw.cloud(sweep))
                put("dets", f.stamp_ns, bw.detections(f, sweep))


def _yaw_rate(frames: Sequence[Frame], i: int) -> float:
    """Backward-difference yaw rate [rad/s]; forward difference for the first frame."""
    if len(frames) < 2:
        return 0.0
    a, b = (frames[0], frames[1]) if i == 0 else (frames[i - 1], frames[i])
    dt = (b.stamp_ns - a.stamp_ns) * 1e-9
    dyaw = math.atan2(math.sin(b.ego.yaw - a.ego.yaw), math.cos(b.ego.yaw - a.ego.yaw))
    return dyaw / dt if dt > 0 else 0.0
