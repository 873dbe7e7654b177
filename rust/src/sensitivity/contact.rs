//! Exact design sensitivities of a frictionless contact state at a prescribed travel: the
//! press force of a rigid body pushed into the finger, and a smooth aggregate of the point
//! forces (the grasp objectives of issue 16 item 1 / issue 12 item 4).
//!
//! **State.** A rigid body moves along a prescribed motion to the travel t; the converged
//! frictionless contact state ([`crate::contact::sensing::Scene`], every force-carrying skin
//! point at the minimum of its element's gap, "polished") satisfies, with the active set
//! fixed,
//!
//! ```text
//!   R_u(u, λ; p) = f_int(u; p) − Σᵢ λᵢ ∇ᵤGᵢ(u; p) = 0      (free dofs)
//!   Gᵢ(u; p)     = 0                                     (each active point)
//! ```
//!
//! where Gᵢ(u; p) = g(u, ξᵢ*(u, p); p) is the gap at the point's minimum along its element
//! (∂g/∂ξ = 0: the contact point slides along the skin as u and p change; a surface node is
//! a fixed material point). The design p enters through the node coordinates and sections
//! (f_int, [`super::DesignField`]), the skin (the element's undeformed chord and the offset
//! h/2 of the skin from the centreline, h = √(12 EI/EA), so d(offset) = offset·(dEI/EI −
//! dEA/EA)/2) and optionally the body's start pose (a body placed at first touch moves with
//! the contact side's thickness).
//!
//! **Sliding points are first order.** By the envelope theorem ∇G = ∂g/∂z at ξ* for every
//! variable z (dofs a, body pose c, design s), but the second derivatives that enter the
//! linearization are not those of a material point:
//! ∇²G = g_zz − g_zξ g_ξz / g_ξξ (the Schur complement of ξ). The correction is of the size
//! of the point's slide per unit change, so freezing the point would change dF/dp at first
//! order; it is included (the same rule as the travel sensitivities of force sensing).
//!
//! **Quantity and adjoint.** For J(u, λ; p) (the push force F·m̂ = Σ λᵢ nᵢ·m̂, nᵢ = −∇_c Gᵢ
//! the force direction on the finger, m̂ the unit motion; or the q-norm of the point forces
//! (Σ λᵢ^q)^{1/q}), with M = [K Gᵀ; G 0] (K = K_T − Σ λᵢ ∇²ᵤᵤGᵢ, symmetric) and
//! M (ψ, χ) = (J_u, −J_λ):
//!
//! ```text
//!   dJ/dp = ∂J/∂p − ψ · ∂R_u/∂p − χ · ∂G/∂p,
//!   χ = S⁺ (G K⁻¹ J_u + J_λ),  ψ = K⁻¹ J_u − Y χ,  Y = K⁻¹ Gᵀ,  S = G Y
//! ```
//!
//! (one sparse LDLᵀ of K, m + 1 back-substitutions for m active points and each quantity, a
//! small dense pseudo-inverse: nearly redundant points share their force as in the Newton).
//! ∂R_u/∂p = ∂f_int/∂p − Σ λᵢ ∂(∇ᵤGᵢ)/∂p and every derivative of Gᵢ come from one
//! evaluation of the skin point over [`D2`] numbers per (point, variable), the design entering
//! as a scalar variable s along the field.
//!
//! **Where it is not smooth.** The press force is a piecewise smooth function of (p, t):
//! where a contact point enters or leaves the active set (a second contact region appears, a
//! point's minimum crosses a node), where a point's minimum becomes flat (g_ξξ → 0: the skin
//! wraps the body; the state cannot be polished and the points are frozen, `polished` false:
//! the gradient is then that of material points, not exact), and where the finger snaps or
//! collapses (K singular on the constraints' tangent space) it has one-sided derivatives
//! only. [`PressForceSensitivity::active`] lets a caller compare the active sets of nearby
//! designs.

use nalgebra::{DMatrix, DVector};

use super::actions::residual_design_derivatives;
use super::DesignField;
use crate::assembly::{assemble_with_floor, NO_SLOT};
use crate::contact::dual::D2;
use crate::contact::measure::{measure, to_body};
use crate::contact::sensing::{pseudo_inverse, Scene, SensedState, SensingOptions, Unknown, Work};
use crate::contact::shapes::{Body, Pose, Shape};
use crate::contact::skin::{local_field, SkinElement, Surface};
use crate::contact::solve::{Motion, MovingBody};
use crate::control::Workspace;
use crate::error::{Error, Result};
use crate::linalg::FactorError;
use crate::model::{Model, NOT_FREE};

