"""importance_node: counterfactual object importance for driving, as a ROS 2 package.

The ROS-free core lives in :mod:`importance_node.core`, :mod:`importance_node.planner`,
:mod:`importance_node.scoring` and :mod:`importance_node.estimator`; the rclpy wiring in
:mod:`importance_node.ros`; offline tools (evaluation, scenes, HOIST) beside them.
"""

__version__ = "0.1.0"
