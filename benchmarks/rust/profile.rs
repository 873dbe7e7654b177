//! Profile of one Newton iteration, piece by piece, in pure Rust (no Python boundary).
//!
//! For the default Fin-Ray finger (docs/scenes.md §1) with 0.8 N at node 2 and a list of
//! meshes (elements per segment), it times, each as the median of repeated runs:
//! - the full load-controlled solve from a built model (tol 1e-8, `--increments` steps
//!   (default 1), adaptive);
//! - one element sweep (internal force + tangent assembled into the fixed pattern);
//! - one numeric sparse LDLᵀ refactorization (symbolic part reused);
//! - one triangular solve;
//!   and reports the time per Newton iteration of the full solve (solve time / factorizations)
//!   against (sweep + refactorization) measured alone.
//!
//! Run: `cargo run --release --example profile -- [--increments N] [elems_per_segment ...]`
//! Output: one Markdown table row per mesh on stdout.

use std::time::Instant;

use finray_rs::control::load::{solve, LoadControl};
use finray_rs::control::Workspace;
use finray_rs::finray::{self, FinRayParams};
use finray_rs::Model;

#[path = "common/mod.rs"]
mod common;
use common::median_time;

fn finger(eps: usize) -> (Model, usize) {
    let mesh = finray::build(&FinRayParams {
        elems_per_segment: eps,
        ..Default::default()
    })
    .expect("default finger geometry is valid");
    let model = Model::new(mesh.model_spec()).expect("default finger model is valid");
    (model, mesh.contact_junctions[2])
}

fn main() {
    // `--increments N` (default 1); every other argument is a mesh (elements per segment).
    let raw: Vec<String> = std::env::args().skip(1).collect();
    let mut increments = 1;
    let mut trace = false;
    let mut solve_only = false;
    let mut args = Vec::new();
    let mut it = raw.iter();
    while let Some(a) = it.next() {
        if a == "--increments" {
            increments = it.next().and_then(|v| v.parse().ok()).unwrap_or(1);
        } else if a == "--solve-only" {
            solve_only = true;
        } else if a == "--trace" {
            trace = true;
        } else if let Ok(v) = a.parse::<usize>() {
            args.push(v);
        }
    }
    let meshes = if args.is_empty() {
        vec![1, 2, 4, 8, 16, 32]
    } else {
        args
    };
    println!("| elems/seg | elements | free dofs | nnz(L) | solve [ms] | iters | facts | per iter [µs] | sweep [µs] | refactor [µs] | tri-solve [µs] | per iter / (sweep+refactor) |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    if trace {
        for &eps in &meshes {
            trace_newton(eps);
        }
        return;
    }
    for eps in meshes {
        let (model, node2) = finger(eps);
        let mut loads = vec![[0.0; 3]; model.n_nodes()];
        loads[node2] = [0.8, 0.0, 0.0];
        let f = model.load_vector(&loads, &[]).expect("finite loads");
        let ctl = LoadControl {
            increments: Some(increments),
            ..Default::default()
        };
        let path = solve(&model, &f, &ctl).expect("the default finger converges");
        if solve_only {
            // For `perf record`: nothing but repeated solves for about 3 s.
            let t0 = Instant::now();
            let mut n = 0;
            while t0.elapsed().as_secs_f64() < 3.0 {
                std::hint::black_box(solve(&model, &f, &ctl).expect("converges"));
                n += 1;
            }
            println!(
                "{eps}: {n} solves, {:.3} ms each; cuts {}, iterations per step {:?}, load factors {:?}",
                3e3 / n as f64,
                path.n_cuts,
                path.iterations,
                path.load_factors
            );
            continue;
        }
        let t_solve = median_time(1.0, 2000, || {
            let p = solve(&model, &f, &ctl).expect("converges");
            std::hint::black_box(p);
        });
        let state = path.states.last().expect("a converged state").clone();
        let mut ws = Workspace::new(&model);
        let t_sweep = median_time(0.3, 2000, || {
            ws.assembled = false;
            ws.assemble(&state);
        });
        ws.assembled = false;
        ws.assemble(&state);
        let t_fact = median_time(0.3, 2000, || {
            ws.factorize().expect("converged tangent is regular");
        });
        ws.residual(1.0, &f, 1.0);
        let t_tri = median_time(0.3, 2000, || {
            std::hint::black_box(ws.correction());
        });
        let per_iter = t_solve / path.n_factorizations as f64;
        println!(
            "| {eps} | {} | {} | {} | {:.3} | {} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.2} |",
            model.n_elements(),
            model.n_free(),
            model.symbolic().factor_nnz(),
            t_solve * 1e3,
            path.n_iterations,
            path.n_factorizations,
            per_iter * 1e6,
            t_sweep * 1e6,
            t_fact * 1e6,
            t_tri * 1e6,
            per_iter / (t_sweep + t_fact),
        );
    }
}

/// `--trace`: plain Newton at the full load from the undeformed state (what a one-increment
/// solve does when no step is cut), timing each iteration's sweep, refactorization and
/// solve, to see whether some iterates cost more than the converged state's pieces.
fn trace_newton(eps: usize) {
    let (model, node2) = finger(eps);
    let mut loads = vec![[0.0; 3]; model.n_nodes()];
    loads[node2] = [0.8, 0.0, 0.0];
    let f = model.load_vector(&loads, &[]).expect("finite loads");
    let fnorm = f.iter().map(|v| v * v).sum::<f64>().sqrt();
    let t_ws = median_time(0.3, 2000, || {
        std::hint::black_box(Workspace::new(&model));
    });
    let t_ws_fact = median_time(0.3, 2000, || {
        let mut w = Workspace::new(&model);
        w.assemble(&vec![0.0; model.n_dofs()]);
        std::hint::black_box(w.factorize().is_ok());
    });
    println!(
        "elems/seg {eps}: Workspace::new {:.1} µs; new + first sweep + first refactor {:.1} µs",
        t_ws * 1e6,
        t_ws_fact * 1e6
    );
    let mut ws = Workspace::new(&model);
    let mut state = vec![0.0; model.n_dofs()];
    println!("elems/seg {eps}: iteration, residual, sweep [µs], refactor [µs], solve [µs], max |θ| [rad]");
    for it in 0..30 {
        let t = Instant::now();
        ws.assembled = false;
        ws.assemble(&state);
        let t_sweep = t.elapsed().as_secs_f64();
        let (r, scale) = ws.residual(1.0, &f, fnorm);
        let t = Instant::now();
        if ws.factorize().is_err() {
            println!("  {it}: singular");
            return;
        }
        let t_fact = t.elapsed().as_secs_f64();
        let t = Instant::now();
        ws.correction();
        let t_solve = t.elapsed().as_secs_f64();
        let max_theta = state
            .iter()
            .skip(2)
            .step_by(3)
            .fold(0.0f64, |m, v| m.max(v.abs()));
        println!(
            "  {it}: {:.2e}  {:.1}  {:.1}  {:.1}  {:.3}",
            r / scale,
            t_sweep * 1e6,
            t_fact * 1e6,
            t_solve * 1e6,
            max_theta
        );
        if r / scale < 1e-10 {
            break;
        }
        ws.apply_correction(&mut state);
    }
}
