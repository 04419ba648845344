//! The skid estimator's covariance algebra by the structure of its matrices.
//!
//! The transition's Jacobian `F` is the identity but for the position's rows (the Taylor
//! map's derivatives by the heading, the skid chain and the gyro's bias), the skid chain's
//! upper triangular block and the heading's derivative by the gyro's bias; a correction's
//! `I - K H` is the identity but for the measured columns. Each product below sums only the
//! terms that are not exact zeros, in the order of the dense product (ascending inner index,
//! as nalgebra's `gemm` adds them): the results are those of the dense `8 x 8` algebra to the
//! last bit, at a fraction of its work. A product `A B` is taken a row at a time, row `i` the
//! sum of the rows of `B` weighted by row `i` of `A`, and `B A^T` as the transpose of `A B^T`.
//!
//! `N` is the number of states in play. While the IMU's biases are uncoupled from the rest (no
//! IMU configured, or none of its samples fused yet) their rows and columns of `P` are zero but
//! for the diagonal, which only gains the biases' random walk: the first `N = 6` states carry
//! the filter. After the first sample, `N = 8`.

use core::ops::{Add, Mul};

use super::{ACCEL_BIAS, GYRO_BIAS, STATES};

/// The covariance `P`, row-major: `p[i][j]`.
pub type Covariance = [[f64; STATES]; STATES];

/// The first skid state (`eta`; then `eta_rate`, `eta_accel`).
const SKID: usize = 3;

/// A row of a matrix over the `N` states in play, with its entries' arithmetic, entry by entry.
#[derive(Clone, Copy, Debug)]
struct Row<const N: usize>([f64; N]);

impl<const N: usize> Add for Row<N> {
    type Output = Self;
    #[inline(always)]
    fn add(self, rhs: Self) -> Self {
        Self(core::array::from_fn(|j| self.0[j] + rhs.0[j]))
    }
}

impl<const N: usize> Mul<Row<N>> for f64 {
    type Output = Row<N>;
    #[inline(always)]
    fn mul(self, rhs: Row<N>) -> Row<N> {
        Row(rhs.0.map(|entry| self * entry))
    }
}

/// Row `k` of `p` over the first `N` states.
#[inline(always)]
fn row<const N: usize>(p: &Covariance, k: usize) -> Row<N> {
    Row(core::array::from_fn(|j| p[k][j]))
}

/// The transpose of the rows `a`.
#[inline(always)]
fn transpose<const N: usize>(a: &[Row<N>; N]) -> [Row<N>; N] {
    core::array::from_fn(|k| Row(core::array::from_fn(|i| a[i].0[k])))
}

/// `F = d Phi / d z` of the predict step by its parts that are not the identity's.
#[derive(Clone, Copy, Debug)]
pub struct Transition {
    /// The rows of `x_H` and `y_H` at the columns `theta`, `eta`, `eta_rate`, `eta_accel`,
    /// `b_g` (their own diagonal is 1, the other position's column 0).
    pub position: [[f64; 5]; 2],
    /// `d theta / d b_g`: `-T` with the gyro as the yaw rate, else 0.
    pub heading_by_gyro_bias: f64,
    /// The rows and columns `eta`, `eta_rate`, `eta_accel`: the chain's Taylor polynomial in
    /// `T` (the identity's diagonal included).
    pub skid: [[f64; 3]; 3],
}

impl Transition {
    /// The rows of `F X` over the first `N` states, `x(k)` row `k` of `X`.
    #[inline(always)]
    fn times<const N: usize>(&self, x: impl Fn(usize) -> Row<N>) -> [Row<N>; N] {
        let mut out = [Row([0.0; N]); N];
        // the position's columns 2 .. N, the gyro's bias the last of them when in play
        let columns = N.min(GYRO_BIAS + 1) - 2;
        for (i, row) in self.position.iter().enumerate() {
            let mut sum = x(i);
            for (m, &f) in row.iter().enumerate().take(columns) {
                sum = sum + f * x(2 + m);
            }
            out[i] = sum;
        }
        out[2] = x(2);
        if N > GYRO_BIAS {
            out[2] = out[2] + self.heading_by_gyro_bias * x(GYRO_BIAS);
        }
        for (r, row) in self.skid.iter().enumerate() {
            out[SKID + r] = row[0] * x(SKID) + row[1] * x(SKID + 1) + row[2] * x(SKID + 2);
        }
        for (k, entry) in out.iter_mut().enumerate().skip(SKID + 3) {
            *entry = x(k);
        }
        out
    }
}