/// Variables of the D2 evaluation of one active point: the element's six dofs, the body
/// pose (x, y, angle), the design scalar s, the position ξ along the element.
const NV: usize = 11;
const POSE: usize = 6;
const DESIGN: usize = 9;
const XI: usize = 10;

/// One active contact point of a converged state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActivePoint {
    /// surface element index (into the surface's elements)
    pub surface_element: usize,
    /// a surface node (a fixed material point) rather than a skin point between nodes
    pub node: bool,
    /// position along the element (0..1 from its first node)
    pub xi: f64,
    /// normal force [N]
    pub lambda: f64,
}

/// The press force of a converged state and its gradients.
#[derive(Clone, Debug)]
pub struct PressForceSensitivity {
    /// force of the body on the finger (Fx, Fy) [N]
    pub force: [f64; 2],
    /// per field: d(Fx, Fy)/dp
    pub force_gradient: Vec<[f64; 2]>,
    /// the push force F·m̂ [N] (m̂ the unit direction of the motion) and its gradient
    pub push: f64,
    pub push_gradient: Vec<f64>,
    /// the q-norm (Σ λᵢ^q)^{1/q} of the point forces [N] (≥ the largest point force, ≤
    /// m^{1/q} times it) and its gradient, when asked for
    pub peak: Option<(f64, Vec<f64>)>,
    /// the largest point force [N]
    pub max_point_force: f64,
    pub active: Vec<ActivePoint>,
    /// every force-carrying skin point sits at its gap's minimum (else the gradient is that
    /// of frozen material points: not exact)
    pub polished: bool,
    /// largest |gap| of an active point [m] (the constraint residual of the state)
    pub gap_residual: f64,
}

/// The skin point of an element over D2 numbers with the design entering through the node
/// coordinates `x1`, `x2`, the section (EI, κGA: the shear parameter Φ of the element's field and
/// of a released end) and
/// the skin offset (the same kinematics as [`crate::contact::skin::SkinKinematics::point`],
/// the undeformed geometry computed from the D2 node positions).
#[allow(clippy::too_many_arguments)]
fn skin_point<const N: usize>(
    x1: [D2<N>; 2],
    x2: [D2<N>; 2],
    ei: D2<N>,
    gas: D2<N>,
    releases: [bool; 2],
    side: f64,
    offset: D2<N>,
    v: &[D2<N>; 7],
) -> [D2<N>; 2] {
    let dx0 = x2[0] - x1[0];
    let dy0 = x2[1] - x1[1];
    let l0 = (dx0 * dx0 + dy0 * dy0).sqrt();
    let inv_l0 = l0.recip();
    let c0 = dx0 * inv_l0;
    let s0 = dy0 * inv_l0;
    let dx = v[3] - v[0] + dx0;
    let dy = v[4] - v[1] + dy0;
    let l = (dx * dx + dy * dy).sqrt();
    let inv_l = l.recip();
    let c = dx * inv_l;
    let s = dy * inv_l;
    let cos_a = c * c0 + s * s0;
    let sin_a = s * c0 - c * s0;
    let alpha = sin_a.atan2(&cos_a);
    let wrap = |t: D2<N>| {
        let raw = t.v;
        t.with_value(raw.sin().atan2(raw.cos()))
    };
    let mut t1 = wrap(v[2] - alpha);
    let mut t2 = wrap(v[5] - alpha);
    // Φ = 12 EI/(κGA L0²) (0 for an Euler–Bernoulli element, κGA = ∞): the released end's
    // rotation and the shear-flexible element's own field depend on it
    let phi = if gas.v.is_finite() {
        (ei * (gas * l0 * l0).recip()).scale(12.0)
    } else {
        D2::constant(0.0)
    };
    if releases != [false, false] {
        let ratio = (phi.scale(-1.0).add_const(2.0)) * phi.add_const(4.0).recip();
        match releases {
            [true, false] => t1 = -(t2 * ratio),
            [false, true] => t2 = -(t1 * ratio),
            _ => {
                t1 = D2::constant(0.0);
                t2 = D2::constant(0.0);
            }
        }
    }
    let xi = v[6];
    let (v_l, psi) = local_field(t1, t2, xi, phi);
    let defl = l * v_l;
    let (cp, sp) = (psi.cos(), psi.sin());
    let ty = s * cp + c * sp;
    let tx = c * cp - s * sp;
    let k = offset.scale(side);
    let x = v[0] + x1[0] + xi * dx - defl * s - ty * k;
    let y = v[1] + x1[1] + xi * dy + defl * c + tx * k;
    [x, y]
}

