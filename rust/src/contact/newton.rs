//! One contact Newton solve at a fixed travel: equilibrium of the structure and of every free
//! body with the contact conditions, by the primal–dual active set (semismooth Newton).
//!
//! Unknowns: the structure's free dofs u, the pose q of each free body, and per active
//! contact point the normal force λₙ ≥ 0 and the tangential force λₜ [N]. The force of a
//! point on the structure is λₙ ∇g + λₜ ∇s (g the gap, s the slip since the last converged
//! state, [`super::measure`]); on the body it is the opposite.
//!
//! Active sets (Hüeber, Stadler & Wohlmuth, SIAM J. Sci. Comput. 30 (2008) 572): a point is in
//! contact where λₙ − r g > 0; a contact point sticks where |λₜ − r s| ≤ μ (λₙ − r g), and
//! slides otherwise with λₜ = μ σ λₙ, σ = sign(λₜ − r s) (the force opposes the slip).
//! Each iteration solves the Newton system with g = 0 on the contact set and s = 0 on the
//! stick set,
//!
//! ```text
//!   [ K    K_uq  −W_u ] [Δu]   [ −R_u ]     K = K_T − Σ (λₙ ∇²g + λₜ ∇²s) on the u dofs
//!   [ K_qu K_qq  −W_q ] [Δq] = [ −R_q ]     W: ∇g + μσ∇s on sliding points, else C
//!   [ C_u  C_q    0   ] [Δλ]   [ −c   ]     C: the rows ∇g (contact) and ∇s (stick)
//! ```
//!
//! by elimination of Δu on the structure's own sparse LDLᵀ of K (its pattern, its symbolic
//! factorization): Δu = −K⁻¹R_u − K⁻¹K_uq Δq + K⁻¹W_u Δλ, which leaves a dense system in
//! (Δq, Δλ) of the size of the bodies' dofs plus the active constraints. Without sliding
//! points it is symmetric (after negating its constraint rows: the Schur complement of the
//! KKT matrix); friction makes it unsymmetric, but only in this small dense block, so the
//! sparse factorization stays the symmetric one.
//!
//! Stability with the active sets fixed (sliding points counted as frictionless): the KKT
//! matrix M has inertia in(K) + in(SM) (Haynsworth), SM the Schur complement, and the
//! Hessian on the tangent space of the r independent constraints has n₋ = n₋(K) + n₋(SM) − r.

use nalgebra::{DMatrix, DVector, SymmetricEigen};

use super::measure::{measure, pose_constant, pose_variable, to_body, to_body_plain};
use super::selfcheck::SelfContact;
use super::shapes::Pose;
use super::skin::Foot;
use super::solve::{ContactPoint, ContactProblem};
use crate::assembly::{assemble_with_floor, NO_SLOT};
use crate::control::{NewtonOptions, Workspace, ROUNDOFF_FACTOR};
use crate::linalg::FactorError;
use crate::model::NOT_FREE;

/// Largest Newton correction applied in one iteration (translations / model size, rad).
const MAX_CORRECTION: f64 = 0.02;

/// Most changes of the friction states in one Newton solve before it counts as cycling.
const MAX_FRICTION_ROUNDS: usize = 30;

/// Where a candidate sits: a surface node (index into `Surface::nodes`), or an inserted
/// material point of an element's skin (index into `Multipliers::points`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(super) enum Site {
    Node(usize),
    Point(usize),
}

/// A material point of a surface element's skin at which contact is enforced, inserted where
/// the skin's gap has an interior minimum that penetrates the body.
#[derive(Clone, Copy, Debug)]
pub(super) struct SkinPoint {
    pub body: usize,
    /// surface element index
    pub k: usize,
    pub xi: f64,
    /// normal and tangential force [N]
    pub lambda: [f64; 2],
    /// friction state (bodies with friction)
    pub status: Status,
    /// iterates of this step in which this closest point, carrying force, reversed its
    /// motion along the skin (see [`ContactProblem::project_points`])
    pub reversals: u8,
    /// its last move along the skin [m]
    pub last_move: f64,
    /// held as a material point: its closest point jumped back and forth (a skin lying on
    /// the body, whose gap minimum is flat)
    pub pinned: bool,
}

impl SkinPoint {
    /// A new point at (surface element `k`, ξ) with the given forces, not yet moved.
    pub fn new(body: usize, k: usize, xi: f64, lambda: [f64; 2], status: Status) -> Self {
        Self {
            body,
            k,
            xi,
            lambda,
            status,
            reversals: 0,
            last_move: 0.0,
            pinned: false,
        }
    }
}

/// The multipliers (λₙ, λₜ) [N] of every (body, surface node) and of the inserted skin
/// points; they persist across iterations and steps.
#[derive(Clone, Debug)]
pub(super) struct Multipliers {
    n_nodes: usize,
    nodes: Vec<[f64; 2]>,
    node_status: Vec<Status>,
    pub points: Vec<SkinPoint>,
}

impl Multipliers {
    pub fn new(n_bodies: usize, n_nodes: usize) -> Self {
        Self {
            n_nodes,
            nodes: vec![[0.0; 2]; n_bodies * n_nodes],
            node_status: vec![Status::Stick; n_bodies * n_nodes],
            points: Vec::new(),
        }
    }
    fn get(&self, body: usize, site: Site) -> [f64; 2] {
        match site {
            Site::Node(j) => self.nodes[body * self.n_nodes + j],
            Site::Point(i) => self.points[i].lambda,
        }
    }
    fn set(&mut self, body: usize, site: Site, v: [f64; 2]) {
        match site {
            Site::Node(j) => self.nodes[body * self.n_nodes + j] = v,
            Site::Point(i) => self.points[i].lambda = v,
        }
    }
    fn status(&self, body: usize, site: Site) -> Status {
        match site {
            Site::Node(j) => self.node_status[body * self.n_nodes + j],
            Site::Point(i) => self.points[i].status,
        }
    }
    fn set_status(&mut self, body: usize, site: Site, v: Status) {
        match site {
            Site::Node(j) => self.node_status[body * self.n_nodes + j] = v,
            Site::Point(i) => self.points[i].status = v,
        }
    }
    /// The multipliers as plain data: per (body, node) (λₙ, λₜ, state) and per skin point
    /// (body, surface element, ξ, λₙ, λₜ, state); state 0: stick, ±1: slip along ±, 2: no
    /// friction.
    pub fn to_table(&self) -> MultiplierTable {
        let code = |s: Status| match s {
            Status::Stick => 0.0,
            Status::Slip(sig) => sig,
            Status::Contact => 2.0,
        };
        let nodes = self
            .nodes
            .iter()
            .zip(&self.node_status)
            .map(|(l, &st)| [l[0], l[1], code(st)])
            .collect();
        let points = self
            .points
            .iter()
            .map(|p| {
                [
                    p.body as f64,
                    p.k as f64,
                    p.xi,
                    p.lambda[0],
                    p.lambda[1],
                    code(p.status),
                ]
            })
            .collect();
        (nodes, points)
    }

    /// Multipliers from [`Multipliers::to_table`]'s data (checked against the problem's size).
    pub fn from_table(
        n_bodies: usize,
        n_nodes: usize,
        n_surface: usize,
        nodes: &[[f64; 3]],
        points: &[[f64; 6]],
    ) -> Option<Self> {
        let status = |c: f64| match c {
            0.0 => Some(Status::Stick),
            2.0 => Some(Status::Contact),
            1.0 | -1.0 => Some(Status::Slip(c)),
            _ => None,
        };
        if nodes.len() != n_bodies * n_nodes {
            return None;
        }
        let mut out = Self::new(n_bodies, n_nodes);
        for (j, r) in nodes.iter().enumerate() {
            if !(r[0].is_finite() && r[1].is_finite()) {
                return None;
            }
            out.nodes[j] = [r[0], r[1]];
            out.node_status[j] = status(r[2])?;
        }
        for r in points {
            let (b, k) = (r[0], r[1]);
            let valid = b >= 0.0
                && (b as usize) < n_bodies
                && k >= 0.0
                && (k as usize) < n_surface
                && (0.0..=1.0).contains(&r[2])
                && r[3].is_finite()
                && r[4].is_finite();
            if !valid {
                return None;
            }
            out.points.push(SkinPoint::new(
                b as usize,
                k as usize,
                r[2],
                [r[3], r[4]],
                status(r[5])?,
            ));
        }
        Some(out)
    }

