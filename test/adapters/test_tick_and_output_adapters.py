"""Tick assembly (frames, both detection families, route) and the outgoing messages."""

from __future__ import annotations

import math

import numpy as np
import pytest
from sensor_msgs.msg import PointCloud2
from visualization_msgs.msg import Marker

from importance_node.core.types import (
    Cause,
    EgoState,
    Explanation,
    ImportanceResult,
    ObjectClass,
    Objects,
    ObjectScore,
)
from msg_adapters.detections import FramedObjects
from msg_adapters.detections.derived_objects import object_array_from_framed_objects
from msg_adapters.detections.vision import detection3d_array_from_framed_objects
from msg_adapters.frames import RigidTransform, UnknownFrameError
from msg_adapters.importance import (
    NS_BOX,
    NS_COUNTERFACTUAL,
    NS_LABEL,
    NS_PLAN,
    ego_plan_path,
    marker_array_from_result,
    object_importance_array_from_result,
)
from msg_adapters.odometry import odometry_from_ego_state
from msg_adapters.path import path_from_polyline
from msg_adapters.pointcloud import pointcloud2_from_points
from msg_adapters.tick import TickConfig, prepare_tick

EGO = EgoState(pose=np.array([10.0, 5.0, math.pi / 2]), speed=4.0, z=0.0)
ODOM = odometry_from_ego_state(EGO, 1000, "map", "ego_vehicle")
# A car 20 m ahead of the ego (the ego faces +y of the map), moving +y at 3 m/s.
WORLD = FramedObjects(
    frame_id="map",
    stamp_ns=1000,
    ids=("7",),
    classes=np.array([ObjectClass.VEHICLE], dtype=np.int64),
    boxes=np.array([[10.0, 25.0, 0.75, 4.5, 1.9, 1.5, math.pi / 2]]),
    velocities=np.array([[0.0, 3.0]]),
)
EXPECTED_BOX = [20.0, 0.0, 0.75, 4.5, 1.9, 1.5, 0.0]


def _cloud(frame: str = "ego_vehicle/lidar") -> PointCloud2:
    pts = np.array([[20.0, 0.0, -1.9, 0.5], [5.0, 1.0, -2.4, 0.1]], dtype=np.float32)
    return pointcloud2_from_points(pts, frame, 1000)


def test_derived_objects_in_map_frame_become_ego_boxes_with_ego_axes_velocity() -> None:
    prepared = prepare_tick(_cloud(), object_array_from_framed_objects(WORLD), ODOM, None,
                            TickConfig())  # fmt: skip
    tick = prepared.tick
    assert prepared.ego_frame == "ego_vehicle" and tick.stamp_ns == 1000
    np.testing.assert_allclose(tick.objects.boxes[0], EXPECTED_BOX, atol=1e-9)
    np.testing.assert_allclose(tick.objects.velocities[0], [3.0, 0.0], atol=1e-9)
    # LiDAR points are lifted by the 2.4 m mount; intensity is kept.
    np.testing.assert_allclose(tick.points, [[20.0, 0.0, 0.5, 0.5], [5.0, 1.0, 0.0, 0.1]],
                               atol=1e-6)  # fmt: skip
    assert tick.points.dtype == np.float32


def test_vision_detections_in_lidar_frame_give_the_same_boxes() -> None:
    lidar = FramedObjects(
        frame_id="ego_vehicle/lidar",
        stamp_ns=1000,
        ids=("7",),
        classes=WORLD.classes,
        boxes=np.array([[20.0, 0.0, 0.75 - 2.4, 4.5, 1.9, 1.5, 0.0]]),
        velocities=np.full((1, 2), np.nan),
    )
    config = TickConfig(detections_type="vision_msgs")
    tick = prepare_tick(_cloud(), detection3d_array_from_framed_objects(lidar), ODOM, None,
                        config).tick  # fmt: skip
    np.testing.assert_allclose(tick.objects.boxes[0], EXPECTED_BOX, atol=1e-9)
    assert np.isnan(tick.objects.velocities).all()


def test_route_in_map_kept_in_world_frame_and_unknown_route_frame_noted() -> None:
    route = path_from_polyline([[10.0, 0.0], [10.0, 50.0]], "map", 0)
    prepared = prepare_tick(_cloud(), None, ODOM, route, TickConfig())
    assert prepared.tick.route is not None
    np.testing.assert_allclose(prepared.tick.route, np.array([[10.0, 0.0], [10.0, 50.0]]))
    assert "no objects message" in prepared.notes[0]
    route.header.frame_id = "odom"
    prepared = prepare_tick(_cloud(), None, ODOM, route, TickConfig())
    assert prepared.tick.route is None
    assert any("unknown frame 'odom'" in n for n in prepared.notes)


