use super::*;
use crate::robot::RobotKind;
use dmp::{Gains, Trajectory, fit_discrete, minimum_jerk};
use dmplab_common::convert::PolicyContext;
use dmplab_robots::models::{HOAP_START, Hoap3Reach};

/// A 1.5 s minimum-jerk reach of HOAP's four joints from its start posture, as a wire policy.
pub(crate) fn reach(goal: [f64; 4], tau: f64) -> v1::Policy {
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
    check_with(policy, state, busy, ValidationBounds::default())
}

fn check_with(
    policy: &v1::Policy,
    state: &JointState,
    busy: bool,
    validation: ValidationBounds,
) -> Result<Plan, Box<Rejection>> {
    check_cancellable(policy, state, busy, validation, &AtomicBool::new(false))
}

/// Validates for HOAP at 1 kHz with `validation`, cancelled by `cancelled`.
pub(crate) fn check_cancellable(
    policy: &v1::Policy,
    state: &JointState,
    busy: bool,
    validation: ValidationBounds,
    cancelled: &AtomicBool,
) -> Result<Plan, Box<Rejection>> {
    let kin = Hoap3Reach::new();
    let settings = AgentSettings {
        validation,
        ..RobotKind::Hoap.settings()
    };
    let robot = Robot {
        kinematics: &kin,
        limits: kin.limits(),
        dt: 1e-3,
        executes_periodic: false,
        settings: &settings,
    };
    prepare_cancellable(
        policy,
        &robot,
        state,
        busy,
        Format::Protobuf,
        Instant::now(),
        cancelled,
    )
}

