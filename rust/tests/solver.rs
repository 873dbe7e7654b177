//! Newton solves on structures with exact answers (docs/scenes.md §2), and failure modes.

use finray_rs::control::load::{solve, LoadControl};
use finray_rs::finray::{self, FinRayParams};
use finray_rs::{Error, Model, ModelSpec};
use std::f64::consts::PI;

mod common;

/// Cantilever along +x, L = 1, EI = 1, EA = `ea`, clamped at node 0, `n` elements.
fn cantilever(n: usize, ea: f64) -> Model {
    inclined_cantilever(n, ea, 0.0, [0.0, 0.0])
}

fn tip_load(model: &Model, f: [f64; 3]) -> Vec<f64> {
    let n = model.n_nodes();
    let mut loads = vec![[0.0; 3]; n];
    loads[n - 1] = f;
    model.load_vector(&loads, &[]).unwrap()
}

#[test]
fn newton_cantilever_tip_load_matches_the_elastica() {
    // Bisshopp & Drucker (1945), PL²/EI = 1: w/L = −0.30172, u/L = −0.05643, θ = −0.46135.
    let model = cantilever(32, 1e7);
    let f = tip_load(&model, [0.0, -1.0, 0.0]);
    let path = solve(&model, &f, &LoadControl::default()).unwrap();
    let s = path.states.last().unwrap();
    let tip = &s[3 * 32..];
    assert!((tip[0] - -0.05643).abs() < 2e-5, "u = {}", tip[0]);
    assert!((tip[1] - -0.30172).abs() < 2e-5, "w = {}", tip[1]);
    assert!((tip[2] - -0.46135).abs() < 2e-5, "θ = {}", tip[2]);
    // Reactions balance the load: the root pushes up with P and carries P·(L + u_tip).
    let r = &path.reactions;
    assert!((r[1] - 1.0).abs() < 1e-8);
    assert!((r[2] - (1.0 + tip[0])).abs() < 1e-8, "root moment {}", r[2]);
    assert_eq!(*path.load_factors.last().unwrap(), 1.0);
}

#[test]
fn one_element_chain_under_end_moment_is_the_exact_polygon() {
    // Pure end moment: the chain is a regular polygon inscribed in the exact arc; the tip is
    // the arc's chord scaled by (m/2n)/sin(m/2n), m = ML/EI. Inextensible limit: EA large.
    for &(n, f) in &[(4usize, 0.25), (8, 0.5), (16, 0.75)] {
        // N = 0 under a pure moment, so the polygon is exact for any EA.
        let model = cantilever(n, 1e7);
        let m = f * 2.0 * PI;
        let fvec = tip_load(&model, [0.0, 0.0, m]);
        let path = solve(&model, &fvec, &LoadControl::default()).unwrap();
        let tip = &path.states.last().unwrap()[3 * n..];
        let r = 1.0 / m;
        let (u_arc, w_arc) = (r * m.sin() - 1.0, r * (1.0 - m.cos()));
        let scale = (m / (2.0 * n as f64)) / (m / (2.0 * n as f64)).sin();
        let (u_poly, w_poly) = ((1.0 + u_arc) * scale - 1.0, w_arc * scale);
        assert!(
            (tip[0] - u_poly).abs() < 1e-9,
            "n={n} f={f}: u {} vs {u_poly}",
            tip[0]
        );
        assert!(
            (tip[1] - w_poly).abs() < 1e-9,
            "n={n} f={f}: w {} vs {w_poly}",
            tip[1]
        );
        assert!((tip[2] - m).abs() < 1e-9);
    }
}

#[test]
fn end_moment_rolls_the_cantilever_into_two_full_turns() {
    let n = 40;
    let model = cantilever(n, 1e7);
    let m = 2.0 * 2.0 * PI;
    let fvec = tip_load(&model, [0.0, 0.0, m]);
    let ctl = LoadControl {
        increments: Some(8),
        ..Default::default()
    };
    let path = solve(&model, &fvec, &ctl).unwrap();
    let tip = &path.states.last().unwrap()[3 * n..];
    // Back at the root, rotated by 4π.
    assert!(
        (1.0 + tip[0]).abs() < 1e-9 && tip[1].abs() < 1e-9,
        "tip {tip:?}"
    );
    assert!((tip[2] - m).abs() < 1e-9);
}

