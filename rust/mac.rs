//! The MAC law of seed §4: prediction (eq. 20), reference trajectory (eq. 21) and the solve of
//! eq. 22-25 for the input, `u(k) = Psi_0(x_m(k), zeta)`, on the unicycle of eq. 6 with the
//! skid velocity entering the model when known (eq. 27-28).
//!
//! One call of [`MacLaw::step`] at sample `k` with relative order `sigma = d + 1`:
//! 1. the model state `x_m(k)`: the measured pose ([`Prediction::Measured`]), or the seed's
//!    online simulation `x_m(k+1) = Phi(x_m(k), u(k))` ([`Prediction::OpenLoop`]);
//! 2. `xbar`: `x_m(k)` run through `Phi` over the `d` commands already sent (eq. 14);
//! 3. eq. 20: `yhat(k+sigma-1) = y(k) + h(xbar) - h(x_m(k))`;
//! 4. the reference outputs at `(k+sigma-1)T` and `(k+sigma)T`, with the heading shifted by the
//!    crab angle `asin(eta / v_r)` when `crab` is on (eta forecast for each of the two samples):
//!    under skid, H stays on the path only if the robot points that much to the side the skid
//!    comes from. With a `lateral_time_constant` `tau > 0` the angle at `(k+sigma)T` also turns
//!    H back onto the path: `-e_lat / (v_r tau)` for H's lateral offset `e_lat` at
//!    `(k+sigma-1)T` (beyond the seed: tracking C alone leaves H's offset unseen, since
//!    `H = C - c (cos th, sin th)`, so an error in the skid's crab angle would stay in H);
//! 5. eq. 21: `y_d = y_sp(k+sigma) + epsilon (yhat(k+sigma-1) - anchor)`, where the anchor is
//!    `y_sp(k+sigma-1)` in the tracking form (the gap to the moving reference shrinks by
//!    `epsilon` per step) or `y_sp(k+sigma)` in the seed's set-point form
//!    (`y_d = (1 - epsilon) y_sp + epsilon yhat`);
//! 6. eq. 22-24: `u(k)` minimises `|W (h(Phi(xbar, u)) + y(k) - h(x_m(k)) - y_d)|^2` over the
//!    admissible inputs, warm-started at the previous command extrapolated by its last change
//!    (other starts if the solve does not converge from there).
//!
//! The hot path allocates nothing: the delay queue is allocated once, at construction.

use crate::bounds::InputBounds;
use crate::dynamics::{Dynamics, LawState, MapRing};
use crate::error::{check_finite, Error};
use crate::output::{wrap_angle, OutputMap};
use crate::relative_order::{rank, relative_order};
use crate::ring::{Dual, Dual2, Ring};
use crate::solve::{
    solve_bounded_least_squares, Linearization, Residual, SolveReport, SolveStatus, SolverSettings,
};

/// The largest input delay, in samples, the law accepts.
pub const MAX_DELAY_STEPS: usize = 50;

/// The largest crab angle the reference asks for: `|eta| / v_r` is limited to `sin` of it.
pub const MAX_CRAB_ANGLE: f64 = core::f64::consts::FRAC_PI_3;

/// Which form of the reference trajectory of eq. 21.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReferenceForm {
    /// `y_d = y_sp(k+sigma) + epsilon (yhat(k+sigma-1) - y_sp(k+sigma-1))`: for a moving
    /// reference, the gap shrinks by `epsilon` per step.
    Tracking,
    /// `y_d = (1 - epsilon) y_sp(k+sigma) + epsilon yhat(k+sigma-1)`: eq. 21 as written.
    Setpoint,
}

/// Where the model state `x_m(k)` of eq. 20 comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Prediction {
    /// `x_m(k)` is the measured (or estimated) pose: the output correction of eq. 20 is zero.
    Measured,
    /// `x_m(k+1) = Phi(x_m(k), u(k))`, simulated online from the first measured pose, as in the
    /// seed; eq. 20 adds the measured output error `y(k) - h(x_m(k))`.
    OpenLoop,
}

