//! Arc-length control (Crisfield's spherical constraint; cylindrical for ψ = 0): the load
//! factor is an unknown and each step moves a fixed distance `Δs` along the path,
//!
//! ```text
//! Δuᵀ W Δu + ψ² s₀² Δλ² = Δs²,
//! ```
//!
//! with `W` the displacement weights (translations divided by the model size, rotations in
//! rad, so the norm has no units) and `s₀² = δu_Fᵀ W δu_F` of the undeformed structure (so ψ = 1
//! weighs the load as much as the initial linear response to it). Of the constraint's two
//! roots the one whose increment makes the smaller angle with the previous increment (in the
//! predictor) or with the current one (in the corrections) is taken, so the path never turns
//! back. The arc length adapts to the iterations of the last step (`√(target/iterations)`,
//! between ½ and 2); a failed step is halved and retried. Limit points, snap-through and
//! snap-back are passed; critical points are detected and located on the way
//! ([`super::critical`]).

use super::continuation::{
    corrector, fail, finish, start, wdot, Bordered, Constraint, StepStart, StopReason, Trace,
    TraceResult, TraceStart,
};
use super::critical::{CriticalOptions, CriticalWatch};
use super::{NewtonOptions, Workspace};
use crate::error::Error;
use crate::model::Model;

/// Step control of an arc-length solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArcLengthControl {
    /// first arc length (weighted norm, no units); None: from `initial_load_step`
    pub arc_length: Option<f64>,
    /// the first step's load-factor increment when `arc_length` is None
    pub initial_load_step: f64,
    /// smallest / largest arc length as multiples of the first
    pub min_arc_ratio: f64,
    pub max_arc_ratio: f64,
    /// the arc length may always grow to this (weighted norm: a step of 5 % of the model
    /// size, or 0.05 rad, for the default), whatever the first: a structure whose first
    /// response is tiny (axial, before buckling) would otherwise crawl along its
    /// post-buckling path at `max_arc_ratio` times that. 0: only `max_arc_ratio` applies.
    pub max_arc_length: f64,
    /// load weight ψ of the constraint (0 = cylindrical)
    pub psi: f64,
    /// iterations per step the arc-length adaptation aims at
    pub target_iterations: usize,
    pub max_steps: usize,
    /// stop (landing exactly) when λ reaches this
    pub max_load_factor: f64,
    /// stop when λ falls below this
    pub min_load_factor: f64,
    /// stop when the path length (weighted norm) exceeds this
    pub max_path_length: f64,
    /// stop when |state[dof]| reaches the limit: (global dof, limit)
    pub watch: Option<(usize, f64)>,
    /// a converged step whose increment makes an angle with its tangent predictor whose
    /// cosine is below this is a jump (to a remote branch, e.g. from a first step too large
    /// for the structure) and is cut, the first step included
    pub min_predictor_cos: f64,
    pub critical: CriticalOptions,
    pub newton: NewtonOptions,
}

impl Default for ArcLengthControl {
    fn default() -> Self {
        Self {
            arc_length: None,
            initial_load_step: 0.1,
            min_arc_ratio: 1e-6,
            max_arc_ratio: 100.0,
            max_arc_length: 0.05,
            psi: 0.0,
            target_iterations: 6,
            max_steps: 500,
            max_load_factor: 1.0,
            min_load_factor: f64::NEG_INFINITY,
            max_path_length: f64::INFINITY,
            watch: None,
            min_predictor_cos: 0.5,
            critical: CriticalOptions::default(),
            newton: NewtonOptions::default(),
        }
    }
}

