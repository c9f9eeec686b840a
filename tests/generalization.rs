//! Cross-service tests of how the generalizer generalizes a task: the bandwidth chosen by the
//! library itself (and an explicit one winning), models rebuilt off the query path, the
//! extrapolation policy, repeated demonstrations, exact GPR noise, and the uncertainty every
//! answer carries. Library and generalizer on their own Zenoh sessions, as in tests/services.rs.

use dmp::{Example, Trajectory};
use dmplab_client::{Client, seed};
use dmplab_proto::v1::{self, ErrorCode};
use std::time::Duration;
use zenoh::Session;

mod common;
use common::{
    open, reaching_examples, request, start_generalizer, start_library, tempdir, wait_alive,
};

struct Lab {
    client: Client,
    _services: (
        dmplab_library::LibraryService,
        dmplab_generalizer::GeneralizerService,
    ),
    _sessions: Vec<Session>,
}

async fn lab(name: &str) -> Lab {
    let library = start_library(&tempdir(name), "test-library").await;
    let (generalizer, gen_session) = start_generalizer(&library.endpoint, "test-generalizer").await;
    let session = open(&[], std::slice::from_ref(&library.endpoint)).await;
    wait_alive(&session, "generalizer", "*").await;
    wait_alive(&session, "library", "*").await;
    Lab {
        // Leave-one-out on a first query may take a while in a debug build on a loaded host.
        client: Client::new(session.clone()).with_timeout(Duration::from_secs(60)),
        _services: (library.service, generalizer),
        _sessions: vec![library.session, gen_session, session],
    }
}

/// The goals of a reach to query q: smooth and curved in both DOFs.
fn goals(q: f64) -> [f64; 2] {
    [0.5 * (3.0 * q).sin(), q * q - 0.3]
}

/// A 2-DOF minimum-jerk reach over a 1-D query q to [`goals`] (+ `offset`), duration 1 + q.
fn reach(q: f64, offset: f64) -> Example {
    let tau = 1.0 + q;
    let times: Vec<f64> = (0..=60).map(|j| j as f64 * tau / 60.0).collect();
    let mut positions = Vec::new();
    for &t in &times {
        for g in goals(q).map(|g| g + offset) {
            positions.push(dmp::minimum_jerk(0.1, g, tau, t).0);
        }
    }
    Example {
        query: vec![q],
        trajectory: Trajectory::from_positions(times, 2, positions).unwrap(),
        periodic: None,
        extras: vec![],
    }
}

/// Nine reaches at q = 0.2, 0.3, ..., 1.0 (grid step 0.1).
fn line() -> Vec<Example> {
    (0..9).map(|k| reach(0.2 + 0.1 * k as f64, 0.0)).collect()
}

fn config(edit: impl FnOnce(&mut v1::TaskConfig)) -> v1::TaskConfig {
    let mut c = v1::TaskConfig {
        kind: v1::MovementKind::Discrete as i32,
        n_basis: 15,
        dof_names: vec!["a".into(), "b".into()],
        ..Default::default()
    };
    edit(&mut c);
    c
}

async fn store(client: &Client, task: &str, config: &v1::TaskConfig, examples: &[Example]) -> u64 {
    client
        .store(&seed::batch(task, config, examples, |k| format!("d{k:02}")))
        .await
        .unwrap()
        .version
}

fn code(e: &v1::Error) -> ErrorCode {
    ErrorCode::try_from(e.code).unwrap()
}

