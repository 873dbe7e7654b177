//! Path-following controls over one shared Newton machinery.
//!
//! [`Workspace`] owns every buffer a solve needs (sized once per solve; nothing is allocated
//! inside the Newton loop); [`newton_fixed_load`] is the equilibrium iteration at a fixed load
//! factor (Algorithm 3's inner loop, with a relative residual test and a displacement-increment
//! check); the step controllers (`load`, ...) decide the load factors and cut/grow the steps.

pub mod arclength;
pub mod branch;
pub mod continuation;
pub mod critical;
pub mod displacement;
pub mod interrupt;
pub mod load;
pub mod prescribed;

use crate::assembly::{assemble_with_floor, assemble_with_floor_extended};
use crate::error::{dof_name, Error};
use crate::linalg::{FactorError, Factorization, Inertia};
use crate::model::{Model, NOT_FREE};

/// A residual below `ROUNDOFF_FACTOR · ε · (f_roundoff + |λ|·‖F‖)` is at its float64
/// floor (see [`crate::assembly::assemble_with_floor`] for `f_roundoff`, the round-off scale
/// of the internal force): the state is accepted there even above `tol`, and the residual
/// reached is reported with it (never above the cap [`Workspace::floor_cap`]).
pub const ROUNDOFF_FACTOR: f64 = 4.0;

/// The smallest cap on a relative residual accepted at its float64 floor; the cap grows
/// with the tangent's conditioning ([`Workspace::floor_cap`]), never with the floor estimate
/// alone. Below it a floor residual is accepted without a condition estimate (most floors:
/// a 10⁴-element cantilever at ~1.7e-2, EA·L²/EI = 1e14 at ~5e-2).
pub const MIN_FLOOR_CAP: f64 = 0.1;

/// A tangent whose 1-norm condition estimate κ₁ (at the first factorization of a solve)
/// exceeds this over ε is assembled and factorized in double-double from then on
/// ([`assemble_with_floor_extended`]): the float64 tangent's solutions are off by about
/// 1.5e-5·ε·κ₁ relative on long cantilevers (4e-4 at 10⁴ elements, 4e-2 at 3·10⁴, O(1)
/// from 10⁵: Newton's corrections become noise), the double-double ones by < 1e-13.
pub const EXTENDED_CONDITION: f64 = 10.0;

/// Is the residual `r` (relative `rel`) at its float64 floor `floor` and within `cap`?
#[inline]
pub fn at_roundoff_floor(r: f64, rel: f64, floor: f64, cap: f64) -> bool {
    r <= floor && rel <= cap
}

/// Tolerances of the equilibrium iterations.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NewtonOptions {
    /// relative residual: `‖R_free‖ ≤ tol · scale`, scale = max(‖λF‖, ‖reactions‖), or
    /// `‖R_free‖` at its round-off floor ([`ROUNDOFF_FACTOR`]); never a residual above both
    pub tol: f64,
    /// the correction the next iteration would make (translations / model size, rotations in
    /// rad), max-norm, must be below this
    pub tol_disp: f64,
    /// iterations per step before the step counts as failed
    pub max_iter: usize,
}

impl Default for NewtonOptions {
    fn default() -> Self {
        Self {
            tol: 1e-8,
            tol_disp: 1e-8,
            max_iter: 30,
        }
    }
}

impl NewtonOptions {
    pub fn validate(&self) -> Result<(), Error> {
        let bad = |m: String| Err(Error::InvalidOption(m));
        if !(self.tol > 0.0 && self.tol < 1.0) {
            return bad(format!("tol must be in (0, 1), got {}", self.tol));
        }
        if !(self.tol_disp > 0.0 && self.tol_disp.is_finite()) {
            return bad(format!(
                "tol_disp must be finite and > 0, got {}",
                self.tol_disp
            ));
        }
        if self.max_iter == 0 {
            return bad("max_iter must be at least 1".into());
        }
        Ok(())
    }
}

/// The converged equilibrium path of a solve.
#[derive(Clone, Debug, Default)]
pub struct Path {
    /// load factor of each converged state (the first is the initial state)
    pub load_factors: Vec<f64>,
    /// global state (3n: u, w, θ per node) of each converged state
    pub states: Vec<Vec<f64>>,
    /// Newton iterations that converged each state (0 for the initial one)
    pub iterations: Vec<usize>,
    /// relative residual at convergence of each state
    pub residuals: Vec<f64>,
    /// the relative bound each state's residual was accepted under: `tol`, or (accepted at
    /// its float64 floor, [`ROUNDOFF_FACTOR`]) the floor relative to the load scale, capped
    /// by [`Workspace::floor_cap`]; `residuals[i] <= residual_bounds[i]` always
    pub residual_bounds: Vec<f64>,
    /// the tangent was factorized in double-double ([`EXTENDED_CONDITION`])
    pub extended_precision: bool,
    /// negative eigenvalues of the constrained tangent at each state (None: not factorized)
    pub negative_pivots: Vec<Option<usize>>,
    /// support reactions (3n, zero at free dofs) at the last state: force the support exerts
    pub reactions: Vec<f64>,
    pub n_iterations: usize,
    pub n_factorizations: usize,
    /// step attempts that failed and were cut
    pub n_cuts: usize,
}

