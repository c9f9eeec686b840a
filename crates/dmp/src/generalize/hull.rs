//! Is a query inside the convex hull of the example queries?
//!
//! Generalization interpolates inside the hull and extrapolates outside it; every answer says
//! which (Section III: errors grow at the border of the training area). Exact for 1-D (an
//! interval) and 2-D (a convex polygon, Andrew's monotone chain); for 3-D and above the
//! distance to the hull is computed by Wolfe's minimum-norm-point algorithm.

/// The convex hull of a set of query points.
#[derive(Debug, Clone, PartialEq)]
pub enum QueryHull {
    Interval {
        lo: f64,
        hi: f64,
    },
    /// Counter-clockwise vertices (a degenerate hull may have one or two).
    Polygon(Vec<[f64; 2]>),
    /// The points themselves (n >= 3).
    Points(Vec<Vec<f64>>),
}

/// Relative tolerance: a query within `TOL * extent` of the hull counts as inside (queries on
/// the border of a training grid are inside).
const TOL: f64 = 1e-9;

impl QueryHull {
    pub fn new(points: &[Vec<f64>]) -> Self {
        match points.first().map_or(0, Vec::len) {
            1 => {
                let (lo, hi) = points
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                        (lo.min(p[0]), hi.max(p[0]))
                    });
                QueryHull::Interval { lo, hi }
            }
            2 => QueryHull::Polygon(monotone_chain(points)),
            _ => QueryHull::Points(points.to_vec()),
        }
    }

    pub fn contains(&self, q: &[f64]) -> bool {
        match self {
            QueryHull::Interval { lo, hi } => {
                let tol = TOL * (hi - lo).abs().max(1.0);
                q[0] >= lo - tol && q[0] <= hi + tol
            }
            QueryHull::Polygon(v) => polygon_contains(v, [q[0], q[1]]),
            QueryHull::Points(points) => {
                hull_distance(points, q) <= TOL * extent(points).max(1e-300)
            }
        }
    }

    /// Euclidean distance from `q` to the hull (0 inside, and within the tolerance of
    /// [`QueryHull::contains`] on the border): how far a query extrapolates.
    pub fn distance(&self, q: &[f64]) -> f64 {
        match self {
            // In three or more dimensions the membership test is this distance: compute it once.
            QueryHull::Points(points) => {
                let d = hull_distance(points, q);
                if d <= TOL * extent(points).max(1e-300) {
                    0.0
                } else {
                    d
                }
            }
            _ if self.contains(q) => 0.0,
            QueryHull::Interval { lo, hi } => (lo - q[0]).max(q[0] - hi).max(0.0),
            QueryHull::Polygon(v) => {
                let q = [q[0], q[1]];
                match v.len() {
                    0 => f64::INFINITY,
                    1 => (v[0][0] - q[0]).hypot(v[0][1] - q[1]),
                    n => (0..n)
                        .map(|i| segment_distance(v[i], v[(i + 1) % n], q))
                        .fold(f64::INFINITY, f64::min),
                }
            }
        }
    }
}

fn cross(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

fn monotone_chain(points: &[Vec<f64>]) -> Vec<[f64; 2]> {
    let mut p: Vec<[f64; 2]> = points.iter().map(|q| [q[0], q[1]]).collect();
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let mut hull: Vec<[f64; 2]> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for &pt in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], pt) <= 0.0
            {
                hull.pop();
            }
            hull.push(pt);
        }
        hull.pop();
    }
    hull
}

fn polygon_contains(v: &[[f64; 2]], q: [f64; 2]) -> bool {
    let scale = v
        .iter()
        .flat_map(|p| p.iter())
        .fold(0.0f64, |m, x| m.max(x.abs()))
        .max(1.0);
    let tol = TOL * scale;
    match v.len() {
        0 => false,
        1 => (v[0][0] - q[0]).hypot(v[0][1] - q[1]) <= tol,
        2 => segment_distance(v[0], v[1], q) <= tol,
        _ => (0..v.len()).all(|i| {
            let (a, b) = (v[i], v[(i + 1) % v.len()]);
            let len = (b[0] - a[0]).hypot(b[1] - a[1]);
            cross(a, b, q) >= -tol * len
        }),
    }
}

