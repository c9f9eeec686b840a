//! Turning a received policy into an execution plan, or a rejection with its reason.
//!
//! Everything that can fail or allocate happens here, off the servo thread: decoding the DMP,
//! mapping its DOFs onto the robot's joints by name, and a full rollout at the servo period
//! from the state the execution will start from, checked against every position and velocity
//! limit. A policy that would break a limit is rejected before the robot moves, naming the
//! joint, the limit and the time.

use crate::backend::{JointState, check_limits};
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
use std::time::Instant;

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
}

impl Rejection {
    fn invalid(message: impl Into<String>, field: &str) -> Box<Self> {
        Box::new(Self {
            error: error(ErrorCode::InvalidArgument, message, field),
            limit: None,
        })
    }

    fn wire(error: v1::Error) -> Box<Self> {
        Box::new(Self { error, limit: None })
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
    let policy = convert::policy_from_wire(wire).map_err(Rejection::wire)?;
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
        let (target, target_acceleration) = match &policy {
            Policy::Discrete(d) => (StartState::at_rest(d.y0()), vec![0.0; joints.len()]),
            Policy::Periodic(p) => {
                // Join the cycle at rest at its slowest point: a rest-to-rest path between two
                // legal postures stays inside the joint box (a quintic ending on the cycle's
                // velocity and acceleration can overshoot a bound), and the DMP's transient from
                // rest where the cycle nearly stops is small; the rollout check below sees it.
                let (rephased, target) = join_limit_cycle(p, robot.dt, robot.limits, &joints)?;
                policy = Policy::Periodic(rephased);
                (
                    StartState::at_rest(&target.position),
                    vec![0.0; joints.len()],
                )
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
                &target_acceleration,
                &joints,
                state,
                robot,
            )?),
        }
    };
    let start = approach.as_ref().map_or(&current, |a| &a.start);
    check_rollout(&policy, &joints, start, state, robot, duration)?;

    let outcome = Outcome::of(periodic, &wire.query, &wire.extra_names);
    let provenance = wire.provenance.clone().unwrap_or_default();
    let mut options = convert::query_options(Some(&v1::QueryOptions {
        variant: provenance.variant,
        bandwidth: provenance.bandwidth.max(0.0),
        skip_variance: true,
        omit_goal_model: true,
    }))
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
    })
}

/// Where a periodic DMP joins its limit cycle: the slowest point of the cycle (speed relative
/// to each joint's limit), with the DMP re-phased to start there. A periodic movement has no
/// preferred start phase, and joining where the arm moves slowest keeps the approach gentle.
/// The cycle comes from three periods of integration from rest at g, on a step that divides the
/// period (the transformation system's time constant, 2 tau / alpha_z, is a small fraction of a
/// period, so no transient is left).
fn join_limit_cycle(
    p: &PeriodicDmp,
    dt: f64,
    limits: &[JointLimit],
    joints: &[usize],
) -> Result<(PeriodicDmp, StartState), Box<Rejection>> {
    let invalid = |e: dmp::Error| Rejection::invalid(e.to_string(), "policy");
    let period = std::f64::consts::TAU / p.omega();
    let steps = (period / dt).ceil().max(8.0) as usize;
    let h = period / steps as f64;
    let r = dmp::rollout(
        p.clone(),
        Integrator::Abm4,
        h,
        3 * steps,
        &StartState::at_rest(p.goal()),
    )
    .map_err(invalid)?;
    let dofs = p.dofs();
    let speed = |k: usize| {
        (0..dofs)
            .map(|d| (r.velocity(k)[d] / limits[joints[d]].max_velocity).abs())
            .fold(0.0, f64::max)
    };
    let k = (2 * steps..=3 * steps)
        .min_by(|&a, &b| speed(a).total_cmp(&speed(b)))
        .expect("a full period of samples");
    let rephased = PeriodicDmp::new(
        *p.gains(),
        p.basis().clone(),
        p.weights().clone(),
        p.goal().to_vec(),
        p.omega(),
        r.phases[k],
    )
    .map_err(invalid)?;
    Ok((
        rephased,
        StartState {
            position: r.position(k).to_vec(),
            velocity: r.velocity(k).to_vec(),
        },
    ))
}

