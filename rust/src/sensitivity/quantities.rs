//! Sensitivities of the quantities a designer optimizes (see the module docs of
//! [`super`] for the equations): a linear functional of a converged state (a node's
//! displacement; the compliance by the chain rule), and the load factor of a critical point
//! (limit point or bifurcation).

use super::actions::{
    adjoint_design_products, residual_design_derivatives, tangent_action, tangent_design_action,
    tangent_state_action,
};
use super::DesignField;
use crate::control::continuation::{CriticalKind, CriticalPoint};
use crate::control::Workspace;
use crate::error::{Error, Result};
use crate::linalg::FactorError;
use crate::model::{Model, NOT_FREE};

/// The factorized tangent of one converged state: the adjoint solves of every quantity of
/// that state reuse it.
pub struct Adjoint<'m> {
    ws: Workspace<'m>,
    state: Vec<f64>,
}

impl<'m> Adjoint<'m> {
    /// Assemble and factorize the tangent at `state` (3n). A singular tangent is an
    /// [`Error::Convergence`] (the state is at a critical point: its displacement has no
    /// derivative there).
    pub fn new(model: &'m Model, state: &[f64]) -> Result<Self> {
        Self::with_singular_ratio(model, state, None)
    }

    /// [`Adjoint::new`] at a located bifurcation: only an exactly zero pivot counts as
    /// singular. The state is at the critical point to the location's accuracy, so its
    /// tangent has a pivot of the size of that error (below the default cut-off since the
    /// location of stiff members' bifurcations is exact); solves whose right-hand sides are
    /// orthogonal to the mode, projected afterwards, stay accurate.
    pub fn at_bifurcation(model: &'m Model, state: &[f64]) -> Result<Self> {
        Self::with_singular_ratio(model, state, Some(0.0))
    }

    fn with_singular_ratio(model: &'m Model, state: &[f64], ratio: Option<f64>) -> Result<Self> {
        model.check_state(state)?;
        let mut ws = Workspace::new(model);
        if let Some(r) = ratio {
            ws.factor.set_singular_ratio(r);
        }
        ws.assemble(state);
        match ws.factorize() {
            Ok(_) => Ok(Self {
                ws,
                state: state.to_vec(),
            }),
            Err(FactorError::Singular { free_dof, .. }) => Err(Error::Convergence(format!(
                "the tangent is singular at free dof {free_dof}: the state is at a critical point, \
                 where its displacement has no derivative"
            ))),
            Err(FactorError::NotFinite) => Err(Error::Convergence(
                "the tangent has non-finite entries".into(),
            )),
        }
    }

    pub fn model(&self) -> &'m Model {
        self.ws.model
    }

    pub fn state(&self) -> &[f64] {
        &self.state
    }

    /// Solve K x = b in place for a global (3n) right-hand side; fixed/dropped entries of
    /// the result are 0.
    pub fn solve_global(&mut self, b: &[f64]) -> Vec<f64> {
        let mut x: Vec<f64> = self.ws.free_dofs.iter().map(|&g| b[g]).collect();
        self.ws.factor.solve_in_place(&mut x);
        let mut out = vec![0.0; self.ws.model.n_dofs()];
        for (i, &g) in self.ws.free_dofs.iter().enumerate() {
            out[g] = x[i];
        }
        out
    }

    /// dJ/dp for each field, J a quantity of the state with ∂J/∂u = `dj_du` (3n; entries at
    /// fixed dofs are ignored) and no explicit dependence on p: dJ/dp = −ψᵀ ∂R/∂p with
    /// K ψ = ∂J/∂u (one solve; ψᵀ ∂R/∂p in one VD pass without storing ∂R/∂p).
    pub fn functional_gradient(&mut self, dj_du: &[f64], fields: &[DesignField]) -> Vec<f64> {
        let psi = self.solve_global(dj_du);
        adjoint_design_products(self.ws.model, &self.state, fields, &psi)
            .into_iter()
            .map(|v| -v)
            .collect()
    }

    /// ∂R/∂p (3n) at the state for each field: compute once, reuse for every quantity.
    pub fn design_derivatives(&self, fields: &[DesignField]) -> Vec<Vec<f64>> {
        residual_design_derivatives(self.ws.model, &self.state, fields)
    }

    /// [`Adjoint::functional_gradient`] with ∂R/∂p already computed
    /// ([`Adjoint::design_derivatives`]): one solve and one dot product per field.
    pub fn functional_gradient_with(&mut self, dj_du: &[f64], rps: &[Vec<f64>]) -> Vec<f64> {
        let psi = self.solve_global(dj_du);
        rps.iter()
            .map(|rp| -free_dot(self.ws.model, &psi, rp))
            .collect()
    }
}

