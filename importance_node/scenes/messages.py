"""ROS messages of one clip frame, built with the project's rosbags type store.

Frames and conventions as the CARLA bridge: odometry in ``map`` with the twist in the
vehicle frame; objects in ``map`` with the pose at the bottom centre of the box and the
twist in the map frame; detections and clouds in the LiDAR frame ``ego_vehicle/lidar``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from importance_node.bagio import typestore
from importance_node.scenes.lidar import boxes_to_sensor
from importance_node.scenes.sim import ActorState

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


def message_time(t: Any, ns: int) -> Any:
    return t["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def _header(t: Any, ns: int, frame: str) -> Any:
    return t["std_msgs/msg/Header"](stamp=message_time(t, ns), frame_id=frame)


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
