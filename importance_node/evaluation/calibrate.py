"""Fitting the node's live normalization constants and importance threshold on labelled bags.

Live normalization (:class:`~importance_node.core.config.NormalizationConfig`) maps raw
scores to [0, 1] with fixed constants. Fitting them on a calibration set as the paper
normalizes its test set (``removal_max`` = max raw removal score, ``perturbation_min/max``
= min/max raw perturbation score, over the labelled objects at their annotation frames)
makes the live scores equal the paper's pooled scores on that set. The threshold is then
the one maximizing F1 of the live importance (second replay with the fitted constants),
placed midway to the next lower score so float rounding cannot flip a decision.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

import numpy as np

from importance_node.core.config import EstimatorConfig
from importance_node.evaluation.methods import ObjectRecord, labels_of, ours_live
from importance_node.evaluation.metrics import best_f1, compute_scores
from importance_node.evaluation.params import NODE_NAME, write_params
from importance_node.evaluation.pipeline import evaluate_offline
from importance_node.evaluation.replay import ReplaySettings
from importance_node.evaluation.tables import FULL

SCENES_COMMENT = "calibrated on scenes:"


@dataclass(frozen=True)
class Calibration:
    config: EstimatorConfig
    values: dict[str, float]
    scenes: list[str]
    f1: float
    n: int
    failures: list[str]


def fit_constants(records: list[ObjectRecord], base: EstimatorConfig) -> dict[str, float]:
    """``normalization.*`` constants from the raw scores (base values kept when the data
    cannot determine one, e.g. no object with LiDAR points)."""
    flat = base.to_flat()
    rs = np.array([r.removal_raw for r in records], dtype=np.float64)
    vs = np.array([r.perturbation_raw for r in records], dtype=np.float64)
    rs, vs = rs[np.isfinite(rs)], vs[np.isfinite(vs)]
    values = {k: float(flat[k]) for k in ("normalization.removal_max",  # type: ignore[arg-type]
              "normalization.perturbation_min", "normalization.perturbation_max")}  # fmt: skip
    if rs.size and rs.max() > 0:
        values["normalization.removal_max"] = float(rs.max())
    if vs.size and vs.max() > vs.min():
        values["normalization.perturbation_min"] = float(vs.min())
        values["normalization.perturbation_max"] = float(vs.max())
    return values


def f1_threshold(y_true: np.ndarray, score: np.ndarray) -> float:
    """F1-maximizing threshold, midway between the optimal score and the next lower one."""
    if not y_true.any():
        raise ValueError("no important object in the calibration set: threshold undefined")
    _, best = best_f1(y_true, score)
    lower = score[score < best]
    return float((best + (lower.max() if lower.size else 0.0)) / 2.0)


def calibrate(
    paths: list[Path],
    base: EstimatorConfig,
    workers: int = 1,
    stream: TextIO | None = None,
    settings: ReplaySettings | None = None,
) -> Calibration:
    """Two replays of the full method: raw scores -> constants; live importance -> threshold.

    :raises ValueError: when no scene could be replayed or nothing is labelled important.
    """
    first = evaluate_offline(paths, base, (FULL,), workers, False, settings, stream)
    records = first.records.get(FULL, [])
    if not records:
        raise ValueError("no labelled objects could be replayed; see the failures above")
    values = fit_constants(records, base)
    fitted = base.replace_flat(values)
    second = evaluate_offline(paths, fitted, (FULL,), workers, False, settings, stream)
    live = second.records.get(FULL, [])
    y_true, score = labels_of(live), ours_live(live)
    values["threshold"] = min(1.0, max(0.0, f1_threshold(y_true, score)))
    final = fitted.replace_flat({"threshold": values["threshold"]})
    f1 = compute_scores(y_true, score).f1
    return Calibration(
        final, values, second.scenes, f1, len(live), first.failures + second.failures
    )


def write_calibration(calibration: Calibration, path: Path, node: str = NODE_NAME) -> Path:
    """The fitted keys as a ``--params-file`` YAML naming the calibration scenes."""
    comment = "\n".join([
        "Live normalization constants and importance threshold fitted by 'importance calibrate'",
        f"on {calibration.n} labelled objects; OT-F1 on that set {calibration.f1:.3f}.",
        "Evaluate on other scenes: 'importance eval' warns about any scene listed here.",
        f"{SCENES_COMMENT} {' '.join(calibration.scenes)}",
    ])  # fmt: skip
    return write_params(path, calibration.values, comment, node)


def calibration_scenes(path: Path) -> set[str]:
    """Scenes a params file written by :func:`write_calibration` was fitted on."""
    for line in Path(path).read_text().splitlines():
        if line.startswith(f"# {SCENES_COMMENT}"):
            return set(line.split(":", 1)[1].split())
    return set()


def overlap_warning(path: Path | None, scenes: list[str]) -> str | None:
    """A warning when evaluated scenes were used to calibrate ``path``."""
    if path is None:
        return None
    used = sorted(calibration_scenes(path) & set(scenes))
    if not used:
        return None
    return (f"WARNING: {len(used)} evaluated scene(s) were used to calibrate {path}: "
            f"{' '.join(used[:10])}{' ...' if len(used) > 10 else ''}")  # fmt: skip


def describe(calibration: Calibration) -> str:
    lines = [f"{k} = {v:.6g}" for k, v in sorted(calibration.values.items())]
    lines.append(f"OT-F1 of the live importance on the calibration set: {calibration.f1:.3f} "
                 f"({calibration.n} objects, {len(calibration.scenes)} scenes)")  # fmt: skip
    if math.isnan(calibration.f1):
        lines.append("no important object in the calibration set")
    return "\n".join(lines)
