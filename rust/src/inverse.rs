//! Deformation → force: estimate unknown nodal loads from observed displacements.
//!
//! Unknowns `p` (np values) are the components of dead point loads at chosen global dofs:
//! `F(p) = Σ_j p_j e_{dof_j}` ([N] for forces, [N·m] for moments). Observations `y` are the
//! displacements (u, w) [m] of some nodes, `y ≈ S u(p)`. The estimate minimises
//! `‖S u(p) − y‖²` by Gauss–Newton, damped Levenberg–Marquardt style when a step does not
//! decrease the misfit:
//!
//! - each forward evaluation `u(p)` is an equilibrium solve `F_int(u) = F(p)` by Newton,
//!   started from the previous equilibrium (the previous iterate, or the previous frame of a
//!   sequence: a warm start); if Newton fails from there the load change is split into
//!   sub-steps (continuation in `p`);
//! - the sensitivities are exact: `∂u/∂p_j = K⁻¹ e_{dof_j}` with `K` the tangent factorized at
//!   the converged state (the Newton loop here ends with that factorization), one triangular
//!   solve per unknown; `J = S ∂u/∂p`;
//! - the reported covariance is `σ² (JᵀJ)⁻¹` at the estimate (first-order propagation of
//!   independent Gaussian noise σ on every observed component);
//! - a rank-deficient or ill-conditioned `JᵀJ` (after scaling its columns to unit length)
//!   raises [`Error::Unobservable`] instead of returning a number.
//!
//! A cold start (no previous frame) minimises `‖r‖² + reg·max(diag JᵀJ)·pᵀWp` with `reg`
//! relaxed 1 → 0 over the accepted steps (a ridge continuation): a force along a stiff member
//! hardly shows in the undeformed tangent, and a plain first Gauss–Newton step would make it
//! huge. A warm start takes plain Gauss–Newton steps.
//!
//! With an unknown location, each candidate node gets its own fit (each warm-started from its
//! own previous frame; cold candidates are fitted to convergence, warm ones get
//! `locate_iter` iterations and the promising ones are then converged) and the candidate with
//! the smallest misfit wins.

use std::sync::Arc;

use nalgebra::{DMatrix, DVector, SymmetricEigen};

use crate::control::{NewtonOptions, StepFailure, Workspace};
use crate::error::{dof_name, invalid, Error, Result};
use crate::linalg::FactorError;
use crate::model::{Model, NOT_FREE};

/// Options of the estimator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InverseOptions {
    /// tolerances of every forward equilibrium solve
    pub newton: NewtonOptions,
    /// Gauss–Newton iterations per frame (and candidate)
    pub max_iter: usize,
    /// converged when the step's predicted change of the observations, ‖J Δp‖, is below
    /// `tol` × the model size
    pub tol: f64,
    /// smallest reciprocal condition number of the column-scaled JᵀJ that counts as
    /// observable
    pub rcond: f64,
    /// smallest fraction of a load change the forward continuation may take inside the
    /// fit (a failed step is then damped instead)
    pub min_substep: f64,
    /// unknown location: Gauss–Newton iterations every candidate gets before the most
    /// promising ones are iterated to convergence
    pub locate_iter: usize,
}

impl Default for InverseOptions {
    fn default() -> Self {
        Self {
            newton: NewtonOptions {
                tol: 1e-12,
                tol_disp: 1e-12,
                max_iter: 15,
            },
            max_iter: 50,
            tol: 1e-12,
            rcond: 1e-12,
            min_substep: 1.0 / 8.0,
            locate_iter: 3,
        }
    }
}

impl InverseOptions {
    pub fn validate(&self) -> Result<()> {
        self.newton.validate()?;
        let bad = |m: String| Err(Error::InvalidOption(m));
        if self.max_iter == 0 {
            return bad("max_iter must be at least 1".into());
        }
        if !(self.tol > 0.0 && self.tol < 1.0) {
            return bad(format!("tol must be in (0, 1), got {}", self.tol));
        }
        if !(self.rcond > 0.0 && self.rcond < 1.0) {
            return bad(format!("rcond must be in (0, 1), got {}", self.rcond));
        }
        if self.locate_iter == 0 {
            return bad("locate_iter must be at least 1".into());
        }
        if !(self.min_substep > 0.0 && self.min_substep < 1.0) {
            return bad(format!(
                "min_substep must be in (0, 1), got {}",
                self.min_substep
            ));
        }
        Ok(())
    }
}

/// Where the unknown loads act.
#[derive(Clone, Debug, PartialEq)]
pub enum LoadLocation {
    /// an unknown force (fx, fy) — and moment, if asked — at each of these nodes
    Known(Vec<usize>),
    /// one unknown force (and moment) at one of these nodes, which one unknown too
    Candidates(Vec<usize>),
}

