"""End-to-end scene generation with small settings: bags, labels, index, errors."""

import gzip
import json
import math
import os
import shutil
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from importance_lab.bag.labels import HEADER, read_labels
from importance_lab.cli import main
from importance_lab.scenes import bag_writer
from importance_lab.scenes.demand import DemandOptions
from importance_lab.scenes.generate import SceneSettings, generate_scenes
from importance_lab.scenes.ground_truth.panel import default_panel
from importance_lab.scenes.index import features_path, read_index
from importance_lab.scenes.lidar import LidarConfig
from importance_lab.scenes.network import NetworkError, NetworkOptions
from importance_lab.scenes.relabel import relabel
from importance_lab.scenes.sim import SceneError
from importance_lab.scenes.sumo_state import bundle_path, comparable, load_bundle
from importance_lab.watch_only.world import World
from importance_node.typestore import typestore

NETWORK = NetworkOptions(kind="grid", size=3, spacing=100.0, lanes=2)
DEMAND = DemandOptions(
    end=200.0,
    cars=500.0,
    trucks=10.0,
    buses=0.0,
    motorcycles=10.0,
    bicycles=10.0,
    pedestrians=120.0,
)
LIDAR = LidarConfig(channels=16, azimuth_steps=256)
SETTINGS = SceneSettings(
    warmup_s=20.0,
    episode_s=45.0,
    record_s=1.5,
    horizon_s=4.0,
    clips_per_episode=1,
    max_episodes=4,
    max_cf_objects=3,
    label_radius=40.0,
    ego_route_min_m=250.0,
)
TOPICS = {
    "/clock": "rosgraph_msgs/msg/Clock",
    "/carla/ego_vehicle/lidar": "sensor_msgs/msg/PointCloud2",
    "/carla/ego_vehicle/odometry": "nav_msgs/msg/Odometry",
    "/carla/ego_vehicle/objects": "derived_object_msgs/msg/ObjectArray",
    "/carla/ego_vehicle/detections3d": "vision_msgs/msg/Detection3DArray",
    "/carla/ego_vehicle/waypoints": "nav_msgs/msg/Path",
}


def _generate(out: Path, seed: int = 5):
    return generate_scenes(out, seed, 1, NETWORK, DEMAND, LIDAR, SETTINGS, log=lambda _: None)


@pytest.fixture(scope="module")
def scenes(tmp_path_factory):
    """The same small scene generated here and in a fresh interpreter with another hash
    seed (so that nothing may depend on set or dict-of-str iteration order)."""
    a = tmp_path_factory.mktemp("a")
    b = tmp_path_factory.mktemp("b")
    rec_a = _generate(a)
    code = (
        "import runpy, sys, pathlib; "
        "runpy.run_path(sys.argv[1])['_generate'](pathlib.Path(sys.argv[2]))"
    )
    env = {**os.environ, "PYTHONHASHSEED": "12345"}
    subprocess.run(
        [sys.executable, "-c", code, __file__, str(b)], env=env, check=True, timeout=300
    )
    return (a, rec_a), (b, read_index(b / "index.csv"))


def _messages(bag: Path):
    with AnyReader([bag], default_typestore=typestore()) as reader:
        return [(c.topic, c.msgtype, t, bytes(raw)) for c, t, raw in reader.messages()]


def test_same_seed_identical_messages_and_labels(scenes):
    (a, rec_a), (b, rec_b) = scenes
    assert rec_a == rec_b and len(rec_a) == 1
    name = rec_a[0].scene
    assert _messages(a / name) == _messages(b / name)
    assert (a / f"{name}.labels.csv").read_text() == (b / f"{name}.labels.csv").read_text()
    assert (a / "index.csv").read_text() == (b / "index.csv").read_text()