/// The gap of the skin point of surface element `se` at (dofs `p6`, ξ), body `body` at
/// `pose`, over the variables of [`NV`]; the design field `field` (with the pose's
/// derivative `dpose`) is the direction of the design variable s (None: s is inert).
fn point_gap(
    model: &Model,
    se: &SkinElement,
    p6: &[f64; 6],
    xi: f64,
    body: &Body,
    pose: &Pose,
    field: Option<(&DesignField, [f64; 3])>,
) -> D2<NV> {
    let el = &model.elements()[se.element];
    let [a, b] = el.nodes;
    let x = model.nodes();
    let s = D2::<NV>::variable(0.0, DESIGN);
    let (da, db, dea, dei, dga, dpose) = match field {
        Some((f, dp)) => (
            f.dx[a],
            f.dx[b],
            f.dea[se.element],
            f.dei[se.element],
            f.dga[se.element],
            dp,
        ),
        None => ([0.0; 2], [0.0; 2], 0.0, 0.0, 0.0, [0.0; 3]),
    };
    let c = |v: f64, d: f64| s.scale(d).add_const(v);
    let x1 = [c(x[a][0], da[0]), c(x[a][1], da[1])];
    let x2 = [c(x[b][0], db[0]), c(x[b][1], db[1])];
    let sec = el.section;
    let ei = c(sec.ei, dei);
    let gas = if sec.gas.is_finite() {
        c(sec.gas, dga)
    } else {
        D2::constant(sec.gas)
    };
    // offset ∝ h = √(12 EI/EA): d offset = offset (dEI/EI − dEA/EA)/2
    let offset = c(se.offset, 0.5 * se.offset * (dei / sec.ei - dea / sec.ea));
    let mut v = [D2::<NV>::constant(0.0); 7];
    for i in 0..6 {
        v[i] = D2::variable(p6[i], i);
    }
    v[6] = D2::variable(xi, XI);
    let xp = skin_point(x1, x2, ei, gas, el.releases, se.side, offset, &v);
    let pd: [D2<NV>; 3] = [
        D2::<NV>::variable(pose.x, POSE) + s.scale(dpose[0]),
        D2::<NV>::variable(pose.y, POSE + 1) + s.scale(dpose[1]),
        D2::<NV>::variable(pose.angle, POSE + 2) + s.scale(dpose[2]),
    ];
    let y = to_body(&xp, &pd);
    measure(&y, body, None).gap
}

/// Gradient and Hessian of an active point's gap G over the first 10 variables (dofs, pose,
/// design), ξ eliminated for a sliding point.
struct PointGap {
    g: [f64; XI],
    h: [[f64; XI]; XI],
}

fn eliminate_xi(d: &D2<NV>, slides: bool) -> PointGap {
    let mut out = PointGap {
        g: std::array::from_fn(|a| d.g[a]),
        h: std::array::from_fn(|a| std::array::from_fn(|b| d.h[a][b])),
    };
    let hxx = d.h[XI][XI];
    if slides && hxx > 0.0 {
        for a in 0..XI {
            for b in 0..XI {
                out.h[a][b] -= d.h[a][XI] * d.h[XI][b] / hxx;
            }
        }
    }
    out
}

/// The active points of a converged state (one body).
pub fn active_points(surface: &Surface, s: &SensedState) -> Vec<ActivePoint> {
    let n_nodes = surface.nodes.len();
    let mut out = Vec::new();
    for (j, r) in s.multipliers.0.iter().enumerate() {
        if r[0] != 0.0 {
            let (_, k, end) = surface.nodes[j % n_nodes];
            out.push(ActivePoint {
                surface_element: k,
                node: true,
                xi: end as f64,
                lambda: r[0],
            });
        }
    }
    for r in &s.multipliers.1 {
        if r[3] != 0.0 {
            out.push(ActivePoint {
                surface_element: r[1] as usize,
                node: false,
                xi: r[2],
                lambda: r[3],
            });
        }
    }
    out
}

/// The press force of the converged frictionless state `s` of `body` (at its pose for the
/// travel `s.p[0]`) against `surface` of `model`, and its exact gradient for each design
/// field (`dpose[j]`: d(pose x, y, angle)/dp of the body for field j, zeros for a body fixed
/// in space). `q`: also the q-norm of the point forces (q ≥ 2).
pub fn press_force_sensitivity(
    model: &Model,
    surface: &Surface,
    body: &MovingBody,
    s: &SensedState,
    fields: &[DesignField],
    dpose: &[[f64; 3]],
    q: Option<f64>,
) -> Result<PressForceSensitivity> {
    sensitivity(model, surface, body, s, fields, dpose, q, true)
}

