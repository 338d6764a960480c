//! Model-in-the-loop simulation and compensation on the example missions (issue 6's "Done when"):
//! `missions/peg_in_hole.mission` built through the compiler's build library, its end effector checked
//! against the plan and the tube's bore with the kinematics computed here, independently of the
//! compensation stage's own error figures.

use std::sync::OnceLock;

use amc_cli::check::FsLoader;
use amc_compiler::build::{BuildOptions, Built, build};
use amc_compiler::diagnostics::{RenderStyle, render};
use amc_compiler::{CheckedMission, check_path};
use amc_runtime::base::math::{Iso3, Vec3, body_pose_level};
use amc_runtime::base::model::{Arm, ConstraintKind, Mission, Shape, Subject};
use amc_runtime::body::kinematics::ee_in_world;
use amc_runtime::pipeline::executor::Silent;
use amc_runtime::pipeline::graph::StageKind;
use amc_runtime::pipeline::{Artifact, TimedTrajectory};
use amc_runtime::stages::compensation::CompensationOutcome;
use amc_runtime::stages::sim::SimulatedTrajectory;
use amc_tests::workspace_root;

/// Checks the mission file at `path` (through the file-system loader, as `amc build` does); panics
/// with the rendered diagnostics when it has errors.
pub fn check_file(path: &std::path::Path) -> CheckedMission {
    let name = path.to_str().expect("utf-8 path");
    let out = check_path(name, &FsLoader).unwrap_or_else(|e| panic!("cannot read {name}: {e}"));
    let text = render(&out.diagnostics, &out.sources, RenderStyle::Plain);
    out.mission.unwrap_or_else(|| panic!("{name} does not check:\n{text}"))
}

/// Builds a checked mission without a cache; panics with the rendered diagnostics on failure.
pub fn build_checked(checked: &CheckedMission) -> Result<Built, Vec<amc_compiler::Diagnostic>> {
    let options = BuildOptions {
        seed: None,
        cache: None,
        progress: &Silent,
        salt: b"sim_missions",
        bag_name: checked.file.stem().to_string(),
    };
    build(checked, &options)
}

/// The peg-in-hole mission, built once for every test of this file.
pub fn peg_in_hole() -> &'static Built {
    static BUILT: OnceLock<Built> = OnceLock::new();
    BUILT.get_or_init(|| {
        let checked = check_file(&workspace_root().join("missions/peg_in_hole.mission"));
        build_checked(&checked).unwrap_or_else(|d| panic!("peg_in_hole does not build: {d:?}"))
    })
}

/// The planned trajectory, the simulation of the plan as planned, and the compensation outcome.
pub fn artifacts(built: &Built) -> (&TimedTrajectory, &SimulatedTrajectory, &CompensationOutcome) {
    let Some(Artifact::Trajectory(planned)) = built.artifact(&StageKind::TimeParameterize) else {
        panic!("no trajectory")
    };
    let Some(Artifact::Executed(uncompensated)) = built.artifact(&StageKind::Simulate) else {
        panic!("no simulation")
    };
    let Some(Artifact::Compensated(outcome)) = built.artifact(&StageKind::Compensate) else {
        panic!("no compensation")
    };
    (planned, uncompensated, outcome)
}

/// `ᵈT_W_ee` of sample `k`: the planned control-space state with a level body (paper eq. 1).
pub fn planned_ee(arm: &Arm, planned: &TimedTrajectory, k: usize) -> Vec3 {
    let q = &planned.samples.q[k];
    ee_in_world(&body_pose_level(q[0], q[1], q[2], q[3]), arm, &q[4..]).expect("fk").translation.vector
}

/// The end effector of body pose `body` with joints `q`.
pub fn ee_of(arm: &Arm, body: &Iso3, q: &[f64]) -> Vec3 {
    ee_in_world(body, arm, q).expect("fk").translation.vector
}

