"""``importance eval``: replay (or read recordings), score, print and write the report.

:func:`evaluate_offline` replays every labelled bag for each estimator variant (full
method + ablations), :func:`evaluate_published` reads what the node published, and
:func:`write_report` writes tables, precision-recall curves and bird's-eye pictures into
one folder. Failures are listed by scene and error name and make the exit status 1.
"""

from __future__ import annotations

import dataclasses
import json
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import TextIO

from importance_lab.bag.labels import SceneLabels, check_label_versions, labels_path_for
from importance_lab.distributed import Executor
from importance_lab.evaluation.birdseye import SceneFrame, draw_scene
from importance_lab.evaluation.errors import BagReadError
from importance_lab.evaluation.methods import ObjectRecord
from importance_lab.evaluation.outputs import (
    GalleryItem,
    format_operating_points,
    gallery,
    operating_points,
    write_records_csv,
)
from importance_lab.evaluation.published import read_published
from importance_lab.evaluation.records import scene_records
from importance_lab.evaluation.replay import ReplaySettings
from importance_lab.evaluation.report import format_text, plot_pr_curves, write_tables
from importance_lab.evaluation.runner import (
    Collected,
    Job,
    collect,
    find_bags,
    load_scene_labels,
    run_jobs,
)
from importance_lab.evaluation.tables import FULL, Table, build_tables
from importance_node.core.config import EstimatorConfig
from importance_node.core.types import ImportanceResult, TickInput
from importance_node.estimator import flag_threshold

Frames = dict[str, dict[int, tuple[TickInput, ImportanceResult]]]


@dataclass
class Evaluation:
    """Tables plus what they were computed from."""

    tables: list[Table]
    records: dict[str, list[ObjectRecord]]
    failures: list[str]
    scenes: list[str]
    frames: Frames = field(default_factory=dict)
    threshold: float = 0.5  # the published threshold the records were made with

    @property
    def exit_code(self) -> int:
        return 1 if self.failures or not self.records.get(FULL) else 0


def evaluate_offline(
    paths: list[Path],
    config: EstimatorConfig,
    variants: tuple[str, ...],
    workers: int = 1,
    pictures: bool = True,
    settings: ReplaySettings | None = None,
    stream: TextIO | None = None,
    cache: Path | None = None,
    executor: Executor | None = None,
) -> Evaluation:
    """Replay every bag under ``paths`` once per variant and build the tables.

    :param cache: folder of cached per-scene records (see :mod:`.cache`); None = off.
    :param executor: run the replays as its tasks (e.g. on Ray) instead of ``workers``.
    :raises MixedLabelVersionsError: when the bags' labels have different versions.
    """
    check_label_versions([labels_path_for(b) for b in find_bags(paths)])
    flat = config.to_flat()
    replay_settings = settings or ReplaySettings.from_node()
    jobs = [
        Job(bag, v, flat, pictures and v == FULL, replay_settings, cache)
        for bag in find_bags(paths)
        for v in variants
    ]
    got: Collected = collect(run_jobs(jobs, workers, stream, executor=executor))
    tables = build_tables(got.records)
    threshold = flag_threshold(config)
    return Evaluation(tables, got.records, got.failures, got.scenes, got.frames, threshold)


def recording_for(bag: Path, recordings: Path, single: bool) -> Path:
    """The recording of ``bag``: ``recordings`` itself when it is a bag and only one source
    bag is evaluated, else ``recordings/<scene>``."""
    if single and (recordings / "metadata.yaml").is_file():
        return recordings
    return recordings / bag.name


def evaluate_published(
    paths: list[Path],
    recordings: Path,
    topic: str | None = None,
    stream: TextIO | None = None,
    threshold: float = 0.5,
) -> Evaluation:
    """Score what the node published for each labelled bag (its recording).

    :param threshold: the node's importance threshold, for the operating-point table.
    """
    stream = stream or sys.stderr
    bags = find_bags(paths)
    check_label_versions([labels_path_for(b) for b in bags])
    records: list[ObjectRecord] = []
    failures: list[str] = []
    scenes: list[str] = []
    for i, bag in enumerate(bags, 1):
        recording = recording_for(bag, recordings, len(bags) == 1)
        try:
            if not recording.exists():
                raise BagReadError(f"{recording}: no recording of scene {bag.name}")
            labels = load_scene_labels(bag)
            found = scene_records(labels, read_published(recording, topic), str(recording))
        except Exception as exc:  # reported by name, counted in the exit status
            failures.append(f"{bag} [published] {type(exc).__name__}: {exc}")
            stream.write(f"[{i}/{len(bags)}] {bag.name} published: FAILED {failures[-1]}\n")
            continue
        records.extend(found)
        scenes.append(bag.name)
        stream.write(f"[{i}/{len(bags)}] {bag.name} published: {len(found)} objects\n")
    by_variant = {FULL: records} if records else {}
    return Evaluation(build_tables(by_variant), by_variant, failures, scenes, threshold=threshold)


