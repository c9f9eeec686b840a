"""The peer side of the comparison: movement_primitives, pydmps and NumPy eq (12).

Workloads (the dmplab side is `dmplab-compare`, same data and sizes):

1. fit one 7-DOF minimum-jerk demonstration, 1000 samples over 1 s, N = 50 basis functions:
   movement_primitives `DMP.imitate(T, Y)`, pydmps `DMPs_discrete.imitate_path(Y.T)`. Both
   take positions only and differentiate numerically (np.gradient / np.diff).
2. open-loop rollout of that DMP, 1000 steps of 1 ms: `DMP.open_loop()` (its default
   integrator, "rk4-cython", and its fastest, "euler-cython") and `DMPs_discrete.rollout()`
   (semi-implicit Euler, the only integrator pydmps has).
3. reproduction error of 1 + 2 against the analytic minimum-jerk movement: per-joint absolute
   position error at each output sample's own time, mean over samples x DOFs and max (rad).
4. one generalization query: `numpy_lwr.py` (naive from raw samples, and precomputed).
5. Cartesian: movement_primitives `CartesianDMP.imitate(T, Y)` on the pose demonstration of
   `crates/dmp/benches/cartesian.rs` (1000 samples over 1 s, position + quaternion w, x, y, z,
   exported by `dmplab-compare cartesian --export`), N = 50, and `CartesianDMP.open_loop()`,
   1000 steps of 1 ms; errors against the analytic pose path at the rollout's time stamps:
   position (mm, Euclidean) and orientation (deg, rotation angle `2 acos |<q, q_ref>|`).

Configuration, from reading the installed sources:

- movement_primitives 0.9.1 `DMP(n_dims=7, execution_time=1.0, dt=0.001,
  n_weights_per_dim=50, alpha_y=12, beta_y=3)`. Its transformation system is
  `tau^2 y'' = alpha_y (beta_y (g - y) - tau y') + f`, the same as dmplab's eq (25)-(26), so
  alpha_y = alpha_z = 12 and beta_y = beta_z = 3 match dmplab's gains (its defaults are 25 and
  6.25). Its canonical-system constant is fixed by the library (the phase reaches 0.01 at
  t = tau, alpha = ln 100 = 4.61; dmplab's alpha_x = 2), basis overlap 0.8 (library default).
  Time alignment: `open_loop` returns T = arange(0, 1 + dt, dt) (1001 samples) and Y[i] is
  the state at T[i], Y[0] the start. Its RK4 evaluates the forcing term of the step from
  T[i-1] to T[i] at the phases of T[i], T[i] + dt/2, T[i] + dt (one step ahead).
- pydmps 0.2 `DMPs_discrete(n_dmps=7, n_bfs=50, dt=0.001, ay=12, ax=2)` (by = ay / 4 = 3 by
  default): the same gains as dmplab (its defaults are ay = 25, ax = 1). Its run time is fixed
  at 1 s, so `imitate_path` resamples the demonstration to 1000 points t = 0, 1 ms, ...,
  999 ms (linear interpolation), and `rollout()` makes 1000 steps. Time alignment: row i of
  the rollout is the state AFTER step i + 1, i.e. at t = (i + 1) dt (the start is not
  returned). Its weights come from per-basis weighted regression (not a joint least squares).

- movement_primitives 0.9.1 `CartesianDMP(execution_time=1.0, dt=0.001,
  n_weights_per_dim=50, alpha_y=12, beta_y=3)`, everything else at the library's defaults
  (int_dt = 0.001 = dt, smooth_scaling False, overlap 0.8, canonical alpha ln 100;
  `imitate` without regularization, `open_loop()` with its default step functions, "rk4-cython"
  for the position and the Cython quaternion integrator). Its quaternion transformation system
  is `tau^2 eta' = alpha_y (beta_y 2 log(g q*) - tau eta) + f`, the form dmplab's Cartesian DMP
  uses, so the same gains apply (its defaults, 25 / 6.25, are also run for the accuracy).
  `open_loop` returns T = arange(0, 1 + dt, dt), 1001 samples, Y[0] the start.

The peers' default gains are also run, for the accuracy only (`errors_default_gains`).
"""

import json
import sys
import time

import numpy as np

DOFS = 7
SAMPLES = 1000
N_BASIS = 50
DT = 0.001
ALPHA_Z, BETA_Z, ALPHA_X = 12.0, 3.0, 2.0

