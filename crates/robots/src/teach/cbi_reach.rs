//! CB-i table-avoiding reaching with active vision (Section III-C, Fig. 7): 25 reaches of the
//! 7-DOF arm ([`CbiArm`]) from the rest posture [`CBI_HOME`] over the near edge of a table to
//! objects on it; the query is where the robot's stereo vision ([`StereoVision`]) sees the
//! object, not where it is.

use super::{grid2, minimum_jerk_reach};
use crate::error::{Error, Result};
use crate::kinematics::Kinematics;
use crate::models::{CBI_HOME, CbiArm};
use crate::vision::{PixelNoise, StereoVision};
use dmp::Example;
use dmp::Trajectory;
use nalgebra::Vector3;

/// The table in front of CB-i and the area where objects are placed (base frame of
/// [`CbiArm`], m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Table {
    /// Height of the table top.
    pub top_z: f64,
    /// The table's near edge (the hand must pass over it).
    pub edge_x: f64,
    pub far_x: f64,
    /// Lateral extent of the table.
    pub y: [f64; 2],
    /// Height of the grasp point (object centre) above the top.
    pub object_height: f64,
    /// Where objects are placed: x and y ranges of the target area.
    pub target_x: [f64; 2],
    pub target_y: [f64; 2],
    /// The taught hand paths clear the near edge by this much (m).
    pub edge_clearance: f64,
}

impl Table {
    /// Height of the grasp points.
    pub fn target_z(&self) -> f64 {
        self.top_z + self.object_height
    }

    /// The target with table coordinates `(x, y)`.
    pub fn target(&self, x: f64, y: f64) -> Vector3<f64> {
        Vector3::new(x, y, self.target_z())
    }

    pub fn target_centre(&self) -> Vector3<f64> {
        self.target(
            0.5 * (self.target_x[0] + self.target_x[1]),
            0.5 * (self.target_y[0] + self.target_y[1]),
        )
    }

    /// An `nx` x `ny` grid of targets over the target area (y varying fastest).
    pub fn grid(&self, nx: usize, ny: usize) -> Vec<Vector3<f64>> {
        grid2(self.target_x, self.target_y, nx, ny)
            .into_iter()
            .map(|[x, y]| self.target(x, y))
            .collect()
    }

    /// Whether `p` is a grasp point inside the target area (height within 1 mm).
    pub fn contains(&self, p: &Vector3<f64>) -> bool {
        (p.z - self.target_z()).abs() < 1e-3
            && (self.target_x[0]..=self.target_x[1]).contains(&p.x)
            && (self.target_y[0]..=self.target_y[1]).contains(&p.y)
    }

    /// Whether a hand at `p` is over the table.
    pub fn is_over(&self, p: &Vector3<f64>) -> bool {
        (self.edge_x..=self.far_x).contains(&p.x) && (self.y[0]..=self.y[1]).contains(&p.y)
    }
}

/// CB-i's table: top 0.30 m below the shoulders, near edge 0.22 m in front of the torso; objects
/// (grasp point 5 cm above the top) on x in [0.30, 0.46], y in [-0.40, -0.16] m, in front of the
/// right arm (shoulder at y = -0.277). The hand starts below the top, between the body and the
/// table ([`CBI_HOME`]), so a straight reach would hit the near edge. Agents and
/// tests draw objects in the target area: the vision sees every such object inside the taught
/// query grid ([`humanoid_query_area`]).
pub fn humanoid_table() -> Table {
    Table {
        top_z: -0.30,
        edge_x: 0.22,
        far_x: 0.90,
        y: [-0.80, 0.40],
        object_height: 0.05,
        target_x: [0.30, 0.46],
        target_y: [-0.40, -0.16],
        edge_clearance: 0.08,
    }
}

/// The Cartesian path of a CB-i reach from `p0` to `target` at path parameter `s` in [0, 1]:
/// the straight line plus a vertical lift `4 H s (1 - s)`. `H` makes the hand cross the near
/// edge `edge_clearance` above the top; the path is concave in z over the table, so it stays
/// above the lower of that crossing height and the grasp point, and it arrives from above.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReachPath {
    pub start: Vector3<f64>,
    pub target: Vector3<f64>,
    pub lift: f64,
}

