//! Runtime failures and findings as diagnostics: the one place that maps the runtime's typed errors
//! (which name items by id and values by typed key, `amc_runtime::base::model::Key`) to codes,
//! messages and spans in the mission file. TOPP-RA's errors, which `amc retime` reports too, are
//! mapped in [`toppra`] for both.

/// AMC0807: samples the compensation could only approximate, from the first (`first`), with how close
/// the arm got; when the arm has fewer joints than the task has coordinates (3 for a position, 6 for
/// a pose) it says so, since then no sample can be exact and no timing or waypoint change helps.
fn approximate_compensation(
    s: &MissionSpans,
    m: &Mission,
    compensated: &amc_runtime::stages::compensation::CompensatedArm,
    first: usize,
) -> Diagnostic {
    use amc_runtime::base::model::CompensationTask;
    let worst = compensated.position_residual.iter().copied().fold(0.0, f64::max);
    let t = compensated.arm.t.get(first).copied().unwrap_or(0.0);
    let samples = compensated.approximate_samples.len();
    let span = s.section(Section::Compensate).unwrap_or(s.mission.name);
    let dof = m.robot.arm_dof();
    let (rows, task) = match m.compensation.task {
        CompensationTask::Position => (3, "an end-effector position"),
        CompensationTask::Pose { .. } => (6, "a full pose"),
    };
    if dof >= rows {
        return warning(
            &codes::simulation::COMPENSATION_APPROXIMATE,
            format!(
                "{samples} samples (from t = {t:.2} s) cannot be compensated exactly; the arm gets within {:.1} mm",
                worst * 1e3
            ),
            span,
            "compensating here",
        );
    }
    let turned = compensated.orientation_residual.iter().copied().fold(0.0, f64::max);
    let orientation = if rows == 6 { format!(" and {:.1}°", turned.to_degrees()) } else { String::new() };
    let plural = if dof == 1 { "" } else { "s" };
    warning(
        &codes::simulation::COMPENSATION_APPROXIMATE,
        format!(
            "the arm has {dof} joint{plural}, too few for {task} ({rows} coordinates): {samples} samples \
             (from t = {t:.2} s) cannot be compensated exactly; the arm gets within {:.1} mm{orientation}",
            worst * 1e3
        ),
        span,
        "this task",
    )
    .with_help(if rows == 6 {
        "a pose needs 6 joints: with fewer the compensation trades position against orientation by the \
         task's weights at every sample; ask for `task: position` (3 coordinates) or give the arm more joints"
    } else {
        "a position needs 3 joints: with fewer, the part of the body's motion outside the arm's reach \
         cannot be compensated; give the arm more joints or keep the body's tilt small"
    })
}

#[cfg(test)]
mod tests;
pub mod toppra;

use amc_runtime::base::model::{
    AttitudeSource, Axis, AxisLimit, ConstraintId, ConstraintKind, JointKind, Key, Mission, ObstacleId,
    Section, Setting, WaypointId,
};
use amc_runtime::collision::{Collision, RobotPart};
use amc_runtime::pipeline::executor::Execution;
use amc_runtime::pipeline::graph::StageKind;
use amc_runtime::pipeline::verify::{FailureKind, VerificationFailure};
use amc_runtime::pipeline::{Artifact, Metrics, PipelineError, report};
use amc_runtime::stages::compensation::LimitKind;
use amc_runtime::stages::planning::{Blocker, MarginDrop, PlanError};
use amc_runtime::stages::sim::SimError;
use amc_runtime::toppra::{Culprit, ToppraError};

use crate::build::Lowered;
use crate::codes::{self, CodeInfo};
use crate::diagnostics::{Diagnostic, Span};
use crate::keys;
use crate::spans::{CheckedMission, MissionSpans};

fn waypoint_name(m: &Mission, id: WaypointId) -> String {
    m.waypoints.get(id.0).map_or_else(|| format!("#{}", id.0), |w| w.name.clone())
}

fn obstacle_name(m: &Mission, id: ObstacleId) -> String {
    m.world.obstacles.get(id.0).map_or_else(|| format!("#{}", id.0), |o| o.name.clone())
}

fn constraint_name(m: &Mission, id: ConstraintId) -> String {
    m.constraints.get(id.0).map_or_else(|| format!("#{}", id.0), |c| c.name.clone())
}

fn part_name(part: &RobotPart) -> String {
    match part {
        RobotPart::Body => "the body".to_string(),
        RobotPart::Link(row) => format!("link {}", row + 1),
    }
}

/// What a collision is, in words.
fn describe_collision(m: &Mission, c: &Collision) -> String {
    match c {
        Collision::Obstacle { obstacle, part } => {
            format!("{} hits obstacle `{}`", part_name(part), obstacle_name(m, *obstacle))
        }
        Collision::SelfCollision { part, other } => format!("{} hits {}", part_name(part), part_name(other)),
        Collision::OutOfBounds { axis, value, min, max } => {
            let axis = ["x", "y", "z"].get(*axis).copied().unwrap_or("?");
            format!("the body leaves the workspace ({axis} = {value:.3} m, bounds [{min:.3}, {max:.3}] m)")
        }
        Collision::JointLimit { joint, value, min, max } => {
            let name = m
                .robot
                .arm
                .as_ref()
                .and_then(|a| a.joints.get(*joint))
                .map_or_else(|| format!("#{joint}"), |j| j.name.clone());
            format!(
                "joint `{name}` is at {:.2}°, outside its limits [{:.2}°, {:.2}°]",
                value.to_degrees(),
                min.to_degrees(),
                max.to_degrees()
            )
        }
    }
}

