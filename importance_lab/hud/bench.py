"""HUD latency: from the estimator's publish to the page having drawn the tick.

Real estimator output (a bag replayed offline, :func:`replay_ticks`) is published over DDS
at the LiDAR rate by an in-process stand-in for the estimator, each
``ObjectImportanceArray`` (and its ``ego_plan``) stamped with the wall-clock time of its
publish. The ``hud`` node runs as its own process, as deployed; headless Chromium shows
the page, which records per drawn tick ``drawn - header stamp`` on the same clock
(``window.hud.latencies``; "drawn" = the end of the ``requestAnimationFrame`` callback
that painted it). Ticks the page received but never drew (a newer one arrived first) are
counted as superseded, ticks it never received as lost.
"""

from __future__ import annotations

import json
import threading
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from importance_lab.evaluation.params import node_values
from importance_lab.evaluation.replay import ReplaySettings, replay_ticks
from importance_lab.hud.browser import browser_page
from importance_lab.hud.stack import Stack, free_port, start_hud
from importance_node.parameters import estimator_config
from msg_adapters.importance import ego_plan_path, object_importance_array_from_result
from msg_adapters.time import stamp_from_ns


@dataclass(frozen=True)
class HudLatency:
    published: int
    received: int
    drawn: int
    superseded: int
    p50_ms: float
    p95_ms: float
    p99_ms: float
    max_ms: float
    rate_hz: float
    objects_mean: float
    scenes: list[str]
    warmup: int = 0
    # p50 / p99 [ms] from the publish to: the hud node's callback, the page's onmessage
    node_p50_ms: float = float("nan")
    node_p99_ms: float = float("nan")
    page_p50_ms: float = float("nan")
    page_p99_ms: float = float("nan")

    def summary(self) -> str:
        return (
            f"HUD publish -> drawn over {self.drawn} drawn ticks after {self.warmup} warm-up "
            f"({self.published} published at {self.rate_hz:g} Hz, {self.received} received, "
            f"{self.superseded} superseded, {self.objects_mean:.1f} objects/tick, scenes "
            f"{', '.join(self.scenes)}):\n"
            f"  p50 {self.p50_ms:.1f} ms  p95 {self.p95_ms:.1f} ms  p99 {self.p99_ms:.1f} ms"
            f"  max {self.max_ms:.1f} ms\n"
            f"  stages (p50 / p99): publish -> hud node {self.node_p50_ms:.1f} / "
            f"{self.node_p99_ms:.1f} ms, -> page received {self.page_p50_ms:.1f} / "
            f"{self.page_p99_ms:.1f} ms"
        )


def _percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    if not ordered:
        return float("nan")
    rank = min(len(ordered) - 1, max(0, round(q / 100.0 * len(ordered) + 0.5) - 1))
    return ordered[rank]  # nearest rank


def estimator_messages(bags: list[Path], params: list[Path]) -> list[tuple[Any, Any]]:
    """(ObjectImportanceArray, Path) per tick of the bags, as the node would publish."""
    values = node_values(params)
    config, settings = estimator_config(values), ReplaySettings.from_node(values)
    out = []
    for bag in bags:
        for tick, result in replay_ticks(bag, config, settings):
            frame = "ego_vehicle"
            out.append((object_importance_array_from_result(result, tick.objects, frame),
                        ego_plan_path(result, frame)))  # fmt: skip
    if not out:
        raise ValueError(f"no ticks in {[str(b) for b in bags]}")
    return out


