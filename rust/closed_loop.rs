//! The built-in closed loop of docs/scenarios.md in one Rust loop: at each sample `k` the
//! sensors measure the true pose (seeded noise, [`sensor_noise`]), the controller
//! ([`MacTracker`]) computes a command, the plant ([`crate::plant`]) applies the command that is
//! due (after its input delay, within the robot's limits) over one period of seed eq. 6 with
//! `eta(t)` evaluated continuously at every RK4 stage; then the metrics of the run
//! ([`RunMetrics`]).
//!
//! It is the same loop as the Python simulator's (`mactrack.sim.run_closed_loop` on
//! `mactrack.plant.Plant`), step for step and in the same floating-point order but for the skid
//! profile's sines at the RK4 stages ([`StageSkid`], an ulp of their argument apart), so the two
//! agree to rounding; the Python loop stays for plants written in Python.

use std::collections::VecDeque;
use std::time::Instant;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::error::Error;
use crate::plant::lagged_period;
use crate::settings::ControllerSettings;
use crate::solve::SolveStatus;
use crate::tracker::{MacTracker, Measurement, Sensed};

/// One term of the skid profile `eta(t)` [m/s] (docs/scenarios.md, `[skid].terms`).
#[derive(Clone, Debug, PartialEq)]
pub enum SkidTerm {
    /// `value` at all times.
    Constant(f64),
    /// `amplitude sin(omega t + phase)`.
    Sine {
        /// [m/s]
        amplitude: f64,
        /// [rad/s]
        omega: f64,
        /// [rad]
        phase: f64,
    },
    /// Piecewise constant: `values[i]` for the `i` times `<= t` (one more value than times).
    Steps {
        /// Increasing times [s].
        times: Vec<f64>,
        /// Levels [m/s], `times.len() + 1` of them.
        values: Vec<f64>,
    },
    /// A table, linear between its rows and held beyond its ends (a `csv` term).
    Table {
        /// Increasing times [s], at least two.
        times: Vec<f64>,
        /// `eta` at those times [m/s].
        values: Vec<f64>,
    },
}

impl SkidTerm {
    /// The term at `t` [s].
    #[inline]
    pub fn eta(&self, t: f64) -> f64 {
        match self {
            SkidTerm::Constant(value) => *value,
            SkidTerm::Sine { amplitude, omega, phase } => amplitude * (omega * t + phase).sin(),
            SkidTerm::Steps { times, values } => values[times.partition_point(|&s| s <= t)],
            SkidTerm::Table { times, values } => interpolate(times, values, t),
        }
    }

    /// Checks the term's shape: finite numbers, increasing times, the right number of values.
    pub fn validate(&self) -> Result<(), Error> {
        let increasing = |times: &[f64]| times.windows(2).all(|w| w[1] > w[0]);
        match self {
            SkidTerm::Constant(value) => crate::error::check_finite("skid.value", &[*value]),
            SkidTerm::Sine { amplitude, omega, phase } => {
                crate::error::check_finite("skid.sine", &[*amplitude, *omega, *phase])
            }
            SkidTerm::Steps { times, values } => {
                crate::error::check_finite("skid.times", times)?;
                crate::error::check_finite("skid.values", values)?;
                if !increasing(times) || values.len() != times.len() + 1 {
                    return Err(Error::Inconsistent {
                        name: "skid.steps",
                        reason: format!(
                            "{} times and {} values: expected increasing times and one more value",
                            times.len(),
                            values.len()
                        ),
                    });
                }
                Ok(())
            }
            SkidTerm::Table { times, values } => {
                crate::error::check_finite("skid.times", times)?;
                crate::error::check_finite("skid.values", values)?;
                if !increasing(times) || values.len() != times.len() || times.len() < 2 {
                    return Err(Error::Inconsistent {
                        name: "skid.table",
                        reason: format!(
                            "{} times and {} values: expected at least 2 increasing times, a value each",
                            times.len(),
                            values.len()
                        ),
                    });
                }
                Ok(())
            }
        }
    }
}

/// Linear interpolation held beyond the ends, in the arithmetic of NumPy's `interp`.
fn interpolate(times: &[f64], values: &[f64], t: f64) -> f64 {
    let last = times.len() - 1;
    if t < times[0] {
        return values[0];
    }
    if t >= times[last] {
        return values[last];
    }
    let j = times.partition_point(|&s| s <= t) - 1;
    let slope = (values[j + 1] - values[j]) / (times[j + 1] - times[j]);
    slope * (t - times[j]) + values[j]
}

