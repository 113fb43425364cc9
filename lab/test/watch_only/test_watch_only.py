"""importance watch-only on a synthetic straight road: a slow leader in the ego's lane, a
follower behind it and a car in the opposite direction, saved as a scene's SUMO state."""

import gzip
import json
import shutil
import subprocess
from pathlib import Path

import pytest

from importance_lab.bag.labels import read_labels
from importance_lab.cli import main
from importance_lab.evaluation.replay import ReplaySettings, replay_bag
from importance_lab.scenes import sim
from importance_lab.scenes.index import read_index
from importance_lab.scenes.network import sumo_binary
from importance_lab.scenes.sumo_state import (
    StateError,
    bundle_path,
    load_bundle,
    pack,
    write_bundle,
)
from importance_lab.watch_only import rankings as rk
from importance_lab.watch_only.measure import (
    FLAGGED,
    Options,
    SceneResult,
    SetResult,
    by_network,
    measure_set,
    measure_world,
)
from importance_lab.watch_only.report import write_report
from importance_lab.watch_only.world import World
from importance_node.core.config import EstimatorConfig

NODES = """<nodes>
  <node id="A" x="0" y="0"/><node id="B" x="300" y="0"/><node id="C" x="600" y="0"/>
</nodes>
"""
EDGES = """<edges>
  <edge id="AB" from="A" to="B" numLanes="1" speed="15"/>
  <edge id="BC" from="B" to="C" numLanes="1" speed="15"/>
  <edge id="CB" from="C" to="B" numLanes="1" speed="15"/>
  <edge id="BA" from="B" to="A" numLanes="1" speed="15"/>
</edges>
"""
ROUTES = """<routes>
  <vType id="ego" carFollowModel="IDM" sigma="0" length="4.6" width="1.9" maxSpeed="15"/>
  <vType id="car" carFollowModel="IDM" sigma="0" length="4.5" width="1.8" maxSpeed="15"/>
  <vType id="slow" carFollowModel="IDM" sigma="0" length="4.5" width="1.8" maxSpeed="3"/>
  <route id="east" edges="AB BC"/>
  <route id="west" edges="CB BA"/>
  <vehicle id="behind" type="car" route="east" depart="0" departPos="15" departSpeed="9"/>
  <vehicle id="ego" type="ego" route="east" depart="0" departPos="45" departSpeed="10"/>
  <vehicle id="lead" type="slow" route="east" depart="0" departPos="75" departSpeed="3"/>
  <vehicle id="far" type="car" route="west" depart="0" departPos="60" departSpeed="10"/>
</routes>
"""
# bag id -> SUMO id, as a generated scene's scene.json names them
OBJECTS = {"1": ["behind", False], "2": ["far", False], "3": ["lead", False]}
HORIZON = 3.0


def _scene(folder: Path, name: str, work: Path) -> None:
    """A scene folder: a stand-in bag and the saved state 0.5 s into the drive."""
    work.mkdir()
    (work / "n.nod.xml").write_text(NODES)
    (work / "e.edg.xml").write_text(EDGES)
    net, routes = work / "road.net.xml", work / "road.rou.xml"
    routes.write_text(ROUTES)
    cmd = [sumo_binary("netconvert"), "-n", str(work / "n.nod.xml"), "-e"]
    cmd += [str(work / "e.edg.xml"), "-o", str(net), "--no-turnarounds"]
    subprocess.run(cmd, check=True, capture_output=True)
    sim.start(net, [routes], [], seed=7)
    for _ in range(10):
        sim.step()
    assert sim.ego_present()
    state = work / "state.xml"
    sim.save_state(state)
    time_s = sim.time_s()
    sim.close()
    meta = {"stamp_ns": round(time_s * 1e9), "time_s": time_s, "seed": 7, "net": net.name,
            "routes": [routes.name], "additional": [], "objects": OBJECTS}  # fmt: skip
    write_bundle(folder, name, pack(state, net, [routes], []), meta)
    (folder / name).mkdir()
    (folder / name / "metadata.yaml").write_text("stand-in bag\n")


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("set")
    _scene(out, "good", tmp_path_factory.mktemp("w") / "good")
    return out


@pytest.fixture(scope="module")
def world(folder, tmp_path_factory):
    saved = load_bundle(folder, "good", tmp_path_factory.mktemp("unpacked"))
    w = World(saved, HORIZON)
    yield w
    w.close()


def _scores(ids=("1", "2", "3")) -> rk.Scores:
    # a ranking that gets it wrong: the opposite car first, and flagged
    importance = {"2": 0.9, "1": 0.5, "3": 0.4, "99": 0.1}
    distance = {"1": 30.0, "2": 20.0, "3": 30.0, "99": 60.0}
    return rk.Scores({i: importance[i] for i in ids}, {i: distance[i] for i in ids},
                     frozenset({"2"}))  # fmt: skip


