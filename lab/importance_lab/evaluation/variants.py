"""Estimator runs behind the table rows: the full method and one switch per ablation.

Each paper ablation differs from the full method by exactly one :class:`EstimatorConfig`
key (see :mod:`importance_node.core.config`); each addition beyond the paper has a row
that sets its one key back to the paper's value, each addition built but left off a row
that switches it on, and ``paper`` is the core's ``paper`` preset (all of them back at
once). :func:`variant_config` builds a row on top of the configuration being evaluated,
so calibrated constants carry over to every row.
"""

from __future__ import annotations

from typing import Any

from importance_lab.evaluation.tables import ABLATION_ROWS, ADDITION_ROWS, FULL
from importance_node.core.config import EstimatorConfig, preset_values

# variant name -> the one flat key it changes and its value
ABLATION_SWITCHES: dict[str, tuple[str, Any]] = {
    "removal_only": ("perturbation.enabled", False),
    "perturbation_only": ("removal.enabled", False),
    "no_hard_stop": ("perturbation.hard_stop", False),
    "no_speed_up": ("perturbation.speed_up", False),
    "no_lane_change": ("perturbation.lane_change", False),
    "no_ego_perturbations": ("perturbation.perturb_ego", False),
    "no_index_weighting": ("perturbation.index_weighting", False),
}
PAPER = "paper"
_PAPER_VALUES = preset_values(PAPER)
# addition row -> the one key it sets back to the paper's value (the core's preset holds it)
ADDITION_SWITCHES: dict[str, tuple[str, Any]] = {
    row: (key, _PAPER_VALUES[key])
    for row, key in {
        "no_footprint": "perturbation.conflict_geometry",
        "no_speed_up_delta": "perturbation.speed_up_delta",
        "no_interaction": "interaction.enabled",
        "pedestrian_proximity": "pedestrian.method",
        "no_attention": "interaction.attention_range",
        "no_queue": "interaction.queue",
        "no_coasting": "tracking.coast_s",
    }.items()
}
# trial row -> the one key it switches on: additions built but left off in the shipped
# configuration (decided on development sets), so their row shows what they would do
TRIAL_SWITCHES: dict[str, tuple[str, Any]] = {
    "with_yield": ("planner.yield_to_crossing", True),
    "with_turn_forecast": ("perturbation.turn_forecast", True),
    "with_road": ("road.enabled", True),
    "with_learned": ("combiner.kind", "learned"),
}
if any(_PAPER_VALUES[key] == value for key, value in TRIAL_SWITCHES.values()):
    raise RuntimeError("a trial row must switch on what the paper preset leaves off")
if set(ABLATION_SWITCHES) != set(ABLATION_ROWS) or {
    *ADDITION_SWITCHES,
    *TRIAL_SWITCHES,
    PAPER,
} != set(ADDITION_ROWS):
    raise RuntimeError("every ablation row of tables.py needs a switch here")

VARIANTS: tuple[str, ...] = (
    FULL, *ABLATION_SWITCHES, PAPER, *ADDITION_SWITCHES, *TRIAL_SWITCHES
)  # fmt: skip


def paper_config(base: EstimatorConfig) -> EstimatorConfig:
    """``base`` with the core's ``paper`` preset applied: every addition beyond the paper
    back at the paper's value, calibrated constants kept."""
    return base.replace_flat(_PAPER_VALUES)


def variant_config(base: EstimatorConfig, variant: str) -> EstimatorConfig:
    """``base`` for ``"full"``, else ``base`` with the variant's single switch flipped.

    :raises KeyError: for an unknown variant name.
    """
    if variant == FULL:
        return base
    if variant == PAPER:
        return paper_config(base)
    key, value = {**ABLATION_SWITCHES, **ADDITION_SWITCHES, **TRIAL_SWITCHES}[variant]
    return base.replace_flat({key: value})
