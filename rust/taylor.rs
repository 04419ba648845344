//! The Taylor-series discretization under zero-order hold, `Phi_T^M` of seed eq. 8-11, for any
//! model of [`ControlAffineModel`] and any order `1 <= M <= MAX_ORDER`.
//!
//! With `u` and `eta` held over the sampling period (ZOH), the recursion of eq. 9,
//! `A^[1] = F`, `A^[l+1] = (dA^[l]/dx) F`, is the chain rule for the `l`-th time derivative of
//! the state along the flow of `F(., u, eta)`: `A^[l](x) = d^l x / dt^l`. Eq. 8 is the Taylor
//! polynomial of the flow, `Phi = x + sum_{l=1..M} A^[l] T^l / l!`.
//!
//! The derivatives are computed exactly by Taylor-mode automatic differentiation: with the
//! state's Taylor coefficients `x_0 = x, x_1, .., x_l` known, evaluating `F` on jets of length
//! `l + 1` gives the coefficient `F_l` of `F(x(t))`, and `x_{l+1} = F_l / (l + 1)`, i.e.
//! `A^[l+1] = (l+1)! x_{l+1}`. No finite differences, no symbolic expansion: `O(M^3)` work per
//! field operation in all, a few dozen multiplications at the default `M = 3`. Because the
//! map is generic over [`Ring`], evaluating it on [`crate::ring::Dual`] numbers gives its exact
//! Jacobians in the same pass.
//!
//! A model may instead provide its Taylor coefficients in closed form
//! ([`ControlAffineModel::taylor_coefficients`]); the skidding unicycle and the unicycle on
//! lagging wheels do (one `sin_cos` per map instead of `M`), and the tests check each closed
//! form against this recursion.

use crate::error::{check_range, Error};
use crate::jet::Jet;
use crate::model::ControlAffineModel;
use crate::ring::Ring;

/// The highest truncation order `M` offered. At `T |w| <= 1` the term of order 20 is below
/// `1e-18` of the first: beyond it a Taylor map adds nothing representable in `f64`.
pub const MAX_ORDER: usize = 20;

/// `Phi_T^M(x, u, eta)` of eq. 10 for `M = K - 1`: one sampling period `period` [s] of the
/// model under zero-order hold on `u` and `eta`, from the model's Taylor coefficients
/// ([`ControlAffineModel::taylor_coefficients`]).
pub fn taylor_map<M, R, const N: usize, const A: usize, const K: usize>(
    model: &M,
    x: &[R; N],
    u: &[R; A],
    eta: R,
    period: f64,
) -> [R; N]
where
    M: ControlAffineModel<N, A>,
    R: Ring,
{
    horner(&model.taylor_coefficients::<R, K>(x, u, eta), period)
}

/// `Phi_T^M` computed by the generic recursion ([`taylor_coefficients_by_jets`]) even for a
/// model that provides its Taylor coefficients in closed form.
pub fn taylor_map_by_jets<M, R, const N: usize, const A: usize, const K: usize>(
    model: &M,
    x: &[R; N],
    u: &[R; A],
    eta: R,
    period: f64,
) -> [R; N]
where
    M: ControlAffineModel<N, A>,
    R: Ring,
{
    horner(&taylor_coefficients_by_jets::<M, R, N, A, K>(model, x, u, eta), period)
}

/// Eq. 8 by Horner's rule: `x_0 + T (x_1 + T (x_2 + ... + T x_M))`.
#[inline]
fn horner<R: Ring, const N: usize, const K: usize>(coefficients: &[[R; N]; K], period: f64) -> [R; N] {
    let mut phi = coefficients[K - 1];
    for coefficient in coefficients[..K - 1].iter().rev() {
        for (p, &c) in phi.iter_mut().zip(coefficient) {
            *p = c + p.scale(period);
        }
    }
    phi
}

/// The Taylor coefficients `x_l = A^[l] / l!`, `l = 0 .. K-1`, of the ZOH flow of any model,
/// by the recursion of eq. 9 evaluated exactly with jets (module docs).
pub fn taylor_coefficients_by_jets<M, R, const N: usize, const A: usize, const K: usize>(
    model: &M,
    x: &[R; N],
    u: &[R; A],
    eta: R,
) -> [[R; N]; K]
where
    M: ControlAffineModel<N, A>,
    R: Ring,
{
    let mut coefficients = [[R::zero(); N]; K];
    coefficients[0] = *x;
    macro_rules! passes {
        ($($known:literal)*) => {
            $( if $known < K {
                taylor_pass::<M, R, N, A, $known>(model, &mut coefficients, u, eta);
            } )*
        };
    }
    passes!(1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20);
    coefficients
}

