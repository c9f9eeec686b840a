//! Cross-service tests of Cartesian (pose) tasks: library, generalizer, the 7-DOF arm's agent
//! and a client on separate Zenoh sessions in one process. The library is the PA-10's 25 grasps
//! on a table (`dmplab_robots::teach::arm_grasp`, stored by `dmplab_client::seed`).

use dmp::cartesian::{CartesianLibrary, CartesianQueryOptions};
use dmplab_agents::{AgentConfig, RobotKind};
use dmplab_client::Client;
use dmplab_client::reports::ReportCollector;
use dmplab_client::seed;
use dmplab_common::cartesian as wire_cartesian;
use dmplab_proto::v1::{self, ErrorCode, ExecutionStatus, MovementKind};
use dmplab_robots::teach;
use std::time::Duration;
use zenoh::Session;

mod common;
use common::{open, start_generalizer, start_library, tempdir, wait_alive};

struct Lab {
    client: Session,
    reports: ReportCollector,
    _library: dmplab_library::LibraryService,
    _generalizer: dmplab_generalizer::GeneralizerService,
    _agent: dmplab_agents::AgentService,
    _sessions: Vec<Session>,
}

impl Lab {
    fn api(&self) -> Client {
        Client::new(self.client.clone())
    }
}

/// Library, generalizer and the arm's agent, each on its own session, and the grasp library
/// stored.
async fn lab(name: &str) -> Lab {
    let library = start_library(&tempdir(name), "lib").await;
    let lib_ep = library.endpoint.clone();
    let (generalizer, gen_session) = start_generalizer(&lib_ep, "gen").await;
    let agent_session = open(&[], std::slice::from_ref(&lib_ep)).await;
    let agent = dmplab_agents::serve(
        agent_session.clone(),
        AgentConfig::new(RobotKind::Arm, "arm"),
    )
    .await
    .unwrap();
    let client = open(&[], std::slice::from_ref(&lib_ep)).await;
    wait_alive(&client, "generalizer", "gen").await;
    wait_alive(&client, "agent", "arm").await;
    let reports = ReportCollector::start(&client).await.unwrap();
    let lab = Lab {
        client,
        reports,
        _library: library.service,
        _generalizer: generalizer,
        _agent: agent,
        _sessions: vec![library.session, gen_session, agent_session],
    };
    let ack = lab.api().store(&seed::arm_grasp_batch()).await.unwrap();
    assert_eq!(ack.ids.len(), 25);
    lab
}

fn request(query: &[f64], id: &str) -> v1::GeneralizeRequest {
    v1::GeneralizeRequest {
        task: seed::ARM_GRASP.into(),
        query: query.to_vec(),
        request_id: id.into(),
        ..Default::default()
    }
}

