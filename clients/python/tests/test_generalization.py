"""Generalization choices from Python: the bandwidth chosen by the library, the extrapolation
policy, repeated demonstrations and the uncertainty of every answer (against the `dmplab up` of
conftest.py)."""

from __future__ import annotations

import numpy as np
import pytest

from dmplab_client import (
    BandwidthMethod,
    Demonstration,
    DmplabError,
    ErrorCode,
    ExtrapolationPolicy,
    RepeatedQueries,
    TaskConfig,
)


def reaches(queries, samples=40):
    """2-DOF minimum-jerk reaches over a 1-D query q to goals (0.5 sin 3q, q^2 - 0.3)."""
    times = np.linspace(0.0, 1.0, samples)
    s = times[:, None]
    shape = 10 * s**3 - 15 * s**4 + 6 * s**5
    out = []
    for k, q in enumerate(queries):
        goal = np.array([0.5 * np.sin(3 * q), q * q - 0.3])
        out.append(Demonstration.from_arrays(f"d{k:02d}", [q], times, shape * goal, dof_names=["a", "b"]))
    return out


LINE = [0.2 + 0.1 * k for k in range(9)]


def config(**fields) -> TaskConfig:
    return TaskConfig(kind="MOVEMENT_KIND_DISCRETE", n_basis=15, dof_names=["a", "b"], **fields)


def test_unset_bandwidth_is_chosen_and_visible(client):
    client.store("py-auto", reaches(LINE), config=config())
    info = client.model_info("py-auto", timeout=60.0)
    assert info.bandwidth_method == BandwidthMethod.LEAVE_ONE_OUT
    assert len(info.bandwidth_curve) == 49 and info.bandwidth > 0
    assert [h.output for h in info.hyperparameters] == ["a", "b", "tau"]
    p = client.generalize("py-auto", [0.45])
    assert p.provenance.bandwidth == info.bandwidth


def test_extrapolation_policy_and_uncertainty(client):
    client.store("py-warn", reaches(LINE), config=config(bandwidth=2.2))
    client.store(
        "py-reject", reaches(LINE), config=config(bandwidth=2.2, extrapolation=ExtrapolationPolicy.REJECT)
    )
    p = client.generalize("py-warn", [1.08])
    x, u = p.provenance.extrapolation, p.provenance.uncertainty
    assert x.policy == ExtrapolationPolicy.WARN and x.beyond_margin and x.warning
    assert abs(x.hull_distance - 0.8) < 1e-9
    assert x.goal_error_estimate == [2 * s for s in u.goal_sd]
    weights = np.array([w.weight for w in p.provenance.used])
    assert abs(u.kernel_mass - weights.sum()) < 1e-12
    assert abs(u.effective_examples - weights.sum() ** 2 / (weights**2).sum()) < 1e-9
    with pytest.raises(DmplabError) as e:
        client.generalize("py-reject", [1.08])
    assert e.value.code == ErrorCode.EXTRAPOLATION
    assert abs(e.value.error.hull_distance - 0.8) < 1e-9 and e.value.error.margin == 0.5


def test_repeated_demonstrations(client):
    demos = reaches(LINE + [LINE[4]])
    client.store("py-repeats", demos, config=config(bandwidth=2.2))
    assert client.model_info("py-repeats").distinct_queries == 9
    with pytest.raises(DmplabError) as e:
        client.store("py-no-repeats", demos, config=config(repeated_queries=RepeatedQueries.REJECT))
    assert e.value.code == ErrorCode.DUPLICATE_QUERY
