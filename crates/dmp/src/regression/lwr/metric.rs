//! The kernel of locally weighted regression (eq 13), its metric (eq 14) and the metric's
//! scales (eq 15).

use super::axis_neighbours::axis_neighbour_spacing;
use crate::error::{Error, Result};

/// Relative tolerance under which two query coordinates count as the same value: `1e-9` of the
/// coordinate's magnitude (the larger of its largest absolute value and its spread). Coordinates
/// computed by different arithmetic (a target from forward kinematics, a grid from `lo + k h`)
/// agree only to a few ulps; without merging them, two examples 7e-15 apart count as a gap.
pub const COORDINATE_TOLERANCE: f64 = 1e-9;

/// The tricube kernel of eq (13): `(1 - |d|^3)^3` for `|d| < 1`, else 0. Finite support and
/// continuous first and second derivatives, so the generalized parameters are twice
/// continuously differentiable in the query.
#[inline]
pub fn tricube(d: f64) -> f64 {
    let a = d.abs();
    if a < 1.0 {
        let u = 1.0 - a * a * a;
        u * u * u
    } else {
        0.0
    }
}

/// `(lo, hi)`, the smallest and largest value of coordinate `dim` (`None` without queries).
fn coordinate_range(queries: &[Vec<f64>], dim: usize) -> Option<(f64, f64)> {
    let mut values = queries.iter().map(|q| q[dim]);
    let first = values.next()?;
    Some(values.fold((first, first), |(lo, hi), v| (lo.min(v), hi.max(v))))
}

/// The absolute tolerance under which two values of coordinate `dim` count as the same:
/// [`COORDINATE_TOLERANCE`] times the larger of the coordinate's largest absolute value and its
/// spread (0 without queries).
pub(crate) fn coordinate_tolerance(queries: &[Vec<f64>], dim: usize) -> f64 {
    coordinate_range(queries, dim).map_or(0.0, |(lo, hi)| {
        COORDINATE_TOLERANCE * lo.abs().max(hi.abs()).max(hi - lo)
    })
}

/// `hi - lo` of coordinate `dim`, or `None` when every value agrees up to round-off
/// ([`coordinate_tolerance`]).
fn coordinate_spread(queries: &[Vec<f64>], dim: usize) -> Option<f64> {
    let (lo, hi) = coordinate_range(queries, dim)?;
    (hi - lo > coordinate_tolerance(queries, dim)).then_some(hi - lo)
}

/// The distinct values of coordinate `dim`, sorted, with values closer than
/// [`COORDINATE_TOLERANCE`] (relative) to their predecessor merged into one, represented by
/// their median (a member of the cluster: coordinates that agree exactly keep their value bit
/// for bit, so a clean grid gets exactly the gaps it had before merging).
fn distinct_values(queries: &[Vec<f64>], dim: usize) -> Vec<f64> {
    let mut values: Vec<f64> = queries.iter().map(|q| q[dim]).collect();
    values.sort_by(f64::total_cmp);
    let tol = coordinate_tolerance(queries, dim);
    let mut merged: Vec<f64> = Vec::new();
    let mut start = 0;
    for end in 1..=values.len() {
        if end == values.len() || values[end] - values[end - 1] > tol {
            merged.push(values[(start + end - 1) / 2]);
            start = end;
        }
    }
    merged
}

/// Per-dimension spacing of the example queries: `max_j min_k |q_{j,i} - q_{k,i}|` over pairs
/// whose coordinates differ (beyond round-off, [`COORDINATE_TOLERANCE`]).
///
/// Eq (15) read literally takes the minimum over all k, including examples that share the
/// coordinate (every example shares its own, and on a grid many share each row), which gives 0
/// and an undefined metric. We read it as the largest *nearest non-zero* coordinate gap: on a
/// regular grid with spacing s along dimension i it is s, so `a_i = c s` and `c` counts grid
/// spacings, which is what makes the paper's `c ~ 2.2` and "about 4^n active examples"
/// consistent. A dimension along which all examples agree has no spacing: `None` (the metric
/// then ignores it; such a library cannot tell queries apart along it anyway).
///
/// This is the grid reading only: on scattered or noisy queries every coordinate is distinct
/// and the gaps shrink to the noise or like `1/M` instead of `M^(-1/n)`. [`query_scales`]
/// reads the gap along each axis in the full query space instead.
pub fn coordinate_spacing(queries: &[Vec<f64>], dim: usize) -> Option<f64> {
    let values = distinct_values(queries, dim);
    if values.len() < 2 {
        return None;
    }
    let gaps: Vec<f64> = values.windows(2).map(|w| w[1] - w[0]).collect();
    // Each distinct value's nearest distinct neighbour; the ends have one side only.
    let mut spacing: f64 = 0.0;
    for (u, _) in values.iter().enumerate() {
        let left = if u > 0 { gaps[u - 1] } else { f64::INFINITY };
        let right = if u < gaps.len() {
            gaps[u]
        } else {
            f64::INFINITY
        };
        spacing = spacing.max(left.min(right));
    }
    Some(spacing)
}

