//! Rigid bodies and their signed distance functions, in closed form.
//!
//! Every shape is described in its own body frame and placed by a [`Pose`]. For a world point
//! `x`, [`Body::distance`] gives the signed distance φ (negative inside), its gradient (the
//! unit outward normal at the closest boundary point) and its Hessian, all exact: for a smooth
//! convex boundary of curvature κ at the foot point, ∇²φ = κ/(1 + κφ) · t tᵀ (t the unit
//! tangent); at a corner foot (a polygon vertex) the distance is that to a point,
//! ∇²φ = (I − n nᵀ)/d. No shape is sampled.

use crate::error::{invalid, Result};

/// Position (x, y) [m] and rotation `angle` [rad, counter-clockwise] of a body frame.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Pose {
    pub x: f64,
    pub y: f64,
    pub angle: f64,
}

/// The geometry of a rigid body in its own frame (SI units).
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// a disc (a cylinder seen end-on) of radius `radius` centred at the origin
    Circle { radius: f64 },
    /// an ellipse with semi-axes `a` (along body x) and `b` (along body y)
    Ellipse { a: f64, b: f64 },
    /// the solid half-plane y ≤ 0 of the body frame (a palm, a table)
    HalfPlane,
    /// a convex polygon (vertices counter-clockwise) rounded by `radius` ≥ 0: the set of points
    /// within `radius` of the polygon. A box of width w, height h and fillet r is the rectangle
    /// of half-sides (w/2 − r, h/2 − r) rounded by r.
    RoundedConvex {
        vertices: Vec<[f64; 2]>,
        radius: f64,
    },
    /// any simple closed polyline (the last vertex joins the first), convex or not
    Polygon { vertices: Vec<[f64; 2]> },
}

/// Signed distance of a point to a body with its first and second derivatives (world frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Distance {
    /// signed distance [m], negative inside the body
    pub phi: f64,
    /// ∇φ: unit normal at the closest boundary point, pointing out of the body
    pub normal: [f64; 2],
    /// ∇²φ [1/m], symmetric
    pub hessian: [[f64; 2]; 2],
}

/// A rigid body: shape, pose and Coulomb friction coefficient.
#[derive(Clone, Debug, PartialEq)]
pub struct Body {
    pub shape: Shape,
    pub pose: Pose,
    pub friction: f64,
}

fn check_positive(name: &str, v: f64) -> Result<()> {
    if !(v.is_finite() && v > 0.0) {
        return Err(invalid(format!("{name} must be finite and > 0, got {v}")));
    }
    Ok(())
}

fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

/// Do the closed segments pq and rs intersect (proper or touching)?
fn segments_intersect(p: [f64; 2], q: [f64; 2], r: [f64; 2], s: [f64; 2]) -> bool {
    let d1 = cross(sub(q, p), sub(r, p));
    let d2 = cross(sub(q, p), sub(s, p));
    let d3 = cross(sub(s, r), sub(p, r));
    let d4 = cross(sub(s, r), sub(q, r));
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    let on = |a: [f64; 2], b: [f64; 2], c: [f64; 2], d: f64| {
        d == 0.0
            && c[0] >= a[0].min(b[0])
            && c[0] <= a[0].max(b[0])
            && c[1] >= a[1].min(b[1])
            && c[1] <= a[1].max(b[1])
    };
    on(p, q, r, d1) || on(p, q, s, d2) || on(r, s, p, d3) || on(r, s, q, d4)
}

fn check_vertices(vertices: &[[f64; 2]]) -> Result<()> {
    if vertices.len() < 3 {
        return Err(invalid(format!(
            "a polygon needs at least 3 vertices, got {}",
            vertices.len()
        )));
    }
    for (k, v) in vertices.iter().enumerate() {
        if !(v[0].is_finite() && v[1].is_finite()) {
            return Err(invalid(format!("polygon vertex {k} is not finite")));
        }
    }
    let n = vertices.len();
    for k in 0..n {
        let e = sub(vertices[(k + 1) % n], vertices[k]);
        if e[0] == 0.0 && e[1] == 0.0 {
            return Err(invalid(format!(
                "polygon vertices {k} and {} coincide",
                (k + 1) % n
            )));
        }
    }
    Ok(())
}

