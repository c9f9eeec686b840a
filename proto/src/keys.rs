//! The key space (docs/keyspace.md). Keys are part of the public API: build them here only.
//!
//! Task, robot, demonstration and request identifiers become single key chunks, so they must be
//! non-empty and use only `[A-Za-z0-9_.-]` (no `/`, wildcards or Zenoh's reserved characters).

pub const ROOT: &str = "dmplab";

/// An identifier that cannot be a key chunk.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{what} {value:?} is not a valid identifier: use 1-128 characters from [A-Za-z0-9_.-]")]
pub struct InvalidId {
    pub what: &'static str,
    pub value: String,
}

/// Checks an identifier used as a key chunk.
pub fn check_id(what: &'static str, value: &str) -> Result<(), InvalidId> {
    let ok = !value.is_empty()
        && value.len() <= 128
        && value
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'_' | b'.' | b'-'));
    if ok {
        Ok(())
    } else {
        Err(InvalidId {
            what,
            value: value.to_string(),
        })
    }
}

pub fn library_tasks() -> String {
    format!("{ROOT}/library/tasks")
}

pub fn library_demo(task: &str, id: &str) -> String {
    format!("{ROOT}/library/{task}/demos/{id}")
}

/// Subscription to every demonstration put, all tasks.
pub fn library_demos_all() -> String {
    format!("{ROOT}/library/*/demos/*")
}

pub fn library_rejected(task: &str, id: &str) -> String {
    format!("{ROOT}/library/{task}/rejected/{id}")
}

pub fn library_store(task: &str) -> String {
    format!("{ROOT}/library/{task}/store")
}

pub fn library_delete(task: &str) -> String {
    format!("{ROOT}/library/{task}/delete")
}

pub fn library_config(task: &str) -> String {
    format!("{ROOT}/library/{task}/config")
}

pub fn library_examples(task: &str) -> String {
    format!("{ROOT}/library/{task}/examples")
}

pub fn library_changed(task: &str) -> String {
    format!("{ROOT}/library/{task}/changed")
}

/// The request keys the library serves, one queryable each: `*` stands for the task.
pub fn library_requests_all() -> [String; 4] {
    [
        library_store("*"),
        library_delete("*"),
        library_config("*"),
        library_examples("*"),
    ]
}

pub fn generalizer_query(task: &str) -> String {
    format!("{ROOT}/generalizer/{task}/query")
}

/// A request that commands `robot`: generalized like a query of `task`, and the policy then
/// published on [`robot_trajectory`]. The robot is part of the key so that a router's access
/// control, which sees keys and not payloads, can decide who may command which robot.
pub fn robot_execute(robot: &str, task: &str) -> String {
    format!("{ROOT}/robots/{robot}/execute/{task}")
}

/// Where a generalize request was sent: a plain query of a task, or a command to a robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RequestKey<'a> {
    pub task: &'a str,
    /// The robot of an execute key; `None` for a plain query.
    pub robot: Option<&'a str>,
}

/// Reads a [`generalizer_query`] or [`robot_execute`] key; `None` for any other key. The chunks
/// are returned as they are: check them with [`check_id`].
pub fn request_key(key: &str) -> Option<RequestKey<'_>> {
    let chunks: Vec<&str> = key.split('/').collect();
    match chunks.as_slice() {
        [ROOT, "generalizer", task, "query"] => Some(RequestKey { task, robot: None }),
        [ROOT, "robots", robot, "execute", task] => Some(RequestKey {
            task,
            robot: Some(robot),
        }),
        _ => None,
    }
}

/// Get (empty payload): `ModelInfoReply`, how the generalizer built the task's model.
pub fn generalizer_model(task: &str) -> String {
    format!("{ROOT}/generalizer/{task}/model")
}

pub fn policy(task: &str, request_id: &str) -> String {
    format!("{ROOT}/policies/{task}/{request_id}")
}

pub fn robot_trajectory(robot: &str) -> String {
    format!("{ROOT}/robots/{robot}/trajectory")
}

pub fn robot_feedback(robot: &str) -> String {
    format!("{ROOT}/robots/{robot}/feedback")
}

pub fn robot_report(robot: &str) -> String {
    format!("{ROOT}/robots/{robot}/report")
}

pub fn robot_target(robot: &str) -> String {
    format!("{ROOT}/robots/{robot}/target")
}

