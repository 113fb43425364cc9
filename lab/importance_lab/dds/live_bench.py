"""The live node measured over DDS: ``importance bench --live BAG`` and ``--soak BAG``.

``--live``: for each rate, a fresh ``estimator`` process (``use_sim_time``) is fed the bag by
``importance play --clock --rate R``. A :class:`~importance_lab.dds.session.Probe` in this
process records the first arrival of every sweep and of every result; per rate the JSON
holds

* ``sweeps`` (LiDAR messages in the bag), ``published`` (results seen), ``dropped``;
* ``latency_ms`` {p50, p95, p99, max}: sweep-to-publish, from the player's write of the
  sweep to the node's write of its result (both DDS source timestamps, the system clock),
  so a stall of this process does not show in it; ``latency_ms_at_probe``: the same
  from this process' arrival times (one more DDS hop, and its own scheduling);
* ``stages_ms``: where the node's time goes, from its own ``/diagnostics`` (deserialising
  the cloud, waiting for its inputs, adapters, estimator, output building, publishing);
* ``node``: its accounting (``received == ticked + rejected + skipped + waiting``).

``--soak``: one estimator process, the bag played in a loop from this process (the clock
and stamps jump back at each loop, so every loop exercises the reset) until the node has
ticked ``--ticks`` sweeps; reports the node's RSS after warm-up and at the end, and every
sweep sent but not ticked.
"""

from __future__ import annotations

import json
import os
import resource
import statistics
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from importance_lab.dds.session import (
    LIDAR_TOPIC,
    NODE_INPUTS,
    READY_TIMEOUT_S,
    RESULT_TOPIC,
    Probe,
    Session,
    estimator_command,
    play_command,
)
from importance_node.package_files import use_dds_profile

NODE_ARGS = ("-p", "use_sim_time:=true", "-p", "diagnostics_period:=0.5")
STAGES = ("decode", "wait", "adapters", "estimator", "outputs", "publish")
# the node's LiDAR accounting on /diagnostics that both --live and --soak report
NODE_KEYS = (
    "received",
    "ticked",
    "rejected",
    "skipped",
    "waiting",
    "balanced",
    "last_rejection",
    "last_skip",
    "resets",
)
GC_KEYS = ("gc_collections", "gc_pause_ms_total", "gc_pause_ms_max", "gc_pause_ms_max_idle",
           "gc_pause_ms_max_outside_between", "gc_frozen_objects")  # fmt: skip
# A run counts only where the machine's stall probe (importance_lab.hud.probe, one per CPU)
# saw no wake-up later than this during the play (docs/live.md, toolchain note on latency).
PROBE_LIMIT_MS = 15.0
PROBE_QUIET_MS = 5.0  # the goal's figure is for a machine this quiet
PROBE_RECORD_MS = 1.0  # wake-ups at least this late are kept (the worst one is reported)


def parse_summary(text: str | None) -> dict[str, float] | None:
    """``"mean 1.0 / p50 ..."`` (the node's diagnostics) -> ``{"mean": 1.0, ...}``."""
    if not text or text == "n/a":
        return None
    out = {}
    for part in text.split("/"):
        key, _, value = part.strip().partition(" ")
        out[key] = float(value)
    return out


def count_sweeps(bag: Path, lidar_topic: str = LIDAR_TOPIC) -> int:
    from rosbags.rosbag2 import Reader

    with Reader(bag) as reader:
        return sum(c.msgcount for c in reader.connections if c.topic == lidar_topic)


def _percentiles(values: Sequence[float]) -> dict[str, float | None]:
    if not values:
        return {"p50": None, "p95": None, "p99": None, "max": None}
    a = np.asarray(values)
    return {
        "p50": round(float(np.percentile(a, 50)), 1),
        "p95": round(float(np.percentile(a, 95)), 1),
        "p99": round(float(np.percentile(a, 99)), 1),
        "max": round(float(a.max()), 1),
    }


def parse_gc_log(text: str | None, sweeps: Sequence[int]) -> list[dict[str, Any]]:
    """The node's ``gc_log`` (``sweep_ns:generation:ms:where:collected`` items) with each
    collection's sweep as its index in ``sweeps`` (stamps in order; -1: before the
    first sweep or a stamp not among them)."""
    index = {stamp: i for i, stamp in enumerate(sweeps)}
    out = []
    for item in (text or "").split():
        stamp, generation, ms, where, collected = item.split(":")
        out.append({"sweep": index.get(int(stamp), -1), "generation": int(generation),
                    "ms": float(ms), "where": where, "collected": int(collected)})  # fmt: skip
    return out


