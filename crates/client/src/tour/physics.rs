//! The robot tour on the MuJoCo lab (`dmplab up --physics mujoco`, docs/physics.md): the
//! robot tour's parts where physics measures something, each execution's report read for what
//! the world measured (the report's fields 50-53): tracking RMS and worst, the thrown ball's
//! landing and miss, the drum strikes against the cymbal's height, the hand's distance from
//! an object that moved during the reach.
//!
//! The worlds are driven only through their topics (`world/reset`, `world/move_object`,
//! `world/object`, `clock`), as tests/physics drives them: the HOAP-3 and the arm are reset to
//! home (ball in hand) before each execution; the CB-i reaches for an object the world slides
//! 3 cm sideways during the reach while a vision stand-in turns each true pose it publishes
//! into a target update (the estimate the library's queries are made of: see [`VisionStandIn`]).

use super::robots::{execute, fmt_query, in_between_stored, status_name};
use crate::client::Client;
use crate::reports::ReportCollector;
use anyhow::{Context, Result};
use dmplab_common::payload;
use dmplab_proto::codec::{Format, encode};
use dmplab_proto::{keys, v1};
use dmplab_robots::dynamics::Robot;
use dmplab_robots::mjcf;
use dmplab_robots::nalgebra::Vector3;
use dmplab_ros2::msg::{self, Empty, PointStamped, PoseStamped};
use dmplab_ros2::{Node, NodeOptions, Publisher, Qos, Subscriber};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// The drumming query: the scene's cymbal height (m, the drumming frame), between the
/// library's stored heights; `dmplab up --physics` builds the humanoid's scene with it.
pub const CYMBAL_HEIGHT: f64 = mjcf::DEFAULT_CYMBAL_HEIGHT;
/// How far the object slides during the humanoid's reach (m, sideways: +y).
pub const OBJECT_SLIDE: f64 = 0.03;
/// The worlds' namespaces (the robot ids of `dmplab up`).
pub const WORLDS: [&str; 3] = ["arm", "hoap", "humanoid"];

/// What the world measured for one execution.
#[derive(Debug, Clone, PartialEq)]
pub enum Measured {
    /// A reach: the final hand's distance from the query target (m; forward kinematics of
    /// the measured final joints).
    Reach { cartesian_error: f64 },
    /// A throw: where the ball landed (m) and the miss at the target's height (m).
    Throw { landing: Vec<f64>, miss: f64 },
    /// Drum strikes: how many, and the worst and mean |height - cymbal height| (m).
    Strikes {
        count: u32,
        worst: f64,
        mean: f64,
        cymbal_height: f64,
    },
    /// The hand's distance from where the world says the (moved) object is (m).
    Object { hand_distance: f64, moved: f64 },
    /// The report lacks the measurement this part needs (named).
    Missing(&'static str),
}

/// One execution on physics.
#[derive(Debug, Clone)]
pub struct PhysicsRow {
    pub robot: &'static str,
    pub task: &'static str,
    pub query: String,
    pub status: String,
    /// The report's message (why it did not complete, if it did not).
    pub message: String,
    /// Commanded against measured joint positions (rad), from the report's `tracking`.
    pub tracking: Option<v1::TrackingError>,
    pub measured: Measured,
}

/// The ROS 2 side of the tour: a node per world, its reset and object publishers, its
/// object and clock subscriptions.
pub struct Worlds {
    nodes: Vec<World>,
}

struct World {
    name: &'static str,
    _node: Node,
    reset: Publisher<Empty>,
    mover: Publisher<PointStamped>,
    object: Subscriber<PoseStamped>,
    clock: Subscriber<msg::Clock>,
    states: Subscriber<msg::JointState>,
}

impl Worlds {
    /// Nodes `dmplab_tour` in `/arm`, `/hoap`, `/humanoid` on `session` (blocking declarations:
    /// call from a multi-threaded runtime).
    pub fn open(session: &zenoh::Session) -> Result<Self> {
        // Keep-all: Zenoh blocks rather than drops a reset or a move when its queue is full.
        let inputs = Qos {
            history: dmplab_ros2::qos::History::KeepAll,
            ..Qos::default()
        };
        let nodes = WORLDS
            .into_iter()
            .map(|name| {
                let node = Node::new(
                    session,
                    NodeOptions::new(&format!("/{name}"), "dmplab_tour"),
                )?;
                Ok(World {
                    name,
                    reset: node.publisher("world/reset", inputs)?,
                    mover: node.publisher("world/move_object", inputs)?,
                    object: node.subscriber("world/object", Qos::default())?,
                    clock: node.subscriber("clock", Qos::default())?,
                    states: node.subscriber("joint_states", Qos::default())?,
                    _node: node,
                })
            })
            .collect::<Result<Vec<_>, dmplab_ros2::NodeError>>()
            .context("declaring the tour's ROS 2 nodes")?;
        Ok(Self { nodes })
    }

