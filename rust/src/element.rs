//! The 2-D co-rotational Euler–Bernoulli beam element (paper eqs. 1–19).
//!
//! Pure functions of the element's initial geometry, its section, its end releases and its six
//! global dofs `p = [u1, w1, θ1, u2, w2, θ2]`. Nothing here allocates.
//!
//! Deviations from the paper, each for robustness:
//! - the local rotations of eq. (7) are computed as `atan2` of the sine/cosine of
//!   `θ_i − α` (α = rigid rotation of the chord), so the chord may turn through any angle,
//!   including several full turns; only the *local* rotations must stay within (−π, π);
//! - the axial stretch `L − L0` of eq. (5) is computed as `(L² − L0²)/(L + L0)` from the
//!   displacement differences, which does not cancel for stiff, slender members;
//! - eq. (18)'s geometric term is `N/L · z zᵀ` (the paper's "F_N/L / zzᵀ" is a typo);
//! - a moment release (hinge) at an end condenses that end out of the local bending law:
//!   the released moment is zero and the other end sees `3EI/L0` (both ends released: a bar).

use nalgebra::{SMatrix, SVector};

pub type Vec6 = SVector<f64, 6>;
pub type Mat6 = SMatrix<f64, 6, 6>;

/// Axial, bending and shear rigidity of a section: `ea = E·A` [N], `ei = E·I` [N·m²],
/// `gas = κ·G·A` [N]. `gas = f64::INFINITY` is the Euler–Bernoulli element (no shear
/// deformation, the default); a finite `gas` gives the Timoshenko local bending law
/// (shear parameter Φ = 12·EI/(κGA·L0²)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Section {
    pub ea: f64,
    pub ei: f64,
    pub gas: f64,
}

impl Section {
    /// An Euler–Bernoulli section (no shear deformation).
    pub fn euler_bernoulli(ea: f64, ei: f64) -> Self {
        Self {
            ea,
            ei,
            gas: f64::INFINITY,
        }
    }

    /// Timoshenko shear parameter Φ = 12·EI/(κGA·L0²) of an element of length `l0` (0 for
    /// Euler–Bernoulli).
    #[inline]
    pub fn shear_parameter(&self, l0: f64) -> f64 {
        12.0 * self.ei / (self.gas * l0 * l0)
    }
}

/// Undeformed geometry of one element: the chord vector from node 1 to node 2 [m], its
/// length `l0` [m] and direction cosines `(c0, s0)` (eq. 1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Geometry {
    pub dx0: f64,
    pub dy0: f64,
    pub l0: f64,
    pub c0: f64,
    pub s0: f64,
}

impl Geometry {
    /// Geometry of the element from node 1 at `a` to node 2 at `b` (coordinates in m).
    pub fn new(a: [f64; 2], b: [f64; 2]) -> Self {
        let dx0 = b[0] - a[0];
        let dy0 = b[1] - a[1];
        let l0 = dx0.hypot(dy0);
        Self {
            dx0,
            dy0,
            l0,
            c0: dx0 / l0,
            s0: dy0 / l0,
        }
    }
}

/// Moment releases at the element's first and second node.
pub type Releases = [bool; 2];

/// The local (deformational) quantities of an element in a given state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalState {
    /// current chord length L [m]
    pub l: f64,
    /// current chord direction cos β, sin β (eq. 2)
    pub c: f64,
    pub s: f64,
    /// rigid rotation of the chord α = β − β0 as (cos α, sin α)
    pub cos_alpha: f64,
    pub sin_alpha: f64,
    /// axial stretch u_l = L − L0 [m] (eq. 5)
    pub u_l: f64,
    /// local end rotations θ1l, θ2l [rad] (eq. 7, via atan2); for a released end the value
    /// that makes its moment vanish
    pub theta_l: [f64; 2],
    /// local forces q_l = (N [N], M1 [N·m], M2 [N·m]) (eqs. 5, 8)
    pub n: f64,
    pub m: [f64; 2],
}