/// ∑ aᵢ bᵢ over the free dofs of `model`.
pub fn free_dot(model: &Model, a: &[f64], b: &[f64]) -> f64 {
    model
        .free_index()
        .iter()
        .enumerate()
        .filter(|(_, &f)| f != NOT_FREE)
        .map(|(g, _)| a[g] * b[g])
        .sum()
}

/// A node's displacement (u [m], w [m], θ [rad]) at a converged state and its gradient.
#[derive(Clone, Debug)]
pub struct NodeSensitivity {
    pub node: usize,
    pub value: [f64; 3],
    /// per field: d(u, w, θ)/dp
    pub gradient: Vec<[f64; 3]>,
}

impl NodeSensitivity {
    /// |(u, w)| [m] and its gradient (NaN gradient at zero displacement).
    pub fn magnitude(&self) -> (f64, Vec<f64>) {
        let [u, w, _] = self.value;
        let m = u.hypot(w);
        (
            m,
            self.gradient
                .iter()
                .map(|g| (u * g[0] + w * g[1]) / m)
                .collect(),
        )
    }
}

/// Displacement of `node` and its gradient for each field: three adjoint solves (one per
/// dof; a fixed dof has value and gradient 0) with the factorization in `adj`.
pub fn node_sensitivity(
    adj: &mut Adjoint,
    node: usize,
    fields: &[DesignField],
) -> Result<NodeSensitivity> {
    let model = adj.model();
    if node >= model.n_nodes() {
        return Err(Error::InvalidInput(format!(
            "node {node} does not exist (the model has {} nodes)",
            model.n_nodes()
        )));
    }
    let mut value = [0.0; 3];
    let mut gradient = vec![[0.0; 3]; fields.len()];
    let rps = adj.design_derivatives(fields);
    for d in 0..3 {
        let g = 3 * node + d;
        value[d] = adj.state()[g];
        if model.free_index()[g] == NOT_FREE {
            continue;
        }
        let mut e = vec![0.0; model.n_dofs()];
        e[g] = 1.0;
        for (i, v) in adj
            .functional_gradient_with(&e, &rps)
            .into_iter()
            .enumerate()
        {
            gradient[i][d] = v;
        }
    }
    Ok(NodeSensitivity {
        node,
        value,
        gradient,
    })
}

/// |(u, w)| [m] of `node` and its gradient for each field by one adjoint solve
/// (∂|d|/∂u = (u e_u + w e_w)/|d|): the compliance's gradient without the three solves of
/// [`node_sensitivity`]. A node that does not move has no gradient (an error).
pub fn magnitude_sensitivity(
    adj: &mut Adjoint,
    node: usize,
    fields: &[DesignField],
) -> Result<(f64, Vec<f64>)> {
    let model = adj.model();
    if node >= model.n_nodes() {
        return Err(Error::InvalidInput(format!(
            "node {node} does not exist (the model has {} nodes)",
            model.n_nodes()
        )));
    }
    let (u, w) = (adj.state()[3 * node], adj.state()[3 * node + 1]);
    let m = u.hypot(w);
    if !(m > 0.0) {
        return Err(Error::InvalidInput(format!(
            "node {node} does not move: its displacement magnitude has no gradient"
        )));
    }
    let mut dj = vec![0.0; model.n_dofs()];
    dj[3 * node] = u / m;
    dj[3 * node + 1] = w / m;
    Ok((m, adj.functional_gradient(&dj, fields)))
}

/// The gradient of a critical point's load factor.
#[derive(Clone, Debug)]
pub struct CriticalSensitivity {
    pub kind: CriticalKind,
    pub load_factor: f64,
    /// per field: dλc/dp
    pub gradient: Vec<f64>,
    /// per field: |φᵀ ∂R/∂p| / (‖φ‖ ‖∂R/∂p‖), the part of the design change that breaks a
    /// bifurcation into a limit point (≈ 0 for a change that keeps the bifurcation; where it
    /// is not small the bifurcation load is not differentiable in p). Zero for a limit point.
    pub symmetry_breaking: Vec<f64>,
    /// the load factor as the path's location reported it (`load_factor` is refined from it
    /// at a bifurcation, [`refine_bifurcation`]; equal at a limit point)
    pub located_load_factor: f64,
    /// was a bifurcation refined ([`refine_bifurcation`] converged within [`MAX_REFINEMENT`]
    /// of the located load)? false at a limit point, and where the refinement failed: then
    /// the value and the gradient are those of the located point (its error, up to ~1e-5
    /// relative, is in both)
    pub refined: bool,
    /// Newton steps of the refinement (0 at a limit point)
    pub refinement_iterations: usize,
}

