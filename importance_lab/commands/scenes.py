"""``importance scenes generate``: HOIST-like SUMO scenes recorded as labelled bags."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from importance_lab.distributed import add_ray_argument


def register(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="scenes_command", metavar="ACTION", required=True)
    gen = sub.add_parser("generate", help="generate scenes into a folder (bags + labels)")
    gen.add_argument("--out", type=Path, required=True, help="output folder")
    gen.add_argument("--seed", type=int, default=0, help="seed of network, traffic and LiDAR")
    gen.add_argument("--count", type=int, default=12, help="number of scenes")
    net = gen.add_mutually_exclusive_group()
    net.add_argument("--net", type=Path, help="an existing SUMO .net.xml")
    net.add_argument("--grid", action="store_true", help="netgenerate grid (default)")
    net.add_argument("--spider", action="store_true", help="netgenerate spider network")
    net.add_argument("--random", action="store_true", help="netgenerate random network")
    gen.add_argument("--net-size", type=int, default=4, help="grid junctions per side etc.")
    gen.add_argument("--net-spacing", type=float, default=110.0, help="edge length [m]")
    gen.add_argument("--net-lanes", type=int, default=2, help="lanes per direction")
    for name, default in (
        ("cars", 350.0),
        ("trucks", 15.0),
        ("buses", 8.0),
        ("motorcycles", 20.0),
        ("bicycles", 30.0),
        ("pedestrians", 150.0),
    ):
        gen.add_argument(
            f"--{name}",
            type=float,
            default=default,
            help=f"{name} per hour per km of road (default {default:g})",
        )
    gen.add_argument("--lidar-channels", type=int, default=64)
    gen.add_argument("--lidar-azimuth-steps", type=int, default=1024)
    gen.add_argument("--lidar-range", type=float, default=85.0)
    gen.add_argument("--lidar-upper-fov", type=float, default=10.0)
    gen.add_argument("--lidar-lower-fov", type=float, default=-30.0)
    gen.add_argument("--lidar-drop-rate", type=float, default=0.45)
    gen.add_argument("--record", type=float, default=2.0, help="recorded seconds per clip")
    gen.add_argument("--horizon", type=float, default=6.0, help="labelling rollout [s]")
    gen.add_argument("--warmup", type=float, default=60.0, help="traffic warm-up [s]")
    gen.add_argument("--episode", type=float, default=200.0, help="longest ego drive [s]")
    gen.add_argument("--clips-per-episode", type=int, default=3)
    gen.add_argument("--max-cf-objects", type=int, default=12)
    gen.add_argument("--min-hits", type=int, default=5, help="LiDAR hits for a detection")
    add_ray_argument(gen)
    gen.set_defaults(func=run)
    stats = sub.add_parser("stats", help="label distribution of a generated folder")
    stats.add_argument("folder", type=Path, help="folder with index.csv and labels")
    stats.set_defaults(func=run_stats)


def run_stats(args: argparse.Namespace) -> int:
    from importance_lab.scenes.index import summarize

    try:
        print(summarize(args.folder))
    except (OSError, ValueError, KeyError) as exc:
        print(f"importance scenes stats: error: {exc}", file=sys.stderr)
        return 2
    return 0


def run(args: argparse.Namespace) -> int:
    from importance_lab.distributed import ray_executor
    from importance_lab.scenes.demand import DemandOptions
    from importance_lab.scenes.generate import SceneSettings, generate_scenes
    from importance_lab.scenes.lidar import LidarConfig
    from importance_lab.scenes.network import NetworkError, NetworkOptions
    from importance_lab.scenes.parallel import TaskLostError
    from importance_lab.scenes.sim import SceneError

    kind = "spider" if args.spider else "random" if args.random else "grid"
    try:
        network = NetworkOptions(
            net_file=args.net,
            kind=kind,
            size=args.net_size,
            spacing=args.net_spacing,
            lanes=args.net_lanes,
        )
        demand = DemandOptions(
            cars=args.cars,
            trucks=args.trucks,
            buses=args.buses,
            motorcycles=args.motorcycles,
            bicycles=args.bicycles,
            pedestrians=args.pedestrians,
        )
        lidar = LidarConfig(
            channels=args.lidar_channels,
            azimuth_steps=args.lidar_azimuth_steps,
            range_m=args.lidar_range,
            upper_fov_deg=args.lidar_upper_fov,
            lower_fov_deg=args.lidar_lower_fov,
            drop_rate=args.lidar_drop_rate,
        )
        settings = SceneSettings(
            record_s=args.record,
            horizon_s=args.horizon,
            warmup_s=args.warmup,
            episode_s=args.episode,
            clips_per_episode=args.clips_per_episode,
            max_cf_objects=args.max_cf_objects,
            min_hits=args.min_hits,
        )
        t0 = time.perf_counter()
        with ray_executor(args.ray) as executor:
            records = generate_scenes(
                args.out,
                args.seed,
                args.count,
                network,
                demand,
                lidar,
                settings,
                log=lambda line: print(line, flush=True),
                executor=executor,
            )
    except (NetworkError, SceneError, ValueError, FileExistsError, TaskLostError,
            ConnectionError) as exc:  # fmt: skip
        print(f"importance scenes generate: error: {exc}", file=sys.stderr)
        return 2
    print(f"{len(records)} scene(s) in {time.perf_counter() - t0:.1f} s -> {args.out}")
    return 0
