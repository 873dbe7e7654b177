//! Contact of a beam model with rigid bodies, followed along a travel parameter t.
//!
//! Each body is either moved along a prescribed path (pose(t) = pose₀ + t · motion) or free
//! (its pose unknown, in equilibrium under the contact forces and a load F₀ + t · Ḟ). Fixed
//! dofs of the structure may move with t too (the finger base carried by a gripper's jaw).
//! Candidates for contact are the surface's nodes and, per element, material skin points
//! inserted where the gap along the skin has an interior minimum that penetrates (a small
//! object between two nodes touches between them). At convergence the exact conditions hold
//! to the tolerances: g ≥ −tol_gap at every candidate (so, by construction of the candidates,
//! along the whole skin to `skin_tol`), λₙ ≥ 0, g·λₙ = 0 (|g| ≤ tol_gap where λₙ > 0), Coulomb
//! friction |λₜ| ≤ μλₙ with stick (slip 0) or slip against the force, and equilibrium of the
//! structure and of every free body to tol · scale. No penalty enters. The Newton iteration
//! and its linear algebra are in [`super::newton`].

pub use super::newton::MultiplierTable;
use super::newton::{Converged, Multipliers, Reference, SkinPoint, Status, StepFailure};
use super::selfcheck::SelfContactCheck;
use super::shapes::{Body, Pose};
use super::skin::{SkinKinematics, Surface};
use crate::control::{NewtonOptions, Workspace};
use crate::error::{Error, Result};
use crate::model::Model;

/// Pose change of a body per metre of travel: (dx, dy) [m/m] and dangle [rad/m].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Motion {
    pub dx: f64,
    pub dy: f64,
    pub dangle: f64,
}

/// The load on a free body: F(t) = `load` + t · `rate`, (Fx [N], Fy [N], M [N·m]) about the
/// body frame's origin, in world axes.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct BodyLoad {
    pub load: [f64; 3],
    pub rate: [f64; 3],
}

/// A rigid body and the path it moves along: pose(t) = pose₀ + t · motion, t the travel [m];
/// or, with `free`, a body whose pose is unknown (`motion` must then be zero).
#[derive(Clone, Debug)]
pub struct MovingBody {
    pub body: Body,
    pub motion: Motion,
    pub free: Option<BodyLoad>,
}

impl MovingBody {
    pub fn pose(&self, t: f64) -> Pose {
        let p = self.body.pose;
        Pose {
            x: p.x + t * self.motion.dx,
            y: p.y + t * self.motion.dy,
            angle: p.angle + t * self.motion.dangle,
        }
    }
}

/// Options of a contact solve.
#[derive(Clone, Copy, Debug)]
pub struct ContactControl {
    /// total travel [m]
    pub travel: f64,
    /// equal travel steps whose ends are always states of the path
    pub steps: usize,
    pub newton: NewtonOptions,
    /// gap tolerance at the contact points, as a fraction of the model size (bounding-box
    /// diagonal): |g| ≤ tol_gap · size where a point carries force, g ≥ −tol_gap · size at
    /// every node and skin point
    pub tol_gap: f64,
    /// largest overlap [m] allowed between contact points (the element's cubic skin against
    /// the body); a deeper interior minimum gets a contact point. 0: 1e-3 of the thinnest
    /// skin thickness (2 × offset), or 1e-6 of the model size if the offsets are 0
    pub skin_tol: f64,
    /// smallest sub-step, as a fraction of one step, before the solve gives up
    pub min_step: f64,
    /// most converged states stored (a bound on the work)
    pub max_states: usize,
    /// largest node displacement per unit of travel in one step: a step that moves a node
    /// farther is a jump (Newton carried the skin across a body, or the path snapped) and is
    /// cut; at the smallest step the solve stops
    pub max_jump: f64,
    /// If positive: end the path (as a success) at the first state after the start where the
    /// grasp lets go: every loaded contact point slides, |λₜ| ≥ (1 − `stop_at_slip`) μ λₙ, or
    /// the tangent has more negative eigenvalues than at the start (a limit point passed).
    /// The hold-force search needs the path only up to there. 0: off
    pub stop_at_slip: f64,
}

