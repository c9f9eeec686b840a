//! Turning a received policy into an execution plan, or a rejection with its reason.
//!
//! Everything that can fail or allocate happens here, off the servo thread: decoding the DMP,
//! mapping its DOFs onto the robot's joints by name, and a full rollout at the servo period
//! from the state the execution will start from, checked against every position and velocity
//! limit. A policy that would break a limit is rejected before the robot moves, naming the
//! joint, the limit and the time.
//!
//! Validation is bounded ([`ValidationBounds`]): tau and omega are checked against a band a
//! real lab would pick, the number of ticks of every integration is checked before it starts
//! (nothing is allocated per tick), and the rollouts give up at a wall-time deadline or when the
//! caller cancels them (a later policy superseded this one). A hostile policy (tau = 1e9 s, a
//! tiny omega) is therefore refused in microseconds with INVALID_ARGUMENT naming the field and
//! the bound, instead of holding the agent for hours.

use crate::backend::{JointState, LimitViolation, check_acceleration, check_limits};
use crate::evaluate::Outcome;
use crate::robot::AgentSettings;
use dmp::{
    Boundary, GpMean, Integrator, PeriodicDmp, Policy, PolicyStepper, Primitive, Quintic,
    StartState,
};
use dmplab_common::convert;
use dmplab_common::wire::error;
use dmplab_proto::codec::Format;
use dmplab_proto::v1::{self, ErrorCode};
use dmplab_robots::{JointLimit, Kinematics};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

mod bounds;
mod cartesian;
mod swap;
pub use bounds::{InvalidBounds, ValidationBounds};
pub use cartesian::CartesianPath;
pub use swap::validate_swap;

/// A validated policy, ready for the servo thread.
#[derive(Debug, Clone)]
pub struct Plan {
    pub request_id: String,
    pub task: String,
    /// The wire format the policy came in; feedback and the report answer in kind.
    pub format: Format,
    pub policy: Policy,
    /// `joints[d]` is the robot joint driven by policy DOF d; the others hold their position.
    pub joints: Vec<usize>,
    pub query: Vec<f64>,
    pub goal_model: Option<GpMean>,
    /// Time after the DMP's start at which a throw releases the ball (s).
    pub release_time: Option<f64>,
    /// How long the DMP runs (s): tau (+ follow time) or the periodic cycles.
    pub duration: f64,
    /// Idle robots first move onto the DMP's start; `None` starts where the robot is.
    pub approach: Option<Approach>,
    pub outcome: Outcome,
    pub library_version: u64,
    /// The options the policy was generalized with, for re-generalization.
    pub options: dmp::QueryOptions,
    pub received: Instant,
    /// Cartesian (pose) policies: the validated joint path the servo thread plays back
    /// (`policy` is then the pose DMP's position part, informative only).
    pub cartesian: Option<std::sync::Arc<CartesianPath>>,
}

/// The move of an idle robot onto the DMP's start: at rest at y0 for a discrete DMP; for a
/// periodic one, at rest at the slowest point of its limit cycle, with the DMP re-phased to
/// start there (started at rest at g instead, a periodic DMP overshoots for a fraction of a
/// period, fast enough to break a velocity limit). One quintic per DOF (rest to rest: the
/// minimum-jerk path), as short as the velocity limits allow.
#[derive(Debug, Clone, PartialEq)]
pub struct Approach {
    pub duration: f64,
    pub segments: Vec<Quintic>,
    /// Where the DMP starts when the approach ends.
    pub start: StartState,
}

/// Why a policy was not executed.
#[derive(Debug, Clone, PartialEq)]
pub struct Rejection {
    pub error: v1::Error,
    pub limit: Option<v1::LimitEvent>,
    /// Validation was cancelled by the caller (a later policy superseded this one): the policy
    /// is not wrong, it was preempted before it started.
    pub cancelled: bool,
}

impl Rejection {
    fn invalid(message: impl Into<String>, field: &str) -> Box<Self> {
        Box::new(Self {
            error: error(ErrorCode::InvalidArgument, message, field),
            limit: None,
            cancelled: false,
        })
    }

