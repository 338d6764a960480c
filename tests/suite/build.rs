//! `amc build`, `amc graph`, `amc plot` and `amc publish` on the bundled missions: bags that two
//! independent readers decode, byte-identical rebuilds, the stage cache, atomic outputs, the plan graph,
//! the build report and the figures.

use std::fs;
use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::bag::check_with_both_readers;
use crate::cli::amc;
use amc_cli::EXIT_FAILURE;
use amc_tests::workspace_root;

/// The bundled missions, relative to `missions/`.
const MISSIONS: [&str; 4] = ["peg_in_hole", "labyrinth", "greenhouse", "bench/labyrinth_sphere"];

/// A fresh directory holding a copy of `missions/<name>.mission` (missions import only the embedded
/// stdlib, so a copy builds anywhere); returns the directory and the copy's path.
fn mission_copy(name: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().expect("tempdir");
    let source = workspace_root().join(format!("missions/{name}.mission"));
    let file = dir.path().join(Path::new(name).file_name().expect("name")).with_extension("mission");
    fs::copy(&source, &file).unwrap_or_else(|e| panic!("copy {}: {e}", source.display()));
    (dir, file)
}

/// Writes `file`'s text with its line `line` (which must be there) replaced by `with` to `to`.
fn rewrite_line(file: &Path, line: &str, with: &str, to: &Path) {
    let text = fs::read_to_string(file).expect("read");
    assert!(text.contains(line), "{}: the line `{line}` changed", file.display());
    fs::write(to, text.replace(line, with)).expect("write");
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// `amc build FILE -o OUT --report json ARGS...`; panics with the diagnostics unless it succeeds.
fn build(file: &Path, out: &Path, extra: &[&str]) -> Value {
    let mut args = vec!["build", s(file), "-o", s(out), "--report", "json", "--quiet"];
    args.extend_from_slice(extra);
    let (status, stdout, stderr) = amc(&args);
    assert_eq!(status, 0, "amc build {} failed:\n{stderr}", file.display());
    serde_json::from_str(&stdout).unwrap_or_else(|e| panic!("report is not JSON ({e}):\n{stdout}"))
}

fn stage<'a>(report: &'a Value, name: &str) -> &'a Value {
    report["stages"]
        .as_array()
        .and_then(|stages| stages.iter().find(|st| st["name"] == name))
        .unwrap_or_else(|| panic!("no stage `{name}` in {report}"))
}

fn cached(report: &Value) -> Vec<(String, bool)> {
    report["stages"]
        .as_array()
        .expect("stages")
        .iter()
        .map(|st| {
            (st["name"].as_str().unwrap_or_default().to_string(), st["cached"].as_bool().unwrap_or(false))
        })
        .collect()
}

#[test]
fn every_bundled_mission_builds_into_a_bag_both_readers_decode() {
    for name in MISSIONS {
        let (dir, file) = mission_copy(name);
        let out = dir.path().join("out.bag");
        let report = build(&file, &out, &["--no-cache"]);
        assert!(out.join("metadata.yaml").is_file(), "{name}: no metadata.yaml");
        let (m, r) = check_with_both_readers(&out);
        // Every per-sample topic carries one message per sample of the trajectory.
        let samples = report["samples"].as_u64().expect("samples");
        assert!(samples > 10, "{name}: {samples} samples");
        // The mission's topic prefix (`/amc` unless its `emit` section says otherwise).
        let topics = m["topics"].as_object().expect("topics");
        let pose_topic =
            topics.keys().find(|t| t.ends_with("/uav/simulated_pose")).expect("simulated pose topic");
        let prefix = pose_topic.trim_end_matches("/uav/simulated_pose").to_string();
        for reader in [&m, &r] {
            let count = |topic: &str| reader["topics"][topic]["count"].as_u64();
            assert_eq!(count(&format!("{prefix}/uav/simulated_pose")), Some(samples), "{name}");
            assert_eq!(count("/tf"), Some(samples), "{name}");
            assert_eq!(count(&format!("{prefix}/uav/trajectory")), Some(1), "{name}");
            assert_eq!(count("/robot_description"), Some(1), "{name}");
            let arm = name != "bench/labyrinth_sphere";
            assert_eq!(count(&format!("{prefix}/ee/compensated")), arm.then_some(samples), "{name}");
        }
        check_tf_tree(name, &m, &prefix);
        // The bag's robot description, as the independent reader decoded it, is one that urdfdom and
        // MuJoCo load.
        let description = m["topics"]["/robot_description"]["first"]["data"].as_str().expect("description");
        crate::urdf::check_with_consumers(&format!("{name}: /robot_description"), description);
    }
}

/// The bag's tf tree (the last `/tf` and `/tf_static`) is the robot description's: every frame has one
/// parent, every URDF joint is an edge from its parent link to its child link, and composing the tree
/// from `world` to `end_effector` gives the compensated end effector of the last sample.
fn check_tf_tree(name: &str, m: &Value, prefix: &str) {
    use std::collections::BTreeMap;
    let topics = &m["topics"];
    let mut parent_of: BTreeMap<String, (String, amc_runtime::base::math::Iso3)> = BTreeMap::new();
    let transforms =
        |topic: &str, which: &str| topics[topic][which]["transforms"].as_array().cloned().unwrap_or_default();
    for t in transforms("/tf", "last").iter().chain(&transforms("/tf_static", "first")) {
        let (parent, child) =
            (t["header"]["frame_id"].as_str().expect("parent"), t["child_frame_id"].as_str().expect("child"));
        let pose = crate::bag::iso_from(&t["transform"]["translation"], &t["transform"]["rotation"]);
        let before = parent_of.insert(child.to_string(), (parent.to_string(), pose));
        assert!(before.is_none(), "{name}: `{child}` has two parents ({before:?} and `{parent}`)");
    }
    let description = topics["/robot_description"]["first"]["data"].as_str().expect("robot description");
    let urdf = urdf_rs::read_from_string(description).expect("the description parses");
    for joint in &urdf.joints {
        let edge = parent_of.get(&joint.child.link).map(|(p, _)| p.as_str());
        assert_eq!(edge, Some(joint.parent.link.as_str()), "{name}: joint `{}` is not a tf edge", joint.name);
    }
    // As robot_state_publisher splits them: every fixed joint once on /tf_static (its origin), every
    // moving joint on /tf only.
    let children_on = |topic: &str, which: &str| -> Vec<String> {
        transforms(topic, which)
            .iter()
            .map(|t| t["child_frame_id"].as_str().unwrap_or_default().into())
            .collect()
    };
    let (on_tf, on_static) = (children_on("/tf", "last"), children_on("/tf_static", "first"));
    let once = (!urdf.joints.is_empty()).then_some(1);
    assert_eq!(topics["/tf_static"]["count"].as_u64(), once, "{name}: /tf_static is published once");
    for joint in &urdf.joints {
        let child = &joint.child.link;
        let fixed = matches!(joint.joint_type, urdf_rs::JointType::Fixed);
        assert_eq!(on_static.contains(child), fixed, "{name}: joint `{}` on /tf_static", joint.name);
        assert_eq!(on_tf.contains(child), !fixed, "{name}: joint `{}` on /tf", joint.name);
        if fixed {
            let o = &joint.origin;
            let origin = amc_runtime::base::math::Iso3::from_parts(
                amc_runtime::base::math::Translation3::new(o.xyz[0], o.xyz[1], o.xyz[2]),
                amc_runtime::base::math::rotation_from_rpy(o.rpy[0], o.rpy[1], o.rpy[2]),
            );
            let (_, t) = &parent_of[child];
            let diff = origin.inverse() * t;
            assert!(
                diff.translation.vector.norm() < 1e-9 && diff.rotation.angle() < 1e-9,
                "{name}: /tf_static `{child}` is not the fixed joint `{}`'s origin",
                joint.name
            );
        }
    }
    if urdf.links.iter().all(|l| l.name != "end_effector") {
        return;
    }
    let mut frame = "end_effector".to_string();
    let mut t_world_ee = amc_runtime::base::math::Iso3::identity();
    while frame != "world" {
        let (parent, t) = parent_of.get(&frame).unwrap_or_else(|| panic!("{name}: `{frame}` has no parent"));
        t_world_ee = t * t_world_ee;
        frame = parent.clone();
    }
    let p = &topics[format!("{prefix}/ee/compensated").as_str()]["last"]["pose"]["position"];
    let compensated = amc_runtime::base::math::Vec3::new(
        crate::bag::f(&p["x"]),
        crate::bag::f(&p["y"]),
        crate::bag::f(&p["z"]),
    );
    let off = (t_world_ee.translation.vector - compensated).norm();
    assert!(off < 1e-9, "{name}: the tf tree puts the end effector {off} m from the compensated one");
}

