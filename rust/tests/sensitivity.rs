//! Exact design sensitivities against central finite differences of the forward solve
//! (load control for displacements, the arc-length trace and critical-point location for
//! critical loads), on pseudo-random Fin-Ray designs and on Euler's column.

use finray_rs::control::continuation::CriticalKind;
use finray_rs::finray::{Connection, FinRayParams};
use finray_rs::model::{Model, ModelSpec};
use finray_rs::sensitivity::finray_design::{DesignValues, FinRayDesign, Variable};
use finray_rs::sensitivity::quantities::{
    critical_load_gradient, first_critical_point, node_sensitivity, solve_state, Adjoint,
};
use finray_rs::sensitivity::DesignField;

/// xorshift64*: reproducible pseudo-random numbers in [0, 1).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.next()
    }
}

/// A random design: k in 2..=4, either connection, thicknesses 0.8–1.3 mm per member, rib
/// heights moved up to 15 % of their spacing, top angle 25–40°, inclination −8..8°.
fn random_design(rng: &mut Rng) -> (FinRayDesign, DesignValues) {
    let k = 2 + (rng.next() * 3.0) as usize;
    let p = FinRayParams {
        n_crossbeams: k,
        connection: if rng.next() < 0.5 {
            Connection::Rigid
        } else {
            Connection::Simple
        },
        top_angle: Some(0.5),
        elems_per_segment: 4,
        ..FinRayParams::default()
    };
    let d = FinRayDesign::new(&p).unwrap();
    let mut v = d.initial_values();
    v.h_contact = rng.range(0.8e-3, 1.3e-3);
    v.h_back = rng.range(0.8e-3, 1.3e-3);
    let gap = p.height / (k as f64 + 1.0);
    for j in 0..k {
        v.h_ribs[j] = rng.range(0.8e-3, 1.3e-3);
        v.rib_heights[j] += rng.range(-0.15, 0.15) * gap;
    }
    v.top_angle = rng.range(25f64, 40.0).to_radians();
    v.inclination = rng.range(-8f64, 8.0).to_radians();
    (d, v)
}

/// Step of the central difference for a variable: 1e-5 of its typical size.
fn step(var: Variable, v: &DesignValues) -> f64 {
    match var {
        Variable::HContact | Variable::HBack | Variable::HRib(_) => 1e-5 * v.get(var),
        Variable::RibHeight(_) => 1e-7,
        Variable::TopAngle | Variable::Inclination => 1e-5,
    }
}

/// Scaled agreement: each derivative times its variable's typical size, compared relative to
/// the largest of them (derivatives of variables with other units are not comparable raw).
fn assert_agree(
    what: &str,
    vars: &[Variable],
    v: &DesignValues,
    exact: &[f64],
    fd: &[f64],
    rtol: f64,
) {
    let scale = |var: Variable| step(var, v) * 1e5;
    let big = vars
        .iter()
        .zip(fd)
        .map(|(&var, f)| (f * scale(var)).abs())
        .fold(0.0, f64::max);
    assert!(big > 0.0, "{what}: all finite differences vanish");
    for ((&var, &e), &f) in vars.iter().zip(exact).zip(fd) {
        let s = scale(var);
        let err = ((e - f) * s).abs();
        let denom = (f * s).abs().max(1e-3 * big);
        assert!(
            err <= rtol * denom,
            "{what}: d/d{} exact {e:e} vs central difference {f:e} (relative {:e})",
            var.name(),
            err / denom
        );
    }
}

fn point_load(model: &Model, node: usize, force: f64) -> Vec<f64> {
    let mut f = vec![0.0; model.n_dofs()];
    f[3 * node] = force;
    f
}

