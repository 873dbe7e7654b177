//! Critical points of an equilibrium path: detection, location and classification.
//!
//! * Detection: the number of negative pivots of the LDLᵀ of the constrained tangent (its
//!   number of negative eigenvalues, Sylvester's law of inertia) changes between two
//!   converged states.
//! * Location: the step that changed it is re-solved from its start with a fraction `t` of
//!   its length; regula falsi (Illinois) on the signed eigenvalue closest to zero, whose sign
//!   is taken from the pivot count (so the bracket is exact even when the eigenvalue estimate
//!   is poor), shrinks the bracket until that eigenvalue vanishes to a tolerance.
//! * Classification: a *limit point* is an extremum of the load factor along the path (there
//!   the null vector φ of the tangent — the buckling mode, by inverse iteration with the LDLᵀ
//!   of the nearly singular tangent — has φᵀF ≠ 0); at a *bifurcation* the load factor goes
//!   on rising through the point and φᵀF ≈ 0. Both are reported; the extremum test decides
//!   because φᵀF/(‖φ‖‖F‖) near a bifurcation is polluted by round-off: there the
//!   antisymmetric stiffness vanishes, so residual-level errors grow into the state.

use super::arclength::LoadTarget;
use super::continuation::{
    corrector, Bordered, Constraint, Converged, CriticalKind, CriticalPoint, StepStart,
};
use super::{NewtonOptions, Workspace};
use crate::assembly::rayleigh_quotient;

/// A critical point whose mode has |φᵀF|/(‖φ‖‖F‖) at least this is a limit point.
pub const LIMIT_ALIGNMENT: f64 = 1e-2;

/// A critical point is reported only when the equilibrium state that locates it has a
/// relative residual of at most this (or the solve's `tol`, if larger). The located load
/// factor is off by a few times that residual (measured on a shallow arch at EA/EI = 1e7 to
/// 1e10: 0.2–3×), since a residual acts as a load imperfection; so this keeps a located
/// point within ~1e-6 of the discrete model's. States of very stiff members reach only
/// their float64 floor (`ε·EA/L0·|u|` in the axial forces, far above `tol` for
/// EA L0²/EI ≳ 1e9): there the trace ends in [`crate::Error::CriticalPoint`] instead of
/// reporting a point it cannot locate.
pub const MAX_LOCATION_RESIDUAL: f64 = 3e-7;

/// Options of critical-point handling.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CriticalOptions {
    /// count negative pivots and report critical points
    pub detect: bool,
    /// locate them (re-solve the bracketing step); false: report the bracketing state
    pub locate: bool,
    /// a mode with |φᵀF|/(‖φ‖‖F‖) below this is a bifurcation
    pub bifurcation_tol: f64,
    /// location stops when the bracket's width in λ (relative to max(|λ|, λ_peak)) and the
    /// eigenvalue (relative to the bracket ends') are both below this
    pub tol: f64,
    /// stop the path after this many critical points (None: never)
    pub max_critical: Option<usize>,
}

impl Default for CriticalOptions {
    fn default() -> Self {
        Self {
            detect: true,
            locate: true,
            bifurcation_tol: 1e-5,
            tol: 1e-8,
            max_critical: None,
        }
    }
}

impl CriticalOptions {
    pub fn validate(&self) -> Result<(), crate::Error> {
        if !(self.bifurcation_tol > 0.0 && self.bifurcation_tol < 1.0) {
            return Err(crate::Error::InvalidOption(format!(
                "bifurcation_tol must be in (0, 1), got {}",
                self.bifurcation_tol
            )));
        }
        if !(self.tol > 0.0 && self.tol < 1.0) {
            return Err(crate::Error::InvalidOption(format!(
                "critical tol must be in (0, 1), got {}",
                self.tol
            )));
        }
        if self.max_critical == Some(0) {
            return Err(crate::Error::InvalidOption(
                "max_critical must be at least 1".into(),
            ));
        }
        Ok(())
    }

    /// Has a path with `found` critical points reached `max_critical`?
    pub fn reached_max(&self, found: usize) -> bool {
        self.max_critical.is_some_and(|n| found >= n)
    }
}