/// At most this many refinements of the frame in which [`query_scales`] decides which
/// neighbours lie mostly along which axis (each is one sweep per dimension; the frame settles
/// after a few on the libraries in the tests, after one on a grid).
const MAX_FRAME_ITERATIONS: usize = 16;

/// The per-dimension scales of eq (15) without the bandwidth (`a_i / c`), for grids and for
/// scattered queries alike: along each axis the gap to each example's nearest neighbour in the
/// direction of that axis, its largest value over the examples,
/// stretched by the same factor `h >= 1` in every dimension so that every example has a
/// neighbour within one unit.
///
/// # Why
/// Eq (15) makes `c` count spacings: `a_i = c s_i` with `s_i = max_j min_k |q_{j,i} - q_{k,i}|`
/// the largest nearest coordinate gap ([`coordinate_spacing`]), so that with `c > 1` every
/// example's nearest neighbours along each axis lie in the kernel support, and so does the
/// midpoint between any two neighbours. That reading needs examples to share coordinates (a
/// grid). Off a grid, the gap between the sorted values of *one* coordinate measures two
/// examples that are far apart in the others: on scattered queries every coordinate is
/// distinct and the gaps shrink like `1/M` instead of `M^(-1/n)`; on a grid seen through noise
/// (queries from vision) every row's values scatter by the noise, so each axis's gap is a few
/// noise deviations, and which axis gets the smallest is chance. Measured on the CB-i seed
/// library taught through the pixel noise (5 x 5 grid, 3.4 x 5.7 cm spacing, a few mm of
/// noise): gaps of 5.9, 2.0 and 7.4 mm for x, y, z, so even after a common stretch the y scale
/// was 1.4 cm against a 5.7 cm grid spacing, and every midpoint between two y-neighbours lay at
/// distance 1.6-1.7 from every example at c = 1.2 (outside the support).
///
/// The neighbour that eq (15)'s gap stands for is j's neighbour *along axis i*; on a grid it is
/// the example at the nearest coordinate value of j's row. In the full space it is j's nearest
/// neighbour among the examples that lie mostly along axis i from j (the largest component of
/// the displacement is the i-th), and `s_i` is the largest of those neighbours' distances along
/// i over the examples. On a tensor grid this is the grid reading bit for bit; on a noisy grid
/// it is the grid spacing plus a little noise, whatever the noise; on uniformly scattered
/// queries it is the typical neighbour distance, `M^(-1/n)`-like. A coordinate that varies only
/// by the scatter around a plane (the height of objects on a table, seen through noise) gets
/// the largest of its own differences to neighbours mostly along it, which is of the order of
/// its whole spread and never a spacing between rows that do not exist; if no example has a
/// neighbour mostly along it, its scale is its spread (`hi - lo`), so that a query within the
/// examples' own scatter along it is at most one unit from them there.
///
/// "Mostly along" needs a common unit for the axes (the frame). The scales themselves are the
/// natural one: the rule is applied until the scales are their own frame (a fixed point, at
/// most 16 refinements). The start is a common frame, every axis as wide as the widest
/// coordinate spread, so that no axis claims neighbours merely because its spread is small:
/// starting from each coordinate's own spread instead, a coordinate that varies only by the
/// noise (its spread a few noise deviations, so a neighbour's noise in it looks large) claims
/// the neighbours that lie along the grid axes, and the fixed point reached from there has the
/// grid axes' scales at two to five grid steps. From the common frame an axis gets a finer unit
/// only by having neighbours mostly along it, and each refinement also corrects the ratio
/// between the grid axes (a 5 x 9 grid gets equal spacings). The result takes its values from
/// the examples' coordinate differences only; the frame decides which differences. On a tensor
/// grid the frame does not matter (the axis-neighbour rule gives the grid gaps in any frame):
/// the first pass is the fixed point.
///
/// The stretch is the *fill distance* of the examples in the metric of eq (14) with
/// `D = diag(1/s_i)`: `h = max_j min_{k != j} ||D (q_j - q_k)||`, the distance from the most
/// isolated example to its nearest neighbour. On a tensor grid `h = 1` (every example's axis
/// neighbours are one unit away), so the scales are exactly the grid reading (`h` within
/// [`COORDINATE_TOLERANCE`] of 1 counts as 1, so round-off cannot stretch). Off a grid the
/// nearest neighbour mostly along an axis can be up to `sqrt(n)` units away (its other
/// components are at most as large); `s_i max(1, h)` is the smallest isotropic stretch after
/// which every example has a neighbour within distance 1, so `c > 1` again means "every
/// example reaches its nearest neighbour", the meaning `c` has on a grid.
///
/// Cost: two sweeps per dimension for the axis neighbours and one for the fill distance, each
/// `O(M^2 n)` in the worst case and close to `O(M^1.5 n)` for spread-out queries; computed once
/// per library.
pub fn query_scales(queries: &[Vec<f64>]) -> Vec<Option<f64>> {
    let dims = queries.first().map_or(0, Vec::len);
    let spread: Vec<Option<f64>> = (0..dims).map(|i| coordinate_spread(queries, i)).collect();
    let along = |frame: &[Option<f64>]| -> Vec<Option<f64>> {
        axis_neighbour_spacing(queries, frame)
            .into_iter()
            .zip(&spread)
            .map(|(s, spread)| s.or(*spread))
            .collect()
    };
    let widest = spread.iter().flatten().fold(0.0_f64, |a, &b| a.max(b));
    let start: Vec<Option<f64>> = spread.iter().map(|s| s.map(|_| widest)).collect();
    let mut spacing = along(&start);
    for _ in 0..MAX_FRAME_ITERATIONS {
        let next = along(&spacing);
        if next == spacing {
            break;
        }
        spacing = next;
    }
    let h = fill_distance(queries, &spacing);
    let stretch = if h > 1.0 + COORDINATE_TOLERANCE {
        h
    } else {
        1.0
    };
    spacing.iter().map(|s| s.map(|s| s * stretch)).collect()
}

