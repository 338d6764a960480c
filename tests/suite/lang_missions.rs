//! The bundled missions and the standard library: every file checks without errors, and what they lower
//! to is what the paper and the reference fixtures say.

use amc_cli::check::FsLoader;
use amc_compiler::{CheckedMission, Severity};
use amc_runtime::base::math::{Vec3, body_pose_level};
use amc_runtime::base::model::{
    ConstraintKind, DhConvention, JointKind, RotorConfig, RotorFrame, Section, Setting, Shape, Spin, Subject,
    WaypointId,
};
use amc_runtime::body::kinematics::ee_in_world;
use amc_tests::{DYNAMICS_FIXTURE, load_fixture, nums, rows, workspace_root};

/// Every `.mission` file under `dir` (recursively), workspace-relative.
fn mission_files(dir: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut stack = vec![workspace_root().join(dir)];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).expect("dir").filter_map(|e| e.ok()) {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "mission") {
                let rel = p.strip_prefix(workspace_root()).expect("under root");
                out.push(rel.to_string_lossy().replace('\\', "/"));
            }
        }
    }
    out.sort();
    out
}

/// Checks a workspace-relative file with the real file-system loader (run from the workspace root).
fn check(rel: &str) -> amc_compiler::CheckOutput {
    let path = workspace_root().join(rel);
    amc_compiler::check_path(&path.to_string_lossy(), &FsLoader).expect("readable")
}

fn mission(rel: &str) -> CheckedMission {
    let out = check(rel);
    let rendered = amc_compiler::diagnostics::render(
        &out.diagnostics,
        &out.sources,
        amc_compiler::diagnostics::RenderStyle::Plain,
    );
    out.mission.unwrap_or_else(|| panic!("{rel} has no checked mission:\n{rendered}"))
}

#[test]
fn every_mission_and_stdlib_file_checks_without_errors() {
    let files: Vec<String> = mission_files("missions").into_iter().chain(mission_files("stdlib")).collect();
    assert!(files.len() >= 7, "{files:?}");
    for f in &files {
        let out = check(f);
        let errors: Vec<_> = out.diagnostics.iter().filter(|d| d.severity == Severity::Error).collect();
        assert!(errors.is_empty(), "{f}: {errors:#?}");
        if f.starts_with("missions/") {
            assert!(out.mission.is_some(), "{f} holds no mission");
            // Bundled missions are clean: not even warnings.
            assert!(out.diagnostics.is_empty(), "{f}: {:#?}", out.diagnostics);
        }
    }
}