class _Publisher:
    """The estimator's two output topics, published from this process."""

    def __init__(self) -> None:
        import rclpy
        from importance_msgs.msg import ObjectImportanceArray
        from nav_msgs.msg import Path as PathMsg
        from rclpy.context import Context

        from importance_lab.dds import qos

        self._rclpy = rclpy
        self.context = Context()
        rclpy.init(context=self.context)
        self.node: Any = rclpy.create_node("importance_estimator", context=self.context)
        self.objects = self.node.create_publisher(ObjectImportanceArray, "~/objects", qos.PROBE)
        self.plan = self.node.create_publisher(PathMsg, "~/ego_plan", qos.PROBE)

    def matched(self) -> bool:
        return bool(self.objects.get_subscription_count() and self.plan.get_subscription_count())

    def publish(self, objects: Any, plan: Any) -> None:
        stamp = stamp_from_ns(time.time_ns())  # the publish time is the header stamp
        objects.header.stamp = plan.header.stamp = stamp
        for pose in plan.poses:
            pose.header.stamp = stamp
        self.objects.publish(objects)
        self.plan.publish(plan)

    def close(self) -> None:
        self.node.destroy_node()
        self._rclpy.shutdown(context=self.context)


def run_bench(bags: list[Path], params: list[Path], ticks: int, rate_hz: float,
              logs: Path, warmup: int = 10) -> HudLatency:  # fmt: skip
    """Publish ``warmup`` + ``ticks`` ticks (cycling through the bags' ticks) and measure
    the last ``ticks`` in the page (the first frames pay for page layout and script JIT)."""
    messages = estimator_messages(bags, params)
    stack, publisher = Stack(logs), _Publisher()
    try:
        url = start_hud(stack, free_port())
        with browser_page() as page:
            page.goto(url)
            page.wait_for_function("window.hud.connects >= 1", timeout=15_000)
            deadline = time.monotonic() + 15.0
            while not publisher.matched() and time.monotonic() < deadline:
                time.sleep(0.05)
            _drive(page, publisher, messages, warmup, rate_hz)
            page.evaluate("() => { window.hud.latencies = []; window.hud.stages = [];"
                          " window.hud.received = 0; window.hud.superseded = 0; }")  # fmt: skip
            _drive(page, publisher, messages[warmup:] + messages[:warmup], ticks, rate_hz)
            stats = page.evaluate("() => ({latencies: window.hud.latencies, "
                                  "stages: window.hud.stages, "
                                  "received: window.hud.received, "
                                  "superseded: window.hud.superseded})")  # fmt: skip
    finally:
        publisher.close()
        stack.close()
    lat = [float(v) for v in stats["latencies"]]
    node = [float(v[0]) for v in stats["stages"]]
    page_ms = [float(v[1]) for v in stats["stages"]]
    objects = [len(m.objects) for m, _ in messages]
    return HudLatency(
        published=ticks, received=int(stats["received"]), drawn=len(lat),
        superseded=int(stats["superseded"]), p50_ms=_percentile(lat, 50),
        p95_ms=_percentile(lat, 95), p99_ms=_percentile(lat, 99),
        max_ms=max(lat, default=float("nan")), rate_hz=rate_hz,
        objects_mean=sum(objects) / len(objects), scenes=[b.name for b in bags], warmup=warmup,
        node_p50_ms=_percentile(node, 50), node_p99_ms=_percentile(node, 99),
        page_p50_ms=_percentile(page_ms, 50), page_p99_ms=_percentile(page_ms, 99),
    )  # fmt: skip


def _drive(page: Any, publisher: _Publisher, messages: list[tuple[Any, Any]], ticks: int,
           rate_hz: float) -> None:  # fmt: skip
    """Send ``ticks`` ticks from a thread; Playwright's sync API stays in this one."""
    done = threading.Event()
    sender = threading.Thread(target=_send, args=(publisher, messages, ticks, rate_hz, done),
                              daemon=True)  # fmt: skip
    sender.start()
    while not done.is_set():
        page.wait_for_timeout(100)
    page.wait_for_timeout(500)  # the last tick's frame


def _send(publisher: _Publisher, messages: list[tuple[Any, Any]], ticks: int, rate_hz: float,
          done: threading.Event) -> None:  # fmt: skip
    period = 1.0 / rate_hz
    start = time.monotonic()
    try:
        for i in range(ticks):
            delay = start + i * period - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            publisher.publish(*messages[i % len(messages)])
    finally:
        done.set()


def write_json(result: HudLatency, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(asdict(result), indent=2) + "\n")
