"""Self-checks of the estimator's NumPy reference (tests/reference_estimator.py) against closed
forms, without the compiled core."""

from __future__ import annotations

import math

import numpy as np
import reference_estimator as ref
from hypothesis import given, settings
from hypothesis import strategies as st
from reference import zoh_exact
from scipy.integrate import solve_ivp
from scipy.linalg import expm
from strategies import controls, estimator_cases, far_fix, periods, reals, states

CI = settings(max_examples=150, deadline=None)

skids = st.tuples(reals(-0.5, 0.5), reals(-2.0, 2.0), reals(-5.0, 5.0)).map(np.array)
augmented = st.tuples(states, skids).map(np.concatenate)


def _scale(z, u, T) -> float:
    """Size of the map's increment: a bound on the sum of eq. 8 plus the state."""
    v, w = u
    skid = abs(z[3]) + abs(z[4]) * T + abs(z[5]) * T**2
    return 1.0 + np.max(np.abs(z)) + (abs(v) + skid + abs(w)) * T * math.exp(abs(w) * T)


@CI
@given(augmented, controls, periods, st.integers(1, 8))
def test_closed_form_equals_the_recursion_of_eq9(z, u, T, order):
    """The Cauchy product of a(t) E(t) (ESTIMATOR "Prediction") is eq. 8 with A^[l] from the
    literal recursion of eq. 9 on the augmented state, order by order."""
    recursion, _ = ref.taylor_map(z, u, T, order)
    closed = ref.closed_form_map(z, u, T, order)
    assert np.max(np.abs(recursion - closed)) <= 1e-12 * _scale(z, u, T)


@CI
@given(augmented, controls, periods, st.integers(1, 6))
def test_jacobian_is_the_derivative_of_the_map(z, u, T, order):
    """SymPy's dPhi/dz against central differences of Phi (step 1e-6, error O(h^2))."""
    _, F = ref.taylor_map(z, u, T, order)
    numeric = ref.central_difference_jacobian(
        lambda s: ref.taylor_map(s, u, T, order)[0], np.array(z, dtype=float), 1e-6
    )
    np.testing.assert_allclose(F, numeric, rtol=0, atol=1e-7 * _scale(z, u, T))


@CI
@given(states, reals(-2.0, 2.0), periods, st.integers(1, 6))
def test_without_skid_or_turn_the_map_is_a_straight_line(state, v, T, order):
    """eta = eta_rate = eta_accel = 0 and w = 0: every order moves H by v T along its heading."""
    z = np.array([*state, 0.0, 0.0, 0.0])
    nxt, _ = ref.taylor_map(z, (v, 0.0), T, order)
    line = state + v * T * np.array([math.cos(state[2]), math.sin(state[2]), 0.0])
    np.testing.assert_allclose(nxt[:3], line, rtol=0, atol=1e-14 * _scale(z, (v, 0.0), T))
    assert np.array_equal(nxt[3:], np.zeros(3))


#: Controls whose turn over a period (|w| T <= 0.5) keeps order 12 at rounding level.
gentle_controls = st.tuples(reals(-2.0, 2.0), reals(-1.0, 1.0)).map(np.array)
HIGH_ORDER = 12


@CI
@given(states, gentle_controls, reals(-0.5, 0.5), periods)
def test_constant_skid_at_high_order_is_the_exact_step(state, u, eta, T):
    """A constant skid (no rate, no acceleration): order 12 is the exact solution of eq. 6."""
    z = np.array([*state, eta, 0.0, 0.0])
    nxt, _ = ref.taylor_map(z, u, T, HIGH_ORDER)
    exact = zoh_exact(state, u, eta, T)
    np.testing.assert_allclose(nxt[:3], exact, rtol=0, atol=1e-13 * _scale(z, u, T))
    assert nxt[3] == eta


@CI
@given(augmented, gentle_controls, periods)
def test_varying_skid_at_high_order_is_the_flow(z, u, T):
    """A skid with a rate and an acceleration: order 12 is the flow of the augmented model."""
    nxt, _ = ref.taylor_map(z, u, T, HIGH_ORDER)
    flow = solve_ivp(
        lambda _, s: ref.augmented_rhs(s, u), (0.0, T), z, method="DOP853", rtol=1e-13, atol=1e-13
    ).y[:, -1]
    np.testing.assert_allclose(nxt, flow, rtol=0, atol=1e-10 * _scale(z, u, T))


@settings(max_examples=40, deadline=None)
@given(periods, reals(0.0, 0.05), reals(0.0, 0.05), reals(0.0, 0.05))
def test_skid_process_noise_is_integrated_white_noise(T, q_eta, q_r, q_j):
    """Q_skid = int_0^T e^{A s} G G^T e^{A^T s} ds for the chain eta' = rate, rate' = accel,
    accel' = 0 with white noise of densities (q_eta, q_r, q_j) on (eta, rate, accel)."""
    cfg = ref.EstimatorConfig(T=T, eta_noise=q_eta, eta_rate_noise=q_r, eta_jerk_noise=q_j)
    A = np.diag([1.0, 1.0], k=1)
    GG = np.diag([q_eta**2, q_r**2, q_j**2])
    # the integrand is a polynomial of degree 4 in s: Gauss-Legendre with 3 nodes is exact
    nodes, weights = np.polynomial.legendre.leggauss(3)
    integral = sum(
        w * T / 2 * expm(A * s) @ GG @ expm(A * s).T
        for s, w in zip(T / 2 * (nodes + 1), weights, strict=True)
    )
    np.testing.assert_allclose(ref.skid_process_noise(cfg), integral, rtol=1e-12, atol=1e-20)