def test_bag_topics_frames_and_rates(scenes):
    (out, records), _ = scenes
    rec = records[0]
    with AnyReader([out / rec.scene], default_typestore=typestore()) as reader:
        assert {c.topic: c.msgtype for c in reader.connections} == TOPICS
        msgs = [
            (c.topic, t, reader.deserialize(raw, c.msgtype)) for c, t, raw in reader.messages()
        ]
    by_topic: dict[str, list] = {}
    for topic, t, m in msgs:
        by_topic.setdefault(topic, []).append((t, m))
    lidar = by_topic["/carla/ego_vehicle/lidar"]
    odom = by_topic["/carla/ego_vehicle/odometry"]
    assert len(odom) == 31 and len(lidar) == 16  # 1.5 s at 20 Hz and 10 Hz
    last_t, last_cloud = lidar[-1]
    assert last_cloud.header.frame_id == "ego_vehicle/lidar" and last_cloud.point_step == 16
    assert last_t == rec.annotation_stamp_ns == odom[-1][0]
    stamp = last_cloud.header.stamp
    assert stamp.sec * 10**9 + stamp.nanosec == rec.annotation_stamp_ns
    assert odom[-1][1].header.frame_id == "map" and odom[-1][1].child_frame_id == "ego_vehicle"
    objs = by_topic["/carla/ego_vehicle/objects"][-1][1]
    ids = {o.id for o in objs.objects}
    dets = by_topic["/carla/ego_vehicle/detections3d"][-1][1]
    assert dets.header.frame_id == "ego_vehicle/lidar"
    assert {d.id for d in dets.detections} <= {str(i) for i in ids}
    classes = {"car", "truck", "bus", "motorcycle", "bicycle", "pedestrian"}
    assert all(d.results[0].hypothesis.class_id in classes for d in dets.detections)
    for o in objs.objects:  # pose at the bottom centre of the box
        assert o.shape.type == 1 and abs(o.pose.position.z) < 1e-6
    route = by_topic["/carla/ego_vehicle/waypoints"]
    assert len(route) == 1 and len(route[0][1].poses) > 50
    spacing = np.diff([[p.pose.position.x, p.pose.position.y] for p in route[0][1].poses], axis=0)
    assert np.allclose(np.linalg.norm(spacing, axis=1), 1.0, atol=0.05)


def test_odometry_and_objects_are_consistent_with_the_cloud(scenes):
    """Each detection box in the last sweep holds LiDAR points (min hits)."""
    (out, records), _ = scenes
    with AnyReader([out / records[0].scene], default_typestore=typestore()) as reader:
        last = {}
        for c, _, raw in reader.messages():
            last[c.topic] = reader.deserialize(raw, c.msgtype)
    cloud = last["/carla/ego_vehicle/lidar"]
    pts = np.frombuffer(cloud.data.tobytes(), dtype="<f4").reshape(-1, 4)
    dets = last["/carla/ego_vehicle/detections3d"].detections
    assert dets, "the last sweep sees at least one object"
    for d in dets:
        c, s = d.bbox.center.position, d.bbox.size
        yaw = 2.0 * math.atan2(d.bbox.center.orientation.z, d.bbox.center.orientation.w)
        dx, dy = pts[:, 0] - c.x, pts[:, 1] - c.y
        lx = math.cos(yaw) * dx + math.sin(yaw) * dy
        ly = -math.sin(yaw) * dx + math.cos(yaw) * dy
        inside = (
            (np.abs(lx) <= s.x / 2 + 0.01)
            & (np.abs(ly) <= s.y / 2 + 0.01)
            & (np.abs(pts[:, 2] - c.z) <= s.z / 2 + 0.01)
        )
        assert inside.sum() >= SETTINGS.min_hits


def test_every_message_decodes_with_the_mcap_reader(scenes):
    (out, records), _ = scenes
    files = list((out / records[0].scene).iterdir())
    assert sorted(f.name for f in files) == sorted(["metadata.yaml", f"{records[0].scene}.mcap"])
    files = [f for f in files if f.suffix == ".mcap"]
    n_rosbags = len(_messages(out / records[0].scene))
    with files[0].open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        decoded = [(ch.topic, msg) for _, ch, _, msg in reader.iter_decoded_messages()]
    assert len(decoded) == n_rosbags
    assert {t for t, _ in decoded} == set(TOPICS)


