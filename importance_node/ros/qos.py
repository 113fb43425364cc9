"""QoS profiles of the node's inputs and outputs (docs/interfaces.md, QoS)."""

from __future__ import annotations

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)

# BEST_EFFORT, VOLATILE, KEEP_LAST 5: matches RELIABLE (CARLA) and BEST_EFFORT (drivers).
SENSOR = qos_profile_sensor_data

# Same for the 20 Hz odometry/objects, but 1 s deep: a sweep's tick may need a message
# that arrived while an earlier tick was running.
SENSOR_DEEP = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=20,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)

# Latched inputs (the route): TRANSIENT_LOCAL to receive what was published before we joined.
LATCHED = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

# Outputs: RELIABLE so RViz's default (reliable) subscriptions and Foxglove connect.
OUTPUT = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

# The alert: RELIABLE, and the latest one kept for late joiners (a HUD started after the
# alert node still shows the current alert; VOLATILE subscribers match too).
ALERT = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
