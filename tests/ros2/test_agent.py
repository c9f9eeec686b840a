"""The real `dmplab agent --backend ros2` against the fake ros2_control robot (rosbags +
eclipse-zenoh): every command the agent sends is decoded with rosbags and checked against the
offline rollout of `dmplab rollout`, with its key, attachment and the agent's liveliness tokens.

The policy is written here by hand (a discrete DMP on two of the PA-10's joints, S2 and E1,
with a one-point GPR goal model so a target update moves its goal), so the test needs no
library or generalizer: the agent validates and executes it as it would any policy."""

from __future__ import annotations

import json
import math
import subprocess
import time
from pathlib import Path

import pytest
import zenoh

from dmplab_sim import rmw_zenoh_wire as wire
from fake_robot import FLOAT64_MULTI_ARRAY, JOINT_STATE, JOINT_TRAJECTORY, FakeRobot, session_config
from test_node import wait_for

NAMESPACE = "/pa10"
NODE = "dmplab_agent"
MODEL = ["S1", "S2", "S3", "E1", "E2", "W1", "W2"]
CONTROLLER = [f"pa10_{j.lower()}" for j in MODEL] + ["gripper"]
INITIAL = [0.0, 0.2, 0.0, 0.6, 0.0, 0.3, 0.0, 0.25]
DT = 0.002  # the arm's servo period
TAU = 1.6  # slow enough for the PA-10's acceleration limits (S2: 18.7 rad/s^2, models.rs)
DOFS = ["S2", "E1"]
DRIVEN = [MODEL.index(d) for d in DOFS]


def goal_of(q: float) -> list[float]:
    """The goal model below: g_d(q) = mean_d + w_d exp(-q^2 / 2) (one training query at 0,
    unit signal and length scale), eq (17) with one example."""
    k = math.exp(-0.5 * q * q)
    return [0.5 + 0.2 * k, 0.9 - 0.3 * k]


def policy(request_id: str, query: float = 0.0) -> dict:
    n = 10
    centers = [math.exp(-2.0 * i / (n - 1)) for i in range(n)]
    widths = [1.0 / max((centers[i] - centers[min(i + 1, n - 1)]) ** 2, 1e-3) for i in range(n)]
    weights = [3.0 * math.sin(i) for i in range(n)] + [-2.0 * math.cos(i) for i in range(n)]
    return {
        "requestId": request_id,
        "query": [query],
        "kind": "MOVEMENT_KIND_DISCRETE",
        "gains": {"alphaZ": 12.0, "betaZ": 3.0, "alphaX": 2.0},
        "centers": centers,
        "widths": widths,
        "dofNames": DOFS,
        "weights": weights,
        "goal": goal_of(query),
        "tau": TAU,
        "y0": [INITIAL[i] for i in DRIVEN],
        "goalModel": {
            "queryDim": 1,
            "trainingQueries": [0.0],
            "goals": [
                {"logSignalSd": 0.0, "logLengthScales": [0.0], "logNoiseSd": -5.0, "weights": [0.2], "outputMean": 0.5},
                {"logSignalSd": 0.0, "logLengthScales": [0.0], "logNoiseSd": -5.0, "weights": [-0.3], "outputMean": 0.9},
            ],
        },
    }


def offline_rollout(dmplab: Path, tmp: Path, p: dict) -> list[list[float]]:
    """`dmplab rollout` of the policy at the servo period, as many steps as the agent runs
    (ceil(tau / dt - 0.5)); row k is the command of servo tick k (row 0 the start, y0)."""
    f = tmp / f"{p['requestId']}.json"
    f.write_text(json.dumps(p))
    steps = math.ceil(TAU / DT - 0.5)
    out = subprocess.run(
        [str(dmplab), "rollout", str(f), "--dt", str(DT), "--steps", str(steps), "--json"],
        check=True, capture_output=True, text=True,
    ).stdout
    return json.loads(out)["positions"]


class Agent:
    """`dmplab agent --robot arm --backend ros2` connected to the robot's endpoint."""

    def __init__(self, dmplab: Path, tmp: Path, session: list[str], mode: str, *extra: str, max_age: str = "0.5"):
        """`max_age`: states may be 0.5 s old, not the 50 ms default, so a Python robot that
        stalls on a loaded CI machine does not abort the functional tests; the stale-state test
        runs with 50 ms."""
        joint_map = tmp / "joints.map"
        joint_map.write_text(
            "# forward_position_controller joints\n"
            + "".join(f"{r} = {m}\n" for r, m in zip(CONTROLLER, MODEL))
            + "gripper   # held\n"
        )
        self.proc = subprocess.Popen(
            [
                str(dmplab), "agent", "--robot", "arm", "--backend", "ros2",
                "--ros-domain", "0", "--ros-namespace", NAMESPACE, "--ros-mode", mode,
                "--joint-map", str(joint_map),
                # The fake robot tracks exactly: report the state equal to the last command.
                "--ros-settle-tolerance", "1e-12", "--ros-settle-timeout", "2",
                "--ros-max-state-age", max_age,
                *session, "--no-multicast-scouting", *extra,
            ],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )

    def stop(self) -> str:
        if self.proc.poll() is None:
            self.proc.send_signal(2)  # Ctrl-C
            try:
                self.proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
        return self.proc.stderr.read()