impl Default for ContactControl {
    fn default() -> Self {
        Self {
            travel: 0.0,
            steps: 10,
            newton: NewtonOptions::default(),
            tol_gap: 1e-9,
            skin_tol: 0.0,
            min_step: 1e-6,
            max_states: 100_000,
            max_jump: 20.0,
            stop_at_slip: 0.0,
        }
    }
}

impl ContactControl {
    pub fn validate(&self) -> Result<()> {
        self.newton.validate()?;
        let bad = |m: String| Err(Error::InvalidOption(m));
        if !(self.travel.is_finite() && self.travel >= 0.0) {
            return bad(format!(
                "travel must be finite and >= 0, got {}",
                self.travel
            ));
        }
        if self.steps == 0 || self.steps > 1_000_000 {
            return bad(format!("steps must be in 1..=1e6, got {}", self.steps));
        }
        if !(self.tol_gap > 0.0 && self.tol_gap < 1e-2) {
            return bad(format!(
                "tol_gap must be in (0, 0.01), got {}",
                self.tol_gap
            ));
        }
        if !(self.skin_tol.is_finite() && self.skin_tol >= 0.0) {
            return bad(format!(
                "skin_tol must be finite and >= 0, got {}",
                self.skin_tol
            ));
        }
        if !(self.min_step > 0.0 && self.min_step <= 1.0) {
            return bad(format!("min_step must be in (0, 1], got {}", self.min_step));
        }
        if !(self.max_jump > 0.0) {
            return bad(format!("max_jump must be > 0, got {}", self.max_jump));
        }
        if !(self.stop_at_slip.is_finite() && (0.0..1.0).contains(&self.stop_at_slip)) {
            return bad(format!(
                "stop_at_slip must be in [0, 1), got {}",
                self.stop_at_slip
            ));
        }
        if self.max_states < 2 {
            return bad("max_states must be at least 2".into());
        }
        Ok(())
    }
}

/// One active contact point of a converged state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactPoint {
    pub body: usize,
    /// model element whose skin touches
    pub element: usize,
    /// the surface node, if the point is one
    pub node: Option<usize>,
    /// position along the element, 0..1 from its node 1
    pub xi: f64,
    /// arc length along the surface's undeformed centerline [m]
    pub s: f64,
    /// current position of the skin point [m]
    pub position: [f64; 2],
    /// unit normal of the body at the point (pointing from the body to the finger)
    pub normal: [f64; 2],
    /// unit tangent of the body at the point (the normal turned a quarter counter-clockwise)
    pub tangent: [f64; 2],
    /// normal contact force [N] (≥ 0)
    pub force: f64,
    /// tangential (friction) force [N] along the slip's direction of measure (|·| ≤ μ·force)
    pub tangential_force: f64,
    /// the contact force on the structure [N], world axes
    pub force_vector: [f64; 2],
    /// slip of the point along the body during the step that ended here [m]
    pub slip: f64,
    /// does the point stick (friction below its bound, no slip)?
    pub sticking: bool,
    /// gap [m] (|gap| ≤ tolerance)
    pub gap: f64,
}

/// The converged path of a contact solve.
#[derive(Clone, Debug, Default)]
pub struct ContactPath {
    /// travel [m] of each converged state (the first is 0)
    pub travel: Vec<f64>,
    /// global state (3n) of each converged state
    pub states: Vec<Vec<f64>>,
    pub iterations: Vec<usize>,
    /// relative equilibrium residual of each state
    pub residuals: Vec<f64>,
    /// largest penetration max(0, −g) over all candidates [m]
    pub penetrations: Vec<f64>,
    /// negative eigenvalues of the tangent on the active constraints' tangent space
    pub negative_eigenvalues: Vec<usize>,
    /// active contact points of each state
    pub contacts: Vec<Vec<ContactPoint>>,
    /// support reactions (3n, zero at free dofs) of each state
    pub reactions: Vec<Vec<f64>>,
    /// smallest gap to each body at each state [m] (over all candidates; may be +inf)
    pub min_gaps: Vec<Vec<f64>>,
    /// pose (x, y, angle) of each body at each state
    pub poses: Vec<Vec<[f64; 3]>>,
    /// force and moment (Fx, Fy, M about the body frame's origin) the structure exerts on
    /// each body at each state [N, N, N·m]
    pub wrenches: Vec<Vec<[f64; 3]>>,
    /// the multipliers of the last state (see [`ContactProblem::with_start`]): per (body,
    /// surface node) (λₙ, λₜ, state) and per skin point (body, surface element, ξ, λₙ, λₜ,
    /// state)
    pub final_multipliers: MultiplierTable,
    pub n_iterations: usize,
    pub n_factorizations: usize,
    pub n_cuts: usize,
}

