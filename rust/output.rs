//! The controlled output `y = h(x)` of seed eq. 12.
//!
//! - [`OutputMap::Point`]: the point C at distance `c` ahead of H on the axis of symmetry (seed
//!   Fig. 1), `h(x) = [x_H + c cos th, y_H + c sin th]`. Two outputs for two inputs: the
//!   one-step map `u -> h(Phi(x, u))` is square with determinant about `c T^2`, so `Psi_0` of
//!   eq. 19 is unique for `c != 0`.
//! - [`OutputMap::Pose`]: the full state `h(x) = x`, as Theorem 1 uses `X_m`. Three outputs for
//!   two inputs: eq. 22 is solved in the weighted least-squares sense. This is the
//!   seed-literal formulation.
//!
//! Outputs are stored in three slots; the point output leaves the third at zero with weight zero.

use core::f64::consts::PI;

use crate::error::{check_range, Error};
use crate::ring::Ring;

/// Which output the law controls.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum OutputMap {
    /// Point C, `c` [m] ahead of the axle midpoint.
    Point {
        /// Distance H -> C [m], positive ahead of the axle.
        c: f64,
    },
    /// The pose `[x, y, th]`, weighted by `weights` (1/m, 1/m, 1/rad) in eq. 22.
    Pose {
        /// Weights of the x, y and heading errors.
        weights: [f64; 3],
    },
}

impl OutputMap {
    /// The point output with validated `c > 0`.
    pub fn point(c: f64) -> Result<Self, Error> {
        check_range("c", c, "c > 0 [m] (point C ahead of the axle, seed Fig. 1)", |c| c > 0.0)?;
        Ok(OutputMap::Point { c })
    }

    /// The pose output with validated weights: non-negative, the position weights positive.
    pub fn pose(weights: [f64; 3]) -> Result<Self, Error> {
        check_range("pose_weights[0]", weights[0], "a weight > 0 [1/m]", |w| w > 0.0)?;
        check_range("pose_weights[1]", weights[1], "a weight > 0 [1/m]", |w| w > 0.0)?;
        check_range("pose_weights[2]", weights[2], "a weight >= 0 [1/rad]", |w| w >= 0.0)?;
        Ok(OutputMap::Pose { weights })
    }

    /// Number of outputs: 2 or 3.
    pub fn dimension(&self) -> usize {
        match self {
            OutputMap::Point { .. } => 2,
            OutputMap::Pose { .. } => 3,
        }
    }

    /// `h(x)`.
    #[inline]
    pub fn eval<R: Ring>(&self, x: &[R; 3]) -> [R; 3] {
        match *self {
            OutputMap::Point { c } => {
                let (s, co) = x[2].sin_cos();
                [x[0] + co.scale(c), x[1] + s.scale(c), R::zero()]
            }
            OutputMap::Pose { .. } => *x,
        }
    }

    /// The weight of each output slot in eq. 22.
    #[inline]
    pub fn weights(&self) -> [f64; 3] {
        match *self {
            OutputMap::Point { .. } => [1.0, 1.0, 0.0],
            OutputMap::Pose { weights } => weights,
        }
    }

    /// `a - b` in output space: the heading slot of the pose output is wrapped to (-pi, pi].
    #[inline]
    pub fn difference(&self, a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
        match self {
            OutputMap::Point { .. } => [a[0] - b[0], a[1] - b[1], 0.0],
            OutputMap::Pose { .. } => [a[0] - b[0], a[1] - b[1], wrap_angle(a[2] - b[2])],
        }
    }
}

/// `angle` wrapped to (-pi, pi].
#[inline]
pub fn wrap_angle(angle: f64) -> f64 {
    let wrapped = angle - 2.0 * PI * ((angle + PI) / (2.0 * PI)).floor();
    // `wrapped` is in [-pi, pi); move -pi to pi
    if wrapped <= -PI {
        wrapped + 2.0 * PI
    } else {
        wrapped
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn point_c_is_c_ahead_of_h() {
        let h = OutputMap::point(0.1).unwrap();
        let y = h.eval(&[1.0, 2.0, PI / 2.0]);
        assert!((y[0] - 1.0).abs() < 1e-15 && (y[1] - 2.1).abs() < 1e-15);
    }

    #[test]
    fn wrap_lands_in_half_open_interval() {
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(PI - 0.01) - (PI - 0.01)).abs() < 1e-12);
        assert!((wrap_angle(-7.0 * PI / 2.0) - PI / 2.0).abs() < 1e-12);
        let pose = OutputMap::pose([1.0, 1.0, 1.0]).unwrap();
        let d = pose.difference(&[0.0, 0.0, PI - 0.01], &[0.0, 0.0, -PI + 0.01]);
        assert!((d[2] + 0.02).abs() < 1e-12);
    }

    #[test]
    fn invalid_outputs_are_named() {
        assert!(OutputMap::point(0.0).unwrap_err().to_string().starts_with("c = 0"));
        let e = OutputMap::pose([1.0, -1.0, 1.0]).unwrap_err();
        assert!(e.to_string().starts_with("pose_weights[1] = -1"));
    }
}
