"""The skid estimator of mactrack.MacController (skid="estimate", docs/ESTIMATOR.md) against
the NumPy reference (tests/reference_estimator.py), driven through the public API with the
odometry given on every call after the first, so the filter's process input is known."""

from __future__ import annotations

import math

import numpy as np
import pytest
import reference_estimator as ref
from hypothesis import given, settings
from hypothesis import strategies as st
from reference import wrap_angle
from strategies import Drive, estimator_cases, estimator_configs, far_fix, reals

import mactrack

#: Relative tolerance of the state, its deviation, the filtered pose, the noises and the skid
#: the law gets, against the scale of each quantity (``_scales``): rounding over a drive of
#: a few hundred calls, where two roundings of the reference itself agree to 1e-11
#: (test_reference_estimator_self) and the core solves with S's Cholesky factor.
RTOL = 1e-9
#: Relative tolerance of the NIS and of what it drives (trust, skid weight). The NIS is the
#: innovation squared in units of its deviation: a difference d in the predicted pose moves it
#: by about 2 sqrt(NIS) d / sigma_p (1e-10 m with sigma_p = 1 mm: 1e-6 at NIS 20); the skid
#: weight's significance x / (x + 4), x = W / P_eta,eta, moves by 2 d_eta / eta relative, which
#: grows as eta nears 0. Measured: up to 2e-8.
DERIVED_RTOL = 1e-6


def _scales(cfg: ref.EstimatorConfig) -> dict[str, tuple[float, float]]:
    """(scale, tolerance) of each reported value: below its scale a value is compared
    absolutely. The skid and its deviation on rho, the rate on its bound, the NIS and the
    weights on 1; the noises (at least 1e-6) relatively."""
    r = ref.skid_rate_bound(cfg)
    return {
        "eta": (cfg.rho, RTOL),
        "eta_rate": (r, RTOL),
        "eta_std": (cfg.rho, RTOL),
        "nis": (1.0, DERIVED_RTOL),
        "trust": (1.0, DERIVED_RTOL),
        "skid_weight": (1.0, DERIVED_RTOL),
        "position_noise": (0.0, RTOL),
        "heading_noise": (0.0, RTOL),
        "odometry_scale": (ref.SCALE_MAX, RTOL),
    }


def _close(got: float, want: float, scale: float, what: str, rtol: float = RTOL) -> None:
    assert math.isfinite(got), what
    assert abs(got - want) <= rtol * max(abs(want), scale), f"{what}: core {got!r}, ref {want!r}"


def _assert_matches(controller, want: ref.Estimate, cfg: ref.EstimatorConfig, k: int) -> None:
    """The core's estimate, filtered pose and skid of call ``k`` are the reference's."""
    got = controller.last_estimate
    assert got is not None and set(got) == set(_scales(cfg))
    for name, (scale, rtol) in _scales(cfg).items():
        _close(got[name], getattr(want, name), scale, f"call {k}: {name}", rtol)
    filtered = controller.last_filtered_pose
    for i, name in enumerate(("x", "y")):
        _close(filtered[i], want.filtered_pose[i], 1.0, f"call {k}: filtered {name}")
    turn = wrap_angle(filtered[2] - want.filtered_pose[2])
    _close(turn, 0.0, 1.0, f"call {k}: filtered heading (modulo a turn)")
    eta, rate = controller.last_skid
    _close(eta, want.skid[0], cfg.rho, f"call {k}: skid eta")
    _close(rate, want.skid[1], ref.skid_rate_bound(cfg), f"call {k}: skid rate")


def _ahead(pose: np.ndarray) -> np.ndarray:
    """A reference pose 5 cm ahead of ``pose``: the law needs one, the estimator ignores it."""
    return pose + 0.05 * np.array([math.cos(pose[2]), math.sin(pose[2]), 0.0])


def _calls(drive: Drive):
    """(k, pose, odometry, has_position) of each call of a drive."""
    return enumerate(zip(drive.poses, drive.odometry, drive.fixes, strict=True))


