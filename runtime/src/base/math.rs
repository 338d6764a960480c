//! Math type aliases and small helpers shared by the whole runtime (nalgebra, `f64`, SI units).
//!
//! Conventions used everywhere in the runtime:
//! - The world frame `W` is z-up; gravity points along `-z_W` (paper Sec. II-A).
//! - The body frame `B` sits at the UAV's centre of gravity: x forward, y left, z up (ROS REP 103).
//! - Attitude is roll φ, pitch θ, yaw ψ with `R_W_B = Rz(ψ)·Ry(θ)·Rx(φ)` (ZYX, intrinsic).
//! - Transforms are named `T_a_b`: the pose of frame `b` expressed in frame `a`, so that
//!   `p_a = T_a_b · p_b` and `T_a_c = T_a_b · T_b_c`.
//! - Lengths in metres, angles in radians, times in seconds, masses in kilograms.

use nalgebra as na;

/// A 3-vector (m, m/s, N, … depending on use).
pub type Vec3 = na::Vector3<f64>;
/// A point in 3-space (m).
pub type Point3 = na::Point3<f64>;
/// A 3×3 matrix.
pub type Mat3 = na::Matrix3<f64>;
/// A 4×4 matrix (homogeneous transform when it is one).
pub type Mat4 = na::Matrix4<f64>;
/// A 6×6 matrix (spatial inertia, spatial transforms).
pub type Mat6 = na::Matrix6<f64>;
/// A 6-vector (twists, wrenches, spatial accelerations).
pub type Vec6 = na::Vector6<f64>;
/// A rigid transform (rotation + translation), the runtime's pose type.
pub type Iso3 = na::Isometry3<f64>;
/// A rotation matrix.
pub type Rot3 = na::Rotation3<f64>;
/// A unit quaternion.
pub type UnitQuat = na::UnitQuaternion<f64>;
/// A translation.
pub type Translation3 = na::Translation3<f64>;
/// A dynamically sized vector.
pub type DVec = na::DVector<f64>;
/// A dynamically sized matrix.
pub type DMat = na::DMatrix<f64>;

/// Rotation from roll, pitch, yaw (rad): `R = Rz(yaw)·Ry(pitch)·Rx(roll)` (ZYX convention, as ROS `tf2`
/// `setRPY` and the paper's attitude vector Θ_B = [φ θ ψ]).
pub fn rotation_from_rpy(roll: f64, pitch: f64, yaw: f64) -> UnitQuat {
    UnitQuat::from_euler_angles(roll, pitch, yaw)
}

/// Pose from a position (m) and roll, pitch, yaw (rad), ZYX convention as [`rotation_from_rpy`].
pub fn pose_from_position_rpy(position: Vec3, roll: f64, pitch: f64, yaw: f64) -> Iso3 {
    Iso3::from_parts(Translation3::from(position), rotation_from_rpy(roll, pitch, yaw))
}

/// The UAV body pose `T_W_B` used by the planner: roll = pitch = 0 (paper Sec. III-A), so the body pose is
/// fixed by the control-space coordinates `(x, y, z, ψ)`.
pub fn body_pose_level(x: f64, y: f64, z: f64, yaw: f64) -> Iso3 {
    Iso3::from_parts(Translation3::new(x, y, z), UnitQuat::from_axis_angle(&Vec3::z_axis(), yaw))
}

/// Index of the yaw ψ in a control-space configuration `(x, y, z, ψ, q1..qM)`.
pub const YAW: usize = 3;
/// Index of the first arm joint `q1` in a control-space configuration.
pub const ARM: usize = 4;

/// A configuration of the control space `(x, y, z, ψ, q1..qM)` (paper Sec. III-A: position in the world
/// frame in m, yaw in rad, the arm joints in rad or m), as the planner's paths and the trajectories'
/// rows hold it — or a velocity or acceleration in the same layout (per s, per s²): its parts by name
/// instead of by index. `position` and `yaw` need the 4 body coordinates (they index them); `arm` is
/// empty without joints.
pub trait ControlConfig {
    /// `(x, y, z)`: the body's position in the world frame (m).
    fn position(&self) -> Vec3;
    /// ψ: the body's yaw about `z_W` (rad).
    fn yaw(&self) -> f64;
    fn yaw_mut(&mut self) -> &mut f64;
    /// `q1..qM`: the arm's joints.
    fn arm(&self) -> &[f64];
    fn arm_mut(&mut self) -> &mut [f64];
    /// `T_W_B` of the body at this configuration with roll = pitch = 0 ([`body_pose_level`]).
    fn level_body_pose(&self) -> Iso3;
}

impl ControlConfig for [f64] {
    fn position(&self) -> Vec3 {
        Vec3::new(self[0], self[1], self[2])
    }
    fn yaw(&self) -> f64 {
        self[YAW]
    }
    fn yaw_mut(&mut self) -> &mut f64 {
        &mut self[YAW]
    }
    fn arm(&self) -> &[f64] {
        self.get(ARM..).unwrap_or(&[])
    }
    fn arm_mut(&mut self) -> &mut [f64] {
        self.get_mut(ARM..).unwrap_or(&mut [])
    }
    fn level_body_pose(&self) -> Iso3 {
        body_pose_level(self[0], self[1], self[2], self[YAW])
    }
}

/// Wraps an angle (rad) into `(-π, π]`.
pub fn wrap_angle(angle: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    let mut a = angle.rem_euclid(two_pi);
    if a > std::f64::consts::PI {
        a -= two_pi;
    }
    a
}

