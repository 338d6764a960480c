//! Simulation benchmark: the model-in-the-loop simulation of the paper's aerial manipulator (free-flying
//! hexacopter + 3-joint arm) with RK4 at 1 kHz and the cascaded controller at 100 Hz, on a 4 s forward
//! flight. The figure of merit is the real-time factor: simulated seconds per wall-clock second.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use amc_runtime::model::SimulationSettings;
use amc_runtime::sim::Simulator;
use amc_runtime::trajectory::SampledTrajectory;
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use std::time::Duration;

/// 1 m forward in 2.5 s (minimum jerk), arm held, sampled at 100 Hz for 4 s.
fn forward_flight() -> SampledTrajectory {
    let mut tr = SampledTrajectory::default();
    let (distance, duration) = (1.0, 2.5);
    for k in 0..=400 {
        let t = k as f64 / 100.0;
        let s = (t / duration).min(1.0);
        let p = distance * (10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5));
        let v = distance / duration * (30.0 * s.powi(2) - 60.0 * s.powi(3) + 30.0 * s.powi(4));
        let a = distance / (duration * duration) * (60.0 * s - 180.0 * s.powi(2) + 120.0 * s.powi(3));
        tr.t.push(t);
        tr.q.push(vec![p, 0.0, 1.2, 0.0, 0.0, 0.6, -0.9]);
        tr.qd.push(vec![v, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        tr.qdd.push(vec![a, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    }
    tr
}

fn bench_simulation(c: &mut Criterion) {
    let fixture = common::load_dynamics_fixture();
    let robot = common::fixture_robot(&fixture);
    let reference = forward_flight();
    let mut sim = Simulator::new(&robot, &SimulationSettings::default(), 0.6).unwrap();
    let mut group = c.benchmark_group("simulation");
    group.measurement_time(Duration::from_secs(6)).sample_size(20);
    // Throughput in "elements" = simulated milliseconds, so criterion reports simulated ms per second.
    group.throughput(Throughput::Elements((reference.duration() * 1000.0).round() as u64));
    group.bench_function("rk4_1khz_4s_forward_flight", |b| {
        b.iter(|| black_box(sim.run(black_box(&reference), None, &|_| {}).unwrap().body_position.len()))
    });
    group.bench_function("rk4_1khz_4s_forward_flight_thread_cpu_time", |b| {
        b.iter_custom(|iters| {
            common::thread_cpu_time(iters, || {
                black_box(sim.run(&reference, None, &|_| {}).unwrap());
            })
        })
    });
    group.finish();
}

criterion_group!(benches, bench_simulation);
criterion_main!(benches);