#[test]
fn a_mechanism_is_reported_with_a_free_dof() {
    // Only a pin at node 0: the beam can rotate about it.
    let mut spec = ModelSpec {
        nodes: vec![[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]],
        elements: vec![[0, 1], [1, 2]],
        e: vec![1.0; 2],
        area: vec![1.0; 2],
        inertia: vec![1.0; 2],
        fixed: vec![[true, true, false], [false; 3], [false; 3]],
        releases: vec![],
    };
    let model = Model::new(spec.clone()).unwrap();
    let f = tip_load(&model, [0.0, -1.0, 0.0]);
    let err = solve(&model, &f, &LoadControl::default()).unwrap_err();
    assert!(
        matches!(err.error, Error::Mechanism { .. }),
        "{:?}",
        err.error
    );
    assert_eq!(err.path.states.len(), 1);
    // Clamping node 0 makes it a cantilever: no mechanism.
    spec.fixed[0] = [true; 3];
    let model = Model::new(spec).unwrap();
    assert!(solve(&model, &f, &LoadControl::default()).is_ok());
}

#[test]
fn a_failed_solve_keeps_its_converged_increments() {
    // A shallow two-bar truss (von Mises) snaps through at a load ~ EA (h/L)³ · 2/(3√3):
    // pushing far beyond it under load control must fail, keeping the stable part of the path.
    let (l, h) = (1.0, 0.1);
    let spec = ModelSpec {
        nodes: vec![[-l, 0.0], [0.0, h], [l, 0.0]],
        elements: vec![[0, 1], [1, 2]],
        e: vec![1.0; 2],
        area: vec![1.0; 2],
        inertia: vec![1e-7; 2],
        fixed: vec![[true; 3], [false; 3], [true; 3]],
        releases: vec![],
    };
    let model = Model::new(spec).unwrap();
    let f = model
        .load_vector(&[[0.0; 3], [0.0, -0.01, 0.0], [0.0; 3]], &[])
        .unwrap();
    let ctl = LoadControl {
        increments: Some(10),
        ..Default::default()
    };
    let err = solve(&model, &f, &ctl).unwrap_err();
    assert!(
        matches!(err.error, Error::Convergence(_)),
        "{:?}",
        err.error
    );
    let path = &err.path;
    assert!(path.states.len() >= 3, "kept {} states", path.states.len());
    assert_eq!(path.load_factors[0], 0.0);
    let last = *path.load_factors.last().unwrap();
    assert!(last > 0.0 && last < 1.0);
    for w in path.load_factors.windows(2) {
        assert!(w[1] > w[0]);
    }
}

#[test]
fn default_finray_solves_and_pushes_toward_the_back_side() {
    let mesh = finray::build(&FinRayParams::default()).unwrap();
    let model = Model::new(mesh.model_spec()).unwrap();
    let node2 = mesh.contact_junctions[2];
    let mut loads = vec![[0.0; 3]; mesh.nodes.len()];
    loads[node2] = [0.8, 0.0, 0.0];
    let f = model.load_vector(&loads, &[]).unwrap();
    let path = solve(&model, &f, &LoadControl::default()).unwrap();
    let s = path.states.last().unwrap();
    assert!(s[3 * node2] > 0.0);
    // Force equilibrium: applied + reactions = 0.
    let (mut sx, mut sy) = (0.8, 0.0);
    for k in 0..mesh.nodes.len() {
        sx += path.reactions[3 * k];
        sy += path.reactions[3 * k + 1];
    }
    assert!(sx.abs() < 1e-8 && sy.abs() < 1e-8, "{sx} {sy}");
}

