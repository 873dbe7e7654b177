//! A load-controlled solve of a long cantilever (docs/design.md, "Double-double tangents"):
//! L = 1, EI = 1, EA = `--ea` (default 1e4), n elements, clamped, tip load P = `--p` (default
//! 1, downwards) or an end moment (`--moment`), `--increments` (default 10). Prints time,
//! iterations, cuts, the largest residual and its bound, and the tip.
//!
//! Run: `cargo run --release --example dd_solve -- [--ea EA] [--p P] [--moment] n`

use std::time::Instant;

use finray_rs::control::load::{solve, LoadControl};

#[path = "common/mod.rs"]
mod common;
use common::cantilever;

fn main() {
    let mut args = std::env::args().skip(1);
    let (mut ea, mut p, mut moment, mut n, mut increments) = (1e4, 1.0, false, 0, 10);
    while let Some(a) = args.next() {
        let mut val = || {
            args.next()
                .and_then(|v| v.parse::<f64>().ok())
                .expect("a number")
        };
        match a.as_str() {
            "--ea" => ea = val(),
            "--p" => p = val(),
            "--increments" => increments = val() as usize,
            "--moment" => moment = true,
            _ => n = a.parse().expect("n"),
        }
    }
    let model = cantilever(n, ea);
    let mut fref = vec![0.0; model.n_dofs()];
    if moment {
        fref[3 * n + 2] = p;
    } else {
        fref[3 * n + 1] = -p;
    }
    let ctl = LoadControl {
        increments: Some(increments),
        ..Default::default()
    };
    let t = Instant::now();
    let res = solve(&model, &fref, &ctl);
    let seconds = t.elapsed().as_secs_f64();
    let path = match res {
        Ok(path) => path,
        Err(f) => {
            println!("failed after {seconds:.2} s: {}", f.error);
            f.path
        }
    };
    let worst =
        path.residuals
            .iter()
            .zip(&path.residual_bounds)
            .fold(
                (0.0f64, 0.0f64),
                |a, (&r, &b)| if r > a.0 { (r, b) } else { a },
            );
    let tip = &path.states[path.states.len() - 1][3 * n..];
    println!(
        "n = {n}: {seconds:.2} s, {} iterations, {} factorizations, {} cuts, {} states, \
         max residual {:.2e} (bound {:.2e}), extended {}, tip ({:.7}, {:.7}, {:.7})",
        path.n_iterations,
        path.n_factorizations,
        path.n_cuts,
        path.states.len(),
        worst.0,
        worst.1,
        path.extended_precision,
        tip[0],
        tip[1],
        tip[2]
    );
}
