//! Sharing requests out among generalizer replicas by rendezvous (highest-random-weight)
//! hashing, and the bookkeeping that lets a survivor take over the requests of a replica that
//! died.
//!
//! Several generalizers may serve the same key space. Each watches the liveliness tokens
//! `dmplab/alive/generalizer/*` and answers a request (put or get) only if it wins the
//! rendezvous hash of the request over the live instances it sees, so under normal operation
//! every request is answered once. A put request that another replica won is remembered until
//! its answer shows up on `dmplab/policies/...`; if that replica's token disappears first, the
//! request is re-hashed over the survivors and the new winner answers it. A get whose winner
//! dies is retried by the client (same request id). Answers are deterministic for a library
//! version, so a duplicate (possible only while the replicas' views differ, e.g. just after one
//! starts) carries the same request id and the same policy. See docs/ARCHITECTURE.md
//! ("Replicas"). The Zenoh side (watching tokens and answers) is in `service.rs`.

use std::collections::{BTreeSet, HashMap, HashSet};
use std::sync::Mutex;
use std::time::{Duration, Instant};
use tracing::{debug, info};
use zenoh::sample::Sample;

/// How long a put request left to another replica is remembered (for a take-over should that
/// replica die before answering), and how long a seen answer is remembered.
const PENDING_TTL: Duration = Duration::from_secs(60);

/// Most put requests remembered for a take-over, and most seen answers remembered. Both maps
/// are pruned after [`PENDING_TTL`], so they hold at most the requests of the last minute; the
/// cap bounds them under a flood too (each pending entry holds its request, at most
/// `Limits::max_request_bytes`). Past it a request is not remembered: should its winner die
/// before answering, the client's own retry (same request id) covers it.
const MAX_REMEMBERED: usize = 65_536;

/// The string hashed to pick the replica of a request with an id.
pub(crate) fn route_key(task: &str, request_id: &str) -> String {
    format!("{task}/{request_id}")
}

/// The string hashed for a request without a (decodable) id: its key and payload.
pub(crate) fn payload_route_key(key: &str, payload: &[u8]) -> String {
    format!("{key}#{:016x}", fnv1a(&[payload]))
}