/// A task that leaves c unset gets it by leave-one-out (method, curve and c on the model-info
/// key, the same c in the answers' provenance); a task with an explicit c keeps it.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn unset_bandwidth_is_chosen_by_leave_one_out_and_an_explicit_one_wins() {
    let lab = lab("auto-bandwidth").await;
    store(&lab.client, "auto", &config(|_| {}), &line()).await;
    store(
        &lab.client,
        "fixed",
        &config(|c| c.bandwidth = 1.7),
        &line(),
    )
    .await;

    let stored = lab.client.snapshot("auto").await.unwrap();
    assert_eq!(stored.config.unwrap().bandwidth, 0.0, "unset stays unset");
    let auto = lab.client.model_info("auto").await.unwrap();
    assert_eq!(
        auto.bandwidth_method,
        v1::BandwidthMethod::LeaveOneOut as i32
    );
    assert_eq!(auto.bandwidth_curve.len(), 49);
    let best = auto
        .bandwidth_curve
        .iter()
        .filter(|p| p.unanswered == 0)
        .map(|p| p.error)
        .fold(f64::INFINITY, f64::min);
    let chosen = auto
        .bandwidth_curve
        .iter()
        .find(|p| p.c == auto.bandwidth)
        .expect("c is a candidate");
    // The minimum, or the centre of the plateau of candidates tied with it (dmp's tie rule).
    assert!(
        chosen.unanswered == 0 && (chosen.error - best).abs() <= 1e-6 * best,
        "c = {} has error {} against the minimum {best}",
        chosen.c,
        chosen.error
    );
    let policy = lab
        .client
        .generalize(&request("auto", &[0.45], "a1"))
        .await
        .unwrap();
    assert_eq!(policy.provenance.unwrap().bandwidth, auto.bandwidth);

    let fixed = lab.client.model_info("fixed").await.unwrap();
    assert_eq!(fixed.bandwidth_method, v1::BandwidthMethod::Fixed as i32);
    assert_eq!(fixed.bandwidth, 1.7);
    assert!(fixed.bandwidth_curve.is_empty());
    assert_eq!(fixed.hyperparameters.len(), 3, "a, b and tau");
    assert_eq!(fixed.hyperparameters[2].output, "tau");
}

/// After a store, queries keep being answered while the model is rebuilt (from the previous
/// version or the new one, never an error), and the answers move to the new version.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_store_rebuilds_the_model_while_queries_are_answered() {
    let lab = lab("rebuild").await;
    let first = store(&lab.client, "t", &config(|_| {}), &line()).await;
    let p = lab
        .client
        .generalize(&request("t", &[0.45], "r0"))
        .await
        .unwrap();
    assert_eq!(p.provenance.unwrap().library_version, first);

    let mut more = line();
    more.push(reach(1.1, 0.0));
    let second = lab
        .client
        .store(&seed::batch("t", &config(|_| {}), &more, |k| {
            format!("d{k:02}")
        }))
        .await
        .unwrap()
        .version;
    let mut seen = Vec::new();
    for i in 0..600 {
        let p = lab
            .client
            .generalize(&request("t", &[0.45], &format!("r{}", i + 1)))
            .await
            .expect("answered during the rebuild");
        let version = p.provenance.unwrap().library_version;
        assert!(version == first || version == second, "version {version}");
        seen.push(version);
        if version == second {
            break;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    assert_eq!(
        seen.last(),
        Some(&second),
        "the rebuilt model answers: {seen:?}"
    );
}

/// A query 0.8 grid steps outside the examples: `warn` answers with the distance, the error
/// estimate (2 GPR sds) and a warning; `reject` refuses with EXTRAPOLATION; `allow` answers
/// without a warning. Inside the hull nothing is flagged.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn extrapolation_policies_on_an_outside_query() {
    let lab = lab("extrapolation").await;
    let policies = [
        ("warn", v1::ExtrapolationPolicy::Unspecified),
        ("reject", v1::ExtrapolationPolicy::Reject),
        ("allow", v1::ExtrapolationPolicy::Allow),
    ];
    for (task, policy) in policies {
        let c = config(|c| {
            c.bandwidth = 2.2;
            c.extrapolation = policy as i32;
        });
        store(&lab.client, task, &c, &line()).await;
    }
    let outside = [1.08];

    let warned = lab
        .client
        .generalize(&request("warn", &outside, "w1"))
        .await
        .unwrap();
    let provenance = warned.provenance.unwrap();
    let x = provenance.extrapolation.unwrap();
    assert_eq!(x.policy, v1::ExtrapolationPolicy::Warn as i32);
    assert!((x.hull_distance - 0.8).abs() < 1e-9, "{}", x.hull_distance);
    assert_eq!((x.margin, x.beyond_margin), (0.5, true));
    assert!(!x.warning.is_empty());
    assert_eq!(x.nearest_example, "d08");
    let u = provenance.uncertainty.unwrap();
    assert_eq!(x.goal_error_estimate.len(), 2);
    for (estimate, sd) in x.goal_error_estimate.iter().zip(&u.goal_sd) {
        assert_eq!(*estimate, 2.0 * sd);
    }
    assert!((x.timing_error_estimate - 2.0 * u.timing_sd).abs() < 1e-15);

    let e = lab
        .client
        .generalize(&request("reject", &outside, "r1"))
        .await
        .unwrap_err();
    assert_eq!(code(&e), ErrorCode::Extrapolation);
    assert_eq!(e.field, "query");
    assert!((e.hull_distance - 0.8).abs() < 1e-9 && e.margin == 0.5);
    let near = lab
        .client
        .generalize(&request("reject", &[1.03], "r2"))
        .await
        .unwrap();
    assert!(
        !near
            .provenance
            .unwrap()
            .extrapolation
            .unwrap()
            .beyond_margin
    );

    let allowed = lab
        .client
        .generalize(&request("allow", &outside, "a1"))
        .await
        .unwrap();
    let x = allowed.provenance.unwrap().extrapolation.unwrap();
    assert!(x.beyond_margin && x.warning.is_empty());

    let inside = lab
        .client
        .generalize(&request("warn", &[0.55], "w2"))
        .await
        .unwrap();
    let x = inside.provenance.unwrap().extrapolation.unwrap();
    assert_eq!((x.hull_distance, x.beyond_margin), (0.0, false));
}