/// Per-sample distance (m) between the planned end effector and that of the simulated body of `flown`
/// carrying joints `arm_q`.
pub fn ee_errors(
    arm: &Arm,
    planned: &TimedTrajectory,
    flown: &SimulatedTrajectory,
    arm_q: &[Vec<f64>],
) -> Vec<f64> {
    assert_eq!(flown.t.len(), planned.samples.len());
    assert_eq!(arm_q.len(), planned.samples.len());
    (0..planned.samples.len())
        .map(|k| {
            (ee_of(arm, &flown.body_pose(k).expect("pose"), &arm_q[k]) - planned_ee(arm, planned, k)).norm()
        })
        .collect()
}

fn max(v: impl IntoIterator<Item = f64>) -> f64 {
    v.into_iter().fold(0.0, f64::max)
}

fn arm_of(m: &Mission) -> &Arm {
    m.robot.arm.as_ref().expect("the mission's robot has an arm")
}

/// The accelerating phases of the plan: maximal runs of consecutive samples where the planned body
/// acceleration |p̈| exceeds half its maximum over the trajectory.
fn accelerating_phases(planned: &TimedTrajectory) -> Vec<std::ops::Range<usize>> {
    let accel: Vec<f64> = planned.samples.qdd.iter().map(|a| Vec3::new(a[0], a[1], a[2]).norm()).collect();
    let peak = max(accel.iter().copied());
    assert!(peak > 0.1, "the mission should accelerate, peak {peak} m/s²");
    let mut phases: Vec<std::ops::Range<usize>> = Vec::new();
    for k in (0..accel.len()).filter(|&k| accel[k] > 0.5 * peak) {
        match phases.last_mut() {
            Some(run) if run.end == k => run.end = k + 1,
            _ => phases.push(k..k + 1),
        }
    }
    phases
}

fn rms(v: impl IntoIterator<Item = f64>) -> f64 {
    let (sum, n) = v.into_iter().fold((0.0, 0usize), |(s, n), x| (s + x * x, n + 1));
    (sum / n.max(1) as f64).sqrt()
}

/// Per-sample end-effector errors of peg_in_hole (m): commanded (final simulated body, compensated joint
/// commands), re-simulated (final simulated body, the joints the servos reached), uncompensated
/// (simulation of the plan as planned).
struct PegErrors {
    commanded: Vec<f64>,
    resimulated: Vec<f64>,
    uncompensated: Vec<f64>,
}

fn peg_errors() -> PegErrors {
    let built = peg_in_hole();
    let arm = arm_of(&built.lowered.mission);
    let (planned, uncompensated, outcome) = artifacts(built);
    PegErrors {
        commanded: ee_errors(arm, planned, &outcome.executed, &outcome.compensated.arm.q),
        resimulated: ee_errors(arm, planned, &outcome.executed, &outcome.executed.arm_q),
        uncompensated: ee_errors(arm, planned, uncompensated, &uncompensated.arm_q),
    }
}

#[test]
fn peg_in_hole_compensated_end_effector_stays_within_2_mm_of_the_plan_at_every_sample() {
    let built = peg_in_hole();
    let (planned, _, outcome) = artifacts(built);
    let e = peg_errors();
    let t = &planned.samples.t;
    assert!(t.len() > 200, "{} samples", t.len());
    eprintln!(
        "peg_in_hole: {} samples over {:.2} s, {} iterations; max EE error: commanded {:.4} mm, re-simulated \
         {:.3} mm (RMS {:.3} mm), uncompensated {:.2} mm (RMS {:.2} mm)",
        t.len(),
        planned.duration(),
        outcome.iterations,
        max(e.commanded.iter().copied()) * 1e3,
        max(e.resimulated.iter().copied()) * 1e3,
        rms(e.resimulated.iter().copied()) * 1e3,
        max(e.uncompensated.iter().copied()) * 1e3,
        rms(e.uncompensated.iter().copied()) * 1e3,
    );
    for (k, t) in t.iter().enumerate() {
        let (commanded, resimulated) = (e.commanded[k], e.resimulated[k]);
        assert!(commanded < 2e-3, "t = {t:.2} s: commanded EE {:.3} mm off the plan", commanded * 1e3);
        assert!(resimulated < 2e-3, "t = {t:.2} s: re-simulated EE {:.3} mm off the plan", resimulated * 1e3);
    }
    // The compensation stage's own figures agree with the kinematics computed here.
    assert!((outcome.compensated_error.max - max(e.resimulated.iter().copied())).abs() < 1e-9);
}

