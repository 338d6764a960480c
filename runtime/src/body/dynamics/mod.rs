//! Coupled floating-base dynamics of the aerial manipulator (paper eq. 2): the UAV body as a free-flying
//! rigid body (6 DOF) carrying the serial arm (M joints), with gravity, rotor thrust along body z and body
//! moments at the base origin, joint torques, and an external force on the base (wind).
//!
//! # Method
//! Featherstone's articulated-body algorithm for a floating base (Featherstone, *Rigid Body Dynamics
//! Algorithms*, Springer 2008, §7.3 and Table 9.6), O(M), in 3×3-block spatial algebra with the
//! `(angular; linear)` ordering, all spatial quantities in base coordinates (the inertial frame that
//! coincides with B at the instant of evaluation), so articulated inertias add without frame changes.
//! Gravity enters as a fictitious uniform acceleration: with `a_g = (0; g)` and `a' = a − a_g` every body's equation `I(a − a_g) + v ×* I v = f`
//! is gravity-free in `a'`, so the recursion runs without gravity and `a_base = a'_base + (0; R_W_Bᵀ g)`.
//!
//! # Conventions
//! - `W`: world, z up, gravity `g_W = (0, 0, −9.81)` m/s² by default ([`GRAVITY`]).
//! - `B`: the base (UAV body) frame at the UAV's centre of gravity, FLU axes; orientation `R_W_B` as a
//!   unit quaternion; position `p_W_B` (m).
//! - Base velocity: `v_B` (m/s) and `ω_B` (rad/s), **both expressed in `B`** (pinocchio's free-flyer
//!   convention: the spatial velocity of the base in body coordinates).
//! - Outputs: `p̈_W_B`, the classical acceleration of the base origin in `W` (m/s²);
//!   `ω̇_B = d(ω_B)/dt` in `B` (rad/s²); `q̈` (rad/s² or m/s²); and `v̇_B`, the derivative of the
//!   body-frame linear velocity (pinocchio's "spatial" linear acceleration in `B`), related by
//!   `p̈_W_B = R_W_B (v̇_B + ω_B × v_B)`.
//! - Inputs: thrust `T` (N) along `+z_B` at the base origin; moments `M_B` (N·m) about the body axes;
//!   joint torques τ (N·m for revolute, N for prismatic joints); external force `F_W` (N) in `W` applied
//!   at the base origin.
//! - Arm bodies: one rigid body per actuated joint, its frame the joint frame (z = joint axis, after the
//!   joint motion). For standard DH the link frame `L_i = J_i · Tx(a_i)·Rx(α_i)`; for modified DH
//!   `L_i = J_i`. Link inertias are given in `L_i` ([`crate::base::model::Link`]) and moved into the body frame
//!   once at build time; fixed rows are merged into the body before them (into the base when no joint
//!   precedes them).
//!
//! # Hot path
//! [`FloatingBaseModel`] is built once from [`crate::base::model::Robot`]; [`FloatingBaseModel::forward_dynamics`]
//! takes `&self` and writes into a [`DynamicsOutput`] (which carries the per-body scratch), so it neither
//! allocates nor needs locking (one output per thread). The pass itself (`lanes`) is written once over
//! its number type: `f64` for one state, `f64x2` for two states of one model evaluated together in SIMD
//! lanes (a sweep's two flights of a trial), each lane bit for bit the one-state evaluation.

mod error;
pub(crate) mod lanes;
pub(crate) mod spatial;

pub use error::DynamicsError;

use crate::base::math::{JointAngle, Mat3, UnitQuat, Vec3, sin_cos_near};
use crate::base::model::{DhConvention, JointKind, Link, Robot};
use crate::body::kinematics::MatPose;
use crate::body::kinematics::arm_chain::check_row;
use spatial::{Inertia6, M3, Spatial, Sym3, V3, motion_to_child};

