//! Every construct of the mission language, checked and lowered from in-memory files: units and
//! arithmetic, robots, worlds (including meshes), constraints, waypoints, settings, imports.

use std::f64::consts::PI;

use amc_compiler::{CheckOutput, CheckedMission, MemoryLoader, check};
use amc_runtime::base::math::Vec3;
use amc_runtime::base::model::{
    AttitudeSource, BodyShape, CompensationTask, ConstraintKind, DhConvention, Discretization, JointKind,
    RotorConfig, RotorFrame, Shape, SplineBc, Subject,
};

/// Checks `files[0]` with every file in an in-memory loader.
fn run(files: &[(&str, &[u8])]) -> CheckOutput {
    let mut loader = MemoryLoader::new();
    for (name, text) in files {
        loader.insert(name, text.to_vec());
    }
    let (name, text) = files[0];
    check(name, text, &loader)
}

fn rendered(out: &CheckOutput) -> String {
    amc_compiler::diagnostics::render(
        &out.diagnostics,
        &out.sources,
        amc_compiler::diagnostics::RenderStyle::Plain,
    )
}

fn ok(text: &str) -> CheckedMission {
    let out = run(&[("m/test.mission", text.as_bytes())]);
    assert!(out.diagnostics.is_empty(), "{}", rendered(&out));
    out.mission.expect("mission")
}

fn codes(text: &str) -> Vec<&'static str> {
    run(&[("m/test.mission", text.as_bytes())]).diagnostics.iter().map(|d| d.code.code).collect()
}

/// A plain quadrotor and a small world, for missions that exercise other things.
const QUAD: &str = r#"
uav quad {
  mass: 1.5 kg
  inertia: [0.03, 0.03, 0.05] kg*m^2
  collision: box { size: [0.5, 0.5, 0.1] m }
  rotors {
    layout: quad_plus
    arm_length: 22 cm
    thrust_coefficient: 8.5e-6 N*s^2/rad^2
    moment_coefficient: 1.4e-7 N*m*s^2/rad^2
    max_thrust: 8 N
  }
}
robot quad_robot { uav: quad }
world room { bounds: { min: [-2, -2, 0] m, max: [2, 2, 3] m } }
"#;

fn quad_mission(body: &str) -> String {
    format!(
        "{QUAD}\nmission t {{\n  robot: quad_robot\n  world: room\n  waypoints {{\n    a: config {{ position: [0, 0, 1] m }}\n    b: config {{ position: [1, 0, 1] m, yaw: 90 deg }}\n  }}\n{body}\n}}\n"
    )
}

/// The value of constant expressions, via a config waypoint's x coordinate (a length).
fn length_of(expr: &str) -> f64 {
    let m = ok(&quad_mission("").replace(
        "a: config { position: [0, 0, 1] m }",
        &format!("a: config {{ position: [{expr}, 0, 1 m] }}"),
    ));
    m.mission.waypoints[0].config[0]
}

/// A direction is normalised whatever its scale: huge entries do not overflow to a "zero length".
#[test]
fn directions_of_any_scale_are_normalised() {
    let text = QUAD.replace(
        "world room { bounds: { min: [-2, -2, 0] m, max: [2, 2, 3] m } }",
        "world room {\n  bounds: { min: [-2, -2, 0] m, max: [2, 2, 3] m }\n  obstacle pipe: cylinder { center: [1, 1.5, 1] m, axis: [1e300, 1e300, 0], radius: 5 cm, length: 1 m }\n}",
    );
    let m = ok(&format!(
        "{text}\nmission t {{\n  robot: quad_robot\n  world: room\n  waypoints {{\n    a: config {{ position: [0, 0, 1] m }}\n    b: config {{ position: [1, 0, 1] m }}\n  }}\n}}\n"
    ));
    let axis = m.mission.world.obstacles[0].pose.rotation * amc_runtime::base::math::Vec3::z();
    let diagonal = std::f64::consts::FRAC_1_SQRT_2;
    assert!((axis - amc_runtime::base::math::Vec3::new(diagonal, diagonal, 0.0)).norm() < 1e-12, "{axis}");
}

