//! Force sensing through contact: from observed displacements (u, w) of some marker nodes,
//! estimate where a rigid body of known shape stands along its travel (and, as an option, the
//! radius of a circular body), and so the contact force it exerts. The forward model is the
//! contact solve of [`super::solve`] (frictionless, exact contact conditions).
//!
//! **Unknowns** p: the travel t [m] of the body along its motion (pose(t) = pose₀ + t·motion)
//! and optionally the radius R [m] of a [`Shape::Circle`].
//!
//! **Forward model**: the contact solve's converged state (`ContactProblem::settle`) with
//! every skin point that carries force moved to the minimum of its element's gap (`polish`):
//! the state is then a smooth function of the unknowns between changes of the contact set
//! (the plain solve leaves a point wherever the overlap beside it stays below `skin_tol`,
//! which makes its state depend on the path). Where the points cannot be placed (flat minima
//! of a skin wrapping the body), the plain state stands, marked `polished = false`.
//!
//! **Sensitivities** (implicit differentiation of the converged contact system, active set
//! fixed). At a converged state the residuals are
//!
//! ```text
//!   R_u(u, λ, p) = f_int(u) − Σᵢ λᵢ ∇ᵤgᵢ(u, p) = 0        (structure, free dofs)
//!   c_i(u, p)    = gᵢ(u, p) = 0                          (each active contact point)
//! ```
//!
//! so `[K  −Gᵀ; G  0] (du, dλ) = −(∂R_u/∂p, ∂g/∂p)`, with K = K_T − Σ λᵢ ∇²ᵤᵤgᵢ (the
//! contact Newton's own sparse matrix, factorized by the model's LDLᵀ) and G the active gap
//! gradients. Eliminating du on the sparse factor leaves the small dense Schur system
//! `S dλ = G K⁻¹ ∂R_u/∂p − ∂g/∂p`, S = G K⁻¹ Gᵀ (solved by its eigendecomposition; nearly
//! redundant points share their force, as in the Newton), then `du = K⁻¹(Gᵀ dλ − ∂R_u/∂p)`.
//! For the travel, ∂g/∂t = ∇_q g · motion and ∂R_u/∂t = −Σ λᵢ ∇²_{u q} gᵢ · motion (q the
//! body pose); for a circle's radius ∂g/∂R = −1 and ∂R_u/∂R = 0 (the normal does not depend
//! on R at a fixed point). The total force on the finger F = Σ λᵢ nᵢ = −Σ λᵢ ∇_c gᵢ (c the
//! body's position) is differentiated the same way. A placed skin point follows its minimum
//! (∂g/∂ξ = 0): by the envelope theorem its gap keeps its gradient and has the Hessian
//! g_aa − g_aξ g_ξa / g_ξξ (a: element dofs and pose), and dξ/dp = −g_ξa da/dp / g_ξξ.
//!
//! **Estimate**: Gauss–Newton, damped Levenberg–Marquardt style when a step does not reduce
//! the misfit, with the forward solve warm-started from the last accepted state and its
//! multipliers and predicted by the sensitivities (u + du/dp Δp, λ + dλ/dp Δp). A stream of
//! frames starts each frame from the previous estimate; the first frame (or one whose warm
//! fit fails) starts from the best station of a path solved from travel 0 (cached).
//! Covariance (JᵀJ)⁻¹ per unit noise variance; a rank-deficient or ill-conditioned JᵀJ is
//! [`Error::Unobservable`].

use std::sync::Arc;

use nalgebra::{DMatrix, DVector, SymmetricEigen};

use super::dual::D2;
use super::measure::{measure, pose_variable, to_body};
use super::newton::{Multipliers, Reference};
use super::selfcheck::{SelfContact, SelfContactCheck};
use super::shapes::{Pose, Shape};
use super::skin::Surface;
use super::solve::{ContactControl, ContactProblem, MovingBody};
use crate::assembly::{assemble_with_floor, NO_SLOT};
use crate::contact::solve::MultiplierTable;
use crate::control::Workspace;
use crate::error::{invalid, Error, Result};
use crate::linalg::FactorError;
use crate::model::{Model, NOT_FREE};

/// An unknown of the estimate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unknown {
    /// travel of the body along its motion [m]
    Travel,
    /// radius of a circular body [m]
    Radius,
}

impl Unknown {
    fn name(self) -> &'static str {
        match self {
            Self::Travel => "travel",
            Self::Radius => "radius",
        }
    }
}

/// Options of the estimator.
#[derive(Clone, Copy, Debug)]
pub struct SensingOptions {
    /// the forward contact solve (its `travel` and `steps` are unused: see `cold_steps`)
    pub contact: ContactControl,
    /// the path solved once from travel 0 to `max_travel` for cold starts: its steps
    pub cold_steps: usize,
    /// the largest travel of the cold path [m]
    pub max_travel: f64,
    /// Gauss–Newton iterations per frame
    pub max_iter: usize,
    /// converged when a step would change the fitted observations by less than
    /// `tol` (at least the Newton displacement tolerance) × model size + 1e-3 × the misfit
    /// + `noise_tol` [m]
    pub tol: f64,
    /// absolute part of the convergence test [m] (e.g. 1e-3 × the noise σ: a step that moves
    /// the fit by a thousandth of the noise changes the estimate by a thousandth of its
    /// standard error); 0: none
    pub noise_tol: f64,
    /// smallest reciprocal condition number of the column-scaled JᵀJ that counts as
    /// observable
    pub rcond: f64,
    /// smallest fraction of a parameter change the forward continuation may take
    pub min_substep: f64,
}

impl Default for SensingOptions {
    fn default() -> Self {
        let mut contact = ContactControl::default();
        contact.newton.tol = 1e-10;
        contact.newton.tol_disp = 1e-10;
        contact.newton.max_iter = 40;
        Self {
            contact,
            cold_steps: 25,
            max_travel: 0.0,
            max_iter: 30,
            tol: 1e-12,
            noise_tol: 0.0,
            rcond: 1e-12,
            min_substep: 1.0 / 64.0,
        }
    }
}

