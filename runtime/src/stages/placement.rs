//! Placing the end effector: turning an end-effector waypoint into a control-space configuration
//! q* = (x, y, z, ψ, q1..qM).
//!
//! The full chain is `T_W_ee = T_W_B · T_B_L0 · T_L0_ee(q)` (paper eq. 1) with a level body
//! (`T_W_B = Trans(x, y, z)·Rz(ψ)`, paper Sec. III-A: the planner assumes roll = pitch = 0).
//!
//! - With a free body the position is always reachable: the arm configuration and yaw are chosen first
//!   (kept from the seed when only a position is asked for; solved for the requested orientation or
//!   pointing direction otherwise), then the body is translated so the end effector lands on the target:
//!   `p_B = p_target − Rz(ψ)·(T_B_L0·T_L0_ee(q)).translation`.
//! - With a fixed body only the arm moves, so the target may be out of reach; the best configuration and
//!   its residual are returned and the caller decides what residual is acceptable.
//!
//! Orientation targets are solved by damped least squares (Levenberg–Marquardt, Nocedal & Wright,
//! *Numerical Optimization*, §10.3) on a numerical Jacobian, from the seed and from a deterministic set of
//! restarts over the joint ranges; among the solutions that meet the target the one closest to the seed is
//! kept (paper Sec. III-C2: the solution closest to the previous configuration), first among those that
//! keep a given dexterity ([`KeepDexterity`], the planner's singularity margin). Joint limits are enforced
//! by projection after every step. This runs once per waypoint in the compiler, not in a hot loop.

use crate::base::math::{ControlConfig, Vec6};
use crate::base::math::{Iso3, UnitQuat, Vec3, body_pose_level, wrap_angle};
use crate::base::model::{Arm, EeTarget, Robot};
use crate::body::kinematics::{self, KinematicsError};
use crate::stages::planning::dexterity::Dexterity;

/// What may move to reach the target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BodyPlacement {
    /// The body position is solved; the yaw is fixed when given, solved (for orientation targets) or
    /// kept from the seed otherwise.
    Free { yaw: Option<f64> },
    /// The body is pinned at `position` (m) with `yaw` (rad); only the arm moves.
    Fixed { position: Vec3, yaw: f64 },
}

/// The configuration found and how far it is from the target.
#[derive(Debug, Clone, PartialEq)]
pub struct Placement {
    /// Control-space configuration (x, y, z, ψ, q1..qM), joints within their limits, ψ in (−π, π].
    pub config: Vec<f64>,
    /// Distance between the end-effector origin and the target position (m).
    pub position_error: f64,
    /// Angle between the reached and the requested orientation or pointing direction (rad); 0 when the
    /// target has neither.
    pub orientation_error: f64,
}

/// Why no placement could be computed at all.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlacementError {
    #[error("the robot has no arm, so it has no end effector to place")]
    NoArm,
    #[error("the seed configuration has {got} values, expected {expected}")]
    SeedArity { expected: usize, got: usize },
    #[error("the target or seed contains a value that is not finite")]
    NonFinite,
    #[error("the pointing direction has zero length")]
    ZeroPointing,
    #[error(transparent)]
    Kinematics(#[from] KinematicsError),
}

/// Solutions whose residual is below these count as exact.
const EXACT_POSITION: f64 = 1e-9;
const EXACT_ANGLE: f64 = 1e-9;

/// The dexterity an end-effector waypoint's arm should keep where the target leaves a choice (the
/// planner's singularity margin, [`crate::stages::planning::dexterity`]): among the exact solutions, the closest
/// to the seed with `σ(q) ≥ min_sigma` is taken, and the closest of all only when none has it.
#[derive(Debug, Clone, Copy)]
pub struct KeepDexterity<'a> {
    pub dexterity: &'a Dexterity,
    /// σ_min (m/rad).
    pub min_sigma: f64,
}

impl KeepDexterity<'_> {
    fn keeps(&self, q: &[f64]) -> bool {
        let mut columns = vec![Vec6::zeros(); q.len()];
        q.len() == self.dexterity.dof() && self.dexterity.sigma(q, &mut columns) >= self.min_sigma
    }
}

