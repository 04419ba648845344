"""Independent NumPy reference of the skid estimator, the oracle of its property tests.

Written from the contract of one update (docs/ESTIMATOR.md, cited by section) and the paper
(../shared/paper.md, equations cited by number), not from the Rust core. State
``z = [x, y, theta, eta, eta_rate, eta_accel, s]`` (``s`` the odometry's speed scale error);
input ``u = [v, omega]`` held over the period ``T`` (zero-order hold, seed Section 3), its
speed scaled to ``(1 + s) v``. Written for clarity, not speed: the Taylor map is the
literal recursion of eq. 9 in SymPy, its Jacobian SymPy's derivative of that map.

Points the contract leaves open, and the reading taken here:

* the filtered heading is compared modulo a turn (the contract wraps every heading difference
  and says nothing of the heading's own range).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cache

import numpy as np
import sympy
from reference import Array, eq6_rhs, wrap_angle

#: Gravity g [m/s^2] of the skid-rate bound (ESTIMATOR "State and settings").
G = 9.81
#: Share of the weight on the driven tyres in the skid-rate bound.
DRIVEN_SHARE = 0.75
#: Priors of the learned measurement noise, used while fewer than 5 residual pairs are in.
PRIOR_POSITION_NOISE = 0.002  # [m]
PRIOR_HEADING_NOISE = math.radians(0.2)  # [rad]
#: Least measurement noise the filter uses [m], [rad].
NOISE_FLOOR = 1e-6
#: NIS above which the pose's covariance is faded, and the running NIS of no trust.
FADING_NIS = 20.0
#: How long fixes in a row with NIS > FADING_NIS set the skid's covariance back [s].
REACQUIRE_S = 3.0
#: Weight of the newest NIS in the running NIS, and the most one NIS counts.
NIS_MEMORY, NIS_CAP = 0.3, 1000.0
#: Running NIS over which the trust falls from 1 (at 20 - 15 = 5) to 0 (at 20).
TRUST_SPAN = 15.0
#: Time for the trust to recover from 0 to 1, and over which the skid's power is averaged [s].
RECOVERY, SIGNIFICANCE = 2.0, 3.0
#: White noise n gives second differences of variance 6 sigma^2, and E|x| = s sqrt(2 / pi)
#: for a normal x of std s: E|n_k - 2 n_{k-1} + n_{k-2}| = sigma sqrt(12 / pi).
MEAN_ABS_SECOND_DIFFERENCE = math.sqrt(12.0 / math.pi)
#: The skid's frequency [rad/s] above which the law leaves it out.
SKID_BANDWIDTH = 2.0
#: The odometry's scale error s (ESTIMATOR "State and settings"): its prior deviation, its
#: random walk [1 / sqrt(s)] and its bound.
SCALE_PRIOR, SCALE_WALK, SCALE_MAX = 0.04, 0.01, 0.2
#: Index of s in the state, and the number of states.
SCALE, STATES = 6, 7


@dataclass(frozen=True)
class EstimatorConfig:
    """The keywords of ``MacController`` that define the estimator (ESTIMATOR "State and
    settings"); ``skid_rate`` only changes what the law gets."""

    T: float = 0.1
    order: int = 3
    rho: float = 0.2
    friction: float | None = None
    position_noise: float | None = None
    heading_noise_deg: float | None = None
    eta_noise: float = 0.001
    eta_rate_noise: float = 0.003
    eta_jerk_noise: float = 0.01
    position_process_noise: float = 1e-4
    heading_process_noise: float = 1e-4
    skid_rate: str = "extrapolate"

    def kwargs(self) -> dict:
        """The configuration as keyword arguments of ``MacController`` estimating the skid,
        the grip hold and the wheels' learned speed error off: what the law gets while the
        robot works at its grip, and the command's correction for what the wheels deliver
        beyond it, depend on the law's commands, not on the filter, and are held to their
        rules in tests/test_grip_hold.py and tests/test_wheel_bias.py."""
        return {name: getattr(self, name) for name in self.__dataclass_fields__} | {
            "skid": "estimate",
            "grip_hold_time": 0.0,
            "wheel_bias_time_constant": 0.0,
        }

    @property
    def heading_noise(self) -> float | None:
        """The heading noise told [rad], or None."""
        if self.heading_noise_deg is None:
            return None
        return math.radians(self.heading_noise_deg)


def skid_rate_bound(cfg: EstimatorConfig) -> float:
    """The bound r on |eta_rate| [m/s^2]: rho per second, or min(rho, 0.75 friction g)."""
    if cfg.friction is None:
        return cfg.rho
    return min(cfg.rho, DRIVEN_SHARE * cfg.friction * G)


# ---------------------------------------------------------------------------------------------
# The Taylor map of the skid-augmented model (ESTIMATOR "Prediction", seed eq. 6, 8-9)


def augmented_rhs(state, control, lib=np) -> list:
    """Eq. 6 extended by the skid's derivatives: the right-hand side for ``z`` and ``u``;
    ``lib`` is ``numpy`` for numbers or ``sympy`` for symbols."""
    eta, eta_rate, eta_accel = state[3:]
    return [*eq6_rhs(state[:3], control, eta, lib), eta_rate, eta_accel, 0]


_Z = sympy.symbols("x y theta eta eta_rate eta_accel", real=True)
_U = sympy.symbols("v omega", real=True)
_T = sympy.Symbol("T", positive=True)


@cache
def _a_symbolic(term: int) -> sympy.Matrix:
    """A^[l] of eq. 9, l = ``term``, by the literal recursion on the augmented state:
    A^[1] = F(z, u), A^[l+1] = (dA^[l]/dz) F."""
    F = sympy.Matrix(augmented_rhs(_Z, _U, lib=sympy))
    if term == 1:
        return F
    return _a_symbolic(term - 1).jacobian(_Z) * F


@cache
def _taylor_numeric(order: int) -> Callable:
    """Phi_T^M of eq. 8 on the augmented state and its Jacobian dPhi/dz, lambdified once per
    order M."""
    phi_m = sympy.Matrix(_Z) + sum(
        (_a_symbolic(t) * _T**t / sympy.factorial(t) for t in range(1, order + 1)),
        sympy.zeros(6, 1),
    )
    return sympy.lambdify((*_Z, *_U, _T), (list(phi_m), phi_m.jacobian(_Z).tolist()), "math")


def taylor_map(z, u, T: float, order: int) -> tuple[Array, Array]:
    """``(Phi(z, u), dPhi/dz)``: eq. 8, z + sum_{l=1..M} A^[l](z, u) T^l / l!, and its
    Jacobian (6 x 6)."""
    value, jacobian = _taylor_numeric(order)(
        *(float(s) for s in z), *(float(c) for c in u), float(T)
    )
    return np.array(value), np.array(jacobian)


def closed_form_map(z, u, T: float, order: int) -> Array:
    """Phi_T^M by the closed form of ESTIMATOR "Prediction": with p = x + i y,
    pdot = a(t) E(t), a(t) = v - i (eta + eta_rate t + eta_accel t^2 / 2),
    E(t) = e^{i (theta + omega t)}; p moves by sum_{l=1..M} T^l c_{l-1} / l with c_n the
    Taylor coefficients of a E (Cauchy product), theta by omega T, the skid by its Taylor
    polynomial of order M."""
    x, y, theta, eta, eta_rate, eta_accel = (float(s) for s in z)
    v, omega = (float(c) for c in u)
    a = [complex(v, -eta), complex(0.0, -eta_rate), complex(0.0, -eta_accel / 2.0)]
    e = [np.exp(1j * theta) * (1j * omega) ** n / math.factorial(n) for n in range(order)]
    c = [sum(a[j] * e[n - j] for j in range(min(n, 2) + 1)) for n in range(order)]
    p = complex(x, y) + sum(T**term * c[term - 1] / term for term in range(1, order + 1))
    chain = np.array([eta, eta_rate, eta_accel])
    derivative = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]])
    step = np.eye(3)
    for term in range(1, order + 1):
        step = step + np.linalg.matrix_power(derivative, term) * T**term / math.factorial(term)
    return np.array([p.real, p.imag, theta + omega * T, *(step @ chain)])