impl SensingOptions {
    pub fn validate(&self) -> Result<()> {
        let mut c = self.contact;
        c.travel = 0.0;
        c.validate()?;
        let bad = |m: String| Err(Error::InvalidOption(m));
        if self.cold_steps == 0 || self.cold_steps > 100_000 {
            return bad(format!(
                "cold_steps must be in 1..=100000, got {}",
                self.cold_steps
            ));
        }
        if !(self.max_travel.is_finite() && self.max_travel > 0.0) {
            return bad(format!(
                "max_travel must be finite and > 0, got {}",
                self.max_travel
            ));
        }
        if self.max_iter == 0 {
            return bad("max_iter must be at least 1".into());
        }
        if !(self.tol > 0.0 && self.tol < 1.0) {
            return bad(format!("tol must be in (0, 1), got {}", self.tol));
        }
        if !(self.noise_tol.is_finite() && self.noise_tol >= 0.0) {
            return bad(format!(
                "noise_tol must be finite and >= 0, got {}",
                self.noise_tol
            ));
        }
        if !(self.rcond > 0.0 && self.rcond < 1.0) {
            return bad(format!("rcond must be in (0, 1), got {}", self.rcond));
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

/// Sensitivities of a converged contact state with respect to the unknowns.
#[derive(Clone, Debug, Default)]
pub struct Sensitivities {
    /// per unknown: d(global state)/dp (3n; zero at supported dofs)
    pub dstate: Vec<Vec<f64>>,
    /// per unknown: d(total contact force on the structure)/dp [N per unit]
    pub dforce: Vec<[f64; 2]>,
    /// per active point: (is a surface node, index into the multiplier table's nodes or
    /// points, dλₙ/dp per unknown)
    pub dlambda: Vec<(bool, usize, Vec<f64>)>,
    /// per active point (as `dlambda`): dξ/dp of a skin point that follows its gap's
    /// minimum (zero for nodes and frozen points)
    pub dxi: Vec<Vec<f64>>,
}

/// A converged contact state of the scene at the unknowns `p`.
#[derive(Clone, Debug)]
pub struct SensedState {
    /// (travel [, radius]) [m]
    pub p: Vec<f64>,
    /// global state (3n)
    pub state: Vec<f64>,
    /// the multipliers of the state (see [`super::solve::ContactPath::final_multipliers`])
    pub multipliers: MultiplierTable,
    /// total contact force on the structure [N] (world axes)
    pub force: [f64; 2],
    /// number of active contact points
    pub n_contacts: usize,
    /// negative eigenvalues of the tangent on the active constraints' tangent space
    pub negative: usize,
    /// relative equilibrium residual
    pub residual: f64,
    /// largest penetration [m]
    pub penetration: f64,
    /// every skin point carrying force sits at the minimum of its element's gap (else the
    /// points are frozen where the contact solve left them, and the sensitivities are those
    /// of fixed material points)
    pub polished: bool,
    /// the sensitivities at this state (None: not computed yet)
    pub sens: Option<Sensitivities>,
}

/// The scene of the estimator: model, skin, body and the unknowns.
pub struct Scene<'m> {
    problem: ContactProblem<'m>,
    unknowns: Vec<Unknown>,
    /// radius of the body as given (circles), the default of an unknown radius
    nominal_radius: Option<f64>,
}

/// Work counters of one frame.
#[derive(Clone, Copy, Debug, Default)]
pub struct Work {
    pub newton_iterations: usize,
    pub forward_solves: usize,
}

impl<'m> Scene<'m> {
    /// `body` moves along its motion with the travel; `unknowns` must start with the travel.
    pub fn new(
        model: &'m Model,
        surface: Surface,
        body: MovingBody,
        unknowns: &[Unknown],
    ) -> Result<Self> {
        if unknowns.first() != Some(&Unknown::Travel)
            || unknowns.len() > 2
            || (unknowns.len() == 2 && unknowns[1] != Unknown::Radius)
        {
            return Err(invalid(
                "the unknowns are the travel, or the travel and the radius",
            ));
        }
        if body.free.is_some() {
            return Err(invalid(
                "the sensed body must move along a prescribed motion, not be free",
            ));
        }
        let m = body.motion;
        if m.dx == 0.0 && m.dy == 0.0 && m.dangle == 0.0 {
            return Err(invalid(
                "the sensed body has no motion: its travel cannot change the contact",
            ));
        }
        if body.body.friction != 0.0 {
            return Err(invalid(format!(
                "force sensing through contact needs a frictionless body (friction {} given): \
                 with friction the contact state depends on the path, not on the travel alone",
                body.body.friction
            )));
        }
        let nominal_radius = match body.body.shape {
            Shape::Circle { radius } => Some(radius),
            _ => None,
        };
        if unknowns.contains(&Unknown::Radius) && nominal_radius.is_none() {
            return Err(invalid("an unknown radius needs a circular body (Circle)"));
        }
        let problem = ContactProblem::new(model, surface, vec![body])?;
        Ok(Self {
            problem,
            unknowns: unknowns.to_vec(),
            nominal_radius,
        })
    }

    pub fn model(&self) -> &'m Model {
        self.problem.model
    }

    /// The unknowns at the body as given, travel `t`.
    pub fn nominal(&self, t: f64) -> Vec<f64> {
        let mut p = vec![t];
        if self.unknowns.len() == 2 {
            p.push(self.nominal_radius.unwrap_or(0.0));
        }
        p
    }

    /// Put the body at the unknowns `p`; returns its pose.
    fn place(&mut self, p: &[f64]) -> Pose {
        if let (Some(&r), Shape::Circle { radius }) =
            (p.get(1), &mut self.problem.bodies[0].body.shape)
        {
            *radius = r;
        }
        self.problem.bodies[0].pose(p[0])
    }

    fn n_surface_nodes(&self) -> usize {
        self.problem.surface.nodes.len()
    }

    fn multipliers(&self, table: &MultiplierTable) -> Result<Multipliers> {
        Multipliers::from_table(
            1,
            self.n_surface_nodes(),
            self.problem.surface.elements.len(),
            &table.0,
            &table.1,
        )
        .ok_or_else(|| Error::InvalidInput("internal: multipliers of another scene".into()))
    }

    /// Converge the contact state at `p` from `from` (an equilibrium at `from.p`), predicted
    /// by `from`'s sensitivities if it has them; the change is split into sub-steps where a
    /// step fails. The result has no sensitivities yet.
    pub fn advance(
        &mut self,
        ws: &mut Workspace,
        from: &SensedState,
        p_to: &[f64],
        opts: &SensingOptions,
        work: &mut Work,
    ) -> Result<SensedState> {
        if p_to.iter().any(|v| !v.is_finite()) || p_to.get(1).is_some_and(|&r| r <= 0.0) {
            return Err(Error::Convergence(format!(
                "the unknowns left their range: {p_to:?}"
            )));
        }
        let mut cur = from.clone();
        let mut s = 0.0f64;
        let mut h = 1.0f64;
        while s < 1.0 {
            let target = (s + h).min(1.0);
            let pt: Vec<f64> = from
                .p
                .iter()
                .zip(p_to)
                .map(|(a, b)| a + target * (b - a))
                .collect();
            // the multipliers are predicted on the first sub-step only (later ones start from
            // another state, whose table of points may differ); the state on every one
            let lam_sens = if s == 0.0 { from.sens.as_ref() } else { None };
            match self.step(ws, &cur, from.sens.as_ref(), lam_sens, &pt, opts, work) {
                Ok(next) => {
                    cur = next;
                    s = target;
                    h = (2.0 * h).min(1.0);
                }
                Err(e) => {
                    h *= 0.5;
                    if h < opts.min_substep {
                        return Err(Error::Convergence(format!(
                            "the contact solve from {:?} to {:?} failed even in sub-steps of \
                             {:.1e}: {e}",
                            from.p, p_to, opts.min_substep
                        )));
                    }
                }
            }
        }
        cur.sens = None;
        Ok(cur)
    }

    /// One forward step from `cur` to `p`, its state predicted by `sens` and its multipliers
    /// by `lam_sens` (sensitivities taken on `cur`'s multiplier table).
    #[allow(clippy::too_many_arguments)]
    fn step(
        &mut self,
        ws: &mut Workspace,
        cur: &SensedState,
        sens: Option<&Sensitivities>,
        lam_sens: Option<&Sensitivities>,
        p: &[f64],
        opts: &SensingOptions,
        work: &mut Work,
    ) -> std::result::Result<SensedState, String> {
        let dp: Vec<f64> = p.iter().zip(&cur.p).map(|(a, b)| a - b).collect();
        let mut trial = cur.state.clone();
        let mut table = cur.multipliers.clone();
        if let Some(sv) = sens {
            for (j, d) in dp.iter().enumerate() {
                for (x, v) in trial.iter_mut().zip(&sv.dstate[j]) {
                    *x += v * d;
                }
            }
        }
        if let Some(sv) = lam_sens {
            for (a, (node, i, dl)) in sv.dlambda.iter().enumerate() {
                let change: f64 = dl.iter().zip(&dp).map(|(a, b)| a * b).sum();
                let row = if *node {
                    table.0.get_mut(*i).map(|r| (&mut r[0], None))
                } else {
                    table.1.get_mut(*i).map(|r| {
                        let [_, _, xi, ln, _, _] = r;
                        (ln, Some(xi))
                    })
                };
                if let Some((l, xi)) = row.filter(|(l, _)| **l > 0.0) {
                    *l = (*l + change).max(0.0);
                    if let (Some(xi), Some(dx)) = (xi, sv.dxi.get(a)) {
                        let d: f64 = dx.iter().zip(&dp).map(|(a, b)| a * b).sum();
                        *xi = (*xi + d).clamp(0.0, 1.0);
                    }
                }
            }
        }
        let mut lam = self.multipliers(&table).map_err(|e| e.to_string())?;
        let ref_pose = [self.place(&cur.p)];
        let mut poses = [self.place(p)];
        let reference = Reference {
            state: &cur.state,
            poses: &ref_pose,
        };
        let c = self
            .problem
            .settle(
                ws,
                &mut trial,
                &mut poses,
                &mut lam,
                &reference,
                p[0],
                &opts.contact,
            )
            .map_err(|e| e.to_string())?;
        work.forward_solves += 1;
        work.newton_iterations += c.iterations;
        // where the points cannot be placed at the minima (two minima close together on
        // both sides of a node make nearly redundant points, and the Newton may cycle), the
        // state of the contact solve stands, its points frozen (`polished` false)
        let saved = (trial.clone(), lam.clone(), Summary::of(&c));
        let (c, polished) = match self.polish(
            ws, &mut trial, &mut poses, &mut lam, &reference, p[0], opts, c, work,
        ) {
            Ok(c) => (Summary::of(&c), true),
            Err(_) => {
                let (st, l, c) = saved;
                trial = st;
                lam = l;
                (c, false)
            }
        };
        if c.negative > 0 {
            return Err(format!(
                "the state has {} negative eigenvalue(s) on the contact constraints: not a \
                 stable equilibrium",
                c.negative
            ));
        }
        // a jump: Newton carried the skin across the body, or the finger snapped
        let model = self.model();
        let moved = (0..model.n_nodes())
            .map(|n| {
                (trial[3 * n] - cur.state[3 * n]).hypot(trial[3 * n + 1] - cur.state[3 * n + 1])
            })
            .fold(0.0, f64::max);
        let dist: f64 = dp.iter().map(|v| v.abs()).sum();
        if moved > opts.contact.max_jump * dist + 1e-9 * model.size() {
            return Err(format!(
                "a node moved {moved:.3e} m for a change {dist:.3e} of the unknowns (max_jump)"
            ));
        }
        Ok(SensedState {
            p: p.to_vec(),
            state: trial,
            multipliers: lam.to_table(),
            force: c.force,
            n_contacts: c.n_contacts,
            negative: c.negative,
            residual: c.residual,
            penetration: c.penetration,
            polished,
            sens: None,
        })
    }

    /// Move every skin point that carries force to the minimum of its element's gap and
    /// re-converge, until no point moves by more than 1e-9 of the model size: the skin
    /// touches a smooth body where its gap is smallest, so the state becomes a smooth function
    /// of the unknowns (the contact solve itself leaves a point where the overlap beside it
    /// stays below `skin_tol`, which makes the state depend on the path by up to
    /// √(2 skin_tol / curvature) along the skin). The map from a point to the minimum it
    /// leaves has a slope near −1 (its own force moves the minimum); the move is a secant step
    /// on that fixed point, the half move in the first round.
    #[allow(clippy::too_many_arguments)]
    fn polish(
        &self,
        ws: &mut Workspace,
        state: &mut [f64],
        poses: &mut [Pose],
        lam: &mut Multipliers,
        reference: &Reference,
        t: f64,
        opts: &SensingOptions,
        mut c: super::newton::Converged,
        work: &mut Work,
    ) -> std::result::Result<super::newton::Converged, String> {
        const MAX_ROUNDS: usize = 12;
        let problem = &self.problem;
        let model = problem.model;
        let els = model.elements();
        let tol = 1e-9 * model.size();
        // per point: (ξ, its minimum ξ*) of the round before
        let mut prev: Vec<Option<(f64, f64)>> = vec![None; lam.points.len()];
        let mut last_worst = f64::INFINITY;
        for round in 0..MAX_ROUNDS {
            // the Newton of a round may add skin points
            prev.resize(lam.points.len(), None);
            let mut worst = 0.0f64;
            let mut moves = Vec::new();
            for (i, sp) in lam.points.iter().enumerate() {
                if sp.lambda[0] <= 0.0 {
                    continue;
                }
                let p6 = problem.element_dofs(sp.k, state);
                let Some((target, _)) = problem.kins[sp.k].interior_minimum(
                    &p6,
                    &problem.bodies[sp.body].body,
                    &poses[sp.body],
                ) else {
                    continue;
                };
                let l0 = els[problem.surface.elements[sp.k].element].geometry.l0;
                worst = worst.max(((target - sp.xi) * l0).abs());
                let slope = match prev[i] {
                    Some((x0, t0)) if sp.xi != x0 => {
                        ((target - t0) / (sp.xi - x0)).clamp(-10.0, 0.5)
                    }
                    _ => -1.0,
                };
                let next = (sp.xi + (target - sp.xi) / (1.0 - slope)).clamp(0.0, 1.0);
                moves.push((i, next, sp.xi, target));
            }
            if worst <= tol {
                return Ok(c);
            }
            // a flat minimum (the skin wrapping the body) does not place its point: give up
            // early instead of spending the rounds
            if round >= 2 && worst > 0.5 * last_worst {
                return Err("the skin points do not settle at the minima of their gaps".into());
            }
            last_worst = worst;
            for (i, next, xi, target) in moves {
                prev[i] = Some((xi, target));
                lam.points[i].xi = next;
            }
            c = problem
                .newton(
                    ws,
                    state,
                    poses,
                    lam,
                    reference,
                    t,
                    &opts.contact.newton,
                    opts.contact.tol_gap,
                )
                .map_err(|e| e.to_string())?;
            work.newton_iterations += c.iterations;
        }
        Err("the skin points did not settle at the minima of their gaps".into())
    }

    /// The undeformed state at travel 0 (the body must not touch there).
    pub fn start(
        &mut self,
        ws: &mut Workspace,
        opts: &SensingOptions,
        work: &mut Work,
    ) -> Result<SensedState> {
        let model = self.model();
        let p = self.nominal(0.0);
        // the body must be clear of the skin at travel 0 (at the nodes and between them)
        let pose = self.place(&p);
        let body = &self.problem.bodies[0].body;
        let gap_tol = opts.contact.tol_gap * model.size();
        for (k, kin) in self.problem.kins.iter().enumerate() {
            let p6 = [0.0; 6];
            let mut g = [0.0, 1.0]
                .map(|xi| kin.gap_along(&p6, xi, body, &pose).v)
                .into_iter()
                .fold(f64::INFINITY, f64::min);
            if let Some((_, gi)) = kin.interior_minimum(&p6, body, &pose) {
                g = g.min(gi);
            }
            if g < -gap_tol {
                return Err(Error::Contact(format!(
                    "the body overlaps the skin of element {} by {:.4e} m at travel 0: place \
                     it clear of the finger (the travel is counted from a pose without contact)",
                    self.problem.surface.elements[k].element, -g
                )));
            }
        }
        let zero = SensedState {
            p: p.clone(),
            state: vec![0.0; model.n_dofs()],
            multipliers: Multipliers::new(1, self.n_surface_nodes()).to_table(),
            force: [0.0; 2],
            n_contacts: 0,
            negative: 0,
            residual: 0.0,
            penetration: 0.0,
            polished: true,
            sens: None,
        };
        let s = self
            .step(ws, &zero, None, None, &p, opts, work)
            .map_err(|e| Error::Convergence(format!("at travel 0: {e}")))?;
        if s.n_contacts > 0 {
            return Err(Error::Contact(
                "the body touches the finger at travel 0: place it clear of the finger (the \
                 travel is counted from a pose without contact)"
                    .into(),
            ));
        }
        Ok(s)
    }

    /// The path from travel 0 to `opts.max_travel` in `opts.cold_steps` stations, at the
    /// nominal radius (the stations of a cold start).
    pub fn cold_path(
        &mut self,
        ws: &mut Workspace,
        opts: &SensingOptions,
        work: &mut Work,
    ) -> Result<Vec<SensedState>> {
        let mut cur = self.start(ws, opts, work)?;
        let mut out = vec![cur.clone()];
        for i in 1..=opts.cold_steps {
            let t = opts.max_travel * i as f64 / opts.cold_steps as f64;
            let p = self.nominal(t);
            let deep = SensingOptions {
                min_substep: opts.min_substep.min(1e-3),
                ..*opts
            };
            match self.advance(ws, &cur, &p, &deep, work) {
                Ok(s) => {
                    cur = s;
                    out.push(cur.clone());
                }
                // the stations reached so far still serve as starts
                Err(_) if out.len() > 1 => break,
                Err(e) => return Err(e),
            }
        }
        Ok(out)
    }

    /// The exact sensitivities of the converged state `s` (active set fixed), and the total
    /// contact force there.
    pub fn sensitivities(&mut self, ws: &mut Workspace, s: &SensedState) -> Result<Sensitivities> {
        let pose = self.place(&s.p);
        let problem = &self.problem;
        let model = problem.model;
        let nf = model.n_free();
        let np = self.unknowns.len();
        let body = &problem.bodies[0].body;
        let motion = problem.bodies[0].motion;
        let n_nodes = self.n_surface_nodes();
        // the active points: (is a node, table index, surface element, ξ, λₙ)
        let mut active: Vec<(bool, usize, usize, f64, f64)> = Vec::new();
        for (j, r) in s.multipliers.0.iter().enumerate() {
            if r[0] != 0.0 {
                let (_, k, end) = problem.surface.nodes[j % n_nodes];
                active.push((true, j, k, end as f64, r[0]));
            }
        }
        for (i, r) in s.multipliers.1.iter().enumerate() {
            if r[3] != 0.0 {
                active.push((false, i, r[1] as usize, r[2], r[3]));
            }
        }
        // gap of each active point over (6 element dofs, body pose x, y, angle)
        // (a node is a fixed material point; a skin point sits at the minimum of its
        // element's gap, ∂g/∂ξ = 0, and moves with it: its gap G(a) = g(a, ξ*(a)) has
        // ∇G = ∂g/∂a and ∇²G = g_aa − g_aξ g_ξa / g_ξξ, the envelope theorem)
        let gaps: Vec<Gap> = active
            .iter()
            .map(|&(node, _, k, xi, _)| {
                let p = problem.element_dofs(k, &s.state);
                if node || !s.polished {
                    let x = problem.kins[k].point_dofs::<9>(&p, xi);
                    let y = to_body(&x, &pose_variable::<9>(&pose, 6));
                    let g = measure(&y, body, None).gap;
                    return Gap {
                        g: g.g,
                        h: g.h,
                        xi: None,
                    };
                }
                let mut v = [D2::<10>::constant(0.0); 7];
                for (i, vi) in v.iter_mut().enumerate().take(6) {
                    *vi = D2::variable(p[i], i);
                }
                v[6] = D2::variable(xi, 6);
                let x = problem.kins[k].point(&v);
                let y = to_body(&x, &pose_variable::<10>(&pose, 7));
                let g = measure(&y, body, None).gap;
                let at = |a: usize| if a < 6 { a } else { a + 1 };
                let hxx = g.h[6][6];
                let mut out = Gap {
                    g: std::array::from_fn(|a| g.g[at(a)]),
                    h: std::array::from_fn(|a| std::array::from_fn(|b| g.h[at(a)][at(b)])),
                    xi: (hxx > 0.0).then(|| (std::array::from_fn(|a| g.h[6][at(a)]), hxx)),
                };
                if hxx > 0.0 {
                    for a in 0..9 {
                        for b in 0..9 {
                            out.h[a][b] -= g.h[at(a)][6] * g.h[6][at(b)] / hxx;
                        }
                    }
                }
                out
            })
            .collect();
        // K = K_T − Σ λ ∇²ᵤᵤg on the model's pattern, factorized by its LDLᵀ
        assemble_with_floor(model, &s.state, &mut ws.fint, &mut ws.values);
        ws.assembled = false;
        let slots = &model.pattern().slots;
        for (a, g) in active.iter().zip(&gaps) {
            let el = problem.surface.elements[a.2].element;
            for q in 0..6 {
                for w in 0..6 {
                    let slot = slots[el][6 * q + w];
                    if slot != NO_SLOT {
                        ws.values[slot as usize] -= a.4 * g.h[q][w];
                    }
                }
            }
        }
        match ws.factorize() {
            Ok(_) => {}
            Err(FactorError::Singular { .. }) => {
                return Err(Error::Convergence(
                    "the contact tangent is singular at the state".into(),
                ))
            }
            Err(FactorError::NotFinite) => {
                return Err(Error::Convergence(
                    "the contact tangent is not finite at the state".into(),
                ))
            }
        }
        let frees: Vec<[usize; 6]> = active.iter().map(|a| problem.element_free(a.2)).collect();
        let m = active.len();
        // Y = K⁻¹ Gᵀ, S = G Y
        let ys: Vec<Vec<f64>> = (0..m)
            .map(|i| {
                let mut y = vec![0.0; nf];
                for q in 0..6 {
                    if frees[i][q] != NOT_FREE {
                        y[frees[i][q]] += gaps[i].g[q];
                    }
                }
                ws.factor.solve_in_place(&mut y);
                y
            })
            .collect();
        let dot_g = |i: usize, v: &[f64]| -> f64 {
            (0..6)
                .filter(|&q| frees[i][q] != NOT_FREE)
                .map(|q| gaps[i].g[q] * v[frees[i][q]])
                .sum()
        };
        let s_mat = DMatrix::from_fn(m, m, |i, j| 0.5 * (dot_g(i, &ys[j]) + dot_g(j, &ys[i])));
        let s_pinv = pseudo_inverse(&s_mat);
        let dpose = [motion.dx, motion.dy, motion.dangle];
        let mut out = Sensitivities::default();
        let mut dlam_all = vec![vec![0.0; np]; m];
        let mut dxi_all = vec![vec![0.0; np]; m];
        for (j, unknown) in self.unknowns.iter().enumerate() {
            // ∂R_u/∂p (free dofs) and ∂g/∂p (active rows)
            let mut z = vec![0.0; nf];
            let mut bc = vec![0.0; m];
            match unknown {
                Unknown::Travel => {
                    for i in 0..m {
                        bc[i] = (0..3).map(|l| gaps[i].g[6 + l] * dpose[l]).sum();
                        for q in 0..6 {
                            if frees[i][q] != NOT_FREE {
                                let d2: f64 = (0..3).map(|l| gaps[i].h[q][6 + l] * dpose[l]).sum();
                                z[frees[i][q]] -= active[i].4 * d2;
                            }
                        }
                    }
                }
                Unknown::Radius => bc.fill(-1.0),
            }
            ws.factor.solve_in_place(&mut z);
            let rhs = DVector::from_fn(m, |i, _| dot_g(i, &z) - bc[i]);
            let dlam = &s_pinv * rhs;
            let mut du: Vec<f64> = z.iter().map(|v| -v).collect();
            for i in 0..m {
                for (x, y) in du.iter_mut().zip(&ys[i]) {
                    *x += y * dlam[i];
                }
            }
            if du.iter().chain(dlam.iter()).any(|v| !v.is_finite()) {
                return Err(Error::Convergence(
                    "the sensitivities are not finite".into(),
                ));
            }
            let mut dstate = vec![0.0; model.n_dofs()];
            for (fi, &g) in ws.free_dofs.iter().enumerate() {
                dstate[g] = du[fi];
            }
            // dF/dp = Σ dλᵢ nᵢ + λᵢ dnᵢ/dp, nᵢ = −∇_c gᵢ
            let mut df = [0.0; 2];
            for i in 0..m {
                let el = problem.surface.elements[active[i].2].element;
                let [na, nb] = model.elements()[el].nodes;
                let ids = [
                    3 * na,
                    3 * na + 1,
                    3 * na + 2,
                    3 * nb,
                    3 * nb + 1,
                    3 * nb + 2,
                ];
                for (c, f) in df.iter_mut().enumerate() {
                    let mut dn: f64 = (0..6).map(|q| gaps[i].h[6 + c][q] * dstate[ids[q]]).sum();
                    if *unknown == Unknown::Travel {
                        dn += (0..3)
                            .map(|l| gaps[i].h[6 + c][6 + l] * dpose[l])
                            .sum::<f64>();
                    }
                    *f -= dlam[i] * gaps[i].g[6 + c] + active[i].4 * dn;
                }
            }
            for i in 0..m {
                dlam_all[i][j] = dlam[i];
                if let Some((row, hxx)) = &gaps[i].xi {
                    let el = problem.surface.elements[active[i].2].element;
                    let [na, nb] = model.elements()[el].nodes;
                    let ids = [
                        3 * na,
                        3 * na + 1,
                        3 * na + 2,
                        3 * nb,
                        3 * nb + 1,
                        3 * nb + 2,
                    ];
                    let mut d: f64 = (0..6).map(|q| row[q] * dstate[ids[q]]).sum();
                    if *unknown == Unknown::Travel {
                        d += (0..3).map(|l| row[6 + l] * dpose[l]).sum::<f64>();
                    }
                    dxi_all[i][j] = -d / hxx;
                }
            }
            out.dstate.push(dstate);
            out.dforce.push(df);
        }
        out.dlambda = active
            .iter()
            .zip(dlam_all)
            .map(|(a, d)| (a.0, a.1, d))
            .collect();
        out.dxi = dxi_all;
        Ok(out)
    }
}

/// What a converged contact state reports.
struct Summary {
    force: [f64; 2],
    n_contacts: usize,
    negative: usize,
    residual: f64,
    penetration: f64,
}

impl Summary {
    fn of(c: &super::newton::Converged) -> Self {
        Self {
            force: c.contacts.iter().fold([0.0; 2], |f, pt| {
                [f[0] + pt.force_vector[0], f[1] + pt.force_vector[1]]
            }),
            n_contacts: c.contacts.len(),
            negative: c.negative,
            residual: c.residual,
            penetration: c.penetration,
        }
    }
}

/// A gap's gradient and Hessian over (6 element dofs, body pose x, y, angle).
struct Gap {
    g: [f64; 9],
    h: [[f64; 9]; 9],
    /// a skin point at its gap's minimum: (∂²g/∂ξ∂a over the 9 variables, ∂²g/∂ξ²), for
    /// dξ*/dp = −(g_ξa · da/dp) / g_ξξ
    xi: Option<([f64; 9], f64)>,
}

/// The pseudo-inverse of a symmetric positive semi-definite matrix (eigenvalues below 1e-12
/// of the largest dropped: nearly redundant contact points share their force).
pub(crate) fn pseudo_inverse(s: &DMatrix<f64>) -> DMatrix<f64> {
    let n = s.nrows();
    if n == 0 {
        return DMatrix::zeros(0, 0);
    }
    let eig = SymmetricEigen::new(s.clone());
    let emax = eig.eigenvalues.iter().fold(0.0f64, |x, v| x.max(v.abs()));
    let mut inv = DMatrix::zeros(n, n);
    for (k, &ev) in eig.eigenvalues.iter().enumerate() {
        if ev > 1e-12 * emax {
            let v = eig.eigenvectors.column(k);
            inv += (v * v.transpose()) / ev;
        }
    }
    inv
}

/// One estimate.
#[derive(Clone, Debug, Default)]
pub struct ContactEstimate {
    /// the unknowns: travel [m] (and radius [m])
    pub params: Vec<f64>,
    /// (JᵀJ)⁻¹ (np × np, row-major): the covariance per unit noise variance
    pub unit_covariance: Vec<f64>,
    /// J = ∂(observations)/∂(unknowns) (2·n_obs × np, row-major) [m/m]
    pub jacobian: Vec<f64>,
    /// model minus observed per observed component (2·n_obs) [m]
    pub residuals: Vec<f64>,
    /// converged global state (3n)
    pub state: Vec<f64>,
    /// total contact force on the structure (Fx, Fy) [N]
    pub force: [f64; 2],
    /// ∂F/∂(unknowns) (2 × np, row-major) [N/m]
    pub force_jacobian: Vec<f64>,
    /// active contact points at the estimate
    pub n_contacts: usize,
    /// Gauss–Newton iterations (accepted and rejected steps)
    pub iterations: usize,
    /// contact Newton iterations and forward solves of the frame (cold path included)
    pub newton_iterations: usize,
    pub forward_solves: usize,
    pub factorizations: usize,
    /// negative eigenvalues on the constraints' tangent space at the estimate (0: stable)
    pub negative_eigenvalues: usize,
    /// relative equilibrium residual and largest penetration [m] of the state
    pub equilibrium_residual: f64,
    pub penetration: f64,
    /// reciprocal condition number of the column-scaled JᵀJ
    pub rcond: f64,
    /// the frame started from the cold path (not from the previous frame)
    pub cold_start: bool,
    /// the skin points sit at the minima of their gaps (see [`SensedState::polished`])
    pub polished: bool,
    /// the plain Gauss–Newton step was rejected and the fit stopped on a negligible damped
    /// step: the estimate sits on a kink of the forward model (the contact set changes
    /// there) or at the resolution of an unpolished state
    pub damped_stop: bool,
}

/// JᵀJ and Jᵀr.
fn normal_equations(j: &[f64], r: &[f64], np: usize) -> (DMatrix<f64>, DVector<f64>) {
    let mut a = DMatrix::zeros(np, np);
    let mut g = DVector::zeros(np);
    for (i, &ri) in r.iter().enumerate() {
        let row = &j[i * np..(i + 1) * np];
        for c in 0..np {
            g[c] += row[c] * ri;
            for d in 0..np {
                a[(c, d)] += row[c] * row[d];
            }
        }
    }
    (a, g)
}

/// The reciprocal condition number of the column-scaled JᵀJ, or the unobservability error.
fn observability(a: &DMatrix<f64>, unknowns: &[Unknown], rcond_min: f64) -> Result<f64> {
    let np = a.nrows();
    let d: Vec<f64> = (0..np).map(|k| a[(k, k)].sqrt()).collect();
    for (k, &dk) in d.iter().enumerate() {
        if !(dk > 0.0 && dk.is_finite()) {
            return Err(Error::Unobservable(format!(
                "the observed displacements do not depend on the {} of the body (zero \
                 sensitivity: the markers do not move with it, or the body does not touch the \
                 finger at the estimate)",
                unknowns[k].name()
            )));
        }
    }
    let scaled = DMatrix::from_fn(np, np, |i, j| a[(i, j)] / (d[i] * d[j]));
    let ev = SymmetricEigen::new(scaled).eigenvalues;
    let lmin = ev.iter().fold(f64::INFINITY, |x, &v| x.min(v));
    let lmax = ev.iter().fold(0.0f64, |x, &v| x.max(v));
    let rcond = lmin.max(0.0) / lmax;
    if !(rcond >= rcond_min) {
        return Err(Error::Unobservable(format!(
            "the observations cannot tell the travel and the radius apart: JᵀJ is \
             ill-conditioned (reciprocal condition {rcond:.2e} < {rcond_min:.1e}); observe \
             more or other markers, or fix the radius"
        )));
    }
    Ok(rcond)
}

/// The observed components of a state.
fn observe(obs_dofs: &[usize], state: &[f64]) -> Vec<f64> {
    obs_dofs.iter().map(|&o| state[o]).collect()
}

/// A converged fit.
struct Fit {
    at: SensedState,
    sens: Sensitivities,
    residuals: Vec<f64>,
    jacobian: Vec<f64>,
    iterations: usize,
    rcond: f64,
    damped_stop: bool,
}

/// The estimator: one model, skin, body, set of markers and unknowns; it keeps the last
/// estimate as the warm start of the next frame and the cold path for cold starts.
pub struct ContactEstimator {
    model: Arc<Model>,
    surface: Surface,
    body: MovingBody,
    unknowns: Vec<Unknown>,
    observed: Vec<usize>,
    obs_dofs: Vec<usize>,
    self_check: Option<SelfContactCheck>,
    pub opts: SensingOptions,
    warm: Option<SensedState>,
    cold: Option<Vec<SensedState>>,
}

impl ContactEstimator {
    /// `observed`: marker nodes whose (u, w) are measured; `body` at travel 0 with its motion
    /// per metre of travel; `thickness` (per element, optional): a returned estimate whose
    /// members touch each other raises [`Error::SelfContact`].
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        model: Arc<Model>,
        surface: Surface,
        body: MovingBody,
        observed: &[usize],
        estimate_radius: bool,
        thickness: Option<&[f64]>,
        base: Option<f64>,
        opts: SensingOptions,
    ) -> Result<Self> {
        opts.validate()?;
        let unknowns = if estimate_radius {
            vec![Unknown::Travel, Unknown::Radius]
        } else {
            vec![Unknown::Travel]
        };
        // validates the body and the unknowns
        Scene::new(&model, surface.clone(), body.clone(), &unknowns)?;
        let n = model.n_nodes();
        if observed.is_empty() {
            return Err(invalid("no marker node given"));
        }
        let mut seen = vec![false; n];
        for &k in observed {
            if k >= n {
                return Err(invalid(format!(
                    "marker node {k} does not exist (the model has {n} nodes)"
                )));
            }
            if seen[k] {
                return Err(invalid(format!("marker node {k} is given twice")));
            }
            seen[k] = true;
        }
        let m = 2 * observed.len();
        if m < unknowns.len() {
            return Err(Error::Unobservable(format!(
                "{m} observed components cannot determine {} unknowns",
                unknowns.len()
            )));
        }
        let self_check = match thickness {
            Some(t) => {
                if t.len() != model.n_elements() || t.iter().any(|h| !(h.is_finite() && *h >= 0.0))
                {
                    return Err(invalid(format!(
                        "self-contact check: thickness needs {} finite values >= 0",
                        model.n_elements()
                    )));
                }
                Some(SelfContactCheck::new(&model, t, base))
            }
            None => None,
        };
        Ok(Self {
            obs_dofs: observed.iter().flat_map(|&o| [3 * o, 3 * o + 1]).collect(),
            observed: observed.to_vec(),
            model,
            surface,
            body,
            unknowns,
            self_check,
            opts,
            warm: None,
            cold: None,
        })
    }