/// Settings of the law, derived from validated [`crate::settings::ControllerSettings`] (the
/// owner of every default and range): `ControllerSettings::law_settings`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MacSettings {
    /// Sampling period `T` [s].
    pub period: f64,
    /// Truncation order `M` of the Taylor map (eq. 8).
    pub order: usize,
    /// Filter parameter of eq. 21, `0 <= epsilon < 1`.
    pub epsilon: f64,
    /// The controlled output.
    pub output: OutputMap,
    /// Form of eq. 21.
    pub reference: ReferenceForm,
    /// Source of `x_m(k)`.
    pub prediction: Prediction,
    /// Shift the reference heading by the crab angle under skid.
    pub crab: bool,
    /// Time constant `tau` [s] over which the crab angle turns H's lateral offset from the path
    /// back to zero (module docs, step 4); 0 turns it off, else `tau >= T`. Needs `crab`
    /// and the point output.
    pub lateral_time_constant: f64,
    /// Input delay `d` [samples]; `sigma = d + 1`.
    pub delay_steps: usize,
    /// Time constant of the wheels' speed loops the model carries [s]; 0: ideal wheels
    /// ([`crate::dynamics`]).
    pub wheel_lag: f64,
    /// Admissible inputs.
    pub bounds: InputBounds,
    /// Settings of the solve.
    pub solver: SolverSettings,
}

/// The skid velocity the model uses over the coming steps: `eta` at the current sample and its
/// rate, so step `j` (starting at `(k+j)T`) uses the mean `eta + eta_rate (j + 1/2) T` (eq. 27);
/// and how far the law may rely on the pose it is given for H's lateral correction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SkidForecast {
    /// `eta(k)` [m/s].
    pub eta: f64,
    /// `d eta / dt` [m/s^2]; zero when `eta` is held, as in eq. 27.
    pub eta_rate: f64,
    /// The share of H's lateral correction applied, in `[0, 1]`: 1 unless a consistency
    /// monitor ([`crate::consistency`]) doubts the estimated pose.
    pub trust: f64,
}

impl Default for SkidForecast {
    fn default() -> Self {
        Self { eta: 0.0, eta_rate: 0.0, trust: 1.0 }
    }
}

impl SkidForecast {
    /// `eta` held over every step.
    pub fn held(eta: f64) -> Self {
        Self { eta, ..Self::default() }
    }

    /// The mean over step `step` (from `(k+step)T` to `(k+step+1)T`).
    #[inline]
    fn over_step(&self, step: usize, period: f64) -> f64 {
        self.eta + self.eta_rate * (step as f64 + 0.5) * period
    }

    /// The value at sample `k + steps`.
    #[inline]
    fn at_sample(&self, steps: usize, period: f64) -> f64 {
        self.eta + self.eta_rate * steps as f64 * period
    }

    fn is_zero(&self) -> bool {
        self.eta == 0.0 && self.eta_rate == 0.0
    }
}

/// The result of one step of the law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MacStep {
    /// The command `u(k) = [v, w]` issued now; always finite and admissible.
    pub control: [f64; 2],
    /// The command the plant applies during this period: `u(k - d)`.
    pub applied: [f64; 2],
    /// The mean speeds `[v, w]` the wheels deliver over this period under `applied`, by the
    /// model ([`crate::dynamics`]): `applied` itself for ideal wheels.
    pub moved: [f64; 2],
    /// How the solve went.
    pub report: SolveReport,
}

/// The MAC controller of seed §4 for the unicycle of eq. 6.
#[derive(Clone, Debug)]
pub struct MacLaw {
    settings: MacSettings,
    sigma: usize,
    dynamics: Dynamics,
    /// The speeds the wheels deliver at this sample, by the model's account of the commands
    /// applied (the commands themselves for ideal wheels).
    wheels: [f64; 2],
    /// The `d` commands sent but not yet applied; `queue[(head + j) % d]` is the `j`-th oldest.
    queue: Vec<[f64; 2]>,
    head: usize,
    model_state: Option<LawState>,
    /// The last two commands, newest first, for the warm start.
    previous: [[f64; 2]; 2],
    /// The last step's `reference_next` and the crab angle it was given.
    previous_reference: Option<([f64; 3], f64)>,
}

