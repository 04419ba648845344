//! The law's model of the robot over one sampling period, `Phi` of eq. 12: the Taylor map
//! (eq. 8-11) of the skidding unicycle of eq. 6 for ideal wheels, or of eq. 6 driven through
//! wheels that lag ([`ActuatedUnicycle`]) when their time constant is known (beyond the seed).
//!
//! The law's state is written down once here: `[x_H, y_H, theta, v, w]` (m, m, rad, m/s, rad/s),
//! the pose and the speeds the wheels deliver. With ideal wheels the speeds are the command
//! itself. A wheel lag `tau` makes the map stiff when `T / tau` is large, where a Taylor series
//! converges slowly; the map is then composed of `n` substeps of `T / n` with
//! `T / (n tau) <= 1/2` (still eq. 8-11, over a shorter period).

use crate::error::Error;
use crate::model::{ActuatedUnicycle, SkiddingUnicycle};
use crate::ring::{Dual, Dual2, Ring};
use crate::taylor::{composed_taylor_map_of_order, taylor_map_of_order, ComposedMapFn, TaylorMapFn};

/// The law's state: pose and wheel speeds.
pub type LawState = [f64; 5];

/// The largest `T / tau` one Taylor substep of the lagged model covers.
pub const MAX_SUBSTEP_OVER_LAG: f64 = 0.5;

/// The substeps a lag `tau` needs over `period`.
pub fn substeps_for(period: f64, tau: f64) -> usize {
    (period / (MAX_SUBSTEP_OVER_LAG * tau)).ceil().max(1.0) as usize
}

/// One map on each ring the law runs it on: for values, first and second derivatives in the
/// input.
#[derive(Clone, Copy, Debug)]
struct Maps<V, F, S> {
    value: V,
    first: F,
    second: S,
}

/// The ideal wheels' map: one period of eq. 6.
type KinematicMaps = Maps<
    TaylorMapFn<SkiddingUnicycle, f64, 3, 2>,
    TaylorMapFn<SkiddingUnicycle, Dual<2>, 3, 2>,
    TaylorMapFn<SkiddingUnicycle, Dual2, 3, 2>,
>;

/// The lagged wheels' map: its substeps composed.
type LaggedMaps = Maps<
    ComposedMapFn<ActuatedUnicycle, f64, 5, 2>,
    ComposedMapFn<ActuatedUnicycle, Dual<2>, 5, 2>,
    ComposedMapFn<ActuatedUnicycle, Dual2, 5, 2>,
>;

impl KinematicMaps {
    fn of_order(order: usize) -> Result<Self, Error> {
        Ok(Self {
            value: taylor_map_of_order(order)?,
            first: taylor_map_of_order(order)?,
            second: taylor_map_of_order(order)?,
        })
    }
}

impl LaggedMaps {
    fn of_order(order: usize) -> Result<Self, Error> {
        Ok(Self {
            value: composed_taylor_map_of_order(order)?,
            first: composed_taylor_map_of_order(order)?,
            second: composed_taylor_map_of_order(order)?,
        })
    }
}

/// A number type the maps run on: plain values or dual numbers in the input.
pub trait MapRing: Ring {
    /// The kinematic map for this ring.
    fn kinematic(maps: &Dynamics) -> TaylorMapFn<SkiddingUnicycle, Self, 3, 2>;
    /// The lagged map for this ring, if the wheels lag.
    fn lagged(maps: &Dynamics) -> Option<ComposedMapFn<ActuatedUnicycle, Self, 5, 2>>;
}

impl MapRing for f64 {
    fn kinematic(maps: &Dynamics) -> TaylorMapFn<SkiddingUnicycle, Self, 3, 2> {
        maps.kinematic.value
    }
    fn lagged(maps: &Dynamics) -> Option<ComposedMapFn<ActuatedUnicycle, Self, 5, 2>> {
        maps.lagged.map(|(_, _, m)| m.value)
    }
}

impl MapRing for Dual<2> {
    fn kinematic(maps: &Dynamics) -> TaylorMapFn<SkiddingUnicycle, Self, 3, 2> {
        maps.kinematic.first
    }
    fn lagged(maps: &Dynamics) -> Option<ComposedMapFn<ActuatedUnicycle, Self, 5, 2>> {
        maps.lagged.map(|(_, _, m)| m.first)
    }
}

impl MapRing for Dual2 {
    fn kinematic(maps: &Dynamics) -> TaylorMapFn<SkiddingUnicycle, Self, 3, 2> {
        maps.kinematic.second
    }
    fn lagged(maps: &Dynamics) -> Option<ComposedMapFn<ActuatedUnicycle, Self, 5, 2>> {
        maps.lagged.map(|(_, _, m)| m.second)
    }
}