/// `eta(t)`: the sum of the terms (no terms: no skid).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SkidProfile {
    /// The terms, summed in order.
    pub terms: Vec<SkidTerm>,
}

impl SkidProfile {
    /// `eta(t)` [m/s].
    #[inline]
    pub fn eta(&self, t: f64) -> f64 {
        let mut total = 0.0;
        for term in &self.terms {
            total += term.eta(t);
        }
        total
    }
}

/// `eta` at the times `start + offsets[j]` of every period (the RK4 stages of
/// [`unicycle_rk4_period`]): a sine term by angle addition, `sin(omega start + phase + omega
/// offset)` from one `sin_cos` a period and the offsets' turns, computed once; the other terms
/// as [`SkidTerm::eta`] gives them. The profile's value to rounding (an ulp of the argument).
#[derive(Clone, Debug)]
pub struct StageSkid {
    offsets: Vec<f64>,
    /// Per term, `(sin, cos)` of `omega offsets[j]` for a sine, nothing for the others.
    turns: Vec<Vec<(f64, f64)>>,
}

impl StageSkid {
    /// The samples of `profile` at the `offsets` [s] into each period.
    pub fn new(profile: &SkidProfile, offsets: Vec<f64>) -> Self {
        let turns = profile
            .terms
            .iter()
            .map(|term| match term {
                SkidTerm::Sine { omega, .. } => {
                    offsets.iter().map(|offset| (omega * offset).sin_cos()).collect()
                }
                _ => Vec::new(),
            })
            .collect();
        Self { offsets, turns }
    }

    /// `share * eta(start + offsets[j])` into `samples[j]`, the terms summed in order.
    pub fn fill(&self, profile: &SkidProfile, start: f64, share: f64, samples: &mut [f64]) {
        samples.fill(0.0);
        for (term, turns) in profile.terms.iter().zip(&self.turns) {
            if let SkidTerm::Sine { amplitude, omega, phase } = term {
                let (s, c) = (omega * start + phase).sin_cos();
                for (sample, (sin_turn, cos_turn)) in samples.iter_mut().zip(turns) {
                    *sample += amplitude * (s * cos_turn + c * sin_turn);
                }
            } else {
                for (sample, offset) in samples.iter_mut().zip(&self.offsets) {
                    *sample += term.eta(start + offset);
                }
            }
        }
        for sample in samples.iter_mut() {
            *sample *= share;
        }
    }
}

/// One sampling period of seed eq. 6 by RK4 over `n` substeps with the command `[v, w]` held
/// and `eta_samples` as for [`rk4_period`](crate::plant::rk4_period) (`2 n + 1` of them): the same integrator, with the
/// heading's sine and cosine at the stages turned by rotation. Under a held command the heading
/// moves by `w h / 2` from stage to stage, so two `sin_cos` a period serve all `4 n` field
/// evaluations (RK4's two midpoint stages share their heading); the result is
/// [`rk4_period`](crate::plant::rk4_period)'s to rounding.
pub fn unicycle_rk4_period(x: &[f64; 3], u: &[f64; 2], eta_samples: &[f64], period: f64) -> [f64; 3] {
    let substeps = (eta_samples.len() - 1) / 2;
    let h = period / substeps as f64;
    let [v, w] = *u;
    let (mut s, mut c) = x[2].sin_cos();
    let (sd, cd) = (0.5 * h * w).sin_cos();
    let mut state = *x;
    for step in 0..substeps {
        let (eta0, eta_mid, eta1) =
            (eta_samples[2 * step], eta_samples[2 * step + 1], eta_samples[2 * step + 2]);
        let (s_mid, c_mid) = (s * cd + c * sd, c * cd - s * sd);
        let (s_end, c_end) = (s_mid * cd + c_mid * sd, c_mid * cd - s_mid * sd);
        let k1 = [v * c + eta0 * s, v * s - eta0 * c];
        let k2 = [v * c_mid + eta_mid * s_mid, v * s_mid - eta_mid * c_mid];
        let k4 = [v * c_end + eta1 * s_end, v * s_end - eta1 * c_end];
        for i in 0..2 {
            state[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k2[i] + k4[i]);
        }
        state[2] += h / 6.0 * (w + 2.0 * w + 2.0 * w + w);
        (s, c) = (s_end, c_end);
    }
    state
}