/// A quintic per DOF from the current state (at rest or not) to `target`, as short as the
/// velocity limits allow: the minimum-jerk duration at half the limit, lengthened until every
/// servo tick of the move is inside every limit.
fn plan_approach(
    current: &StartState,
    target: StartState,
    target_acceleration: &[f64],
    joints: &[usize],
    state: &JointState,
    robot: &Robot<'_>,
) -> Result<Approach, Box<Rejection>> {
    let mut duration = joints
        .iter()
        .enumerate()
        .map(|(d, &j)| {
            // Minimum-jerk peak speed is 15/8 |delta| / T.
            15.0 / 8.0 * (target.position[d] - current.position[d]).abs()
                / (APPROACH_SPEED * robot.limits[j].max_velocity)
        })
        .fold(MIN_APPROACH, f64::max);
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
                        a: target_acceleration[d],
                    },
                )
                .map_err(|e| Rejection::invalid(e.to_string(), "policy"))
            })
            .collect::<Result<_, _>>()?;
        let mut position = state.position.clone();
        let mut velocity = vec![0.0; position.len()];
        let ticks = (duration / robot.dt).ceil() as usize;
        let violation = (1..=ticks).find_map(|k| {
            let t = (k as f64 * robot.dt).min(duration);
            for (d, &j) in joints.iter().enumerate() {
                let b = segments[d].at(t);
                position[j] = b.p;
                velocity[j] = b.v;
            }
            check_limits(robot.limits, &position, &velocity).map(|v| (v, t - duration))
        });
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
/// tick against the limits.
fn check_rollout(
    policy: &Policy,
    joints: &[usize],
    start: &StartState,
    state: &JointState,
    robot: &Robot<'_>,
    duration: f64,
) -> Result<(), Box<Rejection>> {
    let mut motion = PolicyStepper::new(policy, INTEGRATOR, robot.dt, start)
        .map_err(|e| Rejection::invalid(e.to_string(), "policy"))?;
    let mut position = state.position.clone();
    let mut velocity = vec![0.0; position.len()];
    let ticks = (duration / robot.dt).ceil() as usize;
    for _ in 0..ticks {
        motion.step();
        for (d, &j) in joints.iter().enumerate() {
            position[j] = motion.position()[d];
            velocity[j] = motion.velocity()[d];
        }
        if let Some(v) = check_limits(robot.limits, &position, &velocity) {
            return Err(limit_rejection(robot, v, motion.time()));
        }
    }
    Ok(())
}

