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
from dataclasses import dataclass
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
from importance_node.scenes.sim import ActorState

TOPIC_CLOCK = "/clock"
TOPIC_LIDAR = "/carla/ego_vehicle/lidar"
TOPIC_ODOM = "/carla/ego_vehicle/odometry"
TOPIC_OBJECTS = "/carla/ego_vehicle/objects"
TOPIC_DETECTIONS = "/carla/ego_vehicle/detections3d"
TOPIC_ROUTE = "/carla/ego_vehicle/waypoints"
FRAME_MAP = "map"
FRAME_EGO = "ego_vehicle"
FRAME_LIDAR = "ego_vehicle/lidar"

# derived_object_msgs classification per Detection3D class id
CLASSIFICATION = {"pedestrian": 4, "bicycle": 5, "car": 6, "truck": 7, "motorcycle": 8, "bus": 9}


@dataclass(frozen=True)
class Frame:
    """One simulation step of a clip: time, ego, the objects around it, and a LiDAR flag."""

    stamp_ns: int
    ego: ActorState
    actors: tuple[ActorState, ...]
    lidar: bool


@dataclass
class Sweep:
    """A LiDAR sweep and per object id the number of returns on it."""

    stamp_ns: int
    points: npt.NDArray[np.float32]
    hits: dict[str, int]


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


def _time(t: Any, ns: int) -> Any:
    return t["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def _header(t: Any, ns: int, frame: str) -> Any:
    return t["std_msgs/msg/Header"](stamp=_time(t, ns), frame_id=frame)


def _pose(t: Any, x: float, y: float, z: float, yaw: float) -> Any:
    q = t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))
    return t["geometry_msgs/msg/Pose"](
        position=t["geometry_msgs/msg/Point"](x=x, y=y, z=z), orientation=q
    )


def _vec(t: Any, x: float = 0.0, y: float = 0.0, z: float = 0.0) -> Any:
    return t["geometry_msgs/msg/Vector3"](x=x, y=y, z=z)


def sensor_pose(ego: ActorState, mount_height: float) -> tuple[float, float, float, float]:
    """World pose ``(x, y, z, yaw)`` of the LiDAR on the ego."""
    return ego.x, ego.y, ego.z + mount_height, ego.yaw


def scan(frame: Frame, lidar: LidarModel, rng: np.random.Generator) -> Sweep:
    """Cast one sweep from the frame's ego pose against every actor's box."""
    boxes = np.array([a.box() for a in frame.actors]).reshape(-1, 7)
    local = boxes_to_sensor(boxes, sensor_pose(frame.ego, lidar.config.mount_height))
    points, hit = lidar.scan_with_hits(local, rng)
    counts = np.bincount(hit[hit >= 0], minlength=len(frame.actors))
    return Sweep(
        frame.stamp_ns, points, {a.sumo_id: int(counts[i]) for i, a in enumerate(frame.actors)}
    )


