"""Setup failures name the step and what to do; an up-to-date environment is a no-op."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import pytest


def _bootstrap(repo_root: Path, env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, str(repo_root / "tools" / "bootstrap.py")],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_up_to_date_environment_is_a_quick_no_op(repo_root: Path) -> None:
    env = dict(os.environ, IMPORTANCE_VENV=str(Path(sys.executable).parent.parent))
    run = _bootstrap(repo_root, env)
    assert run.returncode == 0, run.stderr
    assert "environment up to date" in run.stdout


def test_missing_build_tool_is_named_with_a_remedy(repo_root: Path, tmp_path: Path) -> None:
    env = {"PATH": str(tmp_path), "HOME": str(tmp_path), "IMPORTANCE_VENV": str(tmp_path / "v")}
    run = _bootstrap(repo_root, env)
    assert run.returncode == 1
    assert "setup failed at step 'interfaces'" in run.stderr
    assert "`cmake` is not on PATH" in run.stderr and "apt-get install cmake" in run.stderr
    assert "Traceback" not in run.stderr
    assert not (tmp_path / "v").exists(), "nothing is created before the checks pass"


def test_unreachable_registry_is_named_with_a_remedy(repo_root: Path, tmp_path: Path) -> None:
    env = dict(
        os.environ,
        IMPORTANCE_VENV=str(tmp_path / "v"),
        PIP_INDEX_URL="http://127.0.0.1:9/simple",
        PIP_EXTRA_INDEX_URL="",
        PIP_FIND_LINKS="",
        PIP_NO_INDEX="0",
        PIP_RETRIES="0",
        PIP_DEFAULT_TIMEOUT="2",
        PIP_CONFIG_FILE=os.devnull,
    )
    run = _bootstrap(repo_root, env)
    assert run.returncode == 1
    assert "setup failed at step 'packages'" in run.stderr
    assert "registry" in run.stderr and "Traceback" not in run.stderr.split("what to do")[-1]


def _bootstrap_module(repo_root: Path) -> ModuleType:
    spec = importlib.util.spec_from_file_location(
        "bootstrap", repo_root / "tools" / "bootstrap.py"
    )
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_browser_step_finds_the_installed_chromium(repo_root: Path) -> None:
    bootstrap = _bootstrap_module(repo_root)
    found = bootstrap.find_chromium()
    assert found is not None, "tools/bootstrap.py should have installed chromium"
    bootstrap.step_browser()  # nothing to do


def test_missing_browser_without_root_names_what_to_install(
    repo_root: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    bootstrap = _bootstrap_module(repo_root)
    monkeypatch.delenv("IMPORTANCE_CHROMIUM", raising=False)
    monkeypatch.setattr(bootstrap.shutil, "which", lambda name: None)
    monkeypatch.setattr(bootstrap.os, "geteuid", lambda: 1000)
    with pytest.raises(bootstrap.SetupError) as err:
        bootstrap.step_browser()
    text = str(err.value)
    assert "setup failed at step 'browser'" in text
    assert "apt-get install -y chromium" in text and "IMPORTANCE_CHROMIUM" in text


def test_browser_override_must_be_executable(
    repo_root: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    bootstrap = _bootstrap_module(repo_root)
    monkeypatch.setenv("IMPORTANCE_CHROMIUM", str(tmp_path / "nope"))
    with pytest.raises(bootstrap.SetupError, match="is not an executable file"):
        bootstrap.step_browser()
