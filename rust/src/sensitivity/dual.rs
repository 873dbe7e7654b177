//! Hyper-dual numbers `a + b·ε₁ + c·ε₂ + d·ε₁ε₂` (ε₁² = ε₂² = 0, ε₁ε₂ ≠ 0): forward-mode
//! differentiation to second order along two directions at once (Fike & Alonso, AIAA
//! 2011-886). Evaluating `f(x + ε₁ a + ε₂ b)` gives `f`, `f'·a` (ε₁ part), `f'·b` (ε₂ part)
//! and `f''[a, b]` (ε₁ε₂ part) exactly, with no step size: the element's internal force over
//! hyper-duals gives ∂q/∂p (design), K·φ (tangent action) and ∂K/∂p·φ, ∂K/∂u[v]·φ (the
//! derivatives of the tangent a bifurcation's eigenvalue needs). The same idea as
//! `contact::dual` (which carries full Hessians over N variables); this one is the cheapest
//! type for directional derivatives.

use std::ops::{Add, Div, Mul, Neg, Sub};

/// A hyper-dual number: value `re`, first parts `e1`, `e2`, mixed second part `e12`.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct HD {
    pub re: f64,
    pub e1: f64,
    pub e2: f64,
    pub e12: f64,
}

impl HD {
    /// A constant (all derivative parts zero).
    #[inline]
    pub const fn c(re: f64) -> Self {
        Self {
            re,
            e1: 0.0,
            e2: 0.0,
            e12: 0.0,
        }
    }

    /// `re + e1·ε₁ + e2·ε₂`.
    #[inline]
    pub const fn new(re: f64, e1: f64, e2: f64) -> Self {
        Self {
            re,
            e1,
            e2,
            e12: 0.0,
        }
    }

    /// `f(self)` from `f`, `f'`, `f''` at `self.re`.
    #[inline]
    fn chain(self, f: f64, df: f64, d2f: f64) -> Self {
        Self {
            re: f,
            e1: df * self.e1,
            e2: df * self.e2,
            e12: df * self.e12 + d2f * self.e1 * self.e2,
        }
    }

    #[inline]
    pub fn sqrt(self) -> Self {
        let s = self.re.sqrt();
        self.chain(s, 0.5 / s, -0.25 / (s * self.re))
    }

    #[inline]
    pub fn sin(self) -> Self {
        let (s, c) = self.re.sin_cos();
        self.chain(s, c, -s)
    }

    #[inline]
    pub fn cos(self) -> Self {
        let (s, c) = self.re.sin_cos();
        self.chain(c, -s, -c)
    }

    #[inline]
    pub fn tan(self) -> Self {
        let t = self.re.tan();
        let d = 1.0 + t * t;
        self.chain(t, d, 2.0 * t * d)
    }

    #[inline]
    pub fn powi(self, n: i32) -> Self {
        let nf = n as f64;
        self.chain(
            self.re.powi(n),
            nf * self.re.powi(n - 1),
            nf * (nf - 1.0) * self.re.powi(n - 2),
        )
    }

    /// `atan2(self, x)` (self = y), exact to second order in both arguments.
    #[inline]
    pub fn atan2(self, x: Self) -> Self {
        let y = self;
        let r2 = x.re * x.re + y.re * y.re;
        // ∂/∂y = x/r², ∂/∂x = −y/r²; second derivatives:
        // ∂²/∂y² = −2xy/r⁴, ∂²/∂x² = 2xy/r⁴, ∂²/∂x∂y = (y² − x²)/r⁴.
        let (fy, fx) = (x.re / r2, -y.re / r2);
        let r4 = r2 * r2;
        let fyy = -2.0 * x.re * y.re / r4;
        let fxx = -fyy;
        let fxy = (y.re * y.re - x.re * x.re) / r4;
        Self {
            re: y.re.atan2(x.re),
            e1: fy * y.e1 + fx * x.e1,
            e2: fy * y.e2 + fx * x.e2,
            e12: fy * y.e12
                + fx * x.e12
                + fyy * y.e1 * y.e2
                + fxx * x.e1 * x.e2
                + fxy * (x.e1 * y.e2 + y.e1 * x.e2),
        }
    }

    /// `√(self² + o²)`.
    #[inline]
    pub fn hypot(self, o: Self) -> Self {
        (self * self + o * o).sqrt()
    }

    /// `1 / self`.
    #[inline]
    pub fn recip(self) -> Self {
        let r = 1.0 / self.re;
        self.chain(r, -r * r, 2.0 * r * r * r)
    }
}

/// The operations the element's internal force ([`super::element::internal_force`]) needs of
/// its number type: implemented by the hyper-dual [`HD`] and the N-direction dual
/// [`super::vdual::VD`].
pub trait Scalar:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Mul<f64, Output = Self>
    + Add<f64, Output = Self>
{
    /// A constant.
    fn c(re: f64) -> Self;
    /// The value part.
    fn re(&self) -> f64;
    fn sin(self) -> Self;
    fn cos(self) -> Self;
    /// `atan2(self, x)` (self = y).
    fn atan2(self, x: Self) -> Self;
    /// `√(self² + o²)`.
    fn hypot(self, o: Self) -> Self;
    /// `1 / self`.
    fn recip(self) -> Self;
}