impl Shape {
    /// Check the parameters (positive sizes, a convex counter-clockwise polygon for
    /// `RoundedConvex`, a simple polygon for `Polygon`).
    pub fn validate(&self) -> Result<()> {
        match self {
            Shape::Circle { radius } => check_positive("circle radius", *radius),
            Shape::Ellipse { a, b } => {
                check_positive("ellipse semi-axis a", *a)?;
                check_positive("ellipse semi-axis b", *b)
            }
            Shape::HalfPlane => Ok(()),
            Shape::RoundedConvex { vertices, radius } => {
                if !(radius.is_finite() && *radius >= 0.0) {
                    return Err(invalid(format!(
                        "fillet radius must be finite and >= 0, got {radius}"
                    )));
                }
                check_vertices(vertices)?;
                let n = vertices.len();
                for k in 0..n {
                    let a = sub(vertices[(k + 1) % n], vertices[k]);
                    let b = sub(vertices[(k + 2) % n], vertices[(k + 1) % n]);
                    if cross(a, b) <= 0.0 {
                        return Err(invalid(format!(
                            "a rounded convex polygon needs convex, counter-clockwise vertices; \
                             the turn at vertex {} is not (use Polygon for other shapes)",
                            (k + 1) % n
                        )));
                    }
                }
                Ok(())
            }
            Shape::Polygon { vertices } => {
                check_vertices(vertices)?;
                let n = vertices.len();
                for i in 0..n {
                    for j in i + 1..n {
                        // neighbouring edges share a vertex; skip them
                        if j == i + 1 || (i == 0 && j == n - 1) {
                            continue;
                        }
                        if segments_intersect(
                            vertices[i],
                            vertices[(i + 1) % n],
                            vertices[j],
                            vertices[(j + 1) % n],
                        ) {
                            return Err(invalid(format!(
                                "the polygon intersects itself: edges {i} and {j} cross"
                            )));
                        }
                    }
                }
                Ok(())
            }
        }
    }

    /// A box of width `w` and height `h` (body x and y) with corner fillets of radius `r`.
    pub fn rounded_box(w: f64, h: f64, r: f64) -> Result<Self> {
        check_positive("box width", w)?;
        check_positive("box height", h)?;
        if !(r.is_finite() && r >= 0.0 && 2.0 * r < w.min(h)) {
            return Err(invalid(format!(
                "box fillet radius must be >= 0 and below half the smaller side ({}), got {r}",
                0.5 * w.min(h)
            )));
        }
        let (a, b) = (0.5 * w - r, 0.5 * h - r);
        Ok(Shape::RoundedConvex {
            vertices: vec![[-a, -b], [a, -b], [a, b], [-a, b]],
            radius: r,
        })
    }

    /// Radius of a body-frame disc that contains the shape (infinite for a half-plane).
    pub fn bounding_radius(&self) -> f64 {
        match self {
            Shape::Circle { radius } => *radius,
            Shape::Ellipse { a, b } => a.max(*b),
            Shape::HalfPlane => f64::INFINITY,
            Shape::RoundedConvex { vertices, radius } => {
                vertices
                    .iter()
                    .map(|v| v[0].hypot(v[1]))
                    .fold(0.0, f64::max)
                    + radius
            }
            Shape::Polygon { vertices } => vertices
                .iter()
                .map(|v| v[0].hypot(v[1]))
                .fold(0.0, f64::max),
        }
    }

    /// Signed distance in the body frame.
    pub fn distance_local(&self, q: [f64; 2]) -> Distance {
        match self {
            Shape::Circle { radius } => point_distance(q, [0.0, 0.0], 1.0, *radius),
            Shape::HalfPlane => Distance {
                phi: q[1],
                normal: [0.0, 1.0],
                hessian: [[0.0; 2]; 2],
            },
            Shape::Ellipse { a, b } => ellipse_distance(q, *a, *b),
            Shape::RoundedConvex { vertices, radius } => convex_distance(q, vertices, *radius),
            Shape::Polygon { vertices } => polygon_distance(q, vertices),
        }
    }
}