/// Magnitude of gravity (m/s²) used by [`FloatingBaseModel::new`] (the value of the reference fixture and
/// of most ROS simulators).
pub const GRAVITY: f64 = 9.81;

/// The smallest joint-space articulated inertia D (kg·m² or kg) accepted; below it the joint is singular.
const MIN_JOINT_INERTIA: f64 = 1e-15;

/// The motion subspace of a joint in its body frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Axis {
    /// Rotation about z: `S = (e_z; 0)`.
    RevoluteZ,
    /// Translation along z: `S = (0; e_z)`.
    PrismaticZ,
}

/// One arm body (moved by one joint), precomputed.
#[derive(Debug, Clone, PartialEq)]
struct Body {
    /// `T_parent_body` at joint value 0 (the joint motion is applied after it, about/along its z).
    tree: MatPose,
    axis: Axis,
    /// Rigid spatial inertia in the body frame.
    inertia: Inertia6,
    mass: f64,
    /// `m · c` (kg·m), the first mass moment in the body frame.
    mass_moment: Vec3,
    /// Rotational inertia about the body's centre of mass, body axes (kg·m²).
    inertia_com: Sym3,
    /// Centre of mass in the body frame (m); the origin for a massless body.
    com: Vec3,
}

impl Body {
    /// `T_parent_body(q) = tree · Rz(q)` or `tree · Tz(q)`.
    #[inline]
    fn pose(&self, q: f64) -> MatPose {
        self.pose_trig(q, q.sin_cos())
    }

    /// [`Self::pose`] with `(sin q, cos q)` given (unused for a prismatic joint).
    #[inline]
    fn pose_trig(&self, q: f64, (s, c): (f64, f64)) -> MatPose {
        let r = &self.tree.rotation;
        match self.axis {
            Axis::RevoluteZ => {
                let (x, y) = (r.column(0).into_owned(), r.column(1).into_owned());
                let col0 = x * c + y * s;
                let col1 = y * c - x * s;
                MatPose {
                    rotation: Mat3::from_columns(&[col0, col1, r.column(2).into_owned()]),
                    translation: self.tree.translation,
                }
            }
            Axis::PrismaticZ => {
                MatPose { rotation: *r, translation: self.tree.translation + r.column(2).into_owned() * q }
            }
        }
    }

    /// `S · q̇`.
    #[inline]
    fn joint_motion(&self, qd: f64) -> Spatial {
        match self.axis {
            Axis::RevoluteZ => Spatial::new(&Vec3::new(0.0, 0.0, qd), &Vec3::zeros()),
            Axis::PrismaticZ => Spatial::new(&Vec3::zeros(), &Vec3::new(0.0, 0.0, qd)),
        }
    }
}

/// The state of the floating-base system. Build with [`FloatingBaseModel::new_state`] for the right sizes.
#[derive(Debug, Clone, PartialEq)]
pub struct FloatingBaseState {
    /// `p_W_B`, the base origin in the world (m).
    pub position_world: Vec3,
    /// `R_W_B` (kept unit by the caller's integrator).
    pub orientation: UnitQuat,
    /// `v_B`, the base origin's velocity in body axes (m/s).
    pub linear_velocity_body: Vec3,
    /// `ω_B` in body axes (rad/s).
    pub angular_velocity_body: Vec3,
    /// Joint positions q (M values).
    pub q: Vec<f64>,
    /// Joint velocities q̇ (M values).
    pub qd: Vec<f64>,
}

/// The inputs of one forward-dynamics evaluation. Build with [`FloatingBaseModel::new_inputs`].
#[derive(Debug, Clone, PartialEq)]
pub struct DynamicsInputs {
    /// Net rotor thrust along `+z_B` at the base origin (N).
    pub thrust: f64,
    /// Body moments about the base axes (N·m).
    pub moments_body: Vec3,
    /// Joint torques τ (N·m or N), M values.
    pub joint_torques: Vec<f64>,
    /// External force on the base origin in world axes (N), e.g. wind.
    pub external_force_world: Vec3,
}

