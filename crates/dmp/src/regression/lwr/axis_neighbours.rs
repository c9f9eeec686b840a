//! The per-dimension spacing of eq (15) read in the full query space: along each axis, the gap
//! to each example's nearest neighbour *in the direction of that axis*
//! ([`axis_neighbour_spacing`]), which [`super::query_scales`] uses instead of the gaps between
//! the sorted values of one coordinate.

use super::metric::coordinate_tolerance;

/// Per dimension i: `max_j |q_{j,i} - q_{k(j),i}|`, where `k(j)` is example j's nearest
/// neighbour (distance `||(q_k - q_j) / frame||`) among the examples *mostly along axis i* from
/// j: those whose displacement has its largest component, in units of `frame`, along i.
/// Coordinate differences within round-off ([`super::COORDINATE_TOLERANCE`] of the
/// coordinate's magnitude) count as 0, and examples at j's own query (repeats) do not count.
/// `None` for a dimension without a frame, or along which no example has such a neighbour.
///
/// On a tensor grid (every row complete) this is eq (15)'s largest nearest coordinate gap
/// ([`super::coordinate_spacing`]) bit for bit, for *any* positive frame: j's nearest
/// neighbours along axis i are its two axis neighbours, whose displacement lies on the axis,
/// and every other example mostly along i is at least as far along i and farther away. The
/// frame only decides which neighbours of scattered queries count for which axis.
///
/// Cost: one sweep per dimension over the examples sorted along it (a candidate mostly along i
/// is at least `|Δ_i|` away, so the sweep stops once `|Δ_i|` exceeds the nearest found):
/// `O(M^2 n)` in the worst case, much less for spread-out queries.
pub(crate) fn axis_neighbour_spacing(
    queries: &[Vec<f64>],
    frame: &[Option<f64>],
) -> Vec<Option<f64>> {
    let tol: Vec<f64> = (0..frame.len())
        .map(|i| coordinate_tolerance(queries, i))
        .collect();
    // The displacement from j to k in frame units, 0 within round-off (and for a dimension
    // without a frame).
    let scaled = |j: &[f64], k: &[f64], a: usize| match frame[a] {
        Some(s) if (k[a] - j[a]).abs() > tol[a] => (k[a] - j[a]) / s,
        _ => 0.0,
    };
    (0..frame.len())
        .map(|i| {
            let s_i = frame[i]?;
            let mut order: Vec<&Vec<f64>> = queries.iter().collect();
            order.sort_by(|a, b| a[i].total_cmp(&b[i]));
            let mut spacing: Option<f64> = None;
            for (pos, j) in order.iter().enumerate() {
                // (squared distance, |Δ_i|) of the nearest neighbour mostly along i so far.
                let mut best = (f64::INFINITY, f64::INFINITY);
                // Whether the sweep goes on past k: a candidate mostly along i is at least
                // `|Δ_i|` away, and every further example on this side is farther along i.
                let mut consider = |k: &Vec<f64>| {
                    let along = (k[i] - j[i]).abs();
                    if (along / s_i).powi(2) > best.0 {
                        return false;
                    }
                    let d_i = scaled(j, k, i).abs();
                    if d_i == 0.0 {
                        return true;
                    }
                    let mut d2 = 0.0;
                    let mut mostly_along = true;
                    for a in 0..frame.len() {
                        let d = scaled(j, k, a);
                        mostly_along &= d.abs() <= d_i;
                        d2 += d * d;
                    }
                    if mostly_along && (d2, along) < best {
                        best = (d2, along);
                    }
                    true
                };
                for k in &order[pos + 1..] {
                    if !consider(k) {
                        break;
                    }
                }
                for k in order[..pos].iter().rev() {
                    if !consider(k) {
                        break;
                    }
                }
                if best.1.is_finite() {
                    spacing = Some(spacing.map_or(best.1, |s: f64| s.max(best.1)));
                }
            }
            spacing
        })
        .collect()
}