def _matched_calls(cfg: ref.EstimatorConfig, drive: Drive, **law):
    """Run the core and the reference over a drive, checking every call; yields ``(fix, want,
    got)`` per call: whether it held a fix, the reference's estimate and the core's
    ``last_estimate``. ``law`` adds keywords of the controller that the estimator does not use."""
    controller = mactrack.MacController(**cfg.kwargs(), **law)
    reference = ref.ReferenceEstimator(cfg)
    for k, (pose, u, fix) in _calls(drive):
        controller.step(pose, pose, _ahead(pose), odometry=u, has_position=fix)
        want = reference.step(pose, u, fix)
        _assert_matches(controller, want, cfg, k)
        yield fix, want, controller.last_estimate


def _compare(cfg: ref.EstimatorConfig, drive: Drive, **law) -> list[ref.Estimate]:
    """:func:`_matched_calls` over the whole drive: the reference's estimates."""
    return [want for _, want, _ in _matched_calls(cfg, drive, **law)]


def fix_far_across(steps: tuple[int, int], heading_only: bool = True, **config):
    """Cases with the noise told and, from the 12th call on, a fix 15-30 sensor deviations off
    across the track (learning the noise, the filter would read part of the jump as noise;
    along the track the noise floor reads its residual as odometry slip at its own call,
    docs/ESTIMATOR.md "The noise floor", and it seldom fades)."""
    return estimator_cases(
        far=(15.0, 30.0),
        learned=False,
        drive_options={
            "steps": steps,
            "outlier": st.just(True),
            "far_after": 12,
            "far_direction": st.sampled_from((math.pi / 2, -math.pi / 2)),
            "heading_only": heading_only,
        },
        **config,
    )


@settings(max_examples=120, deadline=None)
@given(
    estimator_cases(),
    st.integers(0, 2),
    st.one_of(st.none(), st.just(0.0), reals(0.01, 0.1)),
)
def test_estimate_matches_reference_along_a_drive(case, delay_steps, wheel_time_constant):
    """Every call of random drives: orders 1-6, noises told or learned, heading-only calls,
    a fix far off, headings wrapped and moved by whole turns. With the odometry given the
    law's delay and the wheels' lag do not enter the estimator (a lag needs order 2 or more:
    at order 1 the law's input would not reach its output in one step, eq. 13)."""
    cfg, drive = case
    lag = wheel_time_constant if cfg.order > 1 else None
    _compare(cfg, drive, delay_steps=delay_steps, wheel_time_constant=lag)


@settings(max_examples=60, deadline=None)
@given(estimator_configs(), st.tuples(reals(-5.0, 5.0), reals(-5.0, 5.0), reals(-7.0, 7.0)))
def test_first_call_starts_at_the_measurement(cfg, pose):
    """ESTIMATOR "First call": z = [m, 0, 0, 0, 0], eta_std = rho, no NIS, full trust and skid
    weight, the noise told or the priors 0.002 m and 0.2 deg, and no skid for the law."""
    controller = mactrack.MacController(**cfg.kwargs())
    pose = np.array(pose)
    controller.step(pose, pose, _ahead(pose))
    _assert_matches(controller, ref.ReferenceEstimator(cfg).step(pose), cfg, 0)
    got = controller.last_estimate
    assert controller.last_filtered_pose == tuple(pose)
    assert (got["eta"], got["eta_rate"], got["nis"], got["odometry_scale"]) == (0.0,) * 4
    assert (got["trust"], got["skid_weight"], got["eta_std"]) == (1.0, 1.0, cfg.rho)
    told = cfg.position_noise, cfg.heading_noise
    assert got["position_noise"] == (0.002 if told[0] is None else told[0])
    assert got["heading_noise"] == (math.radians(0.2) if told[1] is None else told[1])
    assert controller.last_skid == (0.0, 0.0)