/// [`unicycle_rk4_period`] with its arguments checked as [`rk4_period`](crate::plant::rk4_period) checks them: what the
/// Python plant (`mactrack._core.plant_step`) runs, so that both loops integrate alike.
pub fn checked_unicycle_rk4_period(
    x: &[f64; 3],
    u: &[f64; 2],
    eta_samples: &[f64],
    period: f64,
) -> Result<[f64; 3], Error> {
    crate::plant::check_period_arguments(x, u, eta_samples, period)?;
    Ok(unicycle_rk4_period(x, u, eta_samples, period))
}

/// The simulated robot: `[plant]` and the robot's limits.
#[derive(Clone, Debug, PartialEq)]
pub struct PlantSpec {
    /// RK4 substeps per sampling period.
    pub substeps: usize,
    /// Input delay of the robot [samples].
    pub delay_steps: usize,
    /// Time constant of the wheels' speed loops [s] (0: ideal wheels).
    pub wheel_time_constant: f64,
    /// Rim speed above which the skid acts in full [m/s] (0: at any speed).
    pub full_speed: f64,
}

/// The noise of the sensors on the pose: per-axis position and heading standard deviations.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorSpec {
    /// Seed of the noise.
    pub seed: u64,
    /// [m]
    pub position_noise: f64,
    /// [rad]
    pub heading_noise: f64,
}

/// Everything one run needs besides the controller's settings.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSpec {
    /// Sampling periods `N`.
    pub steps: usize,
    /// Start pose `[x, y, theta]`.
    pub start: [f64; 3],
    /// The reference pose at `k T`, `k = 0 .. N + sigma` (at least `N + sigma + 1` rows).
    pub reference: Vec<[f64; 3]>,
    /// The skid of the plant.
    pub skid: SkidProfile,
    /// The simulated robot.
    pub plant: PlantSpec,
    /// The sensors, or `None` for the true pose.
    pub sensors: Option<SensorSpec>,
    /// The sensors' noise `[dx, dy, dtheta]` at each sample `k = 0 .. N`, drawn elsewhere: when
    /// given, it is added instead of the draws of `sensors`.
    pub noise: Option<Vec<[f64; 3]>>,
    /// The settled metrics leave out `t < settle_time` [s].
    pub settle_time: f64,
}

/// The measurement noise `[dx, dy, dtheta]` of `samples` samples: standard normal draws of
/// ChaCha8 seeded with `seed`, three a sample in that order, scaled by `scale`. Every simulator
/// of the package draws the sensors' noise here.
pub fn sensor_noise(seed: u64, samples: usize, scale: [f64; 3]) -> Vec<[f64; 3]> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..samples)
        .map(|_| {
            core::array::from_fn(|i| {
                let draw: f64 = StandardNormal.sample(&mut rng);
                draw * scale[i]
            })
        })
        .collect()
}

/// The metrics of docs/scenarios.md for one run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunMetrics {
    /// RMS position error over the run [m].
    pub rms_pos: f64,
    /// Largest position error [m].
    pub max_pos: f64,
    /// RMS position error once settled [m].
    pub rms_pos_settled: f64,
    /// Largest position error once settled [m].
    pub max_pos_settled: f64,
    /// 95th percentile of the settled position error [m].
    pub p95_pos_settled: f64,
    /// RMS heading error once settled [rad].
    pub rms_heading_settled: f64,
    /// RMS cross-track error once settled [m].
    pub rms_cross_track_settled: f64,
    /// `sum(v^2 + w^2) T`.
    pub control_effort: f64,
    /// RMS of `dw / dt` [rad/s^2].
    pub rms_dw: f64,
    /// Share of commands at a limit.
    pub saturated_fraction: f64,
    /// Commands whose solve did not converge.
    pub solver_failures: usize,
    /// Median, 99th percentile and largest compute time of a command [us], when timed.
    pub step_time_us: Option<[f64; 3]>,
}

