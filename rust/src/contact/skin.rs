//! The finger's contact surfaces: a member's skin, offset from its centerline, and the gap
//! between a skin point and a rigid body with its exact derivatives.
//!
//! Inside a co-rotational element the skin follows the element's own local displacement
//! field ([`local_field`]): the chord, plus the transverse deflection v(ξ) of the local end
//! rotations θ₁, θ₂, plus the offset along the cross-section turned by the section rotation
//! ψ(ξ). For an Euler–Bernoulli element v is the Hermite cubic and ψ its slope; for a
//! shear-flexible (Timoshenko) element, shear parameter Φ = 12EI/(κGA L0²) as in
//! [`crate::element`], v is the interdependent cubic of the Timoshenko element and ψ its
//! quadratic section rotation (the field whose end moments are the element's local bending
//! law). The skin point at ξ ∈ [0, 1] is the centerline point moved by `side · offset` along
//! the section's left normal (side = +1: the left of the element's node-1 → node-2
//! direction). At a node (ξ = 0 or 1) the section rotation is the node's own rotation, so
//! neighbouring elements agree. The gap is φ(skin point), φ the body's signed distance; its
//! gradient and Hessian with respect to the six element dofs and ξ come from forward-mode AD
//! ([`D2`]).

use super::dual::D2;
use super::shapes::{Body, Pose};
use crate::element::{Geometry, Releases, Section};
use crate::error::{invalid, Result};
use crate::model::Model;

/// One element of a contact surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SkinElement {
    pub element: usize,
    /// +1: the skin on the left of the element's node-1 → node-2 direction, −1: the right
    pub side: f64,
    /// distance of the skin from the centerline [m] (h/2 for a member of thickness h)
    pub offset: f64,
}

/// The contact surface: skin elements in order along the surface (each sharing a node with
/// the next one, as a member's elements do), with the arc length of each element's start.
#[derive(Clone, Debug)]
pub struct Surface {
    pub elements: Vec<SkinElement>,
    /// arc length [m] along the undeformed centerline at the start of each element (the end
    /// that continues the chain)
    pub s_start: Vec<f64>,
    /// does the surface run through each element from its node 1 to its node 2?
    pub forward: Vec<bool>,
    /// the surface's distinct nodes, each with the (surface element index, end) that owns it
    pub nodes: Vec<(usize, usize, usize)>,
}

impl Surface {
    /// Check and order a contact surface on `model`. Elements are taken in the given order;
    /// arc length restarts from the running total where consecutive elements do not share a
    /// node (several members on one surface).
    pub fn new(model: &Model, elements: Vec<SkinElement>) -> Result<Self> {
        if elements.is_empty() {
            return Err(invalid("a contact surface needs at least one element"));
        }
        let m = model.n_elements();
        let mut seen = vec![false; m];
        for se in &elements {
            if se.element >= m {
                return Err(invalid(format!(
                    "contact surface element {} is out of range (the model has {m} elements)",
                    se.element
                )));
            }
            if seen[se.element] {
                return Err(invalid(format!(
                    "contact surface lists element {} twice",
                    se.element
                )));
            }
            seen[se.element] = true;
            if !(se.side == 1.0 || se.side == -1.0) {
                return Err(invalid(format!(
                    "contact surface side must be +1 or -1, got {}",
                    se.side
                )));
            }
            if !(se.offset.is_finite() && se.offset >= 0.0) {
                return Err(invalid(format!(
                    "skin offset of element {} must be finite and >= 0, got {}",
                    se.element, se.offset
                )));
            }
        }
        let els = model.elements();
        let mut s_start = Vec::with_capacity(elements.len());
        let mut forward = Vec::with_capacity(elements.len());
        let mut s = 0.0;
        let mut prev_end: Option<usize> = None;
        for (k, se) in elements.iter().enumerate() {
            let [a, b] = els[se.element].nodes;
            // run forward unless the chain arrives at node 2 (or the next element needs it)
            let fwd = match prev_end {
                Some(p) => p != b,
                None => match elements.get(k + 1) {
                    Some(next) => {
                        let nn = els[next.element].nodes;
                        !nn.contains(&a) || nn.contains(&b)
                    }
                    None => true,
                },
            };
            s_start.push(s);
            forward.push(fwd);
            s += els[se.element].geometry.l0;
            prev_end = Some(if fwd { b } else { a });
        }
        let mut owner = vec![usize::MAX; model.n_nodes()];
        let mut nodes = Vec::new();
        for (k, se) in elements.iter().enumerate() {
            for (end, &node) in els[se.element].nodes.iter().enumerate() {
                if owner[node] == usize::MAX {
                    owner[node] = k;
                    nodes.push((node, k, end));
                }
            }
        }
        Ok(Self {
            elements,
            s_start,
            forward,
            nodes,
        })
    }

