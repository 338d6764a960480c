//! rosbag2/MCAP bags read back by two independent readers: the Python packages `mcap` +
//! `mcap-ros2-support` (decoding with the schemas stored in the bag) and `rosbags` (deserialising with its
//! own ROS 2 Jazzy definitions).
//!
//! The readers run from a Python virtual environment: `$AMC_PYTHON` when set (scripts/test creates
//! `tests/.venv` with `tests/python/requirements.txt` before entering the network namespace and sets it),
//! else `tests/.venv/bin/python`, which the test creates itself when missing outside CI (that needs
//! PyPI). In CI (`$CI` set) missing readers fail the test; they never skip it.
//! The same environment holds MuJoCo, the URDF consumer of `tests/suite/urdf.rs`.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Mutex;

use amc_runtime::base::math::{
    Iso3, Point3, Translation3, UnitQuat, Vec3, body_pose_level, pose_from_position_rpy,
};
use amc_runtime::base::model::{Arm, Obstacle, Region, Shape};
use amc_runtime::body::kinematics;
use amc_runtime::output::emit::content::DEFAULT_EPOCH_NS;
use amc_runtime::output::emit::msgs::visualization_msgs::Marker;
use amc_runtime::output::emit::{
    ArmDescription, ArmSample, BagContent, BagOptions, BagSample, ConstraintRegion, EmitError, JointSample,
    RegionRole, Rosbag2, UavReference, build_bag,
};
use amc_tests::{KINEMATICS_FIXTURE, load_fixture, ros2_msgs_dir, workspace_root};
use serde_json::Value;

const GRAVITY: f64 = 9.81;

/// The paper's arm (DH table of the kinematics fixture), mounted 5 cm below the body origin.
pub fn paper_arm() -> Arm {
    let mut arm = crate::kinematics::fixture_arm(&load_fixture(KINEMATICS_FIXTURE));
    arm.mount = Iso3::from_parts(Translation3::new(0.05, 0.0, -0.05), UnitQuat::identity());
    arm
}

/// Quintic rest-to-rest blend s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ and its first two derivatives in τ.
fn quintic(tau: f64) -> (f64, f64, f64) {
    let t = tau.clamp(0.0, 1.0);
    (
        10.0 * t.powi(3) - 15.0 * t.powi(4) + 6.0 * t.powi(5),
        30.0 * t.powi(2) - 60.0 * t.powi(3) + 30.0 * t.powi(4),
        60.0 * t - 180.0 * t.powi(2) + 120.0 * t.powi(3),
    )
}