/// A failed contact solve: the error and the converged path so far.
#[derive(Debug)]
pub struct ContactFailure {
    pub error: Error,
    pub path: ContactPath,
}

/// The scene of a contact solve on one model.
pub struct ContactProblem<'m> {
    pub(super) model: &'m Model,
    pub(super) surface: Surface,
    pub(super) kins: Vec<SkinKinematics>,
    pub(super) bodies: Vec<MovingBody>,
    /// index of each free body among the free bodies
    pub(super) free_slot: Vec<Option<usize>>,
    /// the contact-stiffness scale r of the active-set tests [N/m]
    pub(super) r: f64,
    /// the reference stiffness of a free body's pose rows in the dense solve [N/m]
    pub(super) r_pose: f64,
    /// members touching each other end the path (None: not checked)
    self_check: Option<SelfContactCheck>,
    /// fixed dofs that move with the travel: (dof, value per unit travel)
    prescribed: Vec<(usize, f64)>,
    /// the state to start from (default: the undeformed one) and its multipliers
    start: Option<(Vec<f64>, Option<Multipliers>)>,
    /// are skin points kept at the foot of their element's gap (closest-point contact for
    /// frictionless bodies and sliding points)? Off for a step retried with material points
    pub(super) closest_point: std::sync::atomic::AtomicBool,
}

impl<'m> ContactProblem<'m> {
    pub fn new(model: &'m Model, surface: Surface, bodies: Vec<MovingBody>) -> Result<Self> {
        if bodies.is_empty() {
            return Err(Error::InvalidInput(
                "a contact solve needs at least one body".into(),
            ));
        }
        for (b, mb) in bodies.iter().enumerate() {
            mb.body.shape.validate()?;
            let m = mb.motion;
            if !(m.dx.is_finite() && m.dy.is_finite() && m.dangle.is_finite()) {
                return Err(Error::InvalidInput(format!(
                    "motion of body {b} is not finite"
                )));
            }
            if let Some(fl) = &mb.free {
                if fl.load.iter().chain(&fl.rate).any(|v| !v.is_finite()) {
                    return Err(Error::InvalidInput(format!(
                        "load of free body {b} is not finite"
                    )));
                }
                if m != Motion::default() {
                    return Err(Error::InvalidInput(format!(
                        "body {b} is free (its pose is unknown) and cannot also have a motion"
                    )));
                }
            }
        }
        let mut n_free = 0;
        let free_slot = bodies
            .iter()
            .map(|mb| {
                mb.free.map(|_| {
                    n_free += 1;
                    n_free - 1
                })
            })
            .collect();
        let kins = surface
            .elements
            .iter()
            .map(|se| SkinKinematics::new(model, se))
            .collect();
        // The softest skin element's bending stiffness 12 EI / L³. Not the stiffest element
        // of the model: a joint model's rigid zones (short elements 1e3 times stiffer) make
        // that 1e5 times larger, and r times the gap error of a Newton iterate (1e-9 m) then
        // outweighs the contact forces in the active-set test, which cycles.
        let els = model.elements();
        let r = surface
            .elements
            .iter()
            .map(|se| {
                let e = &els[se.element];
                12.0 * e.section.ei / e.geometry.l0.powi(3)
            })
            .fold(f64::INFINITY, f64::min);
        // the floor of the free bodies' pose rows in the dense solve: the stiffest element
        let r_pose = model
            .elements()
            .iter()
            .map(|e| 12.0 * e.section.ei / e.geometry.l0.powi(3))
            .fold(0.0, f64::max);
        Ok(Self {
            model,
            surface,
            kins,
            bodies,
            free_slot,
            r,
            r_pose,
            self_check: None,
            prescribed: Vec::new(),
            start: None,
            closest_point: std::sync::atomic::AtomicBool::new(true),
        })
    }

