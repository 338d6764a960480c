//! Inverse kinematics of the paper's Table I arm (from `kinematics/paper_arm_fk.json`): round trips,
//! closest-to-previous selection, approximate answers for unreachable targets, limits, errors.

use crate::kinematics::fixture_arm;
use amc_runtime::base::math::{Iso3, Mat3, Vec3};
use amc_runtime::base::model::{Arm, DhConvention, DhRow, JointKind, JointLimits, Link};
use amc_runtime::body::ik::{ArmIk, IkError, IkOptions, IkStatus, IkTarget};
use amc_runtime::body::kinematics::{self, ArmChain};
use amc_tests::{KINEMATICS_FIXTURE, load_fixture};

/// SplitMix64: a tiny deterministic generator for test inputs.
struct Rng(u64);

impl Rng {
    fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next_f64()
    }
    fn config(&mut self, arm: &Arm) -> Vec<f64> {
        arm.joints.iter().map(|j| self.uniform(j.position[0], j.position[1])).collect()
    }
}

fn paper_arm() -> Arm {
    fixture_arm(&load_fixture(KINEMATICS_FIXTURE))
}

fn ee_position(arm: &Arm, q: &[f64]) -> Vec3 {
    kinematics::ee_in_l0(arm, q).unwrap().translation.vector
}

fn within_limits(arm: &Arm, q: &[f64]) -> bool {
    q.iter().zip(&arm.joints).all(|(v, j)| *v >= j.position[0] && *v <= j.position[1])
}

#[test]
fn position_round_trips_fk_ik_fk_to_1e_9_from_cold_and_warm_starts() {
    let arm = paper_arm();
    let mut ik = ArmIk::new(&arm, IkOptions::default()).unwrap();
    let mut rng = Rng(7);
    let mut q = vec![0.0; 3];
    for case in 0..200 {
        let q_true = rng.config(&arm);
        let target = ee_position(&arm, &q_true);
        // Cold start from an unrelated configuration, then a warm start near the true one.
        let cold = rng.config(&arm);
        let warm: Vec<f64> = q_true.iter().map(|v| v + rng.uniform(-0.02, 0.02)).collect();
        for q_prev in [cold, warm] {
            let report = ik.solve(&IkTarget::Position(target), &q_prev, &mut q).unwrap();
            let err = (ee_position(&arm, &q) - target).norm();
            assert_eq!(report.status, IkStatus::Exact, "case {case}: {report:?}");
            assert!(err <= 1e-9, "case {case}: round-trip error {err:e}");
            assert!(report.position_error <= 1e-9 && (report.position_error - err).abs() < 1e-12);
            assert!(within_limits(&arm, &q), "case {case}: {q:?} outside the limits");
        }
    }
}

#[test]
fn pose_round_trips_recover_position_and_orientation() {
    let arm = paper_arm();
    let mut ik = ArmIk::new(&arm, IkOptions::default()).unwrap();
    let mut rng = Rng(11);
    let mut q = vec![0.0; 3];
    for case in 0..100 {
        let q_true = rng.config(&arm);
        let pose = kinematics::ee_in_l0(&arm, &q_true).unwrap();
        let q_prev: Vec<f64> = q_true.iter().map(|v| v + rng.uniform(-0.1, 0.1)).collect();
        let target = IkTarget::Pose { pose, position_weight: 1.0, orientation_weight: 0.2 };
        let report = ik.solve(&target, &q_prev, &mut q).unwrap();
        let got = kinematics::ee_in_l0(&arm, &q).unwrap();
        assert_eq!(report.status, IkStatus::Exact, "case {case}: {report:?}");
        assert!((got.translation.vector - pose.translation.vector).norm() <= 1e-9);
        assert!(got.rotation.angle_to(&pose.rotation) <= 1e-9, "case {case}");
    }
}

