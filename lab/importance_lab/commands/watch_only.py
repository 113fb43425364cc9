"""``importance watch-only DIR...``: judge object importance by SUMO's driver alone.

Exit status: 0 when every scene was measured, 1 when any failed (each listed by name),
2 on bad arguments.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from importance_node.core.config import PRESETS


def register(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "folders", nargs="+", type=Path,
        help="folders of generated scenes (bags with <scene>.sumo/ beside them), one set each",
    )  # fmt: skip
    parser.add_argument("--out", type=Path, required=True, help="report folder to write")
    parser.add_argument("--horizon", type=float, default=5.0, help="rollout length [s]")
    parser.add_argument(
        "--k", default="1,2,3,4,5", help="comma-separated top-k budgets (besides flagged)"
    )
    parser.add_argument("--draws", type=int, default=3, help="random rankings per scene")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random rankings")
    parser.add_argument(
        "--params-file", type=Path, action="append",
        help="node parameter YAML for the estimator (as for importance eval)",
    )  # fmt: skip
    parser.add_argument("--preset", choices=sorted(PRESETS), help="estimator preset")
    parser.add_argument(
        "-j", "--jobs", type=int, default=1,
        help="scenes measured at once, each in its own process and SUMO (default 1)",
    )  # fmt: skip
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from importance_lab.evaluation.params import resolve
    from importance_lab.evaluation.replay import ReplaySettings
    from importance_lab.watch_only.measure import (
        Options,
        by_network,
        estimator_scorer,
        measure_set,
        networks_of,
        write_scene_rows,
    )
    from importance_lab.watch_only.report import format_set, write_report
    from importance_node.parameters import PRESET_PARAMETER, estimator_config

    if args.jobs < 1:
        print("importance watch-only: error: --jobs must be >= 1", file=sys.stderr)
        return 2
    try:
        options = Options(args.horizon, tuple(int(k) for k in args.k.split(",") if k.strip()),
                          args.draws, args.seed)  # fmt: skip
        overrides = {PRESET_PARAMETER: args.preset} if args.preset else {}
        values, calibration = resolve(args.params_file, overrides=overrides)
        config, settings = estimator_config(values), ReplaySettings.from_node(values)
    except (OSError, ValueError) as err:
        print(f"importance watch-only: error: {err}", file=sys.stderr)
        return 2
    print(calibration.note)
    scorer = estimator_scorer(config, settings)
    sets = [
        part
        for folder in args.folders
        for part in by_network(
            measure_set(folder, options, scorer, workers=args.jobs), networks_of(folder)
        )
    ]
    command = _command(args)
    for s in sets:
        print(format_set(s, options, None))
    report = write_report(sets, options, args.out, command)
    write_scene_rows(sets, args.out / "watch_only_scenes.csv")
    print(f"report: {report.resolve()}")
    failed = [f for s in sets for f in s.failures]
    return 1 if failed or not any(s.scenes for s in sets) else 0


def _command(args: argparse.Namespace) -> str:
    """The command line that gives this report (every option spelled out)."""
    words = ["importance", "watch-only", *map(str, args.folders), "--out", str(args.out)]
    words += ["--horizon", f"{args.horizon:g}", "--k", args.k, "--draws", str(args.draws)]
    words += ["--seed", str(args.seed)]
    for path in args.params_file or []:
        words += ["--params-file", str(path)]
    if args.preset:
        words += ["--preset", args.preset]
    return shlex.join(words)
