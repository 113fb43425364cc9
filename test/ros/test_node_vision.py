"""``detections_type: vision_msgs``: Detection3DArray in the LiDAR frame, velocity unknown."""

from __future__ import annotations

import numpy as np
import pytest
import rclpy
from rclpy.utilities import try_shutdown
from ros_test_harness import Harness
from ros_test_scene import OBJECTS, ego_at, objects_at
from vision_msgs.msg import Detection3DArray

from msg_adapters.detections import FramedObjects
from msg_adapters.detections.vision import detection3d_array_from_framed_objects
from msg_adapters.odometry import ego_frame_transform

pytestmark = [pytest.mark.ros, pytest.mark.timeout(60)]
MOUNT_Z = 2.4


def _in_lidar_frame(stamp: int) -> FramedObjects:
    world = objects_at(stamp)
    ego = world.to_ego(ego_frame_transform(ego_at(stamp)))
    boxes = ego.boxes.copy()
    boxes[:, 2] -= MOUNT_Z
    return FramedObjects("ego_vehicle/lidar", stamp, world.ids, world.classes, boxes,
                         np.full((len(world.ids), 2), np.nan))  # fmt: skip


def test_vision_detections_in_sensor_frame_are_scored() -> None:
    rclpy.init()
    harness = Harness(
        {"detections_type": "vision_msgs", "objects_topic": OBJECTS + "_3d",
         "sync.max_wait": 0.15},
        objects_type=Detection3DArray,
    )  # fmt: skip
    try:
        outputs = []
        for _ in range(3):  # a few sweeps so the estimator has a history per id
            stamp = harness.next_stamp()
            harness.send(stamp, objects=detection3d_array_from_framed_objects(
                _in_lidar_frame(stamp)))  # fmt: skip
            outputs.append(harness.wait_output(stamp))
        assert all(o is not None for o in outputs)
        last = outputs[-1]
        assert last is not None
        assert [o.id for o in last.objects] == ["11", "12", "13"]
        expected = _in_lidar_frame(harness.stamp).boxes[0]
        lead = last.objects[0]
        np.testing.assert_allclose(
            [lead.pose.position.x, lead.pose.position.y, lead.pose.position.z],
            [expected[0], expected[1], expected[2] + MOUNT_Z], atol=1e-4,
        )  # fmt: skip
        assert lead.important
    finally:
        harness.close()
        try_shutdown()