/// The eigenvalue of the factorized tangent closest to zero, by inverse iteration with the
/// current LDLᵀ; `x` (free dofs) holds the start vector (zero: a fixed pseudo-random one) and
/// returns the unit eigenvector. `y` is scratch.
pub fn smallest_eigenpair(ws: &mut Workspace, x: &mut [f64], y: &mut [f64]) -> f64 {
    let n = x.len();
    if n == 0 {
        return f64::INFINITY;
    }
    let mut norm = x.iter().map(|v| v * v).sum::<f64>().sqrt();
    if !(norm > 0.0) || !norm.is_finite() {
        // A fixed sequence with no symmetry, so no mode is orthogonal to it by construction.
        for (i, v) in x.iter_mut().enumerate() {
            *v = ((i as f64 + 1.0) * 0.754_877_666).fract() - 0.5;
        }
        norm = x.iter().map(|v| v * v).sum::<f64>().sqrt();
    }
    x.iter_mut().for_each(|v| *v /= norm);
    let mut mu = f64::NAN;
    for _ in 0..60 {
        y.copy_from_slice(x);
        ws.factor.solve_in_place(y);
        let yy = y.iter().map(|v| v * v).sum::<f64>();
        let xy: f64 = x.iter().zip(y.iter()).map(|(a, b)| a * b).sum();
        if !(yy > 0.0) || !yy.is_finite() {
            break;
        }
        // Rayleigh quotient of y: yᵀKy / yᵀy = yᵀx / yᵀy (K y = x).
        let new = xy / yy;
        let ny = yy.sqrt();
        x.iter_mut().zip(y.iter()).for_each(|(a, b)| *a = b / ny);
        let done = (new - mu).abs() <= 1e-13 * new.abs();
        mu = new;
        if done {
            break;
        }
    }
    mu
}

/// A converged point re-solved inside a bracketing step.
#[derive(Clone, Debug)]
pub struct Probe {
    /// fraction of the bracketing step
    pub t: f64,
    pub state: Vec<f64>,
    pub lambda: f64,
    pub negative: usize,
    /// eigenvalue closest to zero
    pub mu: f64,
    /// its eigenvector (free dofs, unit)
    pub mode: Vec<f64>,
    /// relative residual the state converged to
    pub residual: f64,
}

/// Everything about the bracketing step that locating needs.
pub struct Bracket<'a> {
    pub start: StepStart<'a>,
    /// the step's end, already converged (t = 1)
    pub end: Probe,
    pub negative_before: usize,
    pub mu_before: f64,
    /// index of the path state at the step's start
    pub step: usize,
}

/// The critical-point bookkeeping of a path-following loop: the negative pivots and the
/// eigenpair closest to zero at the last accepted state, compared after every converged step
/// with those at its end ([`CriticalWatch::check`]) and taken over once the step is
/// accepted ([`CriticalWatch::commit`]).
pub struct CriticalWatch {
    opts: CriticalOptions,
    /// at the last accepted state: negative pivots, eigenvalue closest to zero (NaN when not
    /// detecting) and its eigenvector (free dofs)
    negative: usize,
    mu: f64,
    mode: Vec<f64>,
    /// the same at the end of the step last checked
    next_negative: usize,
    next_mu: f64,
    next_mode: Vec<f64>,
    scratch: Vec<f64>,
    /// relative residual of the state that located the last critical point
    pub located_residual: f64,
}

impl CriticalWatch {
    /// Start from a state with `negative` negative pivots whose tangent `ws` has factorized.
    pub fn new(ws: &mut Workspace, negative: usize, opts: &CriticalOptions) -> Self {
        let nf = ws.free_dofs.len();
        let mut mode = vec![0.0; nf];
        let mut scratch = vec![0.0; nf];
        let mu = if opts.detect {
            smallest_eigenpair(ws, &mut mode, &mut scratch)
        } else {
            f64::NAN
        };
        Self {
            opts: *opts,
            negative,
            mu,
            next_mode: mode.clone(),
            mode,
            next_negative: negative,
            next_mu: mu,
            scratch,
            located_residual: 0.0,
        }
    }