/// One estimate.
#[derive(Clone, Debug, Default)]
pub struct Estimate {
    /// the unknowns: per load node (fx [N], fy [N]) or (fx, fy, m [N·m])
    pub params: Vec<f64>,
    /// global dof each unknown loads
    pub param_dofs: Vec<usize>,
    /// (JᵀJ)⁻¹ (np × np, row-major) at the estimate: the covariance per unit noise variance
    /// [N²/m²]; multiply by σ² [m²]
    pub unit_covariance: Vec<f64>,
    /// J = ∂(observations)/∂(unknowns) at the estimate (2·n_obs × np, row-major) [m/N]
    pub jacobian: Vec<f64>,
    /// model minus observed, per observed component (2·n_obs) [m]
    pub residuals: Vec<f64>,
    /// converged global state (3n: u, w, θ per node) at the estimate
    pub state: Vec<f64>,
    /// index of the chosen candidate (0 with known locations)
    pub candidate: usize,
    /// per candidate: sum of squared residuals [m²] (infinite: the fit failed)
    pub candidate_costs: Vec<f64>,
    /// Gauss–Newton iterations (accepted and rejected steps) of the chosen fit
    pub iterations: usize,
    /// Newton iterations and factorizations spent on the whole frame (all candidates)
    pub newton_iterations: usize,
    pub factorizations: usize,
    /// negative eigenvalues of the tangent at the estimate (0: a stable equilibrium)
    pub negative_eigenvalues: usize,
    /// reciprocal condition number of the column-scaled JᵀJ
    pub rcond: f64,
}

impl Estimate {
    /// Sum of squared residuals [m²].
    pub fn cost(&self) -> f64 {
        self.residuals.iter().map(|r| r * r).sum()
    }
}

/// A warm start: an equilibrium state and the unknowns it is in equilibrium with.
#[derive(Clone, Debug)]
struct Warm {
    state: Vec<f64>,
    p: Vec<f64>,
}

/// Counters of one frame.
#[derive(Default)]
struct Counters {
    newton_iterations: usize,
}

/// `nodes` exist in a model of `n` nodes and none is given twice; `what` names the list.
fn distinct_nodes(nodes: &[usize], n: usize, what: &str) -> Result<()> {
    let mut seen = vec![false; n];
    for &k in nodes {
        if k >= n {
            return Err(invalid(format!(
                "{what} node {k} does not exist (the model has {n} nodes)"
            )));
        }
        if seen[k] {
            return Err(invalid(format!("{what} node {k} is given twice")));
        }
        seen[k] = true;
    }
    Ok(())
}

fn step_failure_text(f: StepFailure) -> String {
    f.to_string()
}

/// Newton at the fixed load `fref` from `state` (updated in place). `factor_valid` says the
/// workspace's factorization is the tangent at `state`; on success it is the tangent at the
/// converged state (so the sensitivities there cost one solve each).
fn newton(
    ws: &mut Workspace,
    state: &mut [f64],
    fref: &[f64],
    opts: &NewtonOptions,
    factor_valid: &mut bool,
    counters: &mut Counters,
) -> std::result::Result<usize, StepFailure> {
    let fnorm = fref.iter().map(|v| v * v).sum::<f64>().sqrt();
    let mut first = f64::NAN;
    let mut prev = f64::INFINITY;
    for it in 0..=opts.max_iter {
        ws.assemble(state);
        let (r, scale) = ws.residual(1.0, fref, fnorm);
        let rel = r / scale;
        if !rel.is_finite() {
            return Err(StepFailure::NotFinite);
        }
        if !*factor_valid {
            match ws.factorize() {
                Ok(_) => *factor_valid = true,
                Err(FactorError::Singular { free_dof, .. }) => {
                    return Err(StepFailure::Singular { free_dof })
                }
                Err(FactorError::NotFinite) => return Err(StepFailure::NotFinite),
            }
        }
        let c = ws.correction().ok_or(StepFailure::NotFinite)?;
        let state_norm = ws
            .free_dofs
            .iter()
            .zip(&ws.disp_weight)
            .map(|(&g, w)| (state[g] * w).abs())
            .fold(0.0, f64::max);
        let roundoff = 64.0 * f64::EPSILON * (1.0 + state_norm);
        if c <= opts.tol_disp && (rel <= opts.tol || c <= roundoff) {
            return Ok(it);
        }
        if it == opts.max_iter {
            return Err(StepFailure::MaxIterations { residual: rel });
        }
        if it == 0 {
            first = rel;
        } else if rel > 1e6 * first.max(opts.tol) || rel > 1e12 || (it >= 3 && rel > 0.5 * prev) {
            // Diverging, or stagnating where Newton near a regular solution converges
            // quadratically: fail fast, the caller cuts the load change.
            return Err(StepFailure::Diverged { residual: rel });
        }
        prev = rel;
        ws.apply_correction(state);
        *factor_valid = false;
        counters.newton_iterations += 1;
    }
    Err(StepFailure::MaxIterations { residual: f64::NAN })
}

/// One unknown: the load it scales, as (global dof, coefficient) pairs (a coefficient 0 is
/// unused). A force component: `[(dof, 1), (dof, 0)]`; a force of known direction (dx, dy)
/// at node l: `[(3l, dx), (3l + 1, dy)]`.
pub type Param = [(usize, f64); 2];

fn set_load(fref: &mut [f64], params: &[Param], p: &[f64]) {
    fref.fill(0.0);
    for (prm, &v) in params.iter().zip(p) {
        for &(d, c) in prm {
            if c != 0.0 {
                fref[d] += v * c;
            }
        }
    }
}

