"""What tests/physics' conftest and tests share. A module of its own, not `from conftest
import`: pytest runs tests/physics and sim/tests in one session (CI), and there the module
name `conftest` is sim/tests' conftest."""

from __future__ import annotations

import os
import socket
import time
from pathlib import Path

#: The drumming test's cymbal height (drumming frame): between the library's stored heights.
CYMBAL_HEIGHT = -0.0795


def wait_for(condition, timeout: float, what: str):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.005)
    raise AssertionError(f"timed out waiting for {what}")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def dmplab_bin() -> Path:
    override = os.environ.get("DMPLAB_BIN")
    if override:
        return Path(override)
    raise RuntimeError("set DMPLAB_BIN to the release dmplab binary (cargo build --release)")