#[test]
fn warm_start_returns_the_branch_of_the_previous_sample() {
    let arm = paper_arm();
    let mut ik = ArmIk::new(&arm, IkOptions::default()).unwrap();
    let mut rng = Rng(3);
    let mut q = vec![0.0; 3];
    for _ in 0..100 {
        let q_true = rng.config(&arm);
        let target = ee_position(&arm, &q_true);
        let q_prev: Vec<f64> = q_true.iter().map(|v| v + rng.uniform(-0.01, 0.01)).collect();
        let report = ik.solve(&IkTarget::Position(target), &q_prev, &mut q).unwrap();
        assert!(report.is_exact());
        assert_eq!(report.starts, 1, "an exact warm start needs no restart");
        let off: f64 = q.iter().zip(&q_true).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(off < 1e-6, "left the previous branch: {q:?} vs {q_true:?}");
    }
}

/// All distinct exact solutions the solver finds for `target` from a grid of starts.
fn distinct_solutions(arm: &Arm, ik: &mut ArmIk, target: Vec3) -> Vec<Vec<f64>> {
    let mut found: Vec<Vec<f64>> = Vec::new();
    let mut q = vec![0.0; 3];
    let n = 6;
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let lerp = |idx: usize, lim: &JointLimits| {
                    lim.position[0] + (idx as f64 + 0.5) / n as f64 * (lim.position[1] - lim.position[0])
                };
                let start = [lerp(i, &arm.joints[0]), lerp(j, &arm.joints[1]), lerp(k, &arm.joints[2])];
                let report = ik.solve(&IkTarget::Position(target), &start, &mut q).unwrap();
                if report.is_exact() && !found.iter().any(|s| dist(s, &q) < 1e-6) {
                    found.push(q.clone());
                }
            }
        }
    }
    found
}

fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>().sqrt()
}

#[test]
fn among_several_exact_solutions_the_closest_to_the_previous_one_is_returned() {
    let arm = paper_arm();
    let options = IkOptions { restarts: 0, ..IkOptions::default() };
    let mut probe = ArmIk::new(&arm, options).unwrap();
    let mut exhaustive =
        ArmIk::new(&arm, IkOptions { exhaustive: true, restarts: 64, ..IkOptions::default() }).unwrap();
    let mut rng = Rng(5);
    let mut checked = 0;
    let mut q = vec![0.0; 3];
    for _ in 0..20 {
        let target = ee_position(&arm, &rng.config(&arm));
        let solutions = distinct_solutions(&arm, &mut probe, target);
        if solutions.len() < 2 {
            continue;
        }
        for s in &solutions {
            // A previous configuration much nearer to `s` than to any other solution.
            let q_prev: Vec<f64> = s.iter().map(|v| v + 0.05).collect();
            let nearest =
                solutions.iter().min_by(|a, b| dist(a, &q_prev).total_cmp(&dist(b, &q_prev))).unwrap();
            let report = exhaustive.solve(&IkTarget::Position(target), &q_prev, &mut q).unwrap();
            assert!(report.is_exact());
            assert!(dist(&q, nearest) < 1e-6, "picked {q:?}, nearest is {nearest:?} of {solutions:?}");
            assert!(report.distance_to_previous <= dist(nearest, &q_prev) + 1e-9);
            checked += 1;
        }
    }
    assert!(checked >= 4, "the test needs targets with several IK solutions, found {checked}");
}

