//! Planner benchmarks: time to first solution and path length after a 100 ms budget, on the
//! aerial-manipulator labyrinth and on the OMPL comparison scene (sphere among three boxes).
//!
//! Before the criterion groups run, a table over 20 seeds (median/min/max) is printed for each scene.

#![allow(clippy::unwrap_used, clippy::expect_used)]

#[path = "scenes/mod.rs"]
mod scenes;

use std::hint::black_box;

use amc_runtime::collision::CollisionScene;
use amc_runtime::model::Mission;
use amc_runtime::planning::{PlanOptions, TaskConstraints, plan_with_scene};
use criterion::Criterion;

fn stats(values: &mut [f64]) -> (f64, f64, f64) {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    let median = if n % 2 == 1 { values[n / 2] } else { 0.5 * (values[n / 2 - 1] + values[n / 2]) };
    (median, values[0], values[n - 1])
}

fn first_pair(mut mission: Mission) -> Mission {
    mission.waypoints.truncate(2);
    mission.constraints.retain(|c| c.span.is_none_or(|s| s.to.0 <= 1));
    mission
}

/// Runs 20 seeds: first solution (ms, length) and the path after a `budget_s` budget (iterations unlimited).
fn seed_table(name: &str, base: &Mission, budgets: &[f64]) {
    let scene = CollisionScene::new(&base.robot, &base.world).unwrap();
    let constraints = TaskConstraints::new(base).unwrap();
    let first_options =
        PlanOptions { stop_at_first_solution: true, parallel: false, ..PlanOptions::default() };
    let (mut first_ms, mut first_len, mut first_iters) = (vec![], vec![], vec![]);
    for seed in 0..20 {
        let mut m = base.clone();
        m.planner.seed = seed;
        m.planner.max_iterations = u64::MAX;
        m.planner.budget = 5.0;
        let p = plan_with_scene(&m, &scene, &constraints, &first_options).unwrap();
        first_ms.push(p.pairs[0].first_solution_ms.unwrap());
        first_len.push(p.pairs[0].first_solution_length.unwrap());
        first_iters.push(p.pairs[0].first_solution_iteration.unwrap() as f64);
    }
    let (a, b, c) = stats(&mut first_ms);
    println!("{name}: first solution over 20 seeds: median {a:.3} ms, min {b:.3} ms, max {c:.3} ms");
    let (a, b, c) = stats(&mut first_iters);
    println!("{name}: first solution iterations: median {a:.0}, min {b:.0}, max {c:.0}");
    let (a, b, c) = stats(&mut first_len);
    println!(
        "{name}: first path length (metric, before shortcut): median {a:.3} m, min {b:.3} m, max {c:.3} m"
    );
    for &budget in budgets {
        let (mut length, mut body, mut nodes, mut failed) = (vec![], vec![], vec![], 0);
        for seed in 0..20 {
            let mut m = base.clone();
            m.planner.seed = seed;
            m.planner.max_iterations = u64::MAX;
            m.planner.budget = budget;
            match plan_with_scene(
                &m,
                &scene,
                &constraints,
                &PlanOptions { parallel: false, ..Default::default() },
            ) {
                Ok(p) => {
                    length.push(p.pairs[0].path_length);
                    body.push(p.pairs[0].path_length_m);
                    nodes.push(p.pairs[0].tree_nodes as f64);
                }
                Err(_) => failed += 1,
            }
        }
        println!("{name}: {failed} of 20 seeds found no path within {budget} s");
        if length.is_empty() {
            continue;
        }
        let (a, b, c) = stats(&mut length);
        println!(
            "{name}: path length after {budget} s (metric): median {a:.3} m, min {b:.3} m, max {c:.3} m"
        );
        let (a, b, c) = stats(&mut body);
        println!("{name}: body path length after {budget} s: median {a:.3} m, min {b:.3} m, max {c:.3} m");
        let (a, _, _) = stats(&mut nodes);
        println!("{name}: tree nodes after {budget} s: median {a:.0}");
    }
}

fn bench_first_solution(c: &mut Criterion, name: &str, mission: &Mission) {
    let scene = CollisionScene::new(&mission.robot, &mission.world).unwrap();
    let constraints = TaskConstraints::new(mission).unwrap();
    // The raw first solution, without the shortcutting that follows it in a real run.
    let options = PlanOptions {
        stop_at_first_solution: true,
        parallel: false,
        shortcut_attempts: 0,
        ..PlanOptions::default()
    };
    let mut seed = 0;
    c.bench_function(&format!("{name}/first_solution"), |b| {
        b.iter(|| {
            let mut m = mission.clone();
            m.planner.seed = seed;
            m.planner.max_iterations = u64::MAX;
            m.planner.budget = 5.0;
            seed = (seed + 1) % 20;
            black_box(plan_with_scene(&m, &scene, &constraints, &options).unwrap())
        })
    });
}

/// k-nearest queries (k = 30) in a 7-D index of 10⁵ points with a periodic yaw axis.
fn bench_nearest_neighbours(c: &mut Criterion) {
    use amc_runtime::planning::nn::{KBest, KdIndex};
    let period = std::f64::consts::TAU * 0.7;
    let mut index = KdIndex::new(7, Some((3, period)));
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut point = [0.0; 7];
    for _ in 0..100_000 {
        for (k, p) in point.iter_mut().enumerate() {
            *p = if k == 3 { (next() - 0.5) * period } else { 4.0 * next() };
        }
        index.insert(&point);
    }
    let mut best = KBest::default();
    c.bench_function("nn/k_nearest_30_of_100k_7d", |b| {
        b.iter(|| {
            for (k, p) in point.iter_mut().enumerate() {
                *p = if k == 3 { (next() - 0.5) * period } else { 4.0 * next() };
            }
            index.k_nearest(&point, 30, &mut best);
            black_box(best.as_slice().len())
        })
    });
}

fn main() {
    let sphere = scenes::sphere_labyrinth();
    let manipulator = first_pair(scenes::manipulator_labyrinth());
    // `AMC_BENCH_ONLY=sphere|manipulator` limits the seed tables to one scene.
    let only = std::env::var("AMC_BENCH_ONLY").ok();
    let wanted = |name: &str| only.as_deref().is_none_or(|o| o == name);
    println!("sphere scene analytic optimum: {:.4} m", scenes::sphere_labyrinth_optimum());
    if wanted("sphere") {
        seed_table("sphere", &sphere, &[0.1, 1.0]);
    }
    if wanted("manipulator") {
        seed_table("manipulator", &manipulator, &[0.1]);
    }
    let mut c = Criterion::default().configure_from_args().sample_size(30);
    bench_first_solution(&mut c, "sphere", &sphere);
    bench_first_solution(&mut c, "manipulator", &manipulator);
    bench_nearest_neighbours(&mut c);
    c.final_summary();
}
