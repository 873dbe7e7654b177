//! Branch switching at a bifurcation point: from a located bifurcation `(u_c, λ_c)` with
//! buckling mode `φ` (a [`CriticalPoint`] of an arc-length or displacement-controlled
//! trace), the first step goes onto the secondary branch and the ordinary arc-length loop
//! ([`super::arclength::follow`]) continues along it.
//!
//! The method is eigenvector ("mode") injection, as in Wagner & Wriggers, *A simple method
//! for the calculation of postcritical branches*, Eng. Comput. 5 (1988) 103–109, and
//! Wriggers, *Nonlinear Finite Element Methods* (Springer 2008, the chapter on stability
//! problems); Riks and Crisfield describe the same idea. Here:
//!
//! 1. At `u_c` the mode is recomputed by inverse iteration (it must agree with the given one)
//!    and the primary path's tangent `t = K⁻¹F` computed with the mode's part removed (load and
//!    solution deflated by `φ`): at a symmetric (pitchfork) bifurcation — the kind a
//!    symmetric structure under a symmetric load has — that is the primary tangent, to which
//!    the secondary branch is transverse.
//! 2. The first-step constraint fixes the component of `u − u_c` along
//!    `n = φ − (φᵀWt/tᵀWt) t` (the mode made `W`-orthogonal to `t`; `W` the displacement
//!    weights of the arc length): `nᵀW(u − u_c) = a nᵀWφ`, with `λ` free. The primary
//!    branch, `u_c + s t + O(s²)`, meets that hyperplane only at second order (never, at a
//!    pitchfork); the mirror branch (`−a`) not at all.
//! 3. The predictor `u_c + a φ` is first order; in stiff, nearly inextensible members its
//!    O(a²) stretch carries forces of order EA·a², far from equilibrium. It is first relaxed
//!    at `λ = λ_c` with the mode amplitude held (Newton on the system bordered by `Wn`), then
//!    the bordered corrector solves `F_int(u) = λF` on the hyperplane. A step that failed or
//!    ended mostly along `t` rather than `n` (fell back onto the primary branch) is halved
//!    and retried.
//! 4. From the converged first state the arc-length loop continues, with the first step as
//!    its reference direction and critical points detected on the new branch as usual.
//!
//! The returned trace starts at the bifurcation state (state 0, λ_c) and is otherwise an
//! arc-length trace.

use super::arclength::{follow, stop_reason, ArcLengthControl, ArcStart};
use super::continuation::{
    check_load, corrector, factorize_initial, fail, finish, wdot, Bordered, Constraint,
    CorrectorFailure, CriticalKind, CriticalPoint, StepStart, Trace, TraceFailure, TraceResult,
};
use super::critical::smallest_eigenpair;
use super::{StepFailure, Workspace};
use crate::assembly::assemble;
use crate::error::{dof_name, Error};
use crate::linalg::{sym_matvec, FactorError};
use crate::model::Model;

/// Options of the switch itself (the continuation takes an [`ArcLengthControl`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BranchOptions {
    /// +1 or −1: which way along the buckling mode (as normalized in the critical point:
    /// its largest weighted component positive) the secondary branch is entered
    pub direction: f64,
    /// the first step's mode amplitude when `ArcLengthControl::arc_length` is None: the
    /// predictor moves by `amplitude · φ`, φ of weighted max-norm 1 (rotations in rad,
    /// translations / model size)
    pub amplitude: f64,
}

impl Default for BranchOptions {
    fn default() -> Self {
        Self {
            direction: 1.0,
            amplitude: 1e-2,
        }
    }
}

impl BranchOptions {
    pub fn validate(&self) -> Result<(), Error> {
        if !(self.direction == 1.0 || self.direction == -1.0) {
            return Err(Error::InvalidOption(format!(
                "direction must be +1 or -1, got {}",
                self.direction
            )));
        }
        if !(self.amplitude > 0.0 && self.amplitude.is_finite()) {
            return Err(Error::InvalidOption(format!(
                "amplitude must be finite and > 0, got {}",
                self.amplitude
            )));
        }
        Ok(())
    }
}