def test_state_saved_and_reloadable(folder, world):
    root = bundle_path(folder, "good")
    assert json.loads((root / "scene.json").read_text())["objects"] == OBJECTS
    assert world.saved.time_s == pytest.approx(0.5)
    assert set(world.objects) == {"1", "2", "3"}
    assert world.objects["3"].sumo_id == "lead" and world.objects["3"].speed == pytest.approx(3)
    assert world.factual.ego.shape == (round(HORIZON / 0.05), 4)
    assert sorted(p.name for p in root.iterdir()) == [
        "road.net.xml.gz", "road.rou.xml.gz", "scene.json", "state.xml.gz"
    ]  # fmt: skip


def test_keeping_every_object_reproduces_the_factual_future(world):
    d = world.deviation(())
    assert (d.mean_position, d.max_position, d.mean_speed) == (0.0, 0.0, 0.0)
    assert d.min_gap == world.compare(world.factual).min_gap


def test_removing_the_leader_changes_the_future_and_others_do_not(world):
    lead = world.deviation({"3"})
    assert lead.mean_position > 1.0 and lead.mean_speed > 1.0
    # without its leader the ego drives into where the real leader is
    assert lead.min_gap < world.compare(world.factual).min_gap
    assert world.deviation({"2"}).max_position == 0.0  # the opposite lane
    assert world.deviation({"1"}).max_position == 0.0  # IDM does not look back


def test_unknown_object_ids_are_refused(world):
    with pytest.raises(StateError, match="unknown object id"):
        world.future({"42"})


def test_oracle_ranks_the_leader_first_and_beats_random(world):
    ids = ["1", "2", "3"]
    oracle = rk.oracle(world, ids)
    assert oracle[0] == "3"
    draws = rk.random_draws(ids, "good", seed=0, draws=4)
    assert draws == rk.random_draws(ids, "good", seed=0, draws=4)  # seeded
    rows = measure_world(world, ids, {"oracle": [oracle], "random": draws},
                         Options(HORIZON, (1, 2)), flagged=1)  # fmt: skip
    for k in ("1", "2", FLAGGED):
        assert rows[("oracle", k)].mean_position <= rows[("random", k)].mean_position
    assert rows[("oracle", "1")].mean_position == 0.0
    assert rows[("everything", "all")].max_position == 0.0


def _broken(folder: Path, name: str, state: bytes) -> None:
    shutil.copytree(folder / "good", folder / name)
    shutil.copytree(bundle_path(folder, "good"), bundle_path(folder, name))
    doc = json.loads((bundle_path(folder, name) / "scene.json").read_text())
    (bundle_path(folder, name) / "scene.json").write_text(json.dumps({**doc, "scene": name}))
    (bundle_path(folder, name) / "state.xml.gz").write_bytes(state)


def test_bad_scenes_fail_by_name_and_the_others_are_measured(folder, tmp_path):
    bad = tmp_path / "set"
    shutil.copytree(folder, bad)
    (bad / "a_nostate").mkdir()
    (bad / "a_nostate" / "metadata.yaml").write_text("stand-in bag\n")
    _broken(bad, "b_notgzip", b"not a gzip file")
    _broken(bad, "c_badxml", gzip.compress(b"<snapshot time='0.5'><vehicle id="))
    _broken(bad, "d_unknown", (bad / "good.sumo" / "state.xml.gz").read_bytes())

    def scorer(bag: Path, stamp_ns: int) -> rk.Scores:
        return _scores(("1", "2", "3", "99") if bag.name == "d_unknown" else ("1", "2", "3"))

    options = Options(HORIZON, (1, 2), draws=2)
    result = measure_set(bad, options, scorer)
    assert [s.scene for s in result.scenes] == ["good"]
    failures = dict(f.split(": ", 1) for f in result.failures)
    assert sorted(failures) == ["a_nostate", "b_notgzip", "c_badxml", "d_unknown"]
    assert "no saved SUMO state" in failures["a_nostate"]
    assert "not a readable gzip file" in failures["b_notgzip"]
    assert "StateError" in failures["c_badxml"]
    assert "99" in failures["d_unknown"] and "does not name" in failures["d_unknown"]
    good = result.scenes[0]
    assert good.objects == 3 and good.flagged == 1
    # ours keeps the opposite car first (and flags only it): the leader is missed
    assert good.rows[("ours", "1")].mean_position > 1.0
    assert good.rows[("ours", FLAGGED)] == good.rows[("ours", "1")]
    assert good.rows[("ours", "2")].mean_position > 1.0  # the follower next
    assert good.rows[("inverse_distance", "1")].mean_position > 1.0
    report = write_report([result], options, tmp_path / "out", "importance watch-only set")
    text = report.read_text()
    assert "| Oracle (single-object influence) | 0.00 |" in text and "d_unknown" in text
    assert (tmp_path / "out" / "watch_only_set.png").stat().st_size > 0


