//! Forward kinematics against roboticstoolbox-python (`kinematics/paper_arm_fk.json`).

use amc_runtime::kinematics;
use amc_runtime::math::{Iso3, Mat3, Vec3};
use amc_runtime::model::{Arm, DhConvention, DhRow, JointKind, JointLimits, Link};
use amc_tests::{load_fixture, nums, rows};

/// The arm described by a fixture's `dh_rows` (limits and inertias are irrelevant to kinematics).
pub fn fixture_arm(fixture: &serde_json::Value) -> Arm {
    let rows: Vec<DhRow> = fixture["dh_rows"]
        .as_array()
        .expect("dh_rows")
        .iter()
        .map(|r| DhRow {
            theta_offset: r["theta_offset"].as_f64().expect("theta_offset"),
            d: r["d"].as_f64().expect("d"),
            alpha: r["alpha"].as_f64().expect("alpha"),
            a: r["a"].as_f64().expect("a"),
            joint: match r["joint"].as_str().expect("joint") {
                "revolute" => JointKind::Revolute,
                "prismatic" => JointKind::Prismatic,
                "fixed" => JointKind::Fixed,
                other => panic!("unknown joint kind {other}"),
            },
        })
        .collect();
    let joints = rows
        .iter()
        .filter(|r| r.joint != JointKind::Fixed)
        .enumerate()
        .map(|(i, _)| JointLimits {
            name: format!("q{}", i + 1),
            position: [-std::f64::consts::PI, std::f64::consts::PI],
            velocity: 1.0,
            acceleration: 1.0,
            torque: 1.0,
        })
        .collect();
    let links = rows
        .iter()
        .map(|_| Link { mass: 0.0, com: Vec3::zeros(), inertia: Mat3::zeros(), collision_radius: 0.0 })
        .collect();
    Arm {
        name: "fixture".into(),
        mount: Iso3::identity(),
        convention: DhConvention::Standard,
        rows,
        joints,
        links,
    }
}

#[test]
fn ee_pose_in_l0_matches_roboticstoolbox_to_1e_12() {
    let fixture = load_fixture("kinematics/paper_arm_fk.json");
    let arm = fixture_arm(&fixture);
    let cases = fixture["cases"].as_array().expect("cases");
    assert!(!cases.is_empty());
    for (k, case) in cases.iter().enumerate() {
        let q = nums(&case["q"]);
        let expected = rows(&case["T_L0_ee"]);
        let got = kinematics::ee_in_l0(&arm, &q).expect("fk").to_homogeneous();
        for (i, row) in expected.iter().enumerate() {
            for (j, &e) in row.iter().enumerate() {
                let err = (got[(i, j)] - e).abs();
                assert!(err <= 1e-12, "case {k}: T[{i}][{j}] = {} expected {e} (err {err:e})", got[(i, j)]);
            }
        }
    }
}

#[test]
fn fk_rejects_wrong_arity_and_nan() {
    let fixture = load_fixture("kinematics/paper_arm_fk.json");
    let arm = fixture_arm(&fixture);
    assert!(kinematics::ee_in_l0(&arm, &[0.0, 0.0]).is_err());
    assert!(kinematics::ee_in_l0(&arm, &[0.0, f64::NAN, 0.0]).is_err());
}
