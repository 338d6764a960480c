//! Model-in-the-loop simulation of the aerial manipulator (paper Sec. III-C1): the planned trajectory is
//! flown through the coupled UAV + arm dynamics under a position and attitude controller, to learn the
//! roll and pitch the planner ignored (paper eq. 6: the executed trajectory in full generalised
//! coordinates).
//!
//! Loop structure (all rates from [`SimulationSettings`]):
//! - every position-controller tick (default 100 Hz, the sampling rate of the trajectory, eq. 5): the
//!   position loop ([`controller::PositionController`]) turns the reference position, velocity,
//!   acceleration and yaw into a desired force and attitude; the joint servos' feed-forward torque is
//!   recomputed (the torque that gives the reference joint acceleration in the current state: computed
//!   torque on the coupled model, from `q̈ = b + A·τ`: one forward-dynamics call and its joint-torque
//!   response), and
//!   with it the joint-space inertia `A⁻¹` the servos' feedback is scaled by;
//! - every dynamics step (default 1 kHz): the attitude loop ([`controller::AttitudeController`]) with the
//!   static moment of the arm's weight as feed-forward, rotor allocation with per-rotor saturation (yaw
//!   de-prioritised, [`crate::body::actuation::Allocation::forces_from_wrench_yaw_last`]), the
//!   joint servos' feedback on top of the feed-forward, `τ = τ_ff + A⁻¹·(k_p·e + k_d·ė)` (so each joint's
//!   error obeys `ë + k_d·ė + k_p·e = 0` on the model whatever its inertia; torques clamped to the
//!   joint's limit), disturbances, and one integration step of the plant (`plant`: the explicit midpoint
//!   rule by default, or RK4, [`crate::base::model::Integrator`]).
//!
//! Two flights of one reference through equal plants (a sweep's compensated and uncompensated
//! flights) can step in lockstep (`Simulator::fly_pair`): their dynamics share the two SIMD lanes
//! of one evaluation (`body::dynamics::lanes`) and each flight is bit for bit the one flown
//! alone.
//!
//! Samples are recorded at the dynamics step nearest their time (at the default rates every sample
//! time is a step's), except the last: a trajectory sampled at a fixed rate ends exactly at its end,
//! between two steps in general, and the final step is shortened to land on it, so the last recorded
//! state is of its own time (its finite differences with the sample before stay exact).
//!
//! The controller knows the nominal robot; the plant can be perturbed ([`Disturbances`]: mass and
//! inertia errors, wind, gusts). Instead of the model, recorded flight data can be the attitude source
//! ([`AttitudeSource::Recorded`], the paper's suggestion).

pub mod controller;
pub mod hooks;
pub(crate) mod plant;

use crate::base::math::{ARM, ControlConfig, Iso3, Mat3, Rot3, Translation3, UnitQuat, Vec3};
use crate::base::model::{AttitudeSource, Disturbances, JointLimits, Robot, SimulationSettings};
use crate::body::actuation::{ActuationError, Allocation, RotorForces, UavWrench};
use crate::body::dynamics::{DynamicsError, FloatingBaseModel};
use amc_toppra::{SampledTrajectory, TrajectoryError};
use controller::{
    AttitudeController, AttitudeSetpoint, PositionController, PositionReference, WrenchCommand,
};
use plant::{JOINTS, OMEGA, POS, Plant, VEL, is_upside_down, orientation_of, vec3_at};
use serde::{Deserialize, Serialize};

/// The executed trajectory (paper eq. 6): at every sample time of the reference, the simulated body
/// pose and velocity, the arm's actual joints, and what the rotors did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct SimulatedTrajectory {
    /// Sample times (s), those of the reference.
    pub t: Vec<f64>,
    /// `p_W_B` (m).
    pub body_position: Vec<Vec3>,
    /// `R_W_B`, with the simulated roll and pitch.
    pub body_orientation: Vec<UnitQuat>,
    /// `ṗ_W_B` in world axes (m/s).
    pub body_velocity: Vec<Vec3>,
    /// `ω_B` in body axes (rad/s).
    pub body_angular_velocity: Vec<Vec3>,
    /// Actual joint positions (rad or m).
    pub arm_q: Vec<Vec<f64>>,
    /// Actual joint velocities.
    pub arm_qd: Vec<Vec<f64>>,
    /// Collective thrust the rotors produced at the sample (N); empty when the attitude came from a
    /// recording, which carries no thrust.
    pub thrust: Vec<f64>,
    /// Whether any rotor saturated during the controller period ending at the sample.
    pub saturated: Vec<bool>,
    /// Each rotor's thrust at the sample (N), `[sample][rotor]`; empty for recorded attitude data.
    pub rotor_thrust: Vec<Vec<f64>>,
    /// Total time with at least one rotor saturated (s).
    pub saturation_time: f64,
}

impl SimulatedTrajectory {
    /// An empty trajectory at the sample times `t`, with room for every sample (a run then never
    /// reallocates its columns).
    pub fn with_times(t: &[f64]) -> SimulatedTrajectory {
        let n = t.len();
        SimulatedTrajectory {
            t: t.to_vec(),
            body_position: Vec::with_capacity(n),
            body_orientation: Vec::with_capacity(n),
            body_velocity: Vec::with_capacity(n),
            body_angular_velocity: Vec::with_capacity(n),
            arm_q: Vec::with_capacity(n),
            arm_qd: Vec::with_capacity(n),
            thrust: Vec::with_capacity(n),
            saturated: Vec::with_capacity(n),
            rotor_thrust: Vec::with_capacity(n),
            saturation_time: 0.0,
        }
    }