def test_labels_and_index(scenes):
    (out, records), _ = scenes
    rec = records[0]
    text = (out / f"{rec.scene}.labels.csv").read_text().splitlines()
    assert tuple(text[0].split(",")) == HEADER
    rows = read_labels(out / f"{rec.scene}.labels.csv", rec.scene, 3).rows
    assert rows and len(rows) == rec.labelled
    assert all(r.annotation_stamp_ns == rec.annotation_stamp_ns for r in rows)
    n = default_panel().n
    assert all(r.annotators == n and 0 <= r.marks <= n and r.label_version == 3 for r in rows)
    assert {r.object_class for r in rows} <= {"vehicle", "pedestrian", "cyclist", "unknown"}
    assert read_index(out / "index.csv") == records and records[0].label_version == 3


def test_features_are_saved_and_relabelling_reproduces_the_labels(scenes, tmp_path):
    (out, records), _ = scenes
    name = records[0].scene
    feats = json.loads(features_path(out, name).read_text())
    rows = read_labels(out / f"{name}.labels.csv").rows
    assert set(feats["objects"]) == {r.object_id for r in rows}
    copy = tmp_path / "copy"
    copy.mkdir()
    for f in ("index.csv", f"{name}.labels.csv", f"{name}.gt.json"):
        shutil.copy(out / f, copy / f)
    assert relabel(copy, default_panel()) == 1
    for f in ("index.csv", f"{name}.labels.csv"):
        assert (copy / f).read_text() == (out / f).read_text()


def test_missing_and_malformed_network_clear_error_no_bag(tmp_path, capsys):
    out = tmp_path / "out"
    with pytest.raises(NetworkError, match="does not exist"):
        generate_scenes(out, 1, 1, NetworkOptions(net_file=tmp_path / "nope.net.xml"))
    bad = tmp_path / "bad.net.xml"
    bad.write_text("<net><edge id='a'>")
    with pytest.raises(NetworkError, match="not valid XML"):
        generate_scenes(out, 1, 1, NetworkOptions(net_file=bad))
    assert main(["scenes", "generate", "--out", str(out), "--net", str(bad)]) == 2
    assert "not valid XML" in capsys.readouterr().err
    assert not out.exists() or not any(out.iterdir())


def test_seed_without_usable_clip_clear_error_no_bag(tmp_path):
    out = tmp_path / "out"
    short = SceneSettings(
        warmup_s=5.0,
        episode_s=4.0,
        record_s=1.5,
        horizon_s=4.0,
        max_episodes=1,
        ego_route_min_m=250.0,
    )
    with pytest.raises(SceneError, match="no usable clip"):
        generate_scenes(out, 2, 1, NETWORK, DEMAND, LIDAR, short, log=lambda _: None)
    assert not out.exists() or not any(out.iterdir())


def test_failed_bag_write_leaves_nothing(tmp_path, monkeypatch, scenes):
    def boom(*_args, **_kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(bag_writer.ClipMessages, "detections", boom)
    out = tmp_path / "out"
    with pytest.raises(RuntimeError, match="disk full"):
        _generate(out)
    assert [p.name for p in out.iterdir()] == []


def test_stats_and_refusing_a_seed_already_in_the_folder(scenes, capsys):
    (out, _), _ = scenes
    assert main(["scenes", "stats", str(out), str(out)]) == 0
    text = capsys.readouterr().out
    assert "HOIST, human annotators" in text and f"| {out} |" in text and "| all |" in text
    before = sorted(p.name for p in out.iterdir())
    with pytest.raises(FileExistsError, match="seed 5"):
        _generate(out)
    assert sorted(p.name for p in out.iterdir()) == before


def test_odometry_twist_matches_the_pose_track(scenes):
    (out, records), _ = scenes
    with AnyReader([out / records[0].scene], default_typestore=typestore()) as reader:
        conns = [c for c in reader.connections if c.topic == "/carla/ego_vehicle/odometry"]
        odom = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(conns)]
    yaw = np.unwrap(
        [2.0 * math.atan2(o.pose.pose.orientation.z, o.pose.pose.orientation.w) for o in odom]
    )
    rates = np.array([o.twist.twist.angular.z for o in odom])
    np.testing.assert_allclose(rates[1:], np.diff(yaw) / 0.05, atol=1e-6)
    assert rates[0] == pytest.approx(rates[1])
    xy = np.array([[o.pose.pose.position.x, o.pose.pose.position.y] for o in odom])
    speed = np.array([o.twist.twist.linear.x for o in odom])
    step = np.linalg.norm(np.diff(xy, axis=0), axis=1) / 0.05
    assert np.all(np.abs(step - speed[1:]) < 0.5)  # SUMO moves by the new speed each step