    pub fn model(&self) -> &Arc<Model> {
        &self.model
    }
    pub fn observed(&self) -> &[usize] {
        &self.observed
    }
    pub fn n_params(&self) -> usize {
        self.unknowns.len()
    }

    /// Forget the warm start (the cold path is kept: it does not depend on the frames).
    pub fn reset(&mut self) {
        self.warm = None;
    }

    /// The warm start's state (None before the first estimate or after a failure).
    pub fn warm_state(&self) -> Option<&[f64]> {
        self.warm.as_ref().map(|w| &w.state[..])
    }

    fn check_frame(&self, y: &[f64]) -> Result<()> {
        if y.len() != self.obs_dofs.len() {
            return Err(invalid(format!(
                "observations have {} values, expected (u, w) for each of the {} markers ({})",
                y.len(),
                self.observed.len(),
                self.obs_dofs.len()
            )));
        }
        if let Some(k) = y.iter().position(|v| !v.is_finite()) {
            return Err(invalid(format!(
                "observation of marker node {} ({}) is not finite",
                self.observed[k / 2],
                if k % 2 == 0 { "u" } else { "w" }
            )));
        }
        Ok(())
    }

    /// Gauss–Newton / Levenberg–Marquardt from `start` (with its sensitivities).
    fn fit(
        &self,
        scene: &mut Scene,
        ws: &mut Workspace,
        mut at: SensedState,
        mut sens: Sensitivities,
        y: &[f64],
        work: &mut Work,
    ) -> Result<Fit> {
        let np = self.unknowns.len();
        let opts = &self.opts;
        let jac = |s: &Sensitivities| -> Vec<f64> {
            let mut j = vec![0.0; self.obs_dofs.len() * np];
            for (r, &o) in self.obs_dofs.iter().enumerate() {
                for c in 0..np {
                    j[r * np + c] = s.dstate[c][o];
                }
            }
            j
        };
        let resid = |s: &SensedState| -> Vec<f64> {
            observe(&self.obs_dofs, &s.state)
                .iter()
                .zip(y)
                .map(|(a, b)| a - b)
                .collect()
        };
        let mut r = resid(&at);
        let mut j = jac(&sens);
        let mut cost: f64 = r.iter().map(|v| v * v).sum();
        // the forward solve resolves the markers to its displacement tolerance
        let obs_tol = opts.tol.max(opts.contact.newton.tol_disp) * self.model.size();
        let mut mu = 0.0f64;
        let mut last_change = f64::NAN;
        for it in 1..=opts.max_iter {
            let (a, g) = normal_equations(&j, &r, np);
            let rcond = observability(&a, &self.unknowns, opts.rcond)?;
            // converged when the plain Gauss–Newton step would change the fit negligibly
            // (judged on the undamped step: a damped one is small only because of the damping)
            let plain = a
                .clone()
                .cholesky()
                .map(|c| -c.solve(&g))
                .ok_or_else(|| Error::Unobservable("JᵀJ is not positive definite".into()))?;
            let change = |dp: &DVector<f64>| -> f64 {
                (0..r.len())
                    .map(|i| (0..np).map(|c| j[i * np + c] * dp[c]).sum::<f64>().powi(2))
                    .sum::<f64>()
                    .sqrt()
            };
            last_change = change(&plain);
            let negligible = obs_tol + 1e-3 * cost.sqrt() + opts.noise_tol;
            if last_change <= negligible {
                return Ok(Fit {
                    at,
                    sens,
                    residuals: r,
                    jacobian: j,
                    iterations: it,
                    rcond,
                    damped_stop: false,
                });
            }
            let mut damped = a.clone();
            for k in 0..np {
                damped[(k, k)] *= 1.0 + mu;
            }
            let dp = damped
                .cholesky()
                .map(|c| -c.solve(&g))
                .ok_or_else(|| Error::Unobservable("JᵀJ is not positive definite".into()))?;
            // The forward model has kinks where the contact set changes (a second point comes
            // into contact) and, with points frozen where the contact solve left them (not
            // polished), is smooth only to their placement: there the plain step is rejected
            // however small. Once the damping has grown (steps rejected) and the damped step is
            // negligible, the fit stands at the kink (reported as `damped_stop`).
            if mu >= 1.0 && change(&dp) <= negligible {
                return Ok(Fit {
                    at,
                    sens,
                    residuals: r,
                    jacobian: j,
                    iterations: it,
                    rcond,
                    damped_stop: true,
                });
            }
            let p_try: Vec<f64> = at.p.iter().zip(dp.iter()).map(|(a, b)| a + b).collect();
            let mut from = at.clone();
            from.sens = Some(sens.clone());
            let accepted = match scene.advance(ws, &from, &p_try, opts, work) {
                Ok(s) => {
                    let r_try = resid(&s);
                    let c_try: f64 = r_try.iter().map(|v| v * v).sum();
                    if c_try <= cost * (1.0 + 1e-12) + obs_tol * obs_tol {
                        let s_sens = scene.sensitivities(ws, &s)?;
                        at = s;
                        sens = s_sens;
                        r = r_try;
                        j = jac(&sens);
                        cost = c_try;
                        true
                    } else {
                        false
                    }
                }
                Err(_) => false,
            };
            if accepted {
                mu = if mu < 1e-6 { 0.0 } else { mu / 4.0 };
            } else {
                mu = if mu == 0.0 { 1e-3 } else { mu * 10.0 };
                if mu > 1e12 {
                    return Err(Error::Convergence(format!(
                        "the contact force estimate cannot reduce the misfit ({:.3e} m rms) \
                         any further: every step failed or increased it (the best fit may lie \
                         beyond the range the contact solve reaches)",
                        (cost / y.len() as f64).sqrt()
                    )));
                }
            }
        }
        Err(Error::Convergence(format!(
            "the contact force estimate did not converge within max_iter = {} Gauss–Newton \
             iterations: the last step would still change the fit by {last_change:.3e} m; misfit \
             {:.3e} m rms",
            opts.max_iter,
            (cost / y.len() as f64).sqrt()
        )))
    }