impl ReachPath {
    pub fn new(table: &Table, start: Vector3<f64>, target: Vector3<f64>) -> Result<Self> {
        let dx = target.x - start.x;
        if !(start.x < table.edge_x && target.x > table.edge_x) {
            return Err(Error::Infeasible(format!(
                "a table reach must start before the edge and end beyond it: start x {:.3}, target x {:.3}, edge {:.3}",
                start.x, target.x, table.edge_x
            )));
        }
        let s_edge = (table.edge_x - start.x) / dx;
        let z_line = start.z + (target.z - start.z) * s_edge;
        let want = table.top_z + table.edge_clearance;
        let lift = ((want - z_line) / (4.0 * s_edge * (1.0 - s_edge))).max(0.0);
        // Arrive from above: dz/ds < 0 at s = 1.
        if target.z - start.z - 4.0 * lift >= 0.0 {
            return Err(Error::Infeasible(
                "the taught reach would not approach its target from above".into(),
            ));
        }
        Ok(Self {
            start,
            target,
            lift,
        })
    }

    pub fn at(&self, s: f64) -> Vector3<f64> {
        let mut p = self.start + (self.target - self.start) * s;
        p.z += 4.0 * self.lift * s * (1.0 - s);
        p
    }
}

/// Teaching rate of the CB-i reaches (Hz).
pub const HUMANOID_TEACH_HZ: f64 = 200.0;

/// The duration of a CB-i reach over `distance` metres: `1.5 + 1.0 d` s (about 2 s here).
pub fn humanoid_reach_duration(distance: f64) -> f64 {
    1.5 + distance
}

/// The true-target joint trajectory of a CB-i reach to `target`: [`ReachPath`] from the hand
/// position of [`CBI_HOME`], minimum-jerk timing, sampled at [`HUMANOID_TEACH_HZ`], 7 joints by
/// IK warm started from [`CBI_HOME`] (resolved-rate redundancy resolution).
pub fn humanoid_reach_trajectory(target: &Vector3<f64>) -> Result<Trajectory> {
    let kin = CbiArm::new();
    let start = CBI_HOME;
    let p0 = kin.forward(&start);
    let path = ReachPath::new(&humanoid_table(), p0, *target)?;
    let duration = humanoid_reach_duration((target - p0).norm());
    minimum_jerk_reach(&kin, &start, duration, HUMANOID_TEACH_HZ, |s| path.at(s))
}

/// The query of a CB-i reach to an object at `target`: where the robot's vision sees it after
/// fixating it, `vision.estimate(vision.look_at(target), target)`.
pub fn humanoid_query(vision: &StereoVision, target: &Vector3<f64>) -> Vector3<f64> {
    vision.estimate(&vision.look_at(target), target)
}

/// The `(x, y)` ranges of the teaching grid in *estimate* space: the bounding box of the
/// vision's estimates of the table's target area (sampled densely along its border), so every
/// object placed inside [`Table::target_x`] x [`Table::target_y`] is seen inside the grid.
pub fn humanoid_query_area(vision: &StereoVision) -> ([f64; 2], [f64; 2]) {
    let table = humanoid_table();
    let (mut x, mut y) = (
        [f64::INFINITY, f64::NEG_INFINITY],
        [f64::INFINITY, f64::NEG_INFINITY],
    );
    let n = 16;
    for k in 0..=n {
        let s = k as f64 / n as f64;
        let tx = table.target_x[0] + s * (table.target_x[1] - table.target_x[0]);
        let ty = table.target_y[0] + s * (table.target_y[1] - table.target_y[0]);
        for p in [
            table.target(tx, table.target_y[0]),
            table.target(tx, table.target_y[1]),
            table.target(table.target_x[0], ty),
            table.target(table.target_x[1], ty),
        ] {
            let e = humanoid_query(vision, &p);
            x = [x[0].min(e.x), x[1].max(e.x)];
            y = [y[0].min(e.y), y[1].max(e.y)];
        }
    }
    (x, y)
}