/// Tilt of a body attitude from vertical (rad).
fn tilt(r: &amc_runtime::base::math::UnitQuat) -> f64 {
    (r * Vec3::z()).z.clamp(-1.0, 1.0).acos()
}

/// Time-optimal TOPP-RA arrives decelerating, with the body tilted; the trajectory then holds the goal
/// at rest for `trajectory { hold }` (default 1 s), through which the body levels out and the
/// compensated arm keeps the end effector on the goal, ending at rest. (On peg_in_hole flown
/// time-optimally, `smoothing: 0 s`, where arriving tilts the body most.)
#[test]
fn peg_in_hole_ends_held_at_the_goal_with_the_body_level_and_the_arm_at_rest() {
    let dir = tempfile::tempdir().expect("tempdir");
    let source =
        std::fs::read_to_string(workspace_root().join("missions/peg_in_hole.mission")).expect("read");
    let time_optimal = source.replace("smoothing: 300 ms", "smoothing: 0 s");
    assert_ne!(time_optimal, source, "peg_in_hole smooths its timing by 300 ms");
    let file = dir.path().join("peg_time_optimal.mission");
    std::fs::write(&file, time_optimal).expect("write");
    let built = build_checked(&check_file(&file)).unwrap_or_else(|d| panic!("does not build: {d:?}"));
    let built = &built;
    let arm = arm_of(&built.lowered.mission);
    let settings = &built.lowered.mission.trajectory;
    let (planned, _, outcome) = artifacts(built);
    let held = (settings.hold * settings.sample_rate).ceil() as usize;
    assert!(held >= 50, "the default hold is a second: {held} samples");
    let n = planned.samples.len();
    // Every sample on the grid k / rate, the path's last too (the timing is slowed to end on it), so
    // every sample falls on a simulation step and none is recorded up to half a step off its time.
    for (k, t) in planned.samples.t.iter().enumerate() {
        assert!((t * settings.sample_rate - k as f64).abs() < 1e-6, "sample {k} at {t} s is off the grid");
    }
    let arrival = n - 1 - held;
    let goal = &planned.samples.q[arrival];
    for k in arrival + 1..n {
        assert_eq!(&planned.samples.q[k], goal, "sample {k} holds the goal");
        assert!(planned.samples.qd[k].iter().chain(&planned.samples.qdd[k]).all(|v| *v == 0.0));
        let dt = planned.samples.t[k] - planned.samples.t[k - 1];
        assert!((dt * settings.sample_rate - 1.0).abs() < 1e-9, "sampled at the rate: {dt}");
    }
    let flown = &outcome.executed;
    let (tilt_at_arrival, tilt_at_end) =
        (tilt(&flown.body_orientation[arrival]), tilt(&flown.body_orientation[n - 1]));
    eprintln!(
        "peg_in_hole hold: tilt {:.3}° on arrival, {:.4}° at the end",
        tilt_at_arrival.to_degrees(),
        tilt_at_end.to_degrees()
    );
    assert!(tilt_at_arrival > 1f64.to_radians(), "arriving decelerating tilts the body");
    assert!(tilt_at_end < 0.05f64.to_radians(), "level at the end: {:.3}°", tilt_at_end.to_degrees());
    let compensated_end =
        ee_of(arm, &flown.body_pose(n - 1).expect("pose"), &outcome.compensated.arm.q[n - 1]);
    let off = (compensated_end - planned_ee(arm, planned, n - 1)).norm();
    assert!(off < 1e-4, "the end effector ends {:.3} mm off the goal", off * 1e3);
    // The arm swings while the body levels out, then comes to rest (it still follows the body's last
    // millimetre of position convergence: measured 1.9°/s at the end after 95°/s while levelling).
    let speed = |k: usize| max(outcome.compensated.arm.qd[k].iter().map(|v| v.abs()));
    let swing = max((arrival..n).map(speed));
    assert!(
        speed(n - 1) < 0.05 && speed(n - 1) < 0.05 * swing,
        "the compensated arm ends at {} rad/s",
        speed(n - 1)
    );
    // Through the settling the end effector stays on the plan as everywhere else (the 2 mm test above
    // covers every sample, the hold's included).
    assert!(planned.samples.t[n - 1] - planned.samples.t[arrival] >= settings.hold - 1e-9);
}