impl MacLaw {
    /// The law for `settings`; finds `sigma` from eq. 13 and checks that eq. 18 is locally
    /// solvable for the input.
    pub fn new(settings: MacSettings) -> Result<Self, Error> {
        let dynamics = Dynamics::new(settings.order, settings.period, Some(settings.wheel_lag))?;
        let nominal_input = [0.5 * settings.bounds.v_max(), 0.0];
        let found = relative_order(
            &settings.output,
            settings.order,
            settings.period,
            settings.delay_steps,
            &[0.0; 3],
            &nominal_input,
        )?;
        // with lagging wheels the input still reaches the output within the period (through
        // the wheels' response); eq. 13's Markov matrix of one step is then that of the
        // lagged map, which must have full rank too
        let lagged_rank = if dynamics.has_lag() {
            rank(&lagged_markov(&dynamics, &settings.output, &nominal_input))
        } else {
            2
        };
        let sigma = match found {
            Some((sigma, markov))
                if sigma == settings.delay_steps + 1 && rank(&markov) == 2 && lagged_rank == 2 =>
            {
                sigma
            }
            _ => {
                return Err(Error::Inconsistent {
                    name: "output",
                    reason: "the input does not reach the output one step after the delay \
                             with full rank (eq. 13, 18)"
                        .into(),
                })
            }
        };
        Ok(Self {
            settings,
            sigma,
            dynamics,
            wheels: [0.0; 2],
            queue: vec![[0.0, 0.0]; settings.delay_steps],
            head: 0,
            model_state: None,
            previous: [[0.0; 2]; 2],
            previous_reference: None,
        })
    }

    /// The settings.
    pub fn settings(&self) -> &MacSettings {
        &self.settings
    }

    /// The relative order `sigma` of eq. 13, `delay_steps + 1`.
    pub fn sigma(&self) -> usize {
        self.sigma
    }

    /// Forgets the queued commands, the online model state and the warm start.
    pub fn reset(&mut self) {
        self.queue.iter_mut().for_each(|q| *q = [0.0, 0.0]);
        self.head = 0;
        self.model_state = None;
        self.wheels = [0.0; 2];
        self.previous = [[0.0; 2]; 2];
        self.previous_reference = None;
    }

    /// One control step at sample `k` (module docs, steps 1-6; docs/LAW.md, steps 1-8).
    ///
    /// `pose` is the measured `[x, y, th]`; `reference_now` and `reference_next` are the
    /// reference poses at `(k+sigma-1)T` and `(k+sigma)T`; `skid` the skid velocity the model
    /// uses. Non-finite arguments are an error; the command is always finite and admissible.
    pub fn step(
        &mut self,
        pose: &[f64; 3],
        reference_now: &[f64; 3],
        reference_next: &[f64; 3],
        skid: SkidForecast,
    ) -> Result<MacStep, Error> {
        check_finite("pose", pose)?;
        check_finite("reference_now", reference_now)?;
        check_finite("reference_next", reference_next)?;
        check_finite("eta", &[skid.eta, skid.eta_rate, skid.trust])?;
        let output = self.settings.output;
        let model_state = self.model_state(pose);
        let xbar = self.run_queue(&model_state, skid);
        let correction = self.output_correction(pose, &model_state);
        let xbar_pose = [xbar[0], xbar[1], xbar[2]];
        let yhat_prev = add(&output.eval(&xbar_pose), &correction);
        let (y_sp_now, y_sp_next) = self.reference_outputs(&xbar_pose, reference_now, reference_next, skid);
        let desired = self.reference_trajectory(&yhat_prev, &y_sp_now, &y_sp_next);
        let zeta: [f64; 3] = core::array::from_fn(|i| desired[i] - correction[i]);
        let (control, report) = self.solve(&xbar, zeta, skid);
        let (applied, moved) = self.record(control, &model_state, skid);
        Ok(MacStep { control, applied, moved, report })
    }

    /// Step 1: the model state `x_m(k)`, the pose or the seed's online simulation, with the
    /// wheels' speeds ([`crate::dynamics`]).
    fn model_state(&mut self, pose: &[f64; 3]) -> LawState {
        let measured = [pose[0], pose[1], pose[2], self.wheels[0], self.wheels[1]];
        match self.settings.prediction {
            Prediction::Measured => measured,
            Prediction::OpenLoop => *self.model_state.get_or_insert(measured),
        }
    }