    /// Negative pivots at the last accepted state.
    pub fn negative(&self) -> usize {
        self.negative
    }

    /// After the step from `start` converged at `end` (`conv`; `ws` holds the factorization
    /// of `end`): the eigenpair at `end` and, when detecting and the pivot count changed, the
    /// critical point located inside the step (see [`locate`]; then `ws` no longer holds the
    /// factorization of `end`). `step` is the index of the path state at `start`,
    /// `constraint(t)` the step's constraint scaled to a fraction `t` of its length.
    #[allow(clippy::too_many_arguments)]
    pub fn check(
        &mut self,
        ws: &mut Workspace,
        b: &mut Bordered,
        start: &StepStart,
        end: &[f64],
        conv: &Converged,
        step: usize,
        constraint: &dyn Fn(f64) -> Box<dyn Constraint>,
        fref: &[f64],
        fref_norm: f64,
        newton: &NewtonOptions,
    ) -> Option<CriticalPoint> {
        self.next_negative = conv.inertia.negative;
        self.next_mu = if self.opts.detect {
            // inverse iteration from the last state's mode
            self.next_mode.copy_from_slice(&self.mode);
            smallest_eigenpair(ws, &mut self.next_mode, &mut self.scratch)
        } else {
            f64::NAN
        };
        if !self.opts.detect || self.next_negative == self.negative {
            return None;
        }
        let br = Bracket {
            start: StepStart {
                state: start.state,
                lambda: start.lambda,
                lambda_peak: start.lambda_peak,
                factorized: false,
            },
            end: Probe {
                t: 1.0,
                state: end.to_vec(),
                lambda: conv.lambda,
                negative: self.next_negative,
                mu: self.next_mu,
                mode: self.next_mode.clone(),
                residual: conv.residual,
            },
            negative_before: self.negative,
            mu_before: self.mu,
            step,
        };
        let (cp, residual) = locate(ws, b, &br, fref, fref_norm, newton, constraint, &self.opts);
        self.located_residual = residual;
        Some(cp)
    }

    /// The error that ends a trace when the critical point `cp` just located cannot be
    /// trusted to the location accuracy ([`MAX_LOCATION_RESIDUAL`]), else None.
    pub fn unreliable(
        &self,
        cp: &CriticalPoint,
        lambda: f64,
        newton: &NewtonOptions,
    ) -> Option<crate::Error> {
        let limit = MAX_LOCATION_RESIDUAL.max(newton.tol);
        if self.located_residual <= limit {
            return None;
        }
        Some(crate::Error::CriticalPoint(format!(
            "a {} was found near λ = {:.6} (between λ = {lambda:.6} and the next state), but the \
             equilibrium states there reach only a relative residual of {:.1e}, above the {limit:.0e} \
             needed to locate it to ~1e-6: their axial forces are at the float64 round-off floor \
             (members very stiff axially, EA·L0²/EI ≳ 1e9). The load factor located there would \
             be off by a few times that residual, so no point is reported; the path up to λ = \
             {lambda:.6} is kept. Softer members (a smaller A, e.g. EA·L0²/EI ≤ 1e8) give the \
             same critical load to that order.",
            cp.kind.as_str(),
            cp.load_factor,
            self.located_residual
        )))
    }

    /// The end of the step last checked was replaced (a landing re-solve) by a state with
    /// `negative` negative pivots whose tangent `ws` has just factorized.
    pub fn set_end(&mut self, ws: &mut Workspace, negative: usize) {
        self.next_negative = negative;
        if self.opts.detect {
            self.next_mode.copy_from_slice(&self.mode);
            self.next_mu = smallest_eigenpair(ws, &mut self.next_mode, &mut self.scratch);
        }
    }

    /// The step last checked is accepted: its end becomes the last accepted state.
    pub fn commit(&mut self) {
        self.negative = self.next_negative;
        self.mu = self.next_mu;
        std::mem::swap(&mut self.mode, &mut self.next_mode);
    }
}

