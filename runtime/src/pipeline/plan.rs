//! The path-planning stages: one per waypoint pair (the straight segment or RRT*), and the join.

use crate::stages::planning;

use super::inputs::{SearchInput, StraightInput};
use super::{Artifact, Metrics, PairTiming, PipelineError, SegmentPath};

/// A pair whose straight segment is valid: its two waypoints.
pub(super) fn run_straight(input: &StraightInput<'_>) -> (Artifact, Metrics) {
    let (points, stats) =
        planning::straight_pair(input.index, input.start, input.goal, input.seed, &input.straight);
    segment(points, stats)
}

/// A pair the planner searches.
pub(super) fn run_search(input: &SearchInput<'_>) -> Result<(Artifact, Metrics), PipelineError> {
    let robot = input.scene.source().0;
    let (points, stats) =
        planning::search_pair(&input.task, robot, input.scene.get(), input.constraints.get(), input.options)?;
    Ok(segment(points, stats))
}

/// The pair's artifact; the wall-clock figures move from the statistics into the stage's metrics.
fn segment(points: Vec<Vec<f64>>, mut stats: planning::PairStats) -> (Artifact, Metrics) {
    let timing = PairTiming {
        first_solution_ms: stats.first_solution_ms.take(),
        elapsed_ms: std::mem::take(&mut stats.elapsed_ms),
        time_capped: std::mem::take(&mut stats.time_capped),
    };
    (Artifact::Segment(SegmentPath { points, stats }), Metrics { pair: Some(timing), solve_ms: None })
}