/// A refined bifurcation load farther than this (relative) from the located one is not
/// trusted (the location's own error is ~1e-5 at worst): the located point is used.
pub const MAX_REFINEMENT: f64 = 1e-3;

/// dλc/dp of the critical point `cp` of the path under reference load `fref` (3n) for each
/// field.
///
/// * Limit point: dλc/dp = φᵀ(∂f_int/∂p)/(φᵀF), φ the critical mode (no solve); that is
///   −φᵀ(∂R/∂p)/(φᵀF) for the residual R = λF − f_int of the issue (here R = f_int − λF).
/// * Bifurcation: dλc/dp = −μ_p/μ_λ with μ_p = φᵀ(∂K/∂p + ∂K/∂u[u_p])φ and
///   μ_λ = φᵀ ∂K/∂u[u_λ]φ along the primary path, φ unit. K is singular along φ there, so
///   u_λ = x⊥ + αφ (K x⊥ = F in the complement of φ) with α from the bifurcation equation
///   c + 2bα + aα² = 0 (a = φᵀK_u[φ]φ, b = φᵀK_u[x⊥]φ, c = φᵀK_u[x⊥]x⊥; of its two roots,
///   one per branch, the one nearest the φ-component of `tangent_hint`, the traced path's
///   du/dλ, else nearest 0), and u_p = y⊥ + βφ (K y⊥ = −∂R/∂p) with β from
///   φᵀ(K_u[u_p]u_λ + K_p u_λ) = 0. For a symmetric (pitchfork) bifurcation a = c = 0 and α = 0.
///   The located point is first refined to the bifurcation itself ([`refine_bifurcation`]:
///   the location stops with a small but nonzero eigenvalue, a load factor off by up to
///   ~1e-5 relative); the solves use the factorization there with φ projected out of the
///   right-hand side and the result.
pub fn critical_load_gradient(
    model: &Model,
    fref: &[f64],
    cp: &CriticalPoint,
    fields: &[DesignField],
    tangent_hint: Option<&[f64]>,
) -> Result<CriticalSensitivity> {
    model.check_state(&cp.state)?;
    if fref.len() != model.n_dofs() || cp.mode.len() != model.n_dofs() {
        return Err(Error::InvalidInput(format!(
            "load vector ({}) and mode ({}) must have {} entries",
            fref.len(),
            cp.mode.len(),
            model.n_dofs()
        )));
    }
    let mut phi = cp.mode.clone();
    for (g, v) in phi.iter_mut().enumerate() {
        if model.free_index()[g] == NOT_FREE {
            *v = 0.0;
        }
    }
    let norm = free_dot(model, &phi, &phi).sqrt();
    if !(norm > 0.0 && norm.is_finite()) {
        return Err(Error::InvalidInput("the critical mode is zero".into()));
    }
    phi.iter_mut().for_each(|v| *v /= norm);
    match cp.kind {
        CriticalKind::Limit => {
            let rps = residual_design_derivatives(model, &cp.state, fields);
            let phi_f = free_dot(model, &phi, fref);
            if !(phi_f.abs() > 0.0) {
                return Err(Error::InvalidInput(
                    "limit point with a mode orthogonal to the load (φᵀF = 0)".into(),
                ));
            }
            Ok(CriticalSensitivity {
                kind: cp.kind,
                load_factor: cp.load_factor,
                gradient: rps
                    .iter()
                    .map(|rp| free_dot(model, &phi, rp) / phi_f)
                    .collect(),
                symmetry_breaking: vec![0.0; fields.len()],
                located_load_factor: cp.load_factor,
                refined: false,
                refinement_iterations: 0,
            })
        }
        CriticalKind::Bifurcation => {
            // the located point carries a location error (its eigenvalue is not exactly 0):
            // refine it first, so the derivatives are taken at the bifurcation itself
            // (kept only where it converges near the located load: the location is far more
            // accurate than MAX_REFINEMENT; elsewhere the located point is used, as reported)
            let refined = refine_bifurcation(model, fref, cp, &phi, tangent_hint)
                .ok()
                .filter(|r| {
                    (r.load_factor - cp.load_factor).abs() <= MAX_REFINEMENT * cp.load_factor.abs()
                });
            let (state, phi, load_factor, iterations) = match &refined {
                Some(r) => (&r.state, &r.phi, r.load_factor, r.iterations),
                None => (&cp.state, &phi, cp.load_factor, 0),
            };
            let rps = residual_design_derivatives(model, state, fields);
            let mut adj = Adjoint::at_bifurcation(model, state)?;
            let t = primary_tangent(&mut adj, fref, phi, tangent_hint)?;
            let mut gradient = Vec::with_capacity(fields.len());
            let mut breaking = Vec::with_capacity(fields.len());
            for (f, rp) in fields.iter().zip(&rps) {
                let rp_norm = free_dot(model, rp, rp).sqrt();
                let cphi = free_dot(model, phi, rp);
                breaking.push(if rp_norm > 0.0 {
                    cphi.abs() / rp_norm
                } else {
                    0.0
                });
                // u_p = y⊥ + βφ at fixed λ on the primary family: K y⊥ = −∂R/∂p, and β from
                // φᵀ(K_u[u_p] u' + K_p u') = 0 (the mixed λ-p derivative of R, times φ)
                let mut rhs = rp.clone();
                project(model, phi, &mut rhs);
                let mut y = adj.solve_global(&rhs);
                y.iter_mut().for_each(|v| *v = -*v);
                project(model, phi, &mut y);
                let kp_phi = free_dot(model, phi, &tangent_design_action(model, state, f, phi));
                let kp_up = free_dot(model, phi, &tangent_design_action(model, state, f, &t.up));
                let beta = -(k3(model, state, phi, &y, &t.up) + kp_up) / t.mu_lambda;
                let mu_p = kp_phi + k3(model, state, phi, &y, phi) + beta * t.a;
                gradient.push(-mu_p / t.mu_lambda);
            }
            Ok(CriticalSensitivity {
                kind: cp.kind,
                load_factor,
                gradient,
                symmetry_breaking: breaking,
                located_load_factor: cp.load_factor,
                refined: refined.is_some(),
                refinement_iterations: iterations,
            })
        }
    }
}

