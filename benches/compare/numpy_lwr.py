"""Plain NumPy implementation of eq (12) of Ude et al. (2010), for the peer comparison.

Locally weighted regression of the DMP shape weights for a query q:

    w(q) = argmin_w  sum_k K(d(q, q_k)) || X_k w - f_k ||^2
         = (sum_k K_k X_k^T X_k)^(-1) sum_k K_k X_k^T f_k            (normal equations)

with everything built here from the raw example samples, independently of dmplab:

- X_k: rows of eq (6), x Psi_i(x) / sum_j Psi_j(x), at the phase x = exp(-alpha_x (t - t_1) / tau_k)
  of each sample of example k; Gaussians with the centres and widths of footnote 1,
  c_i = exp(-alpha_x (i-1)/(N-1)), h_i = 2 / (c_{i+1} - c_i)^2, h_N = h_{N-1}.
- f_k: targets of eq (4) in dmplab's default "own-goal" reading (crates/dmp/src/regression/lwr/,
  docs/ARCHITECTURE.md): each example's OWN goal g_k = y_k(t_T) and duration tau_k = t_T - t_1,
  f = tau_k^2 y'' + alpha_z tau_k y' - alpha_z beta_z (g_k - y).
- K_k: tricube kernel of eq (13) of the metric of eqs (14)-(15), d = ||(q - q_k) / a||,
  a_i = c s_i, s_i the largest nearest non-zero gap of the example queries along dimension i
  (dmplab's reading of eq 15; on the 5 x 5 grid it is the grid step 0.1), c = 2.2.

Two variants, both answering the whole query (kernel weights + solve):

- `naive_weights`: builds the weighted design over ALL samples of the examples inside the
  kernel support at query time, forms the normal equations and solves them.
- `PrecomputedLwr.weights`: X_k^T X_k and X_k^T f_k per example are computed once (for the
  own-goal reading f_k does not depend on the query), a query sums them with the kernel
  weights and solves the N x N system.

Run `python numpy_lwr.py EXPORT.json` on the output of `dmplab-compare generalize --export` to
check both against dmplab's answer.
"""

import json
import sys

import numpy as np


def load(path):
    """Reads the library exported by `dmplab-compare generalize --export` into NumPy arrays."""
    with open(path, encoding="utf-8") as fh:
        doc = json.load(fh)
    dofs = doc["dofs"]
    examples = []
    for e in doc["examples"]:
        t = np.asarray(e["times"], dtype=float)
        shape = (len(t), dofs)
        examples.append(
            {
                "query": np.asarray(e["query"], dtype=float),
                "t": t,
                "y": np.asarray(e["positions"], dtype=float).reshape(shape),
                "yd": np.asarray(e["velocities"], dtype=float).reshape(shape),
                "ydd": np.asarray(e["accelerations"], dtype=float).reshape(shape),
            }
        )
    doc["examples_np"] = examples
    doc["queries_np"] = np.array([e["query"] for e in examples])
    return doc


def basis(n, alpha_x):
    """Footnote 1: centres evenly spaced in time over [0, tau], widths from the spacing."""
    c = np.exp(-alpha_x * np.arange(n) / (n - 1))
    h = np.empty(n)
    h[:-1] = 2.0 / np.diff(c) ** 2
    h[-1] = h[-2]
    return c, h


def design(x, c, h):
    """Rows of eq (6) at phases x: x Psi_i(x) / sum_j Psi_j(x), shape (len(x), N)."""
    psi = np.exp(-h[None, :] * (x[:, None] - c[None, :]) ** 2)
    return psi * (x / psi.sum(axis=1))[:, None]


def targets(ex, alpha_z, beta_z):
    """Eq (4) with the example's own goal and tau (own-goal reading), shape (T, D)."""
    tau = ex["t"][-1] - ex["t"][0]
    g = ex["y"][-1]
    return tau * tau * ex["ydd"] + alpha_z * tau * ex["yd"] - alpha_z * beta_z * (g - ex["y"])


def phases(ex, alpha_x):
    tau = ex["t"][-1] - ex["t"][0]
    return np.exp(-alpha_x * (ex["t"] - ex["t"][0]) / tau)


def spacing(queries):
    """Per dimension: the largest nearest non-zero coordinate gap (None without spacing)."""
    out = []
    for i in range(queries.shape[1]):
        v = np.unique(queries[:, i])
        if len(v) < 2:
            out.append(None)
            continue
        gaps = np.diff(v)
        left = np.concatenate(([np.inf], gaps))
        right = np.concatenate((gaps, [np.inf]))
        out.append(float(np.max(np.minimum(left, right))))
    return out


