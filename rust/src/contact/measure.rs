//! The gap and the tangential slip of a skin point against a body, in the body's frame.
//!
//! A skin point x (world, an AD number over the element's dofs) and a body at pose
//! (c, θ) (constants for a body moved along a prescribed path, AD variables for a free body)
//! give the body-frame point y = Rᵀ(θ)(x − c). With the body's closed-form signed distance
//! φ(y), unit normal n(y) = ∇φ and Hessian H = ∇²φ (all in the body frame):
//!
//! - gap g = φ(y): ∇g = nᵀ ∇y, ∇²g = nᵀ ∇²y + ∇yᵀ H ∇y (exact);
//! - slip s = τ(y) · (y − ȳ), τ = (−n_y, n_x) the unit tangent and ȳ the body-frame position
//!   of the same material skin point at the last converged state: the distance the point
//!   slid along the body during the step (exact for flat faces; the chord of the arc on a
//!   curved one). ∇τ = J H ∇y (J the quarter turn), so ∇s = τᵀ∇y + (y − ȳ)ᵀ J H ∇y; the
//!   Hessian keeps every term but (y − ȳ)ᵀ ∇²τ (third derivatives of φ), which vanishes on a
//!   sticking point and is of the order of the slip × curvature² on a sliding one.

use super::dual::D2;
use super::shapes::{Body, Pose};

/// A pose as AD numbers (x, y, angle).
pub type PoseD<const N: usize> = [D2<N>; 3];

/// The pose as constants.
pub fn pose_constant<const N: usize>(p: &Pose) -> PoseD<N> {
    [D2::constant(p.x), D2::constant(p.y), D2::constant(p.angle)]
}

/// The pose as the variables `first`, `first + 1`, `first + 2`.
pub fn pose_variable<const N: usize>(p: &Pose, first: usize) -> PoseD<N> {
    [
        D2::variable(p.x, first),
        D2::variable(p.y, first + 1),
        D2::variable(p.angle, first + 2),
    ]
}

/// Body-frame coordinates y = Rᵀ(θ)(x − c) of the world point x.
pub fn to_body<const N: usize>(x: &[D2<N>; 2], pose: &PoseD<N>) -> [D2<N>; 2] {
    let (s, c) = (pose[2].sin(), pose[2].cos());
    let d0 = x[0] - pose[0];
    let d1 = x[1] - pose[1];
    [c * d0 + s * d1, c * d1 - s * d0]
}

/// Plain body-frame coordinates of a world point.
pub fn to_body_plain(x: [f64; 2], pose: &Pose) -> [f64; 2] {
    let (s, c) = pose.angle.sin_cos();
    let d = [x[0] - pose.x, x[1] - pose.y];
    [c * d[0] + s * d[1], -s * d[0] + c * d[1]]
}

/// Gap and (with a reference point ȳ) slip of the body-frame point `y`, and the body-frame
/// unit normal and tangent at its foot point.
pub struct Measure<const N: usize> {
    pub gap: D2<N>,
    pub slip: Option<D2<N>>,
    pub normal: [f64; 2],
    pub tangent: [f64; 2],
}

pub fn measure<const N: usize>(y: &[D2<N>; 2], body: &Body, y_ref: Option<[f64; 2]>) -> Measure<N> {
    let loc = body.shape.distance_local([y[0].v, y[1].v]);
    let n = loc.normal;
    let h = loc.hessian;
    let mut g = D2::<N>::constant(loc.phi);
    for i in 0..N {
        g.g[i] = n[0] * y[0].g[i] + n[1] * y[1].g[i];
        for j in 0..N {
            let mut v = n[0] * y[0].h[i][j] + n[1] * y[1].h[i][j];
            for a in 0..2 {
                for b in 0..2 {
                    v += h[a][b] * y[a].g[i] * y[b].g[j];
                }
            }
            g.h[i][j] = v;
        }
    }
    let tau = [-n[1], n[0]];
    let slip = y_ref.map(|yr| {
        let dy = [y[0].v - yr[0], y[1].v - yr[1]];
        // ∇τ = J H ∇y with J(a, b) = (−b, a)
        let mut dtau = [[0.0; N]; 2];
        for i in 0..N {
            let hy0 = h[0][0] * y[0].g[i] + h[0][1] * y[1].g[i];
            let hy1 = h[1][0] * y[0].g[i] + h[1][1] * y[1].g[i];
            dtau[0][i] = -hy1;
            dtau[1][i] = hy0;
        }
        let mut s = D2::<N>::constant(tau[0] * dy[0] + tau[1] * dy[1]);
        for i in 0..N {
            s.g[i] = (0..2)
                .map(|a| tau[a] * y[a].g[i] + dy[a] * dtau[a][i])
                .sum();
            for j in 0..N {
                s.h[i][j] = (0..2)
                    .map(|a| {
                        tau[a] * y[a].h[i][j] + dtau[a][i] * y[a].g[j] + y[a].g[i] * dtau[a][j]
                    })
                    .sum();
            }
        }
        s
    });
    Measure {
        gap: g,
        slip,
        normal: n,
        tangent: tau,
    }
}

