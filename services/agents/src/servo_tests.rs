use super::*;
use crate::backend::SimRobot;
use crate::plan::ValidationBounds;
use crate::plan::tests::{check_cancellable, reach};
use crate::robot::RobotKind;
use dmplab_robots::models::HOAP_START;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

/// When the report of an execution arrives, the agent's snapshot already says the robot is
/// idle at the report's final joints: a client that sends its next policy on the report (the
/// tour's next throw) has it validated as a fresh start with an approach, never as a
/// preemption of the finished execution from a state of its last ticks (which rejected
/// policies on a loaded machine). The test holds the snapshot's lock over the end of each
/// execution, as a validation reading it would, so the servo's per-tick `try_lock` update
/// cannot land: a report that arrives meanwhile was sent before the snapshot said idle and
/// fails the test; a servo that updates the snapshot first sends it only once the lock is
/// free. Reaches back and forth on HOAP's servo with an ideal simulated robot.
#[test]
fn the_snapshot_is_idle_at_the_final_state_before_the_report_is_sent() {
    let kind = RobotKind::Hoap;
    let kinematics = kind.kinematics();
    let backend = SimRobot::new(
        kinematics.limits().to_vec(),
        kind.servo_period(),
        HOAP_START.to_vec(),
    );
    let snapshot = Arc::new(Mutex::new(Snapshot {
        state: JointState::at_rest(HOAP_START.to_vec()),
        busy: false,
        weights_query: None,
    }));
    let (commands, command_rx) = std::sync::mpsc::channel();
    let (feedback, _feedback_rx) = tokio::sync::mpsc::channel(4096);
    let (reports, mut report_rx) = tokio::sync::mpsc::unbounded_channel();
    let servo = Servo {
        robot: "hoap".into(),
        backend: Box::new(backend),
        kinematics,
        feedback_hz: 10.0,
        commands: command_rx,
        feedback,
        reports,
        snapshot: snapshot.clone(),
    };
    let thread = std::thread::spawn(move || servo.run());
    let follow = kind.settings().follow_seconds;
    let goals = [[0.3, -0.2, 0.05, -0.6], [0.25, -0.1, -0.05, -0.45]];
    for k in 0..2 {
        let state = snapshot.lock().unwrap().state.clone();
        let policy = reach(goals[k % 2], 0.3);
        let plan = check_cancellable(
            &policy,
            &state,
            false,
            ValidationBounds::default(),
            &AtomicBool::new(false),
        )
        .unwrap_or_else(|r| panic!("reach {k}: {}", r.error.message));
        commands.send(Command::Execute(Box::new(plan))).unwrap();
        std::thread::sleep(Duration::from_millis(50));
        let held = snapshot.lock().unwrap();
        assert!(held.busy, "reach {k}: running");
        // Past the execution's end (0.3 s + the follow time) with a margin.
        let until = Instant::now() + Duration::from_secs_f64(0.3 + follow + 0.5);
        let mut early = None;
        while Instant::now() < until && early.is_none() {
            match report_rx.try_recv() {
                Ok(Event::Report(r, _)) => early = Some(r),
                Ok(_) => {}
                Err(_) => std::thread::sleep(Duration::from_millis(1)),
            }
        }
        if let Some(r) = early {
            panic!(
                "reach {k}: the report ({}) left while the snapshot said busy = {} at {:?}",
                r.message, held.busy, held.state.position
            );
        }
        drop(held);
        let report = loop {
            match report_rx.blocking_recv().expect("the servo runs") {
                Event::Report(r, _) => break r,
                _ => continue,
            }
        };
        assert_eq!(
            report.status,
            ExecutionStatus::Completed as i32,
            "reach {k}: {}",
            report.message
        );
        let s = snapshot.lock().unwrap();
        assert!(!s.busy, "reach {k}: idle after the report");
        assert_eq!(
            s.state.position, report.final_joints,
            "reach {k}: the snapshot is not at the report's final joints"
        );
    }
    commands.send(Command::Shutdown).unwrap();
    thread.join().unwrap();
}