    /// `T_W_B` at sample `k`.
    pub fn body_pose(&self, k: usize) -> Option<Iso3> {
        let p = self.body_position.get(k)?;
        let r = self.body_orientation.get(k)?;
        Some(Iso3::from_parts(Translation3::from(*p), *r))
    }

    /// Angle between body z and world z at sample `k` (rad).
    pub fn tilt(&self, k: usize) -> Option<f64> {
        self.body_orientation.get(k).map(tilt_of)
    }

    /// Largest tilt over the trajectory (rad).
    pub fn max_tilt(&self) -> f64 {
        self.body_orientation.iter().map(tilt_of).fold(0.0, f64::max)
    }
}

fn tilt_of(r: &UnitQuat) -> f64 {
    (r * Vec3::z()).z.clamp(-1.0, 1.0).acos()
}

/// Why a simulation could not run or did not finish.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    #[error(transparent)]
    Dynamics(#[from] DynamicsError),
    #[error(transparent)]
    Actuation(#[from] ActuationError),
    #[error("reference trajectory: {0}")]
    Reference(#[from] TrajectoryError),
    #[error(
        "the dynamics rate ({dynamics_rate} Hz) must be a positive whole multiple of the controller rate ({controller_rate} Hz)"
    )]
    Rates { dynamics_rate: f64, controller_rate: f64 },
    #[error("the arm reference has {got} joints, the robot {expected}")]
    ArmArity { expected: usize, got: usize },
    #[error("the simulation diverged at t = {t:.3} s ({reason})")]
    Diverged { t: f64, reason: &'static str },
    #[error("the recorded attitude data is unusable: {reason}")]
    Recording { reason: String },
    #[error("the maximum tilt must be in (0, 90°), got {0} rad")]
    MaxTilt(f64),
    #[error("the arm reference ended early: {0}")]
    ArmReference(String),
    #[error("a simulation thread panicked (a bug in amc)")]
    Panicked,
}

/// Where a run takes the arm's reference from: position, velocity and acceleration at each dynamics
/// step's time, asked for in increasing time. A feed may compute its samples on demand (the
/// compensation streams them while the previous iteration is still being simulated).
pub trait ArmFeed {
    /// Writes the reference at time `t` (s) into the three slices (M values each).
    fn evaluate(&mut self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) -> Result<(), SimError>;
}

/// A complete sampled arm trajectory as a feed.
pub(crate) struct TrajectoryFeed<'a> {
    trajectory: &'a SampledTrajectory,
    cursor: usize,
}

impl<'a> TrajectoryFeed<'a> {
    pub(crate) fn new(trajectory: &'a SampledTrajectory) -> Self {
        TrajectoryFeed { trajectory, cursor: 0 }
    }
}

impl ArmFeed for TrajectoryFeed<'_> {
    fn evaluate(&mut self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) -> Result<(), SimError> {
        self.trajectory.evaluate_forward(t, &mut self.cursor, q, qd, qdd);
        Ok(())
    }
}

/// A simulator for one robot and one set of settings; reuse it for several runs (compensation
/// iterations) so its buffers are allocated once. Runs carry no state from one to the next (the
/// controllers are stateless and every buffer is rewritten before it is read), so a clone gives the
/// same results.
#[derive(Clone)]
pub struct Simulator {
    plant: Plant,
    /// The controller's model (nominal robot): feed-forward torques, CoM, mass.
    nominal: Plant,
    allocation: Allocation,
    position: PositionController,
    attitude: AttitudeController,
    settings: SimulationSettings,
    joints: Vec<JointLimits>,
    /// `A⁻¹`, the joint-space inertia of the coupled system at the last controller tick (row-major M×M).
    joint_inertia: Vec<f64>,
    /// The feed-forward's buffers, allocated once.
    feedforward: FeedforwardScratch,
    dof: usize,
    steps_per_control: usize,
    h: f64,
}

impl Simulator {
    /// Builds the plant (with the settings' mass and inertia errors applied to the body), the controller
    /// (on the nominal robot) and the rotor allocation. `max_tilt` bounds the commanded tilt (rad).
    pub fn new(robot: &Robot, settings: &SimulationSettings, max_tilt: f64) -> Result<Simulator, SimError> {
        let ratio = settings.dynamics_rate / settings.controller_rate;
        let steps = ratio.round();
        if !(ratio.is_finite() && steps >= 1.0 && (ratio - steps).abs() < 1e-9 * ratio) {
            return Err(SimError::Rates {
                dynamics_rate: settings.dynamics_rate,
                controller_rate: settings.controller_rate,
            });
        }
        if !(max_tilt > 0.0 && max_tilt < std::f64::consts::FRAC_PI_2) {
            return Err(SimError::MaxTilt(max_tilt));
        }
        let nominal_model = FloatingBaseModel::new(robot)?;
        let mut perturbed = robot.clone();
        perturbed.uav.mass *= 1.0 + settings.disturbances.mass_error;
        perturbed.uav.inertia *= 1.0 + settings.disturbances.inertia_error;
        let plant = Plant::new(FloatingBaseModel::new(&perturbed)?);
        let dof = nominal_model.dof();
        let q0 = vec![0.0; dof];
        let mass_matrix = nominal_model.mass_matrix(&q0)?;
        // Generalised velocity (ω_B; v_B; q̇): the top-left 3×3 block is the composite rotational inertia
        // about the base origin; the joint diagonal follows the 6 base rows.
        let inertia: Mat3 = mass_matrix.fixed_view::<3, 3>(0, 0).into_owned();
        let joint_inertia = vec![0.0; dof * dof];
        let position = PositionController::new(nominal_model.total_mass(), &settings.gains, max_tilt);
        let attitude = AttitudeController::new(inertia, &settings.gains);
        Ok(Simulator {
            plant,
            nominal: Plant::new(nominal_model),
            allocation: Allocation::new(&robot.uav.rotors)?,
            position,
            attitude,
            settings: settings.clone(),
            joints: robot.arm.as_ref().map(|a| a.joints.clone()).unwrap_or_default(),
            joint_inertia,
            feedforward: FeedforwardScratch {
                inertia: nalgebra::DMatrix::zeros(dof, dof),
                rhs: nalgebra::DVector::zeros(dof),
                tau: nalgebra::DVector::zeros(dof),
                b: vec![0.0; dof],
            },
            dof,
            steps_per_control: steps as usize,
            h: 1.0 / settings.dynamics_rate,
        })
    }