#[test]
fn the_stdlib_robot_is_the_reference_model() {
    let fx = load_fixture(DYNAMICS_FIXTURE);
    let robot = amc_compiler::stdlib_robot("neo_arm3").expect("stdlib robot");
    assert_eq!(robot.uav.mass, fx["base"]["mass"].as_f64().unwrap());
    let diag = nums(&fx["base"]["inertia_diag"]);
    for (k, d) in diag.iter().enumerate() {
        assert_eq!(robot.uav.inertia[(k, k)], *d);
    }
    let arm = robot.arm.as_ref().expect("arm");
    assert_eq!(arm.convention, DhConvention::Standard);
    let mount = rows(&fx["mount_T_B_L0"]);
    let t = arm.mount.to_homogeneous();
    for i in 0..4 {
        for j in 0..4 {
            assert!(
                (t[(i, j)] - mount[i][j]).abs() < 1e-12,
                "mount ({i},{j}): {} vs {}",
                t[(i, j)],
                mount[i][j]
            );
        }
    }
    let fx_rows = fx["dh_rows"].as_array().unwrap();
    assert_eq!(arm.rows.len(), fx_rows.len());
    for (row, f) in arm.rows.iter().zip(fx_rows) {
        // Table I written as `pi/2 rad`, `3*pi/2 rad`, `0.4 m`: exactly the fixture's doubles.
        assert_eq!(row.theta_offset, f["theta_offset"].as_f64().unwrap());
        assert_eq!(row.d, f["d"].as_f64().unwrap());
        assert_eq!(row.alpha, f["alpha"].as_f64().unwrap());
        assert_eq!(row.a, f["a"].as_f64().unwrap());
        let kind = if f["joint"] == "fixed" { JointKind::Fixed } else { JointKind::Revolute };
        assert_eq!(row.joint, kind);
    }
    let fx_links = fx["links"].as_array().unwrap();
    assert_eq!(arm.links.len(), fx_links.len());
    for (link, f) in arm.links.iter().zip(fx_links) {
        assert!((link.mass - f["mass"].as_f64().unwrap()).abs() < 1e-15);
        let com = nums(&f["com"]);
        let inertia = nums(&f["inertia_diag_at_com"]);
        for k in 0..3 {
            assert!((link.com[k] - com[k]).abs() < 1e-15, "com {k}");
            assert!((link.inertia[(k, k)] - inertia[k]).abs() < 1e-18, "inertia {k}");
        }
    }
    assert_eq!(robot.arm_dof(), 3);
    // The NEO: a hexacopter in x layout, alternating spins, ω_max = 1047.2 rad/s.
    let r = &robot.uav.rotors;
    assert_eq!((r.config, r.frame), (RotorConfig::Hexa, RotorFrame::X));
    assert_eq!(r.spin, vec![Spin::Ccw, Spin::Cw, Spin::Ccw, Spin::Cw, Spin::Ccw, Spin::Cw]);
    assert!((r.max_thrust - 1.269e-5 * 1047.2f64.powi(2)).abs() < 1e-9);
    assert!((r.moment_per_thrust() - 0.016754).abs() < 1e-15);
    assert!((arm.joints[0].velocity - 46.0 * 2.0 * std::f64::consts::PI / 60.0).abs() < 1e-12, "46 rpm");
}

/// The end effector's world position at a waypoint (eq. 1 with a level body).
fn ee_at(m: &CheckedMission, config: &[f64]) -> Vec3 {
    let arm = m.mission.robot.arm.as_ref().expect("arm");
    let body = body_pose_level(config[0], config[1], config[2], config[3]);
    ee_in_world(&body, arm, &config[4..]).expect("fk").translation.vector
}

#[test]
fn end_effector_waypoints_are_solved_onto_their_targets() {
    for rel in ["missions/peg_in_hole.mission", "missions/labyrinth.mission", "missions/greenhouse.mission"] {
        let m = mission(rel);
        let arm = m.mission.robot.arm.clone().expect("arm");
        let mut solved = 0;
        for w in &m.mission.waypoints {
            assert_eq!(w.config.len(), 7, "{rel} {}", w.name);
            for (q, j) in w.config[4..].iter().zip(&arm.joints) {
                assert!(*q >= j.position[0] && *q <= j.position[1], "{rel} {} outside limits", w.name);
            }
            let Some(target) = &w.ee_target else { continue };
            solved += 1;
            let p = ee_at(&m, &w.config);
            assert!((p - target.position).norm() < 1e-6, "{rel} {}: {p} vs {}", w.name, target.position);
            if let Some(d) = target.pointing {
                let body = body_pose_level(w.config[0], w.config[1], w.config[2], w.config[3]);
                let z = ee_in_world(&body, &arm, &w.config[4..]).unwrap().rotation * Vec3::z();
                assert!((z - d).norm() < 1e-5, "{rel} {}: points along {z}", w.name);
            }
            let b = m.mission.world.bounds;
            assert!(b.contains(&Vec3::new(w.config[0], w.config[1], w.config[2])), "{rel} {}", w.name);
        }
        assert!(solved >= 2, "{rel}");
    }
}