/// The time series of a run (docs/scenarios.md), as the Python `SimResult` holds them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunSeries {
    /// True pose, `N + 1` rows.
    pub state: Vec<[f64; 3]>,
    /// What the controller saw, `N + 1` rows.
    pub measured: Vec<[f64; 3]>,
    /// The profile's `eta` at each sample, `N + 1` rows.
    pub eta: Vec<f64>,
    /// Commands issued, `N` rows.
    pub control: Vec<[f64; 2]>,
    /// Commands the plant ran, `N` rows.
    pub applied: Vec<[f64; 2]>,
    /// The skid the law used and its rate.
    pub eta_used: Vec<f64>,
    /// [m/s^2]
    pub eta_rate_used: Vec<f64>,
    /// How each command's solve ended.
    pub status: Vec<SolveStatus>,
    /// Compute time of each command [us] (0 when not timed).
    pub step_time_us: Vec<f64>,
    /// Iterations of each solve.
    pub solve_iterations: Vec<u32>,
    /// Residual of each solve.
    pub solve_residual: Vec<f64>,
    /// What the encoders measured over the period before each sample (`None` at `k = 0`).
    pub odometry: Vec<Option<[f64; 2]>>,
}

/// What a run gives: its metrics and, on request, its time series.
#[derive(Clone, Debug, PartialEq)]
pub struct RunOutput {
    /// The metrics.
    pub metrics: RunMetrics,
    /// The time series, when recorded.
    pub series: Option<RunSeries>,
}

/// The robot's limits as the plant applies them (`mactrack.kinematics.limit_command`).
#[derive(Clone, Copy, Debug)]
struct Limits {
    v_max: f64,
    w_max: f64,
    axle_length: f64,
    wheel_radius: f64,
    wheel_speed_max: Option<f64>,
}

impl Limits {
    fn of(settings: &ControllerSettings) -> Self {
        Self {
            v_max: settings.v_max,
            w_max: settings.w_max,
            axle_length: settings.axle_length,
            wheel_radius: settings.wheel_radius,
            wheel_speed_max: settings.wheel_speed_max,
        }
    }

    /// Each rim speed clipped to `wheel_radius * wheel_speed_max`, then `|v|`, `|w|` clipped.
    fn limit(&self, [v, w]: [f64; 2]) -> [f64; 2] {
        let (mut v, mut w) = (v, w);
        if let Some(max) = self.wheel_speed_max {
            let rim = self.wheel_radius * max;
            let half = 0.5 * self.axle_length;
            let (left, right) = ((v - half * w).clamp(-rim, rim), (v + half * w).clamp(-rim, rim));
            v = 1.0 * (right + left) / 2.0;
            w = 1.0 * (right - left) / self.axle_length;
        }
        [v.clamp(-self.v_max, self.v_max), w.clamp(-self.w_max, self.w_max)]
    }

    /// Whether a command sits at a limit (the metrics' `saturated_fraction`).
    fn saturated(&self, [v, w]: [f64; 2]) -> bool {
        let tolerance = 1e-9;
        let mut at = v.abs() >= self.v_max - tolerance || w.abs() >= self.w_max - tolerance;
        if let Some(max) = self.wheel_speed_max {
            let half = 0.5 * self.axle_length;
            let left = ((v - half * w) / self.wheel_radius).abs();
            let right = ((v + half * w) / self.wheel_radius).abs();
            at |= left >= max - tolerance || right >= max - tolerance;
        }
        at
    }
}

/// The share of `eta` acting on a robot whose faster rim moves at `rim` [m/s]
/// (`mactrack.skid.skid_share`).
fn skid_share(rim: f64, full_speed: f64) -> f64 {
    if full_speed <= 0.0 {
        1.0
    } else {
        (rim.abs() / full_speed).min(1.0)
    }
}

