//! The co-rotational element's internal force (paper eqs. 1–15, as in [`crate::element`])
//! over hyper-dual numbers: undeformed end coordinates, rigidities and dofs may all carry
//! derivative parts. Line for line the f64 formulas of `element::local_state` and
//! `element::internal_force` (atan2 local rotations, the cancellation-free stretch, condensed
//! releases, the Timoshenko bending law with a constant κGA), so the value part equals
//! `element::internal_force` to round-off (tested) and the derivative parts are exact.

use super::dual::Scalar;
#[cfg(test)]
use super::dual::HD;
use crate::element::Releases;

/// Local bending matrix `C_b` (eq. 8, releases condensed) with shear parameter `phi`.
#[inline]
fn bending_matrix<T: Scalar>(ei: T, l0: T, phi: T, releases: Releases) -> [[T; 2]; 2] {
    let z = T::c(0.0);
    let one = T::c(1.0);
    let k = ei / (l0 * (one + phi));
    let kc = ei * 12.0 / (l0 * (phi + 4.0));
    match releases {
        [false, false] => [
            [(phi + 4.0) * k, (T::c(2.0) - phi) * k],
            [(T::c(2.0) - phi) * k, (phi + 4.0) * k],
        ],
        [true, false] => [[z, z], [z, kc]],
        [false, true] => [[kc, z], [z, z]],
        [true, true] => [[z, z], [z, z]],
    }
}

#[inline]
fn local_rotation<T: Scalar>(theta: T, cos_alpha: T, sin_alpha: T) -> T {
    let (st, ct) = (theta.sin(), theta.cos());
    (st * cos_alpha - ct * sin_alpha).atan2(ct * cos_alpha + st * sin_alpha)
}

