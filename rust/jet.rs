//! Truncated Taylor polynomials ("jets") in time: the arithmetic of Taylor-mode automatic
//! differentiation.
//!
//! A `Jet<R, K>` holds the first `K` Taylor coefficients `c[j] = z^(j)(0) / j!` of a function
//! `z(t)`. Sums, products, `sin` and `cos` of jets give the exact Taylor coefficients of the
//! sum, product, `sin` and `cos` of the functions, up to degree `K - 1`. Evaluating a vector
//! field on jets therefore yields the exact time derivatives that the recursion of seed eq. 9
//! defines (see `crate::taylor`).

use core::ops::{Add, Mul, Neg, Sub};

use crate::ring::Ring;

/// The first `K` Taylor coefficients of a function of time, with coefficients in `R`.
#[derive(Clone, Copy, Debug)]
pub struct Jet<R: Ring, const K: usize> {
    /// `c[j]` is the coefficient of `t^j`.
    pub c: [R; K],
}

impl<R: Ring, const K: usize> Add for Jet<R, K> {
    type Output = Self;
    #[inline]
    fn add(self, rhs: Self) -> Self {
        let mut c = self.c;
        for (a, b) in c.iter_mut().zip(rhs.c) {
            *a = *a + b;
        }
        Self { c }
    }
}

impl<R: Ring, const K: usize> Sub for Jet<R, K> {
    type Output = Self;
    #[inline]
    fn sub(self, rhs: Self) -> Self {
        let mut c = self.c;
        for (a, b) in c.iter_mut().zip(rhs.c) {
            *a = *a - b;
        }
        Self { c }
    }
}

impl<R: Ring, const K: usize> Mul for Jet<R, K> {
    type Output = Self;
    /// The Cauchy product, truncated at degree `K - 1`.
    #[inline]
    fn mul(self, rhs: Self) -> Self {
        let mut c = [R::zero(); K];
        for (n, cn) in c.iter_mut().enumerate() {
            let mut sum = self.c[0] * rhs.c[n];
            for i in 1..=n {
                sum = sum + self.c[i] * rhs.c[n - i];
            }
            *cn = sum;
        }
        Self { c }
    }
}

impl<R: Ring, const K: usize> Neg for Jet<R, K> {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        Self { c: self.c.map(|a| -a) }
    }
}

impl<R: Ring, const K: usize> Ring for Jet<R, K> {
    #[inline]
    fn constant(value: f64) -> Self {
        let mut c = [R::zero(); K];
        c[0] = R::constant(value);
        Self { c }
    }

    #[inline]
    fn scale(self, factor: f64) -> Self {
        Self { c: self.c.map(|a| a.scale(factor)) }
    }

    /// With `s = sin a`, `c = cos a`: `s' = c a'` and `c' = -s a'`, which in coefficients reads
    /// `n s_n = sum_{j=1..n} j a_j c_{n-j}` and `n c_n = -sum_{j=1..n} j a_j s_{n-j}`.
    #[inline]
    fn sin_cos(self) -> (Self, Self) {
        let a = self.c;
        let mut s = [R::zero(); K];
        let mut c = [R::zero(); K];
        (s[0], c[0]) = a[0].sin_cos();
        for n in 1..K {
            let mut sum_s = R::zero();
            let mut sum_c = R::zero();
            for j in 1..=n {
                let ja = a[j].scale(j as f64);
                sum_s = sum_s + ja * c[n - j];
                sum_c = sum_c + ja * s[n - j];
            }
            let inv_n = 1.0 / n as f64;
            s[n] = sum_s.scale(inv_n);
            c[n] = (-sum_c).scale(inv_n);
        }
        (Self { c: s }, Self { c })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn factorial(n: usize) -> f64 {
        (1..=n).map(|k| k as f64).product()
    }

    #[test]
    fn sin_cos_of_linear_function_matches_series() {
        // a(t) = 0.3 + 2 t  ->  sin a(t) has coefficients 2^n sin(0.3 + n pi/2) / n!
        let a = Jet::<f64, 8> { c: [0.3, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0] };
        let (s, c) = a.sin_cos();
        for n in 0..8 {
            let phase = 0.3 + n as f64 * core::f64::consts::FRAC_PI_2;
            let scale = 2f64.powi(n as i32) / factorial(n);
            assert!((s.c[n] - scale * phase.sin()).abs() < 1e-13, "sin coefficient {n}");
            assert!((c.c[n] - scale * phase.cos()).abs() < 1e-13, "cos coefficient {n}");
        }
    }

    #[test]
    fn product_is_the_cauchy_product() {
        // (1 + t)(1 - t) = 1 - t^2
        let p = Jet { c: [1.0, 1.0, 0.0, 0.0] };
        let q = Jet { c: [1.0, -1.0, 0.0, 0.0] };
        let r = p * q;
        assert_eq!(r.c, [1.0, 0.0, -1.0, 0.0]);
    }

    #[test]
    fn sin_squared_plus_cos_squared_is_one() {
        let a = Jet { c: [0.1, -0.7, 0.4, 1.1, -0.2, 0.05] };
        let (s, c) = a.sin_cos();
        let one = s * s + c * c;
        assert!((one.c[0] - 1.0).abs() < 1e-15);
        for n in 1..6 {
            assert!(one.c[n].abs() < 1e-13, "coefficient {n} = {}", one.c[n]);
        }
    }
}