    /// Step 2 (eq. 14): `xbar`, the model state run through `Phi` over the `d` commands
    /// already sent, oldest first; step `j` uses the skid forecast over it.
    fn run_queue(&self, model_state: &LawState, skid: SkidForecast) -> LawState {
        let (period, d) = (self.settings.period, self.settings.delay_steps);
        (0..d).fold(*model_state, |x, j| {
            let queued = self.queue[(self.head + j) % d];
            self.dynamics.advance(&x, &queued, skid.over_step(j, period))
        })
    }

    /// The output correction of eq. 20, `y(k) - h(x_m(k))`; zero when `x_m(k)` is the pose.
    fn output_correction(&self, pose: &[f64; 3], model_state: &LawState) -> [f64; 3] {
        let output = self.settings.output;
        match self.settings.prediction {
            Prediction::Measured => [0.0; 3],
            Prediction::OpenLoop => output.difference(
                &output.eval(pose),
                &output.eval(&[model_state[0], model_state[1], model_state[2]]),
            ),
        }
    }

    /// Step 5: the reference outputs at `(k+sigma-1)T` and `(k+sigma)T`, crab-consistent when
    /// asked: the angle at `(k+sigma)T` from the skid forecast for that sample and H's lateral
    /// offset; the one at `(k+sigma-1)T` is the angle the previous step gave the same
    /// reference pose, so consecutive steps aim at the same points.
    fn reference_outputs(
        &mut self,
        xbar: &[f64; 3],
        reference_now: &[f64; 3],
        reference_next: &[f64; 3],
        skid: SkidForecast,
    ) -> ([f64; 3], [f64; 3]) {
        let s = &self.settings;
        let (period, output, sigma) = (s.period, s.output, self.sigma);
        let correcting = s.lateral_time_constant > 0.0 && matches!(output, OutputMap::Point { .. });
        let (crab_now, crab_next) = if s.crab && (correcting || !skid.is_zero()) {
            let motion = ReferenceStep::between(reference_now, reference_next, period);
            let correction = if correcting {
                skid.trust * motion.lateral_correction(xbar, reference_now, s.lateral_time_constant)
            } else {
                0.0
            };
            let next = (motion.crab_angle(skid.at_sample(sigma, period)) + correction)
                .clamp(-MAX_CRAB_ANGLE, MAX_CRAB_ANGLE);
            let now = match self.previous_reference {
                Some((pose, angle)) if same_pose(&pose, reference_now) => angle,
                _ => motion.crab_angle(skid.at_sample(sigma - 1, period)),
            };
            (now, next)
        } else {
            (0.0, 0.0)
        };
        self.previous_reference = Some((*reference_next, crab_next));
        (output.eval(&turned(reference_now, crab_now)), output.eval(&turned(reference_next, crab_next)))
    }

    /// Step 6 (eq. 21): `y_d = y_sp(k+sigma) + epsilon (yhat(k+sigma-1) - anchor)`, the anchor
    /// `y_sp(k+sigma-1)` in the tracking form and `y_sp(k+sigma)` in the set-point form.
    ///
    /// With wheels that lag (beyond the seed), a step asks for the share of the gap that a
    /// command of the ideal-wheel size makes them cover: `1 - epsilon` times the share `g` of a
    /// commanded speed change the wheels deliver within the period
    /// ([`Dynamics::response_share`]), so `epsilon` becomes `1 - (1 - epsilon) g`. Inverting
    /// the lag with the full `1 - epsilon` asks for commands `1 / g` times larger, which a
    /// torque-limited wheel answers with ringing and, on a slippery floor, with a slide.
    fn reference_trajectory(
        &self,
        yhat_prev: &[f64; 3],
        y_sp_now: &[f64; 3],
        y_sp_next: &[f64; 3],
    ) -> [f64; 3] {
        let anchor = match self.settings.reference {
            ReferenceForm::Tracking => y_sp_now,
            ReferenceForm::Setpoint => y_sp_next,
        };
        let gap = self.settings.output.difference(yhat_prev, anchor);
        let kept = 1.0 - (1.0 - self.settings.epsilon) * self.dynamics.response_share();
        core::array::from_fn(|i| y_sp_next[i] + kept * gap[i])
    }