    /// The cold start: the station of the cold path with the smallest misfit.
    fn cold_start(
        &mut self,
        scene: &mut Scene,
        ws: &mut Workspace,
        y: &[f64],
        work: &mut Work,
    ) -> Result<SensedState> {
        if self.cold.is_none() {
            self.cold = Some(scene.cold_path(ws, &self.opts, work)?);
        }
        let path = self.cold.as_ref().expect("the cold path was just computed");
        let cost = |s: &SensedState| -> f64 {
            observe(&self.obs_dofs, &s.state)
                .iter()
                .zip(y)
                .map(|(a, b)| (a - b).powi(2))
                .sum()
        };
        // stations in contact only (with no contact the markers cannot tell the travel)
        let best = path
            .iter()
            .filter(|s| s.n_contacts > 0)
            .min_by(|a, b| cost(a).total_cmp(&cost(b)))
            .ok_or_else(|| {
                Error::Unobservable(format!(
                    "the body never touches the finger up to the travel {:.4e} m (max_travel): \
                     the markers cannot tell where it is",
                    self.opts.max_travel
                ))
            })?;
        Ok(best.clone())
    }

    fn estimate_with(&mut self, ws: &mut Workspace, y: &[f64]) -> Result<ContactEstimate> {
        self.check_frame(y)?;
        let model = Arc::clone(&self.model);
        let mut scene = Scene::new(
            &model,
            self.surface.clone(),
            self.body.clone(),
            &self.unknowns,
        )?;
        let mut work = Work::default();
        let f0 = ws.n_factorizations;
        let mut first_err: Option<Error> = None;
        let mut fit = None;
        let mut cold = false;
        if let Some(w) = self.warm.take() {
            let sens = match w.sens.clone() {
                Some(s) => Ok(s),
                None => scene.sensitivities(ws, &w),
            };
            match sens.and_then(|s| self.fit(&mut scene, ws, w, s, y, &mut work)) {
                Ok(f) => fit = Some(f),
                Err(e) => first_err = Some(e),
            }
        }
        if fit.is_none() {
            cold = true;
            let r = self.cold_start(&mut scene, ws, y, &mut work).and_then(|s| {
                let sens = scene.sensitivities(ws, &s)?;
                self.fit(&mut scene, ws, s, sens, y, &mut work)
            });
            match r {
                Ok(f) => fit = Some(f),
                Err(e) => {
                    // an unobservable set-up outranks a convergence failure in the report
                    let e = match first_err {
                        Some(u @ Error::Unobservable(_))
                            if !matches!(e, Error::Unobservable(_)) =>
                        {
                            u
                        }
                        _ => e,
                    };
                    return Err(e);
                }
            }
        }
        let f = fit.expect("a fit or an early return");
        if let Some(hit) = self
            .self_check
            .as_ref()
            .and_then(|c| c.check(&model, &f.at.state))
        {
            let what = match hit {
                SelfContact::Members { a, b, .. } => {
                    format!("elements {a} and {b} of the finger touch each other")
                }
                SelfContact::BelowBase { node, .. } => format!("node {node} is below the base"),
            };
            return Err(Error::SelfContact(format!(
                "at the estimated travel {:.6e} m {what}: member-to-member contact is not modelled",
                f.at.p[0]
            )));
        }
        let np = self.unknowns.len();
        let (a, _) = normal_equations(&f.jacobian, &f.residuals, np);
        let inv = a
            .cholesky()
            .map(|c| c.inverse())
            .ok_or_else(|| Error::Unobservable("JᵀJ is not positive definite".into()))?;
        let mut state = f.at.state.clone();
        model.complete_state(&mut state);
        let est = ContactEstimate {
            params: f.at.p.clone(),
            unit_covariance: inv.transpose().iter().copied().collect(),
            jacobian: f.jacobian.clone(),
            residuals: f.residuals.clone(),
            state,
            force: f.at.force,
            force_jacobian: (0..2)
                .flat_map(|c| f.sens.dforce.iter().map(move |d| d[c]))
                .collect(),
            n_contacts: f.at.n_contacts,
            iterations: f.iterations,
            newton_iterations: work.newton_iterations,
            forward_solves: work.forward_solves,
            factorizations: ws.n_factorizations - f0,
            negative_eigenvalues: f.at.negative,
            equilibrium_residual: f.at.residual,
            penetration: f.at.penetration,
            rcond: f.rcond,
            cold_start: cold,
            polished: f.at.polished,
            damped_stop: f.damped_stop,
        };
        let mut warm = f.at;
        warm.sens = Some(f.sens);
        self.warm = Some(warm);
        Ok(est)
    }

