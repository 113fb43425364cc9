"""``importance combiner fit SETS... --calibration SETS... --out FILE``: fit the learned
combiner's weights on development (generation) bags and its flag threshold on separate
calibration bags, and write its parameter file (docs/combiner.md).

Exit status: 0 written, 1 when the fit failed, 2 on bad arguments.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from importance_lab.evaluation.combiner_fit import collect, describe, fit_combiner
from importance_lab.evaluation.params import NODE_NAME, node_values
from importance_node.parameters import estimator_config


def register(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="combiner_command", metavar="ACTION", required=True)
    fit = sub.add_parser("fit", help="fit the learned combiner and write its parameter file")
    fit.add_argument("paths", nargs="+", type=Path,
                     help="development bag folders (or folders of them): the weights")  # fmt: skip
    fit.add_argument("--calibration", nargs="+", type=Path, required=True,
                     help="other bag folders to place the flag threshold on")  # fmt: skip
    fit.add_argument("--out", type=Path, required=True, help="combiner YAML to write")
    fit.add_argument("--params-file", type=Path, action="append",
                     help="node parameter YAMLs the features are computed with "
                     "(default: the installed calibration, as the node runs)")  # fmt: skip
    fit.add_argument("--node-name", default=NODE_NAME, help="node name in the YAML files")
    fit.add_argument("--cache", type=Path,
                     help="keep each scene's features here and reuse them while bag, labels, "
                     "configuration and code are unchanged")  # fmt: skip
    fit.set_defaults(func=run_fit)


def run_fit(args: argparse.Namespace) -> int:
    try:
        config = estimator_config(node_values(args.params_file, args.node_name))
    except (OSError, ValueError) as err:
        print(f"cannot use --params-file: {err}", file=sys.stderr)
        return 2
    try:
        train = collect(args.paths, config, args.cache)
        calibration = collect(args.calibration, config, args.cache)
        model = fit_combiner(train, calibration)
    except ValueError as err:
        print(f"combiner fit failed: {err}", file=sys.stderr)
        return 1
    provenance = {
        "fitted_by": "importance combiner fit",
        "objects": len(train.y),
        "important": int(train.y.sum()),
        "fit_scenes": list(train.scenes),
        "calibration_scenes": list(calibration.scenes),
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    header = "# The learned combiner (docs/combiner.md), written by 'importance combiner fit'.\n"
    args.out.write_text(header + model.to_yaml(provenance))
    print(describe(model))
    print(f"{len(train.y)} objects ({int(train.y.sum())} important) fitted, "
          f"{len(calibration.y)} for the threshold; wrote {args.out}")  # fmt: skip
    return 0