    fn world(&mut self, name: &str) -> &mut World {
        self.nodes
            .iter_mut()
            .find(|w| w.name == name)
            .expect("one of WORLDS")
    }

    /// Takes `name`'s world out (for a task of its own); push it back into `nodes` after.
    fn take(&mut self, name: &str) -> World {
        let k = self
            .nodes
            .iter()
            .position(|w| w.name == name)
            .expect("one of WORLDS");
        self.nodes.swap_remove(k)
    }

    /// Back to the initial state (home, ball in hand, object at its start), and wait until the
    /// world has published its reset state: an idle lockstep world applies an input when it
    /// arrives and re-publishes its state every 100 ms, so the second state after the reset
    /// was sent is the reset one (the agent, seeing the same states, then plans from home).
    async fn reset(&mut self, name: &str) -> Result<()> {
        let w = self.world(name);
        while w.states.try_recv()?.is_some() {}
        w.reset.publish(&Empty::default())?;
        let deadline = tokio::time::Instant::now() + Duration::from_secs(5);
        let mut seen = 0;
        while seen < 2 {
            match w.states.try_recv()? {
                Some(_) => seen += 1,
                None => {
                    anyhow::ensure!(
                        tokio::time::Instant::now() < deadline,
                        "the {name} world published no state within 5 s of its reset"
                    );
                    tokio::time::sleep(Duration::from_millis(5)).await;
                }
            }
        }
        Ok(())
    }