/// The span that best shows where a collision's cause is written.
fn collision_span(checked: &CheckedMission, c: &Collision) -> Option<(Span, String)> {
    let s = &checked.spans;
    match c {
        Collision::Obstacle { obstacle, .. } => {
            s.obstacle(*obstacle).map(|i| (i.name, "this obstacle".to_string()))
        }
        Collision::SelfCollision { part: RobotPart::Link(row), .. }
        | Collision::SelfCollision { other: RobotPart::Link(row), .. } => {
            s.robot.links.get(*row).map(|i| (i.name, "this link".to_string()))
        }
        Collision::SelfCollision { .. } => s.robot.robot.map(|i| (i.name, "this robot".to_string())),
        Collision::OutOfBounds { .. } => s.bounds.map(|b| (b, "the workspace".to_string())),
        Collision::JointLimit { joint, .. } => {
            s.joint(*joint).map(|i| (i.name, "this joint's limits".to_string()))
        }
    }
}

fn at(d: Diagnostic, span: Option<Span>, label: impl Into<String>, fallback: Span) -> Diagnostic {
    d.at(span.unwrap_or(fallback), label)
}

/// Where the parts of the timing stage's TOPP-RA problem are written in the mission: the runtime says
/// which mission value set each part (`pipeline::toppra_key`), the span table where it is.
struct MissionProblem<'a> {
    checked: &'a CheckedMission,
    mission: &'a Mission,
}

impl toppra::Locate for MissionProblem<'_> {
    fn locate(&self, culprit: &Culprit) -> Option<toppra::Located> {
        let key = amc_runtime::pipeline::toppra_key(culprit)?;
        let label = match key {
            Key::Limit { limit, axis } => Some(limit_label(self.mission, limit, axis)),
            Key::Setting(setting) => Some(format!("`{}`", keys::written(setting))),
            Key::Mass => Some("the robot's mass".to_string()),
            Key::RotorThrust => Some("the rotors' thrust".to_string()),
        };
        Some(toppra::Located { span: self.checked.spans.key(key), label })
    }

    fn fallback(&self, _: &ToppraError) -> Option<toppra::Located> {
        let s = &self.checked.spans;
        let span =
            s.section(Section::Limits).or_else(|| s.section(Section::Trajectory)).unwrap_or(s.mission.name);
        Some(toppra::Located { span, label: Some("within these limits".to_string()) })
    }
}

/// "the acceleration limit of `x`".
fn limit_label(m: &Mission, limit: AxisLimit, axis: Axis) -> String {
    let what = match limit {
        AxisLimit::Velocity => "velocity",
        AxisLimit::Acceleration => "acceleration",
    };
    format!("the {what} limit of `{}`", keys::axis_name(m, axis))
}

/// A failed simulation: the setting that caused it where there is one, else the `simulate` section.
fn simulation_failure(
    checked: &CheckedMission,
    e: &SimError,
    code: &'static CodeInfo,
    message: String,
) -> Diagnostic {
    let s = &checked.spans;
    let fallback = s.mission.name;
    let d = Diagnostic::error(code, message);
    match e {
        SimError::Rates { .. } => d
            .at(s.setting(Setting::SimulateDynamicsRate), "dynamics rate")
            .with_label(s.setting(Setting::SimulateControllerRate), "controller rate")
            .with_help("make the dynamics rate a whole multiple of the controller rate"),
        SimError::MaxTilt(_) => d.at(s.setting(Setting::LimitsMaxTilt), "this tilt limit"),
        SimError::Recording { .. } => d.at(s.setting(Setting::SimulateAttitude), "this recording"),
        SimError::Dynamics(_)
        | SimError::Actuation(_)
        | SimError::Reference(_)
        | SimError::ArmArity { .. }
        | SimError::Diverged { .. }
        | SimError::ArmReference(_)
        | SimError::Panicked => {
            at(d, s.section(Section::Simulate), "with these simulation settings", fallback)
                .with_help("lower the acceleration or tilt limits, or tune `simulate { gains { ... } }`")
        }
    }
}

/// The repair loop's failure: at the joint's limit, with the waypoint pair of the worst excess.
fn repair_failure(
    checked: &CheckedMission,
    m: &Mission,
    f: &amc_runtime::pipeline::repair::RepairFailure,
) -> Diagnostic {
    let s = &checked.spans;
    let v = &f.worst;
    let name = |i: usize| m.waypoints.get(i).map_or_else(|| format!("#{i}"), |w| w.name.clone());
    let (from, to) = (name(f.pair), name(f.pair + 1));
    if v.kind == LimitKind::Reach {
        return reach_failure(checked, f, &from, &to);
    }
    let (what, unit, show) = joint_quantity(m, v);
    let d = Diagnostic::error(
        &codes::simulation::REPAIR_FAILED,
        format!(
            "after {} repair iteration{} the compensated joint `{}` still needs {what} {}{unit}, beyond \
             its limit {}{unit}, at t = {:.2} s between `{from}` and `{to}` ({} excesses left; the flight \
             takes {:.2} s, {:.2} s before the repair)",
            f.iterations,
            if f.iterations == 1 { "" } else { "s" },
            v.name,
            show(v.value),
            show(v.limit),
            v.t,
            f.remaining,
            f.duration_s,
            f.duration_before_s,
        ),
    );
    let d = match s.joint(v.joint) {
        Some(j) => d.at(j.name, "this joint's limit"),
        None => d.at(s.mission.name, "in this mission"),
    };
    let d = match (s.waypoints.get(f.pair), s.waypoints.get(f.pair + 1)) {
        (Some(a), Some(b)) => d.with_label(a.name, "from here").with_label(b.name, "to here"),
        _ => d,
    };
    d.with_help(
        "slowing the path there did not bring the joint within its limit: raise the limit if the servo \
         can do more, give the waypoints more room, allow more `compensate { repair_iterations }`, or turn \
         the loop off (`repair_iterations: 0`) to build with the excess as a warning (AMC0806)",
    )
}

