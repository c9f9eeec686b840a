//! One coaching update: a 7-DOF teacher sample absorbed by a session (input checks, the
//! adaptive Fourier oscillator, finite differences, eq (4) targets, RLS of eqs 8-9 with N = 25,
//! the residual and the record). Target: at most 5 us.
//!
//! `cargo bench --workspace --bench update` (docs/coaching.md has the figures).

use divan::{Bencher, black_box};
use dmplab_coach::{Coaching, Settings};
use dmplab_proto::v1;
use std::f64::consts::PI;

fn main() {
    divan::main();
}

fn positions(t: f64, out: &mut [f64]) {
    let w = 2.0 * PI * 0.5;
    for (d, y) in out.iter_mut().enumerate() {
        let p = d as f64 * 0.7;
        *y = 0.3 * (w * t + p).sin() + 0.1 * (2.0 * w * t + 2.0 * p).cos() + 0.1 * d as f64;
    }
}

#[divan::bench]
fn coaching_update_7_dof_n25(bencher: Bencher) {
    let names: Vec<String> = (0..7).map(|d| format!("j{d}")).collect();
    let mut c = Coaching::new(Settings::DEFAULT, names, 100_000);
    let mut sample = v1::TeacherSample {
        positions: vec![0.0; 7],
        ..Default::default()
    };
    let dt = 0.001;
    let mut t = 0.0;
    // 20 s at 1 kHz: past the warm-up, Omega settled, the record at its steady size.
    for _ in 0..20_000 {
        t += dt;
        sample.time = t;
        positions(t, &mut sample.positions);
        c.absorb(&sample).unwrap();
    }
    assert!(c.usable(), "the estimate is usable before timing");
    bencher.bench_local(|| {
        t += dt;
        sample.time = t;
        positions(t, &mut sample.positions);
        black_box(c.absorb(black_box(&sample)).is_ok())
    });
}