    /// The simulator flying `model` as its plant instead (the same kinematics: the same joints), the
    /// controllers still on the nominal robot.
    pub(crate) fn replace_plant(&mut self, model: FloatingBaseModel) -> Result<(), SimError> {
        if model.dof() != self.dof {
            return Err(SimError::ArmArity { expected: self.dof, got: model.dof() });
        }
        self.plant = Plant::new(model);
        Ok(())
    }

    /// The rotor allocation.
    pub(crate) fn allocation(&self) -> &Allocation {
        &self.allocation
    }

    /// The dynamics step (s).
    pub(crate) fn step_length(&self) -> f64 {
        self.h
    }

    /// Flies `reference` (control space: x, y, z, ψ, q1..qM) and records the state at every sample
    /// time. `arm_reference` (M joints, the same sample times) replaces the reference's arm part, e.g.
    /// with a compensated arm trajectory. `progress(f)` is called with the fraction done.
    pub fn run(
        &mut self,
        reference: &SampledTrajectory,
        arm_reference: Option<&SampledTrajectory>,
        progress: &dyn Fn(f64),
    ) -> Result<SimulatedTrajectory, SimError> {
        let m = self.dof;
        reference.validate(4 + m)?;
        let planned_arm;
        let arm_ref = match arm_reference {
            Some(a) => {
                a.validate(a.dim())?;
                if a.dim() != m {
                    return Err(SimError::ArmArity { expected: m, got: a.dim() });
                }
                a
            }
            None => {
                planned_arm = reference.columns(ARM..ARM + m);
                &planned_arm
            }
        };
        if let AttitudeSource::Recorded { t, roll, pitch } = &self.settings.attitude_source {
            return replay_recording(reference, arm_ref, t, roll, pitch);
        }
        let mut feed = TrajectoryFeed::new(arm_ref);
        self.run_with(reference, &mut feed, progress, &mut |_| {})
    }

    /// Whether runs fly the model (not a replay of recorded attitude data).
    pub fn flies_the_model(&self) -> bool {
        matches!(self.settings.attitude_source, AttitudeSource::Model)
    }

    /// [`Self::run`] with the model, the arm reference from `arm` (M joints), and `on_record` called
    /// with the executed trajectory so far after each sample is recorded (its last entry is the new
    /// sample). Recorded attitude data is not replayed here (see [`Self::run`]).
    pub fn run_with(
        &mut self,
        reference: &SampledTrajectory,
        arm: &mut dyn ArmFeed,
        progress: &dyn Fn(f64),
        on_record: &mut dyn FnMut(&SimulatedTrajectory),
    ) -> Result<SimulatedTrajectory, SimError> {
        let mut recorder =
            TrajectoryRecorder { out: SimulatedTrajectory::with_times(&reference.t), on_record };
        self.fly(reference, arm, &mut hooks::Nominal, &mut recorder, progress, None)?;
        Ok(recorder.out)
    }

    /// Flies `reference` with the arm reference from `arm` through the plant, the flight departing
    /// from the planning model where `hooks` say ([`hooks::FlightHooks`]), and hands every sample to
    /// `recorder`. Starts from `start` (a state vector of this simulator's plant, e.g. the end of an
    /// earlier flight) or, when `None`, from the trimmed hover at the reference's first sample.
    /// Returns the state at the last sample.
    pub(crate) fn fly<H: hooks::FlightHooks, R: Recorder>(
        &mut self,
        reference: &SampledTrajectory,
        arm: &mut dyn ArmFeed,
        hooks: &mut H,
        recorder: &mut R,
        progress: &dyn Fn(f64),
        start: Option<&[f64]>,
    ) -> Result<Vec<f64>, SimError> {
        let mut flight = self.begin_flight(reference, arm, start)?;
        while self.before_step(&mut flight, reference, arm, hooks, recorder)? {
            let t = flight.t;
            self.plant
                .step(&mut flight.x, flight.h, self.settings.integrator)
                .map_err(|e| diverged_at(t, e.into()))?;
            flight.after_step(progress)?;
        }
        flight.end(recorder, progress)
    }

