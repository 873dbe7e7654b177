//! Accuracy of the linear solve with the tangent of a long cantilever (docs/design.md,
//! "Double-double tangents"): L = 1, EI = 1, EA = 1e4, n elements, clamped at x = 0, a unit
//! transverse tip load at the undeformed state. The exact nodal answer of cubic elements is
//! w = x²(3 − x)/6, θ = x(2 − x)/2, u = 0; the max-norm error is printed for
//! - the float64 tangent factorized in float64 (AMD ordering),
//! - the float64 tangent factorized in double-double,
//! - the double-double tangent factorized in double-double,
//!
//! with the inertia (negative pivots; 0 is right) and the factorization time.
//!
//! Run: `cargo run --release --example chain_tangent -- 1000 10000 30000 100000 1000000`

use std::time::Instant;

use finray_rs::assembly::{assemble, assemble_with_floor_extended, assemble_with_floor_summed};
use finray_rs::linalg::Factorization;

#[path = "common/mod.rs"]
mod common;
use common::cantilever;

/// (tangent, factorization, high parts, low parts if double-double)
type Case<'a> = (&'a str, &'a str, &'a [f64], Option<&'a [f64]>);

fn main() {
    let sizes: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("sizes are element counts"))
        .collect();
    println!("| n | tangent | LDLᵀ | negative pivots | max error | factorization [s] |");
    println!("|---|---|---|---|---|---|");
    for n in sizes {
        let model = cantilever(n, 1e4);
        let state = vec![0.0; model.n_dofs()];
        let mut fint = vec![0.0; model.n_dofs()];
        let nnz = model.pattern().nnz();
        let mut values = vec![0.0; nnz];
        assemble(&model, &state, &mut fint, Some(&mut values));
        let (mut hi, mut lo) = (vec![0.0; nnz], vec![0.0; nnz]);
        assemble_with_floor_extended(&model, &state, &mut fint, &mut hi, &mut lo);
        let (mut shi, mut slo) = (vec![0.0; nnz], vec![0.0; nnz]);
        assemble_with_floor_summed(&model, &state, &mut fint, &mut shi, &mut slo);
        let zeros = vec![0.0; nnz];
        let fi = model.free_index();
        let mut rhs = vec![0.0; model.n_free()];
        rhs[fi[3 * n + 1]] = 1.0;
        let cases: [Case; 4] = [
            ("f64 elements, dd sums", "double-double", &shi, Some(&slo)),
            ("float64", "float64", &values, None),
            ("float64", "double-double", &values, Some(&zeros)),
            ("double-double", "double-double", &hi, Some(&lo)),
        ];
        for (tangent, ldlt, h, l) in cases {
            let mut f = Factorization::new(model.symbolic());
            let t = Instant::now();
            let inertia = match l {
                Some(l) => f.factorize_extended(h, l),
                None => f.factorize(h),
            };
            let seconds = t.elapsed().as_secs_f64();
            let Ok(inertia) = inertia else {
                println!("| {n} | {tangent} | {ldlt} | singular | | {seconds:.3} |");
                continue;
            };
            let mut x = rhs.clone();
            f.solve_in_place(&mut x);
            let mut err = 0.0f64;
            for i in 1..=n {
                let xi = i as f64 / n as f64;
                let w = xi * xi * (3.0 - xi) / 6.0;
                let th = xi * (2.0 - xi) / 2.0;
                err = err
                    .max(x[fi[3 * i]].abs())
                    .max((x[fi[3 * i + 1]] - w).abs())
                    .max((x[fi[3 * i + 2]] - th).abs());
            }
            println!(
                "| {n} | {tangent} | {ldlt} | {} | {err:.1e} | {seconds:.3} |",
                inertia.negative
            );
        }
    }
}
