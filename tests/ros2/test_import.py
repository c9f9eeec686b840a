"""`dmplab import` of rosbag2 bags written by two independent writers (rosbags' rosbag2 writer
with MCAP storage, and mcap-ros2-support), compared with the CSV import of the same samples
(`dmplab import --dry-run` prints the batch it would store); bad bags give their typed error
and store nothing (checked against a running `dmplab library`)."""

from __future__ import annotations

import json
import math
import subprocess
import time

import pytest
from mcap_ros2.writer import Writer as McapRos2Writer
from rosbags.rosbag2 import StoragePlugin, Writer

from test_agent import dmplab  # noqa: F401 - the fixture
from test_cdr import to_ros

JOINT_STATE = "sensor_msgs/msg/JointState"
POINT_STAMPED = "geometry_msgs/msg/PointStamped"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
T0 = 1_700_000_000_000_000_000
STEP = 10_000_000  # 100 Hz


def joint_states(n=30, velocity=False, stamps=None, nan_at=None):
    """A demonstration on joints a, b (and c, which is not imported)."""
    out = []
    for k in range(n):
        t = stamps[k] if stamps else T0 + k * STEP
        pos = [0.1 + 0.01 * k * k / n, -0.3 * math.sin(0.1 * k), 7.0]
        if nan_at == k:
            pos[1] = float("nan")
        out.append(
            (
                "/joint_states",
                JOINT_STATE,
                T0 + k * STEP + 500_000,  # logged in order, whatever the stamps say
                {
                    "header": {"stamp": {"sec": t // 10**9, "nanosec": t % 10**9}, "frame_id": ""},
                    "name": ["c", "a", "b"],
                    "position": [pos[2], pos[0], pos[1]],
                    "velocity": [0.0, 0.02 * k, -0.1 * k] if velocity else [],
                    "effort": [],
                },
            )
        )
    return out


def targets(points):
    return [
        ("/target", POINT_STAMPED, T0 + i * 100 * STEP // 10, {"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": "world"}, "point": dict(zip("xyz", p))})
        for i, p in enumerate(points)
    ]


def write_rosbags(path, store, records):
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {}
        for topic, ty, t, msg in sorted(records, key=lambda r: r[2]):
            if topic not in conns:
                conns[topic] = w.add_connection(topic, ty, typestore=store)
            w.write(conns[topic], t, bytes(store.serialize_cdr(to_ros(store, ty, msg), ty)))


def write_mcap_ros2(path, store, records):
    with open(path, "wb") as f:
        w = McapRos2Writer(f)
        schemas = {}
        for i, (topic, ty, t, msg) in enumerate(sorted(records, key=lambda r: r[2])):
            if ty not in schemas:
                schemas[ty] = w.register_msgdef(ty, store.generate_msgdef(ty, ros_version=2)[0])
            w.write_message(topic, schemas[ty], msg, log_time=t, publish_time=t, sequence=i)
        w.finish()


def csv_of(path, records, joints, query, first=0, last=None):
    """The CSV file of the same samples: times from the first sample, decimal."""
    rows = [r for r in records if r[0] == "/joint_states"][first:last]
    t0 = rows[0][3]["header"]["stamp"]
    t0 = t0["sec"] * 10**9 + t0["nanosec"]
    lines = [f"# query = {' '.join(repr(q) for q in query)}", "t," + ",".join(joints)]
    for _, _, _, m in rows:
        s = m["header"]["stamp"]
        t = s["sec"] * 10**9 + s["nanosec"] - t0
        by = dict(zip(m["name"], m["position"]))
        lines.append(",".join([f"{t // 10**9}.{t % 10**9:09d}"] + [repr(by[j]) for j in joints]))
    path.write_text("\n".join(lines) + "\n")


def dry_run(dmplab, *args):
    r = subprocess.run([str(dmplab), "import", "--dry-run", "--task", "t", *map(str, args)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)["demonstrations"]


@pytest.fixture(params=["rosbags", "mcap-ros2-support"])
def writer(request):
    return {"rosbags": lambda p, s, r: write_rosbags(p, s, r), "mcap-ros2-support": lambda p, s, r: write_mcap_ros2(p.with_suffix(".mcap"), s, r)}[request.param], request.param


def bag_path(tmp_path, name, kind):
    return tmp_path / (name if kind == "rosbags" else f"{name}.mcap")


def test_a_bag_imports_equal_to_the_csv_of_its_samples(dmplab, jazzy, tmp_path, writer):
    write, kind = writer
    records = joint_states() + targets([(0.0, 0.0, 0.0), (0.4, -0.2, 0.9)])
    write(tmp_path / "demo", jazzy, records)
    (tmp_path / "csv").mkdir()
    csv_of(tmp_path / "csv" / "demo.csv", records, ["a", "b"], [0.4, -0.2, 0.9])
    got = dry_run(dmplab, bag_path(tmp_path, "demo", kind), "--joints", "a,b", "--query-topic", "/target")
    want = dry_run(dmplab, tmp_path / "csv" / "demo.csv")
    assert got == want
    assert "velocities" not in got[0], "no velocities in the bag: derived by the library, as for CSV"


def test_windows_give_one_demonstration_each_and_velocities_come_from_the_bag(dmplab, jazzy, tmp_path, writer):
    write, kind = writer
    records = joint_states(velocity=True)
    write(tmp_path / "demo", jazzy, records)
    got = dry_run(
        dmplab, bag_path(tmp_path, "demo", kind), "--joints", "a,b", "--query", "1,2",
        "--start", "0", "--end", "0.095", "--start", "0.1", "--end", "0.2",
    )
    assert [d["id"] for d in got] == ["demo-0", "demo-1"]
    (tmp_path / "csv").mkdir()
    for d, (first, last) in zip(got, [(0, 10), (10, 21)]):
        csv_of(tmp_path / "csv" / "demo.csv", records, ["a", "b"], [1.0, 2.0], first, last)
        [want] = dry_run(dmplab, tmp_path / "csv" / "demo.csv")
        assert {k: v for k, v in d.items() if k not in ("id", "velocities")} == {k: v for k, v in want.items() if k != "id"}
        rows = [r[3] for r in records[first:last]]
        assert d["velocities"] == [v for m in rows for v in (m["velocity"][1], m["velocity"][2])]


def test_jittered_stamps_are_resampled_onto_a_uniform_grid(dmplab, jazzy, tmp_path):
    jitter = [0, 1_500_000, -800_000, 300_000, 2_000_000, -1_200_000, 0, 900_000, -400_000, 0]
    stamps = [T0 + k * STEP + j for k, j in enumerate(jitter)]
    records = joint_states(n=10, stamps=stamps)
    write_rosbags(tmp_path / "demo", jazzy, records)
    [d] = dry_run(dmplab, tmp_path / "demo", "--joints", "a", "--query", "0")
    times = [(s - stamps[0]) / 1e9 for s in stamps]
    a = [m[3]["position"][1] for m in records]
    steps = [t1 - t0 for t0, t1 in zip(times, times[1:])]
    h = sorted(steps)[len(steps) // 2]
    assert all(abs(dt - h) < 1e-12 for dt in (t1 - t0 for t0, t1 in zip(d["times"], d["times"][1:])))
    for t, q in zip(d["times"], d["positions"]):
        j = max(i for i in range(len(times) - 1) if times[i] <= t + 1e-15)
        j = min(j, len(times) - 2)
        expect = a[j] + (t - times[j]) / (times[j + 1] - times[j]) * (a[j + 1] - a[j])
        assert q == pytest.approx(expect, abs=1e-12)


BAD = {
    "missing topic": (lambda: joint_states(), ["--topic", "/nope", "--query", "0"], ["no topic /nope", "/joint_states"]),
    "wrong type": (lambda: joint_states() + targets([(0, 0, 0)]), ["--topic", "/target", "--query", "0"], ["topic /target carries geometry_msgs/msg/PointStamped, expected sensor_msgs/msg/JointState"]),
    "joints missing": (lambda: joint_states(), ["--joints", "a,zz", "--query", "0"], ["topic /joint_states, message 0", "lacks joints zz"]),
    "stamps backwards": (
        lambda: joint_states(n=5, stamps=[T0, T0 + STEP, T0 + 3 * STEP, T0 + 2 * STEP, T0 + 4 * STEP]),
        ["--query", "0"],
        ["topic /joint_states, message 3", "is not after the previous one"],
    ),
    "NaN": (lambda: joint_states(nan_at=7), ["--query", "0"], ["topic /joint_states, message 7", "joint b position is NaN"]),
}


@pytest.fixture(scope="module")
def library(dmplab, tmp_path_factory):
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    endpoint = f"tcp/127.0.0.1:{port}"
    proc = subprocess.Popen(
        [str(dmplab), "library", "--data", str(tmp_path_factory.mktemp("library")), "-l", endpoint, "--no-multicast-scouting"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )
    time.sleep(1.0)
    yield endpoint
    proc.send_signal(2)
    proc.wait(timeout=20)


def tasks(dmplab, endpoint):
    r = subprocess.run([str(dmplab), "tasks", "--json", "-e", endpoint, "--no-multicast-scouting"], capture_output=True, text=True, check=True)
    return [t["task"] for t in json.loads(r.stdout).get("tasks", [])]


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_bags_give_a_typed_error_and_store_nothing(dmplab, jazzy, tmp_path, library, case):
    make, args, messages = BAD[case]
    write_rosbags(tmp_path / "bad", jazzy, make())
    good = tmp_path / "good.csv"
    csv_of(good, joint_states(), ["a", "b"], [0.0])
    task = "bad-" + case.replace(" ", "-").lower()
    r = subprocess.run(
        [str(dmplab), "import", "--task", task, str(good), str(tmp_path / "bad"), *args, "-e", library, "--no-multicast-scouting"],
        capture_output=True, text=True,
    )
    assert r.returncode != 0
    assert str(tmp_path / "bad") in r.stderr, r.stderr
    for m in messages:
        assert m in r.stderr, r.stderr
    assert "nothing was imported" in r.stderr
    assert task not in tasks(dmplab, library)


def test_a_good_bag_is_stored(dmplab, jazzy, tmp_path, library):
    """The same command with a good bag stores it (so the refusals above are the bags')."""
    write_rosbags(tmp_path / "good", jazzy, joint_states())
    r = subprocess.run(
        [str(dmplab), "import", "--task", "bag-good", str(tmp_path / "good"), "--joints", "a,b", "--query", "0.5", "-e", library, "--no-multicast-scouting"],
        capture_output=True, text=True,
    )
    assert r.returncode == 0, r.stderr
    assert "bag-good" in tasks(dmplab, library)


def test_sqlite3_bags_need_the_db3_feature(dmplab, jazzy, tmp_path):
    with Writer(tmp_path / "db3bag", version=9, storage_plugin=StoragePlugin.SQLITE3) as w:
        c = w.add_connection("/joint_states", JOINT_STATE, typestore=jazzy)
        for _, ty, t, m in joint_states(n=3):
            w.write(c, t, bytes(jazzy.serialize_cdr(to_ros(jazzy, ty, m), ty)))
    r = subprocess.run([str(dmplab), "import", "--dry-run", "--task", "t", str(tmp_path / "db3bag"), "--query", "0"], capture_output=True, text=True)
    if r.returncode == 0:
        assert len(json.loads(r.stdout)["demonstrations"]) == 1
    else:
        assert "enable feature `db3`" in r.stderr, r.stderr