/// Sub: `CoachUpdate`, the periodic policy a coaching session is learning, for `robot` to
/// execute while it changes.
pub fn robot_coaching(robot: &str) -> String {
    format!("{ROOT}/robots/{robot}/coaching")
}

/// Put: `RecordRequest`, store what `robot` commands during one execution (Section III-E).
pub fn robot_record(robot: &str) -> String {
    format!("{ROOT}/robots/{robot}/record")
}

/// The verbs of a coaching session's keys `dmplab/coach/<session>/<verb>`.
pub const COACH_VERBS: [&str; 5] = ["start", "stop", "abort", "status", "teacher"];

/// Get with `CoachStart`: starts coaching session `session`.
pub fn coach_start(session: &str) -> String {
    format!("{ROOT}/coach/{session}/start")
}

/// Get (empty): stops `session` and stores its last periods.
pub fn coach_stop(session: &str) -> String {
    format!("{ROOT}/coach/{session}/stop")
}

/// Get (empty): ends `session` without storing.
pub fn coach_abort(session: &str) -> String {
    format!("{ROOT}/coach/{session}/abort")
}

/// Sub: `CoachStatus` stream of `session`; get (empty): its latest status.
pub fn coach_status(session: &str) -> String {
    format!("{ROOT}/coach/{session}/status")
}

/// Put: `TeacherSample`s of `session`.
pub fn coach_teacher(session: &str) -> String {
    format!("{ROOT}/coach/{session}/teacher")
}

/// Reads a `dmplab/coach/<session>/<verb>` key: (session, verb), unchecked.
pub fn coach_key(key: &str) -> Option<(&str, &str)> {
    match key.split('/').collect::<Vec<_>>().as_slice() {
        [ROOT, "coach", session, verb] => Some((session, verb)),
        _ => None,
    }
}

pub fn alive(service: &str, instance: &str) -> String {
    format!("{ROOT}/alive/{service}/{instance}")
}

/// The chunk at `index` of a key (`dmplab/library/<task>/...`: the task is chunk 2).
pub fn chunk(key: &str, index: usize) -> Option<&str> {
    key.split('/').nth(index)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids() {
        assert!(check_id("task", "reaching_2d-v1.0").is_ok());
        for bad in ["", "a/b", "a*", "a b", "$x", "a?b", "a#b", &"x".repeat(129)] {
            assert!(check_id("task", bad).is_err(), "{bad:?}");
        }
    }

    #[test]
    fn chunks() {
        let k = library_demo("reaching", "d7");
        assert_eq!(k, "dmplab/library/reaching/demos/d7");
        assert_eq!(chunk(&k, 2), Some("reaching"));
        assert_eq!(chunk(&k, 4), Some("d7"));
        assert_eq!(chunk(&generalizer_query("t"), 2), Some("t"));
    }

    #[test]
    fn coach_keys_name_the_session_and_the_verb() {
        assert_eq!(coach_teacher("s1"), "dmplab/coach/s1/teacher");
        for (key, verb) in [
            (coach_start("s1"), "start"),
            (coach_stop("s1"), "stop"),
            (coach_abort("s1"), "abort"),
            (coach_status("s1"), "status"),
            (coach_teacher("s1"), "teacher"),
        ] {
            assert_eq!(coach_key(&key), Some(("s1", verb)));
            assert!(COACH_VERBS.contains(&verb));
        }
        assert_eq!(coach_key("dmplab/coach/s1"), None);
        assert_eq!(
            robot_coaching("humanoid"),
            "dmplab/robots/humanoid/coaching"
        );
    }

    #[test]
    fn request_keys_name_the_task_and_for_a_command_the_robot() {
        assert_eq!(
            robot_execute("hoap", "reach"),
            "dmplab/robots/hoap/execute/reach"
        );
        assert_eq!(
            request_key(&robot_execute("hoap", "reach")),
            Some(RequestKey {
                task: "reach",
                robot: Some("hoap")
            })
        );
        assert_eq!(
            request_key(&generalizer_query("reach")),
            Some(RequestKey {
                task: "reach",
                robot: None
            })
        );
        for other in [
            robot_trajectory("hoap"),
            policy("reach", "r1"),
            "dmplab/robots/hoap/execute/reach/more".to_string(),
            "other/generalizer/reach/query".to_string(),
        ] {
            assert_eq!(request_key(&other), None, "{other}");
        }
    }
}
