//! Load control (the paper's Algorithm 3): the load factor λ goes from 0 to 1 in steps, each
//! brought to equilibrium by Newton iterations. Steps that fail are cut (halved) and retried
//! from the last converged state; steps regrow after fast convergence. The user's increment
//! count sets the largest step and the output grid (every `k/increments` is a recorded state);
//! it is never a cause of failure.

use super::critical::smallest_eigenpair;
use super::{
    newton_fixed_load, Failure, NewtonOptions, Path, SolveResult, StepFailure, StepStats, Workspace,
};
use crate::error::Error;
use crate::linalg::FactorError;
use crate::model::Model;

/// Step control of a load-controlled solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoadControl {
    /// number of equal increments (largest step and output grid); None = adaptive from one step
    pub increments: Option<usize>,
    /// cut failed steps and regrow them; false = fixed steps, first failure is final
    pub adaptive: bool,
    /// smallest step, as a fraction of the total load, or of the load that would move the
    /// undeformed structure by its own size in a linear analysis when that is smaller
    /// ([`linear_load_unit`]): a huge total load must not end the cutting at a step
    /// that is still too large for Newton (issue 14 item 11)
    pub min_step: f64,
    /// a step that converged in at most this many iterations lets the next step grow
    pub fast_iterations: usize,
    /// a converged step whose displacement change exceeds this multiple of the tangent
    /// predictor's is rejected and cut: on a smooth path the ratio tends to 1 as steps shrink,
    /// across a limit point it does not
    pub max_jump: f64,
    /// a step whose tangent predictor (first Newton correction, weighted max-norm:
    /// translations / model size, rotations in rad) exceeds this is cut (adaptive) or ends
    /// the solve (fixed steps) before Newton can wander to a remote equilibrium (e.g. a
    /// cantilever at PL²/EI = 10 in one step would otherwise converge to a looped
    /// configuration, an end moment of one turn to θ = 4π)
    pub max_predictor: f64,
    /// at most this many states are stored (the initial one included); a solve that would
    /// need more ends in [`Error::Budget`] with what converged
    pub max_states: usize,
    pub newton: NewtonOptions,
}

/// Default of [`LoadControl::max_states`].
pub const DEFAULT_MAX_STATES: usize = 100_000;

impl Default for LoadControl {
    fn default() -> Self {
        Self {
            increments: Some(10),
            adaptive: true,
            min_step: 1e-6,
            fast_iterations: 4,
            max_jump: 3.0,
            max_predictor: 1.0,
            max_states: DEFAULT_MAX_STATES,
            newton: NewtonOptions::default(),
        }
    }
}

impl LoadControl {
    pub fn validate(&self) -> Result<(), Error> {
        self.newton.validate()?;
        if self.increments == Some(0) {
            return Err(Error::InvalidOption("increments must be at least 1".into()));
        }
        if self.max_states < 2 {
            return Err(Error::InvalidOption(format!(
                "max_states must be at least 2, got {}",
                self.max_states
            )));
        }
        if let Some(n) = self.increments {
            if n >= self.max_states {
                return Err(Error::Budget(format!(
                    "increments = {n} would store {} states, more than max_states = {}",
                    n.saturating_add(1),
                    self.max_states
                )));
            }
        }
        if !(self.max_jump > 1.0) {
            return Err(Error::InvalidOption(format!(
                "max_jump must be > 1, got {}",
                self.max_jump
            )));
        }
        if !(self.max_predictor > 0.0) {
            return Err(Error::InvalidOption(format!(
                "max_predictor must be > 0, got {}",
                self.max_predictor
            )));
        }
        if !(self.min_step > 0.0 && self.min_step < 1.0) {
            return Err(Error::InvalidOption(format!(
                "min_step must be in (0, 1), got {}",
                self.min_step
            )));
        }
        Ok(())
    }
}

/// The next load factor: one `step` on from `lambda`, but never past the next point of the
/// output grid (`k / increments`) or past 1; snapped to 1 when within round-off of it.
pub(crate) fn next_target(lambda: f64, step: f64, grid: Option<f64>) -> f64 {
    let mut target = (lambda + step).min(1.0);
    if let Some(n) = grid {
        let next_grid = ((lambda * n + 1e-9).floor() + 1.0) / n;
        target = target.min(next_grid);
    }
    if 1.0 - target < 1e-12 {
        target = 1.0;
    }
    target
}