/// Runs one closed loop: `tracker` (reset first) with the robot limits of `settings` on the
/// plant of `spec`. `record` keeps the time series; `timed` measures each command's compute
/// time (the metrics' `step_time_us`; a run that is not timed gives the same numbers on any
/// machine).
pub fn run_closed_loop(
    settings: &ControllerSettings,
    tracker: &mut MacTracker,
    spec: &RunSpec,
    record: bool,
    timed: bool,
) -> Result<RunOutput, Error> {
    let steps = spec.steps;
    let period = settings.period;
    let sigma = tracker.law().sigma();
    if steps == 0 {
        return Err(Error::OutOfRange { name: "steps", value: 0.0, expected: "at least 1 sample" });
    }
    if spec.reference.len() < steps + sigma + 1 {
        return Err(Error::Inconsistent {
            name: "reference",
            reason: format!(
                "has {} rows: expected steps + sigma + 1 = {} (the reference at k T, k = 0 .. N + sigma)",
                spec.reference.len(),
                steps + sigma + 1
            ),
        });
    }
    let substeps = spec.plant.substeps.max(1);
    for term in &spec.skid.terms {
        term.validate()?;
    }
    tracker.reset();
    let limits = Limits::of(settings);
    let wants_eta = tracker.skid().name() == "known";
    let drawn;
    let noise: &[[f64; 3]] = match (&spec.noise, spec.sensors) {
        (Some(given), _) => {
            if given.len() < steps + 1 {
                return Err(Error::Inconsistent {
                    name: "noise",
                    reason: format!("has {} rows: expected steps + 1 = {}", given.len(), steps + 1),
                });
            }
            given
        }
        (None, Some(s)) => {
            drawn = sensor_noise(s.seed, steps + 1, [s.position_noise, s.position_noise, s.heading_noise]);
            &drawn
        }
        (None, None) => {
            drawn = vec![[0.0; 3]; steps + 1];
            &drawn
        }
    };
    let sample_eta = |k: usize| spec.skid.eta(k as f64 * period);

    let mut state = spec.start;
    let mut wheels = [0.0; 2];
    let mut odometry: Option<[f64; 2]> = None;
    let mut line: VecDeque<[f64; 2]> = std::iter::repeat_n([0.0; 2], spec.plant.delay_steps).collect();
    let mut eta_samples = vec![0.0; 2 * substeps + 1];
    let stage_skid = StageSkid::new(
        &spec.skid,
        (0..=2 * substeps).map(|j| j as f64 * period / (2 * substeps) as f64).collect(),
    );

    let mut series = record.then(|| RunSeries {
        state: Vec::with_capacity(steps + 1),
        measured: Vec::with_capacity(steps + 1),
        eta: Vec::with_capacity(steps + 1),
        control: Vec::with_capacity(steps),
        applied: Vec::with_capacity(steps),
        eta_used: Vec::with_capacity(steps),
        eta_rate_used: Vec::with_capacity(steps),
        status: Vec::with_capacity(steps),
        step_time_us: Vec::with_capacity(steps),
        solve_iterations: Vec::with_capacity(steps),
        solve_residual: Vec::with_capacity(steps),
        odometry: Vec::with_capacity(steps),
    });
    let mut metrics = MetricsAccumulator::new(steps, period, spec.settle_time);
    let mut step_times = if timed { Vec::with_capacity(steps) } else { Vec::new() };

    for (k, n) in noise.iter().take(steps).enumerate() {
        let eta_k = sample_eta(k);
        let n = *n;
        let measured = [state[0] + n[0], state[1] + n[1], state[2] + n[2]];
        let sensed = Sensed {
            pose: measured,
            eta: wants_eta.then_some(eta_k),
            odometry: if k > 0 { odometry } else { None },
            imu: None,
            measurement: Measurement::Pose,
        };
        let (now, next) = (&spec.reference[k + sigma - 1], &spec.reference[k + sigma]);
        let before = timed.then(Instant::now);
        let step = tracker.step(&sensed, now, next)?;
        let elapsed = before.map_or(0.0, |b| b.elapsed().as_nanos() as f64 / 1000.0);
        if timed {
            step_times.push(elapsed);
        }
        let command = step.step.control;
        metrics.sample(k, &state, &spec.reference[k]);
        metrics.command(command, step.step.report.status, limits.saturated(command));

        // the plant: the command due now, within the robot's limits, over one period
        line.push_back(limits.limit(command));
        let applied = line.pop_front().unwrap_or([0.0; 2]);
        let half = 0.5 * settings.axle_length;
        let rim = (applied[0] - half * applied[1]).abs().max((applied[0] + half * applied[1]).abs());
        let share = skid_share(rim, spec.plant.full_speed);
        stage_skid.fill(&spec.skid, k as f64 * period, share, &mut eta_samples);
        if let Some(record) = series.as_mut() {
            record.state.push(state);
            record.measured.push(measured);
            record.eta.push(eta_k);
            record.control.push(command);
            record.applied.push(applied);
            record.eta_used.push(step.skid.eta);
            record.eta_rate_used.push(step.skid.eta_rate);
            record.status.push(step.step.report.status);
            record.step_time_us.push(elapsed);
            record.solve_iterations.push(step.step.report.iterations);
            record.solve_residual.push(step.step.report.residual);
            record.odometry.push(sensed.odometry);
        }
        if spec.plant.wheel_time_constant > 0.0 {
            let (pose, end, mean) = lagged_period(
                &state,
                &wheels,
                &applied,
                &eta_samples,
                period,
                spec.plant.wheel_time_constant,
            )?;
            state = pose;
            wheels = end;
            odometry = Some(mean);
        } else {
            state = unicycle_rk4_period(&state, &applied, &eta_samples, period);
            odometry = Some(applied);
        }
    }
    metrics.sample(steps, &state, &spec.reference[steps]);
    if let Some(record) = series.as_mut() {
        let n = noise[steps];
        record.state.push(state);
        record.measured.push([state[0] + n[0], state[1] + n[1], state[2] + n[2]]);
        record.eta.push(sample_eta(steps));
    }
    let step_time_us = timed.then(|| {
        let mut sorted = step_times;
        sorted.sort_by(f64::total_cmp);
        [percentile(&sorted, 50.0), percentile(&sorted, 99.0), sorted[sorted.len() - 1]]
    });
    Ok(RunOutput { metrics: metrics.finish(step_time_us), series })
}