/// Finds a control-space configuration that puts the end effector on `target`.
///
/// `seed` is a full control-space configuration (usually the previous waypoint's): its arm joints and yaw
/// are the starting point and the tie-breaker between solutions. With `keep`, solutions that keep that
/// dexterity come first (a redundant target, such as a pointing direction the arm can give with its
/// elbow bent or stretched, is solved on the bent side).
pub fn place_end_effector(
    robot: &Robot,
    target: &EeTarget,
    body: BodyPlacement,
    seed: &[f64],
    keep: Option<&KeepDexterity<'_>>,
) -> Result<Placement, PlacementError> {
    let arm = robot.arm.as_ref().ok_or(PlacementError::NoArm)?;
    let m = arm.dof();
    if seed.len() != 4 + m {
        return Err(PlacementError::SeedArity { expected: 4 + m, got: seed.len() });
    }
    let finite_target = target.position.iter().all(|v| v.is_finite())
        && target.orientation.is_none_or(|q| q.coords.iter().all(|v| v.is_finite()))
        && target.pointing.is_none_or(|d| d.iter().all(|v| v.is_finite()));
    let finite_body = match body {
        BodyPlacement::Free { yaw } => yaw.is_none_or(f64::is_finite),
        BodyPlacement::Fixed { position, yaw } => position.iter().all(|v| v.is_finite()) && yaw.is_finite(),
    };
    if !finite_target || !finite_body || seed.iter().any(|v| !v.is_finite()) {
        return Err(PlacementError::NonFinite);
    }
    let pointing = match target.pointing {
        Some(d) if d.norm() < 1e-12 => return Err(PlacementError::ZeroPointing),
        Some(d) => Some(d.normalize()),
        None => None,
    };
    let goal = Goal { position: target.position, orientation: target.orientation, pointing };
    let limits: Vec<[f64; 2]> = arm.joints.iter().map(|j| j.position).collect();
    let seed_arm: Vec<f64> = seed.arm().iter().zip(&limits).map(|(q, l)| q.clamp(l[0], l[1])).collect();

    match body {
        BodyPlacement::Free { yaw } => {
            let yaw_seed = yaw.unwrap_or(seed.yaw());
            if goal.orientation.is_none() && goal.pointing.is_none() {
                return free_body_config(arm, &goal, yaw_seed, &seed_arm);
            }
            // Unknowns: [ψ (if not given), q1..qM]; residual: orientation only (position is absorbed by
            // the body translation).
            let solve_yaw = yaw.is_none();
            let mut lower = Vec::with_capacity(m + 1);
            let mut upper = Vec::with_capacity(m + 1);
            let mut start = Vec::with_capacity(m + 1);
            if solve_yaw {
                lower.push(f64::NEG_INFINITY);
                upper.push(f64::INFINITY);
                start.push(yaw_seed);
            }
            for (q, l) in seed_arm.iter().zip(&limits) {
                lower.push(l[0]);
                upper.push(l[1]);
                start.push(*q);
            }
            let residual = |v: &[f64], r: &mut Vec<f64>| -> Result<(), KinematicsError> {
                let (yaw, q) = if solve_yaw { (v[0], &v[1..]) } else { (yaw_seed, v) };
                let t_world_ee = kinematics::ee_in_world(&body_pose_level(0.0, 0.0, 0.0, yaw), arm, q)?;
                r.clear();
                goal.orientation_residual(&t_world_ee, r);
                Ok(())
            };
            let joints = usize::from(solve_yaw);
            let acceptable = |v: &[f64]| keep.is_none_or(|k| k.keeps(&v[joints..]));
            let best = solve_multistart(&residual, &start, &lower, &upper, 1.0, &acceptable)?;
            let (yaw, q) = if solve_yaw { (best[0], best[1..].to_vec()) } else { (yaw_seed, best) };
            free_body_config(arm, &goal, yaw, &q)
        }
        BodyPlacement::Fixed { position, yaw } => {
            let t_world_body = body_pose_level(position.x, position.y, position.z, yaw);
            let lower: Vec<f64> = limits.iter().map(|l| l[0]).collect();
            let upper: Vec<f64> = limits.iter().map(|l| l[1]).collect();
            // Orientation residuals are weighted by 0.1 m/rad: position is the primary task.
            let residual = |q: &[f64], r: &mut Vec<f64>| -> Result<(), KinematicsError> {
                let t_world_ee = kinematics::ee_in_world(&t_world_body, arm, q)?;
                r.clear();
                r.extend((t_world_ee.translation.vector - goal.position).iter());
                let start = r.len();
                goal.orientation_residual(&t_world_ee, r);
                for v in &mut r[start..] {
                    *v *= 0.1;
                }
                Ok(())
            };
            let acceptable = |q: &[f64]| keep.is_none_or(|k| k.keeps(q));
            let q = solve_multistart(&residual, &seed_arm, &lower, &upper, 1.0, &acceptable)?;
            let t_world_ee = kinematics::ee_in_world(&t_world_body, arm, &q)?;
            let mut config = vec![position.x, position.y, position.z, wrap_angle(yaw)];
            config.extend_from_slice(&q);
            Ok(Placement {
                config,
                position_error: (t_world_ee.translation.vector - goal.position).norm(),
                orientation_error: goal.orientation_error(&t_world_ee),
            })
        }
    }
}

