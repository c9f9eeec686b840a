//! Quality of service as rmw_zenoh writes it into liveliness tokens.
//!
//! Zenoh itself matches any publisher with any subscriber; the QoS in a token only tells the
//! ROS 2 graph (`ros2 topic info -v`, QoS-event logic) what each endpoint asked for. rmw_zenoh
//! (`qos_to_keyexpr` in `liveliness_utils.cpp`) writes
//! `<reliability>:<durability>:<history>,<depth>:<deadline s>,<ns>:<lifespan s>,<ns>:<liveliness>,<lease s>,<ns>`
//! where every component equal to rmw_zenoh's default (RELIABLE, VOLATILE, KEEP_LAST, depth 42,
//! infinite durations, AUTOMATIC; `qos.cpp`) is left empty and the others are the numbers of
//! the `rmw/types.h` enums. A reliable, volatile, keep-last-10 endpoint is `::,10:,:,:,,`.

use crate::error::NameError;

/// rmw_zenoh's default history depth, used when a profile asks for depth 0.
pub const DEFAULT_DEPTH: u64 = 42;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reliability {
    Reliable,
    BestEffort,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Durability {
    Volatile,
    TransientLocal,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum History {
    KeepLast,
    KeepAll,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Liveliness {
    Automatic,
    ManualByTopic,
}

/// A duration in an rmw profile; `None` is infinite (the default of every duration policy).
pub type RmwDuration = Option<(u64, u64)>;

/// A resolved rmw QoS profile (no SYSTEM_DEFAULT left: rmw_zenoh resolves those before it
/// writes a token).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    pub reliability: Reliability,
    pub durability: Durability,
    pub history: History,
    pub depth: u64,
    pub deadline: RmwDuration,
    pub lifespan: RmwDuration,
    pub liveliness: Liveliness,
    pub liveliness_lease: RmwDuration,
}

impl Default for Qos {
    /// `rclcpp::QoS(10)`, what `create_publisher(topic, 10)` and most controllers use:
    /// reliable, volatile, keep last 10.
    fn default() -> Self {
        Self::keep_last(10)
    }
}

impl Qos {
    /// Reliable, volatile, keep last `depth`.
    pub fn keep_last(depth: u64) -> Self {
        Self {
            reliability: Reliability::Reliable,
            durability: Durability::Volatile,
            history: History::KeepLast,
            depth,
            deadline: None,
            lifespan: None,
            liveliness: Liveliness::Automatic,
            liveliness_lease: None,
        }
    }

    /// Reliable, volatile, keep all (`rclcpp::QoS(rclcpp::KeepAll())`, whose depth rmw_zenoh
    /// ignores; this keeps 10 so the token reads like rclcpp's): the one profile rmw_zenoh
    /// publishes with congestion control BLOCK, so Zenoh never drops a sample of it. For
    /// one-shot messages whose loss is an action not taken (a whole trajectory, a gripper
    /// release), not for streams whose next sample supersedes the last.
    pub fn keep_all() -> Self {
        Self {
            history: History::KeepAll,
            ..Self::keep_last(10)
        }
    }

    /// rmw_zenoh's own defaults: every component of the token chunk empty.
    pub fn rmw_zenoh_default() -> Self {
        Self::keep_last(DEFAULT_DEPTH)
    }

    /// `rclcpp::SensorDataQoS()`: best effort, volatile, keep last 5.
    pub fn sensor_data() -> Self {
        Self {
            reliability: Reliability::BestEffort,
            ..Self::keep_last(5)
        }
    }

    /// The token chunk, exactly as rmw_zenoh's `qos_to_keyexpr` writes it.
    pub fn to_token_chunk(&self) -> String {
        let d = Self::rmw_zenoh_default();
        let num = |differs: bool, v: u64| {
            if differs {
                v.to_string()
            } else {
                String::new()
            }
        };
        let duration = |v: RmwDuration, dv: RmwDuration| {
            let (s, ns) = v.unwrap_or(INFINITE);
            let (ds, dns) = dv.unwrap_or(INFINITE);
            format!("{},{}", num(s != ds, s), num(ns != dns, ns))
        };
        format!(
            "{}:{}:{},{}:{}:{}:{},{}",
            num(
                self.reliability != d.reliability,
                reliability_id(self.reliability)
            ),
            num(
                self.durability != d.durability,
                durability_id(self.durability)
            ),
            num(self.history != d.history, history_id(self.history)),
            num(self.depth != d.depth, self.depth),
            duration(self.deadline, d.deadline),
            duration(self.lifespan, d.lifespan),
            num(
                self.liveliness != d.liveliness,
                liveliness_id(self.liveliness)
            ),
            duration(self.liveliness_lease, d.liveliness_lease),
        )
    }

    /// Parses a token chunk (the inverse of [`Qos::to_token_chunk`]).
    pub fn from_token_chunk(chunk: &str) -> Result<Self, NameError> {
        let bad = |reason: String| NameError::Qos {
            qos: chunk.to_string(),
            reason,
        };
        let parts: Vec<&str> = chunk.split(':').collect();
        let [rel, dur, hist, deadline, lifespan, live] = parts[..] else {
            return Err(bad(format!(
                "{} ':'-separated parts, expected 6",
                parts.len()
            )));
        };
        fn pair<'a>(chunk: &str, s: &'a str, n: usize) -> Result<Vec<&'a str>, NameError> {
            let v: Vec<&str> = s.split(',').collect();
            if v.len() == n {
                Ok(v)
            } else {
                Err(NameError::Qos {
                    qos: chunk.to_string(),
                    reason: format!("{s:?} needs {n} ','-separated parts"),
                })
            }
        }
        let number = |s: &str, default: u64| -> Result<u64, NameError> {
            if s.is_empty() {
                Ok(default)
            } else {
                s.parse().map_err(|_| bad(format!("{s:?} is not a number")))
            }
        };
        let duration = |s: &str| -> Result<RmwDuration, NameError> {
            let p = pair(chunk, s, 2)?;
            let v = (number(p[0], INFINITE.0)?, number(p[1], INFINITE.1)?);
            Ok(if v == INFINITE { None } else { Some(v) })
        };
        let d = Self::rmw_zenoh_default();
        let hist = pair(chunk, hist, 2)?;
        let live = pair(chunk, live, 3)?;
        let reliability = match number(rel, reliability_id(d.reliability))? {
            1 => Reliability::Reliable,
            2 => Reliability::BestEffort,
            n => return Err(bad(format!("reliability {n}"))),
        };
        let durability = match number(dur, durability_id(d.durability))? {
            1 => Durability::TransientLocal,
            2 => Durability::Volatile,
            n => return Err(bad(format!("durability {n}"))),
        };
        let history = match number(hist[0], history_id(d.history))? {
            1 => History::KeepLast,
            2 => History::KeepAll,
            n => return Err(bad(format!("history {n}"))),
        };
        let liveliness = match number(live[0], liveliness_id(d.liveliness))? {
            1 => Liveliness::Automatic,
            3 => Liveliness::ManualByTopic,
            n => return Err(bad(format!("liveliness {n}"))),
        };
        let lease = (number(live[1], INFINITE.0)?, number(live[2], INFINITE.1)?);
        Ok(Self {
            reliability,
            durability,
            history,
            depth: number(hist[1], d.depth)?,
            deadline: duration(deadline)?,
            lifespan: duration(lifespan)?,
            liveliness,
            liveliness_lease: if lease == INFINITE { None } else { Some(lease) },
        })
    }
}