/// A realistic bag content: the UAV flies rest to rest from (0, 0, 1) to (2, 1, 1.5) turning by 0.5 rad
/// in `duration` s sampled at `rate` Hz; the simulated body tilts with the acceleration (small-angle
/// flatness: pitch = aₓ/g, roll = −a_y/g, both in the yaw frame); the arm moves its joints by a quintic;
/// "compensation" tilts the joints against the body tilt. The end-effector poses come from the
/// kinematics, as the pipeline computes them.
pub fn synthetic_content(duration: f64, rate: f64) -> BagContent {
    let arm = paper_arm();
    let (start, goal) = (Vec3::new(0.0, 0.0, 1.0), Vec3::new(2.0, 1.0, 1.5));
    let (yaw0, yaw1) = (0.0, 0.5);
    let q_start = [0.1, 0.4, -0.3];
    let q_goal = [0.5, 0.9, -0.6];
    let n = (duration * rate).round() as usize;
    let samples = (0..=n)
        .map(|k| {
            let t = k as f64 / rate;
            let (s, ds, dds) = quintic(t / duration);
            let (ds, dds) = (ds / duration, dds / (duration * duration));
            let position = start + (goal - start) * s;
            let velocity = (goal - start) * ds;
            let acceleration = (goal - start) * dds;
            let yaw = yaw0 + (yaw1 - yaw0) * s;
            let reference = UavReference {
                position,
                yaw,
                velocity,
                yaw_rate: (yaw1 - yaw0) * ds,
                acceleration,
                yaw_acceleration: (yaw1 - yaw0) * dds,
            };
            let (c, sn) = (yaw.cos(), yaw.sin());
            let a_forward = c * acceleration.x + sn * acceleration.y;
            let a_left = -sn * acceleration.x + c * acceleration.y;
            let (pitch, roll) = ((a_forward / GRAVITY).atan(), (-a_left / GRAVITY).atan());
            // The simulated body lags the reference by a few millimetres.
            let body_simulated = pose_from_position_rpy(position - velocity * 0.004, roll, pitch, yaw);
            let joints = |offset: f64| JointSample {
                positions: (0..3).map(|j| q_start[j] + (q_goal[j] - q_start[j]) * s + offset).collect(),
                velocities: (0..3).map(|j| (q_goal[j] - q_start[j]) * ds).collect(),
                accelerations: (0..3).map(|j| (q_goal[j] - q_start[j]) * dds).collect(),
            };
            let uncompensated = joints(0.0);
            let compensated = joints(-pitch);
            let body_planned = body_pose_level(position.x, position.y, position.z, yaw);
            let ee = |body: &Iso3, q: &[f64]| kinematics::ee_in_world(body, &arm, q).unwrap();
            BagSample {
                t,
                uav_reference: reference,
                body_simulated,
                arm: Some(ArmSample {
                    ee_planned: ee(&body_planned, &uncompensated.positions),
                    ee_compensated: ee(&body_simulated, &compensated.positions),
                    ee_uncompensated: ee(&body_simulated, &uncompensated.positions),
                    link_frames_in_arm_base: kinematics::link_frames_in_l0(&arm, &compensated.positions)
                        .unwrap(),
                    compensated,
                    uncompensated,
                }),
            }
        })
        .collect();
    let tube = Obstacle {
        name: "tube".into(),
        pose: pose_from_position_rpy(Vec3::new(2.4, 1.0, 1.45), 0.0, std::f64::consts::FRAC_PI_2, 0.0),
        shape: Shape::Tube { inner_radius: 0.035, outer_radius: 0.04, half_height: 0.15 },
    };
    let obstacles = vec![
        Obstacle {
            name: "wall".into(),
            pose: Iso3::translation(1.0, -0.6, 1.0),
            shape: Shape::Box { half_extents: Vec3::new(1.0, 0.05, 1.0) },
        },
        Obstacle {
            name: "ball".into(),
            pose: Iso3::translation(0.8, 0.9, 2.2),
            shape: Shape::Sphere { radius: 0.2 },
        },
        Obstacle {
            name: "stand".into(),
            pose: Iso3::translation(2.4, 1.0, 0.65),
            shape: Shape::Cylinder { radius: 0.03, half_height: 0.65 },
        },
        tube.clone(),
        Obstacle {
            name: "ramp".into(),
            pose: Iso3::translation(-0.5, 0.5, 0.0),
            shape: Shape::Mesh {
                vertices: vec![
                    Point3::new(0.0, 0.0, 0.0),
                    Point3::new(0.4, 0.0, 0.0),
                    Point3::new(0.4, 0.4, 0.2),
                    Point3::new(0.0, 0.4, 0.2),
                ],
                triangles: vec![[0, 1, 2], [0, 2, 3]],
            },
        },
    ];
    let constraint_regions = vec![
        ConstraintRegion {
            constraint: "insert_in_bore".into(),
            role: RegionRole::KeepInside,
            region: Region {
                name: "tube.bore".into(),
                pose: tube.pose,
                shape: Shape::Cylinder { radius: 0.035, half_height: 0.15 },
            },
        },
        ConstraintRegion {
            constraint: "avoid_ball".into(),
            role: RegionRole::KeepOutside,
            region: Region {
                name: "ball_zone".into(),
                pose: Iso3::translation(0.8, 0.9, 2.2),
                shape: Shape::Sphere { radius: 0.4 },
            },
        },
    ];
    BagContent {
        robot_description:
            "<?xml version=\"1.0\"?>\n<robot name=\"synthetic\"><link name=\"base_link\"/></robot>\n".into(),
        arm: Some(ArmDescription {
            joint_names: arm.joints.iter().map(|j| j.name.clone()).collect(),
            mount: arm.mount,
            link_count: arm.rows.len(),
            static_frames: amc_runtime::body::urdf::arm_static_frames(&arm)
                .into_iter()
                .map(|f| (f.parent, f.child, f.t_parent_child))
                .collect(),
        }),
        samples,
        uav_path: vec![
            body_pose_level(0.0, 0.0, 1.0, 0.0),
            body_pose_level(1.1, 0.4, 1.3, 0.25),
            body_pose_level(2.0, 1.0, 1.5, 0.5),
        ],
        obstacles,
        constraint_regions,
    }
}

/// Writes `bag` under `dir` as a rosbag2 directory and returns its path.
pub fn write_bag(dir: &Path, bag: &Rosbag2) -> PathBuf {
    let bag_dir = dir.join(&bag.directory_name);
    std::fs::create_dir_all(&bag_dir).unwrap();
    for (name, bytes) in bag.files() {
        std::fs::write(bag_dir.join(name), bytes).unwrap();
    }
    bag_dir
}

static VENV_LOCK: Mutex<()> = Mutex::new(());