def central_difference_jacobian(fun: Callable[[Array], Array], z: Array, h: float) -> Array:
    """Jacobian of ``fun`` at ``z`` by central differences of step ``h``."""
    columns = [(fun(z + h * e) - fun(z - h * e)) / (2.0 * h) for e in np.eye(len(z))]
    return np.column_stack(columns)


# ---------------------------------------------------------------------------------------------
# The noise floor (ESTIMATOR "The noise floor")


def running_rate(count: int, memory: int) -> float:
    """rate(n) = max(1 / count, 1 / n) of a running mean with a memory of n periods."""
    return max(1.0 / count, 1.0 / memory)


def odometry_residual(previous, measured, u, T: float) -> Array:
    """d = [along, across, heading]: the measured motion between two fixes less the odometry's,
    along the mid heading of the turn, across it, and in heading."""
    turn = wrap_angle(measured[2] - previous[2])
    mid = previous[2] + turn / 2.0
    dx, dy = measured[0] - previous[0], measured[1] - previous[1]
    return np.array(
        [
            math.cos(mid) * dx + math.sin(mid) * dy - u[0] * T,
            -math.sin(mid) * dx + math.cos(mid) * dy,
            turn - u[1] * T,
        ]
    )


@dataclass
class NoiseFloor:
    """Learned measurement noise (sigma_p, sigma_h) and the odometry's slip (mean squares of
    the along-track and heading residuals)."""

    T: float
    previous: Array | None = None
    residual: Array | None = None
    count: int = 0
    mean_position: float = 0.0  # A [m]
    mean_heading: float = 0.0  # B [rad]
    mean_heading_residual: float = 0.0  # D [rad]
    lag_heading: float = 0.0  # C [rad^2]
    lag_square_heading: float = 0.0  # Q [rad^4]
    square_along: float = 0.0  # S_along [m^2]
    square_heading: float = 0.0  # S_heading [rad^2]

    def update(self, measured: Array, u: Array | None) -> None:
        """Take one fix with the odometry ``u`` of the period that led to it (None at the
        first call)."""
        previous, self.previous = self.previous, np.array(measured, dtype=float)
        if previous is None or u is None:
            return
        d = odometry_residual(previous, measured, u, self.T)
        last, self.residual = self.residual, d
        if last is None:
            self.mean_heading_residual = d[2]
            return
        self.count += 1
        a = (abs(d[0] - last[0]) + abs(d[1] - last[1])) / 2.0
        b = abs(d[2] - last[2])
        if self.count > 5:
            a = min(a, 4.0 * self.mean_position)
            b = min(b, 4.0 * self.mean_heading)
        self.mean_position += running_rate(self.count, 33) * (a - self.mean_position)
        self.mean_heading += running_rate(self.count, 33) * (b - self.mean_heading)
        self.square_along += running_rate(self.count, 10) * (d[0] ** 2 - self.square_along)
        self.square_heading += running_rate(self.count, 10) * (d[2] ** 2 - self.square_heading)
        c = (d[2] - self.mean_heading_residual) * (last[2] - self.mean_heading_residual)
        if self.count > 5:
            limit = 32.0 * (self.mean_heading / MEAN_ABS_SECOND_DIFFERENCE) ** 2
            c = clamp(c, -limit, limit)
        rate = running_rate(self.count, 33)
        self.lag_heading += rate * (c - self.lag_heading)
        self.lag_square_heading += rate * (c**2 - self.lag_square_heading)
        self.mean_heading_residual += running_rate(self.count, 10) * (
            d[2] - self.mean_heading_residual
        )

    @property
    def learned(self) -> bool:
        """Whether enough residual pairs are in to replace the priors."""
        return self.count >= 5

    def position_noise(self) -> float:
        """The learned sigma_p [m]: A / sqrt(12 / pi), the prior before."""
        if not self.learned:
            return PRIOR_POSITION_NOISE
        return self.mean_position / MEAN_ABS_SECOND_DIFFERENCE

    def heading_noise(self) -> float:
        """The learned sigma_h [rad]: sqrt(clamp(2 E - C, 0, (B / sqrt(12 / pi))^2)) with the
        standard error E = sqrt(max(Q - C^2, 0) / min(count, 33)), the prior before."""
        if not self.learned:
            return PRIOR_HEADING_NOISE
        second = (self.mean_heading / MEAN_ABS_SECOND_DIFFERENCE) ** 2
        standard_error = math.sqrt(
            max(self.lag_square_heading - self.lag_heading**2, 0.0) / min(self.count, 33)
        )
        return math.sqrt(clamp(2.0 * standard_error - self.lag_heading, 0.0, second))

    def slip_squares(self) -> tuple[float, float]:
        """(S_along, S_heading), zero before the priors are replaced."""
        if not self.learned:
            return 0.0, 0.0
        return self.square_along, self.square_heading


