"""``detections_type: autoware_perception_msgs``: TrackedObjects over DDS, UUID ids, the
twist in the object frame (re-declared package where the real one is absent)."""

from __future__ import annotations

import numpy as np
import pytest
import rclpy
from autoware_perception_msgs.msg import TrackedObjects
from rclpy.utilities import try_shutdown
from ros_test_harness import Harness
from ros_test_scene import OBJECTS, objects_at

from msg_adapters.detections.autoware import (
    framed_objects_from_tracked_objects,
    tracked_objects_from_framed_objects,
)

pytestmark = [pytest.mark.ros, pytest.mark.timeout(60)]


def test_tracked_objects_round_trip_through_the_adapter() -> None:
    world = objects_at(1_000_000_000)
    back = framed_objects_from_tracked_objects(tracked_objects_from_framed_objects(world))
    assert back.ids == tuple(int(i).to_bytes(16, "big").hex() for i in world.ids)
    np.testing.assert_array_equal(back.classes, world.classes)
    np.testing.assert_allclose(back.boxes, world.boxes, atol=1e-9)
    np.testing.assert_allclose(back.velocities, np.nan_to_num(world.velocities), atol=1e-9)


def test_autoware_tracked_objects_are_scored_over_dds() -> None:
    rclpy.init()
    harness = Harness(
        {"detections_type": "autoware_perception_msgs", "objects_topic": OBJECTS + "_aw",
         "sync.max_wait": 0.15},
        objects_type=TrackedObjects,
    )  # fmt: skip
    try:
        outputs = []
        for _ in range(3):  # a few sweeps so the estimator has a history per id
            stamp = harness.next_stamp()
            harness.send(stamp, objects=tracked_objects_from_framed_objects(objects_at(stamp)))
            outputs.append(harness.wait_output(stamp))
        assert all(o is not None for o in outputs)
        last = outputs[-1]
        assert last is not None
        assert [o.id for o in last.objects] == [
            int(i).to_bytes(16, "big").hex() for i in ("11", "12", "13")
        ]
        assert last.objects[0].important
    finally:
        harness.close()
        try_shutdown()