fn readers_importable(python: &Path) -> bool {
    Command::new(python)
        .args(["-c", "import mcap, mcap_ros2.decoder, rosbags.rosbag2, mujoco, cyclonedds, pytest_lsp"])
        .status()
        .is_ok_and(|s| s.success())
}

/// The Python interpreter with the readers installed (see the module documentation).
pub fn python() -> PathBuf {
    if let Some(python) = std::env::var_os("AMC_PYTHON") {
        let python = PathBuf::from(python);
        assert!(
            readers_importable(&python),
            "AMC_PYTHON={} cannot import mcap, mcap_ros2, rosbags, mujoco and cyclonedds; install tests/python/requirements.txt",
            python.display()
        );
        return python;
    }
    let _guard = VENV_LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let venv = workspace_root().join("tests/.venv");
    let python = venv.join("bin/python");
    if readers_importable(&python) {
        return python;
    }
    assert!(
        std::env::var_os("CI").is_none(),
        "the bag readers are not installed ({} cannot import them) and CI must not install them here: \
         scripts/test provisions tests/.venv before the tests run",
        python.display()
    );
    // Build the venv beside its final place and move it in, so a concurrent test process never sees
    // a half-installed one.
    let staging = workspace_root().join(format!("tests/.venv-staging-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&staging);
    let run = |cmd: &mut Command| {
        let status = cmd.status().unwrap_or_else(|e| panic!("cannot run {cmd:?}: {e}"));
        assert!(
            status.success(),
            "{cmd:?} failed ({status}); run scripts/test, which provisions tests/.venv"
        );
    };
    run(Command::new("python3").args(["-m", "venv"]).arg(&staging));
    run(Command::new(staging.join("bin/pip"))
        .args(["install", "--quiet", "-r"])
        .arg(workspace_root().join("tests/python/requirements.txt")));
    if std::fs::rename(&staging, &venv).is_err() {
        // Another process won the race (or an old broken venv is in the way).
        if !readers_importable(&python) {
            let _ = std::fs::remove_dir_all(&venv);
            std::fs::rename(&staging, &venv).unwrap();
        } else {
            let _ = std::fs::remove_dir_all(&staging);
        }
    }
    // The venv's scripts hold absolute paths; the interpreter symlink does not depend on the move.
    assert!(readers_importable(&python), "the new venv at {} cannot import the readers", venv.display());
    python
}

/// Runs `tests/python/SCRIPT BAG_DIR` and parses its JSON output.
pub fn run_reader(script: &str, bag_dir: &Path) -> Value {
    let output = Command::new(python())
        .arg(workspace_root().join("tests/python").join(script))
        .arg(bag_dir)
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{script} failed on {}:\n{}",
        bag_dir.display(),
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_slice(&output.stdout).unwrap()
}

fn ns_of(t: f64) -> u64 {
    DEFAULT_EPOCH_NS + (t * 1e9).round() as u64
}

pub(crate) fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// The expected message count of every topic for `content`.
fn expected_counts(content: &BagContent) -> Vec<(&'static str, &'static str, usize)> {
    let n = content.samples.len();
    vec![
        ("/robot_description", "std_msgs/msg/String", 1),
        ("/tf_static", "tf2_msgs/msg/TFMessage", 1),
        ("/amc/obstacles", "visualization_msgs/msg/MarkerArray", 1),
        ("/amc/constraints", "visualization_msgs/msg/MarkerArray", 1),
        ("/amc/path", "nav_msgs/msg/Path", 1),
        ("/amc/uav/trajectory", "trajectory_msgs/msg/MultiDOFJointTrajectory", 1),
        ("/amc/arm/trajectory", "trajectory_msgs/msg/JointTrajectory", 1),
        ("/amc/arm/trajectory_uncompensated", "trajectory_msgs/msg/JointTrajectory", 1),
        ("/amc/ee/path_planned", "nav_msgs/msg/Path", 1),
        ("/amc/ee/path_compensated", "nav_msgs/msg/Path", 1),
        ("/tf", "tf2_msgs/msg/TFMessage", n),
        ("/amc/uav/simulated_pose", "geometry_msgs/msg/PoseStamped", n),
        ("/amc/ee/planned", "geometry_msgs/msg/PoseStamped", n),
        ("/amc/ee/compensated", "geometry_msgs/msg/PoseStamped", n),
        ("/amc/ee/uncompensated", "geometry_msgs/msg/PoseStamped", n),
    ]
}

fn assert_pose(v: &Value, iso: &Iso3, what: &str) {
    let p = &v["position"];
    let q = &v["orientation"];
    let t = iso.translation.vector;
    let r = iso.rotation.quaternion();
    // CDR is lossless: the decoded doubles are the written ones.
    assert_eq!([f(&p["x"]), f(&p["y"]), f(&p["z"])], [t.x, t.y, t.z], "{what} position");
    assert_eq!([f(&q["x"]), f(&q["y"]), f(&q["z"]), f(&q["w"])], [r.i, r.j, r.k, r.w], "{what} orientation");
}

/// Checks what both readers decoded, from their common `topics` output.
fn check_decoded_topics(reader: &str, out: &Value, content: &BagContent) {
    let topics = &out["topics"];
    let samples = &content.samples;
    let n = samples.len();
    // Per-sample topics are stamped at the sample times.
    let times: Vec<u64> = samples.iter().map(|s| ns_of(s.t)).collect();
    let logged: Vec<u64> = topics["/amc/ee/compensated"]["log_times"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    assert_eq!(logged, times, "{reader}: sample log times");
    for topic in ["/robot_description", "/amc/uav/trajectory", "/amc/obstacles"] {
        assert_eq!(topics[topic]["log_times"][0].as_u64(), Some(DEFAULT_EPOCH_NS), "{reader}: {topic}");
    }

    // The UAV reference trajectory.
    let uav = &topics["/amc/uav/trajectory"]["first"];
    assert_eq!(uav["joint_names"], serde_json::json!(["base_link"]), "{reader}");
    assert_eq!(uav["header"]["frame_id"], "world", "{reader}");
    let points = uav["points"].as_array().unwrap();
    assert_eq!(points.len(), n, "{reader}: UAV trajectory points");
    for k in [0, n / 3, n - 1] {
        let r = &samples[k].uav_reference;
        let p = &points[k];
        let tr = &p["transforms"][0]["translation"];
        assert_eq!(
            [f(&tr["x"]), f(&tr["y"]), f(&tr["z"])],
            [r.position.x, r.position.y, r.position.z],
            "{reader}"
        );
        let v = &p["velocities"][0];
        assert_eq!(f(&v["linear"]["x"]), r.velocity.x, "{reader}");
        assert_eq!(f(&v["angular"]["z"]), r.yaw_rate, "{reader}");
        assert_eq!(f(&p["accelerations"][0]["linear"]["z"]), r.acceleration.z, "{reader}");
        let rot = &p["transforms"][0]["rotation"];
        let yaw = 2.0 * f(&rot["z"]).atan2(f(&rot["w"]));
        assert!((yaw - r.yaw).abs() < 1e-12, "{reader}: yaw {yaw} vs {}", r.yaw);
        let tfs = &p["time_from_start"];
        let ns = tfs["sec"].as_u64().unwrap() * 1_000_000_000 + tfs["nanosec"].as_u64().unwrap();
        assert_eq!(ns, (samples[k].t * 1e9).round() as u64, "{reader}: time_from_start");
    }

    // The arm trajectories.
    let arm = content.arm.as_ref().unwrap();
    for (topic, pick) in [
        ("/amc/arm/trajectory", (|a: &ArmSample| a.compensated.clone()) as fn(&ArmSample) -> JointSample),
        ("/amc/arm/trajectory_uncompensated", |a: &ArmSample| a.uncompensated.clone()),
    ] {
        let msg = &topics[topic]["first"];
        assert_eq!(msg["joint_names"], serde_json::json!(arm.joint_names), "{reader}: {topic}");
        let points = msg["points"].as_array().unwrap();
        assert_eq!(points.len(), n);
        let last = pick(samples[n - 1].arm.as_ref().unwrap());
        let got: Vec<f64> = points[n - 1]["positions"].as_array().unwrap().iter().map(f).collect();
        assert_eq!(got, last.positions, "{reader}: {topic} last positions");
        let mid = pick(samples[n / 2].arm.as_ref().unwrap());
        let got: Vec<f64> = points[n / 2]["accelerations"].as_array().unwrap().iter().map(f).collect();
        assert_eq!(got, mid.accelerations, "{reader}: {topic} accelerations");
    }

    // Poses.
    let last_arm = samples[n - 1].arm.as_ref().unwrap();
    assert_pose(&topics["/amc/ee/compensated"]["last"]["pose"], &last_arm.ee_compensated, reader);
    assert_pose(
        &topics["/amc/ee/planned"]["first"]["pose"],
        &samples[0].arm.as_ref().unwrap().ee_planned,
        reader,
    );
    assert_pose(&topics["/amc/ee/uncompensated"]["last"]["pose"], &last_arm.ee_uncompensated, reader);
    assert_pose(&topics["/amc/uav/simulated_pose"]["last"]["pose"], &samples[n - 1].body_simulated, reader);
    assert_eq!(topics["/amc/ee/planned"]["first"]["header"]["frame_id"], "world");

    // TF: world→base_link on /tf, base_link→arm_base on /tf_static, then the chain arm_base → … →
    // link_n → end_effector over both: every frame is the child of exactly one transform (a tree), and
    // composing the chain gives the last link frame. The paper arm's last row is fixed: its transform is
    // on /tf_static alone, as robot_state_publisher publishes a fixed joint.
    let transforms_of = |v: &Value| -> Vec<(String, String, Iso3)> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|t| {
                (
                    t["header"]["frame_id"].as_str().unwrap().to_string(),
                    t["child_frame_id"].as_str().unwrap().to_string(),
                    iso_from(&t["transform"]["translation"], &t["transform"]["rotation"]),
                )
            })
            .collect()
    };
    let dynamic = transforms_of(&topics["/tf"]["last"]["transforms"]);
    let fixed = transforms_of(&topics["/tf_static"]["first"]["transforms"]);
    assert_eq!(topics["/tf_static"]["count"].as_u64(), Some(1), "{reader}: /tf_static once");
    assert_eq!((dynamic[0].0.as_str(), dynamic[0].1.as_str()), ("world", "base_link"), "{reader}");
    assert_eq!((fixed[0].0.as_str(), fixed[0].1.as_str()), ("base_link", "arm_base"), "{reader}");
    assert_eq!(fixed[0].2.translation.vector, arm.mount.translation.vector, "{reader}: the mount");
    let fixed_row = format!("link_{}", arm.link_count);
    assert!(dynamic.iter().all(|(_, child, _)| *child != fixed_row), "{reader}: {fixed_row} is not on /tf");
    let (parent, _, t_fixed) = fixed.iter().find(|(_, child, _)| *child == fixed_row).expect("fixed row");
    assert_eq!(*parent, format!("link_{}", arm.link_count - 1), "{reader}");
    let frames = &last_arm.link_frames_in_arm_base;
    let t_expected = frames[arm.link_count - 2].inv_mul(&frames[arm.link_count - 1]);
    assert!((t_fixed.translation.vector - t_expected.translation.vector).norm() < 1e-12, "{reader}");
    assert!(t_fixed.rotation.angle_to(&t_expected.rotation) < 1e-12, "{reader}");
    let mut children: Vec<&str> = dynamic.iter().chain(&fixed).map(|(_, c, _)| c.as_str()).collect();
    children.sort_unstable();
    let count = children.len();
    children.dedup();
    assert_eq!(children.len(), count, "{reader}: a frame with two parents");
    let parent_of = |frame: &str| dynamic.iter().chain(&fixed).find(|(_, c, _)| c == frame);
    let mut t_arm_base_ee = Iso3::identity();
    let mut frame = "end_effector".to_string();
    while frame != "arm_base" {
        let (parent, _, t) = parent_of(&frame).unwrap_or_else(|| panic!("{reader}: {frame} has no parent"));
        t_arm_base_ee = t * t_arm_base_ee;
        frame = parent.clone();
    }
    let expected_ee = frames.last().unwrap();
    assert!((t_arm_base_ee.translation.vector - expected_ee.translation.vector).norm() < 1e-12, "{reader}");
    assert!(t_arm_base_ee.rotation.angle_to(&expected_ee.rotation) < 1e-12, "{reader}");

    // Scene markers.
    let markers = topics["/amc/obstacles"]["first"]["markers"].as_array().unwrap();
    let types: Vec<i64> = markers.iter().map(|m| m["type"].as_i64().unwrap()).collect();
    assert_eq!(
        types,
        [
            Marker::CUBE,
            Marker::SPHERE,
            Marker::CYLINDER,
            Marker::TRIANGLE_LIST,
            Marker::TRIANGLE_LIST,
            Marker::TEXT_VIEW_FACING,
            Marker::TEXT_VIEW_FACING,
            Marker::TEXT_VIEW_FACING,
            Marker::TEXT_VIEW_FACING,
            Marker::TEXT_VIEW_FACING,
        ]
        .map(i64::from),
        "{reader}: marker types"
    );
    let labels: Vec<&str> = markers[5..].iter().map(|m| m["text"].as_str().unwrap()).collect();
    assert_eq!(labels, ["wall", "ball", "stand", "tube", "ramp"], "{reader}");
    assert_eq!(markers[4]["points"].as_array().unwrap().len(), 6, "{reader}: mesh triangles");
    assert_eq!(f(&markers[0]["scale"]["y"]), 0.1, "{reader}: box scale");
    let regions = topics["/amc/constraints"]["first"]["markers"].as_array().unwrap();
    assert_eq!(regions.len(), 2);
    assert_eq!(regions[0]["ns"], "insert_in_bore");
    assert_eq!(regions[0]["type"].as_i64(), Some(i64::from(Marker::CYLINDER)));

    // Paths and the description.
    assert_eq!(topics["/amc/path"]["first"]["poses"].as_array().unwrap().len(), content.uav_path.len());
    let ee_path = topics["/amc/ee/path_compensated"]["first"]["poses"].as_array().unwrap();
    assert_eq!(ee_path.len(), n);
    assert_pose(&ee_path[n - 1]["pose"], &last_arm.ee_compensated, reader);
    assert_eq!(
        topics["/robot_description"]["first"]["data"].as_str(),
        Some(content.robot_description.as_str())
    );
}

pub(crate) fn iso_from(tr: &Value, q: &Value) -> Iso3 {
    Iso3::from_parts(
        Translation3::new(f(&tr["x"]), f(&tr["y"]), f(&tr["z"])),
        UnitQuat::new_normalize(nalgebra::Quaternion::new(f(&q["w"]), f(&q["x"]), f(&q["y"]), f(&q["z"]))),
    )
}

/// The QoS each topic's publisher would have offered, as rosbag2's reader decodes it: the once-only topics
/// (description, static transforms, markers, paths, trajectories) reliable and transient local with
/// history keep-last 1, `/tf` reliable and volatile keep-last 100 (tf2_ros's broadcaster), the other
/// per-sample topics (poses) reliable and volatile keep-last 10; durations infinite
/// (`RMW_DURATION_INFINITE`), liveliness automatic.
fn intended_qos(topic: &str, type_name: &str) -> Value {
    let per_sample = topic == "/tf" || type_name == "geometry_msgs/msg/PoseStamped";
    let (durability, depth) = match (per_sample, topic) {
        (true, "/tf") => ("volatile", 100),
        (true, _) => ("volatile", 10),
        (false, _) => ("transient_local", 1),
    };
    let infinite = serde_json::json!({"sec": 9_223_372_036_u64, "nsec": 854_775_807_u64});
    serde_json::json!({
        "history": "keep_last",
        "depth": depth,
        "reliability": "reliable",
        "durability": durability,
        "deadline": infinite,
        "lifespan": infinite,
        "liveliness": "automatic",
        "liveliness_lease_duration": infinite,
        "avoid_ros_namespace_conventions": false,
        "keys_as_rosbag2_writes_them": true,
    })
}

/// Reads the bag directory with both independent readers and checks what holds for every amc bag:
/// every message decodes (mcap with the stored schemas, rosbags with its own Jazzy types) and rosbags
/// re-serialises it to the stored bytes; the schema texts are the Jazzy export (`tests/ros2_msgs`) and
/// rosbags' definitions; channels carry `cdr`, the intended `offered_qos_profiles` and the RIHS01 hash rosbags
/// computes; profile `ros2`; one `rosbag2` metadata record; both readers see the same topics, counts and
/// log times; every header stamp equals its log time. Returns (mcap summary, rosbags summary).
pub fn check_with_both_readers(bag_dir: &Path) -> (Value, Value) {
    let m = run_reader("read_mcap.py", bag_dir);
    let r = run_reader("read_rosbags.py", bag_dir);
    assert_eq!(m["profile"], "ros2");
    assert_eq!(m["sequences"], serde_json::json!([0]));
    assert_eq!(m["publish_time_equals_log_time"], true);
    let records = m["metadata_records"].as_array().unwrap();
    assert_eq!(records.len(), 1);
    assert_eq!(records[0]["name"], "rosbag2");
    let serialized = records[0]["metadata"]["serialized_metadata"].as_str().unwrap();
    assert!(serialized.starts_with("version: 8\nstorage_identifier: mcap\n"), "{serialized}");

    let total = r["message_count"].as_u64().unwrap();
    assert_eq!(m["statistics"]["message_count"].as_u64(), Some(total));
    assert_eq!(r["messages_read"].as_u64(), Some(total));
    assert_eq!(
        r["reserialized_identical"].as_u64(),
        Some(total),
        "rosbags re-serialises to the stored bytes"
    );
    assert_eq!(r["start_time"].as_u64(), m["statistics"]["start"].as_u64());
    assert_eq!(r["end_time"].as_u64(), m["statistics"]["end"].as_u64().map(|e| e + 1)); // exclusive end
    assert_eq!(r["ros_distro"], "jazzy");

    let jazzy = ros2_msgs_dir();
    let connections = r["connections"].as_array().unwrap();
    assert_eq!(connections.len(), m["channels"].as_object().unwrap().len());
    for c in connections {
        let topic = c["topic"].as_str().unwrap();
        let type_name = c["msgtype"].as_str().unwrap();
        let channel = &m["channels"][topic];
        assert_eq!(channel["schema"], type_name, "{topic}");
        assert_eq!(channel["message_encoding"], "cdr", "{topic}");
        // The QoS a recorder would have seen, read back three ways: the channel's string and
        // metadata.yaml's parsed as rosbag2 parses version 8, and rosbags' reading of the bag.
        let qos = intended_qos(topic, type_name);
        assert_eq!(channel["qos"], serde_json::json!([qos]), "{topic}: MCAP channel QoS");
        assert_eq!(r["metadata_qos"][topic], serde_json::json!([qos]), "{topic}: metadata.yaml QoS");
        let mut read_by_rosbags = qos.clone();
        read_by_rosbags.as_object_mut().unwrap().remove("keys_as_rosbag2_writes_them");
        assert_eq!(c["offered_qos_profiles"], serde_json::json!([read_by_rosbags]), "{topic}: rosbags");
        assert_eq!(channel["metadata"]["topic_type_hash"], c["digest"], "{topic}");
        assert_eq!(c["digest"], c["rosbags_rihs01"], "{topic}: RIHS01 type hash");
        assert_eq!(c["serialization_format"], "cdr");
        assert_eq!(c["msgdef_matches_rosbags"], true, "{topic}: schema text vs rosbags' Jazzy definition");
        let schema = &m["schemas"][type_name];
        assert_eq!(schema["encoding"], "ros2msg");
        // The stored definition is the Jazzy export (tests/ros2_msgs), byte for byte.
        let file = jazzy.join(format!("{}.schema.txt", type_name.replace("/msg/", "__")));
        let text = std::fs::read_to_string(&file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        assert_eq!(schema["text"].as_str(), Some(text.as_str()), "{type_name}");

        let count = c["msgcount"].as_u64();
        assert_eq!(m["statistics"]["channel_message_counts"][topic].as_u64(), count, "{topic}");
        for out in [&m, &r] {
            let entry = &out["topics"][topic];
            assert_eq!(entry["count"].as_u64(), count, "{}: count of {topic}", out["reader"]);
            // Log time = header stamp for every message with a header (std_msgs/String has none, and an
            // empty MarkerArray — a mission without constraint regions — has no marker to carry one).
            let empty_markers = type_name == "visualization_msgs/msg/MarkerArray"
                && entry["stamps"].as_array().is_some_and(|s| s.iter().all(Value::is_null));
            // The trajectories are stamped zero ("start on receipt"), logged at the start.
            let trajectory = type_name.starts_with("trajectory_msgs/");
            if trajectory {
                let stamps = entry["stamps"].as_array().expect("stamps");
                assert!(stamps.iter().all(|s| s.as_u64() == Some(0)), "{topic}: stamps {stamps:?}");
                assert_eq!(entry["log_times"][0].as_u64(), Some(DEFAULT_EPOCH_NS), "{topic}: log time");
            } else if type_name != "std_msgs/msg/String" && !empty_markers {
                assert_eq!(
                    entry["log_times"], entry["stamps"],
                    "{}: log time vs stamp on {topic}",
                    out["reader"]
                );
            }
        }
        assert_eq!(m["topics"][topic]["log_times"], r["topics"][topic]["log_times"], "{topic}");
    }
    (m, r)
}

#[test]
fn both_independent_readers_decode_every_message_of_a_realistic_bag() {
    let content = synthetic_content(4.0, 50.0);
    let bag = build_bag(&content, &BagOptions::new("synthetic.bag")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let bag_dir = write_bag(dir.path(), &bag);
    let (m, r) = check_with_both_readers(&bag_dir);

    let counts = expected_counts(&content);
    let total: usize = counts.iter().map(|c| c.2).sum();
    assert_eq!(m["file"], "synthetic.bag_0.mcap");
    assert_eq!(r["message_count"].as_u64(), Some(total as u64));
    assert_eq!(m["statistics"]["start"].as_u64(), Some(DEFAULT_EPOCH_NS));
    assert_eq!(m["statistics"]["end"].as_u64(), Some(ns_of(content.samples.last().unwrap().t)));
    // Every topic, in the writer's order, with its type and count.
    let connections = r["connections"].as_array().unwrap();
    assert_eq!(connections.len(), counts.len());
    for (c, (topic, type_name, count)) in connections.iter().zip(&counts) {
        assert_eq!((c["topic"].as_str(), c["msgtype"].as_str()), (Some(*topic), Some(*type_name)));
        assert_eq!(c["msgcount"].as_u64(), Some(*count as u64), "{topic}");
    }
    check_decoded_topics("mcap", &m, &content);
    check_decoded_topics("rosbags", &r, &content);
}

#[test]
fn identical_content_gives_byte_identical_bags() {
    let content = synthetic_content(2.0, 100.0);
    let options = BagOptions::new("same.bag");
    let a = build_bag(&content, &options).unwrap();
    let b = build_bag(&content.clone(), &options).unwrap();
    assert_eq!(a.mcap, b.mcap);
    assert_eq!(a.metadata_yaml, b.metadata_yaml);
    // And the content matters: one changed joint value changes the bytes.
    let mut changed = content;
    changed.samples[10].arm.as_mut().unwrap().compensated.positions[1] += 1e-9;
    assert_ne!(build_bag(&changed, &options).unwrap().mcap, a.mcap);
}

#[test]
fn topic_prefix_and_epoch_are_options() {
    let content = synthetic_content(1.0, 20.0);
    let options = BagOptions {
        directory_name: "p.bag".into(),
        topic_prefix: "/robot_1/amc/".into(),
        epoch_ns: 5_000_000_000,
    };
    let bag = build_bag(&content, &options).unwrap();
    let y = &bag.metadata_yaml;
    assert!(y.contains("name: /robot_1/amc/uav/trajectory\n"), "{y}");
    assert!(y.contains("name: /tf\n") && y.contains("name: /robot_description\n"), "{y}");
    assert!(!y.contains("name: /amc/"), "{y}");
    assert!(y.contains("  starting_time:\n    nanoseconds_since_epoch: 5000000000\n"), "{y}");
    assert!(y.contains("  duration:\n    nanoseconds: 1000000000\n"), "{y}");
    for bad in ["amc", "/1amc", "/a//b", "/a b"] {
        let options = BagOptions { topic_prefix: bad.into(), ..BagOptions::new("x.bag") };
        assert!(matches!(build_bag(&content, &options), Err(EmitError::InvalidTopicPrefix { .. })), "{bad}");
    }
}

#[test]
fn a_multirotor_without_arm_has_no_arm_topics() {
    let mut content = synthetic_content(1.0, 20.0);
    content.arm = None;
    for s in &mut content.samples {
        s.arm = None;
    }
    let bag = build_bag(&content, &BagOptions::new("uav.bag")).unwrap();
    let y = &bag.metadata_yaml;
    assert!(y.contains("name: /amc/uav/trajectory\n") && y.contains("name: /tf\n"), "{y}");
    assert!(!y.contains("/amc/arm/") && !y.contains("/amc/ee/"), "{y}");
    assert!(!y.contains("/tf_static"), "{y}");
    // 21 samples × (tf + simulated pose) + 5 once-only messages.
    assert!(y.contains("\n  message_count: 47\n"), "{y}");
    let dir = tempfile::tempdir().unwrap();
    let (_, r) = check_with_both_readers(&write_bag(dir.path(), &bag));
    assert_eq!(r["message_count"].as_u64(), Some(47));
    // /tf holds world→base_link only.
    assert_eq!(r["topics"]["/tf"]["last"]["transforms"].as_array().map(Vec::len), Some(1));
}

#[test]
fn invalid_content_is_an_error_naming_the_item() {
    let content = synthetic_content(1.0, 20.0);
    let options = BagOptions::new("bad.bag");
    let mut nan = content.clone();
    nan.samples[7].body_simulated.translation.vector.y = f64::NAN;
    let err = build_bag(&nan, &options).unwrap_err();
    assert!(matches!(err, EmitError::NonFinite { .. }) && err.to_string().contains("sample 7"), "{err}");

    let mut order = content.clone();
    order.samples[3].t = order.samples[2].t;
    assert!(matches!(build_bag(&order, &options), Err(EmitError::SamplesOutOfOrder { index: 3, .. })));

    let mut joints = content.clone();
    joints.samples[5].arm.as_mut().unwrap().uncompensated.velocities.pop();
    let err = build_bag(&joints, &options).unwrap_err();
    assert!(matches!(err, EmitError::LengthMismatch { expected: 3, found: 2, .. }), "{err}");
    assert!(err.to_string().contains("sample 5 uncompensated joint velocities"), "{err}");

    let mut missing = content.clone();
    missing.samples[0].arm = None;
    assert!(matches!(build_bag(&missing, &options), Err(EmitError::MissingArmSample { index: 0 })));

    let mut negative = content.clone();
    negative.samples[0].t = -0.01;
    assert!(matches!(build_bag(&negative, &options), Err(EmitError::InvalidTime { .. })));

    let mut tube = content;
    tube.obstacles[3].shape = Shape::Tube { inner_radius: 0.05, outer_radius: 0.04, half_height: 0.1 };
    let err = build_bag(&tube, &options).unwrap_err();
    assert!(matches!(err, EmitError::InvalidShape { .. }) && err.to_string().contains("tube"), "{err}");
}