    /// Move fixed dofs with the travel: each (dof, rate) takes the value start + t · rate [m
    /// or rad per unit travel]. Every dof must be a fixed (supported) one.
    pub fn with_prescribed_motion(mut self, dofs: Vec<(usize, f64)>) -> Result<Self> {
        for &(d, rate) in &dofs {
            if d >= self.model.n_dofs() || !self.model.fixed()[d] {
                return Err(Error::InvalidInput(format!(
                    "prescribed motion: dof {d} is not a supported dof of the model"
                )));
            }
            if !rate.is_finite() {
                return Err(Error::InvalidInput(format!(
                    "prescribed motion of dof {d} is not finite"
                )));
            }
        }
        self.prescribed = dofs;
        Ok(self)
    }

    /// Start from a given state (3n, e.g. the last state of an earlier solve) instead of the
    /// undeformed one, with that solve's final multipliers (`ContactPath::final_multipliers`,
    /// as [`ContactPath`] tables) if known. It must be an equilibrium state with the bodies at
    /// their given poses (the first step re-converges it and fails if it is not close to one).
    pub fn with_start(
        mut self,
        state: Vec<f64>,
        multipliers: Option<MultiplierTable>,
    ) -> Result<Self> {
        self.model.check_state(&state)?;
        let lam = match multipliers {
            Some((nodes, points)) => Some(
                Multipliers::from_table(
                    self.bodies.len(),
                    self.surface.nodes.len(),
                    self.surface.elements.len(),
                    &nodes,
                    &points,
                )
                .ok_or_else(|| {
                    Error::InvalidInput(
                        "start: the multipliers do not belong to this contact problem".into(),
                    )
                })?,
            ),
            None => None,
        };
        self.start = Some((state, lam));
        Ok(self)
    }

    pub(super) fn n_free_bodies(&self) -> usize {
        self.free_slot.iter().filter(|s| s.is_some()).count()
    }

    /// The load on body `b` at travel `t` (zero for a body on a prescribed path).
    pub(super) fn body_load(&self, b: usize, t: f64) -> [f64; 3] {
        match &self.bodies[b].free {
            Some(fl) => [0, 1, 2].map(|j| fl.load[j] + t * fl.rate[j]),
            None => [0.0; 3],
        }
    }

    /// Check every converged state for self-contact (members touching, nodes below the base
    /// plane y = `base`). A step whose state touches is cut (a large step can jump across
    /// the path onto a folded-through state); touching at the smallest step ends the path
    /// with [`Error::SelfContact`].
    pub fn with_self_contact_check(mut self, thickness: &[f64], base: Option<f64>) -> Result<Self> {
        if thickness.len() != self.model.n_elements()
            || thickness.iter().any(|h| !(h.is_finite() && *h >= 0.0))
        {
            return Err(Error::InvalidInput(format!(
                "self-contact check: thickness needs {} finite values >= 0",
                self.model.n_elements()
            )));
        }
        self.self_check = Some(SelfContactCheck::new(self.model, thickness, base));
        Ok(self)
    }

    /// A lower bound of the skin's gap to body `b` at model node `node` [m]: the body's
    /// distance to the node's current position less the skin offset `offset` (the skin point
    /// at an element's end lies `offset` from its node, and φ is 1-Lipschitz). Cheap: no
    /// skin kinematics; it screens out the far nodes before their exact gaps are evaluated.
    pub(super) fn node_gap_bound(
        &self,
        b: usize,
        node: usize,
        offset: f64,
        state: &[f64],
        poses: &[Pose],
    ) -> f64 {
        let x0 = self.model.nodes()[node];
        let x = [x0[0] + state[3 * node], x0[1] + state[3 * node + 1]];
        self.bodies[b].body.distance_at(&poses[b], x).phi - offset
    }

    pub(super) fn element_free(&self, k: usize) -> [usize; 6] {
        self.model
            .element_free_index(self.surface.elements[k].element)
    }

    pub(super) fn element_dofs(&self, k: usize, state: &[f64]) -> [f64; 6] {
        self.model
            .element_dofs(self.surface.elements[k].element, state)
    }