/// v ← v − (φᵀv) φ over the free dofs (φ unit).
fn project(model: &Model, phi: &[f64], v: &mut [f64]) {
    let c = free_dot(model, phi, v);
    v.iter_mut().zip(phi).for_each(|(a, p)| *a -= c * p);
}

/// The third-derivative contraction φᵀ (∂K/∂u[v]) w at `state`.
fn k3(model: &Model, state: &[f64], phi: &[f64], v: &[f64], w: &[f64]) -> f64 {
    free_dot(model, phi, &tangent_state_action(model, state, v, w))
}

/// The primary path's tangent at a bifurcation (`adj` factorized there, φ its unit mode).
struct PrimaryTangent {
    /// du/dλ = x⊥ + αφ (3n)
    up: Vec<f64>,
    /// φᵀ K_u[φ] φ
    a: f64,
    /// ∂μ/∂λ = φᵀ K_u[u'] φ
    mu_lambda: f64,
}

/// u' = x⊥ + αφ with K x⊥ = F in the complement of φ and α the root of the bifurcation
/// equation c + 2bα + aα² = 0 (φᵀ of the second path derivative, φᵀF = 0) nearest the
/// φ-component of `tangent_hint` (else nearest 0); see [`critical_load_gradient`].
fn primary_tangent(
    adj: &mut Adjoint,
    fref: &[f64],
    phi: &[f64],
    tangent_hint: Option<&[f64]>,
) -> Result<PrimaryTangent> {
    let model = adj.model();
    let state = adj.state().to_vec();
    let mut f_perp = fref.to_vec();
    project(model, phi, &mut f_perp);
    let mut x = adj.solve_global(&f_perp);
    project(model, phi, &mut x);
    let a = k3(model, &state, phi, phi, phi);
    let b = k3(model, &state, phi, &x, phi);
    let c = k3(model, &state, phi, &x, &x);
    let hint = tangent_hint.map(|t| free_dot(model, phi, t));
    let alpha = bifurcation_root(a, b, c, hint);
    let up: Vec<f64> = x.iter().zip(phi).map(|(xi, p)| xi + alpha * p).collect();
    let mu_lambda = b + alpha * a;
    if !(mu_lambda.abs() > 0.0 && mu_lambda.is_finite()) {
        return Err(Error::Convergence(
            "the zero eigenvalue does not change along the path (∂μ/∂λ = 0): the \
             bifurcation load has no derivative"
                .into(),
        ));
    }
    Ok(PrimaryTangent { up, a, mu_lambda })
}