    /// Estimate from one frame `y` (2·n_obs: u, w per marker [m]), warm-started from the
    /// previous frame. On failure the warm start is forgotten.
    pub fn estimate(&mut self, y: &[f64]) -> Result<ContactEstimate> {
        let model = Arc::clone(&self.model);
        let mut ws = Workspace::new(&model);
        self.estimate_with(&mut ws, y)
    }

    /// Every frame in turn, each warm-started from the one before; `on_frame` gets the frame
    /// index and the wall time of its estimate [s]. Stops at the first failing frame: its
    /// index, the error and the estimates before it.
    #[allow(clippy::type_complexity)]
    pub fn estimate_sequence(
        &mut self,
        frames: &[&[f64]],
        mut on_frame: impl FnMut(usize, f64),
    ) -> std::result::Result<Vec<ContactEstimate>, (usize, Error, Vec<ContactEstimate>)> {
        let model = Arc::clone(&self.model);
        let mut ws = Workspace::new(&model);
        let mut out = Vec::with_capacity(frames.len());
        for (k, y) in frames.iter().enumerate() {
            let t0 = std::time::Instant::now();
            match self.estimate_with(&mut ws, y) {
                Ok(e) => {
                    on_frame(k, t0.elapsed().as_secs_f64());
                    out.push(e);
                }
                Err(e) => return Err((k, e, out)),
            }
        }
        Ok(out)
    }

