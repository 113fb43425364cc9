"""importance_node: counterfactual object importance for driving, as a ROS 2 package.

The runtime only: the ROS-free core in :mod:`importance_node.core`,
:mod:`importance_node.planner`, :mod:`importance_node.scoring`,
:mod:`importance_node.estimator` and the parameter schema :mod:`importance_node.parameters`;
the rclpy wiring in :mod:`importance_node.ros`. Offline tools (evaluation, scenes, HOIST)
are in the separate ``importance_lab`` package (docs/architecture.md).
"""

__version__ = "0.1.0"
