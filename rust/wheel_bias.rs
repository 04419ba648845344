//! The wheels' steady speed error, learned from the odometry and taken off the command (beyond
//! the seed).
//!
//! The law's model (seed eq. 4-6) moves the robot at the speeds it commands. The speed loops of
//! a physical robot leave a steady error: under the load of a turn, a caster's drag or a centre
//! of mass off the axle, the wheels deliver a few per cent more or less than asked (measured on
//! a 10 kg MuJoCo robot with its centre of mass 5 cm behind the axle, on a 1 m circle: the
//! odometry turned 15 mrad/s, 4.5 %, faster than commanded). The law then corrects every
//! period a drift it does not model, and H keeps a steady offset from the path that the skid
//! estimate, which reads the motion from the odometry, cannot explain; ignoring the skid may
//! then hold the path closer by chance, the skid's drift and the wheels' cancelling.
//!
//! The bias `b = [b_v, b_w]` is what the odometry measured beyond the mean speeds the law's
//! model gave its commands (`MacStep::moved`), integrated: `b += (T / tau) (odometry - moved)`
//! with `tau = [estimator] wheel_bias_time_constant`. The command is the law's less `b`,
//! projected on the admissible inputs. Only a period that says something of the speed loops is
//! learned from: the estimate fully trusted and not held at the grip (a slide or a wheel spin is
//! not a speed loop's error) and the difference within [`GATE_SHARE`] of the modelled speed
//! plus [`GATE_FLOOR`]. `b` stays within [`CAP_SHARE`] of the speed limits.
//!
//! Measured on 400 MuJoCo robots drawn at random (benches/physics_random.py, the estimate's
//! `rms_pos_settled` with and without the bias, runs held by both): better by more than 0.05 mm
//! in 110 runs, worse in 28. With an IMU the same learning (over 3 s) was better in 77 and
//! worse in 65, and left 47 runs worse than ignoring the skid instead of 8: a period with an
//! IMU sample is not learned from (the bias then stays as it was).

use crate::bounds::{project, InputBounds};

/// A difference beyond this share of the modelled speed (plus [`GATE_FLOOR`]) is not learned.
pub const GATE_SHARE: f64 = 0.1;
/// The difference always learned from: `[m/s, rad/s]`.
pub const GATE_FLOOR: [f64; 2] = [0.01, 0.02];
/// The bias stays within this share of `v_max` and `w_max`.
pub const CAP_SHARE: f64 = 0.1;

/// The learned bias and its rate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WheelBias {
    /// `T / tau`: the share of a period's difference added to the bias.
    gain: f64,
    /// `CAP_SHARE [v_max, w_max]`.
    cap: [f64; 2],
    bias: [f64; 2],
}

impl WheelBias {
    /// No bias yet, learned with the time constant `tau` [s] at the period `T` [s] for a robot
    /// of the speed limits `bounds`.
    pub fn new(tau: f64, period: f64, bounds: &InputBounds) -> Self {
        Self {
            gain: period / tau,
            cap: [CAP_SHARE * bounds.v_max(), CAP_SHARE * bounds.w_max()],
            bias: [0.0; 2],
        }
    }

    /// Forgets the bias.
    pub fn reset(&mut self) {
        self.bias = [0.0; 2];
    }

    /// The bias `[b_v, b_w]` [m/s, rad/s].
    pub fn bias(&self) -> [f64; 2] {
        self.bias
    }

    /// Learns from the `odometry` of the last period against the speeds the law's model
    /// `moved` the robot at, when the period is one to learn from (module docs).
    pub fn learn(&mut self, odometry: &[f64; 2], moved: &[f64; 2]) {
        let difference = [odometry[0] - moved[0], odometry[1] - moved[1]];
        let steady = (0..2).all(|i| difference[i].abs() <= GATE_SHARE * moved[i].abs() + GATE_FLOOR[i]);
        if steady {
            for (i, d) in difference.iter().enumerate() {
                self.bias[i] = (self.bias[i] + self.gain * d).clamp(-self.cap[i], self.cap[i]);
            }
        }
    }

