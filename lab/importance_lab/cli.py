"""The ``importance`` command: offline tools as subcommands.

Each subcommand lives in :mod:`importance_lab.commands` as a module exposing
``register(subparsers) -> None``; the module is imported only when the command line asks
for it, so ``importance --help`` stays fast and one broken tool never hides the others.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

# subcommand -> (module under importance_lab.commands, one-line help)
SUBCOMMANDS: dict[str, tuple[str, str]] = {
    "eval": ("evaluate", "replay labelled bags and score them against their labels"),
    "calibrate": ("calibrate", "fit the live normalization constants on labelled bags"),
    "combiner": ("combiner", "fit the learned combiner's weights and threshold on labelled bags"),
    "scenes": ("scenes", "generate HOIST-like scenes with SUMO and record them as bags"),
    "play": ("play", "publish a rosbag2 bag over DDS with its recorded timing"),
    "record": ("record", "record topics from DDS into a rosbag2 bag"),
    "bench": ("bench", "measure estimator tick latency and throughput"),
    "hoist": ("hoist", "convert the HOIST dataset into bags and labels"),
    "alerts": ("alerts", "count alert-level changes (flicker) of the alert logic on bags"),
    "hud-bench": ("hud_bench", "measure HUD latency, estimator publish to drawn in Chromium"),
    "watch-only": ("watch_only", "judge object importance by SUMO's driver on saved states"),
}


def build_parser(names: Sequence[str] | None = None) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="importance", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in names if names is not None else SUBCOMMANDS:
        module_name, help_text = SUBCOMMANDS[name]
        module = importlib.import_module(f"importance_lab.commands.{module_name}")
        command = sub.add_parser(name, help=help_text, description=help_text)
        module.register(command)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    # Import only the asked-for tool unless the user wants the overview.
    chosen = [argv[0]] if argv and argv[0] in SUBCOMMANDS else None
    args = build_parser(chosen).parse_args(argv)
    result: int = args.func(args)
    return result


if __name__ == "__main__":
    sys.exit(main())
