//! How a task's outcome is measured at the end of an execution: the final Cartesian error of a
//! reach, where a thrown ball lands, the height a drum stroke hits.

use dmplab_robots::ballistics;
use dmplab_robots::nalgebra::Vector3;

/// What the report measures, chosen from the policy (see [`Outcome::of`]).
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// No task-defined target: the report gives the final state only.
    None,
    /// The hand should end at `target` (base frame, m).
    Reach { target: Vector3<f64> },
    /// The ball, released at the policy's release time, should land on `target`.
    Throw { target: Vector3<f64> },
    /// Drumming: every other stroke should hit the cymbal at `cymbal` (base frame, m); the
    /// query is the cymbal's height in the paper's drumming frame.
    Drum { height: f64, cymbal: Vector3<f64> },
}

impl Outcome {
    /// The outcome a policy defines, from its kind, query and extras:
    /// a policy with a `release_time` extra is a throw at the query's landing point; a periodic
    /// policy with a 1-D query is drumming on the CB-i's cymbal at that height (the drum set of
    /// `dmplab_robots::teach`: only the humanoid drums); a discrete policy with a 3-D query is a
    /// reach to that point. Anything else has no task-defined target.
    pub fn of(periodic: bool, query: &[f64], extra_names: &[String]) -> Self {
        let point = match query {
            [x, y, z] => Some(Vector3::new(*x, *y, *z)),
            _ => None,
        };
        if extra_names.iter().any(|n| n == "release_time")
            && let Some(target) = throw_target(query)
        {
            return Outcome::Throw { target };
        }
        match (periodic, query, point) {
            (true, [h], _) => Outcome::Drum {
                height: *h,
                cymbal: cymbal_point(*h),
            },
            (false, _, Some(target)) => Outcome::Reach { target },
            _ => Outcome::None,
        }
    }
}

/// The landing point of a throw query: the planar throw's query is (distance along the base x
/// axis, height of the target) in the arm's vertical throwing plane y = 0.
pub fn throw_target(query: &[f64]) -> Option<Vector3<f64>> {
    match query {
        [x, z] => Some(Vector3::new(*x, 0.0, *z)),
        [x, y, z] => Some(Vector3::new(*x, *y, *z)),
        _ => None,
    }
}

/// The point a drum stroke should hit on a cymbal at `height` (drumming frame, Section III-G).
pub fn cymbal_point(height: f64) -> Vector3<f64> {
    use dmplab_robots::teach::{CYMBAL_XY, DRUM_FRAME_Z};
    Vector3::new(CYMBAL_XY[0], CYMBAL_XY[1], DRUM_FRAME_Z + height)
}

/// Where a ball released at `position` with `velocity` crosses the horizontal plane
/// z = `height` on its way down, by the ballistic flight of eq (20)
/// ([`ballistics::landing`]). `None` when it never comes down to that height after the release
/// (its apex stays below, or it is released below the plane already falling).
pub fn landing(
    position: Vector3<f64>,
    velocity: Vector3<f64>,
    height: f64,
) -> Option<Vector3<f64>> {
    // NaN-safe: a NaN time fails the test.
    ballistics::landing(&position, &velocity, height)
        .filter(|l| l.time >= 0.0)
        .map(|l| l.point)
}

#[cfg(test)]
mod tests {
    use super::*;
    use dmplab_robots::ballistics::GRAVITY;

    #[test]
    fn landing_follows_eq_20() {
        // Thrown horizontally at 3 m/s from 1.25 m: falls for 0.5048 s.
        let p = landing(
            Vector3::new(0.0, 0.0, 1.25),
            Vector3::new(3.0, 0.0, 0.0),
            0.0,
        )
        .unwrap();
        let t = (2.0 * 1.25 / GRAVITY).sqrt();
        assert!((p.x - 3.0 * t).abs() < 1e-12 && p.z == 0.0);
        // Up and back down to its own height: range v^2 sin(2a) / g.
        let v = 4.0 / 2f64.sqrt();
        let p = landing(Vector3::new(0.0, 0.0, 0.0), Vector3::new(v, 0.0, v), 0.0).unwrap();
        assert!((p.x - 16.0 / GRAVITY).abs() < 1e-12);
        assert!(landing(Vector3::zeros(), Vector3::new(1.0, 0.0, 1.0), 5.0).is_none());
        // Released below the plane and falling: it crossed the plane before the release.
        assert!(landing(Vector3::zeros(), Vector3::new(1.0, 0.0, -5.0), 0.5).is_none());
    }

    #[test]
    fn outcome_follows_the_policy() {
        let none: [String; 0] = [];
        let release = ["release_time".to_string()];
        assert!(matches!(
            Outcome::of(false, &[0.1, 0.2, 0.3], &none),
            Outcome::Reach { .. }
        ));
        assert!(matches!(
            Outcome::of(true, &[0.4], &none),
            Outcome::Drum { .. }
        ));
        assert!(matches!(
            Outcome::of(false, &[2.0, 0.5], &release),
            Outcome::Throw { .. }
        ));
        assert_eq!(Outcome::of(false, &[0.1], &none), Outcome::None);
    }
}
