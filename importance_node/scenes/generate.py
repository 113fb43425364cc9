"""Generate HOIST-like scenes: SUMO traffic, an ego drive, clips, bags and labels.

For each episode (own demand seed): warm the traffic up, insert the ego on a long random
route, log its drive (pass 1) and pick annotation frames the HOIST way
(:mod:`importance_node.scenes.ego`). Each clip is then re-simulated from the start with
the same seed (SUMO is deterministic) up to its annotation frame while recording the
sensor window; there the state is saved and labelled (:mod:`labels`, :mod:`annotators`),
and the bag and labels file are written atomically.
"""

from __future__ import annotations

import math
import shutil
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt

from importance_node.scenes import annotators as ann
from importance_node.scenes import ego as ego_mod
from importance_node.scenes import sim
from importance_node.scenes.annotators import DEFAULT_ANNOTATORS, Annotator
from importance_node.scenes.demand import ACTOR_TYPES, DemandOptions, build_demand
from importance_node.scenes.index import (
    LabelRow,
    SceneRecord,
    index_csv,
    label_class,
    labels_csv,
    read_index,
    write_text_atomic,
)
from importance_node.scenes.labels import Tracked, all_rollouts
from importance_node.scenes.lidar import LidarConfig, LidarModel
from importance_node.scenes.network import NetworkOptions, prepare_network
from importance_node.scenes.recording import Frame, scan, write_bag
from importance_node.scenes.sim import EGO_ID, STEP_S, ActorState, SceneError


@dataclass(frozen=True)
class SceneSettings:
    """Clip, sensor and labelling settings (durations [s], distances [m]).

    :param record_s: recorded history ending at the annotation frame (>= 1.5 s).
    :param horizon_s: length of every labelling rollout (>= the longest annotator horizon).
    :param label_radius: objects within this distance of the ego at the annotation frame
        are labelled. :param objects_radius: objects published around the ego.
    :param max_cf_objects: the nearest labelled objects that get their own counterfactuals;
        the others are judged on the factual and ego counterfactual rollouts only.
    :param min_hits: LiDAR returns an object needs to appear in Detection3DArray.
    """

    warmup_s: float = 60.0
    episode_s: float = 200.0
    record_s: float = 2.0
    horizon_s: float = 6.0
    clips_per_episode: int = 3
    max_episodes: int = 0  # 0: 3 * count + 2
    label_radius: float = 50.0
    objects_radius: float = 85.0
    max_cf_objects: int = 12
    min_hits: int = 5
    min_clip_gap_s: float = 8.0
    ego_route_min_m: float = 450.0

    def __post_init__(self) -> None:
        if self.record_s < 1.5:
            raise ValueError("record_s must be >= 1.5 s so that object histories exist")
        if self.horizon_s < 1.0 or self.warmup_s < 0.0 or self.episode_s <= 0.0:
            raise ValueError("horizon_s must be >= 1 s, warmup_s >= 0, episode_s > 0")
        if self.label_radius > self.objects_radius:
            raise ValueError("label_radius must not exceed objects_radius")
        if self.clips_per_episode < 1 or self.min_hits < 1 or self.max_cf_objects < 0:
            raise ValueError("clips_per_episode and min_hits must be >= 1")


@dataclass
class Episode:
    index: int
    seed: int
    net: Path
    routes: list[Path]
    additional: list[Path]
    log: ego_mod.EgoLog = field(default_factory=ego_mod.EgoLog.empty)
    checkpoints: dict[int, Path] = field(default_factory=dict)  # log step -> saved state


CHECKPOINT_STEPS = 200  # pass 1 saves a state every 10 s of the ego's drive


def _steps(seconds: float) -> int:
    return round(seconds / STEP_S)


