"""Demonstrations from NumPy through the library and back (against the `dmplab up` of
conftest.py)."""

from __future__ import annotations

import numpy as np
import pytest

from dmplab_client import Demonstration, DmplabError, ErrorCode, RepeatedQueries, TaskConfig, new_request_id


def minimum_jerk(y0, g, times, duration):
    s = np.clip(np.asarray(times) / duration, 0.0, 1.0)[:, None]
    shape = 10 * s**3 - 15 * s**4 + 6 * s**5
    return np.asarray(y0) + (np.asarray(g) - np.asarray(y0)) * shape


def demos(n=3, samples=40):
    rng = np.random.default_rng(7)
    times = np.linspace(0.0, 1.2, samples)
    out = []
    for k in range(n):
        target = np.array([0.2 + 0.1 * k, -0.1 + 0.05 * k])
        goal = np.array([0.5 + target[0], 0.3 - target[1]])
        pos = minimum_jerk([0.0, 0.0], goal, times, 1.2) + 1e-3 * rng.standard_normal((samples, 2))
        vel = np.gradient(pos, times, axis=0)
        acc = np.gradient(vel, times, axis=0)
        out.append(
            Demonstration.from_arrays(
                f"d{k}",
                target,
                times,
                pos,
                velocities=vel,
                accelerations=acc,
                dof_names=["shoulder", "elbow"],
                metadata={"source": "pytest", "k": str(k)},
            )
        )
    return out


def test_round_trip_of_demonstrations(client):
    task = "py-roundtrip"
    sent = demos()
    config = TaskConfig(kind="MOVEMENT_KIND_DISCRETE", n_basis=8, dof_names=["shoulder", "elbow"],
                        query_description="target x, y (m)")
    ack = client.store(task, sent, config=config)
    assert ack.task == task and ack.ids == ["d0", "d1", "d2"] and ack.version >= 1

    assert task in [t.task for t in client.tasks()]
    summary = next(t for t in client.tasks() if t.task == task)
    assert (summary.examples, summary.dofs, summary.query_dim) == (3, 2, 2)

    snap = client.snapshot(task)
    assert snap.version == ack.version
    assert snap.config.n_basis == 8 and snap.config.dof_names == ["shoulder", "elbow"]
    got = {d.id: d for d in snap.demonstrations}
    assert sorted(got) == ["d0", "d1", "d2"]
    for d in sent:
        back = got[d.id]
        # Exactly the values sent: JSON carries shortest round-trip decimal representations.
        assert np.array_equal(back.positions_array(), d.positions_array())
        assert np.array_equal(back.velocities_array(), d.velocities_array())
        assert np.array_equal(back.accelerations_array(), d.accelerations_array())
        assert np.array_equal(back.times, d.times)
        assert back.query == d.query
        assert back.metadata == d.metadata
        assert back.positions_array().shape == (40, 2)
    assert np.array_equal(snap.queries(), np.array([d.query for d in sent]))

    # A whole batch is rejected when one demonstration is bad, and nothing is stored.
    bad = demos(1)[0]
    bad.id, bad.query = "d9", [9.0, 9.0]
    bad.positions = bad.positions[:-1]
    with pytest.raises(DmplabError) as e:
        client.store(task, [demos(1)[0], bad])
    assert e.value.code in (ErrorCode.INVALID_ARGUMENT, ErrorCode.DUPLICATE_QUERY)
    assert client.snapshot(task).version == ack.version

    assert client.delete(task, ["d2"]).ids == ["d2"]
    assert sorted(d.id for d in client.snapshot(task).demonstrations) == ["d0", "d1"]


def test_put_demonstration_rejection_and_change_events(client):
    task = "py-puts"
    first = demos(1)[0]
    changes = client.subscribe_changes(task)
    rejections = client.subscribe_rejections(task)
    try:
        # Repeated demonstrations are kept by default; this task rejects them, so a put at a
        # stored query is refused on the rejection key.
        config = TaskConfig(kind="MOVEMENT_KIND_DISCRETE", n_basis=8, repeated_queries=RepeatedQueries.REJECT)
        client.store(task, [first], config=config)
        # TaskChanged is always protobuf: decoded by the client's protobuf decoder.
        ev = changes.recv(timeout=10)
        assert ev is not None and ev.task == task and ev.version >= 1

        same_query = demos(1)[0]
        same_query.id = "again"
        client.put_demonstration(task, same_query)
        err = rejections.recv(timeout=10)
        assert err is not None and err.code == ErrorCode.DUPLICATE_QUERY.value
        assert err.field.endswith(".query")

        other = demos(2)[1]
        other.id = "put-ok"
        client.put_demonstration(task, other)
        ev2 = changes.recv(timeout=10)
        assert ev2 is not None and ev2.version == ev.version + 1
        assert "put-ok" in [d.id for d in client.snapshot(task).demonstrations]
    finally:
        changes.close()
        rejections.close()


def test_identifiers_are_checked_before_sending(client):
    with pytest.raises(DmplabError) as e:
        client.snapshot("a/b")
    assert e.value.code == ErrorCode.INVALID_ARGUMENT and e.value.field == "task"
    with pytest.raises(DmplabError) as e:
        client.request_policy("reaching", [0.3, 0.0], request_id="bad id")
    assert e.value.field == "request_id"
    assert new_request_id() != new_request_id()