/// [`press_force_sensitivity`]; `slide` false treats every point as a fixed material point
/// (for the test that shows the sliding terms are first order).
#[allow(clippy::too_many_arguments)]
fn sensitivity(
    model: &Model,
    surface: &Surface,
    body: &MovingBody,
    s: &SensedState,
    fields: &[DesignField],
    dpose: &[[f64; 3]],
    q: Option<f64>,
    slide: bool,
) -> Result<PressForceSensitivity> {
    if dpose.len() != fields.len() {
        return Err(Error::InvalidInput(format!(
            "{} design fields but {} pose derivatives",
            fields.len(),
            dpose.len()
        )));
    }
    if body.body.friction != 0.0 {
        return Err(Error::InvalidInput(
            "press-force sensitivities need a frictionless body".into(),
        ));
    }
    if let Some(q) = q.filter(|q| !(q.is_finite() && *q >= 2.0)) {
        return Err(Error::InvalidInput(format!(
            "the point-force norm needs a finite q >= 2, got {q}"
        )));
    }
    for f in fields {
        f.check(model)?;
    }
    let pose = body.pose(s.p[0]);
    let active = active_points(surface, s);
    let m = active.len();
    let nv = fields.len();
    let nf = model.n_free();
    let mlen = body.motion.dx.hypot(body.motion.dy);
    let mhat = if mlen > 0.0 {
        [body.motion.dx / mlen, body.motion.dy / mlen]
    } else {
        [0.0, 0.0]
    };
    // per active point: the gap with the design inert, and per field the design-dependent one
    let mut base: Vec<PointGap> = Vec::with_capacity(m);
    let mut per_field: Vec<Vec<PointGap>> = Vec::with_capacity(m);
    let mut gap_residual = 0.0f64;
    for a in &active {
        let se = &surface.elements[a.surface_element];
        let p6 = model.element_dofs(se.element, &s.state);
        let slides = slide && !a.node && s.polished;
        let d0 = point_gap(model, se, &p6, a.xi, &body.body, &pose, None);
        gap_residual = gap_residual.max(d0.v.abs());
        base.push(eliminate_xi(&d0, slides));
        per_field.push(
            fields
                .iter()
                .zip(dpose)
                .map(|(f, dp)| {
                    let d = point_gap(model, se, &p6, a.xi, &body.body, &pose, Some((f, *dp)));
                    eliminate_xi(&d, slides)
                })
                .collect(),
        );
    }
    // K = K_T − Σ λ ∇²ᵤᵤG on the model's pattern
    let mut ws = Workspace::new(model);
    assemble_with_floor(model, &s.state, &mut ws.fint, &mut ws.values);
    ws.assembled = false;
    let slots = &model.pattern().slots;
    for (a, g) in active.iter().zip(&base) {
        let el = surface.elements[a.surface_element].element;
        for i in 0..6 {
            for j in 0..6 {
                let slot = slots[el][6 * i + j];
                if slot != NO_SLOT {
                    ws.values[slot as usize] -= a.lambda * g.h[i][j];
                }
            }
        }
    }
    match ws.factorize() {
        Ok(_) => {}
        Err(FactorError::Singular { .. }) => {
            return Err(Error::Convergence(
                "the contact tangent is singular at the state (a snap or collapse): the press \
                 force has no derivative there"
                    .into(),
            ))
        }
        Err(FactorError::NotFinite) => {
            return Err(Error::Convergence(
                "the contact tangent is not finite at the state".into(),
            ))
        }
    }
    let frees: Vec<[usize; 6]> = active
        .iter()
        .map(|a| model.element_free_index(surface.elements[a.surface_element].element))
        .collect();
    let dot_g = |i: usize, v: &[f64]| -> f64 {
        (0..6)
            .filter(|&q| frees[i][q] != NOT_FREE)
            .map(|q| base[i].g[q] * v[frees[i][q]])
            .sum()
    };
    let ys: Vec<Vec<f64>> = (0..m)
        .map(|i| {
            let mut y = vec![0.0; nf];
            for q in 0..6 {
                if frees[i][q] != NOT_FREE {
                    y[frees[i][q]] += base[i].g[q];
                }
            }
            ws.factor.solve_in_place(&mut y);
            y
        })
        .collect();
    let s_mat = DMatrix::from_fn(m, m, |i, j| 0.5 * (dot_g(i, &ys[j]) + dot_g(j, &ys[i])));
    let s_pinv = pseudo_inverse(&s_mat);
    // ∂R_u/∂p (free dofs) and ∂G/∂p per field
    let fint_p = residual_design_derivatives(model, &s.state, fields);
    let free = model.free_index();
    let mut r_p: Vec<Vec<f64>> = fint_p
        .iter()
        .map(|rp| {
            let mut v = vec![0.0; nf];
            for (g, &fi) in free.iter().enumerate() {
                if fi != NOT_FREE {
                    v[fi] = rp[g];
                }
            }
            v
        })
        .collect();
    for (i, a) in active.iter().enumerate() {
        for (j, rp) in r_p.iter_mut().enumerate() {
            for q in 0..6 {
                if frees[i][q] != NOT_FREE {
                    rp[frees[i][q]] -= a.lambda * per_field[i][j].h[q][DESIGN];
                }
            }
        }
    }
    let g_p: Vec<Vec<f64>> = (0..nv)
        .map(|j| (0..m).map(|i| per_field[i][j].g[DESIGN]).collect())
        .collect();
    // the adjoint of a quantity with ∂J/∂u (free dofs), ∂J/∂λ (m) and ∂J/∂p (nv)
    let mut adjoint = |ju: Vec<f64>, jl: Vec<f64>, jp: Vec<f64>| -> Result<Vec<f64>> {
        let mut psi = ju;
        ws.factor.solve_in_place(&mut psi);
        let rhs = DVector::from_fn(m, |i, _| dot_g(i, &psi) + jl[i]);
        let chi = &s_pinv * rhs;
        for i in 0..m {
            for (x, y) in psi.iter_mut().zip(&ys[i]) {
                *x -= y * chi[i];
            }
        }
        let out: Vec<f64> = (0..nv)
            .map(|j| {
                let rp: f64 = psi.iter().zip(&r_p[j]).map(|(a, b)| a * b).sum();
                let gp: f64 = (0..m).map(|i| chi[i] * g_p[j][i]).sum();
                jp[j] - rp - gp
            })
            .collect();
        if out.iter().any(|v| !v.is_finite()) {
            return Err(Error::Convergence(
                "the press-force sensitivities are not finite".into(),
            ));
        }
        Ok(out)
    };
    // the force components F_c = −Σ λᵢ ∂Gᵢ/∂c
    let mut force = [0.0; 2];
    let mut force_gradient = vec![[0.0; 2]; nv];
    for c in 0..2 {
        let mut ju = vec![0.0; nf];
        let mut jl = vec![0.0; m];
        let mut jp = vec![0.0; nv];
        for (i, a) in active.iter().enumerate() {
            force[c] -= a.lambda * base[i].g[POSE + c];
            jl[i] = -base[i].g[POSE + c];
            for q in 0..6 {
                if frees[i][q] != NOT_FREE {
                    ju[frees[i][q]] -= a.lambda * base[i].h[POSE + c][q];
                }
            }
            for (j, x) in jp.iter_mut().enumerate() {
                *x -= a.lambda * per_field[i][j].h[POSE + c][DESIGN];
            }
        }
        for (j, v) in adjoint(ju, jl, jp)?.into_iter().enumerate() {
            force_gradient[j][c] = v;
        }
    }
    let push = force[0] * mhat[0] + force[1] * mhat[1];
    let push_gradient = force_gradient
        .iter()
        .map(|g| g[0] * mhat[0] + g[1] * mhat[1])
        .collect();
    let max_point_force = active.iter().map(|a| a.lambda).fold(0.0, f64::max);
    let peak = match q {
        Some(q) if m > 0 => {
            // (Σ λ^q)^{1/q} = λmax (Σ (λ/λmax)^q)^{1/q}; ∂/∂λᵢ = (λᵢ/J)^{q−1}
            let sum: f64 = active
                .iter()
                .map(|a| (a.lambda / max_point_force).powf(q))
                .sum();
            let value = max_point_force * sum.powf(1.0 / q);
            let jl: Vec<f64> = active
                .iter()
                .map(|a| (a.lambda / value).powf(q - 1.0))
                .collect();
            Some((value, adjoint(vec![0.0; nf], jl, vec![0.0; nv])?))
        }
        Some(_) => Some((0.0, vec![0.0; nv])),
        None => None,
    };
    Ok(PressForceSensitivity {
        force,
        force_gradient,
        push,
        push_gradient,
        peak,
        max_point_force,
        active,
        polished: s.polished,
        gap_residual,
    })
}