    fn wire(error: v1::Error) -> Box<Self> {
        Box::new(Self {
            error,
            limit: None,
            cancelled: false,
        })
    }
}

/// How often (in ticks) the rollouts look at the deadline and the cancel flag.
const BUDGET_CHECK_EVERY: usize = 256;

/// The wall-time deadline and cancel flag of one validation, checked by every rollout loop.
struct Budget<'a> {
    deadline: Instant,
    timeout: Duration,
    max_ticks: usize,
    cancelled: &'a AtomicBool,
}

impl Budget<'_> {
    /// Rejects a run of `ticks` ticks beyond [`ValidationBounds::max_ticks`], before it starts.
    fn ticks(&self, ticks: f64, what: &str, field: &str) -> Result<usize, Box<Rejection>> {
        if !(ticks.is_finite() && ticks <= self.max_ticks as f64) {
            return Err(Rejection::invalid(
                format!(
                    "{what} would take {ticks:.0} servo ticks to validate, more than the agent's bound max_ticks = {}",
                    self.max_ticks
                ),
                field,
            ));
        }
        Ok(ticks as usize)
    }

    /// At tick `k` of a rollout: gives up past the deadline or when cancelled.
    fn check(&self, k: usize) -> Result<(), Box<Rejection>> {
        if !k.is_multiple_of(BUDGET_CHECK_EVERY) {
            return Ok(());
        }
        if self.cancelled.load(Ordering::Relaxed) {
            return Err(Box::new(Rejection {
                error: error(
                    ErrorCode::Unspecified,
                    "superseded by a later policy before its validation finished",
                    "",
                ),
                limit: None,
                cancelled: true,
            }));
        }
        if Instant::now() > self.deadline {
            return Err(Rejection::invalid(
                format!(
                    "validating the policy took longer than the agent's bound timeout = {:?}",
                    self.timeout
                ),
                "policy",
            ));
        }
        Ok(())
    }
}

/// Rejects tau and omega outside the agent's bounds, naming the field and the bound.
fn check_timing(policy: &Policy, bounds: &ValidationBounds) -> Result<(), Box<Rejection>> {
    match policy {
        Policy::Discrete(d) if d.tau() > bounds.max_tau => Err(Rejection::invalid(
            format!(
                "tau = {} s is longer than the agent's bound max_tau = {} s",
                d.tau(),
                bounds.max_tau
            ),
            "tau",
        )),
        Policy::Periodic(p) if !(bounds.min_omega..=bounds.max_omega).contains(&p.omega()) => {
            Err(Rejection::invalid(
                format!(
                    "omega = {} rad/s is outside the agent's bounds [min_omega, max_omega] = [{}, {}] rad/s",
                    p.omega(),
                    bounds.min_omega,
                    bounds.max_omega
                ),
                "omega",
            ))
        }
        _ => Ok(()),
    }
}

/// What the plan is checked against.
pub struct Robot<'a> {
    pub kinematics: &'a dyn Kinematics,
    pub limits: &'a [JointLimit],
    pub dt: f64,
    pub executes_periodic: bool,
    pub settings: &'a AgentSettings,
}

/// Agents integrate with ABM (Adams-Bashforth-Moulton, 4th order), the core's most accurate
/// fixed-step method per derivative evaluation; the rollout check here and the servo thread use
/// the same.
pub const INTEGRATOR: Integrator = Integrator::Abm4;

/// Joints closer than this to the DMP's start need no approach move (rad).
const APPROACH_TOLERANCE: f64 = 1e-3;
/// The approach's peak joint speed as a fraction of the limit.
const APPROACH_SPEED: f64 = 0.5;
const MIN_APPROACH: f64 = 0.5;
/// Longest approach (s): its limit check steps through every servo tick, so a policy that starts
/// absurdly far from the robot (e.g. a goal of 1e300 rad) must be rejected, not simulated.
const MAX_APPROACH: f64 = 60.0;