#[test]
fn the_report_has_every_field_of_the_issue() {
    let (dir, file) = mission_copy("peg_in_hole");
    let out = dir.path().join("p.bag");
    let report = build(&file, &out, &["--seed", "11"]);
    for key in [
        "mission",
        "seed",
        "duration_s",
        "samples",
        "stages",
        "ee_error_m",
        "planner",
        "max_tilt_rad",
        "min_clearance_m",
        "iterations",
        "total_ms",
        "bag",
    ] {
        assert!(report.get(key).is_some(), "report lacks `{key}`: {report}");
    }
    assert_eq!(report["seed"], 11);
    assert_eq!(report["ok"], true);
    assert_eq!(report["bag"].as_str(), Some(s(&out)));
    for key in ["uncompensated_max", "uncompensated_rms", "compensated_max", "compensated_rms"] {
        assert!(report["ee_error_m"][key].as_f64().is_some_and(|v| v >= 0.0), "{key}: {report}");
    }
    let ee = &report["ee_error_m"];
    assert!(ee["compensated_max"].as_f64() < ee["uncompensated_max"].as_f64());
    let planner = report["planner"].as_array().expect("planner");
    assert_eq!(planner.len(), 3, "one entry per waypoint pair");
    assert_eq!(planner[0]["from"], "start");
    assert_eq!(planner[0]["to"], "approach");
    for p in planner {
        for key in ["first_solution_ms", "path_length_m", "tree_nodes"] {
            assert!(p.get(key).is_some(), "planner entry lacks `{key}`: {p}");
        }
        assert!(p["margin_dropped"].is_null(), "every pair of peg_in_hole keeps the margins: {p}");
        assert_eq!((&p["corners"], &p["corners_blended"]), (&0.into(), &0.into()), "straight: {p}");
    }
    for st in report["stages"].as_array().expect("stages") {
        assert!(st["name"].is_string() && st["ms"].is_number() && st["cached"].is_boolean(), "{st}");
    }
}

#[test]
fn the_same_mission_and_seed_give_a_byte_identical_bag() {
    let (dir, file) = mission_copy("labyrinth");
    // The same bag name in three places: two cold builds and a build from a warm cache.
    let places: Vec<PathBuf> = ["a", "b", "c"].iter().map(|d| dir.path().join(d).join("lab.bag")).collect();
    for p in &places {
        fs::create_dir_all(p.parent().expect("parent")).expect("mkdir");
    }
    let first = build(&file, &places[0], &["--no-cache"]);
    let searched = &first["planner"][0];
    let (corners, blended) = (searched["corners"].as_u64(), searched["corners_blended"].as_u64());
    assert!(blended >= Some(1) && blended <= corners, "the searched pair's corners are blended: {searched}");
    build(&file, &places[1], &["--no-cache"]);
    build(&file, &places[2], &[]);
    let again = build(&file, &places[2], &[]);
    assert!(cached(&again).iter().all(|(_, c)| *c), "the second build is all cache hits");
    for f in ["metadata.yaml", "lab_0.mcap"] {
        let reference = fs::read(places[0].join(f)).expect("read");
        for p in &places[1..] {
            let other = fs::read(p.join(f)).expect("read");
            assert!(reference == other, "{f} of {} differs from the first build", p.display());
        }
    }
    // Another seed plans another path, so the bag differs.
    let other_seed = dir.path().join("seed.bag");
    build(&file, &other_seed, &["--no-cache", "--seed", "99"]);
    let a = fs::read(places[0].join("lab_0.mcap")).expect("read");
    let b = fs::read(other_seed.join("seed_0.mcap")).expect("read");
    assert!(a != b, "a different seed gives a different trajectory");
}

#[test]
fn changing_only_an_emit_setting_reruns_only_emit() {
    let (dir, file) = mission_copy("peg_in_hole");
    let out = dir.path().join("p.bag");
    let first = build(&file, &out, &[]);
    assert!(cached(&first).iter().all(|(_, c)| !c), "a cold cache: {first}");
    let again = build(&file, &out, &[]);
    assert!(cached(&again).iter().all(|(_, c)| *c), "nothing changed: {again}");
    rewrite_line(
        &file,
        "emit       { bag: \"peg_in_hole_bag\" }",
        "emit       { bag: \"peg_in_hole_bag\", topic_prefix: \"/robot_1\" }",
        &file,
    );
    let report = build(&file, &out, &[]);
    for (name, was_cached) in cached(&report) {
        assert_eq!(was_cached, name != "emit", "stage `{name}`: {report}");
    }
    let (m, _) = check_with_both_readers(&out);
    assert!(m["topics"].get("/robot_1/uav/trajectory").is_some(), "the new prefix is in the bag");
}

#[test]
fn moving_the_tube_keeps_the_straight_pairs_and_verifies_again() {
    let (dir, file) = mission_copy("peg_in_hole");
    let out = dir.path().join("p.bag");
    build(&file, &out, &[]);
    // Move the tube 4 mm sideways: the end-effector waypoints stay inside its bore.
    let (tube, moved) = ("const tube_center = [2.0, 0, 1.1] m", "const tube_center = [2.0, 0.004, 1.1] m");
    rewrite_line(&file, tube, moved, &file);
    let report = build(&file, &out, &[]);
    let c = |name: &str| stage(&report, name)["cached"].as_bool().unwrap_or(false);
    // Every pair's straight segment is checked again in the moved tube (the insertion pair's
    // `in_tube` constraint is the moved bore) and is still valid; a straight pair's result is its two
    // waypoints, whatever the world, so every plan stage hits the cache, and so do the trajectory and
    // what follows from it. Verification and emit read the world, so they run again.
    for pair in ["plan start→approach", "plan approach→entry", "plan entry→inserted"] {
        assert!(c(pair), "{pair}: {report}");
    }
    assert!(c("time-parameterize") && c("simulate") && c("compensate"), "{report}");
    assert!(!c("verify") && !c("emit"), "{report}");
}

