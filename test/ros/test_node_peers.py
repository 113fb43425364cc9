# mypy: disallow-untyped-calls=False
"""Peers that cannot match the node are found from the graph (importance_node.ros.graph),
once rclpy's per-entity event handlers are gone."""

from __future__ import annotations

import time
from collections.abc import Iterator

import pytest
import rclpy
from nav_msgs.msg import Path
from rclpy.context import Context
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import String

from importance_node.ros import qos
from importance_node.ros.graph import PeerCheck, drop_event_handlers

pytestmark = [pytest.mark.ros, pytest.mark.timeout(60)]


@pytest.fixture
def contexts() -> Iterator[tuple[Context, Context]]:
    # Two participants: one refuses a second type on a topic it already has.
    pair = (Context(), Context())
    for ctx in pair:
        rclpy.init(context=ctx)
    yield pair
    for ctx in pair:
        rclpy.shutdown(context=ctx)


def _named(infos: list[object]) -> bool:
    return any(getattr(i, "node_name", "") == "peer_check_peer" for i in infos)


def test_wrong_type_and_incompatible_qos_are_reported(contexts: tuple[Context, Context]) -> None:
    ours = Node("peer_check_node", context=contexts[0])
    peer = Node("peer_check_peer", context=contexts[1])
    ours.create_subscription(PointCloud2, "/peer_check/lidar", lambda m: None, qos.SENSOR)
    ours.create_subscription(Path, "/peer_check/route", lambda m: None, qos.LATCHED)
    ours.create_publisher(Path, "/peer_check/plan", qos.OUTPUT)
    assert drop_event_handlers(ours) == 2 * 4  # 3 entities + /parameter_events
    assert not list(ours.waitables)
    check = PeerCheck(ours)
    # Peers that can match (default QoS, a latched route) are no problem, once discovered.
    peer.create_subscription(Path, "/peer_check/plan", lambda m: None, 10)
    peer.create_publisher(Path, "/peer_check/route", qos.LATCHED)
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and not (
        _named(ours.get_subscriptions_info_by_topic("/peer_check/plan"))
        and _named(ours.get_publishers_info_by_topic("/peer_check/route"))
    ):
        time.sleep(0.05)
    assert check.check() == []
    # A String on the LiDAR topic, a best-effort route (the node wants it reliable and
    # latched) and a latched subscription to a volatile output.
    peer.create_publisher(String, "/peer_check/lidar", 1)
    best_effort = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
    peer.create_publisher(Path, "/peer_check/route", best_effort)
    peer.create_subscription(Path, "/peer_check/plan", lambda m: None, qos.LATCHED)
    deadline = time.monotonic() + 10
    problems: list[str] = []
    while len(problems) < 3 and time.monotonic() < deadline:  # discovery
        time.sleep(0.1)
        problems = check.check()
    assert len(problems) == 3, problems
    lidar, plan, route = problems
    assert lidar == "/peer_check/lidar: publisher /peer_check_peer has type std_msgs/msg/String"
    assert "/peer_check/plan: subscription /peer_check_peer has an incompatible QoS" in plan
    assert "/peer_check/route: publisher /peer_check_peer has an incompatible QoS" in route
    assert check.reported == set(problems)
    peer.destroy_node()
    ours.destroy_node()
