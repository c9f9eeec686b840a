#!/usr/bin/env python3
"""Store demonstrations made with NumPy (like zenoh's z_put, but atomic): three 2-DOF
minimum-jerk reaches tagged with a 1-D query, in task `py-reach1d`; then list the tasks and
read the examples back.

    python z_store_demos.py
    python z_store_demos.py --task my-reach --samples 100
"""

import argparse
import sys

import numpy as np

from dmplab_client import Client, Demonstration, DmplabError, TaskConfig, add_session_args, config_from_args


def minimum_jerk(y0, g, t, duration):
    s = np.clip(t / duration, 0.0, 1.0)[:, None]
    return y0 + (g - y0) * (10 * s**3 - 15 * s**4 + 6 * s**5)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_session_args(parser)
    parser.add_argument("--task", default="py-reach1d")
    parser.add_argument("--samples", type=int, default=50)
    args = parser.parse_args()

    times = np.linspace(0.0, 1.0, args.samples)
    demos = []
    for k, x in enumerate([0.2, 0.3, 0.4]):
        goal = np.array([1.5 * x, 0.6 * x])  # shoulder, elbow (rad)
        demos.append(Demonstration.from_arrays(f"d{k + 1}", [x], times, minimum_jerk(np.zeros(2), goal, times, 1.0)))
    config = TaskConfig(kind="MOVEMENT_KIND_DISCRETE", n_basis=10, dof_names=["shoulder", "elbow"],
                        query_description="target x (m)")
    with Client.open(config_from_args(args)) as client:
        try:
            ack = client.store(args.task, demos, config=config)
        except DmplabError as e:
            print(f"error: {e}", file=sys.stderr)
            return 1
        print(f"stored {ack.ids} in {ack.task} (version {ack.version})")
        for t in client.tasks():
            print(f"  {t.task:<16} {t.kind.replace('MOVEMENT_KIND_', '').lower():>9} {t.examples:>4} examples, "
                  f"{t.dofs} DOFs, query dim {t.query_dim}, version {t.version}")
        snap = client.snapshot(args.task)
        for d in snap.demonstrations:
            print(f"  {d.id}: query {d.query}, positions {d.positions_array().shape}, ends at {d.positions_array()[-1].round(4).tolist()}")
        p = client.generalize(args.task, [0.35])
        print(f"DMP for 0.35: goal {np.round(p.goal, 4).tolist()}, tau {p.tau:.3f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
