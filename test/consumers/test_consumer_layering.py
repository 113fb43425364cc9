"""The consumers see only the estimator's published messages: no estimator internals."""

from __future__ import annotations

import ast
from pathlib import Path

# What a downstream node cannot have: the estimator, its stages, its node, the lab.
FORBIDDEN = ("importance_node.estimator", "importance_node.scoring", "importance_node.planner",
             "importance_node.core", "importance_node.ros.node", "importance_node.ros.inputs",
             "importance_lab", "torch")  # fmt: skip


def _imports(path: Path) -> set[str]:
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            found.add(node.module)
    return found


def test_consumers_and_their_nodes_import_no_estimator_internals(repo_root: Path) -> None:
    package = repo_root / "importance_node"
    files = sorted((package / "consumers").rglob("*.py"))
    files += [package / "ros" / "alert_node.py", package / "ros" / "hud_node.py"]
    bad = {
        str(f.relative_to(repo_root)): sorted(m for m in _imports(f) if m.startswith(FORBIDDEN))
        for f in files
    }
    assert {k: v for k, v in bad.items() if v} == {}