/// The repair loop's failure on a sample the arm cannot reach: the sample, the residual, and the joint
/// held at its limit there (or the arm stretched out of reach), between the pair's waypoints.
fn reach_failure(
    checked: &CheckedMission,
    f: &amc_runtime::pipeline::repair::RepairFailure,
    from: &str,
    to: &str,
) -> Diagnostic {
    let s = &checked.spans;
    let v = &f.worst;
    let why = if v.name.is_empty() {
        "the arm stretched out of reach".to_string()
    } else {
        format!("joint `{}` at its position limit", v.name)
    };
    let d = Diagnostic::error(
        &codes::simulation::REPAIR_FAILED,
        format!(
            "after {} repair iteration{} the compensated end effector is still {:.1} mm off the plan at \
             sample {} (t = {:.2} s) between `{from}` and `{to}`, {why} ({} excesses left; the flight \
             takes {:.2} s, {:.2} s before the repair)",
            f.iterations,
            if f.iterations == 1 { "" } else { "s" },
            v.value * 1e3,
            v.sample,
            v.t,
            f.remaining,
            f.duration_s,
            f.duration_before_s,
        ),
    );
    let d = match s.joint(v.joint).filter(|_| !v.name.is_empty()) {
        Some(j) => d.at(j.name, "this joint's limit"),
        None => match s.waypoints.get(f.pair + 1) {
            Some(w) => d.at(w.name, "out of reach before this waypoint"),
            None => d.at(s.mission.name, "in this mission"),
        },
    };
    let d = match (s.waypoints.get(f.pair), s.waypoints.get(f.pair + 1)) {
        (Some(a), Some(b)) if !v.name.is_empty() => {
            d.with_label(a.name, "from here").with_label(b.name, "to here")
        }
        (Some(a), _) => d.with_label(a.name, "from here"),
        _ => d,
    };
    d.with_help(
        "the tilted body takes the planned end effector out of the arm's reach there, and slowing the \
         flight did not bring it back: keep the arm further from its limits at the waypoints (`plan { \
         singularity_margin }`, a waypoint nearer the body), lower the accelerations, or turn the loop off \
         (`compensate { repair_iterations: 0 }`) to build with the residual as a warning (AMC0807)",
    )
}

/// A joint quantity's name, unit and formatter: angles in degrees, a prismatic joint's in metres.
fn joint_quantity(
    m: &Mission,
    v: &amc_runtime::stages::compensation::LimitViolation,
) -> (&'static str, &'static str, impl Fn(f64) -> String) {
    let prismatic = m
        .robot
        .arm
        .as_ref()
        .and_then(|a| a.rows.iter().filter(|r| r.joint != JointKind::Fixed).nth(v.joint))
        .is_some_and(|r| r.joint == JointKind::Prismatic);
    let (what, unit) = match (v.kind, prismatic) {
        (LimitKind::Velocity, false) => ("velocity", "°/s"),
        (LimitKind::Acceleration, false) => ("acceleration", "°/s²"),
        (LimitKind::Velocity, true) => ("velocity", " m/s"),
        (LimitKind::Acceleration, true) => ("acceleration", " m/s²"),
        (LimitKind::Reach, _) => ("reach", " m"),
    };
    let show = move |x: f64| {
        if prismatic { format!("{:.3}", x.abs()) } else { format!("{:.1}", x.abs().to_degrees()) }
    };
    (what, unit, show)
}

/// A failed stage as one diagnostic.
pub(crate) fn failure(
    checked: &CheckedMission,
    m: &Mission,
    stage: Option<StageKind>,
    error: &PipelineError,
) -> Diagnostic {
    let s = &checked.spans;
    let fallback = s.mission.name;
    match error {
        PipelineError::Plan(plan) => plan_failure(checked, m, plan),
        PipelineError::Toppra(ToppraError::TooFewWaypoints { .. }) => {
            // The timing stage's own: the path has one vertex (every waypoint the same) and no hold.
            let d = Diagnostic::error(
                &codes::simulation::TRAJECTORY_FAILED,
                "every waypoint is the same configuration and `hold` is 0: there is nothing to fly",
            );
            let first = s.waypoints.first().map(|w| w.name);
            at(d, s.written_setting(Setting::TrajectoryHold).or(first), "here", fallback)
                .with_help("hover there with `trajectory { hold: 10 s }`, or move a waypoint")
        }
        PipelineError::Toppra(e) => {
            toppra::diagnostic(e, toppra::Origin::Mission, &MissionProblem { checked, mission: m })
        }
        PipelineError::Sim(e) => simulation_failure(
            checked,
            e,
            &codes::simulation::SIMULATION_FAILED,
            format!("the simulation failed: {e}"),
        ),
        PipelineError::Compensation(amc_runtime::stages::compensation::CompensationError::Simulation(e)) => {
            simulation_failure(
                checked,
                e,
                &codes::simulation::COMPENSATION_FAILED,
                format!("compensation failed: re-simulating the compensated trajectory failed: {e}"),
            )
        }
        PipelineError::Compensation(e) => {
            let d = Diagnostic::error(
                &codes::simulation::COMPENSATION_FAILED,
                format!("compensation failed: {e}"),
            );
            at(d, s.section(Section::Compensate), "compensating here", fallback)
        }
        PipelineError::Verification(failure) => verification_failure(checked, m, failure),
        PipelineError::Repair(failure) => repair_failure(checked, m, failure),
        PipelineError::Emit(e) => {
            let d = Diagnostic::error(codes::emit::for_emit_error(e), format!("writing the bag failed: {e}"));
            at(d, s.section(Section::Emit), "emitting here", fallback)
        }
        PipelineError::Scene(e) => {
            let d = Diagnostic::error(
                &codes::planning::PLAN_SCENE,
                format!("the collision model cannot be built: {e}"),
            );
            at(d, s.world.map(|w| w.name), "in this world", fallback)
        }
        PipelineError::Constraint(e) => {
            let d = Diagnostic::error(&codes::planning::PLAN_SCENE, format!("a constraint is unusable: {e}"));
            d.at(fallback, "in this mission")
        }
        PipelineError::Urdf(e) => {
            let d = Diagnostic::error(
                &codes::emit::INVALID_BAG_CONTENT,
                format!("the robot description cannot be generated: {e}"),
            );
            at(d, s.robot.robot.map(|r| r.name), "this robot", fallback)
        }
        PipelineError::Kinematics(_)
        | PipelineError::MissingInput { .. }
        | PipelineError::Internal { .. } => {
            let stage = stage.map_or("a stage", |k| k.as_str());
            Diagnostic::error(&codes::io::INTERNAL, format!("{stage} failed: {error}"))
                .at(fallback, "building this mission")
        }
    }
}

