#!/usr/bin/env python3
"""Ask for the DMP of a reaching target and integrate it locally (like zenoh's z_get).

    python z_query_reach.py                         # reaching, target (0.35, -0.05) m
    python z_query_reach.py -q 0.25 0.15 --put      # the pub/sub form of the request
    python z_query_reach.py --plot reach.png        # needs matplotlib (pip install ./clients/python[plot])
    python z_query_reach.py -t hoap-reach -q 0.25 -0.1 0.05 --robot hoap   # and execute it on HOAP
"""

import argparse
import sys

import numpy as np

from dmplab_client import Client, DmplabError, add_session_args, config_from_args


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_session_args(parser)
    parser.add_argument("-t", "--task", default="reaching", help="the task (default: reaching)")
    parser.add_argument("-q", "--query", type=float, nargs="+", default=[0.35, -0.05], help="the query point")
    parser.add_argument("--put", action="store_true", help="request by put + subscribe instead of get")
    parser.add_argument("--robot", help="have this robot execute the policy (the request goes to its execute key)")
    parser.add_argument("--dt", type=float, default=0.002, help="integration step (s)")
    parser.add_argument("--integrator", choices=["euler", "rk4", "abm4"], default="rk4")
    parser.add_argument("--plot", metavar="FILE", help="save a plot of the rollout (PNG, PDF, ...)")
    parser.add_argument("--timeout", type=float, default=10.0, help="seconds to wait for the answer")
    args = parser.parse_args()

    with Client.open(config_from_args(args), timeout=args.timeout) as client:
        ask = client.request_policy if args.put else client.generalize
        try:
            policy = ask(args.task, args.query, robot=args.robot)
        except DmplabError as e:
            print(f"error: {e}", file=sys.stderr)
            return 1

    prov = policy.provenance
    print(f"task {policy.task} query {policy.query} (request {policy.request_id})")
    if policy.kind == "MOVEMENT_KIND_PERIODIC":
        print(f"  periodic DMP, {policy.dofs} DOFs x {policy.n_basis} basis functions, Omega = {policy.omega:.4f} rad/s")
    else:
        print(f"  discrete DMP, {policy.dofs} DOFs x {policy.n_basis} basis functions, tau = {policy.tau:.4f} s")
    print(f"  goal {np.round(policy.goal, 5).tolist()}  (dofs {policy.dof_names})")
    if prov is not None:
        used = ", ".join(f"{u.id} {u.weight:.2f}" for u in prov.used)
        print(f"  {len(prov.used)} examples in the kernel support ({used}); library version {prov.library_version}")
    for name, value in zip(policy.extra_names, policy.extras):
        print(f"  {name} = {value:.4f}")

    out = policy.rollout(dt=args.dt, duration=1.5 * (policy.tau if policy.kind != "MOVEMENT_KIND_PERIODIC" else 2 * np.pi * policy.tau), integrator=args.integrator)
    print(f"\nrollout ({args.integrator}, dt = {args.dt} s), every 0.1 s:")
    names = policy.dof_names or [f"y{d}" for d in range(policy.dofs)]
    print(f"{'t (s)':>7} {'phase':>8} " + " ".join(f"{n:>10}" for n in names))
    every = max(1, int(round(0.1 / args.dt)))
    for j in range(0, len(out), every):
        print(f"{out.times[j]:7.3f} {out.phases[j]:8.4f} " + " ".join(f"{v:10.5f}" for v in out.positions[j]))

    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(policy.dofs, 1, sharex=True, figsize=(7, 2.2 * policy.dofs), squeeze=False)
        for d, ax in enumerate(axes[:, 0]):
            ax.plot(out.times, out.positions[:, d], label="rollout")
            ax.axhline(policy.goal[d], color="gray", linestyle="--", label="goal g")
            ax.set_ylabel(names[d])
            ax.legend(loc="best", fontsize="small")
        axes[-1, 0].set_xlabel("t (s)")
        fig.suptitle(f"{policy.task} {np.round(policy.query, 3).tolist()}")
        fig.tight_layout()
        fig.savefig(args.plot)
        print(f"plot saved to {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