def run(dmplab, tmp_path, free_port, mode, *extra, initial=INITIAL, joints=CONTROLLER, streaming=True, max_age="0.5"):
    robot_endpoint = f"tcp/127.0.0.1:{free_port}"
    robot = FakeRobot(robot_endpoint, namespace=NAMESPACE, joints=tuple(joints), initial=initial, follow=True)
    if streaming:
        robot.start_following(0.002)
    agent = Agent(dmplab, tmp_path, ["-e", robot_endpoint, "-l", f"tcp/127.0.0.1:{_port()}"], mode, *extra, max_age=max_age)
    return robot, agent


def _port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Dmplab:
    """A client session on the robot's router endpoint: sends policies and target updates to
    the agent's dmplab keys and collects its reports."""

    def __init__(self, robot: FakeRobot, endpoint: str):
        self.session = zenoh.open(session_config(connect=endpoint))
        self.reports: dict[str, dict] = {}
        self._sub = self.session.declare_subscriber("dmplab/robots/arm/report", self._on_report)

    def _on_report(self, sample: zenoh.Sample) -> None:
        r = json.loads(sample.payload.to_bytes())
        self.reports[r.get("requestId", "")] = r

    def send(self, p: dict) -> None:
        self.session.put("dmplab/robots/arm/trajectory", json.dumps(p), encoding=zenoh.Encoding.APPLICATION_JSON)

    def target(self, q: float) -> None:
        self.session.put("dmplab/robots/arm/target", json.dumps({"query": [q]}), encoding=zenoh.Encoding.APPLICATION_JSON)

    def report(self, request_id: str, limit_s: float = 30.0) -> dict:
        wait_for(lambda: request_id in self.reports, f"the report of {request_id}", limit_s)
        return self.reports[request_id]

    def close(self) -> None:
        self.session.close()


def agent_tokens(robot: FakeRobot) -> dict[str, str]:
    """The agent's tokens in the robot's graph, by kind and topic."""
    out = {}
    for key in robot.tokens_alive():
        t = wire.parse_token(key)
        if t.node_name == NODE:
            out[t.kind if t.kind == "NN" else f"{t.kind} {t.topic}"] = key
    return out


def wait_ready(robot: FakeRobot, agent: Agent, wanted: list[str]) -> dict[str, str]:
    def ready():
        if agent.proc.poll() is not None:
            raise AssertionError(f"dmplab agent exited: {agent.proc.stderr.read()}")
        return all(w in agent_tokens(robot) for w in wanted)

    wait_for(ready, "the agent's node and endpoint tokens", 60)
    return agent_tokens(robot)


def check_tokens(robot: FakeRobot, tokens: dict[str, str], jazzy) -> str:
    """The agent's tokens have rmw_zenoh's shape; returns the agent's zid."""
    node = wire.parse_token(tokens["NN"])
    assert tokens["NN"] == wire.node_token(0, node.zid, node.node_id, NAMESPACE, NODE)
    for name, key in tokens.items():
        if name == "NN":
            continue
        t = wire.parse_token(key)
        interface = {
            "joint_states": JOINT_STATE,
            "commands": FLOAT64_MULTI_ARRAY,
            "commanded": JOINT_STATE,
            # What the world measures (docs/physics.md).
            "ball_release": "nav_msgs/msg/Odometry",
            "ball_landing": "geometry_msgs/msg/PointStamped",
            "strike": "geometry_msgs/msg/PointStamped",
            "object": "geometry_msgs/msg/PoseStamped",
        }.get(t.topic.rsplit("/", 1)[-1], JOINT_TRAJECTORY)
        # One-shot messages (trajectories, the gripper's release) are keep-all, so rmw_zenoh
        # blocks rather than drops them; streams and subscriptions keep the last 10.
        once = t.kind == "MP" and (interface == JOINT_TRAJECTORY or "gripper" in t.topic)
        qos = wire.qos_chunk(history=wire.KEEP_ALL if once else wire.KEEP_LAST, depth=10)
        assert key == wire.endpoint_token(
            0, node.zid, node.node_id, t.entity_id, t.kind, NAMESPACE, NODE, t.topic,
            interface, jazzy.hash_rihs01(interface), qos,
        ), key
    return node.zid