#[test]
fn a_build_prunes_the_cache_to_its_capacity_oldest_first_and_keeps_its_own_entries() {
    let (dir, file) = mission_copy("peg_in_hole");
    let cache = dir.path().join(".amc-cache");
    fs::create_dir_all(&cache).expect("cache dir");
    // Two stale entries from old builds, 200 MiB each (sparse: no disk space), last used a day and an
    // hour ago: together over the 256 MiB capacity, so the older one goes.
    let stale = |key_digit: &str, age_s: u64| {
        let path = cache.join(format!("{}.bin", key_digit.repeat(64)));
        let f = fs::File::create(&path).expect("stale entry");
        f.set_len(200 << 20).expect("size");
        f.set_modified(std::time::SystemTime::now() - std::time::Duration::from_secs(age_s)).expect("mtime");
        path
    };
    let (day_old, hour_old) = (stale("d", 86_400), stale("e", 3_600));
    let out = dir.path().join("p.bag");
    build(&file, &out, &[]);
    assert!(!day_old.exists(), "the least recently used entry is pruned");
    assert!(hour_old.exists(), "pruning stops once the cache fits");
    let again = build(&file, &out, &[]);
    assert!(cached(&again).iter().all(|(_, c)| *c), "the build's own entries stay: {again}");
}

#[test]
fn a_failed_build_leaves_the_previous_bag_untouched() {
    let (dir, file) = mission_copy("peg_in_hole");
    let out = dir.path().join("p.bag");
    build(&file, &out, &["--no-cache"]);
    let before: Vec<(PathBuf, Vec<u8>)> = fs::read_dir(&out)
        .expect("bag dir")
        .map(|e| {
            let p = e.expect("entry").path();
            let bytes = fs::read(&p).expect("read");
            (p, bytes)
        })
        .collect();
    // A stand in the way of the end effector's path: verification fails, nothing is written.
    rewrite_line(
        &file,
        "  obstacle stand: box",
        "  obstacle blocker: box { center: [1.2, 0, 1.1] m, size: [0.05, 0.6, 0.6] m }\n  obstacle stand: box",
        &file,
    );
    let (status, stdout, stderr) =
        amc(&["build", s(&file), "-o", s(&out), "--quiet", "--no-cache", "--report", "json"]);
    assert_eq!(status, 1, "{stderr}");
    assert!(stderr.contains("blocker"), "the diagnostic names the obstacle:\n{stderr}");
    // The failure's report: the same diagnostics as JSON.
    let report: Value = serde_json::from_str(&stdout).unwrap_or_else(|e| panic!("{e}: {stdout}"));
    assert_eq!(report["ok"], false, "{report}");
    assert!(report["errors"].as_u64() >= Some(1), "{report}");
    let diagnostics = report["diagnostics"].as_array().expect("diagnostics");
    assert!(
        diagnostics.iter().any(|d| d["severity"] == "error" && d["message"].as_str().is_some_and(|m| m.contains("blocker"))),
        "{report}"
    );
    for (p, bytes) in &before {
        assert_eq!(&fs::read(p).expect("still there"), bytes, "{} changed", p.display());
    }
    let names: Vec<String> = fs::read_dir(dir.path())
        .expect("dir")
        .map(|e| e.expect("e").file_name().to_string_lossy().into_owned())
        .collect();
    assert!(
        names.iter().all(|n| !n.starts_with('.') || n == ".amc-cache"),
        "no temporary left behind: {names:?}"
    );
}

/// `--target ros2` writes no bag: an `-o` with it is a usage error, not silently ignored.
#[test]
fn an_output_directory_with_the_ros2_target_is_a_usage_error() {
    let (dir, file) = mission_copy("bench/labyrinth_sphere");
    let out = dir.path().join("never.bag");
    // Should the check ever go, the publication is bounded and stays on loopback.
    let bounded = ["--wait", "0", "--linger", "0", "--localhost-only", "--domain-id", "76"];
    let args =
        [&["build", s(&file), "--target", "ros2", "-o", s(&out), "--quiet"][..], &bounded[..]].concat();
    let (status, _, stderr) = amc(&args);
    assert_eq!(status, 2, "{stderr}");
    assert!(stderr.contains("--target ros2") && stderr.contains("-o"), "{stderr}");
    assert!(!out.exists());
}

#[test]
fn a_file_in_place_of_the_bag_is_an_error_and_is_kept() {
    let (dir, file) = mission_copy("bench/labyrinth_sphere");
    let out = dir.path().join("taken");
    fs::write(&out, b"not a bag").expect("write");
    let (status, _, stderr) = amc(&["build", s(&file), "-o", s(&out), "--quiet"]);
    assert_eq!(status, 2, "{stderr}");
    assert!(stderr.contains("AMC0003"), "{stderr}");
    assert_eq!(fs::read(&out).expect("kept"), b"not a bag");
}

/// `-o` naming a directory that is not a bag (the mission's own directory, a folder of notes) is an
/// error that leaves everything in it, not its replacement by a bag.
#[test]
fn a_directory_that_is_not_a_bag_is_an_error_and_is_kept() {
    let (dir, file) = mission_copy("bench/labyrinth_sphere");
    let notes = dir.path().join("notes");
    fs::create_dir(&notes).expect("mkdir");
    fs::write(notes.join("thesis.txt"), b"years of work").expect("write");
    for out in [notes.as_path(), dir.path()] {
        let (status, _, stderr) = amc(&["build", s(&file), "-o", s(out), "--quiet"]);
        assert_eq!(status, 2, "{stderr}");
        assert!(stderr.contains("AMC0006") && stderr.contains("not an output of amc"), "{stderr}");
    }
    assert_eq!(fs::read(notes.join("thesis.txt")).expect("kept"), b"years of work");
    assert!(file.exists(), "the mission is kept");
    // A bag is still replaced by the next build.
    let out = dir.path().join("sphere.bag");
    build(&file, &out, &[]);
    build(&file, &out, &["--seed", "2"]);
    assert!(out.join("metadata.yaml").exists());
}

#[test]
fn the_plan_graph_has_a_stage_per_pair_and_typed_edges() {
    let file = workspace_root().join("missions/peg_in_hole.mission");
    let (status, dot, stderr) = amc(&["graph", s(&file)]);
    assert_eq!(status, 0, "{stderr}");
    assert!(dot.starts_with("digraph plan {"), "{dot}");
    for name in ["plan start→approach", "plan approach→entry", "plan entry→inserted", "compensate", "emit"]
    {
        assert!(dot.contains(name), "{name} missing:\n{dot}");
    }
    assert!(dot.contains("[label=\"compensated trajectory\"]"), "{dot}");
    let (status, json, _) = amc(&["graph", s(&file), "--format", "json"]);
    assert_eq!(status, 0);
    let graph: Value = serde_json::from_str(&json).expect("json");
    let stages = graph["stages"].as_array().expect("stages");
    assert_eq!(
        stages.len(),
        3 + 6 + 6,
        "three pairs, join, retime, simulate, compensate, verify, emit, and the repair loop's 6 iterations"
    );
    let repairs: Vec<&Value> = stages.iter().filter(|st| st["stage"] == "repair").collect();
    assert_eq!(repairs.len(), 6);
    for (i, r) in repairs.iter().enumerate() {
        assert_eq!(r["iteration"].as_u64(), Some(i as u64 + 1));
        assert_eq!(r["output"], "repaired_flight");
        // Each iteration reads the path, the timing, the simulation, the compensation and the
        // iterations before it.
        assert_eq!(r["inputs"].as_array().map(Vec::len), Some(4 + i), "{r}");
    }
    let join = stages.iter().find(|st| st["stage"] == "join_path").expect("join");
    assert_eq!(join["inputs"], serde_json::json!([0, 1, 2]));
    let emit = stages.iter().find(|st| st["stage"] == "emit").expect("emit");
    assert_eq!(emit["output"], "bag");
    // Inputs always come before their consumers.
    for st in stages {
        let id = st["id"].as_u64().expect("id");
        assert!(st["inputs"].as_array().expect("inputs").iter().all(|i| i.as_u64() < Some(id)), "{st}");
    }
    // A robot without an arm has nothing to compensate.
    let sphere = workspace_root().join("missions/bench/labyrinth_sphere.mission");
    let (_, json, _) = amc(&["graph", s(&sphere), "--format", "json"]);
    let graph: Value = serde_json::from_str(&json).expect("json");
    assert!(graph["stages"].as_array().expect("stages").iter().all(|st| st["stage"] != "compensate"));
}