# ---------------------------------------------------------------------------------------------
# One update (ESTIMATOR "First call", "Prediction", "Correction", "Reliance")


def skid_process_noise(cfg: EstimatorConfig) -> Array:
    """Q_skid on (eta, eta_rate, eta_accel): white jerk, rate and step noise integrated over T."""
    T = cfg.T
    q = cfg.eta_jerk_noise**2 * np.array(
        [[T**5 / 20, T**4 / 8, T**3 / 6], [T**4 / 8, T**3 / 3, T**2 / 2], [T**3 / 6, T**2 / 2, T]]
    )
    q[:2, :2] += cfg.eta_rate_noise**2 * np.array([[T**3 / 3, T**2 / 2], [T**2 / 2, T]])
    q[0, 0] += cfg.eta_noise**2 * T
    return q


def pose_process_noise(
    cfg: EstimatorConfig, theta: float, noise: tuple[float, float], slip: tuple[float, float]
) -> Array:
    """Q_pose: along the track max(q_p^2 T, S_along - 2 sigma_p^2), across q_p^2 T, heading
    max(q_h^2 T, S_heading - 2 sigma_h^2), the position block turned by ``theta``."""
    sigma_p, sigma_h = noise
    least_position = cfg.position_process_noise**2 * cfg.T
    along = max(least_position, slip[0] - 2.0 * sigma_p**2)
    heading = max(cfg.heading_process_noise**2 * cfg.T, slip[1] - 2.0 * sigma_h**2)
    turn = np.array([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]])
    q = np.zeros((3, 3))
    q[:2, :2] = turn @ np.diag([along, least_position]) @ turn.T
    q[2, 2] = heading
    return q


