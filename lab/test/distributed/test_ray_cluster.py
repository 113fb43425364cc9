"""`--ray` for real: a two-node Ray cluster on this machine, reachable on 127.0.0.1 only.

The head and the worker node are separate ``ray start --block`` processes with their own
temp directories and one CPU each, started (like every command that talks to them) inside
a private network namespace that holds nothing but the loopback interface: Ray refuses to
use 127.0.0.1 as a node address when the machine has another interface, and this way no
port is reachable from outside and none can clash with anything else on the host. Both
nodes and the tests share the filesystem, as the nodes of a real cluster share the scene
folders (docs/ray.md).
"""

from __future__ import annotations

import contextlib
import os
import secrets
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from importance_lab.scenes.sumo_state import comparable

pytestmark = pytest.mark.slow

BIN = Path(sys.executable).parent
PORT = 6380  # inside the private namespace every port is free
CLIENT_PORT = 10001  # the head's Ray Client server (ray[client]), for ray:// addresses
# two tiny scenes (32 x 512 LiDAR, 1.5 s clips), as in test/scenes/test_scenes_generate.py
# seed 6: under label versions 2 and 3 its scenes hold an important object (seed 5's hold none,
# and calibration needs one)
SCENE_ARGS = [
    "--seed",
    "6",
    "--count",
    "2",
    "--net-size",
    "3",
    "--net-spacing",
    "100",
    "--warmup",
    "20",
    "--episode",
    "45",
    "--record",
    "1.5",
    "--horizon",
    "4",
    "--clips-per-episode",
    "1",
    "--max-cf-objects",
    "3",
    "--lidar-channels",
    "32",
    "--lidar-azimuth-steps",
    "512",
]


@dataclass
class Cluster:
    ns: list[str]  # command prefix entering the private network namespace
    env: dict[str, str]
    address: str
    worker: subprocess.Popen[bytes]  # `ray start` of the worker node (its session leader)
    base: Path

    def run(self, *args: str, timeout: float = 240) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [*self.ns, *args],
            env=self.env,
            capture_output=True,
            text=True,
            timeout=timeout,
            check=False,
        )

    def start(self, *args: str, log: Path) -> subprocess.Popen[bytes]:
        with log.open("wb") as out:
            return subprocess.Popen(
                [*self.ns, *args],
                env=self.env,
                stdout=out,
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )


def _session(sid: int) -> list[tuple[int, str]]:
    """(pid, command line) of every process in session ``sid`` (Ray gives its workers
    their own process groups, but they stay in the session of their node's `ray start`)."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            zombie = (entry / "stat").read_text().rsplit(")", 1)[1].split()[0] == "Z"
            if not zombie and os.getsid(int(entry.name)) == sid:
                cmd = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode().strip()
                found.append((int(entry.name), cmd))
        except (OSError, ProcessLookupError):
            continue
    return found


def _stop(proc: subprocess.Popen[bytes]) -> None:
    """End a `ray start --block` and everything in its session (never `ray stop`, which
    would stop every Ray instance on the machine)."""
    sid = proc.pid
    for sig, wait in ((signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0)):
        for pid, _ in _session(sid):
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, sig)
        deadline = time.monotonic() + wait
        while _session(sid) and time.monotonic() < deadline:
            time.sleep(0.2)
    proc.wait(timeout=5)


def _wait_for(log: Path, text: str, proc: subprocess.Popen[bytes], timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if text in log.read_text(errors="replace"):
            return
        if proc.poll() is not None:
            break
        time.sleep(0.3)
    raise AssertionError(f"{log}: no {text!r}:\n{log.read_text(errors='replace')[-3000:]}")


@pytest.fixture(scope="module")
def cluster() -> Iterator[Cluster]:
    if not all(shutil.which(t) for t in ("unshare", "nsenter", "ip")):
        pytest.skip("needs unshare, nsenter and ip (util-linux, iproute2)")
    probe = subprocess.run(["unshare", "-n", "true"], capture_output=True, check=False)
    if probe.returncode != 0:
        pytest.skip(f"cannot create a network namespace: {probe.stderr.decode().strip()}")
    # short paths: Ray's unix sockets live in the temp dirs
    base = Path(tempfile.mkdtemp(prefix="rayt", dir="/tmp"))
    holder = subprocess.Popen(
        ["unshare", "-n", "sh", "-c", "ip link set lo up && exec sleep 3600"],
        start_new_session=True,
    )
    started: list[subprocess.Popen[bytes]] = []
    try:
        ns_path = f"/proc/{holder.pid}/ns/net"
        deadline = time.monotonic() + 10
        while os.readlink(ns_path) == os.readlink("/proc/self/ns/net"):
            assert time.monotonic() < deadline, "network namespace not created"
            time.sleep(0.05)
        (base / "token").write_text(secrets.token_hex(32))
        env = {
            **os.environ,
            "RAY_AUTH_MODE": "token",
            "RAY_AUTH_TOKEN_PATH": str(base / "token"),
            "RAY_USAGE_STATS_ENABLED": "0",
            "ROS_DOMAIN_ID": os.environ["ROS_DOMAIN_ID"],
        }
        c = Cluster(["nsenter", f"--net={ns_path}"], env, f"127.0.0.1:{PORT}", holder, base)
        # (c.worker is the worker node's `ray start` once it runs)
        common = ["--block", "--num-cpus", "1", "--disable-usage-stats"]
        head = c.start(
            str(BIN / "ray"),
            "start",
            "--head",
            "--port",
            str(PORT),
            "--include-dashboard=false",
            "--ray-client-server-port",
            str(CLIENT_PORT),
            "--temp-dir",
            str(base / "head"),
            *common,
            log=base / "head.log",
        )
        started.append(head)
        _wait_for(base / "head.log", "Ray runtime started", head, 90)
        c.worker = c.start(
            str(BIN / "ray"),
            "start",
            "--address",
            c.address,
            "--temp-dir",
            str(base / "worker"),
            *common,
            log=base / "worker.log",
        )
        started.append(c.worker)
        _wait_for(base / "worker.log", "Ray runtime started", c.worker, 90)
        yield c
    finally:
        for proc in reversed(started):
            _stop(proc)
        holder.kill()
        holder.wait(timeout=5)
        shutil.rmtree(base, ignore_errors=True)


@pytest.fixture(scope="module")
def local_scenes(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The two scenes generated the plain way (no Ray), for comparison."""
    out = tmp_path_factory.mktemp("local") / "scenes"
    done = subprocess.run(
        [str(BIN / "importance"), "scenes", "generate", "--out", str(out), *SCENE_ARGS],
        capture_output=True,
        text=True,
        timeout=240,
        check=False,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    return out


def _tree(folder: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(folder)): comparable(p) for p in sorted(folder.rglob("*")) if p.is_file()
    }


def _client_logs(cluster: Cluster) -> str:
    """The head's Ray Client server logs (why a ray:// connection was refused)."""
    logs = sorted((cluster.base / "head").glob("session_*/logs/ray_client_server*.err"))
    return "".join(f"\n--- {p.name}:\n{p.read_text(errors='replace')[-2000:]}" for p in logs)


def test_trivial_task_round_trip_on_both_nodes(cluster: Cluster) -> None:
    """Both nodes are in the cluster, on 127.0.0.1, a task that raises is reported by name
    and run once (not retried), and the cluster is reachable as ray://."""
    code = """
import pathlib, sys, ray
from importance_lab.distributed import RayExecutor
def boom(marker):
    with open(marker, "a") as f:
        f.write("x")
    raise ValueError("bad input of its own")
ex = RayExecutor(sys.argv[1])
nodes = [n["NodeManagerAddress"] for n in ray.nodes() if n["Alive"]]
print("nodes", sorted(nodes), "slots", ex.slots)
ex.submit("boom task", boom, sys.argv[2])
out = ex.next_done()
print("outcome", out.name, "|", out.error)
ex.close()
# The same cluster through the Ray Client port. Ray's client server on the head sometimes
# fails its first connection on a busy machine (a 30 s channel timeout, a grpc epoll
# error); a user retries, so does this check, at most three times, and says so.
for attempt in range(3):
    try:
        client = RayExecutor(sys.argv[3])
        client.submit("double", int.__mul__, 21, 2)
        print("client", client.describe(), client.next_done().value)
        client.close()
        break
    except Exception as exc:
        print(f"ray client attempt {attempt + 1} failed: {exc!r}", file=sys.stderr)
        ray.shutdown()
else:
    sys.exit("the Ray Client port never answered")
"""
    marker = cluster.base / "boom.marker"
    client = f"ray://127.0.0.1:{CLIENT_PORT}"
    done = cluster.run(str(BIN / "python"), "-c", code, cluster.address, str(marker), client)
    assert done.returncode == 0, done.stderr[-3000:] + _client_logs(cluster)
    assert "nodes ['127.0.0.1', '127.0.0.1'] slots 2" in done.stdout
    assert "outcome boom task | ValueError: bad input of its own" in done.stdout
    assert marker.read_text() == "x"  # ran once: the task's own failure is not retried
    assert "client on Ray (2 node(s), 2 CPU(s)) 42" in done.stdout