    /// The deepest interior minimum of the gap along each surface element's skin, per body,
    /// where it lies below `depth` (negative: a penetration): (body, surface element, ξ, gap).
    fn interior_penetrations(
        &self,
        state: &[f64],
        poses: &[Pose],
        depth: f64,
    ) -> Vec<(usize, usize, f64, f64)> {
        let mut out = Vec::new();
        let els = self.model.elements();
        for (b, mb) in self.bodies.iter().enumerate() {
            let pose = poses[b];
            for k in 0..self.surface.elements.len() {
                let p = self.element_dofs(k, state);
                let kin = &self.kins[k];
                let el = &els[self.surface.elements[k].element];
                let l0 = el.geometry.l0;
                // φ is 1-Lipschitz and a skin point moves less than ~1.5 L0 along the element:
                // an element whose end gaps both exceed that has no closer interior point.
                // (The nodes' bounds first: they screen out the far elements without the skin
                // kinematics; an element they keep gets the exact test.)
                let reach = 1.5 * l0 + kin.offset;
                let bounds = el
                    .nodes
                    .map(|n| self.node_gap_bound(b, n, kin.offset, state, poses));
                if bounds[0].min(bounds[1]) > reach {
                    continue;
                }
                let ends = [0.0, 1.0].map(|xi| kin.gap_along(&p, xi, &mb.body, &pose).v);
                if ends[0].min(ends[1]) > reach {
                    continue;
                }
                let Some((xi, g)) = kin.interior_minimum(&p, &mb.body, &pose) else {
                    continue;
                };
                if g < depth {
                    out.push((b, k, xi, g));
                }
            }
        }
        out
    }