/// Cantilever of length 1 from `origin` at angle `phi` to the x axis, EI = 1, EA = `ea`,
/// clamped at node 0, `n` elements.
fn inclined_cantilever(n: usize, ea: f64, phi: f64, origin: [f64; 2]) -> Model {
    let (s, c) = phi.sin_cos();
    let nodes = (0..=n)
        .map(|i| {
            let t = i as f64 / n as f64;
            [origin[0] + c * t, origin[1] + s * t]
        })
        .collect();
    let elements = (0..n).map(|i| [i, i + 1]).collect();
    let mut fixed = vec![[false; 3]; n + 1];
    fixed[0] = [true; 3];
    Model::new(ModelSpec {
        nodes,
        elements,
        e: vec![1.0; n],
        area: vec![ea; n],
        inertia: vec![1.0; n],
        fixed,
        releases: vec![],
    })
    .unwrap()
}

#[test]
fn tiny_tip_loads_give_the_linear_deflection() {
    // Linear beam theory: the tip moves P L³/(3EI) along a transverse tip load (exact at the
    // nodes for this element); a load far below any absolute round-off floor of the internal
    // forces (ε·EI/L0) must still give it, on horizontal and inclined members alike.
    let n = 16;
    for &phi in &[0.0, 0.5, PI / 2.0, 2.0] {
        for &ea in &[1e4, 1e7] {
            for &p in &[1e-3, 1e-12, 1e-20] {
                let model = inclined_cantilever(n, ea, phi, [0.3, -0.2]);
                let (s, c) = phi.sin_cos();
                let f = tip_load(&model, [-s * p, c * p, 0.0]);
                let ctl = LoadControl::default();
                let path = solve(&model, &f, &ctl).unwrap();
                let tip = &path.states.last().unwrap()[3 * n..];
                let along = -s * tip[0] + c * tip[1];
                let exact = p / 3.0;
                assert!(
                    (along / exact - 1.0).abs() < 1e-6,
                    "φ={phi} EA={ea} P={p}: deflection {along:e}, linear {exact:e}"
                );
                // the residual reached: at tol, or at the float64 floor of the axial
                // stretch, ε·(EA/L0)·|u| / P ≈ 5e-8 for EA = 1e7 (was 7.7e-2 accepted)
                let res = *path.residuals.last().unwrap();
                let floor = 4.0 * f64::EPSILON * ea * n as f64 / 3.0;
                assert!(
                    res <= ctl.newton.tol.max(floor),
                    "φ={phi} EA={ea} P={p}: residual {res:e}"
                );
            }
        }
    }
}

/// The perfect cantilever column's elastica at P L²/EI = `lam` (> π²/4): tip deflection δ/L =
/// 2k/K(k) with K(k)² = lam (Timoshenko & Gere §2.7), k by bisection.
fn elastica_deflection(lam: f64) -> f64 {
    let (mut lo, mut hi) = (0.0f64, 1.0 - 1e-15);
    for _ in 0..200 {
        let k = 0.5 * (lo + hi);
        let (kk, _) = common::ellip_ke(k);
        if kk * kk < lam {
            lo = k;
        } else {
            hi = k;
        }
    }
    let k = 0.5 * (lo + hi);
    2.0 * k / common::ellip_ke(k).0
}

#[test]
fn load_control_past_the_bifurcation_of_an_imperfect_column_stays_on_the_stable_branch() {
    // Imperfection: a lateral tip force 1e-3 · P. In one requested increment at 1.5 and 2
    // Pcr (Pcr = π²/4) Newton used to converge to the complementary, unstable branch
    // (δ/L = −0.0024, one negative eigenvalue). Now the step is cut and the stable branch
    // followed: δ/L within 1 % of the perfect elastica, no negative eigenvalue anywhere; with
    // fixed steps the solve raises instead.
    let n = 32;
    let model = common::column(n);
    for ratio in [1.5, 2.0] {
        let p = ratio * PI * PI / 4.0;
        let f = tip_load(&model, [-p, 1e-3 * p, 0.0]);
        let ctl = LoadControl {
            increments: Some(1),
            ..Default::default()
        };
        let path = solve(&model, &f, &ctl).unwrap();
        let w = path.states.last().unwrap()[3 * n + 1];
        let exact = elastica_deflection(p);
        assert!(
            (w / exact - 1.0).abs() < 1e-2,
            "P/Pcr = {ratio}: δ/L = {w}, elastica {exact}"
        );
        assert!(path.negative_pivots.iter().all(|k| *k == Some(0)));
        let fixed = LoadControl {
            adaptive: false,
            ..ctl
        };
        let err = solve(&model, &f, &fixed).unwrap_err();
        assert!(
            matches!(err.error, Error::CriticalPoint(_) | Error::Convergence(_)),
            "{}",
            err.error
        );
        assert_eq!(err.path.states.len(), 1);
    }
}