def test_generate_on_the_cluster_equals_the_local_run(cluster: Cluster, local_scenes: Path):
    out = cluster.base / "scenes"
    done = cluster.run(
        str(BIN / "importance"),
        "scenes",
        "generate",
        "--out",
        str(out),
        *SCENE_ARGS,
        "--ray",
        cluster.address,
    )
    assert done.returncode == 0, done.stdout + done.stderr[-3000:]
    assert "[2/2 scenes done" in done.stderr  # the one progress line of the job
    assert _tree(out) == _tree(local_scenes)  # bags, labels and index byte for byte


def test_a_killed_worker_is_retried_and_the_scenes_are_complete(
    cluster: Cluster, local_scenes: Path
) -> None:
    out = cluster.base / "scenes-killed"
    proc = cluster.start(
        str(BIN / "importance"),
        "scenes",
        "generate",
        "--out",
        str(out),
        *SCENE_ARGS,
        "--ray",
        cluster.address,
        log=cluster.base / "killed.log",
    )
    killed = None
    deadline = time.monotonic() + 120
    while killed is None and proc.poll() is None and time.monotonic() < deadline:
        busy = [
            (pid, cmd)
            for pid, cmd in _session(cluster.worker.pid)
            if cmd.startswith("ray::")
            and cmd.split("::")[1].split()[0] in ("drive", "clip", "write")
        ]
        if busy:
            os.kill(busy[0][0], signal.SIGKILL)
            killed = busy[0][1]
        time.sleep(0.1)
    assert killed is not None, "no task ran on the worker node"
    assert proc.wait(timeout=240) == 0, (cluster.base / "killed.log").read_text()[-3000:]
    assert _tree(out) == _tree(local_scenes)
    assert not list(out.glob(".*"))  # no staging, temp file or journal left


def test_eval_on_the_cluster_and_on_a_local_instance_equal_the_plain_run(
    cluster: Cluster, local_scenes: Path
) -> None:
    """Same tables digit for digit; a scene whose bag cannot be read fails by name in all
    three and counts in the exit status."""
    scenes = cluster.base / "eval-scenes"
    shutil.copytree(local_scenes, scenes)
    broken = scenes / "scene_9_000"
    broken.mkdir()
    (broken / "metadata.yaml").write_text("not: a: bag\n")
    labels = (scenes / "scene_6_000.labels.csv").read_text()
    (scenes / "scene_9_000.labels.csv").write_text(labels.replace("scene_6_000", "scene_9_000"))
    runs = {}
    for how, extra in (
        ("plain", ["-j", "1"]),
        ("cluster", ["--ray", cluster.address]),
        ("local-ray", ["--ray"]),
    ):
        report = cluster.base / f"report-{how}"
        runs[how] = cluster.run(
            str(BIN / "importance"),
            "eval",
            str(scenes),
            "--no-pictures",
            "--no-ablations",
            "--out",
            str(report),
            *extra,
        )
        assert runs[how].returncode == 1, runs[how].stderr[-3000:]
        assert "scene_9_000 [full] BagReadError" in runs[how].stdout
        assert "scenes evaluated: 2" in runs[how].stdout
    tables = {how: runs[how].stdout.split("report:")[0] for how in runs}
    assert tables["cluster"] == tables["plain"] == tables["local-ray"]
    plain = cluster.base / "report-plain"
    names = sorted(p.name for p in plain.iterdir() if p.suffix in (".md", ".csv", ".json"))
    assert "tables.md" in names and "tables.json" in names
    for name in names:
        for how in ("cluster", "local-ray"):
            assert (cluster.base / f"report-{how}" / name).read_bytes() == (
                plain / name
            ).read_bytes(), (how, name)
    assert "replays done" in runs["cluster"].stderr and "FAILED" in runs["cluster"].stderr