#[test]
fn peg_in_hole_is_the_paper_experiment() {
    let m = mission("missions/peg_in_hole.mission");
    let tube = m.mission.world.obstacles.iter().find(|o| o.name == "tube").expect("tube");
    let Shape::Tube { inner_radius, outer_radius, half_height } = tube.shape else { panic!("not a tube") };
    assert!((2.0 * inner_radius - 0.07).abs() < 1e-12, "7 cm diameter");
    assert!(outer_radius > inner_radius && half_height > 0.0);
    // The tube's axis is +x, in front of the UAV at the end effector's height.
    let axis = tube.pose.rotation * Vec3::z();
    assert!((axis - Vec3::x()).norm() < 1e-12);
    let start = &m.mission.waypoints[0];
    assert!(tube.pose.translation.x > start.config[0] + 1.0);
    // The insertion span: the end effector inside the bore from `entry` to `inserted`.
    let c = m.mission.constraints.iter().find(|c| c.name == "in_tube").expect("in_tube");
    let span = c.span.expect("span");
    assert_eq!(m.mission.waypoints[span.from.0].name, "entry");
    assert_eq!(m.mission.waypoints[span.to.0].name, "inserted");
    let ConstraintKind::Inside { subject: Subject::EndEffector, region } = &c.kind else {
        panic!("{:?}", c.kind)
    };
    assert_eq!(region.name, "tube.bore");
    assert_eq!(region.shape, Shape::Cylinder { radius: inner_radius, half_height });
    for id in span.from.0..=span.to.0 {
        let p = ee_at(&m, &m.mission.waypoints[id].config);
        let local = region.pose.inverse_transform_point(&p.into());
        assert!(local.x.hypot(local.y) < inner_radius && local.z.abs() < half_height, "{p}");
    }
    // Settings as written, converted to SI.
    assert_eq!(m.mission.planner.max_iterations, 2_000);
    assert!((m.mission.planner.budget - 2.0).abs() < 1e-15);
    assert!((m.mission.limits.velocity[3] - 30f64.to_radians()).abs() < 1e-15);
    assert_eq!(m.mission.limits.velocity.len(), 7, "arm limits from the joints");
    assert!((m.mission.limits.max_tilt - 25f64.to_radians()).abs() < 1e-15);
    assert_eq!(m.mission.emit.bag.as_deref(), Some("peg_in_hole_bag"));
    assert!(m.bag_path().ends_with("missions/peg_in_hole_bag"), "{}", m.bag_path());
}

#[test]
fn the_labyrinth_blocks_the_straight_line() {
    let m = mission("missions/labyrinth.mission");
    let start = &m.mission.waypoints[0].config;
    let approach = &m.mission.waypoints[1].config;
    // Sample the straight body path: some point of it lies inside a wall (grown by the body radius).
    let walls: Vec<_> = m.mission.world.obstacles.iter().filter(|o| o.name.starts_with("wall")).collect();
    assert_eq!(walls.len(), 2);
    let hits_wall = |p: Vec3| {
        walls.iter().any(|w| {
            let Shape::Box { half_extents } = w.shape else { return false };
            let local = w.pose.inverse_transform_point(&p.into());
            (0..3).all(|k| local[k].abs() <= half_extents[k])
        })
    };
    let blocked = (0..=100).any(|i| {
        let s = i as f64 / 100.0;
        hits_wall(Vec3::new(
            start[0] + s * (approach[0] - start[0]),
            start[1] + s * (approach[1] - start[1]),
            start[2] + s * (approach[2] - start[2]),
        ))
    });
    assert!(blocked, "the straight line must collide with a wall");
    // The openings are wider than the robot (0.86 m across the rotors).
    let b = m.mission.world.bounds;
    for w in &walls {
        let Shape::Box { half_extents } = w.shape else { panic!() };
        let lo = w.pose.translation.y - half_extents.y;
        let hi = w.pose.translation.y + half_extents.y;
        let gap = (b.max.y - hi).max(lo - b.min.y);
        assert!(gap > 1.5, "{}: opening {gap} m", w.name);
        assert!(w.pose.translation.z + half_extents.z > b.max.z, "walls are taller than the workspace");
    }
}