def _start(ep: Episode, settings: SceneSettings) -> None:
    """Start the episode's simulation and run it until the ego is on the road."""
    sim.start(ep.net, ep.routes, ep.additional, ep.seed)
    for _ in range(_steps(settings.warmup_s)):
        sim.step()
    ego_mod.add_ego(np.random.default_rng(ep.seed), settings.ego_route_min_m)
    for _ in range(_steps(60.0)):
        sim.step()
        if sim.ego_present():
            return
    raise SceneError(f"episode {ep.index}: the ego could not enter the network in 60 s")


def _log_drive(ep: Episode, settings: SceneSettings, work: Path) -> None:
    """Pass 1: log the ego's drive, saving a checkpoint state every 10 s of it."""
    _start(ep, settings)
    limit = _steps(settings.episode_s)
    while sim.ego_present() and len(ep.log.times) < limit:
        i = len(ep.log.times)
        if i % CHECKPOINT_STEPS == 0:
            ep.checkpoints[i] = work / f"episode{ep.index}" / f"checkpoint{i}.xml"
            sim.save_state(ep.checkpoints[i])
        ep.log.record()
        sim.step()


def _clip_frames(ep: Episode, k: int, settings: SceneSettings, state: Path) -> list[Frame]:
    """Re-simulate to log step ``k``, recording frames; save the state at ``k``.

    The run resumes from the last pass-1 checkpoint before the recorded window: a fresh
    start from a saved state continues exactly like the run that saved it. (Saving a state
    does perturb the saving run's own continuation slightly in SUMO 1.28, so pass 1 saves
    its checkpoints always at the same steps and the logged drive is the reference.)

    :raises SceneError: when the resumed run does not reproduce the logged drive.
    """
    first = k - _steps(settings.record_s)
    i0 = max(i for i in ep.checkpoints if i <= first)
    sim.start(ep.net, ep.routes, ep.additional, ep.seed, state=ep.checkpoints[i0])
    lidar_parity = k % 2
    frames: list[Frame] = []
    for i in range(i0, k + 1):
        if i >= first:
            e = sim.vehicle_state(EGO_ID)
            actors = sim.actors_near(e.x, e.y, settings.objects_radius)
            stamp = round(sim.time_s() * 1e9)
            frames.append(Frame(stamp, e, tuple(actors), i % 2 == lidar_parity))
        if i < k:
            sim.step()
    x, y, _yaw = ep.log.poses[k]
    e = frames[-1].ego
    if abs(e.x - x) > 1e-6 or abs(e.y - y) > 1e-6 or abs(sim.time_s() - ep.log.times[k]) > 1e-9:
        raise SceneError(f"episode {ep.index}: re-simulation did not reproduce the drive")
    sim.save_state(state)
    return frames


def _route(log: ego_mod.EgoLog, k: int, back_m: float = 20.0) -> npt.NDArray[np.float64]:
    """The ego's route (its drive) around the clip, resampled at ~1 m, world frame."""
    xy: npt.NDArray[np.float64] = np.array([p[:2] for p in log.poses], dtype=np.float64)
    seg = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    keep = s >= s[k] - back_m
    s, xy = s[keep], xy[keep]
    grid = np.arange(s[0], s[-1] + 1e-9, 1.0)
    if grid.size < 2:
        return xy[[0, -1]]
    out: npt.NDArray[np.float64] = np.stack(
        [np.interp(grid, s, xy[:, 0]), np.interp(grid, s, xy[:, 1])], axis=1
    )
    return out


def label_frame(
    state: Path,
    ego: ActorState,
    actors: Sequence[ActorState],
    settings: SceneSettings,
    annotators: Sequence[Annotator],
) -> dict[str, int]:
    """Mark counts of every object within the label radius of the ego at a saved state."""
    near = sorted(
        (a for a in actors if math.hypot(a.x - ego.x, a.y - ego.y) <= settings.label_radius),
        key=lambda a: (math.hypot(a.x - ego.x, a.y - ego.y), a.sumo_id),
    )
    tracked = [Tracked(a) for a in near]
    cf_ids = {a.sumo_id for a in near[: settings.max_cf_objects]}
    factual, cfs, mismatch = all_rollouts(state, tracked, cf_ids, _steps(settings.horizon_s))
    if mismatch > 0.0:
        raise SceneError(f"two restorations of {state.name} differ by {mismatch:.3g} m")
    sizes = {a.sumo_id: (a.length, a.width) for a in near}
    evidence = ann.gather(factual, cfs, sizes, (ego.length, ego.width))
    return ann.mark_counts(evidence, annotators)


