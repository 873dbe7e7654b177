//! Path following through limit points, snap-back and bifurcations: the hard cases of
//! geometrically nonlinear frames, each against its published or exact answer.

use finray_rs::control::arclength::{self, ArcLengthControl};
use finray_rs::control::continuation::{CriticalKind, StopReason, Trace};
use finray_rs::control::critical::CriticalOptions;
use finray_rs::control::displacement::{self, DisplacementControl};
use finray_rs::control::load::{self, LoadControl};
use finray_rs::finray::{self, FinRayParams};
use finray_rs::{Error, Model, ModelSpec};
use std::f64::consts::PI;

mod common;
use common::*;

#[test]
fn elliptic_integrals_match_tabulated_values() {
    // Abramowitz & Stegun table 17.1: K(sin 45°) = 1.854074677, E(sin 45°) = 1.350643881.
    let (k, e) = ellip_ke(45f64.to_radians().sin());
    assert!((k - 1.854_074_677).abs() < 1e-9 && (e - 1.350_643_881).abs() < 1e-9);
}

#[test]
fn euler_column_bifurcates_at_pi_squared_over_four() {
    // Perfect column: the exact critical load is π²EI/(4L²) = 2.4674 (Euler); the
    // discretization error of the buckling load falls like 1/n².
    let exact = PI * PI / 4.0;
    let mut errors = vec![];
    for n in [8usize, 16, 32] {
        let m = column(n);
        let f = point_load(&m, n, [-1.0, 0.0, 0.0]);
        let ctl = ArcLengthControl {
            initial_load_step: 0.5,
            max_load_factor: 4.0,
            ..Default::default()
        };
        let t = arclength::solve(&m, &f, &ctl).unwrap();
        assert_eq!(t.critical.len(), 1, "n = {n}");
        let c = &t.critical[0];
        assert_eq!(c.kind, CriticalKind::Bifurcation);
        assert!(c.load_alignment < 1e-10);
        assert_eq!((c.negative_before, c.negative_after), (0, 1));
        // the buckling mode is lateral: the tip moves sideways, not along the axis
        let tip = &c.mode[3 * n..3 * n + 3];
        assert!(tip[1].abs() > 1e3 * tip[0].abs(), "mode {tip:?}");
        errors.push((c.load_factor - exact) / exact);
        // the path does land on the maximum load, past the bifurcation, on the straight branch
        assert_eq!(*t.path.load_factors.last().unwrap(), 4.0);
    }
    println!("Euler column buckling-load errors (n = 8, 16, 32): {errors:?}");
    assert!(errors.iter().all(|e| *e > 0.0 && *e < 4e-3));
    for w in errors.windows(2) {
        let ratio = w[0] / w[1];
        assert!(ratio > 3.5 && ratio < 4.5, "convergence ratio {ratio}");
    }
}

#[test]
fn imperfect_euler_column_follows_the_elastica() {
    // Lateral tip force 1e-4 · P as the imperfection: no critical point (the stable
    // symmetric bifurcation is smoothed out), and past buckling the load against the tip
    // rotation α follows the elastica of the cantilever column:
    // P L²/EI = K(k)², k = sin(α/2); tip deflection δ/L = 2k/K (Timoshenko & Gere §2.7).
    let n = 32;
    let m = column(n);
    let f = point_load(&m, n, [-1.0, 1e-4, 0.0]);
    // The default arc length scales with the initial (axial, tiny) linear response, no
    // measure of the post-buckling path: give one.
    let ctl = ArcLengthControl {
        arc_length: Some(0.02),
        max_load_factor: 9.0,
        max_steps: 400,
        ..Default::default()
    };
    let t = arclength::solve(&m, &f, &ctl).unwrap();
    assert!(t.critical.is_empty());
    assert!(t.path.negative_pivots.iter().all(|n| *n == Some(0)));
    // (the imperfection pushes the tip to +y, so |δ| is δ here)
    assert!(t.path.states.iter().all(|s| s[3 * n + 1] >= 0.0));
    let (worst, checked) = elastica_error(&t, n);
    println!(
        "imperfect column vs elastica: worst relative error {worst:.2e} over {checked} states"
    );
    assert!(checked >= 5);
    assert!(worst < 1e-3, "worst {worst}");
}

/// Lee's frame: column (0,0)-(0,120), beam (0,120)-(120,120), pinned at (0,0) and (120,120),
/// E = 720, A = 6, I = 2, downward load at 24 from the corner. `n` elements per 24.
fn lee_frame(n: usize) -> (Model, usize) {
    let f = polyline(
        &[[0.0, 0.0], [0.0, 120.0], [24.0, 120.0], [120.0, 120.0]],
        &[5 * n, n, 4 * n],
    );
    let load_node = 6 * n;
    let last = f.nodes.len() - 1;
    (
        model(&f, 720.0, 6.0, 2.0, &[(0, PIN), (last, PIN)]),
        load_node,
    )
}

fn lee_trace(n: usize, max_load: f64) -> (Trace, usize) {
    let (m, ln) = lee_frame(n);
    let f = point_load(&m, ln, [0.0, -1.0, 0.0]);
    let ctl = ArcLengthControl {
        initial_load_step: 0.2,
        max_load_factor: max_load,
        max_steps: 600,
        ..Default::default()
    };
    (arclength::solve(&m, &f, &ctl).unwrap(), ln)
}