#[test]
fn the_greenhouse_keeps_the_body_below_the_canopy() {
    let m = mission("missions/greenhouse.mission");
    let band = m.mission.constraints.iter().find_map(|c| match c.kind {
        ConstraintKind::BodyHeight { min, max } => Some((min, max)),
        _ => None,
    });
    let (_, max) = band.expect("body height constraint");
    let canopy = m.mission.world.obstacles.iter().find(|o| o.name == "canopy").expect("canopy");
    let Shape::Box { half_extents } = canopy.shape else { panic!() };
    let canopy_bottom = canopy.pose.translation.z - half_extents.z;
    assert!(max.expect("upper bound") < canopy_bottom);
    // The camera reaches into the rows: the end-effector targets lie beyond the body, in the rows.
    let plants = m
        .mission
        .world
        .obstacles
        .iter()
        .filter(|o| matches!(o.shape, Shape::Cylinder { radius, .. } if radius > 0.1))
        .count();
    assert_eq!(plants, 20);
    for w in m.mission.waypoints.iter().filter(|w| w.ee_target.is_some()) {
        let target = w.ee_target.as_ref().unwrap().position;
        assert!(
            target.y.abs() > 1.0 && w.config[1].abs() < 0.7,
            "{}: body in the aisle, camera in the row",
            w.name
        );
        assert!(w.config[2] <= max.unwrap());
    }
    // Its 3-joint arm holds the camera's position (a pose needs 6 joints), repaired where it swings.
    assert_eq!(m.mission.compensation.task, amc_runtime::base::model::CompensationTask::Position);
    assert_eq!(m.mission.compensation.repair_iterations, 6);
    assert_eq!(m.mission.emit.topic_prefix, "/specularia/amc");
}

#[test]
fn the_benchmark_mission_is_the_ompl_scene() {
    let scene: serde_json::Value = load_bench_scene();
    let m = mission("missions/bench/labyrinth_sphere.mission");
    assert!(m.mission.robot.arm.is_none());
    assert_eq!(m.mission.robot.control_dim(), 4);
    assert_eq!(
        m.mission.robot.uav.collision,
        amc_runtime::base::model::BodyShape::Sphere { radius: scene["robot_radius"].as_f64().unwrap() }
    );
    let low = nums(&scene["bounds"]["low"]);
    let high = nums(&scene["bounds"]["high"]);
    for k in 0..3 {
        assert_eq!(m.mission.world.bounds.min[k], low[k]);
        assert_eq!(m.mission.world.bounds.max[k], high[k]);
    }
    let obstacles = scene["obstacles"].as_array().unwrap();
    assert_eq!(m.mission.world.obstacles.len(), obstacles.len());
    for (o, f) in m.mission.world.obstacles.iter().zip(obstacles) {
        assert_eq!(o.name, f["name"].as_str().unwrap());
        let c = nums(&f["center"]);
        let h = nums(&f["half_extents"]);
        let Shape::Box { half_extents } = o.shape else { panic!() };
        for k in 0..3 {
            assert!((o.pose.translation.vector[k] - c[k]).abs() < 1e-15);
            assert!((half_extents[k] - h[k]).abs() < 1e-15);
        }
    }
    let start = nums(&scene["start"]);
    let goal = nums(&scene["goal"]);
    assert_eq!(&m.mission.waypoints[0].config[..3], &start[..]);
    assert_eq!(&m.mission.waypoints[1].config[..3], &goal[..]);
    assert_eq!(m.mission.planner.range, scene["range"].as_f64().unwrap());
    assert_eq!(m.mission.planner.goal_tolerance, scene["goal_tolerance"].as_f64().unwrap());
}

fn load_bench_scene() -> serde_json::Value {
    let path = amc_tests::bench_scene_path();
    let text =
        std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    serde_json::from_str(&text).expect("json")
}

