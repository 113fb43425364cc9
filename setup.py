"""ament_python packaging of importance_node (colcon, ``ros2 run``) and pip (editable)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "importance_node"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*", "tools", "tools.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
        (f"share/{PACKAGE}/config", glob("config/*.yaml") + glob("config/*.xml")),
    ],
    # The HUD page ships inside the package (no CDN): installed with it by pip and colcon.
    package_data={
        PACKAGE: ["py.typed"],
        f"{PACKAGE}.consumers": ["hud_static/*"],
        "importance_lab": ["scenes/ground_truth/*.yaml", "scenes/networks/*"],
    },
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="importance_node developers",
    maintainer_email="importance-node@example.org",
    description="Live object importance for driving by counterfactual reasoning.",
    license="Apache-2.0",
    python_requires=">=3.10",
    entry_points={
        "console_scripts": [
            "estimator = importance_node.ros.main:main",
            "alert = importance_node.ros.alert_node:main",
            "hud = importance_node.ros.hud_node:main",
            "importance = importance_lab.cli:main",
        ],
    },
)