fn plan_failure(checked: &CheckedMission, m: &Mission, e: &PlanError) -> Diagnostic {
    let s = &checked.spans;
    let fallback = s.mission.name;
    let wp = |id: WaypointId| s.waypoint(id).map(|i| i.name);
    match e {
        PlanError::WaypointInCollision { waypoint, collision } => {
            let mut d = Diagnostic::error(
                &codes::planning::PLAN_WAYPOINT_IN_COLLISION,
                format!(
                    "at waypoint `{}`, {}",
                    waypoint_name(m, *waypoint),
                    describe_collision(m, collision)
                ),
            );
            d = at(d, wp(*waypoint), "this waypoint", fallback);
            if let Some((span, label)) = collision_span(checked, collision) {
                d = d.with_label(span, label);
            }
            d.with_help("move the waypoint, or give its arm configuration explicitly with `config { ... }`")
        }
        PlanError::WaypointTooClose { waypoint, clearance, tolerance } => {
            let what = clearance
                .obstacle
                .map_or_else(|| "an obstacle".to_string(), |o| format!("obstacle `{}`", obstacle_name(m, o)));
            let mut d = Diagnostic::error(
                &codes::planning::PLAN_WAYPOINT_TOO_CLOSE,
                format!(
                    "waypoint `{}` is {:.2} mm from {what}, closer than the planner's {:.1} mm tolerance",
                    waypoint_name(m, *waypoint),
                    clearance.distance * 1e3,
                    tolerance * 1e3
                ),
            );
            d = at(d, wp(*waypoint), "this waypoint", fallback);
            if let Some(o) = clearance.obstacle.and_then(|o| s.obstacle(o)) {
                d = d.with_label(o.name, "this obstacle");
            }
            d.with_help("move the waypoint a few millimetres away")
        }
        PlanError::WaypointViolatesConstraint { waypoint, constraint, margin } => {
            // A non-negative margin keeps the constraint by less than the checking tolerance.
            let tolerance = amc_runtime::stages::planning::PlanOptions::default().tolerance;
            let how = if *margin >= 0.0 {
                format!(
                    "holds it by {:.2} mm only, less than the planner's {:.0} mm checking tolerance",
                    margin * 1e3,
                    tolerance * 1e3
                )
            } else {
                format!("violates it by {:.2} mm", -margin * 1e3)
            };
            let mut d = Diagnostic::error(
                &codes::planning::PLAN_WAYPOINT_VIOLATES_CONSTRAINT,
                format!(
                    "waypoint `{}` does not keep constraint `{}`: it {how}",
                    waypoint_name(m, *waypoint),
                    constraint_name(m, *constraint),
                ),
            );
            d = at(d, wp(*waypoint), "this waypoint", fallback);
            if let Some(c) = s.constraint(*constraint) {
                d = d.with_label(c.name, "this constraint");
            }
            d
        }
        PlanError::NoPath(report) => {
            let blockers: Vec<String> = report
                .blocked_by
                .iter()
                .take(3)
                .map(|(b, n)| match b {
                    Blocker::Collision(c) => format!("{} ({n}×)", describe_collision(m, c)),
                    Blocker::Constraint(c) => format!("constraint `{}` ({n}×)", constraint_name(m, *c)),
                    Blocker::Singularity { threshold, .. } => format!(
                        "the arm's singularity margin (dexterity {:.1} mm/rad, `plan {{ singularity_margin }}`) ({n}×)",
                        threshold * 1e3
                    ),
                })
                .collect();
            let why = if report.time_capped {
                format!(
                    "the {:.0} ms time budget ran out after {} iterations",
                    report.budget_s * 1e3,
                    report.iterations
                )
            } else {
                format!("{} iterations", report.iterations)
            };
            let mut d = Diagnostic::error(
                &codes::planning::PLAN_NO_PATH,
                format!(
                    "no path from `{}` to `{}`: {why}; the tree ({} nodes) got within {:.3} (control-space distance) of the goal",
                    waypoint_name(m, report.from),
                    waypoint_name(m, report.to),
                    report.tree_nodes,
                    report.closest_distance
                ),
            );
            d = at(d, wp(report.to), "the planner could not reach this waypoint", fallback);
            if let Some(from) = wp(report.from) {
                d = d.with_label(from, "from here");
            }
            for (b, _) in report.blocked_by.iter().take(2) {
                if let Blocker::Collision(c) = b
                    && let Some((span, label)) = collision_span(checked, c)
                {
                    d = d.with_label(span, format!("{label} blocked the search"));
                }
                if let Blocker::Constraint(c) = b
                    && let Some(span) = s.constraint(*c)
                {
                    d = d.with_label(span.name, "this constraint blocked the search");
                }
            }
            let blocked = if blockers.is_empty() {
                String::new()
            } else {
                format!("the last attempts were blocked by {}; ", blockers.join(", "))
            };
            d.with_help(format!(
                "{blocked}raise `plan {{ max_iterations }}` (now {}), or open the way if the goal is enclosed",
                report.max_iterations
            ))
        }
        PlanError::BadSetting { setting, value } => Diagnostic::error(
            &codes::planning::PLAN_BAD_SETTING,
            format!("planner setting `{}` is invalid: {value}", keys::written(*setting)),
        )
        .at(s.setting(*setting), "this setting"),
        PlanError::BadOption { option, value } => Diagnostic::error(
            &codes::io::INTERNAL,
            format!("the planner's option `{option}` is invalid: {value} (a bug in amc's build options)"),
        )
        .at(fallback, "planning this mission"),
        PlanError::TooFewWaypoints { count } => Diagnostic::error(
            &codes::values::TOO_FEW_WAYPOINTS,
            format!("a mission needs at least two waypoints, it has {count}"),
        )
        .at(fallback, "this mission"),
        PlanError::BadWaypoint { waypoint, source } => {
            let d = Diagnostic::error(
                &codes::io::INTERNAL,
                format!("waypoint `{}` cannot be placed: {source}", waypoint_name(m, *waypoint)),
            );
            at(d, wp(*waypoint), "this waypoint", fallback)
        }
        PlanError::Scene(e) => Diagnostic::error(
            &codes::planning::PLAN_SCENE,
            format!("the collision model cannot be built: {e}"),
        )
        .at(s.world.map_or(fallback, |w| w.name), "in this world"),
        PlanError::Constraint(e) => {
            Diagnostic::error(&codes::planning::PLAN_SCENE, format!("a constraint is unusable: {e}"))
                .at(fallback, "in this mission")
        }
    }
}