    fn all_finite(&self) -> bool {
        self.nodes.iter().flatten().all(|v| v.is_finite())
            && self
                .points
                .iter()
                .all(|p| p.lambda.iter().all(|v| v.is_finite()))
    }
}

/// [`Multipliers`] as plain data: per (body, surface node) (λₙ, λₜ, state), per skin point
/// (body, surface element, ξ, λₙ, λₜ, state).
pub type MultiplierTable = (Vec<[f64; 3]>, Vec<[f64; 6]>);

/// Friction state of a contact point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Status {
    /// frictionless contact (μ = 0)
    Contact,
    Stick,
    /// sliding, the tangential force λₜ = μ σ λₙ
    Slip(f64),
}

/// The variables of a candidate's derivatives: its element's six dofs, then (for a free
/// body) the body's pose (x, y, angle).
pub(super) const NV: usize = 9;

#[derive(Clone, Copy, Debug)]
pub(super) struct Scalar {
    pub v: f64,
    pub g: [f64; NV],
    pub h: [[f64; NV]; NV],
}

#[derive(Clone, Copy, Debug)]
pub(super) struct Candidate {
    pub body: usize,
    pub site: Site,
    /// surface element index and ξ of the point
    pub k: usize,
    pub xi: f64,
    pub gap: Scalar,
    /// slip since the last converged state (bodies with friction)
    pub slip: Option<Scalar>,
    /// free index of each of the element's dofs (NOT_FREE if fixed)
    pub free: [usize; 6],
    /// first unknown of the body's pose among the bodies' unknowns (free bodies)
    pub pose_dof: Option<usize>,
    /// are `gap`'s derivatives and `slip` evaluated? (Not for a point open and carrying no
    /// force: only its gap's value is.)
    pub derivatives: bool,
}

/// The candidates at one state and the smallest gap to each body.
pub(super) struct Candidates {
    pub list: Vec<Candidate>,
    pub min_gaps: Vec<f64>,
}

/// Why one Newton solve at a fixed travel failed.
#[derive(Clone, Debug)]
pub(super) enum StepFailure {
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
    /// a free body carries a load but touches nothing
    Unheld {
        body: usize,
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
            Self::SelfContact(SelfContact::Members {
                a,
                b,
                distance,
                allowed,
            }) => write!(
                f,
                "the finger touches itself: elements {a} and {b} are {distance:.4e} m apart, \
                 closer than their skins allow ({allowed:.4e} m); member-to-member contact is \
                 not modelled"
            ),
            Self::SelfContact(SelfContact::BelowBase { node, depth }) => {
                write!(f, "node {node} lies {depth:.4e} m below the base plane")
            }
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
            Self::Unheld { body } => write!(
                f,
                "free body {body} carries a load but touches nothing: no contact holds it"
            ),
        }
    }
}

/// The result of one converged Newton solve.
pub(super) struct Converged {
    pub iterations: usize,
    pub residual: f64,
    pub negative: usize,
    pub penetration: f64,
    pub contacts: Vec<ContactPoint>,
    pub reactions: Vec<f64>,
    pub min_gaps: Vec<f64>,
}

/// The last converged state: the reference of the slip.
pub(super) struct Reference<'a> {
    pub state: &'a [f64],
    pub poses: &'a [Pose],
}

fn embed<const N: usize>(d: &super::dual::D2<N>) -> Scalar {
    let mut s = Scalar {
        v: d.v,
        g: [0.0; NV],
        h: [[0.0; NV]; NV],
    };
    for i in 0..N {
        s.g[i] = d.g[i];
        for j in 0..N {
            s.h[i][j] = d.h[i][j];
        }
    }
    s
}

impl Scalar {
    fn zero() -> Self {
        Self {
            v: 0.0,
            g: [0.0; NV],
            h: [[0.0; NV]; NV],
        }
    }
}

/// The value and the derivatives over the first `n` variables of `s` (the others held).
fn truncate<const N: usize>(s: &super::dual::D2<N>, n: usize) -> Scalar {
    let mut out = Scalar::zero();
    out.v = s.v;
    for i in 0..n {
        out.g[i] = s.g[i];
        for j in 0..n {
            out.h[i][j] = s.h[i][j];
        }
    }
    out
}

/// Condense the last variable (ξ) out of `g` at its stationary point: value, gradient and
/// the Schur complement φ_vv − φ_vξ φ_ξv / φ_ξξ over the first `n` variables into `out`.
/// None if φ_ξξ ≤ 0.
fn condense<const N: usize>(g: &super::dual::D2<N>, n: usize, out: &mut Scalar) -> Option<()> {
    let x = N - 1;
    let hxx = g.h[x][x];
    if !(hxx > 0.0) {
        return None;
    }
    out.v = g.v;
    for i in 0..n {
        out.g[i] = g.g[i];
        for j in 0..n {
            out.h[i][j] = g.h[i][j] - g.h[i][x] * g.h[x][j] / hxx;
        }
    }
    Some(())
}

/// The model dof of each of the 6 element dofs of surface element `k`.
fn element_dof_ids(nodes: [usize; 2]) -> [usize; 6] {
    let [na, nb] = nodes;
    [
        3 * na,
        3 * na + 1,
        3 * na + 2,
        3 * nb,
        3 * nb + 1,
        3 * nb + 2,
    ]
}

impl<'m> ContactProblem<'m> {
    /// Gap (and slip) of the material skin point ξ of surface element `k` against `body`,
    /// with derivatives over the element dofs and, for a free body, its pose. With `project`
    /// the point sits at the foot of its element's gap (see [`Self::project_points`]): the gap
    /// is g*(v) = min_ξ φ(v, ξ) over the dofs and pose v, with ∇g* = φ_v (the envelope
    /// theorem) and the Hessian condensed over ξ, ∇²g* = φ_vv − φ_vξ φ_ξv / φ_ξξ, so the point
    /// slides along the skin inside Newton's own linearization. The slip stays that of the
    /// material point at ξ (its force direction; the coupling of its Hessian through ξ*(v) is
    /// dropped, which slows Newton on sliding points and changes no converged state). Where
    /// φ_ξξ ≤ 0 (no strict minimum) the material point's gap is used.
    #[allow(clippy::too_many_arguments)]
    fn evaluate(
        &self,
        body: usize,
        k: usize,
        xi: f64,
        project: bool,
        state: &[f64],
        poses: &[Pose],
        reference: &Reference,
    ) -> (Scalar, Option<Scalar>) {
        const NX: usize = NV + 1;
        let p = self.element_dofs(k, state);
        let kin = &self.kins[k];
        let b = &self.bodies[body].body;
        let y_ref = (b.friction > 0.0).then(|| {
            let xr = kin.position(&self.element_dofs(k, reference.state), xi);
            to_body_plain(xr, &reference.poses[body])
        });
        let project = project && xi > 0.0 && xi < 1.0;
        let free = self.free_slot[body].is_some();
        if project {
            let mut g = Scalar::zero();
            let slip;
            let ok = if free {
                let x = kin.point_dofs_xi::<NX>(&p, xi);
                let y = to_body(&x, &pose_variable::<NX>(&poses[body], 6));
                let m = measure(&y, b, y_ref);
                slip = m.slip.as_ref().map(|s| truncate(s, NV));
                condense(&m.gap, NV, &mut g)
            } else {
                let x = kin.point_dofs_xi::<7>(&p, xi);
                let y = to_body(&x, &pose_constant::<7>(&poses[body]));
                let m = measure(&y, b, y_ref);
                slip = m.slip.as_ref().map(|s| truncate(s, 6));
                condense(&m.gap, 6, &mut g)
            };
            if ok.is_some() {
                return (g, slip);
            }
        }
        if free {
            let x = kin.point_dofs::<NV>(&p, xi);
            let y = to_body(&x, &pose_variable::<NV>(&poses[body], 6));
            let m = measure(&y, b, y_ref);
            (embed(&m.gap), m.slip.as_ref().map(embed))
        } else {
            let x = kin.point_dofs::<6>(&p, xi);
            let y = to_body(&x, &pose_constant::<6>(&poses[body]));
            let m = measure(&y, b, y_ref);
            (embed(&m.gap), m.slip.as_ref().map(embed))
        }
    }

