# mypy: disallow-untyped-calls=False
"""The live node survives bad input, says why on /diagnostics, and resumes (real rclpy/DDS)."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.parameter import Parameter
from rclpy.utilities import try_shutdown
from ros_test_harness import Harness
from ros_test_scene import T0, objects_at
from sensor_msgs.msg import PointCloud2
from visualization_msgs.msg import Marker

from msg_adapters.detections.derived_objects import object_array_from_framed_objects
from msg_adapters.pointcloud import pointcloud2_from_points

pytestmark = [pytest.mark.ros, pytest.mark.timeout(60)]


@pytest.fixture(scope="module")
def harness() -> Iterator[Harness]:
    rclpy.init()
    h = Harness(
        {
            "diagnostics_period": 0.2,
            "stale_timeout": 0.6,
            "lidar.rate": 2.0,  # sweeps come when a test sends them: stale after 0.55 s
            "sync.max_wait": 0.15,
            "use_sim_time": False,
        }
    )
    yield h
    h.close()
    try_shutdown()


def _resumes(h: Harness) -> None:
    stamp = h.next_stamp()
    h.send(stamp)
    out = h.wait_output(stamp)
    assert out is not None, "node did not resume after good input"
    assert [o.id for o in out.objects] == ["11", "12", "13"]


def test_good_input_publishes_objects_markers_and_ok_diagnostics(harness: Harness) -> None:
    stamp = harness.next_stamp()
    harness.send(stamp)
    out = harness.wait_output(stamp)
    assert out is not None and out.header.frame_id == "ego_vehicle"
    assert [o.id for o in out.objects] == ["11", "12", "13"]
    lead = out.objects[0]
    assert lead.important and lead.importance == max(o.importance for o in out.objects)
    # The lead car starts 18 m ahead and closes in at 8 - 5 m/s; box centre 0.75 m up.
    ahead = 18.0 - 3.0 * (stamp - T0) / 1e9
    position = [lead.pose.position.x, lead.pose.position.y, lead.pose.position.z]
    np.testing.assert_allclose(position, [ahead, 0.0, 0.75], atol=1e-3)
    assert harness.wait_until(lambda: harness.markers, 3)
    markers = harness.markers[-1].markers
    assert markers[0].action == Marker.DELETEALL
    kinds = {m.type for m in markers[1:]}
    assert kinds == {Marker.CUBE, Marker.TEXT_VIEW_FACING, Marker.LINE_STRIP}
    assert sum(m.type == Marker.CUBE for m in markers) == 3
    status = harness.wait_status(": tick", "publishing")
    assert status is not None and status.level == DiagnosticStatus.OK


def _truncated(h: Harness, stamp: int) -> PointCloud2:
    msg = h.good_cloud(stamp)
    msg.data = msg.data[: len(msg.data) // 2]
    return msg


def _short_step(h: Harness, stamp: int) -> PointCloud2:
    msg = h.good_cloud(stamp)
    msg.point_step = 8
    return msg


def _unknown_type(h: Harness, stamp: int) -> PointCloud2:
    msg = h.good_cloud(stamp)
    msg.fields[3].datatype = 42
    return msg


@pytest.mark.parametrize(
    ("make", "text"),
    [
        (_truncated, "truncated PointCloud2"),
        (_short_step, "point_step 8 is smaller than field 'z'"),
        (_unknown_type, "unknown datatype 42"),
    ],
)
def test_malformed_cloud_is_reported_then_node_resumes(
    harness: Harness, make: Callable[[Harness, int], PointCloud2], text: str
) -> None:
    stamp = harness.next_stamp()
    harness.send(stamp, cloud=make(harness, stamp))
    status = harness.wait_status(": tick", text)
    assert status is not None and status.level == DiagnosticStatus.ERROR
    assert harness.output_at(stamp) is None
    assert harness.markers[-1].markers[-1].action == Marker.DELETEALL  # stale markers cleared
    _resumes(harness)


def test_nan_points_dropped_and_nan_object_rejected(harness: Harness) -> None:
    stamp = harness.next_stamp()
    pts = harness.good_cloud(stamp)
    cloud_points = np.frombuffer(bytes(pts.data), dtype="<f4").reshape(-1, 4).copy()
    cloud_points[::3, 0] = np.nan
    objects = object_array_from_framed_objects(objects_at(stamp))
    objects.objects[2].pose.position.y = math.nan
    harness.send(stamp, cloud=pointcloud2_from_points(cloud_points, "ego_vehicle/lidar", stamp),
                 objects=objects)  # fmt: skip
    out = harness.wait_output(stamp)
    assert out is not None and [o.id for o in out.objects if o.unseen_s == 0] == ["11", "12"]
    # the rejected one is at most a coasted track of its last sighting, flagged as such
    assert all(o.id == "13" and o.unseen_s > 0 for o in out.objects[2:])
    status = harness.wait_status(": tick", "non-finite box")
    assert status is not None


def test_nan_odometry_is_rejected(harness: Harness) -> None:
    from ros_test_scene import ego_at

    from msg_adapters.odometry import odometry_from_ego_state

    stamp = harness.next_stamp()
    odom = odometry_from_ego_state(ego_at(stamp), stamp, "map", "ego_vehicle")
    odom.pose.pose.position.x = math.nan
    harness.send(stamp, odom=odom)
    assert harness.wait_status(": tick", "odometry position is not finite") is not None
    assert harness.output_at(stamp) is None
    _resumes(harness)


def test_empty_cloud_and_empty_object_list_are_ticked(harness: Harness) -> None:
    from derived_object_msgs.msg import ObjectArray

    from msg_adapters.time import stamp_from_ns

    stamp = harness.next_stamp()
    empty = ObjectArray()
    empty.header.frame_id, empty.header.stamp = "map", stamp_from_ns(stamp)
    cloud = pointcloud2_from_points(np.zeros((0, 4)), "ego_vehicle/lidar", stamp)
    harness.send(stamp, cloud=cloud, objects=empty)
    out = harness.wait_output(stamp)
    # no listed object; the previous tick's objects are at most coasted tracks
    assert out is not None and all(o.unseen_s > 0 for o in out.objects)


def test_unknown_frames_are_reported(harness: Harness) -> None:
    stamp = harness.next_stamp()
    cloud = harness.good_cloud(stamp)
    cloud.header.frame_id = "velodyne"
    harness.send(stamp, cloud=cloud)
    assert harness.wait_status(": tick", "unknown frame 'velodyne'") is not None
    stamp = harness.next_stamp()
    objects = object_array_from_framed_objects(objects_at(stamp))
    objects.header.frame_id = "odom"
    harness.send(stamp, objects=objects)
    assert harness.wait_status(": tick", "unknown frame 'odom'") is not None
    assert harness.output_at(stamp) is None
    _resumes(harness)


def test_out_of_order_stamp_is_rejected(harness: Harness) -> None:
    stamp = harness.next_stamp()
    harness.send(stamp)
    assert harness.wait_output(stamp) is not None
    old = stamp - 50_000_000
    harness.send(old, odom=False, objects=False)
    status = harness.wait_status(": input lidar", "older than the newest lidar message")
    assert status is not None and status.level == DiagnosticStatus.WARN
    harness.spin(0.3)
    assert harness.output_at(old) is None
    _resumes(harness)


def test_silent_inputs_are_reported_then_node_resumes(harness: Harness) -> None:
    stamp = harness.next_stamp()
    harness.send(stamp, odom=False)  # odometry stopped: newest is 100+ ms old
    status = harness.wait_status(": tick", "odometry stale")
    assert status is not None and status.level == DiagnosticStatus.ERROR
    assert harness.output_at(stamp) is None
    # Nothing at all for longer than stale_timeout.
    status = harness.wait_status(": input lidar", "silent for", timeout=3.0)
    assert status is not None and status.level == DiagnosticStatus.ERROR
    assert harness.wait_status(": tick", "lidar silent") is not None
    _resumes(harness)


def test_runtime_parameters_are_validated(harness: Harness) -> None:
    node = harness.node
    bad = node.set_parameters([Parameter("estimator.threshold", value=1.5)])[0]
    assert not bad.successful and "estimator.threshold out of range" in bad.reason
    bad = node.set_parameters([Parameter("sync.tolerance", value=-1.0)])[0]
    assert not bad.successful and "sync.tolerance" in bad.reason
    assert not node.set_parameters([Parameter("lidar_topic", value="/x")])[0].successful
    assert node.set_parameters([Parameter("estimator.threshold", value=0.95)])[0].successful
    stamp = harness.next_stamp()
    harness.send(stamp)
    out = harness.wait_output(stamp)
    assert out is not None and out.threshold == pytest.approx(0.95)
    assert node.set_parameters([Parameter("estimator.threshold", value=0.5)])[0].successful


def test_large_jump_back_resets_instead_of_rejecting(harness: Harness) -> None:
    stamp = harness.next_stamp()
    harness.send(stamp)
    assert harness.wait_output(stamp) is not None
    harness.stamp -= 1_000_000_000  # a short bag played again from its start (no sim clock)
    first = harness.next_stamp()
    harness.send(first)  # held as a possible jump: one stray stamp must not reset
    replayed = harness.next_stamp()
    harness.send(replayed)  # continues from the held one: the jump is confirmed
    assert harness.wait_output(replayed) is not None
    status = harness.wait_status(": tick", "jumped back")
    assert status is not None and status.level == DiagnosticStatus.OK


def test_stale_lidar_is_reported_after_one_period_plus_the_tolerance(harness: Harness) -> None:
    stamp = harness.next_stamp()
    harness.send(stamp)
    assert harness.wait_output(stamp) is not None
    # lidar.rate 2 Hz, sync.tolerance 0.05 s: stale beyond 0.55 s, not after stale_timeout.
    status = harness.wait_status(": tick", "lidar silent for", timeout=3.0)
    assert status is not None and status.level == DiagnosticStatus.ERROR
    assert "(stale, > 0.550 s)" in status.message, status.message
    _resumes(harness)