    /// Arc length [m] of the point ξ of surface element `k`.
    pub fn arc_length(&self, model: &Model, k: usize, xi: f64) -> f64 {
        let l0 = model.elements()[self.elements[k].element].geometry.l0;
        self.s_start[k] + if self.forward[k] { xi } else { 1.0 - xi } * l0
    }
}

/// Where the gap along an element is smallest (see [`SkinKinematics::foot`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Foot {
    /// an interior local minimum at ξ
    Interior(f64),
    /// the gap keeps decreasing out of the element at this end (0: node 1, 1: node 2)
    End(usize),
}

/// The fixed data of one element needed for its skin kinematics.
#[derive(Clone, Copy, Debug)]
pub struct SkinKinematics {
    pub x1: [f64; 2],
    pub geometry: Geometry,
    pub section: Section,
    pub releases: Releases,
    pub side: f64,
    pub offset: f64,
}

impl SkinKinematics {
    pub fn new(model: &Model, se: &SkinElement) -> Self {
        let el = &model.elements()[se.element];
        Self {
            x1: model.nodes()[el.nodes[0]],
            geometry: el.geometry,
            section: el.section,
            releases: el.releases,
            side: se.side,
            offset: se.offset,
        }
    }

    /// The skin point (x, y) [m] for the element dofs and ξ given as AD numbers
    /// (`v[0..6]` = u₁, w₁, θ₁, u₂, w₂, θ₂; `v[6]` = ξ).
    pub fn point<const N: usize>(&self, v: &[D2<N>; 7]) -> [D2<N>; 2] {
        let g = &self.geometry;
        let dx = (v[3] - v[0]).add_const(g.dx0);
        let dy = (v[4] - v[1]).add_const(g.dy0);
        let l = (dx * dx + dy * dy).sqrt();
        let inv_l = l.recip();
        let c = dx * inv_l;
        let s = dy * inv_l;
        // rigid rotation of the chord α, then local end rotations θᵢ − α on (−π, π]
        let cos_a = c.scale(g.c0) + s.scale(g.s0);
        let sin_a = s.scale(g.c0) - c.scale(g.s0);
        let alpha = sin_a.atan2(&cos_a);
        let wrap = |t: D2<N>| {
            let raw = t.v;
            t.with_value(raw.sin().atan2(raw.cos()))
        };
        let mut t1 = wrap(v[2] - alpha);
        let mut t2 = wrap(v[5] - alpha);
        // a released end turns freely: the rotation at which its moment vanishes
        let phi = self.section.shear_parameter(g.l0);
        let ratio = (2.0 - phi) / (4.0 + phi);
        match self.releases {
            [true, false] => t1 = t2.scale(-ratio),
            [false, true] => t2 = t1.scale(-ratio),
            [true, true] => {
                t1 = D2::constant(0.0);
                t2 = D2::constant(0.0);
            }
            [false, false] => {}
        }
        let xi = v[6];
        let (v_l, psi) = local_field(t1, t2, xi, D2::constant(phi));
        let defl = l * v_l;
        let (cp, sp) = (psi.cos(), psi.sin());
        // the section's direction t = R(ψ)(c, s); its left normal (−t_y, t_x)
        let ty = s * cp + c * sp;
        let tx = c * cp - s * sp;
        let k = self.side * self.offset;
        let x = v[0].add_const(self.x1[0]) + xi * dx - defl * s - ty.scale(k);
        let y = v[1].add_const(self.x1[1]) + xi * dy + defl * c + tx.scale(k);
        [x, y]
    }