/// Equilibrium at `F(p_to)` from `state`, an equilibrium at `F(p_from)`: Newton directly, or
/// sub-steps in `p` when that fails.
#[allow(clippy::too_many_arguments)]
fn forward(
    ws: &mut Workspace,
    state: &mut Vec<f64>,
    dofs: &[Param],
    p_from: &[f64],
    p_to: &[f64],
    opts: &InverseOptions,
    factor_valid: &mut bool,
    counters: &mut Counters,
    fref: &mut [f64],
) -> std::result::Result<(), StepFailure> {
    let mut t = 0.0f64;
    let mut step = 1.0f64;
    let mut trial = state.clone();
    let mut pt = vec![0.0; p_to.len()];
    while t < 1.0 {
        let target = (t + step).min(1.0);
        for ((q, a), b) in pt.iter_mut().zip(p_from).zip(p_to) {
            *q = a + target * (b - a);
        }
        set_load(fref, dofs, &pt);
        trial.copy_from_slice(state);
        let outcome =
            newton(ws, &mut trial, fref, &opts.newton, factor_valid, counters).and_then(|it| {
                match ws.last_inertia {
                    // past a limit point or bifurcation: not an equilibrium the finger can hold
                    Some(i) if i.negative > 0 => Err(StepFailure::Singular { free_dof: 0 }),
                    _ => Ok(it),
                }
            });
        match outcome {
            Ok(it) => {
                std::mem::swap(state, &mut trial);
                t = target;
                if it <= 4 {
                    step = (step * 2.0).min(1.0);
                }
            }
            Err(why) => {
                ws.assembled = false;
                *factor_valid = false;
                step *= 0.5;
                if step < opts.min_substep {
                    return Err(why);
                }
            }
        }
    }
    Ok(())
}

/// J (m × np, row-major) = S K⁻¹ B with the factorization in `ws` (tangent at the state).
fn jacobian(ws: &mut Workspace, obs_dofs: &[usize], dofs: &[Param], buf: &mut [f64]) -> Vec<f64> {
    let fi = ws.model.free_index();
    let np = dofs.len();
    let mut j = vec![0.0; obs_dofs.len() * np];
    for (c, prm) in dofs.iter().enumerate() {
        buf.fill(0.0);
        for &(d, coef) in prm {
            if coef != 0.0 {
                buf[fi[d]] += coef;
            }
        }
        ws.factor.solve_in_place(buf);
        for (r, &o) in obs_dofs.iter().enumerate() {
            if fi[o] != NOT_FREE {
                j[r * np + c] = buf[fi[o]];
            }
        }
    }
    j
}

/// JᵀJ and Jᵀr.
fn normal_equations(j: &[f64], r: &[f64], np: usize) -> (DMatrix<f64>, DVector<f64>) {
    let m = r.len();
    let mut a = DMatrix::zeros(np, np);
    let mut g = DVector::zeros(np);
    for i in 0..m {
        let row = &j[i * np..(i + 1) * np];
        for c in 0..np {
            g[c] += row[c] * r[i];
            for d in 0..np {
                a[(c, d)] += row[c] * row[d];
            }
        }
    }
    (a, g)
}

/// ‖J·dp‖: the change of the fitted observations a parameter step `dp` predicts [m].
fn predicted_change(j: &[f64], dp: &DVector<f64>, np: usize) -> f64 {
    let m = j.len() / np.max(1);
    (0..m)
        .map(|i| {
            let v: f64 = (0..np).map(|c| j[i * np + c] * dp[c]).sum();
            v * v
        })
        .sum::<f64>()
        .sqrt()
}

/// Describe unknown `k` for messages.
fn param_name(prm: &Param) -> String {
    let dof = prm[0].0;
    if prm[1].1 != 0.0 || prm[0].1 != 1.0 {
        return format!(
            "force along ({:.3}, {:.3}) at node {}",
            prm[0].1,
            prm[1].1,
            dof / 3
        );
    }
    let name = match dof % 3 {
        0 => "fx",
        1 => "fy",
        _ => "moment",
    };
    format!("{name} at node {}", dof / 3)
}

/// Reciprocal condition number of the column-scaled JᵀJ, or the unobservability error.
fn observability(a: &DMatrix<f64>, dofs: &[Param], rcond_min: f64) -> Result<f64> {
    let np = a.nrows();
    let d: Vec<f64> = (0..np).map(|k| a[(k, k)].sqrt()).collect();
    for (k, &dk) in d.iter().enumerate() {
        if !(dk > 0.0 && dk.is_finite()) {
            return Err(Error::Unobservable(format!(
                "the observed displacements do not depend on the unknown {} (zero sensitivity)",
                param_name(&dofs[k])
            )));
        }
    }
    let scaled = DMatrix::from_fn(np, np, |i, j| a[(i, j)] / (d[i] * d[j]));
    let eig = SymmetricEigen::new(scaled);
    let (mut kmin, mut lmin, mut lmax) = (0, f64::INFINITY, 0.0f64);
    for (k, &l) in eig.eigenvalues.iter().enumerate() {
        if l < lmin {
            lmin = l;
            kmin = k;
        }
        lmax = lmax.max(l);
    }
    let rcond = lmin.max(0.0) / lmax;
    if !(rcond >= rcond_min) {
        let v = eig.eigenvectors.column(kmin);
        let mut parts: Vec<(f64, usize)> = v.iter().map(|x| x.abs()).zip(0..np).collect();
        parts.sort_by(|x, y| y.0.total_cmp(&x.0));
        let combo: Vec<String> = parts
            .iter()
            .take(3)
            .filter(|(w, _)| *w > 0.1)
            .map(|&(_, k)| param_name(&dofs[k]))
            .collect();
        return Err(Error::Unobservable(format!(
            "the observations cannot determine the unknowns: JᵀJ is rank-deficient or ill-conditioned \
             (reciprocal condition {rcond:.2e} < {rcond_min:.1e}); the unresolved combination involves {}",
            combo.join(", ")
        )));
    }
    Ok(rcond)
}