/// Runs a configured closed loop: the tracker of `settings` on `spec`.
pub fn simulate(
    settings: &ControllerSettings,
    spec: &RunSpec,
    record: bool,
    timed: bool,
) -> Result<RunOutput, Error> {
    let mut tracker = settings.tracker()?;
    run_closed_loop(settings, &mut tracker, spec, record, timed)
}

/// The metrics of `mactrack.metrics.compute_metrics`, gathered along the run.
struct MetricsAccumulator {
    period: f64,
    settle_time: f64,
    position: Vec<f64>,
    settled_position: Vec<f64>,
    settled_heading_sq: Vec<f64>,
    settled_cross_sq: Vec<f64>,
    effort: Vec<f64>,
    dw_sq: Vec<f64>,
    last_w: Option<f64>,
    saturated: usize,
    failures: usize,
    commands: usize,
}

impl MetricsAccumulator {
    fn new(steps: usize, period: f64, settle_time: f64) -> Self {
        Self {
            period,
            settle_time,
            position: Vec::with_capacity(steps + 1),
            settled_position: Vec::with_capacity(steps + 1),
            settled_heading_sq: Vec::with_capacity(steps + 1),
            settled_cross_sq: Vec::with_capacity(steps + 1),
            effort: Vec::with_capacity(steps),
            dw_sq: Vec::with_capacity(steps),
            last_w: None,
            saturated: 0,
            failures: 0,
            commands: 0,
        }
    }

    fn sample(&mut self, k: usize, state: &[f64; 3], reference: &[f64; 3]) {
        let (dx, dy) = (state[0] - reference[0], state[1] - reference[1]);
        let position = dx.hypot(dy);
        self.position.push(position);
        if k as f64 * self.period >= self.settle_time {
            let theta_r = reference[2];
            let heading = wrap(state[2] - theta_r);
            let cross = -theta_r.sin() * dx + theta_r.cos() * dy;
            self.settled_position.push(position);
            self.settled_heading_sq.push(heading * heading);
            self.settled_cross_sq.push(cross * cross);
        }
    }

    fn command(&mut self, [v, w]: [f64; 2], status: SolveStatus, saturated: bool) {
        self.effort.push(v * v + w * w);
        if let Some(last) = self.last_w {
            let dw = (w - last) / self.period;
            self.dw_sq.push(dw * dw);
        }
        self.last_w = Some(w);
        self.saturated += usize::from(saturated);
        self.failures += usize::from(status != SolveStatus::Converged);
        self.commands += 1;
    }