    /// [`Self::fly`] of two flights of one reference in lockstep, through this simulator and `other`
    /// (with its own arm reference, hooks and recorder): when the two plants are equal (a sweep's two
    /// flights of one trial through the same drawn aircraft) their dynamics are evaluated together
    /// ([`Plant::step_pair`]), and each flight is bit for bit what [`Self::fly`] would fly; otherwise
    /// the two are flown one after the other. A flight that fails leaves the other to fly on alone.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn fly_pair<H: hooks::FlightHooks, R: Recorder>(
        &mut self,
        other: &mut Simulator,
        reference: &SampledTrajectory,
        arms: [&mut dyn ArmFeed; 2],
        hooks: [&mut H; 2],
        recorders: [&mut R; 2],
        start: Option<&[f64]>,
    ) -> [Result<Vec<f64>, SimError>; 2] {
        let [arm_a, arm_b] = arms;
        let [hooks_a, hooks_b] = hooks;
        let [recorder_a, recorder_b] = recorders;
        let integrator = self.settings.integrator;
        let lockstep = self.plant.model == other.plant.model
            && integrator == other.settings.integrator
            && self.h == other.h
            && self.steps_per_control == other.steps_per_control;
        if !lockstep {
            let a = self.fly(reference, arm_a, hooks_a, recorder_a, &|_| {}, start);
            let b = other.fly(reference, arm_b, hooks_b, recorder_b, &|_| {}, start);
            return [a, b];
        }
        let mut a = Lane::new(self.begin_flight(reference, arm_a, start));
        let mut b = Lane::new(other.begin_flight(reference, arm_b, start));
        loop {
            let go_a = a.before_step(self, reference, arm_a, hooks_a, recorder_a);
            let go_b = b.before_step(other, reference, arm_b, hooks_b, recorder_b);
            if !(go_a || go_b) {
                break;
            }
            match (a.flight_mut(), b.flight_mut()) {
                (Some(fa), Some(fb)) => {
                    let (ta, tb) = (fa.t, fb.t);
                    let [ra, rb] = Plant::step_pair(
                        [&mut self.plant, &mut other.plant],
                        [&mut fa.x, &mut fb.x],
                        [fa.h, fb.h],
                        integrator,
                    );
                    a.after_step(ra.map_err(|e| diverged_at(ta, e.into())));
                    b.after_step(rb.map_err(|e| diverged_at(tb, e.into())));
                }
                (Some(fa), None) => {
                    let t = fa.t;
                    let stepped = self.plant.step(&mut fa.x, fa.h, integrator);
                    a.after_step(stepped.map_err(|e| diverged_at(t, e.into())));
                }
                (None, Some(fb)) => {
                    let t = fb.t;
                    let stepped = other.plant.step(&mut fb.x, fb.h, integrator);
                    b.after_step(stepped.map_err(|e| diverged_at(t, e.into())));
                }
                (None, None) => break,
            }
        }
        [a.end(recorder_a), b.end(recorder_b)]
    }

    /// A flight's start: the reference validated, the plant restarted, the state at `start` or the
    /// trimmed hover at the reference's first sample.
    fn begin_flight(
        &mut self,
        reference: &SampledTrajectory,
        arm: &mut dyn ArmFeed,
        start: Option<&[f64]>,
    ) -> Result<Flight, SimError> {
        let m = self.dof;
        reference.validate(4 + m)?;
        self.plant.restart();
        let n = reference.len();
        let t0 = reference.t[0];
        let t_end = reference.t[n - 1];
        let mut ref_q = vec![0.0; 4 + m];
        let mut ref_qd = vec![0.0; 4 + m];
        let mut ref_qdd = vec![0.0; 4 + m];
        let mut arm_q = vec![0.0; m];
        let mut arm_qd = vec![0.0; m];
        let mut arm_qdd = vec![0.0; m];
        reference.evaluate_into(t0, &mut ref_q, &mut ref_qd, &mut ref_qdd);
        arm.evaluate(t0, &mut arm_q, &mut arm_qd, &mut arm_qdd)?;
        let x = match start {
            Some(state) if state.len() == self.plant.state_len() => state.to_vec(),
            Some(state) => {
                return Err(SimError::ArmArity { expected: self.plant.state_len(), got: state.len() });
            }
            None => {
                let (position0, orientation0) = self.trimmed_hover(ref_q.position(), ref_q.yaw());
                self.plant.rest_state(position0, orientation0, &arm_q)
            }
        };
        Ok(Flight {
            m,
            n,
            t0,
            t_end,
            ref_q,
            ref_qd,
            ref_qdd,
            arm_q,
            arm_qd,
            arm_qdd,
            x,
            setpoint: AttitudeSetpoint {
                force_world: Vec3::zeros(),
                orientation: Rot3::identity(),
                angular_velocity: Vec3::zeros(),
            },
            tau_ff: vec![0.0; m],
            servo_error: vec![0.0; m],
            saturated_in_period: false,
            next_sample: 0,
            steps_total: ((t_end - t0) / self.h).ceil() as u64 + 1,
            reference_cursor: 0,
            step: 0,
            landed: false,
            t: t0,
            h: self.h,
        })
    }

    /// A step up to the plant's integration: the control (position loop at its ticks, attitude loop,
    /// rotors, feed-forward and joint servos), the samples due recorded, the held inputs set, the hooks
    /// advanced; sets the step's time and length. `false` once every sample is recorded (the flight is
    /// over).
    fn before_step<H: hooks::FlightHooks, R: Recorder>(
        &mut self,
        f: &mut Flight,
        reference: &SampledTrajectory,
        arm: &mut dyn ArmFeed,
        hooks: &mut H,
        recorder: &mut R,
    ) -> Result<bool, SimError> {
        let (m, n, t_end) = (f.m, f.n, f.t_end);
        let t = if f.landed { t_end } else { f.t0 + f.step as f64 * self.h };
        f.t = t;
        let control_tick = f.step.is_multiple_of(self.steps_per_control as u64);
        if control_tick {
            reference.evaluate_forward(
                t,
                &mut f.reference_cursor,
                &mut f.ref_q,
                &mut f.ref_qd,
                &mut f.ref_qdd,
            );
            let position_ref = PositionReference {
                position: f.ref_q.position(),
                velocity: f.ref_qd.position(),
                acceleration: f.ref_qdd.position(),
                yaw: f.ref_q.yaw(),
                yaw_rate: f.ref_qd.yaw(),
            };
            let (p, v) = hooks.measured_position(vec3_at(&f.x, POS), vec3_at(&f.x, VEL));
            f.setpoint = self.position.update(&p, &v, &position_ref);
        }
        // The attitude loop and the rotors act at every dynamics step.
        self.plant.prepare(&f.x);
        let command = self.attitude_command(&f.x, &f.setpoint, hooks)?;
        let command = hooks.to_mixer(command);
        let rotors = self
            .allocation
            .forces_from_wrench_yaw_last(&UavWrench { thrust: command.thrust, moments: command.moments })?;
        let achieved = hooks.rotor_wrench(&rotors);
        f.saturated_in_period |= rotors.is_saturated();

        // Record every sample whose time is this step's (the nearest step to it). The last sample is
        // the trajectory's end, between two steps in general (the sampling ends exactly there): it is
        // recorded after a step shortened to land on it, so its body pose is of its own time.
        let landed = f.landed;
        let due = |k: usize| {
            let tolerance = if k + 1 == n && !landed { ON_STEP * self.h } else { 0.5 * self.h };
            reference.t[k] <= t + tolerance
        };
        while f.next_sample < n && due(f.next_sample) {
            recorder.record(&f.x, m, achieved.thrust, f.saturated_in_period, &rotors);
            f.saturated_in_period = false;
            f.next_sample += 1;
        }
        if f.next_sample >= n || f.step > f.steps_total {
            return Ok(false);
        }

        self.plant.inputs.thrust = achieved.thrust;
        self.plant.inputs.moments_body = achieved.moments;
        self.plant.inputs.external_force_world = hooks.external_force(
            &vec3_at(&f.x, POS),
            &vec3_at(&f.x, VEL),
            disturbance_force(&self.settings.disturbances, t),
        );
        arm.evaluate(t, &mut f.arm_q, &mut f.arm_qd, &mut f.arm_qdd)?;
        if control_tick {
            self.feedforward_torques(&f.x, &f.arm_qdd, &mut f.tau_ff).map_err(|e| diverged_at(t, e))?;
        }
        let (kp, kd) = (self.settings.gains.joint_kp, self.settings.gains.joint_kd);
        // The commanded error acceleration k_p·e + k_d·ė per joint, then τ_fb = A⁻¹ times it.
        for (j, e) in f.servo_error.iter_mut().enumerate() {
            *e = kp * (f.arm_q[j] - f.x[JOINTS + j]) + kd * (f.arm_qd[j] - f.x[JOINTS + m + j]);
        }
        let torques = self.plant.inputs.joint_torques.iter_mut().zip(&f.tau_ff);
        for (i, (torque, ff)) in torques.enumerate() {
            let row = &self.joint_inertia[i * m..(i + 1) * m];
            let feedback: f64 = row.iter().zip(&f.servo_error).map(|(a, e)| a * e).sum();
            let limit = self.joints.get(i).map_or(f64::INFINITY, |l| l.torque);
            *torque = (ff + feedback).clamp(-limit, limit);
        }
        if rotors.is_saturated() {
            recorder.saturated_for(if f.next_sample + 1 == n { self.h.min(t_end - t) } else { self.h });
        }
        // The last sample less than a step ahead: a shortened step lands on it.
        let to_end = t_end - t;
        f.h = if f.next_sample + 1 == n && to_end < self.h { to_end } else { self.h };
        f.landed = f.h < self.h;
        hooks.advance(f.h);
        Ok(true)
    }

    /// The offset `e_p` (m, world axes) at which the body hovers off its reference under the constant
    /// disturbances (see [`Simulator::trimmed_hover`]): `((m_c − m_p)·g·e3 + w) / (m_c·K_p)` per axis, 0
    /// where `K_p` is 0 or the disturbances are not finite.
    pub fn trim_offset(&self) -> Vec3 {
        let d = &self.settings.disturbances;
        let (m_c, m_p) = (self.position.mass, self.plant.model.total_mass());
        let imbalance = Vec3::new(0.0, 0.0, (m_c - m_p) * controller::GRAVITY) + d.wind_force;
        if !imbalance.iter().all(|v| v.is_finite()) {
            return Vec3::zeros();
        }
        imbalance.zip_map(&self.position.kp, |f, k| if k > 0.0 { f / (m_c * k) } else { 0.0 })
    }

    /// The hover the flight starts from at the reference position `p_d` and yaw: at rest, in equilibrium
    /// under the constant disturbances (the wind force `w`, the plant's mass `m_p` where the controller
    /// believes `m_c`), as a UAV that has been hovering there before the mission starts. With thrust
    /// `F = m_p·g·e3 − w` balancing weight and wind, the position loop's `F = m_c·(g·e3 − K_p∘e_p)` gives
    /// the offset `e_p = ((m_c − m_p)·g·e3 + w) / (m_c·K_p)` (per axis; 0 where `K_p` is 0), and the
    /// attitude is the controller's own `R_d` there. Without disturbances: `p_d`, level at the yaw.
    fn trimmed_hover(&self, p_d: Vec3, yaw: f64) -> (Vec3, UnitQuat) {
        let level = UnitQuat::from_axis_angle(&Vec3::z_axis(), yaw);
        let offset = self.trim_offset();
        if offset == Vec3::zeros() {
            return (p_d, level);
        }
        let position = p_d + offset;
        let at_rest = PositionReference {
            position: p_d,
            velocity: Vec3::zeros(),
            acceleration: Vec3::zeros(),
            yaw,
            yaw_rate: 0.0,
        };
        let setpoint = self.position.update(&position, &Vec3::zeros(), &at_rest);
        (position, UnitQuat::from_rotation_matrix(&setpoint.orientation))
    }

    /// The attitude loop with the static moment of the system's weight about the base origin as
    /// feed-forward: `M_ff = −c_B × (m·R_W_Bᵀ·g_W)`, `c_B` the whole system's centre of mass in `B`,
    /// with the attitude and rate the hooks say the controller measures, and the hooks' law.
    fn attitude_command<H: hooks::FlightHooks>(
        &self,
        x: &[f64],
        setpoint: &AttitudeSetpoint,
        hooks: &mut H,
    ) -> Result<WrenchCommand, SimError> {
        let (r, omega) = hooks.measured_attitude(orientation_of(x), vec3_at(x, OMEGA));
        // The plant's prepared angles are `x`'s (the nominal robot has the same kinematics).
        let com = self.nominal.model.com_in_body_at(self.plant.angles());
        let weight_body = r.inverse_transform_vector(
            &(self.nominal.model.total_mass() * self.nominal.model.gravity_world()),
        );
        let feedforward = -com.cross(&weight_body);
        Ok(hooks.attitude_command(&self.attitude, &r.to_rotation_matrix(), &omega, setpoint, &feedforward))
    }

    /// Computed torque on the nominal coupled model: with the plant's current inputs, `q̈(τ) = b + A·τ`
    /// (affine in τ); `b` is one forward-dynamics evaluation at τ = 0 and `A` its joint-torque response
    /// ([`FloatingBaseModel::joint_torque_response`]), and `τ_ff = A⁻¹·(q̈_ref − b)`. Also stores `A⁻¹`
    /// for the servo feedback.
    fn feedforward_torques(&mut self, x: &[f64], qdd_ref: &[f64], tau: &mut [f64]) -> Result<(), SimError> {
        let m = self.dof;
        if m == 0 {
            return Ok(());
        }
        self.nominal.inputs.thrust = self.plant.inputs.thrust;
        self.nominal.inputs.moments_body = self.plant.inputs.moments_body;
        self.nominal.inputs.external_force_world = self.plant.inputs.external_force_world;
        self.nominal.inputs.joint_torques.iter_mut().for_each(|t| *t = 0.0);
        let mut response = std::mem::take(&mut self.joint_inertia);
        let ff = &mut self.feedforward;
        let evaluated = self
            .nominal
            .accelerations_and_response(x, &mut response)
            .map(|out| ff.b.copy_from_slice(&out.qdd));
        for i in 0..m {
            for j in 0..m {
                ff.inertia[(i, j)] = response[i * m + j];
            }
        }
        self.joint_inertia = response;
        evaluated?;
        for (r, (q, b)) in ff.rhs.iter_mut().zip(qdd_ref.iter().zip(&ff.b)) {
            *r = q - b;
        }
        if !ff.inertia.try_inverse_mut() {
            return Err(SimError::Diverged {
                t: f64::NAN,
                reason: "the arm's joint-space inertia is singular",
            });
        }
        ff.inertia.mul_to(&ff.rhs, &mut ff.tau);
        tau.copy_from_slice(ff.tau.as_slice());
        for i in 0..m {
            for j in 0..m {
                self.joint_inertia[i * m + j] = ff.inertia[(i, j)];
            }
        }
        Ok(())
    }
}

