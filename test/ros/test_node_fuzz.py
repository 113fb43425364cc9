# mypy: disallow-untyped-calls=False
"""A seeded, bounded fuzz of every input topic of the live node (real rclpy/DDS): malformed,
hostile and out-of-range messages mixed with good ones. At the end the node is alive, and
every LiDAR message it received is accounted for:
``received == ticked + rejected + skipped`` (nothing left waiting)."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest
import rclpy
from derived_object_msgs.msg import Object, ObjectArray
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message
from rclpy.utilities import try_shutdown
from ros_test_harness import Harness
from ros_test_scene import LIDAR, OBJECTS, ODOM, ROUTE, ego_at, objects_at
from sensor_msgs.msg import PointCloud2

from msg_adapters.detections.derived_objects import object_array_from_framed_objects
from msg_adapters.odometry import odometry_from_ego_state
from msg_adapters.path import path_from_polyline
from msg_adapters.pointcloud import pointcloud2_from_points
from msg_adapters.time import stamp_from_ns

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(180)]
SEED, ROUNDS = 20260512, 150
HUGE_POINTS = 100_000  # 1.6 MB: CI-friendly, still far beyond a 64 x 1024 sweep's rows
HUGE_OBJECTS = 3_000


@pytest.fixture(scope="module")
def harness() -> Iterator[Harness]:
    rclpy.init()
    h = Harness({"diagnostics_period": 0.2, "sync.max_wait": 0.15, "lidar.rate": 2.0,
                 "use_sim_time": False})  # fmt: skip
    yield h
    h.close()
    try_shutdown()


# -- hostile variants, one per kind; each gets the round's stamp and a generator ------------


def _cloud(h: Harness, stamp: int, rng: np.random.Generator) -> PointCloud2:
    kind = rng.integers(14)
    msg = h.good_cloud(stamp)
    if kind == 0:
        msg.data = msg.data[: int(rng.integers(len(msg.data)))]  # truncated
    elif kind == 1:
        msg.row_step = msg.point_step - 1  # row shorter than its points
    elif kind == 2:
        msg.height, msg.width = 7, msg.width  # more rows than data
    elif kind == 3:
        pts = np.frombuffer(bytes(msg.data), "<f4").reshape(-1, 4).copy()
        pts[rng.random(len(pts)) < 0.3, int(rng.integers(3))] = rng.choice([np.nan, np.inf])
        msg = pointcloud2_from_points(pts, "ego_vehicle/lidar", stamp)
    elif kind == 4:
        pts = rng.normal(0, 30, (HUGE_POINTS, 4)).astype(np.float32)
        msg = pointcloud2_from_points(pts, "ego_vehicle/lidar", stamp)
    elif kind == 5:
        msg.fields[int(rng.integers(4))].datatype = int(rng.choice([0, 9, 42, 255]))
    elif kind == 6:
        msg.fields = [msg.fields[0], msg.fields[0], msg.fields[1]]  # duplicate x, no z
    elif kind == 7:
        msg.header.frame_id = str(rng.choice(["", "velodyne", "map/../lidar"]))
    elif kind == 8:
        msg.point_step, msg.row_step = 0, 0
    elif kind == 9:
        msg.is_bigendian = True
    elif kind == 10:
        msg.header.stamp = stamp_from_ns(stamp + int(rng.choice([-5, 1e6])) * 1_000_000_000)
    elif kind == 11:
        msg.header.stamp.sec = -int(rng.integers(1, 1 << 31))
    elif kind == 12:
        msg.fields[0].offset = 1 << 20
    else:
        msg.width, msg.row_step = 0, 0  # empty
    return msg


def _raw_cloud(h: Harness, stamp: int, rng: np.random.Generator) -> bytes:
    raw = bytes(serialize_message(h.good_cloud(stamp)))
    if rng.random() < 0.5:
        return raw[: int(rng.integers(4, 64))]  # truncated CDR
    return bytes(rng.integers(0, 256, int(rng.integers(0, 200)), dtype=np.uint8))


def _odometry(_: Harness, stamp: int, rng: np.random.Generator) -> Odometry:
    msg = odometry_from_ego_state(ego_at(stamp), stamp, "map", "ego_vehicle")
    kind = rng.integers(6)
    if kind == 0:
        msg.pose.pose.position.x = float(rng.choice([math.nan, math.inf]))
    elif kind == 1:
        q = msg.pose.pose.orientation
        q.x = q.y = q.z = q.w = 0.0  # not a rotation
    elif kind == 2:
        msg.pose.pose.orientation.w = math.nan
    elif kind == 3:
        msg.child_frame_id = ""
    elif kind == 4:
        msg.header.stamp = stamp_from_ns(stamp - 3_000_000_000)
    else:
        msg.twist.twist.linear.x = 1e308 * 10
    return msg


def _objects(_: Harness, stamp: int, rng: np.random.Generator) -> ObjectArray:
    msg = object_array_from_framed_objects(objects_at(stamp))
    kind = rng.integers(7)
    if kind == 0:
        template = msg.objects[0]
        many = []
        for i in range(HUGE_OBJECTS):
            obj = Object()
            obj.id, obj.pose, obj.shape = i + 100, template.pose, template.shape
            obj.classification = template.classification
            many.append(obj)
        msg.objects = many
    elif kind == 1:
        msg.objects[0].classification = int(rng.integers(10, 256))  # unknown class
    elif kind == 2:
        msg.objects[1].pose.position.y = math.nan
    elif kind == 3:
        q = msg.objects[2].pose.orientation
        q.x, q.y, q.z, q.w = 0.0, 0.0, 0.0, 0.0
    elif kind == 4:
        msg.header.frame_id = str(rng.choice(["", "odom"]))
    elif kind == 5:
        msg.objects[0].shape.dimensions = [-1.0, math.inf, 0.0]
    else:
        msg.header.stamp = stamp_from_ns(stamp + 10**15)
    return msg


def _route(_: Harness, stamp: int, rng: np.random.Generator) -> Any:
    kind = rng.integers(4)
    if kind == 0:
        xy = np.cumsum(rng.normal(0, 1, (20_000, 2)), axis=0)  # a long path
    elif kind == 1:
        xy = np.full((5, 2), math.nan)
    else:
        xy = rng.normal(0, 50, (int(rng.integers(0, 3)), 2))
    frame = "map" if kind != 3 else "somewhere"
    return path_from_polyline(xy, frame, stamp)


HOSTILE: dict[str, Callable[[Harness, int, np.random.Generator], Any]] = {
    LIDAR: _cloud,
    "raw": _raw_cloud,
    ODOM: _odometry,
    OBJECTS: _objects,
    ROUTE: _route,
}


def _accounting(h: Harness) -> tuple[int, int, int, int, int]:
    node = h.node
    with node._lock:
        lidar, tally = node._stats["lidar"], node._assembler.tally
        return (lidar.received, tally.ticked, lidar.rejected, tally.skipped,
                len(node._assembler.waiting))  # fmt: skip


def test_fuzz_every_input_topic_then_everything_is_accounted_for(harness: Harness) -> None:
    rng = np.random.default_rng(SEED)
    h = harness
    for _ in range(ROUNDS):
        stamp = h.next_stamp()
        topic = str(rng.choice([LIDAR, LIDAR, "raw", ODOM, OBJECTS, ROUTE, "good", "good"]))
        if topic == "good":
            h.send(stamp)
        elif topic == "raw":
            h.pubs[LIDAR].publish(_raw_cloud(h, stamp, rng))
        elif topic == LIDAR:
            h.send(stamp, cloud=_cloud(h, stamp, rng))
        elif topic == ODOM:
            h.send(stamp, odom=_odometry(h, stamp, rng))
        elif topic == OBJECTS:
            h.send(stamp, objects=_objects(h, stamp, rng))
        else:
            h.pubs[ROUTE].publish(_route(h, stamp, rng))
        h.spin(float(rng.uniform(0.0, 0.04)))
    # Alive: good input still gives results (two sweeps: a held stamp needs no more).
    outputs = []
    for _ in range(2):
        stamp = h.next_stamp()
        h.send(stamp)
        outputs.append(h.wait_output(stamp, timeout=10.0))
    assert outputs[-1] is not None, "the node stopped publishing after the fuzz"
    assert h.wait_until(lambda: _accounting(h)[4] == 0, 5.0), "sweeps left waiting"
    received, ticked, rejected, skipped, _ = _accounting(h)
    assert received == ticked + rejected + skipped, (received, ticked, rejected, skipped)
    assert received > ROUNDS // 4 and rejected > 0 and skipped > 0 and ticked > 0
    status = h.wait_status(": input lidar", "True")
    assert status is not None
    values = {kv.key: kv.value for kv in status.values}
    assert values["balanced"] == "True" and int(values["received"]) == received, values
    assert int(values["nonfinite_points_dropped"]) >= 0
    print(
        f"\nfuzz: received {received} = ticked {ticked} + rejected {rejected} + "
        f"skipped {skipped}; last rejection: {values['last_rejection'][:120]}"
    )