#[test]
fn lee_frame_passes_both_limit_points_and_the_snap_back() {
    // Reference: the exact solution of the same (extensible, shear-rigid) rod, computed
    // independently by shooting (tests/reference.py, `ShootingFrame`; ODE tolerance 1e-12):
    // maximum 1.855673, minimum −0.941443 (inextensible, Lee et al. 1968's model: 1.855875,
    // −0.942129). The published curves themselves could not be retrieved here.
    // n = 2, 4, 8 elements per 24 (10, 20, 40 per member).
    const EXACT_MAX: f64 = 1.855_672_75;
    const EXACT_MIN: f64 = -0.941_443_16;
    let mut maxima = vec![];
    let mut minima = vec![];
    for n in [2usize, 4, 8] {
        let (t, ln) = lee_trace(n, 5.0);
        assert_eq!(t.stop, Some(StopReason::MaxLoadFactor));
        assert_eq!(*t.path.load_factors.last().unwrap(), 5.0);
        assert!(
            t.critical.len() >= 2,
            "n = {n}: {} critical points",
            t.critical.len()
        );
        let (c1, c2) = (&t.critical[0], &t.critical[1]);
        assert_eq!(c1.kind, CriticalKind::Limit);
        assert_eq!(c2.kind, CriticalKind::Limit);
        assert_eq!((c1.negative_before, c1.negative_after), (0, 1));
        assert_eq!((c2.negative_before, c2.negative_after), (1, 0));
        // The load factor passes through zero and goes negative between them.
        assert!(c2.load_factor < 0.0);
        let lmin = t
            .path
            .load_factors
            .iter()
            .cloned()
            .fold(f64::INFINITY, f64::min);
        assert!((lmin - c2.load_factor).abs() < 1e-3 * c1.load_factor);
        // Snap-back: the load point's downward displacement turns back (decreases) while
        // the load keeps falling, between the two limit points.
        let v: Vec<f64> = t.path.states.iter().map(|s| -s[3 * ln + 1]).collect();
        let lam = &t.path.load_factors;
        let turns_back =
            (1..v.len()).any(|i| v[i] < v[i - 1] && lam[i] < lam[i - 1] && lam[i] > c2.load_factor);
        assert!(
            turns_back,
            "n = {n}: no snap-back in the vertical displacement"
        );
        maxima.push(c1.load_factor);
        minima.push(c2.load_factor);
    }
    println!("Lee's frame limit loads: max {maxima:?}, min {minima:?}");
    // Measured relative errors, n = 2 / 4 / 8: max 5.5e-3 / 1.39e-3 / 3.5e-4, min 2.2e-2 /
    // 5.4e-3 / 1.35e-3: too stiff, falling 4× per mesh halving (O(h²)).
    let err_max: Vec<f64> = maxima.iter().map(|m| (m - EXACT_MAX) / EXACT_MAX).collect();
    let err_min: Vec<f64> = minima.iter().map(|m| (m - EXACT_MIN) / EXACT_MIN).collect();
    for e in [&err_max, &err_min] {
        assert!(e.iter().all(|x| *x > 0.0), "errors {e:?}");
        for w in e.windows(2) {
            assert!((3.7..4.3).contains(&(w[0] / w[1])), "errors {e:?}");
        }
    }
    assert!(err_max[2] < 4e-4 && err_min[2] < 1.5e-3);
}

#[test]
fn lee_frame_tangent_inertia_matches_dense_eigenvalues() {
    // Number of negative pivots of the LDLᵀ = number of negative eigenvalues (Sylvester),
    // checked against a dense symmetric eigensolver at every state of the path.
    let (m, _) = lee_frame(1);
    let (t, _) = lee_trace(1, 3.0);
    let free: Vec<usize> = (0..m.n_dofs())
        .filter(|&d| m.free_index()[d] != usize::MAX)
        .collect();
    let mut seen_negative = false;
    for (s, neg) in t.path.states.iter().zip(&t.path.negative_pivots) {
        let k = finray_rs::assembly::tangent_dense(&m, s);
        let nd = m.n_dofs();
        let kf =
            nalgebra::DMatrix::from_fn(free.len(), free.len(), |i, j| k[free[i] * nd + free[j]]);
        let eig = kf.symmetric_eigen().eigenvalues;
        let dense_neg = eig.iter().filter(|&&e| e < 0.0).count();
        assert_eq!(Some(dense_neg), *neg);
        seen_negative |= dense_neg > 0;
    }
    assert!(seen_negative);
}

#[test]
fn deep_arch_limit_load_matches_dadeppo_schmidt() {
    // R = 100, opening 215°, clamped-hinged, crown load, EI = 1e6, EA R²/EI = 1e6 (nearly
    // inextensible): DaDeppo & Schmidt (1975) limit load P R²/EI = 8.97, i.e. 897; the exact
    // rod by shooting (tests/reference.py, `ShootingFrame::circular_arch`) gives 897.2949
    // (inextensible 897.3090). Measured errors n = 20 / 40 / 80: 1.7e-2 / 4.2e-3 / 1.1e-3.
    const EXACT: f64 = 897.294_95;
    let mut limits = vec![];
    for n in [20usize, 40, 80] {
        let (m, crown) = arch(100.0, 107.5f64.to_radians(), n, 1e6, 100.0, 1.0, CLAMP, PIN);
        let f = point_load(&m, crown, [0.0, -1.0, 0.0]);
        let ctl = ArcLengthControl {
            initial_load_step: 100.0,
            max_load_factor: 2000.0,
            max_steps: 300,
            critical: CriticalOptions {
                max_critical: Some(1),
                ..Default::default()
            },
            ..Default::default()
        };
        let t = arclength::solve(&m, &f, &ctl).unwrap();
        assert_eq!(t.stop, Some(StopReason::CriticalPoints));
        let c = &t.critical[0];
        assert_eq!(c.kind, CriticalKind::Limit);
        limits.push(c.load_factor);
    }
    println!("deep arch limit loads (n = 20, 40, 80): {limits:?}");
    let extrap = limits[2] + (limits[2] - limits[1]) / 3.0;
    println!("extrapolated {extrap}");
    assert!((limits[2] - 897.0).abs() / 897.0 < 2e-3);
    let errors: Vec<f64> = limits.iter().map(|l| (l - EXACT) / EXACT).collect();
    for w in errors.windows(2) {
        assert!((3.8..4.2).contains(&(w[0] / w[1])), "errors {errors:?}");
    }
    assert!(errors[2] > 0.0 && errors[2] < 1.2e-3, "errors {errors:?}");
    assert!(
        (extrap - EXACT).abs() / EXACT < 2e-5,
        "extrapolated {extrap}"
    );
}