/// Local bending stiffness of eq. (8), `[M1, M2] = C_b [θ1l, θ2l]`, with end releases condensed.
/// With shear parameter Φ (0 = Euler–Bernoulli) the Timoshenko law
/// `EI/(L0(1+Φ)) [[4+Φ, 2−Φ], [2−Φ, 4+Φ]]`; one end released: `12·EI/(L0(4+Φ))`.
#[inline]
pub(crate) fn bending_matrix(ei: f64, l0: f64, phi: f64, releases: Releases) -> [[f64; 2]; 2] {
    let k = ei / (l0 * (1.0 + phi));
    let kc = 12.0 * ei / (l0 * (4.0 + phi));
    match releases {
        [false, false] => [
            [(4.0 + phi) * k, (2.0 - phi) * k],
            [(2.0 - phi) * k, (4.0 + phi) * k],
        ],
        [true, false] => [[0.0, 0.0], [0.0, kc]],
        [false, true] => [[kc, 0.0], [0.0, 0.0]],
        [true, true] => [[0.0, 0.0], [0.0, 0.0]],
    }
}

/// `atan2`-based wrap of `θ − α` into (−π, π], from θ and (cos α, sin α).
#[inline]
fn local_rotation(theta: f64, cos_alpha: f64, sin_alpha: f64) -> f64 {
    let (st, ct) = theta.sin_cos();
    (st * cos_alpha - ct * sin_alpha).atan2(ct * cos_alpha + st * sin_alpha)
}

/// Local state of an element (eqs. 1–8) for global dofs `p`.
pub fn local_state(g: &Geometry, sec: &Section, releases: Releases, p: &[f64; 6]) -> LocalState {
    let du = p[3] - p[0];
    let dw = p[4] - p[1];
    let dx = g.dx0 + du;
    let dy = g.dy0 + dw;
    let l = dx.hypot(dy);
    let c = dx / l;
    let s = dy / l;
    // L² − L0² = (2·dx0 + du)·du + (2·dy0 + dw)·dw, free of cancellation.
    let u_l = ((2.0 * g.dx0 + du) * du + (2.0 * g.dy0 + dw) * dw) / (l + g.l0);
    // cos/sin of the chord rotation α = β − β0 from the displacement differences:
    // sin α = (dx0·dw − dy0·du)/(L0·L) does not cancel for small rotations of inclined
    // members (c0·s − s0·c would leave an absolute round-off of ε, i.e. a moment floor
    // ε·EI/L0 that swamps tiny loads).
    let inv = 1.0 / (g.l0 * l);
    let cos_alpha = (g.dx0 * dx + g.dy0 * dy) * inv;
    let sin_alpha = (g.dx0 * dw - g.dy0 * du) * inv;
    let mut theta_l = [
        local_rotation(p[2], cos_alpha, sin_alpha),
        local_rotation(p[5], cos_alpha, sin_alpha),
    ];
    // A released end takes the rotation at which its moment vanishes (M_i = 0):
    // θ_i = −(2 − Φ)/(4 + Φ) θ_j (−θ_j/2 for Euler–Bernoulli).
    let phi = sec.shear_parameter(g.l0);
    let ratio = (2.0 - phi) / (4.0 + phi);
    match releases {
        [true, false] => theta_l[0] = -ratio * theta_l[1],
        [false, true] => theta_l[1] = -ratio * theta_l[0],
        [true, true] => theta_l = [0.0, 0.0],
        [false, false] => {}
    }
    let cb = bending_matrix(sec.ei, g.l0, phi, releases);
    let m = [
        cb[0][0] * theta_l[0] + cb[0][1] * theta_l[1],
        cb[1][0] * theta_l[0] + cb[1][1] * theta_l[1],
    ];
    LocalState {
        l,
        c,
        s,
        cos_alpha,
        sin_alpha,
        u_l,
        theta_l,
        n: sec.ea * u_l / g.l0,
        m,
    }
}

/// Strain energy of the element [J] (per unit of the out-of-plane model, i.e. in N·m).
pub fn strain_energy(g: &Geometry, sec: &Section, releases: Releases, p: &[f64; 6]) -> f64 {
    let ls = local_state(g, sec, releases, p);
    0.5 * (ls.n * ls.u_l + ls.m[0] * ls.theta_l[0] + ls.m[1] * ls.theta_l[1])
}