/// Validates `wire` for `robot`, starting from `state`. `busy`: another execution is running,
/// so this one preempts it and starts from the current state without an approach move.
pub fn prepare(
    wire: &v1::Policy,
    robot: &Robot<'_>,
    state: &JointState,
    busy: bool,
    format: Format,
    received: Instant,
) -> Result<Plan, Box<Rejection>> {
    let never = AtomicBool::new(false);
    prepare_cancellable(wire, robot, state, busy, format, received, &never)
}

/// [`prepare`], giving up with a cancelled [`Rejection`] soon after `cancelled` is set.
pub fn prepare_cancellable(
    wire: &v1::Policy,
    robot: &Robot<'_>,
    state: &JointState,
    busy: bool,
    format: Format,
    received: Instant,
    cancelled: &AtomicBool,
) -> Result<Plan, Box<Rejection>> {
    let bounds = &robot.settings.validation;
    let budget = Budget {
        deadline: Instant::now() + bounds.timeout,
        timeout: bounds.timeout,
        max_ticks: bounds.max_ticks,
        cancelled,
    };
    if convert::kind(wire.kind) == v1::MovementKind::Cartesian {
        return cartesian::prepare(wire, robot, state, busy, format, received, &budget);
    }
    let policy = convert::policy_from_wire(wire).map_err(Rejection::wire)?;
    // The task names the library the agent re-generalizes from when its target moves: a name
    // that is not an id could never be fetched (and no generalizer sends one).
    if !wire.task.is_empty()
        && let Err(e) = dmplab_proto::keys::check_id("task", &wire.task)
    {
        return Err(Rejection::invalid(e.to_string(), "task"));
    }
    check_timing(&policy, bounds)?;
    let periodic = matches!(policy, Policy::Periodic(_));
    if periodic && !robot.executes_periodic {
        return Err(Rejection::invalid(
            format!(
                "the {} executes discrete movements only",
                robot.kinematics.name()
            ),
            "kind",
        ));
    }
    let joints = map_joints(wire, &policy, robot.kinematics)?;
    let goal_model = match &wire.goal_model {
        Some(m) if !m.goals.is_empty() => {
            let model = convert::goal_model_from_wire(m).map_err(Rejection::wire)?;
            if model.len() != joints.len() || model.query_dim() != wire.query.len() {
                return Err(Rejection::invalid(
                    format!(
                        "the goal model maps {}-D queries to {} DOFs, the policy has {}-D queries and {} DOFs",
                        model.query_dim(),
                        model.len(),
                        wire.query.len(),
                        joints.len()
                    ),
                    "goal_model",
                ));
            }
            Some(model)
        }
        _ => None,
    };
    let (tau, omega) = match &policy {
        Policy::Discrete(d) => (d.tau(), 0.0),
        Policy::Periodic(p) => (p.tau(), p.omega()),
    };
    let release_time = match wire.extra_names.iter().position(|n| n == "release_time") {
        None => None,
        Some(i) => match wire.extras.get(i) {
            Some(&t) if t.is_finite() && t > 0.0 && t <= tau => Some(t),
            other => {
                return Err(Rejection::invalid(
                    format!("release time {other:?} is not inside the movement (0, {tau}] s"),
                    "extras",
                ));
            }
        },
    };
    let duration = if periodic {
        robot.settings.periodic_cycles * std::f64::consts::TAU / omega
    } else {
        tau + robot.settings.follow_seconds
    };
    let validated = if periodic {
        duration.min(bounds.max_validated_cycles * std::f64::consts::TAU / omega)
    } else {
        duration
    };

    // Where the DMP starts: the current state (preemption, or already there), or the end of an
    // approach move.
    let current = StartState {
        position: joints.iter().map(|&j| state.position[j]).collect(),
        velocity: joints.iter().map(|&j| state.velocity[j]).collect(),
    };
    let moving = current
        .velocity
        .iter()
        .any(|v| v.abs() > APPROACH_TOLERANCE);
    let mut policy = policy;
    let approach = if busy {
        None
    } else {
        let target = match &policy {
            Policy::Discrete(d) => StartState::at_rest(d.y0()),
            Policy::Periodic(p) => {
                // Join the cycle at rest at its slowest point: a rest-to-rest path between two
                // legal postures stays inside the joint box (a quintic ending on the cycle's
                // velocity and acceleration can overshoot a bound), and the DMP's transient from
                // rest where the cycle nearly stops is small; the rollout check below sees it.
                let (rephased, target) =
                    join_limit_cycle(p, robot.dt, robot.limits, &joints, &budget)?;
                policy = Policy::Periodic(rephased);
                StartState::at_rest(&target.position)
            }
        };
        let far = moving
            || current
                .position
                .iter()
                .zip(&target.position)
                .any(|(a, b)| (a - b).abs() > APPROACH_TOLERANCE);
        match &policy {
            Policy::Discrete(_) if !far => None,
            _ => Some(plan_approach(
                &current,
                target,
                &joints,
                state,
                robot,
                &budget,
                if periodic { "goal" } else { "y0" },
            )?),
        }
    };
    let start = approach.as_ref().map_or(&current, |a| &a.start);
    check_rollout(&policy, &joints, start, state, robot, validated, &budget)?;

    let outcome = Outcome::of(periodic, &wire.query, &wire.extra_names);
    let provenance = wire.provenance.clone().unwrap_or_default();
    // The policy's provenance names the variant it was generalized with.
    let mut options = convert::query_options(
        Some(&v1::QueryOptions {
            variant: provenance.variant,
            bandwidth: provenance.bandwidth.max(0.0),
            skip_variance: true,
            omit_goal_model: true,
            ..Default::default()
        }),
        &v1::TaskConfig::default(),
    )
    .map_err(Rejection::wire)?;
    options.variance = false;
    Ok(Plan {
        request_id: wire.request_id.clone(),
        task: wire.task.clone(),
        format,
        policy,
        joints,
        query: wire.query.clone(),
        goal_model,
        release_time,
        duration,
        approach,
        outcome,
        library_version: provenance.library_version,
        options,
        received,
        cartesian: None,
    })
}