/// The requested end-effector pose.
struct Goal {
    position: Vec3,
    orientation: Option<UnitQuat>,
    /// Unit direction of the end effector's z axis.
    pointing: Option<Vec3>,
}

impl Goal {
    /// Appends the orientation residual: `log(R_goalᵀ·R_ee)` (3 values, rad) for a full orientation,
    /// `z_ee − d` (3 values, |·| = 2 sin(angle/2)) for a pointing direction, nothing otherwise.
    fn orientation_residual(&self, t_world_ee: &Iso3, r: &mut Vec<f64>) {
        if let Some(goal) = self.orientation {
            r.extend((goal.inverse() * t_world_ee.rotation).scaled_axis().iter());
        } else if let Some(d) = self.pointing {
            let z = t_world_ee.rotation * Vec3::z();
            r.extend((z - d).iter());
        }
    }

    /// Angle between the reached and requested orientation (rad).
    fn orientation_error(&self, t_world_ee: &Iso3) -> f64 {
        if let Some(goal) = self.orientation {
            goal.angle_to(&t_world_ee.rotation)
        } else if let Some(d) = self.pointing {
            let z = t_world_ee.rotation * Vec3::z();
            z.dot(&d).clamp(-1.0, 1.0).acos()
        } else {
            0.0
        }
    }
}

/// The configuration with arm joints `q` and yaw `yaw` whose body is translated so the end effector sits
/// on the goal position.
fn free_body_config(arm: &Arm, goal: &Goal, yaw: f64, q: &[f64]) -> Result<Placement, PlacementError> {
    let ee_from_level_body = kinematics::ee_in_world(&body_pose_level(0.0, 0.0, 0.0, yaw), arm, q)?;
    let body = goal.position - ee_from_level_body.translation.vector;
    let mut config = vec![body.x, body.y, body.z, wrap_angle(yaw)];
    config.extend_from_slice(q);
    let t_world_ee = Iso3::from_parts(body.into(), UnitQuat::identity()) * ee_from_level_body;
    Ok(Placement {
        config,
        position_error: (t_world_ee.translation.vector - goal.position).norm(),
        orientation_error: goal.orientation_error(&t_world_ee),
    })
}

type Residual<'a> = dyn Fn(&[f64], &mut Vec<f64>) -> Result<(), KinematicsError> + 'a;