/// `max_j min_{k != j} ||D (q_j - q_k)||` with `D = diag(1/s_i)` over the dimensions with a
/// spacing (0 without any, or with fewer than two examples). A sweep over the examples sorted by
/// their first scaled coordinate: the search for j's neighbour stops once that coordinate alone
/// is farther than the best distance found.
fn fill_distance(queries: &[Vec<f64>], spacing: &[Option<f64>]) -> f64 {
    let active: Vec<(usize, f64)> = spacing
        .iter()
        .enumerate()
        .filter_map(|(i, s)| s.map(|s| (i, 1.0 / s)))
        .collect();
    if active.is_empty() || queries.len() < 2 {
        return 0.0;
    }
    let mut scaled: Vec<Vec<f64>> = queries
        .iter()
        .map(|q| active.iter().map(|&(i, w)| q[i] * w).collect())
        .collect();
    scaled.sort_by(|a, b| a[0].total_cmp(&b[0]));
    let dist2 = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>();
    // Neighbours at the same query (repeated demonstrations, up to round-off) do not count:
    // the distance to the nearest *other* query is what the kernel has to bridge.
    let same = COORDINATE_TOLERANCE * COORDINATE_TOLERANCE;
    let nearer = |best: f64, d2: f64| if d2 > same { best.min(d2) } else { best };
    let mut fill: f64 = 0.0;
    for j in 0..scaled.len() {
        let mut best = f64::INFINITY;
        for k in (j + 1)..scaled.len() {
            let d0 = scaled[k][0] - scaled[j][0];
            if d0 * d0 >= best {
                break;
            }
            best = nearer(best, dist2(&scaled[j], &scaled[k]));
        }
        for k in (0..j).rev() {
            let d0 = scaled[j][0] - scaled[k][0];
            if d0 * d0 >= best {
                break;
            }
            best = nearer(best, dist2(&scaled[j], &scaled[k]));
        }
        if best.is_finite() {
            fill = fill.max(best);
        }
    }
    fill.sqrt()
}

/// The weighted Euclidean metric of eq (14), `d(q, q_k) = ||D (q - q_k)||`, `D = diag(1/a_i)`,
/// stored as the inverse scales `1/a_i` (0 for a dimension without spacing).
#[derive(Debug, Clone, PartialEq)]
pub struct Metric {
    spacing: Vec<Option<f64>>,
    inv_scale: Vec<f64>,
    bandwidth: f64,
}