def test_given_network_file_without_sidewalks(tmp_path, monkeypatch):
    """A user's network (here: no footpaths at all, gzipped as SUMO ships its networks, given
    by a relative path) is used as given; road-user types it has no route for are left out
    with a note."""
    import subprocess as sp

    from importance_lab.scenes.network import sumo_binary

    net = tmp_path / "plain.net.xml"
    sp.run(
        [
            sumo_binary("netgenerate"),
            "--grid",
            "--grid.number",
            "3",
            "--grid.length",
            "100",
            "--default.lanenumber",
            "2",
            "--no-turnarounds",
            "--default.disallow",
            "pedestrian",
            "-o",
            str(net),
        ],
        check=True,
        capture_output=True,
    )
    (tmp_path / "plain.net.xml.gz").write_bytes(gzip.compress(net.read_bytes()))
    net.unlink()
    notes: list[str] = []
    out = tmp_path / "out"
    monkeypatch.chdir(tmp_path)  # randomTrips runs elsewhere: the path must still work
    relative = NetworkOptions(net_file=Path("plain.net.xml.gz"))
    sparse = replace(SETTINGS, min_nearby=1)  # cars only, on a small network
    records = generate_scenes(out, 3, 1, relative, DEMAND, LIDAR, sparse, log=notes.append)
    assert records and records[0].network == "plain.net.xml.gz"
    assert any("no route for pedestrian" in n for n in notes)
    assert records[0].pedestrians == 0 and (out / records[0].scene / "metadata.yaml").exists()


def test_network_too_small_for_the_ego_route_clear_error_no_bag(tmp_path):
    out = tmp_path / "out"
    settings = SceneSettings(warmup_s=5.0, max_episodes=2, ego_route_min_m=5000.0)
    with pytest.raises(SceneError, match="no car route long enough"):
        generate_scenes(out, 4, 1, NETWORK, DEMAND, LIDAR, settings, log=lambda _: None)
    assert not out.exists() or not any(out.iterdir())


def test_the_saved_state_restores_the_annotation_frame(scenes, tmp_path):
    """``<scene>.sumo``: the same bytes from both runs (but for the RNG draw count, which
    depends on what this process simulated before); SUMO restarted from it holds every
    object of the bag's last object list where the bag has it (importance watch-only)."""
    (a, records), (b, _) = scenes
    name = records[0].scene
    files = sorted(p.name for p in bundle_path(a, name).iterdir())
    assert files == sorted(p.name for p in bundle_path(b, name).iterdir())
    for f in files:
        assert comparable(bundle_path(a, name) / f) == comparable(bundle_path(b, name) / f)
    saved = load_bundle(a, name, tmp_path)
    assert saved.stamp_ns == records[0].annotation_stamp_ns
    with AnyReader([a / name], default_typestore=typestore()) as reader:
        objects = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages()
                   if c.topic == "/carla/ego_vehicle/objects"][-1].objects  # fmt: skip
    world = World(saved, 1.0)
    try:
        assert objects and {str(o.id) for o in objects} <= set(world.objects)
        for o in objects:
            restored, at = world.objects[str(o.id)], o.pose.position
            # (SUMO restores a pedestrian's lateral offset to 0.1 mm)
            tol = 1e-4 if restored.is_person else 1e-6
            assert (restored.x, restored.y) == pytest.approx((at.x, at.y), abs=tol)
        assert world.deviation(()).max_position == 0.0
    finally:
        world.close()
