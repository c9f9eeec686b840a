//! The order in which validated policies reach the servo thread.
//!
//! Validation runs off the receive path, several policies at once, so a policy that is slow to
//! validate never delays a later one. What stays sequential is the outcome: a policy is
//! executed only if no later one has been executed already (a later policy preempts an earlier
//! one, as on the servo thread), and executing a policy cancels the validations of the earlier
//! ones still in flight (they would be preempted at once). At most `capacity` validations are in
//! flight: a policy arriving when they are all busy cancels the oldest, so the agent's work is
//! bounded whatever arrives and the newest policy always starts validating at once.

use std::collections::BTreeMap;
use std::sync::Arc;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

/// One admitted policy: its arrival number and the flag that cancels its validation.
#[derive(Debug, Clone)]
pub struct Ticket {
    pub seq: u64,
    pub cancelled: Arc<AtomicBool>,
}

#[derive(Debug, Default)]
struct State {
    next: u64,
    /// Arrival number of the last policy sent to the servo thread (0: none yet).
    executed: u64,
    /// Validations in flight that nobody has cancelled, by arrival number.
    in_flight: BTreeMap<u64, Arc<AtomicBool>>,
}

/// Arrival order and cancellation of the policies under validation.
#[derive(Debug)]
pub struct Intake {
    capacity: usize,
    state: Mutex<State>,
}

impl Intake {
    /// At most `capacity` (at least 1) validations in flight.
    pub fn new(capacity: usize) -> Self {
        Self {
            capacity: capacity.max(1),
            state: Mutex::new(State::default()),
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Admits a policy in arrival order (call on the receive path, before validating); cancels
    /// the oldest validation in flight when `capacity` are.
    pub fn admit(&self) -> Ticket {
        let mut s = self.lock();
        while s.in_flight.len() >= self.capacity {
            if let Some((_, flag)) = s.in_flight.pop_first() {
                flag.store(true, Ordering::Relaxed);
            }
        }
        s.next += 1;
        let seq = s.next;
        let cancelled = Arc::new(AtomicBool::new(false));
        s.in_flight.insert(seq, cancelled.clone());
        Ticket { seq, cancelled }
    }

    /// A validation ended with a plan: runs `execute` (under the lock, so executions reach the
    /// servo thread in arrival order) and cancels the earlier validations in flight, unless a
    /// later policy was executed already. Returns whether `execute` ran.
    pub fn validated(&self, ticket: &Ticket, execute: impl FnOnce()) -> bool {
        let mut s = self.lock();
        s.in_flight.remove(&ticket.seq);
        if ticket.seq < s.executed || ticket.cancelled.load(Ordering::Relaxed) {
            return false;
        }
        s.executed = ticket.seq;
        let later = s.in_flight.split_off(&ticket.seq);
        for flag in std::mem::replace(&mut s.in_flight, later).into_values() {
            flag.store(true, Ordering::Relaxed);
        }
        execute();
        true
    }

    /// A validation ended without a plan.
    pub fn failed(&self, ticket: &Ticket) {
        self.lock().in_flight.remove(&ticket.seq);
    }

    /// Validations in flight that were not cancelled.
    pub fn in_flight(&self) -> usize {
        self.lock().in_flight.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cancelled(t: &Ticket) -> bool {
        t.cancelled.load(Ordering::Relaxed)
    }

    /// A later policy validated first is executed; the earlier one, still validating, is
    /// cancelled, and were it to finish anyway it is not executed.
    #[test]
    fn a_later_policy_validated_first_wins_and_cancels_the_earlier() {
        let intake = Intake::new(2);
        let (slow, fast) = (intake.admit(), intake.admit());
        let mut executed = Vec::new();
        assert!(intake.validated(&fast, || executed.push(fast.seq)));
        assert!(cancelled(&slow) && !cancelled(&fast));
        assert!(!intake.validated(&slow, || executed.push(slow.seq)));
        assert_eq!(executed, [fast.seq]);
        assert_eq!(intake.in_flight(), 0);
    }

    /// Policies validated in arrival order are all executed (each preempts the one before on
    /// the servo thread), and a failed validation does not disturb the others.
    #[test]
    fn policies_validated_in_order_are_all_executed() {
        let intake = Intake::new(3);
        let (a, b, c) = (intake.admit(), intake.admit(), intake.admit());
        let mut executed = Vec::new();
        assert!(intake.validated(&a, || executed.push(a.seq)));
        intake.failed(&b);
        assert!(intake.validated(&c, || executed.push(c.seq)));
        assert_eq!(executed, [a.seq, c.seq]);
        assert!(!cancelled(&b) && !cancelled(&c));
    }

    /// With every slot busy, a newcomer cancels the oldest validation and is admitted at once.
    #[test]
    fn a_full_intake_cancels_the_oldest_validation() {
        let intake = Intake::new(2);
        let (a, b) = (intake.admit(), intake.admit());
        let c = intake.admit();
        assert!(cancelled(&a) && !cancelled(&b) && !cancelled(&c));
        assert_eq!(intake.in_flight(), 2);
        assert!(!intake.validated(&a, || panic!("a cancelled policy is not executed")));
    }
}