/// `RMW_DURATION_INFINITE` (`rmw/time.h`): `{9223372036, 854775807}`.
const INFINITE: (u64, u64) = (9_223_372_036, 854_775_807);

// The numbers of the `rmw/types.h` enums (Jazzy and Kilted: SYSTEM_DEFAULT = 0 first).
fn reliability_id(r: Reliability) -> u64 {
    match r {
        Reliability::Reliable => 1,
        Reliability::BestEffort => 2,
    }
}

fn durability_id(d: Durability) -> u64 {
    match d {
        Durability::TransientLocal => 1,
        Durability::Volatile => 2,
    }
}

fn history_id(h: History) -> u64 {
    match h {
        History::KeepLast => 1,
        History::KeepAll => 2,
    }
}

fn liveliness_id(l: Liveliness) -> u64 {
    match l {
        Liveliness::Automatic => 1,
        Liveliness::ManualByTopic => 3,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunks_match_the_examples_of_rmw_zenoh_design_md() {
        // design.md: the listener's subscription (depth 10) and the talker's publisher (depth 7).
        assert_eq!(Qos::keep_last(10).to_token_chunk(), "::,10:,:,:,,");
        assert_eq!(Qos::keep_last(7).to_token_chunk(), "::,7:,:,:,,");
        assert_eq!(Qos::rmw_zenoh_default().to_token_chunk(), "::,:,:,:,,");
        // KEEP_ALL is history 2 in rmw/types.h.
        assert_eq!(Qos::keep_all().to_token_chunk(), "::2,10:,:,:,,");
    }

    #[test]
    fn non_default_components_are_written_as_rmw_enum_numbers() {
        let q = Qos {
            durability: Durability::TransientLocal,
            history: History::KeepAll,
            deadline: Some((1, 500)),
            liveliness: Liveliness::ManualByTopic,
            liveliness_lease: Some((2, 0)),
            ..Qos::sensor_data()
        };
        assert_eq!(q.to_token_chunk(), "2:1:2,5:1,500:,:3,2,0");
        assert_eq!(Qos::from_token_chunk(&q.to_token_chunk()), Ok(q));
    }

    #[test]
    fn chunks_round_trip() {
        for q in [
            Qos::default(),
            Qos::sensor_data(),
            Qos::rmw_zenoh_default(),
            Qos {
                lifespan: Some((0, 1)),
                ..Qos::keep_last(1)
            },
        ] {
            assert_eq!(Qos::from_token_chunk(&q.to_token_chunk()), Ok(q));
        }
    }

    #[test]
    fn malformed_chunks_are_errors() {
        for bad in [
            "",
            "::,10:,:,:,",
            "::,10:,:,:,,:",
            "::10:,:,:,,",
            "9::,10:,:,:,,",
            "::,x:,:,:,,",
            "::,-1:,:,:,,",
            ":0:,10:,:,:,,",
        ] {
            assert!(Qos::from_token_chunk(bad).is_err(), "{bad:?} parsed");
        }
    }
}