def sweep_to_publish(probe: Probe) -> tuple[list[float], list[float]]:
    """Per result, in stamp order, of a sweep the probe saw: the writers' times (the
    player's write of the sweep to the node's write of its result, DDS source timestamps
    on the system clock) and the probe's own arrival times [ms]."""
    with probe._lock:
        stamps = sorted(s for s in probe.results if s in probe.sweeps)
        written = [1e-6 * (probe.results_written[s] - probe.sweeps_written[s]) for s in stamps]
        arrived = [1e3 * (probe.results[s][0] - probe.sweeps[s]) for s in stamps]
    return written, arrived


def _alone(probe: Probe) -> None:
    """Refuse to measure beside another estimator: it would tick the same sweeps on the same
    cores and publish ``/diagnostics`` under the same name (seen after a killed bench left
    its node running)."""
    others = probe.publishers(RESULT_TOPIC) - 1
    if others > 0:
        raise RuntimeError(
            f"{others} other node(s) already publish {RESULT_TOPIC}: stop them first "
            "(e.g. an estimator left by an interrupted bench); nothing was measured"
        )


def _gc_view(tick: dict[str, str], sweeps: Sequence[int]) -> dict[str, Any]:
    """The node's collector figures and every collection it logged, per sweep."""
    log = parse_gc_log(tick.get("gc_log"), sweeps)
    elsewhere = [c for c in log if c["where"] not in ("between", "idle")]
    return {
        **{k: tick.get(k) for k in GC_KEYS},
        "pause_ms_max_logged": max((c["ms"] for c in log if c["where"] != "idle"), default=0.0),
        "collections_outside_between_ticks": len(elsewhere),
        # every collection: after which sweep (stamp order), generation, pause, where
        # ("between" ticks, or the "idle" full pass once no sweep came for a second;
        # "tick"/"other" would be a regression)
        "collections": log,
    }