#[test]
fn units_convert_to_si() {
    assert_eq!(length_of("1.5 m"), 1.5);
    assert!((length_of("12 cm") - 0.12).abs() < 1e-15);
    assert!((length_of("3 mm") - 0.003).abs() < 1e-15);
    assert!((length_of("1 m + 20 cm - 5 mm") - 1.195).abs() < 1e-15);
    assert!((length_of("(2 m/s) * 500 ms") - 1.0).abs() < 1e-15, "velocity × time");
    assert!((length_of("9.81 m/s^2 * (100 ms)^2") - 0.0981).abs() < 1e-15, "powers of quantities");
    assert!((length_of("-(-2 m)") - 2.0).abs() < 1e-15);
    assert!((length_of("1_000 mm") - 1.0).abs() < 1e-15);
    assert!((length_of("4 N / (2 kg) * 1 s^2") - 2.0).abs() < 1e-15, "N = kg*m/s^2");
    assert!((length_of("0.5 m * 50 %") - 0.25).abs() < 1e-15, "% is a hundredth");
    assert!((length_of("1 m / 2") - 0.5).abs() < 1e-15);
    assert!((length_of("3 m * 2 Hz * 0.25 s") - 1.5).abs() < 1e-15, "Hz = 1/s");
}

#[test]
fn angles_times_and_rates_convert_to_si() {
    let m = ok(&quad_mission(
        "  limits { velocity: [2 m/s, 2 m/s, 1 m/s, 3*pi/4 rad/s], acceleration: [1 m/s^2, 1 m/s^2, 1 m/s^2, 180 deg/s^2], max_tilt: pi/6 rad }\n  plan { time_budget: 2 min }\n  simulate { dynamics_rate: 2 kHz }\n  trajectory { sample_rate: 0.1 kHz }",
    ));
    assert!((m.mission.limits.velocity[3] - 0.75 * PI).abs() < 1e-15);
    assert!((m.mission.limits.acceleration[3] - PI).abs() < 1e-15);
    assert!((m.mission.limits.max_tilt - PI / 6.0).abs() < 1e-15);
    assert!((m.mission.waypoints[1].config[3] - PI / 2.0).abs() < 1e-15, "90 deg");
    assert_eq!(m.mission.planner.budget, 120.0);
    assert_eq!(m.mission.simulation.dynamics_rate, 2000.0);
    assert_eq!(m.mission.trajectory.sample_rate, 100.0);
    assert_eq!(m.mission.simulation.controller_rate, 100.0, "the controller runs at the sample rate");
}