/// The object position on the table (at the grasp height) that the vision sees at `(x, y)`:
/// Newton's method on the estimate's x and y (finite-difference Jacobian), to 1e-12 m.
pub fn humanoid_target_seen_at(vision: &StereoVision, seen: [f64; 2]) -> Result<Vector3<f64>> {
    let table = humanoid_table();
    let residual = |t: &Vector3<f64>| {
        let e = humanoid_query(vision, t);
        nalgebra::Vector2::new(e.x - seen[0], e.y - seen[1])
    };
    let mut t = table.target(seen[0], seen[1]);
    for _ in 0..30 {
        let r = residual(&t);
        if r.norm() < 1e-12 {
            return Ok(t);
        }
        let h = 1e-6;
        let rx = (residual(&(t + Vector3::new(h, 0.0, 0.0))) - r) / h;
        let ry = (residual(&(t + Vector3::new(0.0, h, 0.0))) - r) / h;
        let jac = nalgebra::Matrix2::from_columns(&[rx, ry]);
        let step = jac.try_inverse().ok_or_else(|| {
            Error::Infeasible("the vision estimate is not invertible on the table".into())
        })? * r;
        t.x -= step[0];
        t.y -= step[1];
    }
    Err(Error::Infeasible(format!(
        "no object on the table is seen at {seen:?}"
    )))
}

/// One CB-i reaching example to the true `target`, tagged with `query`.
fn humanoid_example(target: &Vector3<f64>, query: Vector3<f64>) -> Result<Example> {
    Ok(Example {
        query: query.iter().copied().collect(),
        trajectory: humanoid_reach_trajectory(target)?,
        periodic: None,
        extras: vec![],
    })
}

/// One CB-i reaching example: [`humanoid_reach_trajectory`] to the true `target`, tagged with
/// the *estimated* position [`humanoid_query`].
pub fn humanoid_reach_example(vision: &StereoVision, target: &Vector3<f64>) -> Result<Example> {
    humanoid_example(target, humanoid_query(vision, target))
}

/// The true object positions and the queries of the 25 CB-i examples (see
/// [`humanoid_reaching`]).
pub fn humanoid_teaching_targets(
    vision: &StereoVision,
) -> Result<Vec<(Vector3<f64>, Vector3<f64>)>> {
    let (x, y) = humanoid_query_area(vision);
    grid2(x, y, 5, 5)
        .into_iter()
        .map(|g| {
            let target = humanoid_target_seen_at(vision, g)?;
            let mut query = humanoid_query(vision, &target);
            // Equal to the grid values up to the Newton tolerance; snapped so that the
            // examples share coordinates exactly, as on a grid (the library's metric, eq 15,
            // measures the spacing of distinct coordinate values).
            query.x = g[0];
            query.y = g[1];
            Ok((target, query))
        })
        .collect()
}

/// Seed of the pixel noise the CB-i seed library is taught through
/// ([`humanoid_reaching_noisy`]).
pub const HUMANOID_NOISE_SEED: u64 = 1;

/// The queries of the 25 CB-i examples when the vision also has its random error: the objects
/// are placed as for [`humanoid_reaching`] (where the noise-free vision sees the grid), and
/// each query is one noisy estimate ([`StereoVision::estimate_noisy`]), so the seen positions
/// scatter around the grid by the pixel noise.
pub fn humanoid_teaching_targets_noisy(
    vision: &StereoVision,
    noise: &mut PixelNoise,
) -> Result<Vec<(Vector3<f64>, Vector3<f64>)>> {
    Ok(humanoid_teaching_targets(vision)?
        .into_iter()
        .map(|(target, _)| {
            let seen = vision.estimate_noisy(&vision.look_at(&target), &target, noise);
            (target, seen)
        })
        .collect())
}