impl Path {
    /// Record a converged state; `bound` is [`Workspace::residual_bound`] of its residual.
    fn push(&mut self, lambda: f64, state: &[f64], iterations: usize, residual: f64, bound: f64) {
        self.load_factors.push(lambda);
        self.states.push(state.to_vec());
        self.iterations.push(iterations);
        self.residuals.push(residual);
        self.residual_bounds.push(bound.max(residual));
        self.negative_pivots.push(None);
    }
}

/// A failed solve: the error and everything that did converge.
#[derive(Debug)]
pub struct Failure {
    pub error: Error,
    pub path: Path,
}

pub type SolveResult = std::result::Result<Path, Box<Failure>>;

/// Why one step's equilibrium iterations failed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StepFailure {
    MaxIterations {
        residual: f64,
    },
    Diverged {
        residual: f64,
    },
    NotFinite,
    Singular {
        free_dof: usize,
    },
    /// converged, but far from the tangent predictor: the step jumped (e.g. across a limit
    /// point to a remote branch)
    Jumped {
        ratio: f64,
    },
    /// the tangent predictor of the step (its first Newton correction) exceeds the cap:
    /// Newton from that far would likely converge to a remote equilibrium
    TooLarge {
        predictor: f64,
    },
    /// converged, but the number of negative tangent eigenvalues differs from the step
    /// start's: the step crossed a critical point (or reached another branch)
    InertiaChanged {
        before: usize,
        after: usize,
    },
    /// the total Newton iteration budget of the solve is spent
    Budget {
        iterations: usize,
    },
    /// the interrupt hook asked to stop ([`interrupt::with_interrupt`])
    Interrupted,
}

impl StepFailure {
    /// A failure that ends the solve at once (no step cut can help).
    pub fn hard_stop(&self) -> Option<Error> {
        match self {
            Self::Interrupted => Some(Error::Interrupted),
            Self::Budget { iterations } => Some(Error::Budget(format!(
                "the solve used its budget of {iterations} Newton iterations (Workspace::max_total_iterations)"
            ))),
            _ => None,
        }
    }
}

impl std::fmt::Display for StepFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::MaxIterations { residual } => {
                write!(f, "iteration limit reached at relative residual {residual:.3e}")
            }
            Self::Diverged { residual } => {
                write!(f, "iterations diverged (relative residual {residual:.3e})")
            }
            Self::NotFinite => write!(f, "a non-finite value appeared"),
            Self::Singular { .. } => write!(f, "the tangent stiffness became singular"),
            Self::Jumped { ratio } => write!(
                f,
                "the step converged {ratio:.1}x farther than the tangent predicted (a jump to a remote branch)"
            ),
            Self::TooLarge { predictor } => write!(
                f,
                "the step's tangent predictor ({predictor:.2}, translations / model size or rad) exceeds max_predictor"
            ),
            Self::InertiaChanged { before, after } => write!(
                f,
                "the step converged to a state with {after} negative tangent eigenvalue(s), the last accepted one had {before} (a critical point was crossed)"
            ),
            Self::Budget { iterations } => {
                write!(f, "the budget of {iterations} Newton iterations is spent")
            }
            Self::Interrupted => write!(f, "interrupted"),
        }
    }
}

/// What one converged step cost.
#[derive(Clone, Copy, Debug)]
pub struct StepStats {
    pub iterations: usize,
    /// iterations until the residual first reached `tol` or its float64 floor (the rest
    /// only wait for Newton to stop improving it): what step adaptation counts
    pub iterations_to_floor: usize,
    pub residual: f64,
    /// inertia of the tangent at the starting state (its first factorization), if factorized
    pub start_inertia: Option<Inertia>,
    /// weighted max-norm of the first correction (the tangent predictor), 0 if none
    pub first_correction: f64,
    /// the negative-pivot count of an iterate's tangent that differed from the start's, if
    /// any: Newton passed through a region of other stability on its way (a snap within
    /// the step)
    pub iterate_negative: Option<usize>,
}