/// How far the planned motion may have moved the body, as a share of the trim's offset, for a
/// compensation failure to be the trim's rather than the motion's.
const STILL_AT_REST: f64 = 0.25;

/// AMC0811: the compensated arm fails at the first samples of a flight trimmed for a wind (or a mass
/// error): the trim's offset is more than the arm can take up, and no retiming changes that.
fn out_of_reach_by_trim(
    checked: &CheckedMission,
    m: &Mission,
    f: &VerificationFailure,
) -> Option<Diagnostic> {
    let FailureKind::Collision(c @ (Collision::SelfCollision { .. } | Collision::JointLimit { .. })) =
        &f.kind
    else {
        return None;
    };
    m.robot.arm.as_ref()?;
    let simulator =
        amc_runtime::stages::sim::Simulator::new(&m.robot, &m.simulation, m.limits.max_tilt).ok()?;
    let offset = simulator.trim_offset();
    // The flight starts at rest: by `t` the plan has moved the body at most `½·|a_max|·t²` (the
    // position axes' acceleration limits). While that is small against the offset, the trim is what
    // the arm could not take up.
    let a = &m.limits.acceleration;
    let a_max = (0..3).map(|i| a.get(i).copied().unwrap_or(0.0).powi(2)).sum::<f64>().sqrt();
    let t = f.t.max(0.0); // the trajectory starts at t = 0
    if offset.norm() == 0.0 || 0.5 * a_max * t * t > STILL_AT_REST * offset.norm() {
        return None;
    }
    let d = &m.simulation.disturbances;
    let w = d.wind_force;
    let cm = |v: f64| format!("{:.1}", v * 1e2);
    // As written (to a micro-unit): `0.3`, not `0.30000000000000004`.
    let num = |v: f64| format!("{}", (v * 1e6).round() / 1e6);
    let mut causes = Vec::new();
    if w.norm() > 0.0 {
        causes.push(format!("the wind [{}, {}, {}] N", num(w.x), num(w.y), num(w.z)));
    }
    if d.mass_error != 0.0 {
        causes.push(format!("the {} % mass error", num(d.mass_error * 1e2)));
    }
    let s = &checked.spans;
    let span = s.setting(Setting::SimulateDisturbances);
    let mut diagnostic = Diagnostic::error(
        &codes::simulation::WIND_OUT_OF_REACH,
        format!(
            "the flight starts trimmed for {}: the body hovers [{}, {}, {}] cm ({} cm) off its reference, and \
             holding the end effector on the plan from there, {} at t = {:.2} s",
            causes.join(" and "),
            cm(offset.x),
            cm(offset.y),
            cm(offset.z),
            cm(offset.norm()),
            describe_collision(m, c),
            f.t
        ),
    )
    .at(span, "trimmed for these disturbances");
    if let Some((span, label)) = collision_span(checked, c) {
        diagnostic = diagnostic.with_label(span, label);
    }
    let remedy = if w.norm() > 0.0 { "Fly in less wind" } else { "Give the model the mass flown" };
    Some(diagnostic.with_help(format!(
        "the offset is there at rest, before the mission moves, so smoother timing or lower accelerations do \
         not help: the arm cannot reach that far. {remedy}, or stiffen the position loop (`simulate {{ gains \
         {{ position }} }}`: the offset is F / (m·k_p))"
    )))
}