#[test]
fn deep_arch_post_limit_branch_is_traced_through_its_turning_points() {
    // Past the limit point the crown keeps moving down while the load falls and then rises
    // again (DaDeppo & Schmidt 1975, the post-limit branch): the path is followed without a
    // failure until the crown has gone down 1.5 R.
    let n = 40;
    let (m, crown) = arch(100.0, 107.5f64.to_radians(), n, 1e6, 100.0, 1.0, CLAMP, PIN);
    let f = point_load(&m, crown, [0.0, -1.0, 0.0]);
    let ctl = ArcLengthControl {
        initial_load_step: 100.0,
        max_load_factor: 5000.0,
        max_steps: 600,
        watch: Some((3 * crown + 1, 150.0)),
        ..Default::default()
    };
    let t = arclength::solve(&m, &f, &ctl).unwrap();
    assert_eq!(t.stop, Some(StopReason::Displacement));
    assert!(t.critical.len() >= 2);
    assert_eq!(t.critical[0].kind, CriticalKind::Limit);
    // after the first limit point the load factor falls well below it before rising again
    let lam = &t.path.load_factors;
    let i0 = t.critical[0].step;
    let lmin = lam[i0..].iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(lmin < 0.5 * t.critical[0].load_factor);
}

#[test]
fn shallow_arch_bifurcates_before_its_limit_point() {
    // Exact rod by shooting (tests/reference.py, `ShootingFrame::circular_arch`): bifurcation
    // at 65.678099, symmetric limit point at 73.063054. Measured errors n = 20 / 40 / 80:
    // bifurcation 7.5e-3 / 1.9e-3 / 4.7e-4, limit 1.3e-2 / 3.2e-3 / 8.0e-4.
    const EXACT_BIF: f64 = 65.678_099;
    const EXACT_LIMIT: f64 = 73.063_054;
    let mut bif = vec![];
    let mut lim = vec![];
    for n in [20usize, 40, 80] {
        let (m, crown) = shallow_arch(n, 10.0, 0.5);
        let f = point_load(&m, crown, [0.0, -1.0, 0.0]);
        let ctl = arc_to_critical(5.0, 1e4, 2);
        let t = arclength::solve(&m, &f, &ctl).unwrap();
        let (c1, c2) = (&t.critical[0], &t.critical[1]);
        assert_eq!(c1.kind, CriticalKind::Bifurcation, "n = {n}");
        assert_eq!(c2.kind, CriticalKind::Limit, "n = {n}");
        assert!(c1.load_factor < c2.load_factor);
        // the bifurcation mode is antisymmetric: the crown does not move vertically
        let big = c1.mode.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let mode_crown_v = c1.mode[3 * crown + 1].abs() / big;
        // (to 1e-4: near a bifurcation the antisymmetric stiffness vanishes, so round-off in
        // the residual grows into an asymmetry of the state; measured up to 1.2e-5 at n = 80)
        assert!(mode_crown_v < 1e-4, "crown v in mode {mode_crown_v}");
        assert!(c1.load_alignment < 1e-4);
        bif.push(c1.load_factor);
        lim.push(c2.load_factor);
        if n == 40 {
            // Load control to a load between the two used to pass the bifurcation unnoticed
            // (converging on the unstable symmetric branch, one negative eigenvalue). Now it
            // stops at the bifurcation with a named error, the stable path kept: its last
            // state lies just below the located bifurcation load, within the cut step.
            let target = 0.5 * (c1.load_factor + c2.load_factor);
            let fl: Vec<f64> = f.iter().map(|v| v * target).collect();
            let ctl = LoadControl::default();
            let err = load::solve(&m, &fl, &ctl).unwrap_err();
            assert!(
                matches!(err.error, Error::CriticalPoint(_)),
                "{}",
                err.error
            );
            let last = *err.path.load_factors.last().unwrap() * target;
            assert!(last < c1.load_factor, "{last} vs {}", c1.load_factor);
            assert!(c1.load_factor - last < 4.0 * ctl.min_step * target);
            assert!(err.path.negative_pivots.iter().all(|k| *k == Some(0)));
        }
    }
    println!("shallow arch bifurcation loads (n = 20, 40, 80): {bif:?}, limits {lim:?}");
    for (got, exact) in [(&bif, EXACT_BIF), (&lim, EXACT_LIMIT)] {
        let errors: Vec<f64> = got.iter().map(|l| (l - exact) / exact).collect();
        for w in errors.windows(2) {
            assert!((3.8..4.2).contains(&(w[0] / w[1])), "errors {errors:?}");
        }
        assert!(errors[2] > 0.0 && errors[2] < 1e-3, "errors {errors:?}");
    }
}

