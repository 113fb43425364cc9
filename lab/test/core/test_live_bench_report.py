"""``importance bench --live`` reporting: the node's collector log per sweep, the stall
probe's verdict (importance_lab.dds.live_bench)."""

import threading
from types import SimpleNamespace

from importance_lab.dds.live_bench import (
    PROBE_LIMIT_MS,
    parse_gc_log,
    probe_line,
    stall_verdict,
    sweep_to_publish,
)


def test_sweep_to_publish_is_taken_from_the_writers_times_not_the_probes() -> None:
    # Sweep 2's result and sweep 3's cloud reached a stalled probe late and together.
    probe = SimpleNamespace(
        _lock=threading.Lock(),
        sweeps={1: 10.000, 2: 10.100, 3: 10.420, 4: 10.300},
        results={1: (10.020, None), 2: (10.421, None), 3: (10.425, None)},
        sweeps_written={1: 9_000_000_000, 2: 9_100_000_000, 3: 9_200_000_000, 4: 9_300_000_000},
        results_written={1: 9_019_000_000, 2: 9_122_000_000, 3: 9_215_000_000},
    )
    written, at_probe = sweep_to_publish(probe)  # type: ignore[arg-type]
    assert [round(ms, 3) for ms in written] == [19.0, 22.0, 15.0]  # 4: no result, not listed
    assert [round(ms, 3) for ms in at_probe] == [20.0, 321.0, 5.0]


def test_gc_log_items_map_to_sweeps_in_stamp_order() -> None:
    log = "-1:2:3.500:freeze:10 200:0:0.120:between:0 300:1:0.400:between:2 999:0:1.000:tick:0"
    out = parse_gc_log(log, [100, 200, 300])
    assert [c["sweep"] for c in out] == [-1, 1, 2, -1]  # 999 is not a sweep of the bag
    assert [c["generation"] for c in out] == [2, 0, 1, 0]
    assert out[2] == {"sweep": 2, "generation": 1, "ms": 0.4, "where": "between",
                      "collected": 2}  # fmt: skip
    assert out[3]["where"] == "tick"
    assert parse_gc_log(None, [1]) == [] and parse_gc_log("", [1]) == []


def test_stall_verdict_counts_only_wakeups_inside_the_run() -> None:
    probes = [
        {"cpu": 0, "policy": "fifo", "stalls": [[1000.0, 40.0], [5000.0, 3.0]]},
        {"cpu": 1, "policy": "fifo", "stalls": [[5100.0, 6.0], [9000.0, 80.0]]},
    ]
    quiet = stall_verdict(probes, 2000.0, 8000.0)  # the 40 and 80 ms stalls lie outside
    assert quiet["worst_wakeup_late_ms"] == {"cpu0": 3.0, "cpu1": 6.0}
    assert quiet["counted"] and not quiet["quiet"] and quiet["wakeups_ge_5ms"] == 1
    noisy = stall_verdict(probes, 0.0, 10_000.0)
    assert noisy["worst_wakeup_late_ms"]["cpu1"] == 80.0 > PROBE_LIMIT_MS
    assert not noisy["counted"]
    assert "NOT COUNTED" in probe_line(noisy) and "cpu1 80.0 ms" in probe_line(noisy)
    assert "; counted" in probe_line(quiet)
