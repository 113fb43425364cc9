"""Entry point of ``ros2 run importance_node estimator`` (Jazzy-style shutdown)."""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.utilities import ok, remove_ros_args, try_shutdown

from importance_node.package_files import use_dds_profile

DESCRIPTION = """\
Live object importance: one estimator tick per LiDAR sweep.

inputs (parameters lidar_topic, odometry_topic, objects_topic, route_topic):
  /carla/ego_vehicle/lidar      sensor_msgs/PointCloud2 (sensor-data QoS)
  /carla/ego_vehicle/odometry   nav_msgs/Odometry
  /carla/ego_vehicle/objects    derived_object_msgs/ObjectArray (detections_type)
  /carla/ego_vehicle/waypoints  nav_msgs/Path (transient local)
outputs:
  ~/objects (importance_msgs/ObjectImportanceArray), ~/markers (MarkerArray),
  ~/ego_plan (nav_msgs/Path), /diagnostics
"""
EPILOG = """\
ROS arguments go after --ros-args, e.g.
  estimator --ros-args --params-file config/estimator.yaml -p use_sim_time:=true
every parameter, its unit and default: config/estimator.yaml (share/importance_node/config)
"""


def _parse(argv: list[str], prog: str, description: str, epilog: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog=prog,
        description=description,
        epilog=epilog,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    return parser.parse_args(remove_ros_args(argv)[1:])


def run_node(
    prog: str,
    description: str,
    epilog: str,
    make_node: Callable[[], Node],
    args: list[str] | None = None,
) -> int:
    """Parse ``--help``, init rclpy, spin ``make_node()`` until Ctrl-C or shutdown.

    ``make_node`` is called after ``rclpy.init`` (so it may import heavy modules then).

    :return: 0 on a normal stop, 2 when the parameters are invalid at start, 1 when the
        node cannot start (an OSError such as a port in use).
    """
    argv = list(sys.argv if args is None else [prog, *args])
    _parse(argv, prog, description, epilog)  # --help, or an error for stray non-ROS arguments
    use_dds_profile()  # before the first participant is created
    rclpy.init(args=argv)
    node = None
    try:
        # A node that needs more than short callbacks runs that work in a thread of its own
        # (the estimator's tick, see node.py): the MultiThreadedExecutor's main loop busy-waits
        # re-submitting queued callbacks while they wait for the GIL. Made before the node:
        # an executor built after a stop signal shut the context down fails half-built.
        executor = SingleThreadedExecutor()
        node = make_node()
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ValueError as err:  # invalid parameters: a clear message, no traceback
        print(f"{prog}: invalid parameters: {err}", file=sys.stderr)
        return 2
    except OSError as err:  # e.g. the HUD's port is taken
        print(f"{prog}: {err}", file=sys.stderr)
        return 1
    except Exception as err:
        if not _stopped_by_signal(err):
            raise
        # SIGINT/SIGTERM arrived while the node was starting or taking a message: rclpy
        # shut the context down under it (an RCLError from creating the next entity), or
        # the KeyboardInterrupt surfaced inside rclpy's C++ take as a RuntimeError: a clean
        # stop.
    finally:
        if node is not None:
            node.destroy_node()
        try_shutdown()
    return 0


def _stopped_by_signal(err: BaseException, grace_s: float = 0.5) -> bool:
    """Whether ``err`` came from a stop signal: a KeyboardInterrupt in its chain, or the
    context shut down (by rclpy's signal handler) within ``grace_s``."""
    cause: BaseException | None = err
    while cause is not None:
        if isinstance(cause, KeyboardInterrupt):
            return True
        cause = cause.__cause__ or cause.__context__
    deadline = time.monotonic() + grace_s
    while ok():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.02)
    return True


def _estimator() -> Node:
    # Imported after init so that ``--ros-args`` errors surface first and fast.
    from importance_node.ros.node import EstimatorNode

    return EstimatorNode()


def main(args: list[str] | None = None) -> int:
    """Run the estimator node until Ctrl-C or an external shutdown.

    :return: 0 on a normal stop, 2 when the parameters are invalid at start.
    """
    return run_node("estimator", DESCRIPTION, EPILOG, _estimator, args)


if __name__ == "__main__":
    sys.exit(main())