/// The result of [`FloatingBaseModel::forward_dynamics`]. Build with [`FloatingBaseModel::new_output`].
#[derive(Debug, Clone)]
pub struct DynamicsOutput {
    /// `p̈_W_B`: classical acceleration of the base origin, world axes (m/s²).
    pub base_linear_acceleration_world: Vec3,
    /// `ω̇_B`, body axes (rad/s²).
    pub base_angular_acceleration_body: Vec3,
    /// `v̇_B = d(v_B)/dt`, body axes (m/s²) (pinocchio's spatial linear acceleration of the base).
    pub base_spatial_linear_acceleration_body: Vec3,
    /// q̈ (M values).
    pub qdd: Vec<f64>,
    /// The pass quantities of the last one-state evaluation (read by
    /// [`FloatingBaseModel::joint_torque_response`]).
    scratch: lanes::Scratch,
    response_u: Vec<f64>,
    /// The pass quantities of both lanes of [`FloatingBaseModel::forward_dynamics_near_pair`] (in the
    /// first lane's output).
    lanes: Vec<lanes::BodyLanes<wide::f64x2>>,
}

/// The floating-base model: base inertia and the arm's bodies, precomputed from a [`Robot`].
#[derive(Debug, Clone, PartialEq)]
pub struct FloatingBaseModel {
    gravity_world: Vec3,
    base_inertia: Inertia6,
    /// `m · c` of everything rigidly attached to the base (kg·m, body axes).
    base_mass_moment: Vec3,
    bodies: Vec<Body>,
    total_mass: f64,
}

impl FloatingBaseModel {
    /// Builds the model with gravity `(0, 0, −GRAVITY)`.
    pub fn new(robot: &Robot) -> Result<Self, DynamicsError> {
        Self::with_gravity(robot, Vec3::new(0.0, 0.0, -GRAVITY))
    }

    /// Builds the model with the given gravity vector in `W` (m/s²).
    pub fn with_gravity(robot: &Robot, gravity_world: Vec3) -> Result<Self, DynamicsError> {
        Self::with_body_com(robot, gravity_world, Vec3::zeros())
    }