/// The computed-torque feed-forward's buffers: `A` (then `A⁻¹`), `q̈_ref − b`, `τ_ff`, `b`.
#[derive(Clone)]
struct FeedforwardScratch {
    inertia: nalgebra::DMatrix<f64>,
    rhs: nalgebra::DVector<f64>,
    tau: nalgebra::DVector<f64>,
    b: Vec<f64>,
}

/// Where a flight's samples go ([`Simulator::fly`]).
pub(crate) trait Recorder {
    /// The state `x` (M joints) at a sample time, the collective thrust the rotors produce, whether a
    /// rotor saturated during the controller period ending here, and the mixer's rotor forces.
    fn record(&mut self, x: &[f64], dof: usize, thrust: f64, saturated: bool, rotors: &RotorForces);
    /// `dt` seconds flown with a rotor saturated.
    fn saturated_for(&mut self, dt: f64);
    /// Samples recorded so far.
    fn recorded(&self) -> usize;
}

/// Records the executed trajectory, handing it to `on_record` after every sample.
struct TrajectoryRecorder<'a> {
    out: SimulatedTrajectory,
    on_record: &'a mut dyn FnMut(&SimulatedTrajectory),
}

impl Recorder for TrajectoryRecorder<'_> {
    fn record(&mut self, x: &[f64], m: usize, thrust: f64, saturated: bool, rotors: &RotorForces) {
        let out = &mut self.out;
        out.body_position.push(vec3_at(x, POS));
        out.body_orientation.push(orientation_of(x));
        out.body_velocity.push(vec3_at(x, VEL));
        out.body_angular_velocity.push(vec3_at(x, OMEGA));
        out.arm_q.push(x[JOINTS..JOINTS + m].to_vec());
        out.arm_qd.push(x[JOINTS + m..JOINTS + 2 * m].to_vec());
        out.thrust.push(thrust);
        out.saturated.push(saturated);
        out.rotor_thrust.push(rotors.applied().to_vec());
        (self.on_record)(out);
    }

    fn saturated_for(&mut self, dt: f64) {
        self.out.saturation_time += dt;
    }

    fn recorded(&self) -> usize {
        self.out.body_position.len()
    }
}

