"""Queries from Python: get and pub/sub, typed errors, timeouts (against the `dmplab up` of
conftest.py)."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
import zenoh

from dmplab_client import DmplabError, ErrorCode, GeneralizeReply, GeneralizeRequest, keys, wire


def discrete_task(client):
    """A seeded discrete task with its snapshot (``reaching`` while it is seeded)."""
    tasks = {t.task: t for t in client.tasks()}
    name = "reaching" if "reaching" in tasks else next(
        t.task for t in tasks.values() if t.kind == "MOVEMENT_KIND_DISCRETE" and not t.task.startswith("py-")
    )
    return name, client.snapshot(name)


def middle_query(snapshot):
    """The example query closest to the centroid of the task's example queries."""
    q = snapshot.queries()
    return q[np.argmin(np.linalg.norm(q - q.mean(axis=0), axis=1))]


def test_get_and_put_give_the_same_policy(client):
    task, snap = discrete_task(client)
    q = middle_query(snap) + 0.01
    by_get = client.generalize(task, q, request_id="py-get-1")
    assert by_get.task == task and by_get.request_id == "py-get-1"
    assert by_get.kind == "MOVEMENT_KIND_DISCRETE"
    assert by_get.provenance.library_version == snap.version
    assert len(by_get.weights) == by_get.dofs * by_get.n_basis
    by_put = client.request_policy(task, q, request_id="py-put-1")
    assert by_put.request_id == "py-put-1"
    assert by_put.weights == by_get.weights and by_put.goal == by_get.goal and by_put.tau == by_get.tau
    # The goal model reproduces the goal (eq 17).
    assert np.allclose(by_get.goal_model.goal(q), by_get.goal, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("form", ["get", "put"])
def test_typed_errors(client, form):
    task, snap = discrete_task(client)
    ask = client.generalize if form == "get" else client.request_policy
    dim = len(snap.demonstrations[0].query)

    with pytest.raises(DmplabError) as e:
        ask("no-such-task", [0.0] * dim)
    assert e.value.code == ErrorCode.UNKNOWN_TASK and e.value.field == "task"

    with pytest.raises(DmplabError) as e:
        ask(task, [0.1] * (dim + 1))
    assert e.value.code == ErrorCode.INVALID_ARGUMENT and e.value.field == "query"

    with pytest.raises(DmplabError) as e:
        ask(task, [math.nan] + [0.1] * (dim - 1))
    assert e.value.code == ErrorCode.INVALID_ARGUMENT and e.value.field == "query"
    assert "NaN" in e.value.message

    with pytest.raises(DmplabError) as e:
        ask(task, [1e3] * dim)
    assert e.value.code == ErrorCode.OUTSIDE_SUPPORT
    assert e.value.nearest_example and e.value.nearest_distance > 1.0


@pytest.mark.parametrize("form", ["get", "put"])
def test_a_plain_query_naming_a_robot_is_refused(client, form):
    """A request that commands a robot goes to the robot's execute key; a plain query whose
    payload names a robot gets INVALID_ARGUMENT naming that key (and no robot gets it)."""
    task, snap = discrete_task(client)
    rid = f"py-named-{form}"
    req = GeneralizeRequest(task=task, query=list(middle_query(snap)), request_id=rid, robot="hoap")
    if form == "get":
        reply = client.request(keys.generalizer_query(task), req, GeneralizeReply)
    else:
        with client.subscribe_policies(task, rid) as sub:
            client.session.put(keys.generalizer_query(task), wire.to_json(req),
                               encoding=zenoh.Encoding.APPLICATION_JSON)
            reply = sub.recv(timeout=10)
    assert reply is not None and reply.error is not None, reply
    assert reply.error.code == ErrorCode.INVALID_ARGUMENT.value and reply.error.field == "robot"
    assert keys.robot_execute("hoap", task) in reply.error.message


def test_an_execute_request_naming_another_robot_is_refused(client):
    task, snap = discrete_task(client)
    req = GeneralizeRequest(task=task, query=list(middle_query(snap)), request_id="py-other", robot="arm")
    reply = client.request(keys.robot_execute("hoap", task), req, GeneralizeReply)
    assert reply.error is not None and reply.error.code == ErrorCode.INVALID_ARGUMENT.value
    assert reply.error.field == "robot"


def test_malformed_payloads(client):
    task, _ = discrete_task(client)
    key = keys.generalizer_query(task)
    for payload in (b'{"query": [0.1,', b'{"quer": [0.1]}', b'{"query": "x"}'):
        reply = client.request(key, payload, GeneralizeReply)
        assert reply.error is not None and reply.error.code == ErrorCode.MALFORMED.value, payload
        assert reply.error.field == ""
    # Bad protobuf: the answer comes back in protobuf, which the client decodes as well.
    reply = client.request(key, b"\xff\xff\xff\xff", GeneralizeReply, encoding="application/protobuf")
    assert reply.error is not None and reply.error.code == ErrorCode.MALFORMED.value
    # A put with a payload that does not decode is answered on .../invalid-request-id.
    with client.subscribe_policies(task, "invalid-request-id") as sub:
        client.session.put(key, b"{not json", encoding=zenoh.Encoding.APPLICATION_JSON)
        r = sub.recv(timeout=10)
    assert r is not None and r.error.code == ErrorCode.MALFORMED.value


def test_nothing_hangs(lab):
    c = lab.client(timeout=0.5)
    try:
        started = time.monotonic()
        with pytest.raises(DmplabError) as e:
            c.request("dmplab/nobody/serves/this", b"{}", GeneralizeReply)
        assert e.value.code == ErrorCode.UNAVAILABLE
        with pytest.raises(DmplabError) as e:
            c.request_policy("no-generalizer-answers-this-key", [0.0], timeout=0.5)
        # The generalizer answers unknown tasks, so this is UNKNOWN_TASK, not a hang.
        assert e.value.code in (ErrorCode.UNKNOWN_TASK, ErrorCode.UNAVAILABLE)
        assert time.monotonic() - started < 15
    finally:
        c.close()