#[test]
fn peg_in_hole_uncompensated_end_effector_is_off_by_ten_times_more_while_accelerating() {
    let built = peg_in_hole();
    let (planned, uncompensated, _) = artifacts(built);
    let e = peg_errors();
    let t = &planned.samples.t;
    let phases = accelerating_phases(planned);
    // peg_in_hole accelerates towards the tube and brakes into it: two phases, each about a second long.
    assert_eq!(phases.len(), 2, "accelerating phases {phases:?}");
    for phase in phases {
        assert!(phase.len() > 50, "phase {phase:?}");
        let compensated = || phase.clone().map(|k| e.commanded[k].max(e.resimulated[k]));
        let plain = || phase.clone().map(|k| e.uncompensated[k]);
        let (max_c, max_u, rms_c, rms_u) =
            (max(compensated()), max(plain()), rms(compensated()), rms(plain()));
        // Per sample: after the body has tilted (the uncompensated error grows with the tilt; at the
        // first samples of a phase neither has built up).
        let tilt = max(phase.clone().map(|k| uncompensated.tilt(k).expect("tilt")));
        let tilted: Vec<usize> =
            phase.clone().filter(|&k| uncompensated.tilt(k).expect("tilt") > 0.5 * tilt).collect();
        let min_ratio = tilted
            .iter()
            .map(|&k| e.uncompensated[k] / e.commanded[k].max(e.resimulated[k]))
            .fold(f64::INFINITY, f64::min);
        eprintln!(
            "accelerating {:.2}..{:.2} s: uncompensated max {:.2} mm RMS {:.2} mm, compensated max {:.3} mm RMS \
             {:.3} mm: ratios {:.0}× (max) {:.0}× (RMS); max tilt {:.2}°, per-sample ratio ≥ {min_ratio:.0}× on the \
             {} of {} samples tilted by more than half of it",
            t[phase.start],
            t[phase.end - 1],
            max_u * 1e3,
            rms_u * 1e3,
            max_c * 1e3,
            rms_c * 1e3,
            max_u / max_c,
            rms_u / rms_c,
            tilt.to_degrees(),
            tilted.len(),
            phase.len()
        );
        assert!(max_u >= 10.0 * max_c, "max: uncompensated {max_u} m, compensated {max_c} m");
        assert!(rms_u >= 10.0 * rms_c, "RMS: uncompensated {rms_u} m, compensated {rms_c} m");
        assert!(tilted.len() * 10 >= phase.len() * 8, "{} of {} samples tilted", tilted.len(), phase.len());
        assert!(min_ratio >= 10.0, "per-sample ratio {min_ratio}");
    }
}

/// Whether `p` (world) lies inside the cylinder region `pose`/`radius`/`half_height` (axis local z), and
/// its radial margin (m, positive inside).
fn cylinder_margin(pose: &Iso3, radius: f64, half_height: f64, p: &Vec3) -> (bool, f64) {
    let local = pose.inverse_transform_point(&(*p).into());
    let radial = (local.x * local.x + local.y * local.y).sqrt();
    (radial < radius && local.z.abs() <= half_height, radius - radial)
}

