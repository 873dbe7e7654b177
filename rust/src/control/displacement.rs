//! Displacement control of one dof: the controlled dof goes from 0 to a target in steps and
//! the load factor is the unknown, `δλ = (Δd − Δu_d − δu_R,d) / δu_F,d` in every bordered
//! iteration ([`super::continuation`]). The bordered system stays regular at limit points of
//! the load (the load factor may fall and rise again), so they are passed; it fails only
//! where the controlled displacement itself turns back (a snap-back in that dof), which
//! arc length handles. Steps are cut on failure and regrow after fast convergence, like
//! load control; critical points are detected and located on the way.

use super::continuation::{
    corrector, fail, finish, start, Constraint, CorrectorFailure, StepStart, StopReason, Trace,
    TraceResult, TraceStart,
};
use super::critical::{CriticalOptions, CriticalWatch};
use super::NewtonOptions;
use crate::error::{dof_name, Error};
use crate::model::{Model, NOT_FREE};

/// Step control of a displacement-controlled solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DisplacementControl {
    /// the controlled global dof (3·node + 0/1/2) and its final value
    pub dof: usize,
    pub target: f64,
    /// equal steps to the target (largest step and output grid)
    pub increments: usize,
    pub adaptive: bool,
    /// smallest step as a fraction of the target
    pub min_step: f64,
    pub fast_iterations: usize,
    /// stop when |λ| exceeds this (None: never)
    pub max_load_factor: Option<f64>,
    pub critical: CriticalOptions,
    pub newton: NewtonOptions,
}

impl Default for DisplacementControl {
    fn default() -> Self {
        Self {
            dof: 0,
            target: 0.0,
            increments: 10,
            adaptive: true,
            min_step: 1e-6,
            fast_iterations: 4,
            max_load_factor: None,
            critical: CriticalOptions::default(),
            newton: NewtonOptions::default(),
        }
    }
}

impl DisplacementControl {
    /// Checks the options; returns the free index of the controlled dof.
    pub fn validate(&self, model: &Model) -> Result<usize, Error> {
        self.newton.validate()?;
        self.critical.validate()?;
        let bad = |m: String| Err(Error::InvalidOption(m));
        if self.dof >= model.n_dofs() {
            return bad(format!(
                "controlled dof {} out of range (the model has {} dofs)",
                self.dof,
                model.n_dofs()
            ));
        }
        let fi = model.free_index()[self.dof];
        if fi == NOT_FREE {
            return bad(format!(
                "the controlled dof {} of node {} is fixed or dropped: it cannot be controlled",
                dof_name(self.dof % 3),
                self.dof / 3
            ));
        }
        if !(self.target.is_finite() && self.target != 0.0) {
            return bad(format!(
                "target must be finite and non-zero, got {}",
                self.target
            ));
        }
        if self.increments == 0 {
            return bad("increments must be at least 1".into());
        }
        if !(self.min_step > 0.0 && self.min_step < 1.0) {
            return bad(format!("min_step must be in (0, 1), got {}", self.min_step));
        }
        if let Some(m) = self.max_load_factor {
            if !(m > 0.0) {
                return bad(format!("max_load_factor must be > 0, got {m}"));
            }
        }
        Ok(fi)
    }
}

/// The controlled dof's increment over the step is `dd`.
/// A converged step whose (Δu, Δλ) makes an angle with its tangent predictor whose cosine
/// is below this is a jump and is cut (as in arc length).
pub const MIN_PREDICTOR_COS: f64 = 0.5;

/// ... or that is longer than this multiple of the predictor (shorter is no sign of a jump:
/// a dof whose response is quadratic in the load has a predictor far too long).
pub const MAX_JUMP: f64 = 3.0;

pub struct DisplacementTarget {
    pub index: usize,
    pub dd: f64,
}

impl Constraint for DisplacementTarget {
    fn dlambda(&self, _: &[f64], du: &[f64], _: f64, dur: &[f64], duf: &[f64]) -> Option<f64> {
        let k = self.index;
        let f = duf[k];
        // The load does not move the controlled dof at all: the bordered system is singular.
        let scale = duf.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if !(f.abs() > 1e-14 * scale) {
            return None;
        }
        Some((self.dd - du[k] - dur[k]) / f)
    }
}

