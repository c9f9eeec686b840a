#!/usr/bin/env python3
"""Watch a robot execute (like zenoh's z_sub): its ExecutionFeedback stream
(dmplab/robots/<robot>/feedback) and its ExecutionReport per request
(dmplab/robots/<robot>/report). Ctrl-C stops.

    python z_watch_feedback.py -r hoap
    python z_watch_feedback.py -r '*' --every 10     # every robot, one feedback line in 10
"""

import argparse
import sys
import threading

import numpy as np

from dmplab_client import Client, add_session_args, config_from_args


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_session_args(parser)
    parser.add_argument("-r", "--robot", default="*", help="the robot, or * for all (default)")
    parser.add_argument("--every", type=int, default=5, help="print one feedback message in N (default 5)")
    parser.add_argument("--count", type=int, default=0, help="exit after N reports (default: never)")
    args = parser.parse_args()

    seen = {"feedback": 0, "reports": 0}
    done = threading.Event()

    def on_feedback(f):
        seen["feedback"] += 1
        if seen["feedback"] % max(1, args.every) == 1 or args.every <= 1:
            ee = np.round(f.end_effector, 4).tolist()
            print(f"[{f.robot}] {f.request_id} t = {f.time:6.3f} s phase {f.phase:6.4f} joints {np.round(f.joint_positions, 3).tolist()} end effector {ee}")

    def on_report(r):
        seen["reports"] += 1
        status = r.status.replace("EXECUTION_STATUS_", "").lower()
        line = f"[{r.robot}] report {r.request_id}: {status} after {r.duration:.3f} s"
        if r.cartesian_error:
            line += f", Cartesian error {r.cartesian_error * 1000:.2f} mm"
        if r.landing:
            line += f", landed at {np.round(r.landing, 3).tolist()} (miss {r.miss * 100:.1f} cm)"
        for e in r.limit_events:
            line += f"\n    limit: {e.joint} {e.limit} {e.value:.3f} beyond {e.bound:.3f} at t = {e.time:.3f} s"
        if r.message:
            line += f"\n    {r.message}"
        if r.error is not None:
            line += f"\n    error {r.error.code}: {r.error.message}"
        print(line)
        if args.count and seen["reports"] >= args.count:
            done.set()

    with Client.open(config_from_args(args)) as client:
        with client.subscribe_feedback(args.robot, on_feedback), client.subscribe_reports(args.robot, on_report):
            print(f"watching dmplab/robots/{args.robot}/feedback and .../report (Ctrl-C stops)")
            try:
                while not done.wait(0.5):
                    pass
            except KeyboardInterrupt:
                pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