def inverse_scales(queries, bandwidth):
    return np.array([0.0 if s is None else 1.0 / (bandwidth * s) for s in spacing(queries)])


def kernel_weights(q, queries, inv_scale):
    """Tricube of eq (13) of the distance of eq (14); returns (indices in the support, K)."""
    d = np.sqrt((((queries - q[None, :]) * inv_scale[None, :]) ** 2).sum(axis=1))
    a = np.minimum(d, 1.0)
    k = (1.0 - a**3) ** 3
    idx = np.nonzero(k > 0.0)[0]
    return idx, k[idx]


def naive_weights(doc, q, inv_scale, c, h):
    """Eq (12) from the raw samples: weighted design over every sample of every example in the
    kernel support, normal equations, solve. Returns the weights DOF-major, shape (D, N)."""
    g = doc["gains"]
    ex = doc["examples_np"]
    idx, kw = kernel_weights(q, doc["queries_np"], inv_scale)
    xs = np.concatenate([design(phases(ex[k], g["alpha_x"]), c, h) for k in idx])
    fs = np.concatenate([targets(ex[k], g["alpha_z"], g["beta_z"]) for k in idx])
    s = np.concatenate([np.full(len(ex[k]["t"]), w) for k, w in zip(idx, kw)])
    xw = xs * s[:, None]
    w = np.linalg.solve(xw.T @ xs, xw.T @ fs)
    return w.T


class PrecomputedLwr:
    """Eq (12) from per-example statistics X_k^T X_k and X_k^T f_k computed once."""

    def __init__(self, doc, c, h):
        g = doc["gains"]
        self.queries = doc["queries_np"]
        grams, rhs = [], []
        for ex in doc["examples_np"]:
            x = design(phases(ex, g["alpha_x"]), c, h)
            grams.append(x.T @ x)
            rhs.append(x.T @ targets(ex, g["alpha_z"], g["beta_z"]))
        self.grams = np.stack(grams)  # (K, N, N)
        self.rhs = np.stack(rhs)  # (K, N, D)

    def weights(self, q, inv_scale):
        idx, kw = kernel_weights(q, self.queries, inv_scale)
        a = np.tensordot(kw, self.grams[idx], axes=1)
        b = np.tensordot(kw, self.rhs[idx], axes=1)
        return np.linalg.solve(a, b).T


def setup(doc):
    """Everything that does not depend on the query, and the checks of the inputs against the
    exported library: returns (q, inv_scale, c, h, precomputed, checks)."""
    g = doc["gains"]
    c, h = basis(doc["n_basis"], g["alpha_x"])
    inv_scale = inverse_scales(doc["queries_np"], doc["bandwidth"])
    q = np.asarray(doc["query"], dtype=float)
    idx, kw = kernel_weights(q, doc["queries_np"], inv_scale)
    exported = np.array(doc["kernel_weights"], dtype=float)
    checks = {
        "basis_centers_max_rel": rel(np.asarray(doc["basis"]["centers"]), c),
        "basis_widths_max_rel": rel(np.asarray(doc["basis"]["widths"]), h),
        "kernel_support_same": bool(np.array_equal(exported[:, 0].astype(int), idx)),
        "kernel_weights_max_rel": rel(exported[:, 1], kw) if len(idx) == len(exported) else None,
        "examples_used": len(idx),
    }
    return q, inv_scale, c, h, PrecomputedLwr(doc, c, h), checks


def rel(reference, x):
    """max |x - reference| / max |reference|."""
    reference = np.asarray(reference, dtype=float).ravel()
    x = np.asarray(x, dtype=float).ravel()
    return float(np.max(np.abs(x - reference)) / np.max(np.abs(reference)))


def agreement(doc):
    """Both NumPy variants against dmplab's generalized weights (and dmplab's own reference)."""
    q, inv_scale, c, h, pre, checks = setup(doc)
    n, d = doc["n_basis"], doc["dofs"]
    dmplab = np.asarray(doc["weights"]).reshape(d, n)
    naive = naive_weights(doc, q, inv_scale, c, h)
    fast = pre.weights(q, inv_scale)
    checks.update(
        {
            "naive_vs_dmplab_max_rel": rel(dmplab, naive),
            "precomputed_vs_dmplab_max_rel": rel(dmplab, fast),
            "naive_vs_precomputed_max_rel": rel(naive, fast),
            "dmplab_reference_vs_dmplab_max_rel": rel(dmplab, doc["reference_weights"]),
        }
    )
    return checks


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: numpy_lwr.py EXPORT.json  (from dmplab-compare generalize --export)")
    print(json.dumps(agreement(load(sys.argv[1])), indent=2))