class BagWriter:
    """Builds the messages of one clip and writes them in time order."""

    def __init__(self, ids: dict[str, int], min_hits: int, mount_height: float) -> None:
        self.t = typestore().types
        self.ids = ids
        self.min_hits = min_hits
        self.mount_height = mount_height

    def odometry(self, frame: Frame, yaw_rate: float) -> Any:
        t, e = self.t, frame.ego
        twist = t["geometry_msgs/msg/Twist"](linear=_vec(t, e.speed), angular=_vec(t, z=yaw_rate))
        return t["nav_msgs/msg/Odometry"](
            header=_header(t, frame.stamp_ns, FRAME_MAP),
            child_frame_id=FRAME_EGO,
            pose=t["geometry_msgs/msg/PoseWithCovariance"](
                pose=_pose(t, e.x, e.y, e.z, e.yaw), covariance=np.zeros(36)
            ),
            twist=t["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36)),
        )

    def objects(self, frame: Frame, age: dict[str, int]) -> Any:
        t = self.t
        out = []
        for a in frame.actors:
            age[a.sumo_id] = age.get(a.sumo_id, 0) + 1
            vx, vy = a.velocity()
            out.append(
                t["derived_object_msgs/msg/Object"](
                    header=_header(t, frame.stamp_ns, FRAME_MAP),
                    id=self.ids[a.sumo_id],
                    detection_level=0,
                    object_classified=True,
                    pose=_pose(t, a.x, a.y, a.z, a.yaw),
                    twist=t["geometry_msgs/msg/Twist"](linear=_vec(t, vx, vy), angular=_vec(t)),
                    accel=t["geometry_msgs/msg/Accel"](linear=_vec(t), angular=_vec(t)),
                    polygon=t["geometry_msgs/msg/Polygon"](points=[]),
                    shape=t["shape_msgs/msg/SolidPrimitive"](
                        type=1,
                        dimensions=np.array([a.length, a.width, a.height]),
                        polygon=t["geometry_msgs/msg/Polygon"](points=[]),
                    ),
                    classification=CLASSIFICATION.get(a.kind, 0),
                    classification_certainty=255,
                    classification_age=age[a.sumo_id],
                )
            )
        return t["derived_object_msgs/msg/ObjectArray"](
            header=_header(t, frame.stamp_ns, FRAME_MAP), objects=out
        )

    def cloud(self, sweep: Sweep) -> Any:
        t = self.t
        fields = [
            t["sensor_msgs/msg/PointField"](name=n, offset=4 * i, datatype=7, count=1)
            for i, n in enumerate(("x", "y", "z", "intensity"))
        ]
        n = sweep.points.shape[0]
        data = np.ascontiguousarray(sweep.points, dtype="<f4").view(np.uint8).reshape(-1)
        return t["sensor_msgs/msg/PointCloud2"](
            header=_header(t, sweep.stamp_ns, FRAME_LIDAR),
            height=1,
            width=n,
            fields=fields,
            is_bigendian=False,
            point_step=16,
            row_step=16 * n,
            data=data,
            is_dense=False,
        )

    def detections(self, frame: Frame, sweep: Sweep) -> Any:
        t = self.t
        pose = sensor_pose(frame.ego, self.mount_height)
        dets = []
        for a in frame.actors:
            if sweep.hits.get(a.sumo_id, 0) < self.min_hits:
                continue
            x, y, z, length, width, height, yaw = boxes_to_sensor(a.box()[None, :], pose)[0]
            hyp = t["vision_msgs/msg/ObjectHypothesisWithPose"](
                hypothesis=t["vision_msgs/msg/ObjectHypothesis"](class_id=a.kind, score=1.0),
                pose=t["geometry_msgs/msg/PoseWithCovariance"](
                    pose=_pose(t, x, y, z, yaw), covariance=np.zeros(36)
                ),
            )
            dets.append(
                t["vision_msgs/msg/Detection3D"](
                    header=_header(t, frame.stamp_ns, FRAME_LIDAR),
                    results=[hyp],
                    bbox=t["vision_msgs/msg/BoundingBox3D"](
                        center=_pose(t, x, y, z, yaw), size=_vec(t, length, width, height)
                    ),
                    id=str(self.ids[a.sumo_id]),
                )
            )
        return t["vision_msgs/msg/Detection3DArray"](
            header=_header(t, frame.stamp_ns, FRAME_LIDAR), detections=dets
        )

    def route(self, stamp_ns: int, route: npt.NDArray[np.float64]) -> Any:
        t = self.t
        poses = []
        for i, (x, y) in enumerate(route):
            j = min(i + 1, len(route) - 1)
            k = j - 1 if j == i else i
            yaw = math.atan2(route[j][1] - route[k][1], route[j][0] - route[k][0])
            poses.append(
                t["geometry_msgs/msg/PoseStamped"](
                    header=_header(t, 0, ""), pose=_pose(t, float(x), float(y), 0.0, yaw)
                )
            )
        return t["nav_msgs/msg/Path"](header=_header(t, stamp_ns, FRAME_MAP), poses=poses)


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
    tmp = path.with_name(f".{path.name}.partial-{os.getpid()}")
    shutil.rmtree(tmp, ignore_errors=True)
    try:
        _write(tmp, frames, sweeps, route, BagWriter(ids, min_hits, mount_height))
        os.replace(tmp, path)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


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
            put("clock", f.stamp_ns, clock_t(clock=_time(store.types, f.stamp_ns)))
            if i == 0:
                put("route", f.stamp_ns, bw.route(f.stamp_ns, route))
            put("odom", f.stamp_ns, bw.odometry(f, _yaw_rate(frames, i)))
            put("objects", f.stamp_ns, bw.objects(f, age))
            sweep = by_stamp.get(f.stamp_ns)
            if sweep is not None:
                put("lidar", f.stamp_ns, bw.cloud(sweep))
                put("dets", f.stamp_ns, bw.detections(f, sweep))


def _yaw_rate(frames: Sequence[Frame], i: int) -> float:
    """Backward-difference yaw rate [rad/s] (0 for the first frame)."""
    if i == 0:
        return 0.0
    a, b = frames[i - 1], frames[i]
    dt = (b.stamp_ns - a.stamp_ns) * 1e-9
    dyaw = math.atan2(math.sin(b.ego.yaw - a.ego.yaw), math.cos(b.ego.yaw - a.ego.yaw))
    return dyaw / dt if dt > 0 else 0.0