/// A bifurcation refined from its located point.
#[derive(Clone, Debug)]
pub struct RefinedBifurcation {
    pub load_factor: f64,
    /// the equilibrium state (3n) at `load_factor`
    pub state: Vec<f64>,
    /// the critical mode (3n, unit over the free dofs, zero elsewhere)
    pub phi: Vec<f64>,
    /// φᵀKφ at the refined state (element-wise, the accuracy of the Rayleigh quotient)
    pub eigenvalue: f64,
    /// Newton steps taken
    pub iterations: usize,
}

/// Newton on the equations of a bifurcation of the primary path, R(u, λ) = 0 and μ(u) = 0
/// (μ the eigenvalue of K closest to zero), from a located point whose eigenvalue is small but
/// not zero (the location stops on the λ-bracket, or where its corrector fails next to the
/// near-null mode). Each step: the mode by inverse iteration with the factorization of the
/// current state, μ = φᵀKφ, λ ← λ − μ/μ_λ (μ_λ from [`primary_tangent`]), the state
/// predicted along u' = du/dλ, then corrected by Newton at fixed λ with φ projected out of
/// right-hand sides and corrections (which keeps it on the primary path: a pitchfork's φᵀR is
/// zero by symmetry, round-off aside). Quadratic convergence; a located point 1e-5 off in λ is
/// at round-off after two steps. `phi0`: the located mode (3n, unit over the free dofs).
///
/// Errors: [`Error::Convergence`] when the steps do not shrink to round-off in 8 iterations
/// or an equilibrium correction does not converge.
pub fn refine_bifurcation(
    model: &Model,
    fref: &[f64],
    cp: &CriticalPoint,
    phi0: &[f64],
    tangent_hint: Option<&[f64]>,
) -> Result<RefinedBifurcation> {
    let mut state = cp.state.clone();
    let mut lam = cp.load_factor;
    let mut phi = phi0.to_vec();
    let fref_norm = free_dot(model, fref, fref).sqrt();
    let unit = |v: &mut Vec<f64>, like: &[f64]| -> Result<()> {
        let n = free_dot(model, v, v).sqrt();
        if !(n > 0.0 && n.is_finite()) {
            return Err(Error::Convergence(
                "the critical mode vanished while refining the bifurcation".into(),
            ));
        }
        let s = if free_dot(model, v, like) < 0.0 {
            -1.0
        } else {
            1.0
        };
        v.iter_mut().for_each(|x| *x *= s / n);
        Ok(())
    };
    let mut last_step = f64::INFINITY;
    for it in 0..8 {
        let mut adj = Adjoint::at_bifurcation(model, &state)?;
        for _ in 0..2 {
            let mut y = adj.solve_global(&phi);
            unit(&mut y, &phi)?;
            phi = y;
        }
        let mu = free_dot(model, &phi, &tangent_action(model, &state, &phi));
        let t = primary_tangent(&mut adj, fref, &phi, tangent_hint)?;
        let dl = -mu / t.mu_lambda;
        // round-off of λ: the eigenvalue's own floor ε·‖K‖ over the slope is far below this
        if dl.abs() <= 1e-14 * lam.abs().max(1e-300) || (it > 0 && dl.abs() >= last_step) {
            if dl.abs() > 1e-9 * lam.abs() {
                return Err(Error::Convergence(format!(
                    "refining the bifurcation at λ = {lam:e}: the Newton steps stopped shrinking \
                     at {dl:e}"
                )));
            }
            return Ok(RefinedBifurcation {
                load_factor: lam,
                state,
                phi,
                eigenvalue: mu,
                iterations: it,
            });
        }
        last_step = dl.abs();
        lam += dl;
        for (s, u) in state.iter_mut().zip(&t.up) {
            *s += dl * u;
        }
        model.complete_state(&mut state);
        correct_at_fixed_load(model, fref, fref_norm, lam, &phi, &mut state)?;
    }
    Err(Error::Convergence(format!(
        "refining the bifurcation at λ = {lam:e}: no convergence in 8 Newton steps"
    )))
}