impl ArcLengthControl {
    pub fn validate(&self, model: &Model) -> Result<(), Error> {
        self.newton.validate()?;
        self.critical.validate()?;
        let bad = |m: String| Err(Error::InvalidOption(m));
        if let Some(a) = self.arc_length {
            if !(a > 0.0 && a.is_finite()) {
                return bad(format!("arc_length must be finite and > 0, got {a}"));
            }
        }
        if !(self.initial_load_step > 0.0 && self.initial_load_step.is_finite()) {
            return bad(format!(
                "initial_load_step must be finite and > 0, got {}",
                self.initial_load_step
            ));
        }
        if !(self.min_arc_ratio > 0.0 && self.min_arc_ratio <= 1.0) {
            return bad(format!(
                "min_arc_ratio must be in (0, 1], got {}",
                self.min_arc_ratio
            ));
        }
        if !(self.max_arc_ratio >= 1.0 && self.max_arc_ratio.is_finite()) {
            return bad(format!(
                "max_arc_ratio must be finite and >= 1, got {}",
                self.max_arc_ratio
            ));
        }
        if !(self.max_arc_length >= 0.0 && self.max_arc_length.is_finite()) {
            return bad(format!(
                "max_arc_length must be finite and >= 0, got {}",
                self.max_arc_length
            ));
        }
        if !(self.psi >= 0.0 && self.psi.is_finite()) {
            return bad(format!("psi must be finite and >= 0, got {}", self.psi));
        }
        if self.target_iterations == 0 || self.max_steps == 0 {
            return bad("target_iterations and max_steps must be at least 1".into());
        }
        if self.max_load_factor.is_nan()
            || self.min_load_factor.is_nan()
            || !(self.max_load_factor > 0.0)
            || !(self.min_load_factor < self.max_load_factor)
        {
            return bad(format!(
                "need min_load_factor < max_load_factor and max_load_factor > 0, got {} and {}",
                self.min_load_factor, self.max_load_factor
            ));
        }
        if !(self.max_path_length > 0.0) {
            return bad(format!(
                "max_path_length must be > 0, got {}",
                self.max_path_length
            ));
        }
        if !(self.min_predictor_cos >= -1.0 && self.min_predictor_cos < 1.0) {
            return bad(format!(
                "min_predictor_cos must be in [-1, 1), got {}",
                self.min_predictor_cos
            ));
        }
        if let Some((dof, lim)) = self.watch {
            if dof >= model.n_dofs() || !(lim > 0.0) {
                return bad(format!(
                    "watched dof {dof} must be < {} and its limit > 0 (got {lim})",
                    model.n_dofs()
                ));
            }
        }
        Ok(())
    }
}

/// Crisfield's quadratic arc-length constraint.
pub struct ArcConstraint<'a> {
    pub ds: f64,
    /// ψ² s₀²
    pub psi2: f64,
    /// direction the predictor must continue: the previous converged increment
    pub ref_du: &'a [f64],
    pub ref_dl: f64,
}

impl Constraint for ArcConstraint<'_> {
    fn dlambda(&self, w2: &[f64], du: &[f64], dl: f64, dur: &[f64], duf: &[f64]) -> Option<f64> {
        let first = du.iter().all(|&v| v == 0.0) && dl == 0.0;
        // v = du + dur
        let mut vwv = 0.0;
        let mut fwv = 0.0;
        let mut fwf = 0.0;
        for i in 0..du.len() {
            let v = du[i] + dur[i];
            vwv += w2[i] * v * v;
            fwv += w2[i] * duf[i] * v;
            fwf += w2[i] * duf[i] * duf[i];
        }
        let a = fwf + self.psi2;
        let bq = 2.0 * (fwv + self.psi2 * dl);
        let c = vwv + self.psi2 * dl * dl - self.ds * self.ds;
        if !(a > 0.0) {
            return None;
        }
        let disc = bq * bq - 4.0 * a * c;
        if disc < 0.0 {
            return None;
        }
        let sq = disc.sqrt();
        // numerically stable pair of roots
        let q = -0.5 * (bq + bq.signum() * sq);
        let (r1, r2) = if q != 0.0 {
            (q / a, c / q)
        } else {
            (sq / (2.0 * a), -sq / (2.0 * a))
        };
        // The root whose new increment is closest in direction to the reference one.
        let score = |r: f64| -> f64 {
            let (rdu, rdl) = if first {
                (self.ref_du, self.ref_dl)
            } else {
                (du, dl)
            };
            let mut s = self.psi2 * (dl + r) * rdl;
            for i in 0..du.len() {
                s += w2[i] * (du[i] + dur[i] + r * duf[i]) * rdu[i];
            }
            s
        };
        Some(if score(r1) >= score(r2) { r1 } else { r2 })
    }
}