/// The converged frictionless contact state of `body` pressed to the travel `travel` [m] from
/// travel 0 (where it must not touch), in equal steps of at most `max_step` [m], each
/// polished (see [`Scene`]); where a step fails the whole path is retried in halved steps
/// (up to three times). Returns the state and the work.
pub fn press_state(
    model: &Model,
    surface: &Surface,
    body: &MovingBody,
    travel: f64,
    max_step: f64,
    opts: &SensingOptions,
) -> Result<(SensedState, Work)> {
    if !(travel.is_finite() && travel >= 0.0) {
        return Err(Error::InvalidInput(format!(
            "the travel must be finite and >= 0, got {travel}"
        )));
    }
    if !(max_step.is_finite() && max_step > 0.0) {
        return Err(Error::InvalidInput(format!(
            "the travel step must be finite and > 0, got {max_step}"
        )));
    }
    let mut scene = Scene::new(model, surface.clone(), body.clone(), &[Unknown::Travel])?;
    let mut ws = Workspace::new(model);
    let mut work = Work::default();
    let start = scene.start(&mut ws, opts, &mut work)?;
    let base = ((travel / max_step).ceil() as usize).max(1);
    let mut last = None;
    for refine in 0..4 {
        let steps = base << refine;
        let mut cur = start.clone();
        let mut failed = None;
        for i in 1..=steps {
            let t = travel * i as f64 / steps as f64;
            match scene.advance(&mut ws, &cur, &[t], opts, &mut work) {
                Ok(next) => cur = next,
                Err(e) => {
                    failed = Some(e);
                    break;
                }
            }
        }
        match failed {
            None => return Ok((cur, work)),
            Some(e) => last = Some(e),
        }
    }
    Err(last.expect("a failure was recorded"))
}

