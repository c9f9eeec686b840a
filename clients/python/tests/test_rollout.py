"""A DMP received from the generalizer, integrated in Python, against the Rust rollout of the
same policy (`dmplab rollout`: `dmp::rollout`, the core the robot agents integrate with)."""

from __future__ import annotations

import numpy as np
import pytest

import rust_rollout
from test_generalizer import discrete_task, middle_query

DT = 0.001


@pytest.fixture(scope="module")
def policies(lab):
    c = lab.client()
    try:
        task, snap = discrete_task(c)
        q = middle_query(snap)
        # Between two examples, so the policy is a blend, not one example's own DMP.
        others = snap.queries()
        q2 = others[np.argsort(np.linalg.norm(others - q, axis=1))[1]]
        discrete = c.generalize(task, (q + q2) / 2.0)
        periodic = None
        for t in c.tasks():
            if t.kind == "MOVEMENT_KIND_PERIODIC" and not t.task.startswith("py-"):
                periodic = c.generalize(t.task, middle_query(c.snapshot(t.task)))
                break
        return discrete, periodic
    finally:
        c.close()


@pytest.mark.parametrize("integrator", ["rk4", "abm4", "euler"])
def test_discrete_rollout_matches_rust(policies, rollout_bin, integrator):
    policy, _ = policies
    steps = int(round(1.5 * policy.tau / DT))
    ours = policy.rollout(dt=DT, steps=steps, integrator=integrator)
    rust = rust_rollout.rollout(rollout_bin, policy, dt=DT, steps=steps, integrator=integrator)
    assert ours.positions.shape == rust.positions.shape == (steps + 1, policy.dofs)
    assert np.array_equal(ours.times, rust.times)
    scale = max(1.0, float(np.abs(rust.positions).max()))
    diffs = {
        "phase": np.abs(ours.phases - rust.phases).max(),
        "position": np.abs(ours.positions - rust.positions).max() / scale,
        "velocity": np.abs(ours.velocities - rust.velocities).max() / scale,
        "acceleration": np.abs(ours.accelerations - rust.accelerations).max() / scale,
    }
    print(f"{integrator}: max |python - rust| {diffs}")
    assert diffs["phase"] < 1e-12
    assert diffs["position"] < 1e-10
    assert diffs["velocity"] < 1e-9
    assert diffs["acceleration"] < 1e-8


def test_discrete_rollout_reaches_the_generalized_goal(policies):
    policy, _ = policies
    # From the policy's y0, at rest: after tau the movement is at the goal up to the forcing
    # term's tail; long after, exactly at the attractor g.
    out = policy.rollout(dt=DT, duration=8.0 * policy.tau, integrator="rk4")
    assert np.allclose(out.positions[0], policy.y0)
    assert np.max(np.abs(out.positions[-1] - policy.goal)) < 1e-4
    assert np.max(np.abs(out.velocities[-1])) < 1e-3


def test_periodic_rollout_matches_rust(policies, rollout_bin):
    _, policy = policies
    if policy is None:
        pytest.skip("no periodic task is seeded")
    steps = int(round(2 * 2 * np.pi / policy.omega / DT))  # two periods
    start = np.asarray(policy.goal) + 0.05
    ours = policy.rollout(dt=DT, steps=steps, start=start, integrator="abm4")
    rust = rust_rollout.rollout(rollout_bin, policy, dt=DT, steps=steps, start=start, integrator="abm4")
    scale = max(1.0, float(np.abs(rust.positions).max()))
    dp = np.abs(ours.positions - rust.positions).max() / scale
    dv = np.abs(ours.velocities - rust.velocities).max() / scale
    print(f"periodic abm4: max |python - rust| position {dp:.2e}, velocity {dv:.2e}")
    assert dp < 1e-10
    assert dv < 1e-9
