//! How much the examples back an answer: the evidence behind the shape weights w (kernel mass
//! and effective number of examples of eq 12's weights) and how far a query lies outside the
//! example queries, in the units of the eq (15) metric.
//!
//! # Units of "how far outside"
//! A query's distance to the convex hull of the example queries, measured after dividing each
//! coordinate by its eq (15) spacing `a_i / c` ([`Metric::spacing`]): one unit is one grid step
//! (on scattered libraries the gap stretched by the fill distance, see
//! [`query_scales`](crate::query_scales)). The distance to the hull rather than to the nearest
//! example, because a query between examples is up to half a diagonal away from the nearest one
//! yet interpolates; the hull distance is 0 for every interpolating query and grows only with
//! extrapolation. The spacing rather than the raw query units, because the axes of a query may
//! be in different units (m and rad) and the spacing is what the kernel itself measures with;
//! without the bandwidth c, so that choosing c (by hand or by leave-one-out) does not move a
//! task's extrapolation boundary. A coordinate in which all examples agree has no spacing; it is
//! measured in its own units (any deviation there is extrapolation the kernel cannot see).

use crate::generalize::hull::QueryHull;
use crate::generalize::library::TaskLibrary;
use crate::regression::lwr::Metric;

/// Sum of the kernel weights `K(d(q, q_k))` of the examples used (eq 12's weights): how much
/// kernel support the shape weights w have. An example at the query contributes 1.
pub fn kernel_mass(used: &[(usize, f64)]) -> f64 {
    used.iter().map(|u| u.1).sum()
}

/// Kish's effective number of examples of the weights, `(sum K)^2 / sum K^2`: 1 when one
/// example carries all the weight, the number of examples when they weigh the same; 0 without
/// any weight.
pub fn effective_examples(used: &[(usize, f64)]) -> f64 {
    let squares: f64 = used.iter().map(|u| u.1 * u.1).sum();
    if squares > 0.0 {
        kernel_mass(used).powi(2) / squares
    } else {
        0.0
    }
}

/// Where a query lies relative to the example queries, in spacing units (module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outside {
    /// Distance to the convex hull of the example queries (0 inside).
    pub hull_distance: f64,
    /// Distance to the nearest example query, and that example's index.
    pub nearest_distance: f64,
    pub nearest_index: usize,
}

/// The example queries in spacing units, with their hull: measures [`Outside`] for a query.
#[derive(Debug, Clone, PartialEq)]
pub struct QueryGeometry {
    /// `c / a_i`, or 1 for a coordinate without spacing.
    inv_spacing: Vec<f64>,
    scaled: Vec<Vec<f64>>,
    hull: QueryHull,
}

impl QueryGeometry {
    /// The geometry of `queries` (at least one, all of one dimension) under `metric`.
    pub fn new(queries: &[Vec<f64>], metric: &Metric) -> Self {
        let inv_spacing: Vec<f64> = metric
            .spacing()
            .iter()
            .map(|s| s.filter(|s| *s > 0.0).map_or(1.0, |s| 1.0 / s))
            .collect();
        let scaled: Vec<Vec<f64>> = queries.iter().map(|q| scale(q, &inv_spacing)).collect();
        let hull = QueryHull::new(&scaled);
        Self {
            inv_spacing,
            scaled,
            hull,
        }
    }

    /// The geometry of a library's example queries under its metric.
    pub fn of(library: &TaskLibrary) -> Self {
        let queries: Vec<Vec<f64>> = library.examples().iter().map(|e| e.query.clone()).collect();
        Self::new(&queries, library.metric())
    }

    /// How far `q` (of the examples' dimension) lies outside the example queries.
    pub fn measure(&self, q: &[f64]) -> Outside {
        let s = scale(q, &self.inv_spacing);
        let (nearest_index, nearest_distance) = self
            .scaled
            .iter()
            .map(|p| {
                p.iter()
                    .zip(&s)
                    .map(|(a, b)| (a - b).powi(2))
                    .sum::<f64>()
                    .sqrt()
            })
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap_or((0, f64::INFINITY));
        Outside {
            hull_distance: self.hull.distance(&s),
            nearest_distance,
            nearest_index,
        }
    }
}

fn scale(q: &[f64], inv_spacing: &[f64]) -> Vec<f64> {
    q.iter().zip(inv_spacing).map(|(x, s)| x * s).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Kernel mass sums the weights; Kish's number is n for n equal weights, 1 for a single
    /// weight, in between otherwise, and 0 without weights.
    #[test]
    fn kernel_mass_and_kish_effective_number() {
        let equal = [(0, 0.5), (1, 0.5), (2, 0.5), (3, 0.5)];
        assert_eq!(kernel_mass(&equal), 2.0);
        assert!((effective_examples(&equal) - 4.0).abs() < 1e-12);
        assert_eq!(effective_examples(&[(7, 0.3)]), 1.0);
        let skewed = [(0, 1.0), (1, 0.1)];
        let n = effective_examples(&skewed);
        assert!((n - 1.21 / 1.01).abs() < 1e-12 && n > 1.0 && n < 2.0);
        assert_eq!((kernel_mass(&[]), effective_examples(&[])), (0.0, 0.0));
    }

    /// On a 0.1 m x 0.2 m grid the distances are in grid steps, the same along both axes
    /// whatever their units, and independent of the bandwidth c.
    #[test]
    fn distances_are_in_grid_steps_whatever_the_bandwidth() {
        let mut queries = Vec::new();
        for i in 0..4 {
            for j in 0..3 {
                queries.push(vec![0.1 * i as f64, 0.2 * j as f64]);
            }
        }
        for c in [0.8, 2.2] {
            let geometry = QueryGeometry::new(&queries, &Metric::new(&queries, c).unwrap());
            let inside = geometry.measure(&[0.15, 0.3]);
            assert_eq!(inside.hull_distance, 0.0);
            assert!(
                (inside.nearest_distance - 0.5f64.sqrt()).abs() < 1e-9,
                "c = {c}"
            );
            // One step beyond the x border (0.3 + 0.1) and half a step beyond the y border.
            let right = geometry.measure(&[0.4, 0.2]);
            assert!((right.hull_distance - 1.0).abs() < 1e-9, "{right:?}");
            assert_eq!(right.nearest_index, 3 * 3 + 1);
            let top = geometry.measure(&[0.1, 0.5]);
            assert!((top.hull_distance - 0.5).abs() < 1e-9, "{top:?}");
        }
    }
}