/// The contact side of a finger as a contact surface: the elements whose two undeformed
/// nodes lie on the line x = 0, from the base up, the skin facing −x at h/2 (h = √(12 EI/EA))
/// — `finray_rs.contact.contact_surface`.
pub fn contact_side_surface(model: &Model) -> Result<Surface> {
    let nodes = model.nodes();
    let scale = nodes
        .iter()
        .map(|n| n[1].abs())
        .fold(0.0, f64::max)
        .max(1e-300);
    let mut skin: Vec<(f64, SkinElement)> = Vec::new();
    for (k, e) in model.elements().iter().enumerate() {
        let [a, b] = e.nodes;
        if nodes[a][0].abs() <= 1e-9 * scale && nodes[b][0].abs() <= 1e-9 * scale {
            let h = (12.0 * e.section.ei / e.section.ea).sqrt();
            let side = if nodes[b][1] > nodes[a][1] { 1.0 } else { -1.0 };
            skin.push((
                0.5 * (nodes[a][1] + nodes[b][1]),
                SkinElement {
                    element: k,
                    side,
                    offset: 0.5 * h,
                },
            ));
        }
    }
    if skin.is_empty() {
        return Err(Error::InvalidInput(
            "the finger has no elements on its contact side (x = 0)".into(),
        ));
    }
    skin.sort_by(|a, b| a.0.total_cmp(&b.0));
    Surface::new(model, skin.into_iter().map(|s| s.1).collect())
}

