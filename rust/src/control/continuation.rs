//! The shared machinery of path following with the load factor as an unknown (arc-length and
//! displacement control): one bordered Newton corrector, the result type [`Trace`] and its
//! stop reasons.
//!
//! Each corrector iteration factorizes the tangent once and solves twice with it,
//! `K δu_R = −R` and `K δu_F = F`; a [`Constraint`] then gives the load-factor correction `δλ`
//! and the state moves by `δu_R + δλ δu_F`. The iteration starts at the converged state with
//! a zero increment, so its first pass *is* the tangent predictor of the constraint.
//!
//! Convergence is tested on a residual relative to `max(|λ|, λ_peak)·‖F‖` (λ_peak the largest
//! |λ| met so far on the path) and the reactions, so the tolerance does not collapse where the
//! load factor passes through zero (Lee's frame), plus the size of the next correction. The
//! accepted state is the one whose tangent was just factorized: its inertia is exact.

use super::{NewtonOptions, Path, StepFailure, Workspace};
use crate::error::Error;
use crate::linalg::{FactorError, Inertia};
use crate::model::Model;

/// Which equation closes the bordered system.
pub trait Constraint {
    /// The load-factor correction for the increment so far (`du`, `dl`, free dofs) and the two
    /// solutions `dur = −K⁻¹R`, `duf = K⁻¹F`; `None` when the constraint has no real solution.
    fn dlambda(&self, w2: &[f64], du: &[f64], dl: f64, dur: &[f64], duf: &[f64]) -> Option<f64>;
}

/// Why a corrector failed: a Newton failure or a constraint without a real root.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CorrectorFailure {
    Newton(StepFailure),
    NoRoot,
    /// converged far off the direction of its tangent predictor (cosine `cos`)
    Jumped {
        cos: f64,
    },
}

impl CorrectorFailure {
    /// A failure that ends the solve at once (interrupt, work budget).
    pub fn hard_stop(&self) -> Option<Error> {
        match self {
            Self::Newton(s) => s.hard_stop(),
            Self::NoRoot | Self::Jumped { .. } => None,
        }
    }
}

impl std::fmt::Display for CorrectorFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Newton(s) => s.fmt(f),
            Self::NoRoot => write!(f, "the step constraint has no real solution"),
            Self::Jumped { cos } => write!(
                f,
                "the step converged at an angle to its tangent predictor (cosine {cos:.2}): a jump to a remote branch"
            ),
        }
    }
}

/// A converged corrector: the new state is in the caller's `trial`.
#[derive(Clone, Copy, Debug)]
pub struct Converged {
    pub iterations: usize,
    /// iterations until the residual first reached the tolerance or its float64 floor: the
    /// rest only waited for the correction to settle, and steps adapt to these
    pub iterations_to_floor: usize,
    pub residual: f64,
    pub lambda: f64,
    /// inertia of the tangent at the converged state
    pub inertia: Inertia,
    /// cosine of the angle between the converged increment (Δu, Δλ) and the corrector's
    /// first (tangent predictor) one, in the weighted norm with the load factor weighted by
    /// [`Bordered::load_weight2`] (1 when either is zero): near 1 on a smooth path, small or
    /// negative after a jump
    pub predictor_cos: f64,
    /// length of the converged increment over the predictor's, in the same norm
    pub predictor_ratio: f64,
}

/// Buffers of the bordered corrector (free-dof vectors), allocated once per solve.
pub struct Bordered {
    /// reference load at the free dofs
    pub f_free: Vec<f64>,
    /// squared displacement weights (1/size² for translations, 1 for rotations)
    pub w2: Vec<f64>,
    /// increment of the current step so far
    pub du: Vec<f64>,
    /// the first (predictor) increment of the current step and its load-factor part
    pub du_pred: Vec<f64>,
    pub dl_pred: f64,
    /// weight of the load factor in [`Converged::predictor_cos`] (s₀² = δu_Fᵀ W δu_F of the
    /// undeformed structure for arc length: a load step weighs as much as its initial linear
    /// response); 0 = displacements only
    pub load_weight2: f64,
    pub dur: Vec<f64>,
    pub duf: Vec<f64>,
}

impl Bordered {
    pub fn new(ws: &Workspace, fref: &[f64]) -> Self {
        let nf = ws.free_dofs.len();
        Self {
            f_free: ws.free_dofs.iter().map(|&g| fref[g]).collect(),
            w2: ws.disp_weight.iter().map(|w| w * w).collect(),
            du: vec![0.0; nf],
            du_pred: vec![0.0; nf],
            dl_pred: 0.0,
            load_weight2: 0.0,
            dur: vec![0.0; nf],
            duf: vec![0.0; nf],
        }
    }

