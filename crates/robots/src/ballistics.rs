//! Ballistic flight of a released ball, eq (20): `x = x0 + v0 t cos(alpha)`,
//! `y = y0 + v0 t sin(alpha) - g t^2 / 2`, written with the velocity components
//! `(v_h, v_z) = v0 (cos alpha, sin alpha)`.
//!
//! The one home of the formula in the workspace: the PA-10 throwing teacher
//! ([`crate::teach`]), the 2R throwing study of `dmplab-repro` and the robot agents' outcome of a
//! throw all call it. Planar functions take points and velocities in the vertical plane of the
//! throw as `[horizontal, vertical]` (the 2R study's `(x, y)`, the PA-10's `(x, z)`);
//! [`landing`] works in a 3-D base frame with z up.

use nalgebra::Vector3;

/// Gravitational acceleration (m/s^2), acting along the negative vertical axis.
pub const GRAVITY: f64 = 9.81;

/// The height `t` seconds after release from height `z0` with vertical speed `vz`:
/// `z0 + vz t - g t^2 / 2`.
pub fn height_at(z0: f64, vz: f64, t: f64) -> f64 {
    z0 + vz * t - 0.5 * GRAVITY * t * t
}

/// The time after release at which a ball released at height `z0` with vertical speed `vz`
/// passes `height` on its way down: the later root of `height_at(z0, vz, t) = height`. `None`
/// if its apex stays below `height` (or an input is NaN). The root is negative when the ball
/// starts below `height` already falling: the parabola crossed it before the release.
pub fn descent_time(z0: f64, vz: f64, height: f64) -> Option<f64> {
    // g/2 t^2 - vz t + (height - z0) = 0; the later root descends.
    let disc = vz * vz + 2.0 * GRAVITY * (z0 - height);
    // NaN-safe: a NaN discriminant fails this test.
    (disc >= 0.0).then(|| (vz + disc.sqrt()) / GRAVITY)
}

/// The time of the apex after release (0 for a ball already descending).
pub fn apex_time(vz: f64) -> f64 {
    (vz / GRAVITY).max(0.0)
}

/// The position of the ball `t` seconds after release from `p0` with velocity `v0`, eq (20).
pub fn position(p0: [f64; 2], v0: [f64; 2], t: f64) -> [f64; 2] {
    [p0[0] + v0[0] * t, height_at(p0[1], v0[1], t)]
}

/// The horizontal coordinate where the ball, descending, passes height `y`; `None` if its apex
/// stays below `y`.
pub fn descending_crossing(p0: [f64; 2], v0: [f64; 2], y: f64) -> Option<f64> {
    descent_time(p0[1], v0[1], y).map(|t| p0[0] + v0[0] * t)
}

/// The miss of a throw at `target` (m): the horizontal distance from the target where the
/// descending ball crosses the target height (Section III-D). A ball whose apex stays below the
/// target height has no such crossing; its miss is then the distance from the apex to the
/// target (never smaller than the vertical shortfall).
pub fn miss(p0: [f64; 2], v0: [f64; 2], target: [f64; 2]) -> f64 {
    match descending_crossing(p0, v0, target[1]) {
        Some(x) => (x - target[0]).abs(),
        None => {
            let apex = position(p0, v0, apex_time(v0[1]));
            (apex[0] - target[0]).hypot(apex[1] - target[1])
        }
    }
}

/// The slowest release velocity that carries the ball from `p0` through `target` (`dx > 0`).
///
/// For `dx = x_t - x0`, `dy = y_t - y0`, `R = |(dx, dy)|`, eq (20) gives the minimum speed
/// `v0^2 = g (dy + R)` at `tan(alpha) = (dy + R) / dx`, i.e. `vx = dx sqrt(g / 2R)` and
/// `vy = (dy + R) sqrt(g / 2R)`. The ball is then descending at the target.
pub fn min_speed_velocity(p0: [f64; 2], target: [f64; 2]) -> [f64; 2] {
    let (dx, dy) = (target[0] - p0[0], target[1] - p0[1]);
    let r = dx.hypot(dy);
    let k = (GRAVITY / (2.0 * r)).sqrt();
    [dx * k, (dy + r) * k]
}

/// The release speed (m/s) for which a ball leaving `from` at angle `alpha` (rad above the
/// horizontal) descends through `to`, from eq (20):
/// `v^2 = g dx^2 / (2 cos^2(alpha) (dx tan(alpha) - dz))`; `None` if no speed does.
pub fn speed_at_angle(from: [f64; 2], to: [f64; 2], alpha: f64) -> Option<f64> {
    let (dx, dz) = (to[0] - from[0], to[1] - from[1]);
    let den = 2.0 * alpha.cos().powi(2) * (dx * alpha.tan() - dz);
    (dx > 0.0 && den > 0.0).then(|| (GRAVITY * dx * dx / den).sqrt())
}