/// Where a periodic DMP joins its limit cycle: the slowest point of the cycle (speed relative
/// to each joint's limit), with the DMP re-phased to start there. A periodic movement has no
/// preferred start phase, and joining where the arm moves slowest keeps the approach gentle.
/// The cycle comes from three periods of integration from rest at g, on a step that divides the
/// period (the transformation system's time constant, 2 tau / alpha_z, is a small fraction of a
/// period, so no transient is left); the third period is searched as it is integrated, so
/// nothing is stored per step.
fn join_limit_cycle(
    p: &PeriodicDmp,
    dt: f64,
    limits: &[JointLimit],
    joints: &[usize],
    budget: &Budget<'_>,
) -> Result<(PeriodicDmp, StartState), Box<Rejection>> {
    let invalid = |e: dmp::Error| Rejection::invalid(e.to_string(), "policy");
    let period = std::f64::consts::TAU / p.omega();
    let steps = budget.ticks(
        3.0 * (period / dt).ceil().max(8.0),
        "joining the limit cycle",
        "omega",
    )? / 3;
    let h = period / steps as f64;
    let mut stepper = dmp::Stepper::new(
        p.clone(),
        Integrator::Abm4,
        h,
        &StartState::at_rest(p.goal()),
    )
    .map_err(invalid)?;
    let speed = |s: &dmp::Stepper<PeriodicDmp>| {
        s.velocity()
            .iter()
            .zip(joints)
            .map(|(v, &j)| (v / limits[j].max_velocity).abs())
            .fold(0.0, f64::max)
    };
    // The first sample of the smallest speed in steps 2 * steps..=3 * steps.
    let mut slowest: Option<(f64, f64, StartState)> = None;
    for k in 0..=3 * steps {
        if k > 0 {
            budget.check(k)?;
            stepper.step();
        }
        if k < 2 * steps {
            continue;
        }
        let v = speed(&stepper);
        if slowest
            .as_ref()
            .is_none_or(|(best, ..)| v.total_cmp(best).is_lt())
        {
            slowest = Some((
                v,
                stepper.phase(),
                StartState {
                    position: stepper.position().to_vec(),
                    velocity: stepper.velocity().to_vec(),
                },
            ));
        }
    }
    let (_, phase, start) = slowest.expect("a full period of samples");
    let rephased = PeriodicDmp::new(
        *p.gains(),
        p.basis().clone(),
        p.weights().clone(),
        p.goal().to_vec(),
        p.omega(),
        phase,
    )
    .map_err(invalid)?;
    Ok((rephased, start))
}