/// All buffers of a solve. `fint`/`values` hold the internal force and tangent of `assembled`.
pub struct Workspace<'m> {
    pub model: &'m Model,
    pub factor: Factorization<'m>,
    /// upper-triangle tangent values (pattern of the model)
    pub values: Vec<f64>,
    /// low parts of the double-double tangent `values + values_lo` (empty unless the
    /// solve may use it, see [`EXTENDED_CONDITION`]); valid for assembly `lo_assembly`
    pub values_lo: Vec<f64>,
    lo_assembly: u64,
    /// factorize in double-double? (None: not decided yet; decided at the first
    /// factorization of an assembled state)
    pub extended: Option<bool>,
    /// global internal force (3n)
    pub fint: Vec<f64>,
    /// free-dof residual and correction
    pub residual: Vec<f64>,
    pub delta: Vec<f64>,
    /// global dof of each free dof
    pub free_dofs: Vec<usize>,
    /// per free dof: 1/model size for translations, 1 for rotations
    pub disp_weight: Vec<f64>,
    /// is `fint`/`values` the assembly of the current trial state?
    pub assembled: bool,
    /// round-off scale of `fint` at the assembled state [N] (see [`assemble_with_floor`])
    pub fint_roundoff: f64,
    pub n_factorizations: usize,
    /// inertia of the last successful factorization
    pub last_inertia: Option<Inertia>,
    /// counts assemblies; `factored_assembly` is its value when the factorization was made
    /// (equal and `assembled`: the factorization is that of the assembled state)
    assembly_count: u64,
    factored_assembly: u64,
    /// Newton iterations of every kind so far, and their limit: past it a step fails with
    /// [`StepFailure::Budget`]
    pub total_iterations: usize,
    pub max_total_iterations: usize,
    /// relative residuals of the last Newton attempt (for failure messages)
    pub history: Vec<f64>,
    /// [`Workspace::floor_cap`] of the factorization made at assembly `.0`
    floor_cap_cache: Option<(u64, f64)>,
    /// scratch of the condition estimate (sized on first use: most solves never need it)
    cond_scratch: [Vec<f64>; 2],
    /// the largest relative residual accepted at its float64 floor above [`MIN_FLOOR_CAP`]
    /// in this solve, and the cap it was accepted under (0, 0: none)
    pub floor_accepted: (f64, f64),
    /// the bound of the last residual accepted at its float64 floor (relative):
    /// min(floor / scale, cap)
    pub floor_bound: f64,
    /// the float64 floor relative to the load scale at the last [`Workspace::residual`]
    pub last_floor_rel: f64,
    /// scratch of [`Workspace::relax_rotations`] (sized on first use)
    relax: Option<RotationBlock>,
}

/// The rotation-rotation block of the tangent (see [`Workspace::relax_rotations`]): the free
/// rotation dofs and, per stored entry with both indices rotations, (row, column, position).
struct RotationBlock {
    free: Vec<usize>,
    entries: Vec<(u32, u32, usize)>,
    /// CG vectors: rhs/residual, direction, product, solution, inverse diagonal
    work: [Vec<f64>; 5],
}

/// Default of [`Workspace::max_total_iterations`].
pub const DEFAULT_MAX_TOTAL_ITERATIONS: usize = 1_000_000;

impl<'m> Workspace<'m> {
    pub fn new(model: &'m Model) -> Self {
        let nf = model.n_free();
        let mut free_dofs = vec![0; nf];
        for (dof, &fi) in model.free_index().iter().enumerate() {
            if fi != NOT_FREE {
                free_dofs[fi] = dof;
            }
        }
        let size = model.size().max(f64::MIN_POSITIVE);
        let disp_weight = free_dofs
            .iter()
            .map(|&d| if d % 3 == 2 { 1.0 } else { 1.0 / size })
            .collect();
        Self {
            model,
            factor: Factorization::new(model.symbolic()),
            values: vec![0.0; model.pattern().nnz()],
            values_lo: Vec::new(),
            lo_assembly: u64::MAX,
            // decided at the first factorization, by conditioning alone (a small model at
            // EA·L²/EI = 1e16 needs it as much as a 10⁵-element cantilever)
            extended: None,
            fint: vec![0.0; model.n_dofs()],
            residual: vec![0.0; nf],
            delta: vec![0.0; nf],
            free_dofs,
            disp_weight,
            assembled: false,
            fint_roundoff: 0.0,
            n_factorizations: 0,
            last_inertia: None,
            assembly_count: 0,
            factored_assembly: u64::MAX,
            total_iterations: 0,
            max_total_iterations: DEFAULT_MAX_TOTAL_ITERATIONS,
            history: Vec::new(),
            floor_cap_cache: None,
            cond_scratch: [Vec::new(), Vec::new()],
            floor_accepted: (0.0, 0.0),
            floor_bound: 0.0,
            last_floor_rel: 0.0,
            relax: None,
        }
    }