#[test]
fn plots_are_svg_files_with_the_expected_series() {
    let (dir, file) = mission_copy("peg_in_hole");
    let out = dir.path().join("figures");
    let (status, _, stderr) = amc(&["plot", s(&file), "-o", s(&out), "--quiet"]);
    assert_eq!(status, 0, "{stderr}");
    for name in ["ee_x.svg", "ee_z.svg", "scene_top.svg", "scene_side.svg", "tilt.svg", "thrust.svg"] {
        let text = fs::read_to_string(out.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        let doc = roxmltree::Document::parse(&text).unwrap_or_else(|e| panic!("{name} is not XML: {e}"));
        assert_eq!(doc.root_element().tag_name().name(), "svg", "{name}");
        let polylines = doc.descendants().filter(|n| n.tag_name().name() == "polyline").count();
        assert!(polylines >= 1, "{name} has no series");
        if name.starts_with("ee_") {
            for series in ["planned", "compensated", "uncompensated"] {
                assert!(text.contains(series), "{name} lacks the {series} series");
            }
        }
    }
}

/// An output path that can never be written fails before the build runs, with the IO exit status and
/// no stage run (no cache written beside the mission).
#[test]
fn an_unwritable_output_fails_before_the_build() {
    let (dir, file) = mission_copy("peg_in_hole");
    let out = dir.path().join("missing").join("p.bag");
    let (status, _, stderr) = amc(&["build", s(&file), "-o", s(&out), "--quiet"]);
    assert_eq!(status, 2, "{stderr}");
    assert!(stderr.contains("AMC0003") && stderr.contains("is not a directory"), "{stderr}");
    assert!(!dir.path().join(".amc-cache").exists(), "no stage ran");
}

#[test]
fn plots_of_a_robot_without_an_arm_follow_the_body() {
    let (dir, file) = mission_copy("bench/labyrinth_sphere");
    let out = dir.path().join("figures");
    let (status, _, stderr) = amc(&["plot", s(&file), "-o", s(&out), "--quiet"]);
    assert_eq!(status, 0, "{stderr}");
    let mut names: Vec<String> = fs::read_dir(&out)
        .expect("figures")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "amc-figures.txt",
            "body_x.svg",
            "body_y.svg",
            "body_z.svg",
            "scene_side.svg",
            "scene_top.svg",
            "thrust.svg",
            "tilt.svg"
        ]
    );
    let body_x = fs::read_to_string(out.join("body_x.svg")).expect("body_x.svg");
    assert!(body_x.contains("Body x over time") && body_x.contains("flown"), "body_x.svg");
    assert!(!body_x.contains("compensated"), "nothing is compensated without an arm");
}

#[test]
fn an_enclosed_goal_is_a_no_path_error_pointing_at_the_goal() {
    let (dir, file) = mission_copy("bench/labyrinth_sphere");
    let text = fs::read_to_string(&file).expect("read");
    // Two walls close the corner around the goal (the workspace bounds close the other two sides).
    let enclosed = text.replace(
        "  obstacle beam:",
        "  obstacle pocket_x: box { center: [4.95, 3.45, 1.5] m, size: [0.1, 1.1, 3.0] m }\n  \
         obstacle pocket_y: box { center: [5.45, 2.95, 1.5] m, size: [1.1, 0.1, 3.0] m }\n  obstacle beam:",
    );
    assert_ne!(enclosed, text);
    fs::write(&file, &enclosed).expect("write");
    let (status, _, stderr) = amc(&["build", s(&file), "--quiet", "--no-cache"]);
    assert_eq!(status, 1, "{stderr}");
    assert!(stderr.contains("AMC0702"), "{stderr}");
    assert!(stderr.contains("no path from `start` to `goal`"), "{stderr}");
    // The primary label is on the goal waypoint's line.
    let goal_line =
        enclosed.lines().position(|l| l.trim_start().starts_with("goal:")).expect("goal line") + 1;
    assert!(
        stderr.contains(&format!("labyrinth_sphere.mission:{goal_line}:")),
        "points at line {goal_line}:\n{stderr}"
    );
    assert!(stderr.contains("pocket_"), "names a blocking wall:\n{stderr}");
    assert!(!dir.path().join("labyrinth_sphere.bag").exists(), "nothing written on failure");
}

/// `trajectory { smoothing }` on the bundled insertion (the paper's scenario, flown time-optimally, the
/// repair loop off): the same path flown with a jerk-limited timing takes the window longer, the
/// compensated joints stay within their acceleration limits (the time-optimal timing's steps make them
/// exceed them, AMC0806), and the end effector stays closer to the plan.
#[test]
fn smoothing_the_timing_keeps_the_compensated_joints_within_their_limits() {
    let (dir, bundled) = mission_copy("peg_in_hole");
    let peg = dir.path().join("no_repair.mission");
    rewrite_line(
        &bundled,
        "compensate { task: position }",
        "compensate { task: position, repair_iterations: 0 }",
        &peg,
    );
    let (bang_bang, smooth_file) = (dir.path().join("bang_bang.mission"), dir.path().join("smooth.mission"));
    let line = "trajectory { gridpoints: 400, sample_rate: 100 Hz, smoothing: 300 ms }";
    rewrite_line(
        &peg,
        line,
        "trajectory { gridpoints: 400, sample_rate: 100 Hz, smoothing: 0 s }",
        &bang_bang,
    );
    rewrite_line(
        &peg,
        line,
        "trajectory { gridpoints: 400, sample_rate: 100 Hz, smoothing: 500 ms }",
        &smooth_file,
    );
    let run = |file: &Path, out: &str| {
        let out = dir.path().join(out);
        let (status, stdout, stderr) =
            amc(&["build", s(file), "-o", s(&out), "--report", "json", "--no-cache", "--quiet"]);
        assert_eq!(status, 0, "{stderr}");
        (serde_json::from_str::<Value>(&stdout).expect("json"), stderr)
    };
    let (plain, plain_err) = run(&bang_bang, "plain.bag");
    let (smooth, smooth_err) = run(&smooth_file, "smooth.bag");
    let num = |r: &Value, path: &[&str]| path.iter().fold(r, |v, k| &v[*k]).as_f64().expect("number");
    let (d_plain, d_smooth) = (num(&plain, &["duration_s"]), num(&smooth, &["duration_s"]));
    let (e_plain, e_smooth) =
        (num(&plain, &["ee_error_m", "compensated_max"]), num(&smooth, &["ee_error_m", "compensated_max"]));
    eprintln!(
        "duration {d_plain:.2} s → {d_smooth:.2} s, compensated max {e_plain:.2e} m → {e_smooth:.2e} m"
    );
    assert!(plain_err.contains("AMC0806"), "the bang-bang timing exceeds a joint limit:\n{plain_err}");
    assert!(!smooth_err.contains("AMC0806"), "{smooth_err}");
    assert!(!smooth_err.contains("AMC0809"), "the smoothed samples meet the axis limits:\n{smooth_err}");
    assert!(d_smooth >= d_plain + 0.5 - 1e-9, "the timing is the window longer, or slowed further");
    assert!(e_smooth < 0.5 * e_plain);
}