#[test]
fn peg_in_hole_compensated_end_effector_stays_in_the_bore_during_the_insertion() {
    let built = peg_in_hole();
    let mission = &built.lowered.mission;
    let arm = arm_of(mission);
    let (planned, uncompensated, outcome) = artifacts(built);
    // The constraint names the bore of the tube obstacle: the free cylinder inside its wall.
    let in_tube = mission.constraints.iter().find(|c| c.name == "in_tube").expect("constraint in_tube");
    let ConstraintKind::Inside { subject: Subject::EndEffector, region } = &in_tube.kind else {
        panic!("in_tube: {:?}", in_tube.kind)
    };
    let tube = mission.world.obstacles.iter().find(|o| o.name == "tube").expect("obstacle tube");
    let Shape::Tube { inner_radius, half_height, .. } = tube.shape else { panic!("tube: {:?}", tube.shape) };
    assert_eq!(region.name, "tube.bore");
    assert_eq!(region.pose, tube.pose);
    assert_eq!(region.shape, Shape::Cylinder { radius: inner_radius, half_height });
    let span = in_tube.span.expect("in_tube has a span");
    let names = |i: usize| mission.waypoints[i].name.as_str();
    assert_eq!((names(span.from.0), names(span.to.0)), ("entry", "inserted"));

    let insertion: Vec<usize> = (0..planned.samples.len())
        .filter(|&k| (span.from.0..span.to.0).contains(&planned.pair_of_sample(k)))
        .collect();
    assert!(insertion.len() > 40, "{} insertion samples", insertion.len());
    let (mut min_commanded, mut min_resimulated, mut min_plain) =
        (f64::INFINITY, f64::INFINITY, f64::INFINITY);
    let mut plain_outside = 0;
    for &k in &insertion {
        let body = outcome.executed.body_pose(k).expect("pose");
        let t = planned.samples.t[k];
        for (what, q, min) in [
            ("commanded", &outcome.compensated.arm.q[k], &mut min_commanded),
            ("re-simulated", &outcome.executed.arm_q[k], &mut min_resimulated),
        ] {
            let (inside, margin) =
                cylinder_margin(&tube.pose, inner_radius, half_height, &ee_of(arm, &body, q));
            assert!(
                inside,
                "t = {t:.2} s: the {what} end effector leaves the bore (radial margin {margin} m)"
            );
            *min = min.min(margin);
        }
        // The planned end effector is on the bore's axis.
        let (inside, margin) =
            cylinder_margin(&tube.pose, inner_radius, half_height, &planned_ee(arm, planned, k));
        assert!(
            inside && (margin - inner_radius).abs() < 1e-6,
            "t = {t:.2} s: planned EE off the axis by {} m",
            inner_radius - margin
        );
        let plain = ee_of(arm, &uncompensated.body_pose(k).expect("pose"), &uncompensated.arm_q[k]);
        let (inside, margin) = cylinder_margin(&tube.pose, inner_radius, half_height, &plain);
        plain_outside += usize::from(!inside);
        min_plain = min_plain.min(margin);
    }
    eprintln!(
        "insertion {:.2}..{:.2} s ({} samples), bore radius {:.1} mm: smallest radial margin commanded {:.2} mm, \
         re-simulated {:.2} mm; uncompensated {:.2} mm, outside the bore at {plain_outside} samples",
        planned.samples.t[insertion[0]],
        planned.samples.t[insertion[insertion.len() - 1]],
        insertion.len(),
        inner_radius * 1e3,
        min_commanded * 1e3,
        min_resimulated * 1e3,
        min_plain * 1e3,
    );
    // Without compensation the end effector would hit the tube: the braking pitch lifts it out of the
    // bore (the paper's Fig. 8: the z error is what makes compensation necessary).
    assert!(plain_outside > 0, "the uncompensated end effector stays inside too (margin {min_plain} m)");
}

