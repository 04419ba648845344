//! Holding the skid estimate back while the robot works at its grip (beyond the seed).
//!
//! Near the limit of the tyres' grip the difference between where the model puts the robot
//! and where the fixes find it is the robot's own slide (wheels spinning in a catch-up from
//! rest, tyres at their lateral limit on a curve), not a skid the law can cancel: compensating
//! it asks for more turning, a larger centripetal load, and a larger slide, a feedback that
//! ignoring the skid does not have. Measured on MuJoCo robots on friction 0.05-0.1 (the wider
//! physics check, docs/physics-matrix.md), the estimating controller lost the path in such
//! runs where ignoring the skid held it.
//!
//! The rule: a command is **at the grip** when it lies on the boundary of the admissible
//! inputs (a speed, turn-rate or wheel-speed limit) or asks for a centripetal acceleration
//! `|v w|` above [`CENTRIPETAL_SHARE`] of the grip `a_grip`. When at least half of the commands
//! of the last [`WINDOW_S`] are at the grip, the law runs as if ignoring the skid (no skid, the
//! measured pose) for the hold time (`[estimator] grip_hold_time`, 4 s by default) after the
//! last such command. The estimator goes on filtering; only the law's use of it waits.

/// The share of the grip's acceleration a command's centripetal load `|v w|` may take before
/// the command counts as at the grip.
pub const CENTRIPETAL_SHARE: f64 = 0.5;
/// The time over which commands at the grip are counted [s].
pub const WINDOW_S: f64 = 1.0;
/// The most periods the window holds.
const MAX_WINDOW: u32 = 64;

/// The record of commands at the grip and the time left in the hold.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GripHold {
    /// `CENTRIPETAL_SHARE * a_grip` [m/s^2].
    centripetal_max: f64,
    /// Periods in the window.
    window: u32,
    /// Periods the hold lasts after the last command at the grip.
    hold_periods: u32,
    /// The window's commands, a bit each (set: at the grip), the newest lowest.
    at_grip: u64,
    /// Periods left in the hold.
    left: u32,
}

impl GripHold {
    /// The hold for tyres that give `grip_acceleration` [m/s^2] at period `period` [s],
    /// lasting `hold_time` [s] (0: never held).
    pub fn new(grip_acceleration: f64, period: f64, hold_time: f64) -> Self {
        let periods = |time: f64| (time / period).round().clamp(0.0, u32::MAX as f64) as u32;
        Self {
            centripetal_max: CENTRIPETAL_SHARE * grip_acceleration,
            window: periods(WINDOW_S).clamp(1, MAX_WINDOW),
            hold_periods: periods(hold_time),
            at_grip: 0,
            left: 0,
        }
    }

    /// Whether the law is to run as if ignoring the skid at this step.
    pub fn holding(&self) -> bool {
        self.left > 0
    }

    /// Whether no command of the window was at the grip and no hold runs: the robot has
    /// worked well within its grip for the last [`WINDOW_S`].
    pub fn calm(&self) -> bool {
        self.at_grip == 0 && self.left == 0
    }

    /// Counts the step's command: `on_boundary` of the admissible inputs, `command` `[v, w]`.
    pub fn record(&mut self, command: &[f64; 2], on_boundary: bool) {
        let at_grip = on_boundary || (command[0] * command[1]).abs() > self.centripetal_max;
        let mask = if self.window == 64 { u64::MAX } else { (1u64 << self.window) - 1 };
        self.at_grip = ((self.at_grip << 1) | u64::from(at_grip)) & mask;
        let persistent = 2 * self.at_grip.count_ones() >= self.window;
        self.left = if at_grip && persistent { self.hold_periods } else { self.left.saturating_sub(1) };
    }

    /// Forgets the record (a new run).
    pub fn reset(&mut self) {
        self.at_grip = 0;
        self.left = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const T: f64 = 0.1;

    #[test]
    fn commands_at_the_grip_for_half_the_window_hold_for_the_hold_time() {
        let mut hold = GripHold::new(2.0, T, 4.0);
        for _ in 0..4 {
            hold.record(&[1.0, 0.0], true);
            assert!(!hold.holding(), "4 of 10 periods at the grip is not half the window");
        }
        hold.record(&[1.0, 0.0], true);
        assert!(hold.holding());
        let held = (0..100).take_while(|_| {
            hold.record(&[0.3, 0.1], false);
            hold.holding()
        });
        assert_eq!(held.count(), 39, "40 periods of 0.1 s, the first counted above");
    }

    #[test]
    fn a_centripetal_load_above_half_the_grip_counts_as_at_the_grip() {
        let mut hold = GripHold::new(2.0, T, 4.0);
        for _ in 0..10 {
            hold.record(&[0.5, 1.9], false); // 0.95 m/s^2 < 1.0
        }
        assert!(!hold.holding());
        for _ in 0..5 {
            hold.record(&[0.5, 2.1], false); // 1.05 m/s^2
        }
        assert!(hold.holding());
    }

    #[test]
    fn no_hold_time_never_holds() {
        let mut hold = GripHold::new(2.0, T, 0.0);
        for _ in 0..20 {
            hold.record(&[1.0, 3.0], true);
            assert!(!hold.holding());
        }
    }
}