/// Result of one candidate's fit.
struct Fit {
    warm: Warm,
    jacobian: Vec<f64>,
    unit_covariance: Vec<f64>,
    residuals: Vec<f64>,
    iterations: usize,
    negative: usize,
    rcond: f64,
    /// false: stopped at the iteration budget before convergence
    converged: bool,
}

impl Fit {
    fn cost(&self) -> f64 {
        self.residuals.iter().map(|v| v * v).sum()
    }
}

/// Gauss–Newton / Levenberg–Marquardt for one set of load dofs, from `warm`.
#[allow(clippy::too_many_arguments)]
fn fit(
    ws: &mut Workspace,
    obs_dofs: &[usize],
    dofs: &[Param],
    warm: &Warm,
    y: &[f64],
    opts: &InverseOptions,
    counters: &mut Counters,
    budget: usize,
) -> Result<Fit> {
    let model = ws.model;
    let np = dofs.len();
    let nf = model.n_free();
    let mut fref = vec![0.0; model.n_dofs()];
    let mut buf = vec![0.0; nf];
    let mut state = warm.state.clone();
    let mut p = warm.p.clone();
    let mut factor_valid = false;
    // Bring the warm state to equilibrium (normally 0 iterations) and factorize there.
    set_load(&mut fref, dofs, &p);
    ws.assembled = false;
    if newton(
        ws,
        &mut state,
        &fref,
        &opts.newton,
        &mut factor_valid,
        counters,
    )
    .is_err()
    {
        // Fall back to a cold start.
        state.fill(0.0);
        p.fill(0.0);
        set_load(&mut fref, dofs, &p);
        ws.assembled = false;
        factor_valid = false;
        newton(
            ws,
            &mut state,
            &fref,
            &opts.newton,
            &mut factor_valid,
            counters,
        )
        .map_err(|e| {
            Error::Convergence(format!(
                "the unloaded structure is not in equilibrium: {}",
                step_failure_text(e)
            ))
        })?;
    }
    let residual_of = |state: &[f64], out: &mut Vec<f64>| {
        out.clear();
        out.extend(obs_dofs.iter().zip(y).map(|(&o, &yo)| state[o] - yo));
    };
    let mut r = Vec::with_capacity(y.len());
    residual_of(&state, &mut r);
    let mut cost: f64 = r.iter().map(|v| v * v).sum();
    let mut j = jacobian(ws, obs_dofs, dofs, &mut buf);
    // From the undeformed state the linear sensitivities can be far from those of the
    // deformed answer (a force along a stiff member hardly shows at first, so a plain
    // Gauss–Newton step makes it huge and lands in a remote local minimum). A cold start
    // therefore minimises ‖r‖² + reg·max(diag JᵀJ)·pᵀWp (ridge, W = 1 for forces and
    // 1/size² for moments), reg = 1 → 0 by factors of 10 over the accepted steps: weakly seen
    // unknowns stay small until the deformed state shows them. Warm starts take full
    // Gauss–Newton steps.
    let cold = p.iter().all(|&v| v == 0.0);
    let mut mu = 0.0f64;
    let mut reg = if cold { 1.0 } else { 0.0f64 };
    let inv_size2 = 1.0 / (model.size() * model.size());
    let w: Vec<f64> = dofs
        .iter()
        .map(|prm| {
            if prm[0].0 % 3 == 2 && prm[1].1 == 0.0 {
                inv_size2
            } else {
                1.0
            }
        })
        .collect();
    let penalty = |p: &[f64]| -> f64 { p.iter().zip(&w).map(|(v, wk)| wk * v * v).sum() };
    let obs_tol = opts.tol * model.size();
    let mut r_try = Vec::with_capacity(y.len());
    let mut iterations = 0;
    let mut rcond;
    let mut converged = false;
    let mut stuck = false;
    // ‖J·dp‖ of the last Gauss–Newton step [m]: how far from converged the fit stopped
    let mut last_change = f64::NAN;
    for _ in 0..budget.min(opts.max_iter) {
        iterations += 1;
        let (a, g) = normal_equations(&j, &r, np);
        rcond = observability(&a, dofs, opts.rcond)?;
        let dmax = (0..np).map(|k| a[(k, k)]).fold(0.0, f64::max);
        let lam = reg * dmax;
        let mut damped = a.clone();
        let mut rhs = g.clone();
        for k in 0..np {
            damped[(k, k)] = a[(k, k)] * (1.0 + mu) + lam * w[k];
            rhs[k] += lam * w[k] * p[k];
        }
        let dp = match damped.cholesky() {
            Some(ch) => -ch.solve(&rhs),
            None => {
                return Err(Error::Unobservable(format!(
                    "JᵀJ is not positive definite (reciprocal condition {rcond:.2e})"
                )))
            }
        };
        // Predicted change of the observations.
        let pred = predicted_change(&j, &dp, np);
        last_change = pred;
        // Converged when the step would change the fit negligibly: against the model size
        // (noise-free data) or against the misfit itself (noisy data).
        let negligible = |c: f64| c <= obs_tol + 1e-6 * cost.sqrt();
        if negligible(pred) {
            // Converged with the ridge: if the plain Gauss–Newton step is negligible too, this
            // is a stationary point of the misfit itself and the fit is done; otherwise relax
            // the ridge (the relaxation must not spend the budget on a fit that is not moving).
            let plain = a.clone().cholesky().map(|ch| -ch.solve(&g));
            if reg > 0.0 && !plain.is_some_and(|dp0| negligible(predicted_change(&j, &dp0, np))) {
                reg = if reg < 1e-9 { 0.0 } else { reg * 0.1 };
                continue;
            }
            converged = true;
            break;
        }
        let p_try: Vec<f64> = p.iter().zip(dp.iter()).map(|(a, b)| a + b).collect();
        let mut s_try = state.clone();
        let ok = forward(
            ws,
            &mut s_try,
            dofs,
            &p,
            &p_try,
            opts,
            &mut factor_valid,
            counters,
            &mut fref,
        );
        let accepted = ok.is_ok() && {
            residual_of(&s_try, &mut r_try);
            let c_try: f64 = r_try.iter().map(|v| v * v).sum();
            let (obj, obj_try) = (cost + lam * penalty(&p), c_try + lam * penalty(&p_try));
            // Accept any decrease; at the noise floor allow round-off-level increases.
            if obj_try <= obj * (1.0 + 1e-12) + obs_tol * obs_tol {
                cost = c_try;
                true
            } else {
                false
            }
        };
        if accepted {
            p = p_try;
            state = s_try;
            std::mem::swap(&mut r, &mut r_try);
            // `forward` ended with the tangent factorized at the new state.
            j = jacobian(ws, obs_dofs, dofs, &mut buf);
            mu = if mu < 1e-6 { 0.0 } else { mu / 4.0 };
            reg = if reg < 1e-9 { 0.0 } else { reg * 0.1 };
        } else {
            mu = if mu == 0.0 { 1e-3 } else { mu * 10.0 };
            if mu > 1e12 {
                stuck = true;
                break;
            }
            // The workspace holds another state: refactorize at `state` for the next step.
            ws.assembled = false;
            factor_valid = false;
            set_load(&mut fref, dofs, &p);
            newton(
                ws,
                &mut state,
                &fref,
                &opts.newton,
                &mut factor_valid,
                counters,
            )
            .map_err(|e| {
                Error::Convergence(format!("re-solving the last accepted state failed: {e}"))
            })?;
        }
    }
    if stuck {
        return Err(Error::Convergence(format!(
            "the force estimate cannot reduce the misfit ({:.3e} m rms) any further: every \
             step failed or increased it (the best fit may lie beyond the stable range)",
            (cost / y.len() as f64).sqrt()
        )));
    }
    if !converged && budget < opts.max_iter {
        let rcond = observability(&normal_equations(&j, &r, np).0, dofs, opts.rcond)?;
        return Ok(Fit {
            warm: Warm { state, p },
            jacobian: j,
            unit_covariance: vec![],
            residuals: r,
            iterations,
            negative: 0,
            rcond,
            converged: false,
        });
    }
    if !converged {
        return Err(Error::Convergence(format!(
            "the force estimate did not converge within max_iter = {} Gauss–Newton iterations: \
             the last step would still change the fitted displacements by {:.3e} m (converged \
             below {:.3e} m); misfit {:.3e} m rms{}",
            opts.max_iter,
            last_change,
            obs_tol + 1e-6 * cost.sqrt(),
            (cost / y.len() as f64).sqrt(),
            if reg > 0.0 {
                format!(
                    " (the cold start's ridge regularisation was still {reg:.1e}: raise max_iter)"
                )
            } else {
                String::new()
            }
        )));
    }
    // Exact tangent at the estimate is in `ws`: covariance and stability.
    let (a, _) = normal_equations(&j, &r, np);
    rcond = observability(&a, dofs, opts.rcond)?;
    let inv = a
        .clone()
        .cholesky()
        .map(|c| c.inverse())
        .ok_or_else(|| Error::Unobservable("JᵀJ is not positive definite".into()))?;
    let negative = ws.last_inertia.map_or(0, |i| i.negative);
    Ok(Fit {
        warm: Warm { state, p },
        jacobian: j,
        unit_covariance: inv.transpose().iter().copied().collect(),
        residuals: r,
        iterations,
        negative,
        rcond,
        converged: true,
    })
}

