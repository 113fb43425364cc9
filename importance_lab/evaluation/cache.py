"""An optional on-disk cache of per-scene replay records (``importance eval --cache DIR``).

A scene's records depend only on its bag, its labels file, the estimator configuration
and the replay settings, never on the other scenes (pooling happens afterwards), so a
long evaluation can be resumed or extended without replaying finished scenes. The key
hashes all of these, the bag and labels by name, size and modification time; anything
changed is a miss. Only successful replays are stored; failures are always re-run.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path
from typing import Any

from importance_lab.evaluation.labels import labels_path_for
from importance_lab.evaluation.methods import ObjectRecord


def _fingerprint(path: Path) -> list[Any]:
    files = sorted(p for p in path.rglob("*") if p.is_file()) if path.is_dir() else [path]
    return [[str(p.relative_to(path.parent)), p.stat().st_size, p.stat().st_mtime_ns]
            for p in files if p.exists()]  # fmt: skip


def job_key(bag: Path, variant: str, config_flat: dict[str, Any], settings: Any) -> str:
    """Hex digest identifying one replay's inputs."""
    material = {
        "bag": _fingerprint(Path(bag).resolve()),
        "labels": _fingerprint(labels_path_for(Path(bag).resolve())),
        "variant": variant,
        "config": config_flat,
        "settings": repr(settings),
        "version": 1,
    }
    text = json.dumps(material, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def load(cache: Path, key: str) -> tuple[list[ObjectRecord], int] | None:
    """Cached records and tick count, or None on a miss (or an unreadable entry)."""
    path = Path(cache) / f"{key}.json"
    try:
        data = json.loads(path.read_text())
        return [ObjectRecord(**r) for r in data["records"]], int(data["ticks"])
    except (OSError, ValueError, KeyError, TypeError):
        return None


def store(cache: Path, key: str, records: list[ObjectRecord], ticks: int) -> None:
    """Write an entry atomically (rename), so a killed run leaves no half entry."""
    cache = Path(cache)
    cache.mkdir(parents=True, exist_ok=True)
    tmp = cache / f"{key}.json.tmp"
    payload = {"records": [dataclasses.asdict(r) for r in records], "ticks": ticks}
    # NaN raw scores (no LiDAR point, switched-off counterfactual) round-trip as NaN
    tmp.write_text(json.dumps(payload))
    tmp.replace(cache / f"{key}.json")
