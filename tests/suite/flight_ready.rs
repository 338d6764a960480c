//! Issue 22's flight-readiness, judged from the bags alone: a bundled mission builds with no warning,
//! its flown end effector (`/amc/ee/compensated`: the simulated body with the simulated joints, servos
//! in the loop) stays within 2 mm of the plan (`/amc/ee/planned`) at every sample, and every joint of
//! the commanded arm (`/amc/arm/trajectory`) stays within its position, velocity and acceleration
//! limits (the robot's, from the checked mission). Also the stdlib arm's joint limits against the
//! Dynamixel XM430-W350R's data sheet, which the sweep's servo model is built on.

use std::collections::BTreeMap;
use std::fs;

use amc_runtime::output::emit::cdr;
use amc_runtime::output::emit::msgs::geometry_msgs::PoseStamped;
use amc_runtime::output::emit::msgs::trajectory_msgs::JointTrajectory;
use amc_runtime::sweep::spec::{XM430_NO_LOAD_SPEED, XM430_RESOLUTION};
use amc_tests::workspace_root;
use rayon::prelude::*;
use serde_json::Value;

use crate::cli::amc;
use crate::sim_missions::check_file;

/// Every message of the bag's one MCAP file, by topic (raw CDR, in log order).
fn messages(bag: &std::path::Path) -> BTreeMap<String, Vec<Vec<u8>>> {
    let file = fs::read_dir(bag)
        .expect("bag dir")
        .filter_map(Result::ok)
        .map(|e| e.path())
        .find(|p| p.extension().is_some_and(|x| x == "mcap"))
        .expect("an .mcap file");
    let bytes = fs::read(&file).expect("read mcap");
    let mut out: BTreeMap<String, Vec<Vec<u8>>> = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).expect("mcap") {
        let m = m.expect("message");
        out.entry(m.channel.topic.clone()).or_default().push(m.data.into_owned());
    }
    out
}

fn positions(messages: &[Vec<u8>]) -> Vec<[f64; 3]> {
    messages
        .iter()
        .map(|b| {
            let p = cdr::decode::<PoseStamped>(b).expect("PoseStamped").pose.position;
            [p.x, p.y, p.z]
        })
        .collect()
}

/// What the bag of the bundled mission `name` says: warnings, flown end-effector error max (m), and
/// each joint limit exceeded (a description), with the trajectory's duration (s).
struct Flight {
    warnings: u64,
    ee_max: f64,
    exceeded: Vec<String>,
    /// Per `end_effector` waypoint with a pointing: the angle (rad) between the flown and the planned
    /// end-effector orientation at the sample where the planned end effector is nearest the waypoint.
    pointing_off: Vec<(String, f64)>,
    report: Value,
}

/// `amc build FILE -o BAG --report json --no-cache --quiet`: its status, report and stderr.
fn build_report(file: &std::path::Path, bag: &std::path::Path) -> (u8, Value, String) {
    let (status, stdout, stderr) = amc(&[
        "build",
        file.to_str().expect("utf-8"),
        "-o",
        bag.to_str().expect("utf-8"),
        "--report",
        "json",
        "--no-cache",
        "--quiet",
    ]);
    let report =
        serde_json::from_str(&stdout).unwrap_or_else(|e| panic!("report json ({e}):\n{stdout}\n{stderr}"));
    (status, report, stderr)
}

fn fly(name: &str) -> Flight {
    let source = workspace_root().join(format!("missions/{name}.mission"));
    fly_text(name, &fs::read_to_string(&source).expect("read"))
}