fn segment_distance(a: [f64; 2], b: [f64; 2], q: [f64; 2]) -> f64 {
    let ab = [b[0] - a[0], b[1] - a[1]];
    let len2 = ab[0] * ab[0] + ab[1] * ab[1];
    let t = (((q[0] - a[0]) * ab[0] + (q[1] - a[1]) * ab[1]) / len2).clamp(0.0, 1.0);
    (a[0] + t * ab[0] - q[0]).hypot(a[1] + t * ab[1] - q[1])
}

fn extent(points: &[Vec<f64>]) -> f64 {
    let n = points[0].len();
    (0..n)
        .map(|i| {
            let (lo, hi) = points
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                    (lo.min(p[i]), hi.max(p[i]))
                });
            hi - lo
        })
        .fold(0.0, f64::max)
}

/// Distance from `q` to the convex hull of `points`: the minimum-norm point of the translated
/// hull by Wolfe's algorithm (1976). It keeps an affinely independent corral of at most
/// `dim + 1` points and terminates after finitely many steps with the exact answer (up to
/// round-off), also when the hull is nearly flat: grids of vision-estimated 3-D queries lie
/// close to a plane, and there first-order (Frank-Wolfe / Gilbert) iterations crawl at the rate
/// of the polytope's tiny width (tens of milliseconds per query).
fn hull_distance(points: &[Vec<f64>], q: &[f64]) -> f64 {
    let shifted: Vec<Vec<f64>> = points
        .iter()
        .map(|p| p.iter().zip(q).map(|(a, b)| a - b).collect())
        .collect();
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let m = shifted.len();
    let scale = shifted
        .iter()
        .map(|p| dot(p, p))
        .fold(0.0, f64::max)
        .max(1e-300);
    let eps = 1e-12 * scale;
    let start = (0..m)
        .min_by(|&a, &b| dot(&shifted[a], &shifted[a]).total_cmp(&dot(&shifted[b], &shifted[b])))
        .unwrap_or(0);
    // The corral S with its convex weights lambda; x = sum lambda_i p_i.
    let mut corral = vec![start];
    let mut lambda = vec![1.0];
    let mut x = shifted[start].clone();
    let combine = |corral: &[usize], w: &[f64]| -> Vec<f64> {
        let mut y = vec![0.0; q.len()];
        for (&i, &wi) in corral.iter().zip(w) {
            for (yk, pk) in y.iter_mut().zip(&shifted[i]) {
                *yk += wi * pk;
            }
        }
        y
    };
    for _ in 0..(10 * m + 100) {
        let xx = dot(&x, &x);
        if xx <= eps * 1e-6 {
            return xx.sqrt();
        }
        let j = (0..m)
            .min_by(|&a, &b| dot(&x, &shifted[a]).total_cmp(&dot(&x, &shifted[b])))
            .unwrap_or(0);
        if xx - dot(&x, &shifted[j]) <= eps || corral.contains(&j) {
            return xx.sqrt();
        }
        corral.push(j);
        lambda.push(0.0);
        // Minor cycle: move towards the affine minimizer of the corral, dropping points whose
        // weight reaches zero, until the affine minimizer is inside the corral's simplex.
        loop {
            let Some(mu) = affine_minimizer(&shifted, &corral) else {
                // Affinely dependent corral (round-off on a flat hull): drop the newest point's
                // predecessor with the smallest weight and carry on.
                let (k, _) = lambda[..lambda.len() - 1]
                    .iter()
                    .enumerate()
                    .min_by(|a: &(usize, &f64), b: &(usize, &f64)| a.1.total_cmp(b.1))
                    .expect("a corral of two or more points");
                corral.remove(k);
                lambda.remove(k);
                let sum: f64 = lambda.iter().sum();
                if sum > 0.0 {
                    lambda.iter_mut().for_each(|l| *l /= sum);
                } else {
                    let n = lambda.len() as f64;
                    lambda.iter_mut().for_each(|l| *l = 1.0 / n);
                }
                continue;
            };
            if mu.iter().all(|&v| v > 1e-14) {
                lambda = mu;
                x = combine(&corral, &lambda);
                break;
            }
            let theta = lambda
                .iter()
                .zip(&mu)
                .filter(|(_, m)| **m <= 1e-14)
                .map(|(l, m)| l / (l - m))
                .fold(1.0, f64::min);
            for (l, m) in lambda.iter_mut().zip(&mu) {
                *l = theta * m + (1.0 - theta) * *l;
            }
            let keep: Vec<bool> = lambda.iter().map(|&l| l > 1e-14).collect();
            let mut k = 0;
            corral.retain(|_| {
                k += 1;
                keep[k - 1]
            });
            lambda.retain(|&l| l > 1e-14);
            let sum: f64 = lambda.iter().sum();
            lambda.iter_mut().for_each(|l| *l /= sum);
            x = combine(&corral, &lambda);
            if corral.len() == 1 {
                break;
            }
        }
    }
    dot(&x, &x).sqrt()
}