impl Metric {
    /// Eq (15) with bandwidth `c` over the example queries, with the scales of
    /// [`query_scales`] (the grid spacing on grids, the spacing along each axis in the full
    /// query space on scattered or noisy queries).
    pub fn new(queries: &[Vec<f64>], bandwidth: f64) -> Result<Self> {
        Self::from_spacing(query_scales(queries), bandwidth)
    }

    fn from_spacing(spacing: Vec<Option<f64>>, bandwidth: f64) -> Result<Self> {
        check_bandwidth(bandwidth)?;
        let inv_scale = spacing
            .iter()
            .map(|s| s.map_or(0.0, |s| 1.0 / (bandwidth * s)))
            .collect();
        Ok(Self {
            spacing,
            inv_scale,
            bandwidth,
        })
    }

    /// The same spacing with another bandwidth `c`.
    pub fn with_bandwidth(&self, bandwidth: f64) -> Result<Self> {
        Self::from_spacing(self.spacing.clone(), bandwidth)
    }

    pub fn bandwidth(&self) -> f64 {
        self.bandwidth
    }

    /// `a_i / c`, the scales without the bandwidth ([`query_scales`]; `None` for a dimension
    /// without spacing).
    pub fn spacing(&self) -> &[Option<f64>] {
        &self.spacing
    }

    /// `a_i` of eq (15) (`None` for a dimension without spacing).
    pub fn scales(&self) -> Vec<Option<f64>> {
        self.spacing
            .iter()
            .map(|s| s.map(|s| s * self.bandwidth))
            .collect()
    }

    /// Eq (14).
    #[inline]
    pub fn distance(&self, q: &[f64], qk: &[f64]) -> f64 {
        q.iter()
            .zip(qk)
            .zip(&self.inv_scale)
            .map(|((a, b), s)| ((a - b) * s).powi(2))
            .sum::<f64>()
            .sqrt()
    }
}