    /// Move the rotations of `state` to the minimizer of the energy at its translations and
    /// the load `lambda·fref`; invalidates the assembly.
    ///
    /// Why: a correction that turns the chords of a long chain by a changes each chord angle
    /// by a − a³/3 + …, not a, while the nodal rotations change by a: the elements then carry
    /// a spurious double-curvature shear of ~12 EI (a³/3)/h², which grows as n² on fine meshes
    /// and whose geometric stiffness ((M1 + M2)/L², eq. 20) dwarfs the axial stiffness EA/h:
    /// the iterate's tangent is indefinite although the path is stable (a 10⁵-element
    /// cantilever: 7,214 negative pivots after the first correction), and the step is cut.
    /// With the translations fixed, each element's energy is exactly quadratic in the nodal
    /// rotations (θl = θ − α, α the chord rotation; the geometric terms have no rotation
    /// entries), so one linear solve with the rotation block of the tangent (the element
    /// bending matrices only, positive definite, conditioned like one element) removes that
    /// shear. Conjugate gradients with a Jacobi preconditioner, in float64.
    /// The rotation block and moments are well conditioned: assembled in float64 here even
    /// in a double-double solve.
    pub fn relax_rotations(&mut self, state: &mut [f64], lambda: f64, fref: &[f64]) {
        self.assembled = false;
        assemble_with_floor(self.model, state, &mut self.fint, &mut self.values);
        let block = self.relax.get_or_insert_with(|| {
            let pattern = self.model.pattern();
            let mut sub = vec![u32::MAX; self.free_dofs.len()];
            let mut free = Vec::new();
            for (i, &g) in self.free_dofs.iter().enumerate() {
                if g % 3 == 2 {
                    sub[i] = free.len() as u32;
                    free.push(i);
                }
            }
            let mut entries = Vec::new();
            for j in 0..self.free_dofs.len() {
                for p in pattern.col_ptr[j]..pattern.col_ptr[j + 1] {
                    let i = pattern.row_idx[p];
                    if sub[i] != u32::MAX && sub[j] != u32::MAX {
                        entries.push((sub[i], sub[j], p));
                    }
                }
            }
            let m = free.len();
            RotationBlock {
                free,
                entries,
                work: std::array::from_fn(|_| vec![0.0; m]),
            }
        });
        let values = &self.values;
        let [r, d, q, x, inv_diag] = &mut block.work;
        let matvec = |v: &[f64], out: &mut [f64]| {
            out.fill(0.0);
            for &(i, j, p) in &block.entries {
                let (i, j, a) = (i as usize, j as usize, values[p]);
                out[i] += a * v[j];
                if i != j {
                    out[j] += a * v[i];
                }
            }
        };
        for (k, &i) in block.free.iter().enumerate() {
            let g = self.free_dofs[i];
            r[k] = lambda * fref[g] - self.fint[g];
        }
        inv_diag.fill(0.0);
        for &(i, j, p) in &block.entries {
            if i == j && values[p] > 0.0 {
                inv_diag[i as usize] = 1.0 / values[p];
            }
        }
        x.fill(0.0);
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(a, b)| a * b).sum::<f64>();
        for (dk, (rk, wk)) in d.iter_mut().zip(r.iter().zip(inv_diag.iter())) {
            *dk = rk * wk;
        }
        let mut rz = dot(r, d);
        let r0 = dot(r, r).sqrt();
        for _ in 0..200 {
            if !(rz > 0.0) || dot(r, r).sqrt() <= 1e-13 * r0 {
                break;
            }
            matvec(d, q);
            let alpha = rz / dot(d, q);
            if !alpha.is_finite() {
                break;
            }
            for k in 0..x.len() {
                x[k] += alpha * d[k];
                r[k] -= alpha * q[k];
            }
            let rz_new: f64 = r.iter().zip(inv_diag.iter()).map(|(r, w)| r * r * w).sum();
            let beta = rz_new / rz;
            rz = rz_new;
            for k in 0..d.len() {
                d[k] = r[k] * inv_diag[k] + beta * d[k];
            }
        }
        if x.iter().all(|v| v.is_finite()) {
            for (k, &i) in block.free.iter().enumerate() {
                state[self.free_dofs[i]] += x[k];
            }
        }
        self.assembled = false;
    }

    /// Assemble internal force and tangent at `state` unless already done.
    pub fn assemble(&mut self, state: &[f64]) {
        if !self.assembled {
            self.assembly_count += 1;
            if self.extended == Some(false) {
                self.fint_roundoff =
                    assemble_with_floor(self.model, state, &mut self.fint, &mut self.values);
            } else {
                self.values_lo.resize(self.values.len(), 0.0);
                self.fint_roundoff = assemble_with_floor_extended(
                    self.model,
                    state,
                    &mut self.fint,
                    &mut self.values,
                    &mut self.values_lo,
                );
                self.lo_assembly = self.assembly_count;
            }
            self.assembled = true;
        }
    }

    /// Are `values + values_lo` the double-double tangent of the assembled state?
    fn lo_valid(&self) -> bool {
        self.assembled && self.lo_assembly == self.assembly_count
    }

    /// The float64 floor of `‖R_free‖` [N] at the assembled state and load factor `lambda`:
    /// `ROUNDOFF_FACTOR · ε · (f_roundoff + |λ|·‖F‖)`. It vanishes with the state and the
    /// load together, so a tiny load is not accepted far from its equilibrium.
    pub fn residual_floor(&self, lambda: f64, fref_norm: f64) -> f64 {
        ROUNDOFF_FACTOR * f64::EPSILON * (self.fint_roundoff + lambda.abs() * fref_norm)
    }

    /// The cap on a relative residual accepted at its float64 floor:
    /// `max(MIN_FLOOR_CAP, ROUNDOFF_FACTOR · ε · κ₁(K))`, with κ₁ = ‖K‖₁ ‖K⁻¹‖₁ the 1-norm
    /// condition number of the last factorized tangent (free dofs). ‖K⁻¹‖₁ comes from
    /// Hager's estimator (Higham, *Accuracy and Stability of Numerical Algorithms*, 2nd ed.,
    /// Alg. 15.3: at most 5 pairs of solves with the factorization; cached per factorization).
    ///
    /// Why this bound: the float64 state nearest the solution is off by δu ~ ε‖u‖, so its
    /// residual is ‖K δu‖₂ ≲ ε ‖K‖₂ ‖u‖₂ ≤ ε κ₂ ‖f‖₂ ≤ ε κ₁ ‖f‖₂ (K symmetric,
    /// ‖u‖ ≤ ‖K⁻¹‖ ‖f‖). A floor residual above that is not round-off of a well-posed state
    /// (e.g. rotations of 1e12 rad, where sin θ is noise); below it, it is: very fine meshes
    /// (κ ~ n⁴, a 10⁵-element cantilever has floors ~10 relative) and very stiff members
    /// (κ ~ EA·L²/EI · n², EA·L²/EI = 1e16 has floors ~0.3) are accepted there, and the
    /// residual reached is reported. Returns `MIN_FLOOR_CAP` without a valid factorization.
    pub fn floor_cap(&mut self) -> f64 {
        if let Some((at, cap)) = self.floor_cap_cache {
            if at == self.factored_assembly && self.last_inertia.is_some() {
                return cap;
            }
        }
        let cap = match self.condition_estimate() {
            Some(kappa) if kappa.is_finite() => {
                MIN_FLOOR_CAP.max(ROUNDOFF_FACTOR * f64::EPSILON * kappa)
            }
            _ => MIN_FLOOR_CAP,
        };
        self.floor_cap_cache = Some((self.factored_assembly, cap));
        cap
    }

    /// κ₁(K) = ‖K‖₁ ‖K⁻¹‖₁ of the assembled tangent on the free dofs, ‖K⁻¹‖₁ by Hager's
    /// estimator with the last factorization (a lower bound; see [`Workspace::floor_cap`]).
    /// None without a valid factorization.
    pub fn condition_estimate(&mut self) -> Option<f64> {
        self.last_inertia?;
        let n = self.residual.len();
        let pattern = self.model.pattern();
        // ‖K‖₁: largest column sum of |K| (upper triangle stored, K symmetric).
        let [colsum, x] = &mut self.cond_scratch;
        colsum.clear();
        colsum.resize(n, 0.0);
        for j in 0..n {
            for p in pattern.col_ptr[j]..pattern.col_ptr[j + 1] {
                let (i, v) = (pattern.row_idx[p], self.values[p].abs());
                colsum[j] += v;
                if i != j {
                    colsum[i] += v;
                }
            }
        }
        let k_norm = colsum.iter().fold(0.0f64, |a, &b| a.max(b));
        // Hager: maximize ‖K⁻¹x‖₁ over ‖x‖₁ = 1; its gradient z = K⁻¹ sign(K⁻¹x) leads to a
        // vertex e_j, a local maximum once no coordinate of z exceeds zᵀx.
        let w = colsum;
        x.clear();
        x.resize(n, 1.0 / n.max(1) as f64);
        let mut inv_norm = 0.0f64;
        for _ in 0..5 {
            w.copy_from_slice(x);
            self.factor.solve_in_place(w); // y = K⁻¹ x
            let y_norm: f64 = w.iter().map(|v| v.abs()).sum();
            if !y_norm.is_finite() {
                break;
            }
            inv_norm = inv_norm.max(y_norm);
            for v in w.iter_mut() {
                *v = if *v >= 0.0 { 1.0 } else { -1.0 };
            }
            self.factor.solve_in_place(w); // z = K⁻ᵀ sign(y), K symmetric
            let z_dot_x: f64 = w.iter().zip(x.iter()).map(|(z, x)| z * x).sum();
            let (j, z_max) = w.iter().enumerate().fold((0, 0.0f64), |(bj, bz), (i, &z)| {
                if z.abs() > bz {
                    (i, z.abs())
                } else {
                    (bj, bz)
                }
            });
            if !(z_max > z_dot_x) {
                break;
            }
            x.fill(0.0);
            x[j] = 1.0;
        }
        Some(k_norm * inv_norm)
    }

    /// Is the residual `r` (relative `rel`) at its float64 floor at `lambda`, within the cap
    /// ([`MIN_FLOOR_CAP`], else [`Workspace::floor_cap`], estimated only then)?
    pub fn accept_at_floor(&mut self, r: f64, rel: f64, lambda: f64, fref_norm: f64) -> bool {
        let floor = self.residual_floor(lambda, fref_norm);
        if r > floor {
            return false;
        }
        let floor_rel = if rel > 0.0 { floor * rel / r } else { 0.0 };
        if rel <= MIN_FLOOR_CAP {
            self.floor_bound = floor_rel.min(MIN_FLOOR_CAP);
            return true;
        }
        let cap = self.floor_cap();
        let ok = at_roundoff_floor(r, rel, floor, cap);
        if ok {
            self.floor_bound = floor_rel.min(cap);
            if rel > self.floor_accepted.0 {
                self.floor_accepted = (rel, cap);
            }
        }
        ok
    }

    /// The relative bound a residual `rel` just accepted was accepted under: `tol` if it is
    /// within it, else the round-off bound of its acceptance at the floor
    /// ([`Workspace::accept_at_floor`]).
    pub fn residual_bound(&self, tol: f64, rel: f64) -> f64 {
        if rel <= tol {
            tol
        } else {
            self.floor_bound.max(rel)
        }
    }

    /// Free-dof residual `R = F_int − λ F` into `self.residual`; returns (‖R‖, scale).
    pub fn residual(&mut self, lambda: f64, fref: &[f64], fref_norm: f64) -> (f64, f64) {
        let mut r2 = 0.0;
        for (r, &d) in self.residual.iter_mut().zip(&self.free_dofs) {
            *r = self.fint[d] - lambda * fref[d];
            r2 += *r * *r;
        }
        let mut react2 = 0.0;
        for (d, &fixed) in self.model.fixed().iter().enumerate() {
            if fixed {
                let v = self.fint[d] - lambda * fref[d];
                react2 += v * v;
            }
        }
        // The load at this λ, not the total: a cut step is judged like a fresh solve of
        // the same load (the same tolerance and the same divergence test).
        let scale = (lambda.abs() * fref_norm).max(react2.sqrt());
        let scale = if scale > 0.0 { scale } else { 1.0 };
        self.last_floor_rel = self.residual_floor(lambda, fref_norm) / scale;
        (r2.sqrt(), scale)
    }

    /// Factorize the assembled tangent.
    ///
    /// In double-double when the solve decided so ([`EXTENDED_CONDITION`]); the decision is
    /// made here, at the first factorization of a state assembled by [`Workspace::assemble`].
    /// Values changed outside it (`assembled` false) are factorized in float64.
    pub fn factorize(&mut self) -> Result<Inertia, FactorError> {
        self.n_factorizations += 1;
        let mut res = if self.extended == Some(true) && self.lo_valid() {
            self.factor
                .factorize_extended(&self.values, &self.values_lo)
        } else {
            self.factor.factorize(&self.values)
        };
        if self.extended.is_none() && self.lo_valid() {
            if res.is_ok() {
                self.last_inertia = res.ok();
                let kappa = self.condition_estimate().unwrap_or(f64::INFINITY);
                self.extended = Some(!(f64::EPSILON * kappa <= EXTENDED_CONDITION));
            } else {
                // a singular or non-finite float64 tangent: judge it in double-double
                self.extended = Some(true);
            }
            if self.extended == Some(true) {
                res = self
                    .factor
                    .factorize_extended(&self.values, &self.values_lo);
            } else {
                self.values_lo = Vec::new();
            }
        }
        self.last_inertia = res.ok();
        self.factored_assembly = if res.is_ok() {
            self.assembly_count
        } else {
            u64::MAX
        };
        res
    }

    /// Factorize the assembled tangent unless the current factorization is already its own.
    pub fn factorize_if_needed(&mut self) -> Result<Inertia, FactorError> {
        match self.last_inertia {
            Some(i) if self.assembled && self.factored_assembly == self.assembly_count => Ok(i),
            _ => self.factorize(),
        }
    }

    /// One more Newton iteration: fails when the budget is spent or the interrupt hook fired.
    pub fn count_iteration(&mut self) -> Result<(), StepFailure> {
        self.total_iterations += 1;
        if self.total_iterations > self.max_total_iterations {
            return Err(StepFailure::Budget {
                iterations: self.max_total_iterations,
            });
        }
        if interrupt::interrupted() {
            return Err(StepFailure::Interrupted);
        }
        Ok(())
    }

    /// `delta = K⁻¹ (−residual)` with the last factorization; returns the weighted max-norm.
    pub fn correction(&mut self) -> Option<f64> {
        for (d, r) in self.delta.iter_mut().zip(&self.residual) {
            *d = -r;
        }
        self.factor.solve_in_place(&mut self.delta);
        let mut norm = 0.0f64;
        for (d, w) in self.delta.iter().zip(&self.disp_weight) {
            if !d.is_finite() {
                return None;
            }
            norm = norm.max(d.abs() * w);
        }
        Some(norm)
    }

    /// `state[free] += delta`; invalidates the assembly.
    pub fn apply_correction(&mut self, state: &mut [f64]) {
        for (d, &g) in self.delta.iter().zip(&self.free_dofs) {
            state[g] += d;
        }
        self.assembled = false;
    }

    /// Reactions at the fixed dofs (force the supports exert) for the assembled state.
    pub fn reactions(&self, lambda: f64, fref: &[f64]) -> Vec<f64> {
        self.model
            .fixed()
            .iter()
            .enumerate()
            .map(|(d, &fixed)| {
                if fixed {
                    self.fint[d] - lambda * fref[d]
                } else {
                    0.0
                }
            })
            .collect()
    }

    /// Turn a singular factorization at the initial state into a mechanism error.
    pub fn mechanism_error(&self, free_dof: usize, detail: &str) -> Error {
        let dof = self.free_dofs[free_dof];
        Error::Mechanism {
            node: dof / 3,
            dof: dof_name(dof % 3),
            detail: detail.to_string(),
        }
    }
}