    /// Builds the model with the UAV body's centre of mass at `body_com` (m, body axes) instead of the
    /// base origin (where the thrust acts): the body's rigid inertia `Inertia6::rigid(m, c, Ī)`, with
    /// the robot's inertia taken about that centre of mass (an airframe built off its design centre).
    pub fn with_body_com(robot: &Robot, gravity_world: Vec3, body_com: Vec3) -> Result<Self, DynamicsError> {
        check_vec3("body centre of mass", &body_com)?;
        if !gravity_world.iter().all(|v| v.is_finite()) {
            return Err(DynamicsError::BadGravity);
        }
        let uav = &robot.uav;
        if !(uav.mass.is_finite() && uav.mass > 0.0) {
            return Err(DynamicsError::BadBodyMass(uav.mass));
        }
        if !is_inertia_valid(&uav.inertia, true) {
            return Err(DynamicsError::BadBodyInertia);
        }
        let mut model = FloatingBaseModel {
            gravity_world,
            base_inertia: Inertia6::rigid(uav.mass, &V3::splat(&body_com), &Sym3::from_upper(&uav.inertia)),
            base_mass_moment: uav.mass * body_com,
            bodies: Vec::new(),
            total_mass: uav.mass,
        };
        if let Some(arm) = &robot.arm {
            if arm.links.len() != arm.rows.len() {
                return Err(DynamicsError::LinkCount { rows: arm.rows.len(), links: arm.links.len() });
            }
            let mount = &arm.mount;
            let mount_ok = mount.translation.vector.iter().all(|v| v.is_finite())
                && mount.rotation.coords.iter().all(|v| v.is_finite());
            if !mount_ok {
                return Err(crate::body::kinematics::KinematicsError::BadMount.into());
            }
            // `t` is T_{current body}_{L_i}: the latest DH frame in the frame of the body it moves with.
            let mut t = MatPose::from_iso(mount);
            for (i, (row, link)) in arm.rows.iter().zip(&arm.links).enumerate() {
                check_row(i, row)?;
                let rot_z = |theta: f64, d: f64| MatPose {
                    rotation: *UnitQuat::from_axis_angle(&Vec3::z_axis(), theta)
                        .to_rotation_matrix()
                        .matrix(),
                    translation: Vec3::new(0.0, 0.0, d),
                };
                let rot_x = |alpha: f64, a: f64| MatPose {
                    rotation: *UnitQuat::from_axis_angle(&Vec3::x_axis(), alpha)
                        .to_rotation_matrix()
                        .matrix(),
                    translation: Vec3::new(a, 0.0, 0.0),
                };
                let axis = match row.joint {
                    JointKind::Revolute => Some(Axis::RevoluteZ),
                    JointKind::Prismatic => Some(Axis::PrismaticZ),
                    JointKind::Fixed => None,
                };
                match (axis, arm.convention) {
                    (None, DhConvention::Standard) => {
                        t = t.compose(&rot_z(row.theta_offset, row.d)).compose(&rot_x(row.alpha, row.a));
                    }
                    (None, DhConvention::Modified) => {
                        t = t.compose(&rot_x(row.alpha, row.a)).compose(&rot_z(row.theta_offset, row.d));
                    }
                    (Some(axis), DhConvention::Standard) => {
                        let tree = t.compose(&rot_z(row.theta_offset, row.d));
                        model.push_body(tree, axis);
                        t = rot_x(row.alpha, row.a);
                    }
                    (Some(axis), DhConvention::Modified) => {
                        let tree =
                            t.compose(&rot_x(row.alpha, row.a)).compose(&rot_z(row.theta_offset, row.d));
                        model.push_body(tree, axis);
                        t = MatPose::identity();
                    }
                }
                model.attach_link(i, link, &t)?;
            }
        }
        // Probe: a singular joint (massless subtree) is a model error, found now rather than mid-flight.
        let state = model.new_state();
        let inputs = model.new_inputs();
        let mut out = model.new_output();
        model.forward_dynamics(&state, &inputs, &mut out)?;
        Ok(model)
    }

    fn push_body(&mut self, tree: MatPose, axis: Axis) {
        self.bodies.push(Body {
            tree,
            axis,
            inertia: Inertia6::ZERO,
            mass: 0.0,
            mass_moment: Vec3::zeros(),
            inertia_com: Sym3::ZERO,
            com: Vec3::zeros(),
        });
    }

    /// Adds link `index` (given in its DH frame, which is `t` in the current body) to the current body.
    fn attach_link(&mut self, index: usize, link: &Link, t: &MatPose) -> Result<(), DynamicsError> {
        if !(link.mass.is_finite() && link.mass >= 0.0) {
            return Err(DynamicsError::BadLink { link: index + 1, problem: "mass must be finite and >= 0" });
        }
        if !link.com.iter().all(|v| v.is_finite()) {
            return Err(DynamicsError::BadLink { link: index + 1, problem: "centre of mass is not finite" });
        }
        if !is_inertia_valid(&link.inertia, false) {
            return Err(DynamicsError::BadLink {
                link: index + 1,
                problem: "inertia must be finite, symmetric and positive semi-definite",
            });
        }
        let com = t.transform_point(&link.com);
        let inertia_com = Sym3::from_upper(&link.inertia).rotated(&M3::splat(&t.rotation));
        let rigid = Inertia6::rigid(link.mass, &V3::splat(&com), &inertia_com);
        self.total_mass += link.mass;
        match self.bodies.last_mut() {
            Some(body) => {
                body.inertia.add_assign(&rigid);
                body.mass += link.mass;
                body.mass_moment += link.mass * com;
                // Ī about the new centre of mass: the 3×3 block of the summed inertia shifted back.
                if body.mass > 0.0 {
                    body.com = body.mass_moment / body.mass;
                    let cx = spatial::skew(&body.com);
                    body.inertia_com = Sym3::from_upper(&(body.inertia.a.to_mat() + body.mass * cx * cx));
                } else {
                    body.com = Vec3::zeros();
                    body.inertia_com = body.inertia.a;
                }
            }
            None => {
                self.base_inertia.add_assign(&rigid);
                self.base_mass_moment += link.mass * com;
            }
        }
        Ok(())
    }