    /// Is skin point `sp` kept at the foot of its element's gap (a frictionless body, or a
    /// point sliding on a friction body; a sticking point is a material point)?
    pub(super) fn projected(&self, sp: &SkinPoint) -> bool {
        !sp.pinned
            && self
                .closest_point
                .load(std::sync::atomic::Ordering::Relaxed)
            && (self.bodies[sp.body].body.friction == 0.0 || matches!(sp.status, Status::Slip(_)))
    }

    /// The reference stiffness of the free bodies' pose unknowns (`r_pose` [N/m] for
    /// translations, times size² [N·m/rad] for rotations): the floor of their
    /// equilibration in the dense solve.
    fn pose_floor(&self, nq: usize) -> Vec<f64> {
        let size = self.model.size();
        (0..nq)
            .map(|l| {
                if l % 3 == 2 {
                    self.r_pose * size * size
                } else {
                    self.r_pose
                }
            })
            .collect()
    }

    /// Does body `b` turn without any resistance (a frictionless circle: every contact force
    /// passes through its centre)?
    pub(super) fn turns_freely(&self, b: usize) -> bool {
        let body = &self.bodies[b].body;
        body.friction == 0.0 && matches!(body.shape, super::shapes::Shape::Circle { .. })
    }

    /// The surface elements that meet at model node `node`, each with the end (0, 1) there.
    fn elements_at(&self, node: usize) -> impl Iterator<Item = (usize, usize)> + '_ {
        let els = self.model.elements();
        self.surface
            .elements
            .iter()
            .enumerate()
            .filter_map(move |(k, se)| {
                let e = els[se.element].nodes.iter().position(|&n| n == node)?;
                Some((k, e))
            })
    }

    /// The slope of the gap to `body` along surface element `k` at its end `end`, taken into
    /// the element (negative: the gap falls into it).
    fn inward_slope(
        &self,
        k: usize,
        end: usize,
        state: &[f64],
        poses: &[Pose],
        body: usize,
    ) -> (f64, f64) {
        let p = self.element_dofs(k, state);
        let d = self.kins[k].gap_along(&p, end as f64, &self.bodies[body].body, &poses[body]);
        (d.v, if end == 0 { d.g[0] } else { -d.g[0] })
    }

    /// Closest-point contact for frictionless bodies. Along the skin the gap is C¹ (the skin
    /// normal at a node is the node's rotation for both its elements), so where the skin
    /// touches a body it does so at a local minimum of the gap along the skin, and each
    /// minimum gets one contact point, at its foot:
    /// - a surface node from which the gap falls into one of its elements is no contact
    ///   candidate (it is returned in the mask, per body × surface node); if it carries force
    ///   or penetrates, a point in the falling element takes over its force;
    /// - every skin point moves to the foot of the gap along its element, following it into
    ///   the neighbouring element where the foot runs out of its own; one whose foot ends at a
    ///   node that is a minimum hands its force to that node;
    /// - two points that meet in one foot merge.
    ///
    /// On a friction body a sticking point stays where it is (its stick is a material
    /// condition); a sliding one, at a node or between nodes, is placed as on a frictionless
    /// body (so a vanishing μ gives the frictionless path).
    pub(super) fn project_points(
        &self,
        state: &[f64],
        poses: &[Pose],
        lam: &mut Multipliers,
    ) -> Vec<bool> {
        const MAX_HOPS: usize = 16;
        let els = self.model.elements();
        let nn = lam.n_nodes;
        let mut excluded = vec![false; self.bodies.len() * nn];
        for (b, mb) in self.bodies.iter().enumerate() {
            if !self
                .closest_point
                .load(std::sync::atomic::Ordering::Relaxed)
            {
                continue;
            }
            let frictional = mb.body.friction != 0.0;
            for (j, &(node, k0, _)) in self.surface.nodes.iter().enumerate() {
                let status = lam.node_status[b * nn + j];
                if frictional && !matches!(status, Status::Slip(_)) {
                    continue;
                }
                let far =
                    2.0 * els[self.surface.elements[k0].element].geometry.l0 + self.kins[k0].offset;
                // (a node whose gap is surely beyond `far` is skipped below anyway: its bound
                // spares the slopes' skin kinematics)
                if self.node_gap_bound(b, node, self.kins[k0].offset, state, poses) > far {
                    continue;
                }
                let mut falling: Option<(usize, usize, f64)> = None;
                let mut gap = f64::INFINITY;
                for (k, e) in self.elements_at(node) {
                    let (g, slope) = self.inward_slope(k, e, state, poses, b);
                    gap = g;
                    if slope < 0.0 && falling.map_or(true, |f| slope < f.2) {
                        falling = Some((k, e, slope));
                    }
                }
                let Some((k, e, _)) = falling else { continue };
                if gap > far {
                    continue;
                }
                excluded[b * nn + j] = true;
                let l = lam.nodes[b * nn + j];
                if l[0] > 0.0 || gap < 0.0 {
                    lam.nodes[b * nn + j] = [0.0, 0.0];
                    // a sliding node hands on its friction force and state as well
                    let (lt, st) = if frictional {
                        (l[1], status)
                    } else {
                        (0.0, Status::Stick)
                    };
                    lam.points
                        .push(SkinPoint::new(b, k, e as f64, [l[0].max(0.0), lt], st));
                }
            }
        }
        let mut gone = vec![false; lam.points.len()];
        for i in 0..lam.points.len() {
            let sp = lam.points[i];
            let b = &self.bodies[sp.body].body;
            if !self.projected(&sp) {
                continue;
            }
            let pose = &poses[sp.body];
            let (mut k, mut xi) = (sp.k, sp.xi);
            let mut came_from = usize::MAX;
            let mut to_node = None;
            for _ in 0..MAX_HOPS {
                let p = self.element_dofs(k, state);
                match self.kins[k].foot(&p, xi, b, pose) {
                    Foot::Interior(x) => {
                        xi = x;
                        break;
                    }
                    Foot::End(end) => {
                        let node = els[self.surface.elements[k].element].nodes[end];
                        // the surface element across that node, if the gap keeps falling in it
                        let next = self
                            .elements_at(node)
                            .filter(|&(k2, _)| k2 != k && k2 != came_from)
                            .find(|&(k2, e2)| {
                                self.inward_slope(k2, e2, state, poses, sp.body).1 < 0.0
                            });
                        match next {
                            Some((k2, e2)) => {
                                came_from = k;
                                k = k2;
                                xi = e2 as f64;
                            }
                            None => {
                                to_node = Some(node);
                                break;
                            }
                        }
                    }
                }
            }
            // A point carrying force whose foot turns back along the skin, by more than a
            // twentieth of its element, a third time in one step is held where it is as a
            // material point. Where the skin lies on the body its gap is nearly flat, and the
            // feet swing back and forth between the ends of the wrap as the points' forces
            // bend the skin, without end (each end needs a point of its own: the other gets
            // one from its penetrating nodes or from the search after the Newton solve).
            if sp.lambda[0] > 0.0 {
                let s_old = self.surface.arc_length(self.model, sp.k, sp.xi);
                let s_new = match to_node {
                    Some(node) => {
                        let &(_, kn, end) = self
                            .surface
                            .nodes
                            .iter()
                            .find(|&&(n, _, _)| n == node)
                            .expect("an end of a surface element is a surface node");
                        self.surface.arc_length(self.model, kn, end as f64)
                    }
                    None => self.surface.arc_length(self.model, k, xi),
                };
                let length = |k: usize| els[self.surface.elements[k].element].geometry.l0;
                let ds = s_new - s_old;
                let sp = &mut lam.points[i];
                if ds * sp.last_move < 0.0 && ds.abs() > 0.05 * length(sp.k).max(length(k)) {
                    sp.reversals = sp.reversals.saturating_add(1);
                    if sp.reversals >= 3 {
                        sp.pinned = true;
                        continue;
                    }
                }
                if ds != 0.0 {
                    sp.last_move = ds;
                }
            }
            let sp = &mut lam.points[i];
            match to_node {
                Some(node) => {
                    let j = self
                        .surface
                        .nodes
                        .iter()
                        .position(|&(n, _, _)| n == node)
                        .expect("an end of a surface element is a surface node");
                    let at = sp.body * nn + j;
                    if lam.nodes[at] == [0.0, 0.0] {
                        lam.node_status[at] = sp.status;
                    }
                    lam.nodes[at][0] += sp.lambda[0];
                    lam.nodes[at][1] += sp.lambda[1];
                    excluded[at] = false;
                    gone[i] = true;
                }
                None => {
                    sp.k = k;
                    sp.xi = xi;
                }
            }
        }
        // A skin lying on a body within one element can dip at two minima of its gap; one
        // point between them jumps from one to the other between iterates. Every other
        // penetrating minimum of an element that holds a projected point gets a point too.
        let mut extra = Vec::new();
        for (i, sp) in lam.points.iter().enumerate() {
            if gone[i] || !self.projected(sp) {
                continue;
            }
            let p = self.element_dofs(sp.k, state);
            let b = &self.bodies[sp.body].body;
            for (x, g) in self.kins[sp.k].local_minima(&p, b, &poses[sp.body]) {
                let taken = lam
                    .points
                    .iter()
                    .chain(&extra)
                    .any(|o| o.body == sp.body && o.k == sp.k && (o.xi - x).abs() < 0.05);
                if g < 0.0 && !taken {
                    extra.push(SkinPoint::new(sp.body, sp.k, x, [0.0, 0.0], Status::Stick));
                }
            }
        }
        gone.resize(lam.points.len() + extra.len(), false);
        lam.points.extend(extra);
        // points of one body that met in the same foot: one keeps the sum of their forces
        for i in 0..lam.points.len() {
            if gone[i] {
                continue;
            }
            for j in i + 1..lam.points.len() {
                let (a, c) = (lam.points[i], lam.points[j]);
                if !gone[j]
                    && a.body == c.body
                    && a.k == c.k
                    && (a.xi - c.xi).abs() <= 1e-9
                    && a.status == c.status
                {
                    lam.points[i].lambda[0] += c.lambda[0];
                    lam.points[i].lambda[1] += c.lambda[1];
                    gone[j] = true;
                }
            }
        }
        let mut idx = 0;
        lam.points.retain(|_| {
            idx += 1;
            !gone[idx - 1]
        });
        excluded
    }

    /// Every candidate at `state` with the bodies at `poses`: each surface node and each
    /// inserted skin point (fixed ξ: its gap is a smooth function of the dofs).
    pub(super) fn candidates(
        &self,
        state: &[f64],
        poses: &[Pose],
        reference: &Reference,
        lam: &Multipliers,
    ) -> Candidates {
        let mut list = Vec::new();
        let mut min_gaps = vec![f64::INFINITY; self.bodies.len()];
        // far surface nodes screened out by their bound (body, node, bound): their exact gaps
        // are evaluated below only where one could be a body's smallest gap
        let mut screened: Vec<(usize, usize, f64)> = Vec::new();
        let els = self.model.elements();
        let far_of = |k: usize| {
            2.0 * els[self.surface.elements[k].element].geometry.l0 + self.kins[k].offset
        };
        let mut push = |body: usize, site: Site, k: usize, xi: f64| {
            let b = &self.bodies[body].body;
            let kin = &self.kins[k];
            // a point farther from the body than its element's length, carrying no force, is
            // no candidate for this iteration (its gap is still counted)
            let far = far_of(k);
            if lam.get(body, site) == [0.0, 0.0] {
                if let Site::Node(j) = site {
                    let bound = self.node_gap_bound(
                        body,
                        self.surface.nodes[j].0,
                        kin.offset,
                        state,
                        poses,
                    );
                    if bound > far {
                        screened.push((body, j, bound));
                        return;
                    }
                }
                let p = self.element_dofs(k, state);
                let g = b.distance_at(&poses[body], kin.position(&p, xi)).phi;
                if g > far {
                    min_gaps[body] = min_gaps[body].min(g);
                    return;
                }
                // Open and carrying no force, it cannot enter the contact set this iteration
                // (that needs g < 0): its gap's derivatives are not needed. (A free body's
                // candidates may enter open, when the body touches nothing yet: the Newton
                // iteration evaluates them then, see `with_derivatives`.)
                if g > 0.0 {
                    min_gaps[body] = min_gaps[body].min(g);
                    let mut gap = Scalar::zero();
                    gap.v = g;
                    list.push(Candidate {
                        body,
                        site,
                        k,
                        xi,
                        gap,
                        slip: None,
                        free: self.element_free(k),
                        pose_dof: None,
                        derivatives: false,
                    });
                    return;
                }
            }
            let project = match site {
                Site::Point(i) => self.projected(&lam.points[i]),
                Site::Node(_) => false,
            };
            let (gap, slip) = self.evaluate(body, k, xi, project, state, poses, reference);
            min_gaps[body] = min_gaps[body].min(gap.v);
            list.push(Candidate {
                body,
                site,
                k,
                xi,
                gap,
                slip,
                free: self.element_free(k),
                pose_dof: self.free_slot[body].map(|s| 3 * s),
                derivatives: true,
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
        // the exact gaps of the screened nodes that could be a body's smallest, nearest first
        screened.sort_by(|a, b| a.2.total_cmp(&b.2));
        for &(body, j, bound) in &screened {
            if bound < min_gaps[body] {
                let (_, k, end) = self.surface.nodes[j];
                let p = self.element_dofs(k, state);
                let x = self.kins[k].position(&p, end as f64);
                let g = self.bodies[body].body.distance_at(&poses[body], x).phi;
                min_gaps[body] = min_gaps[body].min(g);
            }
        }
        Candidates { list, min_gaps }
    }

    /// `c` with its gap's and slip's derivatives (a candidate listed without them, open and
    /// carrying no force, that enters the contact set).
    fn with_derivatives(
        &self,
        c: &Candidate,
        state: &[f64],
        poses: &[Pose],
        reference: &Reference,
        lam: &Multipliers,
    ) -> Candidate {
        if c.derivatives {
            return *c;
        }
        let project = match c.site {
            Site::Point(i) => self.projected(&lam.points[i]),
            Site::Node(_) => false,
        };
        let (gap, slip) = self.evaluate(c.body, c.k, c.xi, project, state, poses, reference);
        Candidate {
            gap,
            slip,
            pose_dof: self.free_slot[c.body].map(|s| 3 * s),
            derivatives: true,
            ..*c
        }
    }

    /// Newton on equilibrium and the contact conditions at travel `t`, from `state`, the
    /// free bodies' `poses` and the multipliers `lam` (all updated in place).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn newton(
        &self,
        ws: &mut Workspace,
        state: &mut [f64],
        poses: &mut [Pose],
        lam: &mut Multipliers,
        reference: &Reference,
        t: f64,
        opts: &NewtonOptions,
        tol_gap: f64,
    ) -> Result<Converged, StepFailure> {
        let model = self.model;
        let nf = model.n_free();
        let nq = 3 * self.n_free_bodies();
        let size = model.size();
        let mut prev: Option<Vec<(usize, Site, Status)>> = None;
        let mut changes = 0usize;
        let mut last_force_tol = 0.0;
        let mut friction_rounds = 0usize;
        let mut fc = vec![0.0; model.n_dofs()];
        let mut r = vec![0.0; nf];
        let mut a = vec![0.0; nf];
        let gap_tol = tol_gap * size;
        for it in 0..=opts.max_iter {
            let excluded = self.project_points(state, poses, lam);
            let fint_floor = assemble_with_floor(model, state, &mut ws.fint, &mut ws.values);
            ws.assembled = false;
            let Candidates {
                list: mut cands,
                min_gaps,
            } = self.candidates(state, poses, reference, lam);
            // The contact set. After a few changes it switches to hysteresis within the
            // tolerances: an active point stays while λ ≥ −force_tol, a new one enters once
            // g < −gap_tol. Where a point's gap and force both vanish to round-off (the edge
            // of a region) the plain rule flips it in and out between iterates without end.
            let hysteresis = changes >= 6;
            let mut active: Vec<(usize, Status)> = Vec::new();
            for (i, c) in cands.iter().enumerate() {
                let [ln, _] = lam.get(c.body, c.site);
                let g = c.gap.v;
                if let Site::Node(j) = c.site {
                    if excluded[c.body * lam.n_nodes + j] {
                        continue;
                    }
                }
                let enters = if !hysteresis {
                    ln - self.r * g > 0.0
                } else if ln != 0.0 {
                    // (not λ − r g: the gap of an active point after a step is the
                    // linearization's error, and where the force vanishes too, at the edge of a
                    // region or where the skin lies on the body, r times it decides the set)
                    ln + last_force_tol > 0.0
                } else {
                    g < -gap_tol
                };
                if !enters {
                    lam.set(c.body, c.site, [0.0, 0.0]);
                    lam.set_status(c.body, c.site, Status::Stick);
                    continue;
                }
                let reach: f64 = (0..6)
                    .filter(|&q| c.free[q] != NOT_FREE)
                    .map(|q| c.gap.g[q].abs())
                    .sum::<f64>()
                    + if c.pose_dof.is_some() {
                        c.gap.g[6..].iter().map(|v| v.abs()).sum()
                    } else {
                        0.0
                    };
                if reach == 0.0 {
                    if g < -gap_tol {
                        let node = model.elements()[self.surface.elements[c.k].element].nodes
                            [c.xi as usize];
                        return Err(StepFailure::Supported { node, gap: g });
                    }
                    lam.set(c.body, c.site, [0.0, 0.0]);
                    continue;
                }
                let mu = self.bodies[c.body].body.friction;
                // friction states are kept through the iterations and changed only where a
                // converged iterate violates them (below): a decision on a far iterate's
                // forces flips nearby points (a node and a skin point beside it share their
                // tangential force) between stick and slip without end
                let status = match c.slip {
                    None => Status::Contact,
                    Some(_) => lam.status(c.body, c.site),
                };
                if let Status::Slip(sig) = status {
                    lam.set(c.body, c.site, [ln, mu * sig * ln]);
                } else if status == Status::Contact {
                    lam.set(c.body, c.site, [ln, 0.0]);
                }
                active.push((i, status));
            }
            if !lam.all_finite() {
                return Err(StepFailure::NotFinite);
            }
            // A loaded free body that touches nothing has no equilibrium: it moves along its
            // load until it touches. Its nearest candidates enter the contact set (the
            // Newton step then closes their gaps); one farther away than the model's size
            // is not held at all.
            for (b, slot) in self.free_slot.iter().enumerate() {
                if slot.is_none()
                    || self.body_load(b, t) == [0.0; 3]
                    || active.iter().any(|&(i, _)| cands[i].body == b)
                {
                    continue;
                }
                if min_gaps[b] > size {
                    return Err(StepFailure::Unheld { body: b });
                }
                let near = min_gaps[b] + gap_tol + 1e-9 * min_gaps[b].abs();
                for i in 0..cands.len() {
                    if cands[i].body == b && cands[i].gap.v <= near {
                        cands[i] = self.with_derivatives(&cands[i], state, poses, reference, lam);
                        let c = &cands[i];
                        let st = if c.slip.is_some() {
                            lam.status(c.body, c.site)
                        } else {
                            Status::Contact
                        };
                        active.push((i, st));
                    }
                }
            }
            let keys: Vec<(usize, Site, Status)> = active
                .iter()
                .map(|&(i, st)| (cands[i].body, cands[i].site, st))
                .collect();
            if let Some(p) = &prev {
                let same = p.len() == keys.len()
                    && p.iter().zip(&keys).all(|(x, y)| {
                        x.0 == y.0
                            && x.1 == y.1
                            && std::mem::discriminant(&x.2) == std::mem::discriminant(&y.2)
                            && x.2 == y.2
                    });
                if !same {
                    changes += 1;
                    if changes > opts.max_iter / 2 + 2 {
                        return Err(StepFailure::Cycling);
                    }
                }
            }
            // Contact forces on the structure, the bodies' residuals and the tangent terms.
            fc.fill(0.0);
            let mut rq = vec![0.0; nq];
            let mut kqq = DMatrix::<f64>::zeros(nq, nq);
            // K_uq as sparse columns: (free dof, body unknown, value)
            let mut kuq: Vec<(usize, usize, f64)> = Vec::new();
            for (b, slot) in self.free_slot.iter().enumerate() {
                if let Some(s) = slot {
                    let f = self.body_load(b, t);
                    for j in 0..3 {
                        rq[3 * s + j] -= f[j];
                    }
                }
            }
            let slots = &model.pattern().slots;
            for &(i, _) in &active {
                let c = &cands[i];
                let [ln, lt] = lam.get(c.body, c.site);
                let el = self.surface.elements[c.k].element;
                let dofs = element_dof_ids(model.elements()[el].nodes);
                let mut add = |sc: &Scalar, l: f64| {
                    if l == 0.0 {
                        return;
                    }
                    for q in 0..6 {
                        fc[dofs[q]] += l * sc.g[q];
                    }
                    let s = &slots[el];
                    for q in 0..6 {
                        for w in 0..6 {
                            let slot = s[6 * q + w];
                            if slot != NO_SLOT {
                                ws.values[slot as usize] -= l * sc.h[q][w];
                            }
                        }
                    }
                    if let Some(pd) = c.pose_dof {
                        for j in 0..3 {
                            rq[pd + j] -= l * sc.g[6 + j];
                            for jj in 0..3 {
                                kqq[(pd + j, pd + jj)] -= l * sc.h[6 + j][6 + jj];
                            }
                            for q in 0..6 {
                                if c.free[q] != NOT_FREE {
                                    kuq.push((c.free[q], pd + j, -l * sc.h[q][6 + j]));
                                }
                            }
                        }
                    }
                };
                add(&c.gap, ln);
                if let Some(s) = &c.slip {
                    add(s, lt);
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
            // bodies: forces [N] and moments / model size
            let mut load2 = 0.0;
            for (b, slot) in self.free_slot.iter().enumerate() {
                if let Some(s) = slot {
                    let f = self.body_load(b, t);
                    load2 += f[0] * f[0] + f[1] * f[1] + (f[2] / size).powi(2);
                    for j in 0..3 {
                        let w = if j == 2 { 1.0 / size } else { 1.0 };
                        r2 += (rq[3 * s + j] * w).powi(2);
                    }
                }
            }
            // the force scale of the state, not below the one at which tol is the float64
            // floor of the residual (a rigid motion with no force is exact to round-off)
            let floor = ROUNDOFF_FACTOR * f64::EPSILON * fint_floor / opts.tol;
            let scale = react2.sqrt().max(fc2.sqrt()).max(load2.sqrt()).max(floor);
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
            let inertia = match ws.factorize() {
                Ok(i) => i,
                Err(FactorError::Singular { .. }) => return Err(StepFailure::Singular),
                Err(FactorError::NotFinite) => return Err(StepFailure::NotFinite),
            };
            a.copy_from_slice(&r);
            ws.factor.solve_in_place(&mut a);
            // the constraint rows: (candidate, is the slip row, force column adds μσ∇s)
            let mut rows: Vec<Row> = Vec::new();
            for &(i, st) in &active {
                let c = &cands[i];
                let mu = self.bodies[c.body].body.friction;
                let w_slip = match st {
                    Status::Slip(sig) => mu * sig,
                    _ => 0.0,
                };
                rows.push(Row {
                    cand: i,
                    slip_row: false,
                    w_slip,
                });
                if st == Status::Stick {
                    rows.push(Row {
                        cand: i,
                        slip_row: true,
                        w_slip: 0.0,
                    });
                }
            }
            let m = rows.len();
            let unsym = rows.iter().any(|r| r.w_slip != 0.0);
            // Y = K⁻¹ W_u (one solve per row), Z = K⁻¹ K_uq (one per body unknown)
            let row_c = |row: &Row| row.scalar(&cands);
            let w_vec = |row: &Row, n: usize| -> Vec<f64> {
                // the force column over (u free dofs, q): ∇g + μσ∇s or the row itself
                let c = &cands[row.cand];
                let mut v = vec![0.0; n];
                let base = row_c(row);
                for q in 0..6 {
                    if c.free[q] != NOT_FREE {
                        v[c.free[q]] += base.g[q];
                        if row.w_slip != 0.0 {
                            v[c.free[q]] += row.w_slip * c.slip.as_ref().unwrap().g[q];
                        }
                    }
                }
                v
            };
            let mut ys: Vec<Vec<f64>> = Vec::with_capacity(m);
            for row in &rows {
                let mut y = w_vec(row, nf);
                ws.factor.solve_in_place(&mut y);
                ys.push(y);
            }
            let mut zs: Vec<Vec<f64>> = vec![vec![0.0; nf]; nq];
            for &(fi, l, v) in &kuq {
                zs[l][fi] += v;
            }
            let kuq_cols = zs.clone();
            for z in zs.iter_mut() {
                ws.factor.solve_in_place(z);
            }
            let dot_c = |row: &Row, v: &[f64]| -> f64 {
                let c = &cands[row.cand];
                let s = row_c(row);
                (0..6)
                    .filter(|&q| c.free[q] != NOT_FREE)
                    .map(|q| s.g[q] * v[c.free[q]])
                    .sum()
            };
            let cq = |row: &Row, l: usize| -> f64 {
                let c = &cands[row.cand];
                match c.pose_dof {
                    Some(pd) if l >= pd && l < pd + 3 => row_c(row).g[6 + l - pd],
                    _ => 0.0,
                }
            };
            let wq = |row: &Row, l: usize| -> f64 {
                let c = &cands[row.cand];
                match c.pose_dof {
                    Some(pd) if l >= pd && l < pd + 3 => {
                        let mut v = row_c(row).g[6 + l - pd];
                        if row.w_slip != 0.0 {
                            v += row.w_slip * c.slip.as_ref().unwrap().g[6 + l - pd];
                        }
                        v
                    }
                    _ => 0.0,
                }
            };
            let dotv = |x: &[f64], y: &[f64]| -> f64 { x.iter().zip(y).map(|(a, b)| a * b).sum() };
            let n = nq + m;
            let mut d = DMatrix::<f64>::zeros(n, n);
            let mut rhs = DVector::<f64>::zeros(n);
            for l in 0..nq {
                for l2 in 0..nq {
                    d[(l, l2)] = kqq[(l, l2)] - dotv(&kuq_cols[l], &zs[l2]);
                }
                for (j, row) in rows.iter().enumerate() {
                    d[(l, nq + j)] = dotv(&kuq_cols[l], &ys[j]) - wq(row, l);
                }
                rhs[l] = -rq[l] + dotv(&kuq_cols[l], &a);
            }
            for (j, row) in rows.iter().enumerate() {
                for l2 in 0..nq {
                    d[(nq + j, l2)] = cq(row, l2) - dot_c(row, &zs[l2]);
                }
                for j2 in 0..m {
                    d[(nq + j, nq + j2)] = dot_c(row, &ys[j2]);
                }
                rhs[nq + j] = -row_c(row).v + dot_c(row, &a);
            }
            // negate the constraint rows: the Schur complement SM of the symmetric KKT matrix
            for j in nq..n {
                for l in 0..n {
                    d[(j, l)] = -d[(j, l)];
                }
                rhs[j] = -rhs[j];
            }
            // A frictionless circle's rotation has no stiffness and no load (every force
            // passes through its centre): its row and column are round-off, which the
            // equilibration would scale up to unit size. It is held (Δangle = 0).
            // An unloaded free body that touches but carries no force yet is held for this
            // iteration: its pose has no stiffness at zero force (a frictionless body between
            // parallel skins is in neutral equilibrium along them), so its update would be
            // set by round-off; once its points carry force its pose is free again.
            let hold = |l: usize, d: &mut DMatrix<f64>, rhs: &mut DVector<f64>| {
                for j in 0..n {
                    d[(l, j)] = 0.0;
                    d[(j, l)] = 0.0;
                }
                d[(l, l)] = 1.0;
                rhs[l] = 0.0;
            };
            for (b, slot) in self.free_slot.iter().enumerate() {
                if let Some(s) = slot {
                    let unforced = self.body_load(b, t) == [0.0; 3]
                        && active.iter().all(|&(i, _)| {
                            let c = &cands[i];
                            c.body != b || lam.get(c.body, c.site)[0] == 0.0
                        });
                    if unforced {
                        for j in 0..3 {
                            hold(3 * s + j, &mut d, &mut rhs);
                        }
                    } else if self.turns_freely(b) {
                        hold(3 * s + 2, &mut d, &mut rhs);
                    }
                }
            }
            let z = if n == 0 {
                DVector::zeros(0)
            } else if unsym {
                smoothed_solve_general(&d, &rhs)
            } else {
                smoothed_solve_symmetric(&d, &rhs, &self.pose_floor(nq)).0
            };
            let (dq, dlam) = (z.rows(0, nq).into_owned(), z.rows(nq, m).into_owned());
            // Δu = −a − Z Δq + Y Δλ
            let mut du: Vec<f64> = a.iter().map(|v| -v).collect();
            for l in 0..nq {
                for (x, y) in du.iter_mut().zip(&zs[l]) {
                    *x -= y * dq[l];
                }
            }
            for j in 0..m {
                for (x, y) in du.iter_mut().zip(&ys[j]) {
                    *x += y * dlam[j];
                }
            }
            if du.iter().any(|v| !v.is_finite()) || z.iter().any(|v| !v.is_finite()) {
                return Err(StepFailure::NotFinite);
            }
            let mut corr = du
                .iter()
                .zip(&ws.disp_weight)
                .map(|(d, w)| (d * w).abs())
                .fold(0.0, f64::max);
            for l in 0..nq {
                let w = if l % 3 == 2 { 1.0 } else { 1.0 / size };
                corr = corr.max((dq[l] * w).abs());
            }
            let gaps_ok = cands.iter().all(|c| c.gap.v >= -gap_tol)
                && active.iter().all(|&(i, _)| cands[i].gap.v.abs() <= gap_tol);
            // λₙ ≥ 0 to the force tolerance: where the gap and the force both vanish (a beam
            // lying flat on a table beyond its contact edge) either set is exact, and the
            // active set may flip between iterates without any change of the state
            let force_tol = opts.tol * scale;
            last_force_tol = force_tol;
            let forces_ok = active.iter().all(|&(i, st)| {
                let c = &cands[i];
                let [ln, _] = lam.get(c.body, c.site);
                let s = c.slip.map_or(0.0, |s| s.v);
                ln >= -force_tol && (st != Status::Stick || s.abs() <= gap_tol)
            });
            // Coulomb's law on an iterate that is converged with its friction states: a
            // sticking point whose force exceeds μλₙ slides (against its force), a sliding
            // point whose slip turned against its force sticks
            // (candidate, new state, size of the violation relative to its tolerance)
            let mut violations: Vec<(usize, Status, f64)> = Vec::new();
            for &(i, st) in &active {
                let c = &cands[i];
                let [ln, lt] = lam.get(c.body, c.site);
                let mu = self.bodies[c.body].body.friction;
                let s = c.slip.map_or(0.0, |s| s.v);
                let bound = mu * ln.max(0.0) + force_tol;
                match st {
                    Status::Stick if lt.abs() > bound => {
                        violations.push((i, Status::Slip(lt.signum()), lt.abs() / bound));
                    }
                    Status::Slip(sig) if sig * s > gap_tol => {
                        violations.push((i, Status::Stick, sig * s / gap_tol));
                    }
                    _ => {}
                }
            }
            let roundoff = 64.0 * f64::EPSILON * (1.0 + state_norm(ws, state));
            let converged = it > 0
                && gaps_ok
                && forces_ok
                && corr <= opts.tol_disp
                && (rel <= opts.tol || corr <= roundoff);
            if converged && !violations.is_empty() {
                friction_rounds += 1;
                if friction_rounds > MAX_FRICTION_ROUNDS {
                    return Err(StepFailure::Cycling);
                }
                // one point per round, the worst: a switch changes the others' forces, and
                // releasing several stuck points at once can leave a free body with no
                // tangential hold at all (a singular system) where one release suffices
                let &(i, st, _) = violations
                    .iter()
                    .max_by(|a, b| a.2.total_cmp(&b.2))
                    .expect("violations is not empty");
                let c = &cands[i];
                lam.set_status(c.body, c.site, st);
                prev = None;
                continue;
            }
            if converged {
                let negative = self.constrained_negative(
                    ws,
                    inertia.negative,
                    &d,
                    nq,
                    &rows,
                    &cands,
                    unsym,
                    &kuq_cols,
                    &zs,
                );
                // a point whose force converged to a round-off negative (≥ −force_tol) carries
                // none: it is not reported
                let contacts = active
                    .iter()
                    .filter(|&&(i, _)| lam.get(cands[i].body, cands[i].site)[0] >= 0.0)
                    .map(|&(i, st)| {
                        self.point(&cands[i], state, poses, reference, lam, st == Status::Stick)
                    })
                    .collect();
                let reactions = model
                    .fixed()
                    .iter()
                    .enumerate()
                    .map(|(d, &f)| if f { ws.fint[d] - fc[d] } else { 0.0 })
                    .collect();
                let penetration = cands
                    .iter()
                    .map(|c| (-c.gap.v).max(0.0))
                    .fold(0.0, f64::max);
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
            for (b, slot) in self.free_slot.iter().enumerate() {
                if let Some(s) = slot {
                    poses[b].x += alpha * dq[3 * s];
                    poses[b].y += alpha * dq[3 * s + 1];
                    poses[b].angle += alpha * dq[3 * s + 2];
                }
            }
            for (j, row) in rows.iter().enumerate() {
                let c = &cands[row.cand];
                let mut l = lam.get(c.body, c.site);
                if row.slip_row {
                    l[1] += alpha * dlam[j];
                } else {
                    l[0] += alpha * dlam[j];
                    if row.w_slip != 0.0 {
                        l[1] = row.w_slip * l[0];
                    }
                }
                lam.set(c.body, c.site, l);
            }
            prev = Some(keys);
        }
        Err(StepFailure::Iterations(f64::NAN))
    }

    /// n₋ of the Hessian on the tangent space of the active constraints (sliding points
    /// counted as frictionless): n₋(K) + n₋(SM) − rank(C).
    #[allow(clippy::too_many_arguments)]
    fn constrained_negative(
        &self,
        ws: &mut Workspace,
        k_negative: usize,
        sm: &DMatrix<f64>,
        nq: usize,
        rows: &[Row],
        cands: &[Candidate],
        unsym: bool,
        kuq_cols: &[Vec<f64>],
        zs: &[Vec<f64>],
    ) -> usize {
        let n = sm.nrows();
        if n == 0 {
            return k_negative;
        }
        let nf = self.model.n_free();
        let row_c = |row: &Row| row.scalar(cands);
        let sym = if unsym {
            // rebuild the Schur complement with the constraint rows as the force columns
            let grads: Vec<Vec<f64>> = rows
                .iter()
                .map(|row| {
                    let c = &cands[row.cand];
                    let mut v = vec![0.0; nf];
                    for q in 0..6 {
                        if c.free[q] != NOT_FREE {
                            v[c.free[q]] += row_c(row).g[q];
                        }
                    }
                    v
                })
                .collect();
            let ys: Vec<Vec<f64>> = grads
                .iter()
                .map(|g| {
                    let mut y = g.clone();
                    ws.factor.solve_in_place(&mut y);
                    y
                })
                .collect();
            let dotv = |x: &[f64], y: &[f64]| -> f64 { x.iter().zip(y).map(|(a, b)| a * b).sum() };
            let mut s = sm.clone();
            let m = rows.len();
            for j in 0..m {
                for l in 0..nq {
                    let cq = match cands[rows[j].cand].pose_dof {
                        Some(pd) if l >= pd && l < pd + 3 => row_c(&rows[j]).g[6 + l - pd],
                        _ => 0.0,
                    };
                    let v = dotv(&kuq_cols[l], &ys[j]) - cq;
                    s[(l, nq + j)] = v;
                    s[(nq + j, l)] = -(cq - dotv(&grads[j], &zs[l]));
                }
                for j2 in 0..m {
                    s[(nq + j, nq + j2)] = -dotv(&grads[j], &ys[j2]);
                }
            }
            s
        } else {
            sm.clone()
        };
        let (_, neg, _) = smoothed_solve_symmetric(&sym, &DVector::zeros(n), &self.pose_floor(nq));
        // rank of the constraint Jacobian over (u, q) (translations and rotations scaled by
        // the model size), from its Gram matrix
        let m = rows.len();
        let size = self.model.size();
        let mut gram = DMatrix::<f64>::zeros(m, m);
        let entries: Vec<Vec<(usize, f64)>> = rows
            .iter()
            .map(|row| {
                let c = &cands[row.cand];
                let s = row_c(row);
                let mut v: Vec<(usize, f64)> = (0..6)
                    .filter(|&q| c.free[q] != NOT_FREE)
                    .map(|q| {
                        (
                            c.free[q],
                            s.g[q] * if q % 3 == 2 { 1.0 / size } else { 1.0 },
                        )
                    })
                    .collect();
                if let Some(pd) = c.pose_dof {
                    for j in 0..3 {
                        let w = if j == 2 { 1.0 / size } else { 1.0 };
                        v.push((nf + pd + j, s.g[6 + j] * w));
                    }
                }
                v
            })
            .collect();
        for i in 0..m {
            for j in 0..m {
                let mut v = 0.0;
                for &(a, x) in &entries[i] {
                    for &(b, y) in &entries[j] {
                        if a == b {
                            v += x * y;
                        }
                    }
                }
                gram[(i, j)] = v;
            }
        }
        if m == 0 {
            return k_negative + neg;
        }
        let ev = SymmetricEigen::new(gram).eigenvalues;
        let emax = ev.iter().fold(0.0f64, |x, v| x.max(v.abs()));
        let rank = ev.iter().filter(|&&v| v > 1e-12 * emax).count();
        (k_negative + neg).saturating_sub(rank)
    }

    fn point(
        &self,
        c: &Candidate,
        state: &[f64],
        poses: &[Pose],
        reference: &Reference,
        lam: &Multipliers,
        sticking: bool,
    ) -> ContactPoint {
        let el = self.surface.elements[c.k].element;
        let p = self.element_dofs(c.k, state);
        let position = self.kins[c.k].position(&p, c.xi);
        let b = &self.bodies[c.body].body;
        let pose = poses[c.body];
        // the force on the structure per unit λ: ∂g/∂x and ∂s/∂x at the skin point
        let x = [
            super::dual::D2::<2>::variable(position[0], 0),
            super::dual::D2::<2>::variable(position[1], 1),
        ];
        let y_ref = (b.friction > 0.0).then(|| {
            let xr = self.kins[c.k].position(&self.element_dofs(c.k, reference.state), c.xi);
            to_body_plain(xr, &reference.poses[c.body])
        });
        let m = measure(&to_body(&x, &pose_constant::<2>(&pose)), b, y_ref);
        let [ln, lt] = lam.get(c.body, c.site);
        let mut force = [ln * m.gap.g[0], ln * m.gap.g[1]];
        if let Some(s) = &m.slip {
            force[0] += lt * s.g[0];
            force[1] += lt * s.g[1];
        }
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
            normal: [m.gap.g[0], m.gap.g[1]],
            tangent: super::measure::to_world_vector(m.tangent, &pose),
            force: ln,
            tangential_force: lt,
            force_vector: force,
            slip: m.slip.map_or(0.0, |s| s.v),
            sticking,
            gap: c.gap.v,
        }
    }
}

/// One row of the constraint block: the gap of a contact point, or the slip of a sticking
/// one; `w_slip` = μσ on a sliding point (its force column is ∇g + μσ∇s).
struct Row {
    cand: usize,
    slip_row: bool,
    w_slip: f64,
}

impl Row {
    /// The constrained scalar of the row: the candidate's gap, or its slip.
    fn scalar<'a>(&self, cands: &'a [Candidate]) -> &'a Scalar {
        let c = &cands[self.cand];
        if self.slip_row {
            c.slip.as_ref().expect("stick row without slip")
        } else {
            &c.gap
        }
    }
}

/// A congruence scaling that equilibrates the diagonal of a symmetric matrix (its inertia is
/// unchanged): 1/√|a_ii|, or 1/√(row max) where the diagonal vanishes.
/// `floor[i]` bounds the diagonal used from below (a reference stiffness for the rows of a
/// body's pose, whose stiffness vanishes with its contact forces: a row of round-off must not
/// be scaled up to unit size).
fn symmetric_scaling(a: &DMatrix<f64>, floor: &[f64]) -> Vec<f64> {
    (0..a.nrows())
        .map(|i| {
            let f = floor.get(i).copied().unwrap_or(0.0);
            if f > 0.0 {
                return 1.0 / a[(i, i)].abs().max(f).sqrt();
            }
            let d = a[(i, i)].abs();
            let rmax = a.row(i).iter().fold(0.0f64, |x, v| x.max(v.abs()));
            let v = if d > 1e-12 * rmax { d } else { rmax };
            if v > 0.0 {
                1.0 / v.sqrt()
            } else {
                1.0
            }
        })
        .collect()
}

/// Solve the symmetric system by its (scaled) eigendecomposition with the Tikhonov-smoothed
/// inverse ev/(ev² + ε²): constraints that are redundant (two elements whose closest points
/// are their shared node) or nearly so share their force instead of making the system
/// singular; a direction with no stiffness and no load (a frictionless circle's rotation)
/// gets no update. At the converged state, where the right-hand side vanishes, the smoothing
/// changes nothing. Returns (solution, negative eigenvalues, zero eigenvalues).
fn smoothed_solve_symmetric(
    a: &DMatrix<f64>,
    rhs: &DVector<f64>,
    floor: &[f64],
) -> (DVector<f64>, usize, usize) {
    let n = a.nrows();
    let t = symmetric_scaling(a, floor);
    let mut s = a.clone();
    for i in 0..n {
        for j in 0..n {
            s[(i, j)] = t[i] * 0.5 * (a[(i, j)] + a[(j, i)]) * t[j];
        }
    }
    let b = DVector::from_iterator(n, (0..n).map(|i| t[i] * rhs[i]));
    let eig = SymmetricEigen::new(s);
    let smax = eig.eigenvalues.iter().fold(0.0f64, |x, v| x.max(v.abs()));
    let cut = 1e-12 * smax;
    let eps = 1e-10 * smax;
    let mut z = eig.eigenvectors.transpose() * &b;
    for (zi, &ev) in z.iter_mut().zip(eig.eigenvalues.iter()) {
        *zi *= if ev == 0.0 {
            0.0
        } else {
            ev / (ev * ev + eps * eps)
        };
    }
    let neg = eig.eigenvalues.iter().filter(|&&v| v < -cut).count();
    let zero = eig.eigenvalues.iter().filter(|&&v| v.abs() <= cut).count();
    let x = eig.eigenvectors * z;
    (
        DVector::from_iterator(n, (0..n).map(|i| t[i] * x[i])),
        neg,
        zero,
    )
}

/// 1 / max |v| of a row or column (1 if it is zero): its equilibration factor.
fn inverse_max_abs<'a>(v: impl Iterator<Item = &'a f64>) -> f64 {
    let m = v.fold(0.0f64, |x, v| x.max(v.abs()));
    if m > 0.0 {
        1.0 / m
    } else {
        1.0
    }
}