fn verification_failure(checked: &CheckedMission, m: &Mission, f: &VerificationFailure) -> Diagnostic {
    if let Some(d) = out_of_reach_by_trim(checked, m, f) {
        return d;
    }
    let s = &checked.spans;
    let fallback = s.mission.name;
    let pair = format!(
        "between `{}` and `{}`",
        waypoint_name(m, WaypointId(f.pair)),
        waypoint_name(m, WaypointId(f.pair + 1))
    );
    let mut d = match &f.kind {
        FailureKind::Collision(c) => {
            let d = Diagnostic::error(
                &codes::simulation::VERIFICATION_COLLISION,
                format!(
                    "at t = {:.2} s ({pair}) the flown trajectory collides: {}",
                    f.t,
                    describe_collision(m, c)
                ),
            );
            match collision_span(checked, c) {
                Some((span, label)) => d.at(span, label),
                None => d.at(fallback, "in this mission"),
            }
        }
        FailureKind::Constraint { constraint, margin } => {
            let d = Diagnostic::error(
                &codes::simulation::VERIFICATION_CONSTRAINT,
                format!(
                    "at t = {:.2} s ({pair}) the flown trajectory violates `{}` by {:.1} mm",
                    f.t,
                    constraint_name(m, *constraint),
                    -margin * 1e3
                ),
            );
            at(d, s.constraint(*constraint).map(|c| c.name), "this constraint", fallback)
        }
    };
    if let Some(w) = s.waypoint(WaypointId(f.pair)) {
        d = d.with_label(w.name, "on the way from here");
    }
    d.with_help(match &f.kind {
        FailureKind::Collision(Collision::SelfCollision { .. }) => {
            "the planned arm is clear of the body; holding the end effector against the flown body's tilt, the \
             compensation moved it into the body: smooth the timing (`trajectory { smoothing: 300 ms }`) or \
             lower the accelerations, so that the body tilts less"
                .to_string()
        }
        FailureKind::Collision(Collision::JointLimit { .. }) => {
            "the compensation needs the joint beyond its limit to hold the end effector against the flown \
             body's tilt: lower the accelerations, or plan the arm farther from the limit"
                .to_string()
        }
        _ => format!(
            "the planned path keeps {:.1} cm from the obstacles with a level body (`plan {{ clearance_margin }}`); \
             the flown body tilts and deviates by the tracking error: plan with more room \
             (`plan {{ clearance_margin: 3 cm }}`, or `constraint margin: clearance >= 10 cm`) or lower the \
             accelerations",
            m.planner.clearance_margin * 1e2
        ),
    })
}

fn warning(code: &'static CodeInfo, message: String, span: Span, label: &str) -> Diagnostic {
    Diagnostic::warning(code, message).at(span, label)
}

/// A pair whose search the wall-clock cap ended (the path may differ between builds).
fn time_capped(checked: &CheckedMission, m: &Mission, from: WaypointId, to: WaypointId) -> Diagnostic {
    let message = format!(
        "the search from `{}` to `{}` was stopped by the time budget, not the iteration budget: the path may \
         differ between builds",
        waypoint_name(m, from),
        waypoint_name(m, to)
    );
    warning(
        &codes::planning::PLAN_TIME_CAPPED,
        message,
        checked.spans.setting(Setting::PlanBudget),
        "this budget bound first",
    )
    .with_help("lower `max_iterations` or raise `time_budget` so the iteration budget binds first")
}

/// What to change when the flown trajectory violates a constraint the plan keeps by `margin` (m, < 0).
fn flown_violation_help(m: &Mission, constraint: ConstraintId, margin: f64) -> String {
    let smooth =
        "or smooth the timing (`trajectory { smoothing: 500 ms }`) so the body tilts and strays less";
    match m.constraints.get(constraint.0).map(|c| &c.kind) {
        Some(ConstraintKind::Clearance { .. }) => {
            // The margin that would have covered this flight's shortfall, rounded up to the centimetre.
            let now = m.planner.clearance_margin;
            let ask = ((now - margin) * 1e2).ceil().max(1.0);
            format!(
                "the flown robot strays from the plan by its tracking error: plan with more room \
                 (`plan {{ clearance_margin: {ask:.0} cm }}`, now {:.1} cm), {smooth}",
                now * 1e2
            )
        }
        _ => format!(
            "the flown pose differs from the plan's by the tracking error and the tilt: keep the region's \
             boundary farther from the plan (a larger region, a waypoint nearer its middle), {smooth}"
        ),
    }
}

/// AMC0708: a pair planned without the singularity margin, and why.
fn margin_dropped(
    checked: &CheckedMission,
    m: &Mission,
    from: WaypointId,
    to: WaypointId,
    why: MarginDrop,
) -> Diagnostic {
    let (a, b) = (waypoint_name(m, from), waypoint_name(m, to));
    let (what, reason, help) = match why {
        MarginDrop::OppositeBranches => (
            "the arm's singularity margin is",
            format!(
                "`{a}` and `{b}` bend the arm to opposite sides, so the path between them passes a singular pose"
            ),
            "give both waypoints the same elbow side (e.g. the same sign of the elbow joint); compensation near \
             a singular pose may be approximate (AMC0807) or exceed the joints' limits"
                .to_string(),
        ),
        MarginDrop::NoPathWithin => (
            "the planner's margins (singularity, clearance) are",
            format!("no path from `{a}` to `{b}` keeps them within the iteration budget"),
            format!(
                "raise `plan {{ max_iterations }}` (now {}); without the margins the flown trajectory may come \
                 closer than a clearance asks (AMC0805) and the compensation may be approximate (AMC0807)",
                m.planner.max_iterations
            ),
        ),
    };
    let fallback = checked.spans.mission.name;
    let span = checked.spans.waypoint(to).map_or(fallback, |w| w.name);
    let mut d = warning(
        &codes::planning::PLAN_MARGIN_DROPPED,
        format!("{what} not kept from `{a}` to `{b}`: {reason}"),
        span,
        "to this waypoint",
    );
    if let Some(w) = checked.spans.waypoint(from) {
        d = d.with_label(w.name, "from here");
    }
    d.with_help(help)
}

/// AMC0808 when recorded attitude data (shifted by `start`) begins after the trajectory's first sample
/// or ends before its last (by more than a microsecond): there the replay holds the first or last
/// recorded attitude.
fn recording_coverage(
    checked: &CheckedMission,
    m: &Mission,
    trajectory: &amc_runtime::pipeline::TimedTrajectory,
) -> Option<Diagnostic> {
    let AttitudeSource::Recorded { t, .. } = &m.simulation.attitude_source else { return None };
    let (&first, &last) = (t.first()?, t.last()?);
    let (&t0, &t1) = (trajectory.samples.t.first()?, trajectory.samples.t.last()?);
    const SLACK: f64 = 1e-6;
    let missing = match (first > t0 + SLACK, last < t1 - SLACK) {
        (false, false) => return None,
        (true, false) => format!("the first {:.2} s", first - t0),
        (false, true) => format!("the last {:.2} s", t1 - last),
        (true, true) => format!("the first {:.2} s and the last {:.2} s", first - t0, t1 - last),
    };
    Some(warning(
        &codes::simulation::RECORDING_COVERAGE,
        format!(
            "the recorded attitude covers t = {first:.2} … {last:.2} s of the {t0:.2} … {t1:.2} s trajectory: \
             {missing} replay the nearest recorded attitude"
        ),
        checked.spans.setting(Setting::SimulateAttitude),
        "this recording",
    ))
}