    fn finish(self, step_time_us: Option<[f64; 3]>) -> RunMetrics {
        let rms = |squares: &[f64]| (pairwise_sum(squares) / squares.len() as f64).sqrt();
        let squares = |values: &[f64]| values.iter().map(|v| v * v).collect::<Vec<f64>>();
        let max = |values: &[f64]| values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let mut settled = self.settled_position.clone();
        settled.sort_by(f64::total_cmp);
        RunMetrics {
            rms_pos: rms(&squares(&self.position)),
            max_pos: max(&self.position),
            rms_pos_settled: rms(&squares(&self.settled_position)),
            max_pos_settled: max(&self.settled_position),
            p95_pos_settled: percentile(&settled, 95.0),
            rms_heading_settled: rms(&self.settled_heading_sq),
            rms_cross_track_settled: rms(&self.settled_cross_sq),
            control_effort: pairwise_sum(&self.effort) * self.period,
            rms_dw: if self.dw_sq.is_empty() { 0.0 } else { rms(&self.dw_sq) },
            saturated_fraction: self.saturated as f64 / self.commands as f64,
            solver_failures: self.failures,
            step_time_us,
        }
    }
}

/// An angle wrapped to (-pi, pi]: `pi - mod(pi - a, 2 pi)`.
fn wrap(angle: f64) -> f64 {
    let pi = core::f64::consts::PI;
    pi - (pi - angle).rem_euclid(2.0 * pi)
}

/// The `q`-th percentile of sorted values, linear between the order statistics (NumPy's
/// default method, in its arithmetic).
pub fn percentile(sorted: &[f64], q: f64) -> f64 {
    let n = sorted.len();
    if n == 0 {
        return f64::NAN;
    }
    let index = q / 100.0 * (n - 1) as f64;
    let below = index.floor();
    let t = index - below;
    let lo = below as usize;
    let hi = (lo + 1).min(n - 1);
    let (a, b) = (sorted[lo], sorted[hi]);
    let difference = b - a;
    if t >= 0.5 {
        b - difference * (1.0 - t)
    } else {
        a + difference * t
    }
}