/// The load factor whose linear response `λ K₀⁻¹F` moves the structure by its own size
/// (weighted max-norm: translations / model size, rotations in rad), capped at 1; `ws` holds
/// the factorization of the undeformed tangent. The smallest step of load control is measured
/// in it: at PL²/EI = 1e6 a step of 1e-6 of the total load is still a load of PL²/EI = 1,
/// where one Newton step from the straight cantilever can end on an unstable looped
/// equilibrium and must be cut further (a fresh solve of that load cuts it the same way).
pub(crate) fn linear_load_unit(ws: &mut Workspace, fref: &[f64]) -> f64 {
    let mut x: Vec<f64> = ws.free_dofs.iter().map(|&g| fref[g]).collect();
    ws.factor.solve_in_place(&mut x);
    let norm = x
        .iter()
        .zip(&ws.disp_weight)
        .map(|(v, w)| (v * w).abs())
        .fold(0.0, f64::max);
    if norm.is_finite() && norm > 1.0 {
        1.0 / norm
    } else {
        1.0
    }
}

fn fail(error: Error, mut path: Path, ws: &Workspace) -> Box<Failure> {
    path.n_factorizations = ws.n_factorizations;
    path.extended_precision = ws.extended == Some(true);
    for s in path.states.iter_mut() {
        ws.model.complete_state(s);
    }
    Box::new(Failure { error, path })
}

/// The weighted max-norm of `trial − state` over the free dofs (translations / model size,
/// rotations in rad).
fn change_norm(ws: &Workspace, state: &[f64], trial: &[f64]) -> f64 {
    ws.free_dofs
        .iter()
        .zip(&ws.disp_weight)
        .map(|(&g, w)| ((trial[g] - state[g]) * w).abs())
        .fold(0.0, f64::max)
}

/// The path tests of a converged step from `state` to `trial` (`ws` holds the assembly of
/// `trial`): its tangent predictor within `max_predictor`, its change within `max_jump`
/// times the predictor, and the negative eigenvalues of the tangent at `trial` (factorized
/// here, so the next step reuses it) equal to `negative` at `state`. Returns the count.
fn check_step(
    ws: &mut Workspace,
    ctl: &LoadControl,
    stats: &StepStats,
    state: &[f64],
    trial: &[f64],
    negative: usize,
) -> Result<usize, StepFailure> {
    if stats.first_correction > ctl.max_predictor {
        return Err(StepFailure::TooLarge {
            predictor: stats.first_correction,
        });
    }
    let ratio = change_norm(ws, state, trial) / stats.first_correction;
    if stats.first_correction > 0.0 && ratio > ctl.max_jump {
        return Err(StepFailure::Jumped { ratio });
    }
    let after = match ws.factorize_if_needed() {
        Ok(inertia) => inertia.negative,
        Err(FactorError::Singular { free_dof, .. }) => {
            return Err(StepFailure::Singular { free_dof })
        }
        Err(FactorError::NotFinite) => return Err(StepFailure::NotFinite),
    };
    if after != negative {
        return Err(StepFailure::InertiaChanged {
            before: negative,
            after,
        });
    }
    // Newton's way to the end passed states of other stability: the end may lie beyond a
    // limit point (a snap), on a branch not connected to the start through stable states.
    if let Some(seen) = stats.iterate_negative {
        return Err(StepFailure::InertiaChanged {
            before: negative,
            after: seen,
        });
    }
    Ok(after)
}

/// The float64 round-off floor of the last attempt's last iterate, for failure messages.
pub(crate) fn floor_note(ws: &Workspace) -> String {
    format!(
        " The float64 round-off floor at the last iterate is {:.1e} relative (a residual \
         there is accepted once Newton stops improving it, below the conditioning cap{}).",
        ws.last_floor_rel,
        if ws.extended == Some(true) {
            "; the tangent was factorized in double-double"
        } else {
            ""
        }
    )
}

