//! Every runtime error a build can end in labels the mission value that caused it: a table that
//! constructs each variant (every TOPP-RA error, by an exhaustive match, so a new variant must be added
//! here) and checks the text under the diagnostic's primary label.

use amc_runtime::base::model::{Section, Setting};
use amc_runtime::pipeline::PipelineError;
use amc_runtime::stages::compensation::CompensationError;
use amc_runtime::stages::planning::PlanError;
use amc_runtime::stages::sim::SimError;
use amc_runtime::toppra::{
    AxisRole, Binding, Boundary, ConstraintRef, LimitKind, Side, ToppraError, UavField,
};

use crate::diagnostics::{Diagnostic, Span};
use crate::{CheckOutput, MemoryLoader, keys};

/// Every setting the runtime can blame is written, each with a text of its own.
const MISSION: &str = r#"use stdlib::neo_arm3

world open {
  bounds: { min: [-5, -5, 0] m, max: [5, 5, 5] m }
}

mission keyed {
  robot: neo_arm3
  world: open
  waypoints {
    a: config { position: [0, 0, 1] m, yaw: 0 deg, arm: [-90, -30, -60] deg }
    b: config { position: [1, 0, 1] m, yaw: 0 deg, arm: [-90, -30, -60] deg }
  }
  limits {
    velocity:     [0.51 m/s, 0.52 m/s, 0.33 m/s, 31 deg/s]
    acceleration: [0.54 m/s^2, 0.55 m/s^2, 0.36 m/s^2, 47 deg/s^2, 101 deg/s^2, 102 deg/s^2, 103 deg/s^2]
    max_tilt: 25 deg
  }
  plan {
    time_budget: 2 s, max_iterations: 100, range: 0.3 m, goal_bias: 5 %, seed: 7
    goal_tolerance: 1 cm, singularity_margin: 40 %, clearance_margin: 1 cm, corner_blend: 50 cm
  }
  trajectory { gridpoints: 400, sample_rate: 100 Hz, smoothing: 300 ms, hold: 1 s }
  simulate { controller_rate: 100 Hz, dynamics_rate: 1 kHz, attitude: model }
  compensate { task: position, tolerance: 0.1 mm }
}
"#;

fn repair_failure() -> amc_runtime::pipeline::repair::RepairFailure {
    use amc_runtime::stages::compensation::{LimitKind, LimitViolation};
    amc_runtime::pipeline::repair::RepairFailure {
        iterations: 6,
        pair: 0,
        worst: LimitViolation {
            sample: 10,
            t: 0.1,
            joint: 1,
            name: "q2".into(),
            kind: LimitKind::Acceleration,
            value: -20.0,
            limit: 10.0,
        },
        remaining: 3,
        duration_s: 9.0,
        duration_before_s: 4.0,
    }
}

/// The repair loop's failure names the joint, the pair, the time and what is left; the pair's
/// waypoints are labelled as well.
#[test]
fn a_repair_failure_names_the_pair_and_the_joint() {
    let out = checked();
    let (d, t) = primary(&out, &PipelineError::Repair(Box::new(repair_failure())));
    assert_eq!(t, "q2");
    assert_eq!(d.code.code, crate::codes::simulation::REPAIR_FAILED.code);
    let message = d.message.as_str();
    assert!(
        message.starts_with(
            "after 6 repair iterations the compensated joint `q2` still needs acceleration 1145.9°/s²"
        ),
        "{message}"
    );
    assert!(
        message.contains("beyond its limit 573.0°/s², at t = 0.10 s between `a` and `b` (3 excesses left"),
        "{message}"
    );
    assert!(message.contains("the flight takes 9.00 s, 4.00 s before the repair"), "{message}");
    let labels: Vec<String> = d.secondary.iter().map(|l| text(&out, l.span)).collect();
    assert!(labels.contains(&"a".to_string()) && labels.contains(&"b".to_string()), "{labels:?}");
}

/// A waypoint whose flown pointing is more than 2° off is a warning at that waypoint; within 2° none.
#[test]
fn a_waypoint_pointing_missed_by_more_than_2_degrees_is_a_warning_there() {
    use amc_runtime::pipeline::report::{BuildSummary, WaypointHold};
    let out = checked();
    let checked = out.mission.as_ref().expect("checked");
    let hold = |name: &str, degrees: f64| WaypointHold {
        name: name.into(),
        t_s: 1.5,
        position_error_m: 1e-3,
        pointing_error_rad: Some(degrees.to_radians()),
    };
    let summary = BuildSummary { waypoints: vec![hold("a", 1.9), hold("b", 3.1)], ..BuildSummary::default() };
    let warnings = super::waypoint_pointing(checked, &summary);
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    let d = &warnings[0];
    assert_eq!(d.code.code, crate::codes::simulation::WAYPOINT_POINTING.code);
    assert!(d.message.contains("points 3.1° away from `b`'s pointing at t = 1.50 s"), "{}", d.message);
    let label = d.primary.as_ref().expect("label");
    assert_eq!(text(&out, label.span), "b");
}

