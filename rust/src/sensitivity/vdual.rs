//! Dual numbers with `N` first-order parts, `a + Σᵢ dᵢ εᵢ` (εᵢ εⱼ = 0): forward-mode
//! derivatives along N directions in one evaluation. The element's internal force over
//! `VD<N>` gives ∂q/∂p for N design fields at once; the value part is computed once, not N
//! times, and no second-order part is carried (the hyper-dual [`super::dual::HD`] carries
//! three derivative parts, one of them second order, per direction).

use std::ops::{Add, Div, Mul, Neg, Sub};

use super::dual::Scalar;

/// A dual number with N first-order parts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VD<const N: usize> {
    pub re: f64,
    pub d: [f64; N],
}

impl<const N: usize> VD<N> {
    /// A constant.
    #[inline]
    pub const fn constant(re: f64) -> Self {
        Self { re, d: [0.0; N] }
    }

    /// `f(self)` from `f` and `f'` at `self.re`.
    #[inline]
    fn chain(self, f: f64, df: f64) -> Self {
        let mut d = self.d;
        d.iter_mut().for_each(|x| *x *= df);
        Self { re: f, d }
    }

    #[inline]
    fn sqrt(self) -> Self {
        let s = self.re.sqrt();
        self.chain(s, 0.5 / s)
    }
}

impl<const N: usize> Add for VD<N> {
    type Output = Self;
    #[inline]
    fn add(mut self, o: Self) -> Self {
        self.re += o.re;
        self.d.iter_mut().zip(&o.d).for_each(|(a, b)| *a += b);
        self
    }
}

impl<const N: usize> Sub for VD<N> {
    type Output = Self;
    #[inline]
    fn sub(mut self, o: Self) -> Self {
        self.re -= o.re;
        self.d.iter_mut().zip(&o.d).for_each(|(a, b)| *a -= b);
        self
    }
}

impl<const N: usize> Neg for VD<N> {
    type Output = Self;
    #[inline]
    fn neg(mut self) -> Self {
        self.re = -self.re;
        self.d.iter_mut().for_each(|a| *a = -*a);
        self
    }
}

impl<const N: usize> Mul for VD<N> {
    type Output = Self;
    #[inline]
    fn mul(self, o: Self) -> Self {
        let mut d = [0.0; N];
        for (i, x) in d.iter_mut().enumerate() {
            *x = self.d[i] * o.re + self.re * o.d[i];
        }
        Self {
            re: self.re * o.re,
            d,
        }
    }
}

impl<const N: usize> Mul<f64> for VD<N> {
    type Output = Self;
    #[inline]
    fn mul(mut self, k: f64) -> Self {
        self.re *= k;
        self.d.iter_mut().for_each(|a| *a *= k);
        self
    }
}

impl<const N: usize> Add<f64> for VD<N> {
    type Output = Self;
    #[inline]
    fn add(mut self, k: f64) -> Self {
        self.re += k;
        self
    }
}

impl<const N: usize> Div for VD<N> {
    type Output = Self;
    #[inline]
    fn div(self, o: Self) -> Self {
        // (a/b)' = (a' − (a/b) b') / b
        let q = self.re / o.re;
        let inv = 1.0 / o.re;
        let mut d = [0.0; N];
        for (i, x) in d.iter_mut().enumerate() {
            *x = (self.d[i] - q * o.d[i]) * inv;
        }
        Self { re: q, d }
    }
}

impl<const N: usize> Scalar for VD<N> {
    #[inline]
    fn c(re: f64) -> Self {
        Self::constant(re)
    }
    #[inline]
    fn re(&self) -> f64 {
        self.re
    }
    #[inline]
    fn sin(self) -> Self {
        let (s, c) = self.re.sin_cos();
        self.chain(s, c)
    }
    #[inline]
    fn cos(self) -> Self {
        let (s, c) = self.re.sin_cos();
        self.chain(c, -s)
    }
    #[inline]
    fn atan2(self, x: Self) -> Self {
        let y = self;
        let r2 = x.re * x.re + y.re * y.re;
        let (fy, fx) = (x.re / r2, -y.re / r2);
        let mut d = [0.0; N];
        for (i, v) in d.iter_mut().enumerate() {
            *v = fy * y.d[i] + fx * x.d[i];
        }
        Self {
            re: y.re.atan2(x.re),
            d,
        }
    }
    #[inline]
    fn hypot(self, o: Self) -> Self {
        (self * self + o * o).sqrt()
    }
    #[inline]
    fn recip(self) -> Self {
        let r = 1.0 / self.re;
        self.chain(r, -r * r)
    }
}

#[cfg(test)]
mod tests {
    use super::super::dual::HD;
    use super::*;

    /// Each part of a VD<2> equals the ε₁ part of the hyper-dual along the same direction,
    /// through every operation the element uses.
    #[test]
    fn parts_equal_the_hyper_dual_first_parts() {
        fn f<T: Scalar>(x: T, y: T) -> T {
            let l = x.hypot(y);
            (x * y).sin() / l + (y.atan2(x) * 3.0 + 1.5).cos() * l.recip() - (x - y) * -x
        }
        let (x, y) = (0.7, -1.3);
        let (dx, dy) = ([0.3, -2.0], [1.1, 0.4]);
        let v = f(VD { re: x, d: dx }, VD { re: y, d: dy });
        for i in 0..2 {
            let h = f(HD::new(x, dx[i], 0.0), HD::new(y, dy[i], 0.0));
            assert!((v.re - h.re).abs() <= 1e-15 * h.re.abs().max(1.0));
            assert!(
                (v.d[i] - h.e1).abs() <= 1e-14 * h.e1.abs().max(1.0),
                "{} vs {}",
                v.d[i],
                h.e1
            );
        }
    }
}