/// What the failure message says about the last converged `state` beyond the failed step:
/// the residual history of the last attempt, whether the tangent there is nearly singular
/// (the sign of a limit point) compared with the undeformed one, and a units hint for a
/// model far larger than a finger.
pub(crate) fn diagnosis(ws: &mut Workspace, state: &[f64]) -> String {
    let history: Vec<String> = ws.history.iter().map(|r| format!("{r:.1e}")).collect();
    let mut out = format!(
        " Relative residuals of the last attempt: [{}].",
        history.join(", ")
    );
    let nf = ws.free_dofs.len();
    let (mut x, mut y) = (vec![0.0; nf], vec![0.0; nf]);
    let mut smallest = |ws: &mut Workspace, s: &[f64]| -> Option<f64> {
        ws.assembled = false;
        ws.assemble(s);
        ws.factorize().ok()?;
        x.fill(0.0);
        Some(smallest_eigenpair(ws, &mut x, &mut y).abs())
    };
    let zero = vec![0.0; state.len()];
    if let (Some(mu0), Some(mu)) = (smallest(ws, &zero), smallest(ws, state)) {
        let ratio = mu / mu0;
        if ratio < 1e-2 {
            out += &format!(
                " The tangent at the last converged state is nearly singular (smallest \
                 eigenvalue {ratio:.1e} of the undeformed one): most likely a limit point (a \
                 load maximum) is near, which load control cannot pass: use arc-length or \
                 displacement control, or a smaller load."
            );
        } else {
            out += &format!(
                " The tangent at the last converged state is far from singular (smallest \
                 eigenvalue {ratio:.2} of the undeformed one): no sign of a limit point; the \
                 load step may be too large for Newton (try more increments, a larger max_iter \
                 or arc-length control)."
            );
        }
    }
    ws.assembled = false;
    out + &units_note(ws)
}

/// A hint for a model far larger than a finger (most likely given in millimetres), or "".
pub(crate) fn units_note(ws: &Workspace) -> String {
    let size = ws.model.size();
    if size > 10.0 {
        format!(
            " Note: the model is {size:.3} m across; finray_rs works in SI units (m, N, Pa): \
             a geometry given in millimetres is 1000 times too large."
        )
    } else {
        String::new()
    }
}

