//! Coaching over the network (Section II-A, last paragraphs; II-C): a simulated teacher streams
//! a two-harmonic movement on three DOFs at 100 Hz with jitter and reordered samples, its base
//! frequency stepping from 0.5 to 0.6 Hz after 20 s; the coach learns it while the humanoid's
//! agent executes the stream; stop stores the last five periods.
//!
//! Time: the coach works on the teacher's time stamps, so the teacher is streamed faster than
//! real time (`SCALE` x). The frequency, storage and bad-input tests need no robot and run 40 s
//! of teacher time in 5 s. The robot test cannot be scaled: the agent's servo runs in real time,
//! so there the teacher streams at 4x (the robot executes the learnt movement at its true
//! frequency, slower than the teacher streams it; its shape is compared phase-aligned), 12 s of
//! wall time.

use dmp::{Integrator, PeriodicDmp, Policy, Primitive, StartState, rollout};
use dmplab_agents::backend::{Backend, JointState, LimitViolation, SimRobot, StateError};
use dmplab_agents::{AgentConfig, RobotKind};
use dmplab_client::Client;
use dmplab_client::reports::ReportCollector;
use dmplab_common::convert;
use dmplab_proto::codec::{Format, decode, encode};
use dmplab_proto::keys;
use dmplab_proto::v1::{self, CoachState, ErrorCode, ExecutionStatus, TeacherFaultKind};
use dmplab_robots::JointLimit;
use std::f64::consts::PI;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use zenoh::Session;

mod common;
use common::{open, start_generalizer, start_library, tempdir, wait_alive};

const TEACHER_DOFS: [&str; 3] = ["t-shoulder", "t-humeral", "t-elbow"];
const JOINTS: [&str; 3] = ["SFE", "HR", "EB"];
const MEANS: [f64; 3] = [0.6, 0.0, -0.8];
const STEP_AT: f64 = 20.0;

/// The teacher's phase: 0.5 Hz, then 0.6 Hz after [`STEP_AT`] (continuous).
fn teacher_phase(t: f64) -> f64 {
    if t < STEP_AT {
        2.0 * PI * 0.5 * t
    } else {
        2.0 * PI * (0.5 * STEP_AT + 0.6 * (t - STEP_AT))
    }
}

fn true_omega(t: f64) -> f64 {
    2.0 * PI * if t < STEP_AT { 0.5 } else { 0.6 }
}

/// Two harmonics of the phase on each DOF, around [`MEANS`].
fn shape(theta: f64) -> [f64; 3] {
    [
        MEANS[0] + 0.3 * theta.sin() + 0.12 * (2.0 * theta + 0.4).sin(),
        MEANS[1] + 0.1 * (theta + 1.0).cos() - 0.05 * (2.0 * theta).sin(),
        MEANS[2] + 0.2 * (theta + 2.0).sin() + 0.08 * (2.0 * theta + 1.0).cos(),
    ]
}

/// Peak deviation of each DOF from its mean.
fn amplitudes() -> [f64; 3] {
    let mut a = [0.0f64; 3];
    for k in 0..3600 {
        let y = shape(k as f64 * PI / 1800.0);
        for d in 0..3 {
            a[d] = a[d].max((y[d] - MEANS[d]).abs());
        }
    }
    a
}

/// The samples of `seconds` of teacher time at 100 Hz: times jittered by up to +-2 ms
/// (deterministic), sequence numbers from 1.
fn samples(seconds: f64) -> Vec<v1::TeacherSample> {
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    let n = (seconds * 100.0) as u64;
    (0..n)
        .map(|j| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let jitter = ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.004;
            let t = j as f64 * 0.01 + jitter;
            v1::TeacherSample {
                time: t,
                positions: shape(teacher_phase(t)).to_vec(),
                seq: j + 1,
                ..Default::default()
            }
        })
        .collect()
}

/// Every 50th sample is sent after its successor (so it arrives late).
fn is_swapped(j: usize) -> bool {
    j % 50 == 25
}