#[test]
fn peg_in_hole_in_a_side_wind_is_still_compensated_into_the_bore() {
    // A 2 N side wind, set in the mission: the body drifts downwind by F/(m·k_p) (the position loop
    // has no integrator) and leans into it; compensation moves the arm to keep the peg on its line.
    let text =
        std::fs::read_to_string(workspace_root().join("missions/peg_in_hole.mission")).expect("mission");
    let original = "simulate   { dynamics_rate: 1 kHz }";
    assert!(text.contains(original));
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("windy.mission");
    std::fs::write(&path, text.replace(original, "simulate { disturbances { wind: [0, 2, 0] N } }"))
        .expect("write");
    let built = build_checked(&check_file(&path)).unwrap_or_else(|d| panic!("{d:?}"));
    let mission = &built.lowered.mission;
    assert_eq!(mission.simulation.disturbances.wind_force, Vec3::new(0.0, 2.0, 0.0));
    let arm = arm_of(mission);
    let (planned, uncompensated, outcome) = artifacts(&built);
    let m = mission.robot.uav.mass + arm.links.iter().map(|l| l.mass).sum::<f64>();
    let predicted = 2.0 / (m * mission.simulation.gains.position.y);
    // Settled by the last second (ζω = 4 1/s); the offset is the same with and without compensation.
    let n = planned.samples.len();
    let late: Vec<usize> = (0..n).filter(|&k| planned.samples.t[k] > planned.duration() - 1.0).collect();
    let drift = |s: &SimulatedTrajectory| {
        late.iter().map(|&k| s.body_position[k].y - planned.samples.q[k][1]).sum::<f64>() / late.len() as f64
    };
    let commanded = ee_errors(arm, planned, &outcome.executed, &outcome.compensated.arm.q);
    let resimulated = ee_errors(arm, planned, &outcome.executed, &outcome.executed.arm_q);
    let plain = ee_errors(arm, planned, uncompensated, &uncompensated.arm_q);
    eprintln!(
        "2 N side wind: body drift {:.2} mm (uncompensated run) / {:.2} mm (compensated run), predicted {:.2} mm; \
         EE max error uncompensated {:.2} mm, compensated {:.3} mm (commanded {:.4} mm)",
        drift(uncompensated) * 1e3,
        drift(&outcome.executed) * 1e3,
        predicted * 1e3,
        max(plain.iter().copied()) * 1e3,
        max(resimulated.iter().copied()) * 1e3,
        max(commanded.iter().copied()) * 1e3,
    );
    for s in [uncompensated, &outcome.executed] {
        assert!(
            (drift(s) - predicted).abs() < 0.01 * predicted,
            "drift {} m, predicted {predicted} m",
            drift(s)
        );
    }
    assert!(max(plain.iter().copied()) > predicted, "the uncompensated peg drifts with the body");
    assert!(max(commanded.iter().copied()) < 2e-3 && max(resimulated.iter().copied()) < 2e-3);
    // And inside the bore while inserted.
    let tube = mission.world.obstacles.iter().find(|o| o.name == "tube").expect("tube");
    let Shape::Tube { inner_radius, half_height, .. } = tube.shape else { panic!() };
    let span = mission.constraints.iter().find(|c| c.name == "in_tube").and_then(|c| c.span).expect("span");
    for k in (0..n).filter(|&k| (span.from.0..span.to.0).contains(&planned.pair_of_sample(k))) {
        let ee = ee_of(arm, &outcome.executed.body_pose(k).expect("pose"), &outcome.executed.arm_q[k]);
        assert!(
            cylinder_margin(&tube.pose, inner_radius, half_height, &ee).0,
            "t = {}",
            planned.samples.t[k]
        );
    }
}

