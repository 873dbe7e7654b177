//! Profile of one double-double Newton iteration on a long cantilever (docs/design.md,
//! "Double-double tangents"): L = 1, EI = 1, EA = `--ea` (default 1e4), n elements, clamped,
//! at the deformed state of an end moment M = EI/L (the exact polygon of the discrete model).
//! Times, as medians of repeated runs: the float64 and the double-double assembly (internal
//! force and tangent), the numeric LDLᵀ in float64 and in double-double (the symbolic analysis
//! is reused), and one solve with each.
//!
//! Run: `cargo run --release --example dd_profile -- [--ea EA] n ...`

use finray_rs::assembly::{assemble_with_floor, assemble_with_floor_extended};
use finray_rs::linalg::Factorization;

#[path = "common/mod.rs"]
mod common;
use common::{cantilever, median_time};

fn main() {
    let mut args = std::env::args().skip(1).peekable();
    let mut ea = 1e4;
    let mut sizes = vec![];
    while let Some(a) = args.next() {
        if a == "--ea" {
            ea = args.next().and_then(|v| v.parse().ok()).expect("--ea EA");
        } else {
            sizes.push(a.parse::<usize>().expect("sizes are element counts"));
        }
    }
    println!(
        "| n | assembly f64 [ms] | assembly dd [ms] | LDLᵀ f64 [ms] | LDLᵀ dd [ms] | solve f64 [ms] | solve dd [ms] |"
    );
    println!("|---|---|---|---|---|---|---|");
    for n in sizes {
        let model = cantilever(n, ea);
        // the discrete model's exact state under M = EI/L: node i at angle i·h on the polygon
        let h = 1.0 / n as f64;
        let mut state = vec![0.0; model.n_dofs()];
        let (mut x, mut w) = (0.0, 0.0);
        for i in 1..=n {
            let a = (i as f64 - 0.5) * h;
            x += h * a.cos();
            w += h * a.sin();
            state[3 * i] = x - i as f64 * h;
            state[3 * i + 1] = w;
            state[3 * i + 2] = i as f64 * h;
        }
        let nnz = model.pattern().nnz();
        let mut fint = vec![0.0; model.n_dofs()];
        let (mut hi, mut lo) = (vec![0.0; nnz], vec![0.0; nnz]);
        let budget = 2.0;
        let t_asm = median_time(budget, 200, || {
            assemble_with_floor(&model, &state, &mut fint, &mut hi);
        });
        let values = hi.clone();
        let t_asm_dd = median_time(budget, 200, || {
            assemble_with_floor_extended(&model, &state, &mut fint, &mut hi, &mut lo);
        });
        let mut f = Factorization::new(model.symbolic());
        let t_f = median_time(budget, 200, || {
            f.factorize(&values).expect("positive definite");
        });
        let mut rhs = vec![1.0; model.n_free()];
        let t_s = median_time(budget, 200, || f.solve_in_place(&mut rhs));
        let t_fd = median_time(budget, 200, || {
            f.factorize_extended(&hi, &lo).expect("positive definite");
        });
        let t_sd = median_time(budget, 200, || f.solve_in_place(&mut rhs));
        let ms = 1e3;
        println!(
            "| {n} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} |",
            t_asm * ms,
            t_asm_dd * ms,
            t_f * ms,
            t_fd * ms,
            t_s * ms,
            t_sd * ms
        );
    }
}