#[test]
fn compliance_gradient_equals_central_differences_on_random_designs() {
    let mut rng = Rng(0x5eed_1234_abcd);
    for case in 0..4 {
        let (d, v) = random_design(&mut rng);
        let k = d.n_crossbeams();
        let i = 1 + (rng.next() * k as f64) as usize;
        let vars = d.all_variables();
        let node = d.mesh(&v).unwrap().contact_junctions[i];
        let force = 0.4;
        let model = d.model(&v).unwrap();
        let state = solve_state(&model, &point_load(&model, node, force)).unwrap();
        let mut adj = Adjoint::new(&model, &state).unwrap();
        let fields = d.fields(&v, &vars).unwrap();
        let ns = node_sensitivity(&mut adj, node, &fields).unwrap();
        let (mag, grad) = ns.magnitude();
        let compliance = |vals: &DesignValues| {
            let m = d.model(vals).unwrap();
            let s = solve_state(&m, &point_load(&m, node, force)).unwrap();
            s[3 * node].hypot(s[3 * node + 1]) / force
        };
        assert!((compliance(&v) - mag / force).abs() < 1e-14);
        let fd: Vec<f64> = vars
            .iter()
            .map(|&var| {
                let h = step(var, &v);
                let (mut vp, mut vm) = (v.clone(), v.clone());
                vp.set(var, v.get(var) + h);
                vm.set(var, v.get(var) - h);
                (compliance(&vp) - compliance(&vm)) / (2.0 * h)
            })
            .collect();
        let exact: Vec<f64> = grad.iter().map(|g| g / force).collect();
        assert_agree(
            &format!("case {case} (k={k}, node {i}) compliance"),
            &vars,
            &v,
            &exact,
            &fd,
            1e-6,
        );
        // every component of the node's displacement, not only the magnitude
        for c in 0..3 {
            let comp: Vec<f64> = ns.gradient.iter().map(|g| g[c]).collect();
            let fdc: Vec<f64> = vars
                .iter()
                .map(|&var| {
                    let h = step(var, &v);
                    let at = |x: f64| {
                        let mut vv = v.clone();
                        vv.set(var, x);
                        let m = d.model(&vv).unwrap();
                        solve_state(&m, &point_load(&m, node, force)).unwrap()[3 * node + c]
                    };
                    (at(v.get(var) + h) - at(v.get(var) - h)) / (2.0 * h)
                })
                .collect();
            assert_agree(
                &format!("case {case} dof {c}"),
                &vars,
                &v,
                &comp,
                &fdc,
                1e-6,
            );
        }
    }
}

#[test]
fn limit_load_gradient_equals_central_differences_on_random_designs() {
    let mut rng = Rng(0xc0ff_ee00_1111);
    let mut checked = 0;
    for case in 0..3 {
        let (d, v) = random_design(&mut rng);
        let k = d.n_crossbeams();
        let i = 1 + (rng.next() * k as f64) as usize;
        let height = d.params().height;
        let vars = d.all_variables();
        let critical = |vals: &DesignValues| {
            let mesh = d.mesh(vals).unwrap();
            let node = mesh.contact_junctions[i];
            let m = Model::new(mesh.model_spec()).unwrap();
            let f = point_load(&m, node, 1.0);
            let (cp, _) =
                first_critical_point(&m, &f, 100.0, Some((3 * node, height)), 1e-12).unwrap();
            (m, f, cp)
        };
        let (model, f, cp) = critical(&v);
        let Some(cp) = cp else { continue };
        assert_eq!(cp.kind, CriticalKind::Limit, "case {case}");
        let fields = d.fields(&v, &vars).unwrap();
        let s = critical_load_gradient(&model, &f, &cp, &fields, None).unwrap();
        // Richardson extrapolation of central differences (steps 20 and 40 times `step`):
        // the located point's small location error would swamp tiny steps, and λc curves
        // strongly in the rib heights (the O(h²) error of one central difference at
        // h = 1e-5 m is ~3e-4 relative).
        let fd: Vec<f64> = vars
            .iter()
            .map(|&var| {
                let at = |x: f64| {
                    let mut vv = v.clone();
                    vv.set(var, x);
                    critical(&vv).2.expect("critical point nearby").load_factor
                };
                let central = |h: f64| (at(v.get(var) + h) - at(v.get(var) - h)) / (2.0 * h);
                let h = 20.0 * step(var, &v);
                (4.0 * central(h) - central(2.0 * h)) / 3.0
            })
            .collect();
        assert_agree(
            &format!("case {case} (k={k}, node {i}) limit load"),
            &vars,
            &v,
            &s.gradient,
            &fd,
            1e-6,
        );
        checked += 1;
    }
    assert!(checked >= 2, "only {checked} designs had a critical point");
}

