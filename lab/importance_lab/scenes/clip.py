"""One clip of an episode: re-simulate it, compute its ground truth, mark it, write it.

:func:`label_clip` records the clip up to its annotation frame (the SUMO state saved
there), computes the ground-truth features once (:mod:`.ground_truth.features`: TraCI
reads of the live frame, SUMO rollouts) and the panel's marks; :func:`finish_scene` writes
the bag, features and labels atomically. Both run inside generation tasks
(:mod:`importance_lab.scenes.parallel`).
"""

from __future__ import annotations

import json
import math
import shutil
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np

from importance_lab.bag.labels import LabelRow, format_labels
from importance_lab.label_rule import label_counts
from importance_lab.scenes.bag_writer import scan, write_bag
from importance_lab.scenes.episode import Episode, SceneSettings, clip_frames, route_near, steps
from importance_lab.scenes.ground_truth import features as gtf
from importance_lab.scenes.ground_truth.panel import Panel
from importance_lab.scenes.ground_truth.rollouts import Tracked, all_rollouts
from importance_lab.scenes.index import SceneRecord, features_path, label_class, write_text_atomic
from importance_lab.scenes.lidar import LidarModel
from importance_lab.scenes.messages import Frame
from importance_lab.scenes.network import NetworkOptions
from importance_lab.scenes.sim import ActorState, SceneError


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


def object_ids(frames: Sequence[Frame]) -> dict[str, int]:
    """SUMO id -> the bag's object id: numbered in SUMO id order over the clip."""
    sids = sorted({a.sumo_id for f in frames for a in f.actors})
    return {sid: i + 1 for i, sid in enumerate(sids)}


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
    ids = object_ids(frames)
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


def label_clip(
    ep: Episode, k: int, settings: SceneSettings, panel: Panel, state: Path
) -> tuple[list[Frame], gtf.SceneFeatures, dict[str, int]] | None:
    """Record clip ``k`` of the episode (its annotation frame saved to ``state``), compute
    its ground-truth features (keyed by SUMO id) and the panel's marks; None when fewer
    than ``settings.min_nearby`` road users are near the ego or no object is within the
    label radius.

    :raises SceneError: when the clip cannot be re-simulated or labelled.
    """
    frames = clip_frames(ep, k, settings, state)
    last = frames[-1]
    e = last.ego
    near = sum(math.hypot(a.x - e.x, a.y - e.y) <= settings.nearby_radius for a in last.actors)
    if near < settings.min_nearby:
        return None
    feats = frame_features(state, last.ego, last.actors, settings)
    if not feats.objects:
        return None
    return frames, feats, panel.mark_counts(feats)


def finish_scene(
    out: Path,
    name: str,
    ep: Episode,
    k: int,
    maneuver: str,
    frames: list[Frame],
    feats: gtf.SceneFeatures,
    marks: dict[str, int],
    network: NetworkOptions,
    model: LidarModel,
    settings: SceneSettings,
    panel: Panel,
    seed: int,
) -> SceneRecord:
    """Write the bag, ground-truth features and labels of a labelled clip (each
    atomically; none is left when one fails) and return its index row."""
    last = frames[-1]
    rows, ids = _write_scene(name, out, ep, k, frames, marks, model, settings, panel, seed)
    # a copy keyed by bag object id: ``feats`` (keyed by SUMO id) stays the caller's
    feats = replace(
        feats,
        scene=name,
        objects={
            str(ids[sid]): f for sid, f in sorted(feats.objects.items(), key=lambda kv: ids[kv[0]])
        },
    )
    try:
        write_text_atomic(
            features_path(out, name), json.dumps(feats.to_json(), separators=(",", ":"))
        )
        labels = out / f"{name}.labels.csv"
        write_text_atomic(labels, format_labels(rows, where=str(labels)))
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