#[test]
fn spans_point_back_into_the_mission() {
    let out = check("missions/peg_in_hole.mission");
    let m = out.mission.as_ref().expect("mission");
    let text = |s: amc_compiler::Span| -> String {
        out.sources.get(s.file).and_then(|f| f.text.get(s.start..s.end)).unwrap_or("").to_string()
    };
    let names: Vec<String> =
        (0..m.mission.waypoints.len()).map(|i| text(m.spans.waypoint(WaypointId(i)).unwrap().name)).collect();
    assert_eq!(names, vec!["start", "approach", "entry", "inserted"]);
    assert!(text(m.spans.waypoint(WaypointId(1)).unwrap().whole).starts_with("approach: end_effector"));
    let tube = m.mission.world.obstacles.iter().position(|o| o.name == "tube").unwrap();
    assert_eq!(text(m.spans.obstacle(amc_runtime::base::model::ObstacleId(tube)).unwrap().name), "tube");
    assert_eq!(text(m.spans.constraint(amc_runtime::base::model::ConstraintId(0)).unwrap().name), "in_tube");
    assert_eq!(text(m.spans.setting(Setting::PlanMaxIterations)), "max_iterations: 2000");
    // A setting left at its default points at its section; a missing section at the mission's name.
    assert!(text(m.spans.setting(Setting::PlanGoalBias)).starts_with("plan"));
    assert_eq!(
        m.spans.setting(Setting::EmitTopicPrefix),
        m.spans.section(Section::Emit).expect("emit section")
    );
    assert_eq!(text(m.spans.setting(Setting::DisturbancesWind)), "peg_in_hole");
    // Joints point into the stdlib file.
    let q2 = m.spans.joint(1).expect("joint span");
    assert_eq!(out.sources.get(q2.name.file).unwrap().name, "stdlib/paper_arm_3dof.mission");
    assert_eq!(text(q2.name), "q2");
}

#[test]
fn the_bundled_missions_are_planned_and_timed_within_their_limits() {
    use amc_runtime::stages::planning::{PlanOptions, plan};
    for rel in [
        "missions/peg_in_hole.mission",
        "missions/labyrinth.mission",
        "missions/greenhouse.mission",
        "missions/bench/labyrinth_sphere.mission",
    ] {
        let m = mission(rel);
        let path = plan(&m.mission, &PlanOptions::default()).unwrap_or_else(|e| panic!("{rel}: {e}"));
        let searched = path.pairs.iter().filter(|p| !p.straight).count();
        assert_eq!(path.waypoint_indices.len(), m.mission.waypoints.len(), "{rel}");
        // The path ends on the last waypoint (yaw is continuous along the path, so compare it mod 2π).
        let (end, goal) =
            (path.points.last().expect("points"), &m.mission.waypoints.last().expect("goal").config);
        for k in 0..goal.len() {
            let d = if k == 3 {
                amc_runtime::base::math::angle_difference(end[k], goal[k])
            } else {
                end[k] - goal[k]
            };
            assert!(d.abs() < 1e-9, "{rel}: coordinate {k}: {} vs {}", end[k], goal[k]);
        }
        match rel {
            // The insertion experiment has no obstacle in the way: the paper's straight segments.
            "missions/peg_in_hole.mission" => assert_eq!(searched, 0, "{rel}"),
            // The labyrinths block the straight line.
            _ if rel.contains("labyrinth") => assert!(searched >= 1, "{rel}"),
            _ => {}
        }
        timed_within_limits(rel, &m.mission, &path);
    }
}

/// The timed path meets the axes' velocity and acceleration limits and the tilt limit at every sample,
/// between TOPP-RA's gridpoints too (to the 0.1 % the grid refinement allows).
fn timed_within_limits(
    rel: &str,
    m: &amc_runtime::base::model::Mission,
    path: &amc_runtime::stages::planning::PlannedPath,
) {
    let timed = amc_runtime::pipeline::time_path(m, path).unwrap_or_else(|e| panic!("{rel}: {e}"));
    let samples = &timed.samples;
    assert!(timed.gridpoints >= m.trajectory.gridpoints, "{rel}");
    let over = |value: f64, limit: f64| value.abs() / limit - 1.0;
    let mut worst = (0.0_f64, String::new());
    for (k, (qd, qdd)) in samples.qd.iter().zip(&samples.qdd).enumerate() {
        let t = samples.t[k];
        for axis in 0..qd.len() {
            for (what, excess) in [
                ("velocity", over(qd[axis], m.limits.velocity[axis])),
                ("acceleration", over(qdd[axis], m.limits.acceleration[axis])),
            ] {
                if excess > worst.0 {
                    worst = (excess, format!("{what} of axis {axis} at t = {t:.2} s"));
                }
            }
        }
        let tilt = qdd[0].hypot(qdd[1]).atan2(qdd[2] + amc_runtime::body::dynamics::GRAVITY);
        if over(tilt, m.limits.max_tilt) > worst.0 {
            worst = (over(tilt, m.limits.max_tilt), format!("tilt at t = {t:.2} s"));
        }
    }
    assert!(worst.0 <= 1e-3, "{rel}: the {} exceeds its limit by {:.2} %", worst.1, worst.0 * 100.0);
}