/// 64-bit FNV-1a over the concatenated parts: stable across processes, machines and versions
/// (unlike std's randomly keyed hasher), which the replicas rely on to agree.
fn fnv1a(parts: &[&[u8]]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for part in parts {
        for &b in *part {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    h
}

/// The rendezvous weight of `instance` for `key`: FNV-1a of both, passed through the splitmix64
/// finalizer so nearby names and ids give unrelated weights.
pub fn rendezvous_weight(instance: &str, key: &str) -> u64 {
    let mut z = fnv1a(&[instance.as_bytes(), &[0xff], key.as_bytes()]);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The instance among `live` that answers `key`: the highest weight (ties: the greater name).
pub fn rendezvous_winner<'a>(
    live: impl IntoIterator<Item = &'a str>,
    key: &str,
) -> Option<&'a str> {
    live.into_iter()
        .max_by_key(|name| (rendezvous_weight(name, key), *name))
}

/// A put request this replica did not win, kept until its answer is seen.
struct Pending {
    winner: String,
    sample: Sample,
    at: Instant,
}

#[derive(Default)]
struct View {
    /// The live generalizer instances, this one included.
    live: BTreeSet<String>,
    /// Instances whose token disappeared (so a late liveliness-query reply cannot revive them).
    /// Grows by one short name per replica departure this replica sees (a restart of a
    /// replica), which is small for the life of a service; not bounded further.
    gone: HashSet<String>,
    /// Put requests won by another replica and not answered yet, by route key.
    pending: HashMap<String, Pending>,
    /// Route keys whose answer was seen, with when.
    answered: HashMap<String, Instant>,
    last_prune: Option<Instant>,
}

impl View {
    /// Forgets entries older than [`PENDING_TTL`] (at most once a second); returns now.
    fn prune(&mut self) -> Instant {
        let now = Instant::now();
        if self
            .last_prune
            .is_none_or(|t| now - t > Duration::from_secs(1))
        {
            self.pending.retain(|_, p| now - p.at < PENDING_TTL);
            self.answered.retain(|_, t| now - *t < PENDING_TTL);
            self.last_prune = Some(now);
        }
        now
    }
}

/// This replica's view of the others.
pub(crate) struct Replicas {
    me: String,
    view: Mutex<View>,
}

impl Replicas {
    pub(crate) fn new(me: &str) -> Self {
        let mut view = View::default();
        view.live.insert(me.to_string());
        Self {
            me: me.to_string(),
            view: Mutex::new(view),
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, View> {
        self.view.lock().unwrap_or_else(|p| p.into_inner())
    }

    pub(crate) fn count(&self) -> usize {
        self.lock().live.len()
    }

    /// A token appeared.
    pub(crate) fn joined(&self, name: &str) {
        let mut v = self.lock();
        v.gone.remove(name);
        if v.live.insert(name.to_string()) {
            debug!(
                replica = name,
                live = v.live.len(),
                "generalizer replica joined"
            );
        }
    }

    /// A liveliness-query reply: counts unless the token already disappeared.
    pub(crate) fn found(&self, name: &str) {
        let mut v = self.lock();
        if !v.gone.contains(name) {
            v.live.insert(name.to_string());
        }
    }

    /// A token disappeared; true if it was another live replica.
    pub(crate) fn left(&self, name: &str) -> bool {
        if name == self.me {
            return false;
        }
        let mut v = self.lock();
        v.gone.insert(name.to_string());
        let was = v.live.remove(name);
        if was {
            info!(
                replica = name,
                live = v.live.len(),
                "generalizer replica left"
            );
        }
        was
    }

    pub(crate) fn winner(&self, key: &str) -> String {
        let v = self.lock();
        rendezvous_winner(v.live.iter().map(String::as_str), key)
            .unwrap_or(&self.me)
            .to_string()
    }

    pub(crate) fn wins(&self, key: &str) -> bool {
        self.winner(key) == self.me
    }

    /// Remembers a put request `winner` is to answer (unless its answer was already seen).
    pub(crate) fn defer(&self, key: String, winner: String, sample: Sample) {
        let mut v = self.lock();
        let now = v.prune();
        if !v.answered.contains_key(&key) && v.pending.len() < MAX_REMEMBERED {
            v.pending.insert(
                key,
                Pending {
                    winner,
                    sample,
                    at: now,
                },
            );
        }
    }

    pub(crate) fn answered(&self, key: &str) {
        let mut v = self.lock();
        let now = v.prune();
        v.pending.remove(key);
        if v.answered.len() < MAX_REMEMBERED {
            v.answered.insert(key.to_string(), now);
        }
    }

    /// The pending requests `dead` was to answer that now fall to this replica; the others are
    /// handed to their new winner (in case it dies too).
    pub(crate) fn inherit(&self, dead: &str) -> Vec<Sample> {
        let mut v = self.lock();
        let View { live, pending, .. } = &mut *v;
        let mut mine = Vec::new();
        pending.retain(|key, p| {
            if p.winner != dead {
                return true;
            }
            let winner = rendezvous_winner(live.iter().map(String::as_str), key)
                .unwrap_or(&self.me)
                .to_string();
            if winner == self.me {
                mine.push(p.sample.clone());
                false
            } else {
                p.winner = winner;
                true
            }
        });
        mine
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rendezvous_moves_only_the_keys_of_the_replica_that_left() {
        let three = ["gen-a", "gen-b", "gen-c"];
        let mut owned = HashMap::<&str, usize>::new();
        for k in 0..3000 {
            let key = format!("reach/r{k}");
            let winner = rendezvous_winner(three, &key).unwrap();
            *owned.entry(winner).or_default() += 1;
            let survivors = ["gen-a", "gen-c"];
            let after = rendezvous_winner(survivors, &key).unwrap();
            if winner != "gen-b" {
                assert_eq!(after, winner, "{key} moved although its replica stayed");
            }
        }
        for name in three {
            let n = owned[name];
            assert!((800..1200).contains(&n), "{name} owns {n} of 3000 keys");
        }
        // Stable across runs, machines and versions (replicas of different builds must agree): a
        // fixed value (FNV-1a 64 of "gen-a", 0xff, "reach/r0", then the splitmix64 finalizer).
        assert_eq!(
            rendezvous_weight("gen-a", "reach/r0"),
            0xb93a_4f5d_ee39_1b77
        );
        assert_ne!(
            rendezvous_weight("gen-a", "reach/r0"),
            rendezvous_weight("gen-b", "reach/r0")
        );
    }

    #[test]
    fn a_replica_that_left_is_not_revived_by_a_late_liveliness_reply() {
        let replicas = Replicas::new("gen-a");
        replicas.joined("gen-b");
        assert_eq!(replicas.count(), 2);
        assert!(replicas.left("gen-b"), "gen-b was a live replica");
        // The reply of the liveliness query sent at start-up arrives after the token went.
        replicas.found("gen-b");
        assert_eq!(replicas.count(), 1);
        // A new token of the same name is a real return.
        replicas.joined("gen-b");
        assert_eq!(replicas.count(), 2);
        // A replica never leaves its own view.
        assert!(!replicas.left("gen-a"));
        assert_eq!(replicas.count(), 2);
    }

    #[test]
    fn alone_a_replica_wins_every_request() {
        let replicas = Replicas::new("gen-a");
        assert!((0..100).all(|k| replicas.wins(&route_key("reach", &format!("r{k}")))));
    }
}
