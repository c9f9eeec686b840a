//! Demonstrations from rosbag2 recordings (`dmplab import BAG`): the joint trajectories a lab
//! records by kinesthetic teaching, read with `dmplab-ros2`'s bag reader (MCAP; SQLite3 `.db3`
//! when that crate's `db3` feature is on).
//!
//! From `sensor_msgs/msg/JointState` on one topic: the named joints (the task's DOF names, or
//! the joints of the first message in its order), sampled at each message's header stamp (the
//! recorder's log time when the stamps are unset), relative to the first sample. One
//! demonstration per bag, or one per `start..=end` window (seconds from the first message on the
//! topic). The query is given, or the position of the last `geometry_msgs/msg/PointStamped` or
//! `PoseStamped` on a query topic within the window. Velocities come from the bag when every
//! sample has them; otherwise they are left out and derived by the library, as for CSV files.
//! Where the stamps jitter (an interval more than 1 % off the median), positions and
//! velocities are resampled linearly onto a uniform grid at the median interval.
//!
//! All or nothing, like the CSV import: the first problem is a [`BagImportError`] naming the
//! bag, the topic and the message, and no demonstration is returned.

use dmplab_proto::v1::{self, MovementKind};
use dmplab_ros2::bag::{Bag, BagMessage, BagRecord};
use dmplab_ros2::error::BagError;
use std::path::Path;

/// What to read from a bag.
#[derive(Debug, Clone, PartialEq)]
pub struct BagOptions {
    /// The JointState topic (default `/joint_states`).
    pub topic: String,
    /// The joints, in DOF order; empty: every joint of the first message, in its order.
    pub joints: Vec<String>,
    /// The DOF names the demonstrations get, one per joint (e.g. the robot's `pa10_s2` stored
    /// as the model's `S2`, the name the agents map policies by); empty: the joint names.
    pub dof_names: Vec<String>,
    /// `(start, end)` windows in seconds from the first message on the topic; empty: the bag.
    pub windows: Vec<(f64, f64)>,
    /// The query of every demonstration...
    pub query: Vec<f64>,
    /// ...or the topic whose last PointStamped/PoseStamped in the window is the query.
    pub query_topic: Option<String>,
}

impl Default for BagOptions {
    fn default() -> Self {
        Self {
            topic: "/joint_states".into(),
            joints: Vec::new(),
            dof_names: Vec::new(),
            windows: Vec::new(),
            query: Vec::new(),
            query_topic: None,
        }
    }
}

/// Why a bag gave no demonstrations. Each names the bag, and the topic and message where one
/// is at fault (the message by its index on the topic, from 0, and its log time).
#[derive(Debug, thiserror::Error)]
pub enum BagImportError {
    #[error("{bag}: {source}")]
    Read {
        bag: String,
        #[source]
        source: BagError,
    },
    #[error("{bag}: no topic {topic} (topics: {})", topics.join(", "))]
    MissingTopic {
        bag: String,
        topic: String,
        topics: Vec<String>,
    },
    #[error("{bag}: topic {topic} carries {found}, expected {expected}")]
    WrongType {
        bag: String,
        topic: String,
        found: String,
        expected: String,
    },
    #[error("{bag}: topic {topic}, message {index} (log time {log_time_ns} ns): {reason}")]
    BadMessage {
        bag: String,
        topic: String,
        index: usize,
        log_time_ns: u64,
        reason: String,
    },
    #[error("{bag}: topic {topic}, message {index} (log time {log_time_ns} ns): lacks joints {}", missing.join(", "))]
    MissingJoints {
        bag: String,
        topic: String,
        index: usize,
        log_time_ns: u64,
        missing: Vec<String>,
    },
    #[error(
        "{bag}: topic {topic}, message {index} (log time {log_time_ns} ns): stamp {stamp_ns} ns is not after the previous one, {previous_ns} ns"
    )]
    StampsBackwards {
        bag: String,
        topic: String,
        index: usize,
        log_time_ns: u64,
        stamp_ns: i64,
        previous_ns: i64,
    },
    #[error(
        "{bag}: topic {topic}, message {index} (log time {log_time_ns} ns): joint {joint} {what} is {value}"
    )]
    NotFinite {
        bag: String,
        topic: String,
        index: usize,
        log_time_ns: u64,
        joint: String,
        what: &'static str,
        value: f64,
    },
    #[error("{bag}: window {start}..{end} s of {topic} has {samples} samples (at least 2 needed)")]
    Window {
        bag: String,
        topic: String,
        start: f64,
        end: f64,
        samples: usize,
    },
    #[error("{bag}: {reason}")]
    Query { bag: String, reason: String },
    #[error("{bag}: {reason}")]
    Options { bag: String, reason: String },
}

