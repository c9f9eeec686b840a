"""Runs the peer comparison and prints one table; see run.sh and docs/benchmarks.md.

Every round runs each workload through the peers in this process and then through dmplab
(`dmplab-compare WORKLOAD --reps R --json`, a fresh process that warms up and times R single
iterations): peer, dmplab, peer, dmplab, ... Each measurement of a round is the median of
its per-call times; the table gives the median over rounds, the ratio peer / dmplab of those
medians, and the range of the per-round ratios. Before each round the script waits (bounded)
until the machine has been mostly idle for one second.
"""

import argparse
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import time
from datetime import datetime, timezone
from importlib import metadata

import numpy as np

import peers

HERE = os.path.dirname(os.path.abspath(__file__))
CACHE = os.path.expanduser("~/.cache/dmplab-compare")

# Per-round repetitions: (normal, quick).
REPS = {
    "mp_fit": (10, 3),
    "pydmps_fit": (3, 1),
    "mp_rollout_rk4": (3, 1),
    "mp_rollout_euler": (5, 2),
    "pydmps_rollout": (3, 1),
    "numpy_naive": (15, 5),
    "numpy_precomputed": (300, 50),
    "dmplab_fit": (300, 50),
    "dmplab_rollout": (300, 50),
    "dmplab_generalize": (3000, 300),
    "mpc_fit": (10, 3),
    "mpc_rollout": (3, 1),
    "dmplab_cartesian": (300, 50),
}

TARGETS = {
    "fit": 40.0,
    "rollout": 90.0,
    "generalize": 500.0,
    "cartesian fit": 40.0,
    "cartesian rollout": 90.0,
}
# The rows the targets are read from: (target, peer key, dmplab key).
TARGET_ROWS = [
    ("fit", "mp_fit", "dmplab_fit"),
    ("rollout", "mp_rollout_rk4", "dmplab_rollout_abm4"),
    ("generalize", "numpy_naive", "dmplab_generalize"),
    ("cartesian fit", "mpc_fit", "dmplab_cartesian_fit"),
    ("cartesian rollout", "mpc_rollout", "dmplab_cartesian_rollout_abm4"),
]
WORKLOADS = ("fit", "rollout", "generalize", "cartesian")


def cpu_times():
    with open("/proc/stat", encoding="ascii") as fh:
        v = [int(x) for x in fh.readline().split()[1:]]
    idle = v[3] + (v[4] if len(v) > 4 else 0)
    return idle, sum(v[:8])


def idle_fraction(interval=1.0):
    i0, t0 = cpu_times()
    time.sleep(interval)
    i1, t1 = cpu_times()
    return (i1 - i0) / max(t1 - t0, 1)


def wait_idle(threshold, max_wait):
    """Waits until one second was at least `threshold` idle, at most `max_wait` seconds."""
    start = time.monotonic()
    while True:
        f = idle_fraction()
        waited = time.monotonic() - start
        if f >= threshold or waited >= max_wait:
            return {
                "idle_fraction": round(f, 3),
                "waited_s": round(waited, 1),
                "idle": f >= threshold,
            }


def dmplab(binary, workload, reps, extra=()):
    out = subprocess.run(
        [binary, workload, "--reps", str(reps), "--json", *extra],
        check=True,
        capture_output=True,
        text=True,
    )
    return json.loads(out.stdout)


def med(xs):
    return statistics.median(xs)


def fmt_time(s):
    for unit, scale in (("s", 1.0), ("ms", 1e-3), ("µs", 1e-6)):
        if s >= scale:
            return f"{s / scale:.3g} {unit}"
    return f"{s / 1e-9:.3g} ns"


def fmt_err(e):
    if "position_mean_mm" in e:
        return (
            f"{e['position_mean_mm']:.2g} / {e['position_max_mm']:.2g} mm, "
            f"{e['angle_mean_deg']:.2g} / {e['angle_max_deg']:.2g} deg"
        )
    return f"{e['mean_rad']:.2g} / {e['max_rad']:.2g} rad"


def as_accurate(derr, perr):
    """dmplab's mean and max errors are each at most the peer's (every quantity measured)."""
    keys = [k for k in derr if k.endswith(("_rad", "_mm", "_deg"))]
    return all(derr[k] <= perr[k] for k in keys)