#[test]
fn shallow_arch_snaps_through_and_returns_to_stable_equilibria() {
    // A flatter arch (half-opening 5°) has no bifurcation: a symmetric limit point, the
    // unstable branch, a second limit point, then stable equilibria again (inverted arch).
    // Exact rod by shooting (tests/reference.py): limit points 45.270074 and 29.632633; at
    // n = 40 the element is within 4.0e-4 and 6.7e-4 of them.
    let (m, crown) = shallow_arch(40, 5.0, 0.5);
    let f = point_load(&m, crown, [0.0, -1.0, 0.0]);
    let rise = 100.0 * (1.0 - 5f64.to_radians().cos());
    let ctl = ArcLengthControl {
        initial_load_step: 2.0,
        max_load_factor: 1e4,
        watch: Some((3 * crown + 1, 2.2 * rise)),
        ..Default::default()
    };
    let t = arclength::solve(&m, &f, &ctl).unwrap();
    assert_eq!(t.stop, Some(StopReason::Displacement));
    assert_eq!(t.critical.len(), 2);
    let (c1, c2) = (&t.critical[0], &t.critical[1]);
    assert_eq!(
        (c1.kind, c2.kind),
        (CriticalKind::Limit, CriticalKind::Limit)
    );
    assert!(c2.load_factor < c1.load_factor);
    assert!((c1.load_factor / 45.270_074 - 1.0).abs() < 5e-4);
    assert!((c2.load_factor / 29.632_633 - 1.0).abs() < 8e-4);
    assert_eq!(*t.path.negative_pivots.last().unwrap(), Some(0));
    assert!(*t.path.load_factors.last().unwrap() > c1.load_factor);
    // Displacement control of the crown passes both limit points and agrees.
    let ctl = DisplacementControl {
        dof: 3 * crown + 1,
        target: -2.0 * rise,
        increments: 20,
        ..Default::default()
    };
    let d = displacement::solve(&m, &f, &ctl).unwrap();
    assert_eq!(d.critical.len(), 2);
    for (a, b) in d.critical.iter().zip(&t.critical) {
        assert_eq!(a.kind, b.kind);
        assert!(
            (a.load_factor - b.load_factor).abs() < 1e-6 * c1.load_factor,
            "{} vs {}",
            a.load_factor,
            b.load_factor
        );
    }
    let last = d.path.states.last().unwrap();
    assert!((last[3 * crown + 1] + 2.0 * rise).abs() < 1e-12 * rise);
}

#[test]
fn load_control_beyond_the_limit_point_says_so() {
    let (m, crown) = shallow_arch(20, 5.0, 0.5);
    let f = point_load(&m, crown, [0.0, -60.0, 0.0]);
    let err = load::solve(&m, &f, &LoadControl::default()).unwrap_err();
    match &err.error {
        Error::Convergence(msg) => assert!(msg.contains("limit point"), "{msg}"),
        e => panic!("{e:?}"),
    }
    assert!(err.path.states.len() > 1);
}

/// Cantilever along +x, L = 1, EI = 1, `n` elements.
fn cantilever(n: usize, ea: f64) -> Model {
    let f = polyline(&[[0.0, 0.0], [1.0, 0.0]], &[n]);
    model(&f, 1.0, ea, 1.0, &[(0, CLAMP)])
}

#[test]
fn arc_length_rolls_the_cantilever_into_two_full_turns() {
    // Pure end moment M: an n-element chain is a regular polygon inscribed in the exact arc
    // (radius EI/M), tip = exact arc's × (m/2n)/sin(m/2n), m = ML/EI; two full turns (f = 2)
    // and 1.75 turns, checked to round-off.
    for &(n, turns) in &[(16usize, 1.75), (40, 2.0)] {
        let model = cantilever(n, 1e7);
        let mm = turns * 2.0 * PI;
        let f = point_load(&model, n, [0.0, 0.0, mm]);
        let t = arclength::solve(&model, &f, &ArcLengthControl::default()).unwrap();
        assert_eq!(t.stop, Some(StopReason::MaxLoadFactor));
        assert!(t.critical.is_empty());
        let tip = &t.path.states.last().unwrap()[3 * n..];
        let r = 1.0 / mm;
        let (u_arc, w_arc) = (r * mm.sin() - 1.0, r * (1.0 - mm.cos()));
        let h = mm / (2.0 * n as f64);
        let scale = h / h.sin();
        let (u, w) = ((1.0 + u_arc) * scale - 1.0, w_arc * scale);
        assert!(
            (tip[0] - u).abs() < 1e-9 && (tip[1] - w).abs() < 1e-9,
            "{tip:?} vs {u} {w}"
        );
        assert!((tip[2] - mm).abs() < 1e-9);
    }
}

#[test]
fn slender_members_and_stiffness_contrasts_stay_accurate() {
    // EA L²/EI = 1e10: the small-load response is the linear cantilever's P L³/(3EI).
    let n = 8;
    let m = cantilever(n, 1e10);
    let f = point_load(&m, n, [0.0, -1e-6, 0.0]);
    let t = arclength::solve(&m, &f, &ArcLengthControl::default()).unwrap();
    let w = t.path.states.last().unwrap()[3 * n + 1];
    assert!((w / (-1e-6 / 3.0) - 1.0).abs() < 1e-6, "w = {w}");
    // EI contrast 1e6: root half EI = 1e6, tip half EI = 1; linear tip deflection
    // P [L2³/(3 EI2) + (L1³/3 + L1² L2 + L1 L2²)/EI1] (beam theory, L1 = L2 = 1/2).
    let fr = polyline(&[[0.0, 0.0], [1.0, 0.0]], &[8]);
    let mut fixed = vec![[false; 3]; 9];
    fixed[0] = CLAMP;
    let m = Model::new(ModelSpec {
        nodes: fr.nodes.clone(),
        elements: fr.elements.clone(),
        e: vec![1.0; 8],
        area: vec![1e7; 8],
        inertia: (0..8).map(|k| if k < 4 { 1e6 } else { 1.0 }).collect(),
        fixed,
        releases: vec![],
    })
    .unwrap();
    let p = 1e-6;
    let f = point_load(&m, 8, [0.0, -p, 0.0]);
    let t = arclength::solve(&m, &f, &ArcLengthControl::default()).unwrap();
    let w = t.path.states.last().unwrap()[3 * 8 + 1];
    let exact = -p * (0.125 / 3.0 + (0.125 / 3.0 + 0.125 + 0.125) / 1e6);
    assert!((w / exact - 1.0).abs() < 1e-5, "w = {w} vs {exact}");
}

