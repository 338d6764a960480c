//! Simulation benchmark of the stdlib robot (issue 6): `neo_arm3` (the AscTec NEO hexacopter carrying the
//! paper's 3-DOF arm, lowered from `stdlib/`) flown at 1 kHz with the cascaded controller at 100 Hz
//! (the defaults), integrated by the explicit midpoint rule (the default) and by RK4, on
//! - a 4 s forward flight (1 m in 2.5 s, minimum jerk) with the arm swinging, and
//! - the planned trajectory of `missions/labyrinth.mission` (17.4 s), the one `amc build` simulates.
//!
//! The figure of merit is the real-time factor: simulated seconds per second. Criterion's throughput is
//! in simulated milliseconds ("elements"), so its `elem/s` figure divided by 1000 is the factor; the
//! `thread_cpu_time` variants measure this thread's CPU time only (robust to a loaded machine). Target:
//! at least 500× real time.
//!
//! `simulate_and_compensate_neo_arm3` times what `amc build` does with the labyrinth's trajectory after
//! planning: the simulation of the plan and the iterated compensation (defaults: up to 4 iterations),
//! one after the other and overlapped (wall clock, every core).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

use amc_compiler::build::{BuildOptions, build};
use amc_compiler::{MemoryLoader, check, stdlib_robot};
use amc_runtime::base::model::{CompensationSettings, Integrator, SimulationSettings};
use amc_runtime::pipeline::Artifact;
use amc_runtime::pipeline::executor::Silent;
use amc_runtime::pipeline::graph::StageKind;
use amc_runtime::stages::compensation::{compensate_iteratively, simulate_and_compensate};
use amc_runtime::stages::sim::Simulator;
use amc_runtime::toppra::SampledTrajectory;
use criterion::{Criterion, Throughput};

/// 1 m forward in 2.5 s (minimum jerk) while the arm's second and third joints swing by ±0.3 rad,
/// sampled at 100 Hz for 4 s.
fn forward_flight() -> SampledTrajectory {
    let mut tr = SampledTrajectory::default();
    let (distance, duration) = (1.0, 2.5);
    let (q1, q2, q3) = (-90f64.to_radians(), -30f64.to_radians(), -60f64.to_radians());
    let omega = std::f64::consts::TAU / 4.0;
    for k in 0..=400 {
        let t = k as f64 / 100.0;
        let s = (t / duration).min(1.0);
        let p = distance * (10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5));
        let v = distance / duration * (30.0 * s.powi(2) - 60.0 * s.powi(3) + 30.0 * s.powi(4));
        let a = distance / (duration * duration) * (60.0 * s - 180.0 * s.powi(2) + 120.0 * s.powi(3));
        let (sw, cw) = (omega * t).sin_cos();
        let swing = 0.3 * sw;
        tr.t.push(t);
        tr.q.push(vec![p, 0.0, 1.2, 0.0, q1, q2 + swing, q3 - swing]);
        tr.qd.push(vec![v, 0.0, 0.0, 0.0, 0.0, 0.3 * omega * cw, -0.3 * omega * cw]);
        tr.qdd.push(vec![a, 0.0, 0.0, 0.0, 0.0, -swing * omega * omega, swing * omega * omega]);
    }
    tr
}

/// The time-parameterised trajectory of `missions/labyrinth.mission` (built once, without cache).
fn labyrinth_trajectory() -> SampledTrajectory {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf();
    let name = "missions/labyrinth.mission";
    let bytes = std::fs::read(root.join(name)).unwrap();
    let mut loader = MemoryLoader::new();
    loader.insert(name, bytes.clone());
    let checked = check(name, &bytes, &loader).mission.expect("the mission checks");
    let options =
        BuildOptions { seed: None, cache: None, progress: &Silent, salt: b"bench", bag_name: "bench".into() };
    let built = build(&checked, &options).map_err(|d| format!("{d:?}")).expect("the mission builds");
    match built.artifact(&StageKind::TimeParameterize) {
        Some(Artifact::Trajectory(t)) => t.samples.clone(),
        _ => panic!("no trajectory"),
    }
}

