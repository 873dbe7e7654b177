//! Frictionless contact of a beam model with rigid bodies moved along prescribed paths.
//!
//! Unknowns: the free dofs u and one multiplier λ ≥ 0 (the contact force [N]) per candidate
//! point. Candidates are the surface's nodes and, per element, the interior minimum of the
//! gap along its skin (a small object between two nodes touches between them). At
//! convergence the exact conditions hold to the tolerances: g ≥ −tol_gap at every candidate
//! (so, by construction of the candidates, along the whole skin), λ ≥ 0, g·λ = 0 (|g| ≤
//! tol_gap where λ > 0) and equilibrium ‖F_int − Σ λ ∇g‖ ≤ tol · scale. No penalty enters.
//!
//! Method: the primal–dual active set strategy, i.e. semismooth Newton on the complementarity
//! function λ − max(0, λ − r g) (Hintermüller, Ito & Kunisch, SIAM J. Optim. 13 (2003) 865;
//! Hüeber, Stadler & Wohlmuth, SIAM J. Sci. Comput. 30 (2008) 572): each iteration takes the
//! active set A = {λ − r g > 0} and solves the Newton system of equilibrium with g = 0 on A,
//!
//! ```text
//!   [ K_T  −Gᵀ ] [Δu]   [ −R  ]        K_T = K − Σ_A λ ∇²g,  G = ∇g (rows of A)
//!   [  G    0  ] [Δλ] = [ −g_A ]
//! ```
//!
//! by the Schur complement on the structure's own sparse LDLᵀ: S = G K_T⁻¹ Gᵀ (|A| × |A|,
//! dense, small), S Δλ = G K_T⁻¹ R − g_A, Δu = −K_T⁻¹ R + K_T⁻¹ Gᵀ Δλ. The tangent keeps the
//! model's sparsity pattern and symbolic factorization, and the stability of the constrained
//! state follows from the two inertias (Haynsworth): the number of negative eigenvalues of
//! K_T on the tangent space of the active constraints is n₋(K_T) − n₋(S).

use nalgebra::{DMatrix, DVector, SymmetricEigen};

use super::selfcheck::{SelfContact, SelfContactCheck};
use super::shapes::{Body, Pose};
use super::skin::{SkinKinematics, Surface};
use crate::assembly::{assemble, NO_SLOT};
use crate::control::{NewtonOptions, Workspace};
use crate::error::{Error, Result};
use crate::linalg::FactorError;
use crate::model::{Model, NOT_FREE};

/// Pose change of a body per metre of travel: (dx, dy) [m/m] and dangle [rad/m].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Motion {
    pub dx: f64,
    pub dy: f64,
    pub dangle: f64,
}

/// A rigid body and the path it moves along: pose(t) = pose₀ + t · motion, t the travel [m].
#[derive(Clone, Debug)]
pub struct MovingBody {
    pub body: Body,
    pub motion: Motion,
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
    /// normal contact force [N] (≥ 0)
    pub force: f64,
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

/// Where a candidate sits: a surface node (index into `Surface::nodes`), or an inserted
/// material point of an element's skin (index into `Multipliers::points`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Site {
    Node(usize),
    Point(usize),
}

/// A material point of a surface element's skin at which contact is enforced, inserted where
/// the skin's gap has an interior minimum that penetrates the body.
#[derive(Clone, Copy, Debug)]
struct SkinPoint {
    body: usize,
    /// surface element index
    k: usize,
    xi: f64,
    lambda: f64,
}

#[derive(Clone, Copy, Debug)]
struct Candidate {
    body: usize,
    site: Site,
    /// surface element index and ξ of the point
    k: usize,
    xi: f64,
    gap: f64,
    /// ∇g and the reduced ∇²g with respect to the element's six dofs
    grad: [f64; 6],
    hess: [[f64; 6]; 6],
    /// free index of each of the element's dofs (NOT_FREE if fixed)
    free: [usize; 6],
}

/// The candidates at one state and the smallest gap to each body.
struct Candidates {
    list: Vec<Candidate>,
    min_gaps: Vec<f64>,
}