/// The press scene of docs/scenes.md §4 on a finger model: its contact-side surface
/// ([`contact_side_surface`]) and a frictionless rigid cylinder of radius `radius` [m]
/// centred at height `height` [m] (fixed in space) and at x = −h/2 − R − `clearance` (h the
/// contact side's thickness: at `clearance` 0 the cylinder touches the skin at travel 0),
/// moving along +x. Returns the surface, the body and, per design field, the derivative of
/// the body's start pose (x, y, angle) (the start moves with the skin: −d(h/2)/dp).
pub fn press_scene(
    model: &Model,
    radius: f64,
    height: f64,
    clearance: f64,
    fields: &[DesignField],
) -> Result<(Surface, MovingBody, Vec<[f64; 3]>)> {
    if !(radius.is_finite() && radius > 0.0 && height.is_finite()) {
        return Err(Error::InvalidInput(format!(
            "the cylinder needs a finite radius > 0 and a finite height, got {radius} and {height}"
        )));
    }
    if !(clearance.is_finite() && clearance >= 0.0) {
        return Err(Error::InvalidInput(format!(
            "the clearance must be finite and >= 0, got {clearance}"
        )));
    }
    let surface = contact_side_surface(model)?;
    let first = surface.elements[0];
    let sec = model.elements()[first.element].section;
    if surface
        .elements
        .iter()
        .any(|se| (se.offset - first.offset).abs() > 1e-12 * first.offset.max(1e-300))
    {
        return Err(Error::InvalidInput(
            "the press scene needs a contact side of one thickness".into(),
        ));
    }
    let dpose = fields
        .iter()
        .map(|f| {
            let k = first.element;
            let doff = 0.5 * first.offset * (f.dei[k] / sec.ei - f.dea[k] / sec.ea);
            [-doff, 0.0, 0.0]
        })
        .collect();
    let body = MovingBody {
        body: Body::new(
            Shape::Circle { radius },
            Pose {
                x: -first.offset - radius - clearance,
                y: height,
                angle: 0.0,
            },
            0.0,
        )?,
        motion: Motion {
            dx: 1.0,
            dy: 0.0,
            dangle: 0.0,
        },
        free: None,
    };
    Ok((surface, body, dpose))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::skin::SkinKinematics;
    use crate::finray::FinRayParams;
    use crate::sensitivity::finray_design::{DesignValues, FinRayDesign, Variable};

    /// The design-generic skin point equals the contact solve's at a deformed state, with
    /// the same derivatives over (dofs, ξ).
    #[test]
    fn design_skin_point_matches_the_contact_kinematics() {
        let d = FinRayDesign::new(&FinRayParams::default()).unwrap();
        let v = d.initial_values();
        let model = d.model(&v).unwrap();
        let surface = contact_side_surface(&model).unwrap();
        let body = Body::new(Shape::Circle { radius: 0.01 }, Pose::default(), 0.0).unwrap();
        let pose = Pose {
            x: -0.0105,
            y: 0.03,
            angle: 0.1,
        };
        let se = surface.elements[5];
        let p6 = [1e-3, -2e-4, 0.05, 1.4e-3, -1e-4, 0.08];
        assert_point_gap_is_the_kinematics(&model, &se, &p6, &body, &pose);
    }

    /// The design evaluation's gap of a skin point (value, gradient, Hessian in the six
    /// element dofs and ξ) equals the contact solver's skin kinematics at ξ = 0.37.
    fn assert_point_gap_is_the_kinematics(
        model: &Model,
        se: &SkinElement,
        p6: &[f64; 6],
        body: &Body,
        pose: &Pose,
    ) {
        let kin = SkinKinematics::new(model, se);
        let want = kin.gap(p6, 0.37, body, pose);
        let got = point_gap(model, se, p6, 0.37, body, pose, None);
        assert!((want.v - got.v).abs() < 1e-15);
        let idx = |i: usize| if i < 6 { i } else { XI };
        for i in 0..7 {
            assert!((want.g[i] - got.g[idx(i)]).abs() < 1e-13);
            for j in 0..7 {
                assert!(
                    (want.h[i][j] - got.h[idx(i)][idx(j)]).abs()
                        < 1e-10 * (1.0 + want.h[i][j].abs())
                );
            }
        }
    }

    /// The same for shear-flexible elements (the skin is the Timoshenko element's field),
    /// and the design derivative through κGA and EI (which move the skin through Φ) against
    /// a central difference of the contact kinematics.
    #[test]
    fn design_skin_point_of_a_timoshenko_element() {
        let d = FinRayDesign::new(&FinRayParams::default()).unwrap();
        let v = d.initial_values();
        let mut model = d.model(&v).unwrap();
        let surface = contact_side_surface(&model).unwrap();
        let se = surface.elements[5];
        let sec = model.elements()[se.element].section;
        // κGA with Φ ≈ 1 on this element
        let l0 = model.elements()[se.element].geometry.l0;
        let gas = 12.0 * sec.ei / (l0 * l0);
        model
            .set_shear_rigidity(&vec![gas; model.n_elements()])
            .unwrap();
        let body = Body::new(Shape::Circle { radius: 0.01 }, Pose::default(), 0.0).unwrap();
        let pose = Pose {
            x: -0.0105,
            y: 0.03,
            angle: 0.1,
        };
        let p6 = [1e-3, -2e-4, 0.05, 1.4e-3, -1e-4, 0.08];
        assert_point_gap_is_the_kinematics(&model, &se, &p6, &body, &pose);
        let kin = SkinKinematics::new(&model, &se);
        // a field changing κGA and EI of the element (the offset follows EI)
        let (n, m) = (model.n_nodes(), model.n_elements());
        let mut f = DesignField::zero("shear", n, m);
        f.dga[se.element] = 0.3 * gas;
        f.dei[se.element] = 0.2 * sec.ei;
        let got = point_gap(&model, &se, &p6, 0.37, &body, &pose, Some((&f, [0.0; 3])));
        let at = |t: f64| {
            let mut k = kin;
            k.section.gas = gas + t * f.dga[se.element];
            k.section.ei = sec.ei + t * f.dei[se.element];
            k.offset = se.offset * (k.section.ei / sec.ei).sqrt();
            k.gap(&p6, 0.37, &body, &pose)
        };
        let e = 1e-6;
        let (a, b) = (at(e), at(-e));
        let fd = (a.v - b.v) / (2.0 * e);
        assert!(fd.abs() > 1e-6, "the field moves the skin: {fd}");
        assert!(
            (got.g[DESIGN] - fd).abs() < 1e-8 * fd.abs().max(1e-3),
            "{} vs {fd}",
            got.g[DESIGN]
        );
        for i in 0..6 {
            let fd = (a.g[i] - b.g[i]) / (2.0 * e);
            assert!(
                (got.h[DESIGN][i] - fd).abs() < 1e-6 * (1.0 + fd.abs()),
                "{i}"
            );
        }
    }

    /// The press scene at the height of C2 of the default finger, the design's model and
    /// fields.
    fn press(
        d: &FinRayDesign,
        v: &DesignValues,
        vars: &[Variable],
    ) -> (Model, Surface, MovingBody, Vec<DesignField>, Vec<[f64; 3]>) {
        let model = d.model(v).unwrap();
        let fields = d.fields(v, vars).unwrap();
        let y = 2.0 * d.params().height / (d.n_crossbeams() as f64 + 1.0);
        let (surface, body, dpose) = press_scene(&model, 0.010, y, 0.0, &fields).unwrap();
        (model, surface, body, fields, dpose)
    }

    fn opts() -> SensingOptions {
        let mut o = SensingOptions {
            max_travel: 0.025,
            ..Default::default()
        };
        o.contact.newton.tol = 1e-12;
        o.contact.newton.tol_disp = 1e-12;
        o
    }

    /// The press force's gradient against central differences of full contact solves, for
    /// a thickness, a rib height and the top angle of the default finger at 12 mm of travel.
    #[test]
    fn press_force_gradient_matches_central_differences() {
        let d = FinRayDesign::new(&FinRayParams::default()).unwrap();
        let v = d.initial_values();
        let vars = [
            Variable::HContact,
            Variable::HRib(2),
            Variable::RibHeight(2),
            Variable::TopAngle,
        ];
        let t = 0.012;
        let (model, surface, body, fields, dpose) = press(&d, &v, &vars);
        let (s, _) = press_state(&model, &surface, &body, t, 1e-3, &opts()).unwrap();
        assert!(s.polished && s.n_contacts >= 1);
        // the start pose follows the skin: d x0 / d h_contact = −1/2
        assert!((dpose[0][0] + 0.5).abs() < 1e-12 && dpose[1] == [0.0; 3]);
        let sens = press_force_sensitivity(&model, &surface, &body, &s, &fields, &dpose, Some(8.0))
            .unwrap();
        let (_, peak_grad) = sens.peak.clone().unwrap();
        let frozen =
            sensitivity(&model, &surface, &body, &s, &fields, &dpose, None, false).unwrap();
        let mut frozen_worst = 0.0f64;
        for (j, var) in vars.iter().enumerate() {
            let x0 = v.get(*var);
            let h = 1e-4 * x0.abs().max(1e-3);
            let eval = |x: f64| {
                let mut w = v.clone();
                w.set(*var, x);
                let (m2, s2, b2, _, _) = press(&d, &w, &[]);
                let (st, _) = press_state(&m2, &s2, &b2, t, 1e-3, &opts()).unwrap();
                let ps = press_force_sensitivity(&m2, &s2, &b2, &st, &[], &[], Some(8.0)).unwrap();
                (ps.push, ps.peak.unwrap().0, active_points(&s2, &st))
            };
            let (fp, pp, ap) = eval(x0 + h);
            let (fm, pm, am) = eval(x0 - h);
            let same = |a: &[ActivePoint]| {
                a.len() == sens.active.len()
                    && a.iter()
                        .zip(&sens.active)
                        .all(|(x, y)| x.surface_element == y.surface_element && x.node == y.node)
            };
            assert!(
                same(&ap) && same(&am),
                "{}: the active set changed",
                var.name()
            );
            let fd = (fp - fm) / (2.0 * h);
            let ex = sens.push_gradient[j];
            assert!(
                (fd - ex).abs() <= 1e-6 * ex.abs().max(1e-3 * sens.push / x0.abs().max(1e-3)),
                "{}: push FD {fd:.9e} exact {ex:.9e}",
                var.name()
            );
            frozen_worst =
                frozen_worst.max((frozen.push_gradient[j] - fd).abs() / fd.abs().max(1e-300));
            let fdp = (pp - pm) / (2.0 * h);
            assert!(
                (fdp - peak_grad[j]).abs() <= 1e-6 * peak_grad[j].abs().max(1e-3),
                "{}: peak FD {fdp:.9e} exact {:.9e}",
                var.name(),
                peak_grad[j]
            );
        }
        // the contact point slides along the skin: freezing it (no Schur complement of ξ in
        // the gap's Hessian) changes the gradient at first order, far beyond the FD error
        eprintln!("frozen contact points: worst relative error of d(push)/dp {frozen_worst:.2e}");
        assert!(
            frozen_worst > 1e-3,
            "frozen points agree to {frozen_worst:.2e}"
        );
    }
}