    /// Step 7 (eq. 22-25): `u(k)` with `h(Phi(xbar, u)) = zeta` (eq. 24) in the least-squares
    /// sense over the admissible inputs, warm-started at the previous command extrapolated by
    /// its last change; should the solve not reach a root from there, the previous command
    /// itself, standing still, and half speed ahead with turn rates across the range (the map
    /// is periodic in `w T`). A failed solve commands standing still.
    fn solve(&self, xbar: &LawState, zeta: [f64; 3], skid: SkidForecast) -> ([f64; 2], SolveReport) {
        let s = &self.settings;
        let residual = StepResidual {
            output: s.output,
            weights: s.output.weights(),
            zeta,
            xbar: *xbar,
            eta: skid.over_step(s.delay_steps, s.period),
            dynamics: self.dynamics,
        };
        let extrapolated: [f64; 2] =
            core::array::from_fn(|i| 2.0 * self.previous[0][i] - self.previous[1][i]);
        let (half_v, w_max) = (0.5 * s.bounds.v_max(), s.bounds.w_max());
        let starts = [
            extrapolated,
            self.previous[0],
            [0.0, 0.0],
            [half_v, 0.0],
            [half_v, 0.5 * w_max],
            [half_v, -0.5 * w_max],
            [half_v, w_max],
            [half_v, -w_max],
        ];
        let bounds = s.bounds.around(&self.previous[0]);
        let (solution, report) = solve_bounded_least_squares(residual, &starts, &bounds, &s.solver);
        let control = match report.status {
            SolveStatus::Converged | SolveStatus::IterationCap => solution,
            SolveStatus::Singular | SolveStatus::NonFinite => [0.0, 0.0],
        };
        (control, report)
    }

    /// Step 8: the command joins the queue and the one issued `d` steps earlier is applied
    /// now; the wheels and the online model advance with it; the warm start remembers it.
    /// Returns the applied command and the mean wheel speeds it gives over the period.
    fn record(
        &mut self,
        control: [f64; 2],
        model_state: &LawState,
        skid: SkidForecast,
    ) -> ([f64; 2], [f64; 2]) {
        let (period, d) = (self.settings.period, self.settings.delay_steps);
        let applied = if d == 0 {
            control
        } else {
            let oldest = self.queue[self.head];
            self.queue[self.head] = control;
            self.head = (self.head + 1) % d;
            oldest
        };
        if self.settings.prediction == Prediction::OpenLoop {
            let eta_now = skid.over_step(0, period);
            self.model_state = Some(self.dynamics.advance(model_state, &applied, eta_now));
        }
        let moved = self.dynamics.mean_wheels(&self.wheels, &applied);
        self.wheels = self.dynamics.wheels_after(&self.wheels, &applied);
        self.previous = [control, self.previous[0]];
        (applied, moved)
    }
}

/// The residual of eq. 22 at one step: `W (h(Phi(xbar, u)) - zeta)`, heading wrapped for the
/// pose output, with its exact Jacobian and curvature from dual numbers.
struct StepResidual {
    output: OutputMap,
    weights: [f64; 3],
    zeta: [f64; 3],
    xbar: LawState,
    eta: f64,
    dynamics: Dynamics,
}

impl StepResidual {
    /// `h(Phi(xbar, u))` on the ring `R` with `u` its variables.
    #[inline]
    fn output_after<R: MapRing>(&self, u: [R; 2]) -> [R; 3] {
        let x = self.xbar.map(R::constant);
        let next = self.dynamics.advance(&x, &u, R::constant(self.eta));
        self.output.eval(&[next[0], next[1], next[2]])
    }
}

impl Residual for StepResidual {
    #[inline]
    fn linearize(&mut self, u: &[f64; 2]) -> Linearization {
        let y = self.output_after([Dual::variable(u[0], 0), Dual::variable(u[1], 1)]);
        let miss = self.output.difference(&y.map(|yi| yi.re), &self.zeta);
        Linearization {
            residual: core::array::from_fn(|i| self.weights[i] * miss[i]),
            jacobian: core::array::from_fn(|i| y[i].eps.map(|e| self.weights[i] * e)),
        }
    }

    fn curvature(&mut self, u: &[f64; 2]) -> [[f64; 2]; 2] {
        let y = self.output_after([Dual2::variable(u[0], 0), Dual2::variable(u[1], 1)]);
        let miss = self.output.difference(&y.map(|yi| yi.re), &self.zeta);
        core::array::from_fn(|a| {
            core::array::from_fn(|b| {
                (0..3).map(|i| self.weights[i] * miss[i] * self.weights[i] * y[i].hess[a][b]).sum()
            })
        })
    }
}