/// Equilibrium iterations at the fixed load factor `lambda`, starting from `state` (updated in
/// place). Converged when the next correction (taken with the last factorization, so it
/// costs one triangular solve) is below `tol_disp` and the residual is below `tol` relative
/// to the load scale, or at its round-off floor ([`Workspace::residual_floor`]). A residual
/// above both is never accepted, whatever the size of the correction.
pub fn newton_fixed_load(
    ws: &mut Workspace,
    state: &mut [f64],
    lambda: f64,
    fref: &[f64],
    fref_norm: f64,
    opts: &NewtonOptions,
) -> Result<StepStats, StepFailure> {
    let mut first_residual = f64::NAN;
    let mut start_inertia = None;
    let mut first_correction = 0.0;
    let mut iterate_negative = None;
    let mut to_floor = None;
    ws.history.clear();
    for it in 0..=opts.max_iter {
        ws.assemble(state);
        let (r, scale) = ws.residual(lambda, fref, fref_norm);
        let rel = r / scale;
        ws.history.push(rel);
        if !rel.is_finite() {
            return Err(StepFailure::NotFinite);
        }
        // At the floor and no longer improving (stagnated): Newton still converging is
        // let go on, since the floor estimate is an upper bound.
        let stagnated = it >= 2 && rel >= 0.5 * ws.history[it - 1];
        let at_floor = stagnated && ws.accept_at_floor(r, rel, lambda, fref_norm);
        if to_floor.is_none()
            && it > 0
            && (rel <= opts.tol || r <= ws.residual_floor(lambda, fref_norm))
        {
            to_floor = Some(it);
        }
        let converged = |it: usize| StepStats {
            iterations: it,
            iterations_to_floor: to_floor.unwrap_or(it),
            residual: rel,
            start_inertia,
            first_correction,
            iterate_negative,
        };
        if it == 0 && (rel <= opts.tol || r == 0.0) {
            return Ok(converged(0));
        }
        if it > 0 {
            // The correction the next iteration would make, with the last factorization.
            match ws.correction() {
                Some(next) if next <= opts.tol_disp && (rel <= opts.tol || at_floor) => {
                    return Ok(converged(it))
                }
                Some(_) => {}
                None => return Err(StepFailure::NotFinite),
            }
        }
        if it == opts.max_iter {
            return Err(StepFailure::MaxIterations { residual: rel });
        }
        // Divergence is judged against the residual after the first correction, as in the
        // bordered corrector: with stiff members (high stiffness contrast) the tangent
        // predictor's residual is legitimately far above the load (axial strains of the
        // rotated stiff members), and Newton converges from there.
        if it == 1 {
            first_residual = rel;
        } else if it > 1
            && (rel > 1e6 * first_residual.max(opts.tol) || rel > 1e12 * first_residual.max(1.0))
        {
            return Err(StepFailure::Diverged { residual: rel });
        }
        ws.count_iteration()?;
        // The start state's factorization is reused when the caller left it in place.
        let factored = if it == 0 {
            ws.factorize_if_needed()
        } else {
            ws.factorize()
        };
        match factored {
            Ok(inertia) => {
                if it == 0 {
                    start_inertia = Some(inertia);
                } else if start_inertia.is_some_and(|s| s.negative != inertia.negative) {
                    iterate_negative = Some(inertia.negative);
                }
            }
            Err(FactorError::Singular { free_dof, .. }) => {
                return Err(StepFailure::Singular { free_dof })
            }
            Err(FactorError::NotFinite) => return Err(StepFailure::NotFinite),
        }
        match ws.correction() {
            Some(c) if it == 0 => first_correction = c,
            Some(_) => {}
            None => return Err(StepFailure::NotFinite),
        }
        ws.apply_correction(state);
        if ws.extended == Some(true) {
            ws.relax_rotations(state, lambda, fref);
        }
    }
    // The loop returns at it == max_iter at the latest.
    Err(StepFailure::MaxIterations { residual: f64::NAN })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ModelSpec;

    /// Cantilever along +x, L = 1, EI = 1, axial stiffness `ea`, clamped at node 0.
    fn cantilever(n: usize, ea: f64) -> Model {
        let nodes = (0..=n).map(|i| [i as f64 / n as f64, 0.0]).collect();
        let elements = (0..n).map(|i| [i, i + 1]).collect();
        let mut fixed = vec![[false; 3]; n + 1];
        fixed[0] = [true; 3];
        Model::new(ModelSpec {
            nodes,
            elements,
            e: vec![1.0; n],
            area: vec![ea; n],
            inertia: vec![1.0; n],
            fixed,
            releases: vec![],
        })
        .unwrap()
    }

    /// ‖K⁻¹‖₁ by dense Gauss–Jordan elimination with partial pivoting (the reference).
    fn dense_inverse_norm1(k: &[Vec<f64>]) -> f64 {
        let n = k.len();
        let mut a: Vec<Vec<f64>> = k
            .iter()
            .enumerate()
            .map(|(i, row)| {
                let mut r = row.clone();
                r.extend((0..n).map(|j| if i == j { 1.0 } else { 0.0 }));
                r
            })
            .collect();
        for c in 0..n {
            let p = (c..n)
                .max_by(|&x, &y| a[x][c].abs().total_cmp(&a[y][c].abs()))
                .unwrap();
            a.swap(c, p);
            let piv = a[c][c];
            for v in a[c].iter_mut() {
                *v /= piv;
            }
            for r in 0..n {
                if r != c {
                    let f = a[r][c];
                    let row_c = a[c].clone();
                    for (v, w) in a[r].iter_mut().zip(&row_c) {
                        *v -= f * w;
                    }
                }
            }
        }
        (0..n)
            .map(|j| (0..n).map(|i| a[i][n + j].abs()).sum::<f64>())
            .fold(0.0, f64::max)
    }

    #[test]
    fn the_floor_cap_is_eps_times_the_condition_number_of_the_tangent() {
        // Hager's estimate of ‖K⁻¹‖₁ against the dense inverse, on cantilevers whose
        // condition spans 1e4 .. 1e17 (κ ~ EA·L²/EI · n² and ~ n⁴).
        for (n, ea) in [(8usize, 1e4), (8, 1e15), (64, 1e4)] {
            let model = cantilever(n, ea);
            let mut ws = Workspace::new(&model);
            let state = vec![0.0; model.n_dofs()];
            ws.assemble(&state);
            ws.factorize().unwrap();
            let estimate = ws.condition_estimate().unwrap();
            let cap = ws.floor_cap();
            // the dense K on the free dofs, from the stored upper triangle
            let nf = model.n_free();
            let mut k = vec![vec![0.0; nf]; nf];
            let pattern = model.pattern();
            for j in 0..nf {
                for p in pattern.col_ptr[j]..pattern.col_ptr[j + 1] {
                    let i = pattern.row_idx[p];
                    k[i][j] = ws.values[p];
                    k[j][i] = ws.values[p];
                }
            }
            let k_norm = (0..nf)
                .map(|j| (0..nf).map(|i| k[i][j].abs()).sum::<f64>())
                .fold(0.0, f64::max);
            let kappa = k_norm * dense_inverse_norm1(&k);
            println!("n = {n}, EA = {ea:e}: κ₁ = {kappa:.3e}, Hager {estimate:.3e}, cap {cap:.3e}");
            // Hager's estimate is a lower bound, here within a factor 2 of the exact value
            assert!(estimate <= kappa * (1.0 + 1e-6), "{estimate} > {kappa}");
            assert!(estimate >= 0.5 * kappa, "{estimate} < {kappa} / 2");
            let expected = MIN_FLOOR_CAP.max(ROUNDOFF_FACTOR * f64::EPSILON * estimate);
            assert_eq!(cap, expected);
        }
    }
}
