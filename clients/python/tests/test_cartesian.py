"""Cartesian (pose) policies in Python: the quaternion maps, and a policy of the seeded
``arm-grasp`` task received over Zenoh, integrated with NumPy
(:class:`dmplab_client.cartesian.CartesianDmp`) against the Rust rollout of the same policy
(`dmplab rollout`: the core's Cartesian stepper, which the arm's agent integrates with)."""

from __future__ import annotations

import subprocess

import numpy as np
import pytest

from dmplab_client import wire
from dmplab_client.cartesian import (
    angle_between,
    from_rotation_vector,
    qexp,
    qlog,
    qmul,
    rotation_vector,
)

DT = 0.002  # the arm's servo period
TASK = "arm-grasp"
#: Between four grasps of the 5 x 5 table grid (x 0.45..0.75 m, y -0.3..0.3 m).
QUERY = [0.5625, -0.225]


def test_log_exp_round_trip_and_rotation_vectors():
    rng = np.random.default_rng(7)
    for angle in [0.0, 1e-9, 1e-3, 0.5, 2.0, np.pi - 1e-6]:
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        q = from_rotation_vector(angle * axis)
        assert abs(np.linalg.norm(q) - 1.0) < 1e-15
        assert np.max(np.abs(qexp(qlog(q)) - q)) < 1e-15
        assert np.max(np.abs(rotation_vector(q) - angle * axis)) < 1e-9
        assert abs(angle_between(q, -q)) < 1e-7
        p = from_rotation_vector(0.3 * axis)
        assert abs(angle_between(q, qmul(p, q)) - 0.3) < 1e-12


def rust_cartesian_rollout(exe, policy, steps: int, integrator: str) -> np.ndarray:
    """`dmplab rollout` of a Cartesian policy: rows `t phase x y z vx vy vz qw qx qy qz wx wy wz`."""
    args = [str(exe), "rollout", "--dt", repr(DT), "--steps", str(steps), "--integrator", integrator]
    out = subprocess.run(args, input=wire.to_json(policy), capture_output=True, check=True, timeout=120).stdout
    return np.array([[float(v) for v in line.split()] for line in out.decode().splitlines() if line.strip()])


@pytest.fixture(scope="module")
def policy(lab):
    c = lab.client()
    try:
        assert TASK in lab.seeded, lab.seeded
        p = c.generalize(TASK, QUERY)
        assert p.kind == "MOVEMENT_KIND_CARTESIAN"
        return p
    finally:
        c.close()


@pytest.mark.parametrize("integrator", ["abm4", "rk4", "euler"])
def test_cartesian_rollout_matches_rust(policy, rollout_bin, integrator):
    steps = int(round(1.2 * policy.tau / DT))
    ours = policy.to_dmp().rollout(DT, steps=steps, integrator=integrator)
    rust = rust_cartesian_rollout(rollout_bin, policy, steps, integrator)
    assert rust.shape == (steps + 1, 15)
    diffs = {
        "phase": np.abs(ours.phases - rust[:, 1]).max(),
        "position (m)": np.abs(ours.positions - rust[:, 2:5]).max(),
        "velocity (m/s)": np.abs(ours.velocities - rust[:, 5:8]).max(),
        "orientation (rad)": max(angle_between(a, b) for a, b in zip(ours.orientations, rust[:, 8:12])),
        "angular velocity (rad/s)": np.abs(ours.angular_velocities - rust[:, 12:15]).max(),
    }
    print(f"{integrator}: max |python - rust| {diffs}")
    assert diffs["phase"] < 1e-12
    assert diffs["position (m)"] < 1e-10
    assert diffs["velocity (m/s)"] < 1e-9
    assert diffs["orientation (rad)"] < 1e-10
    assert diffs["angular velocity (rad/s)"] < 1e-9
    # Unit norm along the whole rollout, and the goal pose reached.
    assert np.abs(np.linalg.norm(ours.orientations, axis=1) - 1.0).max() < 1e-12
    assert np.linalg.norm(ours.positions[-1] - np.array(policy.goal)) < 2e-3
    assert angle_between(ours.orientations[-1], np.array(policy.goal_orientation)) < np.radians(0.5)


def test_bad_cartesian_policies_are_refused(policy):
    from dmplab_client.cartesian import from_cartesian_policy

    bad = wire.from_json(type(policy), wire.to_json(policy))
    bad.goal_orientation = [0.5, 0.5, 0.0, 0.0]
    with pytest.raises(ValueError, match="not a unit quaternion"):
        from_cartesian_policy(bad)
    bad.goal_orientation = policy.goal_orientation
    bad.orientation_weights = bad.orientation_weights[:-1]
    with pytest.raises(ValueError):
        from_cartesian_policy(bad)