#[test]
fn one_fixed_step_to_a_full_turn_raises_instead_of_returning_whole_turns_off() {
    // End moment M L/EI = 2π in one fixed step used to return θ_tip = 4π; a tip load
    // PL²/EI = 20 rotations off by whole turns. Now a fixed step whose tangent predictor is
    // beyond max_predictor raises; the adaptive solve gives the exact polygon (tip back at
    // the root, θ_tip = 2π).
    for n in [4usize, 8, 16, 32] {
        let model = cantilever(n, 1e7);
        for load in [[0.0, 0.0, 2.0 * PI], [0.0, -20.0, 0.0], [0.0, -50.0, 0.0]] {
            let ctl = LoadControl {
                increments: Some(1),
                adaptive: false,
                ..Default::default()
            };
            let f = tip_load(&model, load);
            match solve(&model, &f, &ctl) {
                Err(err) => {
                    assert!(matches!(err.error, Error::Convergence(_)), "{}", err.error);
                    assert_eq!(err.path.states.len(), 1);
                }
                Ok(p) => panic!(
                    "n = {n}, {load:?}: returned θ_tip = {}",
                    p.states[1][3 * n + 2]
                ),
            }
        }
    }
    let n = 16;
    let model = cantilever(n, 1e7);
    let moment = tip_load(&model, [0.0, 0.0, 2.0 * PI]);
    let ctl = LoadControl {
        increments: Some(1),
        ..Default::default()
    };
    let path = solve(&model, &moment, &ctl).unwrap();
    let tip = &path.states.last().unwrap()[3 * n..];
    assert!(
        (tip[0] + 1.0).abs() < 1e-9 && tip[1].abs() < 1e-9,
        "{tip:?}"
    );
    assert!((tip[2] - 2.0 * PI).abs() < 1e-9, "θ = {}", tip[2]);
}

#[test]
fn a_failed_solve_reports_the_stored_negative_count_of_every_state() {
    // The partial path of a failed solve used to store −1 ("not computed") at its last
    // state while the message said 0: now every state has its count, and the message the
    // same number.
    let (l, h) = (1.0, 0.1);
    let model = Model::new(ModelSpec {
        nodes: vec![[-l, 0.0], [0.0, h], [l, 0.0]],
        elements: vec![[0, 1], [1, 2]],
        e: vec![1.0; 2],
        area: vec![1.0; 2],
        inertia: vec![1e-7; 2],
        fixed: vec![[true; 3], [false; 3], [true; 3]],
        releases: vec![],
    })
    .unwrap();
    let f = model
        .load_vector(&[[0.0; 3], [0.0, -0.01, 0.0], [0.0; 3]], &[])
        .unwrap();
    let err = solve(&model, &f, &LoadControl::default()).unwrap_err();
    assert!(err.path.negative_pivots.iter().all(|k| k.is_some()));
    let last = err.path.negative_pivots.last().unwrap().unwrap();
    let msg = err.error.to_string();
    assert!(
        msg.contains(&format!("has {last} negative tangent eigenvalue")),
        "{msg}"
    );
}

#[test]
fn work_is_bounded_by_named_errors() {
    let model = cantilever(8, 1e4);
    let f = tip_load(&model, [0.0, -1.0, 0.0]);
    // 10⁹ increments would store 10⁹ states: refused before any work.
    let huge = LoadControl {
        increments: Some(1_000_000_000),
        ..Default::default()
    };
    let err = solve(&model, &f, &huge).unwrap_err();
    assert!(matches!(err.error, Error::Budget(_)), "{}", err.error);
    // max_iter = 1 converges only tiny steps: the solve ends in a named error with at most
    // max_states states, instead of running away.
    let crawl = LoadControl {
        increments: None,
        max_states: 2_000,
        newton: finray_rs::control::NewtonOptions {
            max_iter: 1,
            ..Default::default()
        },
        ..Default::default()
    };
    let strong = tip_load(&model, [0.0, -5.0, 0.0]);
    match solve(&model, &strong, &crawl) {
        Ok(p) => assert!(p.states.len() <= 2_000),
        Err(e) => {
            assert!(
                matches!(e.error, Error::Budget(_) | Error::Convergence(_)),
                "{}",
                e.error
            );
            assert!(e.path.states.len() <= 2_000);
        }
    }
}