def measurement_rows(has_position: bool) -> Array:
    """H: the measured states, x, y, theta with a fix and theta alone without."""
    return np.eye(STATES)[:3] if has_position else np.eye(STATES)[2:3]


def scaled_motion(u: Array, s: float) -> Array:
    """u_s = [(1 + s) v, w]: the odometry's speed scaled by the scale error."""
    return np.array([(1.0 + s) * u[0], u[1]])


def scale_column(theta: float, u: Array, u_s: Array, T: float) -> Array:
    """The column of s in F (ESTIMATOR "Prediction"): a move of v_odo T along the period's
    mean heading theta + w T / 2, w that of u_s; zero for the heading and the skid."""
    mean = theta + u_s[1] * T / 2.0
    column = np.zeros(STATES)
    column[:2] = u[0] * T * np.array([math.cos(mean), math.sin(mean)])
    column[SCALE] = 1.0
    return column


def innovation(measured: Array, predicted: Array, has_position: bool) -> Array:
    """nu = m - H z-, the heading wrapped."""
    heading = wrap_angle(measured[2] - predicted[2])
    if not has_position:
        return np.array([heading])
    return np.array([measured[0] - predicted[0], measured[1] - predicted[1], heading])


def clamp(value: float, lo: float, hi: float) -> float:
    """``value`` limited to [lo, hi]."""
    return min(max(value, lo), hi)


def blended_pose(filtered, measured, trust: float) -> Array:
    """The pose the law gets: z + (1 - trust) (m - z), the heading difference wrapped."""
    keep = 1.0 - trust
    return np.array(
        [
            filtered[0] + keep * (measured[0] - filtered[0]),
            filtered[1] + keep * (measured[1] - filtered[1]),
            filtered[2] + keep * wrap_angle(measured[2] - filtered[2]),
        ]
    )


@dataclass(frozen=True)
class Estimate:
    """What one update gives: the fields of ``last_estimate``, the filter's pose (that of
    ``z``, ``last_filtered_pose``), the pose the law gets and the skid it gets
    (``last_skid``)."""

    eta: float
    eta_rate: float
    eta_std: float
    nis: float
    trust: float
    skid_weight: float
    position_noise: float
    heading_noise: float
    odometry_scale: float
    filtered_pose: Array
    law_pose: Array
    skid: tuple[float, float]


