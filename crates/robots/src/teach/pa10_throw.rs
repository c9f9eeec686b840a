//! PA-10 throwing (Sections III-D, III-E): 20 throws of the planar throwing chain
//! ([`ThrowingChain`], joints S2, E1, W1) from the wind-up posture [`THROW_WIND_UP`] at targets
//! in front of the robot; query = the target `[distance, height]`, one extra output = the
//! release time. The motion is a [`Throw`] (two quintics per joint); the flight of the ball is
//! [`crate::ballistics`].

use super::{grid2, uniform_times};
use crate::ballistics;
use crate::error::{Error, Result};
use crate::kinematics::Kinematics;
use crate::models::{THROW_WIND_UP, ThrowingChain};
use crate::throw::{Swing, Throw};
use dmp::Example;
use nalgebra::Vector3;

/// Release posture `[S2, E1, W1]` of every throw (rad): the upper arm vertical, the forearm
/// tilted back 40 deg, the flange at about (-0.38, 1.20) m, above and behind the shoulder,
/// where the swing's hand velocity points forward and 30 deg up.
pub const THROW_RELEASE: [f64; 3] = [0.0, -0.7, -0.1];
/// Duration of the deceleration after the release (s).
pub const THROW_FOLLOW_THROUGH: f64 = 0.4;
/// Sampling period of the throwing examples (s).
pub const THROW_DT: f64 = 0.002;
/// Landing distances of the throwing grid (m in front of the base, along x).
pub const THROW_DISTANCE: [f64; 2] = [1.0, 2.0];
/// Target heights of the throwing grid (m above the floor, z = 0).
pub const THROW_HEIGHT: [f64; 2] = [0.0, 0.45];

/// The 20 throwing targets `[distance, height]`: 5 distances (0.25 m apart) x 4 heights
/// (0.15 m apart) over [`THROW_DISTANCE`] x [`THROW_HEIGHT`], height varying fastest. A target
/// is the point where the descending ball must cross the height `height` (a basket's rim, the
/// floor at height 0) at `distance` in front of the robot; the chain is planar, so this is the
/// whole task description.
pub fn throw_targets() -> Vec<[f64; 2]> {
    grid2(THROW_DISTANCE, THROW_HEIGHT, 5, 4)
}

/// Whether `[distance, height]` lies inside the throwing grid.
pub fn throw_target_inside(target: &[f64; 2]) -> bool {
    (THROW_DISTANCE[0]..=THROW_DISTANCE[1]).contains(&target[0])
        && (THROW_HEIGHT[0]..=THROW_HEIGHT[1]).contains(&target[1])
}

/// Where a ball released by `chain` at joint state `(q, qd)` descends through the height
/// `floor_z` ([`ballistics::landing`], eq 20), or `None` if its apex stays below `floor_z`.
pub fn landing_point(
    chain: &ThrowingChain,
    q: &[f64],
    qd: &[f64],
    floor_z: f64,
) -> Option<Vector3<f64>> {
    let p = chain.forward(q);
    let v = chain.hand_velocity(q, qd);
    ballistics::landing(&p, &v, floor_z).map(|l| l.point)
}

/// The miss (m) of a ball released at `(q, qd)` aimed at `target = [distance, height]`
/// ([`ballistics::miss`] in the chain's vertical x-z plane): the horizontal distance from
/// `distance` where the descending ball crosses `height`; if the ball never rises to
/// `height`, the distance from its apex to the target.
pub fn throw_miss(chain: &ThrowingChain, q: &[f64], qd: &[f64], target: &[f64; 2]) -> f64 {
    let p = chain.forward(q);
    let v = chain.hand_velocity(q, qd);
    ballistics::miss([p.x, p.z], [v.x, v.z], *target)
}

/// The swing of every throw: the joint-space direction `u = q_rel - q_wind` (rad) and the hand
/// velocity `J(q_rel) u` it produces at release (m/s per unit joint speed along `u`).
pub fn throw_swing(chain: &ThrowingChain) -> ([f64; 3], Vector3<f64>) {
    let u = [0, 1, 2].map(|i| THROW_RELEASE[i] - THROW_WIND_UP[i]);
    (u, chain.hand_velocity(&THROW_RELEASE, &u))
}

