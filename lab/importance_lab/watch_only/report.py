"""The watch-only report: per set, one markdown table and one curve (deviation vs k)."""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from importance_lab.watch_only.measure import ALL, FLAGGED, METHODS, Options, SetResult
from importance_lab.watch_only.world import Deviation

LABELS = {
    "ours": "Ours (live)",
    "inverse_distance": "Inverse Distance",
    "random": "Random",
    "oracle": "Oracle (single-object influence)",
    "everything": "Everything (all kept)",
}


def _m(value: float | None) -> str:
    if value is None:
        return "–"
    return "∞" if math.isinf(value) else f"{value:.2f}"


def _cells(d: Deviation | None, full: bool) -> list[str]:
    if d is None:
        return ["–"] * (4 if full else 1)
    if not full:
        return [_m(d.mean_position)]
    return [_m(d.mean_position), _m(d.max_position), _m(d.mean_speed), _m(d.min_gap)]


def format_set(result: SetResult, options: Options, figure: str | None) -> str:
    """Markdown: the set's table (mean position deviation per k, all four at flagged)."""
    ks = [str(k) for k in options.ks]
    n = len(result.scenes)
    flagged = sum(s.flagged for s in result.scenes) / n if n else 0.0
    objects = sum(s.objects for s in result.scenes) / n if n else 0.0
    gap = [s.factual_min_gap for s in result.scenes]
    shown = result.network and not result.name.endswith(f"/{result.network}")
    title = f"### {result.name}" + (f" ({result.network})" if shown else "")
    lines = [title, "",
             f"{n} scene(s), {objects:.1f} objects and {flagged:.1f} flagged per scene on "
             f"average, horizon {options.horizon_s:g} s, random: {options.draws} draw(s) "
             f"(seed {options.seed}); factual ego's smallest gap to the objects: "
             f"{_m(sum(gap) / n if n else None)} m on average.", "",
             "Mean ego position deviation [m] keeping each method's top-k objects; at "
             "k = flagged also the max position deviation [m], mean |speed deviation| "
             "[m/s] and the smallest gap [m] to the real objects (lower deviation = the "
             "kept objects explain more of the ego's future).", ""]  # fmt: skip
    head = [*(f"k={k}" for k in ks), "flagged", "max pos", "mean abs Δv", "min gap"]
    lines += ["| method | " + " | ".join(head) + " |", "|---" * (len(head) + 1) + "|"]
    for method in METHODS:
        if method == "everything":
            cells = [*_cells(result.mean(method, ALL), False) * len(ks),
                     *_cells(result.mean(method, ALL), True)]  # fmt: skip
        else:
            cells = [c for k in ks for c in _cells(result.mean(method, k), False)]
            cells += _cells(result.mean(method, FLAGGED), True)
        lines.append(f"| {LABELS[method]} | " + " | ".join(cells) + " |")
    if figure:
        lines += ["", f"![{result.name}: deviation vs k]({figure})"]
    if result.failures:
        lines += ["", f"Not measured ({len(result.failures)}):", ""]
        lines += [f"- {f}" for f in result.failures]
    return "\n".join(lines) + "\n"


def plot_set(result: SetResult, options: Options, path: Path) -> Path:
    """Mean position and speed deviation vs k, one line per method."""
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    ks = list(options.ks)
    for method in METHODS:
        label = str(ALL) if method == "everything" else None
        means = [result.mean(method, label or str(k)) for k in ks]
        if any(m is None for m in means):
            continue
        style = "--" if method == "everything" else "-o"
        for ax, attr in zip(axes, ("mean_position", "mean_speed"), strict=True):
            ax.plot(ks, [getattr(m, attr) for m in means], style, label=LABELS[method])
    for ax, what in zip(axes, ("mean position deviation [m]", "mean |speed deviation| [m/s]"),
                        strict=True):  # fmt: skip
        ax.set_xlabel("objects kept (top-k)")
        ax.set_ylabel(what)
        ax.set_xticks(ks)
        ax.grid(alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=8)
    fig.suptitle(f"watch-only: {result.name} ({len(result.scenes)} scenes, "
                 f"horizon {options.horizon_s:g} s)")  # fmt: skip
    fig.tight_layout(rect=(0.0, 0.07, 1.0, 1.0))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_report(sets: Sequence[SetResult], options: Options, out: Path, command: str) -> Path:
    """``out/watch_only.md`` with each set's table and curve (``out/watch_only_<set>.png``)."""
    out.mkdir(parents=True, exist_ok=True)
    parts = ["# Watch-only yardstick (SUMO's driver)", "", f"Command: `{command}`", ""]
    for s in sets:
        figure = None
        if s.scenes:
            name = f"watch_only_{re.sub(r'[^A-Za-z0-9_.-]', '_', s.name)}.png"
            figure = plot_set(s, options, out / name).name
        parts.append(format_set(s, options, figure))
    path = out / "watch_only.md"
    path.write_text("\n".join(parts))
    return path
