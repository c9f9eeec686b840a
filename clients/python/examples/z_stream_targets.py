#!/usr/bin/env python3
"""Stream target updates to a robot (like zenoh's z_pub): TargetUpdate messages on
dmplab/robots/<robot>/target, e.g. what a vision pipeline would send while the humanoid follows
an object. The target moves on a circle in the plane z = const.

    python z_stream_targets.py                                  # humanoid, 30 Hz, 5 s
    python z_stream_targets.py --center 0.35 -0.2 0.05 --radius 0.05 --rate 60 --duration 10
"""

import argparse
import math
import sys
import time

from dmplab_client import Client, add_session_args, config_from_args


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_session_args(parser)
    parser.add_argument("-r", "--robot", default="humanoid", help="the robot (default: humanoid)")
    parser.add_argument("--center", type=float, nargs="+", default=[0.35, -0.20, 0.05], help="centre of the circle (m)")
    parser.add_argument("--radius", type=float, default=0.04, help="radius of the circle (m)")
    parser.add_argument("--period", type=float, default=4.0, help="time for one turn (s)")
    parser.add_argument("--rate", type=float, default=30.0, help="updates per second")
    parser.add_argument("--duration", type=float, default=5.0, help="seconds to stream (0: until Ctrl-C)")
    args = parser.parse_args()

    with Client.open(config_from_args(args)) as client:
        start = time.monotonic()
        n = 0
        try:
            while args.duration <= 0 or time.monotonic() - start < args.duration:
                t = time.monotonic() - start
                a = 2 * math.pi * t / args.period
                q = list(args.center)
                q[0] += args.radius * math.cos(a)
                if len(q) > 1:
                    q[1] += args.radius * math.sin(a)
                msg = client.publish_target(args.robot, q)
                if n % int(max(1, args.rate)) == 0:
                    print(f"t = {t:6.2f} s  dmplab/robots/{msg.robot}/target  query {[round(v, 4) for v in msg.query]}")
                n += 1
                time.sleep(max(0.0, start + n / args.rate - time.monotonic()))
        except KeyboardInterrupt:
            pass
        print(f"sent {n} target updates to {args.robot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
