//! Second-order forward-mode automatic differentiation over `N` variables.
//!
//! A [`D2`] carries a value, its gradient and its (symmetric) Hessian with respect to `N`
//! independent variables; arithmetic propagates all three by the chain rule. The contact
//! kinematics (a skin point of a co-rotational element as a function of the element's six dofs
//! and the position ξ along it) are written once in terms of `D2` and give exact first and
//! second derivatives for the Newton tangent, with no hand-derived Hessians to get wrong.

use std::ops::{Add, Mul, Neg, Sub};

/// Value, gradient and Hessian of a scalar function of `N` variables.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct D2<const N: usize> {
    pub v: f64,
    pub g: [f64; N],
    pub h: [[f64; N]; N],
}

impl<const N: usize> D2<N> {
    /// A constant.
    pub fn constant(v: f64) -> Self {
        Self {
            v,
            g: [0.0; N],
            h: [[0.0; N]; N],
        }
    }

    /// The independent variable number `i` at value `v`.
    pub fn variable(v: f64, i: usize) -> Self {
        let mut d = Self::constant(v);
        d.g[i] = 1.0;
        d
    }

    /// `f(self)` given `f`, `f'` and `f''` at `self.v`.
    #[inline]
    pub fn chain(&self, f: f64, df: f64, d2f: f64) -> Self {
        let mut out = Self::constant(f);
        for i in 0..N {
            out.g[i] = df * self.g[i];
            for j in 0..N {
                out.h[i][j] = df * self.h[i][j] + d2f * self.g[i] * self.g[j];
            }
        }
        out
    }

    /// `f(a, b)` given f and its first and second partial derivatives at (a.v, b.v).
    #[inline]
    #[allow(clippy::too_many_arguments)]
    fn chain2(a: &Self, b: &Self, f: f64, fa: f64, fb: f64, faa: f64, fab: f64, fbb: f64) -> Self {
        let mut out = Self::constant(f);
        for i in 0..N {
            out.g[i] = fa * a.g[i] + fb * b.g[i];
            for j in 0..N {
                out.h[i][j] = fa * a.h[i][j]
                    + fb * b.h[i][j]
                    + faa * a.g[i] * a.g[j]
                    + fbb * b.g[i] * b.g[j]
                    + fab * (a.g[i] * b.g[j] + b.g[i] * a.g[j]);
            }
        }
        out
    }

    pub fn scale(&self, k: f64) -> Self {
        self.chain(k * self.v, k, 0.0)
    }

    pub fn add_const(&self, k: f64) -> Self {
        let mut out = *self;
        out.v += k;
        out
    }

    pub fn sin(&self) -> Self {
        let (s, c) = self.v.sin_cos();
        self.chain(s, c, -s)
    }

    pub fn cos(&self) -> Self {
        let (s, c) = self.v.sin_cos();
        self.chain(c, -s, -c)
    }

    pub fn sqrt(&self) -> Self {
        let r = self.v.sqrt();
        self.chain(r, 0.5 / r, -0.25 / (r * self.v))
    }

    pub fn recip(&self) -> Self {
        let r = 1.0 / self.v;
        self.chain(r, -r * r, 2.0 * r * r * r)
    }

    /// `atan2(self, x)`: the angle of the vector (x, self).
    pub fn atan2(&self, x: &Self) -> Self {
        let (y, xv) = (self.v, x.v);
        let r2 = xv * xv + y * y;
        let r4 = r2 * r2;
        // ∂/∂y = x/r², ∂/∂x = −y/r²; ∂²/∂y² = −2xy/r⁴, ∂²/∂x² = 2xy/r⁴, ∂²/∂x∂y = (y² − x²)/r⁴.
        Self::chain2(
            self,
            x,
            y.atan2(xv),
            xv / r2,
            -y / r2,
            -2.0 * xv * y / r4,
            (y * y - xv * xv) / r4,
            2.0 * xv * y / r4,
        )
    }

    /// The same derivatives with another value (e.g. an angle moved onto another branch).
    pub fn with_value(&self, v: f64) -> Self {
        let mut out = *self;
        out.v = v;
        out
    }
}

impl<const N: usize> Add for D2<N> {
    type Output = Self;
    fn add(self, b: Self) -> Self {
        let mut out = self;
        out.v += b.v;
        for i in 0..N {
            out.g[i] += b.g[i];
            for j in 0..N {
                out.h[i][j] += b.h[i][j];
            }
        }
        out
    }
}

impl<const N: usize> Sub for D2<N> {
    type Output = Self;
    fn sub(self, b: Self) -> Self {
        self + (-b)
    }
}

impl<const N: usize> Neg for D2<N> {
    type Output = Self;
    fn neg(self) -> Self {
        self.scale(-1.0)
    }
}

impl<const N: usize> Mul for D2<N> {
    type Output = Self;
    fn mul(self, b: Self) -> Self {
        Self::chain2(&self, &b, self.v * b.v, b.v, self.v, 0.0, 1.0, 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// f(x, y) = atan2(y·sin x, x + y²) · sqrt(1 + x²y) against central differences.
    fn f_d2(x: f64, y: f64) -> D2<2> {
        let x = D2::<2>::variable(x, 0);
        let y = D2::<2>::variable(y, 1);
        let num = y * x.sin();
        let den = x + y * y;
        num.atan2(&den) * (x * x * y).add_const(1.0).sqrt()
    }

    fn f(x: f64, y: f64) -> f64 {
        (y * x.sin()).atan2(x + y * y) * (1.0 + x * x * y).sqrt()
    }

    #[test]
    fn derivatives_match_central_differences() {
        let (x, y) = (0.7, -1.3);
        let d = f_d2(x, y);
        assert!((d.v - f(x, y)).abs() < 1e-15);
        let e = 1e-5;
        let gx = (f(x + e, y) - f(x - e, y)) / (2.0 * e);
        let gy = (f(x, y + e) - f(x, y - e)) / (2.0 * e);
        assert!((d.g[0] - gx).abs() < 1e-9 && (d.g[1] - gy).abs() < 1e-9);
        let hxx = (f(x + e, y) - 2.0 * f(x, y) + f(x - e, y)) / (e * e);
        let hyy = (f(x, y + e) - 2.0 * f(x, y) + f(x, y - e)) / (e * e);
        let hxy =
            (f(x + e, y + e) - f(x + e, y - e) - f(x - e, y + e) + f(x - e, y - e)) / (4.0 * e * e);
        assert!((d.h[0][0] - hxx).abs() < 1e-5, "{} {}", d.h[0][0], hxx);
        assert!((d.h[1][1] - hyy).abs() < 1e-5);
        assert!((d.h[0][1] - hxy).abs() < 1e-5 && (d.h[1][0] - hxy).abs() < 1e-5);
        let r = D2::<2>::variable(2.0, 0).recip().cos();
        let hr = ((1.0f64 / (2.0 + e)).cos() - 2.0 * 0.5f64.cos() + (1.0f64 / (2.0 - e)).cos())
            / (e * e);
        assert!((r.h[0][0] - hr).abs() < 1e-5);
    }
}