/// A force estimator on one model, one set of observed nodes and one load set-up; it keeps
/// the last estimate of each candidate as the warm start of the next frame.
#[derive(Debug)]
pub struct Estimator {
    model: Arc<Model>,
    observed: Vec<usize>,
    obs_dofs: Vec<usize>,
    location: LoadLocation,
    /// per candidate (one with known locations): the unknowns' loads
    candidates: Vec<Vec<Param>>,
    warm: Vec<Warm>,
    pub opts: InverseOptions,
}

impl Estimator {
    /// `observed`: nodes whose (u, w) are measured; `location`: where the unknown loads act;
    /// `direction`: a known force direction (dx, dy) (normalised here): one unknown magnitude
    /// [N] per load node instead of (fx, fy); `moment`: estimate a moment at each load node too.
    pub fn new(
        model: Arc<Model>,
        observed: &[usize],
        location: LoadLocation,
        direction: Option<[f64; 2]>,
        moment: bool,
        opts: InverseOptions,
    ) -> Result<Self> {
        let direction = match direction {
            None => None,
            Some([dx, dy]) => {
                let len = dx.hypot(dy);
                if !(len > 0.0 && len.is_finite()) {
                    return Err(invalid(format!(
                        "force direction ({dx}, {dy}) must be finite and non-zero"
                    )));
                }
                Some([dx / len, dy / len])
            }
        };
        opts.validate()?;
        let n = model.n_nodes();
        if observed.is_empty() {
            return Err(invalid("no observed node given"));
        }
        distinct_nodes(observed, n, "observed")?;
        let nodes = match &location {
            LoadLocation::Known(v) | LoadLocation::Candidates(v) => v,
        };
        if nodes.is_empty() {
            return Err(invalid("no load node given"));
        }
        distinct_nodes(nodes, n, "load")?;
        let per = if moment { 3 } else { 2 };
        for &l in nodes {
            for d in 0..per {
                let dof = 3 * l + d;
                let used = match (direction, d) {
                    (Some(dir), 0 | 1) => dir[d] != 0.0,
                    _ => true,
                };
                if used && model.free_index()[dof] == NOT_FREE {
                    let why = if model.fixed()[dof] {
                        "is fixed by a support"
                    } else {
                        "does not exist (every element end there is released)"
                    };
                    return Err(invalid(format!(
                        "load node {l}: dof {} {why}, so no load can be estimated there",
                        dof_name(d)
                    )));
                }
            }
        }
        let node_dofs = |l: usize| -> Vec<Param> {
            let mut v: Vec<Param> = match direction {
                Some([dx, dy]) => vec![[(3 * l, dx), (3 * l + 1, dy)]],
                None => vec![
                    [(3 * l, 1.0), (3 * l, 0.0)],
                    [(3 * l + 1, 1.0), (3 * l + 1, 0.0)],
                ],
            };
            if moment {
                v.push([(3 * l + 2, 1.0), (3 * l + 2, 0.0)]);
            }
            v
        };
        let candidates: Vec<Vec<Param>> = match &location {
            LoadLocation::Known(v) => vec![v.iter().flat_map(|&l| node_dofs(l)).collect()],
            LoadLocation::Candidates(v) => v.iter().map(|&l| node_dofs(l)).collect(),
        };
        let np = candidates[0].len();
        let m = 2 * observed.len();
        if m < np {
            return Err(Error::Unobservable(format!(
                "{m} observed components cannot determine {np} unknowns"
            )));
        }
        let obs_dofs = observed.iter().flat_map(|&o| [3 * o, 3 * o + 1]).collect();
        let warm = candidates
            .iter()
            .map(|c| Warm {
                state: vec![0.0; model.n_dofs()],
                p: vec![0.0; c.len()],
            })
            .collect();
        Ok(Self {
            model,
            observed: observed.to_vec(),
            obs_dofs,
            location,
            candidates,
            warm,
            opts,
        })
    }

