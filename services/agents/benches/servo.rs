//! Agent benchmarks: one servo tick of the 7-DOF humanoid including the goal update
//! through the GPR goal model (target <= 5 us), and one re-generalization of the shape weights
//! w from the humanoid's reaching library (what the agent does when the object moves far).
//!
//! `cargo bench -p dmplab-agents --bench servo`

use divan::Bencher;
use dmplab_agents::RobotKind;
use dmplab_agents::backend::JointState;
use dmplab_agents::plan::{self, Robot};
use dmplab_agents::servo::Execution;
use dmplab_common::convert::{self, PolicyContext, example_to_wire};
use dmplab_generalizer::TaskModel;
use dmplab_proto::codec::Format;
use dmplab_proto::v1::{self, MovementKind};
use dmplab_robots::vision::StereoVision;
use dmplab_robots::{Kinematics, models, teach};
use std::sync::OnceLock;
use std::time::Instant;

fn main() {
    divan::main();
}

struct Fixture {
    model: TaskModel,
    policy: v1::Policy,
    query: Vec<f64>,
}

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let kin = models::CbiArm::new();
        let dofs: Vec<String> = kin.joint_names().iter().map(|n| n.to_string()).collect();
        let examples = teach::humanoid_reaching(&StereoVision::cbi()).unwrap();
        let config = v1::TaskConfig {
            kind: MovementKind::Discrete as i32,
            n_basis: 30,
            bandwidth: 1.2,
            dof_names: dofs.clone(),
            ..Default::default()
        };
        let config = convert::resolve_config(Some(&config), MovementKind::Discrete).unwrap();
        let snapshot = v1::TaskSnapshot {
            task: "humanoid-reach".into(),
            version: 1,
            config: Some(config),
            demonstrations: examples
                .iter()
                .enumerate()
                .map(|(k, e)| example_to_wire("humanoid-reach", &format!("e{k}"), e, &dofs))
                .collect(),
        };
        let model = TaskModel::build(snapshot).unwrap();
        let query: Vec<f64> = examples[0]
            .query
            .iter()
            .zip(&examples[6].query)
            .map(|(a, b)| 0.5 * (a + b))
            .collect();
        let options = dmp::QueryOptions {
            variance: false,
            ..Default::default()
        };
        let g = model.generalize(&query, &options).unwrap();
        let policy = convert::policy_to_wire(
            &g,
            PolicyContext {
                task: "humanoid-reach",
                request_id: "bench",
                query: &query,
                dof_names: &model.config.dof_names,
                goal_model: Some(model.goal_model.clone()),
                ..Default::default()
            },
        );
        Fixture {
            model,
            policy,
            query,
        }
    })
}

/// One tick of the humanoid's servo loop: a new query from vision evaluated by the goal model
/// (eq 17 per DOF), the goal moved, one ABM step of the 7-DOF DMP, the joint command written.
#[divan::bench]
fn servo_tick_with_goal_update(bencher: Bencher) {
    let f = fixture();
    let kind = RobotKind::Humanoid;
    let kin = kind.kinematics();
    let settings = kind.settings();
    let dt = kind.servo_period().as_secs_f64();
    let robot = Robot {
        kinematics: &*kin,
        limits: kin.limits(),
        dt,
        executes_periodic: true,
        settings: &settings,
    };
    let y0 = f.policy.y0.clone();
    let state = JointState::at_rest(y0);
    let plan = plan::prepare(
        &f.policy,
        &robot,
        &state,
        false,
        Format::Protobuf,
        Instant::now(),
    )
    .unwrap();
    let mut execution = Execution::start(Box::new(plan), &state, dt).ok().unwrap();
    let mut command = vec![0.0; kin.dof()];
    let mut velocity = vec![0.0; kin.dof()];
    let mut query = f.query.clone();
    let mut k = 0u64;
    bencher.bench_local(|| {
        k += 1;
        query[1] = f.query[1] + 1e-6 * (k % 1000) as f64;
        execution.set_query(divan::black_box(&query));
        execution.advance(dt, &state, &mut command, &mut velocity)
    });
}

/// Re-generalizing w for a moved object: LWR over the humanoid's 25-example library.
#[divan::bench]
fn regeneralize_humanoid_weights(bencher: Bencher) {
    let f = fixture();
    let options = dmp::QueryOptions {
        variance: false,
        ..Default::default()
    };
    bencher.bench(|| {
        f.model
            .generalize(divan::black_box(&f.query), &options)
            .unwrap()
    });
}