/// Load factor increment fixed: `Δλ = target` (a load-controlled landing step).
pub struct LoadTarget(pub f64);

impl Constraint for LoadTarget {
    fn dlambda(&self, _: &[f64], _: &[f64], dl: f64, _: &[f64], _: &[f64]) -> Option<f64> {
        Some(self.0 - dl)
    }
}

/// Trace the equilibrium path `F_int(u) = λ F` from the undeformed state by arc length.
pub fn solve(model: &Model, fref: &[f64], ctl: &ArcLengthControl) -> TraceResult {
    let TraceStart {
        mut ws,
        trace,
        state,
        trial,
        inertia0,
        bordered: mut b,
        fref_norm,
    } = start(model, fref, ctl.validate(model))?;
    b.solve_load(&mut ws);
    let s0 = wdot(&b.w2, &b.duf, &b.duf);
    if !(s0.is_finite() && s0 > 0.0) {
        let msg = format!(
            "the linear response to the reference load (weighted norm² {s0:e}) is not a finite              positive number: the reference load (norm {fref_norm:e}) is too large or too small              for float64; scale it to the order of the expected loads"
        );
        return Err(fail(Error::InvalidInput(msg), trace, &mut ws, 0.0, fref));
    }
    b.load_weight2 = s0;
    let psi2 = ctl.psi * ctl.psi * s0;
    let ds0 = ctl
        .arc_length
        .unwrap_or(ctl.initial_load_step * (s0 + psi2).sqrt());
    let ref_du = b.duf.clone();
    follow(
        ArcStart {
            ws,
            bordered: b,
            trace,
            state,
            trial,
            lambda: 0.0,
            lambda_peak: 0.0,
            negative: inertia0.negative,
            ref_du,
            ref_dl: 1.0,
            arc_length: ds0,
            arc_length_ref: ds0,
            psi2,
            length: 0.0,
            fref_norm,
        },
        fref,
        ctl,
    )
}

/// A converged equilibrium an arc-length trace continues from (the undeformed state for
/// [`solve`], the first state on a secondary branch for [`super::branch::switch_branch`]).
pub struct ArcStart<'m> {
    /// holds the assembly and factorization of `state`
    pub ws: Workspace<'m>,
    pub bordered: Bordered,
    /// the path so far; its last state is `state`
    pub trace: Trace,
    pub state: Vec<f64>,
    /// scratch state (3n)
    pub trial: Vec<f64>,
    pub lambda: f64,
    /// largest |λ| met so far
    pub lambda_peak: f64,
    /// negative pivots of the tangent at `state`
    pub negative: usize,
    /// the direction to continue in (free dofs) and its load-factor part
    pub ref_du: Vec<f64>,
    pub ref_dl: f64,
    /// the next step's arc length
    pub arc_length: f64,
    /// the arc length `min_arc_ratio`/`max_arc_ratio` refer to
    pub arc_length_ref: f64,
    /// ψ² s₀ of the constraint
    pub psi2: f64,
    /// path length so far
    pub length: f64,
    /// ‖F‖
    pub fref_norm: f64,
}

/// Why the trace stops after a converged step at (`lambda`, `state`), if it does.
pub(crate) fn stop_reason(
    ctl: &ArcLengthControl,
    crossed_max: bool,
    lambda: f64,
    length: f64,
    state: &[f64],
    n_critical: usize,
) -> Option<StopReason> {
    if crossed_max {
        return Some(StopReason::MaxLoadFactor);
    }
    if lambda < ctl.min_load_factor {
        return Some(StopReason::MinLoadFactor);
    }
    if length >= ctl.max_path_length {
        return Some(StopReason::PathLength);
    }
    if let Some((dof, lim)) = ctl.watch {
        if state[dof].abs() >= lim {
            return Some(StopReason::Displacement);
        }
    }
    if ctl.critical.reached_max(n_critical) {
        return Some(StopReason::CriticalPoints);
    }
    None
}

