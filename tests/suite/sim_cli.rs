//! `amc build` of simulation and compensation findings through the in-process CLI: joint limits the
//! compensated arm exceeds (AMC0806), collisions of the flown trajectory (AMC0804), and the metrics of
//! `--report json`.

/// Rendered diagnostics as one line: box-drawing margins and line wraps removed, whitespace collapsed.
pub fn flatten(rendered: &str) -> String {
    rendered.replace(['│', '·'], " ").split_whitespace().collect::<Vec<_>>().join(" ")
}

use std::path::{Path, PathBuf};

use amc_cli::{EXIT_FAILURE, EXIT_OK};
use amc_runtime::stages::compensation::differentiate;
use amc_tests::workspace_root;

use crate::cli::amc;
use crate::sim_missions::{artifacts, build_checked, check_file, ee_errors, peg_in_hole};

fn read(rel: &str) -> String {
    std::fs::read_to_string(workspace_root().join(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

/// peg_in_hole flown by a NEO whose arm has the paper arm's geometry and masses but a slower second
/// joint: 20°/s and 300°/s² instead of the XM430's 276°/s and 600°/s²; the repair loop off, so that
/// what the compensation exceeds is reported as warnings.
fn slow_joint_mission() -> String {
    slow_joint_mission_with_repair()
        .replace("compensate { task: position }", "compensate { task: position, repair_iterations: 0 }")
}

/// [`slow_joint_mission`] with the repair loop on (as bundled).
fn slow_joint_mission_with_repair() -> String {
    let arm = read("stdlib/paper_arm_3dof.mission").replace("arm paper_arm_3dof", "arm slow_arm").replace(
        "joint q2 { position: [-120, 120] deg, velocity: 46 * 360 deg/min, acceleration: 600 deg/s^2",
        "joint q2 { position: [-120, 120] deg, velocity: 20 deg/s, acceleration: 300 deg/s^2",
    );
    assert!(arm.contains("velocity: 20 deg/s"), "the stdlib arm's q2 line changed");
    let mission = read("missions/peg_in_hole.mission")
        .replace("use stdlib::neo_arm3", "use stdlib::asctec_neo")
        .replace("robot: neo_arm3", "robot: slow_neo");
    format!("{mission}\n{arm}\nrobot slow_neo {{\n  uav: asctec_neo\n  arm: slow_arm\n}}\n")
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).expect("write");
    path
}

fn build_args<'a>(mission: &'a Path, bag: &'a Path) -> Vec<&'a str> {
    vec!["build", mission.to_str().expect("path"), "-o", bag.to_str().expect("path"), "--no-cache", "--quiet"]
}

/// `(time s, value, limit)` of the AMC0806 warning on `joint`'s `what` ("velocity" or
/// "acceleration") in flattened stderr, in degrees.
fn limit_warning(err: &str, joint: &str, what: &str) -> Option<(f64, f64, f64)> {
    let needle = format!("the compensated joint `{joint}` needs {what} ");
    let at = err.find(&needle)?;
    let before = &err[..at];
    let t: f64 = before[before.rfind("at t = ")? + 7..].trim_end().trim_end_matches(" s").parse().ok()?;
    let rest = &err[at + needle.len()..];
    let numbers: Vec<f64> = rest
        .split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-'))
        .filter(|s| !s.is_empty())
        .take(2)
        .filter_map(|s| s.parse().ok())
        .collect();
    // "V°/s, beyond its limit L°/s" (or °/s²).
    match numbers.as_slice() {
        [value, limit] => Some((t, *value, *limit)),
        _ => None,
    }
}

#[test]
fn joint_limits_the_compensation_exceeds_are_warnings_naming_time_and_joint() {
    let dir = tempfile::tempdir().expect("tempdir");
    let text = slow_joint_mission();
    let mission = write(dir.path(), "slow.mission", &text);
    let bag = dir.path().join("slow.bag");
    let (status, _, err) = amc(&build_args(&mission, &bag));
    assert_eq!(status, EXIT_OK, "{err}");
    assert!(bag.join("metadata.yaml").is_file(), "warnings do not stop the build");
    let flat = flatten(&err);
    assert!(flat.contains("AMC0806"), "{err}");

    // The same build through the library: the compensated arm the warnings are about.
    let built = build_checked(&check_file(&mission)).unwrap_or_else(|d| panic!("{d:?}"));
    let (_, _, outcome) = artifacts(&built);
    let arm = &outcome.compensated.arm;
    // Joint velocities and accelerations recomputed here from the compensated joint positions.
    let (qd, qdd) = differentiate(&arm.t, &arm.q);
    let worst = |series: &[Vec<f64>], j: usize| {
        let (k, v) = series
            .iter()
            .map(|row| row[j].abs())
            .enumerate()
            .fold((0, 0.0), |b, (k, v)| if v > b.1 { (k, v) } else { b });
        (arm.t[k], v.to_degrees())
    };
    for (what, series, limit) in [("velocity", &qd, 20.0), ("acceleration", &qdd, 300.0)] {
        let (t, value, stated) =
            limit_warning(&flat, "q2", what).unwrap_or_else(|| panic!("no {what} warning: {err}"));
        let (t_worst, v_worst) = worst(series, 1);
        eprintln!(
            "q2 {what}: warned at t = {t} s, {value}° (limit {stated}°); recomputed worst {v_worst:.1}° at {t_worst:.2} s"
        );
        assert_eq!(stated, limit);
        assert!(value > limit, "{value} ≤ {limit}");
        // The warning names the worst sample: its time and value to the message's rounding.
        assert!((t - t_worst).abs() < 0.006, "{t} vs {t_worst}");
        assert!((value - v_worst).abs() < 0.051, "{value} vs {v_worst}");
    }
    // The label points at the slow joint's limits in the mission file.
    let q2_line = text.lines().position(|l| l.contains("velocity: 20 deg/s")).expect("q2 line") + 1;
    assert!(err.contains(&format!("slow.mission:{q2_line}:")), "{err}");
    // Joints within their limits are not named for velocity.
    assert!(limit_warning(&flat, "q1", "velocity").is_none(), "{err}");
    // --deny-warnings turns them into a failure: nothing is written (the bag of the build above stays
    // as it was), and the report says so.
    let before: Vec<(std::path::PathBuf, Vec<u8>)> = std::fs::read_dir(&bag)
        .expect("bag")
        .map(|e| e.expect("entry").path())
        .map(|p| (p.clone(), std::fs::read(&p).expect("read")))
        .collect();
    let mut args = build_args(&mission, &bag);
    args.extend(["--deny-warnings", "--report", "json"]);
    let (status, stdout, err) = amc(&args);
    assert_eq!(status, EXIT_FAILURE, "{err}");
    let report: serde_json::Value = serde_json::from_str(&stdout).unwrap_or_else(|e| panic!("{e}: {stdout}"));
    assert_eq!(report["ok"], false, "{report}");
    assert!(report["warnings"].as_u64() >= Some(1), "{report}");
    for (p, bytes) in &before {
        assert_eq!(&std::fs::read(p).expect("still there"), bytes, "{} was replaced", p.display());
    }
    // Into a new directory: none is made.
    let fresh = dir.path().join("denied.bag");
    let mut args = build_args(&mission, &fresh);
    args.push("--deny-warnings");
    assert_eq!(amc(&args).0, EXIT_FAILURE);
    assert!(!fresh.exists(), "a denied build writes no bag");
}

/// A straight flight along +x under a beam that clears the level body's rear edge by `gap` metres: the
/// NEO's collision cylinder (radius 43 cm, 10 cm tall) at 1.2 m has its top at 1.25 m, and the beam
/// (20 cm deep along x, 1 m wide) hangs over its rear edge.
fn beam_mission(gap: f64) -> String {
    format!(
        "use stdlib::neo_arm3

world hangar {{
  bounds: {{ min: [-1, -1, 0.3] m, max: [3, 1, 2.5] m }}
  obstacle beam: box {{ center: [-0.45, 0, {z}] m, size: [0.2, 1.0, 0.1] m }}
}}

mission duck {{
  robot: neo_arm3
  world: hangar
  waypoints {{
    start: config {{ position: [0, 0, 1.2] m, yaw: 0 deg, arm: [-90, -30, -60] deg }}
    goal:  config {{ position: [1.5, 0, 1.2] m, yaw: 0 deg, arm: [-90, -30, -60] deg }}
  }}
  limits {{
    velocity:     [0.5 m/s, 0.5 m/s, 0.3 m/s, 30 deg/s]
    acceleration: [0.5 m/s^2, 0.5 m/s^2, 0.3 m/s^2, 45 deg/s^2]
  }}
  plan {{ max_iterations: 2000, time_budget: 2 s, seed: 1 }}
  compensate {{ repair_iterations: 0 }}
}}
",
        z = 1.25 + gap + 0.05
    )
}

#[test]
fn a_collision_of_the_flown_trajectory_is_an_error_naming_time_and_obstacle() {
    let dir = tempfile::tempdir().expect("tempdir");
    // 15 mm above the rear edge: clear for the level plan; accelerating forward pitches the nose down
    // and lifts the rear edge by 0.43 m·sin θ, 15 mm at θ ≈ 2°, which the body reaches in about 0.1 s.
    let text = beam_mission(0.015);
    let mission = write(dir.path(), "duck.mission", &text);
    let bag = dir.path().join("duck.bag");
    let (status, _, err) = amc(&build_args(&mission, &bag));
    assert_eq!(status, EXIT_FAILURE, "{err}");
    assert!(!bag.exists(), "no bag for a trajectory that collides");
    let flat = flatten(&err);
    assert!(flat.contains("AMC0804"), "{err}");
    let needle = "(between `start` and `goal`) the flown trajectory collides: the body hits obstacle `beam`";
    let at = flat.find(needle).unwrap_or_else(|| panic!("{err}"));
    let before = &flat[..at];
    let t: f64 = before[before.rfind("at t = ").expect("time") + 7..]
        .trim_end()
        .trim_end_matches(" s")
        .parse()
        .expect("time");
    eprintln!("beam 15 mm above the rear edge: collision at t = {t} s");
    assert!((0.03..0.2).contains(&t), "collision at t = {t} s");
    // The label is on the obstacle.
    let beam_line = text.lines().position(|l| l.contains("obstacle beam")).expect("beam") + 1;
    assert!(err.contains(&format!("duck.mission:{beam_line}:")), "{err}");
    // The plan itself is clear: `amc check` passes, and with the beam 5 cm higher the flight is too,
    // and the build reports its clearance.
    assert_eq!(amc(&["check", mission.to_str().expect("path")]).0, EXIT_OK);
    let high = write(dir.path(), "high.mission", &beam_mission(0.05));
    let mut args = build_args(&high, &bag);
    args.extend(["--report", "json"]);
    let (status, out, err) = amc(&args);
    assert_eq!(status, EXIT_OK, "{err}");
    let report: serde_json::Value = serde_json::from_str(&out).expect("json");
    let clearance = report["min_clearance_m"].as_f64().expect("clearance");
    // The rear rim (x = −0.43 m, z = +0.05 m in the body) pitched by the largest tilt θ rises by
    // 0.43·sin θ + 0.05·(cos θ − 1).
    let tilt = report["max_tilt_rad"].as_f64().expect("tilt");
    let predicted = 0.05 - (0.43 * tilt.sin() + 0.05 * (tilt.cos() - 1.0));
    eprintln!(
        "beam 50 mm above: min clearance {:.2} mm, predicted from the max tilt {:.2}° {:.2} mm",
        clearance * 1e3,
        tilt.to_degrees(),
        predicted * 1e3
    );
    assert!((clearance - predicted).abs() < 1.5e-3, "{clearance} vs {predicted}");
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

#[test]
fn the_build_report_carries_the_simulation_metrics() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mission = workspace_root().join("missions/peg_in_hole.mission");
    let bag = dir.path().join("peg.bag");
    let mut args = build_args(&mission, &bag);
    args.extend(["--report", "json"]);
    let (status, out, err) = amc(&args);
    assert_eq!(status, EXIT_OK, "{err}");
    let r: serde_json::Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"));
    let num = |v: &serde_json::Value| v.as_f64().unwrap_or_else(|| panic!("not a number: {v} in {out}"));
    let ee = &r["ee_error_m"];
    let (u_max, u_rms, c_max, c_rms) = (
        num(&ee["uncompensated_max"]),
        num(&ee["uncompensated_rms"]),
        num(&ee["compensated_max"]),
        num(&ee["compensated_rms"]),
    );
    let (tilt, saturation, clearance) =
        (num(&r["max_tilt_rad"]), num(&r["saturation_s"]), num(&r["min_clearance_m"]));
    let iterations = r["iterations"].as_u64().expect("iterations");
    let duration = num(&r["duration_s"]);
    eprintln!(
        "report: EE uncompensated max {:.2} mm RMS {:.2} mm, compensated max {:.3} mm RMS {:.3} mm; tilt {:.2}°, \
         saturation {saturation} s, clearance {:.1} mm, {iterations} iterations, {duration:.2} s",
        u_max * 1e3,
        u_rms * 1e3,
        c_max * 1e3,
        c_rms * 1e3,
        tilt.to_degrees(),
        clearance * 1e3
    );

    // Sensible: compensation helps by an order of magnitude, RMS below max, a moving mission tilts
    // (below its 25° limit), the robot keeps clear of the tube it enters, the iterations are bounded.
    assert!(0.0 < c_rms && c_rms < c_max && c_max < 2e-3, "{ee}");
    assert!(0.0 < u_rms && u_rms < u_max && u_max > 10.0 * c_max, "{ee}");
    assert!(tilt > 1f64.to_radians() && tilt < 25f64.to_radians(), "{tilt}");
    // The end-effector link (radius 1 cm) inside the 3.5 cm bore is at most 2.5 cm from its wall.
    assert!(clearance > 0.0 && clearance < 0.025, "{clearance}");
    assert!((0.0..=duration).contains(&saturation), "{saturation}");
    assert!((1..=4).contains(&iterations), "{iterations}");

    // And they are the figures of the trajectories, recomputed here from a library build of the same
    // mission (deterministic: the same inputs give the same artifacts).
    let built = peg_in_hole();
    let arm = built.lowered.mission.robot.arm.as_ref().expect("arm");
    let (planned, uncompensated, outcome) = artifacts(built);
    let plain = ee_errors(arm, planned, uncompensated, &uncompensated.arm_q);
    let flown = ee_errors(arm, planned, &outcome.executed, &outcome.executed.arm_q);
    let max = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 + 1e-9 * b.abs();
    assert!(close(u_max, max(&plain)) && close(u_rms, rms(&plain)), "{ee}");
    assert!(close(c_max, max(&flown)) && close(c_rms, rms(&flown)), "{ee}");
    let flown_tilt = outcome
        .executed
        .body_orientation
        .iter()
        .map(|q| (q * amc_runtime::base::math::Vec3::z()).z.acos())
        .fold(0.0, f64::max);
    assert!(close(tilt, flown_tilt), "{tilt} vs {flown_tilt}");
    assert_eq!(iterations as usize, outcome.iterations);
    assert_eq!(outcome.max_error_per_iteration.len(), outcome.iterations);
    assert!(close(saturation, outcome.executed.saturation_time));
}

/// A 5 m dash of the bare NEO (no arm, no obstacles) with the given horizontal acceleration limit.
fn dash_mission(acceleration: f64) -> String {
    format!(
        "use stdlib::asctec_neo
robot quad {{ uav: asctec_neo }}
world open {{ bounds: {{ min: [-1, -3, 0.3] m, max: [8, 3, 4] m }} }}
mission dash {{
  robot: quad
  world: open
  waypoints {{
    a: config {{ position: [0, 0, 1.5] m, yaw: 0 deg }}
    b: config {{ position: [5, 0, 1.5] m, yaw: 0 deg }}
  }}
  limits {{
    velocity: [4 m/s, 4 m/s, 1 m/s, 90 deg/s]
    acceleration: [{acceleration} m/s^2, {acceleration} m/s^2, 1 m/s^2, 90 deg/s^2]
    max_tilt: 40 deg
  }}
}}
"
    )
}

#[test]
fn a_hard_dash_reports_rotor_saturation_and_no_arm_figures() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mission = write(dir.path(), "dash.mission", &dash_mission(6.0));
    let bag = dir.path().join("dash.bag");
    let mut args = build_args(&mission, &bag);
    args.extend(["--report", "json"]);
    let (status, out, err) = amc(&args);
    assert_eq!(status, EXIT_OK, "{err}");
    let r: serde_json::Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"));
    // Without an arm there is nothing to compensate, without obstacles no clearance.
    assert!(r["ee_error_m"].is_null() && r["min_clearance_m"].is_null(), "{out}");
    assert_eq!(r["iterations"], 0);
    let saturation = r["saturation_s"].as_f64().expect("saturation");
    let tilt = r["max_tilt_rad"].as_f64().expect("tilt");
    // 6 m/s² needs atan(6/g) ≈ 31° of tilt and thrust for 1.17 g; the rotors top out while the
    // attitude loop turns the body at the acceleration switches.
    let built = build_checked(&check_file(&mission)).unwrap_or_else(|d| panic!("{d:?}"));
    let Some(amc_runtime::pipeline::Artifact::Executed(flown)) =
        built.artifact(&amc_runtime::pipeline::graph::StageKind::Simulate)
    else {
        panic!("no simulation")
    };
    let flagged = flown.saturated.iter().filter(|s| **s).count() as f64;
    let (h, period) = (1e-3, 1e-2);
    eprintln!(
        "dash at 6 m/s²: saturated {saturation:.3} s in {flagged} controller periods, max tilt {:.1}° (atan(a/g) = {:.1}°)",
        tilt.to_degrees(),
        (6.0f64 / 9.81).atan().to_degrees()
    );
    assert!(saturation > 0.0, "{out}");
    assert_eq!(saturation, flown.saturation_time);
    // Every flagged controller period holds between one dynamics step and the whole period of it.
    assert!(
        flagged * h - 1e-9 <= saturation && saturation <= flagged * period + 1e-9,
        "{saturation} vs {flagged}"
    );
    // At least the steady tilt; the commanded tilt is clamped at `max_tilt` (40°), which the attitude
    // loop (ζ ≈ 0.9) overshoots by well under 5 %.
    assert!(tilt > (6.0f64 / 9.81).atan() && tilt < 1.05 * 40f64.to_radians(), "{tilt}");
    // A gentle dash does not saturate.
    let gentle = write(dir.path(), "gentle.mission", &dash_mission(0.5));
    let mut args = build_args(&gentle, &bag);
    args.extend(["--report", "json"]);
    let (status, out, err) = amc(&args);
    assert_eq!(status, EXIT_OK, "{err}");
    let r: serde_json::Value = serde_json::from_str(&out).expect("json");
    assert_eq!(r["saturation_s"].as_f64(), Some(0.0), "{out}");
}

/// The aerial manipulator holding one configuration in a side wind for `hold`.
fn hover_mission(hold: &str) -> String {
    format!(
        "use stdlib::neo_arm3
world open {{ bounds: {{ min: [-2, -2, 0.3] m, max: [2, 2, 3] m }} }}
mission hover {{
  robot: neo_arm3
  world: open
  waypoints {{
    here:  config {{ position: [0, 0, 1.5] m, yaw: 0 deg, arm: [-90, -30, -60] deg }}
    still: config {{ position: [0, 0, 1.5] m, yaw: 0 deg, arm: [-90, -30, -60] deg }}
  }}
  trajectory {{ hold: {hold} }}
  simulate {{ disturbances {{ wind: [1, 0, 0] N }} }}
}}
"
    )
}

/// Waypoints that are all one configuration are a hover: the trajectory is the hold alone, flown and
/// compensated like any other (the wind pushes the body 25 mm off, the arm keeps the end effector
/// within a millimetre). Without a hold there is nothing to fly, and the error says so.
#[test]
fn waypoints_of_one_configuration_hover_for_the_hold() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mission = write(dir.path(), "hover.mission", &hover_mission("5 s"));
    let bag = dir.path().join("hover.bag");
    let mut args = build_args(&mission, &bag);
    args.extend(["--report", "json"]);
    let (status, out, err) = amc(&args);
    assert_eq!(status, EXIT_OK, "{err}");
    assert!(err.contains("AMC0411"), "the repeated waypoint is still pointed out: {err}");
    let r: serde_json::Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"));
    assert_eq!(r["duration_s"].as_f64(), Some(5.0), "{r}");
    assert_eq!(r["samples"].as_u64(), Some(501), "{r}");
    let (comp, uncomp) = (&r["ee_error_m"]["compensated_max"], &r["ee_error_m"]["uncompensated_max"]);
    let (comp, uncomp) = (comp.as_f64().expect("number"), uncomp.as_f64().expect("number"));
    assert!(uncomp > 0.01 && comp < 1e-3, "wind: uncompensated {uncomp} m, compensated {comp} m");
    assert!(bag.join("metadata.yaml").exists());

    let mission = write(dir.path(), "still.mission", &hover_mission("0 s"));
    let (status, _, err) = amc(&build_args(&mission, &dir.path().join("still.bag")));
    assert_eq!(status, EXIT_FAILURE, "{err}");
    assert!(err.contains("AMC0801") && err.contains("nothing to fly") && err.contains("hold:"), "{err}");
}