/// Blended corners let the labyrinth flight keep its speed through the turns: TOPP-RA slows to
/// `√(a·r)` at a corner, and a kept corner turns on the few centimetres the spline gives it.
#[test]
fn blended_corners_shorten_the_labyrinth_flight() {
    use amc_runtime::stages::planning::{PlanOptions, plan};
    let m = mission("missions/labyrinth.mission").mission;
    let mut kept = m.clone();
    kept.planner.corner_blend = 0.0;
    let duration = |m: &amc_runtime::base::model::Mission| {
        let path = plan(m, &PlanOptions::default()).expect("planned");
        let blended: usize = path.pairs.iter().map(|p| p.corners.blended).sum();
        (amc_runtime::pipeline::time_path(m, &path).expect("timed").duration(), blended)
    };
    let ((with_blends, blended), (with_corners, none)) = (duration(&m), duration(&kept));
    assert!(blended >= 3 && none == 0, "{blended} corners blended");
    assert!(with_blends < 0.9 * with_corners, "{with_blends:.2} s with blends, {with_corners:.2} s without");
}

/// An end-effector waypoint whose target leaves the arm a choice is placed where the arm keeps the
/// planner's singularity margin: pointing straight down, the paper's arm can bend its elbow or stretch
/// it, and the solution closest to the previous waypoint (`[-90, -30, -60]°`) opens the elbow to
/// `[-90, 15, -15]°`, where σ is a quarter of the arm's best; with the margin the arm keeps at least 40 %.
/// A mission that sets `singularity_margin: 0 %` gets the closest solution. Either way the end effector
/// lands on the target.
#[test]
fn end_effector_waypoints_keep_the_singularity_margin_where_the_target_allows() {
    use amc_runtime::stages::planning::dexterity::Dexterity;
    let text = |plan: &str| {
        format!(
            "use stdlib::neo_arm3
world w {{ bounds: {{ min: [-1, -3, 0.4] m, max: [9, 3, 2.5] m }} }}
mission m {{
  robot: neo_arm3
  world: w
  waypoints {{
    start: config {{ position: [0, 0, 1.2] m, arm: [-90, -30, -60] deg }}
    probe: end_effector {{ position: [7.5, -1.0, 1.1] m, pointing: -z }}
  }}
  {plan}
}}
"
        )
    };
    let placed = |plan: &str| -> (CheckedMission, f64) {
        let bytes = text(plan).into_bytes();
        let mut loader = amc_compiler::MemoryLoader::new();
        loader.insert("m.mission", bytes.clone());
        let out = amc_compiler::check("m.mission", &bytes, &loader);
        let checked = out.mission.expect("checks");
        let dexterity = Dexterity::of_robot_alone(&checked.mission.robot).expect("an arm");
        let mut columns = vec![amc_runtime::base::math::Vec6::zeros(); dexterity.dof()];
        let sigma =
            dexterity.sigma(&checked.mission.waypoints[1].config[4..], &mut columns) / dexterity.best();
        (checked, sigma)
    };
    let (kept, kept_sigma) = placed("");
    let (closest, closest_sigma) = placed("plan { singularity_margin: 0 % }");
    assert!(kept_sigma >= 0.4 - 1e-9, "σ/σ* = {kept_sigma}");
    assert!(closest_sigma < 0.3, "the closest solution opens the elbow: σ/σ* = {closest_sigma}");
    for m in [&kept, &closest] {
        let ee = ee_at(m, &m.mission.waypoints[1].config);
        assert!((ee - Vec3::new(7.5, -1.0, 1.1)).norm() < 1e-6, "{ee:?}");
    }
}