    /// `duf = K⁻¹ F` with the current factorization.
    pub fn solve_load(&mut self, ws: &mut Workspace) {
        self.duf.copy_from_slice(&self.f_free);
        ws.factor.solve_in_place(&mut self.duf);
    }
}

/// Weighted inner product `Σ w2 a b`.
pub fn wdot(w2: &[f64], a: &[f64], b: &[f64]) -> f64 {
    w2.iter().zip(a).zip(b).map(|((w, x), y)| w * x * y).sum()
}

/// Norm of the reactions (the support forces) of the assembled state at `lambda`.
fn reaction_norm(ws: &Workspace, lambda: f64, fref: &[f64]) -> f64 {
    ws.model
        .fixed()
        .iter()
        .enumerate()
        .filter(|(_, &f)| f)
        .map(|(d, _)| {
            let v = ws.fint[d] - lambda * fref[d];
            v * v
        })
        .sum::<f64>()
        .sqrt()
}

/// Everything a corrector needs about the step's start.
pub struct StepStart<'a> {
    pub state: &'a [f64],
    pub lambda: f64,
    /// largest |λ| met on the path so far (residual and load-factor scale)
    pub lambda_peak: f64,
    /// is the workspace's assembly and factorization that of `state`?
    pub factorized: bool,
}

/// Bordered Newton iterations from `start` (zero increment) under `constraint`; on success
/// the converged state is in `trial` and its increment in `b.du`.
#[allow(clippy::too_many_arguments)]
pub fn corrector(
    ws: &mut Workspace,
    b: &mut Bordered,
    start: &StepStart,
    trial: &mut [f64],
    fref: &[f64],
    fref_norm: f64,
    constraint: &dyn Constraint,
    opts: &NewtonOptions,
) -> Result<Converged, CorrectorFailure> {
    use CorrectorFailure::{Newton, NoRoot};
    trial.copy_from_slice(start.state);
    b.du.fill(0.0);
    let mut dl = 0.0;
    let mut first_residual = f64::NAN;
    let mut prev_rel = f64::INFINITY;
    let mut to_floor = None;
    let fn_ = if fref_norm > 0.0 { fref_norm } else { 1.0 };
    if !start.factorized {
        ws.assembled = false;
    }
    for it in 0..=opts.max_iter {
        let lambda = start.lambda + dl;
        let reuse = it == 0 && start.factorized;
        if !reuse {
            ws.assemble(trial);
        }
        let (r, _) = ws.residual(lambda, fref, fref_norm);
        let lam_scale = lambda.abs().max(start.lambda_peak);
        let scale = (lam_scale * fn_).max(reaction_norm(ws, lambda, fref));
        let scale = if scale > 0.0 { scale } else { fn_ };
        let rel = r / scale;
        if !rel.is_finite() {
            return Err(Newton(StepFailure::NotFinite));
        }
        if let Err(why) = ws.count_iteration() {
            return Err(Newton(why));
        }
        let inertia = if reuse {
            ws.last_inertia.unwrap_or_default()
        } else {
            match ws.factorize() {
                Ok(i) => i,
                Err(FactorError::Singular { free_dof, .. }) => {
                    return Err(Newton(StepFailure::Singular { free_dof }))
                }
                Err(FactorError::NotFinite) => return Err(Newton(StepFailure::NotFinite)),
            }
        };
        if ws.correction().is_none() {
            return Err(Newton(StepFailure::NotFinite));
        }
        b.dur.copy_from_slice(&ws.delta);
        b.solve_load(ws);
        if b.duf.iter().any(|v| !v.is_finite()) {
            return Err(Newton(StepFailure::NotFinite));
        }
        let dlam = constraint
            .dlambda(&b.w2, &b.du, dl, &b.dur, &b.duf)
            .ok_or(NoRoot)?;
        if !dlam.is_finite() {
            return Err(NoRoot);
        }
        let mut corr = 0.0f64;
        for i in 0..b.du.len() {
            let c = b.dur[i] + dlam * b.duf[i];
            corr = corr.max(c.abs() * ws.disp_weight[i]);
        }
        // A residual at its float64 floor (very stiff members) cannot improve any more:
        // accept it there, like load control does; never a residual above both.
        // Only once Newton stopped improving (the floor estimate is an upper bound): a
        // residual still falling is iterated on, as in load control.
        let stagnated = it >= 2 && rel >= 0.5 * prev_rel;
        prev_rel = rel;
        let below_floor = ws.accept_at_floor(r, rel, lambda, fref_norm);
        if to_floor.is_none() && it > 0 && (rel <= opts.tol || below_floor) {
            to_floor = Some(it);
        }
        let at_floor = stagnated && below_floor;
        if it > 0
            && (rel <= opts.tol || at_floor)
            && corr <= opts.tol_disp
            && dlam.abs() <= opts.tol_disp * lam_scale.max(f64::MIN_POSITIVE)
        {
            let lw = b.load_weight2;
            let pp = wdot(&b.w2, &b.du_pred, &b.du_pred) + lw * b.dl_pred * b.dl_pred;
            let dd = wdot(&b.w2, &b.du, &b.du) + lw * dl * dl;
            let predictor_cos = if pp > 0.0 && dd > 0.0 {
                (wdot(&b.w2, &b.du_pred, &b.du) + lw * b.dl_pred * dl) / (pp * dd).sqrt()
            } else {
                1.0
            };
            let predictor_ratio = if pp > 0.0 { (dd / pp).sqrt() } else { 1.0 };
            return Ok(Converged {
                iterations: it,
                iterations_to_floor: to_floor.unwrap_or(it),
                residual: rel,
                lambda,
                inertia,
                predictor_cos,
                predictor_ratio,
            });
        }
        if it == opts.max_iter {
            return Err(Newton(StepFailure::MaxIterations { residual: rel }));
        }
        if it == 1 {
            first_residual = rel;
        } else if it > 1 && (rel > 1e6 * first_residual.max(opts.tol) || rel > 1e12) {
            return Err(Newton(StepFailure::Diverged { residual: rel }));
        }
        for i in 0..b.du.len() {
            b.du[i] += b.dur[i] + dlam * b.duf[i];
        }
        dl += dlam;
        if it == 0 {
            b.du_pred.copy_from_slice(&b.du);
            b.dl_pred = dl;
        }
        for (i, &g) in ws.free_dofs.iter().enumerate() {
            trial[g] = start.state[g] + b.du[i];
        }
        ws.assembled = false;
    }
    Err(Newton(StepFailure::MaxIterations { residual: f64::NAN }))
}