/// Global internal force `q = Bᵀ q_l` (eq. 15) of an element from node 1 at `x1` to node 2 at
/// `x2` (undeformed, m), axial and bending rigidity `ea` [N], `ei` [N·m²], shear rigidity
/// `gas` [N] (value ∞: Euler–Bernoulli, whose derivative parts are ignored), releases, and dofs `p = [u1, w1, θ1, u2, w2, θ2]`.
pub fn internal_force<T: Scalar>(
    x1: [T; 2],
    x2: [T; 2],
    ea: T,
    ei: T,
    gas: T,
    releases: Releases,
    p: &[T; 6],
) -> [T; 6] {
    let dx0 = x2[0] - x1[0];
    let dy0 = x2[1] - x1[1];
    let l0 = dx0.hypot(dy0);
    let du = p[3] - p[0];
    let dw = p[4] - p[1];
    let dx = dx0 + du;
    let dy = dy0 + dw;
    let l = dx.hypot(dy);
    let c = dx / l;
    let s = dy / l;
    let u_l = ((dx0 * 2.0 + du) * du + (dy0 * 2.0 + dw) * dw) / (l + l0);
    let inv = (l0 * l).recip();
    let cos_alpha = (dx0 * dx + dy0 * dy) * inv;
    let sin_alpha = (dx0 * dw - dy0 * du) * inv;
    let mut theta_l = [
        local_rotation(p[2], cos_alpha, sin_alpha),
        local_rotation(p[5], cos_alpha, sin_alpha),
    ];
    let phi = if gas.re().is_finite() {
        ei * 12.0 / (l0 * l0 * gas)
    } else {
        T::c(0.0)
    };
    let ratio = (T::c(2.0) - phi) / (phi + 4.0);
    match releases {
        [true, false] => theta_l[0] = -(ratio * theta_l[1]),
        [false, true] => theta_l[1] = -(ratio * theta_l[0]),
        [true, true] => theta_l = [T::c(0.0), T::c(0.0)],
        [false, false] => {}
    }
    let cb = bending_matrix(ei, l0, phi, releases);
    let m1 = cb[0][0] * theta_l[0] + cb[0][1] * theta_l[1];
    let m2 = cb[1][0] * theta_l[0] + cb[1][1] * theta_l[1];
    let n = ea * u_l / l0;
    let msum = (m1 + m2) / l;
    // r = (−c, −s, 0, c, s, 0), z = (s, −c, 0, −s, c, 0); q = r N − z (M1 + M2)/L + (0,0,M1,0,0,M2)
    [
        -(c * n) - s * msum,
        -(s * n) + c * msum,
        m1,
        c * n + s * msum,
        s * n - c * msum,
        m2,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::element::{self, Geometry, Section};

    #[test]
    fn value_part_is_the_f64_element_and_e1_part_its_tangent() {
        let (a, b) = ([0.3, -0.2], [1.1, 0.4]);
        let g = Geometry::new(a, b);
        let p = [0.05, -0.1, 0.4, -0.2, 0.15, 1.1];
        for gas in [f64::INFINITY, 30.0] {
            let sec = Section {
                ea: 50.0,
                ei: 2.0,
                gas,
            };
            for rel in [[false, false], [true, false], [false, true], [true, true]] {
                if gas.is_finite() && rel == [true, true] {
                    continue;
                }
                let (q, k) = element::force_and_tangent(&g, &sec, rel, &p);
                for j in 0..6 {
                    let pd: [HD; 6] =
                        std::array::from_fn(|i| HD::new(p[i], if i == j { 1.0 } else { 0.0 }, 0.0));
                    let qd = internal_force(
                        [HD::c(a[0]), HD::c(a[1])],
                        [HD::c(b[0]), HD::c(b[1])],
                        HD::c(sec.ea),
                        HD::c(sec.ei),
                        HD::c(gas),
                        rel,
                        &pd,
                    );
                    for i in 0..6 {
                        assert!((qd[i].re - q[i]).abs() <= 1e-12 * q.abs().max());
                        assert!(
                            (qd[i].e1 - k[(i, j)]).abs() <= 1e-12 * k.abs().max(),
                            "rel {rel:?} gas {gas}: K[{i},{j}] {} vs {}",
                            qd[i].e1,
                            k[(i, j)]
                        );
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod second_order_tests {
    use super::*;
    use crate::element::{self, Geometry, Section};

    /// The ε₁ε₂ part along dof directions v and φ is (∂K/∂u[v])·φ: central differences of
    /// the f64 tangent along v, times φ; every release pattern.
    #[test]
    fn mixed_part_is_the_derivative_of_the_tangent() {
        let (a, b) = ([0.3, -0.2], [1.1, 0.4]);
        let g = Geometry::new(a, b);
        let sec = Section::euler_bernoulli(50.0, 2.0);
        let p = [0.05, -0.1, 0.4, -0.2, 0.15, 1.1];
        let v = [0.3, -0.7, 0.2, 0.5, 0.1, -0.4];
        let phi = [-0.2, 0.4, 0.9, 0.1, -0.3, 0.6];
        for rel in [[false, false], [true, false], [false, true], [true, true]] {
            let pd: [HD; 6] = std::array::from_fn(|i| HD::new(p[i], v[i], phi[i]));
            let q = internal_force(
                [HD::c(a[0]), HD::c(a[1])],
                [HD::c(b[0]), HD::c(b[1])],
                HD::c(sec.ea),
                HD::c(sec.ei),
                HD::c(f64::INFINITY),
                rel,
                &pd,
            );
            let h = 1e-5;
            let kat = |s: f64| {
                let pp: [f64; 6] = std::array::from_fn(|i| p[i] + s * v[i]);
                element::force_and_tangent(&g, &sec, rel, &pp).1
            };
            let dk = (kat(h) - kat(-h)) / (2.0 * h);
            let phiv = nalgebra::SVector::<f64, 6>::from_row_slice(&phi);
            let want = dk * phiv;
            for i in 0..6 {
                assert!(
                    (q[i].e12 - want[i]).abs() <= 1e-7 * want.abs().max().max(1.0),
                    "rel {rel:?} [{i}]: {} vs {}",
                    q[i].e12,
                    want[i]
                );
            }
        }
    }

    /// The ε₁ part along a change of the shear rigidity κGA is ∂q/∂(κGA): central
    /// differences of the f64 Timoshenko element, every release pattern with a bending law.
    #[test]
    fn shear_rigidity_part_is_the_derivative_of_the_force() {
        let (a, b) = ([0.3, -0.2], [1.1, 0.4]);
        let g = Geometry::new(a, b);
        let p = [0.05, -0.1, 0.4, -0.2, 0.15, 1.1];
        let (ea, ei, gas) = (50.0, 2.0, 30.0);
        for rel in [[false, false], [true, false], [false, true]] {
            let pd: [HD; 6] = std::array::from_fn(|i| HD::c(p[i]));
            let q = internal_force(
                [HD::c(a[0]), HD::c(a[1])],
                [HD::c(b[0]), HD::c(b[1])],
                HD::c(ea),
                HD::c(ei),
                HD::new(gas, 1.0, 0.0),
                rel,
                &pd,
            );
            let h = 1e-4;
            let at =
                |s: f64| element::force_and_tangent(&g, &Section { ea, ei, gas: s }, rel, &p).0;
            let (qp, qm) = (at(gas + h), at(gas - h));
            for i in 0..6 {
                let want = (qp[i] - qm[i]) / (2.0 * h);
                assert!(
                    (q[i].e1 - want).abs() <= 1e-8 * want.abs().max(1e-3),
                    "rel {rel:?} [{i}]: {} vs {want}",
                    q[i].e1
                );
            }
        }
    }
}