def _noise_run(sigma_p, sigma_h, slip, steps=5000, T=0.1, seed=7):
    """A noise floor fed a robot on a gentle circle, its fixes with white noise and its
    odometry's speed with white slip of std ``slip`` [m/s]; the learned values per step."""
    rng = np.random.default_rng(seed)
    floor, truth, u = ref.NoiseFloor(T), np.array([0.0, 0.0, 0.3]), np.array([0.2, 0.05])
    noise, learned, odometry = np.array([sigma_p, sigma_p, sigma_h]), [], None
    for _ in range(steps):
        floor.update(truth + noise * rng.standard_normal(3), odometry)
        learned.append((floor.position_noise(), floor.heading_noise(), floor.slip_squares()[0]))
        odometry = u + np.array([slip * rng.standard_normal(), 0.0])
        truth = zoh_exact(truth, u, 0.0, T)
    return np.array(learned[1000:])


def test_learned_noise_approaches_the_true_sigma():
    """White noise on the fixes, exact odometry: the learned sigma_p and sigma_h, averaged over
    the run, are the true ones within 3 % (E|second difference| = sigma sqrt(12 / pi))."""
    sigma_p, sigma_h = 0.004, math.radians(0.5)
    learned = _noise_run(sigma_p, sigma_h, slip=0.0)
    assert abs(learned[:, 0].mean() / sigma_p - 1.0) < 0.03
    assert abs(learned[:, 1].mean() / sigma_h - 1.0) < 0.03


def test_slip_squares_hold_the_measurement_noise_and_the_slip():
    """The along-track mean square is 2 sigma_p^2 (two fixes) plus the slip's (slip T)^2, so
    S_along - 2 sigma_p^2, the filter's along-track process noise, is the slip's variance."""
    sigma_p, slip, T = 0.002, 0.03, 0.1
    learned = _noise_run(sigma_p, 0.0, slip=slip, T=T, steps=40000)
    # a statistical mean: over seeds 1, 2, 3, 7 it lands within 1.5 % of the slip's share
    assert abs((learned[:, 2].mean() - 2 * sigma_p**2) / (slip * T) ** 2 - 1.0) < 0.05


def test_first_priors_until_five_residual_pairs():
    """0.002 m and 0.2 deg until five pairs of residuals (seven fixes with odometry) are in."""
    floor, u = ref.NoiseFloor(0.1), np.array([0.3, 0.0])
    for k in range(7):
        assert (floor.position_noise(), floor.heading_noise()) == (0.002, math.radians(0.2))
        floor.update(np.array([0.03 * k, 0.001 * (-1) ** k, 0.0]), None if k == 0 else u)
    assert floor.count == 5 and floor.position_noise() != 0.002


def _joseph_spread(cfg, drive) -> float:
    """Largest difference in eta, relative to rho, between the contract's covariance update
    and its Joseph form along a drive."""
    contract, joseph = ref.ReferenceEstimator(cfg), ref.ReferenceEstimator(cfg, joseph=True)
    spread = 0.0
    for pose, u, fix in zip(drive.poses, drive.odometry, drive.fixes, strict=True):
        a, b = contract.step(pose, u, fix), joseph.step(pose, u, fix)
        spread = max(spread, abs(a.eta - b.eta) / cfg.rho, abs(a.eta_std - b.eta_std) / cfg.rho)
    return spread


@settings(max_examples=60, deadline=None)
@given(estimator_cases())
def test_reference_rounding_is_far_below_the_tolerance(case):
    """On the property tests' drives two roundings of the reference's update (the contract's
    P- - K S K^T and the Joseph form) agree to 1e-11 of rho: the reference's own rounding is
    far below the tolerance the core is held to."""
    assert _joseph_spread(*case) <= 1e-11


def test_reference_holds_its_precision_after_a_fix_far_off():
    """``far_fix`` (NIS ~ 1e8): the two roundings still agree to 1e-7 of rho."""
    for order in (1, 3):
        assert _joseph_spread(*far_fix(order)) <= 1e-7


@CI
@given(augmented, reals(-2.0, 2.0), reals(-0.2, 0.2), periods, st.integers(1, 6))
def test_scale_column_is_the_derivative_of_the_map_without_a_turn(z, v, s, T, order):
    """Without a turn the column of s in F, v_odo T (cos, sin)(theta + w T / 2), is the
    derivative of Phi(z, [(1 + s) v_odo, 0]) in s (central differences, exact: the map is
    affine in the speed)."""
    u = np.array([v, 0.0])
    column = ref.scale_column(z[2], u, ref.scaled_motion(u, s), T)
    h = 1e-6
    moved = [ref.taylor_map(z, ref.scaled_motion(u, s + d), T, order)[0] for d in (h, -h)]
    numeric = (moved[0] - moved[1]) / (2.0 * h)
    np.testing.assert_allclose(column[:6], numeric, rtol=0, atol=1e-8 * _scale(z, u, T))
    assert column[ref.SCALE] == 1.0


@settings(max_examples=40, deadline=None)
@given(estimator_cases(drive_options={"steps": (30, 50), "speed_scale": (1.6, 1.8)}))
def test_scale_error_never_leaves_its_bound(case):
    """The reference's scale error stays in [-0.2, 0.2] along a drive far faster than its
    odometry."""
    cfg, drive = case
    reference = ref.ReferenceEstimator(cfg)
    for pose, u, fix in zip(drive.poses, drive.odometry, drive.fixes, strict=True):
        assert abs(reference.step(pose, u, fix).odometry_scale) <= ref.SCALE_MAX