/// Builds `text` (a mission beside the bundled ones, so `use stdlib` resolves) and reads its bag.
fn fly_text(name: &str, text: &str) -> Flight {
    let dir = tempfile::tempdir().expect("tempdir");
    let file = dir.path().join(format!("{name}.mission"));
    fs::write(&file, text).expect("write");
    let mission = check_file(&file).mission;
    let arm = mission.robot.arm.clone().expect("an arm");
    let prefix = mission.emit.topic_prefix.clone();
    let bag = dir.path().join("bag");
    let (status, report, stderr) = build_report(&file, &bag);
    assert_eq!(status, 0, "{name} does not build:\n{stderr}");
    let warnings = report["warnings"].as_u64().expect("warnings");
    let topics = messages(&bag);
    let topic = |name: &str| format!("{prefix}/{name}");
    let (planned, flown) =
        (positions(&topics[&topic("ee/planned")]), positions(&topics[&topic("ee/compensated")]));
    assert_eq!(planned.len(), flown.len());
    assert!(planned.len() > 100, "{name}: {} samples", planned.len());
    let ee_max = planned
        .iter()
        .zip(&flown)
        .map(|(a, b)| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt())
        .fold(0.0, f64::max);
    let trajectory: JointTrajectory =
        cdr::decode(&topics[&topic("arm/trajectory")][0]).expect("JointTrajectory");
    assert_eq!(trajectory.points.len(), planned.len());
    let mut exceeded = Vec::new();
    for p in &trajectory.points {
        let t = p.time_from_start.sec as f64 + 1e-9 * p.time_from_start.nanosec as f64;
        for (j, limits) in arm.joints.iter().enumerate() {
            let (q, qd, qdd) = (p.positions[j], p.velocities[j], p.accelerations[j]);
            let [lo, hi] = limits.position;
            if q < lo - 1e-9 || q > hi + 1e-9 {
                exceeded.push(format!("{}: position {q} at t = {t:.2} s", limits.name));
            }
            if qd.abs() > limits.velocity * (1.0 + 1e-9) {
                exceeded.push(format!("{}: velocity {qd} at t = {t:.2} s", limits.name));
            }
            if qdd.abs() > limits.acceleration * (1.0 + 1e-9) {
                exceeded.push(format!("{}: acceleration {qdd} at t = {t:.2} s", limits.name));
            }
        }
    }
    let orientation = |b: &Vec<u8>| {
        let q = cdr::decode::<PoseStamped>(b).expect("PoseStamped").pose.orientation;
        nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q.w, q.x, q.y, q.z))
    };
    let mut pointing_off = Vec::new();
    for w in &mission.waypoints {
        let Some(target) = w.ee_target.as_ref().filter(|t| t.pointing.is_some()) else { continue };
        let position = target.position;
        let distance = |p: &[f64; 3]| (0..3).map(|i| (p[i] - position[i]).powi(2)).sum::<f64>();
        let k = (0..planned.len())
            .min_by(|&a, &b| distance(&planned[a]).total_cmp(&distance(&planned[b])))
            .unwrap();
        let (p, f) = (
            orientation(&topics[&topic("ee/planned")][k]),
            orientation(&topics[&topic("ee/compensated")][k]),
        );
        pointing_off.push((w.name.clone(), p.angle_to(&f)));
    }
    Flight { warnings, ee_max, exceeded, pointing_off, report }
}

/// Every bundled mission is flight-ready: no warning, the flown end effector within 2 mm of the plan,
/// every commanded joint within its limits, and every pointing asked for at a waypoint held within 2°
/// after compensation. peg_in_hole and labyrinth by their smoothing (time-optimal the labyrinth had
/// 3 × AMC0806, up to 5529°/s², and its flown end effector 2.80 mm off); the greenhouse by the repair
/// loop (without it 3 × AMC0806, up to 5346°/s², 4.27 mm).
#[test]
fn the_bundled_missions_are_flight_ready_by_their_bags() {
    let flights: Vec<(&str, Flight)> =
        ["peg_in_hole", "labyrinth", "greenhouse"].par_iter().map(|name| (*name, fly(name))).collect();
    for (name, f) in &flights {
        assert_eq!(f.warnings, 0, "{name} builds with warnings");
        assert!(f.ee_max < 2e-3, "{name}: the flown end effector is {} mm off the plan", 1e3 * f.ee_max);
        assert!(f.exceeded.is_empty(), "{name}: {:#?}", f.exceeded);
        assert!(!f.pointing_off.is_empty(), "{name} points its end effector at some waypoint");
        for (waypoint, off) in &f.pointing_off {
            assert!(off.to_degrees() < 2.0, "{name}: `{waypoint}` {}° off its pointing", off.to_degrees());
            // The build reports about the same: against the target's pointing, at the sample nearest
            // the waypoint's path parameter (the bag's figure is against the planned orientation at the
            // sample nearest the target's position), within 1° of it.
            let reported = f.report["waypoints"]
                .as_array()
                .and_then(|w| w.iter().find(|w| w["name"] == waypoint.as_str()))
                .and_then(|w| w["pointing_error_rad"].as_f64())
                .unwrap_or_else(|| panic!("{name}: no `{waypoint}` in {:#}", f.report["waypoints"]));
            assert!(reported.to_degrees() < 2.0, "{name}: `{waypoint}` reported {}°", reported.to_degrees());
            assert!((reported - off).abs().to_degrees() < 1.0, "{name}: `{waypoint}` {reported} vs {off}");
        }
    }
    // Only the greenhouse needs the loop; its iterations converge.
    let loops =
        |name: &str| flights.iter().find(|(n, _)| *n == name).map(|(_, f)| f.report["repair"].clone());
    assert_eq!(loops("peg_in_hole"), Some(serde_json::json!([])));
    assert_eq!(loops("labyrinth"), Some(serde_json::json!([])));
    let greenhouse = loops("greenhouse").and_then(|r| r.as_array().cloned()).unwrap_or_default();
    assert!(!greenhouse.is_empty(), "the greenhouse is repaired");
    assert_eq!(greenhouse.last().map(|i| i["violations_after"].clone()), Some(serde_json::json!(0)));
}