/// `dh(Phi(x, u)) / du` of the lagged map at rest with the command `u`: eq. 13's Markov matrix
/// of one step for the augmented state.
fn lagged_markov(dynamics: &Dynamics, output: &OutputMap, u: &[f64; 2]) -> nalgebra::DMatrix<f64> {
    let x = [0.0; 5].map(Dual::<2>::constant);
    let next = dynamics.advance(&x, &[Dual::variable(u[0], 0), Dual::variable(u[1], 1)], Dual::constant(0.0));
    let y = output.eval(&[next[0], next[1], next[2]]);
    nalgebra::DMatrix::from_fn(output.dimension(), 2, |i, j| y[i].eps[j])
}

/// The reference's motion over one period, from `reference_now` to `reference_next`: its
/// direction and its speed `v_r`, which the crab angle and the lateral correction need.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReferenceStep {
    /// Unit vector along the step (zero for a standing reference).
    direction: [f64; 2],
    /// `v_r` [m/s].
    speed: f64,
}

impl ReferenceStep {
    /// The step between two reference poses `period` apart.
    pub fn between(reference_now: &[f64; 3], reference_next: &[f64; 3], period: f64) -> Self {
        let (dx, dy) = (reference_next[0] - reference_now[0], reference_next[1] - reference_now[1]);
        let length = dx.hypot(dy);
        if length <= 1e-9 * period {
            return Self { direction: [0.0, 0.0], speed: 0.0 };
        }
        Self { direction: [dx / length, dy / length], speed: length / period }
    }

    /// The crab angle that keeps H on a path run at `v_r` under skid `eta`: with the
    /// body-frame velocity of H `(v, -eta)` along the path tangent, `sin(angle) = eta / v_r`,
    /// `|eta| / v_r` limited to `sin(MAX_CRAB_ANGLE)`. A standing reference gets no crab.
    pub fn crab_angle(&self, eta: f64) -> f64 {
        if self.speed == 0.0 || eta == 0.0 {
            return 0.0;
        }
        let limit = MAX_CRAB_ANGLE.sin();
        (eta / self.speed).clamp(-limit, limit).asin()
    }

    /// The heading shift that turns H back onto the path (module docs, step 4): H's offset
    /// `e_lat` from `reference_now` across the step (positive to the left) asks for
    /// `-e_lat / (v_r tau)`, under which H's lateral velocity `v_r sin(angle)` closes it over
    /// `tau`; limited to `MAX_CRAB_ANGLE`. A standing reference gets none.
    pub fn lateral_correction(&self, h_pose: &[f64; 3], reference_now: &[f64; 3], tau: f64) -> f64 {
        if self.speed == 0.0 {
            return 0.0;
        }
        let [along_x, along_y] = self.direction;
        let lateral = -along_y * (h_pose[0] - reference_now[0]) + along_x * (h_pose[1] - reference_now[1]);
        (-lateral / (self.speed * tau)).clamp(-MAX_CRAB_ANGLE, MAX_CRAB_ANGLE)
    }
}

/// The same pose, headings compared modulo a turn.
#[inline]
fn same_pose(a: &[f64; 3], b: &[f64; 3]) -> bool {
    a[0] == b[0] && a[1] == b[1] && wrap_angle(a[2] - b[2]).abs() <= 1e-12
}

#[inline]
fn turned(pose: &[f64; 3], angle: f64) -> [f64; 3] {
    [pose[0], pose[1], wrap_angle(pose[2] + angle)]
}