/// The vectors r and z of eqs. (9)–(10) for a chord direction (c, s).
#[inline]
fn r_z(c: f64, s: f64) -> (Vec6, Vec6) {
    (
        Vec6::new(-c, -s, 0.0, c, s, 0.0),
        Vec6::new(s, -c, 0.0, -s, c, 0.0),
    )
}

/// Global internal force vector `q = Bᵀ q_l` of eq. (15).
pub fn internal_force(g: &Geometry, sec: &Section, releases: Releases, p: &[f64; 6]) -> Vec6 {
    let ls = local_state(g, sec, releases, p);
    internal_force_from_local(&ls)
}

#[inline]
pub(crate) fn internal_force_from_local(ls: &LocalState) -> Vec6 {
    let (r, z) = r_z(ls.c, ls.s);
    let msum = (ls.m[0] + ls.m[1]) / ls.l;
    // Bᵀ q_l with B of eq. (13): row 1 = rᵀ, rows 2–3 = e_{θi}ᵀ − zᵀ/L.
    let mut q = r * ls.n - z * msum;
    q[2] += ls.m[0];
    q[5] += ls.m[1];
    q
}

/// Internal force (eq. 15) and consistent tangent stiffness (eq. 18, corrected) at dofs `p`.
pub fn force_and_tangent(
    g: &Geometry,
    sec: &Section,
    releases: Releases,
    p: &[f64; 6],
) -> (Vec6, Mat6) {
    let (q, k, _) = force_tangent_floor(g, sec, releases, p);
    (q, k)
}

/// Round-off scale of the element's internal force [N, N·m mixed like the force vector]:
/// an upper estimate of `|δq|/ε` for a state `p` stored in float64 and the force evaluated
/// in float64. Terms: the summation in `Bᵀq` (‖q‖₁), the axial stretch from displacement
/// differences (`EA/L0 · max|p_u,w|`: `du = u2 − u1` carries `ε·max|u|`), and the local
/// rotations (`6EI/L0 · (max|θ| + max|p_u,w|/L0)`, sin/cos of θ and the chord rotation),
/// each moment also entering the end forces divided by `L`. Zero at the undeformed state and
/// proportional to the state for small states: tiny loads get a tiny floor.
pub fn roundoff_scale(g: &Geometry, sec: &Section, ls: &LocalState, p: &[f64; 6]) -> f64 {
    let t = p[0].abs().max(p[1].abs()).max(p[3].abs()).max(p[4].abs());
    let r = p[2].abs().max(p[5].abs());
    let q1 = 2.0 * ls.n.abs() + (ls.m[0].abs() + ls.m[1].abs()) * (1.0 + 2.0 / ls.l);
    let m_err = 6.0 * sec.ei / g.l0 * (r + t / g.l0);
    q1 + sec.ea / g.l0 * t + m_err * (1.0 + 2.0 / ls.l)
}

/// [`force_and_tangent`] and the element's [`roundoff_scale`].
pub fn force_tangent_floor(
    g: &Geometry,
    sec: &Section,
    releases: Releases,
    p: &[f64; 6],
) -> (Vec6, Mat6, f64) {
    let ls = local_state(g, sec, releases, p);
    let floor = roundoff_scale(g, sec, &ls, p);
    let q = internal_force_from_local(&ls);
    let (r, z) = r_z(ls.c, ls.s);
    let inv_l = 1.0 / ls.l;
    // Rows of B (eq. 13).
    let b1 = r;
    let mut b2 = -z * inv_l;
    b2[2] += 1.0;
    let mut b3 = -z * inv_l;
    b3[5] += 1.0;
    let ka = sec.ea / g.l0;
    let cb = bending_matrix(sec.ei, g.l0, sec.shear_parameter(g.l0), releases);
    // Bᵀ C_l B (eq. 19) with the condensed bending block.
    let t2 = b2 * cb[0][0] + b3 * cb[1][0];
    let t3 = b2 * cb[0][1] + b3 * cb[1][1];
    let mut k = b1 * b1.transpose() * ka + t2 * b2.transpose() + t3 * b3.transpose();
    // Geometric terms: N/L z zᵀ + (M1 + M2)/L² (r zᵀ + z rᵀ).
    k += z * z.transpose() * (ls.n * inv_l);
    let rz = r * z.transpose();
    k += (rz + rz.transpose()) * ((ls.m[0] + ls.m[1]) * inv_l * inv_l);
    (q, k, floor)
}

