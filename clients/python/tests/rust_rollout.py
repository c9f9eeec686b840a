"""Runs the test-only Rust rollout helper (tests/rust_rollout, a binary on the Rust `dmp` crate)
on a policy, for comparison with the NumPy rollout."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np

from dmplab_client.dmp import Rollout
from dmplab_client.messages import MovementKind

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[2]
MANIFEST = HERE / "rust_rollout" / "Cargo.toml"
NAME = "dmplab-pyclient-rollout"


def target_dir() -> Path:
    return Path(os.environ.get("CARGO_TARGET_DIR") or Path.home() / ".cache" / "dmplab-target")


def binary() -> Path:
    """``$DMPLAB_ROLLOUT_BIN``, else the helper built (incrementally) with cargo.

    The helper has no lock file of its own: it is built with a copy of the workspace's
    Cargo.lock (git-ignored), so it uses exactly the dependency versions dmplab is built with,
    and the shared target directory's builds of them are reused."""
    given = os.environ.get("DMPLAB_ROLLOUT_BIN")
    if given:
        return Path(given)
    shutil.copyfile(REPO / "Cargo.lock", MANIFEST.parent / "Cargo.lock")
    env = dict(os.environ, CARGO_TARGET_DIR=str(target_dir()))
    subprocess.run(
        ["cargo", "build", "--release", "--quiet", "--manifest-path", str(MANIFEST)],
        check=True,
        env=env,
        timeout=900,
    )
    return target_dir() / "release" / NAME


def _vec(label, values) -> str:
    values = list(values)
    return f"{label} {len(values)} " + " ".join(repr(float(v)) for v in values)


def rollout(exe: Path, policy, *, dt: float, steps: int, integrator: str, start=None, start_velocity=None) -> Rollout:
    d = len(policy.goal)
    start = list(policy.y0 or policy.goal) if start is None else list(start)
    velocity = [0.0] * d if start_velocity is None else list(start_velocity)
    g = policy.gains
    kind = "discrete" if policy.kind == MovementKind.DISCRETE.value else "periodic"
    lines = [
        f"kind {kind}",
        f"integrator {integrator}",
        f"dt {dt!r}",
        f"steps {steps}",
        _vec("gains", [g.alpha_z, g.beta_z, g.alpha_x]),
        _vec("centers", policy.centers),
        _vec("widths", policy.widths),
        _vec("weights", policy.weights),
        _vec("goal", policy.goal),
        _vec("position", start),
        _vec("velocity", velocity),
    ]
    if kind == "discrete":
        lines += [f"tau {policy.tau!r}", _vec("y0", policy.y0 or policy.goal)]
    else:
        lines += [f"omega {policy.omega!r}", f"phi0 {policy.phi0!r}", f"amplitude {policy.amplitude!r}"]
    out = subprocess.run(
        [str(exe)], input="\n".join(lines) + "\n", capture_output=True, text=True, check=True, timeout=120
    ).stdout
    a = np.array([[float(v) for v in line.split()] for line in out.splitlines() if line.strip()])
    return Rollout(a[:, 0], a[:, 1], a[:, 2 : 2 + d], a[:, 2 + d : 2 + 2 * d], a[:, 2 + 2 * d : 2 + 3 * d])
