"""Fixtures: a `dmplab up` of the test session's own, on a free loopback port and a fresh data
directory, and clients connected to it.

The binary is ``$DMPLAB_BIN``, else ``$CARGO_TARGET_DIR/release/dmplab`` (default target dir
``~/.cache/dmplab-target``, as .ci/run).
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))  # rust_rollout.py

from dmplab_client import Client, DmplabError  # noqa: E402

import rust_rollout  # noqa: E402

#: How long `dmplab up` may take to serve its seeded tasks.
START_TIMEOUT = 120.0


def dmplab_bin() -> Path:
    given = os.environ.get("DMPLAB_BIN")
    return Path(given) if given else rust_rollout.target_dir() / "release" / "dmplab"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Lab:
    """A running `dmplab up`."""

    def __init__(self, endpoint: str, process: subprocess.Popen, log: Path, data: Path):
        self.endpoint = endpoint
        self.process = process
        self.log = log
        self.data = data

    def log_text(self) -> str:
        return self.log.read_text(errors="replace") if self.log.exists() else ""

    def client(self, timeout: float = 10.0) -> Client:
        """A client-mode session connected to this lab only (no scouting of other peers)."""
        deadline = time.monotonic() + 30.0
        while True:
            try:
                return Client.connect([self.endpoint], mode="client", multicast_scouting=False, timeout=timeout)
            except Exception:  # zenoh cannot connect yet
                if self.process.poll() is not None:
                    pytest.fail(f"dmplab up exited with {self.process.returncode}:\n{self.log_text()[-5000:]}")
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.2)


def _wait_until_serving(lab: Lab, client: Client) -> list:
    """Polls `dmplab/library/tasks` by get until the seeded tasks are there (the list is
    non-empty and has stopped changing for a second: seeding stores one task after another).
    Then waits for `dmplab up` to finish its own demo queries (it prints "serving" after
    them, on a line of its own), so they do not run on the robots at the same time as the
    tests' requests."""
    deadline = time.monotonic() + START_TIMEOUT
    last, stable_since, names = None, None, None
    while time.monotonic() < deadline:
        if lab.process.poll() is not None:
            pytest.fail(f"dmplab up exited with {lab.process.returncode}:\n{lab.log_text()[-5000:]}")
        try:
            current = [(t.task, t.version) for t in client.tasks(timeout=2.0)]
        except DmplabError:
            current = []
        if current and current == last:
            if time.monotonic() - stable_since >= 1.0:
                names = [n for n, _ in current]
                break
        else:
            last, stable_since = current, time.monotonic()
        time.sleep(0.2)
    if names is None:
        pytest.fail(f"dmplab up did not serve its seeded tasks within {START_TIMEOUT:g} s:\n{lab.log_text()[-5000:]}")
    while time.monotonic() < deadline and not re.search(r"^serving\b", lab.log_text(), re.M):
        if lab.process.poll() is not None:
            pytest.fail(f"dmplab up exited with {lab.process.returncode}:\n{lab.log_text()[-5000:]}")
        time.sleep(0.2)
    return names


@pytest.fixture(scope="session")
def lab():
    exe = dmplab_bin()
    if not exe.exists():
        pytest.fail(f"no dmplab binary at {exe}: build it (cargo build --release) or set DMPLAB_BIN")
    tmp = Path(tempfile.mkdtemp(prefix="dmplab-pytest-"))
    data, log = tmp / "data", tmp / "up.log"
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    with open(log, "wb") as out:
        process = subprocess.Popen(
            [str(exe), "up", "-l", endpoint, "--data", str(data)],
            stdin=subprocess.DEVNULL,
            stdout=out,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
    lab = Lab(endpoint, process, log, data)
    probe = None
    try:
        probe = lab.client()
        lab.seeded = _wait_until_serving(lab, probe)
        yield lab
    finally:
        if probe is not None:
            probe.close()
        if process.poll() is None:
            process.send_signal(signal.SIGINT)  # Ctrl-C: `dmplab up` closes its session and exits
            try:
                process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait(timeout=10)
        shutil.rmtree(tmp, ignore_errors=True)


@pytest.fixture()
def client(lab):
    c = lab.client()
    yield c
    c.close()


@pytest.fixture(scope="session")
def rollout_bin():
    return rust_rollout.binary()