/// Whether `path` looks like a rosbag2 bag: a directory, an `.mcap` or a `.db3` file.
pub fn is_bag(path: &Path) -> bool {
    path.is_dir()
        || matches!(
            path.extension().and_then(|e| e.to_str()),
            Some("mcap" | "db3")
        )
}

const JOINT_STATE: &str = "sensor_msgs/msg/JointState";

/// One sample: its time (ns: the stamp, or the log time), the selected joints' positions and
/// velocities.
struct Sample {
    stamp_ns: i64,
    position: Vec<f64>,
    velocity: Option<Vec<f64>>,
}

/// Reads the demonstrations of one bag.
pub fn read_bag(
    path: &Path,
    options: &BagOptions,
) -> Result<Vec<v1::Demonstration>, BagImportError> {
    let bag_name = path.display().to_string();
    let bag = || bag_name.clone();
    if options.query.is_empty() == options.query_topic.is_none() {
        return Err(BagImportError::Options {
            bag: bag(),
            reason: "give the query (--query) or the topic it is on (--query-topic), not both"
                .into(),
        });
    }
    if !options.dof_names.is_empty() && options.dof_names.len() != options.joints.len() {
        return Err(BagImportError::Options {
            bag: bag(),
            reason: format!(
                "{} DOF names for {} joints",
                options.dof_names.len(),
                options.joints.len()
            ),
        });
    }
    for &(start, end) in &options.windows {
        if !(start.is_finite() && end.is_finite() && start < end) {
            return Err(BagImportError::Options {
                bag: bag(),
                reason: format!("window {start}..{end} s is not an interval"),
            });
        }
    }
    let read = |e| BagImportError::Read {
        bag: bag(),
        source: e,
    };
    let (records, summary) = Bag::open(path).and_then(|b| b.read_all()).map_err(read)?;

    // The topic, with the right type.
    let on_topic: Vec<&BagRecord> = records
        .iter()
        .filter(|r| r.topic == options.topic)
        .collect();
    let other_type = |topic: &str| {
        records
            .iter()
            .find(|r| r.topic == topic)
            .map(|r| r.type_name.clone())
            .or_else(|| {
                summary
                    .skipped
                    .keys()
                    .find(|(t, _)| t == topic)
                    .map(|(_, ty)| ty.clone())
            })
    };
    if on_topic.is_empty() || on_topic.iter().any(|r| r.type_name != JOINT_STATE) {
        return Err(match other_type(&options.topic) {
            Some(found) if found != JOINT_STATE => BagImportError::WrongType {
                bag: bag(),
                topic: options.topic.clone(),
                found,
                expected: JOINT_STATE.into(),
            },
            _ => {
                let mut topics: Vec<String> = records
                    .iter()
                    .map(|r| r.topic.clone())
                    .chain(summary.skipped.keys().map(|(t, _)| t.clone()))
                    .collect();
                topics.sort();
                topics.dedup();
                BagImportError::MissingTopic {
                    bag: bag(),
                    topic: options.topic.clone(),
                    topics,
                }
            }
        });
    }

    let samples = joint_samples(&bag_name, &options.topic, &on_topic, &options.joints)?;
    let joints = if options.joints.is_empty() {
        match &on_topic[0].message {
            BagMessage::JointState(m) => m.name.clone(),
            _ => unreachable!("checked above: every record on the topic is a JointState"),
        }
    } else if options.dof_names.is_empty() {
        options.joints.clone()
    } else {
        options.dof_names.clone()
    };
    let t0 = samples[0].stamp_ns;
    let log0 = on_topic[0].log_time_ns;
    let windows = if options.windows.is_empty() {
        vec![None]
    } else {
        options.windows.iter().copied().map(Some).collect()
    };
    let stem = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("bag")
        .to_string();
    let mut demos = Vec::with_capacity(windows.len());
    for (w, window) in windows.iter().enumerate() {
        let inside = |t_s: f64| window.is_none_or(|(s, e)| t_s >= s && t_s <= e);
        let selected: Vec<&Sample> = samples
            .iter()
            .filter(|s| inside((s.stamp_ns - t0) as f64 / 1e9))
            .collect();
        let (start, end) = window.unwrap_or((0.0, f64::INFINITY));
        if selected.len() < 2 {
            return Err(BagImportError::Window {
                bag: bag(),
                topic: options.topic.clone(),
                start,
                end,
                samples: selected.len(),
            });
        }
        let query = match &options.query_topic {
            None => options.query.clone(),
            Some(topic) => {
                let from = log0 + (start.max(0.0) * 1e9) as u64;
                let to = if end.is_finite() {
                    log0.saturating_add((end * 1e9) as u64)
                } else {
                    u64::MAX
                };
                query_from(&records, topic, from, to)
                    .map_err(|reason| BagImportError::Query { bag: bag(), reason })?
            }
        };
        let mut d = v1::Demonstration {
            id: if windows.len() > 1 {
                format!("{stem}-{w}")
            } else {
                stem.clone()
            },
            query,
            dof_names: joints.clone(),
            kind: MovementKind::Discrete as i32,
            ..Default::default()
        };
        // Integer nanoseconds divided by 1e9 (both exact): the nearest double to the time in
        // seconds, the same double a CSV file's decimal time parses to.
        let t_first = selected[0].stamp_ns;
        let times: Vec<f64> = selected
            .iter()
            .map(|s| (s.stamp_ns - t_first) as f64 / 1e9)
            .collect();
        let with_velocity = selected.iter().all(|s| s.velocity.is_some());
        let position: Vec<&[f64]> = selected.iter().map(|s| s.position.as_slice()).collect();
        let velocity: Vec<&[f64]> = selected
            .iter()
            .filter_map(|s| s.velocity.as_deref())
            .collect();
        match uniform_step(&times) {
            None => {
                d.times = times;
                d.positions = position.concat();
                if with_velocity {
                    d.velocities = velocity.concat();
                }
            }
            Some(h) => {
                let (grid, p) = resample(&times, &position, h);
                d.positions = p;
                if with_velocity {
                    d.velocities = resample(&times, &velocity, h).1;
                }
                d.times = grid;
            }
        }
        demos.push(d);
    }
    Ok(demos)
}