    /// Number of arm joints M.
    pub fn dof(&self) -> usize {
        self.bodies.len()
    }

    /// Gravity in `W` (m/s²).
    pub fn gravity_world(&self) -> Vec3 {
        self.gravity_world
    }

    /// Total mass of body and arm (kg).
    pub fn total_mass(&self) -> f64 {
        self.total_mass
    }

    /// A state at rest at the world origin, level, q = 0.
    pub fn new_state(&self) -> FloatingBaseState {
        FloatingBaseState {
            position_world: Vec3::zeros(),
            orientation: UnitQuat::identity(),
            linear_velocity_body: Vec3::zeros(),
            angular_velocity_body: Vec3::zeros(),
            q: vec![0.0; self.dof()],
            qd: vec![0.0; self.dof()],
        }
    }

    /// Zero inputs of the right sizes.
    pub fn new_inputs(&self) -> DynamicsInputs {
        DynamicsInputs {
            thrust: 0.0,
            moments_body: Vec3::zeros(),
            joint_torques: vec![0.0; self.dof()],
            external_force_world: Vec3::zeros(),
        }
    }

    /// An output (with its scratch) of the right sizes.
    pub fn new_output(&self) -> DynamicsOutput {
        DynamicsOutput {
            base_linear_acceleration_world: Vec3::zeros(),
            base_angular_acceleration_body: Vec3::zeros(),
            base_spatial_linear_acceleration_body: Vec3::zeros(),
            qdd: vec![0.0; self.dof()],
            scratch: lanes::Scratch::new(self.dof()),
            response_u: vec![0.0; self.dof()],
            lanes: vec![lanes::BodyLanes::ZERO; self.dof()],
        }
    }

    /// Centre of mass of the whole system (body + arm) in body axes, relative to the base origin (m), for
    /// joint values `q`: `c = (Σ m_k · T_B_k · c_k) / Σ m_k`.
    pub fn com_in_body(&self, q: &[f64]) -> Result<Vec3, DynamicsError> {
        check_slice("q", q, self.dof())?;
        let mut moment = self.base_mass_moment;
        let mut t = MatPose::identity();
        for (body, &qk) in self.bodies.iter().zip(q) {
            t = t.compose(&body.pose(qk));
            moment += t.rotation * body.mass_moment + body.mass * t.translation;
        }
        Ok(moment / self.total_mass)
    }

    /// [`Self::com_in_body`] at the joint values of `angles` (their `q` and trigonometric values), from
    /// the tip inward: with `h_k` the first mass moment of bodies k… about body k's origin in its axes
    /// and `m_k…` their mass, `h_k = m_k c_k + R_{k+1} h_{k+1} + m_{k+1…} t_{k+1}` (`(R, t)` a body's pose
    /// in its parent, `T_parent_body(q)`), and `c = (m_B c_B + R_1 h_1 + m_{1…} t_1) / Σ m`: one rotation
    /// of a vector per body instead of a composed pose.
    pub(crate) fn com_in_body_at(&self, angles: &[JointAngle]) -> Vec3 {
        // The moment and mass of the bodies after the current one, in the current one's parent axes.
        let (mut moment, mut mass) = (Vec3::zeros(), 0.0);
        for (body, a) in self.bodies.iter().zip(angles).rev() {
            let h = body.mass_moment + moment;
            mass += body.mass;
            let r = &body.tree.rotation;
            moment = match body.axis {
                Axis::RevoluteZ => {
                    let turned = Vec3::new(a.cos * h.x - a.sin * h.y, a.sin * h.x + a.cos * h.y, h.z);
                    r * turned + mass * body.tree.translation
                }
                Axis::PrismaticZ => r * h + mass * (body.tree.translation + r.column(2).into_owned() * a.q),
            };
        }
        (self.base_mass_moment + moment) / self.total_mass
    }

