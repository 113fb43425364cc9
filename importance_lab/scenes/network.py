"""Road networks for scene generation: a given SUMO ``.net.xml`` or one from ``netgenerate``.

Generated networks get sidewalks and pedestrian crossings (``--sidewalks.guess``,
``--crossings.guess``) and the traffic lights ``netgenerate`` guesses, so pedestrians walk
and cross and the ego meets signalised intersections. Coordinates of a network are the
world (``map``) frame of every bag made on it: x east, y north [m].
"""

from __future__ import annotations

import shutil
import subprocess
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import sumo

KINDS = ("grid", "spider", "random")


class NetworkError(ValueError):
    """A network that cannot be used; the message says which file and why."""


@dataclass(frozen=True)
class NetworkOptions:
    """Which network to use.

    :param net_file: an existing SUMO network; when set, ``kind`` is ignored.
    :param kind: ``grid``, ``spider`` or ``random`` for a ``netgenerate`` network.
    :param size: grid: junctions per side; spider: arms; random: iterations / 10.
    :param spacing: grid edge length, spider ring spacing, random mean edge length [m].
    :param lanes: lanes per direction on generated roads.
    :param speed: speed limit of generated roads [m/s].
    """

    net_file: Path | None = None
    kind: str = "grid"
    size: int = 4
    spacing: float = 110.0
    lanes: int = 2
    speed: float = 13.89

    def __post_init__(self) -> None:
        if self.net_file is None and self.kind not in KINDS:
            raise NetworkError(f"network kind must be one of {KINDS}, got {self.kind!r}")
        if self.size < 2 or self.spacing < 20.0 or not 1 <= self.lanes <= 4:
            raise NetworkError("network size must be >= 2, spacing >= 20 m, lanes in 1..4")
        if not self.speed > 0.0:
            raise NetworkError("network speed must be > 0")

    def describe(self) -> str:
        """Short text for the scene index."""
        if self.net_file is not None:
            return Path(self.net_file).name
        return f"{self.kind}{self.size}x{self.spacing:g}m{self.lanes}l"


def sumo_binary(name: str) -> str:
    """Path of a SUMO executable shipped with the ``eclipse-sumo`` wheel."""
    path = Path(sumo.SUMO_HOME) / "bin" / name
    if path.exists():
        return str(path)
    found = shutil.which(name)
    if found is None:
        raise NetworkError(f"SUMO executable {name!r} not found (eclipse-sumo installed?)")
    return found


def prepare_network(options: NetworkOptions, workdir: Path, seed: int) -> Path:
    """Return a checked network file: the given one, or one generated into ``workdir``.

    :raises NetworkError: missing or malformed file, or ``netgenerate`` failing.
    """
    if options.net_file is not None:
        check_network(Path(options.net_file))
        return Path(options.net_file)
    out = workdir / f"{options.kind}.net.xml"
    cmd = [sumo_binary("netgenerate"), *_kind_args(options), "--seed", str(seed)]
    cmd += ["--default.lanenumber", str(options.lanes), "--default.speed", str(options.speed)]
    cmd += ["--sidewalks.guess", "--crossings.guess", "--tls.guess", "--no-turnarounds"]
    cmd += ["--output-file", str(out)]
    result = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if result.returncode != 0 or not out.exists():
        raise NetworkError(f"netgenerate failed: {result.stderr.strip() or result.stdout}")
    check_network(out)
    return out


def _kind_args(options: NetworkOptions) -> list[str]:
    n, d = str(options.size), str(options.spacing)
    if options.kind == "grid":
        return ["--grid", "--grid.number", n, "--grid.length", d]
    if options.kind == "spider":
        return [
            "--spider",
            "--spider.arm-number",
            str(max(options.size, 3)),
            "--spider.circle-number",
            "3",
            "--spider.space-radius",
            d,
            "--spider.omit-center",
        ]
    return ["--rand", "--rand.iterations", str(10 * options.size), "--rand.max-distance", d]


def check_network(path: Path) -> None:
    """Refuse a network file that is missing, not SUMO XML, or has no drivable edge.

    :raises NetworkError: with the file name and the reason.
    """
    if not path.is_file():
        raise NetworkError(f"network file {path} does not exist")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise NetworkError(f"network file {path} is not valid XML: {exc}") from exc
    if root.tag != "net":
        raise NetworkError(f"network file {path} is not a SUMO network (root <{root.tag}>)")
    drivable = 0
    for edge in root.iter("edge"):
        if edge.get("function") == "internal":
            continue
        for lane in edge.iter("lane"):
            allow, disallow = lane.get("allow", ""), lane.get("disallow", "")
            if ("passenger" in allow or not allow) and "passenger" not in disallow:
                drivable += 1
    if drivable == 0:
        raise NetworkError(f"network file {path} has no lane that passenger cars may use")
