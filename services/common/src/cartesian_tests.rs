use super::*;
use dmp::cartesian::{CartesianLibrary, CartesianQueryOptions};
use dmplab_proto::codec::{Format, decode, encode};

/// A resolved Cartesian configuration with `n` basis functions.
fn config(n: u32) -> v1::TaskConfig {
    convert::resolve_config(
        Some(&v1::TaskConfig {
            kind: MovementKind::Cartesian as i32,
            n_basis: n,
            ..Default::default()
        }),
        MovementKind::Unspecified,
    )
    .unwrap()
}

/// A 1 s demonstration of `samples` samples: a straight move and a 90 degree turn about an axis
/// that depends on `a`, queried by `a`.
fn demo(a: f64, samples: usize) -> v1::Demonstration {
    let times: Vec<f64> = (0..samples)
        .map(|j| j as f64 / (samples - 1) as f64)
        .collect();
    let mut positions = vec![];
    let mut orientations = vec![];
    for &t in &times {
        let s = dmp::minimum_jerk(0.0, 1.0, 1.0, t).0;
        positions.extend([0.4 + 0.2 * s, 0.1 * a * s, 0.5 - 0.2 * s]);
        let angle = std::f64::consts::FRAC_PI_2 * s;
        let q = UnitQuaternion::from_rotation_vector([angle * a, 0.0, angle]);
        orientations.extend(q.wxyz());
    }
    v1::Demonstration {
        id: format!("d{a}"),
        query: vec![a],
        kind: MovementKind::Cartesian as i32,
        times,
        positions,
        orientations,
        ..Default::default()
    }
}

fn err(d: &v1::Demonstration) -> v1::Error {
    example_from_wire(d, &config(20)).unwrap_err()
}

#[test]
fn resolve_fills_the_cartesian_defaults() {
    let c = config(0);
    assert_eq!(c.dof_names, ["x", "y", "z"]);
    assert_eq!(c.n_basis, convert::DEFAULT_DISCRETE_BASIS);
    assert_eq!(c.max_orientation_step, DEFAULT_MAX_ORIENTATION_STEP);
    assert_eq!(c.max_goal_spread, DEFAULT_MAX_GOAL_SPREAD);
    assert_eq!(c.orientation_margin, DEFAULT_ORIENTATION_MARGIN);
    let bad = |c: v1::TaskConfig| {
        convert::resolve_config(Some(&c), MovementKind::Cartesian)
            .unwrap_err()
            .field
    };
    let base = v1::TaskConfig {
        kind: MovementKind::Cartesian as i32,
        ..Default::default()
    };
    assert_eq!(
        bad(v1::TaskConfig {
            max_goal_spread: 4.0,
            ..base.clone()
        }),
        "config.max_goal_spread"
    );
    assert_eq!(
        bad(v1::TaskConfig {
            dof_names: vec!["a".into()],
            ..base.clone()
        }),
        "config.dof_names"
    );
    assert_eq!(
        bad(v1::TaskConfig {
            kinematics: "cbi-arm".into(),
            ..base
        }),
        "config.kinematics"
    );
}