/// A mission made to need repair: the labyrinth with its corners kept sharp (`corner_blend: 0`), so the
/// body stops and turns at speed at each; its 500 ms smoothing is not enough there (86 excesses, up to
/// 2.31 × a joint's limit). The report shows the loop converging: each iteration leaves fewer excesses
/// than it started from (the worst ratio need not fall every time: slowing one stretch moves TOPP-RA's
/// switches; measured 86 → 82 → 0, worst 2.31 → 2.97 → 0), slows stretches by factors in (0, 1),
/// costs flight time, and the last leaves none; each is a stage (`repair 1`, …); the bag is
/// flight-ready. And a mission timed time-optimally (peg_in_hole with `smoothing: 0 s`) is repaired in
/// one iteration that only raises the smoothing to 300 ms: the bundled peg_in_hole's flight.
#[test]
fn a_mission_with_sharp_corners_is_repaired_and_the_report_shows_the_loop_converging() {
    let bundled = fs::read_to_string(workspace_root().join("missions/labyrinth.mission")).expect("read");
    let text = bundled.replace("goal_bias: 5 %, seed: 1 }", "goal_bias: 5 %, seed: 1, corner_blend: 0 }");
    assert_ne!(text, bundled);
    let f = fly_text("sharp", &text);
    let iterations = f.report["repair"].as_array().cloned().unwrap_or_default();
    assert!(!iterations.is_empty(), "{:#}", f.report);
    let number = |v: &Value, k: &str| v[k].as_f64().unwrap_or(f64::NAN);
    assert!(number(&iterations[0], "violations_before") > 0.0);
    assert!(number(&iterations[0], "worst_ratio_before") > 1.0);
    for (i, it) in iterations.iter().enumerate() {
        assert_eq!(it["iteration"].as_u64(), Some(i as u64 + 1));
        assert!(number(it, "duration_after_s") > number(it, "duration_before_s"), "{it:#}");
        assert!(number(it, "violations_after") < number(it, "violations_before"), "{it:#}");
        let stretches = it["stretches"].as_array().cloned().unwrap_or_default();
        assert!(!stretches.is_empty());
        for st in &stretches {
            let factor = number(st, "factor");
            assert!(factor > 0.0 && factor < 1.0, "{st:#}");
            assert!(st["worst"]["name"].as_str().is_some_and(|n| n.starts_with('q')), "{st:#}");
        }
    }
    let last = iterations.last().expect("an iteration");
    assert_eq!(number(last, "violations_after"), 0.0);
    let stages: Vec<&str> =
        f.report["stages"].as_array().unwrap().iter().filter_map(|s| s["name"].as_str()).collect();
    for i in 1..=iterations.len() {
        assert!(stages.contains(&format!("repair {i}").as_str()), "{stages:?}");
    }
    assert!((number(&f.report, "duration_s") - number(last, "duration_after_s")).abs() < 1e-9);
    assert_eq!(f.warnings, 0);
    assert!(f.ee_max < 2e-3, "{} mm", 1e3 * f.ee_max);
    assert!(f.exceeded.is_empty(), "{:#?}", f.exceeded);

    let peg = fs::read_to_string(workspace_root().join("missions/peg_in_hole.mission")).expect("read");
    let time_optimal = fly_text("bang_bang", &peg.replace("smoothing: 300 ms", "smoothing: 0 s"));
    let repaired = time_optimal.report["repair"].as_array().cloned().unwrap_or_default();
    assert_eq!(repaired.len(), 1, "{repaired:#?}");
    assert_eq!(repaired[0]["smoothing_s"].as_f64(), Some(0.3));
    assert_eq!(repaired[0]["stretches"], serde_json::json!([]));
    assert_eq!(number(&repaired[0], "violations_after"), 0.0);
    let smoothed = fly("peg_in_hole");
    assert_eq!(time_optimal.report["duration_s"], smoothed.report["duration_s"]);
    assert!(time_optimal.ee_max < 2e-3 && time_optimal.exceeded.is_empty() && time_optimal.warnings == 0);
}