    /// The command that makes the wheels deliver the law's `control`: `control - b`,
    /// projected on `admissible`.
    pub fn command(&self, control: &[f64; 2], admissible: &InputBounds) -> [f64; 2] {
        if self.bias == [0.0; 2] {
            return *control;
        }
        project(&[control[0] - self.bias[0], control[1] - self.bias[1]], admissible)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::exact_unicycle_step;
    use crate::settings::ControllerSettings;
    use crate::tracker::Sensed;

    /// The largest distance of H from a 1 m circle at 0.35 m/s over the last 30 s of 60 s, on
    /// a robot whose wheels turn 5 % more than commanded (the odometry says so), estimating
    /// the skid with the wheels' bias learned over `tau` [s] (0: not learned).
    fn offset_on_a_circle_with_wheels_turning_more(tau: f64) -> f64 {
        let settings = ControllerSettings {
            position_noise: Some(1e-4),
            heading_noise_deg: Some(0.01),
            wheel_bias_time_constant: tau,
            ..Default::default()
        };
        let mut tracker = settings.tracker().unwrap();
        let (period, w) = (0.1, 0.35);
        let reference = |k: usize| {
            let a = w * k as f64 * period;
            [a.sin(), 1.0 - a.cos(), a]
        };
        let mut x = reference(0);
        let mut odometry = None;
        let mut worst = 0.0f64;
        for k in 0..600 {
            let sensed = Sensed { odometry, ..Sensed::pose(x) };
            let command = tracker.step(&sensed, &reference(k), &reference(k + 1)).unwrap().step.control;
            let delivered = [command[0], 1.05 * command[1]];
            x = exact_unicycle_step(&x, &delivered, 0.0, period);
            odometry = Some(delivered);
            if k >= 300 {
                worst = worst.max((x[0].hypot(x[1] - 1.0) - 1.0).abs());
            }
        }
        worst
    }

    #[test]
    fn learning_the_wheels_error_takes_h_back_to_the_path() {
        let learned = offset_on_a_circle_with_wheels_turning_more(3.0);
        let not_learned = offset_on_a_circle_with_wheels_turning_more(0.0);
        assert!(learned < 0.2 * not_learned, "{learned} vs {not_learned}");
    }

    fn bounds() -> InputBounds {
        InputBounds::new(1.0, 3.0, None)
    }

    #[test]
    fn a_steady_error_is_learned_and_taken_off_the_command() {
        let mut bias = WheelBias::new(3.0, 0.1, &bounds());
        // the wheels turn 5 % faster than the model says, whatever the command
        let mut command = [0.35, 0.35];
        for _ in 0..400 {
            let delivered = [command[0], 1.05 * command[1]];
            // the law's model moves the robot at what it asked for
            bias.learn(&delivered, &[0.35, 0.35]);
            command = bias.command(&[0.35, 0.35], &bounds());
        }
        assert!((1.05 * command[1] - 0.35).abs() < 1e-4, "{command:?}");
        assert!(bias.bias()[0].abs() < 1e-12);
    }

    #[test]
    fn a_spin_is_not_learned_and_the_bias_is_capped() {
        let mut bias = WheelBias::new(3.0, 0.1, &bounds());
        // the wheels spin: twice the modelled turn
        for _ in 0..100 {
            bias.learn(&[0.3, 1.0], &[0.3, 0.5]);
        }
        assert_eq!(bias.bias(), [0.0, 0.0]);
        // within the gate for ever: the bias stops at its cap
        for _ in 0..10_000 {
            bias.learn(&[0.3, 0.54], &[0.3, 0.5]);
        }
        assert_eq!(bias.bias()[1], CAP_SHARE * 3.0);
        // the corrected command stays admissible
        let command = bias.command(&[1.0, -3.0], &bounds());
        assert!(bounds().contains(&command, 1e-12), "{command:?}");
    }
}
