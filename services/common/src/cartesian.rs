//! Cartesian (pose) tasks between the wire and the math: `MOVEMENT_KIND_CARTESIAN`
//! demonstrations (positions x, y, z plus unit quaternions w, x, y, z) into
//! [`dmp::cartesian::CartesianExample`]s, the task configuration into a
//! [`CartesianLibraryConfig`], a [`GeneralizedPose`] into a wire policy and back.
//!
//! Bad input is a typed wire error naming the field, as for joint-space demonstrations:
//! - a NaN or infinite value: `INVALID_ARGUMENT`, field `orientations` (or `positions`, `times`);
//! - a quaternion whose norm differs from 1 by 1e-6 or more: `INVALID_ARGUMENT`, field
//!   `orientations`, the sample named. Within the tolerance it is normalized: that absorbs
//!   single-precision round-off (trackers, float32 files) and nothing that is not meant as a
//!   rotation ([`dmp::cartesian::UNIT_NORM_TOLERANCE`]);
//! - a step between consecutive samples larger than `TaskConfig.max_orientation_step` on the
//!   nearer sheet (`q` or `-q`): `INVALID_ARGUMENT`, field `orientations` (a sign flip alone is
//!   repaired, never an error);
//! - fewer samples than basis functions: `INVALID_ARGUMENT`, field `times`;
//! - an example goal orientation farther from the examples' mean than `max_goal_spread`:
//!   `INCONSISTENT` at model build; a generalized one: `EXTRAPOLATION`.

use crate::convert::{self, PolicyContext, from_dmp};
use crate::wire::error;
use dmp::cartesian::{
    CartesianExample, CartesianLibraryConfig, GeneralizedPose, OrientationTrajectory,
    PoseTrajectory, QuaternionPath,
};
use dmp::{
    CartesianDmp, CartesianError, DiscreteDmp, Generalized, OrientationDmp, Policy, Primitive,
    UnitQuaternion, Weights,
};
use dmplab_proto::v1::{self, ErrorCode, MovementKind};

/// Defaults of the Cartesian fields of a task configuration left at zero.
pub const DEFAULT_MAX_ORIENTATION_STEP: f64 = QuaternionPath::DEFAULT_MAX_STEP;
pub const DEFAULT_MAX_GOAL_SPREAD: f64 = 2.0 * std::f64::consts::FRAC_PI_3;
/// About 3 degrees: GPR between examples may overshoot the examples' own largest angle from
/// their mean by a fraction of a degree; beyond this it extrapolates the orientation.
pub const DEFAULT_ORIENTATION_MARGIN: f64 = 0.05;
/// The position DOFs of a Cartesian task.
pub const POSITION_NAMES: [&str; 3] = ["x", "y", "z"];

fn invalid(message: impl Into<String>, field: impl Into<String>) -> v1::Error {
    error(ErrorCode::InvalidArgument, message, field)
}

/// Whether a (resolved) configuration is a Cartesian task's.
pub fn is_cartesian(config: &v1::TaskConfig) -> bool {
    convert::kind(config.kind) == MovementKind::Cartesian
}

