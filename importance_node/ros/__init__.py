"""The live rclpy node (``ros2 run importance_node estimator``), bag player and recorder.

Only this subpackage imports ``rclpy.node``; adapters live in :mod:`msg_adapters` and the
estimator in :mod:`importance_node.estimator`.
"""