/// The generalizer answers an in-between query with a Cartesian policy equal to the one the
/// math crate builds in process from the stored demonstrations (the policy's wire loses
/// nothing), with the goal
/// orientation's regression in the provenance; the arm executes it through pose IK and reports
/// its final pose errors against the policy's goal, and against the true grasp pose.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_cartesian_policy_is_generalized_and_executed_by_the_arm() {
    let lab = lab("cartesian-exec").await;
    let config = dmplab_common::convert::resolve_config(
        Some(&seed::arm_grasp_config()),
        MovementKind::Unspecified,
    )
    .unwrap();
    // The examples as the generalizer reads them from the library (the wire re-normalizes the
    // quaternions, which moves them by round-off).
    let examples = seed::arm_grasp_batch()
        .demonstrations
        .iter()
        .map(|d| wire_cartesian::example_from_wire(d, &config).unwrap())
        .collect();
    let local = CartesianLibrary::new(
        examples,
        wire_cartesian::library_config(&config, seed::ROBOT_BANDWIDTH).unwrap(),
    )
    .unwrap();
    for (k, object) in teach::grasp_between_objects()
        .into_iter()
        .step_by(5)
        .enumerate()
    {
        let id = format!("grasp-{k}");
        let policy = lab
            .api()
            .execute("arm", &request(&object, &id))
            .await
            .unwrap_or_else(|e| panic!("{object:?}: {}", e.message));
        assert_eq!(policy.kind, MovementKind::Cartesian as i32);
        let received = wire_cartesian::policy_from_wire(&policy).unwrap();
        let expected = local
            .generalize(&object, &CartesianQueryOptions::default())
            .unwrap();
        // Bit for bit, but for the quaternions, which decoding re-normalizes (last bit).
        assert_eq!(received.position(), expected.dmp.position(), "{object:?}");
        let (ro, eo) = (received.orientation(), expected.dmp.orientation());
        assert_eq!(ro.weights(), eo.weights());
        assert!(ro.goal().angle_to(&eo.goal()) < 1e-14);
        assert!(ro.start().angle_to(&eo.start()) < 1e-14);
        let o = policy
            .provenance
            .as_ref()
            .unwrap()
            .orientation
            .clone()
            .unwrap();
        assert!(o.within_spread, "{o:?}");
        assert_eq!(o.tangent_sd.len(), 3);

        let r = lab
            .reports
            .wait(&id, Duration::from_secs(30))
            .await
            .unwrap_or_else(|| panic!("no report for {id}"));
        assert_eq!(
            ExecutionStatus::try_from(r.status).unwrap(),
            ExecutionStatus::Completed,
            "{}",
            r.message
        );
        eprintln!(
            "{object:?}: final pose {:.3} mm, {:.4} deg from the policy's goal; IK along the path within {:.2e} mm, {:.2e} deg",
            r.position_error_mm,
            r.orientation_error_deg,
            r.ik_position_error_mm,
            r.ik_orientation_error_deg
        );
        // The DMP at t = tau is within a millimetre and a fraction of a degree of its goal, and
        // the IK tracked every tick to its tolerances.
        assert!(r.position_error_mm < 1.0, "{} mm", r.position_error_mm);
        assert!(
            r.orientation_error_deg < 0.2,
            "{} deg",
            r.orientation_error_deg
        );
        assert!(r.ik_position_error_mm < 1e-3 && r.ik_orientation_error_deg < 1e-3);
        assert_eq!(r.final_orientation.len(), 4);
        // Against the true grasp of that object (generalization error of the goal).
        let (truth, truth_q) = teach::grasp_pose(object);
        let final_q =
            dmp::UnitQuaternion::new(r.final_orientation[..].try_into().unwrap()).unwrap();
        let dp: f64 = (0..3)
            .map(|i| (r.final_end_effector[i] - truth[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(dp < 0.005, "{} m from the true grasp point", dp);
        assert!(final_q.angle_to(&truth_q).to_degrees() < 1.0);
    }
}

/// Bad Cartesian demonstrations are refused over the wire with typed errors naming the field;
/// the batch is all or nothing (the task's version does not move).
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn bad_cartesian_demonstrations_are_refused_on_the_wire() {
    let lab = lab("cartesian-bad").await;
    let good = seed::arm_grasp_batch().demonstrations[12].clone();
    let version = lab.api().tasks().await.unwrap().tasks[0].version;
    let store = |d: v1::Demonstration| {
        let api = lab.api();
        async move {
            api.store(&v1::DemonstrationBatch {
                task: seed::ARM_GRASP.into(),
                demonstrations: vec![seed::arm_grasp_batch().demonstrations[0].clone(), d],
                ..Default::default()
            })
            .await
            .unwrap_err()
        }
    };
    let mut nan = good.clone();
    nan.id = "nan".into();
    nan.orientations[41] = f64::NAN;
    let e = store(nan).await;
    assert_eq!(e.code, ErrorCode::InvalidArgument as i32);
    assert_eq!(e.field, "demonstrations[1].orientations");

    let mut scaled = good.clone();
    scaled.id = "scaled".into();
    for v in &mut scaled.orientations[40..44] {
        *v *= 1.1;
    }
    let e = store(scaled).await;
    assert!(e.message.contains("not a unit quaternion"), "{}", e.message);

    let mut jump = good.clone();
    jump.id = "jump".into();
    let at = 4 * 100;
    let q = dmp::UnitQuaternion::new(jump.orientations[at..at + 4].try_into().unwrap()).unwrap();
    let kicked = dmp::UnitQuaternion::from_rotation_vector([0.0, 0.0, 1.0]) * q;
    jump.orientations[at..at + 4].copy_from_slice(&kicked.wxyz());
    let e = store(jump).await;
    assert_eq!(e.field, "demonstrations[1].orientations");
    assert!(e.message.contains("sign flip"), "{}", e.message);

    let mut short = good.clone();
    short.id = "short".into();
    short.times.truncate(10);
    short.positions.truncate(30);
    short.orientations.truncate(40);
    let e = store(short).await;
    assert_eq!(e.field, "demonstrations[1].times");

    assert_eq!(lab.api().tasks().await.unwrap().tasks[0].version, version);
}

/// A query beyond the table: `warn` (the default) answers with a warning on the query and on
/// the goal orientation; `reject` refuses it with EXTRAPOLATION, for the query's distance to the
/// examples (default margin) and, with a margin wide enough to let the query through, for the
/// goal orientation beyond the examples' spread.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn extrapolated_goal_orientations_follow_the_task_policy() {
    let lab = lab("cartesian-extrapolation").await;
    let far = [0.82, 0.38];
    let policy = lab.api().generalize(&request(&far, "far")).await.unwrap();
    let provenance = policy.provenance.unwrap();
    let e = provenance.extrapolation.unwrap();
    let o = provenance.orientation.unwrap();
    assert!(e.beyond_margin, "{e:?}");
    assert!(!o.within_spread && o.offset > o.spread + 0.05, "{o:?}");
    assert!(e.warning.contains("goal orientation"), "{}", e.warning);

    for (margin, says) in [(0.0, "grid steps outside"), (100.0, "goal orientation")] {
        let mut reject = seed::arm_grasp_config();
        reject.extrapolation = v1::ExtrapolationPolicy::Reject as i32;
        reject.extrapolation_margin = margin;
        lab.api()
            .request::<_, v1::TaskConfigReply>(
                &dmplab_proto::keys::library_config(seed::ARM_GRASP),
                Some(&reject),
            )
            .await
            .unwrap();
        // The generalizer rebuilds on the change event; poll until the new policy applies.
        let mut last = None;
        for _ in 0..100 {
            match lab.api().generalize(&request(&far, "far-reject")).await {
                Err(e) if e.code == ErrorCode::Extrapolation as i32 && e.message.contains(says) => {
                    last = Some(e);
                    break;
                }
                _ => tokio::time::sleep(Duration::from_millis(50)).await,
            }
        }
        let e = last.unwrap_or_else(|| panic!("no EXTRAPOLATION ({says}) under reject"));
        assert_eq!(e.field, "query");
        // In between is still answered.
        let inside = teach::grasp_between_objects()[5];
        assert!(lab.api().generalize(&request(&inside, "in")).await.is_ok());
    }
}