/// Collocation holds the limits at the gridpoints to first order only: on the labyrinth with its corners
/// kept (no blends: the path turns on the few centimetres the spline gives it) the grid refinement
/// reaches its cap with the samples still over a limit, and the build says which limit, when and by
/// how much, pointing at the discretisation (the interpolation scheme, the default, keeps every sample
/// within 0.1 %: `lang_missions::the_bundled_missions_are_planned_and_timed_within_their_limits`).
#[test]
fn a_limit_the_samples_still_exceed_between_gridpoints_is_a_warning() {
    let (dir, file) = mission_copy("labyrinth");
    rewrite_line(
        &file,
        "trajectory { sample_rate: 100 Hz, smoothing: 500 ms }",
        "trajectory { sample_rate: 100 Hz, smoothing: 0 s, discretization: collocation }",
        &file,
    );
    rewrite_line(&file, "goal_bias: 5 %, seed: 1 }", "goal_bias: 5 %, seed: 1, corner_blend: 0 m }", &file);
    let out = dir.path().join("c.bag");
    let (status, _, stderr) = amc(&["build", s(&file), "-o", s(&out), "--no-cache", "--quiet"]);
    assert_eq!(status, 0, "a warning, not an error:\n{stderr}");
    let flat = stderr.split_whitespace().collect::<Vec<_>>().join(" ");
    assert!(flat.contains("AMC0809"), "{stderr}");
    let message = flat.split("the timed trajectory exceeds ").nth(1).expect("the message");
    let percent: f64 = message
        .split(" by ")
        .nth(1)
        .and_then(|r| r.split(" %").next())
        .and_then(|p| p.parse().ok())
        .expect("by how much");
    assert!(percent > 0.1, "{message}");
    assert!(
        message.starts_with("the acceleration limit of `") || message.starts_with("the velocity limit of `")
    );
    assert!(message.contains("at t = "), "{message}");
    assert!(flat.contains("discretization: collocation"), "points at the setting:\n{stderr}");
}

/// The flown trajectory is verified with the compensated arm as well: on the greenhouse flown
/// time-optimally with seed 2 (of seeds 1 to 24, 2 and 9 do it), planned without the singularity margin
/// and with the path's
/// corners kept (its blends let the body turn them without the pitch below), the body pitches by ±8°
/// within 0.4 s where the acceleration steps, and the pose compensation, holding the camera against
/// it, swings the end-effector link into the body. The build fails naming the link and the time, no
/// bag is written, and the help says what to change; that help works: with the bundled mission's
/// 150 ms smoothing, the same seed builds. (The greenhouse as it compensated before the repair loop:
/// a pose, the loop off.)
#[test]
fn the_compensated_arm_swinging_into_the_body_fails_the_build_with_help_that_works() {
    let (dir, copy) = mission_copy("greenhouse");
    let bundled = dir.path().join("pose.mission");
    rewrite_line(
        &copy,
        "compensate { task: position }",
        "compensate { task: pose { position_weight: 1 1/m, orientation_weight: 0.2 1/rad }, repair_iterations: 0 }",
        &bundled,
    );
    let plan_line = "  plan       { max_iterations: 1000, time_budget: 2 s, range: 0.4 m, seed: 3 }";
    let unguarded = "  plan       { max_iterations: 1000, time_budget: 2 s, range: 0.4 m, seed: 3, singularity_margin: 0, corner_blend: 0 m }";
    let smoothed = dir.path().join("smoothed.mission");
    rewrite_line(&bundled, plan_line, unguarded, &smoothed);
    let time_optimal = dir.path().join("time_optimal.mission");
    rewrite_line(&smoothed, "  trajectory { smoothing: 150 ms }", "", &time_optimal);
    let bag = dir.path().join("g.bag");
    let args = ["build", s(&time_optimal), "-o", s(&bag), "--seed", "2", "--no-cache", "--quiet"];
    let (status, _, stderr) = amc(&args);
    assert_eq!(status, EXIT_FAILURE, "{stderr}");
    assert!(!bag.exists(), "no bag for a trajectory that collides");
    let flat = stderr.split_whitespace().collect::<Vec<_>>().join(" ");
    assert!(flat.contains("AMC0804") && flat.contains("trajectory collides: the body"), "{flat}");
    assert!(flat.contains("hits link 4") && flat.contains("this link"), "{flat}");
    assert!(flat.contains("the compensation moved it into the body"), "{flat}");
    assert!(flat.contains("trajectory { smoothing: 300 ms }"), "{flat}");

    let report = build(&smoothed, &bag, &["--seed", "2", "--no-cache"]);
    assert_eq!(report["seed"], 2);
    assert!(bag.join("metadata.yaml").exists());
}

/// Two waypoints that bend the elbow to opposite sides (`COMPENSATE` stands where a `compensate`
/// section may go).
pub(crate) const ELBOW_FLIP: &str = "use stdlib::neo_arm3
world open { bounds: { min: [-5, -5, 0.2] m, max: [5, 5, 4] m } }
mission flip {
  robot: neo_arm3
  world: open
  waypoints {
    down: config { position: [0, 0, 1.5] m, arm: [-90, -30, -60] deg }
    up:   config { position: [1, 0, 1.5] m, arm: [-90, -30, 30] deg }
  }
  COMPENSATE
}
";

/// Two waypoints that bend the elbow to opposite sides: every path between them passes the arm's
/// stretched pose, so the pair gives up the singularity margin, and the build says so (AMC0708, at the
/// pair's waypoints, with what to change) — and still builds with the repair loop off (with it on, the
/// compensation through the stretched pose cannot be repaired: `flight_ready`).
#[test]
fn an_elbow_flip_between_waypoints_is_planned_without_the_margin_and_warned() {
    let dir = tempfile::tempdir().expect("tempdir");
    let file = dir.path().join("flip.mission");
    let text = ELBOW_FLIP.replace("COMPENSATE", "compensate { repair_iterations: 0 }");
    fs::write(&file, text).expect("write");
    let bag = dir.path().join("flip.bag");
    let (status, _, stderr) = amc(&["build", s(&file), "-o", s(&bag), "--no-cache", "--quiet"]);
    assert_eq!(status, 0, "{stderr}");
    let flat = stderr.split_whitespace().collect::<Vec<_>>().join(" ");
    assert!(flat.contains("AMC0708"), "{stderr}");
    assert!(flat.contains("the arm's singularity margin is not kept from `down` to `up`"), "{flat}");
    assert!(flat.contains("bend the arm to") && flat.contains("opposite sides"), "{flat}");
    assert!(flat.contains("to this waypoint") && flat.contains("from here"), "{flat}");
    assert!(bag.join("metadata.yaml").exists());
    let report = build(&file, &bag, &["--no-cache"]);
    assert_eq!(report["planner"][0]["margin_dropped"], "opposite_branches", "{report}");
}