/// Newton at fixed load factor with the mode φ projected out (see [`refine_bifurcation`]),
/// to a relative residual of 1e-12 (or the float64 floor of the internal force).
fn correct_at_fixed_load(
    model: &Model,
    fref: &[f64],
    fref_norm: f64,
    lam: f64,
    phi: &[f64],
    state: &mut [f64],
) -> Result<()> {
    for _ in 0..10 {
        // the factorization of the state; its assembly gives the internal force
        let mut adj = Adjoint::at_bifurcation(model, state)?;
        let mut r: Vec<f64> = adj
            .ws
            .fint
            .iter()
            .zip(fref)
            .map(|(f, p)| f - lam * p)
            .collect();
        let norm = free_dot(model, &r, &r).sqrt();
        let floor = adj.ws.residual_floor(lam, fref_norm);
        if norm <= 1e-12 * (lam.abs() * fref_norm) || norm <= floor {
            return Ok(());
        }
        project(model, phi, &mut r);
        let mut d = adj.solve_global(&r);
        project(model, phi, &mut d);
        for (s, v) in state.iter_mut().zip(&d) {
            *s -= v;
        }
        model.complete_state(state);
    }
    Err(Error::Convergence(format!(
        "refining the bifurcation: the equilibrium at λ = {lam:e} did not converge"
    )))
}

/// The root α of c + 2bα + aα² = 0 of the primary path: the one nearest `hint` (the traced
/// path's φ-component per unit λ), else the one nearest 0; a linear equation when a ≈ 0.
fn bifurcation_root(a: f64, b: f64, c: f64, hint: Option<f64>) -> f64 {
    let scale = b.abs().max(f64::MIN_POSITIVE);
    let target = hint.filter(|h| h.is_finite()).unwrap_or(0.0);
    if a.abs() <= 1e-12 * scale {
        return if b != 0.0 { -c / (2.0 * b) } else { 0.0 };
    }
    let disc = (b * b - a * c).max(0.0).sqrt();
    // numerically stable pair of roots
    let q = -(b + b.signum() * disc);
    let (r1, r2) = (q / a, if q != 0.0 { c / q } else { 0.0 });
    if (r1 - target).abs() <= (r2 - target).abs() {
        r1
    } else {
        r2
    }
}

/// Newton tolerances for states whose derivatives are taken (and for the finite-difference
/// checks of them): the residual to round-off, so a state's error is far below the changes
/// a design step makes.
pub fn tight_newton() -> crate::control::NewtonOptions {
    crate::control::NewtonOptions {
        tol: 1e-12,
        tol_disp: 1e-13,
        max_iter: 40,
    }
}

/// The converged state (3n) under the dead load `fref` (load factor 1), by load control with
/// [`tight_newton`] tolerances.
pub fn solve_state(model: &Model, fref: &[f64]) -> Result<Vec<f64>> {
    let ctl = crate::control::load::LoadControl {
        newton: tight_newton(),
        ..Default::default()
    };
    let path = crate::control::load::solve(model, fref, &ctl).map_err(|f| f.error)?;
    path.states
        .last()
        .cloned()
        .ok_or_else(|| Error::Convergence("no converged state".into()))
}

/// The first critical point on the arc-length path of the dead load `fref` (as
/// `FinRay.max_allowable_force` traces it: first load step 0.1, up to `max_load_factor`,
/// until |u| of global dof `watch.0` reaches `watch.1`), located to `critical_tol`; None when
/// the path meets none. Also returns the trace (its states, for the self-contact check).
pub fn first_critical_point(
    model: &Model,
    fref: &[f64],
    max_load_factor: f64,
    watch: Option<(usize, f64)>,
    critical_tol: f64,
) -> Result<(Option<CriticalPoint>, crate::control::continuation::Trace)> {
    use crate::control::arclength::{self, ArcLengthControl};
    use crate::control::critical::CriticalOptions;
    let ctl = ArcLengthControl {
        initial_load_step: 0.1,
        max_load_factor,
        watch,
        critical: CriticalOptions {
            max_critical: Some(1),
            tol: critical_tol,
            ..Default::default()
        },
        newton: tight_newton(),
        ..Default::default()
    };
    let trace = arclength::solve(model, fref, &ctl).map_err(|f| f.error)?;
    Ok((trace.critical.first().cloned(), trace))
}
