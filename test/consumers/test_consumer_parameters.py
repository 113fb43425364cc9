"""config/alert.yaml and config/hud.yaml mirror the schemas; invalid values are refused."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import yaml

from importance_node.consumers.alert_logic import AlertConfig
from importance_node.consumers.parameters import (
    ALERT_PARAMETERS,
    HUD_PARAMETERS,
    alert_settings,
    defaults,
    hud_settings,
)
from importance_node.parameters import Spec


@pytest.mark.parametrize(
    ("file", "node", "specs"),
    [("alert.yaml", "importance_alert", ALERT_PARAMETERS),
     ("hud.yaml", "importance_hud", HUD_PARAMETERS)],
)  # fmt: skip
def test_yaml_mirrors_every_parameter_and_default(
    repo_root: Path, file: str, node: str, specs: dict[str, Spec]
) -> None:
    params = yaml.safe_load((repo_root / "config" / file).read_text())[node]["ros__parameters"]
    assert sorted(params) == sorted(specs)
    for name, spec in specs.items():
        assert params[name] == spec.default and type(params[name]) is type(spec.default), name


def test_defaults_are_valid() -> None:
    assert alert_settings(defaults(ALERT_PARAMETERS)).logic == AlertConfig()
    hud = hud_settings(defaults(HUD_PARAMETERS))
    assert (hud.host, hud.port) == ("127.0.0.1", 8765)


@pytest.mark.parametrize(
    ("name", "value", "reason"),
    [("on_threshold", 0.1, "off_threshold < on_threshold"),
     ("stale_margin", 1.0, "stale_margin must be in"),
     ("diagnostics_period", 0.0, "diagnostics_period must be a finite number > 0"),
     ("objects_topic", "", "objects_topic must not be empty")],
)  # fmt: skip
def test_invalid_alert_parameters(name: str, value: Any, reason: str) -> None:
    with pytest.raises(ValueError, match=reason):
        alert_settings({**defaults(ALERT_PARAMETERS), name: value})


@pytest.mark.parametrize(
    ("name", "value", "reason"),
    [("host", "example.org", "host must be an IP address"),
     ("port", 70000, "port must be an integer in 0..65535"),
     ("stale_timeout", -1.0, "stale_timeout must be a finite number > 0"),
     ("max_labels", -1, "max_labels must be an integer >= 0")],
)  # fmt: skip
def test_invalid_hud_parameters(name: str, value: Any, reason: str) -> None:
    with pytest.raises(ValueError, match=reason):
        hud_settings({**defaults(HUD_PARAMETERS), name: value})