/// Streams `samples` on `session`'s teacher key, sample j at teacher time / `scale` after the
/// start, with the reordering of [`is_swapped`].
async fn stream(client: &Session, session: &str, samples: &[v1::TeacherSample], scale: f64) {
    let key = keys::coach_teacher(session);
    // With its encoding: a protobuf TeacherSample starts with the tag 0x09 (a tab), and when the
    // time's first byte happens to be '{' an unlabelled payload would be sniffed as JSON.
    let publisher = client
        .declare_publisher(key)
        .encoding(zenoh::bytes::Encoding::APPLICATION_PROTOBUF)
        .await
        .unwrap();
    // Samples put before the coach's subscription is known here would be lost.
    for _ in 0..250 {
        if publisher.matching_status().await.unwrap().matching() {
            break;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let started = tokio::time::Instant::now();
    let mut j = 0;
    while j < samples.len() {
        let order: Vec<usize> = if is_swapped(j) && j + 1 < samples.len() {
            vec![j + 1, j]
        } else {
            vec![j]
        };
        let due = started + Duration::from_secs_f64(samples[order[0]].time.max(0.0) / scale);
        tokio::time::sleep_until(due).await;
        for k in &order {
            publisher
                .put(encode(Format::Protobuf, &samples[*k]))
                .await
                .unwrap();
        }
        j += order.len();
    }
}

struct Lab {
    client: Session,
    _library: dmplab_library::LibraryService,
    _generalizer: dmplab_generalizer::GeneralizerService,
    _coach: dmplab_coach::CoachService,
    _agent: Option<dmplab_agents::AgentService>,
    _sessions: Vec<Session>,
}

impl Lab {
    fn api(&self) -> Client {
        Client::new(self.client.clone())
    }

    async fn coach(&self, key: &str, start: Option<&v1::CoachStart>) -> v1::CoachReply {
        self.api()
            .request::<v1::CoachStart, v1::CoachReply>(key, start)
            .await
            .unwrap()
    }
}

/// Library, generalizer, coach, optionally the humanoid's agent on `backend`, and a client,
/// each on its own session.
async fn lab(name: &str, backend: Option<Box<dyn Backend>>) -> Lab {
    let library = start_library(&tempdir(name), "lib").await;
    let ep = library.endpoint.clone();
    let (generalizer, gen_session) = start_generalizer(&ep, "gen").await;
    let coach_session = open(&[], std::slice::from_ref(&ep)).await;
    let coach = dmplab_coach::serve(
        coach_session.clone(),
        dmplab_coach::CoachConfig {
            instance: "coach".into(),
            limits: Default::default(),
        },
    )
    .await
    .unwrap();
    let agent_session = open(&[], std::slice::from_ref(&ep)).await;
    let agent = match backend {
        Some(b) => Some(
            dmplab_agents::serve_with(
                agent_session.clone(),
                AgentConfig::new(RobotKind::Humanoid, "humanoid"),
                b,
            )
            .await
            .unwrap(),
        ),
        None => None,
    };
    let client = open(&[], std::slice::from_ref(&ep)).await;
    wait_alive(&client, "generalizer", "gen").await;
    wait_alive(&client, "coach", "coach").await;
    if agent.is_some() {
        wait_alive(&client, "agent", "humanoid").await;
    }
    Lab {
        client,
        _library: library.service,
        _generalizer: generalizer,
        _coach: coach,
        _agent: agent,
        _sessions: vec![library.session, gen_session, coach_session, agent_session],
    }
}

fn start_request(task: &str, robot: &str) -> v1::CoachStart {
    v1::CoachStart {
        task: task.into(),
        robot: robot.into(),
        query: vec![0.25],
        teacher_dofs: TEACHER_DOFS.map(String::from).to_vec(),
        joints: JOINTS.map(String::from).to_vec(),
        options: Some(v1::CoachOptions {
            // 20 % below the truth: adaptive oscillators converge from below.
            initial_omega: 2.0 * PI * 0.4,
            ..Default::default()
        }),
        ..Default::default()
    }
}

fn status_of(r: &v1::CoachReply) -> &v1::CoachStatus {
    match &r.result {
        Some(v1::coach_reply::Result::Status(s)) => s,
        other => panic!("expected a status, got {other:?}"),
    }
}

fn error_of(r: &v1::CoachReply) -> &v1::Error {
    match &r.result {
        Some(v1::coach_reply::Result::Error(e)) => e,
        other => panic!("expected an error, got {other:?}"),
    }
}

/// Collects a session's status stream.
async fn statuses(client: &Session, session: &str) -> Arc<Mutex<Vec<v1::CoachStatus>>> {
    let seen = Arc::new(Mutex::new(Vec::new()));
    let sink = seen.clone();
    client
        .declare_subscriber(keys::coach_status(session))
        .callback(move |s| {
            if let Ok(status) = decode::<v1::CoachStatus>(Format::Protobuf, &s.payload().to_bytes())
            {
                sink.lock().unwrap().push(status);
            }
        })
        .background()
        .await
        .unwrap();
    seen
}

/// Omega within 1 % of the truth within 10 s of the start and of the step; the stored
/// demonstration holds exactly the samples of the last five periods (of the final Omega), and
/// the policy generalized at its own query reproduces them to 0.5 deg (eq 18).
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn coaching_tracks_a_frequency_step_and_stores_the_last_five_periods() {
    let lab = lab("coach-learn", None).await;
    let seen = statuses(&lab.client, "learn").await;
    let reply = lab
        .coach(
            &keys::coach_start("learn"),
            Some(&start_request("coach-learn", "")),
        )
        .await;
    assert_eq!(status_of(&reply).state, CoachState::Learning as i32);
    let sent = samples(40.0);
    const SCALE: f64 = 8.0;
    stream(&lab.client, "learn", &sent, SCALE).await;
    tokio::time::sleep(Duration::from_millis(300)).await;

    let status = status_of(&lab.coach(&keys::coach_status("learn"), None).await).clone();
    let swapped = (0..sent.len() - 1).filter(|&j| is_swapped(j)).count() as u64;
    assert_eq!(status.samples, sent.len() as u64 - swapped);
    assert_eq!(
        (status.late, status.dropped, status.faults),
        (swapped, swapped, 0)
    );
    assert_eq!(status.state, CoachState::Usable as i32);

    // Omega from the status stream, against the truth at each status's teacher time.
    let omegas: Vec<(f64, f64)> = seen
        .lock()
        .unwrap()
        .iter()
        .map(|s| (s.time, s.omega))
        .collect();
    assert!(omegas.len() > 30, "{} statuses", omegas.len());
    let last_outside = |from: f64, to: f64| {
        omegas
            .iter()
            .filter(|(t, w)| *t >= from && *t < to && (w / true_omega(*t) - 1.0).abs() > 0.01)
            .map(|(t, _)| *t)
            .fold(from, f64::max)
    };
    let (settle, resettle) = (last_outside(0.0, STEP_AT), last_outside(STEP_AT, 40.0));
    eprintln!(
        "Omega within 1 %: from {settle:.1} s after the start, from {:.1} s after the step; final {:.5} rad/s (truth {:.5}), residual {:.4}",
        resettle - STEP_AT,
        status.omega,
        true_omega(39.0),
        status.residual
    );
    assert!(settle < 10.0, "Omega outside 1 % until {settle} s");
    assert!(
        resettle < STEP_AT + 10.0,
        "Omega outside 1 % until {resettle} s"
    );
    assert!(
        omegas.iter().any(|(t, _)| *t > 38.0),
        "the stream reached the end"
    );

    // Stop: one demonstration, one version bump.
    let before = lab.api().tasks().await.unwrap().tasks.len();
    let reply = lab.coach(&keys::coach_stop("learn"), None).await;
    let final_status = status_of(&reply).clone();
    assert_eq!(final_status.state, CoachState::Stored as i32);
    let ack = reply.stored.clone().expect("a store ack");
    assert_eq!(
        (ack.version, ack.ids.as_slice()),
        (1, &["coach-learn".to_string()][..])
    );
    assert_eq!(lab.api().tasks().await.unwrap().tasks.len(), before + 1);
    let snapshot = lab.api().snapshot("coach-learn").await.unwrap();
    assert_eq!(snapshot.version, 1);
    let [demo] = snapshot.demonstrations.as_slice() else {
        panic!("{} demonstrations", snapshot.demonstrations.len())
    };
    assert_eq!(demo.query, [0.25]);
    assert_eq!(demo.dof_names, JOINTS);
    let omega = demo.frequency;
    assert!((omega / true_omega(39.0) - 1.0).abs() < 0.01);

    // Exactly the absorbed samples later than t_last - 5 T.
    let absorbed: Vec<&v1::TeacherSample> = sent
        .iter()
        .enumerate()
        .filter(|(j, _)| !(is_swapped(*j) && j + 1 < sent.len()))
        .map(|(_, s)| s)
        .collect();
    let t_last = absorbed.last().unwrap().time;
    let window: Vec<&&v1::TeacherSample> = absorbed
        .iter()
        .filter(|s| s.time > t_last - 5.0 * 2.0 * PI / omega)
        .collect();
    assert_eq!(demo.times.len(), window.len());
    let t0 = window[0].time;
    for (k, s) in window.iter().enumerate() {
        assert!((demo.times[k] - (s.time - t0)).abs() < 1e-9);
        assert_eq!(demo.positions[k * 3..k * 3 + 3], s.positions[..]);
    }
    let span = demo.times.last().unwrap();
    let period = 2.0 * PI / omega;
    eprintln!(
        "stored {} samples over {span:.3} s = {:.4} periods of {period:.4} s",
        demo.times.len(),
        span / period
    );
    assert!(*span <= 5.0 * period && *span > 5.0 * period - 0.02);

    // Generalized at its own query, started at the demonstration's first sample and phase.
    let policy = lab
        .api()
        .generalize(&common::request("coach-learn", &[0.25], "own"))
        .await
        .unwrap();
    let Policy::Periodic(p) = convert::policy_from_wire(&policy).unwrap() else {
        panic!("a periodic policy")
    };
    let p = PeriodicDmp::new(
        *p.gains(),
        p.basis().clone(),
        p.weights().clone(),
        p.goal().to_vec(),
        p.omega(),
        demo.phase_offset,
    )
    .unwrap();
    let y = |k: usize| &demo.positions[k * 3..k * 3 + 3];
    let h = demo.times[1] - demo.times[0];
    let start = StartState {
        position: y(0).to_vec(),
        velocity: (0..3).map(|d| (y(1)[d] - y(0)[d]) / h).collect(),
    };
    let dt = 1e-3;
    let steps = (span / dt).ceil() as usize + 1;
    let out = rollout(p, Integrator::Abm4, dt, steps, &start).unwrap();
    let mut sum = 0.0;
    for (k, &t) in demo.times.iter().enumerate() {
        let i = ((t / dt).floor() as usize).min(steps - 1);
        let a = (t - i as f64 * dt) / dt;
        let err: f64 = (0..3)
            .map(|d| {
                let r = out.position(i)[d] * (1.0 - a) + out.position(i + 1)[d] * a;
                (r - y(k)[d]).powi(2)
            })
            .sum::<f64>()
            .sqrt();
        sum += err;
    }
    let average = (sum / demo.times.len() as f64).to_degrees();
    eprintln!("generalized at its own query: average error (eq 18) {average:.4} deg");
    assert!(average <= 0.5, "{average} deg");
}

/// Bad teacher input (undecodable bytes, a NaN, a wrong DOF count, time going backwards, a gap
/// of more than 1 s) gives typed faults on the status stream; the session goes on; a stop
/// before five periods are recorded is refused and stores nothing; abort stores nothing.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn bad_teacher_input_gives_typed_faults_and_nothing_is_stored_without_stop() {
    let lab = lab("coach-bad", None).await;
    let seen = statuses(&lab.client, "bad").await;
    let start = start_request("coach-bad", "");
    lab.coach(&keys::coach_start("bad"), Some(&start)).await;
    // A second start of the same session, and requests for unknown sessions, are errors.
    let again = lab.coach(&keys::coach_start("bad"), Some(&start)).await;
    assert_eq!(error_of(&again).field, "session");
    let unknown = lab.coach(&keys::coach_stop("nobody"), None).await;
    assert_eq!(error_of(&unknown).code, ErrorCode::InvalidArgument as i32);
    let mut bad_start = start_request("coach-bad", "");
    bad_start.query = vec![f64::NAN];
    let refused = lab
        .coach(&keys::coach_start("bad2"), Some(&bad_start))
        .await;
    assert_eq!(error_of(&refused).field, "query");

    let key = keys::coach_teacher("bad");
    let ok = samples(3.0);
    let put = |s: &v1::TeacherSample| encode(Format::Protobuf, s);
    let protobuf = zenoh::bytes::Encoding::APPLICATION_PROTOBUF;
    for s in &ok[..200] {
        lab.client
            .put(&key, put(s))
            .encoding(protobuf.clone())
            .await
            .unwrap();
    }
    let mut nan = ok[200].clone();
    nan.positions[1] = f64::NAN;
    let mut short = ok[200].clone();
    short.positions.pop();
    let mut backwards = ok[200].clone();
    backwards.time = 0.5;
    let mut after_gap = ok[200].clone();
    after_gap.time += 1.5;
    lab.client.put(&key, vec![0x0a, 0xff, 0x01]).await.unwrap();
    for s in [&nan, &short, &backwards, &after_gap] {
        lab.client
            .put(&key, put(s))
            .encoding(protobuf.clone())
            .await
            .unwrap();
    }
    tokio::time::sleep(Duration::from_millis(400)).await;
    let faults: Vec<v1::TeacherFault> = seen
        .lock()
        .unwrap()
        .iter()
        .flat_map(|s| s.recent_faults.clone())
        .collect();
    let kinds: Vec<i32> = faults.iter().map(|f| f.kind).collect();
    assert_eq!(
        kinds,
        [
            TeacherFaultKind::Malformed,
            TeacherFaultKind::NonFinite,
            TeacherFaultKind::DofCount,
            TeacherFaultKind::TimeBackwards,
            TeacherFaultKind::Gap,
        ]
        .map(|k| k as i32)
    );
    for f in &faults {
        let e = f.error.as_ref().expect("each fault carries a typed error");
        assert!(!e.message.is_empty());
    }
    assert_eq!(faults[1].error.as_ref().unwrap().field, "positions");
    assert_eq!(faults[3].error.as_ref().unwrap().field, "time");
    let status = status_of(&lab.coach(&keys::coach_status("bad"), None).await).clone();
    // 200 good samples and the one after the gap were absorbed; the three refused numbered
    // samples were dropped (the undecodable one has no number, and none is missing).
    assert_eq!((status.samples, status.faults, status.dropped), (201, 5, 3));

    // Stop with too little recorded since the gap: refused, the session goes on.
    let refused = lab.coach(&keys::coach_stop("bad"), None).await;
    assert!(error_of(&refused).message.contains("keep demonstrating"));
    assert!(
        lab.api()
            .tasks()
            .await
            .unwrap()
            .tasks
            .iter()
            .all(|t| t.task != "coach-bad")
    );
    let aborted = lab.coach(&keys::coach_abort("bad"), None).await;
    assert_eq!(status_of(&aborted).state, CoachState::Aborted as i32);
    assert!(aborted.stored.is_none());
    assert!(
        lab.api()
            .tasks()
            .await
            .unwrap()
            .tasks
            .iter()
            .all(|t| t.task != "coach-bad")
    );
    // The session is gone.
    let gone = lab.coach(&keys::coach_status("bad"), None).await;
    assert_eq!(error_of(&gone).field, "session");
}

/// Every command with the instant it was given.
type Commands = Arc<Mutex<Vec<(Instant, Vec<f64>)>>>;

/// A simulated robot that records every command (the servo commands once per tick).
struct Recording {
    robot: SimRobot,
    commands: Commands,
}

impl Backend for Recording {
    fn dof(&self) -> usize {
        self.robot.dof()
    }
    fn limits(&self) -> &[JointLimit] {
        self.robot.limits()
    }
    fn servo_period(&self) -> Duration {
        self.robot.servo_period()
    }
    fn read(&mut self, state: &mut JointState) -> Result<(), StateError> {
        self.robot.read(state)
    }
    fn command(&mut self, position: &[f64], velocity: &[f64]) -> Result<(), LimitViolation> {
        self.commands
            .lock()
            .unwrap()
            .push((Instant::now(), position.to_vec()));
        self.robot.command(position, velocity)
    }
}

/// The humanoid executes the coaching stream while it changes: it holds still until the
/// estimate is usable, no commanded step per servo tick exceeds the joint's velocity limit
/// times the period (approach, every swap and the frequency step included), and in steady
/// state its joints follow the teacher's movement, phase-aligned, with an RMS error of at most
/// 2 % of each DOF's amplitude. Stop ends the execution (COMPLETED).
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn the_robot_executes_the_coaching_stream_without_jumps() {
    let kin = RobotKind::Humanoid.kinematics();
    let commands = Arc::new(Mutex::new(Vec::new()));
    let backend = Recording {
        robot: SimRobot::new(
            kin.limits().to_vec(),
            RobotKind::Humanoid.servo_period(),
            kin.home(),
        ),
        commands: commands.clone(),
    };
    let lab = lab("coach-robot", Some(Box::new(backend))).await;
    let reports = ReportCollector::start(&lab.client).await.unwrap();
    // The coaching stream as the robot sees it: (arrival, Omega).
    let updates = Arc::new(Mutex::new(Vec::<(Instant, f64)>::new()));
    let sink = updates.clone();
    lab.client
        .declare_subscriber(keys::robot_coaching("humanoid"))
        .callback(move |s| {
            if let Ok(u) = decode::<v1::CoachUpdate>(Format::Protobuf, &s.payload().to_bytes())
                && let Some(p) = u.policy
            {
                sink.lock().unwrap().push((Instant::now(), p.omega));
            }
        })
        .background()
        .await
        .unwrap();
    let seen = statuses(&lab.client, "drive").await;
    lab.coach(
        &keys::coach_start("drive"),
        Some(&start_request("coach-robot", "humanoid")),
    )
    .await;
    const SCALE: f64 = 4.0;
    let streamed = Instant::now();
    stream(&lab.client, "drive", &samples(48.0), SCALE).await;
    let usable_at = seen
        .lock()
        .unwrap()
        .iter()
        .find(|s| s.state == CoachState::Usable as i32)
        .map(|s| s.time)
        .expect("the estimate became usable");
    let delays: Vec<f64> = seen
        .lock()
        .unwrap()
        .iter()
        .map(|s| s.delay_ms_mean)
        .filter(|d| *d > 0.0)
        .collect();
    let reply = lab.coach(&keys::coach_stop("drive"), None).await;
    assert_eq!(status_of(&reply).state, CoachState::Stored as i32);
    let report = reports
        .wait("drive", Duration::from_secs(10))
        .await
        .expect("a report for the coaching execution");
    assert_eq!(
        report.status,
        ExecutionStatus::Completed as i32,
        "{}",
        report.message
    );

    let commands = commands.lock().unwrap().clone();
    let updates = updates.lock().unwrap().clone();
    let first_update = updates.first().expect("policies were published").0;
    eprintln!(
        "usable at teacher time {usable_at:.1} s; first policy {:.2} s after the stream started; {} updates, {} servo ticks commanded; publish delay mean {:.2} ms",
        (first_update - streamed).as_secs_f64(),
        updates.len(),
        commands.len(),
        delays.iter().sum::<f64>() / delays.len().max(1) as f64
    );
    assert!(updates.len() > 100, "{} updates", updates.len());
    // Held still until usable: no command before the first policy was published (the test's
    // subscriber and the agent receive it within milliseconds of each other).
    let dt = RobotKind::Humanoid.servo_period().as_secs_f64();
    let first_command = commands.first().expect("the robot moved").0;
    assert!(
        first_command + Duration::from_millis(50) >= first_update,
        "the robot moved {:?} before the first policy",
        first_update - first_command
    );
    let commands: Vec<Vec<f64>> = commands.into_iter().map(|(_, c)| c).collect();

    // No jump: every joint's step per tick within its velocity limit times the period.
    let limits = kin.limits();
    let mut worst = 0.0f64;
    for w in commands.windows(2) {
        for (j, l) in limits.iter().enumerate() {
            worst = worst.max((w[1][j] - w[0][j]).abs() / (l.max_velocity * dt));
        }
    }
    eprintln!(
        "largest commanded step per tick: {:.3} of velocity limit x period",
        worst
    );
    assert!(worst <= 1.0 + 1e-9, "a step of {worst} x the limit");

    // Steady state: the last two periods of the execution (teacher at 0.6 Hz, Omega settled)
    // against the teacher's shape at the robot's Omega, best phase shift.
    let omega = updates.last().unwrap().1;
    assert!((omega / true_omega(40.0) - 1.0).abs() < 0.01);
    let n = (2.0 * 2.0 * PI / omega / dt) as usize;
    assert!(commands.len() > n + 100);
    let tail = &commands[commands.len() - n..];
    let joints: Vec<usize> = JOINTS
        .iter()
        .map(|j| kin.joint_names().iter().position(|n| n == j).unwrap())
        .collect();
    let rms = |shift: f64| -> [f64; 3] {
        let mut sq = [0.0; 3];
        for (k, c) in tail.iter().enumerate() {
            let y = shape(omega * k as f64 * dt + shift);
            for d in 0..3 {
                sq[d] += (c[joints[d]] - y[d]).powi(2);
            }
        }
        sq.map(|s| (s / n as f64).sqrt())
    };
    let total = |r: [f64; 3]| r.iter().sum::<f64>();
    let mut best = (0.0, f64::INFINITY);
    for i in 0..3600 {
        let shift = i as f64 * PI / 1800.0;
        let r = total(rms(shift));
        if r < best.1 {
            best = (shift, r);
        }
    }
    let amp = amplitudes();
    let rel: Vec<f64> = rms(best.0).iter().zip(amp).map(|(r, a)| r / a).collect();
    eprintln!("steady state: RMS error per DOF relative to its amplitude {rel:.4?}");
    for r in rel {
        assert!(r <= 0.02, "RMS {:.2} % of the amplitude", 100.0 * r);
    }
}

/// Pacing helper sanity: the stream of the robot test sends 48 s of teacher time at 4x.
#[test]
fn the_simulated_teacher_is_jittered_increasing_and_two_harmonic() {
    let s = samples(48.0);
    assert_eq!(s.len(), 4800);
    assert!(s.windows(2).all(|w| w[1].time > w[0].time));
    assert!(
        s.iter()
            .enumerate()
            .all(|(j, x)| (x.time - j as f64 * 0.01).abs() <= 0.002)
    );
    assert!(
        s.iter()
            .any(|x| (x.time * 100.0 - (x.time * 100.0).round()).abs() > 0.1)
    );
    let a = amplitudes();
    assert!(a.iter().all(|&a| a > 0.05));
}

/// Discrete coaching (Section III-E): with a record request, a discrete execution's commands,
/// including the goal change a target update causes mid-movement, are stored as a
/// demonstration at the requested query: exactly the positions the servo commanded on every
/// DMP tick, ending at the moved goal.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_discrete_execution_stores_what_the_agent_commanded() {
    let kin = RobotKind::Humanoid.kinematics();
    let commands = Arc::new(Mutex::new(Vec::new()));
    let backend = Recording {
        robot: SimRobot::new(
            kin.limits().to_vec(),
            RobotKind::Humanoid.servo_period(),
            kin.home(),
        ),
        commands: commands.clone(),
    };
    let lab = lab("coach-record", Some(Box::new(backend))).await;
    let reports = ReportCollector::start(&lab.client).await.unwrap();
    let seed = dmplab_client::seed::humanoid_reach().unwrap();
    lab.api().store(&seed.batch()).await.unwrap();
    let queries: Vec<&[f64]> = seed.examples.iter().map(|e| e.query.as_slice()).collect();
    let between = dmplab_client::tour::robots::in_between(&queries, 2);
    let (qa, qb) = (&between[0], &between[1]);
    let record = v1::RecordRequest {
        request_id: "rec1".into(),
        task: "humanoid-reach-taught".into(),
        query: qb.clone(),
        ..Default::default()
    };
    lab.client
        .put(
            keys::robot_record("humanoid"),
            encode(Format::Protobuf, &record),
        )
        .await
        .unwrap();
    tokio::time::sleep(Duration::from_millis(200)).await;
    let policy = lab
        .api()
        .execute("humanoid", &common::request("humanoid-reach", qa, "rec1"))
        .await
        .unwrap();
    tokio::time::sleep(Duration::from_millis(600)).await;
    let target = v1::TargetUpdate {
        robot: "humanoid".into(),
        query: qb.clone(),
        ..Default::default()
    };
    lab.client
        .put(
            keys::robot_target("humanoid"),
            encode(Format::Protobuf, &target),
        )
        .await
        .unwrap();
    let report = reports
        .wait("rec1", Duration::from_secs(30))
        .await
        .expect("a report");
    assert_eq!(
        report.status,
        ExecutionStatus::Completed as i32,
        "{}",
        report.message
    );
    let ack = report
        .recorded
        .clone()
        .unwrap_or_else(|| panic!("{:?}", report.record_error));
    assert_eq!(
        (ack.task.as_str(), ack.version),
        ("humanoid-reach-taught", 1)
    );
    let snapshot = lab.api().snapshot("humanoid-reach-taught").await.unwrap();
    let [demo] = snapshot.demonstrations.as_slice() else {
        panic!("{} demonstrations", snapshot.demonstrations.len())
    };
    assert_eq!(demo.query, *qb);
    let names: Vec<String> = kin.joint_names().iter().map(|n| n.to_string()).collect();
    assert_eq!(demo.dof_names, names);
    let n = demo.times.len();
    let dofs = names.len();
    assert_eq!(demo.velocities.len(), n * dofs);
    // The last n commands of the execution are its DMP ticks, bit for bit.
    let commands = commands.lock().unwrap().clone();
    assert!(commands.len() >= n);
    for (k, (_, c)) in commands[commands.len() - n..].iter().enumerate() {
        assert_eq!(
            &demo.positions[k * dofs..(k + 1) * dofs],
            &c[..],
            "tick {k}"
        );
    }
    // It ends at the goal the target update moved it to, not at the policy's.
    let goal_b = lab
        .api()
        .generalize(&common::request("humanoid-reach", qb, "goal-b"))
        .await
        .unwrap()
        .goal;
    let end = &demo.positions[(n - 1) * dofs..];
    let dist = |g: &[f64]| {
        g.iter()
            .zip(end)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    eprintln!(
        "recorded {n} ticks; final commanded posture {:.4} rad from the moved goal, {:.4} rad from the policy's",
        dist(&goal_b),
        dist(&policy.goal)
    );
    assert!(dist(&goal_b) < 0.1 * dist(&policy.goal));
}