    /// The forward model alone: the contact state at `p` (travel [, radius]), reached along
    /// the cold path and then continued to `p` (for synthetic observations and checks).
    pub fn forward(&mut self, p: &[f64]) -> Result<SensedState> {
        if p.len() != self.unknowns.len() {
            return Err(invalid(format!(
                "forward: {} unknowns expected, got {}",
                self.unknowns.len(),
                p.len()
            )));
        }
        let model = Arc::clone(&self.model);
        let mut ws = Workspace::new(&model);
        let mut scene = Scene::new(
            &model,
            self.surface.clone(),
            self.body.clone(),
            &self.unknowns,
        )?;
        let mut work = Work::default();
        let opts = self.opts;
        let start = scene.start(&mut ws, &opts, &mut work)?;
        let p0 = scene.nominal(0.0);
        let deep = SensingOptions {
            min_substep: opts.min_substep.min(1e-3),
            ..opts
        };
        let base = ((p[0].abs() / opts.max_travel * opts.cold_steps as f64).ceil() as usize).max(1);
        let mut last = None;
        // equal steps from travel 0; where one fails, the whole path again in halved steps
        for refine in 0..4 {
            let steps = base << refine;
            let mut cur = start.clone();
            let mut failed = None;
            for i in 1..=steps {
                let s = i as f64 / steps as f64;
                let pt: Vec<f64> = (0..p.len()).map(|k| p0[k] + s * (p[k] - p0[k])).collect();
                match scene.advance(&mut ws, &cur, &pt, &deep, &mut work) {
                    Ok(next) => cur = next,
                    Err(e) => {
                        failed = Some(e);
                        break;
                    }
                }
            }
            match failed {
                None => {
                    cur.sens = Some(scene.sensitivities(&mut ws, &cur)?);
                    return Ok(cur);
                }
                Some(e) => last = Some(e),
            }
        }
        Err(last.expect("a failure was recorded"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::shapes::Body;
    use crate::contact::skin::SkinElement;
    use crate::contact::Motion;
    use crate::finray::{self, FinRayParams};

    /// The default finger (4 el/seg), its contact-side skin, back-side markers and a
    /// cylinder of radius `r` at the height of C2 moving along +x.
    fn scene(r: f64) -> (Arc<Model>, Surface, MovingBody, Vec<usize>) {
        let p = FinRayParams::default();
        let mesh = finray::build(&p).unwrap();
        let model = Model::new(mesh.model_spec()).unwrap();
        let nodes = model.nodes().to_vec();
        let scale = nodes.iter().map(|n| n[1]).fold(0.0, f64::max);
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
        skin.sort_by(|a, b| a.0.total_cmp(&b.0));
        let surface = Surface::new(&model, skin.into_iter().map(|s| s.1).collect()).unwrap();
        let c2 = mesh.contact_junctions[2];
        let body = MovingBody {
            body: Body::new(
                Shape::Circle { radius: r },
                Pose {
                    x: -0.0005 - r,
                    y: nodes[c2][1],
                    angle: 0.0,
                },
                0.0,
            )
            .unwrap(),
            motion: Motion {
                dx: 1.0,
                dy: 0.0,
                dangle: 0.0,
            },
            free: None,
        };
        let markers = mesh.back_junctions[1..].to_vec();
        (Arc::new(model), surface, body, markers)
    }

    fn options() -> SensingOptions {
        SensingOptions {
            max_travel: 0.025,
            ..Default::default()
        }
    }

    #[test]
    fn sensitivities_match_central_finite_differences_of_the_contact_solve() {
        let (model, surface, body, markers) = scene(0.010);
        let mut opts = options();
        opts.contact.newton.tol = 1e-12;
        opts.contact.newton.tol_disp = 1e-12;
        let mut ws = Workspace::new(&model);
        let mut scene =
            Scene::new(&model, surface, body, &[Unknown::Travel, Unknown::Radius]).unwrap();
        let mut work = Work::default();
        // the converged state at 12 mm of travel, R = 10 mm
        let mut cur = scene.start(&mut ws, &opts, &mut work).unwrap();
        for i in 1..=12 {
            cur = scene
                .advance(&mut ws, &cur, &[1e-3 * i as f64, 0.010], &opts, &mut work)
                .unwrap();
        }
        assert!(cur.n_contacts >= 1, "contacts {}", cur.n_contacts);
        let sens = scene.sensitivities(&mut ws, &cur).unwrap();
        let obs: Vec<usize> = markers.iter().flat_map(|&m| [3 * m, 3 * m + 1]).collect();
        for (j, h) in [(0usize, 1e-6), (1, 1e-6)] {
            let mut pp = cur.p.clone();
            pp[j] += h;
            let plus = scene.advance(&mut ws, &cur, &pp, &opts, &mut work).unwrap();
            pp[j] -= 2.0 * h;
            let minus = scene.advance(&mut ws, &cur, &pp, &opts, &mut work).unwrap();
            let fd: Vec<f64> = obs
                .iter()
                .map(|&o| (plus.state[o] - minus.state[o]) / (2.0 * h))
                .collect();
            let ex: Vec<f64> = obs.iter().map(|&o| sens.dstate[j][o]).collect();
            let scale = ex.iter().fold(0.0f64, |x, v| x.max(v.abs()));
            let err = fd
                .iter()
                .zip(&ex)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(scale > 0.1, "unknown {j}: markers hardly move ({scale})");
            assert!(
                err <= 1e-6 * scale,
                "unknown {j}: markers max |FD − exact| = {err:.3e}, scale {scale:.3e}"
            );
            for c in 0..2 {
                let fdf = (plus.force[c] - minus.force[c]) / (2.0 * h);
                let fscale = sens.dforce[j][0].hypot(sens.dforce[j][1]);
                assert!(
                    (fdf - sens.dforce[j][c]).abs() <= 1e-6 * fscale,
                    "unknown {j}: dF{c}: FD {fdf:.6e} exact {:.6e}",
                    sens.dforce[j][c]
                );
            }
        }
    }

    #[test]
    fn noise_free_markers_give_back_the_travel_and_the_force() {
        let (model, surface, body, markers) = scene(0.010);
        let mut est =
            ContactEstimator::new(model, surface, body, &markers, false, None, None, options())
                .unwrap();
        let truth = est.forward(&[0.0137]).unwrap();
        let obs: Vec<usize> = markers.iter().flat_map(|&m| [3 * m, 3 * m + 1]).collect();
        let y = observe(&obs, &truth.state);
        let e = est.estimate(&y).unwrap();
        assert!(e.cold_start);
        assert!((e.params[0] - 0.0137).abs() < 1e-9, "{:?}", e.params);
        let fm = truth.force[0].hypot(truth.force[1]);
        let err = (e.force[0] - truth.force[0]).hypot(e.force[1] - truth.force[1]);
        assert!(err < 1e-6 * fm, "force {:?} vs {:?}", e.force, truth.force);
        // the same frame again: warm, one Gauss–Newton check, no Newton iteration
        let e2 = est.estimate(&y).unwrap();
        assert!(!e2.cold_start);
        assert_eq!(e2.iterations, 1);
        assert_eq!(e2.newton_iterations, 0);
    }

    #[test]
    fn a_marker_at_the_base_cannot_tell_the_travel() {
        let (model, surface, body, _) = scene(0.010);
        // a clamped node never moves
        let clamped = (0..model.n_nodes())
            .find(|&n| model.fixed()[3 * n] && model.fixed()[3 * n + 1])
            .unwrap();
        let mut est = ContactEstimator::new(
            model,
            surface,
            body,
            &[clamped],
            false,
            None,
            None,
            options(),
        )
        .unwrap();
        let r = est.estimate(&[0.0, 0.0]);
        assert!(matches!(r, Err(Error::Unobservable(_))), "{r:?}");
    }
}