#[test]
fn a_loose_tol_disp_never_accepts_a_residual_far_above_the_tolerance() {
    // Portal frame of 4 elements, one fixed step, tol_disp = 1: a state with rotations of
    // 1e12 rad and relative residual 1.17 used to be accepted by the round-off rule. Now
    // every returned state is an equilibrium: the residual assembled independently here is
    // within the reported one, at most 1e-2 relative.
    let model = Model::new(ModelSpec {
        nodes: vec![[0.0, 0.0], [0.0, 1.0], [0.5, 1.0], [1.0, 1.0], [1.0, 0.0]],
        elements: vec![[0, 1], [1, 2], [2, 3], [3, 4]],
        e: vec![1.0; 4],
        area: vec![1e3; 4],
        inertia: vec![1.0; 4],
        fixed: vec![[true; 3], [false; 3], [false; 3], [false; 3], [true; 3]],
        releases: vec![],
    })
    .unwrap();
    for p in [1.0, 30.0, 1e3, 1e5] {
        let mut loads = vec![[0.0; 3]; 5];
        loads[2] = [0.3 * p, -p, 0.0];
        let f = model.load_vector(&loads, &[]).unwrap();
        let ctl = LoadControl {
            increments: Some(1),
            adaptive: false,
            newton: finray_rs::control::NewtonOptions {
                tol_disp: 1.0,
                ..Default::default()
            },
            ..Default::default()
        };
        if let Ok(path) = solve(&model, &f, &ctl) {
            let s = path.states.last().unwrap();
            let mut fint = vec![0.0; 15];
            finray_rs::assembly::assemble(&model, s, &mut fint, None);
            let (mut r2, mut f2) = (0.0, 0.0);
            for d in 0..15 {
                if !model.fixed()[d] {
                    r2 += (fint[d] - f[d]).powi(2);
                    f2 += f[d] * f[d];
                }
            }
            let rel = (r2 / f2).sqrt();
            assert!(rel <= 1e-2, "P = {p}: residual {rel:e}");
            assert!(s.iter().all(|v| v.abs() < 1e3), "P = {p}: {s:?}");
        }
    }
}

/// Load control (default options) of `cantilever(n, ea)` under a transverse tip force `p`
/// [N]: the path and the tip's final (u, w, θ).
fn tip_under_load(n: usize, ea: f64, p: f64) -> (finray_rs::Path, [f64; 3]) {
    let model = cantilever(n, ea);
    let f = tip_load(&model, [0.0, p, 0.0]);
    let path = solve(&model, &f, &LoadControl::default()).unwrap();
    let s = path.states.last().unwrap();
    let tip = [s[3 * n], s[3 * n + 1], s[3 * n + 2]];
    (path, tip)
}

#[test]
fn a_cut_step_converges_like_a_fresh_solve_of_the_same_load() {
    // PL²/EI = 1e6 used to fail on a cut step of 1.53 N that converges in 6 iterations as a
    // solve of its own: the cut step's residual was judged against the total load (1e6), so
    // its divergence test fired 1e6 times too early. Now it converges; the tip hangs along
    // the load: θ = −π/2, w = −L(1 + P/EA) and u = −L up to the root's bending boundary
    // layer of length √(EI/P) = 1e-3 L.
    let n = 32;
    let (path, tip) = tip_under_load(n, 1e7, -1e6);
    assert!((tip[2] + PI / 2.0).abs() < 1e-6, "θ = {}", tip[2]);
    assert!((tip[1] + 1.1).abs() < 2e-3, "w = {}", tip[1]);
    assert!((tip[0] + 1.0).abs() < 2e-3, "u = {}", tip[0]);
    assert!(path.negative_pivots.iter().all(|k| *k == Some(0)));
}