/// A sum in NumPy's order (pairwise in blocks of eight, as `np.sum` adds a contiguous array).
fn pairwise_sum(values: &[f64]) -> f64 {
    let n = values.len();
    if n < 8 {
        let mut total = 0.0;
        for v in values {
            total += v;
        }
        total
    } else if n <= 128 {
        let mut r = [0.0; 8];
        r.copy_from_slice(&values[..8]);
        let mut i = 8;
        while i < n - n % 8 {
            for (j, slot) in r.iter_mut().enumerate() {
                *slot += values[i + j];
            }
            i += 8;
        }
        let mut total = (r[0] + r[1]) + (r[2] + r[3]) + ((r[4] + r[5]) + (r[6] + r[7]));
        for v in &values[i..] {
            total += v;
        }
        total
    } else {
        let half = (n / 2) - (n / 2) % 8;
        pairwise_sum(&values[..half]) + pairwise_sum(&values[half..])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::SkiddingUnicycle;
    use crate::plant::rk4_period;

    fn spec(steps: usize, sensors: Option<SensorSpec>) -> RunSpec {
        // a straight reference along x at 0.3 m/s, robot starting on it
        let reference = (0..steps + 10).map(|k| [0.3 * 0.1 * k as f64, 0.0, 0.0]).collect();
        RunSpec {
            steps,
            start: [0.0, 0.05, 0.0],
            reference,
            skid: SkidProfile { terms: vec![SkidTerm::Constant(0.02)] },
            plant: PlantSpec { substeps: 4, delay_steps: 0, wheel_time_constant: 0.0, full_speed: 0.05 },
            sensors,
            noise: None,
            settle_time: 2.0,
        }
    }

    #[test]
    fn a_run_converges_to_a_straight_line_and_reports_its_series() {
        let settings = ControllerSettings::default();
        let out = simulate(&settings, &spec(100, None), true, true).unwrap();
        let series = out.series.unwrap();
        assert_eq!(series.state.len(), 101);
        assert_eq!(series.control.len(), 100);
        assert!(out.metrics.rms_pos_settled < 0.02, "{:?}", out.metrics);
        assert!(out.metrics.step_time_us.is_some());
        assert_eq!(out.metrics.solver_failures, 0);
    }

    #[test]
    fn seeded_noise_repeats_and_has_its_scale() {
        let a = sensor_noise(7, 20000, [0.01, 0.01, 0.1]);
        assert_eq!(a, sensor_noise(7, 20000, [0.01, 0.01, 0.1]));
        assert_ne!(a, sensor_noise(8, 20000, [0.01, 0.01, 0.1]));
        let std = |i: usize| (a.iter().map(|n| n[i] * n[i]).sum::<f64>() / a.len() as f64).sqrt();
        assert!((std(0) - 0.01).abs() < 0.0003 && (std(2) - 0.1).abs() < 0.003);
    }

    #[test]
    fn untimed_runs_repeat_exactly() {
        let settings = ControllerSettings::default();
        let sensors = Some(SensorSpec { seed: 3, position_noise: 0.005, heading_noise: 0.01 });
        let a = simulate(&settings, &spec(80, sensors), false, false).unwrap();
        let b = simulate(&settings, &spec(80, sensors), false, false).unwrap();
        assert_eq!(a, b);
        assert!(a.metrics.step_time_us.is_none());
    }

    #[test]
    fn the_rotated_rk4_is_the_generic_rk4_to_rounding() {
        let profile = SkidProfile {
            terms: vec![
                SkidTerm::Constant(0.03),
                SkidTerm::Sine { amplitude: 0.05, omega: 0.7, phase: 0.4 },
                SkidTerm::Steps { times: vec![3.03], values: vec![0.0, 0.02] },
            ],
        };
        let (period, n) = (0.1, 20);
        let stage: Vec<f64> = (0..=2 * n).map(|j| j as f64 * period / (2 * n) as f64).collect();
        let mut x = [0.3, -0.2, 2.9];
        for k in 0..400 {
            let start = k as f64 * period;
            let direct: Vec<f64> = stage.iter().map(|o| profile.eta(start + o)).collect();
            let u = [0.4 + 0.1 * (k as f64).sin(), 1.5 * (0.1 * k as f64).cos()];
            let generic = rk4_period(&SkiddingUnicycle, &x, &u, &direct, period).unwrap();
            let rotated = unicycle_rk4_period(&x, &u, &direct, period);
            for i in 0..3 {
                assert!((generic[i] - rotated[i]).abs() < 1e-14, "{k}: {generic:?} {rotated:?}");
            }
            x = generic;
        }
    }

    #[test]
    fn the_stage_samples_are_the_profile_at_the_stage_times() {
        let profile = SkidProfile {
            terms: vec![
                SkidTerm::Constant(0.03),
                SkidTerm::Sine { amplitude: 0.05, omega: 0.5, phase: 0.4 },
                SkidTerm::Steps { times: vec![3.03], values: vec![0.0, 0.02] },
                SkidTerm::Sine { amplitude: 0.02, omega: 3.0, phase: -1.0 },
            ],
        };
        let (period, n) = (0.1, 20);
        let offsets: Vec<f64> = (0..=2 * n).map(|j| j as f64 * period / (2 * n) as f64).collect();
        let stage_skid = StageSkid::new(&profile, offsets.clone());
        let mut samples = vec![0.0; 2 * n + 1];
        for k in 0..2000 {
            let start = k as f64 * period;
            stage_skid.fill(&profile, start, 0.7, &mut samples);
            for (sample, offset) in samples.iter().zip(&offsets) {
                let direct = 0.7 * profile.eta(start + offset);
                // the sines' arguments reach 600 rad, whose ulp is 1e-13
                assert!((sample - direct).abs() < 1e-14, "{k}: {sample} {direct}");
            }
        }
    }

    #[test]
    fn percentile_and_sum_follow_numpy() {
        let sorted = [1.0, 2.0, 4.0, 8.0];
        assert_eq!(percentile(&sorted, 50.0), 3.0);
        assert_eq!(percentile(&sorted, 100.0), 8.0);
        assert!((percentile(&sorted, 95.0) - 7.4).abs() < 1e-12);
        let values: Vec<f64> = (0..1000).map(|i| i as f64).collect();
        assert_eq!(pairwise_sum(&values), 499500.0);
    }

    #[test]
    fn skid_terms_are_summed_in_the_profile() {
        let profile = SkidProfile {
            terms: vec![
                SkidTerm::Constant(0.01),
                SkidTerm::Steps { times: vec![1.0, 2.0], values: vec![0.0, 0.1, 0.2] },
                SkidTerm::Table { times: vec![0.0, 10.0], values: vec![0.0, 1.0] },
            ],
        };
        assert!((profile.eta(1.0) - (0.01 + 0.1 + 0.1)).abs() < 1e-15);
        assert!((profile.eta(20.0) - (0.01 + 0.2 + 1.0)).abs() < 1e-15);
        assert!((profile.eta(-1.0) - 0.01).abs() < 1e-15);
    }
}
