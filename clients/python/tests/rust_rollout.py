"""The Rust rollout of a policy, from `dmplab rollout` (the core's `dmp::rollout`, which the robot
agents integrate with), for comparison with the NumPy rollout."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import numpy as np

from dmplab_client import wire
from dmplab_client.dmp import Rollout


def target_dir() -> Path:
    return Path(os.environ.get("CARGO_TARGET_DIR") or Path.home() / ".cache" / "dmplab-target")


def binary() -> Path:
    """``$DMPLAB_BIN``, else the release binary in the target directory (as .ci/run builds it)."""
    given = os.environ.get("DMPLAB_BIN")
    return Path(given) if given else target_dir() / "release" / "dmplab"


def rollout(exe: Path, policy, *, dt: float, steps: int, integrator: str, start=None, start_velocity=None) -> Rollout:
    """`dmplab rollout` of `policy` (sent as proto3 JSON on stdin): one line per sample,
    `t phase y[0..D] yd[0..D] ydd[0..D]` in shortest round-trip formatting."""
    d = len(policy.goal)
    args = [str(exe), "rollout", "--dt", repr(float(dt)), "--steps", str(steps), "--integrator", integrator]
    if start is not None:
        args += ["--start", *[repr(float(v)) for v in start]]
    if start_velocity is not None:
        args += ["--start-velocity", *[repr(float(v)) for v in start_velocity]]
    out = subprocess.run(args, input=wire.to_json(policy), capture_output=True, check=True, timeout=120).stdout
    a = np.array([[float(v) for v in line.split()] for line in out.decode().splitlines() if line.strip()])
    return Rollout(a[:, 0], a[:, 1], a[:, 2 : 2 + d], a[:, 2 + d : 2 + 2 * d], a[:, 2 + 2 * d : 2 + 3 * d])
