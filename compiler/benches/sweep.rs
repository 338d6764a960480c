//! Sweep benchmark (issue 21): trials of `missions/peg_in_hole.mission`'s compiled trajectory (the
//! bag's, after the repair loop, as `amc sweep` flies it: about 5.3 s of flight at 1 kHz, the compensated
//! and the uncompensated arm trajectory: two flights per trial) under [`SweepSpec::moderate`] and with
//! every difference off.
//!
//! - `one_trial_*`: one trial (two flights, their verification and end-effector errors), this
//!   thread's CPU time (the table also gives the build's own simulation of one flight);
//! - `trials_100_threads_{1,2}`: 100 trials on a rayon pool of 1 and of 2 threads, wall clock (the
//!   scaling from one core to two).
//!
//! Target: 1,000 trials (2,000 flights) in under 10 s on 2 cores, i.e. a trial under 10 ms of wall
//! clock on 2 cores (under 5 ms per flight). `cargo bench -p amc-compiler --bench sweep` prints the
//! per-flight figures first; with `AMC_SWEEP_ONE_TRIAL=1` the binary flies one moderate trial and
//! stops (for `valgrind --tool=callgrind`), with `AMC_SWEEP_ONE_TRIAL=nominal` one trial with every
//! difference off.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;
use std::path::Path;
use std::time::{Duration, Instant};

use amc_compiler::build::{BuildOptions, build};
use amc_compiler::{MemoryLoader, check};
use amc_runtime::base::model::{Integrator, Mission, SimulationSettings};
use amc_runtime::pipeline::executor::Silent;
use amc_runtime::pipeline::graph::StageKind;
use amc_runtime::pipeline::{Artifact, repaired_flight};
use amc_runtime::stages::sim::Simulator;
use amc_runtime::sweep::{CompiledFlight, Shard, Sweep, SweepSpec};
use criterion::Criterion;

/// `missions/peg_in_hole.mission` built once, without cache: the mission and its compiled flight.
fn peg_in_hole() -> (Mission, CompiledFlight) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf();
    let name = "missions/peg_in_hole.mission";
    let bytes = std::fs::read(root.join(name)).unwrap();
    let mut loader = MemoryLoader::new();
    loader.insert(name, bytes.clone());
    let checked = check(name, &bytes, &loader).mission.expect("the mission checks");
    let options =
        BuildOptions { seed: None, cache: None, progress: &Silent, salt: b"bench", bag_name: "bench".into() };
    let built = build(&checked, &options).map_err(|d| format!("{d:?}")).expect("the mission builds");
    let Some(Artifact::Trajectory(trajectory)) = built.artifact(&StageKind::TimeParameterize) else {
        panic!("no trajectory")
    };
    let Some(Artifact::Compensated(outcome)) = built.artifact(&StageKind::Compensate) else {
        panic!("no compensation")
    };
    // The flight the bag carries, as `amc sweep` flies it: the repair loop's last where it changed it.
    let flight = match repaired_flight(&built.lowered.graph, &built.execution) {
        Some(r) => CompiledFlight::new(&r.trajectory, Some(&r.compensated)),
        None => CompiledFlight::new(trajectory, Some(outcome)),
    };
    (built.lowered.mission.clone(), flight)
}

fn thread_cpu_time(iters: u64, mut routine: impl FnMut()) -> Duration {
    let start = cpu_time::ThreadTime::now();
    for _ in 0..iters {
        routine();
    }
    start.elapsed()
}

fn on_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap().install(f)
}

fn main() {
    let (mission, flight) = peg_in_hole();
    // `AMC_SWEEP_ONE_TRIAL=1`: one moderate trial and nothing else (for callgrind's instruction counts).
    if let Some(which) = std::env::var_os("AMC_SWEEP_ONE_TRIAL") {
        let spec = if which == "nominal" { SweepSpec::default() } else { SweepSpec::moderate() };
        let sweep = Sweep::new(&mission, flight, spec).unwrap();
        black_box(sweep.trial(3).unwrap());
        return;
    }
    let mut c = Criterion::default().configure_from_args();
    let duration = flight.reference.duration();
    // The build's own simulation of the compiled trajectory, for comparison: thread CPU time per flight,
    // with the mission's integrator and with each of the two.
    for (label, integrator) in [
        ("mission's", mission.simulation.integrator),
        ("predicted midpoint", Integrator::PredictedMidpoint),
        ("midpoint", Integrator::Midpoint),
        ("rk4", Integrator::Rk4),
    ] {
        let settings = SimulationSettings { integrator, ..mission.simulation.clone() };
        let mut simulator = Simulator::new(&mission.robot, &settings, mission.limits.max_tilt).unwrap();
        let runs = 10;
        let cpu = thread_cpu_time(runs, || {
            black_box(simulator.run(&flight.reference, flight.compensated_arm.as_ref(), &|_| {}).unwrap());
        });
        println!(
            "build's simulator ({label} integrator, {integrator:?}): {duration:.2} s flight, {:.2} ms thread CPU per flight",
            1e3 * cpu.as_secs_f64() / runs as f64
        );
    }
    for (name, spec) in [("moderate", SweepSpec::moderate()), ("nominal", SweepSpec::default())] {
        let sweep = Sweep::new(&mission, flight.clone(), SweepSpec { trials: 100, ..spec }).unwrap();
        // The table: per flight, thread CPU time of one trial and wall clock of 100 trials on 1 and 2
        // threads.
        let runs = 10;
        let cpu = thread_cpu_time(runs, || {
            black_box(sweep.trial(3).unwrap());
        });
        let per_flight_cpu = cpu.as_secs_f64() / (2 * runs) as f64;
        let mut wall = Vec::new();
        for threads in [1, 2] {
            let start = Instant::now();
            let partial = on_threads(threads, || sweep.run(Shard::ALL, &|_| {}).unwrap());
            let elapsed = start.elapsed().as_secs_f64();
            black_box(partial);
            wall.push(elapsed / 200.0);
        }
        println!(
            "sweep {name}: {duration:.2} s flights; per flight {:.2} ms thread CPU (one trial), wall \
             {:.2} ms on 1 thread, {:.2} ms on 2 threads (100 trials; scaling {:.2}×)",
            1e3 * per_flight_cpu,
            1e3 * wall[0],
            1e3 * wall[1],
            wall[0] / wall[1],
        );
        let mut group = c.benchmark_group(format!("sweep_peg_in_hole_{name}"));
        group.measurement_time(Duration::from_secs(8)).sample_size(20);
        group.bench_function("one_trial_thread_cpu_time", |b| {
            b.iter_custom(|iters| {
                thread_cpu_time(iters, || {
                    black_box(sweep.trial(3).unwrap());
                })
            })
        });
        group.sample_size(10);
        for threads in [1, 2] {
            group.bench_function(format!("trials_100_threads_{threads}"), |b| {
                b.iter(|| on_threads(threads, || black_box(sweep.run(Shard::ALL, &|_| {}).unwrap())))
            });
        }
        group.finish();
    }
    c.final_summary();
}
