"""Type and QoS mismatches with the node's peers, read from the ROS graph.

rclpy gives every publisher and subscription two event handlers by default (incompatible
QoS, incompatible type), and the executor visits each of them on every pass of its loop:
20 of them on this node made up about 40 % of its cost per received message (0.39 ->
0.23 ms for a ``/clock`` message with them removed). :func:`drop_event_handlers` removes
them, and :class:`PeerCheck` finds the same mismatches from the graph every few seconds
instead: a publisher of another type or an incompatible QoS on a topic the node
subscribes to, or a subscription to one of its outputs that cannot match. Each one is
logged once and listed on ``/diagnostics`` while it lasts.
"""

from __future__ import annotations

from typing import Any

from rclpy.duration import Infinite
from rclpy.node import Node
from rclpy.qos import LivelinessPolicy, QoSCompatibility, QoSProfile, qos_check_compatible

UNKNOWN_NODE = "_NODE_NAME_UNKNOWN_"  # rmw's name for an endpoint of an undiscovered node


def drop_event_handlers(node: Node) -> int:
    """Remove the event handlers of every publisher and subscription; returns how many."""
    dropped = 0
    entities: list[Any] = [*node.publishers, *node.subscriptions]
    for entity in entities:
        for handler in list(entity.event_handlers):
            node.remove_waitable(handler)
            handler.destroy()
            dropped += 1
        entity.event_handlers = []
    return dropped


def effective(profile: QoSProfile) -> QoSProfile:
    """``profile`` as the graph reports it: unset (0) deadline, lifespan and lease are
    infinite, the system-default liveliness is automatic (else every peer's reported
    profile would look incompatible with ours)."""
    out = QoSProfile(**{k.lstrip("_"): getattr(profile, k) for k in profile.__slots__})
    for name in ("deadline", "lifespan", "liveliness_lease_duration"):
        if getattr(out, name).nanoseconds == 0:
            setattr(out, name, Infinite)
    if out.liveliness == LivelinessPolicy.SYSTEM_DEFAULT:
        out.liveliness = LivelinessPolicy.AUTOMATIC
    return out


def _type_name(msg_class: Any) -> str:
    return f"{msg_class.__module__.split('.')[0]}/msg/{msg_class.__name__}"


class PeerCheck:
    """The node's peers that cannot talk to it (see the module docstring)."""

    def __init__(self, node: Node) -> None:
        self.node = node
        self.reported: set[str] = set()

    def _skip(self, info: Any) -> bool:
        """Our own endpoint, or one whose node is not discovered yet (next time)."""
        if info.node_name == UNKNOWN_NODE:
            return True
        return bool(
            info.node_name == self.node.get_name()
            and info.node_namespace == self.node.get_namespace()
        )

    def _mismatch(self, topic: str, ours: Any, info: Any, publisher_qos: Any,
                  subscription_qos: Any, role: str) -> str | None:  # fmt: skip
        peer = f"{info.node_namespace.rstrip('/')}/{info.node_name}"
        if info.topic_type != _type_name(ours.msg_type):
            return f"{topic}: {role} {peer} has type {info.topic_type}"
        compatible, reason = qos_check_compatible(publisher_qos, subscription_qos)
        if compatible == QoSCompatibility.ERROR:
            return f"{topic}: {role} {peer} has an incompatible QoS ({reason})"
        return None

    def check(self) -> list[str]:
        """Every current mismatch; the new ones are also logged (once each)."""
        node = self.node
        drop_event_handlers(node)  # entities made since (e.g. /clock under use_sim_time)
        found = []
        for sub in node.subscriptions:
            for info in node.get_publishers_info_by_topic(sub.topic_name):
                if not self._skip(info):
                    found.append(self._mismatch(sub.topic_name, sub, info, info.qos_profile,
                                                effective(sub.qos_profile),
                                                "publisher"))  # fmt: skip
        for pub in node.publishers:
            for info in node.get_subscriptions_info_by_topic(pub.topic_name):
                if not self._skip(info):
                    found.append(self._mismatch(pub.topic_name, pub, info,
                                                effective(pub.qos_profile), info.qos_profile,
                                                "subscription"))  # fmt: skip
        problems = sorted({p for p in found if p})
        for problem in problems:
            if problem not in self.reported:
                node.get_logger().warning(f"peer cannot match: {problem}")
        self.reported = set(problems)
        return problems