#[test]
fn defaults_fill_every_setting() {
    let m = ok(&quad_mission(""));
    let d = &m.mission;
    assert_eq!(d.planner, amc_runtime::base::model::PlannerSettings::default());
    assert_eq!(d.trajectory, amc_runtime::base::model::TrajectorySettings::default());
    assert_eq!(d.simulation, amc_runtime::base::model::SimulationSettings::default());
    assert_eq!(d.compensation, amc_runtime::base::model::CompensationSettings::default());
    assert_eq!(d.emit, amc_runtime::base::model::EmitSettings::default());
    assert_eq!(d.limits.velocity, vec![1.0, 1.0, 0.5, PI / 2.0]);
    assert_eq!(d.limits.acceleration, vec![1.0, 1.0, 0.5, PI]);
    assert!((d.limits.max_tilt - PI / 6.0).abs() < 1e-15);
    // A robot with an arm: gentler body accelerations, then the joints' own limits.
    let arm = ok(r#"use stdlib::neo_arm3
world room { bounds: { min: [-2, -2, 0.3] m, max: [3, 2, 3] m } }
mission t {
  robot: neo_arm3
  world: room
  waypoints {
    a: config { position: [0, 0, 1.2] m, arm: [-90, -30, -60] deg }
    b: config { position: [1, 0, 1.2] m, arm: [-90, -30, -60] deg }
  }
}
"#);
    let joint = 600f64.to_radians();
    assert_eq!(arm.mission.limits.acceleration[..4], [0.5, 0.5, 0.3, PI]);
    assert!(arm.mission.limits.acceleration[4..].iter().all(|a| (a - joint).abs() < 1e-12));
    assert!(d.constraints.is_empty());
    assert_eq!(m.bag_path(), "m/test_bag");
}

#[test]
fn every_setting_is_read() {
    let m = ok(&quad_mission(
        r#"
  plan { time_budget: 50 ms, max_iterations: 1234, range: 30 cm, goal_bias: 10 %, seed: 42, goal_tolerance: 5 mm,
         singularity_margin: 25 %, clearance_margin: 2 cm, corner_blend: 20 cm }
  trajectory { gridpoints: 800, sample_rate: 200 Hz, discretization: collocation, spline: clamped }
  simulate {
    controller_rate: 200 Hz
    dynamics_rate: 2 kHz
    integrator: rk4
    gains {
      position: [5, 5, 7] 1/s^2
      velocity: [3, 3, 4] 1/s
      attitude: [100, 100, 30] 1/s^2
      angular_rate: [15, 15, 8] s^-1
      joint_kp: 400 1/s^2
      joint_kd: 40 1/s
    }
    disturbances {
      wind: [1, 0, 0] N
      gust: { force: [0, 2, 0] N, start: 2 s, duration: 500 ms }
      mass_error: 10 %
      inertia_error: -5 %
    }
    attitude: model
  }
  compensate { task: pose, max_iterations: 6, tolerance: 0.05 mm, enabled: false }
  emit { bag: "out/run_bag", topic_prefix: "/uav1/amc", ros2: true }
"#,
    ));
    let s = &m.mission;
    assert_eq!((s.planner.budget, s.planner.max_iterations, s.planner.range), (0.05, 1234, 0.3));
    assert_eq!((s.planner.goal_bias, s.planner.seed, s.planner.goal_tolerance), (0.1, 42, 0.005));
    assert_eq!((s.planner.singularity_margin, s.planner.clearance_margin), (0.25, 0.02));
    assert_eq!(s.planner.corner_blend, 0.2);
    assert_eq!(s.trajectory.gridpoints, 800);
    assert_eq!(s.trajectory.discretization, Discretization::Collocation);
    assert_eq!(s.trajectory.spline_bc, SplineBc::Clamped);
    assert_eq!((s.simulation.controller_rate, s.simulation.dynamics_rate), (200.0, 2000.0));
    assert_eq!(s.simulation.integrator, amc_runtime::base::model::Integrator::Rk4);
    {
        use amc_runtime::base::model::Integrator;
        let default = ok(&quad_mission("")).mission.simulation.integrator;
        assert_eq!(default, Integrator::PredictedMidpoint, "the default");
        for (word, integrator) in [("midpoint", Integrator::Midpoint), ("predicted_midpoint", default)] {
            let m = ok(&quad_mission(&format!("  simulate {{ integrator: {word} }}")));
            assert_eq!(m.mission.simulation.integrator, integrator, "{word}");
        }
    }
    assert_eq!(
        codes(&quad_mission("  simulate { integrator: euler }")),
        ["AMC0214"],
        "an integrator that is not offered"
    );
    let g = &s.simulation.gains;
    assert_eq!((g.position, g.velocity), (Vec3::new(5.0, 5.0, 7.0), Vec3::new(3.0, 3.0, 4.0)));
    assert_eq!((g.attitude, g.angular_rate), (Vec3::new(100.0, 100.0, 30.0), Vec3::new(15.0, 15.0, 8.0)));
    assert_eq!((g.joint_kp, g.joint_kd), (400.0, 40.0));
    let d = &s.simulation.disturbances;
    assert_eq!((d.wind_force, d.gust_force), (Vec3::new(1.0, 0.0, 0.0), Vec3::new(0.0, 2.0, 0.0)));
    assert_eq!((d.gust_start, d.gust_duration), (2.0, 0.5));
    assert!((d.mass_error - 0.1).abs() < 1e-15 && (d.inertia_error + 0.05).abs() < 1e-15);
    assert_eq!(s.simulation.attitude_source, AttitudeSource::Model);
    assert_eq!(s.compensation.task, CompensationTask::Pose { position_weight: 1.0, orientation_weight: 0.4 });
    assert_eq!((s.compensation.max_iterations, s.compensation.enabled), (6, false));
    assert!((s.compensation.tolerance - 5e-5).abs() < 1e-18);
    assert_eq!(
        (s.emit.bag.as_deref(), s.emit.topic_prefix.as_str(), s.emit.ros2),
        (Some("out/run_bag"), "/uav1/amc", true)
    );
    assert_eq!(m.bag_path(), "m/out/run_bag");
}

#[test]
fn recorded_attitude_is_loaded_relative_to_the_mission() {
    let text = quad_mission("  simulate { attitude: recorded { file: \"data/flight.csv\" } }");
    let out = run(&[
        ("m/test.mission", text.as_bytes()),
        ("m/data/flight.csv", b"time,roll,pitch\n0.0,0.0,0.0\n0.5,0.01,-0.02\n1.0,0.02,-0.01\n"),
    ]);
    assert!(out.diagnostics.is_empty(), "{}", rendered(&out));
    let m = out.mission.expect("mission");
    let AttitudeSource::Recorded { t, roll, pitch } = &m.mission.simulation.attitude_source else { panic!() };
    assert_eq!((t.len(), t[2], roll[1], pitch[1]), (3, 1.0, 0.01, -0.02));
}

#[test]
fn robots_uavs_and_arms() {
    let text = r#"
uav hex {
  mass: 2 kg
  inertia: [0.02, 0.03, 0.045, 0.001, 0, -0.002] kg*m^2
  collision: cylinder { radius: 40 cm, length: 12 cm }
  rotors { layout: octo_x, arm_length: 30 cm, thrust_coefficient: 1e-5 N*s^2/rad^2, moment_coefficient: 1.6e-7 N*m*s^2/rad^2, max_thrust: 6 N }
}
arm slider {
  mount: { position: [0, 0, -5] cm, axis: -z }
  dh modified {
    //  theta     d        alpha      a        joint
    | 0        | 10 cm  | 0        | 0      | prismatic z1 |
    | pi/2 rad | 0      | -90 deg  | 5 cm   | revolute q2  |
    | 0        | 0.2 m  | 0        | 0      | fixed        |
  }
  joint z1 { position: [0, 30] cm, velocity: 0.2 m/s, acceleration: 1 m/s^2, torque: 20 N }
  joint q2 { position: [-pi/2, pi/2] rad, velocity: 2 rad/s, acceleration: 5 rad/s^2, torque: 2 N*m }
  link 1 { mass: 0.2 kg, com: [0, 0, -2] cm, inertia: [1e-4, 1e-4, 2e-5] kg*m^2, radius: 2 cm }
  link 2 { mass: 0, inertia: [0, 0, 0] kg*m^2, radius: 0 }
  link 3 { mass: 50 g, inertia: [1e-5, 1e-5, 1e-6] kg*m^2, radius: 1 cm }
}
robot hex_slider { uav: hex, arm: slider }
"#;
    let out = run(&[("lib.mission", text.as_bytes())]);
    assert!(out.diagnostics.is_empty(), "{}", rendered(&out));
    assert!(out.mission.is_none(), "a library file yields no mission");
    let lib = out.library;
    assert_eq!((lib.uavs.len(), lib.arms.len(), lib.robots.len()), (1, 1, 1));
    let r = &lib.robots[0];
    assert_eq!((r.uav.rotors.config, r.uav.rotors.frame), (RotorConfig::Octo, RotorFrame::X));
    assert_eq!(r.uav.rotors.spin.len(), 8, "default spins alternate");
    assert_eq!(r.uav.collision, BodyShape::Cylinder { radius: 0.4, half_height: 0.06 });
    assert_eq!((r.uav.inertia[(0, 1)], r.uav.inertia[(1, 0)], r.uav.inertia[(1, 2)]), (0.001, 0.001, -0.002));
    let arm = r.arm.as_ref().unwrap();
    assert_eq!(arm.convention, DhConvention::Modified);
    assert_eq!(
        arm.rows.iter().map(|r| r.joint).collect::<Vec<_>>(),
        vec![JointKind::Prismatic, JointKind::Revolute, JointKind::Fixed]
    );
    assert!((arm.rows[1].alpha + PI / 2.0).abs() < 1e-15 && (arm.rows[0].d - 0.1).abs() < 1e-15);
    assert_eq!(arm.joints[0].position, [0.0, 0.3]);
    assert_eq!(arm.joints[0].torque, 20.0);
    assert_eq!(r.control_dim(), 6);
    // `axis: -z` flips the base: L0's z axis points down.
    assert!((arm.mount.rotation * Vec3::z() + Vec3::z()).norm() < 1e-12);
    assert!((arm.mount.translation.z + 0.05).abs() < 1e-15);
    assert_eq!(arm.links[1].mass, 0.0);
    // A prismatic joint's limits are lengths: degrees are refused.
    let wrong = text.replace("position: [0, 30] cm", "position: [0, 30] deg");
    assert!(run(&[("lib.mission", wrong.as_bytes())]).diagnostics.iter().any(|d| d.code.code == "AMC0302"));
}

fn binary_stl(tris: &[[[f32; 3]; 3]]) -> Vec<u8> {
    let mut out = vec![0u8; 80];
    out.extend((tris.len() as u32).to_le_bytes());
    for t in tris {
        out.extend([0u8; 12]);
        for v in t {
            for c in v {
                out.extend(c.to_le_bytes());
            }
        }
        out.extend([0u8; 2]);
    }
    out
}

#[test]
fn worlds_with_every_shape_and_regions() {
    let text = format!(
        r#"{}
world all_shapes {{
  bounds: {{ min: [-5, -5, 0] m, max: [5, 5, 3] m }}
  obstacle crate: box {{ center: [1, 1, 0.5] m, size: [1, 0.5, 1] m, rpy: [0, 0, 45] deg }}
  obstacle ball: sphere {{ center: [-1, 1, 1] m, radius: 25 cm }}
  obstacle pole: cylinder {{ center: [0, -2, 1.5] m, radius: 5 cm, length: 3 m }}
  obstacle pipe: tube {{ center: [2, -2, 1] m, axis: [1, 1, 0], inner_radius: 10 cm, outer_radius: 12 cm, length: 1 m }}
  obstacle rock: mesh {{ file: "meshes/rock.stl", position: [-2, -2, 0] m, scale: 1 mm }}
  obstacle tent: mesh {{ file: "meshes/tent.obj", rpy: [0, 0, 90] deg }}
  region keep_out: sphere {{ center: [0, 2, 1] m, radius: 30 cm }}
  region corridor: box {{ center: [0, 0, 1] m, size: [4, 1, 1.5] m }}
  region column: cylinder {{ center: [-3, 0, 1] m, radius: 50 cm, length: 2 m }}
}}
mission t {{
  robot: quad_robot
  world: all_shapes
  waypoints {{
    a: config {{ position: [0, 0, 1] m }}
    b: config {{ position: [1, -0.3, 1.2] m }}
  }}
  constraint stay: body inside corridor
  constraint avoid: body outside keep_out during a..b
  constraint away: body outside column
  constraint height: body height >= 0.5 m
  constraint below: body height <= 2 m
  constraint clear: clearance >= 10 cm during a..b
}}
"#,
        QUAD.replace("world room { bounds: { min: [-2, -2, 0] m, max: [2, 2, 3] m } }", "")
    );
    let stl = binary_stl(&[
        [[0.0, 0.0, 0.0], [1000.0, 0.0, 0.0], [0.0, 1000.0, 0.0]],
        [[0.0, 0.0, 0.0], [0.0, 1000.0, 0.0], [0.0, 0.0, 500.0]],
    ]);
    let obj =
        b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0.5 0.5 1\nf 1 2 5\nf 2 3 5\nf 3 4 5\nf 4 1 5\nf 1 2 3 4\n";
    let out = run(&[("w.mission", text.as_bytes()), ("meshes/rock.stl", &stl), ("meshes/tent.obj", obj)]);
    assert!(out.diagnostics.is_empty(), "{}", rendered(&out));
    let m = out.mission.expect("mission").mission;
    let o = |name: &str| m.world.obstacles.iter().find(|o| o.name == name).expect(name).clone();
    assert_eq!(o("crate").shape, Shape::Box { half_extents: Vec3::new(0.5, 0.25, 0.5) });
    assert!((o("crate").pose.rotation.euler_angles().2 - PI / 4.0).abs() < 1e-12);
    assert_eq!(o("ball").shape, Shape::Sphere { radius: 0.25 });
    assert_eq!(o("pole").shape, Shape::Cylinder { radius: 0.05, half_height: 1.5 });
    let pipe_axis = o("pipe").pose.rotation * Vec3::z();
    assert!((pipe_axis - Vec3::new(1.0, 1.0, 0.0).normalize()).norm() < 1e-12, "axis vectors are normalised");
    let Shape::Mesh { vertices, triangles } = o("rock").shape else { panic!() };
    assert_eq!((vertices.len(), triangles.len()), (4, 2), "STL deduplicated");
    assert!((vertices[1].x - 1.0).abs() < 1e-12, "scale: 1 mm per file unit");
    let Shape::Mesh { triangles, .. } = o("tent").shape else { panic!() };
    assert_eq!(triangles.len(), 6, "the quad face is fanned into two triangles");
    let kinds: Vec<_> = m.constraints.iter().map(|c| &c.kind).collect();
    assert!(
        matches!(kinds[0], ConstraintKind::Inside { subject: Subject::Body, region } if region.name == "corridor")
    );
    assert!(
        matches!(kinds[1], ConstraintKind::Outside { subject: Subject::Body, region } if matches!(region.shape, Shape::Sphere { .. }))
    );
    assert!(matches!(kinds[3], ConstraintKind::BodyHeight { min: Some(v), max: None } if *v == 0.5));
    assert!(matches!(kinds[4], ConstraintKind::BodyHeight { min: None, max: Some(v) } if *v == 2.0));
    assert!(
        matches!(kinds[5], ConstraintKind::Clearance { min_distance } if (*min_distance - 0.1).abs() < 1e-15)
    );
    assert!(m.constraints[1].span.is_some() && m.constraints[0].span.is_none());
}

#[test]
fn end_effector_waypoint_forms() {
    let text = r#"
use stdlib::neo_arm3
world lab { bounds: { min: [-3, -3, 0.3] m, max: [3, 3, 2.5] m } }
mission forms {
  robot: neo_arm3
  world: lab
  waypoints {
    start:  config { position: [0, 0, 1.2] m, yaw: 0 deg, arm: [-90, -30, -60] deg }
    posed:  end_effector { position: [1, 1, 1] m, rpy: [0, 90, 0] deg }
    free:   end_effector { position: [1, 0, 1] m }
    point:  end_effector { position: [1, 0.5, 1] m, pointing: [1, 1, 0] }
    facing: end_effector { position: [0, 1, 1] m, pointing: +y, yaw: 90 deg }
    pinned: end_effector { position: [0.5, 1.0, 1.0] m, body_position: [0, 1, 1.1] m, yaw: 0 deg }
  }
}
"#;
    let out = run(&[("f.mission", text.as_bytes())]);
    assert!(out.diagnostics.is_empty(), "{}", rendered(&out));
    let m = out.mission.expect("mission");
    let arm = m.mission.robot.arm.clone().unwrap();
    for w in &m.mission.waypoints[1..] {
        let body =
            amc_runtime::base::math::body_pose_level(w.config[0], w.config[1], w.config[2], w.config[3]);
        let ee = amc_runtime::body::kinematics::ee_in_world(&body, &arm, &w.config[4..]).unwrap();
        let t = w.ee_target.as_ref().unwrap();
        assert!((ee.translation.vector - t.position).norm() < 1e-6, "{}", w.name);
        if let Some(q) = t.orientation {
            assert!(q.angle_to(&ee.rotation) < 1e-5, "{}", w.name);
        }
    }
    let w = |n: &str| m.mission.waypoints.iter().find(|w| w.name == n).unwrap().config.clone();
    assert!((w("facing")[3] - PI / 2.0).abs() < 1e-12, "given yaw kept");
    assert_eq!(&w("pinned")[..3], &[0.0, 1.0, 1.1], "pinned body");
    assert_eq!(&w("free")[4..], &w("posed")[4..], "a position-only target keeps the previous arm");
}

#[test]
fn plain_multirotors_have_four_coordinates() {
    let m = ok(&quad_mission(""));
    assert_eq!(m.mission.waypoints[0].config, vec![0.0, 0.0, 1.0, 0.0]);
    assert_eq!(m.mission.limits.velocity.len(), 4);
    let ee = quad_mission("").replace(
        "b: config { position: [1, 0, 1] m, yaw: 90 deg }",
        "b: end_effector { position: [1, 0, 1] m }",
    );
    assert_eq!(codes(&ee), vec!["AMC0305"]);
    let arm = quad_mission("")
        .replace("a: config { position: [0, 0, 1] m }", "a: config { position: [0, 0, 1] m, arm: [0] deg }");
    assert_eq!(codes(&arm), vec!["AMC0304"]);
}

#[test]
fn imports_relative_files_and_diamonds() {
    let entry = r#"
use "robots/quad.mission"
use "worlds/room.mission"
mission t {
  robot: quad_robot
  world: room
  waypoints {
    a: config { position: [0 m, 0, hover] }
    b: config { position: [1 m, 0, hover] }
  }
}
"#;
    let robots = QUAD.split("world room").next().unwrap().to_string() + "\nconst hover = 1.2 m\n";
    let room = "use \"../robots/quad.mission\"\nworld room { bounds: { min: [-2, -2, 0] m, max: [2 m, 2 m, hover + 1 m] } }\n";
    let out = run(&[
        ("m/t.mission", entry.as_bytes()),
        ("m/robots/quad.mission", robots.as_bytes()),
        ("m/worlds/room.mission", room.as_bytes()),
    ]);
    assert!(out.diagnostics.is_empty(), "{}", rendered(&out));
    assert_eq!(out.sources.len(), 3, "the shared import is read once");
    let m = out.mission.expect("mission");
    assert!((m.mission.world.bounds.max.z - 2.2).abs() < 1e-15);
    assert_eq!(m.mission.waypoints[1].config[2], 1.2);
    // Imports are not transitive: without its own `use`, the entry file does not see `quad_robot`
    // (which `worlds/room.mission` imports).
    let bad = entry.replace("use \"robots/quad.mission\"\n", "");
    let out = run(&[
        ("m/t.mission", bad.as_bytes()),
        ("m/robots/quad.mission", robots.as_bytes()),
        ("m/worlds/room.mission", room.as_bytes()),
    ]);
    let help = out.diagnostics.iter().find_map(|d| d.help.clone()).unwrap_or_default();
    assert!(help.contains("robots/quad.mission"), "{help}");
}

#[test]
fn constants_and_arithmetic() {
    let text = format!(
        "{QUAD}\nconst d = 40 cm\nconst two_d = 2 * d\nconst yaw_turn = 3*pi/2 rad\nconst grid = 2 ^ 9\nmission t {{\n robot: quad_robot\n world: room\n waypoints {{\n  a: config {{ position: [0, 0, two_d + 0.2 m] }}\n  b: config {{ position: [d, -d, 1 m], yaw: yaw_turn - pi rad }}\n }}\n trajectory {{ gridpoints: grid }}\n}}\n"
    );
    let m = ok(&text);
    assert!((m.mission.waypoints[0].config[2] - 1.0).abs() < 1e-15);
    assert!((m.mission.waypoints[1].config[3] - PI / 2.0).abs() < 1e-15);
    assert_eq!(m.mission.trajectory.gridpoints, 512);
}

#[test]
fn comments_and_commas_are_free() {
    let text = quad_mission("  // a comment\n  plan { seed: 3, range: 0.2 m, } // trailing comma\n");
    assert_eq!(ok(&text).mission.planner.seed, 3);
}

/// The planner's margins are checked where they are written: the singularity margin is a share below
/// 1 (AMC0404), the clearance margin and the corner blend lengths that are not negative (AMC0401; a
/// time is AMC0302).
#[test]
fn the_planner_margins_are_checked() {
    let zeros = "  plan { singularity_margin: 0 %, clearance_margin: 0 m, corner_blend: 0 m }";
    assert!(codes(&quad_mission(zeros)).is_empty());
    for (plan, code) in [
        ("singularity_margin: 100 %", "AMC0404"),
        ("singularity_margin: -5 %", "AMC0404"),
        ("clearance_margin: -1 cm", "AMC0401"),
        ("clearance_margin: 1 s", "AMC0302"),
        ("corner_blend: -1 cm", "AMC0401"),
        ("corner_blend: 2 deg", "AMC0302"),
    ] {
        let found = codes(&quad_mission(&format!("  plan {{ {plan} }}")));
        assert_eq!(found, vec![code], "{plan}");
    }
}