/// Euler's column (clamped base, free top, axial dead load): a symmetric bifurcation with
/// φᵀF = 0; variables: a common scale of EI, of EA, and the column length.
#[test]
fn bifurcation_load_gradient_equals_central_differences_on_a_column() {
    let n = 12;
    let build = |length: f64, ei: f64, ea: f64| {
        let nodes: Vec<[f64; 2]> = (0..=n)
            .map(|i| [0.0, length * i as f64 / n as f64])
            .collect();
        let elements: Vec<[usize; 2]> = (0..n).map(|i| [i, i + 1]).collect();
        let mut fixed = vec![[false; 3]; n + 1];
        fixed[0] = [true; 3];
        Model::new(ModelSpec {
            nodes,
            elements,
            e: vec![1.0; n],
            area: vec![ea; n],
            inertia: vec![ei; n],
            fixed,
            releases: vec![],
        })
        .unwrap()
    };
    let (l, ei, ea) = (1.0, 2.0, 1e3);
    let critical = |l: f64, ei: f64, ea: f64| {
        let m = build(l, ei, ea);
        let mut f = vec![0.0; m.n_dofs()];
        f[3 * n + 1] = -1.0;
        let (cp, _) = first_critical_point(&m, &f, 100.0, None, 1e-13).unwrap();
        (m, f, cp.expect("the column buckles"))
    };
    let (model, f, cp) = critical(l, ei, ea);
    assert_eq!(cp.kind, CriticalKind::Bifurcation);
    // Euler: P = π² EI / (4 L²) for the discretized column to O(h²)
    let euler = std::f64::consts::PI.powi(2) * ei / (4.0 * l * l);
    assert!(
        (cp.load_factor - euler).abs() < 1e-2 * euler,
        "{} vs {euler}",
        cp.load_factor
    );
    let nn = model.n_nodes();
    let mut f_ei = DesignField::zero("ei", nn, n);
    f_ei.dei = vec![1.0; n];
    let mut f_ea = DesignField::zero("ea", nn, n);
    f_ea.dea = vec![1.0; n];
    let mut f_l = DesignField::zero("length", nn, n);
    for (i, d) in f_l.dx.iter_mut().enumerate() {
        *d = [0.0, i as f64 / n as f64];
    }
    let s = critical_load_gradient(&model, &f, &cp, &[f_ei, f_ea, f_l], None).unwrap();
    assert!(
        s.symmetry_breaking.iter().all(|&b| b < 1e-8),
        "{:?}",
        s.symmetry_breaking
    );
    // The located bifurcation carries a location error (its eigenvalue is not exactly 0)
    // that a tiny step would amplify: Richardson extrapolation of central differences with
    // steps 4e-3 and 2e-3 (error O(h⁴) ≈ 1e-10 relative).
    let central = |g: &dyn Fn(f64) -> f64, h: f64| (g(1.0 + h) - g(1.0 - h)) / (2.0 * h);
    let richardson = |g: &dyn Fn(f64) -> f64| (4.0 * central(g, 2e-3) - central(g, 4e-3)) / 3.0;
    let fd = [
        richardson(&|s| critical(l, ei * s, ea).2.load_factor) / ei,
        richardson(&|s| critical(l, ei, ea * s).2.load_factor) / ea,
        richardson(&|s| critical(l * s, ei, ea).2.load_factor) / l,
    ];
    for (name, (e, d), scale) in [("EI", ei), ("EA", ea), ("L", l)]
        .iter()
        .zip(s.gradient.iter().zip(&fd))
        .map(|((nm, sc), g)| (nm, g, sc))
    {
        let big = (d * scale).abs().max(1e-6 * cp.load_factor);
        assert!(
            ((e - d) * scale).abs() <= 1e-6 * big,
            "d lambda_c/d{name}: exact {e:e} vs central difference {d:e}"
        );
    }
    // exact identities of λc = EA·g(EI/(EA L²)): EI λ_EI + EA λ_EA = λc, L λ_L = −2 EI λ_EI
    let lc = cp.load_factor;
    let g = &s.gradient;
    assert!((ei * g[0] + ea * g[1] - lc).abs() < 1e-9 * lc, "{g:?}");
    assert!((l * g[2] + 2.0 * ei * g[0]).abs() < 1e-9 * lc, "{g:?}");
}