/// Distance `sign·(|q − c| − r)` to a disc of radius r about c (r = 0: a point).
fn point_distance(q: [f64; 2], c: [f64; 2], sign: f64, r: f64) -> Distance {
    let d = sub(q, c);
    let len = d[0].hypot(d[1]);
    if len == 0.0 {
        // the centre itself: any direction is a closest one
        return Distance {
            phi: sign * (-r),
            normal: [sign, 0.0],
            hessian: [[0.0; 2]; 2],
        };
    }
    let n = [d[0] / len, d[1] / len];
    let k = sign / len;
    Distance {
        phi: sign * (len - r),
        normal: [sign * n[0], sign * n[1]],
        hessian: [
            [k * (1.0 - n[0] * n[0]), -k * n[0] * n[1]],
            [-k * n[0] * n[1], k * (1.0 - n[1] * n[1])],
        ],
    }
}

/// Closest point of segment ab to q: (parameter in [0, 1], point).
fn segment_foot(q: [f64; 2], a: [f64; 2], b: [f64; 2]) -> (f64, [f64; 2]) {
    let e = sub(b, a);
    let t = ((q[0] - a[0]) * e[0] + (q[1] - a[1]) * e[1]) / (e[0] * e[0] + e[1] * e[1]);
    let t = t.clamp(0.0, 1.0);
    (t, [a[0] + t * e[0], a[1] + t * e[1]])
}

/// Unsigned distance to the boundary segment nearest to q, with the foot's derivatives
/// (`sign` = −1 inside, +1 outside).
fn boundary_distance(q: [f64; 2], vertices: &[[f64; 2]], sign: f64, r: f64) -> Distance {
    let n = vertices.len();
    let mut best = (f64::INFINITY, 0usize, 0.0);
    for k in 0..n {
        let (t, f) = segment_foot(q, vertices[k], vertices[(k + 1) % n]);
        let d = (q[0] - f[0]).hypot(q[1] - f[1]);
        if d < best.0 {
            best = (d, k, t);
        }
    }
    let (d, k, t) = best;
    let a = vertices[k];
    let b = vertices[(k + 1) % n];
    if t > 0.0 && t < 1.0 {
        // edge interior: a straight boundary, zero Hessian
        let e = sub(b, a);
        let len = e[0].hypot(e[1]);
        // outward normal of a counter-clockwise edge is (e_y, −e_x); orientation-free here:
        // the normal points from the foot toward q, times the sign.
        let mut nrm = [e[1] / len, -e[0] / len];
        if (q[0] - a[0]) * nrm[0] + (q[1] - a[1]) * nrm[1] < 0.0 {
            nrm = [-nrm[0], -nrm[1]];
        }
        Distance {
            phi: sign * d - r,
            normal: [sign * nrm[0], sign * nrm[1]],
            hessian: [[0.0; 2]; 2],
        }
    } else {
        let v = if t <= 0.0 { a } else { b };
        let mut out = point_distance(q, v, sign, 0.0);
        out.phi -= r;
        out
    }
}

/// Rounded convex polygon (vertices counter-clockwise): distance to the core polygon minus r.
fn convex_distance(q: [f64; 2], vertices: &[[f64; 2]], r: f64) -> Distance {
    let n = vertices.len();
    // Inside the core: the largest signed distance to the edge lines (all negative).
    let mut inside = true;
    let mut best = (f64::NEG_INFINITY, [0.0, 0.0]);
    for k in 0..n {
        let a = vertices[k];
        let e = sub(vertices[(k + 1) % n], a);
        let len = e[0].hypot(e[1]);
        let nrm = [e[1] / len, -e[0] / len];
        let s = (q[0] - a[0]) * nrm[0] + (q[1] - a[1]) * nrm[1];
        if s > 0.0 {
            inside = false;
        }
        if s > best.0 {
            best = (s, nrm);
        }
    }
    if inside {
        return Distance {
            phi: best.0 - r,
            normal: best.1,
            hessian: [[0.0; 2]; 2],
        };
    }
    boundary_distance(q, vertices, 1.0, r)
}