/// A `clearance` constraint holds as flown: planned without the clearance margin, the labyrinth's flight
/// comes closer to a wall than its 5 cm (the body tracks the plan to a few millimetres), which the build
/// warns about (AMC0805) with the margin that covers it; with the mission's default margin the same
/// seed flies clear.
#[test]
fn a_flight_closer_than_its_clearance_warns_with_a_margin_that_works() {
    let (dir, bundled) = mission_copy("labyrinth");
    let plan_line =
        "  plan       { max_iterations: 2000, time_budget: 2 s, range: 0.5 m, goal_bias: 5 %, seed: 1 }";
    let no_margin = "  plan       { max_iterations: 2000, time_budget: 2 s, range: 0.5 m, goal_bias: 5 %, seed: 1, clearance_margin: 0 m }";
    let file = dir.path().join("no_margin.mission");
    rewrite_line(&bundled, plan_line, no_margin, &file);
    let bag = dir.path().join("l.bag");
    let (status, _, stderr) = amc(&["build", s(&file), "-o", s(&bag), "--no-cache", "--quiet"]);
    assert_eq!(status, 0, "a warning, not an error:\n{stderr}");
    let flat = stderr.split_whitespace().collect::<Vec<_>>().join(" ");
    assert!(flat.contains("AMC0805") && flat.contains("violates `clear_of_walls` by"), "{flat}");
    assert!(flat.contains("`plan { clearance_margin: 1 cm }`, now 0.0 cm"), "{flat}");
    let (status, _, stderr) = amc(&["build", s(&bundled), "-o", s(&bag), "--no-cache", "--quiet"]);
    assert_eq!(status, 0, "{stderr}");
    assert!(!stderr.contains("AMC0805"), "{stderr}");
}

/// A mission without a `clearance` constraint still flies clear of the obstacles: the planner keeps its
/// clearance margin from contact, so the flown body, a few millimetres off the plan, does not touch
/// them. The OMPL scene without its constraint builds on seeds 1 to 5; planned at contact
/// (`clearance_margin: 0 m`) the flown trajectory hits a wall on some of them and the build fails.
#[test]
fn without_a_clearance_constraint_the_flight_keeps_off_the_walls() {
    let (dir, bundled) = mission_copy("bench/labyrinth_sphere");
    let plan =
        "  plan { range: 0.5 m, goal_tolerance: 1 cm, max_iterations: 3000, time_budget: 2 s, seed: 0 }";
    let unconstrained = dir.path().join("unconstrained.mission");
    rewrite_line(&bundled, "  constraint margin: clearance >= 10 cm", "", &unconstrained);
    let at_contact = dir.path().join("at_contact.mission");
    let no_margin = plan.replace(" }", ", clearance_margin: 0 m }");
    rewrite_line(&unconstrained, plan, &no_margin, &at_contact);
    let bag = dir.path().join("s.bag");
    let mut collided = 0;
    for seed in ["1", "2", "3", "4", "5"] {
        let report = build(&unconstrained, &bag, &["--seed", seed, "--no-cache"]);
        assert!(report["min_clearance_m"].as_f64().is_some_and(|c| c > 0.0), "seed {seed}: {report}");
        let args = ["build", s(&at_contact), "-o", s(&bag), "--seed", seed, "--no-cache", "--quiet"];
        let (status, _, stderr) = amc(&args);
        if status != 0 {
            let flat = stderr.split_whitespace().collect::<Vec<_>>().join(" ");
            assert!(flat.contains("AMC0804") && flat.contains("collides"), "{stderr}");
            assert!(flat.contains("keeps 0.0 cm from the obstacles"), "the help says why: {flat}");
            assert!(flat.contains("`plan { clearance_margin: 3 cm }`"), "and what to change: {flat}");
            collided += 1;
        }
    }
    assert!(collided >= 1, "at contact some flight touches a wall");
}

/// A mission as a user first writes one: the stdlib aerial manipulator reaches for a shelf past a post,
/// with no `limits` section. A robot with an arm gets gentle default accelerations (0.5 m/s²), and the
/// mission builds on every seed (repaired by the loop); at the bare multirotor's defaults (1 m/s²) and
/// with the repair loop off the body tilts so far that the compensating arm swings its end-effector
/// link into the body, and the build fails (AMC0804); the loop repairs that too.
#[test]
fn a_first_aerial_manipulator_mission_builds_at_the_default_limits() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mission = r#"use stdlib::neo_arm3

world shop {
  bounds: { min: [-1, -3, 0.4] m, max: [6, 3, 2.5] m }
  obstacle shelf: box { center: [4, 0, 1.0] m, size: [0.4, 2, 2] m }
  obstacle post:  cylinder { center: [2, 0.2, 1.25] m, radius: 15 cm, length: 2.5 m }
}

mission pick {
  robot: neo_arm3
  world: shop
  waypoints {
    home:  config { position: [0, 0, 1.2] m, arm: [-90, -30, -60] deg }
    reach: end_effector { position: [3.7, 0.5, 1.3] m, pointing: +x }
    back:  config { position: [0, -1, 1.2] m, arm: [-90, -30, -60] deg }
  }
  constraint safe: clearance >= 5 cm during home..reach
}
"#;
    let file = dir.path().join("pick.mission");
    fs::write(&file, mission).expect("write");
    let bag = dir.path().join("pick.bag");
    for seed in ["1", "2", "3"] {
        build(&file, &bag, &["--seed", seed, "--no-cache"]);
    }
    let brisk = dir.path().join("brisk.mission");
    let limits = "  limits { acceleration: [1 m/s^2, 1 m/s^2, 0.5 m/s^2, 180 deg/s^2] }\n  constraint safe";
    let unrepaired = "  limits { acceleration: [1 m/s^2, 1 m/s^2, 0.5 m/s^2, 180 deg/s^2] }\n  compensate { repair_iterations: 0 }\n  constraint safe";
    rewrite_line(&file, "  constraint safe", unrepaired, &brisk);
    let (status, _, stderr) =
        amc(&["build", s(&brisk), "-o", s(&bag), "--seed", "1", "--no-cache", "--quiet"]);
    assert_eq!(status, EXIT_FAILURE, "{stderr}");
    let flat = stderr.split_whitespace().collect::<Vec<_>>().join(" ");
    assert!(flat.contains("AMC0804") && flat.contains("the body hits link 4"), "{flat}");
    // The repair loop, which slows the stretches where the arm swings beyond its servos, keeps it out
    // of the body too.
    rewrite_line(&file, "  constraint safe", limits, &brisk);
    let report = build(&brisk, &bag, &["--seed", "1", "--no-cache"]);
    assert!(!report["repair"].as_array().expect("repair").is_empty(), "{report}");
}

