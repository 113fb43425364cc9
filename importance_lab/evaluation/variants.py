"""Estimator runs behind the table rows: the full method and one switch per paper ablation.

Each ablation differs from the full method by exactly one :class:`EstimatorConfig` key
(see :mod:`importance_node.core.config`); :func:`variant_config` builds it on top of the
configuration being evaluated, so calibrated constants carry over to every row.
"""

from __future__ import annotations

from typing import Any

from importance_lab.evaluation.tables import ABLATION_ROWS, FULL
from importance_node.core.config import EstimatorConfig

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
if set(ABLATION_SWITCHES) != set(ABLATION_ROWS):
    raise RuntimeError("every ablation row of tables.ABLATION_ROWS needs a switch here")

VARIANTS: tuple[str, ...] = (FULL, *ABLATION_SWITCHES)


def variant_config(base: EstimatorConfig, variant: str) -> EstimatorConfig:
    """``base`` for ``"full"``, else ``base`` with the variant's single switch flipped.

    :raises KeyError: for an unknown variant name.
    """
    if variant == FULL:
        return base
    key, value = ABLATION_SWITCHES[variant]
    return base.replace_flat({key: value})
