//! Helpers shared by the Rust benchmark examples (included with `#[path]`; each example uses
//! what it needs).
#![allow(dead_code)]

use std::time::Instant;

use finray_rs::model::ModelSpec;
use finray_rs::Model;

/// A straight cantilever along x: L = 1, EI = 1, EA = `ea`, `n` elements, clamped at x = 0.
pub fn cantilever(n: usize, ea: f64) -> Model {
    let mut fixed = vec![[false; 3]; n + 1];
    fixed[0] = [true; 3];
    Model::new(ModelSpec {
        nodes: (0..=n).map(|i| [i as f64 / n as f64, 0.0]).collect(),
        elements: (0..n).map(|i| [i, i + 1]).collect(),
        e: vec![1.0; n],
        area: vec![ea; n],
        inertia: vec![1.0; n],
        fixed,
        releases: vec![],
    })
    .expect("a valid cantilever")
}

/// Median wall time [s] of `f` over enough repeats to fill ~`budget` seconds (3 to
/// `max_reps`).
pub fn median_time(budget: f64, max_reps: usize, mut f: impl FnMut()) -> f64 {
    let t0 = Instant::now();
    f();
    let first = t0.elapsed().as_secs_f64();
    let reps = ((budget / first.max(1e-9)) as usize).clamp(3, max_reps);
    let mut ts: Vec<f64> = (0..reps)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .collect();
    ts.sort_by(f64::total_cmp);
    ts[reps / 2]
}