/// The stdlib arm probing a rock straight below it, among trees: the waypoint is placed with the elbow
/// bent (the planner's singularity margin), and the compensation holds the end effector exactly through
/// the whole flight. Placed as close to the previous waypoint as possible (`singularity_margin: 0 %`),
/// the elbow opens nearly straight, and while the body tilts after the probe the arm runs out of reach
/// (AMC0807) with joint velocities beyond the servos' (AMC0806).
#[test]
fn a_probe_straight_down_keeps_the_elbow_bent_and_is_compensated_exactly() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mission = |plan: &str| {
        format!(
            "use stdlib::neo_arm3
world forest {{
  bounds: {{ min: [-1, -3, 0.5] m, max: [9, 3, 2.5] m }}
  obstacle t1: cylinder {{ center: [1.5, 0.3, 1.5] m, radius: 20 cm, length: 3 m }}
  obstacle t2: cylinder {{ center: [3.0, -0.8, 1.5] m, radius: 25 cm, length: 3 m }}
  obstacle t4: cylinder {{ center: [5.5, -0.2, 1.5] m, radius: 30 cm, length: 3 m }}
  obstacle rock: sphere {{ center: [7.5, -1.0, 0.6] m, radius: 40 cm }}
}}
mission sample {{
  robot: neo_arm3
  world: forest
  waypoints {{
    start: config {{ position: [0, 0, 1.2] m, arm: [-90, -30, -60] deg }}
    probe: end_effector {{ position: [7.5, -1.0, 1.1] m, pointing: -z }}
    home:  config {{ position: [0, 0, 1.2] m, arm: [-90, -30, -60] deg }}
  }}
  {plan}
}}
"
        )
    };
    let run = |name: &str, plan: &str| -> (u8, String) {
        let file = dir.path().join(name);
        fs::write(&file, mission(plan)).expect("write");
        let bag = dir.path().join("f.bag");
        let (status, _, stderr) = amc(&["build", s(&file), "-o", s(&bag), "--no-cache", "--quiet"]);
        (status, stderr.split_whitespace().collect::<Vec<_>>().join(" "))
    };
    let (status, kept) = run("kept.mission", "");
    assert_eq!(status, 0, "{kept}");
    assert!(!kept.contains("AMC0807") && !kept.contains("needs velocity"), "{kept}");
    // (With the repair loop off: the stretched arm's swings are beyond its servos, AMC0806.)
    let (status, closest) =
        run("closest.mission", "plan { singularity_margin: 0 % }\n  compensate { repair_iterations: 0 }");
    assert_eq!(status, 0, "{closest}");
    assert!(closest.contains("AMC0807") && closest.contains("cannot be compensated exactly"), "{closest}");
}

/// The stdlib arm picking from a shelf past a post (as in
/// `a_first_aerial_manipulator_mission_builds_at_the_default_limits`), with `extra` lines before the
/// closing brace of the mission.
fn pick_mission(extra: &str) -> String {
    format!(
        r#"use stdlib::neo_arm3

world shop {{
  bounds: {{ min: [-1, -3, 0.4] m, max: [6, 3, 2.5] m }}
  obstacle shelf: box {{ center: [4, 0, 1.0] m, size: [0.4, 2, 2] m }}
  obstacle post:  cylinder {{ center: [2, 0.2, 1.25] m, radius: 15 cm, length: 2.5 m }}
}}

mission pick {{
  robot: neo_arm3
  world: shop
  waypoints {{
    home:  config {{ position: [0, 0, 1.2] m, arm: [-90, -30, -60] deg }}
    reach: end_effector {{ position: [3.7, 0.5, 1.3] m, pointing: +x }}
    back:  config {{ position: [0, -1, 1.2] m, arm: [-90, -30, -60] deg }}
  }}
  constraint safe: clearance >= 5 cm during home..reach
{extra}}}
"#
    )
}

#[test]
fn the_report_counts_and_lists_the_checks_warnings_with_their_spans() {
    let dir = tempfile::tempdir().expect("tempdir");
    let file = dir.path().join("pick.mission");
    // A height bound above the workspace can never bind: the checker warns (AMC0507).
    let text = pick_mission("  constraint canopy: body height <= 10 m\n");
    fs::write(&file, &text).expect("write");
    let report = build(&file, &dir.path().join("pick.bag"), &["--seed", "1", "--no-cache"]);
    let diagnostics = report["diagnostics"].as_array().unwrap_or_else(|| panic!("no diagnostics: {report}"));
    assert_eq!(report["warnings"].as_u64(), Some(diagnostics.len() as u64), "{report}");
    let d = diagnostics.iter().find(|d| d["code"] == "AMC0507").unwrap_or_else(|| panic!("{report}"));
    assert_eq!(d["severity"], "warning");
    assert!(d["message"].as_str().is_some_and(|m| !m.is_empty()), "{d}");
    assert_eq!(d["file"].as_str(), Some(s(&file)));
    let (start, end) =
        (d["start_byte"].as_u64().expect("start") as usize, d["end_byte"].as_u64().expect("end") as usize);
    let line = text[..start].matches('\n').count() + 1;
    assert_eq!(d["line"].as_u64(), Some(line as u64), "{d}");
    assert_eq!(
        d["column"].as_u64(),
        Some((start - text[..start].rfind('\n').map_or(0, |i| i + 1) + 1) as u64)
    );
    assert!(
        text[start..end].contains("canopy")
            || text[..end].lines().last().is_some_and(|l| l.contains("canopy")),
        "{d}"
    );
    // `--deny-warnings` refuses exactly these.
    let (status, stdout, _) = amc(&[
        "build",
        s(&file),
        "-o",
        s(&dir.path().join("denied.bag")),
        "--seed",
        "1",
        "--deny-warnings",
        "--report",
        "json",
        "--quiet",
    ]);
    assert_eq!(status, EXIT_FAILURE);
    let denied: Value = serde_json::from_str(&stdout).expect("json");
    assert_eq!(denied["warnings"], report["warnings"]);
}

#[test]
fn a_waypoint_kept_clear_only_within_the_checking_tolerance_names_the_tolerance() {
    let dir = tempfile::tempdir().expect("tempdir");
    let file = dir.path().join("pick.mission");
    let check = |constraint: &str| {
        let text = pick_mission("").replace("clearance >= 5 cm during home..reach", constraint);
        fs::write(&file, text).expect("write");
        let (status, _, stderr) = amc(&["check", s(&file)]);
        assert_eq!(status, EXIT_FAILURE, "{stderr}");
        stderr.split_whitespace().collect::<Vec<_>>().join(" ")
    };
    // How far `reach` is from the shelf, as the checker measures it.
    let far = check("clearance >= 100 m during home..reach");
    let at = far.find(" cm from `shelf`").unwrap_or_else(|| panic!("{far}"));
    let distance: f64 =
        far[..at].rsplit(' ').next().and_then(|d| d.parse().ok()).unwrap_or_else(|| panic!("{far}"));
    // Asking for half a millimetre less than that: kept, but by less than the 1 mm tolerance.
    let near = check(&format!("clearance >= {:.3} cm during home..reach", distance - 0.05));
    assert!(near.contains("AMC0505") && near.contains("1 mm checking tolerance"), "{near}");
    assert!(far.contains("AMC0505") && !far.contains("checking tolerance"), "{far}");
}