/// The shortest signed angular difference `to - from` (rad), in `(-π, π]`.
pub fn angle_difference(from: f64, to: f64) -> f64 {
    wrap_angle(to - from)
}

/// The Euclidean distance `|b − a|` between two points of the same dimension given as slices (the
/// control space's chord: m and rad alike; extra entries of the longer slice are ignored).
pub fn chord(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>().sqrt()
}

/// A joint value with its sine and cosine.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct JointAngle {
    pub q: f64,
    pub sin: f64,
    pub cos: f64,
}

impl JointAngle {
    pub fn new(q: f64) -> Self {
        let (sin, cos) = q.sin_cos();
        JointAngle { q, sin, cos }
    }

    /// `q` with its sine and cosine expanded from `near`'s ([`sin_cos_near`]).
    pub fn near(q: f64, near: &JointAngle) -> Self {
        let (sin, cos) = sin_cos_near(q, near);
        JointAngle { q, sin, cos }
    }
}

/// The largest `|q − near.q|` (rad) [`sin_cos_near`] expands in series; beyond it, libm.
pub(crate) const NEAR: f64 = 0.05;

/// `(sin q, cos q)` from a nearby angle's: with `δ = q − q₀`, `sin q = sin q₀·cos δ + cos q₀·sin δ` and
/// `cos q = cos q₀·cos δ − sin q₀·sin δ` (angle addition), `sin δ` and `cos δ` by their Taylor series
/// to δ⁹ and δ¹⁰ (Abramowitz & Stegun 4.3.65–66), whose remainders are below 10⁻²⁰ for `|δ| ≤ 0.05`:
/// within a few ulp of libm. At `q = q₀` (a step's first stage) `near`'s values; farther than [`NEAR`]
/// (or not finite), libm's `sin_cos`.
#[inline]
pub(crate) fn sin_cos_near(q: f64, near: &JointAngle) -> (f64, f64) {
    let d = q - near.q;
    if d == 0.0 {
        // The series would give exactly these (sin δ = 0, cos δ = 1).
        return (near.sin, near.cos);
    }
    if d.is_nan() || d.abs() > NEAR {
        return q.sin_cos();
    }
    let d2 = d * d;
    let term = |k: f64| d2 * (1.0 / k);
    let sin_d = d * (1.0 - term(6.0) * (1.0 - term(20.0) * (1.0 - term(42.0) * (1.0 - term(72.0)))));
    let cos_d =
        1.0 - term(2.0) * (1.0 - term(12.0) * (1.0 - term(30.0) * (1.0 - term(56.0) * (1.0 - term(90.0)))));
    (near.sin * cos_d + near.cos * sin_d, near.cos * cos_d - near.sin * sin_d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn wrap_angle_lands_in_half_open_interval() {
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(0.5) - 0.5).abs() < 1e-15);
        assert!((wrap_angle(-0.5 - 4.0 * PI) + 0.5).abs() < 1e-12);
    }

    #[test]
    fn angle_difference_takes_the_short_way_round() {
        assert!((angle_difference(3.0, -3.0) - (2.0 * PI - 6.0)).abs() < 1e-12);
    }

    #[test]
    fn a_control_config_names_its_parts() {
        let mut q = vec![1.0, 2.0, 3.0, 0.5, -0.1, 0.2];
        assert_eq!((q.position(), q.yaw(), q.arm()), (Vec3::new(1.0, 2.0, 3.0), 0.5, &[-0.1, 0.2][..]));
        *q.yaw_mut() = 0.25;
        q.arm_mut()[1] = 0.3;
        assert_eq!(q, vec![1.0, 2.0, 3.0, 0.25, -0.1, 0.3]);
        assert_eq!(q.level_body_pose(), body_pose_level(1.0, 2.0, 3.0, 0.25));
        assert!([1.0, 2.0, 3.0, 0.0].arm().is_empty(), "a robot without an arm");
    }

    #[test]
    fn rpy_is_zyx() {
        let (r, p, y) = (0.1, -0.2, 0.3);
        let expected = UnitQuat::from_axis_angle(&Vec3::z_axis(), y)
            * UnitQuat::from_axis_angle(&Vec3::y_axis(), p)
            * UnitQuat::from_axis_angle(&Vec3::x_axis(), r);
        assert!(rotation_from_rpy(r, p, y).angle_to(&expected) < 1e-14);
    }

    #[test]
    fn sine_and_cosine_near_an_angle_equal_libm_to_a_few_ulp() {
        let mut worst: f64 = 0.0;
        for i in 0..2000 {
            let q0 = -7.0 + 14.0 * (i as f64 * 0.618_033_988_749_895).fract();
            let near = JointAngle::new(q0);
            for j in 0..=40 {
                let q = q0 + NEAR * (j as f64 / 20.0 - 1.0);
                let (s, c) = sin_cos_near(q, &near);
                let (s_ref, c_ref) = q.sin_cos();
                worst = worst.max((s - s_ref).abs()).max((c - c_ref).abs());
            }
            // Beyond the series' range it is libm itself.
            let far = q0 + 2.0 * NEAR;
            assert_eq!(sin_cos_near(far, &near), far.sin_cos());
            assert!(sin_cos_near(f64::NAN, &near).0.is_nan());
        }
        assert!(worst < 1e-15, "worst deviation from libm {worst:e}");
    }
}
