"""Generate HOIST-like scenes: SUMO traffic, an ego drive, clips, bags and labels.

For each episode (own demand seed): warm the traffic up, insert the ego on a long random
route, log its drive (pass 1) and pick annotation frames the HOIST way
(:mod:`importance_lab.scenes.ego`). Each clip is then re-simulated from a checkpoint of
pass 1 (:mod:`importance_lab.scenes.episode`) up to its annotation frame while recording
the sensor window; there the state is saved, the ground-truth features are computed once
(:mod:`.ground_truth.features`: TraCI reads of the live frame, SUMO rollouts) and the panel
(:mod:`.ground_truth.panel`) marks the objects; bag, features and labels are written
atomically.
"""

from __future__ import annotations

import json
import math
import shutil
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from importance_lab.label_rule import label_counts
from importance_lab.scenes import ego as ego_mod
from importance_lab.scenes import sim
from importance_lab.scenes.bag_writer import scan, write_bag
from importance_lab.scenes.demand import DemandOptions
from importance_lab.scenes.episode import (
    Episode,
    SceneSettings,  # re-exported: part of this module's interface
    clip_frames,
    log_drive,
    make_episode,
    route_near,
    steps,
)
from importance_lab.scenes.ground_truth import features as gtf
from importance_lab.scenes.ground_truth.panel import Panel, default_panel
from importance_lab.scenes.ground_truth.rollouts import Tracked, all_rollouts
from importance_lab.scenes.index import (
    LabelRow,
    SceneRecord,
    features_path,
    index_csv,
    label_class,
    labels_csv,
    read_index,
    write_text_atomic,
)
from importance_lab.scenes.lidar import LidarConfig, LidarModel
from importance_lab.scenes.messages import Frame
from importance_lab.scenes.network import NetworkOptions, prepare_network
from importance_lab.scenes.sim import ActorState, SceneError

__all__ = ["SceneSettings", "frame_features", "generate_scenes"]


def frame_features(
    state: Path, ego: ActorState, actors: Sequence[ActorState], settings: SceneSettings
) -> gtf.SceneFeatures:
    """Ground-truth features (keyed by SUMO id) of every object within the label radius.

    Call it with the simulation still running at the saved state ``state`` (as
    :func:`clip_frames` leaves it): the situational reads come from that live run, since a
    run restored from a state file has no junction approach, lane-change wish or blinker
    until its first step. Then the rollouts run, once per scene; marks come from a panel.
    """
    near = sorted(
        (a for a in actors if math.hypot(a.x - ego.x, a.y - ego.y) <= settings.label_radius),
        key=lambda a: (math.hypot(a.x - ego.x, a.y - ego.y), a.sumo_id),
    )
    situation = gtf.read_situation(ego, near)
    accel = gtf.ego_acceleration()
    tracked = [Tracked(a) for a in near]
    cf_ids = {a.sumo_id for a in near[: settings.max_cf_objects]}
    factual, cfs, mismatch = all_rollouts(state, tracked, cf_ids, steps(settings.horizon_s))
    if mismatch > 0.0:
        raise SceneError(f"two restorations of {state.name} differ by {mismatch:.3g} m")
    objs = gtf.rollout_features(factual, cfs, near, ego, settings.horizon_s)
    for sid, f in objs.items():
        f.situation = situation.get(sid, {})
    return gtf.SceneFeatures(state.stem, settings.horizon_s, ego.speed, accel, objs)


def _write_scene(
    name: str,
    out: Path,
    ep: Episode,
    k: int,
    frames: list[Frame],
    marks: dict[str, int],
    lidar: LidarModel,
    settings: SceneSettings,
    panel: Panel,
    seed: int,
) -> tuple[list[LabelRow], dict[str, int]]:
    sids = sorted({a.sumo_id for f in frames for a in f.actors})
    ids = {sid: i + 1 for i, sid in enumerate(sids)}
    rng = np.random.default_rng(np.random.SeedSequence([seed, ep.index, k]))
    sweeps = [scan(f, lidar, rng) for f in frames if f.lidar]
    route = route_near(ep.log, k - steps(settings.record_s))
    write_bag(out / name, frames, sweeps, route, ids, settings.min_hits, lidar.config.mount_height)
    kinds = {a.sumo_id: a.kind for a in frames[-1].actors}
    stamp = frames[-1].stamp_ns
    rows = [
        LabelRow(
            name, stamp, str(ids[sid]), label_class(kinds[sid]), m, panel.n, panel.label_version
        )
        for sid, m in sorted(marks.items(), key=lambda kv: ids[kv[0]])
    ]
    return rows, ids