/// The process noise `Q` of one period by its blocks: the pose's, the skid chain's and the
/// biases' random walks (the rest is zero).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ProcessNoise {
    /// Rows and columns `x_H`, `y_H`, `theta`.
    pub pose: [[f64; 3]; 3],
    /// Rows and columns `eta`, `eta_rate`, `eta_accel`.
    pub skid: [[f64; 3]; 3],
    /// The diagonal at `b_g`, `b_a`.
    pub biases: [f64; 2],
}

/// `P <- F P F^T + Q` over the first `N` states (the biases' diagonal gains its walk in any
/// case), as the dense `(F P) F^T + Q` rounds it.
pub fn propagate<const N: usize>(p: &mut Covariance, f: &Transition, q: &ProcessNoise) {
    let fp_t = transpose(&f.times::<N>(|k| row(p, k)));
    // F (F P)^T = ((F P) F^T)^T
    let fpf_t = f.times::<N>(|k| fp_t[k]);
    for (i, p_row) in p.iter_mut().enumerate().take(N) {
        for (j, entry) in p_row.iter_mut().enumerate().take(N) {
            *entry = fpf_t[j].0[i];
        }
    }
    for i in 0..3 {
        for j in 0..3 {
            p[i][j] += q.pose[i][j];
            p[SKID + i][SKID + j] += q.skid[i][j];
        }
    }
    p[GYRO_BIAS][GYRO_BIAS] += q.biases[0];
    p[ACCEL_BIAS][ACCEL_BIAS] += q.biases[1];
}

/// `I - K H` of a correction by its measured `columns`: row `i` is the identity's less
/// `kh[i][m]` (the entries of `K H`) at `columns[m]`, which ascend.
#[derive(Clone, Copy, Debug)]
pub struct Keep<'a, const N: usize, const M: usize> {
    /// The states the measurement sees, ascending.
    pub columns: &'a [usize; M],
    /// `(K H)[i][columns[m]]`.
    pub kh: &'a [[f64; M]; N],
}

impl<const N: usize, const M: usize> Keep<'_, N, M> {
    /// The rows of `(I - K H) X`, `x(k)` row `k` of `X`: row `i` sums the rows `k` where
    /// `keep[i][k]` is not an exact zero, ascending.
    #[inline(always)]
    fn times(&self, x: impl Fn(usize) -> Row<N>) -> [Row<N>; N] {
        core::array::from_fn(|i| {
            let mut sum = Row([0.0; N]);
            let mut own = false;
            for (m, &k) in self.columns.iter().enumerate() {
                if !own && i < k {
                    sum = sum + x(i);
                    own = true;
                }
                let identity = if k == i {
                    own = true;
                    1.0
                } else {
                    0.0
                };
                sum = sum + (identity - self.kh[i][m]) * x(k);
            }
            if !own {
                sum = sum + x(i);
            }
            sum
        })
    }
}

/// Joseph's form over the first `N` states, `P <- sym((I - K H) P (I - K H)^T + noise)` with
/// `sym(A) = (A + A^T) / 2`, as the dense product rounds it; `noise(i, j)` is `(K R K^T)[i][j]`.
pub fn joseph<const N: usize, const M: usize>(
    p: &mut Covariance,
    keep: &Keep<'_, N, M>,
    noise: impl Fn(usize, usize) -> f64,
) {
    let kp_t = transpose(&keep.times(|k| row(p, k)));
    // (I - K H) ((I - K H) P)^T = ((I - K H) P (I - K H)^T)^T
    let kpk_t = keep.times(|k| kp_t[k]);
    let updated: [[f64; N]; N] =
        core::array::from_fn(|i| core::array::from_fn(|j| kpk_t[j].0[i] + noise(i, j)));
    for i in 0..N {
        for j in 0..N {
            p[i][j] = (updated[i][j] + updated[j][i]) * 0.5;
        }
    }
}

/// `D P D` with `D = diag(scale, scale, scale, 1, ..)`: the pose's rows and columns scaled, as
/// the dense `(D P) D` rounds it.
pub fn scale_pose(p: &mut Covariance, scale: f64) {
    for (i, row) in p.iter_mut().enumerate() {
        for (j, entry) in row.iter_mut().enumerate() {
            if i < 3 {
                *entry *= scale;
            }
            if j < 3 {
                *entry *= scale;
            }
        }
    }
}
