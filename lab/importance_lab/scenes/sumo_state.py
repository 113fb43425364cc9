"""The SUMO state saved with each generated scene, enough to restart SUMO at its
annotation frame: written here by the generator, read here by ``importance watch-only``.

Layout, beside the scene's bag ``<folder>/<scene>/``:

* ``<folder>/<scene>.sumo/scene.json``: format, annotation stamp and SUMO time, the
  episode's SUMO seed, the files below (paths relative to this folder) and, per object id
  of the bag's annotation frame, its SUMO vehicle or person id;
* ``<folder>/<scene>.sumo/state.xml.gz``: ``simulation.saveState`` at the annotation
  frame (RNGs and pedestrians included, full precision: see :func:`sim.start`);
* ``<folder>/<scene>.sumo/<name>.xml.gz``: the network and the episode's route and
  additional files (vehicles departing after the annotation frame come from them).

Every file is gzipped with a zero timestamp and without SUMO's generated-on comment, so
that the same generation writes the same bytes (but for the default RNG's draw count in
the state, which libsumo keeps counting over every simulation of a process: on Ray it
depends on the worker's history). Each scene folder is written into place by one rename;
a problem in reading one raises :class:`StateError` naming the scene and what is wrong.
"""

from __future__ import annotations

import gzip
import json
import os
import re
import shutil
import socket
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

FORMAT = 1
SUFFIX = ".sumo"
STATE = "state.xml.gz"
META = "scene.json"


class StateError(RuntimeError):
    """A scene's saved SUMO state is missing or cannot be used."""


@dataclass(frozen=True)
class SceneObject:
    """One object of the bag's annotation frame: its SUMO id and domain."""

    sumo_id: str
    person: bool


@dataclass(frozen=True)
class SavedState:
    """A scene's saved state, unpacked into a work folder (plain XML, ready for SUMO).

    :param objects: bag object id -> SUMO object, for every object of the annotation frame.
    """

    scene: str
    stamp_ns: int
    time_s: float
    seed: int
    net: Path
    routes: tuple[Path, ...]
    additional: tuple[Path, ...]
    state: Path
    objects: dict[str, SceneObject]


def comparable(path: Path) -> bytes:
    """A bundle file's content for comparing two generations: the bytes, and for the state
    its XML without the default RNG's draw count (it depends on the process' history)."""
    if path.name != "state.xml.gz":
        return path.read_bytes()
    return re.sub(rb'(<rngState default=")\d+"', rb'\1"', gzip.decompress(path.read_bytes()))


def bundle_path(folder: Path, scene: str) -> Path:
    """``<folder>/<scene>.sumo``: the saved state of ``scene``."""
    return Path(folder) / f"{scene}{SUFFIX}"


# SUMO's tools stamp the date, the machine's temporary paths and options into a leading
# comment of every file they write; it is dropped so that equal files are equal bytes.
_HEADER = re.compile(rb"\A(<\?xml[^>]*\?>\s*)<!-- generated on .*?-->\s*", re.DOTALL)


def _gz(data: bytes) -> bytes:
    # a file processed by two tools (randomTrips, then duarouter) carries two comments
    while (m := _HEADER.match(data)) is not None:
        data = m.group(1) + data[m.end() :]
    return gzip.compress(data, compresslevel=9, mtime=0)


def pack(
    state: Path, net: Path, routes: Sequence[Path], additional: Sequence[Path]
) -> dict[str, bytes]:
    """The scene's files, gzipped, by their name in the scene folder.

    :raises ValueError: when two inputs share a file name.
    """
    files = {STATE: _gz(state.read_bytes())}
    for p in (net, *routes, *additional):
        name = f"{p.name.removesuffix('.gz')}.gz"
        if name in files:
            raise ValueError(f"two SUMO inputs are named {p.name}")
        data = p.read_bytes()
        files[name] = _gz(gzip.decompress(data) if p.name.endswith(".gz") else data)
    return files


def write_bundle(folder: Path, scene: str, files: dict[str, bytes], meta: dict[str, Any]) -> Path:
    """Write ``<folder>/<scene>.sumo`` by one rename.

    :param files: from :func:`pack`. :param meta: ``stamp_ns``, ``time_s``, ``seed``,
        ``net``, ``routes`` and ``additional`` (the names of :func:`pack`'s inputs),
        ``objects`` (bag id -> ``[sumo id, is person]``).
    """
    folder = Path(folder)
    doc = {"format": FORMAT, "scene": scene, **meta, "state": STATE}
    for key in ("routes", "additional"):
        doc[key] = [_stored(r) for r in meta[key]]
    doc["net"] = _stored(meta["net"])
    missing = sorted({doc["net"], *doc["routes"], *doc["additional"]} - set(files))
    if missing:
        raise ValueError(f"{scene}: the saved state lacks {', '.join(missing)}")
    target = bundle_path(folder, scene)
    staging = folder / f".{target.name}.partial-{socket.gethostname()}-{os.getpid()}"
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir(parents=True)
    try:
        for name, data in files.items():
            (staging / name).write_bytes(data)
        (staging / META).write_text(json.dumps(doc, indent=1, sort_keys=True) + "\n")
        shutil.rmtree(target, ignore_errors=True)
        os.replace(staging, target)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return target


def _stored(name: str) -> str:
    """The name an input file has in the scene folder (gzipped)."""
    return f"{Path(name).name.removesuffix('.gz')}.gz"


def load_bundle(folder: Path, scene: str, work: Path) -> SavedState:
    """Read ``<folder>/<scene>.sumo`` and unpack its files into ``work``.

    :raises StateError: no saved state, a missing or broken file, a bad ``scene.json``.
    """
    root = bundle_path(folder, scene)
    if not root.is_dir():
        raise StateError(f"{scene}: no saved SUMO state ({root} is missing; scenes "
                         "generated before states were saved have none)")  # fmt: skip
    try:
        doc = json.loads((root / META).read_text())
        if doc.get("format") != FORMAT or doc.get("scene") != scene:
            raise StateError(
                f"{scene}: {root / META} is of format {doc.get('format')!r} for scene "
                f"{doc.get('scene')!r}, expected {FORMAT} for {scene}"
            )
        objects = {str(k): SceneObject(str(v[0]), bool(v[1])) for k, v in doc["objects"].items()}
        return SavedState(
            scene=scene,
            stamp_ns=int(doc["stamp_ns"]),
            time_s=float(doc["time_s"]),
            seed=int(doc["seed"]),
            net=_unpack(root, doc["net"], work, scene),
            routes=tuple(_unpack(root, r, work, scene) for r in doc["routes"]),
            additional=tuple(_unpack(root, a, work, scene) for a in doc["additional"]),
            state=_unpack(root, doc["state"], work, scene),
            objects=objects,
        )
    except (OSError, ValueError, KeyError, TypeError, IndexError) as exc:
        why = f"{type(exc).__name__}: {exc}"
        raise StateError(f"{scene}: cannot read {root / META}: {why}") from exc


def _unpack(root: Path, rel: str, work: Path, scene: str) -> Path:
    src = (root / rel).resolve()
    if not src.is_file():
        raise StateError(f"{scene}: the saved state names {rel}, which is missing ({src})")
    out = work / src.name.removesuffix(".gz")
    try:
        out.write_bytes(gzip.decompress(src.read_bytes()))
    except (OSError, EOFError, zlib.error) as exc:
        raise StateError(f"{scene}: {src} is not a readable gzip file: {exc}") from exc
    return out