/// The 25 CB-i reaching examples taught through a vision with its random error (`noise`,
/// [`PixelNoise::cbi`] for the seed library): as [`humanoid_reaching`], each query a noisy
/// estimate ([`humanoid_teaching_targets_noisy`]).
pub fn humanoid_reaching_noisy(
    vision: &StereoVision,
    noise: &mut PixelNoise,
) -> Result<Vec<Example>> {
    humanoid_teaching_targets_noisy(vision, noise)?
        .iter()
        .map(|(target, query)| humanoid_example(target, *query))
        .collect()
}

/// The 25 table-avoiding CB-i reaching examples of Section III-C.
///
/// As on the robot, the queries are what the vision sees, and the teacher placed the objects
/// so that the *seen* positions form a 5 x 5 grid (x and y) over [`humanoid_query_area`]
/// (about 3.4 x 5.7 cm spacing); the true positions ([`humanoid_target_seen_at`]) lie on a
/// slightly distorted grid on the table, about (1.6, -4.2) cm from the seen ones. Query =
/// the full 3-D estimate (its z varies smoothly with the position, by the vision error). Each
/// trajectory reaches the true object ([`humanoid_reach_trajectory`]).
pub fn humanoid_reaching(vision: &StereoVision) -> Result<Vec<Example>> {
    humanoid_teaching_targets(vision)?
        .iter()
        .map(|(target, query)| humanoid_example(target, *query))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::teach::tests::{
        assert_inside_limits, discrete, final_position, run, stats, with_bandwidth,
    };
    use dmp::Primitive;
    use dmp::{LibraryConfig, TaskLibrary};

    #[test]
    fn humanoid_examples_avoid_the_table_and_reach_the_true_targets() {
        let kin = CbiArm::new();
        let vision = StereoVision::cbi();
        let table = humanoid_table();
        let examples = humanoid_reaching(&vision).unwrap();
        assert_eq!(examples.len(), 25);
        let taught = humanoid_teaching_targets(&vision).unwrap();
        for (ex, (t, _)) in examples.iter().zip(&taught) {
            let t = *t;
            assert!((t.z - table.target_z()).abs() < 1e-12 && table.is_over(&t));
            assert_eq!(ex.trajectory.dofs(), 7);
            // Final FK = the true target; the query is the vision estimate, not the truth.
            assert!((kin.forward(final_position(ex)) - t).norm() < 1e-8);
            let q = Vector3::new(ex.query[0], ex.query[1], ex.query[2]);
            assert!((q - humanoid_query(&vision, &t)).norm() < 1e-10);
            assert!(
                (q - t).norm() > 0.03,
                "the query should carry the vision error"
            );
            // Over the table the hand never comes closer than 4 cm to the top (the grasp point is
            // 5 cm above it), and it crosses the near edge at least 7 cm above.
            let mut crossed = false;
            for j in 0..ex.trajectory.len() {
                let p = kin.forward(ex.trajectory.position(j));
                if table.is_over(&p) {
                    assert!(p.z > table.top_z + 0.04, "sample {j}: {p:?}");
                    if !crossed {
                        assert!(p.z > table.top_z + 0.07, "edge crossing at {p:?}");
                        crossed = true;
                    }
                }
            }
            assert!(crossed);
            // Approach from above: 0.3 s before the end the hand is higher than the target.
            let n = ex.trajectory.len();
            let before = kin.forward(ex.trajectory.position(n - 1 - 60));
            assert!(before.z > t.z + 1e-3);
            assert_inside_limits(&kin, ex);
        }
        // The seen positions form a grid: 5 distinct x and 5 distinct y values.
        let mut xs: Vec<f64> = examples.iter().map(|e| e.query[0]).collect();
        xs.dedup();
        let mut ys: Vec<f64> = examples.iter().map(|e| e.query[1]).collect();
        ys.sort_by(f64::total_cmp);
        ys.dedup();
        assert_eq!((xs.len(), ys.len()), (5, 5));
        // Every object placed in the target area is seen inside the taught grid.
        let (ax, ay) = humanoid_query_area(&vision);
        for p in table.grid(9, 9) {
            let e = humanoid_query(&vision, &p);
            assert!(
                (ax[0] - 1e-9..=ax[1] + 1e-9).contains(&e.x),
                "{p:?} -> {e:?}"
            );
            assert!(
                (ay[0] - 1e-9..=ay[1] + 1e-9).contains(&e.y),
                "{p:?} -> {e:?}"
            );
        }
        // The start is below the table top, beside the table: a straight line would cut the edge.
        let p0 = kin.forward(&CBI_HOME);
        assert!(p0.z < table.top_z && p0.x < table.edge_x);
    }

    #[test]
    fn the_library_taught_through_pixel_noise_answers_every_neighbour_midpoint() {
        // The seed's library (`humanoid-reach`): its queries scatter around the grid by the
        // pixel noise. Every midpoint between two grid neighbours' (noisy) queries has examples
        // in the kernel support at the robot tasks' c = 1.2 (under the 1-D gap reading of eq
        // (15) every one of them was OUTSIDE_SUPPORT).
        let vision = StereoVision::cbi();
        let examples =
            humanoid_reaching_noisy(&vision, &mut PixelNoise::cbi(HUMANOID_NOISE_SEED)).unwrap();
        let queries: Vec<Vec<f64>> = examples.iter().map(|e| e.query.clone()).collect();
        let lib = TaskLibrary::new(examples, LibraryConfig::discrete(30)).unwrap();
        let mut answered = 0;
        for j in 0..25 {
            for k in [j + 1, j + 5] {
                if k >= 25 || (k == j + 1 && k % 5 == 0) {
                    continue;
                }
                let mid: Vec<f64> = queries[j]
                    .iter()
                    .zip(&queries[k])
                    .map(|(a, b)| 0.5 * (a + b))
                    .collect();
                let out = lib.generalize(&mid, &with_bandwidth(1.2));
                assert!(out.is_ok(), "midpoint of {j} and {k}: {:?}", out.err());
                answered += 1;
            }
        }
        assert_eq!(answered, 40);
    }

    #[test]
    fn humanoid_library_maps_vision_estimates_to_true_targets() {
        let kin = CbiArm::new();
        let vision = StereoVision::cbi();
        let table = humanoid_table();
        let lib = TaskLibrary::new(
            humanoid_reaching(&vision).unwrap(),
            LibraryConfig::discrete(30),
        )
        .unwrap();
        // In-between objects: the centres of the cells of the true teaching positions.
        let taught = humanoid_teaching_targets(&vision).unwrap();
        let mut between = vec![];
        for i in 0..4 {
            for k in 0..4 {
                let c = [
                    i * 5 + k,
                    i * 5 + k + 1,
                    (i + 1) * 5 + k,
                    (i + 1) * 5 + k + 1,
                ];
                between.push(c.iter().map(|&j| taught[j].0).sum::<Vector3<f64>>() / 4.0);
            }
        }
        for c in [2.2, 1.2] {
            let mut errors = vec![];
            let mut clearance = f64::INFINITY;
            let mut raw_vision = vec![];
            for &target in &between {
                let query = humanoid_query(&vision, &target);
                raw_vision.push((query - target).norm());
                let out = lib
                    .generalize(query.as_slice(), &with_bandwidth(c))
                    .unwrap();
                let dmp = discrete(&out.policy);
                let (end, _, all) = run(dmp, &CBI_HOME, dmp.tau(), 0.005);
                errors.push((kin.forward(&end) - target).norm());
                for q in all.chunks(7) {
                    let p = kin.forward(q);
                    if table.is_over(&p) {
                        clearance = clearance.min(p.z - table.top_z);
                    }
                }
            }
            let (mean, max) = stats(&errors);
            let (vmean, _) = stats(&raw_vision);
            eprintln!(
                "humanoid reaching, c = {c}: final error vs the TRUE target at t = tau over 16 in-between objects: mean {:.3} mm, max {:.3} mm (raw vision error {:.1} cm); lowest hand over the table {:.1} cm above the top",
                mean * 1e3,
                max * 1e3,
                vmean * 100.0,
                clearance * 100.0
            );
            assert!(max < 0.01, "c = {c}: {max}");
            assert!(clearance > 0.03, "{clearance}");
        }
    }
}