def check_attachments(received, token: str) -> None:
    """Sequence numbers 1, 2, 3, ... and one GID, the publisher token's."""
    atts = [wire.decode_attachment(r.attachment) for r in received]
    assert [a[0] for a in atts] == list(range(1, len(atts) + 1))
    assert {a[2] for a in atts} == {wire.gid_of(token)}


@pytest.fixture(scope="module")
def dmplab() -> Path:
    import os

    override = os.environ.get("DMPLAB_BIN")
    if override:
        return Path(override)
    from conftest import REPO

    out = subprocess.run(
        ["cargo", "build", "--quiet", "--bin", "dmplab", "--message-format=json"],
        cwd=REPO, check=True, capture_output=True, text=True,
    ).stdout
    for line in out.splitlines():
        msg = json.loads(line)
        if msg.get("reason") == "compiler-artifact" and msg["target"]["name"] == "dmplab" and msg.get("executable"):
            return Path(msg["executable"])
    raise RuntimeError("cargo built no dmplab executable")


def test_stream_mode_executes_the_offline_rollout(dmplab, tmp_path, free_port, jazzy):
    robot, agent = run(dmplab, tmp_path, free_port, "stream")
    client = None
    try:
        tokens = wait_ready(robot, agent, ["NN", "MP /pa10/forward_position_controller/commands"])
        check_tokens(robot, tokens, jazzy)
        client = Dmplab(robot, f"tcp/127.0.0.1:{free_port}")
        time.sleep(0.5)  # the client's subscriptions reach the agent
        p = policy("py-stream")
        client.send(p)
        report = client.report("py-stream")
        assert report["status"] == "EXECUTION_STATUS_COMPLETED", report.get("message")
    finally:
        if client:
            client.close()
        stderr = agent.stop()
        robot.close()

    rollout = offline_rollout(dmplab, tmp_path, p)
    final = report["finalJoints"]
    for d, j in enumerate(DRIVEN):
        assert abs(final[j] - rollout[-1][d]) <= 1e-9, (j, final[j], rollout[-1][d])
    for j in range(7):
        if j not in DRIVEN:
            assert final[j] == INITIAL[j], "joints the policy lacks are held"

    cmds = robot.commands.received
    assert cmds and all(r.error is None for r in cmds), stderr
    assert {r.key for r in cmds} == {robot.commands.key}
    check_attachments(cmds, tokens["MP /pa10/forward_position_controller/commands"])
    # Each command is the rollout's command of a later tick than the one before (the newest
    # set-point wins if publishing falls behind), and the last one is the final.
    k = 0
    for r in cmds:
        data = list(r.message.data)
        assert len(data) == len(CONTROLLER)
        assert data[-1] == INITIAL[-1], "the gripper is held"
        got = [data[j] for j in DRIVEN]
        ks = [i for i in range(k + 1, len(rollout)) if max(abs(a - b) for a, b in zip(got, rollout[i])) <= 1e-12]
        assert ks, f"command {got} is no rollout tick after {k}"
        k = ks[0]
    assert k == len(rollout) - 1
    # A viewer saw the plan and the set-points.
    planned = [r.message for r in robot.planned.received]
    assert len(planned) == 1 and len(planned[0].points) == len(rollout) - 1
    last = planned[0].points[-1].positions
    assert [last[j] for j in DRIVEN] == pytest.approx(rollout[-1], abs=1e-12)
    assert len(robot.commanded.received) >= 1
    assert all(list(r.message.name) == CONTROLLER for r in robot.commanded.received)