#[test]
fn unreachable_position_gives_the_nearest_configuration_and_its_residual() {
    let arm = paper_arm();
    let mut ik = ArmIk::new(&arm, IkOptions::default()).unwrap();
    let mut q = vec![0.0; 3];
    let targets = [Vec3::new(1.5, 0.3, -0.2), Vec3::new(-0.4, -2.0, 0.9), Vec3::new(0.0, 0.0, 3.0)];
    for target in targets {
        let report = ik.solve(&IkTarget::Position(target), &[0.1, 0.2, 0.3], &mut q).unwrap();
        assert_eq!(report.status, IkStatus::Approximate);
        let residual = (ee_position(&arm, &q) - target).norm();
        assert!((report.position_error - residual).abs() < 1e-12);
        assert!(within_limits(&arm, &q));
        // No configuration of a dense grid over the limits comes closer.
        let n = 40;
        let mut grid_best = f64::INFINITY;
        for i in 0..=n {
            for j in 0..=n {
                for k in 0..=n {
                    let at = |idx: usize, lim: &JointLimits| {
                        lim.position[0] + idx as f64 / n as f64 * (lim.position[1] - lim.position[0])
                    };
                    let qg = [at(i, &arm.joints[0]), at(j, &arm.joints[1]), at(k, &arm.joints[2])];
                    grid_best = grid_best.min((ee_position(&arm, &qg) - target).norm());
                }
            }
        }
        assert!(report.position_error <= grid_best + 1e-9, "{} > grid {grid_best}", report.position_error);
        assert!(report.position_error > 0.5, "the target is far outside the workspace");
    }
}

#[test]
fn unreachable_orientation_gives_a_weighted_least_squares_pose() {
    let arm = paper_arm();
    let mut ik = ArmIk::new(&arm, IkOptions::default()).unwrap();
    let q_true = [0.3, -0.4, 0.8];
    let reachable = kinematics::ee_in_l0(&arm, &q_true).unwrap();
    // Roll the target about its own x axis: a 3-DOF arm cannot follow position and full orientation.
    let tilted = reachable * amc_runtime::base::math::rotation_from_rpy(0.3, 0.0, 0.0);
    let mut q = vec![0.0; 3];
    let weighted_cost = |q: &[f64], wp: f64, wo: f64| {
        let t = kinematics::ee_in_l0(&arm, q).unwrap();
        let dp = (t.translation.vector - tilted.translation.vector).norm();
        let dr = (tilted.rotation * t.rotation.inverse()).angle();
        wp * wp * dp * dp + wo * wo * dr * dr
    };
    for (wp, wo) in [(100.0, 1.0), (1.0, 1.0), (1.0, 10.0)] {
        let target = IkTarget::Pose { pose: tilted, position_weight: wp, orientation_weight: wo };
        let report = ik.solve(&target, &q_true, &mut q).unwrap();
        assert_eq!(report.status, IkStatus::Approximate);
        assert!(report.orientation_error > 1e-3);
        // A local minimum of the weighted cost: no coordinate perturbation lowers it.
        let c0 = weighted_cost(&q, wp, wo);
        for j in 0..3 {
            for h in [1e-4, -1e-4] {
                let mut qp = q.clone();
                qp[j] += h;
                assert!(weighted_cost(&qp, wp, wo) >= c0 - 1e-12, "not a minimum along joint {j}");
            }
        }
    }
    // A dominant position weight keeps the position almost exact.
    let target = IkTarget::Pose { pose: tilted, position_weight: 1e4, orientation_weight: 1.0 };
    let report = ik.solve(&target, &q_true, &mut q).unwrap();
    assert!(report.position_error < 1e-5, "{report:?}");
}

#[test]
fn joint_limits_are_never_violated() {
    let mut arm = paper_arm();
    for j in &mut arm.joints {
        j.position = [-0.6, 0.9];
    }
    let wide = paper_arm();
    let mut ik = ArmIk::new(&arm, IkOptions::default()).unwrap();
    let mut rng = Rng(13);
    let mut q = vec![0.0; 3];
    let (mut exact, mut approximate) = (0, 0);
    for _ in 0..200 {
        // Targets from the wide range: many need configurations outside the narrow limits.
        let target = ee_position(&wide, &rng.config(&wide));
        let q_prev = rng.config(&wide);
        let report = ik.solve(&IkTarget::Position(target), &q_prev, &mut q).unwrap();
        assert!(within_limits(&arm, &q), "{q:?}");
        match report.status {
            IkStatus::Exact => exact += 1,
            IkStatus::Approximate => approximate += 1,
        }
        assert!(report.position_error >= 0.0 && report.position_error.is_finite());
    }
    assert!(exact > 0 && approximate > 0, "exact {exact}, approximate {approximate}");
}

