//! TOPP-RA against toppra 0.6.10 (`toppra/toppra_reference.json`), and the trajectory's properties.

use amc_runtime::toppra::{self, Bounds, Discretization, Gridpoints, PathParameter, Problem, SplineBc};
use amc_tests::{load_fixture, num, nums, rows};

/// The runtime problem a fixture problem object describes (the same fields `amc retime` reads).
pub fn fixture_problem(p: &serde_json::Value) -> Problem {
    let mut problem = Problem::new(rows(&p["waypoints"]));
    problem.path_parameter = PathParameter::Given(nums(&p["ss_waypoints"]));
    problem.spline_bc = match p["spline_bc"].as_str().expect("spline_bc") {
        "not-a-knot" => SplineBc::NotAKnot,
        "clamped" => SplineBc::Clamped,
        "natural" => SplineBc::Natural,
        other => panic!("unknown spline_bc {other}"),
    };
    problem.velocity = Some(nums(&p["vmax"]).into_iter().map(Bounds::symmetric).collect());
    problem.acceleration = Some(nums(&p["amax"]).into_iter().map(Bounds::symmetric).collect());
    problem.gridpoints = Gridpoints::Uniform(p["gridpoints"].as_u64().expect("gridpoints") as usize);
    problem.discretization = match p["discretization"].as_str().expect("discretization") {
        "interpolation" => Discretization::Interpolation,
        "collocation" => Discretization::Collocation,
        other => panic!("unknown discretization {other}"),
    };
    problem.start_sd = num(&p["start_sd"]);
    problem.end_sd = num(&p["end_sd"]);
    problem
}

#[test]
fn matches_toppra_on_every_fixture_problem() {
    let fixture = load_fixture("toppra/toppra_reference.json");
    let problems = fixture["problems"].as_array().expect("problems");
    assert!(!problems.is_empty());
    for (k, p) in problems.iter().enumerate() {
        let param = toppra::solve(&fixture_problem(p)).unwrap_or_else(|e| panic!("problem {k}: {e}"));
        let expected_duration = num(&p["expected"]["duration_s"]);
        let expected_sd = nums(&p["expected"]["sd_at_gridpoints"]);
        let rel = (param.duration() - expected_duration).abs() / expected_duration;
        assert_eq!(param.sd.len(), expected_sd.len(), "problem {k}: gridpoint count");
        let peak = expected_sd.iter().cloned().fold(0.0, f64::max);
        let worst = param.sd.iter().zip(&expected_sd).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max) / peak;
        println!("problem {k}: duration {} vs {expected_duration} (rel {rel:.2e}), max sd err {worst:.2e} of peak", param.duration());
        assert!(rel <= 1e-3, "problem {k}: duration {} vs toppra {expected_duration} (rel {rel:e})", param.duration());
        assert!(worst <= 1e-2, "problem {k}: max |ṡ − ṡ_toppra| = {worst:e} of the peak ṡ");
    }
}