/// Smallest |cos| between the given mode and the one refined at the state: below it the
/// mode is not the tangent's null vector there (a point of another model or load).
const MODE_AGREEMENT: f64 = 0.9;
/// Largest |μ|/μ₀ of the eigenvalue closest to zero at the point, μ₀ the same mode's
/// Rayleigh quotient with the undeformed tangent (a located point: ~1e-8).
const CRITICAL_RATIO: f64 = 1e-3;
/// Smallest W-cosine between the first step and `n`: below it the step went along the
/// primary path rather than the mode.
const MODE_CONTENT: f64 = 0.5;

/// Check the critical point against the model and the options; returns nothing on success.
fn check_point(model: &Model, point: &CriticalPoint, ctl: &ArcLengthControl) -> Result<(), Error> {
    let bad = |m: String| Err(Error::InvalidInput(m));
    if point.kind != CriticalKind::Bifurcation {
        return bad(format!(
            "the critical point at λ = {} is a {} point, not a bifurcation: there is no secondary branch to switch to (the path just turns back there)",
            point.load_factor,
            point.kind.as_str()
        ));
    }
    let nd = model.n_dofs();
    for (what, v) in [("state", &point.state), ("mode", &point.mode)] {
        if v.len() != nd {
            return bad(format!(
                "the critical point's {what} has {} values, the model has {nd} dofs (3 per node): a point of another model?",
                v.len()
            ));
        }
        if let Some(k) = v.iter().position(|x| !x.is_finite()) {
            return bad(format!(
                "the critical point's {what} is not finite at node {} dof {}",
                k / 3,
                dof_name(k % 3)
            ));
        }
        if let Some(k) = (0..nd).find(|&k| model.fixed()[k] && v[k] != 0.0) {
            return bad(format!(
                "the critical point's {what} moves the fixed dof {} of node {}: a point of another model?",
                dof_name(k % 3),
                k / 3
            ));
        }
    }
    if !point.load_factor.is_finite() {
        return bad(format!(
            "the critical point's load factor is not finite ({})",
            point.load_factor
        ));
    }
    if !(ctl.min_load_factor < point.load_factor && point.load_factor < ctl.max_load_factor) {
        return Err(Error::InvalidOption(format!(
            "the bifurcation's load factor {} must lie between min_load_factor ({}) and max_load_factor ({})",
            point.load_factor, ctl.min_load_factor, ctl.max_load_factor
        )));
    }
    Ok(())
}

/// The first step's constraint: `nᵀW (u − u_start) = 0` (the corrector starts on the
/// hyperplane), the load factor free.
struct ModeHyperplane<'a> {
    n: &'a [f64],
}

impl Constraint for ModeHyperplane<'_> {
    fn dlambda(&self, w2: &[f64], du: &[f64], _: f64, dur: &[f64], duf: &[f64]) -> Option<f64> {
        let mut num = 0.0;
        let mut den = 0.0;
        let mut scale = 0.0f64;
        for i in 0..du.len() {
            let wn = w2[i] * self.n[i];
            num += wn * (du[i] + dur[i]);
            den += wn * duf[i];
            scale = scale.max((wn * duf[i]).abs());
        }
        // the load does not move the state along n at all: the bordered system is singular
        if !(den.abs() > 1e-14 * scale) {
            return None;
        }
        Some(-num / den)
    }
}

/// Newton at the fixed load factor with the mode amplitude held: the bordered system
/// `K δu + μ Wn = −R`, `nᵀW δu = 0`. Moves `state` (on the hyperplane through it) towards
/// equilibrium up to the force `μ Wn` along the mode; loosely converged (it is only the
/// predictor of the real step). Returns the iterations.
#[allow(clippy::too_many_arguments)]
fn relax_predictor(
    ws: &mut Workspace,
    state: &mut [f64],
    lambda: f64,
    fref: &[f64],
    fref_norm: f64,
    wn: &[f64],
    amplitude: f64,
    max_iter: usize,
) -> Result<usize, StepFailure> {
    let mut g = vec![0.0; wn.len()];
    let mut first = f64::NAN;
    ws.assembled = false;
    for it in 1..=max_iter {
        ws.assemble(state);
        let (r, scale) = ws.residual(lambda, fref, fref_norm);
        let rel = r / scale;
        if !rel.is_finite() {
            return Err(StepFailure::NotFinite);
        }
        if it == 1 {
            first = rel;
        } else if rel > 1e6 * first.max(1e-12) {
            return Err(StepFailure::Diverged { residual: rel });
        }
        match ws.factorize() {
            Ok(_) => {}
            Err(FactorError::Singular { free_dof, .. }) => {
                return Err(StepFailure::Singular { free_dof })
            }
            Err(FactorError::NotFinite) => return Err(StepFailure::NotFinite),
        }
        if ws.correction().is_none() {
            return Err(StepFailure::NotFinite);
        }
        g.copy_from_slice(wn);
        ws.factor.solve_in_place(&mut g);
        let den: f64 = wn.iter().zip(&g).map(|(a, b)| a * b).sum();
        let num: f64 = wn.iter().zip(&ws.delta).map(|(a, b)| a * b).sum();
        if !(den.abs() > 0.0) || !den.is_finite() {
            return Err(StepFailure::NotFinite);
        }
        let mu = num / den;
        let mut corr = 0.0f64;
        for i in 0..g.len() {
            ws.delta[i] -= mu * g[i];
            corr = corr.max(ws.delta[i].abs() * ws.disp_weight[i]);
        }
        if !corr.is_finite() {
            return Err(StepFailure::NotFinite);
        }
        ws.apply_correction(state);
        if corr <= 1e-6 * amplitude {
            return Ok(it);
        }
    }
    // Not converged to the (loose) tolerance: the corrector that follows decides.
    Ok(max_iter)
}

