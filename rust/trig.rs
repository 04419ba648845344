//! `sin` and `cos` of one angle together, for the hot path.
//!
//! Every Taylor map, output and plant step needs the sine and cosine of a heading; the
//! platform's `sin_cos` spends most of its time in rounding-mode bookkeeping. This is the
//! classic fdlibm algorithm (as in musl): Cody-Waite reduction by `pi/2` in up to three rounds
//! for `|x| < 2^20 pi/2`, then the minimax kernels on `[-pi/4, pi/4]`, accurate to within one
//! unit in the last place. Larger or non-finite arguments go to the platform's `sin_cos`.
//!
//! The reduction constants and kernel coefficients are those of fdlibm:
//! Copyright (C) 1993 by Sun Microsystems, Inc. All rights reserved. Developed at SunSoft, a
//! Sun Microsystems, Inc. business. Permission to use, copy, modify, and distribute this
//! software is freely granted, provided that this notice is preserved.

const S1: f64 = -1.666_666_666_666_663_243_48e-1;
const S2: f64 = 8.333_333_333_322_489_461_24e-3;
const S3: f64 = -1.984_126_982_985_794_931_34e-4;
const S4: f64 = 2.755_731_370_707_006_767_89e-6;
const S5: f64 = -2.505_076_025_340_686_341_95e-8;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;

const C1: f64 = 4.166_666_666_666_660_190_37e-2;
const C2: f64 = -1.388_888_888_887_410_957_49e-3;
const C3: f64 = 2.480_158_728_947_672_941_78e-5;
const C4: f64 = -2.755_731_435_139_066_330_35e-7;
const C5: f64 = 2.087_572_321_298_174_827_90e-9;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;

const PIO4: f64 = core::f64::consts::FRAC_PI_4;
const INV_PIO2: f64 = 6.366_197_723_675_813_824_33e-1;
/// Adding and subtracting this rounds a number below 2^51 to an integer.
const TO_INT: f64 = 1.5 / f64::EPSILON;
const PIO2_1: f64 = 1.570_796_326_734_125_614_17;
const PIO2_1T: f64 = 6.077_100_506_506_192_249_32e-11;
const PIO2_2: f64 = 6.077_100_506_303_965_976_60e-11;
const PIO2_2T: f64 = 2.022_266_248_795_950_631_54e-21;
const PIO2_3: f64 = 2.022_266_248_711_166_455_80e-21;
const PIO2_3T: f64 = 8.478_427_660_368_899_569_97e-32;
/// Beyond `2^20 pi/2` the three-round reduction is not enough.
const MEDIUM_LIMIT: f64 = 1_647_099.0;

/// `(sin x, cos x)`.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if x.abs() <= PIO4 {
        return (kernel_sin(x, 0.0, false), kernel_cos(x, 0.0));
    }
    if !(x.abs() < MEDIUM_LIMIT) {
        return x.sin_cos();
    }
    let (quadrant, y0, y1) = reduce(x);
    let (s, c) = (kernel_sin(y0, y1, true), kernel_cos(y0, y1));
    match quadrant & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// `x = n pi/2 + y0 + y1` with `|y0 + y1| <= pi/4` (fdlibm's medium-size reduction).
#[inline]
fn reduce(x: f64) -> (i64, f64, f64) {
    let mut n = x * INV_PIO2 + TO_INT - TO_INT;
    let mut r = x - n * PIO2_1;
    let mut w = n * PIO2_1T;
    if r - w < -PIO4 {
        n -= 1.0;
        r = x - n * PIO2_1;
        w = n * PIO2_1T;
    } else if r - w > PIO4 {
        n += 1.0;
        r = x - n * PIO2_1;
        w = n * PIO2_1T;
    }
    let mut y0 = r - w;
    let exponent = |v: f64| ((v.to_bits() >> 52) & 0x7ff) as i64;
    let ex = exponent(x);
    if ex - exponent(y0) > 16 {
        let t = r;
        w = n * PIO2_2;
        r = t - w;
        w = n * PIO2_2T - ((t - r) - w);
        y0 = r - w;
        if ex - exponent(y0) > 49 {
            let t = r;
            w = n * PIO2_3;
            r = t - w;
            w = n * PIO2_3T - ((t - r) - w);
            y0 = r - w;
        }
    }
    let y1 = (r - y0) - w;
    (n as i64, y0, y1)
}

/// `sin(x + y)` for `|x + y| <= pi/4`, `y` the tail of `x` when `has_tail`.
#[inline]
fn kernel_sin(x: f64, y: f64, has_tail: bool) -> f64 {
    let z = x * x;
    let w = z * z;
    let r = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
    let v = z * x;
    if has_tail {
        x - ((z * (0.5 * y - v * r) - y) - v * S1)
    } else {
        x + v * (S1 + z * r)
    }
}

/// `cos(x + y)` for `|x + y| <= pi/4`, `y` the tail of `x`.
#[inline]
fn kernel_cos(x: f64, y: f64) -> f64 {
    let z = x * x;
    let w = z * z;
    let r = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
    let hz = 0.5 * z;
    let one_minus_hz = 1.0 - hz;
    one_minus_hz + (((1.0 - one_minus_hz) - hz) + (z * r - x * y))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assert_close_to_platform(x: f64) {
        let (s, c) = sin_cos(x);
        let (s_ref, c_ref) = x.sin_cos();
        // within 2 units in the last place of numbers of magnitude <= 1
        let tolerance = 2.0 * f64::EPSILON;
        assert!((s - s_ref).abs() <= tolerance, "sin({x}) = {s} vs {s_ref}");
        assert!((c - c_ref).abs() <= tolerance, "cos({x}) = {c} vs {c_ref}");
    }

    #[test]
    fn agrees_with_the_platform_over_the_medium_range() {
        // a deterministic sweep with an irrational step, plus the quadrant edges
        let mut x = -2000.0;
        while x < 2000.0 {
            assert_close_to_platform(x);
            x += 0.012_345_678_9 * core::f64::consts::SQRT_2;
        }
        for k in -64..=64 {
            let edge = k as f64 * core::f64::consts::FRAC_PI_4;
            for offset in [-1e-12, 0.0, 1e-12] {
                assert_close_to_platform(edge + offset);
            }
        }
        for x in [1e-300, -1e-20, 1e-8, 0.5, 1e5, -1.6e6, 3e6, 1e300] {
            assert_close_to_platform(x);
        }
    }

    #[test]
    fn non_finite_arguments_give_nan() {
        for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let (s, c) = sin_cos(x);
            assert!(s.is_nan() && c.is_nan());
        }
    }

    #[test]
    fn near_multiples_of_pi_are_reduced_accurately() {
        // sin(n pi) is tiny but not zero in f64; cancellation is what the extra rounds are for
        for n in [1.0, 3.0, 355.0, 10_000.0, 500_000.0] {
            let x = n * core::f64::consts::PI;
            let (s, _) = sin_cos(x);
            assert!((s - x.sin()).abs() <= 1e-20 + 2.0 * f64::EPSILON * x.sin().abs(), "n = {n}");
        }
    }
}