/// Unreachable compensation, repaired: the stdlib arm probing a rock straight below it with the probe
/// placed as close to the previous waypoint as possible (`singularity_margin: 0 %`), so the elbow opens
/// nearly straight and, while the body tilts after the probe, the target leaves the arm's reach (with
/// the loop off: AMC0807, 393 samples up to 3.3 mm off, and the stretched arm's joints up to
/// 43452°/s², AMC0806). The loop counts those samples as excesses too (beyond 1 mm), slows the flight
/// there, and the build ends with the end effector on the plan and no warning.
#[test]
fn a_target_the_tilted_body_takes_out_of_reach_is_repaired_by_slowing_there() {
    let text = "use stdlib::neo_arm3
world forest {
  bounds: { min: [-1, -3, 0.5] m, max: [9, 3, 2.5] m }
  obstacle t1: cylinder { center: [1.5, 0.3, 1.5] m, radius: 20 cm, length: 3 m }
  obstacle t2: cylinder { center: [3.0, -0.8, 1.5] m, radius: 25 cm, length: 3 m }
  obstacle t4: cylinder { center: [5.5, -0.2, 1.5] m, radius: 30 cm, length: 3 m }
  obstacle rock: sphere { center: [7.5, -1.0, 0.6] m, radius: 40 cm }
}
mission sample {
  robot: neo_arm3
  world: forest
  waypoints {
    start: config { position: [0, 0, 1.2] m, arm: [-90, -30, -60] deg }
    probe: end_effector { position: [7.5, -1.0, 1.1] m, pointing: -z }
    home:  config { position: [0, 0, 1.2] m, arm: [-90, -30, -60] deg }
  }
  plan { singularity_margin: 0 % }
}
";
    let unrepaired = fly_text(
        "unrepaired",
        &text.replace(
            "  plan { singularity_margin: 0 % }",
            "  plan { singularity_margin: 0 % }\n  compensate { repair_iterations: 0 }",
        ),
    );
    let codes: Vec<&str> = unrepaired.report["diagnostics"]
        .as_array()
        .map(|d| d.iter().filter_map(|d| d["code"].as_str()).collect())
        .unwrap_or_default();
    assert!(codes.contains(&"AMC0807") && codes.contains(&"AMC0806"), "{codes:?}");
    let f = fly_text("probe", text);
    assert_eq!(f.warnings, 0, "{:#}", f.report["diagnostics"]);
    assert!(f.ee_max < 2e-3, "{} mm", 1e3 * f.ee_max);
    assert!(f.exceeded.is_empty(), "{:#?}", f.exceeded);
    let iterations = f.report["repair"].as_array().cloned().unwrap_or_default();
    assert!(!iterations.is_empty());
    assert_eq!(iterations.last().map(|i| i["violations_after"].clone()), Some(serde_json::json!(0)));
}