/// `missions/labyrinth.mission` end to end: every sample is compensated exactly (no AMC0807), the
/// compensated end effector, recomputed here from the simulated body and joints, stays within 5 mm of
/// the plan, and the compensation removes at least 90 % of the uncompensated error.
#[test]
fn labyrinth_is_compensated_exactly_to_within_5_mm() {
    let checked = check_file(&workspace_root().join("missions/labyrinth.mission"));
    let built = build_checked(&checked).unwrap_or_else(|d| panic!("labyrinth does not build: {d:?}"));
    let codes: Vec<&str> = built.warnings.iter().map(|d| d.code.code).collect();
    assert!(!codes.contains(&"AMC0807"), "approximate compensation: {codes:?}");
    let (planned, uncompensated, outcome) = artifacts(&built);
    assert!(outcome.compensated.approximate_samples.is_empty());
    let arm = arm_of(&checked.mission);
    let compensated = max(ee_errors(arm, planned, &outcome.executed, &outcome.executed.arm_q));
    let before = max(ee_errors(arm, planned, uncompensated, &uncompensated.arm_q));
    assert!(compensated < 5e-3, "compensated end effector off by {compensated} m");
    assert!(compensated < 0.1 * before, "compensated {compensated} m vs uncompensated {before} m");
}

/// `missions/labyrinth.mission` builds, verification included, with every seed from 1 to 20, and every
/// seed's end effector is compensated exactly (no AMC0807) to within 5 mm of the plan (recomputed here
/// from the simulated body and joints), and flies clear of the walls by the 5 cm it asks for (no
/// AMC0805: without the planner's 1 cm clearance margin 12 of these seeds came 0.1–8 mm closer). Without the planner's singularity margin, 8 of these 20 seeds'
/// paths passed the walls with the elbow near its stretched pose: the body's tilt then took the end
/// effector out of reach for up to 2 s, and on seed 4 the arm whipped back at 54 000°/s², 21 mm off.
#[test]
fn labyrinth_builds_and_is_compensated_exactly_with_every_seed_from_1_to_20() {
    let checked = check_file(&workspace_root().join("missions/labyrinth.mission"));
    let arm = arm_of(&checked.mission);
    let mut failed = Vec::new();
    for seed in 1..=20 {
        let options = BuildOptions {
            seed: Some(seed),
            cache: None,
            progress: &Silent,
            salt: b"sim_missions",
            bag_name: "labyrinth".to_string(),
        };
        match build(&checked, &options) {
            Err(diagnostics) => {
                let messages: Vec<String> =
                    diagnostics.iter().map(|d| format!("{}: {}", d.code.code, d.message)).collect();
                failed.push((seed, messages));
            }
            Ok(built) => {
                let codes: Vec<&str> = built.warnings.iter().map(|d| d.code.code).collect();
                if codes.contains(&"AMC0805") {
                    failed.push((seed, vec![format!("the flight breaks a constraint: {codes:?}")]));
                }
                let (planned, _, outcome) = artifacts(&built);
                let approximate = outcome.compensated.approximate_samples.len();
                let error = max(ee_errors(arm, planned, &outcome.executed, &outcome.executed.arm_q));
                if approximate > 0 || error >= 5e-3 {
                    failed.push((seed, vec![format!("{approximate} approximate samples, {error} m off")]));
                }
            }
        }
    }
    assert!(failed.is_empty(), "seeds that do not build or compensate: {failed:#?}");
}

