"""Entry point of ``ros2 run importance_node estimator`` (Jazzy-style shutdown)."""

from __future__ import annotations

import sys

import rclpy
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.utilities import try_shutdown


def main(args: list[str] | None = None) -> int:
    """Run the estimator node until Ctrl-C or an external shutdown.

    :return: 0 on a normal stop, 2 when the parameters are invalid at start.
    """
    rclpy.init(args=args)
    # Imported after init so that ``--ros-args`` errors surface first and fast.
    from importance_node.ros.node import EstimatorNode

    node = None
    try:
        node = EstimatorNode()
        executor = MultiThreadedExecutor(num_threads=3)
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ValueError as err:  # invalid parameters: a clear message, no traceback
        print(f"estimator: invalid parameters: {err}", file=sys.stderr)
        return 2
    finally:
        if node is not None:
            node.destroy_node()
        try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
