"""Regenerate the README's results section and docs/results.md from a held-out report.

Usage: publish_results.py OUT_DIR [WATCH_DIR]
  OUT_DIR: written by tools/heldout_report.sh;
  WATCH_DIR: written by ``importance watch-only SETS/wo/grid SETS/wo/spider SETS/wo/city
  --out WATCH_DIR`` (optional): its tables go to docs/results.md, a summary table at the
  flagged budget and its curves (copied to docs/images/) to the README.

An optional OUT_DIR/about.md (prose, no figures) says which sets these are and what they
were, or were not, used for; it follows the standard introduction in both places.

docs/results.md gets the provenance and every table of OUT_DIR/results.md; the README,
between its ``<!-- results:begin -->`` and ``<!-- results:end -->`` markers, the
provenance, the goal table and the main table (the ablation rows stay in docs/results.md).
Nothing in either is typed by hand.
"""

from __future__ import annotations

import csv
import re
import shutil
import statistics
import sys
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BEGIN, END = "<!-- results:begin -->", "<!-- results:end -->"
INTRO = """\
Output of `tools/heldout_report.sh` (then `tools/publish_results.py`), per network kind,
on held-out scenes never used for tuning, for fitting the label panel or for calibration
(sets, commands and protocol: [docs/evaluation.md](docs/evaluation.md)). "shipped" is what
`ros2 run importance_node estimator` runs. AP / OT-F1 / OT-Acc use the oracle threshold of
the evaluated set (the paper's metrics); "published flag" is the `important` flag at the
shipped calibrated threshold (what an alert or HUD consumer gets). "goal met": ours (live)
beats Inverse Distance by at least 0.10 AP on all objects, vehicles and pedestrians, and
the flag has recall >= 0.8 with precision >= 0.6.
"""


README_INTRO = """\
`tools/heldout_report.sh SETS/third OUT` then `tools/publish_results.py OUT` wrote this, on
held-out scenes never used for tuning, for the label panel or for calibration (the columns:
[docs/results.md](docs/results.md); the sets and their commands:
[docs/evaluation.md](docs/evaluation.md)). "shipped" is what the node runs by default.
"""


WATCH_INTRO = """\
**Watch only** (`importance watch-only SETS/wo/grid SETS/wo/spider SETS/wo/city --out W`, then
`tools/publish_results.py OUT W`; [docs/watch_only.md](docs/watch_only.md)): SUMO keeps only a
method's top-k objects, k = the number flagged; mean deviation [m] of its ego from the factual
5 s future (no labels, no planner of ours); watch-only draw (seeds 961-963, 5 scenes per kind):
"""
METHODS = (("ours", "ours (live)"), ("inverse_distance", "Inverse Distance"),
           ("random", "random"), ("oracle", "oracle"))  # fmt: skip


def _watch_summary(watch: Path) -> tuple[str, list[str]]:
    """The README's table (mean position deviation at k = flagged per set and method)
    and the curves, copied to docs/images/."""
    cells: dict[tuple[str, str], list[float]] = defaultdict(list)
    with (watch / "watch_only_scenes.csv").open() as f:
        for row in csv.DictReader(f):
            if row["k"] == "flagged":
                cells[(row["set"], row["method"])].append(float(row["mean_position_m"]))
    sets = sorted({s for s, _ in cells}, key=lambda s: ("grid", "spider", "city").index(s)
                  if s in ("grid", "spider", "city") else 9)  # fmt: skip
    lines = ["| kind | " + " | ".join(label for _, label in METHODS) + " |",
             "|---" * (len(METHODS) + 1) + "|"]  # fmt: skip
    for name in sets:
        means = [statistics.fmean(cells[(name, m)]) for m, _ in METHODS]
        lines.append(f"| {name} | " + " | ".join(f"{v:.2f}" for v in means) + " |")
    images = []
    for name in sets:
        source = watch / f"watch_only_{re.sub(r'[^A-Za-z0-9_.-]', '_', name)}.png"
        if source.exists():
            shutil.copyfile(source, ROOT / "docs" / "images" / source.name)
            images.append(f"![{name}: deviation vs k](docs/images/{source.name})")
    return "\n".join(lines), images


def _watch_doc(watch: Path) -> str:
    """watch_only.md for docs/results.md: its images in docs/images, without the command
    line (it names this machine's folders; the command is in docs/watch_only.md)."""
    text = (watch / "watch_only.md").read_text()
    text = re.sub(r"^Command: .*\n", "", text, flags=re.M)
    text = re.sub(r"\]\((watch_only_[^)]+\.png)\)", r"](images/\1)", text)
    return text.replace("# Watch-only yardstick", "## Watch-only yardstick", 1).strip() + "\n"


def _blocks(results: str) -> list[str]:
    return [b.strip() for b in results.strip().split("\n\n") if b.strip()]


def main(argv: list[str]) -> int:
    out = Path(argv[0])
    provenance = (out / "provenance.md").read_text().strip()
    blocks = _blocks((out / "results.md").read_text())
    about_path = out / "about.md"
    about = about_path.read_text().strip() + "\n" if about_path.exists() else ""
    main_table, goal = blocks[0], blocks[1]
    # The README keeps the rows over all objects; the per-class rows are in docs/results.md.
    readme_table = "\n".join(line for line in main_table.splitlines()
                             if not line.startswith("| ") or " | all | " in line
                             or line.startswith("| set "))  # fmt: skip
    intro = (INTRO + about).replace("](docs/", "](")
    watch = Path(argv[1]) if len(argv) > 1 else None
    doc = ["# Held-out results", "", intro,
           provenance, "", *(b + "\n" for b in blocks)]  # fmt: skip
    watch_lines: list[str] = []
    if watch is not None:
        table, images = _watch_summary(watch)
        doc.append(_watch_doc(watch))
        watch_lines = ["", WATCH_INTRO, table, "", " ".join(images)]
    (ROOT / "docs" / "results.md").write_text("\n".join(doc).rstrip() + "\n")
    readme_path = ROOT / "README.md"
    readme = readme_path.read_text()
    head, rest = readme.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    section = "\n".join([BEGIN, README_INTRO + about, provenance, "", goal, "", readme_table, "",
                         "Per-class and ablation rows: [docs/results.md](docs/results.md).",
                         *watch_lines, END])  # fmt: skip
    readme_path.write_text(head + section + tail)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
