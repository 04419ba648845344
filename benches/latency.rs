//! Latency of the real-time parts: `cargo bench`.
//!
//! - `mac_step`: one MAC step (order 3, point output, warm start) along the standard
//!   figure-eight, replaying the poses of a closed-loop run so that only the law is timed.
//! - `mac_step_with_estimation`: the same with the skid estimated online (the EKF update and
//!   the law), on the poses of a run under skid.
//! - `mac_step_with_estimation_imu`: the same with an IMU's sample fused at every step (the
//!   gyro as the yaw rate, the lateral accelerometer), both sensors biased.
//! - `mac_step_with_wheel_lag`: `mac_step` with a 50 ms wheel lag in the law's model (the
//!   lagged Taylor map over 4 substeps), on the poses of a run of a robot whose wheels lag so.
//! - `taylor_step/{value,with_jacobian}/M`: `Phi_T^M` of eq. 6 for orders 1-8, value only and
//!   with the Jacobian with respect to the input, from the unicycle's closed-form coefficients.
//! - `taylor_step_by_jets/...`: the same map by the generic recursion of eq. 9 (any model).

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use mactrack::plant::{exact_unicycle_step, lagged_period};
use mactrack::ring::{Dual, Ring};
use mactrack::taylor::{taylor_map_by_jets_of_order, taylor_map_of_order};
use mactrack::{ControllerSettings, ImuSample, MacLaw, MacTracker, Sensed, SkidForecast, SkiddingUnicycle};

const PERIOD: f64 = 0.1;

/// The figure-eight of docs/scenarios.md (A = 2 m, 40 s lap) at sample `k`.
fn figure_eight(k: usize) -> [f64; 3] {
    let w = 2.0 * std::f64::consts::PI / 40.0;
    let t = k as f64 * PERIOD;
    let (s, c) = (w * t).sin_cos();
    let c2 = (2.0 * w * t).cos();
    [2.0 * s, 2.0 * s * c, (2.0 * w * c2).atan2(2.0 * w * c)]
}

fn mac_step(c: &mut Criterion) {
    let reference: Vec<[f64; 3]> = (0..=800).map(figure_eight).collect();
    let mut law =
        MacLaw::new(ControllerSettings::default().law_settings()).expect("default settings are valid");
    // the poses of one closed-loop run on the exact plant, replayed so that only the law is timed
    let mut poses = vec![[0.0, 0.0, 30f64.to_radians()]];
    for k in 0..799 {
        let step = law
            .step(&poses[k], &reference[k], &reference[k + 1], SkidForecast::default())
            .expect("finite arguments");
        poses.push(exact_unicycle_step(&poses[k], &step.control, 0.0, PERIOD));
    }
    law.reset();
    let mut k = 0usize;
    c.bench_function("mac_step", |b| {
        b.iter(|| {
            let step = law
                .step(black_box(&poses[k]), &reference[k], &reference[k + 1], SkidForecast::default())
                .expect("finite arguments");
            k += 1;
            if k == poses.len() {
                k = 0;
                law.reset();
            }
            step.control
        })
    });
}

fn mac_step_with_wheel_lag(c: &mut Criterion) {
    let reference: Vec<[f64; 3]> = (0..=800).map(figure_eight).collect();
    let settings = ControllerSettings { wheel_time_constant: Some(0.05), ..ControllerSettings::default() };
    let mut law = MacLaw::new(settings.law_settings()).expect("valid settings");
    // the poses of one closed-loop run on a robot whose wheels lag 50 ms, replayed
    let mut poses = vec![[0.0, 0.0, 30f64.to_radians()]];
    let mut wheels = [0.0; 2];
    let no_skid = [0.0; 41];
    for k in 0..799 {
        let step = law
            .step(&poses[k], &reference[k], &reference[k + 1], SkidForecast::default())
            .expect("finite arguments");
        let (pose, end, _) =
            lagged_period(&poses[k], &wheels, &step.applied, &no_skid, PERIOD, 0.05).expect("valid period");
        poses.push(pose);
        wheels = end;
    }
    law.reset();
    let mut k = 0usize;
    c.bench_function("mac_step_with_wheel_lag", |b| {
        b.iter(|| {
            let step = law
                .step(black_box(&poses[k]), &reference[k], &reference[k + 1], SkidForecast::default())
                .expect("finite arguments");
            k += 1;
            if k == poses.len() {
                k = 0;
                law.reset();
            }
            step.control
        })
    });
}