/// With the state's Taylor coefficients `0 .. J-1` known, the coefficient `J`:
/// `x_J = F_{J-1} / J`, where `F_{J-1}` is the last coefficient of `F(x(t))` evaluated on jets
/// of length `J`. The inputs and `eta` are constant (ZOH), so only the fields `f`, `g_i`, `H`
/// of eq. 7 are evaluated on jets and combined with `u` and `eta` in that last coefficient.
#[inline(always)]
fn taylor_pass<M, R, const N: usize, const A: usize, const J: usize>(
    model: &M,
    coefficients: &mut [[R; N]],
    u: &[R; A],
    eta: R,
) where
    M: ControlAffineModel<N, A>,
    R: Ring,
{
    let x_jet: [Jet<R, J>; N] =
        core::array::from_fn(|i| Jet { c: core::array::from_fn(|j| coefficients[j][i]) });
    let fields = model.fields(&x_jet);
    let last = J - 1;
    let inv = 1.0 / J as f64;
    for i in 0..N {
        let mut f = fields.drift[i].c[last] + fields.disturbance[i].c[last] * eta;
        for (g, &ua) in fields.inputs.iter().zip(u) {
            f = f + g[i].c[last] * ua;
        }
        coefficients[J][i] = f.scale(inv);
    }
}

/// `Ok(map::<M, R, N, A, { order + 1 }> as FnType)` for the `order` asked (`1..=MAX_ORDER`),
/// else the order's error: the one list of the orders the maps are built for.
macro_rules! map_of_order {
    ($order:expr, $map:ident, $fn_type:ty) => {
        map_of_order!(@arms $order, $map, $fn_type, 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20)
    };
    (@arms $order:expr, $map:ident, $fn_type:ty, $($m:literal)*) => {
        match $order {
            $( $m => Ok($map::<M, R, N, A, { $m + 1 }> as $fn_type), )*
            _ => Err(order_error($order)),
        }
    };
}

/// A [`taylor_map`] with its order fixed, chosen at run time by [`taylor_map_of_order`].
pub type TaylorMapFn<M, R, const N: usize, const A: usize> = fn(&M, &[R; N], &[R; A], R, f64) -> [R; N];

/// The Taylor map of truncation order `order` (`1..=MAX_ORDER`), as a function pointer, so a
/// controller picks its order once and then runs a fully unrolled map.
pub fn taylor_map_of_order<M, R, const N: usize, const A: usize>(
    order: usize,
) -> Result<TaylorMapFn<M, R, N, A>, Error>
where
    M: ControlAffineModel<N, A>,
    R: Ring,
{
    map_of_order!(order, taylor_map, TaylorMapFn<M, R, N, A>)
}

/// `substeps` maps [`taylor_map`] over `period / substeps` each, one after the other: eq. 8-11
/// over the shorter period, composed (`Phi_T = Phi_h o .. o Phi_h`, `h = T / n`), in one call.
pub fn composed_taylor_map<M, R, const N: usize, const A: usize, const K: usize>(
    model: &M,
    x: &[R; N],
    u: &[R; A],
    eta: R,
    period: f64,
    substeps: usize,
) -> [R; N]
where
    M: ControlAffineModel<N, A>,
    R: Ring,
{
    let h = period / substeps as f64;
    (0..substeps).fold(*x, |state, _| taylor_map::<M, R, N, A, K>(model, &state, u, eta, h))
}

/// A [`composed_taylor_map`] with its order fixed, chosen at run time by
/// [`composed_taylor_map_of_order`].
pub type ComposedMapFn<M, R, const N: usize, const A: usize> =
    fn(&M, &[R; N], &[R; A], R, f64, usize) -> [R; N];

/// As [`taylor_map_of_order`], for [`composed_taylor_map`].
pub fn composed_taylor_map_of_order<M, R, const N: usize, const A: usize>(
    order: usize,
) -> Result<ComposedMapFn<M, R, N, A>, Error>
where
    M: ControlAffineModel<N, A>,
    R: Ring,
{
    map_of_order!(order, composed_taylor_map, ComposedMapFn<M, R, N, A>)
}

