//! The self-contact load of a path and its exact gradient.
//!
//! Members touch when the distance d between two element chords falls to the sum of their
//! half thicknesses (the rule and the pair selection of [`crate::contact::selfcheck`]), or a
//! free node's skin reaches the base plane. The signed gap of the closest pair,
//! g(u, p) = d(X + u) − (h_a + h_b)/2 (or y_n + w_n − h_n/2 − base), vanishes at the self-contact load
//! λs: g(u(λs, p), p) = 0. With u_λ = K⁻¹F, u_p = −K⁻¹ ∂R/∂p and the adjoint K ψ = ∂g/∂u,
//!
//! ```text
//! dλs/dp = −(∂g/∂p − ψᵀ ∂R/∂p) / (ψᵀ F)
//! ```
//!
//! (one solve). ∂d/∂x of the closest point pair is the unit normal n (x to its projection
//! c = a + t(b − a) on the other segment: ∂d/∂x = n, ∂d/∂a = −(1 − t) n, ∂d/∂b = −t n), the
//! thickness h = √(12 I/A) moves with dh = h/2 (dI/I − dA/A). The gap is piecewise smooth:
//! where the closest pair or the closest feature (an end or the interior of a segment)
//! changes, λs has one-sided derivatives only.

use super::actions::residual_design_derivatives;
use super::quantities::{free_dot, tight_newton, Adjoint};
use super::DesignField;
use crate::contact::selfcheck::{base_nodes, candidate_pairs, segment_distance};
use crate::control::continuation::CriticalPoint;
use crate::control::{newton_fixed_load, Path, Workspace};
use crate::error::{Error, Result};
use crate::model::Model;

/// Which feature is closest.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GapKind {
    /// elements a and b
    Members { a: usize, b: usize },
    /// a free node and the base plane
    BelowBase { node: usize },
}

/// The smallest signed gap of a state and its partial derivatives.
#[derive(Clone, Debug)]
pub struct Gap {
    /// [m]; negative: in contact
    pub value: f64,
    pub kind: GapKind,
    /// ∂g/∂(x, y) of node positions (current = undeformed + displacement): (node, gradient)
    pub dpos: Vec<(usize, [f64; 2])>,
    /// ∂g/∂h of element thicknesses: (element, −1/2)
    pub dh: Vec<(usize, f64)>,
}

/// The signed-gap function of one model (thickness per element [m], optional base plane y).
pub struct GapFunction {
    pairs: Vec<(usize, usize)>,
    half: Vec<f64>,
    base: Option<f64>,
}