fn limit_rejection(
    robot: &Robot<'_>,
    v: crate::backend::LimitViolation,
    time: f64,
) -> Box<Rejection> {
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
        limit: Some(v1::LimitEvent {
            joint: joint.to_string(),
            limit: v.kind.name().to_string(),
            value: v.value,
            bound: v.bound,
            time,
        }),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::RobotKind;
    use dmp::{Gains, Trajectory, fit_discrete, minimum_jerk};
    use dmplab_common::convert::PolicyContext;
    use dmplab_robots::models::{HOAP_START, Hoap3Reach};

    /// A 1.5 s minimum-jerk reach of HOAP's four joints from its start posture, as a wire policy.
    fn reach(goal: [f64; 4], tau: f64) -> v1::Policy {
        let n = 301;
        let times: Vec<f64> = (0..n).map(|j| tau * j as f64 / (n - 1) as f64).collect();
        let mut positions = Vec::new();
        for &t in &times {
            for d in 0..4 {
                positions.push(minimum_jerk(HOAP_START[d], goal[d], tau, t).0);
            }
        }
        let traj = Trajectory::from_positions(times, 4, positions).unwrap();
        let dmp = fit_discrete(&traj, 30, Gains::default()).unwrap();
        let g = dmp::Generalized {
            policy: Policy::Discrete(dmp),
            extras: vec![],
            goal_variance: vec![],
            timing_variance: f64::NAN,
            extras_variance: vec![],
            used: vec![],
            inside_hull: true,
        };
        let names: Vec<String> = Hoap3Reach::new()
            .joint_names()
            .iter()
            .map(|n| n.to_string())
            .collect();
        convert::policy_to_wire(
            &g,
            PolicyContext {
                task: "t",
                request_id: "r",
                query: &[0.1, 0.2, 0.3],
                dof_names: &names,
                ..Default::default()
            },
        )
    }

    fn check(policy: &v1::Policy, state: &JointState, busy: bool) -> Result<Plan, Box<Rejection>> {
        let kin = Hoap3Reach::new();
        let settings = RobotKind::Hoap.settings();
        let robot = Robot {
            kinematics: &kin,
            limits: kin.limits(),
            dt: 1e-3,
            executes_periodic: false,
            settings: &settings,
        };
        prepare(
            policy,
            &robot,
            state,
            busy,
            Format::Protobuf,
            Instant::now(),
        )
    }

    #[test]
    fn a_reach_inside_the_limits_is_planned_with_an_approach_when_away_from_its_start() {
        let policy = reach([0.6, -0.3, 0.2, -1.0], 1.5);
        let at_start = JointState::at_rest(HOAP_START.to_vec());
        let plan = check(&policy, &at_start, false).unwrap();
        assert_eq!(plan.joints, vec![0, 1, 2, 3]);
        assert_eq!(plan.approach, None);
        assert!((plan.duration - 1.5).abs() < 1e-12);
        assert!(matches!(plan.outcome, Outcome::Reach { .. }));

        let elsewhere = JointState::at_rest(vec![0.0, -0.5, 0.0, -0.2]);
        let plan = check(&policy, &elsewhere, false).unwrap();
        assert!(plan.approach.unwrap().duration >= MIN_APPROACH);
        // Preempting: no approach, the DMP starts where the robot is.
        assert_eq!(check(&policy, &elsewhere, true).unwrap().approach, None);
    }

    #[test]
    fn limit_breaking_and_misnamed_policies_are_rejected_with_their_reason() {
        let start = JointState::at_rest(HOAP_START.to_vec());
        // EB has range -115..0 deg: a goal at +0.5 rad leaves it, so does SAA at +0.3.
        let r = check(&reach([0.6, -0.3, 0.2, 0.5], 1.5), &start, false).unwrap_err();
        let e = r.limit.unwrap();
        assert_eq!((e.joint.as_str(), e.limit.as_str()), ("EB", "position"));
        assert!((e.bound - 0.0).abs() < 1e-12 && e.value > 0.0);
        assert!(e.time > 0.0 && e.time < 1.5);
        // 1.6 rad in 0.2 s peaks near 15 rad/s, beyond 360 deg/s.
        let r = check(&reach([1.8, -0.3, 0.2, -1.0], 0.2), &start, false).unwrap_err();
        assert_eq!(r.limit.unwrap().limit, "velocity");

        let mut p = reach([0.6, -0.3, 0.2, -1.0], 1.5);
        p.dof_names[1] = p.dof_names[0].clone();
        assert_eq!(
            check(&p, &start, false).unwrap_err().error.field,
            "dof_names"
        );
        p.dof_names[1] = "WR".into(); // the 4-DOF reaching model holds the wrist
        assert_eq!(
            check(&p, &start, false).unwrap_err().error.field,
            "dof_names"
        );
        p.dof_names[1] = "SAA".into();
        p.dof_names.clear();
        assert!(
            check(&p, &start, false).is_ok(),
            "unnamed DOFs map one to one"
        );
        p.goal.pop();
        assert_eq!(check(&p, &start, false).unwrap_err().error.field, "weights");
    }
}