/// As [`taylor_map_of_order`], for [`taylor_map_by_jets`].
pub fn taylor_map_by_jets_of_order<M, R, const N: usize, const A: usize>(
    order: usize,
) -> Result<TaylorMapFn<M, R, N, A>, Error>
where
    M: ControlAffineModel<N, A>,
    R: Ring,
{
    map_of_order!(order, taylor_map_by_jets, TaylorMapFn<M, R, N, A>)
}

fn order_error(order: usize) -> Error {
    Error::OutOfRange { name: "order", value: order as f64, expected: "an integer 1 <= order <= 20" }
}

/// Checks a sampling period `T` [s]: finite and positive.
pub fn check_period(period: f64) -> Result<(), Error> {
    check_range("T", period, "a sampling period T > 0 [s]", |t| t > 0.0)
}

/// `Phi_T^M(x, u, eta)` with the order chosen at run time; validates `period` and `order`.
pub fn taylor_step<M, const N: usize, const A: usize>(
    model: &M,
    x: &[f64; N],
    u: &[f64; A],
    eta: f64,
    period: f64,
    order: usize,
) -> Result<[f64; N], Error>
where
    M: ControlAffineModel<N, A>,
{
    check_period(period)?;
    let map = taylor_map_of_order::<M, f64, N, A>(order)?;
    Ok(map(model, x, u, eta, period))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{ActuatedUnicycle, SkidAugmentedUnicycle, SkiddingUnicycle};
    use crate::plant::exact_unicycle_step;
    use crate::ring::{Dual, Dual2};

    /// The closed form of `Phi_T^M` for eq. 6: with `z = x + i y`, `zdot = (v - i eta) e^{i th}`
    /// and `th = th0 + w t`, so `A^[l]_z = (v - i eta) (i w)^{l-1} e^{i th0}` and `A^[l]_th = 0`
    /// for `l >= 2`.
    fn closed_form(x: &[f64; 3], u: &[f64; 2], eta: f64, t: f64, order: usize) -> [f64; 3] {
        let (v, w) = (u[0], u[1]);
        // S = sum_{l=1..M} (i w)^{l-1} T^l / l!
        let (mut term_re, mut term_im) = (t, 0.0);
        let (mut s_re, mut s_im) = (0.0, 0.0);
        for l in 1..=order {
            s_re += term_re;
            s_im += term_im;
            // term *= (i w) T / (l + 1)
            let k = w * t / (l + 1) as f64;
            (term_re, term_im) = (-term_im * k, term_re * k);
        }
        // (v - i eta) e^{i th} S
        let (st, ct) = x[2].sin_cos();
        let (a_re, a_im) = (v * ct + eta * st, v * st - eta * ct);
        [x[0] + a_re * s_re - a_im * s_im, x[1] + a_re * s_im + a_im * s_re, x[2] + w * t]
    }

    #[test]
    fn eq6_taylor_map_matches_closed_form_to_1e_12_for_every_order() {
        let cases = [
            ([0.0, 0.0, 0.5], [0.4, 0.3], 0.0, 0.1),
            ([1.3, -0.7, -2.9], [1.0, -3.0], 0.08, 0.1),
            ([-4.0, 2.5, 3.1], [-0.6, 2.2], -0.05, 0.5),
            ([0.2, 0.1, 0.0], [0.9, 0.0], 0.03, 0.02),
        ];
        for (x, u, eta, t) in cases {
            for order in 1..=MAX_ORDER {
                let reference = closed_form(&x, &u, eta, t, order);
                let provided = taylor_step(&SkiddingUnicycle, &x, &u, eta, t, order).unwrap();
                let by_jets = taylor_map_by_jets_of_order::<SkiddingUnicycle, f64, 3, 2>(order).unwrap()(
                    &SkiddingUnicycle,
                    &x,
                    &u,
                    eta,
                    t,
                );
                for i in 0..3 {
                    for (name, phi) in [("closed form", provided), ("jets", by_jets)] {
                        assert!(
                            (phi[i] - reference[i]).abs() < 1e-12,
                            "{name}, order {order}, component {i}: {} vs {}",
                            phi[i],
                            reference[i]
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn taylor_map_approaches_the_exact_zoh_solution_as_order_grows() {
        let (x, u, eta, t) = ([0.5, -0.2, 1.0], [0.8, 2.5], 0.06, 0.2);
        let exact = exact_unicycle_step(&x, &u, eta, t);
        let mut previous = f64::INFINITY;
        for order in 1..=12 {
            let phi = taylor_step(&SkiddingUnicycle, &x, &u, eta, t, order).unwrap();
            let error = (0..3).map(|i| (phi[i] - exact[i]).abs()).fold(0.0, f64::max);
            assert!(error <= previous, "order {order}: error {error} grew from {previous}");
            previous = error;
        }
        assert!(previous < 1e-13, "order 12 error {previous}");
    }

    #[test]
    fn order_one_is_euler() {
        let (x, u, eta, t) = ([0.1, 0.2, 0.3], [0.5, 0.4], 0.02, 0.1);
        let phi = taylor_step(&SkiddingUnicycle, &x, &u, eta, t, 1).unwrap();
        let f = SkiddingUnicycle.vector_field(&x, &u, eta);
        for i in 0..3 {
            assert!((phi[i] - (x[i] + t * f[i])).abs() < 1e-15);
        }
    }

    #[test]
    fn closed_form_and_jet_recursion_agree_on_the_jacobian() {
        let (x, u, eta, t) = ([0.1, 0.2, 0.9], [0.5, -1.4], 0.03, 0.1);
        let xd: [Dual<5>; 3] = core::array::from_fn(|i| Dual::variable(x[i], i));
        let ud = [Dual::variable(u[0], 3), Dual::variable(u[1], 4)];
        for order in 1..=8 {
            let a = taylor_map_of_order::<SkiddingUnicycle, Dual<5>, 3, 2>(order).unwrap()(
                &SkiddingUnicycle,
                &xd,
                &ud,
                Dual::constant(eta),
                t,
            );
            let b = taylor_map_by_jets_of_order::<SkiddingUnicycle, Dual<5>, 3, 2>(order).unwrap()(
                &SkiddingUnicycle,
                &xd,
                &ud,
                Dual::constant(eta),
                t,
            );
            for i in 0..3 {
                for j in 0..5 {
                    assert!((a[i].eps[j] - b[i].eps[j]).abs() < 1e-13, "order {order} d{i}/d{j}");
                }
            }
        }
    }

    #[test]
    fn augmented_model_closed_form_matches_the_jet_recursion() {
        let x = [0.3, -1.2, 2.1, 0.05, -0.02, 0.01];
        let xd: [Dual<6>; 6] = core::array::from_fn(|i| Dual::variable(x[i], i));
        let u = [0.7, -0.4].map(Dual::<6>::constant);
        for order in 1..=10 {
            let a = taylor_map_of_order::<SkidAugmentedUnicycle, Dual<6>, 6, 2>(order).unwrap()(
                &SkidAugmentedUnicycle,
                &xd,
                &u,
                Dual::constant(0.0),
                0.2,
            );
            let b = taylor_map_by_jets_of_order::<SkidAugmentedUnicycle, Dual<6>, 6, 2>(order).unwrap()(
                &SkidAugmentedUnicycle,
                &xd,
                &u,
                Dual::constant(0.0),
                0.2,
            );
            for i in 0..6 {
                assert!((a[i].re - b[i].re).abs() < 1e-13, "order {order} state {i}");
                for j in 0..6 {
                    assert!((a[i].eps[j] - b[i].eps[j]).abs() < 1e-12, "order {order} d{i}/d{j}");
                }
            }
        }
    }

    /// The map of `order` from the model's Taylor coefficients and by the jet recursion.
    fn closed_form_and_jets<M, R, const N: usize>(
        model: &M,
        order: usize,
        x: &[R; N],
        u: &[R; 2],
        eta: R,
        period: f64,
    ) -> ([R; N], [R; N])
    where
        M: ControlAffineModel<N, 2>,
        R: Ring,
    {
        let closed = taylor_map_of_order::<M, R, N, 2>(order).unwrap()(model, x, u, eta, period);
        let jets = taylor_map_by_jets_of_order::<M, R, N, 2>(order).unwrap()(model, x, u, eta, period);
        (closed, jets)
    }

    #[test]
    fn lagged_model_closed_form_matches_the_jet_recursion() {
        // wheels lagging 60 ms over a substep of 25 ms, speeds far from the command, a skid
        let model = ActuatedUnicycle { tau: 0.06 };
        let (x, u, eta, h) = ([0.3, -1.2, 2.1, 0.35, -0.8], [0.9, 1.7], 0.04, 0.025);
        let xd: [Dual<7>; 5] = core::array::from_fn(|i| Dual::variable(x[i], i));
        let ud = [Dual::variable(u[0], 5), Dual::variable(u[1], 6)];
        let u2 = [Dual2::variable(u[0], 0), Dual2::variable(u[1], 1)];
        let x2 = x.map(Dual2::constant);
        for order in 1..=12 {
            let (a, b) = closed_form_and_jets(&model, order, &xd, &ud, Dual::constant(eta), h);
            let (a2, b2) = closed_form_and_jets(&model, order, &x2, &u2, Dual2::constant(eta), h);
            for i in 0..5 {
                assert!((a[i].re - b[i].re).abs() < 1e-13, "order {order} state {i}");
                for j in 0..7 {
                    assert!((a[i].eps[j] - b[i].eps[j]).abs() < 1e-12, "order {order} d{i}/d{j}");
                }
                for (j, k) in [(0, 0), (0, 1), (1, 1)] {
                    let (closed, jets) = (a2[i].hess[j][k], b2[i].hess[j][k]);
                    assert!((closed - jets).abs() < 1e-12, "order {order} d2 {i}/d{j}d{k}");
                }
            }
        }
    }

    #[test]
    fn augmented_model_closed_form_jacobian_matches_automatic_differentiation() {
        let x = [0.3, -1.2, 2.1, 0.05, -0.02, 0.01];
        let xd: [Dual<6>; 6] = core::array::from_fn(|i| Dual::variable(x[i], i));
        let u = [0.7, -0.4];
        let ud = u.map(Dual::<6>::constant);
        for order in 1..=10 {
            let ad = taylor_map_of_order::<SkidAugmentedUnicycle, Dual<6>, 6, 2>(order).unwrap()(
                &SkidAugmentedUnicycle,
                &xd,
                &ud,
                Dual::constant(0.0),
                0.2,
            );
            let (next, jacobian) = SkidAugmentedUnicycle.step_with_jacobian(&x, &u, 0.2, order);
            for i in 0..6 {
                assert!((next[i] - ad[i].re).abs() < 1e-14, "order {order} state {i}");
                for (j, (exact, by_jets)) in jacobian[i].iter().zip(&ad[i].eps).enumerate() {
                    assert!((exact - by_jets).abs() < 1e-13, "order {order} d{i}/d{j}");
                }
            }
        }
    }

    #[test]
    fn dual_jacobian_matches_central_differences() {
        let (x, u, eta, t) = ([0.1, 0.2, 0.9], [0.5, -1.4], 0.03, 0.1);
        let map = taylor_map_of_order::<SkiddingUnicycle, Dual<2>, 3, 2>(4).unwrap();
        let xd = x.map(Dual::constant);
        let ud = [Dual::variable(u[0], 0), Dual::variable(u[1], 1)];
        let phi = map(&SkiddingUnicycle, &xd, &ud, Dual::constant(eta), t);
        let h = 1e-6;
        for j in 0..2 {
            let (mut up, mut dn) = (u, u);
            up[j] += h;
            dn[j] -= h;
            let fp = taylor_step(&SkiddingUnicycle, &x, &up, eta, t, 4).unwrap();
            let fm = taylor_step(&SkiddingUnicycle, &x, &dn, eta, t, 4).unwrap();
            for i in 0..3 {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                assert!((phi[i].eps[j] - fd).abs() < 1e-8, "d phi_{i} / d u_{j}");
            }
        }
    }

    #[test]
    fn augmented_model_with_zero_rate_equals_eq6() {
        let x6 = [0.3, -1.2, 2.1, 0.05, 0.0, 0.0];
        let phi6 = taylor_step(&SkidAugmentedUnicycle, &x6, &[0.7, -0.4], 0.0, 0.1, 5).unwrap();
        let phi3 = taylor_step(&SkiddingUnicycle, &[0.3, -1.2, 2.1], &[0.7, -0.4], 0.05, 0.1, 5).unwrap();
        for i in 0..3 {
            assert!((phi6[i] - phi3[i]).abs() < 1e-15);
        }
        assert_eq!(phi6[3], 0.05);
    }

    #[test]
    fn bad_order_and_period_are_named() {
        let e = taylor_step(&SkiddingUnicycle, &[0.0; 3], &[0.0; 2], 0.0, 0.1, 0).unwrap_err();
        assert!(e.to_string().starts_with("order = 0"));
        let e = taylor_step(&SkiddingUnicycle, &[0.0; 3], &[0.0; 2], 0.0, 0.1, 21).unwrap_err();
        assert!(e.to_string().starts_with("order = 21"));
        let e = taylor_step(&SkiddingUnicycle, &[0.0; 3], &[0.0; 2], 0.0, -0.1, 3).unwrap_err();
        assert!(e.to_string().starts_with("T = -0.1"));
    }
}