/// The arc-length loop from a converged equilibrium: steps of adaptive length along the
/// path in the direction of `ref_du`/`ref_dl`, critical points detected and located, until
/// a stop criterion of `ctl` holds.
pub fn follow(s: ArcStart, fref: &[f64], ctl: &ArcLengthControl) -> TraceResult {
    let ArcStart {
        mut ws,
        bordered: mut b,
        mut trace,
        mut state,
        mut trial,
        mut lambda,
        lambda_peak: mut peak,
        negative,
        mut ref_du,
        mut ref_dl,
        arc_length: mut ds,
        arc_length_ref,
        psi2,
        mut length,
        fref_norm,
    } = s;
    let (ds_min, ds_max) = (
        arc_length_ref * ctl.min_arc_ratio,
        (arc_length_ref * ctl.max_arc_ratio).max(ctl.max_arc_length),
    );
    let mut watch = CriticalWatch::new(&mut ws, negative, &ctl.critical);
    let mut factorized = true;
    let stop;
    loop {
        if trace.path.states.len() > ctl.max_steps {
            stop = StopReason::MaxSteps;
            break;
        }
        let start = StepStart {
            state: &state,
            lambda,
            lambda_peak: peak,
            factorized,
        };
        let outcome = {
            let c = ArcConstraint {
                ds,
                psi2,
                ref_du: &ref_du,
                ref_dl,
            };
            corrector(
                &mut ws,
                &mut b,
                &start,
                &mut trial,
                fref,
                fref_norm,
                &c,
                &ctl.newton,
            )
        };
        // A converged step that turned back on the path is a failure too.
        let outcome = outcome.and_then(|conv| {
            let dl = conv.lambda - lambda;
            let dot = wdot(&b.w2, &b.du, &ref_du) + psi2 * dl * ref_dl;
            if trace.path.states.len() > 1 && dot < 0.0 {
                Err(super::continuation::CorrectorFailure::NoRoot)
            } else if conv.predictor_cos < ctl.min_predictor_cos {
                Err(super::continuation::CorrectorFailure::Jumped {
                    cos: conv.predictor_cos,
                })
            } else {
                Ok(conv)
            }
        });
        let conv = match outcome {
            Ok(c) => c,
            Err(why) => {
                if let Some(e) = why.hard_stop() {
                    return Err(fail(e, trace, &mut ws, lambda, fref));
                }
                trace.path.n_cuts += 1;
                factorized = false;
                ds *= 0.5;
                if ds < ds_min {
                    let msg = format!(
                        "arc-length step from λ = {lambda:.6} failed: {why}; the arc length was cut to {ds:.2e} (minimum {ds_min:.2e})"
                    );
                    return Err(fail(Error::Convergence(msg), trace, &mut ws, lambda, fref));
                }
                continue;
            }
        };
        let step_index = trace.path.states.len() - 1;
        let new_neg = conv.inertia.negative;
        let dl = conv.lambda - lambda;
        let step_len = (wdot(&b.w2, &b.du, &b.du) + psi2 * dl * dl).sqrt();
        // (before locating a critical point, which re-solves the step into `b`)
        let new_du = b.du.clone();
        let make = |t: f64| -> Box<dyn Constraint> {
            Box::new(ArcOwned {
                ds: ds * t,
                psi2,
                ref_du: ref_du.clone(),
                ref_dl,
            })
        };
        factorized = true;
        let located = watch.check(
            &mut ws,
            &mut b,
            &start,
            &trial,
            &conv,
            step_index,
            &make,
            fref,
            fref_norm,
            &ctl.newton,
        );
        if let Some(cp) = &located {
            factorized = false;
            if let Some(e) = watch.unreliable(cp, lambda, &ctl.newton) {
                return Err(fail(e, trace, &mut ws, lambda, fref));
            }
        }
        // Landing exactly on the maximum load factor. The step reached it if its end or its
        // critical point (a load maximum inside the step) is at or above it; when the
        // critical point is at or above λmax, λmax comes first on the path and the landing
        // must keep the inertia of the step's start (the primary path, before the point).
        let mut new_lambda = conv.lambda;
        let mut iterations = conv.iterations;
        let mut residual = conv.residual;
        let lambda_top = located
            .as_ref()
            .map_or(conv.lambda, |cp| cp.load_factor.max(conv.lambda));
        let crossed_max = lambda < ctl.max_load_factor && lambda_top >= ctl.max_load_factor;
        let mut keep_critical = located.is_some();
        if crossed_max {
            let before_critical = located
                .as_ref()
                .is_some_and(|cp| cp.load_factor >= ctl.max_load_factor);
            let want = if before_critical {
                watch.negative()
            } else {
                new_neg
            };
            let start = StepStart {
                state: &state,
                lambda,
                lambda_peak: peak,
                factorized: false,
            };
            let mut land = state.clone();
            let c = LoadTarget(ctl.max_load_factor - lambda);
            let landed = corrector(
                &mut ws,
                &mut b,
                &start,
                &mut land,
                fref,
                fref_norm,
                &c,
                &ctl.newton,
            );
            factorized = false;
            match landed {
                Ok(l) if l.inertia.negative == want => {
                    trial.copy_from_slice(&land);
                    new_lambda = l.lambda;
                    iterations += l.iterations;
                    residual = l.residual;
                    if before_critical {
                        // the critical point lies beyond the returned path's end
                        keep_critical = false;
                        watch.set_end(&mut ws, want);
                    }
                }
                other => {
                    // Never return a state past λmax or off the path: cut and retry.
                    trace.path.n_cuts += 1;
                    ds *= 0.5;
                    if ds < ds_min {
                        let seen = match other {
                            Ok(l) => format!(
                                "it converged with {} negative eigenvalue(s), expected {want}",
                                l.inertia.negative
                            ),
                            Err(why) => why.to_string(),
                        };
                        let msg = format!(
                            "arc-length step from λ = {lambda:.6} could not land on max_load_factor = {}: {seen}; the arc length was cut to {ds:.2e} (minimum {ds_min:.2e})",
                            ctl.max_load_factor
                        );
                        return Err(fail(Error::Convergence(msg), trace, &mut ws, lambda, fref));
                    }
                    continue;
                }
            }
        }
        if keep_critical {
            if let Some(cp) = located {
                trace.critical.push(cp);
            }
        }
        trace.path.n_iterations += iterations;
        std::mem::swap(&mut state, &mut trial);
        lambda = new_lambda;
        peak = peak.max(lambda.abs());
        watch.commit();
        ref_du = new_du;
        ref_dl = dl;
        length += step_len;
        let bound = ws.residual_bound(ctl.newton.tol, residual);
        trace.path.push(lambda, &state, iterations, residual, bound);
        trace.path.negative_pivots[step_index + 1] = Some(watch.negative());
        trace.path_length.push(length);
        // Adapt the arc length to the convergence rate.
        let ratio = (ctl.target_iterations as f64 / conv.iterations_to_floor.max(1) as f64).sqrt();
        ds = (ds * ratio.clamp(0.5, 2.0)).clamp(ds_min, ds_max);
        if let Some(r) = stop_reason(
            ctl,
            crossed_max,
            lambda,
            length,
            &state,
            trace.critical.len(),
        ) {
            stop = r;
            break;
        }
    }
    trace.stop = Some(stop);
    Ok(finish(trace, &mut ws, lambda, fref))
}

/// [`ArcConstraint`] owning its reference direction (for the locating re-solves).
struct ArcOwned {
    ds: f64,
    psi2: f64,
    ref_du: Vec<f64>,
    ref_dl: f64,
}

impl Constraint for ArcOwned {
    fn dlambda(&self, w2: &[f64], du: &[f64], dl: f64, dur: &[f64], duf: &[f64]) -> Option<f64> {
        ArcConstraint {
            ds: self.ds,
            psi2: self.psi2,
            ref_du: &self.ref_du,
            ref_dl: self.ref_dl,
        }
        .dlambda(w2, du, dl, dur, duf)
    }
}