def test_cloud_in_unknown_frame_and_missing_ego_frame_raise() -> None:
    with pytest.raises(UnknownFrameError, match="'velodyne'"):
        prepare_tick(_cloud("velodyne"), None, ODOM, None, TickConfig())
    odom = odometry_from_ego_state(EGO, 1000, "map", "")
    with pytest.raises(ValueError, match="child_frame_id"):
        prepare_tick(_cloud(), None, odom, None, TickConfig())


def test_configured_mount_and_ego_frame_name() -> None:
    mount = RigidTransform.from_xyz_rpy([1.5, 0.0, 1.8], [0.0, 0.0, math.pi])
    config = TickConfig(lidar_frame="top_lidar", lidar_mount=mount, ego_frame="base_link")
    prepared = prepare_tick(_cloud("top_lidar"), None, ODOM, None, config)
    np.testing.assert_allclose(prepared.tick.points[0, :3], [-18.5, 0.0, -0.1], atol=1e-5)
    assert prepared.ego_frame == "base_link"
    # The odometry's child frame stays a name of the ego frame.
    in_child = prepare_tick(_cloud("ego_vehicle"), None, ODOM, None, config).tick
    np.testing.assert_allclose(in_child.points[0, :3], [20.0, 0.0, -1.9], atol=1e-6)


def _score(ident: str, importance: float, important: bool, cause: Cause) -> ObjectScore:
    return ObjectScore(
        id=ident, object_class=ObjectClass.VEHICLE, importance=importance,
        important=important, removal=importance, perturbation=0.0, removal_raw=1.0,
        perturbation_raw=-20.0, proximity=0.0, cause=cause, conflict_index=-1,
        time_to_conflict=math.nan, distance=20.0,
    )  # fmt: skip


def _result() -> tuple[ImportanceResult, Objects]:
    tick = prepare_tick(_cloud(), object_array_from_framed_objects(WORLD), ODOM, None,
                        TickConfig()).tick  # fmt: skip
    plan = np.column_stack([np.arange(1, 6) * 1.0, np.zeros(5)])
    result = ImportanceResult(
        stamp_ns=1000, scores=(_score("7", 0.8, True, Cause.REMOVAL),), ego_plan=plan,
        plan_dt=0.25, threshold=0.5,
        explanations={"7": Explanation(removal_plan=plan * 2.0)},
    )  # fmt: skip
    return result, tick.objects


def test_object_importance_array_carries_scores_and_ego_frame_boxes() -> None:
    result, objects = _result()
    msg = object_importance_array_from_result(result, objects, "ego_vehicle")
    assert msg.header.frame_id == "ego_vehicle" and msg.threshold == pytest.approx(0.5)
    (item,) = msg.objects
    assert item.id == "7" and item.important and item.cause == Cause.REMOVAL
    assert item.object_class == ObjectClass.VEHICLE
    np.testing.assert_allclose([item.pose.position.x, item.size.x], [20.0, 4.5], atol=1e-9)
    assert item.importance == pytest.approx(0.8) and math.isnan(item.time_to_conflict)


def test_markers_replace_the_previous_tick_and_show_plan_and_counterfactual() -> None:
    result, objects = _result()
    markers = marker_array_from_result(result, objects, "ego_vehicle").markers
    assert markers[0].action == Marker.DELETEALL and markers[0].ns == ""
    by_ns = {m.ns: m for m in markers[1:]}
    assert set(by_ns) == {NS_BOX, NS_LABEL, NS_PLAN, NS_COUNTERFACTUAL}
    box = by_ns[NS_BOX]
    assert box.type == Marker.CUBE and box.color.r == pytest.approx(0.8) and box.color.a > 0.5
    assert by_ns[NS_LABEL].text == "7 vehicle 0.80 removal"
    assert len(by_ns[NS_PLAN].points) == 6 and by_ns[NS_PLAN].points[0].x == 0.0
    assert by_ns[NS_COUNTERFACTUAL].points[-1].x == pytest.approx(10.0)
    assert all(0.0 <= c <= 1.0 for m in markers[1:] for c in (m.color.r, m.color.g, m.color.a))
    path = ego_plan_path(result, "ego_vehicle")
    assert len(path.poses) == 6 and path.header.frame_id == "ego_vehicle"


def test_markers_skip_non_finite_boxes() -> None:
    result, objects = _result()
    objects.boxes[0, 0] = math.nan
    markers = marker_array_from_result(result, objects, "ego_vehicle").markers
    assert {m.ns for m in markers[1:]} == {NS_PLAN, NS_COUNTERFACTUAL}