/// Why a traced path ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopReason {
    /// the load factor reached the requested maximum
    MaxLoadFactor,
    /// the load factor fell below the requested minimum
    MinLoadFactor,
    /// the controlled displacement reached its target (displacement control)
    Target,
    /// a watched displacement reached its limit
    Displacement,
    /// the step limit
    MaxSteps,
    /// the path-length limit (arc length)
    PathLength,
    /// the requested number of critical points was found
    CriticalPoints,
}

impl StopReason {
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::MaxLoadFactor => "max_load_factor",
            Self::MinLoadFactor => "min_load_factor",
            Self::Target => "target",
            Self::Displacement => "max_displacement",
            Self::MaxSteps => "max_steps",
            Self::PathLength => "max_path_length",
            Self::CriticalPoints => "critical_points",
        }
    }
}

/// Limit point (the load factor is stationary along the path) or bifurcation (the buckling
/// mode is orthogonal to the load, the path crosses another branch).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CriticalKind {
    Limit,
    Bifurcation,
}

impl CriticalKind {
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::Limit => "limit",
            Self::Bifurcation => "bifurcation",
        }
    }
}

/// A located critical point of the path.
#[derive(Clone, Debug)]
pub struct CriticalPoint {
    pub kind: CriticalKind,
    pub load_factor: f64,
    /// global state (3n) at the located point
    pub state: Vec<f64>,
    /// the buckling mode (3n, zero at fixed dofs), weighted max-norm 1
    pub mode: Vec<f64>,
    /// eigenvalue of the tangent closest to zero at the located point
    pub eigenvalue: f64,
    /// |φᵀF| / (‖φ‖ ‖F‖): ≈ 0 at a bifurcation
    pub load_alignment: f64,
    /// negative eigenvalues on either side
    pub negative_before: usize,
    pub negative_after: usize,
    /// index of the path state just before the critical point
    pub step: usize,
    /// the located point's distance from the bracket ends, as a fraction of the bracketing step
    pub bracket: f64,
}

/// A traced equilibrium path with its critical points.
#[derive(Clone, Debug, Default)]
pub struct Trace {
    pub path: Path,
    pub critical: Vec<CriticalPoint>,
    /// cumulative (weighted) path length at each state
    pub path_length: Vec<f64>,
    pub stop: Option<StopReason>,
}