/// A body-frame vector turned into the world frame.
pub fn to_world_vector(v: [f64; 2], pose: &Pose) -> [f64; 2] {
    let (s, c) = pose.angle.sin_cos();
    [c * v[0] - s * v[1], s * v[0] + c * v[1]]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::shapes::Shape;

    /// gap and slip of a free point (x₀, x₁) against a body at a free pose: five variables,
    /// checked against central differences of the plain formulas.
    fn eval(v: [f64; 5], body: &Body, yr: [f64; 2]) -> (D2<5>, D2<5>) {
        let x = [D2::variable(v[0], 0), D2::variable(v[1], 1)];
        let pose = pose_variable::<5>(
            &Pose {
                x: v[2],
                y: v[3],
                angle: v[4],
            },
            2,
        );
        let m = measure(&to_body(&x, &pose), body, Some(yr));
        (m.gap, m.slip.unwrap())
    }

    fn plain(v: [f64; 5], body: &Body, yr: [f64; 2]) -> (f64, f64) {
        let y = to_body_plain(
            [v[0], v[1]],
            &Pose {
                x: v[2],
                y: v[3],
                angle: v[4],
            },
        );
        let d = body.shape.distance_local(y);
        let tau = [-d.normal[1], d.normal[0]];
        (d.phi, tau[0] * (y[0] - yr[0]) + tau[1] * (y[1] - yr[1]))
    }

    #[test]
    fn gap_and_slip_derivatives_match_central_differences() {
        let body = Body::new(Shape::Ellipse { a: 0.3, b: 0.2 }, Pose::default(), 0.4).unwrap();
        let v = [0.41, 0.17, 0.02, -0.03, 0.3];
        let yr = [0.33, 0.05];
        let (g, s) = eval(v, &body, yr);
        let e = 1e-6;
        for i in 0..5 {
            let mut p = v;
            let mut m = v;
            p[i] += e;
            m[i] -= e;
            let (gp, sp) = plain(p, &body, yr);
            let (gm, sm) = plain(m, &body, yr);
            assert!((g.g[i] - (gp - gm) / (2.0 * e)).abs() < 1e-8, "dg/dv{i}");
            assert!((s.g[i] - (sp - sm) / (2.0 * e)).abs() < 1e-7, "ds/dv{i}");
            // the gap's Hessian is exact: compare its rows with differences of the gradient
            let (gp2, _) = eval(p, &body, yr);
            let (gm2, _) = eval(m, &body, yr);
            for j in 0..5 {
                let fd = (gp2.g[j] - gm2.g[j]) / (2.0 * e);
                assert!(
                    (g.h[i][j] - fd).abs() < 1e-5,
                    "d2g/dv{i}dv{j}: {} {fd}",
                    g.h[i][j]
                );
            }
        }
    }

    #[test]
    fn slip_on_a_flat_face_is_the_tangential_travel() {
        let body = Body::new(Shape::HalfPlane, Pose::default(), 0.5).unwrap();
        let (_, s) = eval([0.25, 0.0, 0.0, 0.0, 0.0], &body, [0.1, 0.0]);
        // τ = (−n_y, n_x) = (−1, 0) on the face y = 0
        assert!((s.v + 0.15).abs() < 1e-15);
        // moving the body along +x by d is the point sliding by −d in the body frame
        assert!((s.g[2] - 1.0).abs() < 1e-15 && (s.g[0] + 1.0).abs() < 1e-15);
    }
}