    /// Each world's latest simulated time (s), waiting up to `timeout` for every clock (an
    /// idle world re-publishes its clock every 100 ms of wall time).
    pub async fn clocks(&mut self, timeout: Duration) -> Result<Vec<(&'static str, f64)>> {
        let deadline = tokio::time::Instant::now() + timeout;
        let mut out = Vec::new();
        for w in &mut self.nodes {
            loop {
                if let (Some(c), _) = w.clock.latest()? {
                    out.push((w.name, c.message.clock.as_nanos() as f64 * 1e-9));
                    break;
                }
                anyhow::ensure!(
                    tokio::time::Instant::now() < deadline,
                    "no clock from the {} world within {timeout:?}",
                    w.name
                );
                tokio::time::sleep(Duration::from_millis(10)).await;
            }
        }
        Ok(out)
    }
}

fn point_stamped(p: &Vector3<f64>, stamp: f64) -> PointStamped {
    PointStamped {
        header: msg::Header {
            stamp: msg::Time::from_nanos((stamp * 1e9).round() as i64),
            frame_id: "world".into(),
        },
        point: msg::Point {
            x: p.x,
            y: p.y,
            z: p.z,
        },
    }
}

fn row(
    robot: &'static str,
    task: &'static str,
    query: String,
    r: &v1::ExecutionReport,
) -> PhysicsRow {
    PhysicsRow {
        robot,
        task,
        query,
        status: status_name(r),
        message: r.message.clone(),
        tracking: r.tracking.clone(),
        measured: Measured::Missing("?"),
    }
}

/// Runs the physics tour: three HOAP-3 reaches and three throws at in-between queries, a
/// drumming at [`CYMBAL_HEIGHT`], and the CB-i's reach for an object moved during the run.
pub async fn run(
    session: &zenoh::Session,
    client: &Client,
    worlds: &mut Worlds,
) -> Result<Vec<PhysicsRow>> {
    let reports = ReportCollector::start(session).await?;
    let mut rows = Vec::new();

    for (k, q) in in_between_stored(client, "hoap-reach", 3)
        .await?
        .into_iter()
        .enumerate()
    {
        worlds.reset("hoap").await?;
        let id = format!("physics-hoap-{k}");
        let (_, r, _) = execute(client, &reports, "hoap", "hoap-reach", &q, &id).await?;
        let mut row = row("hoap", "hoap-reach", fmt_query(&q), &r);
        row.measured = Measured::Reach {
            cartesian_error: r.cartesian_error,
        };
        rows.push(row);
    }

    for (k, q) in in_between_stored(client, "arm-throw", 3)
        .await?
        .into_iter()
        .enumerate()
    {
        worlds.reset("arm").await?;
        let id = format!("physics-arm-{k}");
        let (_, r, _) = execute(client, &reports, "arm", "arm-throw", &q, &id).await?;
        let mut row = row("arm", "arm-throw", fmt_query(&q), &r);
        row.measured = match &r.measured_throw {
            Some(m) if m.landing.len() == 3 => Measured::Throw {
                landing: m.landing.clone(),
                miss: m.miss,
            },
            _ => Measured::Missing("measured_throw"),
        };
        rows.push(row);
    }

    worlds.reset("humanoid").await?;
    let q = [CYMBAL_HEIGHT];
    let (_, r, _) = execute(
        client,
        &reports,
        "humanoid",
        "humanoid-drum",
        &q,
        "physics-drum",
    )
    .await?;
    let mut drum = row(
        "humanoid",
        "humanoid-drum",
        format!("cymbal at {CYMBAL_HEIGHT:.4} m"),
        &r,
    );
    drum.measured = match &r.measured_strikes {
        Some(s) if s.count > 0 => Measured::Strikes {
            count: s.count,
            worst: s.worst_height_error,
            mean: s.mean_height_error,
            cymbal_height: CYMBAL_HEIGHT,
        },
        _ => Measured::Missing("measured_strikes"),
    };
    rows.push(drum);

    rows.push(reach_moving_object(session, client, &reports, worlds).await?);
    Ok(rows)
}

/// The vision stand-in of the moving-object reach. The humanoid library's queries are stereo
/// estimates, offset from the truth by the CB-i's calibration error; each stored example
/// pairs its estimate with where the taught hand ended (the true object: forward kinematics
/// of its last sample). A true pose becomes a query by adding the mean estimate-minus-truth
/// offset of the four examples nearest to it (a locally constant calibration error), as
/// tests/physics does; the true pose itself as the query puts the hand about 11 cm off.
pub struct VisionStandIn {
    /// (estimate, truth) of each stored example.
    examples: Vec<(Vector3<f64>, Vector3<f64>)>,
}

impl VisionStandIn {
    /// From the stored `humanoid-reach` examples.
    pub async fn from_library(client: &Client) -> Result<Self> {
        let snapshot = client
            .snapshot("humanoid-reach")
            .await
            .map_err(|e| anyhow::anyhow!("humanoid-reach: {}", e.message))?;
        let dofs = snapshot.config.as_ref().map_or(0, |c| c.dof_names.len());
        anyhow::ensure!(dofs > 0, "humanoid-reach has no DOFs");
        let examples = snapshot
            .demonstrations
            .iter()
            .filter(|d| d.query.len() == 3 && d.positions.len() >= dofs)
            .map(|d| {
                let last = &d.positions[d.positions.len() - dofs..];
                let end = mjcf::tool_pose(Robot::Humanoid, last).translation.vector;
                (Vector3::new(d.query[0], d.query[1], d.query[2]), end)
            })
            .collect::<Vec<_>>();
        anyhow::ensure!(
            examples.len() >= 13,
            "humanoid-reach holds {} examples, the tour needs 13",
            examples.len()
        );
        Ok(Self { examples })
    }

    /// Where the object starts: between the true positions of examples 6 and 12 (those of
    /// tests/physics).
    pub fn start(&self) -> Vector3<f64> {
        0.5 * (self.examples[6].1 + self.examples[12].1)
    }