/// A failed trace: the error and everything that did converge.
#[derive(Debug)]
pub struct TraceFailure {
    pub error: Error,
    pub trace: Trace,
}

pub type TraceResult = std::result::Result<Trace, Box<TraceFailure>>;

/// Finish a trace: complete the states (dropped rotations) and copy the counters.
pub fn finish(mut trace: Trace, ws: &mut Workspace, lambda: f64, fref: &[f64]) -> Trace {
    if let Some(last) = trace.path.states.last() {
        let last = last.clone();
        ws.assembled = false;
        ws.assemble(&last);
        trace.path.reactions = ws.reactions(lambda, fref);
    }
    for s in trace.path.states.iter_mut() {
        ws.model.complete_state(s);
    }
    trace.path.n_factorizations = ws.n_factorizations;
    trace.path.extended_precision = ws.extended == Some(true);
    trace
}

/// A failed trace with what converged.
pub fn fail(
    error: Error,
    trace: Trace,
    ws: &mut Workspace,
    lambda: f64,
    fref: &[f64],
) -> Box<TraceFailure> {
    Box::new(TraceFailure {
        error,
        trace: finish(trace, ws, lambda, fref),
    })
}

/// Common checks of a traced solve's inputs; returns ‖F‖.
pub fn check_load(ws: &Workspace, fref: &[f64]) -> Result<f64, Error> {
    if fref.len() != ws.model.n_dofs() {
        return Err(Error::InvalidInput(format!(
            "load vector has {} entries, expected {}",
            fref.len(),
            ws.model.n_dofs()
        )));
    }
    if fref.iter().any(|v| !v.is_finite()) {
        return Err(Error::InvalidInput("load vector is not finite".into()));
    }
    let free_norm = ws
        .free_dofs
        .iter()
        .map(|&g| fref[g] * fref[g])
        .sum::<f64>()
        .sqrt();
    if !(free_norm > 0.0) {
        return Err(Error::InvalidInput(
            "the reference load is zero at every free dof: nothing to follow".into(),
        ));
    }
    Ok(fref.iter().map(|v| v * v).sum::<f64>().sqrt())
}

/// What every traced solve starts from: the undeformed state recorded, its tangent factorized
/// (a mechanism is an error) and the bordered system set up.
pub struct TraceStart<'m> {
    pub ws: Workspace<'m>,
    pub trace: Trace,
    pub state: Vec<f64>,
    pub trial: Vec<f64>,
    pub inertia0: Inertia,
    pub bordered: Bordered,
    /// ‖F‖ of the reference load
    pub fref_norm: f64,
}

/// Check the options (`valid`) and the load, record the undeformed state and factorize it.
pub fn start<'m>(
    model: &'m Model,
    fref: &[f64],
    valid: Result<(), Error>,
) -> Result<TraceStart<'m>, Box<TraceFailure>> {
    let mut ws = Workspace::new(model);
    let mut trace = Trace::default();
    let fref_norm = match valid.and_then(|_| check_load(&ws, fref)) {
        Ok(n) => n,
        Err(error) => return Err(Box::new(TraceFailure { error, trace })),
    };
    let state = vec![0.0; model.n_dofs()];
    let trial = state.clone();
    trace.path.push(0.0, &state, 0, 0.0, 0.0);
    trace.path_length.push(0.0);
    let inertia0 = match factorize_initial(&mut ws, &state) {
        Ok(i) => i,
        Err(e) => return Err(fail(e, trace, &mut ws, 0.0, fref)),
    };
    trace.path.negative_pivots[0] = Some(inertia0.negative);
    let bordered = Bordered::new(&ws, fref);
    Ok(TraceStart {
        ws,
        trace,
        state,
        trial,
        inertia0,
        bordered,
        fref_norm,
    })
}

/// Factorize the undeformed structure; a singular tangent is a mechanism error.
pub fn factorize_initial(ws: &mut Workspace, state: &[f64]) -> Result<Inertia, Error> {
    ws.assembled = false;
    ws.assemble(state);
    match ws.factorize() {
        Ok(i) => Ok(i),
        Err(FactorError::Singular { free_dof, ratio }) => Err(ws.mechanism_error(
            free_dof,
            &format!(
                "the tangent stiffness of the undeformed structure is singular (pivot ratio {ratio:.1e}); add supports or connect the free part"
            ),
        )),
        Err(FactorError::NotFinite) => Err(Error::InvalidInput(
            "the undeformed tangent is not finite".into(),
        )),
    }
}
