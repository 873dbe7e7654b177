//! Trace of the first load step of a long cantilever (docs/design.md, "Double-double
//! tangents"): per Newton iteration the relative residual, its float64 floor, the
//! negative-pivot count, the correction's weighted max-norm and the extreme axial forces.
//!
//! Run: `cargo run --release --example dd_steps -- [--ea EA] [--p P] [--lambda λ] [--moment] n`

use finray_rs::control::Workspace;

#[path = "common/mod.rs"]
mod common;
use common::cantilever;

fn main() {
    let mut args = std::env::args().skip(1);
    let (mut ea, mut p, mut lambda, mut moment, mut n, mut iters) = (1e4, 1.0, 0.1, false, 0, 12);
    let mut relax = false;
    let mut from = 0.0;
    while let Some(a) = args.next() {
        let mut val = || {
            args.next()
                .and_then(|v| v.parse::<f64>().ok())
                .expect("a number")
        };
        match a.as_str() {
            "--ea" => ea = val(),
            "--p" => p = val(),
            "--lambda" => lambda = val(),
            "--iters" => iters = val() as usize,
            "--moment" => moment = true,
            "--relax" => relax = true,
            "--from" => from = val(),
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
    let fref_norm = p;
    let mut ws = Workspace::new(&model);
    let mut state = vec![0.0; model.n_dofs()];
    // converge at the load factor `from` first (Newton with relaxation, steps of 0.1)
    let mut lam0 = 0.0;
    while lam0 < from - 1e-12 {
        lam0 = (lam0 + 0.1).min(from);
        for _ in 0..12 {
            ws.assemble(&state);
            ws.residual(lam0, &fref, fref_norm);
            ws.factorize().expect("stable");
            ws.correction();
            ws.apply_correction(&mut state);
            ws.relax_rotations(&mut state, lam0, &fref);
        }
    }
    println!(
        "| it | rel residual | floor rel | negative | correction | min N | max N | tip (u, w, θ) |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for it in 0..iters {
        ws.assemble(&state);
        let (r, scale) = ws.residual(lambda, &fref, fref_norm);
        let floor = ws.residual_floor(lambda, fref_norm) / scale;
        let mut worst = [(0.0f64, 0usize); 3];
        for (i, &g) in ws.free_dofs.iter().enumerate() {
            let v = ws.residual[i].abs();
            if v > worst[g % 3].0 {
                worst[g % 3] = (v, g / 3);
            }
        }
        if std::env::var("DD_DUMP").is_ok() {
            let bytes: Vec<u8> = state.iter().flat_map(|v| v.to_le_bytes()).collect();
            std::fs::write(format!("/tmp/s1a/state{it}.bin"), bytes).expect("dump");
            let rb: Vec<u8> = ws.residual.iter().flat_map(|v| v.to_le_bytes()).collect();
            std::fs::write(format!("/tmp/s1a/res{it}.bin"), rb).expect("dump");
        }
        eprintln!(
            "  max |R| (value, node) u {:?} w {:?} θ {:?}",
            worst[0], worst[1], worst[2]
        );
        let inertia = ws.factorize();
        let neg = match inertia {
            Ok(i) => format!("{}", i.negative),
            Err(e) => format!("{e:?}"),
        };
        let (mut nmin, mut nmax) = (f64::INFINITY, f64::NEG_INFINITY);
        for k in 0..n {
            let ls = model.local_state(k, &state);
            nmin = nmin.min(ls.n);
            nmax = nmax.max(ls.n);
        }
        if it == 0 && std::env::var("DD_LOADONLY").is_ok() {
            for (i, &g) in ws.free_dofs.clone().iter().enumerate() {
                ws.residual[i] = -(lambda - from) * fref[g];
            }
        }
        let c = if inertia.is_ok() {
            ws.correction().unwrap_or(f64::NAN)
        } else {
            f64::NAN
        };
        println!(
            "| {it} | {:.2e} | {floor:.1e} | {neg} | {c:.2e} | {nmin:.3e} | {nmax:.3e} | ({:.7}, {:.7}, {:.7}) |",
            r / scale,
            state[3 * n],
            state[3 * n + 1],
            state[3 * n + 2]
        );
        if inertia.is_err() {
            break;
        }
        ws.apply_correction(&mut state);
        if relax {
            ws.relax_rotations(&mut state, lambda, &fref);
        }
    }
    println!("extended: {:?}", ws.extended);
}