    /// The vision estimate of an object truly at `p`.
    pub fn estimate(&self, p: &Vector3<f64>) -> Vector3<f64> {
        let mut near: Vec<&(Vector3<f64>, Vector3<f64>)> = self.examples.iter().collect();
        near.sort_by(|a, b| (a.1 - p).norm().total_cmp(&(b.1 - p).norm()));
        let offset = near[..4].iter().map(|(q, e)| q - e).sum::<Vector3<f64>>() / 4.0;
        p + offset
    }
}

/// The CB-i reaches for an object that slides [`OBJECT_SLIDE`] sideways from 0.3 s to 0.6 s
/// (world time) after the reach started; every object pose the world publishes becomes a
/// target update through the [`VisionStandIn`].
async fn reach_moving_object(
    session: &zenoh::Session,
    client: &Client,
    reports: &ReportCollector,
    worlds: &mut Worlds,
) -> Result<PhysicsRow> {
    let vision = Arc::new(VisionStandIn::from_library(client).await?);
    let start = vision.start();
    let moved = start + Vector3::new(0.0, OBJECT_SLIDE, 0.0);
    worlds.reset("humanoid").await?;
    let mut w = worlds.take("humanoid");
    w.mover.publish(&point_stamped(&start, 0.0))?;
    while w.object.try_recv()?.is_some() {}

    // The vision loop: the first pose at `start` is the move applied with the reach's first
    // command; the slide is scheduled from its stamp. Every pose is a target update.
    let stop = Arc::new(AtomicBool::new(false));
    let loop_task = {
        let (stop, vision, session) = (stop.clone(), vision.clone(), session.clone());
        tokio::spawn(async move {
            let result = vision_loop(&mut w, &session, &vision, start, moved, &stop).await;
            (w, result)
        })
    };
    let q: Vec<f64> = vision.estimate(&start).iter().copied().collect();
    let executed = execute(
        client,
        reports,
        "humanoid",
        "humanoid-reach",
        &q,
        "physics-reach-moved",
    )
    .await;
    stop.store(true, Ordering::Relaxed);
    let (w, looped) = loop_task.await.context("the vision loop")?;
    worlds.nodes.push(w);
    looped.context("the vision loop's ROS 2 I/O")?;
    let (_, r, _) = executed?;
    let mut row = row(
        "humanoid",
        "humanoid-reach",
        format!("object moving {:.0} mm", OBJECT_SLIDE * 1e3),
        &r,
    );
    row.measured = match &r.measured_object {
        Some(o) if o.position.len() == 3 => Measured::Object {
            hand_distance: o.hand_distance,
            moved: (Vector3::new(o.position[0], o.position[1], o.position[2]) - moved).norm(),
        },
        _ => Measured::Missing("measured_object"),
    };
    Ok(row)
}

/// Until `stop`: each object pose `w` receives becomes a target update; the first at `start`
/// schedules the slide to `moved` 0.3-0.6 s (world time) after it.
async fn vision_loop(
    w: &mut World,
    session: &zenoh::Session,
    vision: &VisionStandIn,
    start: Vector3<f64>,
    moved: Vector3<f64>,
    stop: &AtomicBool,
) -> Result<()> {
    let key = keys::robot_target("humanoid");
    let mut scheduled = false;
    while !stop.load(Ordering::Relaxed) {
        let Some(pose) = w.object.try_recv()? else {
            tokio::time::sleep(Duration::from_millis(5)).await;
            continue;
        };
        let Ok(pose) = pose else { continue };
        let stamp = pose.message.header.stamp.as_nanos() as f64 * 1e-9;
        let p = pose.message.pose.position;
        let p = Vector3::new(p.x, p.y, p.z);
        if !scheduled && (p - start).norm() < 1e-6 {
            scheduled = true;
            w.mover.publish(&point_stamped(&start, stamp + 0.3))?;
            w.mover.publish(&point_stamped(&moved, stamp + 0.6))?;
        }
        let update = v1::TargetUpdate {
            robot: "humanoid".into(),
            time: stamp,
            query: vision.estimate(&p).iter().copied().collect(),
            true_position: p.iter().copied().collect(),
        };
        session
            .put(&key, encode(Format::Protobuf, &update))
            .encoding(payload::encoding(Format::Protobuf))
            .await
            .map_err(|e| anyhow::anyhow!("publishing a target update: {e}"))?;
    }
    Ok(())
}

/// An error naming every row that did not complete or lacks its measurement.
pub fn check(rows: &[PhysicsRow]) -> Result<()> {
    let failed: Vec<String> = rows
        .iter()
        .filter_map(|r| match (&r.status[..], &r.measured) {
            ("completed", Measured::Missing(m)) => {
                Some(format!("{} {}: no {m} in the report", r.task, r.query))
            }
            ("completed", _) if r.tracking.is_none() => {
                Some(format!("{} {}: no tracking in the report", r.task, r.query))
            }
            ("completed", _) => None,
            (s, _) => Some(format!("{} {} ({s}: {})", r.task, r.query, r.message)),
        })
        .collect();
    anyhow::ensure!(
        failed.is_empty(),
        "physics tour parts failed: {}",
        failed.join("; ")
    );
    Ok(())
}