fn early(error: Error) -> Box<TraceFailure> {
    Box::new(TraceFailure {
        error,
        trace: Trace::default(),
    })
}

/// Switch from the bifurcation `point` (of a trace of `model` under the reference load
/// `fref`) to the secondary branch and follow it by arc length under `ctl`.
///
/// The first step has the length `ctl.arc_length` (weighted norm, as in
/// [`super::arclength::solve`]) or, when that is None, moves by `opts.amplitude` times the
/// mode (weighted max-norm 1); `ctl.min_arc_ratio`/`max_arc_ratio` refer to it. The trace
/// starts at the bifurcation state (the path's state 0, at `point.load_factor`; its
/// negative-pivot count is that of the nearly singular tangent there).
///
/// Errors: `InvalidInput` when the point is a limit point, its state or mode does not fit
/// the model (length, non-finite, moving a fixed dof), the state is no equilibrium of this
/// model under `fref` at `point.load_factor`, the tangent there is not (nearly) singular
/// (eigenvalue closest to zero above 1e-3 of the mode's undeformed stiffness) or the mode
/// is not its null vector; `InvalidOption` for bad options (direction not ±1, a
/// bifurcation load factor outside [min_load_factor, max_load_factor]); `Convergence` when
/// the first step fails or falls back onto the primary branch at every length down to
/// `min_arc_ratio` of the first (the error keeps the trace: the bifurcation state), or the
/// continuation fails later (keeping the branch traced so far).
pub fn switch_branch(
    model: &Model,
    fref: &[f64],
    point: &CriticalPoint,
    ctl: &ArcLengthControl,
    opts: &BranchOptions,
) -> TraceResult {
    if let Err(e) = ctl
        .validate(model)
        .and_then(|_| opts.validate())
        .and_then(|_| check_point(model, point, ctl))
    {
        return Err(early(e));
    }
    let mut ws = Workspace::new(model);
    let fref_norm = check_load(&ws, fref).map_err(early)?;
    let nf = model.n_free();
    let mut b = Bordered::new(&ws, fref);
    // ψ² s₀ with s₀ of the undeformed structure, as in the primary trace.
    let psi2 = if ctl.psi > 0.0 {
        let zero = vec![0.0; model.n_dofs()];
        factorize_initial(&mut ws, &zero).map_err(early)?;
        b.solve_load(&mut ws);
        ctl.psi * ctl.psi * wdot(&b.w2, &b.duf, &b.duf)
    } else {
        0.0
    };
    let lambda_c = point.load_factor;
    let state_c = point.state.clone();
    let mut trace = Trace::default();

    // The point must be an equilibrium of this model and load.
    ws.assembled = false;
    ws.assemble(&state_c);
    let (r, scale) = ws.residual(lambda_c, fref, fref_norm);
    let rel = r / scale;
    let eq_tol = ctl.newton.tol.sqrt();
    if !(rel <= eq_tol) {
        return Err(early(Error::InvalidInput(format!(
            "the critical point's state is not an equilibrium of this model under these loads at λ = {lambda_c} (relative residual {rel:.2e} > {eq_tol:.1e}): a point of another model or load?"
        ))));
    }
    trace.path.push(lambda_c, &state_c, 0, rel, eq_tol);
    trace.path_length.push(0.0);
    // The bifurcation state is located to the point where its tangent is singular: only an
    // exactly zero pivot counts as singular there (as while locating it); the first step onto
    // the branch, started near it, too. The default threshold is back before the trace goes on.
    let saved_ratio = ws.factor.set_singular_ratio(0.0);
    let inertia_c = match ws.factorize() {
        Ok(i) => i,
        Err(e) => {
            let msg = format!(
                "the tangent at the bifurcation state (λ = {lambda_c}) is singular to round-off ({e:?}); locate the point with a looser tolerance"
            );
            return Err(fail(
                Error::Convergence(msg),
                trace,
                &mut ws,
                lambda_c,
                fref,
            ));
        }
    };
    trace.path.negative_pivots[0] = Some(inertia_c.negative);

    // 1. The mode, recomputed at u_c and checked against the given one, and the deflated
    // primary tangent.
    let given: Vec<f64> = ws.free_dofs.iter().map(|&g| point.mode[g]).collect();
    let gnorm = given.iter().map(|v| v * v).sum::<f64>().sqrt();
    if !(gnorm > 0.0) {
        return Err(early(Error::InvalidInput(
            "the critical point's mode is zero at every free dof".into(),
        )));
    }
    // From a generic start, not the given mode: a vector in a subspace the tangent does not
    // couple to the null vector (an axial one at a straight column) would stay there.
    let mut x = vec![0.0; nf];
    let mut y = vec![0.0; nf];
    let mu = smallest_eigenpair(&mut ws, &mut x, &mut y);
    // Critical: the load has taken (nearly) all of the mode's stiffness, compared with the
    // undeformed structure's xᵀK₀x.
    let mut fint0 = vec![0.0; model.n_dofs()];
    let mut values0 = vec![0.0; model.pattern().nnz()];
    assemble(
        model,
        &vec![0.0; model.n_dofs()],
        &mut fint0,
        Some(&mut values0),
    );
    sym_matvec(model.pattern(), &values0, &x, &mut y);
    let mu0: f64 = x.iter().zip(&y).map(|(a, b)| a * b).sum();
    if !(mu.abs() <= CRITICAL_RATIO * mu0.abs()) {
        return Err(early(Error::InvalidInput(format!(
            "the state is not a critical point of this model under these loads: the tangent's eigenvalue closest to zero there is {:.2e} of the mode's undeformed stiffness (at most {CRITICAL_RATIO:.0e}); a point of another model, or one not located (locate_critical=False)?",
            mu.abs() / mu0.abs()
        ))));
    }
    let cos = x.iter().zip(&given).map(|(a, b)| a * b).sum::<f64>() / gnorm;
    if !(cos.abs() >= MODE_AGREEMENT) {
        return Err(early(Error::InvalidInput(format!(
            "the critical point's mode is not the null vector of the tangent at its state (|cos| = {:.3} to the refined one): a point of another model?",
            cos.abs()
        ))));
    }
    let sign = if cos < 0.0 { -1.0 } else { 1.0 };
    let big = x
        .iter()
        .zip(&ws.disp_weight)
        .fold(0.0f64, |m, (v, w)| m.max((v * w).abs()));
    let phi: Vec<f64> = x.iter().map(|v| sign * v / big).collect();
    let xf: f64 = x.iter().zip(&b.f_free).map(|(a, f)| a * f).sum();
    for i in 0..nf {
        b.duf[i] = b.f_free[i] - xf * x[i];
    }
    ws.factor.solve_in_place(&mut b.duf);
    let xt: f64 = x.iter().zip(&b.duf).map(|(a, t)| a * t).sum();
    let t: Vec<f64> = (0..nf).map(|i| b.duf[i] - xt * x[i]).collect();
    let ttw = wdot(&b.w2, &t, &t);
    let ptw = wdot(&b.w2, &phi, &t);
    let proj = if ttw > 0.0 && ttw.is_finite() {
        ptw / ttw
    } else {
        0.0
    };
    let n: Vec<f64> = (0..nf).map(|i| phi[i] - proj * t[i]).collect();
    let nn = wdot(&b.w2, &n, &n);
    let pp = wdot(&b.w2, &phi, &phi);
    if !(nn > 1e-6 * pp) {
        return Err(early(Error::InvalidInput(format!(
            "the buckling mode at λ = {lambda_c} is (nearly) the primary path's tangent: no transverse branch to switch to"
        ))));
    }
    let wn: Vec<f64> = (0..nf).map(|i| b.w2[i] * n[i]).collect();

    // 2.–3. The first step, halved on failure.
    let xi0 = ctl.arc_length.unwrap_or(opts.amplitude * pp.sqrt());
    let xi_min = xi0 * ctl.min_arc_ratio;
    let mut xi = xi0;
    let mut pred = state_c.clone();
    let mut trial = state_c.clone();
    let mut relax_iterations = 0;
    let (conv, du) = loop {
        let a = opts.direction * xi / pp.sqrt();
        pred.copy_from_slice(&state_c);
        for (i, &g) in ws.free_dofs.iter().enumerate() {
            pred[g] += a * phi[i];
        }
        let why = match relax_predictor(
            &mut ws,
            &mut pred,
            lambda_c,
            fref,
            fref_norm,
            &wn,
            a.abs(),
            ctl.newton.max_iter,
        ) {
            Err(f) => CorrectorFailure::Newton(f).to_string(),
            Ok(k) => {
                relax_iterations += k;
                let start = StepStart {
                    state: &pred,
                    lambda: lambda_c,
                    lambda_peak: lambda_c.abs(),
                    factorized: false,
                };
                let c = ModeHyperplane { n: &n };
                match corrector(
                    &mut ws,
                    &mut b,
                    &start,
                    &mut trial,
                    fref,
                    fref_norm,
                    &c,
                    &ctl.newton,
                ) {
                    Err(f) => f.to_string(),
                    Ok(conv) => {
                        let du: Vec<f64> = ws
                            .free_dofs
                            .iter()
                            .map(|&g| trial[g] - state_c[g])
                            .collect();
                        let dd = wdot(&b.w2, &du, &du);
                        let content = opts.direction * wdot(&b.w2, &n, &du) / (nn * dd).sqrt();
                        if content >= MODE_CONTENT {
                            break (conv, du);
                        }
                        format!(
                            "it fell back onto the primary branch (W-cosine {content:.3} between the step and the mode)"
                        )
                    }
                }
            }
        };
        trace.path.n_cuts += 1;
        xi *= 0.5;
        if xi < xi_min {
            let msg = format!(
                "branch switching at the bifurcation λ = {lambda_c:.6}: the first step onto the secondary branch failed ({why}); its length was cut to {xi:.2e} (minimum {xi_min:.2e})"
            );
            return Err(fail(
                Error::Convergence(msg),
                trace,
                &mut ws,
                lambda_c,
                fref,
            ));
        }
    };
    ws.factor.set_singular_ratio(saved_ratio);
    // The workspace now holds the assembly and factorization of `trial` (the corrector's
    // accepted state is the one it factorized last).
    let lambda = conv.lambda;
    let dl = lambda - lambda_c;
    let step_len = (wdot(&b.w2, &du, &du) + psi2 * dl * dl).sqrt();
    let iterations = relax_iterations + conv.iterations;
    trace.path.n_iterations += iterations;
    let bound = ws.residual_bound(ctl.newton.tol, conv.residual);
    trace
        .path
        .push(lambda, &trial, iterations, conv.residual, bound);
    trace.path.negative_pivots[1] = Some(conv.inertia.negative);
    trace.path_length.push(step_len);
    let crossed_max = lambda >= ctl.max_load_factor;
    if let Some(stop) = stop_reason(ctl, crossed_max, lambda, step_len, &trial, 0) {
        trace.stop = Some(stop);
        return Ok(finish(trace, &mut ws, lambda, fref));
    }
    let ratio = (ctl.target_iterations as f64 / conv.iterations.max(1) as f64).sqrt();
    let ds = (step_len * ratio.clamp(0.5, 2.0))
        .clamp(xi_min, (xi0 * ctl.max_arc_ratio).max(ctl.max_arc_length));
    // 4. The ordinary arc-length loop from there.
    follow(
        ArcStart {
            ws,
            bordered: b,
            trace,
            state: trial.clone(),
            trial,
            lambda,
            lambda_peak: lambda.abs().max(lambda_c.abs()),
            negative: conv.inertia.negative,
            ref_du: du,
            ref_dl: dl,
            arc_length: ds,
            arc_length_ref: xi0,
            psi2,
            length: step_len,
            fref_norm,
        },
        fref,
        ctl,
    )
}