    pub fn model(&self) -> &Arc<Model> {
        &self.model
    }
    pub fn observed(&self) -> &[usize] {
        &self.observed
    }
    pub fn location(&self) -> &LoadLocation {
        &self.location
    }
    /// Number of unknowns per estimate.
    pub fn n_params(&self) -> usize {
        self.candidates[0].len()
    }

    /// Forget the warm starts: the next estimate starts from the undeformed state.
    pub fn reset(&mut self) {
        for w in &mut self.warm {
            w.state.fill(0.0);
            w.p.fill(0.0);
        }
    }

    fn check_frame(&self, y: &[f64]) -> Result<()> {
        let m = self.obs_dofs.len();
        if y.len() != m {
            return Err(invalid(format!(
                "observations have {} values, expected (u, w) for each of the {} observed nodes ({m})",
                y.len(),
                self.observed.len()
            )));
        }
        if let Some(k) = y.iter().position(|v| !v.is_finite()) {
            return Err(invalid(format!(
                "observation of node {} ({}) is not finite",
                self.observed[k / 2],
                dof_name(k % 2)
            )));
        }
        Ok(())
    }

    fn estimate_with(&mut self, ws: &mut Workspace, y: &[f64]) -> Result<Estimate> {
        self.check_frame(y)?;
        let mut counters = Counters::default();
        let f0 = ws.n_factorizations;
        let nc = self.candidates.len();
        let mut costs = vec![f64::INFINITY; nc];
        let mut fits: Vec<Option<Fit>> = (0..nc).map(|_| None).collect();
        let mut first_err: Option<Error> = None;
        let note_err = |e: Error, first_err: &mut Option<Error>| {
            // An unobservable set-up outranks a convergence failure in the report.
            if first_err.is_none()
                || (matches!(e, Error::Unobservable(_))
                    && !matches!(first_err, Some(Error::Unobservable(_))))
            {
                *first_err = Some(e);
            }
        };
        // Known location: one fit to convergence. Unknown location: a few iterations for
        // every candidate, then the most promising ones to convergence.
        for c in 0..nc {
            // A cold candidate (no previous fit) is fitted to convergence: partial fits from
            // the undeformed state rank the candidates unreliably.
            let cold = self.warm[c].p.iter().all(|&v| v == 0.0);
            let budget = if nc == 1 || cold {
                self.opts.max_iter
            } else {
                self.opts.locate_iter
            };
            let r = fit(
                ws,
                &self.obs_dofs,
                &self.candidates[c],
                &self.warm[c],
                y,
                &self.opts,
                &mut counters,
                budget,
            );
            match r {
                Ok(f) => {
                    costs[c] = f.cost();
                    self.warm[c] = f.warm.clone();
                    fits[c] = Some(f);
                }
                Err(e) => {
                    self.warm[c].state.fill(0.0);
                    self.warm[c].p.fill(0.0);
                    note_err(e, &mut first_err);
                }
            }
        }
        let mut order: Vec<usize> = (0..nc).filter(|&c| fits[c].is_some()).collect();
        order.sort_by(|&a, &b| costs[a].total_cmp(&costs[b]));
        let mut best: Option<usize> = None;
        for &c in &order {
            if let Some(b) = best {
                // A candidate whose partial misfit is well above the converged best is out.
                if costs[c] > 4.0 * costs[b] + (self.opts.tol * self.model.size()).powi(2) {
                    break;
                }
            }
            if !fits[c].as_ref().is_some_and(|f| f.converged) {
                let f = fit(
                    ws,
                    &self.obs_dofs,
                    &self.candidates[c],
                    &self.warm[c],
                    y,
                    &self.opts,
                    &mut counters,
                    self.opts.max_iter,
                );
                match f {
                    Ok(f) => {
                        costs[c] = f.cost();
                        self.warm[c] = f.warm.clone();
                        fits[c] = Some(f);
                    }
                    Err(e) => {
                        costs[c] = f64::INFINITY;
                        fits[c] = None;
                        self.warm[c].state.fill(0.0);
                        self.warm[c].p.fill(0.0);
                        note_err(e, &mut first_err);
                        continue;
                    }
                }
            }
            if best.map_or(true, |b| costs[c] < costs[b]) {
                best = Some(c);
            }
        }
        let Some(c) = best else {
            return Err(first_err.unwrap_or_else(|| Error::Convergence("no candidate".into())));
        };
        let Some(f) = fits[c].take() else {
            return Err(Error::Convergence("internal: lost the best fit".into()));
        };
        Ok(Estimate {
            params: f.warm.p.clone(),
            param_dofs: self.candidates[c].iter().map(|p| p[0].0).collect(),
            unit_covariance: f.unit_covariance,
            jacobian: f.jacobian,
            residuals: f.residuals,
            state: {
                let mut s = f.warm.state.clone();
                self.model.complete_state(&mut s);
                s
            },
            candidate: c,
            candidate_costs: costs,
            iterations: f.iterations,
            newton_iterations: counters.newton_iterations,
            factorizations: ws.n_factorizations - f0,
            negative_eigenvalues: f.negative,
            rcond: f.rcond,
        })
    }

