"""Frames, paths, box membership and histories."""

import math

import numpy as np

from importance_node.core.config import HistoryConfig
from importance_node.core.geometry import (
    box_membership,
    ego_to_world,
    heading_path,
    in_box,
    route_path,
    world_to_ego,
)
from importance_node.core.history import ObjectHistories


def test_world_ego_round_trip():
    pose = np.array([10.0, -5.0, 0.7])
    xy = np.random.default_rng(0).normal(size=(20, 2)) * 30
    assert np.allclose(ego_to_world(world_to_ego(xy, pose), pose), xy)
    assert np.allclose(world_to_ego(pose[None, :2] + [[math.cos(0.7), math.sin(0.7)]], pose),
                       [[1.0, 0.0]])  # fmt: skip


def test_box_membership_equals_brute_force_for_rotated_boxes():
    rng = np.random.default_rng(1)
    points = np.c_[rng.uniform(-40, 40, (20000, 2)), rng.uniform(-0.5, 3, 20000)]
    boxes = np.c_[rng.uniform(-35, 35, (30, 2)), np.full(30, 0.75),
                  rng.uniform(0.5, 12, (30, 1)), rng.uniform(0.5, 3, (30, 1)),
                  np.full(30, 1.5), rng.uniform(-math.pi, math.pi, 30)]  # fmt: skip
    obj, pt = box_membership(points, boxes, 1.0, 2.0)
    expected = {
        (j, int(k)) for j in range(30) for k in np.nonzero(in_box(points, boxes[j], 1.0))[0]
    }
    assert set(zip(obj.tolist(), pt.tolist(), strict=True)) == expected and len(expected) > 1000
    assert len(obj) == len(expected)  # no duplicates
    empty = box_membership(points[:0], boxes, 1.0, 2.0)
    assert len(empty[0]) == 0 and len(box_membership(points, boxes[:0], 1.0, 2.0)[1]) == 0


def test_heading_path_is_uniform_and_follows_yaw_rate():
    straight = heading_path(10.0, 0.0, 50.0, 1.0)
    assert np.allclose(straight[:, 1], 0.0) and np.allclose(np.diff(straight[:, 0]), 1.0)
    left = heading_path(10.0, 0.5, 30.0, 1.0)  # curvature 0.05 1/m, turning left
    assert left[-1, 1] > 5.0
    assert np.allclose(np.hypot(*np.diff(left, axis=0).T), 1.0, atol=1e-3)


def test_route_path_joins_the_route_ahead_and_rejects_far_routes():
    route = np.stack([np.linspace(-20, 100, 25), np.full(25, 1.0)], axis=1)
    path = route_path(route, 60.0, 1.0, 10.0, 3.0)
    assert path is not None and np.allclose(path[0], 0.0)
    assert np.allclose(path[10:, 1], 1.0) and path[-1, 0] > 55.0
    assert route_path(route + np.array([0.0, 30.0]), 60.0, 1.0, 10.0, 3.0) is None
    short = route_path(np.array([[-5.0, 0.0], [2.0, 0.0]]), 30.0, 1.0, 10.0, 3.0)
    assert short is not None and short[-1, 0] > 25.0  # extended along its direction


def test_history_velocity_and_stale_ids():
    hist = ObjectHistories(HistoryConfig(length=5, max_age=1.0))
    for k in range(7):
        hist.update(k * 100_000_000, ["a"], np.array([[2.0 * k * 0.1, 1.0]]))
    velocity = hist.velocity("a")
    assert velocity is not None and np.allclose(velocity, [2.0, 0.0])
    assert hist.velocity("nobody") is None
    hist.update(3_000_000_000, ["b"], np.array([[0.0, 0.0]]))
    assert hist.velocity("a") is None and hist.velocity("b") is None and len(hist) == 1