/// Trace the path with the dof `ctl.dof` prescribed from 0 to `ctl.target`; the load factor
/// of the reference load `fref` is the unknown.
pub fn solve(model: &Model, fref: &[f64], ctl: &DisplacementControl) -> TraceResult {
    let index = match ctl.validate(model) {
        Ok(i) => i,
        Err(error) => {
            return Err(Box::new(super::continuation::TraceFailure {
                error,
                trace: Trace::default(),
            }))
        }
    };
    let TraceStart {
        mut ws,
        mut trace,
        mut state,
        mut trial,
        inertia0,
        bordered: mut b,
        fref_norm,
    } = start(model, fref, Ok(()))?;
    // The load factor weighs as much as its initial linear response in the jump test.
    b.solve_load(&mut ws);
    b.load_weight2 = super::continuation::wdot(&b.w2, &b.duf, &b.duf);
    let mut watch = CriticalWatch::new(&mut ws, inertia0.negative, &ctl.critical);
    let mut factorized = true;
    let n = ctl.increments as f64;
    let max_step = 1.0 / n;
    let mut step = max_step;
    let mut s = 0.0f64; // fraction of the target reached
    let (mut lambda, mut peak) = (0.0f64, 0.0f64);
    const EPS: f64 = 1e-12;
    let mut stop = StopReason::Target;
    while s < 1.0 - EPS {
        let next_grid = ((s * n + 1e-9).floor() + 1.0) / n;
        let mut next = (s + step).min(next_grid).min(1.0);
        if 1.0 - next < EPS {
            next = 1.0;
        }
        let start = StepStart {
            state: &state,
            lambda,
            lambda_peak: peak,
            factorized,
        };
        let dd_total = (next - s) * ctl.target;
        let c = DisplacementTarget {
            index,
            dd: dd_total,
        };
        let outcome = corrector(
            &mut ws,
            &mut b,
            &start,
            &mut trial,
            fref,
            fref_norm,
            &c,
            &ctl.newton,
        )
        .and_then(|conv| {
            // Converged far off its tangent predictor in (Δu, Δλ): another root of the
            // constraint (e.g. λ < 0 on a dof with almost no linear response), not the path.
            let r = conv.predictor_ratio;
            if conv.predictor_cos < MIN_PREDICTOR_COS || !(r <= MAX_JUMP) {
                Err(CorrectorFailure::Jumped {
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
                if !ctl.adaptive || step * 0.5 < ctl.min_step {
                    let msg = format!(
                        "displacement step from {:.6e} to {:.6e} failed: {why}; the step was cut to {step:.2e} of the target. \
                         If the controlled displacement turns back on the path (snap-back), use arc-length control.",
                        s * ctl.target,
                        next * ctl.target
                    );
                    return Err(fail(Error::Convergence(msg), trace, &mut ws, lambda, fref));
                }
                step *= 0.5;
                continue;
            }
        };
        let step_index = trace.path.states.len() - 1;
        let make = |t: f64| -> Box<dyn Constraint> {
            Box::new(DisplacementTarget {
                index,
                dd: dd_total * t,
            })
        };
        factorized = true;
        if let Some(cp) = watch.check(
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
        ) {
            if let Some(e) = watch.unreliable(&cp, lambda, &ctl.newton) {
                return Err(fail(e, trace, &mut ws, lambda, fref));
            }
            trace.critical.push(cp);
            factorized = false;
        }
        std::mem::swap(&mut state, &mut trial);
        lambda = conv.lambda;
        peak = peak.max(lambda.abs());
        watch.commit();
        s = next;
        trace.path.n_iterations += conv.iterations;
        let bound = ws.residual_bound(ctl.newton.tol, conv.residual);
        trace
            .path
            .push(lambda, &state, conv.iterations, conv.residual, bound);
        trace.path.negative_pivots[step_index + 1] = Some(watch.negative());
        let prev = *trace.path_length.last().unwrap_or(&0.0);
        trace.path_length.push(prev + dd_total.abs());
        if ctl.adaptive && conv.iterations <= ctl.fast_iterations {
            step = (step * 1.5).min(max_step);
        }
        if let Some(m) = ctl.max_load_factor {
            if lambda.abs() >= m {
                stop = StopReason::MaxLoadFactor;
                break;
            }
        }
        if ctl.critical.reached_max(trace.critical.len()) {
            stop = StopReason::CriticalPoints;
            break;
        }
    }
    trace.stop = Some(stop);
    Ok(finish(trace, &mut ws, lambda, fref))
}