#[test]
fn a_ten_thousand_element_cantilever_is_solved_at_its_round_off_floor() {
    // L0 = 1e-4: the float64 floor of the residual is ~1.7e-2 of the load here (nodal
    // displacements stored to ε·|w| give chord rotations to ε·|w|/L0). The state is accepted
    // there, reported with that residual, and is the elastica (Bisshopp & Drucker, PL²/EI = 1:
    // w/L = −0.30172, u/L = −0.05643, θ = −0.46135).
    let n = 10_000;
    let (path, tip) = tip_under_load(n, 1e7, -1.0);
    assert!((tip[0] + 0.05643).abs() < 2e-5, "u = {}", tip[0]);
    assert!((tip[1] + 0.30172).abs() < 2e-5, "w = {}", tip[1]);
    assert!((tip[2] + 0.46135).abs() < 2e-5, "θ = {}", tip[2]);
    let worst = path.residuals.iter().fold(0.0f64, |a, &b| a.max(b));
    assert!(worst <= finray_rs::control::MIN_FLOOR_CAP, "{worst}");
}

#[test]
fn imperfect_column_under_load_control_never_returns_the_complementary_branch() {
    // The sweep: mesh × increments × load, 22 of 60 combinations used to return the
    // unstable complementary branch (δ/L < 0, one negative eigenvalue). Every returned state
    // must now be stable and on the imperfection's side, near the perfect elastica.
    let (mut solved, mut raised) = (0, 0);
    for n in [8usize, 16, 32] {
        let model = common::column(n);
        for incr in [Some(1), Some(2), Some(5), Some(10), None] {
            for ratio in [1.5, 2.0, 3.0, 4.0] {
                let p = ratio * PI * PI / 4.0;
                let f = tip_load(&model, [-p, 1e-3 * p, 0.0]);
                let ctl = LoadControl {
                    increments: incr,
                    ..Default::default()
                };
                let what = format!("n = {n}, increments {incr:?}, P/Pcr = {ratio}");
                match solve(&model, &f, &ctl) {
                    Ok(path) => {
                        let w = path.states.last().unwrap()[3 * n + 1];
                        let exact = elastica_deflection(p);
                        assert!((w / exact - 1.0).abs() < 2e-2, "{what}: δ/L {w}, {exact}");
                        assert!(path.negative_pivots.iter().all(|k| *k == Some(0)), "{what}");
                        solved += 1;
                    }
                    Err(e) => {
                        assert!(
                            matches!(e.error, Error::CriticalPoint(_) | Error::Convergence(_)),
                            "{what}: {}",
                            e.error
                        );
                        raised += 1;
                    }
                }
            }
        }
    }
    println!("imperfect column sweep: {solved} solved on the stable branch, {raised} raised");
}

#[test]
fn very_stiff_members_converge_to_the_elastica_not_just_to_a_pessimistic_floor() {
    // EA·L²/EI = 1e12 and 1e14: the float64 floor of the residual is near 1e-3..1e-1 of the
    // load, and the floor estimate is an upper bound, so a state is accepted there only once
    // Newton stops improving; stopping at the first iterate under the estimate left the tip
    // 1.3e-3 off at PL²/EI = 3. Reference: Bisshopp & Drucker, PL²/EI = 1.
    for ea in [1e12, 1e14] {
        let model = cantilever(32, ea);
        let f = tip_load(&model, [0.0, -1.0, 0.0]);
        let path = solve(&model, &f, &LoadControl::default()).unwrap();
        let tip = &path.states.last().unwrap()[3 * 32..];
        assert!((tip[0] + 0.05643).abs() < 2e-5, "EA={ea:e}: u = {}", tip[0]);
        assert!((tip[1] + 0.30172).abs() < 2e-5, "EA={ea:e}: w = {}", tip[1]);
        assert!((tip[2] + 0.46135).abs() < 2e-5, "EA={ea:e}: θ = {}", tip[2]);
    }
}