def machine():
    model = "unknown"
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    rustc = None
    if shutil.which("rustc"):
        rustc = subprocess.run(
            ["rustc", "--version"], check=False, capture_output=True, text=True
        ).stdout.strip()
    return {
        "nproc": os.cpu_count(),
        "cpu": model,
        "kernel": platform.release(),
        "python": platform.python_version(),
        "rustc": rustc,
    }


def versions():
    out = {}
    for dist in (
        "movement-primitives",
        "pydmps",
        "pytransform3d",
        "numpy",
        "scipy",
        "threadpoolctl",
    ):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = None
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--bin", required=True, help="the dmplab-compare binary (release build)")
    ap.add_argument(
        "--rounds", type=int, default=None, help="alternating rounds (default 9, quick 2)"
    )
    ap.add_argument(
        "--quick", action="store_true", help="a fast self-check: 2 rounds, few repetitions"
    )
    ap.add_argument("--out", default=None, help="also write the JSON results to this path")
    ap.add_argument("--results", default=os.path.join(CACHE, "results.json"))
    ap.add_argument("--idle-threshold", type=float, default=0.85)
    ap.add_argument("--idle-wait", type=float, default=60.0, help="max seconds to wait per round")
    ap.add_argument(
        "--workloads",
        default=",".join(WORKLOADS),
        help=f"comma-separated subset of {','.join(WORKLOADS)} (default: all)",
    )
    args = ap.parse_args()
    wl = [w.strip() for w in args.workloads.split(",") if w.strip()]
    unknown = [w for w in wl if w not in WORKLOADS]
    if unknown or not wl:
        sys.exit(f"--workloads: unknown {unknown}, choose from {','.join(WORKLOADS)}")
    q = 1 if args.quick else 0
    rounds = args.rounds or (2 if args.quick else 9)
    if rounds < 1:
        sys.exit("--rounds must be at least 1")
    reps = {k: v[q] for k, v in REPS.items()}
    os.makedirs(CACHE, exist_ok=True)

    started = datetime.now(timezone.utc)
    print(
        f"peer comparison, {started:%Y-%m-%d %H:%M} UTC, {rounds} rounds{' (quick)' if args.quick else ''}, "
        f"workloads {','.join(wl)}"
    )

    # Setup, untimed: the library for NumPy, the peers' DMPs, errors, agreement.
    agreement, worst, peer_err, cart_err = None, None, {}, {}
    if "generalize" in wl:
        export = os.path.join(CACHE, "library.json")
        dmplab(args.bin, "generalize", 20, ["--export", export])
        lwr = peers.NumpyLwr(export)
        agreement = lwr.agreement()
        worst = max(
            agreement["naive_vs_dmplab_max_rel"], agreement["precomputed_vs_dmplab_max_rel"]
        )
        if not (agreement["kernel_support_same"] and worst < 1e-8):
            sys.exit(f"NumPy eq (12) disagrees with dmplab: {json.dumps(agreement)}")
    if "fit" in wl or "rollout" in wl:
        mp = peers.MovementPrimitives()
        pyd = peers.Pydmps()
        peer_err = peers.peer_errors()
    if "cartesian" in wl:
        pose_export = os.path.join(CACHE, "pose_demo.json")
        dmplab_cart_json = dmplab(args.bin, "cartesian", 20, ["--export", pose_export])
        mpc = peers.MovementPrimitivesCartesian(pose_export)
        cart_err = peers.cartesian_errors(pose_export)
    blas = peers.blas_info()  # after every import, so all loaded BLAS pools are listed

    per_round = []
    for r in range(rounds):
        with open("/proc/loadavg", encoding="ascii") as fh:
            load = fh.read().split()[:3]
        idle = wait_idle(args.idle_threshold, args.idle_wait)
        m = {"round": r + 1, "loadavg": load, **idle}
        if "fit" in wl:
            # fit: peers, then dmplab
            m["mp_fit"] = med(peers.time_calls(mp.fit, reps["mp_fit"]))
            m["pydmps_fit"] = med(peers.time_calls(pyd.fit, reps["pydmps_fit"]))
            d = dmplab(args.bin, "fit", reps["dmplab_fit"])
            m["dmplab_fit"] = d["analytic"]["median_s"]
            m["dmplab_fit_positions"] = d["positions_only"]["median_s"]
            dmplab_fit_json = d
        if "rollout" in wl:
            # rollout: peers, then dmplab
            m["mp_rollout_rk4"] = med(
                peers.time_calls(lambda: mp.rollout("rk4-cython"), reps["mp_rollout_rk4"])
            )
            m["mp_rollout_euler"] = med(
                peers.time_calls(lambda: mp.rollout("euler-cython"), reps["mp_rollout_euler"])
            )
            m["pydmps_rollout"] = med(peers.time_calls(pyd.rollout, reps["pydmps_rollout"]))
            d = dmplab(args.bin, "rollout", reps["dmplab_rollout"])
            m["dmplab_rollout_abm4"] = d["timings"]["abm4"]["median_s"]
            m["dmplab_rollout_rk4"] = d["timings"]["rk4"]["median_s"]
            dmplab_roll_json = d
        if "generalize" in wl:
            # generalize: NumPy, then dmplab
            m["numpy_naive"] = med(peers.time_calls(lwr.naive, reps["numpy_naive"]))
            m["numpy_precomputed"] = med(
                peers.time_calls(lwr.precomputed, reps["numpy_precomputed"], 10)
            )
            d = dmplab(args.bin, "generalize", reps["dmplab_generalize"])
            m["dmplab_generalize"] = d["query_with_variance"]["median_s"]
            m["dmplab_generalize_means_only"] = d["query_means_only"]["median_s"]
            m["dmplab_reference_weights"] = d["reference_weights"]["median_s"]
            dmplab_gen_json = d
        if "cartesian" in wl:
            # Cartesian: the peer's fit and rollout, then dmplab's (one process, both timed)
            m["mpc_fit"] = med(peers.time_calls(mpc.fit, reps["mpc_fit"]))
            m["mpc_rollout"] = med(peers.time_calls(mpc.rollout, reps["mpc_rollout"]))
            d = dmplab(args.bin, "cartesian", reps["dmplab_cartesian"])
            m["dmplab_cartesian_fit"] = d["fit"]["median_s"]
            m["dmplab_cartesian_rollout_abm4"] = d["rollout"]["abm4"]["median_s"]
            m["dmplab_cartesian_rollout_rk4"] = d["rollout"]["rk4"]["median_s"]
            dmplab_cart_json = d
        per_round.append(m)
        print(
            f"  round {r + 1}/{rounds}: idle {idle['idle_fraction']:.2f}"
            f"{'' if idle['idle'] else ' (busy, waited ' + str(idle['waited_s']) + ' s)'}, "
            + ", ".join(
                f"{name} {m[pk] / m[dk]:.0f}x" for name, pk, dk in TARGET_ROWS if pk in m
            ),
            flush=True,
        )

    def over_rounds(key):
        return med([m[key] for m in per_round])

    rows_spec = []
    dmplab_err = None
    if "fit" in wl or "rollout" in wl:
        dmplab_err = (dmplab_fit_json if "fit" in wl else dmplab_roll_json)["errors"]
        mp_err, pyd_err = peer_err["movement_primitives"], peer_err["pydmps"]
        rows_spec += [
            (
                "fit",
                "movement_primitives DMP.imitate",
                "mp_fit",
                "fit_discrete",
                "dmplab_fit",
                mp_err["rk4-cython"],
                dmplab_err["abm4"],
            ),
            (
                "fit",
                "movement_primitives DMP.imitate",
                "mp_fit",
                "from_positions + fit_discrete",
                "dmplab_fit_positions",
                mp_err["rk4-cython"],
                dmplab_err["positions_only_abm4"],
            ),
            (
                "fit",
                "pydmps imitate_path",
                "pydmps_fit",
                "fit_discrete",
                "dmplab_fit",
                pyd_err["euler"],
                dmplab_err["abm4"],
            ),
            (
                "fit",
                "pydmps imitate_path",
                "pydmps_fit",
                "from_positions + fit_discrete",
                "dmplab_fit_positions",
                pyd_err["euler"],
                dmplab_err["positions_only_abm4"],
            ),
            (
                "rollout",
                "movement_primitives open_loop rk4-cython",
                "mp_rollout_rk4",
                "rollout Abm4",
                "dmplab_rollout_abm4",
                mp_err["rk4-cython"],
                dmplab_err["abm4"],
            ),
            (
                "rollout",
                "movement_primitives open_loop rk4-cython",
                "mp_rollout_rk4",
                "rollout Rk4",
                "dmplab_rollout_rk4",
                mp_err["rk4-cython"],
                dmplab_err["rk4"],
            ),
            (
                "rollout",
                "movement_primitives open_loop euler-cython",
                "mp_rollout_euler",
                "rollout Abm4",
                "dmplab_rollout_abm4",
                mp_err["euler-cython"],
                dmplab_err["abm4"],
            ),
            (
                "rollout",
                "pydmps rollout (Euler)",
                "pydmps_rollout",
                "rollout Abm4",
                "dmplab_rollout_abm4",
                pyd_err["euler"],
                dmplab_err["abm4"],
            ),
            (
                "rollout",
                "pydmps rollout (Euler)",
                "pydmps_rollout",
                "rollout Rk4",
                "dmplab_rollout_rk4",
                pyd_err["euler"],
                dmplab_err["rk4"],
            ),
        ]
        rows_spec = [r for r in rows_spec if r[0] in wl]
    if "generalize" in wl:
        rows_spec += [
            (
                "generalize",
                "NumPy eq 12, naive (raw samples)",
                "numpy_naive",
                "generalize (default)",
                "dmplab_generalize",
                agreement["naive_vs_dmplab_max_rel"],
                None,
            ),
            (
                "generalize",
                "NumPy eq 12, precomputed X_k^T X_k",
                "numpy_precomputed",
                "generalize (default)",
                "dmplab_generalize",
                agreement["precomputed_vs_dmplab_max_rel"],
                None,
            ),
        ]
    if "cartesian" in wl:
        dc_err = dmplab_cart_json["errors"]
        mpc_err = cart_err["movement_primitives"]
        rows_spec += [
            (
                "cartesian fit",
                "movement_primitives CartesianDMP.imitate",
                "mpc_fit",
                "fit_cartesian",
                "dmplab_cartesian_fit",
                mpc_err,
                dc_err["abm4"],
            ),
            (
                "cartesian rollout",
                "movement_primitives CartesianDMP.open_loop (rk4-cython)",
                "mpc_rollout",
                "rollout_cartesian Abm4",
                "dmplab_cartesian_rollout_abm4",
                mpc_err,
                dc_err["abm4"],
            ),
            (
                "cartesian rollout",
                "movement_primitives CartesianDMP.open_loop (rk4-cython)",
                "mpc_rollout",
                "rollout_cartesian Rk4",
                "dmplab_cartesian_rollout_rk4",
                mpc_err,
                dc_err["rk4"],
            ),
        ]
    rows = []
    for workload, peer, pk, dname, dk, perr, derr in rows_spec:
        pm, dm = over_rounds(pk), over_rounds(dk)
        per = [m[pk] / m[dk] for m in per_round]
        row = {
            "workload": workload,
            "peer": peer,
            "peer_median_s": pm,
            "dmplab": dname,
            "dmplab_median_s": dm,
            "ratio": pm / dm,
            "ratio_rounds_min": min(per),
            "ratio_rounds_max": max(per),
            "peer_key": pk,
            "dmplab_key": dk,
        }
        if derr is None:
            row["weights_max_rel_diff_vs_dmplab"] = perr
        else:
            keep = [k for k in derr if k.endswith(("_rad", "_mm", "_deg"))]
            row["peer_error"] = {k: perr[k] for k in keep}
            row["dmplab_error"] = {k: derr[k] for k in keep}
            row["dmplab_at_least_as_accurate"] = as_accurate(derr, perr)
        rows.append(row)

    # Table
    head = [
        "workload",
        "peer",
        "peer median",
        "dmplab",
        "dmplab median",
        "ratio (rounds)",
        "error peer mean/max",
        "error dmplab mean/max",
    ]
    lines = []
    for row in rows:
        if "peer_error" in row:
            ep, ed = fmt_err(row["peer_error"]), fmt_err(row["dmplab_error"])
        else:
            ep = f"weights = dmplab to {row['weights_max_rel_diff_vs_dmplab']:.1e} rel."
            ed = "(reference)"
        lines.append(
            [
                row["workload"],
                row["peer"],
                fmt_time(row["peer_median_s"]),
                row["dmplab"],
                fmt_time(row["dmplab_median_s"]),
                f"{row['ratio']:.0f}x ({row['ratio_rounds_min']:.0f}-{row['ratio_rounds_max']:.0f})",
                ep,
                ed,
            ]
        )
    table = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    table += ["| " + " | ".join(cells) + " |" for cells in lines]
    print()
    print("\n".join(table))

    def target(workload, pk, dk):
        r = next(r for r in rows if r["peer_key"] == pk and r["dmplab_key"] == dk)
        return {
            "workload": workload,
            "row": f"{r['peer']} / dmplab {r['dmplab']}",
            "ratio": r["ratio"],
            "target": TARGETS[workload],
            "pass": r["ratio"] >= TARGETS[workload],
        }

    targets = [
        target(name, pk, dk)
        for name, pk, dk in TARGET_ROWS
        if any(r["peer_key"] == pk and r["dmplab_key"] == dk for r in rows)
    ]
    accurate = all(r.get("dmplab_at_least_as_accurate", True) for r in rows)
    print()
    for t in targets:
        print(
            f"target {t['workload']}: {t['ratio']:.0f}x >= {t['target']:.0f}x ({t['row']}): "
            f"{'pass' if t['pass'] else 'MISS'}"
        )
    print(
        f"accuracy: dmplab at least as accurate as every peer on every fit/rollout row "
        f"(mean and max; position and orientation for Cartesian): {'yes' if accurate else 'NO'}"
        + (
            f"; NumPy eq 12 weights = dmplab's to {worst:.1e} relative (naive and precomputed)"
            if worst is not None
            else ""
        )
    )
    if "generalize" in wl:
        extra = (
            f"dmplab generalize without GPR variances: {fmt_time(over_rounds('dmplab_generalize_means_only'))} "
            f"(naive NumPy / that = {over_rounds('numpy_naive') / over_rounds('dmplab_generalize_means_only'):.0f}x); "
            f"dmplab reference_weights (its own naive eq 12): {fmt_time(over_rounds('dmplab_reference_weights'))}"
        )
        print(extra)
    if "cartesian" in wl:
        print(
            "CartesianDMP with its default gains (alpha_y 25, beta_y 6.25): "
            + fmt_err(cart_err["movement_primitives (alpha_y 25, beta_y 6.25)"])
        )
    busy = [m["round"] for m in per_round if not m["idle"]]
    print(
        f"rounds started on a busy machine (< {args.idle_threshold:.0%} idle after waiting "
        f"{args.idle_wait:.0f} s): {busy if busy else 'none'}"
    )
    pools = blas.get("threadpools")
    if isinstance(pools, list):
        desc = ", ".join(
            f"{p['internal_api']} {p['version']} ({p.get('architecture')}) x{p['num_threads']}"
            for p in pools
        )
    else:
        desc = str(pools)
    print(
        f"NumPy {np.__version__}, BLAS thread pools: {desc}; "
        f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')} "
        f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS')} "
        f"MKL_NUM_THREADS={os.environ.get('MKL_NUM_THREADS')}"
    )

    result = {
        "started_utc": started.isoformat(timespec="seconds"),
        "date": f"{started:%Y-%m-%d}",
        "quick": args.quick,
        "rounds": rounds,
        "reps_per_round": reps,
        "machine": machine(),
        "versions": versions(),
        "thread_env": {
            k: os.environ.get(k)
            for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
        },
        "blas": blas,
        "rows": rows,
        "targets": targets,
        "dmplab_at_least_as_accurate": accurate,
        "numpy_agreement": agreement,
        "workloads": wl,
        "errors": {"peers": peer_err, "dmplab": dmplab_err},
        "cartesian_errors": (
            {"peers": cart_err, "dmplab": dmplab_cart_json["errors"]}
            if "cartesian" in wl
            else None
        ),
        "dmplab_generalize": (
            {
                k: dmplab_gen_json[k]
                for k in ("examples_used", "inside_hull", "weights_vs_reference_max_rel")
            }
            if "generalize" in wl
            else None
        ),
        "medians_over_rounds": {
            k: over_rounds(k)
            for k in per_round[0]
            if k not in ("round", "loadavg", "idle_fraction", "waited_s", "idle")
        },
        "per_round": per_round,
        "table_markdown": "\n".join(table),
    }
    text = json.dumps(result, indent=2)
    with open(args.results, "w", encoding="utf-8") as fh:
        fh.write(text)
    print(f"\nresults: {args.results}")
    if args.out:
        with open(args.out, "w", encoding="utf-8") as fh:
            fh.write(text)
        print(f"copy: {args.out}")


if __name__ == "__main__":
    main()
