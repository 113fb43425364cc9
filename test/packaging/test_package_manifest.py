"""Each package.xml tells the truth: every ROS package its code imports is an exec_depend;
the runtime names none of the lab's dependencies; the ROS-free layers import no ROS."""

from __future__ import annotations

import ast
import re
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from pathlib import Path

import pytest

PURE_LAYERS = ("core", "planner", "scoring", "estimator.py", "testing", "consumers")
# package folder (relative to the repository) -> its source folders
PACKAGE_SOURCES = {
    ".": ("importance_node", "msg_adapters", "launch"),
    "lab": ("importance_lab",),
}
# What only the offline lab uses: the runtime's manifest and setup.py never name them.
LAB_ONLY = ("sklearn", "scipy", "matplotlib", "sumo", "ray", "playwright")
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
    "scipy": "python3-scipy",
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


def _sources(package: Path, folders: tuple[str, ...]) -> list[Path]:
    return sorted(p for folder in folders for p in (package / folder).rglob("*.py"))


def _declared(package: Path, tags: tuple[str, ...] = ("exec_depend", "depend")) -> set[str]:
    manifest = ET.parse(package / "package.xml").getroot()
    assert manifest.get("format") == "3"
    return {e.text or "" for tag in tags for e in manifest.iter(tag)}


def _ros_package(module: str) -> str | None:
    if module in ROS_MODULES:
        return ROS_MODULES[module]
    return module if module.endswith("_msgs") else None


@pytest.mark.parametrize("folder", sorted(PACKAGE_SOURCES))
def test_every_imported_ros_package_is_an_exec_depend(repo_root: Path, folder: str) -> None:
    package = repo_root / folder
    declared = _declared(package)
    used = {
        pkg: path.relative_to(repo_root)
        for path in _sources(package, PACKAGE_SOURCES[folder])
        for module in _imports(path)
        if (pkg := _ros_package(module)) is not None
    }
    missing = {pkg: str(where) for pkg, where in used.items() if pkg not in declared}
    assert not missing, f"imported but not in {folder}/package.xml exec_depend: {missing}"
    assert "rclpy" in used and "importance_msgs" in used


def test_the_lab_depends_on_the_runtime_and_the_runtime_names_no_lab_dependency(
    repo_root: Path,
) -> None:
    assert "importance_node" in _declared(repo_root / "lab")
    runtime = (repo_root / "package.xml").read_text() + (repo_root / "setup.py").read_text()
    named = [n for n in (*LAB_ONLY, "importance_lab") if re.search(rf"\b{n}\b", runtime, re.I)]
    assert named == [], f"the runtime's package.xml / setup.py name {named}"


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
    all_used: set[str] = set()
    for folder, sources in PACKAGE_SOURCES.items():
        declared = _declared(repo_root / folder)
        used = {m for path in _sources(repo_root / folder, sources) for m in _imports(path)}
        all_used |= used
        for module, key in PYTHON_MODULES.items():
            if module not in used:
                continue
            if key is not None:
                assert key in declared, f"{folder}: {module} is imported: add <exec_depend>{key}"
            else:
                assert module not in declared and f"python3-{module}" not in declared
    assert {"torch", "rosbags", "sklearn"} <= all_used
    readme = (repo_root / "README.md").read_text()
    section = readme[readme.index("rosdep") :]
    for name in PIP_ONLY_DISTRIBUTIONS:
        assert f"`{name}`" in section[:1500], f"README must say {name} has no rosdep key (pip)"
