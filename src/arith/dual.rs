//! Forward-mode dual numbers over any [`Real`]: exact derivatives of the same code.
//!
//! `Dual<R, 3>` gives a closed form's gradient, `Dual<R, 1>` its derivative along a ray
//! (`df/dt`), with no second hand-written formula to drift out of step with the first.
// The derivative loops index two or three arrays in step; an index reads plainest.
#![allow(clippy::needless_range_loop)]

use super::Real;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// A value with `N` partial derivatives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual<R, const N: usize> {
    /// The value.
    pub v: R,
    /// The partial derivatives.
    pub d: [R; N],
}

impl<R: Real, const N: usize> Dual<R, N> {
    /// A constant (all derivatives zero).
    #[inline(always)]
    pub fn constant(v: R) -> Self {
        Self {
            v,
            d: [v.zero_like(); N],
        }
    }
    /// The `i`-th independent variable with value `v`.
    #[inline]
    pub fn var(v: R, i: usize) -> Self {
        let mut d = [v.zero_like(); N];
        d[i] = v.lit(1.0);
        Self { v, d }
    }
    /// Chain rule: `g(self)` given `g(v)` and `g'(v)`.
    #[inline]
    fn chain(self, gv: R, dg: R) -> Self {
        let mut d = self.d;
        for x in d.iter_mut() {
            *x *= dg;
        }
        Self { v: gv, d }
    }
}

impl<R: Real, const N: usize> PartialOrd for Dual<R, N> {
    /// Ordered by value only, so branches in generic code follow the value.
    #[inline]
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        self.v.partial_cmp(&o.v)
    }
}

impl<R: Real, const N: usize> Add for Dual<R, N> {
    type Output = Self;
    #[inline(always)]
    fn add(mut self, o: Self) -> Self {
        self.v += o.v;
        for i in 0..N {
            self.d[i] += o.d[i];
        }
        self
    }
}

impl<R: Real, const N: usize> Sub for Dual<R, N> {
    type Output = Self;
    #[inline(always)]
    fn sub(mut self, o: Self) -> Self {
        self.v -= o.v;
        for i in 0..N {
            self.d[i] -= o.d[i];
        }
        self
    }
}

impl<R: Real, const N: usize> Mul for Dual<R, N> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        let mut d = self.d;
        for i in 0..N {
            d[i] = self.d[i] * o.v + self.v * o.d[i];
        }
        Self { v: self.v * o.v, d }
    }
}

impl<R: Real, const N: usize> Div for Dual<R, N> {
    type Output = Self;
    #[inline]
    fn div(self, o: Self) -> Self {
        let inv = o.v.recip();
        let q = self.v * inv;
        let mut d = self.d;
        for i in 0..N {
            d[i] = (self.d[i] - q * o.d[i]) * inv;
        }
        Self { v: q, d }
    }
}

impl<R: Real, const N: usize> Neg for Dual<R, N> {
    type Output = Self;
    #[inline(always)]
    fn neg(mut self) -> Self {
        self.v = -self.v;
        for x in self.d.iter_mut() {
            *x = -*x;
        }
        self
    }
}

impl<R: Real, const N: usize> AddAssign for Dual<R, N> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}
impl<R: Real, const N: usize> SubAssign for Dual<R, N> {
    #[inline(always)]
    fn sub_assign(&mut self, o: Self) {
        *self = *self - o;
    }
}
impl<R: Real, const N: usize> MulAssign for Dual<R, N> {
    #[inline(always)]
    fn mul_assign(&mut self, o: Self) {
        *self = *self * o;
    }
}

impl<R: Real, const N: usize> Real for Dual<R, N> {
    #[inline(always)]
    fn lit(self, x: f64) -> Self {
        Self::constant(self.v.lit(x))
    }
    #[inline(always)]
    fn lit_of<const M: usize>(self, c: &super::Lits<M>, i: usize) -> Self {
        Self::constant(self.v.lit_of(c, i))
    }
    #[inline]
    fn cast(self, like: Self) -> Self {
        let mut d = self.d;
        for x in d.iter_mut() {
            *x = x.cast(like.v);
        }
        Self {
            v: self.v.cast(like.v),
            d,
        }
    }
    #[inline]
    fn to_f64(self) -> f64 {
        self.v.to_f64()
    }
    #[inline]
    fn shr(self, n: u32) -> Self {
        let mut d = self.d;
        for x in d.iter_mut() {
            *x = x.shr(n);
        }
        Self {
            v: self.v.shr(n),
            d,
        }
    }
    #[inline]
    fn shl(self, n: u32) -> Self {
        let mut d = self.d;
        for x in d.iter_mut() {
            *x = x.shl(n);
        }
        Self {
            v: self.v.shl(n),
            d,
        }
    }
    #[inline]
    fn abs(self) -> Self {
        if self.v < self.v.zero_like() {
            -self
        } else {
            self
        }
    }
    #[inline]
    fn sqrt(self) -> Self {
        let r = self.v.sqrt();
        let zero = r.zero_like();
        if r > zero {
            self.chain(r, (r + r).recip())
        } else {
            Self::constant(zero)
        }
    }
    #[inline]
    fn recip(self) -> Self {
        let r = self.v.recip();
        self.chain(r, -(r * r))
    }
    #[inline]
    fn atan2(self, x: Self) -> Self {
        // d atan2(y, x) = (x dy - y dx) / (x² + y²)
        let v = self.v.atan2(x.v);
        let inv = (x.v * x.v + self.v * self.v).recip();
        let mut d = self.d;
        for i in 0..N {
            d[i] = (x.v * self.d[i] - self.v * x.d[i]) * inv;
        }
        Self { v, d }
    }
    #[inline]
    fn atan(self) -> Self {
        let v = self.v.atan();
        let one = self.v.lit(1.0);
        self.chain(v, (one + self.v * self.v).recip())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivatives_match_calculus() {
        let x = Dual::<f64, 2>::var(0.7, 0);
        let y = Dual::<f64, 2>::var(-1.3, 1);
        let f = (x * y + x.sqrt()) / (y * y + x.lit(1.0)) + y.atan2(x);
        let h = 1e-6;
        let g = |a: f64, b: f64| (a * b + a.sqrt()) / (b * b + 1.0) + b.atan2(a);
        let dx = (g(0.7 + h, -1.3) - g(0.7 - h, -1.3)) / (2.0 * h);
        let dy = (g(0.7, -1.3 + h) - g(0.7, -1.3 - h)) / (2.0 * h);
        assert!((f.v - g(0.7, -1.3)).abs() < 1e-15);
        assert!((f.d[0] - dx).abs() < 1e-8, "{} vs {}", f.d[0], dx);
        assert!((f.d[1] - dy).abs() < 1e-8, "{} vs {}", f.d[1], dy);
    }
}