/// A flight the loop cannot repair fails the build (exit 1, AMC0812), at the joint's limit, naming the
/// waypoint pair and the time of the worst excess left, and writes no bag: two waypoints that bend the
/// elbow to opposite sides, so the plan passes the stretched pose, where the compensation has no
/// solution nearby and swings the arm (12743°/s² where the servos give 600°/s², however slowly the
/// body flies). With the loop off the same mission builds with AMC0806 warnings.
#[test]
fn a_flight_the_loop_cannot_repair_fails_naming_the_span_and_the_joint() {
    let flip = crate::build::ELBOW_FLIP;
    let dir = tempfile::tempdir().expect("tempdir");
    let build = |name: &str, compensate: &str| {
        let file = dir.path().join(format!("{name}.mission"));
        fs::write(&file, flip.replace("COMPENSATE", compensate)).expect("write");
        let bag = dir.path().join(format!("{name}_bag"));
        let (status, report, stderr) = build_report(&file, &bag);
        (status, report, stderr, bag)
    };
    let (status, report, stderr, bag) = build("on", "");
    assert_eq!(status, 1, "{stderr}");
    assert!(!bag.exists(), "no bag from a failed build");
    let flat = stderr.split_whitespace().collect::<Vec<_>>().join(" ");
    let diagnostics = report["diagnostics"].as_array().cloned().unwrap_or_default();
    let d = diagnostics.iter().find(|d| d["code"] == "AMC0812").unwrap_or_else(|| panic!("{report:#}"));
    assert_eq!(d["severity"], "error");
    let message = d["message"].as_str().unwrap_or_default();
    assert!(message.starts_with("after 6 repair iterations the compensated joint `q"), "{message}");
    assert!(message.contains("between `down` and `up`") && message.contains("excesses left"), "{message}");
    // The primary label is the joint's limit in the arm's definition (the stdlib's here).
    assert!(d["file"].as_str().is_some_and(|f| f.ends_with("paper_arm_3dof.mission")), "{d:#}");
    assert!(flat.contains("this joint's limit"), "{flat}");
    // Without `--report json` the build's last lines say what the loop did.
    let file = dir.path().join("greenhouse.mission");
    fs::copy(workspace_root().join("missions/greenhouse.mission"), &file).expect("copy");
    let out = dir.path().join("greenhouse_bag");
    let (status, _, stderr) =
        amc(&["build", file.to_str().unwrap(), "-o", out.to_str().unwrap(), "--no-cache"]);
    assert_eq!(status, 0, "{stderr}");
    let line = stderr.lines().find(|l| l.starts_with("repaired in ")).unwrap_or_else(|| panic!("{stderr}"));
    assert!(line.contains(" iterations: ") && line.contains(" → 0 joint-limit excesses, "), "{line}");
    let (status, report, stderr, bag) = build("off", "compensate { repair_iterations: 0 }");
    assert_eq!(status, 0, "{stderr}");
    assert!(bag.join("metadata.yaml").is_file());
    assert!(stderr.contains("AMC0806"), "{stderr}");
    assert_eq!(report["repair"], serde_json::json!([]));
    let stages = report["stages"].as_array().cloned().unwrap_or_default();
    assert!(stages.iter().all(|s| !s["name"].as_str().unwrap_or("").starts_with("repair")), "{stages:?}");
}

/// The stdlib arm's joints are the paper's XM430-W350R (ROBOTIS e-manual, XM430-W350 specifications:
/// no-load speed 46 rev/min and stall torque 4.1 N·m at 12 V), and the servo model's deadband its
/// resolution, 4096 pulses per revolution.
#[test]
fn the_stdlib_arm_has_the_xm430_data_sheet_limits() {
    let checked = check_file(&workspace_root().join("missions/peg_in_hole.mission"));
    let arm = checked.mission.robot.arm.as_ref().expect("an arm");
    for j in &arm.joints {
        assert!((j.velocity - XM430_NO_LOAD_SPEED).abs() < 1e-12, "{}: {}", j.name, j.velocity);
        assert!((j.velocity - 4.817).abs() < 1e-3);
        assert!((j.torque - 4.1).abs() < 1e-12, "{}: {}", j.name, j.torque);
    }
    assert!((XM430_RESOLUTION.to_degrees() - 360.0 / 4096.0).abs() < 1e-12);
}