#[inline]
fn add(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    core::array::from_fn(|i| a[i] + b[i])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::SkiddingUnicycle;
    use crate::plant::exact_unicycle_step;
    use crate::settings::ControllerSettings;
    use crate::taylor::taylor_step;

    /// The law's settings for `settings`, which must be valid.
    fn law_settings(settings: ControllerSettings) -> MacSettings {
        settings.validate().unwrap();
        settings.law_settings()
    }

    fn defaults() -> MacSettings {
        law_settings(ControllerSettings::default())
    }

    fn straight_reference(k: usize, speed: f64, period: f64) -> [f64; 3] {
        let s = speed * k as f64 * period;
        [s * 0.6, s * 0.8, 0.8f64.atan2(0.6)]
    }

    #[test]
    fn nominal_point_error_shrinks_by_epsilon_each_step() {
        // the seed's law: no lateral correction of H
        let settings = law_settings(ControllerSettings {
            epsilon: Some(0.6),
            lateral_time_constant: Some(0.0),
            ..Default::default()
        });
        let mut law = MacLaw::new(settings).unwrap();
        let output = settings.output;
        let mut x = [0.01, -0.008, 0.9];
        let mut previous_error: Option<f64> = None;
        for k in 0..30 {
            let (r0, r1) = (straight_reference(k, 0.3, 0.1), straight_reference(k + 1, 0.3, 0.1));
            let y = output.eval(&x);
            let sp = output.eval(&turned(&r0, 0.0));
            let error = (y[0] - sp[0]).hypot(y[1] - sp[1]);
            if let Some(e) = previous_error {
                assert!((error - 0.6 * e).abs() < 1e-12 + 1e-9 * e, "step {k}: {error} vs {}", 0.6 * e);
            }
            previous_error = Some(error);
            let step = law.step(&x, &r0, &r1, SkidForecast::default()).unwrap();
            assert_eq!(step.report.status, SolveStatus::Converged);
            x = taylor_step(&SkiddingUnicycle, &x, &step.control, 0.0, 0.1, 3).unwrap();
        }
    }

    /// The late lateral error of H on a straight path when the plant skids `eta_plant` and the
    /// law is told `eta_told`.
    fn late_h_error_under_a_misjudged_skid(lateral_time_constant: f64, eta_told: f64, eta_plant: f64) -> f64 {
        let mut law = MacLaw::new(law_settings(ControllerSettings {
            lateral_time_constant: Some(lateral_time_constant),
            ..Default::default()
        }))
        .unwrap();
        let mut x = [0.0, 0.0, 0.9];
        let mut worst_late = 0.0f64;
        for k in 0..300 {
            let (r0, r1) = (straight_reference(k, 0.3, 0.1), straight_reference(k + 1, 0.3, 0.1));
            let step = law.step(&x, &r0, &r1, SkidForecast::held(eta_told)).unwrap();
            x = exact_unicycle_step(&x, &step.control, eta_plant, 0.1);
            if k > 200 {
                let r = straight_reference(k + 1, 0.3, 0.1);
                worst_late = worst_late.max((x[0] - r[0]).hypot(x[1] - r[1]));
            }
        }
        worst_late
    }

    #[test]
    fn known_constant_skid_with_crab_holds_h_on_a_straight_path() {
        // the exact plant differs from the order-3 map only by truncation
        let late = late_h_error_under_a_misjudged_skid(
            ControllerSettings::default().lateral_time_constant(),
            0.06,
            0.06,
        );
        assert!(late < 1e-5, "H error {late}");
    }

    #[test]
    fn lateral_correction_shrinks_the_offset_a_wrong_crab_angle_leaves_in_h() {
        // told half the skid: the crab angle is short by ~0.1 rad, and C's tracking hides it
        let uncorrected = late_h_error_under_a_misjudged_skid(0.0, 0.03, 0.06);
        let corrected = late_h_error_under_a_misjudged_skid(0.15, 0.03, 0.06);
        assert!(uncorrected > 0.005, "uncorrected H error {uncorrected}");
        // proportional correction: the offset falls by about 1 + c / (v_r tau) = 3.2
        assert!(corrected < 0.4 * uncorrected, "{corrected} vs {uncorrected}");
    }

    #[test]
    fn lateral_correction_turns_h_towards_the_path() {
        let r0 = [0.0, 0.0, 0.0];
        let motion = ReferenceStep::between(&r0, &[0.03, 0.0, 0.0], 0.1);
        // H 3 mm to the left of a path run at 0.3 m/s: turn right, by 0.003 / (0.3 * 0.15)
        let angle = motion.lateral_correction(&[0.0, 0.003, 0.0], &r0, 0.15);
        assert!((angle + 0.003 / (0.3 * 0.15)).abs() < 1e-12, "{angle}");
        assert!(motion.lateral_correction(&[0.0, -0.003, 0.0], &r0, 0.15) > 0.0);
        // along the path is no lateral error; a standing reference asks for nothing
        assert_eq!(motion.lateral_correction(&[0.01, 0.0, 0.0], &r0, 0.15), 0.0);
        let standing = ReferenceStep::between(&r0, &r0, 0.1);
        assert_eq!(standing.lateral_correction(&[0.0, 0.003, 0.0], &r0, 0.15), 0.0);
    }

    #[test]
    fn delayed_plant_is_tracked_when_the_law_knows_the_delay() {
        let settings = law_settings(ControllerSettings { delay_steps: 2, ..Default::default() });
        let mut law = MacLaw::new(settings).unwrap();
        assert_eq!(law.sigma(), 3);
        let mut x = [0.02, 0.0, 0.9];
        let mut last_error = 0.0;
        for k in 0..150 {
            let r0 = straight_reference(k + 2, 0.3, 0.1);
            let r1 = straight_reference(k + 3, 0.3, 0.1);
            let step = law.step(&x, &r0, &r1, SkidForecast::default()).unwrap();
            x = exact_unicycle_step(&x, &step.applied, 0.0, 0.1);
            let r = straight_reference(k + 1, 0.3, 0.1);
            last_error = (x[0] - r[0]).hypot(x[1] - r[1]);
        }
        assert!(last_error < 1e-5, "H error {last_error}");
    }

    #[test]
    fn commands_stay_admissible_for_a_far_reference() {
        let mut law = MacLaw::new(defaults()).unwrap();
        let step = law.step(&[0.0; 3], &[5.0, 5.0, 0.0], &[5.1, 5.0, 0.0], SkidForecast::default()).unwrap();
        assert!(step.control[0].abs() <= 1.0 && step.control[1].abs() <= 3.0);
        assert!(step.control.iter().all(|u| u.is_finite()));
    }

    #[test]
    fn invalid_arguments_are_named() {
        let mut law = MacLaw::new(defaults()).unwrap();
        let e = law.step(&[0.0, f64::NAN, 0.0], &[0.0; 3], &[0.0; 3], SkidForecast::default()).unwrap_err();
        assert_eq!(e.to_string(), "pose[1] = NaN: expected a finite number");
    }

    #[test]
    fn crab_angle_points_into_the_skid() {
        let motion = ReferenceStep::between(&[0.0, 0.0, 0.0], &[0.02, 0.0, 0.0], 0.1);
        assert!((motion.crab_angle(0.1) - 0.5f64.asin()).abs() < 1e-12);
        assert_eq!(ReferenceStep::between(&[1.0, 1.0, 0.0], &[1.0, 1.0, 0.0], 0.1).crab_angle(0.1), 0.0);
    }

    /// The late error of H on a straight path, from an offset start, for a robot whose wheels
    /// lag 60 ms, with the law told `told_lag`.
    fn late_error_with_lagging_wheels(told_lag: f64) -> f64 {
        // epsilon as on a floor that grips: the lag's effect is what is measured
        let settings = ControllerSettings {
            wheel_time_constant: Some(told_lag),
            epsilon: Some(0.5),
            ..Default::default()
        };
        let mut law = MacLaw::new(law_settings(settings)).unwrap();
        let (mut x, mut wheels) = ([0.02, -0.01, 0.9], [0.0; 2]);
        let mut worst_late = 0.0f64;
        for k in 0..200 {
            let (r0, r1) = (straight_reference(k, 0.3, 0.1), straight_reference(k + 1, 0.3, 0.1));
            let step = law.step(&x, &r0, &r1, SkidForecast::default()).unwrap();
            let (pose, end, _) =
                crate::plant::lagged_period(&x, &wheels, &step.applied, &[0.0; 41], 0.1, 0.06).unwrap();
            (x, wheels) = (pose, end);
            if k > 100 {
                let r = straight_reference(k + 1, 0.3, 0.1);
                worst_late = worst_late.max((x[0] - r[0]).hypot(x[1] - r[1]));
            }
        }
        worst_late
    }

    #[test]
    fn a_law_told_the_wheels_lag_tracks_a_robot_whose_wheels_lag() {
        let untold = late_error_with_lagging_wheels(0.0);
        let told = late_error_with_lagging_wheels(0.06);
        assert!(untold > 1e-4, "untold {untold}");
        assert!(told < 0.05 * untold, "told {told} vs untold {untold}");
    }
}