fn checked() -> CheckOutput {
    let out = crate::check("keyed.mission", MISSION.as_bytes(), &MemoryLoader::new());
    assert!(out.mission.is_some(), "the mission checks: {:?}", out.diagnostics);
    out
}

fn text(out: &CheckOutput, span: Span) -> String {
    let file = out.sources.get(span.file).expect("the span's file");
    file.text[span.start..span.end].to_string()
}

fn primary(out: &CheckOutput, error: &PipelineError) -> (Diagnostic, String) {
    let checked = out.mission.as_ref().expect("checked");
    let d = super::failure(checked, &checked.mission, None, error);
    let label = d.primary.as_ref().unwrap_or_else(|| panic!("{error}: no label"));
    let t = text(out, label.span);
    (d, t)
}

/// The text the primary label of a TOPP-RA error of the timing stage is on (the start of it).
fn toppra_expected(e: &ToppraError) -> &'static str {
    use ToppraError as E;
    match e {
        E::InvalidLimit { kind: LimitKind::Velocity, axis: 1, .. } => "0.52 m/s",
        E::InvalidLimit { kind: LimitKind::Acceleration, axis: 4, .. } => "101 deg/s^2",
        // The velocity list stops at yaw: the arm joint's own limit is the one at fault.
        E::InvalidLimit { kind: LimitKind::Velocity, .. } => "q2",
        E::InvalidLimit { .. } => "acceleration:",
        E::InvalidUav { field: UavField::MaxTilt, .. } => "max_tilt: 25 deg",
        E::InvalidUav { field: UavField::Mass | UavField::MaxThrust | UavField::MinThrust, .. } => {
            "asctec_neo"
        }
        E::CannotHover { .. } => "asctec_neo",
        E::InvalidGridpoints { .. } => "gridpoints: 400",
        E::InvalidSampleRate { .. } => "sample_rate: 100 Hz",
        E::LimitCount { kind: LimitKind::Velocity, .. } => "velocity:",
        E::LimitCount { kind: LimitKind::Acceleration, .. } => "acceleration:",
        E::Uncontrollable { .. } => "0.36 m/s^2",
        E::EndVelocityTooHigh { .. } => "0.51 m/s",
        E::StartVelocityNotControllable { .. } => "max_tilt: 25 deg",
        E::TooFewWaypoints { .. } => "hold: 1 s",
        // Parts of the problem the stage derives from the planned path (or TOPP-RA's own settings):
        // the limits it was timed within.
        E::InvalidUav { .. }
        | E::NoAxes
        | E::RaggedWaypoint { .. }
        | E::NonFiniteWaypoint { .. }
        | E::PathParameterCount { .. }
        | E::PathParameterNotIncreasing { .. }
        | E::CoincidentWaypoints { .. }
        | E::DegenerateSpline { .. }
        | E::AxisOutOfRange { .. }
        | E::NoConstraints
        | E::InvalidBoundaryVelocity { .. }
        | E::Unbounded { .. }
        | E::StopInsidePath { .. }
        | E::Numerical { .. } => "limits {",
    }
}