def _node_view(probe: Probe, sweeps: Sequence[int] = ()) -> dict[str, Any]:
    tick, lidar = probe.status_values(": tick"), probe.status_values(": input lidar")
    stages = {s: parse_summary(tick.get(f"stage_ms.{s}")) for s in STAGES}
    return {
        "stages_ms": stages,
        "tick_latency_ms": parse_summary(tick.get("tick_latency_ms")),
        "tick_cpu_ms": parse_summary(tick.get("tick_cpu_ms")),
        "tick_page_faults": parse_summary(tick.get("tick_page_faults")),
        "heap": tick.get("heap"),
        "gc": _gc_view(tick, sweeps),
        "node": {
            k: lidar.get(k) for k in (*NODE_KEYS, "missing_by_stamp", "nonfinite_points_dropped")
        },
    }


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process so far [s] (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def pin_threads(pid: int, cpu: int) -> None:
    """Pin every thread of ``pid`` to ``cpu`` (a thread started before the process was
    pinned keeps its own affinity)."""
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            os.sched_setaffinity(int(task.name), {cpu})
        except OSError:  # the thread ended meanwhile
            continue


def thread_counters(pid: int) -> dict[str, dict[str, float]]:
    """CPU time [s] and minor page faults of a process' threads so far, by role:
    ``executor`` (the main thread), ``tick`` (the thread the node names so), ``dds`` (Fast
    DDS' ``dds.*`` threads) and ``other`` (Linux /proc)."""
    cpu = dict.fromkeys(("executor", "tick", "dds", "other"), 0.0)
    faults = dict.fromkeys(cpu, 0.0)
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            comm = (task / "comm").read_text().strip()
            fields = (task / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:  # the thread ended meanwhile
            continue
        role = "executor" if task.name == str(pid) else "tick" if comm == "tick" else (
            "dds" if comm.startswith("dds.") else "other")  # fmt: skip
        cpu[role] += (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
        faults[role] += int(fields[7])  # minflt
    return {"cpu": cpu, "faults": faults}


def _harness_cpu() -> dict[str, float]:
    """CPU [s] of this process (the probe) and of its reaped children (the player)."""
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(
        resource.RUSAGE_CHILDREN)  # fmt: skip
    return {"player": children.ru_utime + children.ru_stime,
            "probe": own.ru_utime + own.ru_stime}  # fmt: skip


def _per_sweep(
    before: dict[str, float], after: dict[str, float], sweeps: int, scale: float = 1e3
) -> dict[str, float]:
    """``scale`` x (after - before) / sweeps per key (default: seconds -> ms per sweep)."""
    return {k: round(scale * (after[k] - before[k]) / max(sweeps, 1), 1) for k in after}


def _wait_settled(probe: Probe, timeout: float) -> None:
    """Until every sweep seen has a result (or ``timeout``), then two diagnostics periods."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        with probe._lock:
            pending = set(probe.sweeps) - set(probe.results)
        if not pending:
            break
        time.sleep(0.05)
    time.sleep(1.2)


def start_stall_probes(session: Session, cpus: Sequence[int], logs: Path) -> dict[int, Path]:
    """One scheduling-stall probe (:mod:`importance_lab.hud.probe`) per CPU."""
    outs = {}
    for cpu in cpus:
        outs[cpu] = logs / f"stall_probe{cpu}.json"
        session.start(f"stall_probe{cpu}", [
            sys.executable, "-m", "importance_lab.hud.probe", "--cpu", str(cpu),
            "--out", str(outs[cpu]), "--min-ms", str(PROBE_RECORD_MS)])  # fmt: skip
    return outs


def stop_stall_probes(session: Session, outs: dict[int, Path], start_ms: float,
                      end_ms: float) -> dict[str, Any]:  # fmt: skip
    """Stop the probes; :func:`stall_verdict` of what they saw."""
    results = []
    for cpu, out in outs.items():
        session.stop(f"stall_probe{cpu}")
        if not out.exists():
            raise RuntimeError(f"stall probe on CPU {cpu} wrote nothing: "
                               f"{session.log(f'stall_probe{cpu}')[-2000:]}")  # fmt: skip
        results.append(json.loads(out.read_text()))
    return stall_verdict(results, start_ms, end_ms)


def stall_verdict(probes: Sequence[dict[str, Any]], start_ms: float,
                  end_ms: float) -> dict[str, Any]:  # fmt: skip
    """The probes' worst wake-up per CPU between ``start_ms`` and ``end_ms`` (epoch ms),
    whether the machine was quiet (:data:`PROBE_QUIET_MS`) and whether the run counts
    (:data:`PROBE_LIMIT_MS`)."""
    worst: dict[str, float] = {}
    policies, count = set(), 0
    for result in probes:
        policies.add(str(result["policy"]))
        late = [d for a, d in result["stalls"] if a + d >= start_ms and a <= end_ms]
        worst[f"cpu{result['cpu']}"] = round(max(late, default=0.0), 1)
        count += sum(1 for d in late if d >= PROBE_QUIET_MS)
    top = max(worst.values(), default=0.0)
    return {"policy": "/".join(sorted(policies)), "worst_wakeup_late_ms": worst,
            f"wakeups_ge_{PROBE_QUIET_MS:g}ms": count, "limit_ms": PROBE_LIMIT_MS,
            "quiet": top <= PROBE_QUIET_MS, "counted": top <= PROBE_LIMIT_MS}  # fmt: skip


def probe_line(machine: dict[str, Any]) -> str:
    """The stall probe's verdict in words (printed with every --live run)."""
    worst = ", ".join(f"{cpu} {ms:.1f} ms" for cpu, ms in machine["worst_wakeup_late_ms"].items())
    verdict = ("counted" if machine["counted"] else
               f"NOT COUNTED (a wake-up > {machine['limit_ms']:g} ms late)")  # fmt: skip
    quiet = f"<= {PROBE_QUIET_MS:g} ms" if machine["quiet"] else f"> {PROBE_QUIET_MS:g} ms"
    return (f"machine during the run ({machine['policy']} stall probe per CPU, worst wake-up "
            f"late by): {worst}; {quiet}; {verdict}")  # fmt: skip


def measure(bag: Path, rate: float, logs: Path, cpu: int | None = None,
            probe_cpus: Sequence[int] = ()) -> dict[str, Any]:  # fmt: skip
    """One play of ``bag`` at ``rate`` into a fresh estimator (see the module docstring)."""
    use_dds_profile()  # before the probe's participant: it receives the clouds too
    probe = Probe(RESULT_TOPIC, LIDAR_TOPIC, name="importance_bench_probe")
    session = Session(logs / f"rate_{rate:g}")
    machine: dict[str, Any] = {}
    try:
        node = session.start("node", estimator_command((), NODE_ARGS))
        if cpu is not None:
            os.sched_setaffinity(node.pid, {cpu})
        session.wait(lambda: probe.publishers("/diagnostics") > 0 and probe.subscribers(
            LIDAR_TOPIC) > 1, READY_TIMEOUT_S, "waiting for the node")  # fmt: skip
        if cpu is not None:
            pin_threads(node.pid, cpu)
        _alone(probe)
        load = os.getloadavg()
        cpu_before, threads_before = cpu_seconds(node.pid), thread_counters(node.pid)
        harness_before = _harness_cpu()
        stall_outs = start_stall_probes(session, probe_cpus, logs / f"rate_{rate:g}")
        play_start_ms = time.time() * 1e3
        # 2 s after matching: a loaded machine finishes discovery on the node's side late,
        # and best-effort samples sent before that are lost (seen as 5 missing first sweeps).
        session.play(play_command(bag, rate, clock=True, delay=2.0, wait_for_topics=NODE_INPUTS))
        _wait_settled(probe, 10.0)
        _alone(probe)  # also one that came up during the play
        play_end_ms = time.time() * 1e3
        cpu_used = cpu_seconds(node.pid) - cpu_before
        threads_after = thread_counters(node.pid)
        harness_after = _harness_cpu()
        if stall_outs:
            machine = stop_stall_probes(session, stall_outs, play_start_ms, play_end_ms)
        with probe._lock:
            stamps = sorted(probe.sweeps)
        view = _node_view(probe, stamps)
        code = session.stop("node")
    finally:
        session.close()
        probe.close()
    sweeps = count_sweeps(bag)
    latency, at_probe = sweep_to_publish(probe)
    return {
        "rate": rate,
        "lidar_hz": round(10.0 * rate, 2),
        "sweeps": sweeps,
        "sweeps_seen_by_probe": len(probe.sweeps),
        "published": len(probe.results),
        "dropped": sweeps - len(probe.results),
        "latency_ms": _percentiles(latency),
        # Per published sweep in stamp order (where the tail sits: start-up, bursts).
        "latency_ms_by_sweep": [round(ms, 1) for ms in latency],
        # The same from this process' arrival times: a stalled probe shows here only.
        "latency_ms_at_probe": _percentiles(at_probe),
        # The node's CPU time while playing (all its threads, DDS included), per sweep: what
        # one core must give it, whatever else runs on the machine.
        "node_cpu_ms_per_sweep": round(1e3 * cpu_used / max(sweeps, 1), 1),
        "node_cpu_ms_per_sweep_by_thread": _per_sweep(
            threads_before["cpu"], threads_after["cpu"], sweeps
        ),
        # Pages the node's threads faulted in per sweep (the heap policy keeps them ~0).
        "node_page_faults_per_sweep_by_thread": _per_sweep(
            threads_before["faults"], threads_after["faults"], sweeps, scale=1.0
        ),
        # What the measuring side used meanwhile (unpinned: it may share the node's core):
        # the player process and this process (the probe receives every cloud too).
        "harness_cpu_ms_per_sweep": _per_sweep(harness_before, harness_after, sweeps),
        **view,
        "node_exit_code": code,
        "loadavg_at_start": [round(x, 2) for x in load],
        "machine": machine,
    }


def summary_line(result: dict[str, Any]) -> str:
    """One run in words: latency, CPU per sweep, collector, the machine's stall probe."""
    lat, gc_view = result["latency_ms"], result["gc"]
    keys = ("p50", "p95", "p99", "max")
    fmt = "/".join("-" if lat[k] is None else f"{lat[k]:.1f}" for k in keys)
    text = (f"{result['lidar_hz']:g} Hz: {result['published']}/{result['sweeps']} published, "
            f"latency p50/p95/p99/max {fmt} ms, node CPU {result['node_cpu_ms_per_sweep']} ms "
            f"per sweep {result['node_cpu_ms_per_sweep_by_thread']}, page faults per sweep "
            f"{result['node_page_faults_per_sweep_by_thread']}, gc "
            f"{gc_view.get('gc_collections')} collections, max pause "
            f"{gc_view.get('gc_pause_ms_max')} ms, outside the between-ticks slot "
            f"{gc_view['collections_outside_between_ticks']}")  # fmt: skip
    if result.get("machine"):
        text += "\n  " + probe_line(result["machine"])
    return text


def run_live(bag: Path, rates: Sequence[float], output: Path | None,
             cpu: int | None = None, harness_cpu: int | None = None) -> int:  # fmt: skip
    probe_cpus = sorted(os.sched_getaffinity(0))  # every CPU, before this process is pinned
    if harness_cpu is not None:  # the player and the node inherit it; the node is re-pinned
        os.sched_setaffinity(0, {harness_cpu})
    results = []
    with tempfile.TemporaryDirectory(prefix="bench_live_") as tmp:
        for rate in rates:
            result = measure(bag, rate, Path(tmp), cpu, probe_cpus)
            result["harness_cpu"] = harness_cpu
            print(json.dumps(result), flush=True)
            print(summary_line(result), file=sys.stderr, flush=True)
            results.append(result)
    if output is not None:
        output.parent.mkdir(parents=True, exist_ok=True)
        output.write_text(json.dumps({"bag": str(bag), "runs": results}, indent=2) + "\n")
        print(f"wrote {output}", file=sys.stderr)
    return 0


# -- soak -----------------------------------------------------------------------------------


def _rss_kib(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return 0


class _Looper:
    """Plays one bag again and again on one set of publishers (``BagPlayer`` internals)."""

    def __init__(self, bag: Path, rate: float) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.qos import QoSProfile
        from rosgraph_msgs.msg import Clock

        from importance_lab.dds.player import BagPlayer, PlayOptions

        self._rclpy, self.context = rclpy, Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("importance_soak_player", context=self.context)
        self.player = BagPlayer(self.node, bag, PlayOptions(rate=rate, clock=True))
        from rosbags.rosbag2 import Reader

        self._reader_class = Reader
        with Reader(bag) as reader:
            self.connections = self.player._connections(reader)
            self.publishers = self.player._publishers(self.connections)
        self.clock = self.node.create_publisher(Clock, "/clock", QoSProfile(depth=10))

    def play_once(self) -> None:
        with self._reader_class(self.player.bag) as reader:
            connections = [c for c in reader.connections
                           if c.id in self.publishers]  # fmt: skip
            self.player._run(reader.messages(connections=connections), self.publishers,
                             self.clock)  # fmt: skip

    def close(self) -> None:
        self.node.destroy_node()
        self._rclpy.shutdown(context=self.context)


def run_soak(bag: Path, ticks: int, rate: float, output: Path | None,
             warmup_fraction: float = 0.1) -> int:  # fmt: skip
    """Loop the bag into one node until it ticked ``ticks`` sweeps; RSS and missed ticks."""
    per_loop = count_sweeps(bag)
    use_dds_profile()
    probe = Probe(RESULT_TOPIC, None, name="importance_soak_probe")
    with tempfile.TemporaryDirectory(prefix="bench_soak_") as tmp:
        session = Session(Path(tmp))
        looper = None
        try:
            node = session.start("node", estimator_command((), NODE_ARGS))
            session.wait(lambda: probe.publishers("/diagnostics") > 0, READY_TIMEOUT_S,
                         "waiting for the node")  # fmt: skip
            looper = _Looper(bag, rate)
            session.wait(lambda: probe.subscribers(LIDAR_TOPIC) > 0, 30, "waiting for matching")
            time.sleep(1.0)
            loops, sent, samples, start = 0, 0, [], time.monotonic()
            while sent < ticks:
                looper.play_once()
                loops, sent = loops + 1, sent + per_loop
                samples.append((sent, _rss_kib(node.pid)))
                if loops % 20 == 0:
                    view = probe.status_values(": input lidar")
                    print(
                        f"soak: {sent} sweeps sent, node ticked {view.get('ticked')}, "
                        f"RSS {samples[-1][1] / 1024:.1f} MiB",
                        file=sys.stderr,
                        flush=True,
                    )
            time.sleep(1.5)  # the last ticks and two diagnostics periods
            lidar = probe.status_values(": input lidar")
            code = session.stop("node")
        finally:
            if looper is not None:
                looper.close()
            session.close()
            probe.close()
    warm = next(rss for n, rss in samples if n >= warmup_fraction * sent)
    end = samples[-1][1]
    ticked = int(lidar.get("ticked", 0))
    result = {
        "bag": str(bag),
        "rate": rate,
        "loops": loops,
        "sweeps_sent": sent,
        "seconds": round(time.monotonic() - start, 1),
        "node": {k: lidar.get(k) for k in NODE_KEYS},
        "missed_ticks": sent - ticked,
        "rss_mib": {
            "after_warmup": round(warm / 1024, 1),
            "end": round(end / 1024, 1),
            "median": round(statistics.median(r for _, r in samples) / 1024, 1),
        },
        "rss_growth_after_warmup_pct": round(100.0 * (end - warm) / warm, 2),
        "node_exit_code": code,
    }
    print(json.dumps(result, indent=2))
    if output is not None:
        output.parent.mkdir(parents=True, exist_ok=True)
        output.write_text(json.dumps(result, indent=2) + "\n")
    return 0