/// One flight's loop state from step to step ([`Simulator::fly`]).
struct Flight {
    m: usize,
    /// Samples of the reference, its first and last time (s).
    n: usize,
    t0: f64,
    t_end: f64,
    ref_q: Vec<f64>,
    ref_qd: Vec<f64>,
    ref_qdd: Vec<f64>,
    arm_q: Vec<f64>,
    arm_qd: Vec<f64>,
    arm_qdd: Vec<f64>,
    /// The plant's state vector.
    x: Vec<f64>,
    setpoint: AttitudeSetpoint,
    tau_ff: Vec<f64>,
    servo_error: Vec<f64>,
    saturated_in_period: bool,
    next_sample: usize,
    steps_total: u64,
    reference_cursor: usize,
    step: u64,
    /// Set once the final, shortened step has landed on the last sample's time.
    landed: bool,
    /// The time (s) and length (s) of the step in progress.
    t: f64,
    h: f64,
}

impl Flight {
    /// After the plant's step: the state checked, the step counted.
    fn after_step(&mut self, progress: &dyn Fn(f64)) -> Result<(), SimError> {
        let t = self.t;
        if self.x.iter().any(|v| !v.is_finite()) {
            return Err(SimError::Diverged { t, reason: "the state is no longer finite" });
        }
        if is_upside_down(&self.x) {
            return Err(SimError::Diverged { t, reason: "the body turned upside down" });
        }
        self.step += 1;
        if self.step.is_multiple_of(1024) {
            progress(((t - self.t0) / (self.t_end - self.t0).max(f64::MIN_POSITIVE)).min(1.0));
        }
        Ok(())
    }

