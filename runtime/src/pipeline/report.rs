//! The build summary: what `amc build --report json` prints, from an execution of the plan graph.

use serde::Serialize;

use crate::base::model::Mission;
use crate::pipeline::executor::Execution;
use crate::pipeline::graph::{PlanGraph, StageKind};
use crate::stages::compensation::CompensationOutcome;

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

/// How the flown end effector meets an `end_effector` waypoint's target: at the sample where the
/// trajectory passes the waypoint (the one whose path parameter is nearest it), the flown pose (the
/// simulated body and the simulated joints following the compensated arm) against the target.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WaypointHold {
    pub name: String,
    /// Time of the sample (s).
    pub t_s: f64,
    /// Distance of the flown end effector from the target position (m).
    pub position_error_m: f64,
    /// With a `pointing`, the angle (rad) between the flown approach axis (the end effector's z) and
    /// the pointing; with an orientation, the angle of the rotation from the target to the flown one;
    /// `null` for a position alone.
    pub pointing_error_rad: Option<f64>,
}

/// The largest pointing error at a waypoint that counts as holding it (2°, issue 22).
pub const POINTING_TOLERANCE: f64 = 2.0 * std::f64::consts::PI / 180.0;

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
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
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
    /// Every `end_effector` waypoint as flown (robots with an arm).
    pub waypoints: Vec<WaypointHold>,
}

impl BuildSummary {
    /// True when some pair's search was ended by the wall-clock cap.
    pub fn time_capped(&self) -> bool {
        self.planner.iter().any(|p| p.time_capped)
    }

    /// The figures of a compensated flight of a robot with an arm: its iterations, its saturation and
    /// its end-effector errors.
    fn compensated(&mut self, c: &CompensationOutcome) {
        self.iterations = c.iterations;
        self.saturation_s = c.executed.saturation_time;
        self.ee_error_m = Some(EeErrors {
            uncompensated_max: c.uncompensated_error.max,
            uncompensated_rms: c.uncompensated_error.rms,
            compensated_max: c.compensated_error.max,
            compensated_rms: c.compensated_error.rms,
        });
    }
}

/// Summarises an execution of `graph` for `mission`.
pub fn summarize(
    mission: &Mission,
    graph: &PlanGraph,
    execution: &Execution<Artifact, Metrics>,
) -> BuildSummary {
    let mut summary = BuildSummary {
        stages: execution
            .records
            .iter()
            .map(|r| StageSummary { name: r.name.clone(), ms: r.ms, cached: r.cached })
            .collect(),
        repair: super::repair_iterations(graph, execution),
        ..BuildSummary::default()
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
                if mission.robot.arm.is_some() {
                    summary.compensated(c);
                } else {
                    summary.iterations = c.iterations;
                    summary.saturation_s = c.executed.saturation_time;
                }
            }
            // A repaired flight (there is one only with an arm) replaces the compensated one.
            (StageKind::Repair { .. }, Artifact::Repaired(r)) => {
                if let Some(f) = &r.flight {
                    summary.duration_s = f.trajectory.duration();
                    summary.samples = f.trajectory.samples.len();
                    summary.compensated(&f.compensated);
                }
            }
            (StageKind::Verify, Artifact::Verification(v)) => {
                summary.max_tilt_rad = v.max_tilt;
                summary.min_clearance_m = v.min_clearance;
            }
            _ => {}
        }
    }
    summary.waypoints = waypoint_holds(mission, graph, execution);
    summary
}

/// [`WaypointHold`] of every `end_effector` waypoint of the flight the bag carries (none without an arm
/// or a compensated flight).
fn waypoint_holds(
    mission: &Mission,
    graph: &PlanGraph,
    execution: &Execution<Artifact, Metrics>,
) -> Vec<WaypointHold> {
    let Some(arm) = mission.robot.arm.as_ref() else { return Vec::new() };
    let artifacts: Vec<&Artifact> = graph.nodes().iter().filter_map(|n| execution.artifact(n.id)).collect();
    let (Some(trajectory), Some(flown)) =
        (super::find_trajectory(&artifacts), super::final_execution(&artifacts))
    else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for (w, &s_w) in mission.waypoints.iter().zip(&trajectory.waypoint_s) {
        let Some(target) = w.ee_target.as_ref() else { continue };
        // The sample whose path parameter is nearest the waypoint's (the first of them).
        let after = trajectory.s.partition_point(|&s| s < s_w).min(trajectory.s.len().saturating_sub(1));
        let k = match after.checked_sub(1) {
            Some(before) if (s_w - trajectory.s[before]) <= (trajectory.s[after] - s_w) => before,
            _ => after,
        };
        let (Some(body), Some(q)) = (flown.body_pose(k), flown.arm_q.get(k)) else { continue };
        let Ok(ee) = crate::body::kinematics::ee_in_world(&body, arm, q) else { continue };
        let pointing_error_rad = match (target.orientation, target.pointing) {
            (Some(r), _) => Some(r.angle_to(&ee.rotation)),
            (None, Some(p)) => Some((ee.rotation * crate::base::math::Vec3::z()).angle(&p)),
            (None, None) => None,
        };
        out.push(WaypointHold {
            name: w.name.clone(),
            t_s: trajectory.samples.t.get(k).copied().unwrap_or(0.0),
            position_error_m: (ee.translation.vector - target.position).norm(),
            pointing_error_rad,
        });
    }
    out
}