fn mac_step_with_estimation(c: &mut Criterion) {
    let reference: Vec<[f64; 3]> = (0..=800).map(figure_eight).collect();
    let mut tracker = ControllerSettings::default().tracker().expect("default settings are valid");
    // the poses of one closed-loop run under a skid of 0.05 m/s, replayed
    let eta = 0.05;
    let mut poses = vec![[0.0, 0.0, 30f64.to_radians()]];
    for k in 0..799 {
        let step = tracker.step(&Sensed::pose(poses[k]), &reference[k], &reference[k + 1]).expect("finite");
        poses.push(exact_unicycle_step(&poses[k], &step.step.applied, eta, PERIOD));
    }
    let sensed: Vec<Sensed> = poses.into_iter().map(Sensed::pose).collect();
    bench_tracker_replay(c, "mac_step_with_estimation", &mut tracker, &sensed, &reference);
}

/// Times `tracker`'s step over the recorded `sensed` samples and the `reference`, in order,
/// starting again (reset) after the last.
fn bench_tracker_replay(
    c: &mut Criterion,
    name: &str,
    tracker: &mut MacTracker,
    sensed: &[Sensed],
    reference: &[[f64; 3]],
) {
    tracker.reset();
    let mut k = 0usize;
    c.bench_function(name, |b| {
        b.iter(|| {
            let step = tracker
                .step(black_box(&sensed[k]), &reference[k], &reference[k + 1])
                .expect("finite arguments");
            k += 1;
            if k == sensed.len() {
                k = 0;
                tracker.reset();
            }
            step.step.control
        })
    });
}

fn mac_step_with_estimation_imu(c: &mut Criterion) {
    let reference: Vec<[f64; 3]> = (0..=800).map(figure_eight).collect();
    let mut tracker = ControllerSettings::default().tracker().expect("default settings are valid");
    // a run under a skid of 0.05 m/s with an IMU at H whose gyro reads 0.01 rad/s and whose
    // accelerometer reads 0.03 m/s^2 high (the constant skid adds no lateral acceleration)
    let eta = 0.05;
    let imu = |applied: &[f64; 2]| ImuSample {
        gyro_z: applied[1] + 0.01,
        accel: [0.0, applied[0] * applied[1] + 0.03],
    };
    let mut sensed = vec![Sensed::pose([0.0, 0.0, 30f64.to_radians()])];
    for k in 0..799 {
        let step = tracker.step(&sensed[k], &reference[k], &reference[k + 1]).expect("finite");
        let applied = step.step.applied;
        let pose = exact_unicycle_step(&sensed[k].pose, &applied, eta, PERIOD);
        sensed.push(Sensed { imu: Some(imu(&applied)), ..Sensed::pose(pose) });
    }
    bench_tracker_replay(c, "mac_step_with_estimation_imu", &mut tracker, &sensed, &reference);
}

fn taylor_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("taylor_step");
    let (x, u, eta) = ([0.3, -0.2, 0.8], [0.4, 0.6], 0.03);
    for order in 1..=8 {
        let map = taylor_map_of_order::<SkiddingUnicycle, f64, 3, 2>(order).expect("order 1..=8");
        group.bench_with_input(BenchmarkId::new("value", order), &order, |b, _| {
            b.iter(|| map(&SkiddingUnicycle, black_box(&x), black_box(&u), black_box(eta), PERIOD))
        });
        let map_du = taylor_map_of_order::<SkiddingUnicycle, Dual<2>, 3, 2>(order).expect("order 1..=8");
        let xd = x.map(Dual::constant);
        group.bench_with_input(BenchmarkId::new("with_jacobian", order), &order, |b, _| {
            b.iter(|| {
                let ud = [Dual::variable(black_box(u[0]), 0), Dual::variable(black_box(u[1]), 1)];
                map_du(&SkiddingUnicycle, &xd, &ud, Dual::constant(eta), PERIOD)
            })
        });
    }
    group.finish();
    let mut group = c.benchmark_group("taylor_step_by_jets");
    for order in 1..=8 {
        let map = taylor_map_by_jets_of_order::<SkiddingUnicycle, f64, 3, 2>(order).expect("order 1..=8");
        group.bench_with_input(BenchmarkId::new("value", order), &order, |b, _| {
            b.iter(|| map(&SkiddingUnicycle, black_box(&x), black_box(&u), black_box(eta), PERIOD))
        });
        let map_du =
            taylor_map_by_jets_of_order::<SkiddingUnicycle, Dual<2>, 3, 2>(order).expect("order 1..=8");
        let xd = x.map(Dual::constant);
        group.bench_with_input(BenchmarkId::new("with_jacobian", order), &order, |b, _| {
            b.iter(|| {
                let ud = [Dual::variable(black_box(u[0]), 0), Dual::variable(black_box(u[1]), 1)];
                map_du(&SkiddingUnicycle, &xd, &ud, Dual::constant(eta), PERIOD)
            })
        });
    }
    group.finish();
}

criterion_group!(
    benches,
    mac_step,
    mac_step_with_estimation,
    mac_step_with_estimation_imu,
    mac_step_with_wheel_lag,
    taylor_step
);
criterion_main!(benches);