/// A prismatic joint's limit warnings are in metres per second (squared), not degrees.
#[test]
fn a_prismatic_joints_limit_warnings_are_in_metres() {
    let dir = tempfile::tempdir().expect("tempdir");
    let text = "use stdlib::asctec_neo
arm parm {
  mount: { position: [0.1, 0, 0.07] m, rpy: [0, 90, 0] deg }
  dh standard {
    | 0 | 0.1 m  | -pi/2 rad | 0 | revolute j1     |
    | 0 | 0.05 m | 0         | 0 | prismatic slide |
    | 0 | 0.2 m  | 0         | 0 | fixed           |
  }
  joint j1 { position: [-60, 60] deg, velocity: 200 deg/s, acceleration: 600 deg/s^2, torque: 4 N*m }
  joint slide { position: [0, 0.2] m, velocity: 0.3 m/s, acceleration: 1 m/s^2, torque: 20 N }
  link 1 { mass: 100 g, inertia: [1e-5, 1e-5, 1e-5] kg*m^2, radius: 1 cm }
  link 2 { mass: 100 g, inertia: [1e-5, 1e-5, 1e-5] kg*m^2, radius: 1 cm }
  link 3 { mass: 50 g, inertia: [1e-5, 1e-5, 1e-5] kg*m^2, radius: 1 cm }
}
robot pr { uav: asctec_neo, arm: parm }
world w { bounds: { min: [-3, -3, 0.3] m, max: [3, 3, 3] m } }
mission m {
  robot: pr
  world: w
  waypoints {
    a: config { position: [0, 0, 1] m, arm: [0 deg, 5 cm] }
    b: config { position: [1, 0.5, 1.2] m, yaw: 30 deg, arm: [20 deg, 15 cm] }
    c: end_effector { position: [1.8, 0.5, 1.2] m }
  }
  compensate { repair_iterations: 0 }
}
";
    let mission = write(dir.path(), "prism.mission", text);
    let bag = dir.path().join("prism.bag");
    let (status, _, err) = amc(&build_args(&mission, &bag));
    assert_eq!(status, EXIT_OK, "{err}");
    let flat = flatten(&err);
    let at =
        flat.find("the compensated joint `slide` needs").unwrap_or_else(|| panic!("no slide warning: {err}"));
    let warning = &flat[at..flat[at..].find("AMC").map_or(flat.len(), |e| at + e)];
    assert!(warning.contains(" m/s") && warning.contains("beyond its limit 1.000 m/s"), "{warning}");
    assert!(!warning.contains('°'), "{warning}");
}
