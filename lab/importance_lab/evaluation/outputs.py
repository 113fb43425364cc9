"""What ``importance eval`` writes besides the paper's tables.

* :func:`write_records_csv`: one row per labelled object and estimator variant, with
  every raw and normalised score, so a failure can be traced to its cause;
* :func:`operating_points`: precision / recall / F1 / accuracy of the ``important`` flag
  the node publishes (``importance >= threshold`` and ``> 0``), at the calibrated
  threshold. The paper's OT-F1 / OT-Accuracy pick the best threshold *on the evaluated set
  itself* (an oracle); these are what a consumer of the node actually gets;
* :func:`gallery`: the worst misses (important, lowest importance) and false alarms (not
  important, highest importance), each with why it scored as it did.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from importance_lab.evaluation import methods as m
from importance_node.consumers.names import unseen_words

RECORD_COLUMNS = tuple(f.name for f in dataclasses.fields(m.ObjectRecord))
SPLITS = ("all", "vehicles", "pedestrians")


def write_records_csv(records: dict[str, list[m.ObjectRecord]], path: Path) -> Path:
    """``variant`` plus every :class:`~.methods.ObjectRecord` field, one row per record."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(("variant", *RECORD_COLUMNS))
        for variant, recs in records.items():
            for r in recs:
                writer.writerow((variant, *("" if v is None else v for v in _values(r))))
    return path


def _values(record: m.ObjectRecord) -> list[object]:
    return [getattr(record, name) for name in RECORD_COLUMNS]


@dataclass(frozen=True)
class OperatingPoint:
    """The published flag on one split: counts and rates (NaN where undefined)."""

    split: str
    threshold: float
    n: int
    n_positive: int
    flagged: int
    true_positive: int
    precision: float
    recall: float
    f1: float
    accuracy: float


def _ratio(num: int, den: int) -> float:
    return num / den if den else float("nan")


def operating_point(records: list[m.ObjectRecord], split: str, threshold: float) -> OperatingPoint:
    """The node's decision ``importance >= threshold and importance > 0`` on one split."""
    recs = m.subset(records, split)
    y = m.labels_of(recs).astype(bool)
    score = m.ours_live(recs)
    flag = (score >= threshold) & (score > 0.0)
    tp, n_flag, n_pos = int((flag & y).sum()), int(flag.sum()), int(y.sum())
    p, r = _ratio(tp, n_flag), _ratio(tp, n_pos)
    f1 = 2 * p * r / (p + r) if p + r > 0 else (0.0 if n_pos else float("nan"))
    acc = _ratio(int((flag == y).sum()), len(recs))
    return OperatingPoint(split, threshold, len(recs), n_pos, n_flag, tp, p, r, f1, acc)


def operating_points(records: list[m.ObjectRecord], threshold: float) -> list[OperatingPoint]:
    return [operating_point(records, s, threshold) for s in SPLITS if m.subset(records, s)]


def _num(v: float) -> str:
    return "n/a" if math.isnan(v) else f"{v:.3f}"


def format_operating_points(points: list[OperatingPoint]) -> str:
    """Markdown table; also readable as text."""
    if not points:
        return ""
    lines = [
        f"### Published flag at the calibrated threshold {points[0].threshold:.4g} "
        "(ours, live; not an oracle threshold)",
        "",
        "| objects | precision | recall | F1 | accuracy | flagged | important | n |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for p in points:
        lines.append(
            f"| {p.split} | {_num(p.precision)} | {_num(p.recall)} | {_num(p.f1)} | "
            f"{_pct(p.accuracy)} | {p.flagged} | {p.n_positive} | {p.n} |"
        )
    return "\n".join(lines)


@dataclass(frozen=True)
class GalleryItem:
    kind: str  # "miss" or "false alarm"
    record: m.ObjectRecord
    why: str


def explain(record: m.ObjectRecord, threshold: float) -> str:
    """Why an object scored as it did, from its record's components."""
    r = record
    if not r.detected:
        return "missed by perception at its annotation frame (scored 0 by every method)"
    parts = [f"importance {r.importance:.3f} (threshold {threshold:.3g})"]
    if r.unseen_s:
        parts.append(unseen_words(r.unseen_s))
    if r.removal_raw is not None:
        rs = "no LiDAR point (no removal row)" if _nan(r.removal_raw) else f"{r.removal_raw:.3g} m"
        parts.append(f"removal {rs} -> {_opt(r.removal)}")
    if r.perturbation_raw is not None:
        tc = r.time_to_conflict
        conflict = "no conflict" if tc is None or _nan(tc) else f"conflict at {tc:.2f} s"
        if _nan(r.perturbation_raw):
            conflict = "not evaluated (no velocity yet)"
        parts.append(f"perturbation {conflict} -> {_opt(r.perturbation)}")
    if r.interaction_raw and not _nan(r.interaction_raw):
        parts.append(f"interaction {r.interaction_raw:.3g} -> {_opt(r.interaction)}")
    if r.object_class in m.PEDESTRIAN_LIKE and r.proximity is not None:
        parts.append(f"proximity {r.proximity:.3f}")
    parts.append(f"cause {r.cause or '?'}; {r.distance:.1f} m away")
    if r.marks is not None:
        parts.append(f"marked by {r.marks}/{r.annotators} annotators")
    return "; ".join(parts)


def _nan(v: float | None) -> bool:
    return v is None or math.isnan(v)


def _opt(v: float | None) -> str:
    return "?" if v is None else f"{v:.3f}"


def gallery(records: list[m.ObjectRecord], threshold: float, count: int = 8) -> list[GalleryItem]:
    """The ``count`` worst misses and ``count`` worst false alarms of the live importance.

    Misses: important objects the published flag leaves out, by ascending importance
    (nearer first on ties, the ones a distance rule would have caught); false alarms:
    unimportant ones it flags, by descending importance (nearer first on ties).
    """
    score = m.ours_live(records)
    dist = np.array([r.distance for r in records])
    flag = (score >= threshold) & (score > 0.0)
    pos = [i for i, r in enumerate(records) if r.label == 1 and not flag[i]]
    neg = [i for i, r in enumerate(records) if r.label == 0 and flag[i]]
    misses = sorted(pos, key=lambda i: (score[i], dist[i]))[:count]
    alarms = sorted(neg, key=lambda i: (-score[i], dist[i]))[:count]
    items = [GalleryItem("miss", records[i], explain(records[i], threshold)) for i in misses]
    items += [GalleryItem("false alarm", records[i], explain(records[i], threshold))
              for i in alarms]  # fmt: skip
    return items


def _pct(v: float) -> str:
    return "n/a" if math.isnan(v) else f"{100 * v:.1f} %"