/// Distance from `x` to segment ab and its derivatives with respect to x, a, b.
fn point_segment(x: [f64; 2], a: [f64; 2], b: [f64; 2]) -> (f64, [[f64; 2]; 3]) {
    let e = [b[0] - a[0], b[1] - a[1]];
    let l2 = e[0] * e[0] + e[1] * e[1];
    let t = if l2 > 0.0 {
        (((x[0] - a[0]) * e[0] + (x[1] - a[1]) * e[1]) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let r = [x[0] - a[0] - t * e[0], x[1] - a[1] - t * e[1]];
    let d = r[0].hypot(r[1]);
    let n = if d > 0.0 {
        [r[0] / d, r[1] / d]
    } else {
        [0.0, 0.0]
    };
    (
        d,
        [
            n,
            [-(1.0 - t) * n[0], -(1.0 - t) * n[1]],
            [-t * n[0], -t * n[1]],
        ],
    )
}

impl GapFunction {
    /// Pairs as [`crate::contact::selfcheck::candidate_pairs`] selects them: no shared
    /// node, and an undeformed skin gap of at least the junction margin.
    pub fn new(model: &Model, thickness: &[f64], base: Option<f64>) -> Self {
        let half: Vec<f64> = thickness.iter().map(|h| 0.5 * h).collect();
        let pairs = candidate_pairs(model, &half);
        Self { pairs, half, base }
    }

    /// The smallest signed gap at `state` (3n).
    pub fn gap(&self, model: &Model, state: &[f64]) -> Gap {
        let x0 = model.nodes();
        let pos = |n: usize| [x0[n][0] + state[3 * n], x0[n][1] + state[3 * n + 1]];
        let mut best = Gap {
            value: f64::INFINITY,
            kind: GapKind::BelowBase { node: 0 },
            dpos: vec![],
            dh: vec![],
        };
        if let Some(base) = self.base {
            for bn in base_nodes(model, &self.half, base) {
                let g = pos(bn.node)[1] - bn.offset - base;
                if g < best.value {
                    best = Gap {
                        value: g,
                        kind: GapKind::BelowBase { node: bn.node },
                        dpos: vec![(bn.node, [0.0, 1.0])],
                        dh: vec![(bn.element, -0.5)],
                    };
                }
            }
        }
        let els = model.elements();
        for &(a, b) in &self.pairs {
            let [a0, a1] = els[a].nodes;
            let [b0, b1] = els[b].nodes;
            let allowed = self.half[a] + self.half[b];
            // chords that cross (a step that jumped past the first touch): the closest
            // distance is 0, not an end point's; no position derivative (the root of the gap
            // lies before any crossing, where an end point's distance is the distance)
            if segment_distance(pos(a0), pos(a1), pos(b0), pos(b1)) == 0.0 && -allowed < best.value
            {
                best = Gap {
                    value: -allowed,
                    kind: GapKind::Members { a, b },
                    dpos: vec![],
                    dh: vec![(a, -0.5), (b, -0.5)],
                };
            }
            let cands = [(a0, b0, b1), (a1, b0, b1), (b0, a0, a1), (b1, a0, a1)];
            for (xn, sa, sb) in cands {
                let (d, g) = point_segment(pos(xn), pos(sa), pos(sb));
                if d - allowed < best.value {
                    best = Gap {
                        value: d - allowed,
                        kind: GapKind::Members { a, b },
                        dpos: vec![(xn, g[0]), (sa, g[1]), (sb, g[2])],
                        dh: vec![(a, -0.5), (b, -0.5)],
                    };
                }
            }
        }
        best
    }
}

/// ∂g/∂u (3n) of a gap.
fn gap_du(model: &Model, g: &Gap) -> Vec<f64> {
    let mut v = vec![0.0; model.n_dofs()];
    for &(n, d) in &g.dpos {
        v[3 * n] += d[0];
        v[3 * n + 1] += d[1];
    }
    v
}

/// Explicit ∂g/∂p of a gap for a field (nodes move with dX; thickness with the field's dEA,
/// dEI through h = √(12 I/A)).
fn gap_dp(model: &Model, g: &Gap, f: &DesignField) -> f64 {
    let mut s = 0.0;
    for &(n, d) in &g.dpos {
        s += d[0] * f.dx[n][0] + d[1] * f.dx[n][1];
    }
    for &(e, c) in &g.dh {
        let sec = &model.elements()[e].section;
        let h = (12.0 * sec.ei / sec.ea).sqrt();
        s += c * 0.5 * h * (f.dei[e] / sec.ei - f.dea[e] / sec.ea);
    }
    s
}

/// The self-contact load factor and its gradient.
#[derive(Clone, Debug)]
pub struct SelfContactSensitivity {
    pub load_factor: f64,
    pub kind: GapKind,
    /// per field: dλs/dp
    pub gradient: Vec<f64>,
    /// the state at λs (3n)
    pub state: Vec<f64>,
}

/// The load factor in (`lo`, `hi`] at which the gap of the equilibrium under `lambda·fref`
/// first closes, given the converged state `state_lo` at `lo` (gap > 0) on a stable path
/// and `hi` (gap ≤ 0 there); Newton on λ with dg/dλ = ψᵀF, safeguarded by bisection, each
/// iterate brought to equilibrium from `state_lo`. Then dλs/dp for each field.
pub fn self_contact_load(
    model: &Model,
    fref: &[f64],
    gapf: &GapFunction,
    lo: f64,
    state_lo: &[f64],
    hi: f64,
    fields: &[DesignField],
) -> Result<SelfContactSensitivity> {
    let fref_norm = fref.iter().map(|v| v * v).sum::<f64>().sqrt();
    let opts = tight_newton();
    let (mut a, mut b) = (lo, hi);
    let mut lam = 0.5 * (lo + hi);
    let mut ws = Workspace::new(model);
    let mut state = state_lo.to_vec();
    let mut out = None;
    for _ in 0..80 {
        state.copy_from_slice(state_lo);
        ws.assembled = false;
        newton_fixed_load(&mut ws, &mut state, lam, fref, fref_norm, &opts).map_err(|e| {
            Error::Convergence(format!(
                "equilibrium at load factor {lam} (locating a self-contact): {e:?}"
            ))
        })?;
        let g = gapf.gap(model, &state);
        let mut adj = Adjoint::new(model, &state)?;
        let psi = adj.solve_global(&gap_du(model, &g));
        let slope = free_dot(model, &psi, fref);
        if g.value > 0.0 {
            a = lam;
        } else {
            b = lam;
        }
        let done = g.value.abs() <= 1e-13 * gapf.half.iter().fold(0.0f64, |m, h| m.max(*h))
            || (b - a) <= 1e-15 * b.abs();
        if done {
            out = Some((g, psi, slope, adj));
            break;
        }
        let mut next = lam - g.value / slope;
        if !(next > a && next < b && slope.is_finite()) {
            next = 0.5 * (a + b);
        }
        lam = next;
    }
    let Some((g, psi, slope, adj)) = out else {
        return Err(Error::Convergence(
            "the self-contact load was not located in 80 iterations".into(),
        ));
    };
    let state = adj.state().to_vec();
    let gradient = fields
        .iter()
        .zip(residual_design_derivatives(model, &state, fields))
        .map(|(f, rp)| -(gap_dp(model, &g, f) - free_dot(model, &psi, &rp)) / slope)
        .collect();
    Ok(SelfContactSensitivity {
        load_factor: lam,
        kind: g.kind,
        gradient,
        state,
    })
}

/// Where the first self-contact of a traced path lies before its first critical point `cp`
/// (at `lam_c`, infinity if none), as FinRay.max_allowable_force screens it: `(s, hi)` with
/// the state s − 1 free of contact and the contact closed at load factor `hi` (the state s's,
/// or the critical point's when the step to s passes it and the members already touch
/// there). None when the critical point, a turning back of the load or a loss of stability
/// comes first.
pub fn self_contact_bracket(
    model: &Model,
    gapf: &GapFunction,
    path: &Path,
    cp: Option<&CriticalPoint>,
    lam_c: f64,
) -> Option<(usize, f64)> {
    let n = path.states.len();
    for s in 1..=n {
        if cp.is_some_and(|c| c.step + 1 == s) {
            // the step from s − 1 passes the critical point (the path may end there)
            let c = cp.expect("checked");
            return (gapf.gap(model, &c.state).value < 0.0).then_some((s, lam_c));
        }
        if s == n {
            return None;
        }
        let lam = path.load_factors[s];
        if lam <= path.load_factors[s - 1]
            || lam > lam_c
            || path.negative_pivots[s].is_some_and(|k| k != 0)
        {
            return None;
        }
        if gapf.gap(model, &path.states[s]).value < 0.0 {
            return Some((s, lam));
        }
    }
    None
}