/// The release angle of every throw (rad above the horizontal, about 30 deg).
pub fn throw_release_angle() -> f64 {
    let (_, d) = throw_swing(&ThrowingChain::new());
    d.z.atan2(d.x)
}

/// The throw to `target = [distance, height]`.
///
/// Every throw swings along the same joint-space line from [`THROW_WIND_UP`] through
/// [`THROW_RELEASE`], which releases the ball at the fixed angle [`throw_release_angle`]; only
/// the speed differs: the release speed `s` ([`ballistics::speed_at_angle`], within 3 % of the
/// minimum speed over the grid) sets the joint velocities `qd = s u / |J u|` and the release
/// time `t_r = 2 |J u| / s` (0.43-0.72 s). Each joint moves on a quintic from rest to
/// `(q_rel, qd, 0)` at `t_r`, which with `q_rel - q_wind = qd t_r / 2` is the monotone
/// acceleration `qd (3 s^2 - 2 s^3)` (no velocity overshoot), then on a quintic to rest at
/// `q_rel + qd T_f / 2` after the follow-through `T_f =` [`THROW_FOLLOW_THROUGH`]. Errors: the
/// target cannot be hit, or a joint would exceed its position or velocity limit (180 deg/s on
/// the PA-10; the fastest throw of the grid needs 2.74 rad/s).
pub fn throw(target: &[f64; 2]) -> Result<Throw<3>> {
    let chain = ThrowingChain::new();
    let q_rel = THROW_RELEASE;
    let p = chain.forward(&q_rel);
    let (u, d) = throw_swing(&chain);
    let alpha = d.z.atan2(d.x);
    let speed = ballistics::speed_at_angle([p.x, p.z], *target, alpha)
        .filter(|s| s.is_finite())
        .ok_or_else(|| {
            Error::Infeasible(format!(
                "no release speed at {:.1} deg from ({:.3}, {:.3}) reaches {target:?}",
                alpha.to_degrees(),
                p.x,
                p.z
            ))
        })?;
    let rate = speed / d.norm();
    let swing = Swing {
        start: THROW_WIND_UP,
        release: q_rel,
        release_velocity: u.map(|ui| rate * ui),
        release_time: 2.0 / rate,
        follow_through: THROW_FOLLOW_THROUGH,
    };
    let throw = Throw::new(*target, [speed * alpha.cos(), speed * alpha.sin()], &swing)?;
    // Limits, checked densely on the analytic motion.
    let steps = 1000;
    for k in 0..=steps {
        let t = throw.duration * k as f64 / steps as f64;
        let s = throw.at(t);
        chain.check_limits(&s.map(|b| b.p))?;
        chain.check_velocity(&s.map(|b| b.v))?;
    }
    Ok(throw)
}

/// One throwing example: [`throw`] sampled every [`THROW_DT`] (about; the last sample exactly
/// at the end), query `[distance, height]`, `extras = [release_time]` (generalized with tau;
/// the agent releases the ball then).
pub fn throw_example(target: &[f64; 2]) -> Result<Example> {
    let t = throw(target)?;
    let n = (t.duration / THROW_DT).round() as usize + 1;
    Ok(Example {
        query: target.to_vec(),
        trajectory: t.trajectory(uniform_times(t.duration, n))?,
        periodic: None,
        extras: vec![t.release_time],
    })
}