/// Is q inside the closed polyline (even–odd rule)?
fn polygon_contains(q: [f64; 2], vertices: &[[f64; 2]]) -> bool {
    let n = vertices.len();
    let mut inside = false;
    for k in 0..n {
        let a = vertices[k];
        let b = vertices[(k + 1) % n];
        if (a[1] > q[1]) != (b[1] > q[1]) {
            let x = a[0] + (q[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if q[0] < x {
                inside = !inside;
            }
        }
    }
    inside
}

fn polygon_distance(q: [f64; 2], vertices: &[[f64; 2]]) -> Distance {
    let sign = if polygon_contains(q, vertices) {
        -1.0
    } else {
        1.0
    };
    boundary_distance(q, vertices, sign, 0.0)
}

/// Signed distance to the ellipse x²/a² + y²/b² = 1. The foot point is the root of a
/// monotone scalar equation in the Lagrange parameter t (Eberly, "Distance from a point to an
/// ellipse"), bracketed and solved by bisection to machine precision.
fn ellipse_distance(q: [f64; 2], a: f64, b: f64) -> Distance {
    // Work in the first quadrant with the major axis along x, then map back.
    let swap = b > a;
    let (a, b, qx, qy) = if swap {
        (b, a, q[1], q[0])
    } else {
        (a, b, q[0], q[1])
    };
    // reflections back to the point's quadrant (a point on an axis takes +1)
    let sx = if qx < 0.0 { -1.0 } else { 1.0 };
    let sy = if qy < 0.0 { -1.0 } else { 1.0 };
    let (px, py) = (qx.abs(), qy.abs());
    let (fx, fy) = if py > 0.0 {
        if px > 0.0 {
            // F(t) = (a px/(t+a²))² + (b py/(t+b²))² − 1 decreases on t > −b².
            let f = |t: f64| {
                let u = a * px / (t + a * a);
                let v = b * py / (t + b * b);
                u * u + v * v - 1.0
            };
            let mut lo = -b * b + b * py;
            let mut hi = -b * b + (a * a * px * px + b * b * py * py).sqrt();
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if mid <= lo || mid >= hi {
                    break;
                }
                if f(mid) > 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let t = 0.5 * (lo + hi);
            (a * a * px / (t + a * a), b * b * py / (t + b * b))
        } else {
            (0.0, b)
        }
    } else if px < (a * a - b * b) / a {
        let x = a * a * px / (a * a - b * b);
        (x, b * (1.0 - (x / a) * (x / a)).max(0.0).sqrt())
    } else {
        (a, 0.0)
    };
    let inside = (px / a) * (px / a) + (py / b) * (py / b) < 1.0;
    let sign = if inside { -1.0 } else { 1.0 };
    let dist = (px - fx).hypot(py - fy);
    // outward normal at the foot: ∇(x²/a² + y²/b²) normalised
    let (gx, gy) = (fx / (a * a), fy / (b * b));
    let gl = gx.hypot(gy);
    let (nx, ny) = (gx / gl, gy / gl);
    // curvature at the foot: κ = 1 / (a² b² (x²/a⁴ + y²/b⁴)^{3/2})
    let kappa = 1.0 / (a * a * b * b * gl * gl * gl);
    let phi = sign * dist;
    let c = kappa / (1.0 + kappa * phi);
    let (tx, ty) = (-ny, nx);
    let (n0, n1) = (sx * nx, sy * ny);
    let h01 = sx * sy * c * tx * ty;
    let h = [[c * tx * tx, h01], [h01, c * ty * ty]];
    if swap {
        Distance {
            phi,
            normal: [n1, n0],
            hessian: [[h[1][1], h[0][1]], [h[0][1], h[0][0]]],
        }
    } else {
        Distance {
            phi,
            normal: [n0, n1],
            hessian: h,
        }
    }
}

impl Body {
    pub fn new(shape: Shape, pose: Pose, friction: f64) -> Result<Self> {
        shape.validate()?;
        if !(pose.x.is_finite() && pose.y.is_finite() && pose.angle.is_finite()) {
            return Err(invalid(format!(
                "body pose must be finite, got ({}, {}, {})",
                pose.x, pose.y, pose.angle
            )));
        }
        if !(friction.is_finite() && friction >= 0.0) {
            return Err(invalid(format!(
                "friction coefficient must be finite and >= 0, got {friction}"
            )));
        }
        Ok(Self {
            shape,
            pose,
            friction,
        })
    }

    /// Signed distance of the world point `x` to the body at pose `pose`.
    pub fn distance_at(&self, pose: &Pose, x: [f64; 2]) -> Distance {
        let (s, c) = pose.angle.sin_cos();
        let d = [x[0] - pose.x, x[1] - pose.y];
        // body-frame coordinates: Rᵀ d
        let q = [c * d[0] + s * d[1], -s * d[0] + c * d[1]];
        let loc = self.shape.distance_local(q);
        let n = loc.normal;
        let h = loc.hessian;
        // back to the world frame: n_w = R n, H_w = R H Rᵀ
        let rot = [[c, -s], [s, c]];
        let nw = [c * n[0] - s * n[1], s * n[0] + c * n[1]];
        let mut hw = [[0.0; 2]; 2];
        for i in 0..2 {
            for j in 0..2 {
                let mut v = 0.0;
                for k in 0..2 {
                    for l in 0..2 {
                        v += rot[i][k] * h[k][l] * rot[j][l];
                    }
                }
                hw[i][j] = v;
            }
        }
        Distance {
            phi: loc.phi,
            normal: nw,
            hessian: hw,
        }
    }

    /// Signed distance at the body's own pose.
    pub fn distance(&self, x: [f64; 2]) -> Distance {
        self.distance_at(&self.pose, x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shapes() -> Vec<Shape> {
        vec![
            Shape::Circle { radius: 0.3 },
            Shape::Ellipse { a: 0.5, b: 0.2 },
            Shape::Ellipse { a: 0.15, b: 0.4 },
            Shape::HalfPlane,
            Shape::rounded_box(0.6, 0.4, 0.05).unwrap(),
            Shape::rounded_box(0.6, 0.4, 0.0).unwrap(),
            Shape::Polygon {
                vertices: vec![[0.0, 0.0], [0.6, 0.0], [0.6, 0.5], [0.3, 0.2], [0.0, 0.5]],
            },
        ]
    }

    /// Gradient and Hessian of φ against central differences of φ, at points away from
    /// the medial axis; |∇φ| = 1.
    #[test]
    fn distance_derivatives_match_finite_differences() {
        let body_pose = Pose {
            x: 0.1,
            y: -0.2,
            angle: 0.7,
        };
        let points = [
            [0.9, 0.3],
            [-0.7, 0.5],
            [0.2, 1.1],
            [0.5, -0.9],
            [0.25, -0.1],
            [-0.3, -0.6],
        ];
        for shape in shapes() {
            let body = Body::new(shape.clone(), body_pose, 0.0).unwrap();
            for &x in &points {
                let d = body.distance(x);
                let e = 1e-6;
                let phi = |dx: f64, dy: f64| body.distance([x[0] + dx, x[1] + dy]).phi;
                let g = [
                    (phi(e, 0.0) - phi(-e, 0.0)) / (2.0 * e),
                    (phi(0.0, e) - phi(0.0, -e)) / (2.0 * e),
                ];
                let ng = d.normal[0].hypot(d.normal[1]);
                assert!((ng - 1.0).abs() < 1e-12, "{shape:?} at {x:?}: |n| = {ng}");
                for i in 0..2 {
                    assert!(
                        (d.normal[i] - g[i]).abs() < 1e-6,
                        "{shape:?} at {x:?}: n = {:?}, fd {g:?}",
                        d.normal
                    );
                }
                let e = 1e-4;
                let gi = |dx: f64, dy: f64| body.distance([x[0] + dx, x[1] + dy]).normal;
                for j in 0..2 {
                    let (dx, dy) = if j == 0 { (e, 0.0) } else { (0.0, e) };
                    let (p, m) = (gi(dx, dy), gi(-dx, -dy));
                    for i in 0..2 {
                        let fd = (p[i] - m[i]) / (2.0 * e);
                        assert!(
                            (d.hessian[i][j] - fd).abs() < 1e-5 * (1.0 + fd.abs()),
                            "{shape:?} at {x:?}: H[{i}][{j}] = {}, fd {fd}",
                            d.hessian[i][j]
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn distances_have_closed_form_values() {
        let c = Shape::Circle { radius: 1.0 };
        assert!((c.distance_local([3.0, 4.0]).phi - 4.0).abs() < 1e-15);
        let e = Shape::Ellipse { a: 2.0, b: 1.0 };
        assert!((e.distance_local([5.0, 0.0]).phi - 3.0).abs() < 1e-14);
        assert!((e.distance_local([0.0, -3.0]).phi - 2.0).abs() < 1e-14);
        assert!((e.distance_local([0.0, 0.0]).phi + 1.0).abs() < 1e-14);
        // foot of (2, 1) on the ellipse: check it against a brute-force parametric minimum
        let q = [2.0, 1.0];
        let brute = (0..200_000)
            .map(|k| {
                let t = k as f64 / 200_000.0 * std::f64::consts::TAU;
                (q[0] - 2.0 * t.cos()).hypot(q[1] - t.sin())
            })
            .fold(f64::INFINITY, f64::min);
        assert!((e.distance_local(q).phi - brute).abs() < 1e-9);
        let b = Shape::rounded_box(2.0, 2.0, 0.5).unwrap();
        // corner region: distance to the fillet centre (0.5, 0.5) minus 0.5
        let d = b.distance_local([2.0, 2.0]);
        assert!((d.phi - (1.5f64.hypot(1.5) - 0.5)).abs() < 1e-14);
        assert!((b.distance_local([0.0, 0.0]).phi + 1.0).abs() < 1e-14);
        assert!((b.distance_local([3.0, 0.2]).phi - 2.0).abs() < 1e-14);
        let p = Shape::Polygon {
            vertices: vec![[0.0, 0.0], [0.6, 0.0], [0.6, 0.5], [0.3, 0.2], [0.0, 0.5]],
        };
        assert!((p.distance_local([0.3, 0.1]).phi + 0.1).abs() < 1e-14);
        // in the notch (outside): distance to either notch edge, 0.2/√2
        assert!((p.distance_local([0.3, 0.4]).phi - 0.2 / 2f64.sqrt()).abs() < 1e-14);
    }

    #[test]
    fn bad_shapes_are_named_errors() {
        assert!(Shape::Circle { radius: 0.0 }.validate().is_err());
        assert!(Shape::Circle { radius: f64::NAN }.validate().is_err());
        assert!(Shape::rounded_box(1.0, 1.0, 0.6).is_err());
        let bowtie = Shape::Polygon {
            vertices: vec![[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]],
        };
        assert!(bowtie
            .validate()
            .unwrap_err()
            .to_string()
            .contains("intersects itself"));
        let cw = Shape::RoundedConvex {
            vertices: vec![[0.0, 0.0], [0.0, 1.0], [1.0, 0.0]],
            radius: 0.0,
        };
        assert!(cw.validate().is_err());
        let pose = Pose {
            x: f64::NAN,
            ..Pose::default()
        };
        assert!(Body::new(Shape::HalfPlane, pose, 0.0).is_err());
        assert!(Body::new(Shape::HalfPlane, Pose::default(), -0.1).is_err());
    }
}