pub(crate) fn check_bandwidth(c: f64) -> Result<()> {
    if c.is_finite() && c > 0.0 {
        Ok(())
    } else {
        Err(Error::InvalidParameter {
            name: "bandwidth",
            value: c,
            reason: "the bandwidth c of eq (15) must be positive and finite",
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tricube_shape() {
        assert_eq!(tricube(0.0), 1.0);
        assert_eq!(tricube(1.0), 0.0);
        assert_eq!(tricube(-1.5), 0.0);
        assert!((tricube(0.5) - (1.0f64 - 0.125).powi(3)).abs() < 1e-15);
        assert_eq!(tricube(0.3), tricube(-0.3));
    }

    #[test]
    fn spacing_on_a_grid_is_the_grid_step() {
        let mut q = vec![];
        for i in 0..5 {
            for j in 0..9 {
                q.push(vec![0.2 + 0.1 * i as f64, -0.5 + 0.1 * j as f64]);
            }
        }
        for dim in 0..2 {
            assert!((coordinate_spacing(&q, dim).unwrap() - 0.1).abs() < 1e-12);
        }
        let m = Metric::new(&q, 2.2).unwrap();
        let a = m.scales();
        assert!((a[0].unwrap() - 0.22).abs() < 1e-12);
        assert!((m.distance(&[0.0, 0.0], &[0.22, 0.0]) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn irregular_spacing_takes_the_largest_nearest_gap() {
        let q = vec![vec![0.0], vec![0.1], vec![0.5], vec![0.55]];
        // Nearest gaps: 0.1, 0.1, 0.05, 0.05 -> max 0.1.
        assert!((coordinate_spacing(&q, 0).unwrap() - 0.1).abs() < 1e-12);
        assert_eq!(coordinate_spacing(&[vec![1.0], vec![1.0]], 0), None);
    }

    fn grid(jitter: f64) -> Vec<Vec<f64>> {
        let mut q = vec![];
        for i in 0..5 {
            for j in 0..9 {
                // Alternating round-off-sized offsets, as coordinates computed by different
                // arithmetic have.
                let e = if (i + j) % 2 == 0 { jitter } else { -jitter };
                q.push(vec![0.2 + 0.1 * i as f64 + e, -0.5 + 0.1 * j as f64 - e]);
            }
        }
        q
    }

    /// Deterministic uniform numbers in [0, 1) (a 64-bit LCG, Knuth's MMIX constants).
    fn uniform(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (*state >> 11) as f64 / (1u64 << 53) as f64
    }

    #[test]
    fn scales_on_a_grid_equal_the_grid_spacing_exactly() {
        let q = grid(0.0);
        let scales = query_scales(&q);
        for (dim, s) in scales.iter().enumerate() {
            assert_eq!(*s, coordinate_spacing(&q, dim));
            assert!((s.unwrap() - 0.1).abs() < 1e-12);
        }
        assert_eq!(Metric::new(&q, 2.2).unwrap().spacing(), &scales[..]);
    }

    #[test]
    fn round_off_jitter_neither_opens_a_gap_nor_stretches_the_scales() {
        let clean = query_scales(&grid(0.0));
        let jittered = grid(1e-14);
        let scales = query_scales(&jittered);
        for (dim, (s, c)) in scales.iter().zip(&clean).enumerate() {
            let (s, c) = (s.unwrap(), c.unwrap());
            assert!((s - c).abs() < 1e-12, "dim {dim}: {s} vs clean {c}");
            // The gap reading on its own merges the twins too.
            let gap = coordinate_spacing(&jittered, dim).unwrap();
            assert!((gap - c).abs() < 1e-12, "dim {dim}: gap {gap}");
        }
    }

    #[test]
    fn scattered_queries_get_a_grid_like_scale_where_the_gap_reading_collapses() {
        let mut state = 7;
        let m = 45;
        let q: Vec<Vec<f64>> = (0..m)
            .map(|_| {
                vec![
                    0.2 + 0.4 * uniform(&mut state),
                    -0.5 + 0.8 * uniform(&mut state),
                ]
            })
            .collect();
        let scales: Vec<f64> = query_scales(&q).into_iter().map(Option::unwrap).collect();
        // A 45-example grid over the same area has about 0.4 / 4 = 0.8 / 8 = 0.1 spacing.
        for (dim, s) in scales.iter().enumerate() {
            assert!((0.05..0.3).contains(s), "dim {dim}: scale {s}");
            let gap = coordinate_spacing(&q, dim).unwrap();
            assert!(
                *s > 2.0 * gap,
                "dim {dim}: the gap reading {gap} did not collapse"
            );
        }
        // At c = 1 every example reaches its nearest neighbour (within one unit), the meaning
        // c has on a grid.
        let metric = Metric::new(&q, 1.0).unwrap();
        let nearest: Vec<f64> = (0..m)
            .map(|j| {
                (0..m)
                    .filter(|&k| k != j)
                    .map(|k| metric.distance(&q[j], &q[k]))
                    .fold(f64::INFINITY, f64::min)
            })
            .collect();
        let fill = nearest.iter().fold(0.0_f64, |a, &d| a.max(d));
        assert!(fill <= 1.0 + 1e-12, "fill distance {fill}");
        // With the paper's c = 2.2 every example sees several neighbours.
        let wide = Metric::new(&q, 2.2).unwrap();
        for j in 0..m {
            let inside = (0..m)
                .filter(|&k| k != j && wide.distance(&q[j], &q[k]) < 1.0)
                .count();
            assert!(inside >= 2, "example {j}: {inside} neighbours");
        }
    }

    #[test]
    fn repeated_queries_do_not_change_the_scales() {
        let mut state = 3;
        let q: Vec<Vec<f64>> = (0..30)
            .map(|_| vec![uniform(&mut state), uniform(&mut state)])
            .collect();
        let twice: Vec<Vec<f64>> = q.iter().chain(&q).cloned().collect();
        assert_eq!(query_scales(&twice), query_scales(&q));
        let grid_twice: Vec<Vec<f64>> =
            grid(0.0).into_iter().flat_map(|p| [p.clone(), p]).collect();
        assert_eq!(query_scales(&grid_twice), query_scales(&grid(0.0)));
    }

    /// Deterministic standard normal numbers (Box-Muller over [`uniform`]).
    fn normal(state: &mut u64) -> f64 {
        // 1 - u lies in (0, 1]: the logarithm stays finite.
        let u = 1.0 - uniform(state);
        let v = uniform(state);
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }

    /// A `nx` x `ny` grid with spacings `hx`, `hy` on a plane at height 0.2, every coordinate
    /// off by normal noise of `sd` (x, y, z), as objects on a table seen through stereo vision.
    fn noisy_table(nx: usize, ny: usize, (hx, hy): (f64, f64), sd: [f64; 3]) -> Vec<Vec<f64>> {
        let mut state = 11;
        let mut q = vec![];
        for i in 0..nx {
            for j in 0..ny {
                q.push(vec![
                    0.3 + hx * i as f64 + sd[0] * normal(&mut state),
                    -0.35 + hy * j as f64 + sd[1] * normal(&mut state),
                    0.2 + sd[2] * normal(&mut state),
                ]);
            }
        }
        q
    }

    /// The midpoints between every example and its grid neighbours in x and in y, with the
    /// distance from each to its nearest example under `metric`.
    fn neighbour_midpoints(q: &[Vec<f64>], ny: usize, metric: &Metric) -> Vec<(Vec<f64>, f64)> {
        let mut out = vec![];
        for j in 0..q.len() {
            for k in [j + 1, j + ny] {
                if k >= q.len() || (k == j + 1 && k % ny == 0) {
                    continue;
                }
                let mid: Vec<f64> = q[j].iter().zip(&q[k]).map(|(a, b)| 0.5 * (a + b)).collect();
                let nearest = q
                    .iter()
                    .map(|p| metric.distance(&mid, p))
                    .fold(f64::INFINITY, f64::min);
                out.push((mid, nearest));
            }
        }
        out
    }

    #[test]
    fn a_noisy_grid_on_a_plane_keeps_its_grid_spacing_and_its_midpoints_inside_the_support() {
        // The geometry of the CB-i table reaches: 5 x 5 over 3.4 x 5.7 cm, seen through a few
        // mm of noise (more in depth), the height constant up to the noise.
        let (nx, ny, h) = (5, 5, (0.034, 0.057));
        let q = noisy_table(nx, ny, h, [0.0015, 0.0015, 0.004]);
        let scales: Vec<f64> = query_scales(&q).into_iter().map(Option::unwrap).collect();
        for (dim, grid) in [h.0, h.1].into_iter().enumerate() {
            let s = scales[dim];
            // Within the noise: the largest neighbour step over the examples (a grid step plus
            // a few noise deviations), stretched so that every example reaches a neighbour.
            assert!(
                (s / grid - 1.0).abs() < 0.25,
                "dim {dim}: scale {s} against the grid spacing {grid}"
            );
            // The gaps between the sorted values of one coordinate are the noise's.
            let gap = coordinate_spacing(&q, dim).unwrap();
            assert!(
                gap < 0.3 * grid,
                "dim {dim}: the gap reading {gap} did not collapse"
            );
        }
        // The height does not get a spacing below its own scatter: at least its largest
        // difference to a neighbour, so noise in it counts as less than a unit.
        let z: Vec<f64> = q.iter().map(|p| p[2]).collect();
        let spread = z.iter().fold(f64::NEG_INFINITY, |a, &b| a.max(b))
            - z.iter().fold(f64::INFINITY, |a, &b| a.min(b));
        assert!(
            scales[2] > 0.3 * spread,
            "height scale {} against its spread {spread}",
            scales[2]
        );
        // At the robot tasks' c = 1.2 every midpoint between grid neighbours is answered (an
        // example within the kernel support), with margin.
        let metric = Metric::new(&q, 1.2).unwrap();
        let midpoints = neighbour_midpoints(&q, ny, &metric);
        assert_eq!(midpoints.len(), nx * (ny - 1) + (nx - 1) * ny);
        for (mid, nearest) in &midpoints {
            assert!(
                *nearest < 0.8,
                "midpoint {mid:?}: nearest example at {nearest}"
            );
        }
    }

    #[test]
    fn a_noisy_grid_with_more_rows_along_one_axis_gets_equal_spacings() {
        // 5 x 9 at 0.1: the coordinates' spreads are 0.4 and 0.8, a 1:2 frame, but the
        // neighbours along each axis are 0.1 apart in both.
        let q = noisy_table(5, 9, (0.1, 0.1), [0.004, 0.004, 0.004]);
        let scales = query_scales(&q);
        for dim in 0..2 {
            let s = scales[dim].unwrap();
            assert!((s / 0.1 - 1.0).abs() < 0.2, "dim {dim}: scale {s}");
        }
    }

    #[test]
    fn bad_bandwidth() {
        assert!(Metric::new(&[vec![0.0], vec![1.0]], 0.0).is_err());
        assert!(Metric::new(&[vec![0.0], vec![1.0]], f64::NAN).is_err());
    }
}