    /// Centre of mass of the whole system in the world (m): `p_W_B + R_W_B · com_in_body(q)`.
    pub fn com_in_world(&self, state: &FloatingBaseState) -> Result<Vec3, DynamicsError> {
        check_vec3("position_world", &state.position_world)?;
        check_quat(&state.orientation)?;
        Ok(state.position_world + state.orientation * self.com_in_body(&state.q)?)
    }

    /// Kinetic energy of the system (J): `½ Σ v_kᵀ I_k v_k` over the base and the arm bodies.
    pub fn kinetic_energy(&self, state: &FloatingBaseState) -> Result<f64, DynamicsError> {
        check_state(state, self.dof())?;
        let v0 = Spatial::new(&state.angular_velocity_body, &state.linear_velocity_body);
        let mut energy = 0.5 * v0.dot(&self.base_inertia.mul(&v0));
        let mut v = v0;
        for ((body, &q), &qd) in self.bodies.iter().zip(&state.q).zip(&state.qd) {
            v = motion_to_child(&body.pose(q), &v).add(&body.joint_motion(qd));
            energy += 0.5 * v.dot(&body.inertia.mul(&v));
        }
        Ok(energy)
    }

    /// Potential energy in gravity (J): `−M_total · g_W · com_W`.
    pub fn potential_energy(&self, state: &FloatingBaseState) -> Result<f64, DynamicsError> {
        Ok(-self.total_mass * self.gravity_world.dot(&self.com_in_world(state)?))
    }

    /// Forward dynamics: base and joint accelerations from state and inputs (see the module docs for
    /// frames and units). Allocation-free; errors on wrong sizes, non-finite values or a singular
    /// articulated inertia.
    pub fn forward_dynamics(
        &self,
        state: &FloatingBaseState,
        inputs: &DynamicsInputs,
        out: &mut DynamicsOutput,
    ) -> Result<(), DynamicsError> {
        let n = self.dof();
        check_state(state, n)?;
        check_inputs(inputs, n)?;
        self.forward_dynamics_sized(state, inputs, out)
    }

    /// [`Self::forward_dynamics`] without the finiteness checks of the state and inputs, for a caller
    /// that built them with [`Self::new_state`] and [`Self::new_inputs`] and checks its own state (the
    /// simulator's integrator does after every step). Sizes are still checked and a non-finite result is
    /// still an error.
    pub(crate) fn forward_dynamics_sized(
        &self,
        state: &FloatingBaseState,
        inputs: &DynamicsInputs,
        out: &mut DynamicsOutput,
    ) -> Result<(), DynamicsError> {
        self.check_sizes(state, inputs, out, self.dof())?;
        for (s, &q) in out.scratch.bodies.iter_mut().zip(&state.q) {
            s.sin_cos = q.sin_cos();
        }
        self.articulated_body(state, inputs, out)
    }

    /// [`Self::forward_dynamics_sized`] at joint values close to `near` (one per joint, e.g. the start
    /// of an integration step): each `(sin q, cos q)` comes from `near`'s by the angle-addition formulas
    /// ([`sin_cos_near`]) instead of a libm call.
    pub(crate) fn forward_dynamics_near(
        &self,
        state: &FloatingBaseState,
        inputs: &DynamicsInputs,
        out: &mut DynamicsOutput,
        near: &[JointAngle],
    ) -> Result<(), DynamicsError> {
        self.check_sizes(state, inputs, out, near.len())?;
        for ((s, &q), angle) in out.scratch.bodies.iter_mut().zip(&state.q).zip(near) {
            s.sin_cos = sin_cos_near(q, angle);
        }
        self.articulated_body(state, inputs, out)
    }