def _write_scene(
    name: str,
    out: Path,
    ep: Episode,
    k: int,
    frames: list[Frame],
    marks: dict[str, int],
    lidar: LidarModel,
    settings: SceneSettings,
    n_annotators: int,
    seed: int,
) -> tuple[list[LabelRow], list[int]]:
    sids = sorted({a.sumo_id for f in frames for a in f.actors})
    ids = {sid: i + 1 for i, sid in enumerate(sids)}
    rng = np.random.default_rng(np.random.SeedSequence([seed, ep.index, k]))
    sweeps = [scan(f, lidar, rng) for f in frames if f.lidar]
    route = _route(ep.log, k - _steps(settings.record_s))
    write_bag(out / name, frames, sweeps, route, ids, settings.min_hits, lidar.config.mount_height)
    kinds = {a.sumo_id: a.kind for a in frames[-1].actors}
    stamp = frames[-1].stamp_ns
    rows = [
        LabelRow(name, stamp, str(ids[sid]), label_class(kinds[sid]), m, n_annotators)
        for sid, m in sorted(marks.items(), key=lambda kv: ids[kv[0]])
    ]
    return rows, [ids[s] for s in sids]


def generate_scenes(
    out_dir: Path,
    seed: int,
    count: int,
    network: NetworkOptions | None = None,
    demand: DemandOptions | None = None,
    lidar: LidarConfig | None = None,
    settings: SceneSettings | None = None,
    annotators: Sequence[Annotator] = DEFAULT_ANNOTATORS,
    log: Callable[[str], None] = print,
) -> list[SceneRecord]:
    """Generate up to ``count`` scenes into ``out_dir`` (bags, labels, ``index.csv``).

    Scenes are named ``scene_<seed>_<n>``; a folder with an ``index.csv`` from another
    seed is extended (its index keeps the earlier rows).

    :raises NetworkError: on a missing or malformed network.
    :raises SceneError: when no usable clip was found (nothing is written then).
    """
    network, demand = network or NetworkOptions(), demand or DemandOptions()
    settings, model = settings or SceneSettings(), LidarModel(lidar or LidarConfig())
    if count < 1:
        raise ValueError("count must be >= 1")
    if len(annotators) < 5:
        raise ValueError("at least 5 annotators are needed")
    out_dir = Path(out_dir)
    records: list[SceneRecord] = []
    # A folder that already holds scenes gets more: its index is kept and extended.
    earlier = read_index(out_dir / "index.csv") if (out_dir / "index.csv").is_file() else []
    if any(r.scene.startswith(f"scene_{seed}_") for r in earlier):
        raise FileExistsError(f"{out_dir} already holds scenes of seed {seed}")
    counts: dict[str, int] = {}
    episodes = settings.max_episodes or 3 * count + 2
    with tempfile.TemporaryDirectory(prefix="scenes-") as tmp:
        work = Path(tmp)
        net = prepare_network(network, work, seed)
        out_dir.mkdir(parents=True, exist_ok=True)
        try:
            for e in range(episodes):
                if len(records) >= count:
                    break
                ep = _episode(e, seed, net, demand, work)
                _log_drive(ep, settings, work)
                cands = ego_mod.candidates(ep.log, settings.record_s, settings.horizon_s)
                limit = min(settings.clips_per_episode, count - len(records))
                gap = _steps(settings.min_clip_gap_s)
                rng = np.random.default_rng(ep.seed)
                for k, maneuver in ego_mod.select_clips(cands, counts, limit, rng, gap):
                    t0 = time.perf_counter()
                    rec = _make_scene(
                        out_dir,
                        ep,
                        k,
                        maneuver,
                        len(records),
                        network,
                        model,
                        settings,
                        annotators,
                        seed,
                        work,
                    )
                    if rec is None:  # nobody near the ego: nothing to label
                        counts[maneuver] -= 1
                        continue
                    records.append(rec)
                    write_text_atomic(out_dir / "index.csv", index_csv(earlier + records))
                    log(
                        f"{rec.scene}: {maneuver}, {rec.labelled} labelled, "
                        f"{rec.important} important, {time.perf_counter() - t0:.1f} s"
                    )
        finally:
            sim.close()
    if not records:
        raise SceneError(f"seed {seed} gave no usable clip in {episodes} episode(s)")
    if len(records) < count:
        log(f"only {len(records)} of {count} scenes found in {episodes} episodes")
    return records