/// The selected joints of every JointState, checked: all joints present, finite, stamps
/// strictly increasing.
fn joint_samples(
    bag: &str,
    topic: &str,
    records: &[&BagRecord],
    joints: &[String],
) -> Result<Vec<Sample>, BagImportError> {
    let msgs: Vec<(&BagRecord, &dmplab_ros2::msg::JointState)> = records
        .iter()
        .map(|r| match &r.message {
            BagMessage::JointState(m) => (*r, m),
            _ => unreachable!("only JointStates are passed"),
        })
        .collect();
    let names: Vec<String> = if joints.is_empty() {
        msgs[0].1.name.clone()
    } else {
        joints.to_vec()
    };
    let use_log_time = msgs.iter().any(|(_, m)| m.header.stamp.as_nanos() == 0);
    let mut out: Vec<Sample> = Vec::with_capacity(msgs.len());
    for (index, (r, m)) in msgs.iter().enumerate() {
        let bad = |reason: String| BagImportError::BadMessage {
            bag: bag.into(),
            topic: topic.into(),
            index,
            log_time_ns: r.log_time_ns,
            reason,
        };
        let n = m.name.len();
        if m.position.len() != n || !(m.velocity.is_empty() || m.velocity.len() == n) {
            return Err(bad(format!(
                "{n} names, {} positions, {} velocities",
                m.position.len(),
                m.velocity.len()
            )));
        }
        let at: Vec<Option<usize>> = names
            .iter()
            .map(|j| m.name.iter().position(|x| x == j))
            .collect();
        let missing: Vec<String> = names
            .iter()
            .zip(&at)
            .filter(|(_, i)| i.is_none())
            .map(|(j, _)| j.clone())
            .collect();
        if !missing.is_empty() {
            return Err(BagImportError::MissingJoints {
                bag: bag.into(),
                topic: topic.into(),
                index,
                log_time_ns: r.log_time_ns,
                missing,
            });
        }
        let at: Vec<usize> = at.into_iter().flatten().collect();
        let stamp_ns = if use_log_time {
            i64::try_from(r.log_time_ns).unwrap_or(i64::MAX)
        } else {
            m.header.stamp.as_nanos()
        };
        if let Some(previous) = out.last()
            && stamp_ns <= previous.stamp_ns
        {
            return Err(BagImportError::StampsBackwards {
                bag: bag.into(),
                topic: topic.into(),
                index,
                log_time_ns: r.log_time_ns,
                stamp_ns,
                previous_ns: previous.stamp_ns,
            });
        }
        let not_finite = |joint: &str, what, value| BagImportError::NotFinite {
            bag: bag.into(),
            topic: topic.into(),
            index,
            log_time_ns: r.log_time_ns,
            joint: joint.into(),
            what,
            value,
        };
        let position: Vec<f64> = at.iter().map(|&i| m.position[i]).collect();
        if let Some(k) = position.iter().position(|v| !v.is_finite()) {
            return Err(not_finite(&names[k], "position", position[k]));
        }
        let velocity = if m.velocity.is_empty() {
            None
        } else {
            let v: Vec<f64> = at.iter().map(|&i| m.velocity[i]).collect();
            if let Some(k) = v.iter().position(|v| !v.is_finite()) {
                return Err(not_finite(&names[k], "velocity", v[k]));
            }
            Some(v)
        };
        out.push(Sample {
            stamp_ns,
            position,
            velocity,
        });
    }
    Ok(out)
}