/// Minimises `|r(v)|²` over the box `[lower, upper]` from `start` and from deterministic restarts; returns
/// the exact solution closest to `start` (weighted by `1/scale`) among the `acceptable` ones, else among
/// all, or the smallest residual when none is exact. The restarts run when the solution from `start` is
/// not exact or not acceptable.
fn solve_multistart(
    residual: &Residual<'_>,
    start: &[f64],
    lower: &[f64],
    upper: &[f64],
    scale: f64,
    acceptable: &dyn Fn(&[f64]) -> bool,
) -> Result<Vec<f64>, KinematicsError> {
    let mut candidates = vec![levenberg_marquardt(residual, start, lower, upper)?];
    if candidates[0].1 > EXACT_POSITION.min(EXACT_ANGLE).powi(2) || !acceptable(&candidates[0].0) {
        for restart in restarts(start, lower, upper) {
            candidates.push(levenberg_marquardt(residual, &restart, lower, upper)?);
        }
    }
    let exact_cost = EXACT_POSITION.min(EXACT_ANGLE).powi(2) * 4.0;
    let distance =
        |v: &[f64]| -> f64 { v.iter().zip(start).map(|(a, b)| ((a - b) / scale).powi(2)).sum::<f64>() };
    let keeps_any = candidates.iter().any(|c| c.1 <= exact_cost && acceptable(&c.0));
    let best = if candidates.iter().any(|c| c.1 <= exact_cost) {
        candidates
            .into_iter()
            .filter(|c| c.1 <= exact_cost && (!keeps_any || acceptable(&c.0)))
            .min_by(|a, b| distance(&a.0).total_cmp(&distance(&b.0)))
    } else {
        candidates.into_iter().min_by(|a, b| a.1.total_cmp(&b.1))
    };
    Ok(best.map(|c| c.0).unwrap_or_else(|| start.to_vec()))
}

/// Restart points: each bounded coordinate at a quarter, half and three quarters of its range (unbounded
/// coordinates, i.e. yaw, at the start and ±π/2, π from it), as a full grid when it has at most 81 points
/// and as the seed with one coordinate varied at a time otherwise.
fn restarts(start: &[f64], lower: &[f64], upper: &[f64]) -> Vec<Vec<f64>> {
    let levels: Vec<Vec<f64>> = (0..start.len())
        .map(|k| {
            if lower[k].is_finite() && upper[k].is_finite() {
                [0.25, 0.5, 0.75].iter().map(|f| lower[k] + f * (upper[k] - lower[k])).collect()
            } else {
                use std::f64::consts::{FRAC_PI_2, PI};
                vec![start[k], start[k] + FRAC_PI_2, start[k] - FRAC_PI_2, start[k] + PI]
            }
        })
        .collect();
    let grid_size: usize = levels.iter().map(Vec::len).product();
    if grid_size <= 81 {
        let mut points = vec![Vec::with_capacity(start.len())];
        for level in &levels {
            points = points
                .into_iter()
                .flat_map(|p| {
                    level.iter().map(move |v| {
                        let mut p = p.clone();
                        p.push(*v);
                        p
                    })
                })
                .collect();
        }
        points
    } else {
        let mut points = Vec::new();
        for (k, level) in levels.iter().enumerate() {
            for v in level {
                let mut p = start.to_vec();
                p[k] = *v;
                points.push(p);
            }
        }
        points
    }
}