def generate_scenes(
    out_dir: Path,
    seed: int,
    count: int,
    network: NetworkOptions | None = None,
    demand: DemandOptions | None = None,
    lidar: LidarConfig | None = None,
    settings: SceneSettings | None = None,
    panel: Panel | None = None,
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
    panel = panel or default_panel()
    out_dir = Path(out_dir)
    records: list[SceneRecord] = []
    # A folder that already holds scenes gets more: its index is kept and extended.
    earlier = read_index(out_dir / "index.csv") if (out_dir / "index.csv").is_file() else []
    if any(r.scene.startswith(f"scene_{seed}_") for r in earlier):
        raise FileExistsError(f"{out_dir} already holds scenes of seed {seed}")
    counts: dict[str, int] = {}
    problems: list[str] = []
    episodes = settings.max_episodes or 3 * count + 2
    with tempfile.TemporaryDirectory(prefix="scenes-") as tmp:
        work = Path(tmp)
        net = prepare_network(network, work, seed)
        out_dir.mkdir(parents=True, exist_ok=True)
        try:
            for e in range(episodes):
                if len(records) >= count:
                    break
                ep = make_episode(e, seed, net, demand, work, log)
                try:
                    log_drive(ep, settings, work)
                except SceneError as exc:  # e.g. the ego found no way into the traffic
                    problems.append(str(exc))
                    log(f"skipped episode {e}: {exc}")
                    continue
                cands = ego_mod.candidates(ep.log, settings.record_s, settings.horizon_s)
                limit = min(settings.clips_per_episode, count - len(records))
                gap = steps(settings.min_clip_gap_s)
                rng = np.random.default_rng(ep.seed)
                for k, maneuver in ego_mod.select_clips(cands, counts, limit, rng, gap):
                    t0, c0 = time.perf_counter(), time.process_time()
                    try:
                        rec = _make_scene(
                            out_dir,
                            ep,
                            k,
                            maneuver,
                            len(records),
                            network,
                            model,
                            settings,
                            panel,
                            seed,
                            work,
                        )
                    except SceneError as exc:  # this clip only; nothing of it was written
                        problems.append(str(exc))
                        log(f"skipped a {maneuver} clip of episode {e}: {exc}")
                        rec = None
                    if rec is None:  # unusable, or nobody near the ego to label
                        counts[maneuver] -= 1
                        continue
                    records.append(rec)
                    write_text_atomic(out_dir / "index.csv", index_csv(earlier + records))
                    log(
                        f"{rec.scene}: {maneuver}, {rec.labelled} labelled, "
                        f"{rec.important} important, {time.perf_counter() - t0:.1f} s "
                        f"({time.process_time() - c0:.1f} s CPU in this process)"
                    )
        finally:
            sim.close()
    if not records:
        why = f" ({problems[-1]})" if problems else ""
        raise SceneError(f"seed {seed} gave no usable clip in {episodes} episode(s){why}")
    if len(records) < count:
        log(f"only {len(records)} of {count} scenes found in {episodes} episodes")
    return records


def _make_scene(
    out: Path,
    ep: Episode,
    k: int,
    maneuver: str,
    n: int,
    network: NetworkOptions,
    model: LidarModel,
    settings: SceneSettings,
    panel: Panel,
    seed: int,
    work: Path,
) -> SceneRecord | None:
    """Record, label and write one clip; None when no object is within the label radius or
    fewer than ``settings.min_nearby`` road users are near the ego."""
    name = f"scene_{seed}_{n:03d}"
    state = work / f"{name}.state.xml"
    frames = clip_frames(ep, k, settings, state)
    last = frames[-1]
    e = last.ego
    near = sum(math.hypot(a.x - e.x, a.y - e.y) <= settings.nearby_radius for a in last.actors)
    if near < settings.min_nearby:
        return None
    feats = frame_features(state, last.ego, last.actors, settings)
    if not feats.objects:
        return None
    marks = panel.mark_counts(feats)
    rows, ids = _write_scene(name, out, ep, k, frames, marks, model, settings, panel, seed)
    feats.scene = name
    feats.objects = {
        str(ids[sid]): f for sid, f in sorted(feats.objects.items(), key=lambda kv: ids[kv[0]])
    }
    try:
        write_text_atomic(
            features_path(out, name), json.dumps(feats.to_json(), separators=(",", ":"))
        )
        write_text_atomic(out / f"{name}.labels.csv", labels_csv(rows))
    except BaseException:
        shutil.rmtree(out / name, ignore_errors=True)
        features_path(out, name).unlink(missing_ok=True)
        raise
    n_ann = panel.n
    important, unimportant, _ = label_counts((r.marks for r in rows), n_ann)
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
        important=important,
        unimportant=unimportant,
        annotators=n_ann,
        label_version=panel.label_version,
        lidar_channels=cfg.channels,
        lidar_azimuth_steps=cfg.azimuth_steps,
    )