/// The 20 throws of Section III-E on [`throw_targets`].
pub fn arm_throwing() -> Result<Vec<Example>> {
    throw_targets().iter().map(throw_example).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::teach::tests::{
        assert_inside_limits, cell_centres, discrete, max_abs, run, stats, with_bandwidth,
    };
    use dmp::{LibraryConfig, TaskLibrary};

    #[test]
    fn throws_land_on_their_targets_within_the_velocity_limit() {
        let chain = ThrowingChain::new();
        let examples = arm_throwing().unwrap();
        assert_eq!(examples.len(), 20);
        let alpha = throw_release_angle();
        assert!((alpha.to_degrees() - 30.0).abs() < 0.5);
        for (ex, target) in examples.iter().zip(throw_targets()) {
            assert_eq!(ex.query, target.to_vec());
            assert!(throw_target_inside(&target));
            let th = throw(&target).unwrap();
            assert_eq!(ex.extras, vec![th.release_time]);
            // The analytic release state lands on the target.
            let s = th.at(th.release_time);
            let (q, qd) = (s.map(|b| b.p), s.map(|b| b.v));
            assert!((q[0] - THROW_RELEASE[0]).abs() < 1e-12);
            let land = landing_point(&chain, &q, &qd, target[1]).unwrap();
            assert!(
                (land.x - target[0]).abs() < 1e-3 && land.y.abs() < 1e-12,
                "{land:?}"
            );
            assert!(throw_miss(&chain, &q, &qd, &target) < 1e-3);
            // The sampled trajectory agrees with the analytic one at the sample nearest release.
            let tr = &ex.trajectory;
            let j = tr
                .times()
                .iter()
                .enumerate()
                .min_by(|a, b| {
                    (a.1 - th.release_time)
                        .abs()
                        .total_cmp(&(b.1 - th.release_time).abs())
                })
                .unwrap()
                .0;
            let sj = th.at(tr.times()[j]);
            assert!((tr.velocity(j)[1] - sj[1].v).abs() < 1e-12);
            // Close to the slowest possible throw.
            let p = chain.forward(&q);
            let vmin = ballistics::min_speed_velocity([p.x, p.z], target);
            let (vs, vm) = (
                th.release_velocity[0].hypot(th.release_velocity[1]),
                vmin[0].hypot(vmin[1]),
            );
            assert!(vs >= vm - 1e-9 && vs < 1.03 * vm, "{vs} vs {vm}");
            // Starts and ends at rest; starts at the wind-up posture.
            assert_eq!(tr.position(0), &THROW_WIND_UP);
            assert!(max_abs(tr.velocity(0)) < 1e-12 && max_abs(tr.velocity(tr.len() - 1)) < 1e-9);
            assert!(tr.len() >= 400);
            assert_inside_limits(&chain, ex);
            // The stored (analytic) velocities too.
            for k in 0..tr.len() {
                chain.check_velocity(tr.velocity(k)).unwrap();
            }
        }
        assert_eq!(chain.home(), THROW_WIND_UP.to_vec());
    }

    #[test]
    fn throws_beyond_the_velocity_limit_are_refused() {
        match throw(&[4.0, 0.0]) {
            Err(Error::VelocityLimit { joint, .. }) => assert!(["S2", "E1"].contains(&joint)),
            other => panic!("expected a velocity-limit error, got {other:?}"),
        }
        assert!(matches!(throw(&[-1.0, 0.0]), Err(Error::Infeasible(_))));
        // A ball that never rises to the target height has no landing point.
        let chain = ThrowingChain::new();
        assert!(landing_point(&chain, &THROW_RELEASE, &[0.0; 3], 3.0).is_none());
        assert!(throw_miss(&chain, &THROW_RELEASE, &[0.0; 3], &[1.0, 3.0]) > 1.0);
    }

    #[test]
    fn throwing_library_hits_in_between_targets() {
        let chain = ThrowingChain::new();
        let lib = TaskLibrary::new(arm_throwing().unwrap(), LibraryConfig::discrete(30)).unwrap();
        for c in [2.2, 1.2] {
            let mut misses = vec![];
            let mut release_err: f64 = 0.0;
            for target in cell_centres(THROW_DISTANCE, THROW_HEIGHT, 5, 4) {
                let out = lib.generalize(&target, &with_bandwidth(c)).unwrap();
                let dmp = discrete(&out.policy);
                let t_r = out.extras[0];
                release_err = release_err.max((t_r - throw(&target).unwrap().release_time).abs());
                let (q, qd, _) = run(dmp, &THROW_WIND_UP, t_r, 0.001);
                misses.push(throw_miss(&chain, &q, &qd, &target));
            }
            let (mean, max) = stats(&misses);
            eprintln!(
                "throwing, c = {c}: miss over 12 in-between targets: mean {:.2} cm, max {:.2} cm; release-time error max {:.1} ms",
                mean * 100.0,
                max * 100.0,
                release_err * 1e3
            );
            assert!(max < 0.05, "c = {c}: {max}");
        }
    }
}
