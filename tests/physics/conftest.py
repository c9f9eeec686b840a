"""The lab of the physics tests: a library seeded with the catalogue's robot tasks and a
generalizer (`dmplab library`, `dmplab generalizer`, `dmplab seed`), the three MuJoCo worlds in
lockstep (`python -m dmplab_sim.cli run --lockstep`, models from `dmplab robots mjcf`), and the
three agents on the ros2 backend against them (`dmplab agent --backend ros2 --ros-lockstep
--ros-clock-topic clock`), all real processes on loopback endpoints. A client session sends
execute requests, collects reports and listens to the worlds' own topics."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import zenoh

from dmplab_sim.node import Node, session_config
from dmplab_sim.server import EMPTY, ODOMETRY, POINT_STAMPED, POSE_STAMPED
from physics_common import CYMBAL_HEIGHT, dmplab_bin, free_port, wait_for

REPO = Path(__file__).resolve().parents[2]
ROBOTS = ("arm", "hoap", "humanoid")


class Lab:
    def __init__(self, tmp: Path) -> None:
        self.bin = str(dmplab_bin())
        self.tmp = tmp
        self.procs: list[subprocess.Popen] = []
        self.lib = f"tcp/127.0.0.1:{free_port()}"
        self.sim = f"tcp/127.0.0.1:{free_port()}"
        quiet = dict(stdout=subprocess.DEVNULL, stderr=open(tmp / "services.log", "a"))
        self._start([self.bin, "library", "--data", str(tmp / "data"), "-l", self.lib,
                     "--no-multicast-scouting"], **quiet)
        self._start([self.bin, "generalizer", "-e", self.lib, "--no-multicast-scouting"], **quiet)
        self.session = zenoh.open(session_config("peer", [self.lib, self.sim], [], True))
        wait_for(lambda: self._alive("generalizer"), 60, "the generalizer")
        subprocess.run([self.bin, "seed", "-e", self.lib, "--no-multicast-scouting"], check=True,
                       capture_output=True, timeout=300)
        mjcf = tmp / "mjcf"
        mjcf.mkdir()
        for robot in ROBOTS:
            cmd = [self.bin, "robots", "mjcf", "--robot", robot, "-o", str(mjcf / f"{robot}.xml"),
                   "--joint-map", str(mjcf / f"{robot}.joints")]
            if robot == "humanoid":
                cmd += ["--cymbal-height", repr(CYMBAL_HEIGHT)]
            subprocess.run(cmd, check=True, capture_output=True)
        self._start([sys.executable, "-m", "dmplab_sim.cli", "run", "--lockstep", "--mjcf-dir", str(mjcf),
                     "-l", self.sim, "--no-multicast-scouting"],
                    stdout=open(tmp / "sim.log", "w"), stderr=subprocess.STDOUT)
        self.reports: dict[str, dict] = {}
        self.lock = threading.Lock()
        self.world: dict[tuple[str, str], list] = {}
        self._subs = []
        for robot in ROBOTS:
            self._subs.append(self.session.declare_subscriber(
                f"dmplab/robots/{robot}/report", self._on_report))
            node = Node(self.session, f"/{robot}", "physics_test", node_id=50 + ROBOTS.index(robot))
            self.types = node.types
            for topic, interface in (("world/ball_release", ODOMETRY), ("world/ball_landing", POINT_STAMPED),
                                     ("world/object", POSE_STAMPED), ("world/strike", POINT_STAMPED)):
                self.world[(robot, topic)] = []
                node.subscribe(topic, interface, self._keep(robot, topic), lambda e: None)
            setattr(self, f"node_{robot}", node)
        self.pubs = {r: {
            "reset": getattr(self, f"node_{r}").publisher("world/reset", EMPTY),
            "move": getattr(self, f"node_{r}").publisher("world/move_object", POINT_STAMPED),
        } for r in ROBOTS}
        for robot in ROBOTS:
            self._start([self.bin, "agent", "--robot", robot, "--backend", "ros2", "--ros-lockstep",
                         "--ros-clock-topic", "clock", "--ros-namespace", f"/{robot}",
                         "--joint-map", str(mjcf / f"{robot}.joints"), "--ros-state-timeout", "30",
                         "-e", self.lib, "-e", self.sim, "--no-multicast-scouting"],
                        stdout=subprocess.DEVNULL, stderr=open(tmp / f"agent-{robot}.log", "w"))
        for robot in ROBOTS:
            wait_for(lambda: self._alive(f"agent/{robot}"), 120, f"the {robot} agent")

    def _start(self, cmd, **kw) -> None:
        self.procs.append(subprocess.Popen(cmd, **kw))

    def _alive(self, what: str) -> bool:
        return any(True for _ in self.session.liveliness().get(f"dmplab/alive/{what}/**" if "/" not in what
                                                                else f"dmplab/alive/{what}", timeout=1.0))

    def _on_report(self, sample) -> None:
        r = json.loads(sample.payload.to_bytes())
        with self.lock:
            self.reports[r.get("requestId", "")] = r

    def _keep(self, robot, topic):
        def on(msg):
            with self.lock:
                self.world[(robot, topic)].append(msg)
        return on

    def messages(self, robot: str, topic: str) -> list:
        with self.lock:
            return list(self.world[(robot, topic)])

    def execute(self, robot: str, task: str, query, request_id: str, timeout: float = 120.0) -> dict:
        body = {"task": task, "query": list(query), "requestId": request_id}
        self.session.put(f"dmplab/robots/{robot}/execute/{task}", json.dumps(body),
                         encoding=zenoh.Encoding.APPLICATION_JSON)
        return self.report(request_id, timeout)

    def report(self, request_id: str, timeout: float = 120.0) -> dict:
        def got():
            with self.lock:
                return self.reports.get(request_id)
        return wait_for(got, timeout, f"the report of {request_id}")

    def examples(self, task: str, robot: str) -> list[tuple[list[float], list[float]]]:
        """(query, where the demonstration's hand ended) of the task's stored demonstrations
        (`dmplab/library/<task>/examples`; the end by `dmplab robots fk` of its last sample)."""
        from dmplab_client import messages, wire  # the repo's Python client, for protobuf

        for reply in self.session.get(f"dmplab/library/{task}/examples", timeout=30.0):
            r = wire.from_protobuf(messages.TaskSnapshotReply, reply.ok.payload.to_bytes())
            demos = r.snapshot.demonstrations
            dofs = len(r.snapshot.config.dof_names)
            last = [list(d.positions[-dofs:]) for d in demos]
            out = subprocess.run([self.bin, "robots", "fk", "--robot", robot],
                                 input="".join(json.dumps(q) + "\n" for q in last),
                                 capture_output=True, text=True, check=True).stdout
            ends = [json.loads(line)["position"] for line in out.splitlines() if line]
            return [(list(d.query), e) for d, e in zip(demos, ends)]
        raise AssertionError(f"no snapshot of {task}")

    def target(self, robot: str, query, truth) -> None:
        body = {"query": list(query), "truePosition": list(truth)}
        self.session.put(f"dmplab/robots/{robot}/target", json.dumps(body),
                         encoding=zenoh.Encoding.APPLICATION_JSON)

    def reset(self, robot: str) -> None:
        self.pubs[robot]["reset"].publish(self.types[EMPTY](structure_needs_at_least_one_member=0))
        time.sleep(0.3)  # the world re-publishes its (reset) state within 100 ms

    def move_object(self, robot: str, p, stamp: float) -> None:
        t = self.types
        ns = round(stamp * 1e9)
        self.pubs[robot]["move"].publish(t[POINT_STAMPED](
            header=t["std_msgs/msg/Header"](
                stamp=t["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9), frame_id="world"),
            point=t["geometry_msgs/msg/Point"](x=float(p[0]), y=float(p[1]), z=float(p[2]))))

    def close(self) -> None:
        for s in self._subs:
            s.undeclare()
        self.session.close()
        for p in reversed(self.procs):
            if p.poll() is None:
                p.send_signal(2)
        for p in reversed(self.procs):
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()


@pytest.fixture(scope="session")
def lab(tmp_path_factory):
    lab = Lab(tmp_path_factory.mktemp("physics"))
    yield lab
    lab.close()


@pytest.fixture(scope="session")
def figures():
    """Figures the tests measure, printed at the end (docs/physics.md quotes them)."""
    out: dict = {}
    yield out
    path = os.environ.get("DMPLAB_PHYSICS_FIGURES")
    text = json.dumps(out, indent=2, sort_keys=True)
    print("\nphysics figures:\n" + text)
    if path:
        Path(path).write_text(text + "\n")