    /// One converged state at travel `t`: Newton with the current skin points, then a
    /// search along every element's skin; where an interior minimum of the gap penetrates by
    /// more than the allowed overlap a material point is inserted there and Newton resumes.
    /// Points that carried no force at the start of the step are dropped first.
    /// One converged state at travel `t` ([`Self::settle_with`]): with closest-point contact
    /// first; where that fails, the step is retried from the same start with material skin
    /// points placed after each Newton solve (a skin lying on a curved body over a whole
    /// element dips at several shallow minima, between which a closest point can jump).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn settle(
        &self,
        ws: &mut Workspace,
        state: &mut [f64],
        poses: &mut [Pose],
        lam: &mut Multipliers,
        reference: &Reference,
        t: f64,
        ctl: &ContactControl,
    ) -> std::result::Result<Converged, StepFailure> {
        let (state0, poses0, lam0) = (state.to_vec(), poses.to_vec(), lam.clone());
        self.closest_point
            .store(true, std::sync::atomic::Ordering::Relaxed);
        let first = self.settle_with(ws, state, poses, lam, reference, t, ctl);
        match first {
            Err(StepFailure::Supported { .. } | StepFailure::Unheld { .. }) | Ok(_) => first,
            Err(_) => {
                state.copy_from_slice(&state0);
                poses.copy_from_slice(&poses0);
                *lam = lam0;
                // (keeping material points for the rest of the path after a failure was
                // tried: on the long wrapped press it cut the steps ten times as often)
                self.closest_point
                    .store(false, std::sync::atomic::Ordering::Relaxed);
                let second = self.settle_with(ws, state, poses, lam, reference, t, ctl);
                self.closest_point
                    .store(true, std::sync::atomic::Ordering::Relaxed);
                // the first failure names the step's trouble if the retry fails too
                second.or(first)
            }
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn settle_with(
        &self,
        ws: &mut Workspace,
        state: &mut [f64],
        poses: &mut [Pose],
        lam: &mut Multipliers,
        reference: &Reference,
        t: f64,
        ctl: &ContactControl,
    ) -> std::result::Result<Converged, StepFailure> {
        const MAX_ROUNDS: usize = 20;
        lam.points.retain(|p| p.lambda[0] > 0.0);
        for p in lam.points.iter_mut() {
            p.reversals = 0;
            p.last_move = 0.0;
        }
        let skin_tol = self.skin_tol(ctl);
        let mut iterations = 0;
        for _ in 0..MAX_ROUNDS {
            let mut c = self.newton(
                ws,
                state,
                poses,
                lam,
                reference,
                t,
                &ctl.newton,
                ctl.tol_gap,
            )?;
            iterations += c.iterations;
            let deep = self.interior_penetrations(state, poses, -skin_tol);
            if deep.is_empty() {
                // the overlap between the points, reported with the state
                for (_, _, _, g) in self.interior_penetrations(state, poses, 0.0) {
                    c.penetration = c.penetration.max(-g);
                }
                c.iterations = iterations;
                return Ok(c);
            }
            for (body, k, xi, _) in deep {
                // The nearest point of the element (within 0.15 of its length) moves halfway
                // to the minimum, keeping its force; else a new point is inserted there. The
                // point's own force moves the minimum: the map from a point to the minimum it
                // leaves has slope near −1 (pushing at ξ bends the skin so that the lowest
                // point jumps to the other side), so a full move oscillates and the half
                // move, an averaged fixed-point iteration, settles at once. A skin wrapped on
                // a body within one element dips on both sides of a point: two points.
                let nearest = lam
                    .points
                    .iter_mut()
                    .filter(|sp| sp.body == body && sp.k == k)
                    .min_by(|a, b| (a.xi - xi).abs().total_cmp(&(b.xi - xi).abs()));
                match nearest {
                    Some(sp) if (sp.xi - xi).abs() < 0.15 => sp.xi = 0.5 * (sp.xi + xi),
                    _ => lam
                        .points
                        .push(SkinPoint::new(body, k, xi, [0.0, 0.0], Status::Stick)),
                }
            }
        }
        Err(StepFailure::Penetration)
    }

    /// The allowed overlap between contact points [m] (see [`ContactControl::skin_tol`]).
    fn skin_tol(&self, ctl: &ContactControl) -> f64 {
        if ctl.skin_tol > 0.0 {
            return ctl.skin_tol;
        }
        let thinnest = self
            .surface
            .elements
            .iter()
            .map(|se| 2.0 * se.offset)
            .filter(|&h| h > 0.0)
            .fold(f64::INFINITY, f64::min);
        if thinnest.is_finite() {
            1e-3 * thinnest
        } else {
            1e-6 * self.model.size()
        }
    }

    /// The poses of the bodies at travel `t`: prescribed ones on their paths, free ones at
    /// `free` (their current unknowns).
    fn poses_at(&self, t: f64, free: &[Pose]) -> Vec<Pose> {
        self.bodies
            .iter()
            .enumerate()
            .map(|(b, mb)| match self.free_slot[b] {
                Some(_) => free[b],
                None => mb.pose(t),
            })
            .collect()
    }

    /// Set the prescribed fixed dofs of `state` to their values at travel `t`.
    fn apply_prescribed(&self, state: &mut [f64], start: &[f64], t: f64) {
        for &(d, rate) in &self.prescribed {
            state[d] = start[d] + t * rate;
        }
    }

    /// Follow the travel from 0 to `ctl.travel`, in `ctl.steps` equal steps (cut in halves
    /// where Newton fails, grown back after easy steps).
    pub fn solve(
        &self,
        ctl: &ContactControl,
    ) -> std::result::Result<ContactPath, Box<ContactFailure>> {
        let fail = |error: Error, path: ContactPath| Err(Box::new(ContactFailure { error, path }));
        if let Err(e) = ctl.validate() {
            return fail(e, ContactPath::default());
        }
        let model = self.model;
        self.closest_point
            .store(true, std::sync::atomic::Ordering::Relaxed);
        let mut ws = Workspace::new(model);
        let mut path = ContactPath::default();
        let (start, lam0) = self
            .start
            .clone()
            .unwrap_or_else(|| (vec![0.0; model.n_dofs()], None));
        let mut state = start.clone();
        let initial: Vec<Pose> = self.bodies.iter().map(|mb| mb.body.pose).collect();
        let mut poses = self.poses_at(0.0, &initial);
        let mut lam =
            lam0.unwrap_or_else(|| Multipliers::new(self.bodies.len(), self.surface.nodes.len()));
        // the start: no body may overlap the skin (at a node or between nodes)
        let gap_tol = ctl.tol_gap * model.size();
        let reference_state = state.clone();
        let reference_poses = poses.clone();
        let reference = Reference {
            state: &reference_state,
            poses: &reference_poses,
        };
        let mut overlaps: Vec<(usize, usize, f64)> = self
            .candidates(&state, &poses, &reference, &lam)
            .list
            .iter()
            .map(|c| (c.body, c.k, c.gap.v))
            .collect();
        // between the nodes the overlap allowed is that between contact points (skin_tol)
        let skin_tol = self.skin_tol(ctl).max(gap_tol);
        overlaps.extend(
            self.interior_penetrations(&state, &poses, -skin_tol)
                .into_iter()
                .map(|(b, k, _, g)| (b, k, g + skin_tol - gap_tol)),
        );
        if let Some(&(body, k, gap)) = overlaps
            .iter()
            .filter(|c| c.2 < -gap_tol)
            .min_by(|a, b| a.2.total_cmp(&b.2))
        {
            let el = self.surface.elements[k].element;
            return fail(
                Error::Contact(format!(
                    "body {body} overlaps the skin of element {el} by {:.4e} m at the start \
                     (travel 0): move it out of the finger before the solve",
                    -gap
                )),
                path,
            );
        }
        let step0 = ctl.travel / ctl.steps as f64;
        let first = self.settle(
            &mut ws, &mut state, &mut poses, &mut lam, &reference, 0.0, ctl,
        );
        match first {
            Ok(c) => {
                record(&mut path, 0.0, &state, &poses, c);
                path.final_multipliers = lam.to_table();
            }
            Err(e) => return fail(self.step_error(e, 0.0, 0.0, 0.0), path),
        }
        let mut t = 0.0;
        // the converged state before the last one (travel, state, poses): the predictor's
        let mut previous: Option<(f64, Vec<f64>, Vec<Pose>)> = None;
        let mut h = step0;
        let mut station = 1usize;
        while station <= ctl.steps && step0 > 0.0 {
            if path.states.len() >= ctl.max_states {
                return fail(
                    Error::Convergence(format!(
                        "the path reached max_states = {} converged states at travel {t:.6e}",
                        ctl.max_states
                    )),
                    path,
                );
            }
            let target = station as f64 * step0;
            let t_new = if t + h >= target * (1.0 - 1e-12) {
                target
            } else {
                t + h
            };
            // secant predictor: the last step's change, scaled to this one (the first
            // iterate then starts near the path instead of with the body a whole step deep
            // in the skin). Not with free bodies: a frictionless one is in neutral
            // equilibrium along the skin until it carries force, and its extrapolated pose
            // sends the first iterates astray
            let mut trial = state.clone();
            let mut free_poses = poses.clone();
            if let (Some((t_prev, prev_state, prev_poses)), 0) = (&previous, self.n_free_bodies()) {
                let w = (t_new - t) / (t - t_prev);
                for (x, (&a, &b)) in trial.iter_mut().zip(state.iter().zip(prev_state)) {
                    *x += w * (a - b);
                }
                for (p, (a, b)) in free_poses.iter_mut().zip(poses.iter().zip(prev_poses)) {
                    p.x += w * (a.x - b.x);
                    p.y += w * (a.y - b.y);
                    p.angle += w * (a.angle - b.angle);
                }
                model.complete_state(&mut trial);
            }
            self.apply_prescribed(&mut trial, &start, t_new);
            let mut trial_poses = self.poses_at(t_new, &free_poses);
            let saved = lam.clone();
            let reference = Reference {
                state: &state,
                poses: &poses,
            };
            let mut outcome = self.settle(
                &mut ws,
                &mut trial,
                &mut trial_poses,
                &mut lam,
                &reference,
                t_new,
                ctl,
            );
            if outcome.is_ok() {
                let moved = (0..model.n_nodes())
                    .map(|n| {
                        (trial[3 * n] - state[3 * n]).hypot(trial[3 * n + 1] - state[3 * n + 1])
                    })
                    .chain(
                        poses
                            .iter()
                            .zip(&trial_poses)
                            .map(|(a, b)| (a.x - b.x).hypot(a.y - b.y)),
                    )
                    .fold(0.0, f64::max);
                let ratio = moved / (t_new - t);
                if let Some(hit) = self
                    .self_check
                    .as_ref()
                    .and_then(|c| c.check(model, &trial))
                {
                    outcome = Err(StepFailure::SelfContact(hit));
                } else if ratio > ctl.max_jump {
                    outcome = Err(StepFailure::Jumped(ratio));
                }
            }
            match outcome {
                Ok(c) => {
                    let its = c.iterations;
                    path.n_iterations += its;
                    record(&mut path, t_new, &trial, &trial_poses, c);
                    path.final_multipliers = lam.to_table();
                    previous = Some((t, std::mem::replace(&mut state, trial), poses.clone()));
                    poses = trial_poses;
                    if t_new == target {
                        station += 1;
                    }
                    t = t_new;
                    // an easy step (a quarter of the iteration limit) grows the next one back
                    // toward the nominal step
                    if its <= (ctl.newton.max_iter / 4).max(4) {
                        h = (h * 1.5).min(step0);
                    }
                    if ctl.stop_at_slip > 0.0 && self.lets_go(&path, ctl.stop_at_slip) {
                        break;
                    }
                }
                Err(e) => {
                    lam = saved;
                    path.n_cuts += 1;
                    h = 0.5 * (t_new - t);
                    if h < ctl.min_step * step0 {
                        path.n_factorizations = ws.n_factorizations;
                        return fail(self.step_error(e, t, t_new, t_new - t), path);
                    }
                }
            }
        }
        path.n_factorizations = ws.n_factorizations;
        Ok(path)
    }

    /// Does the last state of `path` let the grasp go (see [`ContactControl::stop_at_slip`]):
    /// more negative eigenvalues than the first state, or every loaded contact point at its
    /// friction bound to the relative `rtol` (a frictionless point counts as sliding)?
    fn lets_go(&self, path: &ContactPath, rtol: f64) -> bool {
        let (Some(&neg), Some(&neg0)) = (
            path.negative_eigenvalues.last(),
            path.negative_eigenvalues.first(),
        ) else {
            return false;
        };
        if neg > neg0 {
            return true;
        }
        let points = path.contacts.last().map_or(&[][..], |c| &c[..]);
        let mut loaded = points.iter().filter(|p| p.force > 0.0).peekable();
        loaded.peek().is_some()
            && loaded.all(|p| {
                let mu = self.bodies[p.body].body.friction;
                p.tangential_force.abs() >= (1.0 - rtol) * mu * p.force
            })
    }

    /// The error a step that failed at its smallest size ends the path with.
    fn step_error(&self, e: StepFailure, t: f64, t_new: f64, h: f64) -> Error {
        match e {
            StepFailure::Supported { .. } | StepFailure::Unheld { .. } => {
                Error::Contact(format!("at travel {t_new:.6e}: {e}"))
            }
            StepFailure::SelfContact(_) => Error::SelfContact(format!(
                "at travel {t_new:.6e} (last state without it: {t:.6e}): {e}"
            )),
            _ if t_new == 0.0 => Error::Convergence(format!("at travel 0: {e}")),
            _ => Error::Convergence(format!(
                "the contact step from travel {t:.6e} to {t_new:.6e} did not converge even \
                 when cut to {h:.3e}: {e}"
            )),
        }
    }
}

fn record(path: &mut ContactPath, t: f64, state: &[f64], poses: &[Pose], c: Converged) {
    let mut wrenches = vec![[0.0; 3]; poses.len()];
    for p in &c.contacts {
        let w = &mut wrenches[p.body];
        let o = poses[p.body];
        let f = [-p.force_vector[0], -p.force_vector[1]];
        w[0] += f[0];
        w[1] += f[1];
        w[2] += (p.position[0] - o.x) * f[1] - (p.position[1] - o.y) * f[0];
    }
    path.travel.push(t);
    path.states.push(state.to_vec());
    path.iterations.push(c.iterations);
    path.residuals.push(c.residual);
    path.penetrations.push(c.penetration);
    path.negative_eigenvalues.push(c.negative);
    path.contacts.push(c.contacts);
    path.reactions.push(c.reactions);
    path.min_gaps.push(c.min_gaps);
    path.poses
        .push(poses.iter().map(|p| [p.x, p.y, p.angle]).collect());
    path.wrenches.push(wrenches);
}