@settings(max_examples=30, deadline=None)
@given(
    estimator_cases(
        drive_options={
            "steps": (25, 40),
            "start_heading": reals(math.pi - 0.3, math.pi - 0.1),
            "turn": (0.8, 1.5),
            "wobble": 0.3,
        },
        T=reals(0.05, 0.2),
    )
)
def test_heading_wrap_across_pi(case):
    """A robot turning through +-pi with its headings measured in (-pi, pi] (or moved by whole
    turns): the innovation and the odometry's turn are wrapped, the filter runs on."""
    cfg, drive = case
    headings = [wrap_angle(p[2]) for p in drive.poses]
    assert any(abs(b - a) > math.pi for a, b in zip(headings, headings[1:], strict=False))
    _compare(cfg, drive)


@settings(max_examples=40, deadline=None)
@given(estimator_cases(drive_options={"steps": (10, 30)}))
def test_heading_only_calls_hold_the_skid(case):
    """has_position=False: only the heading is corrected, the skid's rate is held at 0 (its
    rows of F and of the heading's covariance are zero), and the reliance keeps its values."""
    cfg, drive = case
    held, previous = 0, None
    for fix, _, got in _matched_calls(cfg, drive):
        if not fix:
            held += 1
            assert got["eta_rate"] == 0.0
            assert (got["trust"], got["skid_weight"]) == previous
        previous = (got["trust"], got["skid_weight"])
    assert held > 0


@settings(max_examples=40, deadline=None)
@given(fix_far_across(steps=(14, 30), heading_only=False))
def test_fading_on_a_fix_far_off(case):
    """A fix 15-30 sensor deviations off across the track (``fix_far_across``): NIS > 20,
    the pose's covariance faded by sqrt(NIS / 20), the NIS reported the first one, the trust
    lowered; the core follows the reference through it and back."""
    cfg, drive = case
    estimates = _compare(cfg, drive)
    assert any(e.nis > ref.FADING_NIS for e in estimates)
    assert min(e.trust for e in estimates) < 1.0


@settings(max_examples=30, deadline=None)
@given(
    st.one_of(
        estimator_cases(
            drive_options={
                "steps": (25, 40),
                "skid": skid,
                "outlier": st.just(False),
                "heading_only": False,
            },
            rho=reals(0.05, 0.1),
            T=reals(0.1, 0.3),
        )
        for skid in ((0.25, 0.3), (-0.3, -0.25))
    )
)
def test_skid_clamped_at_rho(case):
    """A skid of 0.25-0.3 m/s against rho <= 0.1: the estimate stops at +-rho, where the
    law's weight on it is 0 (the bound's share)."""
    cfg, drive = case
    pinned = 0
    for fix, want, got in _matched_calls(cfg, drive):
        assert abs(got["eta"]) <= cfg.rho
        if abs(want.eta) == cfg.rho and fix:
            pinned += 1
            assert got["eta"] == want.eta and got["skid_weight"] == 0.0
    assert pinned > 0


@settings(max_examples=30, deadline=None)
@given(
    estimator_cases(
        drive_options={
            "steps": (30, 40),
            "skid_wobble": (0.05, 0.1),
            "skid_frequency": (1.0, 2.0),
            "outlier": st.just(False),
            "heading_only": False,
        },
        friction=reals(1e-5, 1e-4),
        T=reals(0.1, 0.3),
    )
)
def test_skid_rate_clamped_at_the_grip(case):
    """With friction mu the rate bound is min(rho, 0.75 mu g): a skid varying faster than a
    low friction allows pins the rate at the bound."""
    cfg, drive = case
    r = ref.skid_rate_bound(cfg)
    assert r == min(cfg.rho, 0.75 * cfg.friction * 9.81)
    estimates = _compare(cfg, drive)
    assert any(abs(e.eta_rate) == r for e in estimates)