def _episode(e: int, seed: int, net: Path, demand: DemandOptions, work: Path) -> Episode:
    ep_seed = (seed * 7919 + e * 104729) % (2**31 - 1)
    ep_dir = work / f"episode{e}"
    ep_dir.mkdir()
    routes = build_demand(net, demand, ep_dir, ep_seed)
    ego_t = ACTOR_TYPES["ego"]
    ego_add = ep_dir / "ego.add.xml"
    ego_add.write_text(
        f'<additional><vType id="ego" vClass="passenger" carFollowModel="IDM" sigma="0" '
        f'speedDev="0" length="{ego_t.length}" width="{ego_t.width}" height="{ego_t.height}" '
        f'maxSpeed="{ego_t.max_speed}" accel="{ego_t.accel}" decel="{ego_t.decel}" '
        f'minGap="2.0" emergencyDecel="9.0"/></additional>\n'
    )
    return Episode(e, ep_seed, net, routes, [ego_add])


def _make_scene(
    out: Path,
    ep: Episode,
    k: int,
    maneuver: str,
    n: int,
    network: NetworkOptions,
    model: LidarModel,
    settings: SceneSettings,
    annotators: Sequence[Annotator],
    seed: int,
    work: Path,
) -> SceneRecord | None:
    """Record, label and write one clip; None when no object is within the label radius."""
    name = f"scene_{seed}_{n:03d}"
    state = work / f"{name}.state.xml"
    frames = _clip_frames(ep, k, settings, state)
    last = frames[-1]
    marks = label_frame(state, last.ego, last.actors, settings, annotators)
    if not marks:
        return None
    rows, _ = _write_scene(name, out, ep, k, frames, marks, model, settings, len(annotators), seed)
    try:
        write_text_atomic(out / f"{name}.labels.csv", labels_csv(rows))
    except BaseException:
        shutil.rmtree(out / name, ignore_errors=True)
        raise
    n_ann = len(annotators)
    classes = [r.object_class for r in rows]
    cfg = model.config
    return SceneRecord(
        scene=name,
        network=network.describe(),
        seed=seed,
        episode=ep.index,
        maneuver=maneuver,
        annotation_stamp_ns=last.stamp_ns,
        duration_s=round((last.stamp_ns - frames[0].stamp_ns) * 1e-9, 3),
        objects=len(last.actors),
        vehicles=classes.count("vehicle"),
        pedestrians=classes.count("pedestrian"),
        cyclists=classes.count("cyclist"),
        labelled=len(rows),
        important=sum(r.marks >= math.floor(0.6 * n_ann) for r in rows),
        unimportant=sum(r.marks <= math.floor(0.2 * n_ann) for r in rows),
        annotators=n_ann,
        lidar_channels=cfg.channels,
        lidar_azimuth_steps=cfg.azimuth_steps,
    )