/// Projected Levenberg–Marquardt with a central-difference Jacobian. Returns the point and `|r|²`.
fn levenberg_marquardt(
    residual: &Residual<'_>,
    start: &[f64],
    lower: &[f64],
    upper: &[f64],
) -> Result<(Vec<f64>, f64), KinematicsError> {
    use nalgebra::{DMatrix, DVector};
    let n = start.len();
    let project = |v: &mut [f64]| {
        for k in 0..n {
            v[k] = v[k].clamp(lower[k], upper[k]);
        }
    };
    let mut x = start.to_vec();
    project(&mut x);
    let mut r = Vec::new();
    residual(&x, &mut r)?;
    let mut cost: f64 = r.iter().map(|v| v * v).sum();
    let mut lambda = 1e-3;
    let mut r_plus = Vec::new();
    let mut r_minus = Vec::new();
    let mut trial_r = Vec::new();
    for _ in 0..200 {
        if cost < 1e-28 {
            break;
        }
        let rows = r.len();
        let mut jac = DMatrix::<f64>::zeros(rows, n);
        let mut probe = x.clone();
        for k in 0..n {
            let h = 1e-7;
            probe[k] = x[k] + h;
            residual(&probe, &mut r_plus)?;
            probe[k] = x[k] - h;
            residual(&probe, &mut r_minus)?;
            probe[k] = x[k];
            for i in 0..rows {
                jac[(i, k)] = (r_plus[i] - r_minus[i]) / (2.0 * h);
            }
        }
        let rv = DVector::from_column_slice(&r);
        let jt = jac.transpose();
        let gradient = &jt * &rv;
        let normal = &jt * &jac;
        let mut improved = false;
        for _ in 0..12 {
            let mut damped = normal.clone();
            for k in 0..n {
                damped[(k, k)] += lambda * (1.0 + normal[(k, k)]);
            }
            let Some(step) = damped.lu().solve(&(-&gradient)) else {
                lambda *= 10.0;
                continue;
            };
            let mut trial: Vec<f64> = x.iter().zip(step.iter()).map(|(a, s)| a + s).collect();
            project(&mut trial);
            residual(&trial, &mut trial_r)?;
            let trial_cost: f64 = trial_r.iter().map(|v| v * v).sum();
            if trial_cost < cost {
                let moved: f64 = trial.iter().zip(&x).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
                x = trial;
                std::mem::swap(&mut r, &mut trial_r);
                cost = trial_cost;
                lambda = (lambda * 0.3).max(1e-12);
                improved = moved > 1e-15;
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    Ok((x, cost))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::base::math::{Mat3, Translation3, rotation_from_rpy};
    use crate::base::model::{
        BodyShape, DhConvention, JointLimits, Link, RotorConfig, RotorFrame, Rotors, Spin, Uav,
    };
    use std::f64::consts::PI;

    /// The paper's Table I arm on a NEO-like body.
    fn paper_robot() -> Robot {
        let rows = crate::base::model::test_robots::paper_rows();
        let joint = |name: &str| JointLimits {
            name: name.into(),
            position: [-PI / 2.0, PI / 2.0],
            velocity: PI,
            acceleration: 2.0 * PI,
            torque: 4.1,
        };
        let link =
            Link { mass: 0.1, com: Vec3::zeros(), inertia: Mat3::identity() * 1e-5, collision_radius: 0.01 };
        Robot {
            name: "test".into(),
            uav: Uav {
                mass: 3.42,
                inertia: Mat3::from_diagonal(&Vec3::new(0.0347563, 0.0458929, 0.0977)),
                rotors: Rotors {
                    config: RotorConfig::Hexa,
                    frame: RotorFrame::Plus,
                    arm_length: 0.3,
                    spin: vec![Spin::Ccw, Spin::Cw, Spin::Ccw, Spin::Cw, Spin::Ccw, Spin::Cw],
                    thrust_coefficient: 8.54858e-6,
                    moment_coefficient: 1.6e-2 * 8.54858e-6,
                    max_thrust: 20.0,
                },
                collision: BodyShape::Sphere { radius: 0.3 },
            },
            arm: Some(Arm {
                name: "paper".into(),
                mount: Iso3::from_parts(
                    Translation3::new(0.1, 0.0, 0.07),
                    rotation_from_rpy(0.0, PI / 2.0, 0.0),
                ),
                convention: DhConvention::Standard,
                rows,
                joints: vec![joint("q1"), joint("q2"), joint("q3")],
                links: vec![link.clone(), link.clone(), link.clone(), link],
            }),
        }
    }

    fn ee_of(robot: &Robot, config: &[f64]) -> Iso3 {
        let arm = robot.arm.as_ref().expect("arm");
        let body = body_pose_level(config[0], config[1], config[2], config[3]);
        kinematics::ee_in_world(&body, arm, &config[4..]).expect("fk")
    }

    #[test]
    fn free_body_position_target_keeps_the_seed_arm_and_lands_exactly() {
        let robot = paper_robot();
        let seed = [0.0, 0.0, 1.0, 0.3, 0.2, -0.4, 0.5];
        let target = EeTarget { position: Vec3::new(2.0, -0.5, 1.25), orientation: None, pointing: None };
        let p = place_end_effector(&robot, &target, BodyPlacement::Free { yaw: None }, &seed, None)
            .expect("place");
        assert_eq!(&p.config[3..], &seed[3..]);
        assert!((ee_of(&robot, &p.config).translation.vector - target.position).norm() < 1e-12);
        assert!(p.position_error < 1e-12);
    }

    #[test]
    fn free_body_pointing_target_is_met_within_joint_limits() {
        let robot = paper_robot();
        let seed = [0.0, 0.0, 1.0, 0.0, 0.1, 0.2, -0.1];
        let d = Vec3::x();
        let target = EeTarget { position: Vec3::new(2.0, 0.0, 1.25), orientation: None, pointing: Some(d) };
        let p = place_end_effector(&robot, &target, BodyPlacement::Free { yaw: None }, &seed, None)
            .expect("place");
        let ee = ee_of(&robot, &p.config);
        assert!(p.orientation_error < 1e-7, "orientation error {}", p.orientation_error);
        assert!(((ee.rotation * Vec3::z()) - d).norm() < 1e-7);
        assert!((ee.translation.vector - target.position).norm() < 1e-12);
        let arm = robot.arm.as_ref().expect("arm");
        for (q, j) in p.config[4..].iter().zip(&arm.joints) {
            assert!(*q >= j.position[0] && *q <= j.position[1]);
        }
    }

    #[test]
    fn fixed_body_reports_the_residual_of_an_unreachable_target() {
        let robot = paper_robot();
        let seed = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0];
        let far = EeTarget { position: Vec3::new(3.0, 0.0, 1.0), orientation: None, pointing: None };
        let body = BodyPlacement::Fixed { position: Vec3::new(0.0, 0.0, 1.0), yaw: 0.0 };
        let p = place_end_effector(&robot, &far, body, &seed, None).expect("place");
        // The arm reaches at most 0.1 + 0.1365 + 0.0725 + 0.4 m from the body origin.
        assert!(p.position_error > 3.0 - 0.71, "residual {}", p.position_error);
    }

    #[test]
    fn fixed_body_reaches_a_reachable_target_exactly() {
        let robot = paper_robot();
        let truth = [0.5, -0.2, 1.1, 0.4, 0.3, -0.5, 0.7];
        let target = EeTarget {
            position: ee_of(&robot, &truth).translation.vector,
            orientation: None,
            pointing: None,
        };
        let body = BodyPlacement::Fixed { position: Vec3::new(0.5, -0.2, 1.1), yaw: 0.4 };
        let seed = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let p = place_end_effector(&robot, &target, body, &seed, None).expect("place");
        assert!(p.position_error < 1e-9, "residual {}", p.position_error);
    }

    #[test]
    fn bad_inputs_are_errors() {
        let robot = paper_robot();
        let ok = EeTarget { position: Vec3::zeros(), orientation: None, pointing: None };
        let free = BodyPlacement::Free { yaw: None };
        assert_eq!(
            place_end_effector(&robot, &ok, free, &[0.0; 3], None),
            Err(PlacementError::SeedArity { expected: 7, got: 3 })
        );
        let nan = EeTarget { position: Vec3::new(f64::NAN, 0.0, 0.0), ..ok.clone() };
        assert_eq!(place_end_effector(&robot, &nan, free, &[0.0; 7], None), Err(PlacementError::NonFinite));
        let zero = EeTarget { pointing: Some(Vec3::zeros()), ..ok.clone() };
        assert_eq!(
            place_end_effector(&robot, &zero, free, &[0.0; 7], None),
            Err(PlacementError::ZeroPointing)
        );
        let no_arm = Robot { arm: None, ..robot };
        assert_eq!(place_end_effector(&no_arm, &ok, free, &[0.0; 4], None), Err(PlacementError::NoArm));
    }
}
