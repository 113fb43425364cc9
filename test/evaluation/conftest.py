"""A tiny synthetic labelled bag (CARLA bridge topics) for the evaluation tests.

One ego driving straight at 8 m/s in a 1 s clip (10 LiDAR sweeps, 20 Hz odometry and
objects), a car slowly ahead in the ego lane, a car in the next lane, a parked car behind
and a pedestrian on the kerb. LiDAR points sample the ground and the object boxes.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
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
from importance_node.evaluation.labels import LabelRow, write_labels

START_NS = 5_000_000_000
EGO_SPEED = 8.0
EGO_YAW = 0.3
EGO_START = np.array([100.0, 50.0])
# id, class (derived_object_msgs), label class, ego-frame start x, y, speed along ego x,
# length, width, height, marks of 5
OBJECTS = [
    (11, 6, "vehicle", 18.0, 0.0, 4.0, 4.5, 1.9, 1.5, 5),
    (12, 6, "vehicle", 10.0, 3.5, 8.0, 4.5, 1.9, 1.5, 2),
    (13, 6, "vehicle", -12.0, -3.5, 0.0, 4.5, 1.9, 1.5, 0),
    (14, 4, "pedestrian", 9.0, -5.0, 0.0, 0.6, 0.6, 1.8, 4),
    (15, 6, "unknown", 40.0, 7.0, 0.0, 4.5, 1.9, 1.5, 1),
]


def _qos(durability: QosDurability) -> list[Qos]:
    zero = QosTime(sec=0, nsec=0)
    return [Qos(QosHistory.KEEP_LAST, 1, QosReliability.RELIABLE, durability, zero, zero,
                QosLiveliness.AUTOMATIC, zero, False)]  # fmt: skip


def _header(ts, ns: int, frame: str):
    t = ts.types
    return t["std_msgs/msg/Header"](
        stamp=t["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9),
        frame_id=frame,
    )


def _pose(ts, x: float, y: float, z: float, yaw: float):
    t = ts.types
    return t["geometry_msgs/msg/Pose"](
        position=t["geometry_msgs/msg/Point"](x=x, y=y, z=z),
        orientation=t["geometry_msgs/msg/Quaternion"](
            x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2)
        ),
    )


def _vec(ts, x=0.0, y=0.0, z=0.0):
    return ts.types["geometry_msgs/msg/Vector3"](x=x, y=y, z=z)


def _world(ego_xy, local_x: float, local_y: float) -> tuple[float, float]:
    c, s = math.cos(EGO_YAW), math.sin(EGO_YAW)
    return ego_xy[0] + c * local_x - s * local_y, ego_xy[1] + s * local_x + c * local_y


def _state(time_s: float):
    """Ego world xy and object ego-start-relative positions at ``time_s``."""
    ego_local = EGO_SPEED * time_s
    ego_xy = _world(EGO_START, ego_local, 0.0)
    objs = [(o, o[3] + o[5] * time_s, o[4]) for o in OBJECTS]
    return ego_local, ego_xy, objs


def _odometry(ts, ns: int, time_s: float):
    t = ts.types
    _, (x, y), _ = _state(time_s)
    return t["nav_msgs/msg/Odometry"](
        header=_header(ts, ns, "map"), child_frame_id="ego_vehicle",
        pose=t["geometry_msgs/msg/PoseWithCovariance"](pose=_pose(ts, x, y, 0.0, EGO_YAW),
                                                        covariance=np.zeros(36)),
        twist=t["geometry_msgs/msg/TwistWithCovariance"](
            twist=t["geometry_msgs/msg/Twist"](linear=_vec(ts, EGO_SPEED), angular=_vec(ts)),
            covariance=np.zeros(36)),
    )  # fmt: skip


def _objects(ts, ns: int, time_s: float):
    t = ts.types
    _, _, objs = _state(time_s)
    items = []
    for (oid, cls, _, _, _, speed, length, width, height, _), lx, ly in objs:
        wx, wy = _world(EGO_START, lx, ly)
        items.append(t["derived_object_msgs/msg/Object"](
            header=_header(ts, ns, "map"), id=oid, detection_level=1, object_classified=True,
            pose=_pose(ts, wx, wy, 0.0, EGO_YAW),
            twist=t["geometry_msgs/msg/Twist"](
                linear=_vec(ts, speed * math.cos(EGO_YAW), speed * math.sin(EGO_YAW)),
                angular=_vec(ts)),
            accel=t["geometry_msgs/msg/Accel"](linear=_vec(ts), angular=_vec(ts)),
            polygon=t["geometry_msgs/msg/Polygon"](points=[]),
            shape=t["shape_msgs/msg/SolidPrimitive"](
                type=1, dimensions=np.array([length, width, height]),
                polygon=t["geometry_msgs/msg/Polygon"](points=[])),
            classification=cls, classification_certainty=255, classification_age=1,
        ))  # fmt: skip
    return t["derived_object_msgs/msg/ObjectArray"](header=_header(ts, ns, "map"), objects=items)


def _cloud(ts, ns: int, time_s: float, rng: np.random.Generator):
    ego_local, _, objs = _state(time_s)
    ground = np.c_[rng.uniform(-30, 60, 3000), rng.uniform(-20, 20, 3000), np.zeros(3000)]
    parts = [ground]
    for o, lx, ly in objs:
        _, _, _, _, _, _, length, width, height, _ = o
        n = 150
        box = np.c_[rng.uniform(-length / 2, length / 2, n), rng.uniform(-width / 2, width / 2, n),
                    rng.uniform(0.2, height, n)]  # fmt: skip
        parts.append(box + np.array([lx - ego_local, ly, 0.0]))
    pts = np.vstack(parts)
    pts[:, 2] -= 2.4  # into the LiDAR frame (mounted 2.4 m above the ego origin)
    cloud = np.c_[pts, np.ones(len(pts))].astype(np.float32)
    t = ts.types
    field = t["sensor_msgs/msg/PointField"]
    fields = [field(name=n, offset=4 * i, datatype=7, count=1)
              for i, n in enumerate(("x", "y", "z", "intensity"))]  # fmt: skip
    return t["sensor_msgs/msg/PointCloud2"](
        header=_header(ts, ns, "ego_vehicle/lidar"), height=1, width=len(cloud), fields=fields,
        is_bigendian=False, point_step=16, row_step=16 * len(cloud),
        data=cloud.view(np.uint8).reshape(-1), is_dense=True,
    )  # fmt: skip


def _route(ts, ns: int):
    t = ts.types
    poses = []
    for k in range(0, 200, 2):
        x, y = _world(EGO_START, float(k) - 10.0, 0.0)
        poses.append(t["geometry_msgs/msg/PoseStamped"](
            header=_header(ts, 0, ""), pose=_pose(ts, x, y, 0.0, EGO_YAW)))  # fmt: skip
    return t["nav_msgs/msg/Path"](header=_header(ts, ns, "map"), poses=poses)


def write_scene_bag(folder: Path, scene: str = "synthetic", sweeps: int = 10) -> Path:
    """Write ``folder/<scene>/`` and ``folder/<scene>.labels.csv``; return the bag path."""
    ts = typestore()
    bag = folder / scene
    rng = np.random.default_rng(0)
    topics = {
        "/carla/ego_vehicle/lidar": "sensor_msgs/msg/PointCloud2",
        "/carla/ego_vehicle/odometry": "nav_msgs/msg/Odometry",
        "/carla/ego_vehicle/objects": "derived_object_msgs/msg/ObjectArray",
        "/carla/ego_vehicle/waypoints": "nav_msgs/msg/Path",
    }
    last_sweep = START_NS
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conns = {
            name: writer.add_connection(name, kind, typestore=ts, offered_qos_profiles=_qos(
                QosDurability.TRANSIENT_LOCAL if "waypoints" in name else QosDurability.VOLATILE))
            for name, kind in topics.items()
        }  # fmt: skip

        def put(topic: str, ns: int, msg) -> None:
            writer.write(conns[topic], ns, ts.serialize_cdr(msg, topics[topic]))

        put("/carla/ego_vehicle/waypoints", START_NS, _route(ts, START_NS))
        for k in range(2 * sweeps):
            ns = START_NS + k * 50_000_000
            time_s = k * 0.05
            put("/carla/ego_vehicle/odometry", ns, _odometry(ts, ns, time_s))
            put("/carla/ego_vehicle/objects", ns, _objects(ts, ns, time_s))
            if k % 2 == 0:
                put("/carla/ego_vehicle/lidar", ns, _cloud(ts, ns, time_s, rng))
                last_sweep = ns
    rows = [LabelRow(scene, last_sweep, str(o[0]), o[2], o[9], 5) for o in OBJECTS]
    write_labels(folder / f"{scene}.labels.csv", rows)
    return bag


@pytest.fixture(scope="session")
def scene_bag(tmp_path_factory) -> Path:
    """A synthetic labelled bag shared by the tests (read only)."""
    return write_scene_bag(tmp_path_factory.mktemp("bags"))
