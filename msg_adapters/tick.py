"""The latest synchronised messages -> one :class:`TickInput` (used live and offline).

:func:`prepare_tick` is the single place where a LiDAR sweep, an object list, an odometry
message and an optional route become the estimator's input, so the node and the offline
replay cannot drift apart.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from importance_node.core.settings import NodeSettings
from importance_node.core.types import InvalidInputError, Objects, TickInput
from msg_adapters.detections import FramedObjects, get_adapter
from msg_adapters.frames import FrameGraph, RigidTransform, UnknownFrameError
from msg_adapters.odometry import ego_frame_transform, ego_state_from_odometry
from msg_adapters.path import polyline_from_path
from msg_adapters.pointcloud import read_points
from msg_adapters.time import header_ns


def _default_mount() -> RigidTransform:
    return RigidTransform.from_xyz_rpy([0.0, 0.0, 2.4], [0.0, 0.0, 0.0])


@dataclass(frozen=True)
class TickConfig:
    """How messages are interpreted.

    :param detections_type: detection adapter name (see :mod:`msg_adapters.detections`).
    :param lidar_frame: frame id of the LiDAR.
    :param lidar_mount: transform LiDAR -> ego frame (the mounting pose of the sensor).
    :param ego_frame: name of the ego frame; ``""`` = the odometry's ``child_frame_id``.
    :param ego_frame_aliases: other names accepted for the ego frame.
    :param intensity: pass the LiDAR intensity column on when the cloud has one.
    """

    detections_type: str = "derived_object_msgs"
    lidar_frame: str = "ego_vehicle/lidar"
    lidar_mount: RigidTransform = field(default_factory=_default_mount)
    ego_frame: str = ""
    ego_frame_aliases: tuple[str, ...] = ()
    intensity: bool = True

    @staticmethod
    @functools.lru_cache(maxsize=4)  # the node asks once per tick; settings rarely change
    def of(settings: NodeSettings) -> TickConfig:
        """The interpretation the node's parameters ask for (``lidar.*``, ``ego_frame``)."""
        return TickConfig(
            detections_type=settings.detections_type,
            lidar_frame=settings.lidar_frame,
            lidar_mount=RigidTransform.from_xyz_rpy(
                settings.lidar_mount_xyz, settings.lidar_mount_rpy
            ),
            ego_frame=settings.ego_frame,
            intensity=settings.use_intensity,
        )


@dataclass(frozen=True)
class PreparedTick:
    """A tick input plus what the adapters noticed.

    :param tick: the estimator input.
    :param ego_frame: frame id of the ego frame (the frame of every output).
    :param notes: objects or route data left out, with reasons.
    :param nonfinite_points: LiDAR points dropped because a coordinate was NaN/Inf.
    """

    tick: TickInput
    ego_frame: str
    notes: tuple[str, ...] = ()
    nonfinite_points: int = 0


def frame_graph(odom: Any, config: TickConfig) -> FrameGraph:
    """Frames resolvable at this tick, from the odometry and the static LiDAR mount."""
    ego_frame = config.ego_frame or odom.child_frame_id
    if not ego_frame:
        raise InvalidInputError("odometry has an empty child_frame_id and ego_frame is unset")
    # The odometry's child frame *is* the ego frame, whatever name the outputs use.
    aliases = (*config.ego_frame_aliases, odom.child_frame_id)
    return FrameGraph(
        ego_frame=ego_frame,
        world_frame=odom.header.frame_id,
        world_to_ego=ego_frame_transform(ego_state_from_odometry(odom)),
        sensors={config.lidar_frame: config.lidar_mount},
        aliases=tuple(a for a in aliases if a),
    )


def _points(cloud: Any, graph: FrameGraph, config: TickConfig) -> tuple[np.ndarray, int]:
    try:
        transform = graph.to_ego(cloud.header.frame_id)
    except UnknownFrameError:
        read_points(cloud, intensity=config.intensity)  # a malformed cloud says so first
        raise
    if transform.is_identity():
        return read_points(cloud, intensity=config.intensity)
    if np.array_equal(transform.rotation, np.eye(3)):
        # A mount without rotation: the shift is added while the cloud is read
        # (bit for bit ``transform.apply``).
        return read_points(cloud, intensity=config.intensity, shift=transform.translation)
    points, dropped = read_points(cloud, intensity=config.intensity)
    if len(points):
        points[:, :3] = transform.apply(points[:, :3])
    return points, dropped


def _route(route: Any, graph: FrameGraph, notes: list[str]) -> np.ndarray | None:
    xy = polyline_from_path(route)
    if len(xy) < 2:
        notes.append(f"route ignored: {len(xy)} finite distinct poses (need 2)")
        return None
    try:
        to_frame = graph.to_ego(route.header.frame_id)
    except UnknownFrameError as err:
        notes.append(f"route ignored: {err}")
        return None
    to_world = graph.world_to_ego.inverse().compose(to_frame)
    if to_world.is_identity():
        return xy
    return to_world.apply(np.column_stack([xy, np.zeros(len(xy))]))[:, :2]


def prepare_tick(
    cloud: Any, objects_msg: Any | None, odom: Any, route: Any | None, config: TickConfig
) -> PreparedTick:
    """Build the tick for one LiDAR sweep.

    :param cloud: ``sensor_msgs/PointCloud2``; its stamp is the tick's stamp.
    :param objects_msg: message of the configured detections type, the
        :class:`FramedObjects` its adapter read from its bytes, or None (no objects).
    :param odom: ``nav_msgs/Odometry`` nearest to the sweep.
    :param route: ``nav_msgs/Path`` or None.
    :raises InvalidInputError: malformed cloud or odometry, or a frame that cannot be
        resolved (:class:`~msg_adapters.frames.UnknownFrameError`).
    """
    notes: list[str] = []
    graph = frame_graph(odom, config)
    points, dropped = _points(cloud, graph, config)
    if dropped:
        notes.append(f"{dropped} LiDAR points with NaN/Inf coordinates dropped")
    objects = Objects.empty()
    if objects_msg is None:
        notes.append("no objects message: tick has no objects")
    else:
        framed = (
            objects_msg
            if isinstance(objects_msg, FramedObjects)
            else get_adapter(config.detections_type).convert(objects_msg)
        )
        objects = framed.to_ego(graph.to_ego(framed.frame_id))
        notes.extend(framed.rejected)
    tick = TickInput(
        stamp_ns=header_ns(cloud),
        points=points,
        ego=ego_state_from_odometry(odom),
        objects=objects,
        route=None if route is None else _route(route, graph, notes),
    )
    return PreparedTick(tick, graph.ego_frame, tuple(notes), dropped)
