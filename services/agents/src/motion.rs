//! The running DMP of an execution: the core's allocation-free stepper over either kind.

use dmp::{DiscreteDmp, Integrator, PeriodicDmp, Policy, StartState, Stepper, Weights};

/// A stepper over a discrete or a periodic DMP. Agents integrate with ABM (Adams-Bashforth-
/// Moulton, 4th order), the core's most accurate fixed-step method per derivative evaluation.
#[derive(Debug, Clone)]
pub enum Motion {
    Discrete(Stepper<DiscreteDmp>),
    Periodic(Stepper<PeriodicDmp>),
}

macro_rules! each {
    ($self:expr, $s:ident => $e:expr) => {
        match $self {
            Motion::Discrete($s) => $e,
            Motion::Periodic($s) => $e,
        }
    };
}

impl Motion {
    pub const INTEGRATOR: Integrator = Integrator::Abm4;

    pub fn new(policy: &Policy, dt: f64, start: &StartState) -> dmp::Result<Self> {
        Ok(match policy {
            Policy::Discrete(d) => {
                Motion::Discrete(Stepper::new(d.clone(), Self::INTEGRATOR, dt, start)?)
            }
            Policy::Periodic(p) => {
                Motion::Periodic(Stepper::new(p.clone(), Self::INTEGRATOR, dt, start)?)
            }
        })
    }

    pub fn step(&mut self) {
        each!(self, s => s.step())
    }

    pub fn time(&self) -> f64 {
        each!(self, s => s.time())
    }

    /// x for discrete movements, the phase angle phi for periodic ones.
    pub fn phase(&self) -> f64 {
        each!(self, s => s.phase())
    }

    pub fn position(&self) -> &[f64] {
        each!(self, s => s.position())
    }

    pub fn velocity(&self) -> &[f64] {
        each!(self, s => s.velocity())
    }

    pub fn set_goal(&mut self, goal: &[f64]) -> dmp::Result<()> {
        each!(self, s => s.set_goal(goal))
    }

    pub fn set_weights(&mut self, weights: Weights) -> dmp::Result<()> {
        each!(self, s => s.set_weights(weights))
    }
}