/// At a sharp corner between two waypoint pairs (not blended: the path passes the waypoint) the
/// reference stays on the checked segments to a millimetre or so: the spline's knots are close together
/// next to the corner. Here 6 mm from a wall, which the reference used to cut by 2.5 mm (a 8.5 mm swing
/// with knots every 10 cm) so that the flight hit it.
#[test]
fn the_reference_keeps_to_the_segments_at_a_sharp_waypoint_corner() {
    let dir = tempfile::tempdir().expect("tempdir");
    let file = dir.path().join("corner.mission");
    std::fs::write(
        &file,
        "use stdlib::asctec_neo
robot plain { uav: asctec_neo }
world w {
  bounds: { min: [-1, -2, 0.3] m, max: [3, 2, 2.5] m }
  obstacle wall: box { center: [1.486, 0, 1.2] m, size: [0.1, 4, 2] m }
}
mission m {
  robot: plain
  world: w
  waypoints {
    a: config { position: [0, 0, 1.2] m }
    b: config { position: [1, 0, 1.2] m }
    c: config { position: [1, -1, 1.2] m }
  }
}
",
    )
    .expect("write");
    let built = build_checked(&check_file(&file)).unwrap_or_else(|d| panic!("does not build: {d:?}"));
    let Some(Artifact::Trajectory(planned)) = built.artifact(&StageKind::TimeParameterize) else {
        panic!("no trajectory")
    };
    // Past the corner at (1, 0): beyond x = 1 on the way there, above y = 0 on the way out.
    let swing = planned.samples.q.iter().map(|q| (q[0] - 1.0).max(q[1]).max(0.0)).fold(0.0, f64::max);
    eprintln!("corner: the reference swings {:.2} mm past the corner", swing * 1e3);
    assert!(swing < 2e-3, "the reference swings {:.2} mm past the corner", swing * 1e3);
}

/// The default integrator (the explicit midpoint rule) flies peg_in_hole's compiled trajectory (the
/// compensated arm) within a few micrometres of RK4: the end effector within 5 µm, the body within
/// 5 µm and 20 µrad, the joints within 50 µrad (measured: 0.22 µm, 0.14 µm, 0.44 µrad, 1.5 µrad), three
/// orders below the millimetre the compensation is judged by. The midpoint run is the build's own.
#[test]
fn the_midpoint_rules_fly_within_micrometres_of_rk4() {
    use amc_runtime::base::model::{Integrator, SimulationSettings};
    use amc_runtime::stages::sim::Simulator;
    let built = peg_in_hole();
    let mission = &built.lowered.mission;
    assert_eq!(mission.simulation.integrator, Integrator::PredictedMidpoint, "the default");
    let (planned, _, outcome) = artifacts(built);
    let arm = arm_of(mission);
    let fly = |integrator| {
        let settings = SimulationSettings { integrator, ..mission.simulation.clone() };
        let mut simulator =
            Simulator::new(&mission.robot, &settings, mission.limits.max_tilt).expect("simulator");
        simulator.run(&planned.samples, Some(&outcome.compensated.arm), &|_| {}).expect("flies")
    };
    let rk4 = fly(Integrator::Rk4);
    for integrator in [Integrator::PredictedMidpoint, Integrator::Midpoint] {
        let flown = fly(integrator);
        if integrator == mission.simulation.integrator {
            assert_eq!(flown, outcome.executed, "the build flew the default");
        }
        let (mut ee, mut body, mut attitude, mut joints) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for k in 0..planned.samples.len() {
            let (a, b) = (flown.body_pose(k).expect("pose"), rk4.body_pose(k).expect("pose"));
            ee = ee.max((ee_of(arm, &a, &flown.arm_q[k]) - ee_of(arm, &b, &rk4.arm_q[k])).norm());
            body = body.max((a.translation.vector - b.translation.vector).norm());
            attitude = attitude.max(a.rotation.angle_to(&b.rotation));
            let dq = flown.arm_q[k].iter().zip(&rk4.arm_q[k]).map(|(x, y)| (x - y).abs());
            joints = joints.max(max(dq));
        }
        eprintln!(
            "{integrator:?} vs rk4: ee {ee:.2e} m, body {body:.2e} m, attitude {attitude:.2e} rad, joints \
             {joints:.2e} rad"
        );
        assert!(ee > 0.0, "two integrators, two flights");
        assert!(ee < 5e-6 && body < 5e-6 && attitude < 2e-5 && joints < 5e-5, "{integrator:?}");
    }
}