fn finray_model(p: &FinRayParams) -> (Model, finray::FinRayMesh) {
    let mesh = finray::build(p).unwrap();
    let m = Model::new(mesh.model_spec()).unwrap();
    (m, mesh)
}

#[test]
fn finray_pushed_near_its_tip_collapses_at_a_located_critical_point() {
    // Default finger (docs/scenes.md §1), 1 N reference load at C4: the first critical point is
    // the maximum allowable force; the path is continued past it.
    let mut first = vec![];
    for eps in [4usize, 8, 16] {
        let (m, mesh) = finray_model(&FinRayParams {
            elems_per_segment: eps,
            ..Default::default()
        });
        let node = mesh.contact_junctions[4];
        let f = point_load(&m, node, [1.0, 0.0, 0.0]);
        let ctl = ArcLengthControl {
            initial_load_step: 0.1,
            max_load_factor: 100.0,
            max_steps: 80,
            watch: Some((3 * node, 0.072)),
            ..Default::default()
        };
        let t = arclength::solve(&m, &f, &ctl).unwrap();
        assert!(!t.critical.is_empty(), "eps = {eps}");
        let c = &t.critical[0];
        assert_eq!(c.kind, CriticalKind::Limit);
        assert_eq!(c.negative_before, 0);
        // the tangent at the located point is singular to the tolerance
        assert!(c.eigenvalue.abs() < 1e-6 * t.critical[0].load_factor.abs().max(1.0));
        // continued past it
        assert!(t.path.states.len() > c.step + 5);
        first.push((c.load_factor, c.state[3 * node], c.state[3 * node + 1]));
    }
    println!("Fin-Ray collapse at C4 (eps = 4, 8, 16): {first:?}");
    // Mesh convergence: the change shrinks ~4x per doubling; the eps = 16 value is within
    // 1 % of the extrapolated one (the default eps = 4 overestimates it by ~10 %).
    let (a, b, c) = (first[0].0, first[1].0, first[2].0);
    assert!(((b - c) / (a - b)).abs() < 0.35);
    let extrap = c + (c - b) / 3.0;
    println!("extrapolated {extrap}");
    assert!((c - extrap).abs() < 1e-2 * extrap);
}

#[test]
fn one_load_step_to_ten_converges_on_the_right_equilibrium() {
    // Load control asked for PL²/EI = 10 in one step (increments = None): the tangent
    // predictor of that step rotates the tip by 5 rad, from where Newton used to converge
    // to a looped equilibrium (tip rotation −7.7 rad). The predictor cap cuts the step;
    // the result equals the arc-length path landing on the same load, and is stable.
    let n = 32;
    let m = cantilever(n, 1e7);
    let f = point_load(&m, n, [0.0, -10.0, 0.0]);
    let ctl = LoadControl {
        increments: None,
        ..Default::default()
    };
    let p = load::solve(&m, &f, &ctl).unwrap();
    let t = arclength::solve(&m, &f, &ArcLengthControl::default()).unwrap();
    let a = p.states.last().unwrap();
    let b = t.path.states.last().unwrap();
    for d in 0..3 {
        assert!(
            (a[3 * n + d] - b[3 * n + d]).abs() < 1e-7,
            "dof {d}: {} vs {}",
            a[3 * n + d],
            b[3 * n + d]
        );
    }
    assert_eq!(*p.negative_pivots.last().unwrap(), Some(0));
    assert!(a[3 * n + 2] > -PI / 2.0);
}

#[test]
fn williams_toggle_snaps_through_at_the_exact_rod_limit_load() {
    // Williams (1964) toggle: two members from clamped supports (±12.943, 0) to the apex
    // (0, 0.386) in, section b = 0.753, h = 0.243 in, E = 10.3e6 psi, apex load. The
    // published curves could not be retrieved here; the reference is the exact rod solution
    // by shooting (tests/reference.py, `ShootingFrame`): snap-through load 33.8704 lb, then a
    // minimum of 31.2818 lb. Checked: a symmetric limit point (no bifurcation first),
    // second-order convergence to the exact load (measured errors n = 2 / 4 / 8:
    // 22.3 % / 5.27 % / 1.29 %), and the path continued to the far side (stable again).
    const EXACT: f64 = 33.870_385;
    let (b, h, e) = (0.753, 0.243, 10.3e6);
    let mut limits = vec![];
    for n in [2usize, 4, 8] {
        let f = polyline(&[[-12.943, 0.0], [0.0, 0.386], [12.943, 0.0]], &[n, n]);
        let last = f.nodes.len() - 1;
        let m = model(
            &f,
            e,
            b * h,
            b * h.powi(3) / 12.0,
            &[(0, CLAMP), (last, CLAMP)],
        );
        let fv = point_load(&m, n, [0.0, -1.0, 0.0]);
        let ctl = ArcLengthControl {
            initial_load_step: 2.0,
            max_load_factor: 1e4,
            watch: Some((3 * n + 1, 1.0)),
            ..Default::default()
        };
        let t = arclength::solve(&m, &fv, &ctl).unwrap();
        assert_eq!(t.stop, Some(StopReason::Displacement), "n = {n}");
        let c = &t.critical[0];
        assert_eq!(c.kind, CriticalKind::Limit);
        assert_eq!(*t.path.negative_pivots.last().unwrap(), Some(0));
        limits.push(c.load_factor);
    }
    println!("Williams toggle limit loads (n = 2, 4, 8 per member): {limits:?}");
    let errors: Vec<f64> = limits.iter().map(|l| (l - EXACT) / EXACT).collect();
    assert!(errors.iter().all(|e| *e > 0.0), "errors {errors:?}");
    for w in errors.windows(2) {
        assert!((3.9..4.4).contains(&(w[0] / w[1])), "errors {errors:?}");
    }
    assert!(errors[2] < 0.014, "errors {errors:?}");
}