/// The error estimate of `warn` is honest on a smooth library: the true goal of queries up to
/// two grid steps outside lies within it (the examples' goals are [`goals`]).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_warn_error_estimate_covers_the_true_goal_near_the_hull() {
    let lab = lab("estimate").await;
    store(&lab.client, "t", &config(|c| c.bandwidth = 2.2), &line()).await;
    for (i, q) in [1.05, 1.1, 1.15, 1.2, 0.15, 0.1, 0.05, 0.0]
        .into_iter()
        .enumerate()
    {
        let p = lab
            .client
            .generalize(&request("t", &[q], &format!("e{i}")))
            .await
            .unwrap();
        let x = p.provenance.unwrap().extrapolation.unwrap();
        for (d, truth) in goals(q).into_iter().enumerate() {
            let error = (p.goal[d] - truth).abs();
            assert!(
                error <= x.goal_error_estimate[d],
                "q = {q}, DOF {d}: error {error:.2e} > estimate {:.2e}",
                x.goal_error_estimate[d]
            );
        }
    }
}

/// Two demonstrations at one query are stored and answered by default (the goal there is
/// between theirs); a task that rejects repeats refuses the same store with DUPLICATE_QUERY.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn repeated_demonstrations_are_kept_unless_the_task_rejects_them() {
    let lab = lab("repeats").await;
    let mut examples = line();
    examples.push(reach(examples[4].query[0], 0.02));
    let keep = config(|c| c.bandwidth = 2.2);
    store(&lab.client, "keep", &keep, &examples).await;
    let info = lab.client.model_info("keep").await.unwrap();
    assert_eq!((info.examples, info.distinct_queries), (10, 9));
    let p = lab
        .client
        .generalize(&request("keep", &examples[4].query, "k1"))
        .await
        .unwrap();
    let used = &p.provenance.as_ref().unwrap().used;
    assert!(used.iter().any(|u| u.id == "d04") && used.iter().any(|u| u.id == "d09"));
    let [g, _] = goals(examples[4].query[0]);
    assert!(
        p.goal[0] > g - 1e-3 && p.goal[0] < g + 0.02 + 1e-3,
        "{} vs {g}",
        p.goal[0]
    );

    let reject = config(|c| {
        c.bandwidth = 2.2;
        c.repeated_queries = v1::RepeatedQueries::Reject as i32;
    });
    let e = lab
        .client
        .store(&seed::batch("reject", &reject, &examples, |k| {
            format!("d{k:02}")
        }))
        .await
        .unwrap_err();
    assert_eq!(code(&e), ErrorCode::DuplicateQuery);
    assert_eq!(e.field, "demonstrations[9].query");
}

