"""Messages as the CARLA ROS bridge publishes them, and a rosbag2 (MCAP) writer for them.

Topics, frames and rates follow the project's bag contract (``COMMON.md``):
``/clock``, ``/carla/ego_vehicle/odometry`` (``map`` -> ``ego_vehicle``, twist in the
vehicle frame, 20 Hz), ``/carla/ego_vehicle/objects`` (``map``, ego excluded, pose = the
box bottom centre, twist linear in ``map``, BOX shape with full sizes, 20 Hz; a vehicle's
CARLA origin is its bottom centre, a walker's origin is its box centre, so walkers are
published ``height/2`` lower than the bridge would, to keep the project's bottom-centre
contract), ``/carla/ego_vehicle/lidar`` (``ego_vehicle/lidar``, x, y, z,
intensity float32, 10 Hz), ``/carla/ego_vehicle/detections3d`` (``ego_vehicle/lidar``,
10 Hz) and ``/carla/ego_vehicle/waypoints`` (``map``, once, TRANSIENT_LOCAL).
"""

from __future__ import annotations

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

FloatArray = npt.NDArray[np.float64]

TOPICS: dict[str, str] = {
    "/clock": "rosgraph_msgs/msg/Clock",
    "/carla/ego_vehicle/odometry": "nav_msgs/msg/Odometry",
    "/carla/ego_vehicle/objects": "derived_object_msgs/msg/ObjectArray",
    "/carla/ego_vehicle/lidar": "sensor_msgs/msg/PointCloud2",
    "/carla/ego_vehicle/detections3d": "vision_msgs/msg/Detection3DArray",
    "/carla/ego_vehicle/waypoints": "nav_msgs/msg/Path",
}
LATCHED = frozenset({"/carla/ego_vehicle/waypoints"})
MAP_FRAME = "map"
EGO_FRAME = "ego_vehicle"
LIDAR_FRAME = "ego_vehicle/lidar"
_FLOAT32 = 7  # sensor_msgs/PointField FLOAT32


def _qos(latched: bool) -> Qos:
    zero = QosTime(sec=0, nsec=0)
    return Qos(
        history=QosHistory.KEEP_LAST,
        depth=1 if latched else 10,
        reliability=QosReliability.RELIABLE,
        durability=QosDurability.TRANSIENT_LOCAL if latched else QosDurability.VOLATILE,
        deadline=zero,
        lifespan=zero,
        liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=zero,
        avoid_ros_namespace_conventions=False,
    )