/// Solve `F_int(u) = λ F` for λ from 0 to 1 from the undeformed state.
/// `fref` is the total reference load (3n, from [`Model::load_vector`]).
///
/// Every returned state passed the step tests of [`check_step`]: in particular its tangent
/// has as many negative eigenvalues as the undeformed structure's. A step that fails them
/// is cut (adaptive) and retried from the last accepted state exactly like a fresh step;
/// when it cannot be cut any more the solve ends in [`Error::CriticalPoint`] (the count
/// changed or the step jumped) or [`Error::Convergence`], with the converged path.
pub fn solve(model: &Model, fref: &[f64], ctl: &LoadControl) -> SolveResult {
    let mut path = Path::default();
    if let Err(e) = ctl.validate().and_then(|_| {
        if fref.len() == model.n_dofs() {
            Ok(())
        } else {
            Err(Error::InvalidInput(format!(
                "load vector has {} entries, expected {}",
                fref.len(),
                model.n_dofs()
            )))
        }
    }) {
        return Err(Box::new(Failure { error: e, path }));
    }
    let fref_norm = fref.iter().map(|v| v * v).sum::<f64>().sqrt();
    let mut ws = Workspace::new(model);
    let mut state = vec![0.0; model.n_dofs()];
    let mut trial = state.clone();
    path.push(0.0, &state, 0, 0.0, 0.0);

    // The undeformed structure must not be a mechanism.
    ws.assemble(&state);
    let mut negative = match ws.factorize() {
        Ok(inertia) => inertia.negative,
        Err(FactorError::Singular { free_dof, ratio }) => {
            let detail = format!(
                "the tangent stiffness of the undeformed structure is singular (pivot ratio {ratio:.1e}); add supports or connect the free part"
            );
            return Err(fail(ws.mechanism_error(free_dof, &detail), path, &ws));
        }
        Err(FactorError::NotFinite) => {
            return Err(fail(
                Error::InvalidInput("the undeformed tangent is not finite".into()),
                path,
                &ws,
            ))
        }
    };
    path.negative_pivots[0] = Some(negative);
    let min_step = ctl.min_step * linear_load_unit(&mut ws, fref);

    let grid = ctl.increments.map(|n| n as f64);
    let max_step = grid.map_or(1.0, |n| 1.0 / n);
    let mut step = max_step;
    let mut lambda = 0.0f64;
    const EPS: f64 = 1e-12;
    while lambda < 1.0 - EPS {
        if path.states.len() >= ctl.max_states {
            let msg = format!(
                "load control stored max_states = {} states and reached only λ = {lambda:.6} (steps of {step:.2e})",
                ctl.max_states
            );
            return Err(finish_failure(
                Error::Budget(msg),
                path,
                &mut ws,
                &state,
                lambda,
                fref,
            ));
        }
        let target = next_target(lambda, step, grid);
        trial.copy_from_slice(&state);
        // The workspace holds the assembly (and factorization) of `state`: every attempt,
        // first or cut, starts from it the same way.
        let outcome = newton_fixed_load(&mut ws, &mut trial, target, fref, fref_norm, &ctl.newton)
            .and_then(|stats| {
                check_step(&mut ws, ctl, &stats, &state, &trial, negative).map(|n| (stats, n))
            });
        match outcome {
            Ok((stats, n)) => {
                negative = n;
                std::mem::swap(&mut state, &mut trial);
                lambda = target;
                path.n_iterations += stats.iterations;
                let bound = ws.residual_bound(ctl.newton.tol, stats.residual);
                path.push(lambda, &state, stats.iterations, stats.residual, bound);
                let last = path.states.len() - 1;
                path.negative_pivots[last] = Some(negative);
                if ctl.adaptive && stats.iterations_to_floor <= ctl.fast_iterations {
                    step = (step * 1.5).min(max_step);
                }
            }
            Err(why) => {
                if let Some(e) = why.hard_stop() {
                    return Err(finish_failure(e, path, &mut ws, &state, lambda, fref));
                }
                path.n_cuts += 1;
                let cut = if matches!(why, StepFailure::NotFinite) {
                    0.25
                } else {
                    0.5
                };
                if !ctl.adaptive || step * cut < min_step {
                    let error =
                        final_error(&why, ctl, lambda, target, step, negative, &mut ws, &state);
                    return Err(finish_failure(error, path, &mut ws, &state, lambda, fref));
                }
                step *= cut;
                // The workspace holds the trial's assembly: the converged state must be
                // reassembled (and refactorized) for the retry.
                ws.assembled = false;
                ws.assemble(&state);
            }
        }
    }
    // The last assembly is that of the converged final state.
    ws.assemble(&state);
    path.reactions = ws.reactions(lambda, fref);
    for s in path.states.iter_mut() {
        model.complete_state(s);
    }
    path.n_factorizations = ws.n_factorizations;
    path.extended_precision = ws.extended == Some(true);
    Ok(path)
}

/// The error that ends a solve whose step from `lambda` to `target` failed with `why` and
/// cannot be cut any more.
#[allow(clippy::too_many_arguments)]
fn final_error(
    why: &StepFailure,
    ctl: &LoadControl,
    lambda: f64,
    target: f64,
    step: f64,
    negative: usize,
    ws: &mut Workspace,
    state: &[f64],
) -> Error {
    let head = format!(
        "load step from λ = {lambda:.6} to {target:.6} failed: {why}; the step was cut to \
         {step:.2e} of the total load. The last converged state (λ = {lambda:.6}) has \
         {negative} negative tangent eigenvalue(s).{}",
        floor_note(ws)
    );
    match why {
        StepFailure::InertiaChanged { .. } | StepFailure::Jumped { .. } => {
            Error::CriticalPoint(format!(
                "{head} Between these load factors the equilibrium path has a critical point \
                 (a limit point or a bifurcation) or another branch: the state beyond it is not \
                 returned. Use solve_arclength (and switch_branch) to pass it.{}",
                units_note(ws)
            ))
        }
        _ if !ctl.adaptive => Error::Convergence(format!(
            "{head} Adaptive step cutting is off (adaptive=False): use more increments or \
             adaptive=True.{}",
            units_note(ws)
        )),
        _ => Error::Convergence(format!("{head}{}", diagnosis(ws, state))),
    }
}

/// A failed solve: the reactions of the last converged `state` and the path.
fn finish_failure(
    error: Error,
    mut path: Path,
    ws: &mut Workspace,
    state: &[f64],
    lambda: f64,
    fref: &[f64],
) -> Box<Failure> {
    ws.assembled = false;
    ws.assemble(state);
    path.reactions = ws.reactions(lambda, fref);
    fail(error, path, ws)
}