/// Where and when a ball crosses a horizontal plane on its way down.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Landing {
    /// Time after release (s); negative when the crossing lies before the release (see
    /// [`descent_time`]).
    pub time: f64,
    /// The crossing point (base frame, m); its z is the plane's height.
    pub point: Vector3<f64>,
}

/// Where a ball released at `position` with `velocity` (base frame, z up) crosses the
/// horizontal plane z = `height` descending: `p(t) = p_r + v_r t - g t^2 e_z / 2` of eq (20) at
/// [`descent_time`]. `None` when its apex stays below the plane.
pub fn landing(position: &Vector3<f64>, velocity: &Vector3<f64>, height: f64) -> Option<Landing> {
    let t = descent_time(position.z, velocity.z, height)?;
    Some(Landing {
        time: t,
        point: Vector3::new(
            position.x + velocity.x * t,
            position.y + velocity.y * t,
            height,
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minimum_speed_throw_hits_descending() {
        let p0 = [-0.73, 1.67];
        for target in [[1.2, 0.1], [5.2, 2.1], [3.0, 1.0], [1.2, 2.1]] {
            let v = min_speed_velocity(p0, target);
            assert!(miss(p0, v, target) < 1e-12, "{target:?}");
            // Descending at the target: the crossing is the later root.
            let t = (target[0] - p0[0]) / v[0];
            assert!(v[1] - GRAVITY * t < 0.0);
            // Minimum speed: perturbing the angle at the same speed cannot reach the target,
            // and no slower throw passes through it.
            let speed = v[0].hypot(v[1]);
            let (dx, dy) = (target[0] - p0[0], target[1] - p0[1]);
            assert!((speed * speed - GRAVITY * (dy + dx.hypot(dy))).abs() < 1e-9);
            let slower = [0.999 * v[0], 0.999 * v[1]];
            assert!(miss(p0, slower, target) > 1e-4);
        }
    }

    #[test]
    fn crossing_and_apex_fallback() {
        // Straight up at 2 m/s from the origin: apex at 2^2 / (2 g) m.
        let apex = 4.0 / (2.0 * GRAVITY);
        assert!(descending_crossing([0.0, 0.0], [1.0, 2.0], apex + 0.01).is_none());
        let m = miss([0.0, 0.0], [1.0, 2.0], [0.0, apex + 0.01]);
        let expect = (2.0 / GRAVITY).hypot(0.01);
        assert!((m - expect).abs() < 1e-12);
        // Flat throw from height 1: lands at x = vx sqrt(2 / g).
        let x = descending_crossing([0.0, 1.0], [3.0, 0.0], 0.0).unwrap();
        assert!((x - 3.0 * (2.0 / GRAVITY).sqrt()).abs() < 1e-12);
        let p = position([0.0, 1.0], [3.0, 0.0], (2.0 / GRAVITY).sqrt());
        assert!(p[1].abs() < 1e-12);
    }

    #[test]
    fn speed_at_angle_passes_through_the_target() {
        let (from, to) = ([0.0, 1.0], [2.0, 0.5]);
        let alpha = 30f64.to_radians();
        let s = speed_at_angle(from, to, alpha).unwrap();
        let v = [s * alpha.cos(), s * alpha.sin()];
        assert!(miss(from, v, to) < 1e-12);
        // Aimed below the target: no speed reaches it; nor one behind the thrower.
        assert!(speed_at_angle(from, [2.0, 3.0], 0.0).is_none());
        assert!(speed_at_angle(from, [-1.0, 0.0], alpha).is_none());
    }

    #[test]
    fn landing_follows_eq_20_in_the_base_frame() {
        // Thrown horizontally at 3 m/s from 1.25 m: falls for sqrt(2 h / g) s.
        let l = landing(
            &Vector3::new(0.0, 0.2, 1.25),
            &Vector3::new(3.0, -1.0, 0.0),
            0.0,
        )
        .unwrap();
        let t = (2.0 * 1.25 / GRAVITY).sqrt();
        assert!((l.time - t).abs() < 1e-12);
        assert!((l.point.x - 3.0 * t).abs() < 1e-12 && (l.point.y - (0.2 - t)).abs() < 1e-12);
        assert_eq!(l.point.z, 0.0);
        // Released below the plane and falling: the crossing lies before the release.
        let before = landing(&Vector3::zeros(), &Vector3::new(1.0, 0.0, -5.0), 0.5).unwrap();
        assert!(before.time < 0.0);
        assert!(landing(&Vector3::zeros(), &Vector3::new(1.0, 0.0, 1.0), 5.0).is_none());
        assert!(landing(&Vector3::zeros(), &Vector3::new(1.0, 0.0, f64::NAN), 0.0).is_none());
    }
}
