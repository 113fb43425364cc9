"""Rigid transforms and the frames the node can resolve without tf2.

There is no tf2 here, so exactly three kinds of frame are known:

* the **world frame**: the odometry's ``header.frame_id`` (``map`` for CARLA);
* the **ego frame**: the odometry's ``child_frame_id`` (``ego_vehicle``), or a configured
  name; its origin is the odometry pose, its axes are rotated by the odometry **yaw only**
  (x forward, y left, z up), so boxes keep upright yaw-only orientations;
* static **sensor frames** mounted on the ego (e.g. ``ego_vehicle/lidar``), from parameters.

Any other frame id raises :class:`UnknownFrameError`: it is reported, never guessed.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from importance_node.core.types import InvalidInputError

FloatArray = npt.NDArray[np.float64]


class UnknownFrameError(InvalidInputError):
    """A frame id the node has no transform for."""


def rotation_from_quaternion(x: float, y: float, z: float, w: float) -> FloatArray:
    """(3, 3) rotation matrix of a quaternion; it is normalised first.

    :raises InvalidInputError: for a non-finite or (near) zero quaternion.
    """
    q = np.array([x, y, z, w], dtype=np.float64)
    # np.linalg.norm's own formula for a float vector, sqrt(q . q), without its checks;
    # the rest in Python floats: the same IEEE operations as numpy's, a third of the time
    # (this runs once per object of every list).
    norm = math.sqrt(float(q.dot(q)))
    if not math.isfinite(norm) or norm < 1e-9:
        raise InvalidInputError(f"invalid quaternion {q.tolist()}")
    x, y, z, w = (float(v) / norm for v in q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def rotation_from_rpy(roll: float, pitch: float, yaw: float) -> FloatArray:
    """(3, 3) rotation ``Rz(yaw) @ Ry(pitch) @ Rx(roll)`` [rad] (ROS fixed-axis RPY)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]], dtype=np.float64)
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]], dtype=np.float64)
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]], dtype=np.float64)
    return rz @ ry @ rx


def yaw_from_rotation(rotation: FloatArray) -> float:
    """Heading [rad] of the rotated x axis projected onto the xy plane."""
    return math.atan2(float(rotation[1, 0]), float(rotation[0, 0]))


def yaw_from_quaternion(q: Any) -> float:
    """Heading [rad] of a ``geometry_msgs/Quaternion``."""
    return yaw_from_rotation(rotation_from_quaternion(q.x, q.y, q.z, q.w))


def quaternion_from_yaw(yaw: float) -> tuple[float, float, float, float]:
    """``(x, y, z, w)`` of a rotation by ``yaw`` [rad] about z."""
    return (0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0))


@dataclass(frozen=True)
class RigidTransform:
    """``p_target = rotation @ p_source + translation`` [m].

    :param rotation: (3, 3) rotation matrix.
    :param translation: (3,) translation [m].
    """

    rotation: FloatArray = field(default_factory=lambda: np.eye(3))
    translation: FloatArray = field(default_factory=lambda: np.zeros(3))

    @staticmethod
    def from_xyz_rpy(xyz: Any, rpy: Any) -> RigidTransform:
        """Transform from a translation [m] and roll, pitch, yaw [rad]."""
        t = np.asarray(xyz, dtype=np.float64).reshape(3)
        r = np.asarray(rpy, dtype=np.float64).reshape(3)
        if not (np.isfinite(t).all() and np.isfinite(r).all()):
            raise ValueError(f"non-finite transform xyz={t.tolist()} rpy={r.tolist()}")
        return RigidTransform(rotation_from_rpy(*r), t)

    @staticmethod
    def planar(x: float, y: float, z: float, yaw: float) -> RigidTransform:
        """Pose of a frame translated by ``(x, y, z)`` and rotated by ``yaw`` about z."""
        return RigidTransform(rotation_from_rpy(0.0, 0.0, yaw), np.array([x, y, z], float))

    def inverse(self) -> RigidTransform:
        rt = self.rotation.T
        return RigidTransform(rt, -rt @ self.translation)

    def compose(self, other: RigidTransform) -> RigidTransform:
        """``self @ other``: apply ``other`` first, then ``self``."""
        return RigidTransform(
            self.rotation @ other.rotation, self.rotation @ other.translation + self.translation
        )

    def apply(self, points: npt.ArrayLike) -> FloatArray:
        """Transform (N, 3) points; returns float64 (N, 3)."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if np.array_equal(self.rotation, np.eye(3)):
            # Exactly ``pts @ I + t``, without a (N, 3) x (3, 3) matmul: for a LiDAR cloud
            # that product took tens of ms (a BLAS call per cloud on a busy machine).
            shifted: FloatArray = pts + self.translation
            return shifted
        result: FloatArray = pts @ self.rotation.T + self.translation
        return result

    def is_identity(self) -> bool:
        return bool(np.array_equal(self.rotation, np.eye(3)) and not self.translation.any())

    @property
    def yaw(self) -> float:
        return yaw_from_rotation(self.rotation)


@dataclass(frozen=True)
class FrameGraph:
    """The frames one tick can resolve, all as transforms **into the ego frame**.

    :param ego_frame: name of the ego frame.
    :param world_frame: name of the world frame, or ``""`` when no odometry is known.
    :param world_to_ego: transform from world to ego coordinates.
    :param sensors: sensor frame id -> transform from that sensor frame to the ego frame.
    :param aliases: extra names of the ego frame (e.g. ``base_link``).
    """

    ego_frame: str
    world_frame: str = ""
    world_to_ego: RigidTransform = field(default_factory=RigidTransform)
    sensors: Mapping[str, RigidTransform] = field(default_factory=dict)
    aliases: tuple[str, ...] = ()

    def to_ego(self, frame_id: str) -> RigidTransform:
        """Transform from ``frame_id`` into the ego frame.

        :raises UnknownFrameError: for an empty or unknown frame id.
        """
        if frame_id and (frame_id == self.ego_frame or frame_id in self.aliases):
            return RigidTransform()
        if frame_id and frame_id == self.world_frame:
            return self.world_to_ego
        if frame_id in self.sensors:
            return self.sensors[frame_id]
        known = sorted({self.ego_frame, self.world_frame, *self.sensors, *self.aliases} - {""})
        raise UnknownFrameError(
            f"unknown frame {frame_id!r}: known frames are {known} (no tf2; configure the "
            "sensor mount or ego_frame parameters)"
        )
