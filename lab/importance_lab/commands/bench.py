"""``importance bench``: estimator tick latency and throughput, batched vs reference;
``--live BAG``: the running node over DDS (:mod:`importance_lab.dds.live_bench`);
``--soak BAG``: the node under a long looped replay (RSS, missed ticks).

Exit status 0 on success, 2 on bad arguments.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from importance_lab.benchmark import (
    FULL_OBJECTS,
    FULL_POINTS,
    Case,
    all_cores,
    format_table,
    run_grid,
    to_json,
)
from importance_lab.evaluation.params import NODE_NAME, node_values
from importance_node.parameters import estimator_config


def _ints(text: str) -> tuple[int, ...]:
    try:
        values = tuple(int(v) for v in text.split(","))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers: {text}") from exc
    if not values or min(values) < 0:
        raise argparse.ArgumentTypeError(f"expected non-negative integers: {text}")
    return values


def register(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--objects", type=_ints, default=FULL_OBJECTS, help="e.g. 8,32,64,128")
    parser.add_argument("--points", type=_ints, default=FULL_POINTS, help="e.g. 30000,120000")
    parser.add_argument("--threads", type=_ints, default=None,
                        help="torch thread counts (default: 1 and all cores)")  # fmt: skip
    parser.add_argument(
        "--repeats", type=int, default=None,
        help="timed ticks per batched case (default 50; 100 with --quick)",
    )  # fmt: skip
    parser.add_argument("--reference-repeats", type=int, default=5,
                        help="timed ticks per reference case")  # fmt: skip
    parser.add_argument("--no-reference", action="store_true", help="skip the reference")
    parser.add_argument(
        "--quick",
        action="store_true",
        help="8 and 64 objects, 30k and 120k points, 1 thread, 100 timed ticks per "
        "batched case (p99 is then not just the slowest tick), 2 per reference case",
    )
    parser.add_argument(
        "--params-file",
        type=Path,
        action="append",
        help="node parameter YAML whose estimator keys are timed (repeatable, in order, e.g. "
        "config/estimator.yaml for the shipped estimator); without it the paper preset is "
        "timed against the reference, which implements only the paper's method",
    )
    parser.add_argument("--output", type=Path, default=None, help="write results as JSON here")
    live = parser.add_argument_group("the node over DDS")
    mode = live.add_mutually_exclusive_group()
    mode.add_argument(
        "--live",
        type=Path,
        metavar="BAG",
        help="play BAG into a fresh estimator per --rate; latency and stages",
    )
    mode.add_argument(
        "--soak",
        type=Path,
        metavar="BAG",
        help="loop BAG into one estimator until --ticks; RSS and missed ticks",
    )
    live.add_argument(
        "--rate",
        type=float,
        nargs="+",
        default=[1.0],
        help="playback speed factors (--live: one run each; --soak: the first)",
    )
    live.add_argument("--ticks", type=int, default=36_000, help="--soak: sweeps to send")
    live.add_argument(
        "--cpu",
        type=int,
        default=None,
        help="--live: pin the node to this CPU (e.g. with the other one loaded)",
    )
    live.add_argument(
        "--harness-cpu",
        type=int,
        default=None,
        help="--live: pin the measuring side (this process' probe and the player) to this "
        "CPU, so it does not share the node's (default: unpinned)",
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.live is not None or args.soak is not None:
        return _run_node(args)
    objects, points, repeats, ref_repeats = (
        args.objects,
        args.points,
        50 if args.repeats is None else args.repeats,
        args.reference_repeats,
    )
    threads = args.threads or (1, all_cores())
    if args.quick:
        objects, points, threads = (8, 64), (30_000, 120_000), args.threads or (1,)
        repeats = 100 if args.repeats is None else args.repeats
        ref_repeats = min(ref_repeats, 2)
    if repeats < 1 or ref_repeats < 1 or 0 in threads:
        print("repeats and threads must be >= 1", file=sys.stderr)
        return 2

    def progress(case: Case) -> None:
        name = f"{case.implementation} threads={case.threads} objects={case.objects}"
        line = f"  {name} points={case.points}: p50 {case.p50_ms:.2f} ms"
        print(line, file=sys.stderr, flush=True)

    config = None
    if args.params_file:
        try:
            config = estimator_config(node_values(args.params_file, NODE_NAME))
        except (OSError, ValueError) as err:
            print(f"cannot use --params-file: {err}", file=sys.stderr)
            return 2
    reference = not args.no_reference and config is None
    cases = run_grid(objects, points, threads, repeats, ref_repeats, reference, progress, config)
    print(format_table(cases))
    if args.output is not None:
        args.output.parent.mkdir(parents=True, exist_ok=True)
        args.output.write_text(json.dumps(to_json(cases), indent=2) + "\n")
        print(f"wrote {args.output}")
    return 0


def _run_node(args: argparse.Namespace) -> int:
    from importance_lab.dds import live_bench

    bag = args.live if args.live is not None else args.soak
    if not bag.exists():
        print(f"no such bag: {bag}", file=sys.stderr)
        return 2
    if min(args.rate) <= 0 or args.ticks < 1:
        print("rates must be > 0 and --ticks >= 1", file=sys.stderr)
        return 2
    try:
        if args.live is not None:
            return live_bench.run_live(bag, args.rate, args.output, args.cpu, args.harness_cpu)
        return live_bench.run_soak(bag, args.ticks, args.rate[0], args.output)
    except RuntimeError as err:
        print(f"importance bench: {err}", file=sys.stderr)
        return 2