def test_the_command_reports_a_scene_without_state_and_refuses_bad_options(tmp_path, capsys):
    (tmp_path / "set" / "old_scene").mkdir(parents=True)
    (tmp_path / "set" / "old_scene" / "metadata.yaml").write_text("stand-in bag\n")
    out = tmp_path / "out"
    assert main(["watch-only", str(tmp_path / "set"), "--out", str(out), "--k", "x"]) == 2
    assert main(["watch-only", str(tmp_path / "set"), "--out", str(out)]) == 1
    captured = capsys.readouterr()
    assert "old_scene: FAILED" in captured.err and "no saved SUMO state" in captured.err
    report = (out / "watch_only.md").read_text()
    assert "importance watch-only" in report and "old_scene" in report


def test_every_bundled_scene_has_a_state_that_restores(repo_root, tmp_path):
    bags = repo_root / "bags"
    scenes = [r.scene for r in read_index(bags / "index.csv")]
    assert scenes and all((bundle_path(bags, s) / "scene.json").is_file() for s in scenes)
    world = World(load_bundle(bags, scenes[0], tmp_path), 1.0)
    try:
        labelled = {r.object_id for r in read_labels(bags / f"{scenes[0]}.labels.csv").rows}
        assert labelled <= set(world.objects)
        assert world.deviation(()).max_position == 0.0
    finally:
        world.close()


def test_a_set_with_two_network_kinds_is_reported_per_kind(world):
    rows = {("everything", "all"): world.deviation(())}
    result = SetResult("set", "", [SceneResult(s, 3, 1, 1.0, rows) for s in ("a", "b", "c")],
                       ["d: StateError: d: no saved SUMO state"])  # fmt: skip
    parts = by_network(result, {"a": "grid4", "b": "spider6", "c": "grid4", "d": "spider6"})
    assert [(p.name, [s.scene for s in p.scenes], len(p.failures)) for p in parts] == [
        ("set/grid4", ["a", "c"], 0), ("set/spider6", ["b"], 1)
    ]  # fmt: skip
    single = by_network(result, {"a": "grid4", "b": "grid4", "c": "grid4", "d": "grid4"})
    assert len(single) == 1 and single[0].network == "grid4"


def _wrong_scores(bag: Path, stamp_ns: int) -> rk.Scores:
    return _scores()  # module level: worker processes import it by name


def test_scenes_measured_in_worker_processes_equal_the_sequential_run(folder, tmp_path):
    two = tmp_path / "set"
    shutil.copytree(folder, two)
    shutil.copytree(folder / "good", two / "other")
    shutil.copytree(bundle_path(folder, "good"), bundle_path(two, "other"))
    meta = bundle_path(two, "other") / "scene.json"
    meta.write_text(json.dumps({**json.loads(meta.read_text()), "scene": "other"}))
    (two / "zz_nostate").mkdir()
    (two / "zz_nostate" / "metadata.yaml").write_text("stand-in bag\n")
    options = Options(HORIZON, (1, 2), draws=2)
    alone = measure_set(two, options, _wrong_scores)
    pooled = measure_set(two, options, _wrong_scores, workers=2)
    assert [s.scene for s in pooled.scenes] == ["good", "other"]
    assert [s.rows for s in pooled.scenes] == [s.rows for s in alone.scenes]
    assert pooled.failures == alone.failures and "zz_nostate" in pooled.failures[0]


def test_the_estimator_ranks_only_the_objects_listed_at_the_annotation_frame(repo_root):
    bags, scene = repo_root / "bags", "scene_2_001"  # one track coasts at that frame
    stamp = json.loads((bundle_path(bags, scene) / "scene.json").read_text())["stamp_ns"]
    config, settings = EstimatorConfig(), ReplaySettings.from_node()
    replay = replay_bag(bags / scene, config, {stamp}, settings, keep_frames=True)
    tick, result = replay.frames[stamp]
    coasted = {s.id for s in result.scores if s.unseen_s > 0.0}
    assert coasted and coasted.isdisjoint(tick.objects.ids)  # the tick: the bag's list
    scores = rk.estimator_scores(bags / scene, stamp, config, settings)
    assert set(scores.importance) == {s.id for s in result.scores} - coasted
    assert scores.flagged <= set(scores.importance)