/// A UAV without an arm dashing round a corner at accelerations and a tilt close to what its rotors
/// can give: the flown body needs more than the plan leaves, the rotors saturate, and the build warns.
#[test]
fn rotors_saturating_in_flight_warn_with_the_time_and_the_tilt() {
    let bench =
        fs::read_to_string(workspace_root().join("missions/bench/labyrinth_sphere.mission")).expect("read");
    let robot = &bench[..bench.find("world labyrinth_scene").expect("world")];
    let mission = |limits: &str| {
        format!(
            "{robot}world open {{\n  bounds: {{ min: [-1, -1, 0.5] m, max: [12, 12, 4] m }}\n}}\n\nmission dash {{\n  \
             robot: sphere_robot\n  world: open\n  waypoints {{\n    start: config {{ position: [0, 0, 1.5] m }}\n    \
             turn:  config {{ position: [8, 0, 1.5] m }}\n    goal:  config {{ position: [8, 8, 1.5] m }}\n  }}\n  \
             {limits}\n}}\n"
        )
    };
    let dir = tempfile::tempdir().expect("tempdir");
    let file = dir.path().join("dash.mission");
    let hard = "limits { velocity: [6 m/s, 6 m/s, 2 m/s, 90 deg/s], acceleration: [8 m/s^2, 8 m/s^2, 4 m/s^2, \
                180 deg/s^2], max_tilt: 45 deg }";
    fs::write(&file, mission(hard)).expect("write");
    let report = build(&file, &dir.path().join("dash.bag"), &["--no-cache"]);
    let saturation = report["saturation_s"].as_f64().expect("saturation_s");
    // Longer than the attitude loop's time constant at the default gain, 1/√600 s.
    assert!(saturation > 1.0 / 600f64.sqrt(), "{report}");
    let d = report["diagnostics"]
        .as_array()
        .and_then(|ds| ds.iter().find(|d| d["code"] == "AMC0810"))
        .unwrap_or_else(|| panic!("no AMC0810: {report}"));
    let message = d["message"].as_str().expect("message");
    assert!(message.contains(&format!("saturate for {saturation:.2} s")), "{message}");
    assert!(message.contains("the longest t = ") && message.contains("° planned"), "{message}");
    // The flown tilt it names is at most the flight's largest.
    let flown: f64 = message
        .split("tilt reaches ")
        .nth(1)
        .and_then(|r| r.split('°').next())
        .and_then(|x| x.parse().ok())
        .unwrap_or_else(|| panic!("{message}"));
    let max_tilt = report["max_tilt_rad"].as_f64().expect("max_tilt_rad").to_degrees();
    assert!(flown > 30.0 && flown <= max_tilt + 0.05, "{flown}° of {max_tilt}°: {message}");
    let (status, text, _) = amc(&["explain", "AMC0810"]);
    assert!(status == 0 && text.contains("saturation_s"), "{text}");
    // At gentle limits the same dash keeps thrust to spare: no warning.
    fs::write(&file, mission("limits { acceleration: [1.5 m/s^2, 1.5 m/s^2, 1 m/s^2, 90 deg/s^2] }"))
        .expect("write");
    let gentle = build(&file, &dir.path().join("gentle.bag"), &["--no-cache"]);
    assert!(gentle["saturation_s"].as_f64() < Some(1.0 / 600f64.sqrt()), "{gentle}");
    assert!(
        gentle["diagnostics"].as_array().is_some_and(|ds| ds.iter().all(|d| d["code"] != "AMC0810")),
        "{gentle}"
    );
}

/// A side wind that holds the body farther off its reference than the arm can reach: the build fails
/// at the start, and says that the trim, not the timing, is the cause, with the wind and the offset.
#[test]
fn a_wind_the_arm_cannot_be_trimmed_for_names_the_wind_and_the_offset() {
    let dir = tempfile::tempdir().expect("tempdir");
    let file = dir.path().join("windy.mission");
    fs::write(&file, pick_mission("  simulate { disturbances { wind: [0, 5, 0] N } }\n")).expect("write");
    let (status, stdout, stderr) = amc(&[
        "build",
        s(&file),
        "-o",
        s(&dir.path().join("w.bag")),
        "--seed",
        "1",
        "--no-cache",
        "--quiet",
        "--report",
        "json",
    ]);
    assert_eq!(status, EXIT_FAILURE, "{stderr}");
    let report: Value = serde_json::from_str(&stdout).expect("json");
    let d = &report["diagnostics"][0];
    assert_eq!(d["code"], "AMC0811", "{report}");
    // The offset the position loop holds: F / (m·k_p), m the whole robot's mass.
    let checked = crate::sim_missions::check_file(&file);
    let m = &checked.mission;
    let mass = m.robot.uav.mass + m.robot.arm.as_ref().map_or(0.0, |a| a.links.iter().map(|l| l.mass).sum());
    let offset_cm = 5.0 / (mass * m.simulation.gains.position.y) * 1e2;
    let message = d["message"].as_str().expect("message");
    assert!(message.contains("the wind [0, 5, 0] N"), "{message}");
    assert!(message.contains(&format!("[0.0, {offset_cm:.1}, 0.0] cm")), "{offset_cm} cm: {message}");
    let help = d["help"].as_str().expect("help");
    assert!(help.contains("do not help") && help.contains("position"), "{help}");
    // Without the wind the same mission builds.
    fs::write(&file, pick_mission("")).expect("write");
    build(&file, &dir.path().join("calm.bag"), &["--seed", "1", "--no-cache"]);
}

/// Without `emit { bag }` and `-o`, the bag is `<stem>_bag` beside the mission: a directory that rosbags'
/// `AnyReader` (what `rosbags-convert` and scripts built on rosbags use) opens as a rosbag2 bag and reads
/// whole. The bundled missions name theirs the same way. Under the old `<stem>.bag` name, AnyReader
/// takes the path for a ROS 1 bag file and fails on the directory.
#[test]
fn the_default_output_is_a_bag_rosbags_anyreader_opens_as_rosbag2() {
    let (dir, file) = mission_copy("labyrinth");
    rewrite_line(&file, "  emit       { bag: \"labyrinth_bag\" }\n", "", &file);
    let (status, _, stderr) = amc(&["build", s(&file), "--quiet"]);
    assert_eq!(status, 0, "{stderr}");
    let bag = dir.path().join("labyrinth_bag");
    assert!(bag.join("metadata.yaml").is_file() && bag.join("labyrinth_bag_0.mcap").is_file());
    let opened = crate::bag::run_reader("open_anyreader.py", &bag);
    assert_eq!(opened["is_rosbag2"], true, "{opened}");
    assert!(opened["message_count"].as_u64() > Some(0), "{opened}");
    assert_eq!(opened["messages_read"], opened["message_count"], "{opened}");
    let topics = opened["topics"].as_array().expect("topics");
    assert!(topics.iter().any(|t| t == "/amc/uav/trajectory"), "{opened}");
    for name in MISSIONS {
        let text =
            fs::read_to_string(workspace_root().join(format!("missions/{name}.mission"))).expect("read");
        assert!(!text.contains(".bag\""), "{name}: an `emit {{ bag }}` ending in `.bag`");
    }
    // The same bag under a `.bag` name is what AnyReader cannot open.
    let old = dir.path().join("labyrinth.bag");
    fs::rename(&bag, &old).expect("rename");
    let output = std::process::Command::new(crate::bag::python())
        .arg(workspace_root().join("tests/python/open_anyreader.py"))
        .arg(&old)
        .output()
        .expect("run python");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success() && stderr.contains("Is a directory"), "{stderr}");
}

/// `emit { bag: "….bag" }` is a check-time warning (AMC0912) at the string, with the name to write instead;
/// the bag is still written there.
#[test]
fn an_emit_bag_ending_in_dot_bag_is_warned_about_with_a_fix() {
    let (dir, file) = mission_copy("labyrinth");
    rewrite_line(
        &file,
        "emit       { bag: \"labyrinth_bag\" }",
        "emit       { bag: \"out/lab.bag\" }",
        &file,
    );
    let (status, _, stderr) = amc(&["check", s(&file)]);
    assert_eq!(status, 0, "a warning, not an error: {stderr}");
    assert!(stderr.contains("AMC0912"), "{stderr}");
    assert!(stderr.contains("`out/lab.bag` ends in `.bag`"), "{stderr}");
    assert!(stderr.contains("write `bag: \"out/lab_bag\"`"), "{stderr}");
    assert!(stderr.contains("labyrinth.mission:"), "the warning points into the file: {stderr}");
    rewrite_line(&file, "emit       { bag: \"out/lab.bag\" }", "emit       { bag: \"out/lab_bag\" }", &file);
    let (status, _, stderr) = amc(&["check", s(&file)]);
    assert_eq!(status, 0, "{stderr}");
    assert!(!stderr.contains("AMC0912"), "{stderr}");
    drop(dir);
}