    /// Every per-joint slice of the state, inputs and output (and `joint_values`, the length of any
    /// other per-joint input) has M entries.
    fn check_sizes(
        &self,
        state: &FloatingBaseState,
        inputs: &DynamicsInputs,
        out: &DynamicsOutput,
        joint_values: usize,
    ) -> Result<(), DynamicsError> {
        let n = self.dof();
        let lengths = [state.q.len(), state.qd.len(), inputs.joint_torques.len(), joint_values];
        if let Some(&got) = lengths.iter().find(|&&len| len != n) {
            return Err(DynamicsError::WrongArity { what: "state or inputs", expected: n, got });
        }
        if out.qdd.len() != n || out.scratch.bodies.len() != n {
            return Err(DynamicsError::WrongArity { what: "output", expected: n, got: out.qdd.len() });
        }
        Ok(())
    }

    /// The joint-space mass matrix of the whole system, `(6 + M)²`, for the generalised velocity
    /// `(ω_B; v_B; q̇)` (base twist in body axes, angular first). Computed column by column from the
    /// kinetic energy's quadratic form; for tests and analysis, not the hot path (it allocates).
    pub fn mass_matrix(&self, q: &[f64]) -> Result<crate::base::math::DMat, DynamicsError> {
        let n = self.dof();
        check_slice("q", q, n)?;
        let dim = 6 + n;
        let mut state = self.new_state();
        state.q.copy_from_slice(q);
        let mut m = crate::base::math::DMat::zeros(dim, dim);
        let energy_of = |state: &mut FloatingBaseState, velocity: &[f64]| -> Result<f64, DynamicsError> {
            state.angular_velocity_body = Vec3::new(velocity[0], velocity[1], velocity[2]);
            state.linear_velocity_body = Vec3::new(velocity[3], velocity[4], velocity[5]);
            state.qd.copy_from_slice(&velocity[6..]);
            self.kinetic_energy(state)
        };
        let mut e = vec![0.0; dim];
        let mut diag = vec![0.0; dim];
        for i in 0..dim {
            e.iter_mut().for_each(|v| *v = 0.0);
            e[i] = 1.0;
            diag[i] = 2.0 * energy_of(&mut state, &e)?;
            m[(i, i)] = diag[i];
        }
        for i in 0..dim {
            for j in 0..i {
                e.iter_mut().for_each(|v| *v = 0.0);
                e[i] = 1.0;
                e[j] = 1.0;
                let both = 2.0 * energy_of(&mut state, &e)?;
                let value = 0.5 * (both - diag[i] - diag[j]);
                m[(i, j)] = value;
                m[(j, i)] = value;
            }
        }
        Ok(m)
    }
}

/// The base's accelerations from the pass's gravity-free `a' = (ω̇; a'_lin)` (body axes): `ω̇_B`,
/// `v̇_B = a'_lin + R_W_Bᵀ g_W` (the inertial frame's gravity, body axes) and the classical acceleration
/// of the base origin in the world, `p̈_W_B = R_W_B (v̇_B + ω_B × v_B)`.
fn finish_output(
    model: &FloatingBaseModel,
    state: &FloatingBaseState,
    r_world_body: &Mat3,
    omega_dot: Vec3,
    a_lin: Vec3,
) -> (Vec3, Vec3, Vec3) {
    let v_dot = a_lin + r_world_body.tr_mul(&model.gravity_world);
    let world = r_world_body * (v_dot + state.angular_velocity_body.cross(&state.linear_velocity_body));
    (omega_dot, v_dot, world)
}