def test_trajectory_mode_sends_the_rollout_and_replaces_it_when_the_goal_moves(dmplab, tmp_path, free_port, jazzy):
    robot, agent = run(dmplab, tmp_path, free_port, "trajectory")
    client = None
    try:
        tokens = wait_ready(robot, agent, ["NN", "MP /pa10/joint_trajectory_controller/joint_trajectory"])
        check_tokens(robot, tokens, jazzy)
        client = Dmplab(robot, f"tcp/127.0.0.1:{free_port}")
        time.sleep(0.5)
        p = policy("py-traj", query=0.0)
        client.send(p)
        wait_for(lambda: len(robot.trajectories.received) >= 1, "the first trajectory")
        time.sleep(0.2)
        client.target(2.0)  # the object moved: the goal follows through the goal model
        report = client.report("py-traj")
        assert report["status"] == "EXECUTION_STATUS_COMPLETED", report.get("message")
    finally:
        if client:
            client.close()
        agent.stop()
        robot.close()

    assert robot.commands.received == [], "trajectory mode sends no Float64MultiArray"
    trajs = robot.trajectories.received
    assert all(r.error is None for r in trajs)
    check_attachments(trajs, tokens["MP /pa10/joint_trajectory_controller/joint_trajectory"])
    assert len(trajs) >= 2, "the goal change sent no replacing trajectory"
    first, last = trajs[0].message, trajs[-1].message
    assert list(first.joint_names) == CONTROLLER
    # The first trajectory is the offline rollout, point k at (k + 1) dt.
    rollout = offline_rollout(dmplab, tmp_path, p)
    assert len(first.points) == len(rollout) - 1
    for k, point in enumerate(first.points):
        d = point.time_from_start
        assert d.sec * 10**9 + d.nanosec == round((k + 1) * DT * 1e9)
        assert [point.positions[j] for j in DRIVEN] == pytest.approx(rollout[k + 1], abs=1e-9)
        assert point.positions[-1] == INITIAL[-1]
    # The replacing one starts later and ends at the moved goal's end.
    stamp = lambda t: t.header.stamp.sec * 10**9 + t.header.stamp.nanosec
    assert stamp(last) > stamp(first)
    end = [last.points[-1].positions[j] for j in DRIVEN]
    assert max(abs(a - b) for a, b in zip(end, [first.points[-1].positions[j] for j in DRIVEN])) > 0.05
    assert [report["finalJoints"][j] for j in DRIVEN] == pytest.approx(end, abs=1e-9)
    # And the goal model moved the goal to g(2): the end is near it (the DMP converges).
    assert end == pytest.approx(goal_of(2.0), abs=0.05)


def test_a_stale_joint_state_aborts(dmplab, tmp_path, free_port, jazzy):
    robot, agent = run(dmplab, tmp_path, free_port, "stream", max_age="0.05")
    client = None
    try:
        wait_ready(robot, agent, ["NN", "MP /pa10/forward_position_controller/commands"])
        client = Dmplab(robot, f"tcp/127.0.0.1:{free_port}")
        time.sleep(0.5)
        client.send(policy("py-stale"))
        wait_for(lambda: len(robot.commands.received) >= 20, "the execution to start")
        robot.pause_states()
        report = client.report("py-stale")
        n = len(robot.commands.received)
        time.sleep(0.3)
        assert len(robot.commands.received) == n, "commands after the abort"
    finally:
        if client:
            client.close()
        agent.stop()
        robot.close()
    assert report["status"] == "EXECUTION_STATUS_ABORTED", report
    assert "joint state" in report["message"] and "bound 50.0 ms" in report["message"], report


def test_a_missing_joint_is_an_error_at_start(dmplab, tmp_path, free_port):
    joints = [j for j in CONTROLLER if j != "pa10_e1"]
    initial = [q for j, q in zip(CONTROLLER, INITIAL) if j != "pa10_e1"]
    robot, agent = run(dmplab, tmp_path, free_port, "stream", "--ros-state-timeout", "2", initial=initial, joints=joints)
    try:
        code = agent.proc.wait(timeout=60)
        stderr = agent.proc.stderr.read()
    finally:
        agent.stop()
        robot.close()
    assert code != 0
    assert "lack joints pa10_e1" in stderr, stderr
    assert robot.commands.received == []


def test_through_a_router_with_the_agent_as_its_client(dmplab, tmp_path, free_port, jazzy):
    """rmw_zenohd's topology: a Zenoh router (eclipse-zenoh in router mode stands in for
    rmw_zenohd), the robot's controller manager a peer that connects to it and listens on
    localhost, the agent and the dmplab client as clients of the router. The agent's stream
    reaches the robot through the router and the execution completes."""
    router_endpoint = f"tcp/127.0.0.1:{free_port}"
    conf = zenoh.Config()
    conf.insert_json5("mode", '"router"')
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("listen/endpoints", f'["{router_endpoint}"]')
    router = zenoh.open(conf)
    robot = FakeRobot(
        f"tcp/127.0.0.1:{_port()}", namespace=NAMESPACE, joints=tuple(CONTROLLER),
        initial=INITIAL, follow=True, connect=router_endpoint,
    )
    robot.start_following(0.002)
    agent = Agent(dmplab, tmp_path, ["-m", "client", "-e", router_endpoint], "stream")
    client = None
    try:
        wait_ready(robot, agent, ["NN", "MP /pa10/forward_position_controller/commands"])
        client = Dmplab(robot, router_endpoint)
        time.sleep(0.5)
        p = policy("py-router")
        client.send(p)
        report = client.report("py-router")
    finally:
        if client:
            client.close()
        agent.stop()
        robot.close()
        router.close()
    assert report["status"] == "EXECUTION_STATUS_COMPLETED", report.get("message")
    rollout = offline_rollout(dmplab, tmp_path, p)
    assert [report["finalJoints"][j] for j in DRIVEN] == pytest.approx(rollout[-1], abs=1e-9)
    assert robot.commands.received and all(r.error is None for r in robot.commands.received)