/// `φᵀ K_e φ` for the element's tangent at dofs `p` and a mode `φ` (6), in the factored form
/// `EA/L0 (b1·φ)² + [b2·φ, b3·φ] C_b [b2·φ, b3·φ]ᵀ + N/L (z·φ)² + 2(M1+M2)/L² (r·φ)(z·φ)`
/// with the dot products taken on end differences. Forming `K_e φ` first would leave a
/// round-off of `ε·EA/L0·|φ|` that swamps the bending part of a nearly inextensible mode
/// (EA L0²/EI ≫ 1); here the stiff term is the square of an accurately computed stretch.
pub fn mode_energy(
    g: &Geometry,
    sec: &Section,
    releases: Releases,
    p: &[f64; 6],
    phi: &[f64; 6],
) -> f64 {
    let ls = local_state(g, sec, releases, p);
    let (du, dw) = (phi[3] - phi[0], phi[4] - phi[1]);
    let r_phi = ls.c * du + ls.s * dw;
    let z_phi = ls.c * dw - ls.s * du;
    let inv_l = 1.0 / ls.l;
    let b2 = phi[2] - z_phi * inv_l;
    let b3 = phi[5] - z_phi * inv_l;
    let cb = bending_matrix(sec.ei, g.l0, sec.shear_parameter(g.l0), releases);
    sec.ea / g.l0 * r_phi * r_phi
        + cb[0][0] * b2 * b2
        + (cb[0][1] + cb[1][0]) * b2 * b3
        + cb[1][1] * b3 * b3
        + ls.n * inv_l * z_phi * z_phi
        + 2.0 * (ls.m[0] + ls.m[1]) * inv_l * inv_l * r_phi * z_phi
}

