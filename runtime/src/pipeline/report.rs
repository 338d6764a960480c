//! The build summary: what `amc build --report json` prints, from an execution of the plan graph.

use serde::Serialize;

use crate::base::model::Mission;
use crate::pipeline::executor::Execution;
use crate::pipeline::graph::{PlanGraph, StageKind};

use super::{Artifact, Metrics};

/// One stage's timing.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StageSummary {
    pub name: String,
    pub ms: f64,
    pub cached: bool,
}

/// End-effector position error against the plan (m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EeErrors {
    pub uncompensated_max: f64,
    pub uncompensated_rms: f64,
    pub compensated_max: f64,
    pub compensated_rms: f64,
}

/// One waypoint pair's planning figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlannerSummary {
    pub from: String,
    pub to: String,
    /// Wall-clock time to the first solution (ms; for a straight pair, the segment check).
    pub first_solution_ms: Option<f64>,
    /// Length of the body's path (m).
    pub path_length_m: f64,
    pub tree_nodes: usize,
    pub iterations: u64,
    /// The straight segment was valid: no search ran.
    pub straight: bool,
    /// The wall-clock cap ended the search: the path may differ between runs.
    pub time_capped: bool,
    /// Why the pair does not keep the planner's margins (`null` when it does).
    pub margin_dropped: Option<crate::stages::planning::MarginDrop>,
    /// Interior corners of the searched path, and how many of them were blended.
    pub corners: usize,
    pub corners_blended: usize,
}

/// The figures of one build.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BuildSummary {
    pub duration_s: f64,
    pub samples: usize,
    pub stages: Vec<StageSummary>,
    /// `None` for a robot without an arm.
    pub ee_error_m: Option<EeErrors>,
    pub planner: Vec<PlannerSummary>,
    pub max_tilt_rad: f64,
    pub min_clearance_m: Option<f64>,
    /// Simulate → compensate iterations.
    pub iterations: usize,
    /// Time with at least one rotor saturated in the flown simulation (s).
    pub saturation_s: f64,
    /// The repair loop's iterations that changed the flight (`pipeline::repair`), in order: the
    /// excesses each started from, the stretches it slowed and by how much, what was left, and the
    /// flight's duration before and after (the cost).
    pub repair: Vec<super::repair::RepairIteration>,
}

impl BuildSummary {
    /// True when some pair's search was ended by the wall-clock cap.
    pub fn time_capped(&self) -> bool {
        self.planner.iter().any(|p| p.time_capped)
    }
}

/// Summarises an execution of `graph` for `mission`.
pub fn summarize(
    mission: &Mission,
    graph: &PlanGraph,
    execution: &Execution<Artifact, Metrics>,
) -> BuildSummary {
    let mut summary = BuildSummary {
        duration_s: 0.0,
        samples: 0,
        stages: execution
            .records
            .iter()
            .map(|r| StageSummary { name: r.name.clone(), ms: r.ms, cached: r.cached })
            .collect(),
        ee_error_m: None,
        planner: Vec::new(),
        max_tilt_rad: 0.0,
        min_clearance_m: None,
        iterations: 0,
        saturation_s: 0.0,
        repair: super::repair_iterations(graph, execution),
    };
    let name = |i: usize| mission.waypoints.get(i).map_or_else(|| format!("#{i}"), |w| w.name.clone());
    for node in graph.nodes() {
        let (Some(artifact), metrics) = (execution.artifact(node.id), execution.metrics(node.id)) else {
            continue;
        };
        match (node.kind, artifact) {
            (StageKind::PlanSegment { from, to }, Artifact::Segment(s)) => {
                let timing = metrics.and_then(|m| m.pair.clone()).unwrap_or_default();
                summary.planner.push(PlannerSummary {
                    from: name(from.0),
                    to: name(to.0),
                    first_solution_ms: timing.first_solution_ms,
                    path_length_m: s.stats.path_length_m,
                    tree_nodes: s.stats.tree_nodes,
                    iterations: s.stats.iterations,
                    straight: s.stats.straight,
                    time_capped: timing.time_capped,
                    margin_dropped: s.stats.margin_dropped,
                    corners: s.stats.corners.corners,
                    corners_blended: s.stats.corners.blended,
                });
            }
            (StageKind::TimeParameterize, Artifact::Trajectory(t)) => {
                summary.duration_s = t.duration();
                summary.samples = t.samples.len();
            }
            (StageKind::Simulate, Artifact::Executed(e)) => {
                summary.max_tilt_rad = summary.max_tilt_rad.max(e.max_tilt());
                summary.saturation_s = e.saturation_time;
            }
            (StageKind::Compensate, Artifact::Compensated(c)) => {
                summary.iterations = c.iterations;
                summary.saturation_s = c.executed.saturation_time;
                if mission.robot.arm.is_some() {
                    summary.ee_error_m = Some(EeErrors {
                        uncompensated_max: c.uncompensated_error.max,
                        uncompensated_rms: c.uncompensated_error.rms,
                        compensated_max: c.compensated_error.max,
                        compensated_rms: c.compensated_error.rms,
                    });
                }
            }
            (StageKind::Repair { .. }, Artifact::Repaired(r)) => {
                if let Some(f) = &r.flight {
                    summary.duration_s = f.trajectory.duration();
                    summary.samples = f.trajectory.samples.len();
                    summary.iterations = f.compensated.iterations;
                    summary.saturation_s = f.compensated.executed.saturation_time;
                    summary.ee_error_m = Some(EeErrors {
                        uncompensated_max: f.compensated.uncompensated_error.max,
                        uncompensated_rms: f.compensated.uncompensated_error.rms,
                        compensated_max: f.compensated.compensated_error.max,
                        compensated_rms: f.compensated.compensated_error.rms,
                    });
                }
            }
            (StageKind::Verify, Artifact::Verification(v)) => {
                summary.max_tilt_rad = v.max_tilt;
                summary.min_clearance_m = v.min_clearance;
            }
            _ => {}
        }
    }
    summary
}
