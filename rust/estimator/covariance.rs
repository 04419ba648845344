//! The skid estimator's covariance algebra by the structure of its matrices.
//!
//! The transition's Jacobian `F` is the identity but for the position's rows (the Taylor
//! map's derivatives by the heading, the skid chain, the odometry's scale error and the gyro's
//! bias), the skid chain's upper triangular block and the heading's derivative by the gyro's
//! bias; a correction's `I - K H` is the identity but for the measured columns. Each product
//! below sums only the terms that are not exact zeros, in the order of the dense product
//! (ascending inner index, as nalgebra's `gemm` adds them): the results are those of the dense
//! `9 x 9` algebra to the last bit, at a fraction of its work. A product `A B` is taken a row
//! at a time, row `i` the sum of the rows of `B` weighted by row `i` of `A`, and `B A^T` as the
//! transpose of `A B^T`.
//!
//! The dense order is that of the state `[x_H, y_H, theta, eta, eta_rate, eta_accel, b_g, b_a,
//! s]` ([`dense_rank`]); the states are kept with the scale error before the biases, so that
//! the states in play are a prefix. `N` is their number. While the IMU's biases are uncoupled
//! from the rest (no IMU configured, or none of its samples fused yet) their rows and columns
//! of `P` are zero but for the diagonal, which only gains the biases' random walk: the first
//! `N = 7` states carry the filter. After the first sample, `N = 9`.

use core::ops::{Add, Mul};

use super::{ACCEL_BIAS, GYRO_BIAS, ODOMETRY_SCALE, STATES};

/// The covariance `P`, row-major: `p[i][j]`.
pub type Covariance = [[f64; STATES]; STATES];

/// The first skid state (`eta`; then `eta_rate`, `eta_accel`).
const SKID: usize = 3;

/// The place of the state `k` in the dense order, `[x_H, y_H, theta, eta, eta_rate,
/// eta_accel, b_g, b_a, s]`: its index there.
pub const fn dense_rank(k: usize) -> usize {
    match k {
        ODOMETRY_SCALE => STATES - 1,
        GYRO_BIAS | ACCEL_BIAS => k - 1,
        _ => k,
    }
}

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
    /// The rows of `x_H` and `y_H` at the columns `theta`, `eta`, `eta_rate`, `eta_accel`
    /// (their own diagonal is 1, the other position's column 0).
    pub position: [[f64; 4]; 2],
    /// The rows of `x_H` and `y_H` at the column `b_g`: 0 but with the gyro as the yaw rate.
    pub position_by_gyro_bias: [f64; 2],
    /// The rows of `x_H` and `y_H` at the column `s`.
    pub position_by_scale: [f64; 2],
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
        // the position's columns in the dense order: theta .. eta_accel, b_g when in play, s
        for (i, row) in self.position.iter().enumerate() {
            let mut sum = x(i);
            for (m, &f) in row.iter().enumerate() {
                sum = sum + f * x(2 + m);
            }
            if N > GYRO_BIAS {
                sum = sum + self.position_by_gyro_bias[i] * x(GYRO_BIAS);
            }
            out[i] = sum + self.position_by_scale[i] * x(ODOMETRY_SCALE);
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

/// The process noise `Q` of one period by its blocks: the pose's, the skid chain's, and the
/// random walks of the odometry's scale error and of the biases (the rest is zero).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ProcessNoise {
    /// Rows and columns `x_H`, `y_H`, `theta`.
    pub pose: [[f64; 3]; 3],
    /// Rows and columns `eta`, `eta_rate`, `eta_accel`.
    pub skid: [[f64; 3]; 3],
    /// The diagonal at `s`.
    pub scale: f64,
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
    p[ODOMETRY_SCALE][ODOMETRY_SCALE] += q.scale;
    p[GYRO_BIAS][GYRO_BIAS] += q.biases[0];
    p[ACCEL_BIAS][ACCEL_BIAS] += q.biases[1];
}

/// `I - K H` of a correction by its measured `columns`: row `i` is the identity's less
/// `kh[i][m]` (the entries of `K H`) at `columns[m]`, which ascend in the dense order
/// ([`dense_rank`]).
#[derive(Clone, Copy, Debug)]
pub struct Keep<'a, const N: usize, const M: usize> {
    /// The states the measurement sees, ascending in the dense order.
    pub columns: &'a [usize; M],
    /// `(K H)[i][columns[m]]`.
    pub kh: &'a [[f64; M]; N],
}