fn toppra_errors() -> Vec<ToppraError> {
    use ToppraError as E;
    let bind = |c: Vec<ConstraintRef>| Binding(c);
    vec![
        E::TooFewWaypoints { count: 1 },
        E::NoAxes,
        E::RaggedWaypoint { index: 1, len: 3, expected: 7 },
        E::NonFiniteWaypoint { index: 1, axis: 2, value: f64::NAN },
        E::PathParameterCount { len: 3, expected: 2 },
        E::PathParameterNotIncreasing { index: 1, value: 0.0, previous: 0.0 },
        E::CoincidentWaypoints { index: 0 },
        E::DegenerateSpline { index: 0 },
        E::LimitCount { kind: LimitKind::Velocity, len: 4, dof: 7 },
        E::LimitCount { kind: LimitKind::Acceleration, len: 4, dof: 7 },
        E::InvalidLimit { kind: LimitKind::Velocity, axis: 1, lower: 0.0, upper: 0.0 },
        E::InvalidLimit { kind: LimitKind::Velocity, axis: 5, lower: -1.0, upper: f64::NAN },
        E::InvalidLimit { kind: LimitKind::Acceleration, axis: 4, lower: 1.0, upper: 2.0 },
        E::AxisOutOfRange { axis: 9, dof: 7, role: AxisRole::Angular },
        E::InvalidUav { field: UavField::MaxTilt, value: 2.0, reason: "" },
        E::InvalidUav { field: UavField::Mass, value: -1.0, reason: "" },
        E::InvalidUav { field: UavField::MaxThrust, value: -1.0, reason: "" },
        E::InvalidUav { field: UavField::Gravity, value: -1.0, reason: "" },
        E::CannotHover { needed: 40.0, min_thrust: 0.0, max_thrust: 30.0 },
        E::NoConstraints,
        E::InvalidGridpoints { reason: "none".into() },
        E::InvalidBoundaryVelocity { boundary: Boundary::End, value: -1.0 },
        E::Uncontrollable {
            gridpoint: 3,
            s: 0.5,
            binding: bind(vec![
                ConstraintRef::ControllableSet { gridpoint: 4, side: Side::Upper },
                ConstraintRef::Acceleration { axis: 2, gridpoint: 3, side: Side::Lower },
                ConstraintRef::Tilt { gridpoint: 3 },
            ]),
        },
        E::EndVelocityTooHigh {
            end_sd: 1.0,
            max_sd: 0.5,
            binding: bind(vec![ConstraintRef::Velocity { axis: 0, gridpoint: 400 }]),
        },
        E::StartVelocityNotControllable {
            start_sd: 1.0,
            s: 0.0,
            min_sd: 0.0,
            max_sd: 0.5,
            binding: bind(vec![
                ConstraintRef::BoundaryVelocity { boundary: Boundary::Start },
                ConstraintRef::Tilt { gridpoint: 0 },
            ]),
        },
        E::Unbounded { gridpoint: 3, s: 0.5 },
        E::StopInsidePath { interval: 3, s: 0.5 },
        E::Numerical { gridpoint: 3, s: 0.5, binding: bind(vec![]) },
        E::InvalidSampleRate { rate: 0.0, reason: "" },
    ]
}

#[test]
fn every_toppra_error_labels_the_value_that_caused_it() {
    let out = checked();
    for e in toppra_errors() {
        let (d, t) = primary(&out, &PipelineError::Toppra(e.clone()));
        assert!(t.starts_with(toppra_expected(&e)), "{e}: the label is on `{t}`: {d:?}");
        assert_eq!(d.code.code, "AMC0801", "{e}");
    }
}

#[test]
fn a_binding_limit_is_labelled_by_its_axis_and_every_further_one_too() {
    let out = checked();
    let e = toppra_errors().into_iter().find(|e| matches!(e, ToppraError::Uncontrollable { .. }));
    let (d, _) = primary(&out, &PipelineError::Toppra(e.expect("in the table")));
    let primary = d.primary.as_ref().expect("a label");
    assert_eq!(primary.message, "the acceleration limit of `z` binds here");
    let further: Vec<String> = d.secondary.iter().map(|l| text(&out, l.span)).collect();
    assert_eq!(further, ["max_tilt: 25 deg"], "{d:?}");
}

#[test]
fn every_planner_setting_error_labels_its_field() {
    let out = checked();
    for setting in Setting::ALL.into_iter().filter(|s| s.section() == Section::Plan) {
        let (d, t) = primary(&out, &PipelineError::Plan(PlanError::BadSetting { setting, value: -1.0 }));
        assert!(t.starts_with(&format!("{}:", keys::field_name(setting))), "{setting:?}: on `{t}`");
        assert!(d.message.contains(&keys::written(setting)), "{}", d.message);
    }
}

#[test]
fn simulation_errors_label_the_setting_that_caused_them() {
    let out = checked();
    let rates = || SimError::Rates { dynamics_rate: 1000.0, controller_rate: 300.0 };
    let cases: Vec<(PipelineError, &str)> = vec![
        (PipelineError::Sim(rates()), "dynamics_rate: 1 kHz"),
        (PipelineError::Sim(SimError::MaxTilt(2.0)), "max_tilt: 25 deg"),
        (PipelineError::Sim(SimError::Recording { reason: "short".into() }), "attitude: model"),
        (PipelineError::Sim(SimError::Diverged { t: 1.0, reason: "NaN" }), "simulate {"),
        (PipelineError::Compensation(CompensationError::Simulation(rates())), "dynamics_rate: 1 kHz"),
        (PipelineError::Compensation(CompensationError::NoArm), "compensate {"),
        // The repair loop's failure: at the joint (the stdlib arm's `q2`), naming its pair.
        (PipelineError::Repair(Box::new(repair_failure())), "q2"),
    ];
    for (e, want) in cases {
        let (d, t) = primary(&out, &e);
        assert!(t.starts_with(want), "{e}: on `{t}`: {d:?}");
    }
}