    /// Gap φ(skin point) and its derivatives with respect to (the six dofs, ξ).
    pub fn gap(&self, p: &[f64; 6], xi: f64, body: &Body, pose: &Pose) -> D2<7> {
        let mut v = [D2::<7>::constant(0.0); 7];
        for i in 0..6 {
            v[i] = D2::variable(p[i], i);
        }
        v[6] = D2::variable(xi, 6);
        compose(&self.point(&v), body, pose)
    }

    /// Gap and its derivatives with respect to the six dofs at a fixed ξ (a material point).
    pub fn gap_at(&self, p: &[f64; 6], xi: f64, body: &Body, pose: &Pose) -> D2<6> {
        let mut v = [D2::<6>::constant(0.0); 7];
        for i in 0..6 {
            v[i] = D2::variable(p[i], i);
        }
        v[6] = D2::constant(xi);
        compose(&self.point(&v), body, pose)
    }

    /// The skin point of the material point ξ as AD numbers over the element's six dofs
    /// (variables 0..6 of `N` ≥ 6; the others are left for the caller, e.g. a body's pose).
    pub fn point_dofs<const N: usize>(&self, p: &[f64; 6], xi: f64) -> [D2<N>; 2] {
        let mut v = [D2::<N>::constant(0.0); 7];
        for i in 0..6 {
            v[i] = D2::variable(p[i], i);
        }
        v[6] = D2::constant(xi);
        self.point(&v)
    }

    /// The skin point as AD numbers over the element's six dofs (variables 0..6) and ξ (the
    /// last variable, `N − 1`); the variables between are left for the caller (a body's pose).
    pub fn point_dofs_xi<const N: usize>(&self, p: &[f64; 6], xi: f64) -> [D2<N>; 2] {
        let mut v = [D2::<N>::constant(0.0); 7];
        for i in 0..6 {
            v[i] = D2::variable(p[i], i);
        }
        v[6] = D2::variable(xi, N - 1);
        self.point(&v)
    }

    /// The foot of the gap along the element from ξ₀: the local minimum of g(ξ) reached by a
    /// descent from ξ₀ (Newton where d²g/dξ² > 0, else a quarter-element step downhill), or
    /// the end of the element it runs out of.
    pub fn foot(&self, p: &[f64; 6], xi0: f64, body: &Body, pose: &Pose) -> Foot {
        let mut xi = xi0.clamp(0.0, 1.0);
        for _ in 0..60 {
            let d = self.gap_along(p, xi, body, pose);
            let (d1, d2) = (d.g[0], d.h[0][0]);
            if (xi == 0.0 && d1 >= 0.0) || (xi == 1.0 && d1 <= 0.0) {
                return Foot::End(xi as usize);
            }
            let step = if d2 > 0.0 {
                (-d1 / d2).clamp(-0.25, 0.25)
            } else {
                -0.25 * d1.signum()
            };
            let next = (xi + step).clamp(0.0, 1.0);
            if (next - xi).abs() <= 1e-14 {
                return Foot::Interior(next);
            }
            xi = next;
        }
        Foot::Interior(xi)
    }

    /// Gap and its first two ξ-derivatives at fixed dofs (cheap: one variable).
    pub fn gap_along(&self, p: &[f64; 6], xi: f64, body: &Body, pose: &Pose) -> D2<1> {
        let mut v = [D2::<1>::constant(0.0); 7];
        for i in 0..6 {
            v[i] = D2::constant(p[i]);
        }
        v[6] = D2::variable(xi, 0);
        compose(&self.point(&v), body, pose)
    }

    /// Position of the skin point (plain numbers).
    pub fn position(&self, p: &[f64; 6], xi: f64) -> [f64; 2] {
        let mut v = [D2::<1>::constant(0.0); 7];
        for i in 0..6 {
            v[i] = D2::constant(p[i]);
        }
        v[6] = D2::constant(xi);
        let x = self.point(&v);
        [x[0].v, x[1].v]
    }