    /// The flight's end: every sample recorded, the state at the last.
    fn end<R: Recorder>(self, recorder: &R, progress: &dyn Fn(f64)) -> Result<Vec<f64>, SimError> {
        if recorder.recorded() != self.n {
            return Err(SimError::Diverged { t: self.t_end, reason: "not every sample time was reached" });
        }
        progress(1.0);
        Ok(self.x)
    }
}

/// One of [`Simulator::fly_pair`]'s two flights: its loop state (or the error that ended it), and
/// whether it is still flying (not every sample recorded yet).
struct Lane {
    flight: Result<Flight, SimError>,
    flying: bool,
}

impl Lane {
    fn new(flight: Result<Flight, SimError>) -> Lane {
        let flying = flight.is_ok();
        Lane { flight, flying }
    }

    /// [`Simulator::before_step`] while flying; `false` once the flight is over or has failed.
    fn before_step<H: hooks::FlightHooks, R: Recorder>(
        &mut self,
        sim: &mut Simulator,
        reference: &SampledTrajectory,
        arm: &mut dyn ArmFeed,
        hooks: &mut H,
        recorder: &mut R,
    ) -> bool {
        let Some(flight) = self.flight_mut() else { return false };
        match sim.before_step(flight, reference, arm, hooks, recorder) {
            Ok(go) => self.flying = go,
            Err(e) => self.fail(e),
        }
        self.flying
    }

    fn flight_mut(&mut self) -> Option<&mut Flight> {
        if self.flying { self.flight.as_mut().ok() } else { None }
    }

    fn fail(&mut self, e: SimError) {
        self.flight = Err(e);
        self.flying = false;
    }

    /// After the plant's step (its result `stepped`).
    fn after_step(&mut self, stepped: Result<(), SimError>) {
        let Some(flight) = self.flight_mut() else { return };
        if let Err(e) = stepped.and_then(|()| flight.after_step(&|_| {})) {
            self.fail(e);
        }
    }

    fn end<R: Recorder>(self, recorder: &R) -> Result<Vec<f64>, SimError> {
        self.flight.and_then(|flight| flight.end(recorder, &|_| {}))
    }
}

/// How close (as a fraction of the dynamics step) the last sample's time must be to a step's to be
/// recorded there rather than after a shortened step.
const ON_STEP: f64 = 1e-9;

/// A non-finite acceleration at time `t` (s) is the run diverging then; other errors pass unchanged.
fn diverged_at(t: f64, e: SimError) -> SimError {
    match e {
        SimError::Dynamics(DynamicsError::NonFiniteResult) => {
            SimError::Diverged { t, reason: "the dynamics gave a non-finite acceleration" }
        }
        e => e,
    }
}

/// Wind plus gust (N, world axes) at time `t`: `F = F_wind + F_gust·sin(π·(t − t_g)/T_g)` while
/// `t_g ≤ t ≤ t_g + T_g`.
fn disturbance_force(d: &Disturbances, t: f64) -> Vec3 {
    let mut f = d.wind_force;
    if d.gust_duration > 0.0 && t >= d.gust_start && t <= d.gust_start + d.gust_duration {
        f += d.gust_force * (std::f64::consts::PI * (t - d.gust_start) / d.gust_duration).sin();
    }
    f
}

