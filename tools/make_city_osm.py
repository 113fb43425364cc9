"""Write the small OpenStreetMap-style city used as the third network kind (``--city``).

OSM data cannot be downloaded where this project is built, so this writes an OSM XML file
of an old-town-like street layout by hand-made rules: a warped, jittered lattice with
missing blocks (T-junctions, irregular block sizes), curved streets, a four-lane main
street, two secondary streets with traffic signals where they meet it, one-way
residential lanes, and sidewalks on every street (``sidewalk=both``). ``netconvert
--osm-files`` imports it (:func:`importance_lab.scenes.network.import_osm`).

Run once; the output is committed (``importance_lab/scenes/networks/old_town.osm``):

    python tools/make_city_osm.py importance_lab/scenes/networks/old_town.osm
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

LAT0, LON0 = 52.5200, 13.4000
M_PER_DEG_LAT = 111_320.0
M_PER_DEG_LON = M_PER_DEG_LAT * math.cos(math.radians(LAT0))
COLS, ROWS = 7, 6
MAIN_ROW, SECONDARY_COLS = 2, (1, 4)
SIGNALS = {(MAIN_ROW, 1), (MAIN_ROW, 3), (MAIN_ROW, 4), (4, 4), (0, 1)}


def _lattice(rng: np.random.Generator) -> np.ndarray:
    xs = np.cumsum(np.r_[0.0, rng.uniform(85.0, 135.0, COLS - 1)])
    ys = np.cumsum(np.r_[0.0, rng.uniform(80.0, 125.0, ROWS - 1)])
    pts = np.zeros((ROWS, COLS, 2))
    for r in range(ROWS):
        for c in range(COLS):
            x, y = xs[c], ys[r]
            # a smooth warp (the town grew along a river bend) plus per-node jitter
            x += 35.0 * math.sin(y / 170.0) + rng.uniform(-12.0, 12.0)
            y += 28.0 * math.sin(x / 210.0 + 0.6) + rng.uniform(-12.0, 12.0)
            pts[r, c] = x, y
    return pts


def _tags(kind: str, name: str, oneway: bool) -> dict[str, str]:
    tags = {"highway": kind, "name": name, "sidewalk": "both"}
    if kind == "primary":
        tags |= {"lanes": "4", "maxspeed": "50"}
    elif kind == "secondary":
        tags |= {"lanes": "2", "maxspeed": "50"}
    else:
        tags |= {"lanes": "1" if oneway else "2", "maxspeed": "30"}
    if oneway:
        tags["oneway"] = "yes"
    return tags


def build(seed: int = 11) -> str:
    rng = np.random.default_rng(seed)
    pts = _lattice(rng)
    nodes: list[tuple[int, float, float, dict[str, str]]] = []
    ids = {}
    nid = 1
    for r in range(ROWS):
        for c in range(COLS):
            tags = {}
            if (r, c) in SIGNALS:
                tags = {"highway": "traffic_signals"}
            ids[r, c] = nid
            nodes.append((nid, *pts[r, c], tags))
            nid += 1
    ways: list[tuple[list[int], dict[str, str]]] = []

    def segment(a: tuple[int, int], b: tuple[int, int], bend: float) -> list[int]:
        nonlocal nid
        pa, pb = pts[a], pts[b]
        d = pb - pa
        normal = np.array([-d[1], d[0]]) / max(np.linalg.norm(d), 1e-9)
        out = [ids[a]]
        for t in (0.33, 0.67):  # shape nodes: the street curves between junctions
            p = pa + t * d + normal * bend * math.sin(math.pi * t)
            nodes.append((nid, *p, {}))
            out.append(nid)
            nid += 1
        return [*out, ids[b]]

    for r in range(ROWS):  # east-west streets
        for c in range(COLS - 1):
            main = r == MAIN_ROW
            if not main and rng.random() < 0.18:
                continue  # a missing street: larger blocks and T-junctions
            oneway = not main and rng.random() < 0.25
            kind = "primary" if main else "residential"
            bend = rng.uniform(-14.0, 14.0) if not main else 6.0
            seg = segment((r, c), (r, c + 1), bend)
            ways.append((seg if rng.random() < 0.5 or not oneway else seg[::-1],
                         _tags(kind, f"Street {r}", oneway)))  # fmt: skip
    for c in range(COLS):  # north-south streets
        for r in range(ROWS - 1):
            secondary = c in SECONDARY_COLS
            if not secondary and rng.random() < 0.22:
                continue
            oneway = not secondary and rng.random() < 0.25
            kind = "secondary" if secondary else "residential"
            seg = segment((r, c), (r + 1, c), rng.uniform(-16.0, 16.0))
            ways.append((seg if rng.random() < 0.5 or not oneway else seg[::-1],
                         _tags(kind, f"Lane {c}", oneway)))  # fmt: skip
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        '<osm version="0.6" generator="importance">',
    ]
    for n, x, y, tags in nodes:
        lat, lon = LAT0 + y / M_PER_DEG_LAT, LON0 + x / M_PER_DEG_LON
        body = "".join(f'<tag k="{k}" v="{v}"/>' for k, v in tags.items())
        attrs = f'id="{n}" version="1" visible="true" lat="{lat:.7f}" lon="{lon:.7f}"'
        lines.append(f"  <node {attrs}>{body}</node>" if body else f"  <node {attrs}/>")
    for w, (refs, tags) in enumerate(ways, start=1):
        lines.append(f'  <way id="{w}" version="1" visible="true">')
        lines += [f'    <nd ref="{r}"/>' for r in refs]
        lines += [f'    <tag k="{k}" v="{v}"/>' for k, v in tags.items()]
        lines.append("  </way>")
    lines.append("</osm>")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    Path(sys.argv[1]).parent.mkdir(parents=True, exist_ok=True)
    Path(sys.argv[1]).write_text(build())