/// The multipliers (contact forces [N]) of every (body, surface node) and of the inserted
/// skin points; they persist across iterations and steps.
#[derive(Clone)]
struct Multipliers {
    n_nodes: usize,
    nodes: Vec<f64>,
    points: Vec<SkinPoint>,
}

impl Multipliers {
    fn new(n_bodies: usize, n_nodes: usize) -> Self {
        Self {
            n_nodes,
            nodes: vec![0.0; n_bodies * n_nodes],
            points: Vec::new(),
        }
    }
    fn get(&self, body: usize, site: Site) -> f64 {
        match site {
            Site::Node(j) => self.nodes[body * self.n_nodes + j],
            Site::Point(i) => self.points[i].lambda,
        }
    }
    fn set(&mut self, body: usize, site: Site, v: f64) {
        match site {
            Site::Node(j) => self.nodes[body * self.n_nodes + j] = v,
            Site::Point(i) => self.points[i].lambda = v,
        }
    }
    fn all_finite(&self) -> bool {
        self.nodes.iter().all(|v| v.is_finite()) && self.points.iter().all(|p| p.lambda.is_finite())
    }
}

/// The scene of a contact solve on one model.
pub struct ContactProblem<'m> {
    model: &'m Model,
    surface: Surface,
    kins: Vec<SkinKinematics>,
    bodies: Vec<MovingBody>,
    /// the contact-stiffness scale r of the active-set test [N/m]
    r: f64,
    /// members touching each other end the path (None: not checked)
    self_check: Option<SelfContactCheck>,
}

/// Largest Newton correction applied in one iteration (translations / model size, rad).
const MAX_CORRECTION: f64 = 0.02;

/// Why one Newton solve at a fixed pose failed.
#[derive(Clone, Debug)]
enum StepFailure {
    Iterations(f64),
    Diverged(f64),
    NotFinite,
    Singular,
    Cycling,
    /// a body presses on a point whose dofs are all supported
    Supported {
        node: usize,
        gap: f64,
    },
    /// the skin kept penetrating between its contact points by more than the allowed overlap
    /// while the points were moved
    Penetration,
    /// the converged state has members touching each other
    SelfContact(SelfContact),
    /// the step moved a node this many times the travel
    Jumped(f64),
}

impl std::fmt::Display for StepFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Iterations(r) => write!(f, "iteration limit reached (relative residual {r:.3e})"),
            Self::Diverged(r) => write!(f, "iterations diverged (relative residual {r:.3e})"),
            Self::NotFinite => write!(f, "a non-finite value appeared"),
            Self::Singular => write!(f, "the tangent became singular"),
            Self::Cycling => write!(f, "the active contact set kept changing (cycling)"),
            Self::SelfContact(SelfContact::Members { a, b, distance, allowed }) => write!(
                f,
                "the finger touches itself: elements {a} and {b} are {distance:.4e} m apart, \
                 closer than their skins allow ({allowed:.4e} m); member-to-member contact is \
                 not modelled"
            ),
            Self::SelfContact(SelfContact::BelowBase { node, depth }) => write!(
                f,
                "node {node} lies {depth:.4e} m below the base plane"
            ),
            Self::Jumped(r) => write!(
                f,
                "a node moved {r:.3e} times the travel in one step (max_jump): the path jumps \
                 there (the skin carried across a body, or a snap of the finger)"
            ),
            Self::Penetration => write!(
                f,
                "the skin kept penetrating a body between its contact points (skin_tol) \
                 while the points were moved"
            ),
            Self::Supported { node, gap } => write!(
                f,
                "a body penetrates the skin at supported node {node} by {:.3e} m, which cannot move",
                -gap
            ),
        }
    }
}

