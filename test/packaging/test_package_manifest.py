"""package.xml tells the truth: every ROS package the code imports is an exec_depend, and
the ROS-free layers import no ROS at all."""

from __future__ import annotations

import ast
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from pathlib import Path

PURE_LAYERS = ("core", "planner", "scoring", "estimator.py", "reference.py", "consumers")
# Python modules that belong to a ROS package of a different name.
ROS_MODULES = {
    "rclpy": "rclpy",
    "rosgraph_msgs": "rosgraph_msgs",
    "launch": "launch",
    "launch_ros": "launch_ros",
    "ament_index_python": "ament_index_python",
}
# Third-party Python modules the installed code imports -> their rosdep key (checked
# against ros/rosdistro rosdep/python.yaml), or None: no key, installed by pip.
PYTHON_MODULES: dict[str, str | None] = {
    "numpy": "python3-numpy",
    "yaml": "python3-yaml",
    "sklearn": "python3-sklearn",
    "matplotlib": "python3-matplotlib",
    "torch": None,
    "rosbags": None,
}
PIP_ONLY_DISTRIBUTIONS = ("torch", "rosbags", "mcap")


def _imports(path: Path) -> Iterator[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.module.split(".")[0]


def _sources(
    repo_root: Path, folders: tuple[str, ...] = ("importance_node", "msg_adapters")
) -> list[Path]:
    return sorted(p for folder in (*folders, "launch") for p in (repo_root / folder).rglob("*.py"))


def _declared(repo_root: Path, tags: tuple[str, ...] = ("exec_depend", "depend")) -> set[str]:
    manifest = ET.parse(repo_root / "package.xml").getroot()
    return {e.text or "" for tag in tags for e in manifest.iter(tag)}


def _ros_package(module: str) -> str | None:
    if module in ROS_MODULES:
        return ROS_MODULES[module]
    return module if module.endswith("_msgs") else None


def test_every_imported_ros_package_is_an_exec_depend(repo_root: Path) -> None:
    manifest = ET.parse(repo_root / "package.xml").getroot()
    assert manifest.get("format") == "3"
    declared = {e.text for e in manifest.iter("exec_depend")} | {
        e.text for e in manifest.iter("depend")
    }
    used = {
        pkg: path.relative_to(repo_root)
        for path in _sources(repo_root)
        for module in _imports(path)
        if (pkg := _ros_package(module)) is not None
    }
    missing = {pkg: str(where) for pkg, where in used.items() if pkg not in declared}
    assert not missing, f"imported but not in package.xml exec_depend: {missing}"
    assert "rclpy" in used and "importance_msgs" in used


def test_pure_layers_import_no_ros(repo_root: Path) -> None:
    package = repo_root / "importance_node"
    offenders = []
    for layer in PURE_LAYERS:
        target = package / layer
        files = [target] if target.is_file() else sorted(target.rglob("*.py"))
        for path in files:
            bad = [
                m for m in _imports(path) if _ros_package(m) or m in ("msg_adapters", "rosbags")
            ]
            if bad:
                offenders.append(f"{path.relative_to(repo_root)}: {sorted(set(bad))}")
    assert not offenders, offenders


def test_launch_and_index_packages_are_exec_depends(repo_root: Path) -> None:
    declared = _declared(repo_root)
    assert {"launch", "launch_ros", "ament_index_python"} <= declared


def test_third_party_imports_have_a_rosdep_key_or_are_pip_only(repo_root: Path) -> None:
    declared = _declared(repo_root)
    sources = _sources(repo_root, ("importance_node", "msg_adapters", "importance_lab"))
    used = {m for path in sources for m in _imports(path)}
    for module, key in PYTHON_MODULES.items():
        if module not in used:
            continue
        if key is not None:
            assert key in declared, f"{module} is imported: add <exec_depend>{key}</exec_depend>"
        else:
            assert module not in declared and f"python3-{module}" not in declared
    assert {"torch", "rosbags", "sklearn"} <= used
    readme = (repo_root / "README.md").read_text()
    section = readme[readme.index("rosdep") :]
    for name in PIP_ONLY_DISTRIBUTIONS:
        assert f"`{name}`" in section[:1500], f"README must say {name} has no rosdep key (pip)"