    /// The interior local minimum of the gap along the element, if there is one: the ξ in
    /// (0, 1) where dg/dξ = 0 with d²g/dξ² > 0 and the smallest gap. Four subintervals are
    /// scanned for a sign change of dg/dξ, then refined by Newton safeguarded by bisection.
    pub fn interior_minimum(&self, p: &[f64; 6], body: &Body, pose: &Pose) -> Option<(f64, f64)> {
        self.local_minima(p, body, pose)
            .into_iter()
            .min_by(|a, b| a.1.total_cmp(&b.1))
    }

    /// Every interior local minimum (ξ, gap) of the gap along the element found by the scan
    /// of [`Self::interior_minimum`].
    pub fn local_minima(&self, p: &[f64; 6], body: &Body, pose: &Pose) -> Vec<(f64, f64)> {
        const SUB: usize = 4;
        let samples: Vec<D2<1>> = (0..=SUB)
            .map(|k| self.gap_along(p, k as f64 / SUB as f64, body, pose))
            .collect();
        let mut found = Vec::new();
        for k in 0..SUB {
            let (ga, gb) = (samples[k].g[0], samples[k + 1].g[0]);
            // a sign change of dg/dξ from − to + (a zero at a sample belongs to both sides)
            if !((ga < 0.0 && gb >= 0.0) || (ga <= 0.0 && gb > 0.0)) {
                continue;
            }
            let (mut lo, mut hi) = (k as f64 / SUB as f64, (k + 1) as f64 / SUB as f64);
            let mut xi = 0.5 * (lo + hi);
            for _ in 0..60 {
                let d = self.gap_along(p, xi, body, pose);
                let (d1, d2) = (d.g[0], d.h[0][0]);
                if d1 < 0.0 {
                    lo = xi;
                } else {
                    hi = xi;
                }
                let newton = xi - d1 / d2;
                let next = if d2 > 0.0 && newton > lo && newton < hi {
                    newton
                } else {
                    0.5 * (lo + hi)
                };
                if (next - xi).abs() <= 1e-15 || hi - lo <= 1e-15 {
                    xi = next;
                    break;
                }
                xi = next;
            }
            found.push((xi, self.gap_along(p, xi, body, pose).v));
        }
        found
    }
}

/// The local field of a co-rotational beam element at ξ ∈ [0, 1] from its local end
/// rotations θ₁, θ₂ (zero end deflections: the chord carries the rigid motion): the transverse
/// deflection v/L and the section rotation ψ, for shear parameter Φ = 12EI/(κGA L0²)
/// (0: Euler–Bernoulli). The interdependent interpolation of the Timoshenko element (the exact
/// solution of the unloaded element, constant shear force, linear moment):
///
/// ```text
///   v/L = ξ(1 − ξ) [θ₁ (1 − ξ + Φ/2) − θ₂ (ξ + Φ/2)] / (1 + Φ)
///   ψ   = θ₁ + [−(4 + Φ) θ₁ + (Φ − 2) θ₂] ξ/(1 + Φ) + 3 (θ₁ + θ₂) ξ²/(1 + Φ)
/// ```
///
/// Its end moments EI ψ′ are the element's local bending law
/// `EI/(L0(1+Φ)) [[4+Φ, 2−Φ], [2−Φ, 4+Φ]]` ([`crate::element`]); at Φ = 0 v is the Hermite
/// cubic L(θ₁ ξ(1 − ξ)² − θ₂ ξ²(1 − ξ)) and ψ its slope. Φ is a [`D2`] for the design
/// sensitivities (EI, κGA and L0 depend on the design).
pub(crate) fn local_field<const N: usize>(
    t1: D2<N>,
    t2: D2<N>,
    xi: D2<N>,
    phi: D2<N>,
) -> (D2<N>, D2<N>) {
    let one_m = xi.scale(-1.0).add_const(1.0);
    if phi.v == 0.0 {
        // Euler–Bernoulli (Φ ≡ 0: κGA = ∞): the Hermite shape functions N₁ = ξ(1 − ξ)²,
        // N₂ = −ξ²(1 − ξ) and their slopes, evaluated as they always were (the same bits: a
        // path through a neutral equilibrium, e.g. a free frictionless object between two
        // fingers, follows the last bit of the skin)
        let n1 = xi * one_m * one_m;
        let n2 = -(xi * xi * one_m);
        let dn1 = one_m * xi.scale(-3.0).add_const(1.0);
        let dn2 = xi * xi.scale(3.0).add_const(-2.0);
        return (t1 * n1 + t2 * n2, t1 * dn1 + t2 * dn2);
    }
    let r = phi.add_const(1.0).recip();
    let half_phi = phi.scale(0.5);
    let bubble = xi * one_m;
    let v_l = bubble * r * (t1 * (one_m + half_phi) - t2 * (xi + half_phi));
    let b = (phi.add_const(-2.0) * t2 - phi.add_const(4.0) * t1) * r;
    let c = (t1 + t2).scale(3.0) * r;
    let psi = t1 + xi * (b + c * xi);
    (v_l, psi)
}

