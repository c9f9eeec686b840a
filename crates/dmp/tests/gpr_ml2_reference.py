#!/usr/bin/env python3
"""Reference ML-II optima for `gpr_ml2_reference.rs`, computed with SciPy's L-BFGS-B.

Regenerate the numbers hard-coded in the Rust test with

    pip install scipy numpy
    python3 crates/dmp/tests/gpr_ml2_reference.py

The datasets are defined identically in the Rust test: the elbow-up inverse kinematics of the
paper's 2R arm (l1 = l2 = 0.6 m, base at the origin) at reaching targets, on the 5 x 9 grid of
the reaching study (0.1 m over (0.2, -0.5)-(0.6, 0.3) m) and at 45 scattered targets drawn by a
64-bit LCG (Knuth's MMIX constants) over the same area. Outputs are exact (noise-free) joint
angles, the case where ML-II must not invent noise.

The model is the one of `dmp::Gp`: outputs centred by their mean, covariance
`sf^2 exp(-1/2 sum_i (q_i - q'_i)^2 / l_i^2) + sn^2 I` (eq 37 in product form, eq 35), log
marginal likelihood in the outputs' units (Rasmussen & Williams eq 2.30), maximized over the
log-hyperparameters inside the same box as `dmp`'s search: sf in [1e-3, 1e2] output sds, l_i in
[1e-2, 1e2] coordinate ranges, sn in [NOISE_FLOOR, 1] output sds (`NoiseModel::Fitted`), or
sn pinned at NOISE_FLOOR output sds (`NoiseModel::Exact`). The optimum is the best of many
starts (a grid of length-scale and noise starts plus random ones from a fixed seed).
"""

import math

import numpy as np
from scipy.optimize import minimize

# Lower bound of the noise sd relative to the output sd; must equal dmp's
# `GpFitOptions::default().min_noise_sd_rel`.
NOISE_FLOOR = 1e-6
L1 = L2 = 0.6


def ik(x, y):
    r2 = x * x + y * y
    c2 = (r2 - L1 * L1 - L2 * L2) / (2.0 * L1 * L2)
    s2 = math.sqrt(1.0 - c2 * c2)
    q2 = math.atan2(s2, c2)
    q1 = math.atan2(y, x) - math.atan2(L2 * s2, L1 + L2 * c2)
    return q1, q2


def grid_targets():
    return [(0.2 + 0.1 * i, -0.5 + 0.1 * j) for i in range(5) for j in range(9)]


def scattered_targets(count=45, seed=7):
    state = seed
    mask = (1 << 64) - 1

    def uniform():
        nonlocal state
        state = (state * 6364136223846793005 + 1442695040888963407) & mask
        return (state >> 11) / float(1 << 53)

    out = []
    for _ in range(count):
        x = 0.2 + 0.4 * uniform()
        y = -0.5 + 0.8 * uniform()
        out.append((x, y))
    return out


def neg_lml(theta, q, y):
    """-ln p(y | Q, theta) and its gradient, theta = [ln sf, ln l_1..l_n, ln sn]."""
    n, dim = q.shape
    sf2 = math.exp(2 * theta[0])
    inv_l2 = np.exp(-2 * theta[1 : 1 + dim])
    sn2 = math.exp(2 * theta[1 + dim])
    diff2 = (q[:, None, :] - q[None, :, :]) ** 2
    kf = sf2 * np.exp(-0.5 * (diff2 * inv_l2).sum(-1))
    k = kf + sn2 * np.eye(n)
    try:
        l = np.linalg.cholesky(k)
    except np.linalg.LinAlgError:
        return 1e25, np.zeros_like(theta)
    alpha = np.linalg.solve(l.T, np.linalg.solve(l, y))
    f = 0.5 * y @ alpha + np.log(np.diag(l)).sum() + 0.5 * n * math.log(2 * math.pi)
    kinv = np.linalg.solve(l.T, np.linalg.solve(l, np.eye(n)))
    w = np.outer(alpha, alpha) - kinv
    g = np.empty_like(theta)
    g[0] = -0.5 * np.sum(w * 2 * kf)
    for i in range(dim):
        g[1 + i] = -0.5 * np.sum(w * kf * diff2[:, :, i] * inv_l2[i])
    g[1 + dim] = -0.5 * np.trace(w) * 2 * sn2
    return f, g


def optimum(targets, output, exact):
    q = np.array(targets)
    y_raw = np.array([ik(x, y)[output] for x, y in targets])
    y = y_raw - y_raw.mean()
    sd = math.sqrt((y * y).mean())
    ranges = q.max(0) - q.min(0)
    dim = q.shape[1]
    lo = [math.log(1e-3 * sd)] + [math.log(1e-2 * r) for r in ranges] + [math.log(NOISE_FLOOR * sd)]
    hi = [math.log(1e2 * sd)] + [math.log(1e2 * r) for r in ranges] + [math.log(sd)]
    if exact:
        hi[-1] = lo[-1]
    bounds = list(zip(lo, hi))
    starts = []
    for lf in [0.25, 0.5, 1.0, 2.0, 4.0]:
        for nf in [1e-1, 1e-3, 1e-5]:
            starts.append([math.log(sd)] + [math.log(lf * r) for r in ranges] + [math.log(max(nf, NOISE_FLOOR) * sd)])
    rng = np.random.default_rng(0)
    for _ in range(60):
        starts.append([rng.uniform(a, b) for a, b in bounds])
    starts = [np.clip(x0, lo, hi) for x0 in starts]
    best = None
    for x0 in starts:
        res = minimize(neg_lml, np.array(x0), args=(q, y), jac=True, method="L-BFGS-B",
                       bounds=bounds, options={"maxiter": 2000, "ftol": 1e-15, "gtol": 1e-10})
        if best is None or res.fun < best.fun:
            best = res
    return -best.fun, best.x


def main():
    for name, targets in [("grid", grid_targets()), ("scattered", scattered_targets())]:
        for exact in [False, True]:
            for output in [0, 1]:
                lml, theta = optimum(targets, output, exact)
                mode = "exact" if exact else "fitted"
                print(f"{name} {mode} q{output + 1}: lml = {lml:.6f}  theta = "
                      f"{np.array2string(theta, precision=4)}  noise sd = {math.exp(theta[-1]):.3e} rad")


if __name__ == "__main__":
    main()
