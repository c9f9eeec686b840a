//! The training data of a GP, validated once: the queries `Q` (flattened, with their ranges,
//! the units of the length scales) and the outputs `y` (centred, Appendix C).

use crate::error::{Error, Result, check_finite, check_len};

/// Validated training queries, flattened row-major.
pub(super) struct QueryData {
    pub(super) dim: usize,
    pub(super) flat: Vec<f64>,
    /// Per-coordinate spread `max - min`, or 1.0 where it is 0 (a single point, or a coordinate
    /// that never varies): the natural unit for length scales.
    pub(super) ranges: Vec<f64>,
}

impl QueryData {
    /// `allow_repeats`: accept identical queries (repeated noisy observations, which the noise
    /// term of eq 35 keeps positive definite) instead of rejecting them.
    pub(super) fn new<Q: AsRef<[f64]>>(queries: &[Q], allow_repeats: bool) -> Result<QueryData> {
        let first = queries
            .first()
            .ok_or(Error::Empty("GPR needs at least one training query"))?;
        let dim = first.as_ref().len();
        if dim == 0 {
            return Err(Error::Empty("query points have no coordinates"));
        }
        let mut flat = Vec::with_capacity(queries.len() * dim);
        for q in queries {
            let q = q.as_ref();
            check_len("queries", dim, q.len())?;
            if let Some(i) = q.iter().position(|v| !v.is_finite()) {
                return Err(Error::NonFinite {
                    field: "queries",
                    index: flat.len() + i,
                    value: q[i],
                });
            }
            flat.extend_from_slice(q);
        }
        if !allow_repeats {
            check_duplicates(&flat, dim)?;
        }
        let mut ranges = Vec::with_capacity(dim);
        for i in 0..dim {
            let (lo, hi) = flat
                .iter()
                .skip(i)
                .step_by(dim)
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                    (lo.min(v), hi.max(v))
                });
            let r = hi - lo;
            if !r.is_finite() {
                return Err(Error::InvalidParameter {
                    name: "queries",
                    value: r,
                    reason: "the spread of a query coordinate overflows f64",
                });
            }
            ranges.push(if r > 0.0 { r } else { 1.0 });
        }
        Ok(QueryData { dim, flat, ranges })
    }

    pub(super) fn len(&self) -> usize {
        self.flat.len() / self.dim
    }
}

/// Rejects exactly coincident queries, which make `K(Q, Q)` singular without noise and are a
/// library error (two examples for one situation). Sort-based, `O(M log M)`.
fn check_duplicates(flat: &[f64], dim: usize) -> Result<()> {
    let m = flat.len() / dim;
    let row = |k: usize| &flat[k * dim..(k + 1) * dim];
    let mut order: Vec<usize> = (0..m).collect();
    // `+ 0.0` maps -0.0 to +0.0 so that total_cmp agrees with `==` (distance 0).
    let cmp = |a: usize, b: usize| {
        row(a)
            .iter()
            .zip(row(b))
            .map(|(x, y)| (x + 0.0).total_cmp(&(y + 0.0)))
            .find(|o| o.is_ne())
            .unwrap_or(std::cmp::Ordering::Equal)
    };
    order.sort_by(|&a, &b| cmp(a, b));
    for w in order.windows(2) {
        if cmp(w[0], w[1]).is_eq() {
            return Err(Error::DuplicateQuery {
                first: w[0].min(w[1]),
                second: w[0].max(w[1]),
            });
        }
    }
    Ok(())
}

/// Validated outputs: mean, spread and centred values.
pub(super) struct Outputs {
    pub(super) mean: f64,
    /// Standard deviation, or 1.0 for constant outputs.
    pub(super) scale: f64,
    pub(super) centred: Vec<f64>,
}

impl Outputs {
    pub(super) fn new(y: &[f64], m: usize) -> Result<Outputs> {
        check_len("y", m, y.len())?;
        check_finite("y", y)?;
        let n = m as f64;
        // Summing y/n cannot overflow even for values near f64::MAX.
        let mean: f64 = y.iter().map(|v| v / n).sum();
        let centred: Vec<f64> = y.iter().map(|v| v - mean).collect();
        let peak = centred.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        if !peak.is_finite() {
            return Err(Error::InvalidParameter {
                name: "y",
                value: peak,
                reason: "the spread of the outputs overflows f64",
            });
        }
        let sd = if peak > 0.0 {
            peak * (centred.iter().map(|v| (v / peak).powi(2)).sum::<f64>() / n).sqrt()
        } else {
            0.0
        };
        let scale = if sd.is_normal() { sd } else { 1.0 };
        Ok(Outputs {
            mean,
            scale,
            centred,
        })
    }
}