Y0 = np.array([0.1 * d - 0.3 for d in range(DOFS)])
GOAL = np.array([np.sin(0.7 * d) + 0.5 for d in range(DOFS)])


def minimum_jerk(t):
    """The analytic demonstration (dmp::minimum_jerk, duration 1 s) at times t."""
    s = np.clip(np.asarray(t, dtype=float) / 1.0, 0.0, 1.0)[:, None]
    return Y0 + (GOAL - Y0) * (10.0 * s**3 - 15.0 * s**4 + 6.0 * s**5)


def demonstration():
    """Times (1000 samples over [0, 1] s) and positions (1000 x 7) of the demonstration."""
    t = np.arange(SAMPLES) / (SAMPLES - 1)
    return t, minimum_jerk(t)


def error(times, positions):
    e = np.abs(np.asarray(positions) - minimum_jerk(times))
    return {
        "mean_rad": float(e.mean()),
        "max_rad": float(e.max()),
        "samples": len(times),
        "t_first": float(times[0]),
        "t_last": float(times[-1]),
    }


def time_calls(fn, reps, warmup=1):
    """Per-call wall times (s) of `reps` calls after `warmup` untimed calls."""
    for _ in range(warmup):
        fn()
    out = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


# --- movement_primitives -------------------------------------------------------------------


class MovementPrimitives:
    name = "movement_primitives"

    def __init__(self, alpha_y=ALPHA_Z, beta_y=BETA_Z):
        from movement_primitives.dmp import DMP

        self.T, self.Y = demonstration()
        self.dmp = DMP(
            n_dims=DOFS,
            execution_time=1.0,
            dt=DT,
            n_weights_per_dim=N_BASIS,
            alpha_y=alpha_y,
            beta_y=beta_y,
        )
        self.fit()

    def fit(self):
        self.dmp.imitate(self.T, self.Y)

    def rollout(self, step_function="rk4-cython"):
        return self.dmp.open_loop(step_function=step_function)

    def errors(self):
        out = {}
        for sf in ("rk4-cython", "euler-cython"):
            t, y = self.rollout(sf)
            out[sf] = error(t, y)
        return out


# --- pydmps -------------------------------------------------------------------------------


class Pydmps:
    name = "pydmps"

    def __init__(self, ay=ALPHA_Z, ax=ALPHA_X):
        import pydmps

        _, y = demonstration()
        self.y_des = np.ascontiguousarray(y.T)
        self.dmp = pydmps.DMPs_discrete(
            n_dmps=DOFS, n_bfs=N_BASIS, dt=DT, ay=np.full(DOFS, float(ay)), ax=ax
        )
        self.fit()

    def fit(self):
        self.dmp.imitate_path(y_des=self.y_des)

    def rollout(self):
        return self.dmp.rollout()

    def errors(self):
        y, _, _ = self.rollout()
        after = (np.arange(len(y)) + 1) * DT  # row i = state after step i + 1
        before = np.arange(len(y)) * DT  # the other reading, for reference
        return {
            "euler": error(after, y),
            "euler_if_row_i_were_t_i_dt": error(before, y),
        }


def peer_errors():
    """Reproduction errors of fit + rollout, with dmplab's gains and with the peers' defaults."""
    return {
        "movement_primitives": MovementPrimitives().errors(),
        "pydmps": Pydmps().errors(),
        "errors_default_gains": {
            "movement_primitives (alpha_y 25, beta_y 6.25)": MovementPrimitives(
                25.0, 6.25
            ).errors(),
            "pydmps (ay 25, by 6.25, ax 1)": Pydmps(25.0, 1.0).errors(),
        },
    }


# --- movement_primitives CartesianDMP --------------------------------------------------------


def load_pose_export(path):
    with open(path, encoding="utf-8") as fh:
        doc = json.load(fh)
    demo, ref = doc["demonstration"], doc["reference"]
    T = np.asarray(demo["times"])
    Y = np.hstack(
        (np.asarray(demo["positions"]).reshape(-1, 3), np.asarray(demo["quaternions"]))
    )
    ref_t = np.asarray(ref["times"])
    ref_y = np.hstack(
        (np.asarray(ref["positions"]).reshape(-1, 3), np.asarray(ref["quaternions"]))
    )
    return doc, T, Y, ref_t, ref_y


