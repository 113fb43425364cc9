"""The paper's four tables (method rows x AP / OT-F1 / OT-Accuracy) from pooled records.

``records`` maps an estimator variant name (``"full"`` and the ablation names of
:data:`ABLATION_ROWS`) to the records of every scene, all variants over the same objects
in the same order. A row whose inputs are missing (e.g. pooled normalization of a
recording of the node, which carries no raw scores) is kept with a note, never dropped.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from importance_lab.evaluation import methods as m
from importance_lab.evaluation.metrics import Scores, compute_scores

FULL = "full"
LIVE = "Ours (live normalization, as published)"
POOLED = "Ours (dataset-pooled normalization, paper)"
INVERSE_DISTANCE = "Inverse Distance"
EVERYTHING = "Everything Important"

# ablation variant name -> row title (paper's Table II wording)
ABLATION_ROWS: dict[str, str] = {
    "removal_only": "Object Removal Score only",
    "perturbation_only": "Velocity Perturbations only",
    "no_hard_stop": "Ours w/o Hard Stop",
    "no_speed_up": "Ours w/o Speed Up",
    "no_lane_change": "Ours w/o Lane Change",
    "no_ego_perturbations": "Ours w/o Ego vehicle Perturbations",
    "no_index_weighting": "Ours w/o Index based Weighting",
}
# additions beyond the paper (variants.ADDITION_SWITCHES): each row turns one of them off;
# the with_* rows (variants.TRIAL_SWITCHES) turn on one the shipped configuration leaves off
ADDITION_ROWS: dict[str, str] = {
    "paper": "Paper configuration (every addition off)",
    "no_footprint": "w/o footprint conflicts (centre distance)",
    "no_speed_up_delta": "w/o speed-up delta (stopped stays stopped)",
    "no_interaction": "w/o interaction score (ties at zero)",
    "pedestrian_proximity": "pedestrians by proximity only (paper)",
    "no_attention": "w/o attention range (far conflicts count in full)",
    "no_queue": "w/o queue interaction",
    "no_coasting": "w/o track coasting (a missed object is forgotten at once)",
    "with_yield": "with yielding to crossing objects (off when shipped)",
    "with_turn_forecast": "with turning forecasts on arcs (off when shipped)",
    "with_road": "with the road relation (off when shipped)",
    "with_learned": "learned combiner instead of the rule (off when shipped)",
}
VARIANT_ROWS: dict[str, str] = {**ABLATION_ROWS, **ADDITION_ROWS}

# table key -> (title, split)
TABLES: dict[str, tuple[str, str]] = {
    "all": ("All objects (paper Table I)", "all"),
    "ablations": ("Ablations, all objects (paper Table II)", "all"),
    "ablations_live": ("Ablations, all objects, live normalization (as published)", "all"),
    "vehicles": ("Vehicles only (paper Table III)", "vehicles"),
    "pedestrians": ("Pedestrians only (paper Table IV)", "pedestrians"),
}


@dataclass(frozen=True)
class RowResult:
    """One method on one table; ``scores`` None with a ``note`` when not computable."""

    method: str
    scores: Scores | None
    y_true: np.ndarray = field(repr=False)
    y_score: np.ndarray = field(repr=False)
    note: str = ""


@dataclass(frozen=True)
class Table:
    key: str
    title: str
    rows: tuple[RowResult, ...]


Scorer = Callable[[list[m.ObjectRecord]], np.ndarray]


def _row(
    method: str, records: list[m.ObjectRecord] | None, scorer: Scorer, needs_raw: bool = False
) -> RowResult:
    empty = np.zeros(0)
    if records is None:
        return RowResult(method, None, empty, empty, "not run")
    if not records:
        return RowResult(method, None, empty, empty, "no labelled objects in this split")
    if needs_raw and not m.has_raw(records):
        return RowResult(method, None, empty, empty, "needs raw scores (offline replay only)")
    y_true, y_score = m.labels_of(records), m.scored(scorer, records)
    return RowResult(method, compute_scores(y_true, y_score), y_true, y_score)


def _pooled(with_pedestrians: bool) -> Scorer:
    def scorer(records: list[m.ObjectRecord]) -> np.ndarray:
        return m.ours_pooled(records, with_pedestrians)

    return scorer


def build_table(key: str, records: dict[str, list[m.ObjectRecord]]) -> Table:
    """One of :data:`TABLES` from the records of each variant (missing variants noted)."""
    title, split = TABLES[key]
    split_of = {name: m.subset(recs, split) for name, recs in records.items()}
    full = split_of.get(FULL)
    pooled = _pooled(with_pedestrians=split == "all")
    ran = {v: t for v, t in VARIANT_ROWS.items() if v in records}
    if key == "ablations":
        rows = [_row(POOLED, full, pooled, True)]
        rows += [_row(t, split_of.get(v), pooled, True) for v, t in ran.items()]
    elif key == "ablations_live":
        rows = [_row(LIVE, full, m.ours_live)]
        rows += [_row(t, split_of.get(v), m.ours_live) for v, t in ran.items()]
    else:
        rows = [
            _row(EVERYTHING, full, m.everything_important),
            _row(INVERSE_DISTANCE, full, m.inverse_distance),
            _row(LIVE, full, m.ours_live),
            _row(POOLED, full, pooled, True),
        ]
    return Table(key, title, tuple(rows))


def build_tables(records: dict[str, list[m.ObjectRecord]]) -> list[Table]:
    """All of :data:`TABLES`; the ablation table only when some ablation variant ran."""
    some = any(v in records for v in VARIANT_ROWS)
    keys = [k for k in TABLES if not k.startswith("ablations") or some]
    return [build_table(k, records) for k in keys]
