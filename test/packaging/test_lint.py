"""The linters as tests: ruff (lint + format) over the tree, mypy with the pinned config."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

BIN = Path(sys.executable).parent


def _run(repo_root: Path, *cmd: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(cmd, cwd=repo_root, capture_output=True, text=True, timeout=600)


def test_ruff_lint(repo_root: Path) -> None:
    run = _run(repo_root, str(BIN / "ruff"), "check", "--no-cache", ".")
    assert run.returncode == 0, run.stdout[-6000:] + run.stderr[-2000:]


def test_ruff_format(repo_root: Path) -> None:
    run = _run(repo_root, str(BIN / "ruff"), "format", "--check", "--no-cache", ".")
    assert run.returncode == 0, run.stdout[-6000:] + run.stderr[-2000:]


@pytest.mark.slow
def test_mypy(repo_root: Path) -> None:
    run = _run(
        repo_root,
        str(BIN / "mypy"),
        "--config-file",
        "mypy.ini",
        "--cache-dir",
        str(repo_root / "build" / "mypy_cache"),
    )
    assert run.returncode == 0, run.stdout[-6000:] + run.stderr[-2000:]
