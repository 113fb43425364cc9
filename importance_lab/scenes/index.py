"""Label files and the scene index, written atomically (temp file + rename).

Labels (``<scene>.labels.csv`` beside the bag folder ``<scene>/``), header exactly
``scene,annotation_stamp_ns,object_id,class,marks,annotators``; class in
{vehicle, pedestrian, cyclist, unknown}. Index (``index.csv``): one row per scene.
"""

from __future__ import annotations

import csv
import io
import os
import socket
from collections.abc import Sequence
from dataclasses import asdict, dataclass, fields
from pathlib import Path

LABEL_HEADER = ("scene", "annotation_stamp_ns", "object_id", "class", "marks", "annotators")
# Detection3D class id -> label class
LABEL_CLASS = {
    "car": "vehicle",
    "truck": "vehicle",
    "bus": "vehicle",
    "motorcycle": "vehicle",
    "bicycle": "cyclist",
    "pedestrian": "pedestrian",
}


@dataclass(frozen=True)
class LabelRow:
    scene: str
    annotation_stamp_ns: int
    object_id: str
    object_class: str
    marks: int
    annotators: int


@dataclass(frozen=True)
class SceneRecord:
    """One row of ``index.csv``."""

    scene: str
    network: str
    seed: int
    episode: int
    maneuver: str
    annotation_stamp_ns: int
    duration_s: float
    objects: int
    vehicles: int
    pedestrians: int
    cyclists: int
    labelled: int
    important: int
    unimportant: int
    annotators: int
    lidar_channels: int
    lidar_azimuth_steps: int


def write_text_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` via a temporary file in the same folder."""
    # host and pid: workers on several machines may write into one shared folder
    tmp = path.with_name(f".{path.name}.partial-{socket.gethostname()}-{os.getpid()}")
    try:
        tmp.write_text(text)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def labels_csv(rows: Sequence[LabelRow]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(LABEL_HEADER)
    for r in rows:
        w.writerow(
            [r.scene, r.annotation_stamp_ns, r.object_id, r.object_class, r.marks, r.annotators]
        )
    return buf.getvalue()


def read_labels(path: Path) -> list[LabelRow]:
    """Read a labels file back, checking its header.

    :raises ValueError: on a wrong header or a malformed row.
    """
    with path.open(newline="") as f:
        reader = csv.reader(f)
        header = tuple(next(reader, ()))
        if header != LABEL_HEADER:
            raise ValueError(f"{path}: header {header} is not {LABEL_HEADER}")
        rows = []
        for n, row in enumerate(reader, start=2):
            if len(row) != len(LABEL_HEADER):
                raise ValueError(f"{path}:{n}: expected {len(LABEL_HEADER)} columns")
            rows.append(LabelRow(row[0], int(row[1]), row[2], row[3], int(row[4]), int(row[5])))
    return rows


def index_csv(records: Sequence[SceneRecord]) -> str:
    buf = io.StringIO()
    names = [f.name for f in fields(SceneRecord)]
    w = csv.DictWriter(buf, fieldnames=names, lineterminator="\n")
    w.writeheader()
    for r in records:
        w.writerow(asdict(r))
    return buf.getvalue()


def read_index(path: Path) -> list[SceneRecord]:
    """Read ``index.csv`` back (types restored from :class:`SceneRecord`)."""
    out = []
    with path.open(newline="") as f:
        for row in csv.DictReader(f):
            kw: dict[str, object] = {}
            for fld in fields(SceneRecord):
                value = row[fld.name]
                kw[fld.name] = (
                    int(value)
                    if fld.type == "int"
                    else float(value)
                    if fld.type == "float"
                    else value
                )
            out.append(SceneRecord(**kw))  # type: ignore[arg-type]
    return out


def label_class(kind: str) -> str:
    return LABEL_CLASS.get(kind, "unknown")


def summarize(folder: Path) -> str:
    """Label distribution of a scene folder: share important per class and per manoeuvre.

    Uses the paper's rule: important if marks >= floor(0.6 N), unimportant if
    marks <= floor(0.2 N), ignored in between.
    """
    records = read_index(folder / "index.csv")
    by_class: dict[str, list[int]] = {}
    by_maneuver: dict[str, list[int]] = {}
    for rec in records:
        for row in read_labels(folder / f"{rec.scene}.labels.csv"):
            n = row.annotators
            verdict = 0 if row.marks >= n * 6 // 10 else 1 if row.marks <= n * 2 // 10 else 2
            for key, table in ((row.object_class, by_class), (rec.maneuver, by_maneuver)):
                table.setdefault(key, [0, 0, 0])[verdict] += 1
    lines = [
        f"{len(records)} scenes",
        "group: important / unimportant / ignored (share important)",
    ]
    total = [0, 0, 0]
    for title, table in (("class", by_class), ("maneuver", by_maneuver)):
        for key in sorted(table):
            imp, unimp, ign = table[key]
            share = imp / max(imp + unimp + ign, 1)
            lines.append(f"{title} {key}: {imp} / {unimp} / {ign} ({share:.0%})")
    for counts in by_class.values():
        total = [a + b for a, b in zip(total, counts, strict=True)]
    lines.append(
        f"all: {total[0]} / {total[1]} / {total[2]} ({total[0] / max(sum(total), 1):.0%})"
    )
    return "\n".join(lines)