fn thread_cpu_time(iters: u64, mut routine: impl FnMut()) -> Duration {
    let start = cpu_time::ThreadTime::now();
    for _ in 0..iters {
        routine();
    }
    start.elapsed()
}

fn bench_reference(c: &mut Criterion, name: &str, reference: &SampledTrajectory) {
    for (integrator, label) in [
        (Integrator::PredictedMidpoint, "predicted_midpoint"),
        (Integrator::Midpoint, "midpoint"),
        (Integrator::Rk4, "rk4"),
    ] {
        bench_integrator(c, &format!("{label}_1khz_{name}"), reference, integrator);
    }
}

fn bench_integrator(c: &mut Criterion, name: &str, reference: &SampledTrajectory, integrator: Integrator) {
    let robot = stdlib_robot("neo_arm3").expect("the stdlib robot");
    let settings = SimulationSettings { integrator, ..SimulationSettings::default() };
    let mut sim = Simulator::new(&robot, &settings, 0.6).unwrap();
    // One run for the table: wall clock and thread CPU time.
    let simulated = reference.duration();
    let runs = 5;
    let cpu = thread_cpu_time(runs, || {
        black_box(sim.run(reference, None, &|_| {}).unwrap());
    });
    let factor = simulated * runs as f64 / cpu.as_secs_f64();
    println!(
        "{name}: {simulated:.2} s simulated; real-time factor (thread CPU time, {runs} runs) {factor:.0}×"
    );
    let mut group = c.benchmark_group("simulation_neo_arm3");
    group.measurement_time(Duration::from_secs(6)).sample_size(20);
    group.throughput(Throughput::Elements((simulated * 1000.0).round() as u64));
    group.bench_function(name, |b| {
        b.iter(|| black_box(sim.run(black_box(reference), None, &|_| {}).unwrap().body_position.len()))
    });
    group.bench_function(format!("{name}_thread_cpu_time"), |b| {
        b.iter_custom(|iters| {
            thread_cpu_time(iters, || {
                black_box(sim.run(reference, None, &|_| {}).unwrap());
            })
        })
    });
    group.finish();
}

/// The simulation of the plan and the iterated compensation, one after the other and overlapped (the
/// compensation trailing the simulation, as `amc build` runs them), wall clock.
fn bench_simulate_and_compensate(c: &mut Criterion, name: &str, reference: &SampledTrajectory) {
    let robot = stdlib_robot("neo_arm3").expect("the stdlib robot");
    let sim = Simulator::new(&robot, &SimulationSettings::default(), 0.6).unwrap();
    let settings = CompensationSettings::default();
    let mut group = c.benchmark_group("simulate_and_compensate_neo_arm3");
    group.measurement_time(Duration::from_secs(10)).sample_size(20);
    group.bench_function(format!("{name}_one_after_the_other"), |b| {
        b.iter(|| {
            let mut sim = sim.clone();
            let flown = sim.run(reference, None, &|_| {}).unwrap();
            black_box(
                compensate_iteratively(&mut sim, &robot, &settings, reference, &flown, &|_| {}).unwrap(),
            )
        })
    });
    group.bench_function(format!("{name}_overlapped"), |b| {
        b.iter(|| {
            let mut sim = sim.clone();
            black_box(
                simulate_and_compensate(&mut sim, &robot, &settings, reference, &|_| {}, &|_| {}).unwrap(),
            )
        })
    });
    group.finish();
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    bench_reference(&mut c, "4s_forward_flight_swinging_arm", &forward_flight());
    let labyrinth = labyrinth_trajectory();
    bench_reference(&mut c, "labyrinth_trajectory", &labyrinth);
    bench_simulate_and_compensate(&mut c, "labyrinth_trajectory", &labyrinth);
    c.final_summary();
}
