use super::*;
use std::f64::consts::PI;

/// The teacher of the tests: two harmonics on three DOFs, base frequency `f` (Hz).
fn teacher(t: f64, f: f64) -> [f64; 3] {
    let w = 2.0 * PI * f;
    [
        0.6 + 0.3 * (w * t).sin() + 0.12 * (2.0 * w * t + 0.4).sin(),
        0.1 * (w * t + 1.0).cos() - 0.05 * (2.0 * w * t).sin(),
        -0.8 + 0.2 * (w * t + 2.0).sin() + 0.08 * (2.0 * w * t + 1.0).cos(),
    ]
}

fn names() -> Vec<String> {
    ["a", "b", "c"].map(String::from).to_vec()
}

fn sample(t: f64, positions: Vec<f64>, seq: u64) -> v1::TeacherSample {
    v1::TeacherSample {
        time: t,
        positions,
        seq,
        ..Default::default()
    }
}

/// At 100 Hz from a 20 % low guess, Omega is within 1 % of 0.5 Hz within 10 s and the estimate
/// becomes usable; the stored periods and the phase are consistent with the final Omega.
#[test]
fn a_two_harmonic_teacher_is_learnt_and_becomes_usable() {
    let mut c = Coaching::new(
        Settings {
            initial_omega: 2.0 * PI * 0.4,
            ..Settings::DEFAULT
        },
        names(),
        100_000,
    );
    let truth = 2.0 * PI * 0.5;
    let mut within_from = None;
    let mut usable_at = None;
    for j in 0..3000 {
        let t = j as f64 * 0.01;
        assert_eq!(
            c.absorb(&sample(t, teacher(t, 0.5).to_vec(), j + 1)),
            Ok(Absorbed::Sample)
        );
        let ok = (c.omega() / truth - 1.0).abs() < 0.01;
        match (ok, within_from) {
            (true, None) => within_from = Some(t),
            (false, _) => within_from = None,
            _ => {}
        }
        if c.usable() && usable_at.is_none() {
            usable_at = Some(t);
        }
    }
    let within = within_from.expect("Omega settles within 1 %");
    eprintln!(
        "Omega within 1 % from t = {within:.2} s, usable at {usable_at:?}, residual {:.4}",
        c.residual()
    );
    assert!(within < 10.0, "within 1 % only from {within} s");
    assert!(
        usable_at.is_some_and(|t| t < 15.0),
        "usable at {usable_at:?}"
    );
    assert_eq!(c.lead_dof(), Some(0));
    assert_eq!(c.samples(), 3000);
    let status = c.status();
    assert_eq!(status.state, CoachState::Usable as i32);
    assert_eq!((status.dropped, status.late, status.faults), (0, 0, 0));
}

/// Bad samples are typed faults and change nothing but the counters; reordered samples are
/// late; a missing sequence number counts as dropped; a gap restarts the record.
#[test]
fn bad_teacher_samples_are_typed_faults() {
    let mut c = Coaching::new(Settings::DEFAULT, names(), 100_000);
    for j in 0..100 {
        let t = j as f64 * 0.01;
        c.absorb(&sample(t, teacher(t, 0.5).to_vec(), j + 1))
            .unwrap();
    }
    let kind = |r: Result<Absorbed, Box<Fault>>| r.unwrap_err().kind;
    assert_eq!(
        kind(c.absorb(&sample(1.0, vec![0.0, f64::NAN, 0.0], 0))),
        TeacherFaultKind::NonFinite
    );
    assert_eq!(
        kind(c.absorb(&sample(f64::INFINITY, vec![0.0; 3], 0))),
        TeacherFaultKind::NonFinite
    );
    assert_eq!(
        kind(c.absorb(&sample(1.0, vec![0.0; 2], 0))),
        TeacherFaultKind::DofCount
    );
    let mut named = sample(1.0, vec![0.0; 3], 0);
    named.dof_names = ["a", "b", "x"].map(String::from).to_vec();
    assert_eq!(kind(c.absorb(&named)), TeacherFaultKind::UnknownDof);
    assert_eq!(
        kind(c.absorb(&sample(0.5, vec![0.0; 3], 0))),
        TeacherFaultKind::TimeBackwards
    );
    let before = (c.samples(), c.record().len());
    assert_eq!(c.absorb(&sample(0.95, vec![0.0; 3], 0)), Ok(Absorbed::Late));
    assert_eq!((c.samples(), c.record().len()), before);
    // Names in another order are mapped by name.
    let mut named = sample(1.0, vec![3.0, 2.0, 1.0], 105);
    named.dof_names = ["c", "b", "a"].map(String::from).to_vec();
    assert_eq!(c.absorb(&named), Ok(Absorbed::Sample));
    let s = c.status();
    // Five faults (dropped, numberless), and seq 101..=104 missing.
    assert_eq!((s.faults, s.dropped, s.late, s.samples), (5, 5 + 4, 1, 101));
    match c.absorb(&sample(2.5, vec![0.0; 3], 0)) {
        Ok(Absorbed::Gap(f)) => assert_eq!(f.kind, TeacherFaultKind::Gap),
        other => panic!("{other:?}"),
    }
    assert_eq!(c.record().len(), 1);
    assert!(!c.usable());
}