/// The result of one converged Newton solve.
struct Converged {
    iterations: usize,
    residual: f64,
    negative: usize,
    penetration: f64,
    contacts: Vec<ContactPoint>,
    reactions: Vec<f64>,
    min_gaps: Vec<f64>,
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
            if mb.body.friction != 0.0 {
                return Err(Error::InvalidInput(format!(
                    "body {b} has friction {}: frictional contact is not implemented yet; \
                     use friction = 0",
                    mb.body.friction
                )));
            }
        }
        let kins = surface
            .elements
            .iter()
            .map(|se| SkinKinematics::new(model, se))
            .collect();
        let r = model
            .elements()
            .iter()
            .map(|e| 12.0 * e.section.ei / e.geometry.l0.powi(3))
            .fold(0.0, f64::max);
        Ok(Self {
            model,
            surface,
            kins,
            bodies,
            r,
            self_check: None,
        })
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

    fn element_free(&self, k: usize) -> [usize; 6] {
        self.model
            .element_free_index(self.surface.elements[k].element)
    }

    fn element_dofs(&self, k: usize, state: &[f64]) -> [f64; 6] {
        self.model
            .element_dofs(self.surface.elements[k].element, state)
    }

    /// Every candidate at `state` with the bodies at travel `t`: each surface node and each
    /// inserted skin point (fixed ξ: its gap is a smooth function of the dofs).
    fn candidates(&self, state: &[f64], t: f64, lam: &Multipliers) -> Candidates {
        let mut list = Vec::new();
        let mut min_gaps = vec![f64::INFINITY; self.bodies.len()];
        let els = self.model.elements();
        let mut push = |body: usize, site: Site, k: usize, xi: f64| {
            let mb = &self.bodies[body];
            let pose = mb.pose(t);
            let p = self.element_dofs(k, state);
            let kin = &self.kins[k];
            // a point farther from the body than its element's length, carrying no force, is
            // no candidate for this iteration (its gap is still counted)
            let far = 2.0 * els[self.surface.elements[k].element].geometry.l0 + kin.offset;
            if lam.get(body, site) == 0.0 {
                let g = kin.gap_along(&p, xi, &mb.body, &pose).v;
                if g > far {
                    min_gaps[body] = min_gaps[body].min(g);
                    return;
                }
            }
            let d = kin.gap_at(&p, xi, &mb.body, &pose);
            let mut grad = [0.0; 6];
            let mut hess = [[0.0; 6]; 6];
            for i in 0..6 {
                grad[i] = d.g[i];
                for l in 0..6 {
                    hess[i][l] = d.h[i][l];
                }
            }
            min_gaps[body] = min_gaps[body].min(d.v);
            list.push(Candidate {
                body,
                site,
                k,
                xi,
                gap: d.v,
                grad,
                hess,
                free: self.element_free(k),
            });
        };
        for b in 0..self.bodies.len() {
            for (j, &(_node, k, end)) in self.surface.nodes.iter().enumerate() {
                push(b, Site::Node(j), k, end as f64);
            }
        }
        for (i, sp) in lam.points.iter().enumerate() {
            push(sp.body, Site::Point(i), sp.k, sp.xi);
        }
        Candidates { list, min_gaps }
    }

    /// The deepest interior minimum of the gap along each surface element's skin, per body,
    /// where it lies below `depth` (negative: a penetration): (body, surface element, ξ, gap).
    fn interior_penetrations(
        &self,
        state: &[f64],
        t: f64,
        depth: f64,
    ) -> Vec<(usize, usize, f64, f64)> {
        let mut out = Vec::new();
        let els = self.model.elements();
        for (b, mb) in self.bodies.iter().enumerate() {
            let pose = mb.pose(t);
            for k in 0..self.surface.elements.len() {
                let p = self.element_dofs(k, state);
                let kin = &self.kins[k];
                let l0 = els[self.surface.elements[k].element].geometry.l0;
                // φ is 1-Lipschitz and a skin point moves less than ~1.5 L0 along the element:
                // an element whose end gaps both exceed that has no closer interior point.
                let ends = [0.0, 1.0].map(|xi| kin.gap_along(&p, xi, &mb.body, &pose).v);
                if ends[0].min(ends[1]) > 1.5 * l0 + kin.offset {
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

    /// Newton on equilibrium and the contact conditions at travel `t`, from `state` and the
    /// multipliers `lam` (both updated in place).
    fn newton(
        &self,
        ws: &mut Workspace,
        state: &mut [f64],
        lam: &mut Multipliers,
        t: f64,
        opts: &NewtonOptions,
        tol_gap: f64,
    ) -> std::result::Result<Converged, StepFailure> {
        let model = self.model;
        let nf = model.n_free();
        let mut prev_active: Option<Vec<(usize, Site)>> = None;
        let mut changes = 0usize;
        let mut last_force_tol = 0.0;
        let mut fc = vec![0.0; model.n_dofs()];
        let mut r = vec![0.0; nf];
        let mut a = vec![0.0; nf];
        for it in 0..=opts.max_iter {
            assemble(model, state, &mut ws.fint, Some(&mut ws.values));
            ws.assembled = false;
            let gap_tol = tol_gap * model.size();
            let Candidates {
                list: cands,
                min_gaps,
            } = self.candidates(state, t, lam);
            // Active set: λ − r g > 0 (λ of a new candidate is 0); the others carry no force.
            // After a few changes the set switches to hysteresis within the tolerances: an
            // active point stays while λ ≥ −force_tol, a new one enters once g < −gap_tol;
            // where a point's gap and force both vanish to round-off (the edge of a region)
            // the plain rule flips it in and out between iterates without end.
            let hysteresis = changes >= 6;
            let mut active: Vec<usize> = Vec::new();
            for (i, c) in cands.iter().enumerate() {
                let l = lam.get(c.body, c.site);
                let enters = if !hysteresis {
                    l - self.r * c.gap > 0.0
                } else if l != 0.0 {
                    l + last_force_tol - self.r * c.gap > 0.0
                } else {
                    c.gap < -gap_tol
                };
                if enters {
                    let reach: f64 = (0..6)
                        .filter(|&q| c.free[q] != NOT_FREE)
                        .map(|q| c.grad[q].abs())
                        .sum();
                    if reach == 0.0 {
                        if c.gap < -gap_tol {
                            let node = self.model.elements()[self.surface.elements[c.k].element]
                                .nodes[c.xi as usize];
                            return Err(StepFailure::Supported { node, gap: c.gap });
                        }
                        lam.set(c.body, c.site, 0.0);
                        continue;
                    }
                    active.push(i);
                } else {
                    lam.set(c.body, c.site, 0.0);
                }
            }
            if !lam.all_finite() {
                return Err(StepFailure::NotFinite);
            }
            let keys: Vec<(usize, Site)> = active
                .iter()
                .map(|&i| (cands[i].body, cands[i].site))
                .collect();
            let same = prev_active.as_ref() == Some(&keys);
            if prev_active.is_some() && !same {
                changes += 1;
                if changes > opts.max_iter / 2 + 2 {
                    return Err(StepFailure::Cycling);
                }
            }
            // contact force vector Σ λ ∇g (all dofs) and the tangent K − Σ λ ∇²g
            fc.fill(0.0);
            let slots = &model.pattern().slots;
            for &i in &active {
                let c = &cands[i];
                let l = lam.get(c.body, c.site);
                let el = self.surface.elements[c.k].element;
                let [na, nb] = model.elements()[el].nodes;
                let dofs = [
                    3 * na,
                    3 * na + 1,
                    3 * na + 2,
                    3 * nb,
                    3 * nb + 1,
                    3 * nb + 2,
                ];
                for q in 0..6 {
                    fc[dofs[q]] += l * c.grad[q];
                }
                let s = &slots[el];
                for q in 0..6 {
                    for w in 0..6 {
                        let slot = s[6 * q + w];
                        if slot != NO_SLOT {
                            ws.values[slot as usize] -= l * c.hess[q][w];
                        }
                    }
                }
            }
            // residual on the free dofs, reactions on the fixed ones
            let mut r2 = 0.0;
            for (fi, &g) in ws.free_dofs.iter().enumerate() {
                r[fi] = ws.fint[g] - fc[g];
                r2 += r[fi] * r[fi];
            }
            let mut react2 = 0.0;
            let mut fc2 = 0.0;
            for (d, &fixed) in model.fixed().iter().enumerate() {
                if fixed {
                    let v = ws.fint[d] - fc[d];
                    react2 += v * v;
                } else {
                    fc2 += fc[d] * fc[d];
                }
            }
            let scale = react2.sqrt().max(fc2.sqrt());
            let scale = if scale > 0.0 { scale } else { 1.0 };
            let rel = r2.sqrt() / scale;
            if !rel.is_finite() {
                return Err(StepFailure::NotFinite);
            }
            // (the first iterate of a step that makes contact is in equilibrium with a
            // violated gap, so the residual may rightly grow from zero at first)
            if rel > 1e10 {
                return Err(StepFailure::Diverged(rel));
            }
            // factorize K_T and solve the bordered system by its Schur complement
            let inertia = match ws.factorize() {
                Ok(i) => i,
                Err(FactorError::Singular { .. }) => return Err(StepFailure::Singular),
                Err(FactorError::NotFinite) => return Err(StepFailure::NotFinite),
            };
            a.copy_from_slice(&r);
            ws.factor.solve_in_place(&mut a);
            let m = active.len();
            let mut ys: Vec<Vec<f64>> = Vec::with_capacity(m);
            let dense_grad = |c: &Candidate| {
                let mut v = vec![0.0; nf];
                for q in 0..6 {
                    if c.free[q] != NOT_FREE {
                        v[c.free[q]] += c.grad[q];
                    }
                }
                v
            };
            let dot_g = |c: &Candidate, v: &[f64]| -> f64 {
                (0..6)
                    .filter(|&q| c.free[q] != NOT_FREE)
                    .map(|q| c.grad[q] * v[c.free[q]])
                    .sum()
            };
            for &i in &active {
                let mut y = dense_grad(&cands[i]);
                ws.factor.solve_in_place(&mut y);
                ys.push(y);
            }
            let mut s = DMatrix::<f64>::zeros(m, m);
            let mut rhs = DVector::<f64>::zeros(m);
            for (p, &i) in active.iter().enumerate() {
                let c = &cands[i];
                for q in 0..m {
                    s[(p, q)] = dot_g(c, &ys[q]);
                }
                rhs[p] = dot_g(c, &a) - c.gap;
            }
            let s = (&s + s.transpose()) * 0.5;
            let (dlam, s_negative) = if m > 0 {
                let eig = SymmetricEigen::new(s.clone());
                let smax = eig.eigenvalues.iter().fold(0.0f64, |x, v| x.max(v.abs()));
                let cut = 1e-12 * smax;
                // Tikhonov-smoothed inverse, ev/(ev² + ε²): constraints that are redundant
                // (two elements whose closest points are their shared node) or nearly so share
                // their force instead of making S singular. It only damps the update of the
                // multipliers along (nearly) redundant directions, so the converged state,
                // where rhs = 0, is unchanged.
                let eps = 1e-10 * smax;
                let mut z = eig.eigenvectors.transpose() * &rhs;
                for (zi, &ev) in z.iter_mut().zip(eig.eigenvalues.iter()) {
                    *zi *= ev / (ev * ev + eps * eps);
                }
                let neg = eig.eigenvalues.iter().filter(|&&v| v < -cut).count();
                (eig.eigenvectors * z, neg)
            } else {
                (DVector::zeros(0), 0)
            };
            // Δu = −a + Σ y_q Δλ_q
            let mut du = a.iter().map(|v| -v).collect::<Vec<f64>>();
            for q in 0..m {
                for (d, y) in du.iter_mut().zip(&ys[q]) {
                    *d += y * dlam[q];
                }
            }
            if du.iter().any(|v| !v.is_finite()) || dlam.iter().any(|v| !v.is_finite()) {
                return Err(StepFailure::NotFinite);
            }
            let corr = du
                .iter()
                .zip(&ws.disp_weight)
                .map(|(d, w)| (d * w).abs())
                .fold(0.0, f64::max);
            let gaps_ok = cands.iter().all(|c| c.gap >= -gap_tol)
                && active.iter().all(|&i| cands[i].gap.abs() <= gap_tol);
            // λ ≥ 0 to the force tolerance: where the gap and the force both vanish (a beam
            // lying flat on a table beyond its contact edge) either set is exact, and the
            // active set may flip between iterates without any change of the state
            let force_tol = opts.tol * scale;
            last_force_tol = force_tol;
            let forces_ok = active
                .iter()
                .all(|&i| lam.get(cands[i].body, cands[i].site) >= -force_tol);
            let roundoff = 64.0 * f64::EPSILON * (1.0 + state_norm(ws, state));
            if it > 0
                && gaps_ok
                && forces_ok
                && corr <= opts.tol_disp
                && (rel <= opts.tol || corr <= roundoff)
            {
                let negative = inertia.negative.saturating_sub(s_negative);
                let contacts = active
                    .iter()
                    .map(|&i| self.point(&cands[i], state, t, lam))
                    .collect();
                let reactions = model
                    .fixed()
                    .iter()
                    .enumerate()
                    .map(|(d, &f)| if f { ws.fint[d] - fc[d] } else { 0.0 })
                    .collect();
                let penetration = cands.iter().map(|c| (-c.gap).max(0.0)).fold(0.0, f64::max);
                return Ok(Converged {
                    iterations: it,
                    residual: rel,
                    negative,
                    penetration,
                    contacts,
                    reactions,
                    min_gaps,
                });
            }
            if it == opts.max_iter {
                return Err(StepFailure::Iterations(rel));
            }
            // A correction larger than MAX_CORRECTION (translations / model size, rad) is
            // scaled down: a contact point that enters or leaves can send the full Newton step
            // far off, and the iterates then cycle between distant states.
            let alpha = if corr > MAX_CORRECTION {
                MAX_CORRECTION / corr
            } else {
                1.0
            };
            for (fi, &g) in ws.free_dofs.iter().enumerate() {
                state[g] += alpha * du[fi];
            }
            model.complete_state(state);
            for (p, &i) in active.iter().enumerate() {
                let c = &cands[i];
                let l = lam.get(c.body, c.site);
                lam.set(c.body, c.site, l + alpha * dlam[p]);
            }
            prev_active = Some(keys);
        }
        Err(StepFailure::Iterations(f64::NAN))
    }

    /// One converged state at travel `t`: Newton with the current skin points, then a
    /// search along every element's skin; where an interior minimum of the gap penetrates by
    /// more than half the tolerance a material point is inserted there and Newton resumes.
    /// Points that carried no force at the start of the step are dropped first.
    fn settle(
        &self,
        ws: &mut Workspace,
        state: &mut [f64],
        lam: &mut Multipliers,
        t: f64,
        ctl: &ContactControl,
    ) -> std::result::Result<Converged, StepFailure> {
        const MAX_ROUNDS: usize = 20;
        lam.points.retain(|p| p.lambda > 0.0);
        let skin_tol = self.skin_tol(ctl);
        let mut iterations = 0;
        for _ in 0..MAX_ROUNDS {
            let mut c = self.newton(ws, state, lam, t, &ctl.newton, ctl.tol_gap)?;
            iterations += c.iterations;
            let deep = self.interior_penetrations(state, t, -skin_tol);
            if deep.is_empty() {
                // the overlap between the points, reported with the state
                for (_, _, _, g) in self.interior_penetrations(state, t, 0.0) {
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
                    _ => lam.points.push(SkinPoint {
                        body,
                        k,
                        xi,
                        lambda: 0.0,
                    }),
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

    fn point(&self, c: &Candidate, state: &[f64], t: f64, lam: &Multipliers) -> ContactPoint {
        let el = self.surface.elements[c.k].element;
        let p = self.element_dofs(c.k, state);
        let position = self.kins[c.k].position(&p, c.xi);
        let mb = &self.bodies[c.body];
        let d = mb.body.distance_at(&mb.pose(t), position);
        ContactPoint {
            body: c.body,
            element: el,
            node: match c.site {
                Site::Node(j) => Some(self.surface.nodes[j].0),
                Site::Point(_) => None,
            },
            xi: c.xi,
            s: self.surface.arc_length(self.model, c.k, c.xi),
            position,
            normal: d.normal,
            force: lam.get(c.body, c.site),
            gap: c.gap,
        }
    }

    /// Follow the bodies' motion from travel 0 to `ctl.travel`, in `ctl.steps` equal steps
    /// (cut in halves where Newton fails, grown back after easy steps).
    pub fn solve(
        &self,
        ctl: &ContactControl,
    ) -> std::result::Result<ContactPath, Box<ContactFailure>> {
        let fail = |error: Error, path: ContactPath| Err(Box::new(ContactFailure { error, path }));
        if let Err(e) = ctl.validate() {
            return fail(e, ContactPath::default());
        }
        let model = self.model;
        let mut ws = Workspace::new(model);
        let mut path = ContactPath::default();
        let mut state = vec![0.0; model.n_dofs()];
        let mut lam = Multipliers::new(self.bodies.len(), self.surface.nodes.len());
        // the start: no body may overlap the skin (at a node or between nodes)
        let gap_tol = ctl.tol_gap * model.size();
        let mut overlaps: Vec<(usize, usize, f64)> = self
            .candidates(&state, 0.0, &lam)
            .list
            .iter()
            .map(|c| (c.body, c.k, c.gap))
            .collect();
        overlaps.extend(
            self.interior_penetrations(&state, 0.0, -gap_tol)
                .into_iter()
                .map(|(b, k, _, g)| (b, k, g)),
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
        match self.settle(&mut ws, &mut state, &mut lam, 0.0, ctl) {
            Ok(c) => record(&mut path, 0.0, &state, c),
            Err(e) => return fail(Error::Convergence(format!("at travel 0: {e}")), path),
        }
        let mut t = 0.0;
        let mut h = step0;
        let mut station = 1usize;
        while station <= ctl.steps && step0 > 0.0 {
            if path.states.len() >= ctl.max_states {
                return fail(
                    Error::Convergence(format!(
                        "the path reached max_states = {} converged states at travel {t:.6e} m",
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
            let mut trial = state.clone();
            let saved = lam.clone();
            let mut outcome = self.settle(&mut ws, &mut trial, &mut lam, t_new, ctl);
            if outcome.is_ok() {
                let moved = (0..model.n_nodes())
                    .map(|n| {
                        (trial[3 * n] - state[3 * n]).hypot(trial[3 * n + 1] - state[3 * n + 1])
                    })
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
                    record(&mut path, t_new, &trial, c);
                    state = trial;
                    if t_new == target {
                        station += 1;
                    }
                    t = t_new;
                    if its <= 4 {
                        h = (h * 1.5).min(step0);
                    }
                }
                Err(e) => {
                    lam = saved;
                    path.n_cuts += 1;
                    h = 0.5 * (t_new - t);
                    if h < ctl.min_step * step0 {
                        path.n_factorizations = ws.n_factorizations;
                        let err = match e {
                            StepFailure::Supported { .. } => {
                                Error::Contact(format!("at travel {t_new:.6e} m: {e}"))
                            }
                            StepFailure::SelfContact(_) => Error::SelfContact(format!(
                                "at travel {t_new:.6e} m (last state without it: {t:.6e} m): {e}"
                            )),
                            _ => Error::Convergence(format!(
                                "the contact step from travel {t:.6e} m to {t_new:.6e} m did not \
                                 converge even when cut to {:.3e} m: {e}",
                                t_new - t
                            )),
                        };
                        return fail(err, path);
                    }
                }
            }
        }
        path.n_factorizations = ws.n_factorizations;
        Ok(path)
    }
}

fn state_norm(ws: &Workspace, state: &[f64]) -> f64 {
    ws.free_dofs
        .iter()
        .zip(&ws.disp_weight)
        .map(|(&g, w)| (state[g] * w).abs())
        .fold(0.0, f64::max)
}

fn record(path: &mut ContactPath, t: f64, state: &[f64], c: Converged) {
    path.travel.push(t);
    path.states.push(state.to_vec());
    path.iterations.push(c.iterations);
    path.residuals.push(c.residual);
    path.penetrations.push(c.penetration);
    path.negative_eigenvalues.push(c.negative);
    path.contacts.push(c.contacts);
    path.reactions.push(c.reactions);
    path.min_gaps.push(c.min_gaps);
}