def pose_error(times, y, ref_t, ref_y):
    """Position (mm) and rotation angle (deg) errors of poses y (n x 7, quaternion w, x, y, z)
    against the reference poses at the same time stamps."""
    if len(times) != len(ref_t) or not np.allclose(times, ref_t, atol=1e-9):
        raise ValueError(
            f"rollout times ({len(times)}, {times[0]}..{times[-1]}) are not the reference's "
            f"({len(ref_t)}, {ref_t[0]}..{ref_t[-1]})"
        )
    dp = np.linalg.norm(y[:, :3] - ref_y[:, :3], axis=1) * 1e3
    q = y[:, 3:] / np.linalg.norm(y[:, 3:], axis=1)[:, None]
    dot = np.clip(np.abs(np.sum(q * ref_y[:, 3:], axis=1)), 0.0, 1.0)
    da = np.degrees(2.0 * np.arccos(dot))
    return {
        "position_mean_mm": float(dp.mean()),
        "position_max_mm": float(dp.max()),
        "angle_mean_deg": float(da.mean()),
        "angle_max_deg": float(da.max()),
        "samples": len(times),
        "t_first": float(times[0]),
        "t_last": float(times[-1]),
    }


class MovementPrimitivesCartesian:
    name = "movement_primitives CartesianDMP"

    def __init__(self, export_path, alpha_y=ALPHA_Z, beta_y=BETA_Z):
        from movement_primitives.dmp import CartesianDMP

        doc, self.T, self.Y, self.ref_t, self.ref_y = load_pose_export(export_path)
        self.dmp = CartesianDMP(
            execution_time=float(self.T[-1] - self.T[0]),
            dt=doc["dt"],
            n_weights_per_dim=doc["n_basis"],
            alpha_y=alpha_y,
            beta_y=beta_y,
        )
        self.fit()

    def fit(self):
        self.dmp.imitate(self.T, self.Y)

    def rollout(self):
        return self.dmp.open_loop()

    def errors(self):
        t, y = self.rollout()
        return pose_error(t, y, self.ref_t, self.ref_y)


def cartesian_errors(export_path):
    """Reproduction errors of the CartesianDMP, with dmplab's gains and with its defaults."""
    return {
        "movement_primitives": MovementPrimitivesCartesian(export_path).errors(),
        "movement_primitives (alpha_y 25, beta_y 6.25)": MovementPrimitivesCartesian(
            export_path, 25.0, 6.25
        ).errors(),
    }


# --- NumPy eq (12) ------------------------------------------------------------------------


class NumpyLwr:
    name = "numpy eq (12)"

    def __init__(self, export_path):
        import numpy_lwr

        self.m = numpy_lwr
        self.doc = numpy_lwr.load(export_path)
        self.q, self.inv_scale, self.c, self.h, self.pre, _ = numpy_lwr.setup(self.doc)

    def naive(self):
        return self.m.naive_weights(self.doc, self.q, self.inv_scale, self.c, self.h)

    def precomputed(self):
        return self.pre.weights(self.q, self.inv_scale)

    def agreement(self):
        return self.m.agreement(self.doc)


def blas_info():
    """NumPy's BLAS/LAPACK as built and the thread pools loaded at run time."""
    info = {"numpy": np.__version__}
    try:
        cfg = np.show_config(mode="dicts")
        deps = cfg.get("Build Dependencies", {})
        info["build"] = {
            k: {f: deps[k].get(f) for f in ("name", "version", "openblas configuration")}
            for k in ("blas", "lapack")
            if k in deps
        }
    except Exception as e:  # older NumPy: no mode="dicts"
        info["build"] = f"unavailable: {e}"
    try:
        from threadpoolctl import threadpool_info

        info["threadpools"] = [
            {
                k: p.get(k)
                for k in (
                    "internal_api",
                    "version",
                    "num_threads",
                    "threading_layer",
                    "architecture",
                    "filepath",
                )
            }
            for p in threadpool_info()
        ]
    except Exception as e:
        info["threadpools"] = f"unavailable: {e}"
    return info


if __name__ == "__main__":
    # Standalone: python peers.py errors | blas
    what = sys.argv[1] if len(sys.argv) > 1 else "errors"
    print(json.dumps(peer_errors() if what == "errors" else blas_info(), indent=2))