/// Fills the Cartesian defaults of a configuration of kind Cartesian (DOF names x, y, z; the
/// orientation step, spread and margin) and checks them.
pub fn resolve(c: &mut v1::TaskConfig) -> Result<(), v1::Error> {
    if c.dof_names.is_empty() {
        c.dof_names = POSITION_NAMES.map(String::from).to_vec();
    }
    if c.dof_names.len() != 3 {
        return Err(invalid(
            format!(
                "a Cartesian task has three position DOFs (x, y, z), not {}",
                c.dof_names.len()
            ),
            "config.dof_names",
        ));
    }
    if !c.extra_names.is_empty() {
        return Err(invalid(
            "Cartesian tasks have no extra outputs",
            "config.extra_names",
        ));
    }
    if !c.kinematics.is_empty() {
        return Err(invalid(
            "a kinematic model maps joint DOFs to the hand; a Cartesian task's DOFs are the hand's position already",
            "config.kinematics",
        ));
    }
    let fill = |v: &mut f64, default: f64| {
        if *v == 0.0 {
            *v = default;
        }
    };
    fill(&mut c.max_orientation_step, DEFAULT_MAX_ORIENTATION_STEP);
    fill(&mut c.max_goal_spread, DEFAULT_MAX_GOAL_SPREAD);
    fill(&mut c.orientation_margin, DEFAULT_ORIENTATION_MARGIN);
    let pi = std::f64::consts::PI;
    if !(c.max_orientation_step > 0.0 && c.max_orientation_step <= pi) {
        return Err(invalid(
            "the largest orientation step must lie in (0, pi] rad",
            "config.max_orientation_step",
        ));
    }
    if !(c.max_goal_spread > 0.0 && c.max_goal_spread < pi) {
        return Err(invalid(
            "the goal orientation spread must lie in (0, pi) rad",
            "config.max_goal_spread",
        ));
    }
    if !(c.orientation_margin.is_finite() && c.orientation_margin >= 0.0) {
        return Err(invalid(
            "the orientation margin must be finite and positive (rad)",
            "config.orientation_margin",
        ));
    }
    Ok(())
}

/// The math configuration of a resolved Cartesian task configuration with bandwidth `c` (the
/// task's, or the one leave-one-out chose on the position part).
pub fn library_config(
    config: &v1::TaskConfig,
    bandwidth: f64,
) -> Result<CartesianLibraryConfig, v1::Error> {
    let joint = convert::library_config(config)?;
    Ok(CartesianLibraryConfig {
        gains: joint.gains,
        n_basis: config.n_basis as usize,
        bandwidth,
        gp: joint.gp,
        max_goal_spread: config.max_goal_spread,
    })
}

/// Unit quaternions of a flat `w, x, y, z` list.
fn quaternions(values: &[f64], samples: usize) -> Result<Vec<[f64; 4]>, v1::Error> {
    if values.len() != 4 * samples {
        return Err(invalid(
            format!(
                "{} orientation values do not fill {samples} samples of four (w, x, y, z)",
                values.len()
            ),
            "orientations",
        ));
    }
    Ok(values
        .chunks_exact(4)
        .map(|c| [c[0], c[1], c[2], c[3]])
        .collect())
}

/// Validates a Cartesian demonstration against its task's configuration and converts it (see
/// the module docs for the errors).
pub fn example_from_wire(
    d: &v1::Demonstration,
    config: &v1::TaskConfig,
) -> Result<CartesianExample, v1::Error> {
    let kind = convert::kind(d.kind);
    if !matches!(kind, MovementKind::Unspecified | MovementKind::Cartesian) {
        return Err(error(
            ErrorCode::Inconsistent,
            format!("a {kind:?} demonstration in a Cartesian task"),
            "kind",
        ));
    }
    if !d.extras.is_empty() {
        return Err(invalid("Cartesian demonstrations have no extras", "extras"));
    }
    if !d.dof_names.is_empty() && d.dof_names.len() != 3 {
        return Err(invalid(
            format!(
                "a Cartesian demonstration has three position DOFs (x, y, z), not {}",
                d.dof_names.len()
            ),
            "dof_names",
        ));
    }
    // The position part: every joint-space check (times, NaN, lengths, samples vs basis, query).
    let mut position = d.clone();
    position.kind = MovementKind::Cartesian as i32;
    let example = convert::example_from_wire(&position, config)?;
    if example.trajectory.dofs() != 3 {
        return Err(invalid(
            format!(
                "a Cartesian demonstration has three positions (x, y, z) per sample, not {}",
                example.trajectory.dofs()
            ),
            "positions",
        ));
    }
    let wxyz = quaternions(&d.orientations, d.times.len())?;
    let step = if config.max_orientation_step > 0.0 {
        config.max_orientation_step
    } else {
        DEFAULT_MAX_ORIENTATION_STEP
    };
    let path = QuaternionPath::with_max_step(d.times.clone(), &wxyz, step)
        .map_err(|e| from_cartesian(&e, "", &[]))?;
    let orientation =
        OrientationTrajectory::from_path(path).map_err(|e| from_cartesian(&e, "", &[]))?;
    let trajectory = PoseTrajectory::new(example.trajectory, orientation)
        .map_err(|e| from_cartesian(&e, "", &[]))?;
    // The start-to-goal turn check of the fit (a path that turns by more than pi).
    dmp::cartesian::fit_orientation(
        trajectory.orientation(),
        config.n_basis as usize,
        convert::library_config(config)?.gains,
    )
    .map_err(|e| from_cartesian(&e, "", &[]))?;
    Ok(CartesianExample {
        query: example.query,
        trajectory,
    })
}