#[test]
fn starting_at_a_singular_configuration_still_converges() {
    let arm = paper_arm();
    let chain = ArmChain::new(&arm).unwrap();
    let mut ik = ArmIk::new(&arm, IkOptions { restarts: 0, ..IkOptions::default() }).unwrap();
    // Find a configuration where the position Jacobian loses rank (smallest singular value ~ 0).
    let mut jac = nalgebra::Matrix6xX::zeros(3);
    let mut rng = Rng(17);
    let mut singular = None;
    'search: for q2 in -300..=300 {
        for q3 in -300..=300 {
            let q = [0.2, q2 as f64 * 0.01, q3 as f64 * 0.01];
            chain.ee_pose_and_jacobian_in_l0(&q, &mut jac).unwrap();
            let jv = jac.fixed_rows::<3>(0).into_owned();
            let sigma = jv.singular_values().min();
            if sigma < 1e-3 {
                singular = Some(q);
                break 'search;
            }
        }
    }
    let q_singular = singular.expect("the arm has singular configurations");
    let mut q = vec![0.0; 3];
    for _ in 0..20 {
        let q_true: Vec<f64> = q_singular
            .iter()
            .map(|v| (v + rng.uniform(-0.2, 0.2)).clamp(-std::f64::consts::PI, std::f64::consts::PI))
            .collect();
        let target = ee_position(&arm, &q_true);
        let report = ik.solve(&IkTarget::Position(target), &q_singular, &mut q).unwrap();
        assert!(q.iter().all(|v| v.is_finite()));
        assert!(report.is_exact(), "{report:?}");
    }
}

/// A 4-joint arm: redundant for a position target.
fn redundant_arm() -> Arm {
    let row =
        |theta_offset: f64, d: f64, alpha: f64, a: f64, joint| DhRow { theta_offset, d, alpha, a, joint };
    let rows = vec![
        row(0.0, 0.1, std::f64::consts::FRAC_PI_2, 0.0, JointKind::Revolute),
        row(0.0, 0.0, 0.0, 0.2, JointKind::Revolute),
        row(0.0, 0.0, 0.0, 0.15, JointKind::Revolute),
        row(0.0, 0.0, 0.0, 0.1, JointKind::Revolute),
    ];
    let joints = (0..4)
        .map(|i| JointLimits {
            name: format!("q{i}"),
            position: [-2.5, 2.5],
            velocity: 1.0,
            acceleration: 1.0,
            torque: 1.0,
        })
        .collect();
    let links = rows
        .iter()
        .map(|_| Link { mass: 0.1, com: Vec3::zeros(), inertia: Mat3::zeros(), collision_radius: 0.0 })
        .collect();
    Arm {
        name: "redundant".into(),
        mount: Iso3::identity(),
        convention: DhConvention::Standard,
        rows,
        joints,
        links,
    }
}