/// Total rotation [rad] of an element end given its node's rotation convention: for a rigid
/// end the node's θ; for a released end, the rotation at which its moment vanishes
/// (chord rotation α plus the condensed local rotation). Returned relative to the node's
/// own rotation branch (the multiple of 2π of `theta_ref`).
pub fn end_rotation(ls: &LocalState, end: usize, theta_ref: f64) -> f64 {
    let alpha = ls.sin_alpha.atan2(ls.cos_alpha);
    let raw = alpha + ls.theta_l[end];
    // Put it on the branch nearest to the reference rotation.
    let two_pi = std::f64::consts::TAU;
    raw + two_pi * ((theta_ref - raw) / two_pi).round()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn element() -> (Geometry, Section) {
        (
            Geometry::new([0.3, -0.2], [1.1, 0.4]),
            Section::euler_bernoulli(50.0, 2.0),
        )
    }

    fn rigid_motion(g: &Geometry, a: [f64; 2], t: [f64; 2], phi: f64) -> [f64; 6] {
        // Rotate both nodes by phi about the origin, then translate by t.
        let b = [a[0] + g.dx0, a[1] + g.dy0];
        let (s, c) = phi.sin_cos();
        let rot = |x: [f64; 2]| [c * x[0] - s * x[1], s * x[0] + c * x[1]];
        let (ra, rb) = (rot(a), rot(b));
        [
            ra[0] + t[0] - a[0],
            ra[1] + t[1] - a[1],
            phi,
            rb[0] + t[0] - b[0],
            rb[1] + t[1] - b[1],
            phi,
        ]
    }

    const ALL_RELEASES: [Releases; 4] =
        [[false, false], [true, false], [false, true], [true, true]];

    #[test]
    fn rigid_motion_gives_zero_internal_force_at_any_angle() {
        let (g, sec) = element();
        for &rel in &ALL_RELEASES {
            for &phi in &[0.0, 0.7, -2.5, PI, 3.5, -7.0, 4.0 * PI + 0.3, 13.0] {
                let p = rigid_motion(&g, [0.3, -0.2], [0.5, -1.7], phi);
                let q = internal_force(&g, &sec, rel, &p);
                assert!(q.norm() < 1e-12 * sec.ea, "phi={phi}: q={q:?}");
            }
        }
    }

    #[test]
    fn tangent_is_symmetric_and_equals_finite_difference() {
        let (g, sec) = element();
        let p = [0.05, -0.1, 0.4, -0.2, 0.15, 1.1];
        for &rel in &ALL_RELEASES {
            let (_, k) = force_and_tangent(&g, &sec, rel, &p);
            assert!((k - k.transpose()).norm() <= 1e-12 * k.norm());
            let h = 1e-6;
            for j in 0..6 {
                let (mut pp, mut pm) = (p, p);
                pp[j] += h;
                pm[j] -= h;
                let col = (internal_force(&g, &sec, rel, &pp) - internal_force(&g, &sec, rel, &pm))
                    / (2.0 * h);
                let err = (col - k.column(j)).norm();
                assert!(err <= 1e-6 * k.norm(), "rel={rel:?} col {j}: err {err}");
            }
        }
    }

    #[test]
    fn undeformed_tangent_is_the_linear_frame_stiffness() {
        let (g, sec) = element();
        let (q, k) = force_and_tangent(&g, &sec, [false, false], &[0.0; 6]);
        assert!(q.norm() == 0.0);
        // Textbook local stiffness, rotated by the element angle.
        let (l, c, s) = (g.l0, g.c0, g.s0);
        let (ea, ei) = (sec.ea, sec.ei);
        let mut kl = Mat6::zeros();
        let a = ea / l;
        let b = 12.0 * ei / l.powi(3);
        let cc = 6.0 * ei / l.powi(2);
        let d = 4.0 * ei / l;
        let e = 2.0 * ei / l;
        let entries = [
            (0, 0, a),
            (0, 3, -a),
            (3, 3, a),
            (1, 1, b),
            (1, 2, cc),
            (1, 4, -b),
            (1, 5, cc),
            (2, 2, d),
            (2, 4, -cc),
            (2, 5, e),
            (4, 4, b),
            (4, 5, -cc),
            (5, 5, d),
        ];
        for (i, j, v) in entries {
            kl[(i, j)] = v;
            kl[(j, i)] = v;
        }
        let mut t = Mat6::zeros();
        for n in 0..2 {
            let o = 3 * n;
            t[(o, o)] = c;
            t[(o, o + 1)] = s;
            t[(o + 1, o)] = -s;
            t[(o + 1, o + 1)] = c;
            t[(o + 2, o + 2)] = 1.0;
        }
        let k_lin = t.transpose() * kl * t;
        assert!((k - k_lin).norm() <= 1e-12 * k_lin.norm());
    }

    #[test]
    fn local_rotations_survive_multiple_turns() {
        // Chord turned by 4π + 0.2 with node rotations 4π + 0.25 and 4π + 0.15:
        // local rotations are +0.05 and −0.05, not off by multiples of 2π.
        let (g, sec) = element();
        let mut p = rigid_motion(&g, [0.3, -0.2], [0.0, 0.0], 4.0 * PI + 0.2);
        p[2] += 0.05;
        p[5] -= 0.05;
        let ls = local_state(&g, &sec, [false, false], &p);
        assert!((ls.theta_l[0] - 0.05).abs() < 1e-12);
        assert!((ls.theta_l[1] + 0.05).abs() < 1e-12);
    }

    #[test]
    fn mode_energy_is_the_quadratic_form_of_the_tangent() {
        let (g, sec) = element();
        let p = [0.01, -0.02, 0.3, 0.05, 0.1, -0.2];
        let phi = [0.3, -0.7, 0.2, -0.4, 0.9, 0.5];
        for rel in [[false, false], [true, false], [false, true], [true, true]] {
            let (_, k) = force_and_tangent(&g, &sec, rel, &p);
            let v = Vec6::from_row_slice(&phi);
            let dense = (v.transpose() * k * v)[(0, 0)];
            let e = mode_energy(&g, &sec, rel, &p, &phi);
            assert!(
                (e - dense).abs() <= 1e-12 * dense.abs().max(1.0),
                "{rel:?}: {e} vs {dense}"
            );
        }
    }

    #[test]
    fn released_end_carries_no_moment() {
        let (g, sec) = element();
        let p = [0.01, 0.02, 0.3, -0.01, 0.05, -0.2];
        let q = internal_force(&g, &sec, [true, false], &p);
        assert_eq!(q[2], 0.0);
        let q = internal_force(&g, &sec, [false, true], &p);
        assert_eq!(q[5], 0.0);
        let ls = local_state(&g, &sec, [true, true], &p);
        assert_eq!(ls.m, [0.0, 0.0]);
    }

    #[test]
    fn axial_stretch_is_free_of_cancellation() {
        // A tiny axial stretch on a long member: (L² − L0²)/(L + L0) keeps full precision.
        let g = Geometry::new([0.0, 0.0], [3.0, 4.0]);
        let sec = Section::euler_bernoulli(1.0, 1.0);
        let eps = 1e-13;
        let p = [0.0, 0.0, 0.0, 3.0 * eps, 4.0 * eps, 0.0];
        let ls = local_state(&g, &sec, [false, false], &p);
        assert!((ls.u_l - 5.0 * eps).abs() < 1e-26, "u_l = {}", ls.u_l);
    }

    #[test]
    fn timoshenko_tangent_is_symmetric_and_equals_finite_difference() {
        let g = Geometry::new([0.3, -0.2], [1.1, 0.4]);
        let sec = Section {
            ea: 50.0,
            ei: 2.0,
            gas: 30.0,
        };
        let p = [0.01, -0.02, 0.3, 0.05, 0.1, -0.4];
        for rel in [[false, false], [true, false], [false, true]] {
            let (_, k) = force_and_tangent(&g, &sec, rel, &p);
            let h = 1e-7;
            for j in 0..6 {
                let (mut pp, mut pm) = (p, p);
                pp[j] += h;
                pm[j] -= h;
                let d = (internal_force(&g, &sec, rel, &pp) - internal_force(&g, &sec, rel, &pm))
                    / (2.0 * h);
                for i in 0..6 {
                    assert!((k[(i, j)] - d[i]).abs() < 1e-6 * (1.0 + k.abs().max()));
                    assert!((k[(i, j)] - k[(j, i)]).abs() < 1e-10 * k.abs().max());
                }
            }
        }
    }

    #[test]
    fn timoshenko_cantilever_element_gives_bending_plus_shear_deflection() {
        // One element, clamped at node 1, unit transverse tip force: the undeformed tangent's
        // free 2x2 block inverts to w = L³/(3EI) + L/(κGA), θ = L²/(2EI) (exact Timoshenko).
        let g = Geometry::new([0.0, 0.0], [1.0, 0.0]);
        let (ei, gas) = (2.0, 7.0);
        let sec = Section { ea: 1e3, ei, gas };
        let (_, k) = force_and_tangent(&g, &sec, [false, false], &[0.0; 6]);
        let (a, b, c) = (k[(4, 4)], k[(4, 5)], k[(5, 5)]);
        let det = a * c - b * b;
        let w = c / det;
        let th = -b / det;
        assert!(
            (w - (1.0 / (3.0 * ei) + 1.0 / gas)).abs() < 1e-12,
            "w = {w}"
        );
        assert!((th - 1.0 / (2.0 * ei)).abs() < 1e-12, "theta = {th}");
        // released end: a propped bar condensed, moment-free at the hinge
        let q = internal_force(&g, &sec, [false, true], &[0.0, 0.0, 0.0, 0.0, 0.1, 0.2]);
        assert!(q[5].abs() < 1e-14);
    }
}