/// A quintic per DOF from the current state (at rest or not) to `target` (reached with zero
/// acceleration), as short as the velocity limits allow: the minimum-jerk duration at half the
/// limit, lengthened until every servo tick of the move is inside every limit.
fn plan_approach(
    current: &StartState,
    target: StartState,
    joints: &[usize],
    state: &JointState,
    robot: &Robot<'_>,
    budget: &Budget<'_>,
    field: &str,
) -> Result<Approach, Box<Rejection>> {
    let mut duration = joints
        .iter()
        .enumerate()
        .map(|(d, &j)| {
            // Minimum-jerk peak speed is 15/8 |delta| / T, peak acceleration
            // 10 / sqrt(3) |delta| / T^2.
            let delta = (target.position[d] - current.position[d]).abs();
            let l = &robot.limits[j];
            let by_speed = 15.0 / 8.0 * delta / (APPROACH_SPEED * l.max_velocity);
            let by_acceleration =
                (10.0 / 3f64.sqrt() * delta / (APPROACH_SPEED * l.max_acceleration)).sqrt();
            by_speed.max(by_acceleration)
        })
        .fold(MIN_APPROACH, f64::max);
    if duration.is_nan() || duration > MAX_APPROACH {
        return Err(Rejection::invalid(
            format!(
                "reaching the policy's start would take {duration:.3e} s (at most {MAX_APPROACH} s)"
            ),
            "policy",
        ));
    }
    let mut last_violation = None;
    for _ in 0..8 {
        let segments: Vec<Quintic> = (0..joints.len())
            .map(|d| {
                Quintic::new(
                    0.0,
                    duration,
                    Boundary {
                        p: current.position[d],
                        v: current.velocity[d],
                        a: 0.0,
                    },
                    Boundary {
                        p: target.position[d],
                        v: target.velocity[d],
                        a: 0.0,
                    },
                )
                .map_err(|e| Rejection::invalid(e.to_string(), "policy"))
            })
            .collect::<Result<_, _>>()?;
        let mut position = state.position.clone();
        let mut velocity = vec![0.0; position.len()];
        let mut acceleration = vec![0.0; position.len()];
        let ticks = budget.ticks((duration / robot.dt).ceil(), "the approach move", field)?;
        let mut violation = None;
        for k in 1..=ticks {
            budget.check(k)?;
            let t = (k as f64 * robot.dt).min(duration);
            for (d, &j) in joints.iter().enumerate() {
                let b = segments[d].at(t);
                position[j] = b.p;
                velocity[j] = b.v;
                acceleration[j] = b.a;
            }
            if let Some(v) = check_limits(robot.limits, &position, &velocity)
                .or_else(|| check_acceleration(robot.limits, &acceleration))
            {
                violation = Some((v, t - duration));
                break;
            }
        }
        match violation {
            None => {
                return Ok(Approach {
                    duration,
                    segments,
                    start: target,
                });
            }
            Some(v) => last_violation = Some(v),
        }
        duration *= 1.5;
    }
    let (v, t) = last_violation.expect("the loop ran");
    Err(limit_rejection(robot, v, t))
}