/// With exact noise the reaching library gives a training query's goal back to 0.01 deg on
/// both joints; the answer's uncertainty reports the kernel mass and Kish's number of the used
/// weights.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn exact_noise_reproduces_a_training_goal_to_a_hundredth_of_a_degree() {
    let lab = lab("exact").await;
    let examples = reaching_examples();
    let exact = v1::TaskConfig {
        bandwidth: 2.2,
        noise: v1::NoiseModel::Exact as i32,
        ..seed::reaching().unwrap().config
    };
    store(&lab.client, "reach", &exact, &examples).await;
    let info = lab.client.model_info("reach").await.unwrap();
    assert_eq!(info.noise, v1::NoiseModel::Exact as i32);
    for (i, k) in [0, 7, 22, 44].into_iter().enumerate() {
        let example = &examples[k];
        let p = lab
            .client
            .generalize(&request("reach", &example.query, &format!("x{i}")))
            .await
            .unwrap();
        let last = example.trajectory.len() - 1;
        for d in 0..2 {
            let target = example.trajectory.positions()[last * 2 + d];
            let error_deg = (p.goal[d] - target).abs().to_degrees();
            assert!(error_deg < 0.01, "example {k}, joint {d}: {error_deg} deg");
        }
        let provenance = p.provenance.unwrap();
        let u = provenance.uncertainty.unwrap();
        let weights: Vec<f64> = provenance.used.iter().map(|u| u.weight).collect();
        let mass: f64 = weights.iter().sum();
        let squares: f64 = weights.iter().map(|w| w * w).sum();
        assert!((u.kernel_mass - mass).abs() < 1e-12);
        assert!((u.effective_examples - mass * mass / squares).abs() < 1e-9);
    }
}

/// A task naming a kinematic model (the HOAP-3 seed) carries the goal's spread at the hand in
/// metres, J diag(goal variances) J^T through that robot's Jacobian: symmetric 3 x 3 with
/// hand_sd its sqrt(trace). A task without one carries none, and a request naming a model whose
/// joints do not match the task's DOFs gets INVALID_ARGUMENT.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_hand_spread_is_in_metres_through_the_tasks_kinematics() {
    let lab = lab("hand").await;
    let hoap = seed::hoap_reach().unwrap();
    let ack = lab.client.store(&hoap.batch()).await.unwrap();
    assert!(ack.version > 0);
    let query = [0.15, -0.1, -0.05];
    let p = lab
        .client
        .generalize(&request(hoap.task, &query, "h1"))
        .await
        .unwrap();
    let u = p.provenance.unwrap().uncertainty.unwrap();
    let c = &u.hand_covariance;
    assert_eq!(c.len(), 9);
    for (r, k) in [(0, 1), (0, 2), (1, 2)] {
        assert_eq!(c[3 * r + k], c[3 * k + r], "symmetric");
    }
    assert!(u.hand_sd > 0.0);
    assert!((u.hand_sd - (c[0] + c[4] + c[8]).sqrt()).abs() < 1e-15);

    store(&lab.client, "line", &config(|c| c.bandwidth = 2.2), &line()).await;
    let p = lab
        .client
        .generalize(&request("line", &[0.45], "h2"))
        .await
        .unwrap();
    let u = p.provenance.unwrap().uncertainty.unwrap();
    assert!(u.hand_covariance.is_empty() && u.hand_sd == 0.0);
    let mut asking = request("line", &[0.45], "h3");
    asking.options = Some(v1::QueryOptions {
        kinematics: "hoap-reach".into(),
        ..Default::default()
    });
    let e = lab.client.generalize(&asking).await.unwrap_err();
    assert_eq!(code(&e), ErrorCode::InvalidArgument);
    assert_eq!(e.field, "options.kinematics");
}