/// The executed trajectory from recorded flight data: the planned position and yaw, the recorded roll
/// and pitch linearly interpolated at the sample times, the reference arm.
fn replay_recording(
    reference: &SampledTrajectory,
    arm: &SampledTrajectory,
    t_rec: &[f64],
    roll: &[f64],
    pitch: &[f64],
) -> Result<SimulatedTrajectory, SimError> {
    if t_rec.len() < 2 || roll.len() != t_rec.len() || pitch.len() != t_rec.len() {
        return Err(SimError::Recording {
            reason: format!(
                "need at least two samples and equal lengths (t {}, roll {}, pitch {})",
                t_rec.len(),
                roll.len(),
                pitch.len()
            ),
        });
    }
    if let Some(i) =
        (1..t_rec.len()).find(|&i| t_rec[i].partial_cmp(&t_rec[i - 1]) != Some(std::cmp::Ordering::Greater))
    {
        return Err(SimError::Recording { reason: format!("recorded times must increase (sample {i})") });
    }
    let interpolate = |values: &[f64], t: f64| -> f64 {
        let i = t_rec.partition_point(|&s| s <= t);
        if i == 0 {
            values[0]
        } else if i >= t_rec.len() {
            values[t_rec.len() - 1]
        } else {
            let w = (t - t_rec[i - 1]) / (t_rec[i] - t_rec[i - 1]);
            values[i - 1] + w * (values[i] - values[i - 1])
        }
    };
    let mut out = SimulatedTrajectory::with_times(&reference.t);
    for k in 0..reference.len() {
        let (t, q, qd) = (reference.t[k], &reference.q[k], &reference.qd[k]);
        out.body_position.push(q.position());
        out.body_orientation.push(crate::base::math::rotation_from_rpy(
            interpolate(roll, t),
            interpolate(pitch, t),
            q.yaw(),
        ));
        out.body_velocity.push(qd.position());
        out.body_angular_velocity.push(Vec3::zeros());
        out.arm_q.push(arm.q[k].clone());
        out.arm_qd.push(arm.qd[k].clone());
        out.saturated.push(false);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::base::model::test_robots::paper_robot;

    /// Every sample's state vector.
    #[derive(Default)]
    struct States(Vec<Vec<f64>>);

    impl Recorder for States {
        fn record(&mut self, x: &[f64], _dof: usize, _thrust: f64, _saturated: bool, _rotors: &RotorForces) {
            self.0.push(x.to_vec());
        }
        fn saturated_for(&mut self, _dt: f64) {}
        fn recorded(&self) -> usize {
            self.0.len()
        }
    }

    /// An arm reference that moves joint `j` sinusoidally and fails from `fail_after` (s) on.
    struct Waving {
        j: usize,
        fail_after: f64,
    }

    impl ArmFeed for Waving {
        fn evaluate(
            &mut self,
            t: f64,
            q: &mut [f64],
            qd: &mut [f64],
            qdd: &mut [f64],
        ) -> Result<(), SimError> {
            if t > self.fail_after {
                return Err(SimError::ArmReference(format!("no reference after {} s", self.fail_after)));
            }
            let w = 3.0;
            q.copy_from_slice(&[-0.3, -0.5, 0.8]);
            qd.iter_mut().for_each(|v| *v = 0.0);
            qdd.iter_mut().for_each(|v| *v = 0.0);
            q[self.j] += 0.4 * (w * t).sin();
            qd[self.j] = 0.4 * w * (w * t).cos();
            qdd[self.j] = -0.4 * w * w * (w * t).sin();
            Ok(())
        }
    }

    /// A hover reference at 100 Hz turning its yaw, `duration` s long.
    fn turning_hover(duration: f64) -> SampledTrajectory {
        let n = (duration * 100.0).round() as usize + 1;
        let t: Vec<f64> = (0..n).map(|k| k as f64 * 0.01).collect();
        let row = |t: f64| vec![0.1 * t, 0.0, 1.0, 0.3 * t, -0.3, -0.5, 0.8];
        let rate = vec![0.1, 0.0, 0.0, 0.3, 0.0, 0.0, 0.0];
        SampledTrajectory {
            q: t.iter().map(|&t| row(t)).collect(),
            qd: vec![rate; n],
            qdd: vec![vec![0.0; 7]; n],
            t,
        }
    }

    /// Two flights in lockstep are each bit for bit the flight flown alone; when one fails midway the
    /// other flies on to the end as alone, and the failed one reports the error it reports alone.
    #[test]
    fn flights_in_lockstep_are_each_the_flight_flown_alone() {
        use crate::base::model::Spin;
        let mut robot = paper_robot();
        robot.uav.rotors.spin = [Spin::Ccw, Spin::Cw].repeat(3);
        let reference = turning_hover(1.5);
        let simulator = Simulator::new(&robot, &SimulationSettings::default(), 0.6).unwrap();
        for fail_after in [f64::INFINITY, 0.7] {
            let alone = |j: usize, fail_after: f64| {
                let mut states = States::default();
                let flown = simulator.clone().fly(
                    &reference,
                    &mut Waving { j, fail_after },
                    &mut hooks::Nominal,
                    &mut states,
                    &|_| {},
                    None,
                );
                (flown, states.0)
            };
            let (a_alone, b_alone) = (alone(0, fail_after), alone(2, f64::INFINITY));
            let (mut sim_a, mut sim_b) = (simulator.clone(), simulator.clone());
            let (mut rec_a, mut rec_b) = (States::default(), States::default());
            let [a, b] = sim_a.fly_pair(
                &mut sim_b,
                &reference,
                [&mut Waving { j: 0, fail_after }, &mut Waving { j: 2, fail_after: f64::INFINITY }],
                [&mut hooks::Nominal, &mut hooks::Nominal],
                [&mut rec_a, &mut rec_b],
                None,
            );
            assert_eq!(rec_a.0, a_alone.1, "fail after {fail_after} s: flight 0's samples");
            assert_eq!(rec_b.0, b_alone.1, "fail after {fail_after} s: flight 1's samples");
            assert_eq!(format!("{a:?}"), format!("{:?}", a_alone.0));
            assert_eq!(b.unwrap(), b_alone.0.unwrap());
            assert_eq!(rec_b.0.len(), reference.len());
            if fail_after.is_finite() {
                assert!(a.is_err() && rec_a.0.len() < reference.len() / 2);
            }
            assert_ne!(rec_a.0.last(), rec_b.0.last(), "the two flights differ");
        }
    }
}