/// The name of control-space row `axis`.
fn axis_name(m: &Mission, axis: usize) -> String {
    keys::axis_name(m, Axis::of_index(axis))
}

/// AMC0809 when the samples exceed a limit by more than the grid refinement allows.
fn timing_overshoot(
    checked: &CheckedMission,
    m: &Mission,
    trajectory: &amc_runtime::pipeline::TimedTrajectory,
) -> Option<Diagnostic> {
    use amc_runtime::toppra::LimitRef;
    let worst = trajectory.overshoot()?;
    let what = match worst.limit {
        LimitRef::Velocity { axis } => format!("the velocity limit of `{}`", axis_name(m, axis)),
        LimitRef::Acceleration { axis } => format!("the acceleration limit of `{}`", axis_name(m, axis)),
        LimitRef::Thrust => "the thrust limit".into(),
        LimitRef::MinThrust => "the minimum thrust".into(),
        LimitRef::Tilt => "the tilt limit".into(),
    };
    let t = trajectory.samples.t.get(worst.sample).copied().unwrap_or(0.0);
    Some(
        warning(
            &codes::simulation::TIMING_OVERSHOOT,
            format!(
                "the timed trajectory exceeds {what} by {:.1} % at t = {t:.2} s, between TOPP-RA's gridpoints",
                (worst.ratio - 1.0) * 100.0
            ),
            checked.spans.setting(Setting::TrajectoryDiscretization),
            "TOPP-RA holds the limits at its gridpoints only",
        )
        .with_help("use `discretization: interpolation` (the default) or more `gridpoints`"),
    )
}

/// Planned tilt at sample `k` (rad): by differential flatness (Mellinger & Kumar, ICRA 2011) the thrust
/// points along `a + g·e3`, `a` the planned acceleration of the body in world axes (the first three
/// control-space rows); the tilt is its angle to world z, `atan2(|a_xy|, a_z + g)`.
fn planned_tilt(trajectory: &amc_runtime::pipeline::TimedTrajectory, k: usize) -> Option<f64> {
    let a = trajectory.samples.qdd.get(k)?;
    let (ax, ay, az) = (*a.first()?, *a.get(1)?, *a.get(2)?);
    Some(ax.hypot(ay).atan2(az + amc_runtime::body::dynamics::GRAVITY))
}

/// AMC0810 when rotors saturated in the flown trajectory for longer than the attitude loop's time
/// constant `1/ω`, `ω = √k` of its roll and pitch gain `k` (1/s², the closed-loop error dynamics; about
/// 41 ms at the default 600 1/s²): clipping for less cannot tilt the body appreciably, and the report's
/// `saturation_s` still counts it. The message gives the total time, the longest stretch of saturated
/// samples, and the largest tilt planned and flown while saturated.
fn rotor_saturation(
    checked: &CheckedMission,
    m: &Mission,
    planned: &amc_runtime::pipeline::TimedTrajectory,
    flown: &amc_runtime::stages::sim::SimulatedTrajectory,
) -> Option<Diagnostic> {
    let gain = m.simulation.gains.attitude;
    let time_constant = 1.0 / gain.x.min(gain.y).sqrt();
    if flown.saturation_time <= time_constant || time_constant.is_nan() {
        return None;
    }
    // Stretches of consecutive saturated samples, (first, last); each sample closes a controller
    // period, so a stretch starts at the sample before its first.
    let mut stretches: Vec<(usize, usize)> = Vec::new();
    for k in (0..flown.saturated.len()).filter(|&k| flown.saturated[k]) {
        match stretches.last_mut() {
            Some((_, last)) if *last + 1 == k => *last = k,
            _ => stretches.push((k, k)),
        }
    }
    let time = |k: usize| flown.t.get(k).copied().unwrap_or(0.0);
    let span_of = |(first, last): (usize, usize)| (time(first.saturating_sub(1)), time(last));
    let length = |stretch: (usize, usize)| span_of(stretch).1 - span_of(stretch).0;
    let &longest = stretches.iter().max_by(|a, b| length(**a).total_cmp(&length(**b)))?;
    let (t0, t1) = span_of(longest);
    let samples = || stretches.iter().flat_map(|&(first, last)| first.saturating_sub(1)..=last);
    let flown_tilt = samples().filter_map(|k| flown.tilt(k)).fold(0.0, f64::max);
    let planned_max = samples().filter_map(|k| planned_tilt(planned, k)).fold(0.0, f64::max);
    let stretches = match stretches.len() {
        1 => format!("t = {t0:.2} … {t1:.2} s"),
        n => format!("in {n} stretches, the longest t = {t0:.2} … {t1:.2} s"),
    };
    let s = &checked.spans;
    let span = s.section(Section::Limits).unwrap_or(s.mission.name);
    Some(
        warning(
            &codes::simulation::ROTOR_SATURATION,
            format!(
                "the rotors saturate for {:.2} s of the flight ({stretches}): the flown tilt reaches {:.1}° \
                 while they do, {:.1}° planned",
                flown.saturation_time,
                flown_tilt.to_degrees(),
                planned_max.to_degrees()
            ),
            span,
            "the plan keeps these limits, the flight needs more",
        )
        .with_help(
            "the controller's corrections need thrust the plan leaves no room for: lower `limits { \
             acceleration }` or `max_tilt`, or smooth the timing (`trajectory { smoothing: 300 ms }`)",
        ),
    )
}