/// Maps a Cartesian math error to a wire error (see [`from_dmp`] for `prefix` and `ids`).
pub fn from_cartesian(e: &CartesianError, prefix: &str, ids: &[String]) -> v1::Error {
    let field = |f: &str| match (prefix.is_empty(), f.is_empty()) {
        (true, _) => f.to_string(),
        (false, true) => prefix.to_string(),
        (false, false) => format!("{prefix}.{f}"),
    };
    let name = |i: usize| ids.get(i).cloned().unwrap_or_else(|| format!("#{i}"));
    let message = e.to_string();
    match e {
        CartesianError::Dmp(e) => from_dmp(e, prefix, ids),
        CartesianError::NonUnitQuaternion { .. }
        | CartesianError::OrientationJump { .. }
        | CartesianError::TurnBeyondPi { .. } => {
            error(ErrorCode::InvalidArgument, message, field("orientations"))
        }
        CartesianError::TimeMismatch { .. } => {
            error(ErrorCode::InvalidArgument, message, field("times"))
        }
        CartesianError::ExampleOutsideSpread { index, .. } => error(
            ErrorCode::Inconsistent,
            format!("{}: {message}", name(*index)),
            field("orientations"),
        ),
        CartesianError::GoalOutsideSpread { .. } => {
            error(ErrorCode::Extrapolation, message, field("query"))
        }
        _ => error(ErrorCode::Internal, message, field("")),
    }
}

/// The position part of a generalized pose as a joint-space answer (three DOFs x, y, z), so
/// that the provenance, uncertainty and extrapolation of joint-space answers apply unchanged.
pub fn position_answer(g: &GeneralizedPose) -> Generalized {
    Generalized {
        policy: Policy::Discrete(g.dmp.position().clone()),
        extras: Vec::new(),
        goal_variance: g.goal_position_variance.to_vec(),
        timing_variance: g.tau_variance,
        extras_variance: Vec::new(),
        used: g.used.clone(),
        inside_hull: g.inside_hull,
    }
}

/// The wire policy of a generalized pose: the position part as a discrete policy, the
/// orientation fields, kind Cartesian, and the orientation's regression in the provenance
/// (`reference` is the library's tangent-space reference, `spread` the examples' largest angle
/// from it).
pub fn policy_to_wire(
    g: &GeneralizedPose,
    reference: UnitQuaternion,
    spread: f64,
    ctx: PolicyContext<'_>,
) -> v1::Policy {
    let mut p = convert::policy_to_wire(&position_answer(g), ctx);
    p.kind = MovementKind::Cartesian as i32;
    let o = g.dmp.orientation();
    p.orientation_weights = o.weights().as_slice().to_vec();
    p.goal_orientation = o.goal().wxyz().to_vec();
    p.start_orientation = o.start().wxyz().to_vec();
    let variance = g.goal_orientation_variance;
    let finite = variance.iter().all(|v| v.is_finite());
    let provenance = p.provenance.get_or_insert_with(Default::default);
    provenance.orientation = Some(v1::OrientationUncertainty {
        reference: reference.wxyz().to_vec(),
        tangent_variance: if finite { variance.to_vec() } else { vec![] },
        tangent_sd: if finite {
            variance.iter().map(|v| v.max(0.0).sqrt()).collect()
        } else {
            vec![]
        },
        offset: g.goal_orientation_offset,
        spread,
        within_spread: g.goal_orientation_within_spread,
    });
    p
}

