"""`dmplab up --physics mujoco --exit-after-demo` end to end: the real binary (DMPLAB_BIN)
starts the real simulator (`python -m dmplab_sim.cli` of this environment, through
--sim-command), runs the demo on it and exits 0; its demo table, measured in physics, is parsed
and held to issue 19's bars (throw miss < 10 cm, strikes within 1 cm of the cymbal height, the
hand within 2 cm of the moved object), and the simulator is gone afterwards.

It does not use conftest's `lab`: `dmplab up` brings its own library, generalizer and agents."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

from physics_common import dmplab_bin, free_port

NUMBER = r"(-?[\d.]+)"
TRACKING = rf"completed\s+{NUMBER}/{NUMBER} mrad\s+"
HOAP = re.compile(rf"^hoap\s+hoap-reach\s+\(.*\)\s+{TRACKING}hand {NUMBER} mm from the target$")
THROW = re.compile(rf"^arm\s+arm-throw\s+\(.*\)\s+{TRACKING}ball landed at \({NUMBER}, {NUMBER}, {NUMBER}\) m, "
                   rf"miss {NUMBER} cm at the target's height$")
DRUM = re.compile(rf"^humanoid\s+humanoid-drum\s+cymbal at {NUMBER} m\s+{TRACKING}(\d+) strikes, worst {NUMBER} mm "
                  rf"\(mean {NUMBER} mm\) from the cymbal height {NUMBER} m$")
REACH = re.compile(rf"^humanoid\s+humanoid-reach\s+object moving 30 mm\s+{TRACKING}hand {NUMBER} mm from the moved "
                   rf"object \(object {NUMBER} mm from where it was moved\)$")
RTF = re.compile(rf"^real-time factor: {NUMBER} simulated s \((.*)\) in {NUMBER} wall s since dmplab up started: "
                 rf"{NUMBER} \(tours alone: {NUMBER} wall s, {NUMBER}\)$")


def rows(out: str, pattern: re.Pattern) -> list[tuple[float, ...]]:
    return [tuple(float(g) for g in m.groups()) for m in map(pattern.match, out.splitlines()) if m]


def sim_processes(scenes: Path) -> list[str]:
    """Live processes whose command line names the scenes directory (the simulator's)."""
    found = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            cmdline = (proc / "cmdline").read_bytes().replace(b"\0", b" ").decode()
            state = (proc / "stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if str(scenes) in cmdline and state != "Z":
            found.append(f"{proc.name}: {cmdline}")
    return found


def test_up_physics_runs_the_demo_on_mujoco_and_exits_0_with_the_table_measured_in_physics(tmp_path):
    data = tmp_path / "data"
    env = dict(os.environ, RUST_LOG="warn")
    env.pop("DMPLAB_SIM_COMMAND", None)
    done = subprocess.run(
        [str(dmplab_bin()), "up", "--physics", "mujoco", "--exit-after-demo", "--data", str(data),
         "-l", f"tcp/127.0.0.1:{free_port()}", "--sim-command", f"{sys.executable} -m dmplab_sim.cli"],
        capture_output=True, text=True, timeout=600, env=env)
    out = done.stdout
    print(out)
    assert done.returncode == 0, done.stderr[-4000:] + (data / "physics" / "sim.log").read_text()[-2000:]

    hoap = rows(out, HOAP)
    assert len(hoap) == 3, out
    for rms, worst, error_mm in hoap:
        assert 0 < rms <= worst, "physics tracks with an error"
        assert error_mm < 5.0, error_mm

    throws = rows(out, THROW)
    assert len(throws) == 3, out
    for rms, worst, x, y, z, miss_cm in throws:
        assert 0 < rms <= worst
        assert miss_cm < 10.0, f"issue 19: a throw misses by less than 10 cm, got {miss_cm} cm"
        assert x > 0.5, "the ball flew forward and landed"

    (drum,) = rows(out, DRUM)
    query, rms, worst, count, worst_mm, mean_mm, cymbal = drum
    assert 0 < rms <= worst
    assert query == cymbal, "the cymbal stands where the query drums"
    assert count >= 2 and worst_mm < 10.0, f"issue 19: strikes within 1 cm of the cymbal height, got {drum}"
    assert mean_mm <= worst_mm

    (reach,) = rows(out, REACH)
    rms, worst, hand_mm, object_mm = reach
    assert 0 < rms <= worst
    assert hand_mm < 20.0, f"issue 19: the hand within 2 cm of the moved object, got {hand_mm} mm"
    assert object_mm < 0.01, "the object ended where the world moved it"

    assert "coaching: not run on physics" in out
    (rtf,) = [m for m in map(RTF.match, out.splitlines()) if m]
    simulated, wall, factor = float(rtf.group(1)), float(rtf.group(3)), float(rtf.group(4))
    assert simulated > 0 and wall > 0 and abs(factor - simulated / wall) < 2e-3, rtf.group(0)

    assert not sim_processes(data / "physics"), "the simulator outlived dmplab up"
