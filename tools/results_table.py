"""Issue-12-shaped results table from 'importance eval --out' report folders.

Usage: results_table.py NAME=REPORT_DIR:THRESHOLD [...]  (Markdown on stdout)

Per report: Inverse Distance / ours live / ours pooled as AP / OT-F1 / OT-Acc for all
objects, vehicles and pedestrians (from tables.json), and precision / recall of the
published flag at THRESHOLD (from records.csv, variant "full"), plus the live AP of every
ablation row the report holds.
"""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

from importance_lab.evaluation import methods as m
from importance_lab.evaluation.metrics import compute_scores
from importance_lab.evaluation.outputs import operating_point
from importance_lab.evaluation.tables import INVERSE_DISTANCE, LIVE, POOLED

TABLES = {"all": "all", "vehicles": "vehicles", "pedestrians": "pedestrians"}


def _records(path: Path) -> dict[str, list[m.ObjectRecord]]:
    out: dict[str, list[m.ObjectRecord]] = {}
    with path.open() as f:
        for row in csv.DictReader(f):
            out.setdefault(row["variant"], []).append(
                m.ObjectRecord(
                    scene=row["scene"],
                    stamp_ns=int(row["stamp_ns"]),
                    object_id=row["object_id"],
                    object_class=row["object_class"],
                    label=int(row["label"]),
                    distance=float(row["distance"]),
                    importance=float(row["importance"]),
                )
            )
    return out


def _cell(rows: dict[str, dict[str, float]], method: str) -> str:
    r = rows.get(method)
    if not r or r.get("ap") is None:
        return "-"
    return f"{r['ap']:.3f} / {r['f1']:.3f} / {100 * r['accuracy']:.1f} %"


def main(argv: list[str]) -> int:
    print("| set | objects | n (important) | Inverse Distance | ours, live | ours, pooled "
          "| P / R at published thr |")  # fmt: skip
    print("|---|---|---|---|---|---|---|")
    ablations: list[str] = []
    for arg in argv:
        name, rest = arg.split("=", 1)
        folder, thr = rest.rsplit(":", 1)
        tables = {t["key"]: t for t in json.loads((Path(folder) / "tables.json").read_text())}
        records = _records(Path(folder) / "records.csv")
        for key in TABLES:
            rows = {r["method"]: r for r in tables[key]["rows"]}
            live = rows.get(LIVE, {})
            p = operating_point(records["full"], key, float(thr))
            n, n_pos = int(live.get("n", 0)), int(live.get("n_positive", 0))
            print(f"| {name} | {key} | {n} ({n_pos}) | "
                  f"{_cell(rows, INVERSE_DISTANCE)} | {_cell(rows, LIVE)} | "
                  f"{_cell(rows, POOLED)} | {p.precision:.3f} / {p.recall:.3f} |")  # fmt: skip
        if "ablations_live" in tables:
            for r in tables["ablations_live"]["rows"]:
                ablations.append(f"| {name} | {r['method']} | {_cell({'x': r}, 'x')} |")
        for variant, recs in records.items():
            if variant == "full":
                continue
            for split in ("vehicles", "pedestrians"):
                sub = m.subset(recs, split)
                if sub:
                    ap = compute_scores(m.labels_of(sub), m.ours_live(sub)).ap
                    ablations.append(f"| {name} | {variant} ({split}, live AP) | {ap:.3f} |")
    if ablations:
        print("\n| set | row (all objects, live normalization) | AP / OT-F1 / OT-Acc |")
        print("|---|---|---|")
        print("\n".join(ablations))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