/// The grid's optimum (k = 2, top angle 40°, inclination −10°, rigid, 0.8 mm): under a force
/// at junction 2 its members touch (at ≈ 1.78 N) before any critical point. The gradient of
/// that self-contact load against central differences of its value found independently:
/// bisection on load-controlled solves from the unloaded state, judged by
/// `contact::selfcheck::SelfContactCheck`.
#[test]
fn self_contact_load_gradient_equals_central_differences() {
    use finray_rs::contact::selfcheck::SelfContactCheck;
    use finray_rs::sensitivity::selfcontact::{self_contact_load, GapFunction};
    let p = FinRayParams {
        n_crossbeams: 2,
        top_angle: Some(40f64.to_radians()),
        elems_per_segment: 8,
        h: finray_rs::finray::MemberValues::uniform(0.8e-3),
        ..FinRayParams::default()
    };
    let d = FinRayDesign::new(&p).unwrap();
    let mut v = d.initial_values();
    v.inclination = (-10f64).to_radians();
    let vars = d.all_variables();
    let thickness = |m: &finray_rs::finray::FinRayMesh| -> Vec<f64> {
        m.area
            .iter()
            .zip(&m.inertia)
            .map(|(a, i)| (12.0 * i / a).sqrt())
            .collect()
    };
    // independent reference: bisection of "in contact?" on load-controlled solves
    let reference = |vals: &DesignValues| -> f64 {
        let mesh = d.mesh(vals).unwrap();
        let m = Model::new(mesh.model_spec()).unwrap();
        let f = point_load(&m, mesh.contact_junctions[2], 1.0);
        let check = SelfContactCheck::new(&m, &thickness(&mesh), Some(0.0));
        let touches = |lam: f64| {
            let fl: Vec<f64> = f.iter().map(|x| x * lam).collect();
            check.check(&m, &solve_state(&m, &fl).unwrap()).is_some()
        };
        let (mut lo, mut hi) = (1.0, 2.5);
        assert!(!touches(lo) && touches(hi));
        while hi - lo > 1e-14 * hi {
            let mid = 0.5 * (lo + hi);
            if touches(mid) {
                hi = mid
            } else {
                lo = mid
            }
        }
        lo
    };
    let mesh = d.mesh(&v).unwrap();
    let model = Model::new(mesh.model_spec()).unwrap();
    let node = mesh.contact_junctions[2];
    let f = point_load(&model, node, 1.0);
    let gapf = GapFunction::new(&model, &thickness(&mesh), Some(0.0));
    let state_lo = solve_state(&model, &f.iter().map(|x| x * 1.0).collect::<Vec<_>>()).unwrap();
    let fields = d.fields(&v, &vars).unwrap();
    let s = self_contact_load(&model, &f, &gapf, 1.0, &state_lo, 2.5, &fields).unwrap();
    let r0 = reference(&v);
    assert!(
        (s.load_factor - r0).abs() < 1e-12 * r0,
        "{} vs {r0}",
        s.load_factor
    );
    assert!((r0 - 1.78).abs() < 0.01, "{r0}");
    let fd: Vec<f64> = vars
        .iter()
        .map(|&var| {
            let h = step(var, &v);
            let at = |x: f64| {
                let mut vv = v.clone();
                vv.set(var, x);
                reference(&vv)
            };
            (at(v.get(var) + h) - at(v.get(var) - h)) / (2.0 * h)
        })
        .collect();
    assert_agree("self-contact load", &vars, &v, &s.gradient, &fd, 1e-6);
}