#[test]
fn redundant_arm_returns_the_locally_closest_exact_solution() {
    let arm = redundant_arm();
    let chain = ArmChain::new(&arm).unwrap();
    let mut ik = ArmIk::new(&arm, IkOptions::default()).unwrap();
    let mut rng = Rng(23);
    let mut q = vec![0.0; 4];
    let mut jac = nalgebra::Matrix6xX::zeros(4);
    let mut unconstrained = 0;
    for case in 0..50 {
        let q_true = rng.config(&arm);
        let target = ee_position(&arm, &q_true);
        // Inside the limits, so that no bound takes part in the optimality condition below.
        let q_prev: Vec<f64> = q_true.iter().map(|v| (v + rng.uniform(-0.3, 0.3)).clamp(-2.4, 2.4)).collect();
        let report = ik.solve(&IkTarget::Position(target), &q_prev, &mut q).unwrap();
        assert!(report.is_exact(), "case {case}: {report:?}");
        assert!(within_limits(&arm, &q));
        if q.iter().any(|v| v.abs() >= 2.5 - 1e-9) {
            continue; // a bound is active: its multiplier enters the optimality condition
        }
        unconstrained += 1;
        assert!((ee_position(&arm, &q) - target).norm() <= 1e-9);
        // First-order optimality of min |q − q_prev| s.t. p(q) = target: q − q_prev ⟂ null(J_v).
        chain.ee_pose_and_jacobian_in_l0(&q, &mut jac).unwrap();
        let jv = jac.fixed_rows::<3>(0).into_owned();
        // The null space of the 3×4 J_v: the eigenvector of J_vᵀJ_v with the zero eigenvalue.
        let eigen = (jv.transpose() * jv).symmetric_eigen();
        let (k, _) = eigen.eigenvalues.argmin();
        let null = eigen.eigenvectors.column(k).into_owned();
        let diff = nalgebra::DVector::from_iterator(4, q.iter().zip(&q_prev).map(|(a, b)| a - b));
        let along_null = null.dot(&diff).abs();
        assert!(along_null < 1e-6 * (1.0 + diff.norm()), "case {case}: null-space component {along_null:e}");
        // And it is no farther than the configuration the target came from.
        assert!(report.distance_to_previous <= dist(&q_true, &q_prev) + 1e-9, "case {case}");
    }
    assert!(unconstrained >= 40, "only {unconstrained} cases without an active bound");
}

#[test]
fn malformed_input_is_an_error_not_a_panic() {
    let arm = paper_arm();
    let mut ik = ArmIk::new(&arm, IkOptions::default()).unwrap();
    let mut q = vec![0.0; 3];
    let ok = IkTarget::Position(Vec3::new(0.1, 0.2, 0.0));
    assert!(matches!(ik.solve(&ok, &[0.0, 0.0], &mut q), Err(IkError::WrongJointCount { .. })));
    assert!(matches!(ik.solve(&ok, &[0.0, 0.0, 0.0], &mut [0.0; 2]), Err(IkError::WrongJointCount { .. })));
    assert!(matches!(
        ik.solve(&ok, &[0.0, f64::NAN, 0.0], &mut q),
        Err(IkError::NonFiniteJoint { index: 1, .. })
    ));
    let nan = IkTarget::Position(Vec3::new(f64::NAN, 0.0, 0.0));
    assert!(matches!(ik.solve(&nan, &[0.0; 3], &mut q), Err(IkError::NonFiniteTarget)));
    let pose = kinematics::ee_in_l0(&arm, &[0.0; 3]).unwrap();
    let bad_weight = IkTarget::Pose { pose, position_weight: 0.0, orientation_weight: 1.0 };
    assert!(matches!(ik.solve(&bad_weight, &[0.0; 3], &mut q), Err(IkError::BadWeight { .. })));

    let mut no_joints = arm.clone();
    no_joints.rows.retain(|r| r.joint == JointKind::Fixed);
    no_joints.joints.clear();
    assert!(matches!(ArmIk::new(&no_joints, IkOptions::default()), Err(IkError::NoJoints)));

    let mut zero_length = arm.clone();
    for row in &mut zero_length.rows {
        row.a = 0.0;
        row.d = 0.0;
    }
    assert!(matches!(ArmIk::new(&zero_length, IkOptions::default()), Err(IkError::DegenerateArm)));

    let mut bad_limits = arm.clone();
    bad_limits.joints[2].position = [1.0, -1.0];
    assert!(matches!(
        ArmIk::new(&bad_limits, IkOptions::default()),
        Err(IkError::BadLimits { joint: 2, .. })
    ));

    let mut nan_row = arm;
    nan_row.rows[0].alpha = f64::NAN;
    assert!(matches!(ArmIk::new(&nan_row, IkOptions::default()), Err(IkError::Kinematics(_))));
}