impl Scalar for HD {
    #[inline]
    fn c(re: f64) -> Self {
        HD::c(re)
    }
    #[inline]
    fn re(&self) -> f64 {
        self.re
    }
    #[inline]
    fn sin(self) -> Self {
        HD::sin(self)
    }
    #[inline]
    fn cos(self) -> Self {
        HD::cos(self)
    }
    #[inline]
    fn atan2(self, x: Self) -> Self {
        HD::atan2(self, x)
    }
    #[inline]
    fn hypot(self, o: Self) -> Self {
        HD::hypot(self, o)
    }
    #[inline]
    fn recip(self) -> Self {
        HD::recip(self)
    }
}

impl Add for HD {
    type Output = Self;
    #[inline]
    fn add(self, o: Self) -> Self {
        Self {
            re: self.re + o.re,
            e1: self.e1 + o.e1,
            e2: self.e2 + o.e2,
            e12: self.e12 + o.e12,
        }
    }
}

impl Sub for HD {
    type Output = Self;
    #[inline]
    fn sub(self, o: Self) -> Self {
        Self {
            re: self.re - o.re,
            e1: self.e1 - o.e1,
            e2: self.e2 - o.e2,
            e12: self.e12 - o.e12,
        }
    }
}

impl Neg for HD {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        Self {
            re: -self.re,
            e1: -self.e1,
            e2: -self.e2,
            e12: -self.e12,
        }
    }
}

impl Mul for HD {
    type Output = Self;
    #[inline]
    fn mul(self, o: Self) -> Self {
        Self {
            re: self.re * o.re,
            e1: self.re * o.e1 + self.e1 * o.re,
            e2: self.re * o.e2 + self.e2 * o.re,
            e12: self.re * o.e12 + self.e1 * o.e2 + self.e2 * o.e1 + self.e12 * o.re,
        }
    }
}

impl Mul<f64> for HD {
    type Output = Self;
    #[inline]
    fn mul(self, k: f64) -> Self {
        Self {
            re: self.re * k,
            e1: self.e1 * k,
            e2: self.e2 * k,
            e12: self.e12 * k,
        }
    }
}

impl Add<f64> for HD {
    type Output = Self;
    #[inline]
    fn add(self, k: f64) -> Self {
        Self {
            re: self.re + k,
            ..self
        }
    }
}

impl Div for HD {
    type Output = Self;
    #[inline]
    #[allow(clippy::suspicious_arithmetic_impl)]
    fn div(self, o: Self) -> Self {
        self * o.recip()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// f(x, y) = atan2(sin(x)·y, √(x² + y³)) / (1 + x y): ε₁ along (1, 0.3), ε₂ along (−0.2, 1)
    /// against central differences of the f64 function (first and mixed second derivatives).
    #[test]
    fn hyper_dual_parts_equal_central_differences() {
        let f64f = |x: f64, y: f64| (x.sin() * y).atan2((x * x + y * y * y).sqrt()) / (1.0 + x * y);
        let hdf = |x: HD, y: HD| {
            let num = (x.sin() * y).atan2((x * x + y * y * y).sqrt());
            num / (HD::c(1.0) + x * y)
        };
        let (x0, y0) = (0.7, 1.3);
        let (a, b) = ([1.0, 0.3], [-0.2, 1.0]);
        let v = hdf(
            HD {
                re: x0,
                e1: a[0],
                e2: b[0],
                e12: 0.0,
            },
            HD {
                re: y0,
                e1: a[1],
                e2: b[1],
                e12: 0.0,
            },
        );
        let g = |s: f64, t: f64| f64f(x0 + s * a[0] + t * b[0], y0 + s * a[1] + t * b[1]);
        let h = 1e-5;
        let d1 = (g(h, 0.0) - g(-h, 0.0)) / (2.0 * h);
        let d2 = (g(0.0, h) - g(0.0, -h)) / (2.0 * h);
        let hh = 1e-4;
        let d12 = (g(hh, hh) - g(hh, -hh) - g(-hh, hh) + g(-hh, -hh)) / (4.0 * hh * hh);
        assert!((v.re - f64f(x0, y0)).abs() < 1e-15);
        assert!((v.e1 - d1).abs() < 1e-9, "{} vs {d1}", v.e1);
        assert!((v.e2 - d2).abs() < 1e-9, "{} vs {d2}", v.e2);
        assert!((v.e12 - d12).abs() < 1e-6, "{} vs {d12}", v.e12);
        // tan, powi, recip
        let t = HD::new(0.4, 1.0, 1.0).tan();
        let sec2 = 1.0 / 0.4f64.cos().powi(2);
        assert!((t.e1 - sec2).abs() < 1e-14 && (t.e12 - 2.0 * 0.4f64.tan() * sec2).abs() < 1e-13);
        let p = HD::new(2.0, 1.0, 1.0).powi(3);
        assert_eq!((p.re, p.e1, p.e12), (8.0, 12.0, 12.0));
    }
}