/// A unit quaternion of a wire field (`w, x, y, z`).
pub fn quaternion_from_wire(
    values: &[f64],
    field: &'static str,
) -> Result<UnitQuaternion, v1::Error> {
    let [w, x, y, z] = values else {
        return Err(invalid(
            format!(
                "{field} has {} values, a quaternion four (w, x, y, z)",
                values.len()
            ),
            field,
        ));
    };
    UnitQuaternion::checked(field, 0, [*w, *x, *y, *z]).map_err(|e| {
        let mut e = from_cartesian(&e, "", &[]);
        e.field = field.to_string();
        e
    })
}

/// The Cartesian DMP of a wire policy of kind Cartesian, validated.
pub fn policy_from_wire(p: &v1::Policy) -> Result<CartesianDmp, v1::Error> {
    if p.goal.len() != 3 {
        return Err(invalid(
            format!(
                "a Cartesian policy's position goal has three values (x, y, z), not {}",
                p.goal.len()
            ),
            "goal",
        ));
    }
    let mut joint = p.clone();
    joint.kind = MovementKind::Discrete as i32;
    let position: DiscreteDmp = match convert::policy_from_wire(&joint)? {
        Policy::Discrete(d) => d,
        Policy::Periodic(_) => unreachable!("decoded as discrete"),
    };
    let n = p.centers.len();
    if p.orientation_weights.len() != 3 * n {
        return Err(invalid(
            format!(
                "{} orientation weights do not match {n} basis functions x 3 axes",
                p.orientation_weights.len()
            ),
            "orientation_weights",
        ));
    }
    let map = |e: CartesianError| from_cartesian(&e, "", &[]);
    let weights = Weights::from_dof_major(n, p.orientation_weights.clone())
        .map_err(|e| from_dmp(&e, "orientation_weights", &[]))?;
    dmp::error::check_finite("orientation_weights", weights.as_slice())
        .map_err(|e| from_dmp(&e, "", &[]))?;
    let goal = quaternion_from_wire(&p.goal_orientation, "goal_orientation")?;
    let start = if p.start_orientation.is_empty() {
        goal
    } else {
        quaternion_from_wire(&p.start_orientation, "start_orientation")?
    };
    let orientation = OrientationDmp::new(
        *position.gains(),
        position.basis().clone(),
        weights,
        goal,
        position.tau(),
        start,
    )
    .map_err(map)?;
    CartesianDmp::new(position, orientation).map_err(map)
}

/// A demonstration message of a Cartesian example (positions and the sign-continuous
/// quaternions; the derivatives are re-derived on the way in).
pub fn example_to_wire(task: &str, id: &str, example: &CartesianExample) -> v1::Demonstration {
    let t = &example.trajectory;
    v1::Demonstration {
        task: task.to_string(),
        id: id.to_string(),
        query: example.query.clone(),
        dof_names: POSITION_NAMES.map(String::from).to_vec(),
        kind: MovementKind::Cartesian as i32,
        times: t.times().to_vec(),
        positions: t.position().positions().to_vec(),
        orientations: t
            .orientation()
            .path()
            .quaternions()
            .iter()
            .flat_map(|q| q.wxyz())
            .collect(),
        ..Default::default()
    }
}

#[cfg(test)]
#[path = "cartesian_tests.rs"]
mod tests;
