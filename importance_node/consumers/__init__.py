"""Reference consumers of the estimator's output (ROS-free logic).

Nothing here imports the estimator or rclpy: the consumers see only what the estimator
publishes (``importance_msgs``), so they are what any downstream node could be. The node
wiring lives in :mod:`importance_node.ros.alert_node` and :mod:`importance_node.ros.hud_node`.
"""