def test_a_killed_driver_leaves_whole_scenes_and_a_rerun_resumes(
    tmp_path: Path, local_scenes: Path
) -> None:
    """Plain run killed right after its first scene: what is there is whole, and the same
    command then finishes the job (without redoing that scene) as if never interrupted."""
    out = tmp_path / "scenes"
    cmd = [str(BIN / "importance"), "scenes", "generate", "--out", str(out), *SCENE_ARGS]
    log = tmp_path / "first.log"
    with log.open("wb") as sink:
        proc = subprocess.Popen(cmd, stdout=sink, stderr=subprocess.STDOUT)
    deadline = time.monotonic() + 180
    while "scene_6_000:" not in log.read_text() and time.monotonic() < deadline:
        assert proc.poll() is None, log.read_text()
        time.sleep(0.05)
    proc.kill()
    proc.wait(timeout=10)
    assert (out / "scene_6_000" / "metadata.yaml").is_file()
    assert (out / "scene_6_000.labels.csv").is_file()
    assert not (out / "scene_6_001").exists() or (out / "scene_6_001.labels.csv").exists()
    assert (out / ".generate-seed6.json").is_file()  # the journal of the unfinished run
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=240, check=False)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "resuming: 1 scene(s) of seed 6 already done" in done.stdout
    assert "scene_6_000:" not in done.stdout
    assert _tree(out) == _tree(local_scenes)
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=60, check=False)
    assert again.returncode == 2 and "already holds scenes of seed 6" in again.stderr


def test_calibrate_on_the_cluster_equals_the_plain_run(cluster: Cluster, local_scenes: Path):
    calibrations = {}
    for how, extra in (("plain", ["-j", "1"]), ("cluster", ["--ray", cluster.address])):
        out = cluster.base / f"calibration-{how}.yaml"
        done = cluster.run(
            str(BIN / "importance"), "calibrate", str(local_scenes), "--out", str(out),
            "--removal-quantiles", "1.0", "0.5", *extra,
        )  # fmt: skip
        assert done.returncode == 0, done.stdout + done.stderr[-3000:]
        calibrations[how] = out.read_bytes()
    assert calibrations["cluster"] == calibrations["plain"]
    assert b"scenes:\n      - scene_6_000\n      - scene_6_001\n" in calibrations["plain"]


def test_ray_start_up_messages_only_with_verbose(tmp_path: Path, local_scenes: Path) -> None:
    """A local `--ray` run prints the tables and no Ray banner (a fresh machine without
    RAY_AUTH_MODE is where Ray announces token authentication); `-v` shows Ray's messages;
    the tables are the same either way."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("RAY_")}
    env |= {"HOME": str(tmp_path), "RAY_USAGE_STATS_ENABLED": "0"}  # Ray's token goes here
    runs = {}
    for how, extra in (("quiet", []), ("verbose", ["-v"])):
        runs[how] = subprocess.run(
            [str(BIN / "importance"), "eval", str(local_scenes), "--no-pictures",
             "--no-ablations", "--out", str(tmp_path / how), "--ray", *extra],
            env=env, capture_output=True, text=True, timeout=240, check=False,
        )  # fmt: skip
        assert runs[how].returncode == 0, runs[how].stdout + runs[how].stderr[-3000:]
        assert "scenes evaluated: 2" in runs[how].stdout
    quiet = runs["quiet"].stdout + runs["quiet"].stderr
    verbose = runs["verbose"].stdout + runs["verbose"].stderr
    for banner in ("Token authentication is enabled", "Started a local Ray instance"):
        assert banner not in quiet
        assert banner in verbose
    tables = {how: runs[how].stdout.split("report:")[0] for how in runs}
    assert tables["quiet"] == tables["verbose"]
    assert (tmp_path / "quiet" / "tables.md").read_bytes() == (
        tmp_path / "verbose" / "tables.md"
    ).read_bytes()