/// Policy DOF -> robot joint, by the policy's DOF names (a throw may drive 3 of the arm's 7
/// joints) or, without names, one to one.
fn map_joints(
    wire: &v1::Policy,
    policy: &Policy,
    kin: &dyn Kinematics,
) -> Result<Vec<usize>, Box<Rejection>> {
    let dofs = match policy {
        Policy::Discrete(d) => d.dofs(),
        Policy::Periodic(p) => p.dofs(),
    };
    let names = kin.joint_names();
    if wire.dof_names.is_empty() {
        if dofs != names.len() {
            return Err(Rejection::invalid(
                format!(
                    "the policy has {dofs} DOFs and no DOF names; the {} has {} joints",
                    kin.name(),
                    names.len()
                ),
                "dof_names",
            ));
        }
        return Ok((0..dofs).collect());
    }
    if wire.dof_names.len() != dofs {
        return Err(Rejection::invalid(
            format!("{} DOF names for {dofs} DOFs", wire.dof_names.len()),
            "dof_names",
        ));
    }
    let mut joints = Vec::with_capacity(dofs);
    for name in &wire.dof_names {
        let Some(j) = names.iter().position(|n| n == name) else {
            return Err(Rejection::invalid(
                format!(
                    "the {} has no joint {name:?} (joints: {})",
                    kin.name(),
                    names.join(", ")
                ),
                "dof_names",
            ));
        };
        if joints.contains(&j) {
            return Err(Rejection::invalid(
                format!("joint {name:?} is named twice"),
                "dof_names",
            ));
        }
        joints.push(j);
    }
    Ok(joints)
}

/// Rolls the DMP out at the servo period exactly as the servo thread will, and checks every
/// tick against the limits: position, velocity and the DMP's acceleration (eq 1's `z' / tau`),
/// which the joint's actuator must be able to give the arm (`JointLimit::max_acceleration`).
fn check_rollout(
    policy: &Policy,
    joints: &[usize],
    start: &StartState,
    state: &JointState,
    robot: &Robot<'_>,
    duration: f64,
    budget: &Budget<'_>,
) -> Result<(), Box<Rejection>> {
    let field = match policy {
        Policy::Discrete(_) => "tau",
        Policy::Periodic(_) => "omega",
    };
    let ticks = budget.ticks((duration / robot.dt).ceil(), "the movement", field)?;
    let mut motion = PolicyStepper::new(policy, INTEGRATOR, robot.dt, start)
        .map_err(|e| Rejection::invalid(e.to_string(), "policy"))?;
    let mut position = state.position.clone();
    let mut velocity = vec![0.0; position.len()];
    let mut acceleration = vec![0.0; position.len()];
    for k in 0..ticks {
        budget.check(k + 1)?;
        motion.step();
        for (d, &j) in joints.iter().enumerate() {
            position[j] = motion.position()[d];
            velocity[j] = motion.velocity()[d];
            acceleration[j] = motion.acceleration()[d];
        }
        if let Some(v) = check_limits(robot.limits, &position, &velocity)
            .or_else(|| check_acceleration(robot.limits, &acceleration))
        {
            return Err(limit_rejection(robot, v, motion.time()));
        }
    }
    Ok(())
}

fn limit_rejection(robot: &Robot<'_>, v: LimitViolation, time: f64) -> Box<Rejection> {
    let joint = robot.kinematics.joint_names()[v.joint];
    Box::new(Rejection {
        error: error(
            ErrorCode::InvalidArgument,
            format!(
                "joint {joint} would reach {} {:.4} beyond its bound {:.4} at t = {time:.3} s",
                v.kind.name(),
                v.value,
                v.bound
            ),
            "policy",
        ),
        limit: Some(limit_event(joint, &v, time)),
        cancelled: false,
    })
}

/// The wire form of a limit violation at `time`, its numbers made finite for the wire (a
/// diverging rollout can reach an infinite or NaN joint value; the message keeps the literal).
pub(crate) fn limit_event(joint: &str, v: &LimitViolation, time: f64) -> v1::LimitEvent {
    v1::LimitEvent {
        joint: joint.to_string(),
        limit: v.kind.name().to_string(),
        value: dmplab_common::finite::finite_for_wire(v.value),
        bound: dmplab_common::finite::finite_for_wire(v.bound),
        time: dmplab_common::finite::finite_for_wire(time),
    }
}

#[cfg(test)]
pub(crate) mod tests;