/// The weights mu (summing to 1) of the point of minimum norm on the affine hull of the corral:
/// the solution of [G 1; 1^T 0] [mu; nu] = [0; 1] with the corral's Gram matrix G. `None` when
/// the system is singular (affinely dependent points).
fn affine_minimizer(points: &[Vec<f64>], corral: &[usize]) -> Option<Vec<f64>> {
    let k = corral.len();
    let n = k + 1;
    let mut a = vec![0.0; n * n];
    let mut b = vec![0.0; n];
    let mut scale = 0.0f64;
    for (r, &i) in corral.iter().enumerate() {
        for (c, &j) in corral.iter().enumerate() {
            let g: f64 = points[i].iter().zip(&points[j]).map(|(x, y)| x * y).sum();
            a[r * n + c] = g;
            scale = scale.max(g.abs());
        }
        a[r * n + k] = 1.0;
        a[k * n + r] = 1.0;
    }
    b[k] = 1.0;
    // Gaussian elimination with partial pivoting on the (k+1) x (k+1) system.
    let tiny = 1e-13 * scale.max(1.0);
    for col in 0..n {
        let piv =
            (col..n).max_by(|&r, &s| a[r * n + col].abs().total_cmp(&a[s * n + col].abs()))?;
        if a[piv * n + col].abs() <= tiny {
            return None;
        }
        if piv != col {
            for c in 0..n {
                a.swap(piv * n + c, col * n + c);
            }
            b.swap(piv, col);
        }
        for r in col + 1..n {
            let f = a[r * n + col] / a[col * n + col];
            for c in col..n {
                a[r * n + c] -= f * a[col * n + c];
            }
            b[r] -= f * b[col];
        }
    }
    let mut sol = vec![0.0; n];
    for r in (0..n).rev() {
        let s: f64 = (r + 1..n).map(|c| a[r * n + c] * sol[c]).sum();
        sol[r] = (b[r] - s) / a[r * n + r];
    }
    sol.truncate(k);
    sol.iter().all(|v| v.is_finite()).then_some(sol)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_hull() {
        let mut pts = vec![];
        for i in 0..5 {
            for j in 0..9 {
                pts.push(vec![0.2 + 0.1 * i as f64, -0.5 + 0.1 * j as f64]);
            }
        }
        let h = QueryHull::new(&pts);
        assert!(h.contains(&[0.35, 0.0]));
        assert!(h.contains(&[0.2, -0.5])); // a corner
        assert!(h.contains(&[0.6, 0.1])); // an edge
        assert!(!h.contains(&[0.61, 0.0]));
        assert!(!h.contains(&[0.3, 0.31]));
    }

    /// The distance is 0 inside and on the border, and the Euclidean distance to the nearest
    /// face, edge or vertex outside, in 1-D, 2-D and 3-D.
    #[test]
    fn distance_to_the_hull_is_zero_inside_and_euclidean_outside() {
        let interval = QueryHull::new(&[vec![0.1], vec![0.5]]);
        assert_eq!(interval.distance(&[0.3]), 0.0);
        assert!((interval.distance(&[0.8]) - 0.3).abs() < 1e-12);
        assert!((interval.distance(&[-0.1]) - 0.2).abs() < 1e-12);
        let square = QueryHull::new(&[
            vec![0.0, 0.0],
            vec![1.0, 0.0],
            vec![0.0, 1.0],
            vec![1.0, 1.0],
            vec![0.5, 0.5],
        ]);
        assert_eq!(square.distance(&[0.5, 1.0]), 0.0);
        assert!((square.distance(&[0.5, 1.5]) - 0.5).abs() < 1e-12); // an edge
        assert!((square.distance(&[2.0, 2.0]) - 2f64.sqrt()).abs() < 1e-12); // a vertex
        let cube: Vec<Vec<f64>> = (0..8)
            .map(|k| vec![(k & 1) as f64, ((k >> 1) & 1) as f64, ((k >> 2) & 1) as f64])
            .collect();
        let cube = QueryHull::new(&cube);
        assert_eq!(cube.distance(&[0.5, 0.5, 0.5]), 0.0);
        assert!((cube.distance(&[0.5, 0.5, 1.25]) - 0.25).abs() < 1e-9); // a face
    }

    #[test]
    fn interval_and_points() {
        let h = QueryHull::new(&[vec![0.1], vec![0.55], vec![0.3]]);
        assert!(h.contains(&[0.1]) && h.contains(&[0.4]) && !h.contains(&[0.6]));
        let cube: Vec<Vec<f64>> = (0..8)
            .map(|k| vec![(k & 1) as f64, ((k >> 1) & 1) as f64, ((k >> 2) & 1) as f64])
            .collect();
        let h = QueryHull::new(&cube);
        assert!(h.contains(&[0.5, 0.5, 0.5]));
        assert!(h.contains(&[1.0, 0.3, 0.2])); // on a face
        assert!(h.contains(&[1.0, 1.0, 0.5])); // on an edge
        assert!(!h.contains(&[1.1, 0.5, 0.5]));
    }

    #[test]
    fn distances_to_a_nearly_flat_3d_grid() {
        // A 5 x 5 grid tilted slightly out of its plane (like vision-estimated table targets).
        let pts: Vec<Vec<f64>> = (0..25)
            .map(|k| {
                let (x, y) = (0.3 + 0.04 * (k / 5) as f64, -0.4 + 0.06 * (k % 5) as f64);
                vec![x, y, -0.25 + 0.02 * x + 0.005 * y]
            })
            .collect();
        let h = QueryHull::new(&pts);
        for p in &pts {
            assert!(h.contains(p));
        }
        let mid: Vec<f64> = (0..3).map(|i| 0.5 * (pts[6][i] + pts[12][i])).collect();
        assert!(h.contains(&mid));
        // 1 mm above the plane along z: outside, at 1 mm over the plane's normal factor.
        let mut above = mid.clone();
        above[2] += 1e-3;
        assert!(!h.contains(&above));
        let d = hull_distance(&pts, &above);
        let normal = (1.0f64 + 0.02 * 0.02 + 0.005 * 0.005).sqrt();
        assert!((d - 1e-3 / normal).abs() < 1e-12, "{d}");
        // Beyond an edge of the grid.
        let beyond = vec![0.47, -0.28, -0.25 + 0.02 * 0.47 + 0.005 * -0.28];
        let d = hull_distance(&pts, &beyond);
        // In the plane, 1 cm beyond the x = 0.46 edge along x.
        assert!((d - 0.01 * 1.0004f64.sqrt()).abs() < 1e-9, "{d}");
        // A point of the cube's far corner direction: distance to the vertex.
        let cube: Vec<Vec<f64>> = (0..8)
            .map(|k| vec![(k & 1) as f64, ((k >> 1) & 1) as f64, ((k >> 2) & 1) as f64])
            .collect();
        let d = hull_distance(&cube, &[2.0, 2.0, 2.0]);
        assert!((d - 3f64.sqrt()).abs() < 1e-12);
        let d = hull_distance(&cube, &[0.5, 0.5, 3.0]);
        assert!((d - 2.0).abs() < 1e-12);
    }
}
