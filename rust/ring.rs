//! The arithmetic models are written in.
//!
//! A model's vector field (seed eq. 7, 26) is written once, generically over [`Ring`], and then
//! evaluated on plain `f64`, on [`Dual`] numbers (exact first derivatives), and on Taylor jets
//! (`crate::jet::Jet`, exact time derivatives of any order). The Taylor discretization of
//! eq. 8-9 and every Jacobian the controller and the estimator use come from this one
//! definition, never from finite differences.

use core::ops::{Add, Mul, Neg, Sub};

/// A commutative ring with `sin` and `cos`: everything a model of this crate needs.
pub trait Ring:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Neg<Output = Self>
{
    /// The constant `value` (its derivatives are zero).
    fn constant(value: f64) -> Self;
    /// `self * factor` for a plain number `factor`.
    fn scale(self, factor: f64) -> Self;
    /// `(sin self, cos self)`, computed together.
    fn sin_cos(self) -> (Self, Self);
    /// The additive identity.
    #[inline]
    fn zero() -> Self {
        Self::constant(0.0)
    }
}

impl Ring for f64 {
    #[inline]
    fn constant(value: f64) -> Self {
        value
    }
    #[inline]
    fn scale(self, factor: f64) -> Self {
        self * factor
    }
    #[inline]
    fn sin_cos(self) -> (Self, Self) {
        crate::trig::sin_cos(self)
    }
}

/// A dual number `re + sum_i eps[i] e_i` with `e_i e_j = 0`: forward-mode automatic
/// differentiation in `D` directions at once.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual<const D: usize> {
    /// The value.
    pub re: f64,
    /// The derivatives of the value along each of the `D` seeded directions.
    pub eps: [f64; D],
}

impl<const D: usize> Dual<D> {
    /// The independent variable number `index` (of `D`) at `value`: derivative 1 along
    /// `index`, 0 along the others.
    #[inline]
    pub fn variable(value: f64, index: usize) -> Self {
        let mut eps = [0.0; D];
        eps[index] = 1.0;
        Self { re: value, eps }
    }
}

impl<const D: usize> Add for Dual<D> {
    type Output = Self;
    #[inline]
    fn add(self, rhs: Self) -> Self {
        let mut eps = self.eps;
        for (e, r) in eps.iter_mut().zip(rhs.eps) {
            *e += r;
        }
        Self { re: self.re + rhs.re, eps }
    }
}

impl<const D: usize> Sub for Dual<D> {
    type Output = Self;
    #[inline]
    fn sub(self, rhs: Self) -> Self {
        let mut eps = self.eps;
        for (e, r) in eps.iter_mut().zip(rhs.eps) {
            *e -= r;
        }
        Self { re: self.re - rhs.re, eps }
    }
}

impl<const D: usize> Mul for Dual<D> {
    type Output = Self;
    #[inline]
    fn mul(self, rhs: Self) -> Self {
        let mut eps = [0.0; D];
        for (i, e) in eps.iter_mut().enumerate() {
            *e = self.re * rhs.eps[i] + self.eps[i] * rhs.re;
        }
        Self { re: self.re * rhs.re, eps }
    }
}

impl<const D: usize> Neg for Dual<D> {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        Self { re: -self.re, eps: self.eps.map(|e| -e) }
    }
}

impl<const D: usize> Ring for Dual<D> {
    #[inline]
    fn constant(value: f64) -> Self {
        Self { re: value, eps: [0.0; D] }
    }
    #[inline]
    fn scale(self, factor: f64) -> Self {
        Self { re: self.re * factor, eps: self.eps.map(|e| e * factor) }
    }
    #[inline]
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = crate::trig::sin_cos(self.re);
        (
            Self { re: s, eps: self.eps.map(|e| c * e) },
            Self { re: c, eps: self.eps.map(|e| -s * e) },
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dual_product_rule_and_chain_rule() {
        // d/dx [x * sin(x)] = sin x + x cos x
        let x = Dual::<1>::variable(0.7, 0);
        let (s, _) = x.sin_cos();
        let y = x * s;
        assert!((y.re - 0.7 * 0.7f64.sin()).abs() < 1e-15);
        assert!((y.eps[0] - (0.7f64.sin() + 0.7 * 0.7f64.cos())).abs() < 1e-15);
    }

    #[test]
    fn dual_directions_are_independent() {
        // f(a, b) = a * b - cos(b): df/da = b, df/db = a + sin b
        let a = Dual::<2>::variable(1.5, 0);
        let b = Dual::<2>::variable(-0.4, 1);
        let (_, cb) = b.sin_cos();
        let f = a * b - cb;
        assert!((f.eps[0] - (-0.4)).abs() < 1e-15);
        assert!((f.eps[1] - (1.5 + (-0.4f64).sin())).abs() < 1e-15);
    }
}