    /// Estimate the loads from one frame of observations `y` (2·n_obs: u, w per observed node
    /// [m]), warm-started from the previous frame.
    pub fn estimate(&mut self, y: &[f64]) -> Result<Estimate> {
        let model = Arc::clone(&self.model);
        let mut ws = Workspace::new(&model);
        self.estimate_with(&mut ws, y)
    }

    /// Estimate every frame in turn, each warm-started from the one before; `on_frame` gets
    /// the frame index and the wall time of its estimate [s]. Stops at the first failing
    /// frame and returns its index with the error.
    pub fn estimate_sequence(
        &mut self,
        frames: &[&[f64]],
        mut on_frame: impl FnMut(usize, f64),
    ) -> std::result::Result<Vec<Estimate>, (usize, Error)> {
        let model = Arc::clone(&self.model);
        let mut ws = Workspace::new(&model);
        let mut out = Vec::with_capacity(frames.len());
        for (k, y) in frames.iter().enumerate() {
            let t0 = std::time::Instant::now();
            let e = self.estimate_with(&mut ws, y).map_err(|e| (k, e))?;
            on_frame(k, t0.elapsed().as_secs_f64());
            out.push(e);
        }
        Ok(out)
    }
}

/// Equilibrium under the loads `p` at `dofs` (from the undeformed state, by continuation) and
/// the exact sensitivities there: returns the state (3n) and `J = ∂u_obs/∂p` (row-major,
/// obs_dofs.len() × p.len()).
pub fn forward_sensitivities(
    model: &Model,
    dofs: &[usize],
    p: &[f64],
    obs_dofs: &[usize],
    opts: &InverseOptions,
) -> Result<(Vec<f64>, Vec<f64>)> {
    if dofs.len() != p.len() {
        return Err(invalid("one value per loaded dof"));
    }
    let fi = model.free_index();
    if let Some(&d) = dofs
        .iter()
        .chain(obs_dofs)
        .find(|&&d| d >= model.n_dofs() || fi[d] == NOT_FREE)
    {
        return Err(invalid(format!("dof {d} is not a free dof")));
    }
    let mut ws = Workspace::new(model);
    let params: Vec<Param> = dofs.iter().map(|&d| [(d, 1.0), (d, 0.0)]).collect();
    let dofs = &params[..];
    let mut state = vec![0.0; model.n_dofs()];
    let mut fref = vec![0.0; model.n_dofs()];
    let mut factor_valid = false;
    let mut counters = Counters::default();
    let zero = vec![0.0; p.len()];
    let deep = InverseOptions {
        min_substep: 1e-4,
        ..*opts
    };
    forward(
        &mut ws,
        &mut state,
        dofs,
        &zero,
        p,
        &deep,
        &mut factor_valid,
        &mut counters,
        &mut fref,
    )
    .map_err(|e| Error::Convergence(e.to_string()))?;
    if !factor_valid {
        return Err(Error::Convergence(
            "no factorization at the solution".into(),
        ));
    }
    let mut buf = vec![0.0; model.n_free()];
    let j = jacobian(&mut ws, obs_dofs, dofs, &mut buf);
    Ok((state, j))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::finray::{self, FinRayParams};

    fn finger(elems: usize) -> (Model, finray::FinRayMesh) {
        let p = FinRayParams {
            elems_per_segment: elems,
            ..Default::default()
        };
        let mesh = finray::build(&p).unwrap();
        let model = Model::new(mesh.model_spec()).unwrap();
        (model, mesh)
    }

    #[test]
    fn sensitivities_match_central_finite_differences_at_large_deformation() {
        let (model, mesh) = finger(4);
        let c2 = mesh.contact_junctions[2];
        let dofs = [3 * c2, 3 * c2 + 1, 3 * c2 + 2];
        let p = [0.6, 0.1, 0.002];
        let obs: Vec<usize> = mesh.back_junctions[1..]
            .iter()
            .flat_map(|&b| [3 * b, 3 * b + 1])
            .collect();
        let opts = InverseOptions::default();
        let (state, j) = forward_sensitivities(&model, &dofs, &p, &obs, &opts).unwrap();
        // the state is a large deformation: C2 moves by more than 5 mm
        assert!(state[3 * c2].abs() > 5e-3, "u = {}", state[3 * c2]);
        for k in 0..3 {
            let h = 1e-5 * if k == 2 { 0.01 } else { 1.0 };
            let mut pp = p;
            pp[k] += h;
            let (sp, _) = forward_sensitivities(&model, &dofs, &pp, &obs, &opts).unwrap();
            pp[k] -= 2.0 * h;
            let (sm, _) = forward_sensitivities(&model, &dofs, &pp, &obs, &opts).unwrap();
            let fd: Vec<f64> = obs.iter().map(|&o| (sp[o] - sm[o]) / (2.0 * h)).collect();
            let col: Vec<f64> = (0..obs.len()).map(|i| j[i * 3 + k]).collect();
            let err = fd
                .iter()
                .zip(&col)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            let scale = col.iter().map(|v| v.abs()).fold(0.0, f64::max);
            assert!(
                err <= 1e-6 * scale,
                "unknown {k}: max |FD − exact| = {err:.3e}, scale {scale:.3e}"
            );
        }
    }

    fn observe(state: &[f64], obs: &[usize]) -> Vec<f64> {
        obs.iter()
            .flat_map(|&o| [state[3 * o], state[3 * o + 1]])
            .collect()
    }

    #[test]
    fn noise_free_estimate_recovers_the_force_and_the_node() {
        let (model, mesh) = finger(4);
        let model = Arc::new(model);
        let c3 = mesh.contact_junctions[3];
        let truth = [0.5, -0.1];
        let opts = InverseOptions::default();
        let (state, _) =
            forward_sensitivities(&model, &[3 * c3, 3 * c3 + 1], &truth, &[], &opts).unwrap();
        let obs: Vec<usize> = mesh.back_junctions[1..].to_vec();
        let y = observe(&state, &obs);
        let mut est = Estimator::new(
            model.clone(),
            &obs,
            LoadLocation::Known(vec![c3]),
            None,
            false,
            opts,
        )
        .unwrap();
        let e = est.estimate(&y).unwrap();
        for k in 0..2 {
            assert!((e.params[k] - truth[k]).abs() < 1e-7, "{:?}", e.params);
        }
        let cands = mesh.contact_junctions[1..].to_vec();
        let mut loc = Estimator::new(
            model,
            &obs,
            LoadLocation::Candidates(cands),
            None,
            false,
            opts,
        )
        .unwrap();
        let e = loc.estimate(&y).unwrap();
        assert_eq!(e.candidate, 2);
        assert!((e.params[0] - truth[0]).abs() < 1e-7, "{:?}", e.params);
        // a second, identical frame is already converged: one Gauss–Newton check
        let e2 = loc.estimate(&y).unwrap();
        assert_eq!(e2.candidate, 2);
        assert_eq!(e2.iterations, 1);
        // with the location known, the repeated frame costs no Newton iteration at all
        let e3 = est.estimate(&y).unwrap();
        assert_eq!(e3.newton_iterations, 0);
        assert!((e3.params[1] - truth[1]).abs() < 1e-7, "{:?}", e3.params);
    }

    #[test]
    fn observing_only_clamped_nodes_is_unobservable() {
        let (model, mesh) = finger(2);
        let c2 = mesh.contact_junctions[2];
        let mut est = Estimator::new(
            Arc::new(model),
            &mesh.clamped,
            LoadLocation::Known(vec![c2]),
            None,
            false,
            InverseOptions::default(),
        )
        .unwrap();
        let r = est.estimate(&[0.0; 4]);
        assert!(matches!(r, Err(Error::Unobservable(_))), "{r:?}");
    }
}