/// Solve the unsymmetric system (friction) by the SVD of its row- and column-equilibrated
/// form with the same smoothing.
fn smoothed_solve_general(a: &DMatrix<f64>, rhs: &DVector<f64>) -> DVector<f64> {
    let n = a.nrows();
    let rs: Vec<f64> = (0..n).map(|i| inverse_max_abs(a.row(i).iter())).collect();
    let mut s = a.clone();
    for i in 0..n {
        for j in 0..n {
            s[(i, j)] *= rs[i];
        }
    }
    let cs: Vec<f64> = (0..n)
        .map(|j| inverse_max_abs(s.column(j).iter()))
        .collect();
    for i in 0..n {
        for j in 0..n {
            s[(i, j)] *= cs[j];
        }
    }
    let b = DVector::from_iterator(n, (0..n).map(|i| rs[i] * rhs[i]));
    let svd = s.svd(true, true);
    let (u, vt) = (svd.u.unwrap(), svd.v_t.unwrap());
    let smax = svd.singular_values.iter().fold(0.0f64, |x, v| x.max(*v));
    let eps = 1e-10 * smax;
    // directions without stiffness (a free body held only by sliding points turns freely)
    // get no update: their right-hand side is round-off, and the smoothed inverse would
    // amplify it up to 1/(2ε)
    let cut = 1e-12 * smax;
    let mut z = u.transpose() * &b;
    for (zi, &sv) in z.iter_mut().zip(svd.singular_values.iter()) {
        *zi *= if sv <= cut {
            0.0
        } else {
            sv / (sv * sv + eps * eps)
        };
    }
    let x = vt.transpose() * z;
    DVector::from_iterator(n, (0..n).map(|j| cs[j] * x[j]))
}

fn state_norm(ws: &Workspace, state: &[f64]) -> f64 {
    ws.free_dofs
        .iter()
        .zip(&ws.disp_weight)
        .map(|(&g, w)| (state[g] * w).abs())
        .fold(0.0, f64::max)
}