#[test]
fn solves_are_deterministic() {
    let arm = paper_arm();
    let target = IkTarget::Position(Vec3::new(0.9, -0.4, 0.2));
    let run = || {
        let mut ik = ArmIk::new(&arm, IkOptions::default()).unwrap();
        let mut q = vec![0.0; 3];
        let report = ik.solve(&target, &[0.3, -0.1, 0.5], &mut q).unwrap();
        (q, report)
    };
    let (a, ra) = run();
    let (b, rb) = run();
    assert_eq!(
        a.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        b.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
    );
    assert_eq!(ra, rb);
}

/// The secondary objective towards the planned joints (issue 22): on the 4-joint arm, redundant for a
/// position, a target tracked from one start is solved exactly both ways, and `solve_toward` lands on
/// the exact solution closest to the preferred configuration, not to the warm start: the
/// preferred-minus-solution difference has no null-space component, and it is closer to the
/// preferred configuration than `solve`'s.
#[test]
fn a_redundant_arm_resolves_its_null_space_towards_the_preferred_joints() {
    let arm = redundant_arm();
    let chain = ArmChain::new(&arm).unwrap();
    let mut ik = ArmIk::new(&arm, IkOptions::default()).unwrap();
    let mut rng = Rng(7);
    let (mut plain, mut toward) = (vec![0.0; 4], vec![0.0; 4]);
    let mut jac = nalgebra::Matrix6xX::zeros(4);
    let mut checked = 0;
    for case in 0..50 {
        let q_planned = rng.config(&arm);
        let target = ee_position(&arm, &q_planned);
        // The warm start: elsewhere on the same self-motion, reached by drifting (a different elbow).
        let q_prev: Vec<f64> =
            q_planned.iter().map(|v| (v + rng.uniform(-0.6, 0.6)).clamp(-2.4, 2.4)).collect();
        let target = IkTarget::Position(target);
        assert!(ik.solve(&target, &q_prev, &mut plain).unwrap().is_exact(), "case {case}");
        // Preferring a configuration that reaches the target exactly: the answer is that one.
        let report = ik.solve_toward(&target, &q_prev, &q_planned, &mut toward).unwrap();
        assert!(report.is_exact(), "case {case}: {report:?}");
        assert!(within_limits(&arm, &toward));
        if toward.iter().any(|v| v.abs() >= 2.5 - 1e-9) {
            continue;
        }
        checked += 1;
        chain.ee_pose_and_jacobian_in_l0(&toward, &mut jac).unwrap();
        let jv = jac.fixed_rows::<3>(0).into_owned();
        let eigen = (jv.transpose() * jv).symmetric_eigen();
        let (k, _) = eigen.eigenvalues.argmin();
        let null = eigen.eigenvectors.column(k).into_owned();
        let diff = nalgebra::DVector::from_iterator(4, toward.iter().zip(&q_planned).map(|(a, b)| a - b));
        assert!(null.dot(&diff).abs() < 1e-6 * (1.0 + diff.norm()), "case {case}");
        assert!(dist(&toward, &q_planned) <= dist(&plain, &q_planned) + 1e-9, "case {case}");
    }
    assert!(checked >= 40, "only {checked} cases without an active bound");
    // The previous sample's solution still decides for an arm that is not redundant: the same as solve.
    let paper = paper_arm();
    let mut ik3 = ArmIk::new(&paper, IkOptions::default()).unwrap();
    let q0 = vec![-1.6, -0.5, -1.0];
    let target = IkTarget::Position(ee_position(&paper, &q0));
    let (mut a, mut b) = (vec![0.0; 3], vec![0.0; 3]);
    ik3.solve(&target, &q0, &mut a).unwrap();
    ik3.solve_toward(&target, &q0, &[-2.0, 0.5, 1.0], &mut b).unwrap();
    assert_eq!(a, b);
}