class Msgs:
    """Constructors for the message types of the bag, from :func:`typestore`."""

    def __init__(self) -> None:
        self.t = typestore().types

    def header(self, stamp_ns: int, frame: str) -> Any:
        sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
        stamp = self.t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec)
        return self.t["std_msgs/msg/Header"](stamp=stamp, frame_id=frame)

    def vector(self, v: FloatArray) -> Any:
        return self.t["geometry_msgs/msg/Vector3"](x=float(v[0]), y=float(v[1]), z=float(v[2]))

    def pose(self, position: FloatArray, quat: FloatArray) -> Any:
        t = self.t
        p = t["geometry_msgs/msg/Point"](
            x=float(position[0]), y=float(position[1]), z=float(position[2])
        )
        q = t["geometry_msgs/msg/Quaternion"](
            x=float(quat[0]), y=float(quat[1]), z=float(quat[2]), w=float(quat[3])
        )
        return t["geometry_msgs/msg/Pose"](position=p, orientation=q)

    def twist(self, linear: FloatArray, angular: FloatArray) -> Any:
        return self.t["geometry_msgs/msg/Twist"](
            linear=self.vector(linear), angular=self.vector(angular)
        )

    def clock(self, stamp_ns: int) -> Any:
        return self.t["rosgraph_msgs/msg/Clock"](clock=self.header(stamp_ns, "").stamp)

    def odometry(self, stamp_ns: int, pose: Any, twist: Any) -> Any:
        t = self.t
        return t["nav_msgs/msg/Odometry"](
            header=self.header(stamp_ns, MAP_FRAME),
            child_frame_id=EGO_FRAME,
            pose=t["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
            twist=t["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36)),
        )

    def obj(
        self,
        stamp_ns: int,
        actor_id: int,
        pose: Any,
        twist: Any,
        accel: FloatArray,
        size: FloatArray,
        classification: int,
        age: int,
    ) -> Any:
        t = self.t
        return t["derived_object_msgs/msg/Object"](
            header=self.header(stamp_ns, MAP_FRAME),
            id=int(actor_id),
            detection_level=0,  # the bridge never sets it (OBJECT_DETECTED)
            object_classified=True,
            pose=pose,
            twist=twist,
            accel=t["geometry_msgs/msg/Accel"](
                linear=self.vector(accel), angular=self.vector(np.zeros(3))
            ),
            polygon=t["geometry_msgs/msg/Polygon"](points=[]),
            shape=t["shape_msgs/msg/SolidPrimitive"](
                type=1,
                dimensions=np.asarray(size, dtype=np.float64),
                polygon=t["geometry_msgs/msg/Polygon"](points=[]),
            ),
            classification=int(classification),
            classification_certainty=255,
            classification_age=int(age),
        )

    def object_array(self, stamp_ns: int, objects: list[Any]) -> Any:
        return self.t["derived_object_msgs/msg/ObjectArray"](
            header=self.header(stamp_ns, MAP_FRAME), objects=objects
        )

    def cloud(self, stamp_ns: int, points: npt.NDArray[np.float32]) -> Any:
        t = self.t
        fields = [
            t["sensor_msgs/msg/PointField"](name=n, offset=4 * i, datatype=_FLOAT32, count=1)
            for i, n in enumerate(("x", "y", "z", "intensity"))
        ]
        data = np.ascontiguousarray(points, dtype="<f4").reshape(-1, 4)
        return t["sensor_msgs/msg/PointCloud2"](
            header=self.header(stamp_ns, LIDAR_FRAME),
            height=1,
            width=data.shape[0],
            fields=fields,
            is_bigendian=False,
            point_step=16,
            row_step=16 * data.shape[0],
            data=data.view(np.uint8).reshape(-1),
            is_dense=False,
        )

    def detection(
        self, stamp_ns: int, actor_id: int, class_id: str, pose: Any, size: FloatArray
    ) -> Any:
        t = self.t
        hypothesis = t["vision_msgs/msg/ObjectHypothesisWithPose"](
            hypothesis=t["vision_msgs/msg/ObjectHypothesis"](class_id=class_id, score=1.0),
            pose=t["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
        )
        return t["vision_msgs/msg/Detection3D"](
            header=self.header(stamp_ns, LIDAR_FRAME),
            results=[hypothesis],
            bbox=t["vision_msgs/msg/BoundingBox3D"](center=pose, size=self.vector(size)),
            id=str(int(actor_id)),
        )

    def detection_array(self, stamp_ns: int, detections: list[Any]) -> Any:
        return self.t["vision_msgs/msg/Detection3DArray"](
            header=self.header(stamp_ns, LIDAR_FRAME), detections=detections
        )

    def path(self, stamp_ns: int, xy: FloatArray) -> Any:
        t = self.t
        quat = np.array([0.0, 0.0, 0.0, 1.0])
        poses = [
            t["geometry_msgs/msg/PoseStamped"](
                header=self.header(0, ""), pose=self.pose(np.r_[p, 0.0], quat)
            )
            for p in np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        ]
        return t["nav_msgs/msg/Path"](header=self.header(stamp_ns, MAP_FRAME), poses=poses)


class BagWriter:
    """Writes the contract topics into a new rosbag2 folder (MCAP, metadata v9).

    Use as a context manager; :meth:`write` serialises and records one message.

    :param path: bag folder to create; it must not exist.
    """

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.msgs = Msgs()
        self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self._connections: dict[str, Any] = {}

    def __enter__(self) -> BagWriter:
        self._writer.open()
        store = typestore()
        for topic, msgtype in TOPICS.items():
            self._connections[topic] = self._writer.add_connection(
                topic, msgtype, typestore=store, offered_qos_profiles=[_qos(topic in LATCHED)]
            )
        return self

    def __exit__(self, *exc: object) -> None:
        self._writer.close()

    def write(self, topic: str, stamp_ns: int, message: Any) -> None:
        raw = typestore().serialize_cdr(message, TOPICS[topic])
        self._writer.write(self._connections[topic], int(stamp_ns), raw)