#[test]
fn roorda_frame_buckles_at_its_exact_load_and_follows_the_falling_branch() {
    // Roorda's frame: column (0,0)-(0,1) pinned at the base, beam (0,1)-(1,1) pinned at its
    // far end, rigid corner, vertical corner load; EI = 1. Linear buckling of the
    // inextensible frame: the column, held against sway by the beam and elastically against
    // rotation (k = 3EI/L), buckles at P = z²EI/L² with tan z = 3z/(z² + 3), z = 3.72638,
    // P = 13.8859 (w = c₁ sin μx + c₃x, w(0) = w''(0) = w(L) = 0, EI w''(L) = −k w'(L)).
    // The bifurcation is asymmetric: the trace turns onto the falling half of the
    // secondary branch, so along the traced path it is a maximum of the load (a limit
    // point). Axial shortening acts as an imperfection ε ∝ 1/EA that lowers it by ∝ √ε
    // (Koiter: asymmetric bifurcations are imperfection-sensitive at order ½); at
    // EA L²/EI = 1e10 that is 6e-6 of the load.
    let (mut lo, mut hi) = (3.2f64, 4.4f64);
    for _ in 0..100 {
        let z = 0.5 * (lo + hi);
        if z.tan() - 3.0 * z / (z * z + 3.0) > 0.0 {
            hi = z;
        } else {
            lo = z;
        }
    }
    let exact = lo * lo;
    assert!((exact - 13.8859).abs() < 1e-4);
    let trace = |n: usize, area: f64| {
        let f = polyline(&[[0.0, 0.0], [0.0, 1.0], [1.0, 1.0]], &[n, n]);
        let m = model(&f, 1.0, area, 1.0, &[(0, PIN), (2 * n, PIN)]);
        let fv = point_load(&m, n, [0.0, -1.0, 0.0]);
        let ctl = ArcLengthControl {
            initial_load_step: 1.0,
            max_load_factor: 30.0,
            max_steps: 200,
            ..Default::default()
        };
        (arclength::solve(&m, &fv, &ctl).unwrap(), n)
    };
    let mut errors = vec![];
    for n in [8usize, 16, 32] {
        let (t, _) = trace(n, 1e10);
        let c = &t.critical[0];
        assert_eq!(c.kind, CriticalKind::Limit);
        assert_eq!((c.negative_before, c.negative_after), (0, 1));
        // reached in a few dozen steps with the default arc-length bounds (the first,
        // axial response is ~1e-10 of the post-buckling one: max_arc_length lets it grow)
        assert!(
            c.step < 60,
            "n = {n}: critical point after {} steps",
            c.step
        );
        // past it the load falls
        let after = &t.path.load_factors[c.step + 2..];
        assert!(after.iter().all(|l| *l < c.load_factor));
        errors.push((c.load_factor - exact) / exact);
    }
    println!("Roorda's frame buckling-load errors (n = 8, 16, 32 per member): {errors:?}");
    for w in errors.windows(2) {
        assert!((3.8..4.2).contains(&(w[0] / w[1])), "errors {errors:?}");
    }
    assert!(errors[2] > 0.0 && errors[2] < 1e-3);
    let extrap = (4.0 * errors[2] - errors[1]) / 3.0;
    assert!(extrap.abs() < 1e-4, "extrapolated error {extrap}");
    // Koiter's √ε: the drop below the nearly perfect frame's load grows by √10 per decade
    // of axial compliance (measured ratios 2.95, 3.11 at n = 16).
    let load = |area: f64| trace(16, area).0.critical[0].load_factor;
    let perfect = load(1e10);
    let drops: Vec<f64> = [1e5, 1e6, 1e7].iter().map(|a| perfect - load(*a)).collect();
    for w in drops.windows(2) {
        assert!((2.8..3.4).contains(&(w[0] / w[1])), "drops {drops:?}");
    }
}

#[test]
fn max_load_factor_below_a_crossed_bifurcation_lands_on_the_straight_column() {
    // Perfect column, critical load π²/4 ≈ 2.467 (n = 16: 2.4684). Asked for λmax below it
    // with a first step that jumps past it: the returned end is λmax on the primary
    // (straight, stable) path, where the closed form is u_tip = −λ L/EA, w_tip = 0.
    let n = 16;
    let m = column(n);
    let f = point_load(&m, n, [-1.0, 0.0, 0.0]);
    for lmax in [2.0, 2.2, 2.4, 2.46] {
        let ctl = ArcLengthControl {
            initial_load_step: 1.75,
            max_load_factor: lmax,
            ..Default::default()
        };
        let t = arclength::solve(&m, &f, &ctl).unwrap();
        assert_eq!(t.stop, Some(StopReason::MaxLoadFactor));
        let last = t.path.states.last().unwrap();
        let lam = *t.path.load_factors.last().unwrap();
        assert_eq!(lam, lmax, "λ = {lam}");
        assert_eq!(*t.path.negative_pivots.last().unwrap(), Some(0));
        assert!(t.critical.is_empty(), "{:?}", t.critical.len());
        assert!(
            (last[3 * n] + lmax / 1e7).abs() < 1e-12,
            "u {}",
            last[3 * n]
        );
        assert!(last[3 * n + 1].abs() < 1e-9, "w {}", last[3 * n + 1]);
        for l in &t.path.load_factors {
            assert!(*l <= lmax);
        }
    }
}