/// The position of the last PointStamped/PoseStamped on `topic` logged in `from..=to`.
fn query_from(records: &[BagRecord], topic: &str, from: u64, to: u64) -> Result<Vec<f64>, String> {
    let on_topic: Vec<&BagRecord> = records.iter().filter(|r| r.topic == topic).collect();
    if on_topic.is_empty() {
        return Err(format!(
            "no PointStamped or PoseStamped on query topic {topic}"
        ));
    }
    let last = on_topic
        .iter()
        .rev()
        .find(|r| r.log_time_ns >= from && r.log_time_ns <= to)
        .ok_or_else(|| format!("no message on query topic {topic} in the window"))?;
    let p = match &last.message {
        BagMessage::PointStamped(m) => m.point,
        BagMessage::PoseStamped(m) => m.pose.position,
        BagMessage::JointState(_) => {
            return Err(format!(
                "query topic {topic} carries {}, expected geometry_msgs/msg/PointStamped or PoseStamped",
                last.type_name
            ));
        }
    };
    let q = vec![p.x, p.y, p.z];
    if q.iter().any(|v| !v.is_finite()) {
        return Err(format!(
            "query on {topic} at log time {} ns is not finite: {q:?}",
            last.log_time_ns
        ));
    }
    Ok(q)
}

/// `None` when the sample intervals are uniform (within 1 % of their median); else the median
/// interval, the step of the grid to resample onto.
fn uniform_step(times: &[f64]) -> Option<f64> {
    let mut dt: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
    dt.sort_by(f64::total_cmp);
    let median = dt[dt.len() / 2];
    let jitter = dt.iter().any(|d| (d - median).abs() > 0.01 * median);
    jitter.then_some(median)
}

/// Linear interpolation of `values` (one row per time) onto `0, h, 2h, ...` up to the last
/// time; the grid and the rows, sample-major.
fn resample(times: &[f64], values: &[&[f64]], h: f64) -> (Vec<f64>, Vec<f64>) {
    let end = *times.last().expect("at least two samples");
    let n = (end / h + 1e-9).floor() as usize + 1;
    let dofs = values[0].len();
    let mut grid = Vec::with_capacity(n);
    let mut out = Vec::with_capacity(n * dofs);
    let mut j = 0;
    for k in 0..n {
        let t = (k as f64 * h).min(end);
        while j + 2 < times.len() && times[j + 1] < t {
            j += 1;
        }
        let (t0, t1) = (times[j], times[j + 1]);
        let a = ((t - t0) / (t1 - t0)).clamp(0.0, 1.0);
        grid.push(t);
        for d in 0..dofs {
            out.push(values[j][d] + a * (values[j + 1][d] - values[j][d]));
        }
    }
    (grid, out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_stamps_are_kept_and_jittered_ones_resampled() {
        assert_eq!(uniform_step(&[0.0, 0.01, 0.02, 0.03]), None);
        let jittered = [0.0, 0.011, 0.019, 0.03, 0.04];
        let h = uniform_step(&jittered).unwrap();
        assert!((h - 0.01).abs() < 2e-3, "{h}");
        // A linear motion resamples exactly.
        let rows: Vec<Vec<f64>> = jittered.iter().map(|t| vec![2.0 * t, -t]).collect();
        let refs: Vec<&[f64]> = rows.iter().map(Vec::as_slice).collect();
        let (grid, values) = resample(&jittered, &refs, 0.01);
        assert_eq!(grid.len(), 5);
        for (k, t) in grid.iter().enumerate() {
            assert!((t - 0.01 * k as f64).abs() < 1e-12);
            assert!((values[2 * k] - 2.0 * t).abs() < 1e-12);
            assert!((values[2 * k + 1] + t).abs() < 1e-12);
        }
    }
}
