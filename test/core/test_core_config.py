"""EstimatorConfig: flat dotted keys, round trips, validation naming the field."""

import pytest

from importance_node.core.config import EstimatorConfig


def test_defaults_round_trip_through_flat_keys():
    cfg = EstimatorConfig()
    flat = cfg.to_flat()
    assert EstimatorConfig.from_flat(flat) == cfg
    assert flat["removal.margin"] == 1.0
    assert flat["planner.steps"] == 20 and flat["planner.dt"] == 0.25
    assert flat["perturbation.static_distance"] == 1.0
    assert flat["perturbation.moving_distance"] == 2.5
    assert flat["device"] == "cpu" and flat["threshold"] == 0.5


def test_flat_values_are_ros_parameter_types():
    for key, value in EstimatorConfig().to_flat().items():
        ok = isinstance(value, bool | int | float | str) or (
            isinstance(value, list) and all(isinstance(v, str) for v in value)
        )
        assert ok, key


def test_partial_flat_dict_and_replace_flat():
    cfg = EstimatorConfig.from_flat({"removal.margin": 2, "perturbation.hard_stop": False})
    assert cfg.removal.margin == 2.0 and isinstance(cfg.removal.margin, float)
    assert cfg.perturbation.hard_stop is False
    again = cfg.replace_flat(**{"normalization.removal_max": 5.0})
    assert again.normalization.removal_max == 5.0 and again.removal.margin == 2.0
    assert cfg.normalization.removal_max == 30.0  # frozen original untouched
    assert again.replace_flat({"pedestrian.classes": ["pedestrian"]}).pedestrian.classes == (
        "pedestrian",
    )


@pytest.mark.parametrize(
    ("key", "value", "needle"),
    [
        ("removal.margin", -1.0, "removal.margin"),
        ("removal.margin", "1", "removal.margin"),
        ("planner.steps", 0, "planner.steps"),
        ("planner.steps", 2.5, "planner.steps"),
        ("perturbation.hard_stop", 1, "perturbation.hard_stop"),
        ("normalization.perturbation_max", -30.0, "perturbation_max"),
        ("pedestrian.method", "nearest", "pedestrian.method"),
        ("pedestrian.classes", ["truck"], "pedestrian.classes"),
        ("threshold", 1.5, "threshold"),
        ("device", "tpu", "device"),
        ("torch_threads", -1, "torch_threads"),
        ("planner.kind", "torchscript", "planner.model_path"),
        ("no.such_key", 1, "no.such_key"),
    ],
)
def test_invalid_values_raise_naming_the_field(key, value, needle):
    with pytest.raises(ValueError, match=needle.replace(".", r"\.")):
        EstimatorConfig.from_flat({key: value})