/// g = φ(x(·)): chain rule through the body's signed distance (value, normal, Hessian).
fn compose<const N: usize>(x: &[D2<N>; 2], body: &Body, pose: &Pose) -> D2<N> {
    let d = body.distance_at(pose, [x[0].v, x[1].v]);
    let mut g = D2::<N>::constant(d.phi);
    for i in 0..N {
        g.g[i] = d.normal[0] * x[0].g[i] + d.normal[1] * x[1].g[i];
        for j in 0..N {
            let mut h = d.normal[0] * x[0].h[i][j] + d.normal[1] * x[1].h[i][j];
            for a in 0..2 {
                for b in 0..2 {
                    h += d.hessian[a][b] * x[a].g[i] * x[b].g[j];
                }
            }
            g.h[i][j] = h;
        }
    }
    g
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::shapes::Shape;
    use crate::element::{Releases, Section};

    fn kin() -> SkinKinematics {
        SkinKinematics {
            x1: [0.1, 0.2],
            geometry: Geometry::new([0.1, 0.2], [0.1, 0.29]),
            section: Section::euler_bernoulli(1e3, 1e-2),
            releases: [false, false],
            side: 1.0,
            offset: 0.0005,
        }
    }

    #[test]
    fn undeformed_skin_is_the_offset_chord() {
        let k = kin();
        let p = [0.0; 6];
        let x = k.position(&p, 0.5);
        // element along +y: the left normal is −x
        assert!((x[0] - (0.1 - 0.0005)).abs() < 1e-15 && (x[1] - 0.245).abs() < 1e-15);
    }

    /// A rigid rotation of the element turns the skin point with it; a pure end rotation bends
    /// the centerline by the Hermite cubic (v(1/2) = L θ₁/8 for θ₂ = 0).
    #[test]
    fn skin_follows_rigid_motion_and_hermite_bending() {
        let k = kin();
        let th = 2.5f64;
        let (s, c) = th.sin_cos();
        // rotate about node 1 by th: node 2 moves from (0, 0.09) relative to R(0, 0.09)
        let rel = [-s * 0.09, c * 0.09];
        let p = [0.0, 0.0, th, rel[0], rel[1] - 0.09, th];
        let x = k.position(&p, 0.3);
        let local = [-0.0005, 0.3 * 0.09];
        let want = [
            0.1 + c * local[0] - s * local[1],
            0.2 + s * local[0] + c * local[1],
        ];
        assert!((x[0] - want[0]).abs() < 1e-14 && (x[1] - want[1]).abs() < 1e-14);
        let mut k0 = kin();
        k0.offset = 0.0;
        let t1 = 1e-3;
        let x = k0.position(&[0.0, 0.0, t1, 0.0, 0.0, 0.0], 0.5);
        // deflection to the left (−x) of L θ₁/8
        assert!((x[0] - (0.1 - 0.09 * t1 / 8.0)).abs() < 1e-15);
    }

    #[test]
    fn gap_derivatives_match_finite_differences() {
        let k = kin();
        let body = Body::new(Shape::Circle { radius: 0.01 }, Pose::default(), 0.0).unwrap();
        let pose = Pose {
            x: 0.085,
            y: 0.24,
            angle: 0.0,
        };
        let p = [1e-3, -2e-3, 0.3, 2e-3, 1e-3, -0.2];
        let xi = 0.37;
        let d = k.gap(&p, xi, &body, &pose);
        let f = |q: &[f64; 7]| {
            let pp = [q[0], q[1], q[2], q[3], q[4], q[5]];
            k.gap(&pp, q[6], &body, &pose).v
        };
        let x0 = [p[0], p[1], p[2], p[3], p[4], p[5], xi];
        let e = 1e-6;
        for i in 0..7 {
            let mut a = x0;
            let mut b = x0;
            a[i] += e;
            b[i] -= e;
            let fd = (f(&a) - f(&b)) / (2.0 * e);
            assert!((d.g[i] - fd).abs() < 1e-8, "g[{i}] {} vs {fd}", d.g[i]);
            let ga = k.gap(&[a[0], a[1], a[2], a[3], a[4], a[5]], a[6], &body, &pose);
            let gb = k.gap(&[b[0], b[1], b[2], b[3], b[4], b[5]], b[6], &body, &pose);
            for j in 0..7 {
                let fd = (ga.g[j] - gb.g[j]) / (2.0 * e);
                assert!(
                    (d.h[i][j] - fd).abs() < 1e-6 * (1.0 + fd.abs()),
                    "h[{i}][{j}] {} vs {fd}",
                    d.h[i][j]
                );
            }
        }
    }

    /// A shear-flexible element (Φ ≈ 2.9, one end released or none).
    fn timoshenko_kin(releases: Releases) -> SkinKinematics {
        let mut k = kin();
        k.section = Section {
            ea: 1e3,
            ei: 1e-2,
            gas: 5.0,
        };
        k.releases = releases;
        k
    }

    /// The skin's local field of a Timoshenko element is the element's own: zero end
    /// deflections, section rotations θᵢ at the ends, end moments EI ψ′/L0 equal to the
    /// element's local bending law (`element::local_state`), and a constant shear force
    /// κGA (v′ − ψ) = −EI ψ″/L0² (dM/dx = −V, no load along the element).
    #[test]
    fn timoshenko_field_is_the_elements_own() {
        let sec = Section {
            ea: 1e3,
            ei: 1e-2,
            gas: 5.0,
        };
        let g = Geometry::new([0.0, 0.0], [0.09, 0.0]);
        let phi = sec.shear_parameter(g.l0);
        assert!(phi > 1.0, "Φ = {phi}");
        let (t1, t2) = (0.013, -0.021);
        let p = [0.0, 0.0, t1, 0.0, 0.0, t2];
        let ls = crate::element::local_state(&g, &sec, [false, false], &p);
        let field = |xi: f64| {
            local_field(
                D2::<1>::constant(t1),
                D2::<1>::constant(t2),
                D2::<1>::variable(xi, 0),
                D2::constant(phi),
            )
        };
        let (v0, p0) = field(0.0);
        let (v1, p1) = field(1.0);
        assert!(v0.v.abs() < 1e-18 && v1.v.abs() < 1e-18);
        assert!((p0.v - t1).abs() < 1e-15 && (p1.v - t2).abs() < 1e-15);
        // end moments on the element: M1 = −EI ψ′(0)/L0, M2 = EI ψ′(1)/L0
        let m1 = -sec.ei * p0.g[0] / g.l0;
        let m2 = sec.ei * p1.g[0] / g.l0;
        assert!(
            (m1 - ls.m[0]).abs() < 1e-12 * ls.m[0].abs(),
            "{m1} vs {}",
            ls.m[0]
        );
        assert!(
            (m2 - ls.m[1]).abs() < 1e-12 * ls.m[1].abs(),
            "{m2} vs {}",
            ls.m[1]
        );
        for xi in [0.0, 0.3, 0.71, 1.0] {
            let (v, ps) = field(xi);
            // v is v/L: dv/dx = dv_l/dξ; ψ″ over x is ψ_ξξ/L0²
            let shear = sec.gas * (v.g[0] - ps.v);
            let dm = -sec.ei * ps.h[0][0] / (g.l0 * g.l0);
            assert!(
                (shear - dm).abs() < 1e-12 * dm.abs(),
                "ξ={xi}: {shear} vs {dm}"
            );
        }
        // Φ = 0: the Hermite cubic and its slope
        let (v, ps) = local_field(
            D2::<1>::constant(t1),
            D2::<1>::constant(t2),
            D2::<1>::variable(0.3, 0),
            D2::constant(0.0),
        );
        let hermite = t1 * 0.3 * 0.7 * 0.7 - t2 * 0.09 * 0.7;
        assert!((v.v - hermite).abs() < 1e-17 && (v.g[0] - ps.v).abs() < 1e-16);
    }

    #[test]
    fn timoshenko_gap_derivatives_match_finite_differences() {
        let body = Body::new(Shape::Circle { radius: 0.01 }, Pose::default(), 0.0).unwrap();
        let pose = Pose {
            x: 0.085,
            y: 0.24,
            angle: 0.0,
        };
        let p = [1e-3, -2e-3, 0.3, 2e-3, 1e-3, -0.2];
        for rel in [[false, false], [true, false], [false, true]] {
            let k = timoshenko_kin(rel);
            // the shear-flexible skin differs from the cubic one
            let mut eb = k;
            eb.section.gas = f64::INFINITY;
            let (a, b) = (k.position(&p, 0.37), eb.position(&p, 0.37));
            assert!((a[0] - b[0]).hypot(a[1] - b[1]) > 1e-4, "{rel:?}");
            let xi = 0.37;
            let d = k.gap(&p, xi, &body, &pose);
            let x0 = [p[0], p[1], p[2], p[3], p[4], p[5], xi];
            let e = 1e-6;
            let at =
                |q: &[f64; 7]| k.gap(&[q[0], q[1], q[2], q[3], q[4], q[5]], q[6], &body, &pose);
            for i in 0..7 {
                let (mut a, mut b) = (x0, x0);
                a[i] += e;
                b[i] -= e;
                let (ga, gb) = (at(&a), at(&b));
                let fd = (ga.v - gb.v) / (2.0 * e);
                assert!(
                    (d.g[i] - fd).abs() < 1e-8,
                    "{rel:?} g[{i}] {} vs {fd}",
                    d.g[i]
                );
                for j in 0..7 {
                    let fd = (ga.g[j] - gb.g[j]) / (2.0 * e);
                    assert!(
                        (d.h[i][j] - fd).abs() < 1e-6 * (1.0 + fd.abs()),
                        "{rel:?} h[{i}][{j}] {} vs {fd}",
                        d.h[i][j]
                    );
                }
            }
        }
    }

    #[test]
    fn interior_minimum_of_a_cylinder_between_nodes() {
        let k = kin();
        let body = Body::new(Shape::Circle { radius: 0.005 }, Pose::default(), 0.0).unwrap();
        // cylinder left of the element, centred at its height 0.23 (ξ = 1/3)
        let pose = Pose {
            x: 0.1 - 0.0005 - 0.005 - 1e-4,
            y: 0.23,
            angle: 0.0,
        };
        let (xi, g) = k.interior_minimum(&[0.0; 6], &body, &pose).unwrap();
        assert!((xi - 1.0 / 3.0).abs() < 1e-12, "{xi}");
        assert!((g - 1e-4).abs() < 1e-12, "{g}");
        // a half-plane along a straight element has no interior minimum
        let plane = Body::new(Shape::HalfPlane, Pose::default(), 0.0).unwrap();
        let tilted = Pose {
            x: 0.0,
            y: 0.0,
            angle: -1.5,
        };
        assert!(k.interior_minimum(&[0.0; 6], &plane, &tilted).is_none());
    }
}