/// AMC0807 says when the arm has too few joints for the task: the greenhouse asking its 3-joint arm for
/// a full pose (6 coordinates), so every sample is a compromise and no timing or waypoint change would
/// make it exact; the warning names the joints, the task and both residuals, and the help the way out.
#[test]
fn approximate_compensation_says_when_the_arm_has_too_few_joints_for_the_task() {
    let source = fs::read_to_string(workspace_root().join("missions/greenhouse.mission")).expect("read");
    let pose = source.replace(
        "compensate { task: position }",
        "compensate { task: pose { position_weight: 1 1/m, orientation_weight: 0.2 1/rad } }",
    );
    assert_ne!(source, pose);
    let dir = tempfile::tempdir().expect("tempdir");
    let file = dir.path().join("greenhouse.mission");
    fs::write(&file, pose).expect("write");
    let bag = dir.path().join("bag");
    let (status, _, stderr) =
        amc(&["build", file.to_str().unwrap(), "-o", bag.to_str().unwrap(), "--no-cache", "--quiet"]);
    assert_eq!(status, 0, "{stderr}");
    let flat = stderr.split_whitespace().collect::<Vec<_>>().join(" ");
    assert!(flat.contains("AMC0807"), "{flat}");
    assert!(flat.contains("the arm has 3 joints, too few for a full pose (6 coordinates)"), "{flat}");
    assert!(flat.contains("cannot be compensated exactly") && flat.contains("°"), "{flat}");
    assert!(flat.contains("ask for `task: position`"), "{flat}");
}

/// A 4-joint arm (the paper's with a second elbow), redundant for `task: position`, flown from one arm
/// configuration to another: the compensation follows the plan in the null space (a secondary
/// objective towards the planned joints) instead of drifting from the previous sample's solution. At
/// the end the commanded joints were [-90, -14.5, 28, -62.9]° where the plan has [-90, 10, -20, -40]°
/// (49.9° apart at most over the flight); now they end on the plan and stay within 10° of it (the
/// tilt's compensation), with the end effector as close as before.
#[test]
fn a_redundant_arm_keeps_the_plans_null_space_motion() {
    let dir = tempfile::tempdir().expect("tempdir");
    let file = dir.path().join("redundant.mission");
    fs::write(&file, REDUNDANT).expect("write");
    let bag = dir.path().join("bag");
    let (status, report, stderr) = build_report(&file, &bag);
    assert_eq!(status, 0, "{stderr}");
    assert_eq!(report["warnings"].as_u64(), Some(0), "{stderr}");
    assert!(report["ee_error_m"]["compensated_max"].as_f64().unwrap() < 2e-3);
    let topics = messages(&bag);
    let joints = |topic: &str| -> Vec<Vec<f64>> {
        let t: JointTrajectory = cdr::decode(&topics[topic][0]).expect("JointTrajectory");
        t.points.into_iter().map(|p| p.positions).collect()
    };
    let (commanded, planned) = (joints("/amc/arm/trajectory"), joints("/amc/arm/trajectory_uncompensated"));
    let apart = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    let at_end = apart(commanded.last().unwrap(), planned.last().unwrap()).to_degrees();
    let most = commanded.iter().zip(&planned).map(|(a, b)| apart(a, b)).fold(0.0, f64::max).to_degrees();
    assert!(at_end < 1.0, "the arm ends {at_end}° off the plan: {:?}", commanded.last());
    assert!(most < 15.0, "the arm strays {most}° from the plan");
}

const REDUNDANT: &str = r#"use stdlib::asctec_neo