#[test]
fn max_load_factor_below_a_limit_point_is_not_overshot() {
    // Lee's frame (limit 1.8557 for the rod; n = 2 and 4 per 24: 1.866 / 1.858) asked for
    // 1.855, and the 215° arch (n = 40: limit 901.3) asked for 900, with first steps that
    // jump past the limit: the path ends at λmax on the stable primary path, no critical
    // point reported (it lies beyond λmax). Before: 1.8643 / 1.8659 / 1.8585 on the unstable
    // branch, or 1.855 again after two critical points; the arch 901.13.
    let mut cases = vec![];
    for n in [2usize, 4] {
        for step in [0.05, 0.1, 0.2, 1.0] {
            let (m, ln) = lee_frame(n);
            let f = point_load(&m, ln, [0.0, -1.0, 0.0]);
            cases.push((m, f, 1.855, step));
        }
    }
    let (am, crown) = arch(
        100.0,
        107.5f64.to_radians(),
        40,
        1e6,
        100.0,
        1.0,
        CLAMP,
        PIN,
    );
    let af = point_load(&am, crown, [0.0, -1.0, 0.0]);
    cases.push((am, af, 900.0, 300.0));
    for (model, load, lmax, step) in &cases {
        let ctl = ArcLengthControl {
            initial_load_step: *step,
            max_load_factor: *lmax,
            max_steps: 600,
            ..Default::default()
        };
        let t = arclength::solve(model, load, &ctl).unwrap();
        let what = format!("λmax {lmax}, step {step}");
        assert_eq!(t.stop, Some(StopReason::MaxLoadFactor), "{what}");
        assert_eq!(*t.path.load_factors.last().unwrap(), *lmax, "{what}");
        assert!(t.path.load_factors.iter().all(|l| l <= lmax), "{what}");
        assert!(t.critical.is_empty(), "{what}");
        assert!(
            t.path.negative_pivots.iter().all(|n| *n == Some(0)),
            "{what}"
        );
    }
}

#[test]
fn a_reference_load_whose_linear_response_overflows_is_a_named_error() {
    // A reference load of 1e200 used to run for minutes (s0 = inf, every step NaN).
    let m = column(8);
    let f = point_load(&m, 8, [0.0, -1e200, 0.0]);
    let t0 = std::time::Instant::now();
    let err = arclength::solve(&m, &f, &ArcLengthControl::default()).unwrap_err();
    assert!(matches!(err.error, Error::InvalidInput(_)), "{}", err.error);
    assert!(t0.elapsed().as_secs_f64() < 1.0);
}

#[test]
fn load_control_past_the_toggle_limit_point_raises_instead_of_returning_the_snapped_state() {
    // Williams' toggle (clamped), n = 4 per member: limit load 35.66 (arc length, checked
    // in williams_toggle_snaps_through_at_the_exact_rod_limit_load). Load control to 40 used
    // to return the post-snap state; the README says it raises beyond a limit point.
    let (b, h, e) = (0.753, 0.243, 10.3e6);
    let n = 4;
    let fr = polyline(&[[-12.943, 0.0], [0.0, 0.386], [12.943, 0.0]], &[n, n]);
    let last = fr.nodes.len() - 1;
    let m = model(
        &fr,
        e,
        b * h,
        b * h.powi(3) / 12.0,
        &[(0, CLAMP), (last, CLAMP)],
    );
    let fv = point_load(&m, n, [0.0, -1.0, 0.0]);
    let t = arclength::solve(&m, &fv, &arc_to_critical(2.0, 1e4, 1)).unwrap();
    let limit = t.critical[0].load_factor;
    for incr in [Some(1), Some(10), None] {
        let f40: Vec<f64> = fv.iter().map(|v| v * 40.0).collect();
        let ctl = LoadControl {
            increments: incr,
            ..Default::default()
        };
        match load::solve(&m, &f40, &ctl) {
            Ok(p) => panic!(
                "increments {incr:?}: returned apex w = {}",
                p.states.last().unwrap()[3 * n + 1]
            ),
            Err(err) => {
                assert!(
                    matches!(err.error, Error::CriticalPoint(_) | Error::Convergence(_)),
                    "{}",
                    err.error
                );
                let reached = *err.path.load_factors.last().unwrap() * 40.0;
                assert!(reached <= limit, "{reached} > {limit}");
            }
        }
    }
}