/// `Phi` of the module docs, for a Taylor order and, when known, the wheels' lag.
#[derive(Clone, Copy, Debug)]
pub struct Dynamics {
    period: f64,
    kinematic: KinematicMaps,
    /// The lagged model, its substep count and its maps.
    lagged: Option<(ActuatedUnicycle, usize, LaggedMaps)>,
}

impl Dynamics {
    /// The maps of truncation `order` over `period`; `wheel_lag` is the wheels' time constant
    /// when they lag (`None` or 0: ideal wheels).
    pub fn new(order: usize, period: f64, wheel_lag: Option<f64>) -> Result<Self, Error> {
        let lagged = match wheel_lag {
            Some(tau) if tau > 0.0 => {
                Some((ActuatedUnicycle { tau }, substeps_for(period, tau), LaggedMaps::of_order(order)?))
            }
            _ => None,
        };
        Ok(Self { period, kinematic: KinematicMaps::of_order(order)?, lagged })
    }

    /// Whether the wheels lag in the model.
    pub fn has_lag(&self) -> bool {
        self.lagged.is_some()
    }

    /// The state after one period from `x` with the command `u` held and the skid `eta`.
    #[inline]
    pub fn advance<R: MapRing>(&self, x: &[R; 5], u: &[R; 2], eta: R) -> [R; 5] {
        match (self.lagged, R::lagged(self)) {
            (Some((model, substeps, _)), Some(map)) => map(&model, x, u, eta, self.period, substeps),
            _ => {
                let pose = R::kinematic(self)(&SkiddingUnicycle, &[x[0], x[1], x[2]], u, eta, self.period);
                [pose[0], pose[1], pose[2], u[0], u[1]]
            }
        }
    }

    /// The wheel speeds at the end of a period that starts at `speeds` with the command `u`:
    /// exact for the lag, the command itself for ideal wheels.
    pub fn wheels_after(&self, speeds: &[f64; 2], u: &[f64; 2]) -> [f64; 2] {
        match self.lagged {
            Some((model, _, _)) => core::array::from_fn(|i| model.end_speed(speeds[i], u[i], self.period)),
            None => *u,
        }
    }

    /// The share of a commanded change of speed the wheels deliver, on average, over the
    /// period in which it is commanded: `1 - (tau / T) (1 - e^{-T/tau})`, 1 for ideal wheels.
    pub fn response_share(&self) -> f64 {
        match self.lagged {
            Some((model, _, _)) => 1.0 - model.tau / self.period * (1.0 - (-self.period / model.tau).exp()),
            None => 1.0,
        }
    }

    /// The mean wheel speeds over a period that starts at `speeds` with the command `u`: what
    /// the robot moved with, for the skid estimator when no odometry is measured.
    pub fn mean_wheels(&self, speeds: &[f64; 2], u: &[f64; 2]) -> [f64; 2] {
        match self.lagged {
            Some((model, _, _)) => core::array::from_fn(|i| model.mean_speed(speeds[i], u[i], self.period)),
            None => *u,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::lagged_period;

    #[test]
    fn lagged_map_converges_to_the_integrated_plant_with_the_order() {
        let x = [0.2, -0.1, 0.4, 0.3, 0.5];
        let u = [0.5, -0.8];
        let (pose, wheels, _) =
            lagged_period(&[x[0], x[1], x[2]], &[x[3], x[4]], &u, &[0.02; 161], 0.1, 0.06).unwrap();
        let truth = [pose[0], pose[1], pose[2], wheels[0], wheels[1]];
        let error = |order: usize| {
            let next = Dynamics::new(order, 0.1, Some(0.06)).unwrap().advance(&x, &u, 0.02);
            (0..5).map(|i| (next[i] - truth[i]).abs()).fold(0.0, f64::max)
        };
        // the substeps keep T / (n tau) <= 1/2, so the error falls fast with the order
        let (third, eighth) = (error(3), error(8));
        assert!(third < 3e-3, "order 3: {third}");
        assert!(eighth < 1e-7, "order 8: {eighth}");
        // the exact wheel speeds
        let exact = Dynamics::new(3, 0.1, Some(0.06)).unwrap().wheels_after(&[x[3], x[4]], &u);
        assert!((exact[0] - wheels[0]).abs() < 1e-6 && (exact[1] - wheels[1]).abs() < 1e-6);
    }

    #[test]
    fn ideal_wheels_take_the_command_at_once() {
        let dynamics = Dynamics::new(3, 0.1, Some(0.0)).unwrap();
        assert!(!dynamics.has_lag());
        let next = dynamics.advance(&[0.0, 0.0, 0.0, 0.9, 0.9], &[0.4, 0.2], 0.0);
        assert_eq!([next[3], next[4]], [0.4, 0.2]);
        assert!((next[0] - 0.04).abs() < 1e-3);
        assert_eq!(substeps_for(0.1, 0.02), 10);
        assert_eq!(substeps_for(0.1, 0.5), 1);
    }
}
