"""Digest of every estimator output over many ticks and configurations (equality check).

Run it once on an untouched tree and once on a changed one, then compare the two files:
a speed change must leave every score, cause, flag, plan and trajectory bit for bit as it
was. Ticks: every sweep of the bundled bags (offline replay, as ``importance eval``
runs them) and synthetic scenes (:mod:`importance_node.testing.scenarios`), some as
sequences so that histories, yaw rates and resets are exercised. Configurations: the
shipped defaults and the ``paper`` preset, each with every ``importance eval`` variant,
and a few options those leave at their defaults.

    PYTHONPATH=/path/to/old/tree .venv/bin/python tools/estimator_digest.py old.json
    .venv/bin/python tools/estimator_digest.py new.json
    .venv/bin/python tools/estimator_digest.py --compare old.json new.json

``--only default/full,paper/full`` limits the configurations, ``--set KEY=VALUE`` changes
a key in all of them (e.g. ``--set tracking.coast_s=0`` for the estimator without track
coasting).

Exit status 0 when the two digests are equal (or after writing one), 1 otherwise.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import torch
import yaml

from importance_lab.evaluation.replay import replay_ticks
from importance_lab.evaluation.variants import VARIANTS, variant_config
from importance_node.core.config import EstimatorConfig, preset_config
from importance_node.core.types import ImportanceResult, Objects, TickInput
from importance_node.estimator import ImportanceEstimator
from importance_node.testing import scenarios

EXTRA: tuple[dict[str, object], ...] = (
    {"removal.ground_points": True},
    {"removal.norm": "squared", "perturbation.hard_stop_index": 0},
    {"planner.keep_current_speed": False, "perturbation.index_weighting": False},
    {"planner.yield_to_crossing": True, "perturbation.turn_forecast": True, "road.enabled": True},
    {"perturbation.lane_change": False, "perturbation.speed_up": False},
)


def configs() -> dict[str, EstimatorConfig]:
    out = {}
    for base_name in ("default", "paper"):
        base = EstimatorConfig() if base_name == "default" else preset_config("paper")
        for variant in VARIANTS:
            out[f"{base_name}/{variant}"] = variant_config(base, variant)
        for k, extra in enumerate(EXTRA):
            out[f"{base_name}/extra{k}"] = base.replace_flat(extra)
    return out


def _moved(tick: TickInput, step: int, dt: float = 0.1) -> TickInput:
    """``tick`` ``step`` sweeps later: objects moved along their (or a made-up) velocity;
    the source velocity withheld for every third object so histories supply it."""
    obj = tick.objects
    vel = np.nan_to_num(obj.velocities, nan=1.0)
    boxes = obj.boxes.copy()
    turn = 0.05 * step * (np.arange(len(boxes)) % 3 == 1)  # some objects turn
    boxes[:, 0] += vel[:, 0] * dt * step
    boxes[:, 1] += vel[:, 1] * dt * step + 0.02 * step * step * turn
    boxes[:, 6] += turn
    sent = obj.velocities.copy()
    sent[np.arange(len(boxes)) % 3 == 0] = np.nan
    objects = Objects(obj.ids, obj.classes, boxes, sent)
    stamp = tick.stamp_ns + int(step * dt * 1e9)
    return TickInput(stamp, tick.points, tick.ego, objects, route=tick.route)


def synthetic() -> Iterator[tuple[str, TickInput]]:
    named = [f for f in dir(scenarios) if f in {
        "lead_vehicle_braking", "parked_car_beside_route", "car_cutting_in",
        "follower_close_behind", "crossing_vehicles", "pedestrians_curb_and_far",
        "occluded_lead", "empty_scene"}]  # fmt: skip
    for name in sorted(named):
        yield name, getattr(scenarios, name)()
    sizes = [(8, 3000), (16, 30000), (32, 20000), (64, 120000), (128, 60000), (1, 500)]
    for seed in range(24):
        n_obj, n_pts = sizes[seed % len(sizes)]
        tick = scenarios.random_tick(500 + seed, n_objects=n_obj, n_points=n_pts)
        if seed % 4 == 1:  # a curving route
            x = np.linspace(-10.0, 90.0, 60)
            route = np.stack([x, 0.003 * (seed % 3 - 1) * np.clip(x, 0.0, None) ** 2], 1)
            tick = dataclasses.replace(tick, route=route)
        if seed % 4 == 2:  # the ego turning (heading path)
            tick = dataclasses.replace(tick, ego=dataclasses.replace(tick.ego, yaw_rate=0.3))
        steps = 4 if seed % 3 == 0 else 1
        for step in range(steps):
            yield f"random{seed}", _moved(tick, step) if steps > 1 else tick


def digest(result: ImportanceResult) -> str:
    """SHA-256 of every output field (floats by their bytes, so NaN and -0.0 count)."""
    h = hashlib.sha256()

    def add(value: object) -> None:
        if isinstance(value, np.ndarray):
            h.update(str((value.dtype, value.shape)).encode())
            h.update(np.ascontiguousarray(value).tobytes())
        elif isinstance(value, float):
            h.update(np.float64(value).tobytes())
        else:
            h.update(repr(value).encode())

    for score in result.scores:
        for field in dataclasses.fields(score):
            value = getattr(score, field.name)
            # a listed object (unseen_s 0) hashes as before coasting existed
            if field.name != "unseen_s" or value != 0.0:
                add(value)
    coasted = getattr(result, "coasted", None)  # None: a tree from before coasting
    if coasted is not None and len(coasted):
        add(coasted.ids)
        add(coasted.boxes)
        add(coasted.velocities)
    add(result.ego_plan)
    add((result.stamp_ns, result.plan_dt, result.threshold, result.diagnostics))
    for oid in sorted(result.explanations):
        ex = result.explanations[oid]
        add(oid)
        for name in ("removal_plan", "object_trajectory", "ego_trajectory"):
            add(getattr(ex, name))
    return h.hexdigest()


def run_all(bags: Path, only: list[str], changes: dict[str, str]) -> dict[str, str]:
    torch.set_num_threads(1)
    out: dict[str, str] = {}
    ticks = list(synthetic())
    bag_dirs = sorted(p for p in bags.iterdir() if (p / "metadata.yaml").exists())
    for name, config in configs().items():
        if only and name not in only:
            continue
        config = config.replace_flat(changes)
        est = ImportanceEstimator(config)
        for k, (scene, tick) in enumerate(ticks):
            if k == 0 or ticks[k - 1][0] != scene:
                est.reset()
            out[f"{name}|{scene}|{k}"] = digest(est.step(tick))
        for bag in bag_dirs:
            for k, (_, result) in enumerate(replay_ticks(bag, config)):
                out[f"{name}|{bag.name}|{k}"] = digest(result)
        print(f"{name}: {len(out)} results", file=sys.stderr, flush=True)
    return out


def compare(old: Path, new: Path) -> int:
    a, b = json.loads(old.read_text()), json.loads(new.read_text())
    differ = sorted(k for k in a.keys() & b.keys() if a[k] != b[k])
    missing = sorted(a.keys() ^ b.keys())
    for key in differ[:20]:
        print(f"differs: {key}")
    for key in missing[:20]:
        print(f"only in one: {key}")
    print(f"{len(a)} results, {len(differ)} differ, {len(missing)} in one file only")
    return 1 if differ or missing else 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("files", nargs="+", type=Path)
    parser.add_argument("--compare", action="store_true")
    parser.add_argument("--bags", type=Path, default=Path("bags"))
    parser.add_argument("--only", default="", help="comma-separated configurations, e.g. "
                        "default/full,paper/full (default: all)")  # fmt: skip
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="a configuration key changed in every configuration "
                        "(repeatable), e.g. tracking.coast_s=0")  # fmt: skip
    args = parser.parse_args()
    if args.compare:
        return compare(*args.files)
    only = [n for n in args.only.split(",") if n]
    changes = {k: yaml.safe_load(v) for k, v in (item.split("=", 1) for item in args.set)}
    digests = run_all(args.bags, only, changes)
    args.files[0].write_text(json.dumps(digests, indent=0, sort_keys=True))
    return 0


if __name__ == "__main__":
    sys.exit(main())