@settings(max_examples=30, deadline=None)
@given(fix_far_across(steps=(14, 30), skid_rate="hold"))
def test_law_gets_the_blended_pose_and_the_weighted_skid(case):
    """ESTIMATOR "What the law gets": the estimating controller's command is that of a
    controller told eta * skid_weight (held) and given the pose z + (1 - trust) (m - z), from
    the estimate it reports (itself held to the reference); the fix far off lowers the trust,
    so the blend matters."""
    cfg, drive = case
    law = {"lateral_time_constant": 0.0}
    estimating = mactrack.MacController(**cfg.kwargs(), **law)
    told = mactrack.MacController(**(cfg.kwargs() | law | {"skid": "known"}))
    reference = ref.ReferenceEstimator(cfg)
    trusts = []
    for k, (pose, u, fix) in _calls(drive):
        command = estimating.step(pose, pose, _ahead(pose), odometry=u, has_position=fix)
        want = reference.step(pose, u, fix)
        _assert_matches(estimating, want, cfg, k)
        got = estimating.last_estimate
        blend = ref.blended_pose(estimating.last_filtered_pose, pose, got["trust"])
        expected = told.step(blend, pose, _ahead(pose), eta=got["eta"] * got["skid_weight"])
        # both solves converge to the step tolerance (1e-10) from the same warm starts
        np.testing.assert_allclose(command, expected, rtol=0, atol=1e-9, err_msg=f"call {k}")
        trusts.append(want.trust)
    assert min(trusts) < 1.0


@pytest.mark.parametrize("order", [1, 3])
def test_a_fix_far_off_keeps_the_precision_of_the_update(order):
    """``far_fix``: the core's estimate stays within 1e-6 of the reference's, which its Joseph
    form confirms to 1e-7 there (test_reference_estimator_self)."""
    cfg, drive = far_fix(order)
    controller = mactrack.MacController(**cfg.kwargs())
    reference = ref.ReferenceEstimator(cfg)
    for k, (pose, u, fix) in _calls(drive):
        controller.step(pose, pose, _ahead(pose), odometry=u, has_position=fix)
        want = reference.step(pose, u, fix)
        _close(controller.last_estimate["eta"], want.eta, cfg.rho, f"call {k}: eta", 1e-6)


@settings(max_examples=40, deadline=None)
@given(
    estimator_cases(
        drive_options={
            "steps": (50, 70),
            "speed_scale": (1.05, 1.15),
            "speed": (0.5, 0.8),
            "skid": (0.0, 0.0),
            "skid_wobble": (0.0, 0.0),
            "outlier": st.just(False),
        },
        T=reals(0.05, 0.3),
    )
)
def test_a_drive_with_scaled_speed(case):
    """The robot moves 5-15 % faster than its odometry says: every call matches the
    reference, whose scale error moves from 0 towards the truth (the speed is the odometry's
    scaled by 1 + s, ESTIMATOR "Prediction"). No skid: a skid on a turning path is seen
    along the track too, and a slide read by the fading may swing the scale either way."""
    cfg, drive = case
    estimates = _compare(cfg, drive)
    assert estimates[-1].odometry_scale > 0.0


@settings(max_examples=30, deadline=None)
@given(
    st.one_of(
        estimator_cases(
            drive_options={
                "steps": (40, 60),
                "speed_scale": scale,
                "speed": (0.5, 0.8),
                "skid": (-0.02, 0.02),
                "skid_wobble": (0.0, 0.01),
                "outlier": st.just(False),
                "heading_only": False,
            },
            position_noise=st.just(1e-3),
            T=reals(0.1, 0.3),
        )
        for scale in ((1.6, 1.8), (0.3, 0.5))
    )
)
def test_scale_clamped_at_its_bound(case):
    """A robot 60-80 % faster or 50-70 % slower than its odometry: the scale error stops at
    +-0.2 (ESTIMATOR "Correction"), the core with the reference."""
    cfg, drive = case
    pinned = 0
    for _, want, estimate in _matched_calls(cfg, drive):
        got = estimate["odometry_scale"]
        assert abs(got) <= ref.SCALE_MAX
        if abs(want.odometry_scale) == ref.SCALE_MAX:
            pinned += 1
            assert got == want.odometry_scale
    assert pinned > 0