@dataclass
class ReferenceEstimator:
    """The skid estimator of docs/ESTIMATOR.md, one object per controller.

    ``joseph`` evaluates the corrected covariance by the Joseph form
    ``(I - K H) P- (I - K H)^T + K R K^T``, algebraically the contract's ``P- - K S K^T`` and
    rounded otherwise: the self-tests bound the reference's own rounding with it.
    """

    cfg: EstimatorConfig
    joseph: bool = False
    z: Array | None = None
    P: Array | None = None
    floor: NoiseFloor = field(init=False)
    mean_nis: float = 0.0  # N
    trust: float = 1.0
    skid_power: float = 0.0  # W [m^2/s^2]
    skid_rate_power: float = 0.0  # W_rate [m^2/s^4]
    skid_weight: float = 1.0  # until the first correction with a fix (ESTIMATOR "First call")
    far_off_fixes: int = 0  # fixes in a row with NIS > 20 (ESTIMATOR "Re-acquiring")

    def __post_init__(self) -> None:
        self.floor = NoiseFloor(self.cfg.T)

    def measurement_noise(self) -> tuple[float, float]:
        """(sigma_p [m], sigma_h [rad]) the filter uses: told, else learned; at least 1e-6."""
        told_p, told_h = self.cfg.position_noise, self.cfg.heading_noise
        sigma_p = told_p if told_p is not None else self.floor.position_noise()
        sigma_h = told_h if told_h is not None else self.floor.heading_noise()
        return max(sigma_p, NOISE_FLOOR), max(sigma_h, NOISE_FLOOR)

    def predict(self, u: Array, u_s: Array, has_position: bool, noise: tuple[float, float]) -> None:
        """z- = Phi(z, u_s), s- = s, P- = F P F^T + Q; without a fix the skid is held."""
        assert self.z is not None and self.P is not None
        theta, T = self.z[2], self.cfg.T
        phi, jacobian = taylor_map(self.z[:SCALE], u_s, T, self.cfg.order)
        z_next = np.array([*phi, self.z[SCALE]])
        F = np.zeros((STATES, STATES))
        F[:SCALE, :SCALE] = jacobian
        if not has_position:
            z_next[3:SCALE] = [self.z[3], 0.0, 0.0]
            F[3:SCALE] = 0.0
            F[3, 3] = 1.0
        F[:, SCALE] = scale_column(theta, u, u_s, T)
        Q = np.zeros((STATES, STATES))
        Q[:3, :3] = pose_process_noise(self.cfg, theta, noise, self.floor.slip_squares())
        Q[3:SCALE, 3:SCALE] = skid_process_noise(self.cfg)
        Q[SCALE, SCALE] = SCALE_WALK**2 * T
        self.z, self.P = z_next, F @ self.P @ F.T + Q

    def correct(self, measured: Array, has_position: bool, noise: tuple[float, float]) -> float:
        """The Kalman correction with fading and the clamps; returns the (first) NIS."""
        assert self.z is not None and self.P is not None
        H = measurement_rows(has_position)
        sigma_p, sigma_h = noise
        R = np.diag([sigma_p**2, sigma_p**2, sigma_h**2] if has_position else [sigma_h**2])
        nu = innovation(measured, self.z, has_position)
        P = self.P
        S = H @ P @ H.T + R
        nis = float(nu @ np.linalg.solve(S, nu))
        if nis > FADING_NIS:
            f = math.sqrt(nis / FADING_NIS)
            D = np.diag([f, f, f, 1.0, 1.0, 1.0, f])
            P = D @ P @ D
            S = H @ P @ H.T + R
        K = np.linalg.solve(S, H @ P).T
        z = self.z + K @ nu
        if self.joseph:
            A = np.eye(STATES) - K @ H
            P = A @ P @ A.T + K @ R @ K.T
        else:
            P = P - K @ S @ K.T
        self.P = (P + P.T) / 2.0
        r = skid_rate_bound(self.cfg)
        z[3] = clamp(z[3], -self.cfg.rho, self.cfg.rho)
        z[4] = clamp(z[4], -r, r)
        z[SCALE] = clamp(z[SCALE], -SCALE_MAX, SCALE_MAX)
        self.z = z
        return nis

    def rely(self, nis: float) -> None:
        """Running NIS, trust, the bound's and the significance's shares: the skid weight."""
        assert self.z is not None and self.P is not None
        cfg = self.cfg
        self.mean_nis += NIS_MEMORY * (min(nis, NIS_CAP) - self.mean_nis)
        target = clamp((FADING_NIS - self.mean_nis) / TRUST_SPAN, 0.0, 1.0)
        recovered = min(target, self.trust + cfg.T / RECOVERY)
        self.trust = target if target < self.trust else recovered
        eta = self.z[3]
        bound = clamp((cfg.rho - abs(eta)) / (cfg.rho / 4.0), 0.0, 1.0)
        memory = min(cfg.T / SIGNIFICANCE, 1.0)
        self.skid_power += memory * (eta**2 - self.skid_power)
        self.skid_rate_power += memory * (self.z[4] ** 2 - self.skid_rate_power)
        x = self.skid_power / self.P[3, 3]
        omega_squared = self.skid_rate_power / max(self.skid_power, sys.float_info.min)
        slow = 1.0 / (1.0 + (omega_squared / SKID_BANDWIDTH**2) ** 2)
        self.skid_weight = self.trust * bound * x / (x + 4.0) * slow

    def step(self, measured, u=None, has_position: bool = True) -> Estimate:
        """One update with the measured pose, the odometry of the last period (None at the
        first call) and whether the pose holds a position fix."""
        m = np.array(measured, dtype=float)
        u = None if u is None else np.array(u, dtype=float)
        # the motion with the speed scaled by the previous call's scale error
        u_s = None if u is None else scaled_motion(u, 0.0 if self.z is None else self.z[SCALE])
        if has_position:
            self.floor.update(m, u_s)
        noise = self.measurement_noise()
        nis = 0.0
        if self.z is None:
            r = skid_rate_bound(self.cfg)
            self.z = np.array([*m, 0.0, 0.0, 0.0, 0.0])
            self.P = np.diag(
                [
                    noise[0] ** 2,
                    noise[0] ** 2,
                    noise[1] ** 2,
                    self.cfg.rho**2,
                    r**2,
                    r**2,
                    SCALE_PRIOR**2,
                ]
            )
        else:
            assert u is not None and u_s is not None, (
                "the reference predicts with the odometry on every later call"
            )
            self.predict(u, u_s, has_position, noise)
            nis = self.correct(m, has_position, noise)
            if has_position:
                self.rely(nis)
                self.reacquire(nis)
        return self.estimate(m, nis, noise)

    def reacquire(self, nis: float) -> None:
        """After a second of fixes far off the model the skid's covariance is its prior."""
        assert self.P is not None
        self.far_off_fixes = self.far_off_fixes + 1 if nis > FADING_NIS else 0
        if self.far_off_fixes < max(1, round(REACQUIRE_S / self.cfg.T)):
            return
        self.far_off_fixes = 0
        r = skid_rate_bound(self.cfg)
        self.P[3:6, :] = 0.0
        self.P[:, 3:6] = 0.0
        self.P[3:6, 3:6] = np.diag([self.cfg.rho**2, r**2, r**2])

    def estimate(self, measured: Array, nis: float, noise: tuple[float, float]) -> Estimate:
        """What the law gets (ESTIMATOR "What the law gets") and what is reported."""
        assert self.z is not None and self.P is not None
        z = self.z
        rate = 0.0 if self.cfg.skid_rate == "hold" else z[4] * self.skid_weight
        return Estimate(
            eta=float(z[3]),
            eta_rate=float(z[4]),
            eta_std=math.sqrt(self.P[3, 3]),
            nis=nis,
            trust=self.trust,
            skid_weight=self.skid_weight,
            position_noise=noise[0],
            heading_noise=noise[1],
            odometry_scale=float(z[SCALE]),
            filtered_pose=z[:3].copy(),
            law_pose=blended_pose(z[:3], measured, self.trust),
            skid=(float(z[3] * self.skid_weight), float(rate)),
        )