#[test]
fn non_finite_limit_values_go_on_the_wire_as_the_largest_finite_number() {
    let joint = |value| LimitViolation {
        joint: 0,
        kind: crate::backend::LimitKind::Position,
        value,
        bound: 1.0,
    };
    for (value, sent) in [
        (f64::NAN, f64::MAX),
        (f64::INFINITY, f64::MAX),
        (f64::NEG_INFINITY, -f64::MAX),
        (2.5, 2.5),
    ] {
        let event = limit_event("j", &joint(value), 0.5);
        assert_eq!(event.value, sent);
        assert_eq!((event.bound, event.time), (1.0, 0.5));
        // The JSON form decodes again: no `null` where a number belongs.
        let json = dmplab_proto::codec::encode(Format::Json, &event);
        let back: v1::LimitEvent = dmplab_proto::codec::decode(Format::Json, &json).unwrap();
        assert_eq!(back, event);
    }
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
    // 1.2 rad of SFE in 0.3 s (minimum jerk) peaks at 1.875 x 1.2 / 0.3 = 7.5 rad/s, beyond
    // 360 deg/s, while its acceleration peaks at 5.77 x 1.2 / 0.3^2 = 77 rad/s^2, inside SFE's
    // 233: the velocity limit refuses it.
    let r = check(&reach([1.4, -0.3, 0.2, -1.0], 0.3), &start, false).unwrap_err();
    let e = r.limit.unwrap();
    assert_eq!((e.joint.as_str(), e.limit.as_str()), ("SFE", "velocity"));
    // 1.6 rad in 0.18 s: 5.77 x 1.6 / 0.18^2 = 285 rad/s^2 at its peak; it passes SFE's 233 at
    // 0.12 tau, before the velocity passes 360 deg/s (0.19 tau): the acceleration limit
    // refuses it first.
    let r = check(&reach([1.8, -0.3, 0.2, -1.0], 0.18), &start, false).unwrap_err();
    let e = r.limit.unwrap();
    assert_eq!(
        (e.joint.as_str(), e.limit.as_str()),
        ("SFE", "acceleration")
    );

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

fn invalid_field(r: Result<Plan, Box<Rejection>>) -> (String, String) {
    let e = r.unwrap_err().error;
    assert_eq!(e.code, ErrorCode::InvalidArgument as i32, "{}", e.message);
    (e.field, e.message)
}

/// A policy whose task is not an id (70 000 characters, or a wildcard) is refused naming the
/// task: the agent could never fetch that library to re-generalize; a valid name passes.
#[test]
fn a_policy_whose_task_is_not_an_id_is_rejected_naming_the_task() {
    let start = JointState::at_rest(HOAP_START.to_vec());
    for bad in ["x".repeat(70_000), "reach/*".to_string()] {
        let mut p = reach([0.6, -0.3, 0.2, -1.0], 1.5);
        p.task = bad;
        let (field, _) = invalid_field(check(&p, &start, false));
        assert_eq!(field, "task");
    }
    let mut p = reach([0.6, -0.3, 0.2, -1.0], 1.5);
    p.task = "hoap-reach".into();
    assert!(check(&p, &start, false).is_ok());
}

/// A discrete tau beyond max_tau is refused naming the field and the bound, before any
/// rollout (tau = 1e9 s would otherwise take a billion ticks to validate).
#[test]
fn a_tau_beyond_the_bound_is_rejected_naming_tau_and_the_bound() {
    let mut p = reach([0.6, -0.3, 0.2, -1.0], 1.5);
    p.tau = 1e9;
    let start = JointState::at_rest(HOAP_START.to_vec());
    let (field, message) = invalid_field(check(&p, &start, false));
    assert_eq!(field, "tau");
    assert!(message.contains("max_tau = 60 s"), "{message}");
}

/// Periodic policies with omega outside [min_omega, max_omega] are refused naming omega.
#[test]
fn an_omega_outside_the_band_is_rejected_naming_omega_and_the_band() {
    let kin = dmplab_robots::models::CbiArm::new();
    let settings = RobotKind::Humanoid.settings();
    let robot = Robot {
        kinematics: &kin,
        limits: kin.limits(),
        dt: 2e-3,
        executes_periodic: true,
        settings: &settings,
    };
    let dofs = kin.dof();
    for omega in [1e-6, 1e4] {
        let p = v1::Policy {
            kind: v1::MovementKind::Periodic as i32,
            centers: vec![0.0, 3.0],
            widths: vec![2.0, 2.0],
            amplitude: 1.0,
            weights: vec![0.0; 2 * dofs],
            goal: kin.home(),
            omega,
            gains: Some(v1::Gains {
                alpha_z: 25.0,
                beta_z: 6.25,
                alpha_x: 1.0,
            }),
            ..Default::default()
        };
        let state = JointState::at_rest(kin.home());
        let r = prepare(&p, &robot, &state, false, Format::Protobuf, Instant::now());
        let (field, message) = invalid_field(r);
        assert_eq!(field, "omega");
        assert!(message.contains("[0.1, 200] rad/s"), "{message}");
    }
}

/// A movement whose rollout needs more ticks than max_ticks is refused before it starts.
#[test]
fn a_rollout_longer_than_max_ticks_is_rejected_before_it_starts() {
    let p = reach([0.6, -0.3, 0.2, -1.0], 1.5);
    let start = JointState::at_rest(HOAP_START.to_vec());
    let bounds = ValidationBounds {
        max_ticks: 1000, // 1 s at 1 kHz; the reach lasts 1.5 s
        ..ValidationBounds::default()
    };
    let (field, message) = invalid_field(check_with(&p, &start, false, bounds));
    assert_eq!(field, "tau");
    assert!(message.contains("max_ticks = 1000"), "{message}");
}

/// Validation gives up at its wall-time deadline (a zero timeout expires at the first look).
#[test]
fn validation_past_its_timeout_is_rejected_naming_the_bound() {
    let p = reach([0.6, -0.3, 0.2, -1.0], 1.5);
    let start = JointState::at_rest(HOAP_START.to_vec());
    let bounds = ValidationBounds {
        timeout: Duration::ZERO,
        ..ValidationBounds::default()
    };
    let (field, message) = invalid_field(check_with(&p, &start, false, bounds));
    assert_eq!(field, "policy");
    assert!(message.contains("timeout"), "{message}");
}

/// A cancelled validation ends with a cancelled rejection, not an error of the policy.
#[test]
fn a_cancelled_validation_is_reported_as_cancelled() {
    let p = reach([0.6, -0.3, 0.2, -1.0], 1.5);
    let start = JointState::at_rest(HOAP_START.to_vec());
    let cancelled = AtomicBool::new(true);
    let r = check_cancellable(&p, &start, false, ValidationBounds::default(), &cancelled);
    assert!(r.unwrap_err().cancelled);
}