/// A waypoint whose pointing the flown end effector misses by more than
/// [`report::POINTING_TOLERANCE`], as a warning at the waypoint.
pub(crate) fn waypoint_pointing(checked: &CheckedMission, summary: &report::BuildSummary) -> Vec<Diagnostic> {
    let s = &checked.spans;
    summary
        .waypoints
        .iter()
        .filter_map(|w| {
            let off = w.pointing_error_rad.filter(|&e| e > report::POINTING_TOLERANCE)?;
            let index = checked.mission.waypoints.iter().position(|x| x.name == w.name)?;
            let span = s.waypoints.get(index).map_or(s.mission.name, |x| x.name);
            Some(
                warning(
                    &codes::simulation::WAYPOINT_POINTING,
                    format!(
                        "the flown end effector points {:.1}° away from `{}`'s pointing at t = {:.2} s (at most 2°)",
                        off.to_degrees(),
                        w.name,
                        w.t_s
                    ),
                    span,
                    "this waypoint's pointing",
                )
                .with_help(
                    "ask for the orientation too (`compensate { task: pose }`, with an arm of 6 joints for an \
                     exact pose), or pass the waypoint more slowly (lower `limits`, more `smoothing`) so the \
                     body is level there",
                ),
            )
        })
        .collect()
}

/// The findings of a successful build, as warnings.
pub(crate) fn findings(
    checked: &CheckedMission,
    lowered: &Lowered,
    execution: &Execution<Artifact, Metrics>,
) -> Vec<Diagnostic> {
    let m = &lowered.mission;
    let s = &checked.spans;
    let mut out = Vec::new();
    // The flight the bag carries: the repair loop's last where it changed the flight.
    let repaired = amc_runtime::pipeline::repaired_flight(&lowered.graph, execution);
    let planned = match (
        repaired,
        lowered.graph.find(&StageKind::TimeParameterize).and_then(|n| execution.artifact(n.id)),
    ) {
        (Some(r), _) => Some(&r.trajectory),
        (None, Some(Artifact::Trajectory(t))) => Some(t),
        _ => None,
    };
    for node in lowered.graph.nodes() {
        let (Some(artifact), metrics) = (execution.artifact(node.id), execution.metrics(node.id)) else {
            continue;
        };
        match (node.kind, artifact) {
            (StageKind::PlanSegment { from, to }, segment) => {
                if metrics.and_then(|x| x.pair.as_ref()).is_some_and(|p| p.time_capped) {
                    out.push(time_capped(checked, m, from, to));
                }
                if let Artifact::Segment(segment) = segment
                    && let Some(why) = segment.stats.margin_dropped
                {
                    out.push(margin_dropped(checked, m, from, to, why));
                }
            }
            (StageKind::TimeParameterize, Artifact::Trajectory(trajectory)) => {
                out.extend(recording_coverage(checked, m, trajectory));
                out.extend(timing_overshoot(checked, m, trajectory));
            }
            // The flown trajectory: the compensated run's where there is one.
            (StageKind::Simulate, Artifact::Executed(flown))
                if lowered.graph.find(&StageKind::Compensate).is_none() =>
            {
                out.extend(planned.and_then(|p| rotor_saturation(checked, m, p, flown)));
            }
            (StageKind::Compensate, Artifact::Compensated(c)) => {
                let c = repaired.map_or(c.as_ref(), |r| &r.compensated);
                out.extend(planned.and_then(|p| rotor_saturation(checked, m, p, &c.executed)));
                // The worst violation per joint and kind.
                let mut worst: Vec<&amc_runtime::stages::compensation::LimitViolation> = Vec::new();
                for v in &c.compensated.violations {
                    match worst.iter_mut().find(|w| w.joint == v.joint && w.kind == v.kind) {
                        Some(w) if v.value.abs() / v.limit > w.value.abs() / w.limit => *w = v,
                        Some(_) => {}
                        None => worst.push(v),
                    }
                }
                for v in worst {
                    // A prismatic joint's limits are lengths per second (squared), a revolute one's angles.
                    let (what, unit, show) = joint_quantity(m, v);
                    let span = s.joint(v.joint).map_or(s.mission.name, |j| j.name);
                    out.push(warning(
                        &codes::simulation::COMPENSATION_LIMIT,
                        format!(
                            "at t = {:.2} s the compensated joint `{}` needs {what} {}{unit}, beyond its limit {}{unit}",
                            v.t,
                            v.name,
                            show(v.value),
                            show(v.limit)
                        ),
                        span,
                        "this joint's limit",
                    )
                    .with_help(
                        "the body's tilt, which the arm follows, changes fastest where the planned acceleration \
                         steps: smooth the timing (`trajectory { smoothing: 500 ms }`), lower the position axes' \
                         `limits { acceleration }`, or raise the joint's limit if its servo can do more",
                    ));
                }
                if let Some(&first) = c.compensated.approximate_samples.first() {
                    out.push(approximate_compensation(s, m, &c.compensated, first));
                }
            }
            (StageKind::Verify, Artifact::Verification(v)) => {
                for f in &v.violations {
                    if let FailureKind::Constraint { constraint, margin } = f.kind {
                        let span = s.constraint(constraint).map_or(s.mission.name, |c| c.name);
                        let d = warning(
                            &codes::simulation::VERIFICATION_CONSTRAINT,
                            format!(
                                "at t = {:.2} s the flown trajectory violates `{}` by {:.1} mm (the plan keeps it)",
                                f.t,
                                constraint_name(m, constraint),
                                -margin * 1e3
                            ),
                            span,
                            "this constraint",
                        );
                        out.push(d.with_help(flown_violation_help(m, constraint, margin)));
                    }
                }
            }
            _ => {}
        }
    }
    out
}