arm arm4 {
  mount: { position: [0.1, 0, 0.07] m, rpy: [0, 90, 0] deg }

  dh standard {
    //  theta        d       alpha        a          joint
    | pi/2 rad   | 0     | 3*pi/2 rad | 0.1365 m | revolute q1 |
    | 0          | 0     | 0          | 0.0725 m | revolute q2 |
    | 0          | 0     | 0          | 0.07 m   | revolute q3 |
    | 3*pi/2 rad | 0     | 3*pi/2 rad | 0        | revolute q4 |
    | 0          | 0.3 m | 0          | 0        | fixed       |
  }

  joint q1 { position: [-150, -30] deg, velocity: 46 * 360 deg/min, acceleration: 600 deg/s^2, torque: 4.1 N*m }
  joint q2 { position: [-120, 120] deg, velocity: 46 * 360 deg/min, acceleration: 600 deg/s^2, torque: 4.1 N*m }
  joint q3 { position: [-120, 120] deg, velocity: 46 * 360 deg/min, acceleration: 600 deg/s^2, torque: 4.1 N*m }
  joint q4 { position: [-120, 120] deg, velocity: 46 * 360 deg/min, acceleration: 600 deg/s^2, torque: 4.1 N*m }

  link 1 { mass: 140 g, com: [-6.82, 0, 0] cm, inertia: [2e-5, 2.4e-4, 2.4e-4] kg*m^2, radius: 1.5 cm }
  link 2 { mass: 110 g, com: [-3.62, 0, 0] cm, inertia: [1.5e-5, 7e-5, 7e-5] kg*m^2, radius: 1 cm }
  link 3 { mass: 100 g, com: [-3.5, 0, 0] cm, inertia: [1.5e-5, 7e-5, 7e-5] kg*m^2, radius: 1 cm }
  link 4 { mass: 82 g, com: [0, 0, 0] cm, inertia: [2e-5, 2e-5, 2e-5] kg*m^2, radius: 2 cm }
  link 5 { mass: 90 g, com: [0, 0, -15] cm, inertia: [1.3e-3, 1.3e-3, 1e-5] kg*m^2, radius: 1 cm }
}

robot neo_arm4 {
  uav: asctec_neo
  arm: arm4
}

world open {
  bounds: { min: [-1, -2, 0.3] m, max: [4, 2, 2.5] m }
}

mission redundant {
  robot: neo_arm4
  world: open

  waypoints {
    start: config { position: [0, 0, 1.2] m, yaw: 0 deg, arm: [-90, -30, 20, -60] deg }
    goal:  config { position: [2, 0, 1.2] m, yaw: 0 deg, arm: [-90, 10, -20, -40] deg }
  }

  limits {
    velocity:     [0.6 m/s, 0.6 m/s, 0.3 m/s, 30 deg/s]
    acceleration: [0.8 m/s^2, 0.8 m/s^2, 0.3 m/s^2, 45 deg/s^2]
  }

  trajectory { smoothing: 300 ms }
  compensate { task: position }
  emit       { bag: "red_bag" }
}
"#;

/// Missions written as a user writes them (`tests/user_missions/`: default settings, brisk limits, a
/// 90° yaw, a wall inspection, a pipe touched from above, a zigzag, a window, a reach under a shelf),
/// none tuned for flight-readiness: every one builds flight-ready by its bag, through the repair loop
/// where the timing asks the arm for more than its servos give (measured: all eight, 2 to 4 iterations,
/// the flown end effector within 0.46 to 1.08 mm).
#[test]
fn missions_written_as_a_user_writes_them_are_flight_ready_by_their_bags() {
    let dir = workspace_root().join("tests/user_missions");
    let mut files: Vec<_> = fs::read_dir(&dir)
        .expect("tests/user_missions")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "mission"))
        .collect();
    files.sort();
    assert!(files.len() >= 8, "{files:?}");
    let flights: Vec<(String, Flight)> = files
        .par_iter()
        .map(|path| {
            let name = path.file_stem().and_then(|s| s.to_str()).expect("name").to_string();
            let flight = fly_text(&name, &fs::read_to_string(path).expect("read"));
            (name, flight)
        })
        .collect();
    for (name, f) in &flights {
        let iterations = f.report["repair"].as_array().cloned().unwrap_or_default();
        eprintln!(
            "{name}: {} repair iterations, flown end effector {:.2} mm",
            iterations.len(),
            1e3 * f.ee_max
        );
        assert_eq!(f.warnings, 0, "{name} builds with warnings: {:#}", f.report["diagnostics"]);
        assert!(f.ee_max < 2e-3, "{name}: the flown end effector is {} mm off the plan", 1e3 * f.ee_max);
        assert!(f.exceeded.is_empty(), "{name}: {:#?}", f.exceeded);
        for (waypoint, off) in &f.pointing_off {
            assert!(off.to_degrees() < 2.0, "{name}: `{waypoint}` {}° off its pointing", off.to_degrees());
        }
        if let Some(last) = iterations.last() {
            assert_eq!(last["violations_after"], 0, "{name}: {:#}", f.report["repair"]);
        }
    }
    assert!(
        flights.iter().any(|(_, f)| f.report["repair"].as_array().is_some_and(|r| !r.is_empty())),
        "some of them need the loop"
    );
}