def print_evaluation(evaluation: Evaluation, stream: TextIO | None = None) -> None:
    """Tables in the paper's layout, then every failure by name."""
    stream = stream or sys.stdout
    for table in evaluation.tables:
        stream.write(format_text(table) + "\n\n")
    points = operating_points(evaluation.records.get(FULL, []), evaluation.threshold)
    if points:
        stream.write(format_operating_points(points) + "\n\n")
    stream.write(f"scenes evaluated: {len(evaluation.scenes)}\n")
    if evaluation.failures:
        stream.write(f"FAILED ({len(evaluation.failures)}):\n")
        stream.writelines(f"  {f}\n" for f in evaluation.failures)


def draw_pictures(
    frames: Frames, labels: dict[str, SceneLabels], out: Path, stream: TextIO | None = None
) -> list[Path]:
    """One bird's-eye PNG per scene and annotation frame."""
    stream = stream or sys.stderr
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for scene, by_stamp in sorted(frames.items()):
        for stamp, (tick, result) in sorted(by_stamp.items()):
            rows = tuple(r for r in labels[scene].rows if r.annotation_stamp_ns == stamp)
            suffix = "" if len(by_stamp) == 1 else f"_{stamp}"
            paths.append(
                draw_scene(SceneFrame(scene, tick, result, rows), out / f"{scene}{suffix}.png")
            )
    stream.write(f"drew {len(paths)} bird's-eye pictures in {out}\n")
    return paths


def write_gallery(
    items: list[GalleryItem], frames: Frames, labels: dict[str, SceneLabels], out: Path
) -> Path:
    """``gallery.md`` listing each item and why, with its ringed bird's-eye picture
    (pictures only where the frames were kept, i.e. not with ``--no-pictures``)."""
    folder = out / "gallery"
    folder.mkdir(parents=True, exist_ok=True)
    lines = ["# Failure gallery (ours, live)", ""]
    for n, item in enumerate(items, 1):
        r = item.record
        lines.append(f"## {n}. {item.kind}: {r.scene} object {r.object_id} ({r.object_class})")
        frame = frames.get(r.scene, {}).get(r.stamp_ns)
        if frame is not None:
            rows = tuple(x for x in labels[r.scene].rows if x.annotation_stamp_ns == r.stamp_ns)
            name = f"{n:02d}_{item.kind.replace(' ', '_')}_{r.scene}_{r.object_id}.png"
            draw_scene(SceneFrame(r.scene, frame[0], frame[1], rows, r.object_id), folder / name)
            lines.append(f"![{item.kind}](gallery/{name})")
        lines += ["", item.why, ""]
    path = out / "gallery.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def write_report(evaluation: Evaluation, out: Path, bags: list[Path], header: str = "") -> Path:
    """Tables (md/csv/json) with the operating points, ``records.csv``, one PR-curve PNG
    per table, pictures, the failure gallery and a summary."""
    out.mkdir(parents=True, exist_ok=True)
    write_tables(evaluation.tables, out)
    full = evaluation.records.get(FULL, [])
    points = operating_points(full, evaluation.threshold)
    with (out / "tables.md").open("a") as f:
        f.write("\n" + format_operating_points(points) + "\n")
    rows = [dataclasses.asdict(p) for p in points]
    (out / "operating_points.json").write_text(json.dumps(rows, indent=2) + "\n")
    write_records_csv(evaluation.records, out / "records.csv")
    for table in evaluation.tables:
        plot_pr_curves(table, out / f"pr_{table.key}.png")
    labels: dict[str, SceneLabels] = {}
    if evaluation.frames:
        labels = {
            b.name: load_scene_labels(b) for b in find_bags(bags) if b.name in evaluation.frames
        }
        draw_pictures(evaluation.frames, labels, out / "scenes")
    if full:
        write_gallery(gallery(full, evaluation.threshold), evaluation.frames, labels, out)
    lines = [header, f"scenes evaluated: {len(evaluation.scenes)}", ""]
    lines += [f"FAILED: {f}" for f in evaluation.failures]
    (out / "summary.txt").write_text("\n".join(lines) + "\n")
    return out