/// Clean and sign-flipped demonstrations are accepted alike (the path is made sign-continuous);
/// the errors the issue names are typed, with their fields.
#[test]
fn bad_cartesian_demonstrations_are_typed_errors() {
    let good = demo(0.5, 100);
    assert!(example_from_wire(&good, &config(20)).is_ok());
    let mut flipped = good.clone();
    for j in (0..100).step_by(3) {
        for c in 0..4 {
            flipped.orientations[4 * j + c] *= -1.0;
        }
    }
    let a = example_from_wire(&good, &config(20)).unwrap();
    let b = example_from_wire(&flipped, &config(20)).unwrap();
    let (qa, qb) = (
        a.trajectory.orientation().quaternion(99),
        b.trajectory.orientation().quaternion(99),
    );
    assert!(qa.angle_to(&qb) < 1e-15);

    let check = |d: &v1::Demonstration, code: ErrorCode, field: &str, says: &str| {
        let e = err(d);
        assert_eq!((e.code, e.field.as_str()), (code as i32, field), "{e:?}");
        assert!(e.message.contains(says), "{}", e.message);
    };
    let mut nan = good.clone();
    nan.orientations[4 * 7 + 2] = f64::NAN;
    check(
        &nan,
        ErrorCode::InvalidArgument,
        "orientations",
        "orientations[30] = NaN",
    );
    let mut long = good.clone();
    for c in 0..4 {
        long.orientations[4 * 10 + c] *= 1.01;
    }
    check(
        &long,
        ErrorCode::InvalidArgument,
        "orientations",
        "not a unit quaternion",
    );
    // Within 1e-6 of unit norm: normalized.
    let mut close = good.clone();
    for c in 0..4 {
        close.orientations[4 * 10 + c] *= 1.0 + 5e-7;
    }
    assert!(example_from_wire(&close, &config(20)).is_ok());
    let mut jump = good.clone();
    let kick = UnitQuaternion::from_rotation_vector([0.0, 0.6, 0.0]);
    let q = |d: &v1::Demonstration, j: usize| {
        UnitQuaternion::new(d.orientations[4 * j..4 * j + 4].try_into().unwrap()).unwrap()
    };
    let kicked = (kick * q(&good, 50)).wxyz();
    jump.orientations[200..204].copy_from_slice(&kicked);
    check(
        &jump,
        ErrorCode::InvalidArgument,
        "orientations",
        "a sign flip q -> -q would not explain it",
    );
    let short = demo(0.5, 12);
    check(
        &short,
        ErrorCode::InvalidArgument,
        "times",
        "12 samples cannot determine 20 basis weights",
    );
    let mut missing = good.clone();
    missing.orientations.truncate(396);
    check(
        &missing,
        ErrorCode::InvalidArgument,
        "orientations",
        "396 orientation values do not fill 100 samples",
    );
    let mut joint = good.clone();
    joint.kind = MovementKind::Discrete as i32;
    check(&joint, ErrorCode::Inconsistent, "kind", "Cartesian task");
    let mut planar = good.clone();
    planar.positions.truncate(200);
    check(
        &planar,
        ErrorCode::InvalidArgument,
        "positions",
        "expected length 300, got 200",
    );
    // Orientations in a joint-space task are refused, not ignored.
    let discrete = convert::resolve_config(None, MovementKind::Discrete).unwrap();
    let e = convert::example_from_wire(&joint, &discrete).unwrap_err();
    assert_eq!(e.field, "orientations");
}

/// A generalized pose survives the wire (both formats) bit for bit: the decoded DMP equals the
/// library's.
#[test]
fn cartesian_policies_round_trip_through_the_wire() {
    let cfg = config(20);
    let examples: Vec<_> = (0..5)
        .map(|k| example_from_wire(&demo(0.25 * k as f64, 100), &cfg).unwrap())
        .collect();
    let library = CartesianLibrary::new(examples, library_config(&cfg, 2.2).unwrap()).unwrap();
    let g = library
        .generalize(&[0.4], &CartesianQueryOptions::default())
        .unwrap();
    let ids: Vec<String> = (0..5).map(|k| format!("e{k}")).collect();
    let wire = policy_to_wire(
        &g,
        library.reference_orientation(),
        library.goal_spread(),
        PolicyContext {
            task: "t",
            example_ids: &ids,
            dof_names: &cfg.dof_names,
            ..Default::default()
        },
    );
    assert_eq!(wire.kind, MovementKind::Cartesian as i32);
    let o = wire
        .provenance
        .as_ref()
        .unwrap()
        .orientation
        .as_ref()
        .unwrap();
    assert_eq!(o.tangent_sd.len(), 3);
    assert!(o.within_spread && o.offset <= o.spread);
    for format in [Format::Protobuf, Format::Json] {
        let received: v1::Policy = decode(format, &encode(format, &wire)).unwrap();
        assert_eq!(policy_from_wire(&received).unwrap(), g.dmp, "{format:?}");
    }
    let mut bad = wire.clone();
    bad.goal_orientation = vec![0.5, 0.5, 0.0, 0.0];
    assert_eq!(
        policy_from_wire(&bad).unwrap_err().field,
        "goal_orientation"
    );
    bad = wire.clone();
    bad.orientation_weights.pop();
    assert_eq!(
        policy_from_wire(&bad).unwrap_err().field,
        "orientation_weights"
    );
    // A joint-space decoder refuses a Cartesian policy instead of misreading it.
    assert_eq!(convert::policy_from_wire(&wire).unwrap_err().field, "kind");
}
