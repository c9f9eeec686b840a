"""A robot's execution seen from Python: a policy sent to the HOAP agent (``generalize(...,
robot="hoap")``, a get on dmplab/robots/hoap/execute/<task>), its ExecutionFeedback stream on dmplab/robots/hoap/feedback and its
ExecutionReport on dmplab/robots/hoap/report.

This needs the robot agents inside `dmplab up` (agents ``arm``, ``hoap``, ``humanoid``, each
publishing feedback at about 50 Hz while executing and one report per request) and a seeded
HOAP reaching task; without them the test fails.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from dmplab_client import ExecutionStatus, new_request_id
from test_generalizer import middle_query

ROBOT = "hoap"


def hoap_reach_task(client) -> str:
    names = [t.task for t in client.tasks()]
    for name in names:
        low = name.lower()
        if low.startswith("hoap") and "reach" in low:
            return name
    pytest.fail(
        f"no HOAP reaching task is seeded (tasks: {names}): `dmplab up` must seed one"
    )


def test_feedback_stream_of_a_robot(client):
    task = hoap_reach_task(client)
    snap = client.snapshot(task)
    query = middle_query(snap)
    rid = new_request_id("py-fb")
    feedback, reports = [], []
    with client.subscribe_feedback(ROBOT) as fb_sub, client.subscribe_reports(ROBOT) as rep_sub:
        policy = client.generalize(task, query, robot=ROBOT, request_id=rid)
        assert policy.robot == ROBOT, "the execute key's robot is the policy's"
        deadline = time.monotonic() + 3.0 * policy.tau + 20.0
        report = None
        while report is None and time.monotonic() < deadline:
            r = rep_sub.recv(timeout=0.2)
            if r is not None:
                reports.append(r)
                if r.request_id == rid:
                    report = r
        feedback = [f for f in fb_sub.drain() if f.request_id == rid]
    assert report is not None, f"no ExecutionReport for {rid} from {ROBOT} (reports seen: {reports})"
    assert report.status == ExecutionStatus.COMPLETED.value, report
    assert report.robot == ROBOT
    assert len(feedback) >= 5, f"only {len(feedback)} feedback messages for {rid}"
    times = np.array([f.time for f in feedback])
    assert np.all(np.diff(times) > 0), f"feedback times not increasing: {times}"
    assert all(f.robot == ROBOT and f.joint_positions for f in feedback)
    assert len(feedback[-1].joint_positions) >= policy.dofs
    assert np.isfinite(report.duration) and report.duration > 0