#[test]
fn displacement_control_of_a_dof_with_almost_no_linear_response_stays_on_the_path() {
    // The horizontal displacement of Lee's frame's loaded point (linear ratio u/v = 2.6e-4):
    // at 94 or 200 increments the steps used to take the λ < 0 root (a constraint root off
    // the path) and return "converged" paths with λ up to 8.6e4, or fail. Now a step far off
    // its tangent predictor in (Δu, Δλ) is cut: every increment count gives the same path,
    // whose maximum is the limit load (shooting, rod: 1.855673; this mesh 1.8659) and whose
    // minimum past the snap-back is −0.961 (rod −0.941443 + mesh error, arc length −0.9610).
    let (m, ln) = lee_frame(2);
    let f = point_load(&m, ln, [0.0, -1.0, 0.0]);
    let (t, _) = lee_trace(2, 2.5);
    let limit = t.critical[0].load_factor;
    for target in [40.0, 60.0, 90.0] {
        for incr in [94usize, 200, 2000] {
            let ctl = DisplacementControl {
                dof: 3 * ln,
                target,
                increments: incr,
                ..Default::default()
            };
            let tr = displacement::solve(&m, &f, &ctl).unwrap();
            let mx = tr
                .path
                .load_factors
                .iter()
                .cloned()
                .fold(f64::MIN, f64::max);
            let mn = tr
                .path
                .load_factors
                .iter()
                .cloned()
                .fold(f64::MAX, f64::min);
            let what = format!("target {target}, increments {incr}");
            assert!(mx <= 1.8660 && mx > 1.8650, "{what}: max {mx}");
            assert!(
                (mx - limit).abs() < 1e-4 * limit,
                "{what}: {mx} vs limit {limit}"
            );
            assert!(mn > -0.9620, "{what}: min {mn}");
        }
    }
}

#[test]
fn displacement_control_into_a_snap_back_raises_instead_of_jumping_branch() {
    // Lee's frame, v of the loaded point driven to −100 with 140 increments: v turns back at
    // −61.1 (snap-back). The solve used to jump branch there and report a spurious limit at
    // λ = −0.94 (the true minimum, −0.961 for this mesh, lies on the skipped loop). Now it
    // raises at the turning point, keeping the path up to it, whose only critical point is
    // the first limit (1.8659).
    let (m, ln) = lee_frame(2);
    let f = point_load(&m, ln, [0.0, -1.0, 0.0]);
    for incr in [140usize, 400] {
        let ctl = DisplacementControl {
            dof: 3 * ln + 1,
            target: -100.0,
            increments: incr,
            ..Default::default()
        };
        let err = displacement::solve(&m, &f, &ctl).unwrap_err();
        assert!(matches!(err.error, Error::Convergence(_)), "{}", err.error);
        assert!(err.error.to_string().contains("arc-length"));
        let v_last = err.trace.path.states.last().unwrap()[3 * ln + 1];
        assert!((v_last + 61.11).abs() < 0.05, "v = {v_last}");
        assert_eq!(err.trace.critical.len(), 1);
        let c = &err.trace.critical[0];
        assert_eq!(c.kind, CriticalKind::Limit);
        assert!((c.load_factor - 1.8659).abs() < 1e-3, "{}", c.load_factor);
    }
}

#[test]
fn nearly_inextensible_arch_minimum_is_a_limit_point_for_any_step() {
    // 215° arch, EA = 1e11, 20 elements: the load maximum and the minimum past collapse
    // (mode-load alignment 0.155 and 0.10) are limit points; with small arc steps the minimum
    // used to be reported as a bifurcation. A mode aligned with the load is never one.
    let (am, crown) = arch(100.0, 107.5f64.to_radians(), 20, 1e6, 1e5, 1.0, CLAMP, PIN);
    let af = point_load(&am, crown, [0.0, -1.0, 0.0]);
    for ds in [1e-3, 3e-4, 1e-4] {
        let ctl = ArcLengthControl {
            arc_length: Some(ds),
            max_arc_ratio: 1.0,
            max_arc_length: 0.002,
            max_load_factor: 1e4,
            max_steps: 20_000,
            critical: CriticalOptions {
                max_critical: Some(2),
                ..Default::default()
            },
            ..Default::default()
        };
        let t = arclength::solve(&am, &af, &ctl).unwrap();
        assert_eq!(t.critical.len(), 2, "ds = {ds}");
        for c in &t.critical {
            assert!(c.load_alignment > 0.05, "ds = {ds}: {}", c.load_alignment);
            assert_eq!(c.kind, CriticalKind::Limit, "ds = {ds}: {}", c.load_factor);
        }
        assert!(t.critical[1].load_factor < 0.0);
    }
}

#[test]
fn load_control_under_stiffness_contrast_costs_about_what_arc_length_does() {
    // Neighbouring elements alternate E 1 : c. Load control used to take 249 cuts at c = 1e2,
    // 24,378 cuts / 128,672 iterations at c = 1e4 and fail at 1e6: its divergence test
    // compared the residual after the tangent predictor (legitimately far above the load:
    // axial strains of the rotated stiff members) with the load itself. Target: within
    // 3× of arc length's iterations up to c = 1e8, and the same end state.
    let n = 32;
    let f = polyline(&[[0.0, 0.0], [1.0, 0.0]], &[n]);
    for c in [1e2, 1e4, 1e6, 1e8] {
        let e: Vec<f64> = (0..n).map(|k| if k % 2 == 0 { 1.0 } else { c }).collect();
        let mut fixed = vec![[false; 3]; n + 1];
        fixed[0] = [true; 3];
        let m = Model::new(ModelSpec {
            nodes: f.nodes.clone(),
            elements: f.elements.clone(),
            e,
            area: vec![1e4; n],
            inertia: vec![1.0; n],
            fixed,
            releases: vec![],
        })
        .unwrap();
        let fv = point_load(&m, n, [0.0, -3.0, 0.0]);
        let p = load::solve(&m, &fv, &LoadControl::default()).unwrap();
        let t = arclength::solve(&m, &fv, &ArcLengthControl::default()).unwrap();
        assert!(
            p.n_iterations <= 3 * t.path.n_iterations,
            "c = {c:e}: load {} vs arc {} iterations",
            p.n_iterations,
            t.path.n_iterations
        );
        let (a, b) = (p.states.last().unwrap(), t.path.states.last().unwrap());
        for d in 0..3 {
            assert!(
                (a[3 * n + d] - b[3 * n + d]).abs() < 1e-7,
                "c = {c:e}, dof {d}"
            );
        }
    }
}