/// Locate, refine and classify the critical point inside a step whose end changed the
/// number of negative pivots. `constraint(t)` is the step's constraint scaled to a fraction
/// `t` of its length. Leaves the workspace's factorization invalid for the step start.
#[allow(clippy::too_many_arguments)]
pub fn locate(
    ws: &mut Workspace,
    b: &mut Bordered,
    br: &Bracket,
    fref: &[f64],
    fref_norm: f64,
    newton: &NewtonOptions,
    constraint: &dyn Fn(f64) -> Box<dyn Constraint>,
    opts: &CriticalOptions,
) -> (CriticalPoint, f64) {
    let nf = ws.free_dofs.len();
    let mut trial = br.start.state.to_vec();
    let mut y = vec![0.0; nf];
    let neg_a = br.negative_before;
    // g > 0 on the start's side of the crossing. Between a stable state and one negative
    // eigenvalue (0 ↔ 1), the eigenpair closest to zero is the crossing one and the probes
    // take the sign of its Rayleigh quotient, which stays reliable where a pivot's does not
    // (a pivot near ε times its diagonal entry, stiff members). Otherwise (another negative
    // eigenvalue may be the one closest to zero) the sign comes from the pivot count.
    let rising = br.end.negative > neg_a;
    let first_crossing = neg_a.min(br.end.negative) == 0 && neg_a.max(br.end.negative) == 1;
    let signed = |p: &Probe| {
        if first_crossing && p.t < 1.0 {
            if rising {
                p.mu
            } else {
                -p.mu
            }
        } else if p.negative == neg_a {
            p.mu.abs()
        } else {
            -p.mu.abs()
        }
    };
    let (mut lo_t, mut g_lo) = (0.0f64, br.mu_before.abs());
    let mut hi = br.end.clone();
    let mut g_hi = signed(&hi);
    let mut best = hi.clone();
    let mu_scale = g_lo.abs().max(g_hi.abs()).max(f64::MIN_POSITIVE);
    let mut lo_lambda = br.start.lambda;
    let lam_ref = br
        .start
        .lambda
        .abs()
        .max(br.end.lambda.abs())
        .max(br.start.lambda_peak)
        .max(f64::MIN_POSITIVE);
    let mut side = 0i32; // Illinois: which end was kept last
    let start = StepStart {
        state: br.start.state,
        lambda: br.start.lambda,
        lambda_peak: br.start.lambda_peak,
        factorized: false,
    };
    let saved_ratio = ws.factor.set_singular_ratio(0.0);
    if opts.locate && g_lo.is_finite() && g_hi.is_finite() {
        for _ in 0..60 {
            // Stop when the eigenvalue is small relative to the bracket ends' *and* the
            // bracket is narrow in λ: |μ| alone says little about λ at a bifurcation (a slope
            // dμ/dλ of 1e-3 of μ_bracket per unit λ is common), the λ width alone nothing at
            // a limit point (both ends may sit at the same load on either side of the top).
            let width = hi.t - lo_t;
            let narrow = (hi.lambda - lo_lambda).abs() <= opts.tol * lam_ref;
            if width <= 1e-12 || (narrow && best.mu.abs() <= opts.tol * mu_scale) || best.mu == 0.0
            {
                break;
            }
            let mut t = lo_t - g_lo * width / (g_hi - g_lo);
            if !(t > lo_t + 1e-3 * width && t < hi.t - 1e-3 * width) {
                t = 0.5 * (lo_t + hi.t);
            }
            let c = constraint(t);
            let mut solved = corrector(ws, b, &start, &mut trial, fref, fref_norm, &*c, newton);
            if solved.is_err() && hi.lambda != lo_lambda {
                // Close to a bifurcation the step's constraint may lose its root (the
                // near-null mode amplifies the corrections); where λ is monotonic across the
                // bracket, the point at the interpolated load factor is found with λ held.
                let lam_t = lo_lambda + (t - lo_t) / (hi.t - lo_t) * (hi.lambda - lo_lambda);
                let held = LoadTarget(lam_t - br.start.lambda);
                solved = corrector(ws, b, &start, &mut trial, fref, fref_norm, &held, newton);
            }
            let probe = match solved {
                Ok(conv) => {
                    let mut mode = best.mode.clone();
                    smallest_eigenpair(ws, &mut mode, &mut y);
                    // The eigenvalue as the element-wise Rayleigh quotient of the mode: the
                    // solves' estimate carries a round-off of ε·‖K‖ (the axial stiffness),
                    // far above the eigenvalue near a bifurcation of stiff members.
                    let mu = rayleigh_quotient(ws.model, &trial, &mode, &ws.free_dofs);
                    Probe {
                        t,
                        state: trial.clone(),
                        lambda: conv.lambda,
                        negative: conv.inertia.negative,
                        mu,
                        mode,
                        residual: conv.residual,
                    }
                }
                Err(_) => break,
            };
            let g = signed(&probe);
            if probe.mu.abs() < best.mu.abs() {
                best = probe.clone();
            }
            if g > 0.0 {
                lo_t = probe.t;
                lo_lambda = probe.lambda;
                g_lo = g;
                if side == -1 {
                    g_hi *= 0.5;
                }
                side = -1;
            } else {
                hi = probe;
                g_hi = g;
                if side == 1 {
                    g_lo *= 0.5;
                }
                side = 1;
            }
        }
    }
    ws.factor.set_singular_ratio(saved_ratio);
    // Classify with the mode at the best point.
    let f = &b.f_free;
    let fnorm = f.iter().map(|v| v * v).sum::<f64>().sqrt();
    let pnorm = best.mode.iter().map(|v| v * v).sum::<f64>().sqrt();
    let dot: f64 = best.mode.iter().zip(f).map(|(a, b)| a * b).sum();
    let alignment = if fnorm > 0.0 && pnorm > 0.0 {
        dot.abs() / (fnorm * pnorm)
    } else {
        0.0
    };
    // A limit point is an extremum of the load factor on the path; at a bifurcation the
    // load factor keeps rising (or falling) through the critical point. The extremum test
    // decides; where it is inconclusive (the point sits on a bracket end to round-off) the
    // mode's alignment with the load does.
    let (la, lb, lp) = (br.start.lambda, br.end.lambda, best.lambda);
    let lam_tol = 1e-12 * la.abs().max(lb.abs()).max(br.start.lambda_peak);
    let kind = if alignment >= LIMIT_ALIGNMENT {
        // a mode this aligned with the load is no bifurcation, whatever the bracket says
        // (round-off pollutes φᵀF near a bifurcation only to ~1e-4)
        CriticalKind::Limit
    } else if (lp - la).abs() > lam_tol && (lp - lb).abs() > lam_tol {
        if (lp - la) * (lp - lb) > 0.0 {
            CriticalKind::Limit
        } else {
            CriticalKind::Bifurcation
        }
    } else if alignment < opts.bifurcation_tol {
        CriticalKind::Bifurcation
    } else {
        CriticalKind::Limit
    };
    // Mode as a global vector, weighted max-norm 1, largest component positive.
    let mut mode = vec![0.0; ws.model.n_dofs()];
    let (mut big, mut sign) = (0.0f64, 1.0);
    for (i, &g) in ws.free_dofs.iter().enumerate() {
        let v = best.mode[i] * ws.disp_weight[i];
        if v.abs() > big {
            big = v.abs();
            sign = v.signum();
        }
        mode[g] = best.mode[i];
    }
    if big > 0.0 {
        mode.iter_mut().for_each(|v| *v *= sign / big);
    }
    let mut state = best.state.clone();
    ws.model.complete_state(&mut state);
    ws.assembled = false;
    let residual = best.residual;
    let cp = CriticalPoint {
        kind,
        load_factor: best.lambda,
        state,
        mode,
        eigenvalue: best.mu,
        load_alignment: alignment,
        negative_before: neg_a,
        negative_after: br.end.negative,
        step: br.step,
        bracket: best.t,
    };
    (cp, residual)
}
