"""Every estimator key describes itself (description, unit, range) from one place, and
the declared ranges are the ones the config itself enforces."""

from __future__ import annotations

import math

import pytest

from importance_node.core.config import EstimatorConfig
from importance_node.core.config_meta import ParamInfo, parameter_info

INFO = parameter_info(EstimatorConfig)
DEFAULTS = EstimatorConfig().to_flat()
NUMERIC = sorted(k for k, v in DEFAULTS.items() if type(v) in (int, float))


def test_every_key_has_its_own_description() -> None:
    assert sorted(INFO) == sorted(DEFAULTS)
    texts = [info.description for info in INFO.values()]
    for key, info in INFO.items():
        assert len(info.description) >= 8 and "config.py" not in info.description, key
    # A few booleans share a short name's meaning, but no text is a generic fallback.
    assert len(set(texts)) == len(texts)


@pytest.mark.parametrize("key", NUMERIC)
def test_numeric_keys_have_a_range_holding_the_default(key: str) -> None:
    info = INFO[key]
    assert info.low is not None and info.high is not None, key
    assert math.isfinite(info.low) and math.isfinite(info.high) and info.low < info.high
    assert info.contains(float(DEFAULTS[key])), key
    assert info.interval() in info.text()
    if info.unit:
        assert f"[{info.unit}]" in info.text()


def _rejects(key: str, value: float) -> bool:
    try:
        EstimatorConfig().replace_flat({key: value})
    except ValueError:
        return True
    return False


@pytest.mark.parametrize("key", NUMERIC)
def test_config_enforces_exactly_the_declared_range(key: str) -> None:
    info: ParamInfo = INFO[key]
    assert info.low is not None and info.high is not None
    integer = isinstance(DEFAULTS[key], int)
    step = 1 if integer else max(1e-6, 1e-9 * abs(info.high - info.low))
    below, above = info.low - step, info.high + step
    if integer:
        below, above = int(below), int(above)
    assert _rejects(key, below), f"{key}={below} below the range is accepted"
    assert _rejects(key, above), f"{key}={above} above the range is accepted"
    for end, is_open in ((info.low, info.open_low), (info.high, info.open_high)):
        value = int(end) if integer else float(end)
        if is_open:
            assert _rejects(key, value), f"{key}={value} (open end) is accepted"
        else:
            # A cross-key rule (e.g. max_obstacle_height > ground_clearance) may still
            # refuse an end, but never the key's own range.
            try:
                EstimatorConfig().replace_flat({key: value})
            except ValueError as err:
                assert "must exceed" in str(err), f"{key}={value} (closed end) refused: {err}"


def test_read_only_keys_are_the_model_file_and_its_pin() -> None:
    fixed = sorted(k for k, info in INFO.items() if info.read_only)
    assert fixed == ["planner.model_path", "planner.model_sha256"]