impl<const N: usize, const M: usize> Keep<'_, N, M> {
    /// The rows of `(I - K H) X`, `x(k)` row `k` of `X`: row `i` sums the rows `k` where
    /// `keep[i][k]` is not an exact zero, in the dense order.
    #[inline(always)]
    fn times(&self, x: impl Fn(usize) -> Row<N>) -> [Row<N>; N] {
        core::array::from_fn(|i| {
            let mut sum = Row([0.0; N]);
            let mut own = false;
            for (m, &k) in self.columns.iter().enumerate() {
                if !own && dense_rank(i) < dense_rank(k) {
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

/// Whether the fading scales the state `k`: the pose and the odometry's scale error.
const fn faded(k: usize) -> bool {
    k < 3 || k == ODOMETRY_SCALE
}

/// `D P D` with `D` the identity but `scale` at the pose and the odometry's scale error: their
/// rows and columns scaled, as the dense `(D P) D` rounds it.
pub fn scale_pose_and_scale(p: &mut Covariance, scale: f64) {
    for (i, row) in p.iter_mut().enumerate() {
        for (j, entry) in row.iter_mut().enumerate() {
            if faded(i) {
                *entry *= scale;
            }
            if faded(j) {
                *entry *= scale;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::SMatrix;

    use super::*;
    use crate::estimator::UNCOUPLED;

    type Dense = SMatrix<f64, STATES, STATES>;

    /// Uniform numbers in [-1, 1) from a linear congruential generator.
    struct Draws(u64);
    impl Draws {
        fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        }
    }

    /// A covariance `A A^T + I / 10`; with the biases uncoupled, their rows and columns zero
    /// but for the diagonal.
    fn covariance(draws: &mut Draws, coupled: bool) -> Covariance {
        let a = Dense::from_fn(|_, _| draws.next());
        let mut p = a * a.transpose() + Dense::identity() * 0.1;
        if !coupled {
            for i in 0..STATES {
                for j in UNCOUPLED..STATES {
                    if i != j {
                        p[(i, j)] = 0.0;
                        p[(j, i)] = 0.0;
                    }
                }
            }
        }
        core::array::from_fn(|i| core::array::from_fn(|j| p[(i, j)]))
    }

    /// The entry `(i, j)` of the states' layout in a matrix of the dense order.
    fn at(i: usize, j: usize) -> (usize, usize) {
        (dense_rank(i), dense_rank(j))
    }

    /// `p` in the dense order.
    fn dense(p: &Covariance) -> Dense {
        let mut d = Dense::zeros();
        for (i, row) in p.iter().enumerate() {
            for (j, &entry) in row.iter().enumerate() {
                d[at(i, j)] = entry;
            }
        }
        d
    }

    #[test]
    fn the_dense_order_is_a_permutation() {
        let mut seen = [false; STATES];
        for k in 0..STATES {
            seen[dense_rank(k)] = true;
        }
        assert!(seen.iter().all(|&s| s));
        assert_eq!(dense_rank(ODOMETRY_SCALE), STATES - 1);
        // the states in play before an IMU sample are a prefix
        let in_play = |k: usize| k < UNCOUPLED;
        assert!(in_play(ODOMETRY_SCALE) && !in_play(GYRO_BIAS) && !in_play(ACCEL_BIAS));
    }

    /// `structured` (the states' layout) equals `dense` (the dense order) entry by entry.
    fn assert_bitwise(structured: &Covariance, dense: &Dense) {
        for i in 0..STATES {
            for j in 0..STATES {
                // equal as numbers (an exact zero may differ in its sign)
                assert!(
                    structured[i][j] == dense[at(i, j)],
                    "({i}, {j}): {} vs {}",
                    structured[i][j],
                    dense[at(i, j)]
                );
            }
        }
    }

    #[test]
    fn propagate_is_the_dense_product_to_the_last_bit() {
        let mut draws = Draws(5);
        for coupled in [false, true] {
            for _ in 0..50 {
                let mut p = covariance(&mut draws, coupled);
                let f = Transition {
                    position: core::array::from_fn(|_| core::array::from_fn(|_| draws.next())),
                    position_by_gyro_bias: core::array::from_fn(|_| if coupled { draws.next() } else { 0.0 }),
                    position_by_scale: [draws.next(), draws.next()],
                    heading_by_gyro_bias: if coupled { draws.next() } else { 0.0 },
                    skid: [[1.0, draws.next(), draws.next()], [0.0, 1.0, draws.next()], [0.0, 0.0, 1.0]],
                };
                let q = ProcessNoise {
                    pose: core::array::from_fn(|_| core::array::from_fn(|_| draws.next())),
                    skid: core::array::from_fn(|_| core::array::from_fn(|_| draws.next())),
                    scale: draws.next(),
                    biases: [draws.next(), draws.next()],
                };
                let mut f_dense = Dense::identity();
                let mut q_dense = Dense::zeros();
                for r in 0..2 {
                    for m in 0..4 {
                        f_dense[at(r, 2 + m)] = f.position[r][m];
                    }
                    f_dense[at(r, GYRO_BIAS)] = f.position_by_gyro_bias[r];
                    f_dense[at(r, ODOMETRY_SCALE)] = f.position_by_scale[r];
                }
                f_dense[at(2, GYRO_BIAS)] = f.heading_by_gyro_bias;
                for r in 0..3 {
                    for c in 0..3 {
                        f_dense[at(SKID + r, SKID + c)] = f.skid[r][c];
                        q_dense[at(r, c)] = q.pose[r][c];
                        q_dense[at(SKID + r, SKID + c)] = q.skid[r][c];
                    }
                }
                q_dense[at(ODOMETRY_SCALE, ODOMETRY_SCALE)] = q.scale;
                q_dense[at(GYRO_BIAS, GYRO_BIAS)] = q.biases[0];
                q_dense[at(ACCEL_BIAS, ACCEL_BIAS)] = q.biases[1];
                let expected = f_dense * dense(&p) * f_dense.transpose() + q_dense;
                if coupled {
                    propagate::<STATES>(&mut p, &f, &q);
                } else {
                    propagate::<UNCOUPLED>(&mut p, &f, &q);
                }
                assert_bitwise(&p, &expected);
            }
        }
    }

    /// The dense Joseph form of the estimator before this module, `keep P keep^T + noise`,
    /// symmetrised.
    fn dense_joseph(p: &Covariance, keep: &Dense, noise: &Dense) -> Dense {
        let updated = keep * dense(p) * keep.transpose() + noise;
        (updated + updated.transpose()) * 0.5
    }

    #[test]
    fn joseph_is_the_dense_form_to_the_last_bit() {
        let mut draws = Draws(11);
        for coupled in [false, true] {
            for _ in 0..50 {
                // the pose's fix (rows 0, 1, 2) and the heading alone (row 2)
                let p = covariance(&mut draws, coupled);
                let gain = Dense::from_fn(|i, _| if coupled || i < UNCOUPLED { draws.next() } else { 0.0 });
                let variance = [draws.next().abs(), draws.next().abs(), draws.next().abs()];
                for rows in [&[0, 1, 2][..], &[2][..]] {
                    let mut keep = Dense::identity();
                    let mut noise = Dense::zeros();
                    for (m, &row) in rows.iter().enumerate() {
                        for i in 0..STATES {
                            keep[at(i, row)] -= gain[(i, m)];
                            for j in 0..STATES {
                                noise[at(i, j)] += gain[(i, m)] * variance[m] * gain[(j, m)];
                            }
                        }
                    }
                    let expected = dense_joseph(&p, &keep, &noise);
                    let mut structured = p;
                    let noise_of = |i: usize, j: usize| noise[at(i, j)];
                    match (rows.len(), coupled) {
                        (3, true) => {
                            let kh: [[f64; 3]; STATES] =
                                core::array::from_fn(|i| core::array::from_fn(|m| gain[(i, m)]));
                            joseph(&mut structured, &Keep { columns: &[0, 1, 2], kh: &kh }, noise_of);
                        }
                        (3, false) => {
                            let kh: [[f64; 3]; UNCOUPLED] =
                                core::array::from_fn(|i| core::array::from_fn(|m| gain[(i, m)]));
                            joseph(&mut structured, &Keep { columns: &[0, 1, 2], kh: &kh }, noise_of);
                        }
                        (_, true) => {
                            let kh: [[f64; 1]; STATES] = core::array::from_fn(|i| [gain[(i, 0)]]);
                            joseph(&mut structured, &Keep { columns: &[2], kh: &kh }, noise_of);
                        }
                        (_, false) => {
                            let kh: [[f64; 1]; UNCOUPLED] = core::array::from_fn(|i| [gain[(i, 0)]]);
                            joseph(&mut structured, &Keep { columns: &[2], kh: &kh }, noise_of);
                        }
                    }
                    assert_bitwise(&structured, &expected);
                }
                // the accelerometer: H at eta_rate, eta_accel and the accelerometer's bias
                if coupled {
                    let h = [-1.0, 0.05, 1.0];
                    let columns = [4, 5, ACCEL_BIAS];
                    let g: [f64; STATES] = core::array::from_fn(|_| draws.next());
                    let mut h_dense = SMatrix::<f64, STATES, 1>::zeros();
                    let mut g_dense = SMatrix::<f64, STATES, 1>::zeros();
                    for (m, &k) in columns.iter().enumerate() {
                        h_dense[dense_rank(k)] = h[m];
                    }
                    for (i, &gi) in g.iter().enumerate() {
                        g_dense[dense_rank(i)] = gi;
                    }
                    let keep = Dense::identity() - g_dense * h_dense.transpose();
                    let noise = g_dense * g_dense.transpose() * variance[0];
                    let expected = dense_joseph(&p, &keep, &noise);
                    let kh: [[f64; 3]; STATES] = g.map(|gi| h.map(|hk| gi * hk));
                    let mut structured = p;
                    joseph(&mut structured, &Keep { columns: &columns, kh: &kh }, |i, j| {
                        g[i] * g[j] * variance[0]
                    });
                    assert_bitwise(&structured, &expected);
                }
            }
        }
    }

    #[test]
    fn scaling_the_pose_and_the_scale_is_the_dense_product_to_the_last_bit() {
        let mut draws = Draws(3);
        let mut p = covariance(&mut draws, true);
        // the pose and the scale error (the last state in the dense order)
        let d = Dense::from_diagonal(&SMatrix::<f64, STATES, 1>::from_fn(|a, _| {
            if a < 3 || a == STATES - 1 {
                1.7
            } else {
                1.0
            }
        }));
        let expected = d * dense(&p) * d;
        scale_pose_and_scale(&mut p, 1.7);
        assert_bitwise(&p, &expected);
    }
}