/// Finite, symmetric (to 1e-9 relative) and positive semi-definite (definite when `strict`).
fn is_inertia_valid(inertia: &Mat3, strict: bool) -> bool {
    if !inertia.iter().all(|v| v.is_finite()) {
        return false;
    }
    let scale = inertia.abs().max().max(f64::MIN_POSITIVE);
    if (inertia - inertia.transpose()).abs().max() > 1e-9 * scale {
        return false;
    }
    let eigen = inertia.symmetric_eigenvalues();
    let min = eigen.min();
    if strict { min > 0.0 } else { min >= -1e-12 * scale }
}

fn check_slice(what: &'static str, values: &[f64], expected: usize) -> Result<(), DynamicsError> {
    if values.len() != expected {
        return Err(DynamicsError::WrongArity { what, expected, got: values.len() });
    }
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(DynamicsError::NonFinite { what, index }),
        None => Ok(()),
    }
}

fn check_vec3(what: &'static str, v: &Vec3) -> Result<(), DynamicsError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(DynamicsError::NonFinite { what, index }),
        None => Ok(()),
    }
}

/// Largest deviation of the orientation quaternion's norm from 1 the dynamics accept: wide enough for
/// an integrator's intermediate stages (midpoint or RK4 at 1 kHz drift by ~1e-6 at 10 rad/s), narrow enough to
/// refuse a zero or a scaled quaternion, which would scale gravity and the thrust with it.
pub(crate) const UNIT_QUATERNION_TOLERANCE: f64 = 1e-3;

fn check_quat(q: &UnitQuat) -> Result<(), DynamicsError> {
    if let Some(index) = q.coords.iter().position(|x| !x.is_finite()) {
        return Err(DynamicsError::NonFinite { what: "orientation", index });
    }
    let norm = q.coords.norm();
    if (norm - 1.0).abs() > UNIT_QUATERNION_TOLERANCE {
        return Err(DynamicsError::NotUnitOrientation { norm });
    }
    Ok(())
}

fn check_state(state: &FloatingBaseState, n: usize) -> Result<(), DynamicsError> {
    check_vec3("position_world", &state.position_world)?;
    check_quat(&state.orientation)?;
    check_vec3("linear_velocity_body", &state.linear_velocity_body)?;
    check_vec3("angular_velocity_body", &state.angular_velocity_body)?;
    check_slice("q", &state.q, n)?;
    check_slice("qd", &state.qd, n)
}

fn check_inputs(inputs: &DynamicsInputs, n: usize) -> Result<(), DynamicsError> {
    if !inputs.thrust.is_finite() {
        return Err(DynamicsError::NonFinite { what: "thrust", index: 0 });
    }
    check_vec3("moments_body", &inputs.moments_body)?;
    check_vec3("external_force_world", &inputs.external_force_world)?;
    check_slice("joint_torques", &inputs.joint_torques, n)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The inward recursion of the centre of mass equals the composed poses' sum, for revolute and
    /// prismatic joints.
    #[test]
    fn the_centre_of_mass_from_the_tip_inward_equals_the_sum_over_composed_poses() {
        let revolute = crate::base::model::test_robots::paper_robot();
        let mut prismatic = revolute.clone();
        if let Some(arm) = prismatic.arm.as_mut() {
            arm.rows[1].joint = JointKind::Prismatic;
            arm.joints[1].position = [0.0, 0.2];
        }
        for robot in [revolute, prismatic] {
            let model = FloatingBaseModel::new(&robot).unwrap();
            for q in [[0.0, 0.1, 0.0], [0.4, 0.15, -1.2], [-2.5, 0.05, 2.9]] {
                let angles: Vec<JointAngle> = q.iter().map(|&v| JointAngle::new(v)).collect();
                let composed = model.com_in_body(&q).unwrap();
                let inward = model.com_in_body_at(&angles);
                assert!((composed - inward).norm() < 1e-15, "{composed:?} vs {inward:?}");
                assert!(composed.norm() > 1e-3, "the arm moves the centre of mass");
            }
        }
    }
}
