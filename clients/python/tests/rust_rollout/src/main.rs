//! Reads a DMP and rollout settings as whitespace-separated `label value...` tokens on stdin (see
//! `clients/python/tests/conftest.py::rust_rollout`), integrates it with `dmp::rollout`, and prints
//! one line per sample: `t phase y[0..D] yd[0..D] ydd[0..D]` with full f64 precision.

use dmp::{
    DiscreteBasis, DiscreteDmp, Gains, Integrator, PeriodicBasis, PeriodicDmp, StartState, Weights,
    rollout,
};
use std::io::Read;

struct Tokens(std::vec::IntoIter<String>);

impl Tokens {
    fn word(&mut self) -> String {
        self.0.next().expect("unexpected end of input")
    }
    fn label(&mut self, expected: &str) {
        let w = self.word();
        assert_eq!(w, expected, "expected label {expected}");
    }
    fn num(&mut self) -> f64 {
        let w = self.word();
        w.parse().unwrap_or_else(|_| panic!("not a number: {w}"))
    }
    fn scalar(&mut self, label: &str) -> f64 {
        self.label(label);
        self.num()
    }
    /// `label n v1 .. vn`.
    fn vector(&mut self, label: &str) -> Vec<f64> {
        self.label(label);
        let n: usize = self.word().parse().expect("a count");
        (0..n).map(|_| self.num()).collect()
    }
}

fn main() {
    let mut input = String::new();
    std::io::stdin().read_to_string(&mut input).expect("stdin");
    let words: Vec<String> = input.split_whitespace().map(String::from).collect();
    let mut t = Tokens(words.into_iter());
    t.label("kind");
    let kind = t.word();
    t.label("integrator");
    let integrator = match t.word().as_str() {
        "euler" => Integrator::Euler,
        "rk4" => Integrator::Rk4,
        "abm4" => Integrator::Abm4,
        other => panic!("unknown integrator {other}"),
    };
    let dt = t.scalar("dt");
    let steps = t.scalar("steps") as usize;
    let g = t.vector("gains");
    let gains = Gains {
        alpha_z: g[0],
        beta_z: g[1],
        alpha_x: g[2],
    };
    let centers = t.vector("centers");
    let widths = t.vector("widths");
    let n = centers.len();
    let weights = Weights::from_dof_major(n, t.vector("weights")).expect("weights");
    let goal = t.vector("goal");
    let start = StartState {
        position: t.vector("position"),
        velocity: t.vector("velocity"),
    };
    let out = match kind.as_str() {
        "discrete" => {
            let tau = t.scalar("tau");
            let y0 = t.vector("y0");
            let basis = DiscreteBasis::from_parts(centers, widths).expect("basis");
            let dmp = DiscreteDmp::new(gains, basis, weights, goal, tau, y0).expect("dmp");
            rollout(dmp, integrator, dt, steps, &start)
        }
        "periodic" => {
            let omega = t.scalar("omega");
            let phi0 = t.scalar("phi0");
            let amplitude = t.scalar("amplitude");
            let basis = PeriodicBasis::from_parts(centers, widths, amplitude).expect("basis");
            let dmp = PeriodicDmp::new(gains, basis, weights, goal, omega, phi0).expect("dmp");
            rollout(dmp, integrator, dt, steps, &start)
        }
        other => panic!("unknown kind {other}"),
    }
    .expect("rollout");
    let mut text = String::new();
    for j in 0..out.len() {
        text.push_str(&format!("{:?} {:?}", out.times[j], out.phases[j]));
        for v in out
            .position(j)
            .iter()
            .chain(out.velocity(j))
            .chain(out.acceleration(j))
        {
            text.push_str(&format!(" {v:?}"));
        }
        text.push('\n');
    }
    print!("{text}");
}
