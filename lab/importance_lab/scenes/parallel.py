"""Scene generation as independent tasks whose results equal the one-process loop.

The generator's loop is sequential only in its bookkeeping: which clips an episode gets
depends on the manoeuvre counts of the scenes before it, and a scene's number on how many
came before. The expensive parts do not: an episode's drive (pass 1) depends on its index
alone, and a clip's recording and labels on its episode and annotation frame alone. So
three kinds of task run anywhere, in any order:

* ``drive``: pass 1 of episode ``e`` -> its candidate frames, ego log and checkpoints;
* ``clip``: re-simulate and label clip ``(e, k)`` -> its frames, ground-truth features
  and the panel's mark counts (or nothing: too few road users near the ego, or nobody
  to label);
* ``write``: scene number ``n`` from a labelled clip -> its bag, features file and labels
  file, each written atomically into the shared output folder, and its index row.

The driver replays the loop's bookkeeping (:meth:`Generation.walk`) over the results known
so far, assuming every clip still being labelled turns out usable (nearly all do), and
submits what that walk needs: drives a few episodes ahead, clips of the planned episodes,
and writes once a scene's number is certain (every clip before it known). A clip that
turns out unusable only changes the walk from there on; results are never invalidated,
since none depends on a number. ``index.csv`` and a journal of resolved drives and clips
are rewritten by the driver after each scene, so a killed run resumes where it stood.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from importance_lab.distributed import Executor, LocalExecutor, Outcome, Progress
from importance_lab.scenes import ego as ego_mod
from importance_lab.scenes import sim, sumo_state
from importance_lab.scenes.clip import finish_scene, label_clip, object_ids
from importance_lab.scenes.demand import DemandOptions
from importance_lab.scenes.episode import Episode, SceneSettings, log_drive, make_episode, steps
from importance_lab.scenes.ground_truth.features import SceneFeatures
from importance_lab.scenes.ground_truth.panel import Panel
from importance_lab.scenes.index import (
    SceneRecord,
    features_path,
    index_csv,
    read_index,
    write_text_atomic,
)
from importance_lab.scenes.lidar import LidarConfig, LidarModel
from importance_lab.scenes.messages import Frame
from importance_lab.scenes.network import NetworkOptions
from importance_lab.scenes.sim import SceneError


class TaskLostError(RuntimeError):
    """A task could not be completed (its worker kept dying); the run stops, resumable."""


@dataclass(frozen=True)
class GenerationJob:
    """Everything a task needs (sent once per task; the network travels as its bytes)."""

    out: Path
    seed: int
    count: int
    network: NetworkOptions
    net_name: str
    net_xml: bytes
    demand: DemandOptions
    lidar: LidarConfig
    settings: SceneSettings
    panel: Panel

    def fingerprint(self) -> str:
        """Identifies the settings a journal was written with (count included: the last
        episode's clips depend on it)."""
        # a given network by its content; a generated one by its options (netgenerate
        # stamps the date into its file)
        net = hashlib.sha256(self.net_xml).hexdigest() if self.network.net_file else ""
        text = repr((self.seed, self.count, self.network, self.demand, self.lidar,
                     self.settings, self.panel, net))  # fmt: skip
        return hashlib.sha256(text.encode()).hexdigest()


@dataclass
class Drive:
    """Pass 1 of one episode. ``files``/``checkpoints`` are empty when known from a journal
    only (enough to plan, not to record clips)."""

    episode: int
    ep_seed: int
    problem: str | None
    notes: tuple[str, ...]
    cands: dict[int, str]
    log: ego_mod.EgoLog | None = None
    files: dict[str, bytes] = field(default_factory=dict)  # routes, additional (relative)
    routes: tuple[str, ...] = ()
    additional: tuple[str, ...] = ()
    checkpoints: dict[int, bytes] = field(default_factory=dict)

    @property
    def full(self) -> bool:
        return self.log is not None or self.problem is not None


@dataclass(frozen=True)
class Clip:
    """A recorded and labelled clip (``problem``: why it is unusable; no features: too few
    road users near the ego, or nobody within the label radius)."""

    frames: list[Frame] | None
    features: SceneFeatures | None  # keyed by SUMO id
    marks: dict[str, int]
    problem: str | None
    seconds: float = 0.0
    cpu_seconds: float = 0.0
    # the SUMO state of the annotation frame and the episode's inputs (sumo_state.pack)
    sumo: dict[str, bytes] = field(default_factory=dict)
    routes: tuple[str, ...] = ()
    additional: tuple[str, ...] = ()
    seed: int = 0
    time_s: float = 0.0

    @property
    def usable(self) -> bool:
        return self.problem is None and self.features is not None


def _episode(job: GenerationJob, drive: Drive, work: Path, checkpoint: int | None) -> Episode:
    """The drive's episode re-created in a local folder (network, routes, one checkpoint)."""
    net = work / job.net_name
    net.write_bytes(job.net_xml)
    for rel, data in drive.files.items():
        (work / rel).parent.mkdir(parents=True, exist_ok=True)
        (work / rel).write_bytes(data)
    ep = Episode(drive.episode, drive.ep_seed, net, [work / r for r in drive.routes],
                 [work / a for a in drive.additional])  # fmt: skip
    if drive.log is not None:
        ep.log = drive.log
    if checkpoint is not None:
        path = work / f"episode{drive.episode}" / f"checkpoint{checkpoint}.xml"
        path.write_bytes(drive.checkpoints[checkpoint])
        ep.checkpoints[checkpoint] = path
    return ep


def drive_task(job: GenerationJob, e: int) -> Drive:
    """Task: pass 1 of episode ``e``."""
    with tempfile.TemporaryDirectory(prefix="scenes-") as tmp:
        work, notes = Path(tmp), list[str]()
        (work / job.net_name).write_bytes(job.net_xml)
        try:
            ep = make_episode(e, job.seed, work / job.net_name, job.demand, work, notes.append)
            try:
                log_drive(ep, job.settings, work)
            except SceneError as exc:  # e.g. the ego found no way into the traffic
                return Drive(e, ep.seed, str(exc), tuple(notes), {})
        finally:
            sim.close()
        cands = ego_mod.candidates(ep.log, job.settings.record_s, job.settings.horizon_s)
        inputs = [*ep.routes, *ep.additional]
        return Drive(
            e, ep.seed, None, tuple(notes), cands, ep.log,
            {str(p.relative_to(work)): p.read_bytes() for p in inputs},
            tuple(str(p.relative_to(work)) for p in ep.routes),
            tuple(str(p.relative_to(work)) for p in ep.additional),
            {i: p.read_bytes() for i, p in ep.checkpoints.items()},
        )  # fmt: skip


def clip_task(job: GenerationJob, drive: Drive, k: int) -> Clip:
    """Task: record and label clip ``k`` of ``drive`` (which holds one checkpoint)."""
    t0, c0 = time.perf_counter(), time.process_time()
    with tempfile.TemporaryDirectory(prefix="scenes-") as tmp:
        work = Path(tmp)
        ep = _episode(job, drive, work, next(iter(drive.checkpoints), None))
        state = work / f"episode{drive.episode}_step{k}.state.xml"
        problem: str | None = None
        try:
            got = label_clip(ep, k, job.settings, job.panel, state)
        except SceneError as exc:  # this clip only
            got, problem = None, str(exc)
        finally:
            sim.close()
        # the state of the annotation frame, kept for importance watch-only
        files = sumo_state.pack(state, ep.net, ep.routes, ep.additional) if got else {}
    took = time.perf_counter() - t0, time.process_time() - c0
    if got is None:  # unusable, or too few road users / nobody to label near the ego
        return Clip(None, None, {}, problem, *took)
    frames, feats, marks = got
    return Clip(frames, feats, marks, None, *took, files, drive.routes, drive.additional,
                drive.ep_seed, ep.log.times[k])  # fmt: skip


def write_task(
    job: GenerationJob, drive: Drive, k: int, maneuver: str, n: int, clip: Clip
) -> SceneRecord:
    """Task: write scene ``n``. A bag, features or labels file of that name left by a
    killed earlier attempt (the journal does not list it) is replaced."""
    name = f"scene_{job.seed}_{n:03d}"
    shutil.rmtree(job.out / name, ignore_errors=True)
    shutil.rmtree(sumo_state.bundle_path(job.out, name), ignore_errors=True)
    features_path(job.out, name).unlink(missing_ok=True)
    (job.out / f"{name}.labels.csv").unlink(missing_ok=True)
    ep = Episode(drive.episode, drive.ep_seed, Path(job.net_name), [], [])
    # a usable clip of a full drive
    assert drive.log is not None and clip.frames is not None and clip.features is not None
    ep.log = drive.log
    _write_state(job, name, clip)
    try:
        return finish_scene(job.out, name, ep, k, maneuver, clip.frames, clip.features,
                            clip.marks, job.network, LidarModel(job.lidar), job.settings,
                            job.panel, job.seed)  # fmt: skip
    except BaseException:
        shutil.rmtree(sumo_state.bundle_path(job.out, name), ignore_errors=True)
        raise


def _write_state(job: GenerationJob, name: str, clip: Clip) -> None:
    """``<scene>.sumo``: the clip's saved state, inputs and its objects' SUMO ids."""
    assert clip.frames is not None
    ids = object_ids(clip.frames)
    last = clip.frames[-1]
    objects = {str(ids[a.sumo_id]): [a.sumo_id, a.is_person] for a in last.actors}
    meta = {"stamp_ns": last.stamp_ns, "time_s": clip.time_s, "seed": clip.seed,
            "net": job.net_name, "routes": list(clip.routes),
            "additional": list(clip.additional),
            "objects": dict(sorted(objects.items(), key=lambda kv: int(kv[0])))}  # fmt: skip
    sumo_state.write_bundle(job.out, name, clip.sumo, meta)


@dataclass
class Walk:
    """The loop's bookkeeping over what is known: what is certain and what is needed."""

    scenes: list[tuple[int, int, str]] = field(default_factory=list)  # certain (e, k, m)
    events: list[tuple[str, Any]] = field(default_factory=list)  # certain, in loop order
    drives: list[int] = field(default_factory=list)  # needed, in order
    clips: list[tuple[int, int]] = field(default_factory=list)  # needed, in order
    done: bool = False
    last_episode: int = -1  # episodes up to here are certain


class Generation:
    """The driver: runs a :class:`GenerationJob` on an executor."""

    def __init__(self, job: GenerationJob, executor: Executor, log: Callable[[str], None]):
        self.job, self.ex, self.log = job, executor, log
        self.settings = job.settings
        self.episodes = self.settings.max_episodes or 3 * job.count + 2
        self.drives: dict[int, Drive] = {}
        self.clips: dict[tuple[int, int], Clip] = {}
        self.status: dict[tuple[int, int], str] = {}  # "empty" | "problem: ..." | "scene"
        self.written: dict[int, SceneRecord] = {}
        self.in_flight: dict[int, tuple[Any, ...]] = {}
        self.submitted: set[tuple[Any, ...]] = set()
        self.logged = 0
        self.journal = job.out / f".generate-seed{job.seed}.json"
        self.earlier: list[SceneRecord] = []
        self.progress = Progress(job.count)

    # -- the loop's bookkeeping -----------------------------------------------------
    def _known(self, key: tuple[int, int]) -> str | None:
        if key in self.status:
            return self.status[key]
        clip = self.clips.get(key)
        if clip is None:
            return None
        return "scene" if clip.usable else "empty" if clip.problem is None else clip.problem

    def walk(self) -> Walk:
        w, counts, n, certain = Walk(), dict[str, int](), 0, True
        gap = steps(self.settings.min_clip_gap_s)
        for e in range(self.episodes):
            if n >= self.job.count:
                break
            drive = self.drives.get(e)
            if drive is None:
                w.drives.append(e)
                break
            if certain:
                w.events.append(("drive", e))
                w.last_episode = e
            if drive.problem is not None:
                continue
            limit = min(self.settings.clips_per_episode, self.job.count - n)
            rng = np.random.default_rng(drive.ep_seed)
            for k, m in ego_mod.select_clips(drive.cands, counts, limit, rng, gap):
                known = self._known((e, k))
                if known is None:  # assumed usable until it is known
                    w.clips.append((e, k))
                    certain, n = False, n + 1
                elif known == "scene":
                    if certain:
                        w.scenes.append((e, k, m))
                        w.events.append(("scene", n))
                    n += 1
                else:
                    counts[m] -= 1
                    if certain:
                        w.events.append(("clip", (e, k, m, known)))
        else:
            e = self.episodes
        w.done = certain and not w.drives
        # drives ahead, for the scenes still missing (a clip each at best)
        missing = self.job.count - n
        ahead = -(-missing // self.settings.clips_per_episode) if missing > 0 else 0
        w.drives += [i for i in range(e + 1, min(e + 1 + ahead, self.episodes))]
        return w

    # -- submitting and collecting --------------------------------------------------
    def _submit(self, key: tuple[Any, ...], name: str, func: Any, *args: Any) -> None:
        self.in_flight[self.ex.submit(name, func, *args)] = key
        self.submitted.add(key)

    def _clip_input(self, e: int, k: int) -> Drive:
        """The drive with only the checkpoint clip ``k`` resumes from."""
        d = self.drives[e]
        first = k - steps(self.settings.record_s)
        i0 = max(i for i in d.checkpoints if i <= first)
        return Drive(d.episode, d.ep_seed, None, (), {}, d.log, d.files, d.routes,
                     d.additional, {i0: d.checkpoints[i0]})  # fmt: skip

    def _fill(self, w: Walk) -> None:
        """Submit what the walk needs, writes first, up to the executor's slots."""
        wanted: list[tuple[Any, ...]] = []
        for n, (e, k, m) in enumerate(w.scenes):
            if n not in self.written and self._known((e, k)) == "scene" and (e, k) in self.clips:
                wanted.append(("write", n, e, k, m))
        for e, k in w.clips:
            full = self.drives[e].full
            wanted.append(("clip", e, k) if full else ("drive", e))
        wanted += [("drive", e) for e in w.drives if e not in self.drives]
        for key in dict.fromkeys(wanted):
            if len(self.in_flight) >= self.ex.slots:
                break
            if key in self.submitted:
                continue
            if key[0] == "write":
                _, n, e, k, m = key
                d = self.drives[e]  # the write needs the ego log only
                slim = Drive(d.episode, d.ep_seed, None, (), {}, d.log)
                self._submit(key, f"write scene_{self.job.seed}_{n:03d}", write_task,
                             self.job_ref, slim, k, m, n, self.clips[(e, k)])  # fmt: skip
            elif key[0] == "clip":
                _, e, k = key
                self._submit(key, f"clip {e}:{k}", clip_task, self.job_ref,
                             self._clip_input(e, k), k)  # fmt: skip
            else:
                self._submit(key, f"drive episode {key[1]}", drive_task, self.job_ref, key[1])

    def _take(self, outcome: Outcome) -> None:
        key = self.in_flight.pop(outcome.ticket)
        if not outcome.ok:
            self.submitted.discard(key)
            if outcome.exception is not None:
                raise outcome.exception
            raise TaskLostError(f"task {outcome.name} failed: {outcome.error}")
        if key[0] == "drive":
            self.drives[key[1]] = outcome.value
        elif key[0] == "clip":
            self.clips[(key[1], key[2])] = outcome.value
        else:
            _, n, e, k, _m = key
            self.written[n] = outcome.value
            self.status[(e, k)] = "scene"
            clip = self.clips.pop((e, k))
            self._save()
            self.log(f"{outcome.value.scene}: {key[4]}, {outcome.value.labelled} labelled, "
                     f"{outcome.value.important} important, {clip.seconds:.1f} s "
                     f"({clip.cpu_seconds:.1f} s CPU in its clip task)")  # fmt: skip

    # -- journal and index ----------------------------------------------------------
    def _save(self) -> None:
        records = [self.written[n] for n in sorted(self.written)]
        write_text_atomic(self.job.out / "index.csv", index_csv(self.earlier + records))
        state = {
            "fingerprint": self.job.fingerprint(),
            "drives": {
                str(e): [d.ep_seed, d.problem, list(d.notes), sorted(d.cands.items())]
                for e, d in self.drives.items()
            },
            "clips": {f"{e}:{k}": s for (e, k), s in self._resolved().items()},
        }
        write_text_atomic(self.journal, json.dumps(state))

    def _resolved(self) -> dict[tuple[int, int], str]:
        out = dict(self.status)
        for key, clip in self.clips.items():
            if not clip.usable:  # usable ones become "scene" only once written
                out[key] = "empty" if clip.problem is None else clip.problem
        return out

    def load(self) -> None:
        """Read the folder's index and this seed's journal (refusing a finished run)."""
        index = self.job.out / "index.csv"
        rows = read_index(index) if index.is_file() else []
        ours = [r for r in rows if r.scene.startswith(f"scene_{self.job.seed}_")]
        self.earlier = [r for r in rows if r not in ours]
        if not ours:
            return
        state = json.loads(self.journal.read_text()) if self.journal.is_file() else None
        if state is None:
            raise FileExistsError(f"{self.job.out} already holds scenes of seed {self.job.seed}")
        if state["fingerprint"] != self.job.fingerprint():
            raise FileExistsError(f"{self.job.out} holds an unfinished run of seed "
                                  f"{self.job.seed} with other settings")  # fmt: skip
        for e, (ep_seed, problem, notes, cands) in state["drives"].items():
            self.drives[int(e)] = Drive(int(e), ep_seed, problem, tuple(notes),
                                        {int(k): m for k, m in cands})  # fmt: skip
        for key, s in state["clips"].items():
            e, k = map(int, key.split(":"))
            self.status[(e, k)] = s
        by_name = {r.scene: r for r in ours}
        for n, _ in enumerate(self.walk().scenes):
            if f"scene_{self.job.seed}_{n:03d}" not in by_name:
                break
            self.written[n] = by_name[f"scene_{self.job.seed}_{n:03d}"]
        # a clip listed as a scene that the index lacks is labelled again
        keep = {(e, k) for e, k, _ in self.walk().scenes[: len(self.written)]}
        self.status = {c: s for c, s in self.status.items() if s != "scene" or c in keep}
        self.log(f"resuming: {len(self.written)} scene(s) of seed {self.job.seed} already done")

    def _log_events(self, w: Walk) -> list[str]:
        """Log the walk's certain events in loop order (a scene once written)."""
        problems = []
        for i, (kind, what) in enumerate(w.events):
            if kind == "drive":
                d = self.drives[what]
                if d.problem:
                    problems.append(d.problem)
            elif kind == "clip" and what[3] != "empty":
                problems.append(what[3])
            if i < self.logged:
                continue
            if kind == "scene" and what not in self.written:
                break
            self.logged = i + 1
            if kind == "drive":
                d = self.drives[what]
                for note in d.notes:
                    self.log(note)
                if d.problem:
                    self.log(f"skipped episode {what}: {d.problem}")
            elif kind == "clip" and what[3] != "empty":
                self.log(f"skipped a {what[2]} clip of episode {what[0]}: {what[3]}")
        return problems

    def run(self) -> list[SceneRecord]:
        self.load()
        self.job.out.mkdir(parents=True, exist_ok=True)
        self.job_ref = self.ex.share(self.job)
        while True:
            w = self.walk()
            problems = self._log_events(w)
            # a drive is no longer needed once all its clips are known: free its states
            for e, d in self.drives.items():
                if e < w.last_episode:
                    d.checkpoints.clear()
            if w.done and len(self.written) == len(w.scenes):
                break
            self._fill(w)
            if not self.in_flight:
                raise RuntimeError("scene generation stalled (nothing to run)")  # a bug
            if not isinstance(self.ex, LocalExecutor):  # the plain run logs scenes only
                self._show()
            self._take(self.ex.next_done())
        if not isinstance(self.ex, LocalExecutor):
            self._show()
        records = [self.written[n] for n in sorted(self.written)]
        if not records:
            why = f" ({problems[-1]})" if problems else ""
            raise SceneError(f"seed {self.job.seed} gave no usable clip in {self.episodes} "
                             f"episode(s){why}")  # fmt: skip
        self._finish()
        if len(records) < self.job.count:
            self.log(f"only {len(records)} of {self.job.count} scenes found in "
                     f"{self.episodes} episodes")  # fmt: skip
        return records

    def _show(self) -> None:
        """The progress line; failed = episodes and clips given up (SUMO refused them)."""
        failed = sum(s not in ("scene", "empty") for s in self._resolved().values())
        failed += sum(d.problem is not None for d in self.drives.values())
        self.progress.show(len(self.written), min(self.ex.running, len(self.in_flight)), failed)

    def _finish(self) -> None:
        """The run is complete: drop the journal and staging left by killed tasks."""
        self.journal.unlink(missing_ok=True)
        for junk in [*self.job.out.glob(".partial-*"), *self.job.out.glob(".*.partial-*")]:
            shutil.rmtree(junk, ignore_errors=True) if junk.is_dir() else junk.unlink()


def run_generation(
    job: GenerationJob, executor: Executor, log: Callable[[str], None] = print
) -> list[SceneRecord]:
    """Generate ``job``'s scenes on ``executor``; same scenes on any executor."""
    return Generation(job, executor, log).run()
