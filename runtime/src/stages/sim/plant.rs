//! The simulated plant: the coupled floating-base dynamics ([`crate::body::dynamics`]) as a first-order ODE,
//! integrated with inputs held constant over a step by the explicit midpoint rule with a predicted first
//! stage (second order, one dynamics evaluation per step, the default), the explicit midpoint rule
//! (second order, two) or the classical fourth-order Runge–Kutta method (four) ([`Integrator`]; Hairer,
//! Nørsett & Wanner, *Solving Ordinary Differential Equations I*, §II.1).
//!
//! State vector `x` (13 + 2M values): `p_W_B` (3, m), the unit quaternion `R_W_B` (4, nalgebra order
//! i, j, k, w), the base velocity `ṗ_W_B` in **world** axes (3, m/s), `ω_B` in body axes (3, rad/s),
//! `q` (M), `q̇` (M). Its derivative: `ṗ = v_W`, `q̇uat = ½·quat ⊗ (0, ω_B)`, `v̇_W = p̈_W_B` (from the
//! dynamics), `ω̇_B`, `q̇`, `q̈`. The quaternion is renormalised after every step.

use nalgebra::Quaternion;

use crate::base::math::{JointAngle, UnitQuat, Vec3};
use crate::base::model::Integrator;
use crate::body::dynamics::lanes::PairEvaluation;
use crate::body::dynamics::{
    DynamicsError, DynamicsInputs, DynamicsOutput, FloatingBaseModel, FloatingBaseState,
};

/// Every how many [`Plant::prepare`] calls the joint angles' sines and cosines come from libm rather
/// than from the last ones.
pub(crate) const LIBM_EVERY: u32 = 16;

/// Offsets into the state vector.
pub(crate) const POS: usize = 0;
pub(crate) const QUAT: usize = 3;
pub(crate) const VEL: usize = 7;
pub(crate) const OMEGA: usize = 10;
pub(crate) const JOINTS: usize = 13;

/// The dynamics model with every buffer one integration step needs, allocated once.
#[derive(Clone)]
pub(crate) struct Plant {
    pub model: FloatingBaseModel,
    /// Inputs held over the next step.
    pub inputs: DynamicsInputs,
    dof: usize,
    state: FloatingBaseState,
    out: DynamicsOutput,
    k: [Vec<f64>; 4],
    stage: Vec<f64>,
    /// The joint angles (with sine and cosine) of the state last prepared: a step's start, near which
    /// its stages evaluate the trigonometry ([`FloatingBaseModel::forward_dynamics_near`]).
    angles: Vec<JointAngle>,
    /// Preparations since the last one by libm ([`Self::prepare`]).
    since_libm: u32,
    /// Whether `k[1]` holds the accelerations of the last step's midpoint (the predicted midpoint's
    /// first stage reuses them); cleared by [`Self::restart`].
    primed: bool,
}

impl Plant {
    pub fn new(model: FloatingBaseModel) -> Plant {
        let dof = model.dof();
        let n = JOINTS + 2 * dof;
        Plant {
            inputs: model.new_inputs(),
            state: model.new_state(),
            out: model.new_output(),
            k: [vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            stage: vec![0.0; n],
            angles: vec![JointAngle::default(); dof],
            primed: false,
            since_libm: LIBM_EVERY,
            dof,
            model,
        }
    }

    /// Length of the state vector.
    pub fn state_len(&self) -> usize {
        JOINTS + 2 * self.dof
    }

    /// The state vector of a body at `position` with attitude `orientation`, at rest, arm at `q`.
    pub fn rest_state(&self, position: Vec3, orientation: UnitQuat, q: &[f64]) -> Vec<f64> {
        let mut x = vec![0.0; self.state_len()];
        x[POS..POS + 3].copy_from_slice(position.as_slice());
        x[QUAT..QUAT + 4].copy_from_slice(orientation.coords.as_slice());
        for (dst, src) in x[JOINTS..JOINTS + self.dof].iter_mut().zip(q) {
            *dst = *src;
        }
        x
    }

    /// Copies `x` into the dynamics state (body-frame linear velocity `v_B = R_W_Bᵀ·v_W`).
    fn load(&mut self, x: &[f64]) {
        let m = self.dof;
        let quat = UnitQuat::new_normalize(Quaternion::new(x[QUAT + 3], x[QUAT], x[QUAT + 1], x[QUAT + 2]));
        let v_world = Vec3::new(x[VEL], x[VEL + 1], x[VEL + 2]);
        self.state.position_world = Vec3::new(x[POS], x[POS + 1], x[POS + 2]);
        self.state.linear_velocity_body = quat.inverse_transform_vector(&v_world);
        self.state.orientation = quat;
        self.state.angular_velocity_body = Vec3::new(x[OMEGA], x[OMEGA + 1], x[OMEGA + 2]);
        self.state.q.copy_from_slice(&x[JOINTS..JOINTS + m]);
        self.state.qd.copy_from_slice(&x[JOINTS + m..JOINTS + 2 * m]);
    }

    /// The dynamics at `x` with the held inputs (the output's accelerations) and the joint accelerations'
    /// response to the joint torques there,
    /// `A = ∂q̈/∂τ` (row-major M×M, [`FloatingBaseModel::joint_torque_response`]).
    pub fn accelerations_and_response(
        &mut self,
        x: &[f64],
        response: &mut [f64],
    ) -> Result<&DynamicsOutput, DynamicsError> {
        self.load(x);
        self.model.forward_dynamics_sized(&self.state, &self.inputs, &mut self.out)?;
        self.model.joint_torque_response(&mut self.out, response)?;
        Ok(&self.out)
    }

    /// Takes `x`'s joint angles with their sines and cosines as the reference of the next
    /// [`Self::step`] from `x`: expanded from the last prepared angles (a step ago,
    /// [`crate::base::math::sin_cos_near`]),
    /// and by libm at every [`LIBM_EVERY`]-th preparation and the first after [`Self::restart`], so
    /// that the series' rounding (a few ulp each) does not accumulate beyond a few dozen ulp.
    pub fn prepare(&mut self, x: &[f64]) {
        let series = self.since_libm < LIBM_EVERY;
        for (angle, &q) in self.angles.iter_mut().zip(&x[JOINTS..JOINTS + self.dof]) {
            *angle = if series { JointAngle::near(q, angle) } else { JointAngle::new(q) };
        }
        self.since_libm = if series { self.since_libm + 1 } else { 0 };
    }

    /// The joint angles last prepared.
    pub fn angles(&self) -> &[JointAngle] {
        &self.angles
    }

    /// `dx = f(x)`.
    fn derivative(&mut self, x: &[f64], which: usize) -> Result<(), DynamicsError> {
        self.load(x);
        self.model.forward_dynamics_near(&self.state, &self.inputs, &mut self.out, &self.angles)?;
        self.store_derivative(x, which);
        Ok(())
    }

    /// `k_which = f(x)` from the dynamics output of the state loaded from `x`.
    fn store_derivative(&mut self, x: &[f64], which: usize) {
        let m = self.dof;
        let dx = &mut self.k[which];
        kinematic_rows(x, m, dx);
        dx[VEL..VEL + 3].copy_from_slice(self.out.base_linear_acceleration_world.as_slice());
        dx[OMEGA..OMEGA + 3].copy_from_slice(self.out.base_angular_acceleration_body.as_slice());
        dx[JOINTS + m..JOINTS + 2 * m].copy_from_slice(&self.out.qdd);
    }

    /// One step of length `h` (s) by `integrator`, then the quaternion is renormalised:
    /// - midpoint: `k1 = f(x)`, `k2 = f(x + h/2·k1)`, `x ← x + h·k2` (local error O(h³));
    /// - predicted midpoint: the same with `k1`'s kinematic rows of `x` and its accelerations the last
    ///   step's `k2`'s (after [`Self::restart`], `k1 = f(x)`);
    /// - RK4: `k2 = f(x + h/2·k1)`, `k3 = f(x + h/2·k2)`, `k4 = f(x + h·k3)`,
    ///   `x ← x + h/6·(k1 + 2k2 + 2k3 + k4)` (local error O(h⁵)).
    ///
    /// The stages' trigonometry expands around `x` (prepared here unless it already was).
    pub fn step(&mut self, x: &mut [f64], h: f64, integrator: Integrator) -> Result<(), DynamicsError> {
        if self.begin_step(x, integrator) {
            self.derivative(x, 0)?;
        }
        for (which, scale) in stages(integrator, h) {
            self.load_stage(x, which, scale);
            self.stage_derivative(which)?;
        }
        self.finish_step(x, h, integrator);
        Ok(())
    }

    /// [`Self::step`] of two plants with equal models (a sweep's two flights of one trial), their
    /// dynamics evaluated together in SIMD lanes
    /// ([`FloatingBaseModel::forward_dynamics_near_pair`]): each state's step is bit for bit its
    /// [`Self::step`]. A lane whose evaluation fails ends that plant's step with its error; the other
    /// goes on alone.
    pub fn step_pair(
        plants: [&mut Plant; 2],
        xs: [&mut [f64]; 2],
        hs: [f64; 2],
        integrator: Integrator,
    ) -> [Result<(), DynamicsError>; 2] {
        let [a, b] = plants;
        let [xa, xb] = xs;
        let mut results = [Ok(()), Ok(())];
        let first = [a.begin_step(xa, integrator), b.begin_step(xb, integrator)];
        match first {
            [true, true] => results = Plant::derivative_pair([a, b], [xa, xb], 0),
            [true, false] => results[0] = a.derivative(xa, 0),
            [false, true] => results[1] = b.derivative(xb, 0),
            [false, false] => {}
        }
        let (stages_a, stages_b) = (stages(integrator, hs[0]), stages(integrator, hs[1]));
        for ((which, scale_a), (_, scale_b)) in stages_a.into_iter().zip(stages_b) {
            match [results[0].is_ok(), results[1].is_ok()] {
                [true, true] => {
                    a.load_stage(xa, which, scale_a);
                    b.load_stage(xb, which, scale_b);
                    let (sa, sb) = (std::mem::take(&mut a.stage), std::mem::take(&mut b.stage));
                    results = Plant::derivative_pair([a, b], [&sa, &sb], which);
                    (a.stage, b.stage) = (sa, sb);
                }
                [true, false] => {
                    a.load_stage(xa, which, scale_a);
                    results[0] = a.stage_derivative(which);
                }
                [false, true] => {
                    b.load_stage(xb, which, scale_b);
                    results[1] = b.stage_derivative(which);
                }
                [false, false] => break,
            }
        }
        if results[0].is_ok() {
            a.finish_step(xa, hs[0], integrator);
        }
        if results[1].is_ok() {
            b.finish_step(xb, hs[1], integrator);
        }
        results
    }

    /// `k_which = f(x)` for both plants, in lanes where both evaluate there, else each alone.
    fn derivative_pair(
        plants: [&mut Plant; 2],
        xs: [&[f64]; 2],
        which: usize,
    ) -> [Result<(), DynamicsError>; 2] {
        let [a, b] = plants;
        a.load(xs[0]);
        b.load(xs[1]);
        let evaluated = a.model.forward_dynamics_near_pair(
            [&a.state, &b.state],
            [&a.inputs, &b.inputs],
            [&mut a.out, &mut b.out],
            [&a.angles, &b.angles],
        );
        match evaluated {
            Ok(PairEvaluation::Done) => {
                a.store_derivative(xs[0], which);
                b.store_derivative(xs[1], which);
                [Ok(()), Ok(())]
            }
            // Alone, each state gets its own answer (or error).
            Ok(PairEvaluation::Alone) | Err(_) => [a.derivative(xs[0], which), b.derivative(xs[1], which)],
        }
    }

    /// The start of a step from `x`: prepares `x`'s joint angles unless they are, and forms the first
    /// stage where it needs no dynamics (a primed predicted midpoint). `true` when `k[0] = f(x)` is
    /// still to be evaluated.
    fn begin_step(&mut self, x: &[f64], integrator: Integrator) -> bool {
        let prepared = self.angles.iter().zip(&x[JOINTS..JOINTS + self.dof]).all(|(a, &q)| a.q == q);
        if !prepared {
            self.prepare(x);
        }
        if integrator == Integrator::PredictedMidpoint && self.primed {
            self.kinematic_derivative(x);
            false
        } else {
            true
        }
    }

    /// The end of a step: `x` advanced by the stages, the quaternion renormalised.
    fn finish_step(&mut self, x: &mut [f64], h: f64, integrator: Integrator) {
        let n = x.len();
        match integrator {
            Integrator::Midpoint | Integrator::PredictedMidpoint => {
                let k2 = &self.k[1][..n];
                for i in 0..n {
                    x[i] += h * k2[i];
                }
            }
            Integrator::Rk4 => {
                let [k1, k2, k3, k4] = &self.k;
                let (k1, k2, k3, k4) = (&k1[..n], &k2[..n], &k3[..n], &k4[..n]);
                let h6 = h / 6.0;
                for i in 0..n {
                    x[i] += h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
                }
            }
        }
        // `k[1]` is the midpoint's derivative only after a midpoint step.
        self.primed = integrator == Integrator::PredictedMidpoint;
        let quat = &mut x[QUAT..QUAT + 4];
        let norm = quat.iter().map(|v| v * v).sum::<f64>().sqrt();
        if norm > 0.0 && norm.is_finite() {
            quat.iter_mut().for_each(|v| *v /= norm);
        }
    }

    /// Forgets the last step's accelerations: the next predicted-midpoint step evaluates its first stage.
    pub fn restart(&mut self) {
        self.primed = false;
        self.since_libm = LIBM_EVERY;
    }

    /// The first stage of a predicted-midpoint step into `k[0]`: the kinematic rows of `f(x)` exactly
    /// (`ṗ = v`, `q̇uat = ½·quat ⊗ (0, ω)`, `q̇`), the accelerations those of the last step's midpoint.
    fn kinematic_derivative(&mut self, x: &[f64]) {
        let m = self.dof;
        let [k0, k1, ..] = &mut self.k;
        kinematic_rows(x, m, k0);
        k0[VEL..VEL + 6].copy_from_slice(&k1[VEL..VEL + 6]);
        k0[JOINTS + m..JOINTS + 2 * m].copy_from_slice(&k1[JOINTS + m..JOINTS + 2 * m]);
    }

    /// The point of stage `which` into the stage buffer: `x + scale·k_{which−1}`.
    fn load_stage(&mut self, x: &[f64], which: usize, scale: f64) {
        let n = x.len();
        let (point_n, k) = (&mut self.stage[..n], &self.k[which - 1][..n]);
        for i in 0..n {
            point_n[i] = x[i] + scale * k[i];
        }
    }

    /// Stage `which`: `k_which = f(stage point)`.
    fn stage_derivative(&mut self, which: usize) -> Result<(), DynamicsError> {
        let point = std::mem::take(&mut self.stage);
        let result = self.derivative(&point, which);
        self.stage = point;
        result
    }
}

/// The stages after the first of a step of length `h`: `(which, scale)` with `k_which` evaluated at
/// `x + scale·k_{which−1}`.
fn stages(integrator: Integrator, h: f64) -> impl Iterator<Item = (usize, f64)> {
    let count = match integrator {
        Integrator::Midpoint | Integrator::PredictedMidpoint => 1,
        Integrator::Rk4 => 3,
    };
    (1..=count).map(move |which| (which, if which == 3 { h } else { 0.5 * h }))
}

/// The kinematic rows of `f(x)` into `dx`: `ṗ = v`, `q̇uat = ½·quat ⊗ (0, ω)`, `q̇` (the rows that need
/// no dynamics).
fn kinematic_rows(x: &[f64], m: usize, dx: &mut [f64]) {
    dx[POS..POS + 3].copy_from_slice(&x[VEL..VEL + 3]);
    let (qi, qj, qk, qw) = (x[QUAT], x[QUAT + 1], x[QUAT + 2], x[QUAT + 3]);
    let (wx, wy, wz) = (x[OMEGA], x[OMEGA + 1], x[OMEGA + 2]);
    // ½·q ⊗ (0, ω) with q = (w; v): w' = −½ v·ω, v' = ½ (w ω + v × ω).
    dx[QUAT + 3] = -0.5 * (qi * wx + qj * wy + qk * wz);
    dx[QUAT] = 0.5 * (qw * wx + qj * wz - qk * wy);
    dx[QUAT + 1] = 0.5 * (qw * wy + qk * wx - qi * wz);
    dx[QUAT + 2] = 0.5 * (qw * wz + qi * wy - qj * wx);
    dx[JOINTS..JOINTS + m].copy_from_slice(&x[JOINTS + m..JOINTS + 2 * m]);
}

/// Whether the attitude stored in a state vector has its body z axis pointing down: the z component of
/// `R·e_z` is `(w² − i² − j² + k²)/|q|²` for the quaternion `(w; i, j, k)`, so its sign needs no
/// normalisation.
pub(crate) fn is_upside_down(x: &[f64]) -> bool {
    let (qi, qj, qk, qw) = (x[QUAT], x[QUAT + 1], x[QUAT + 2], x[QUAT + 3]);
    qw * qw + qk * qk - qi * qi - qj * qj < 0.0
}

/// The attitude stored in a state vector.
pub(crate) fn orientation_of(x: &[f64]) -> UnitQuat {
    UnitQuat::new_normalize(Quaternion::new(x[QUAT + 3], x[QUAT], x[QUAT + 1], x[QUAT + 2]))
}

/// A 3-vector stored at `offset` of a state vector.
pub(crate) fn vec3_at(x: &[f64], offset: usize) -> Vec3 {
    Vec3::new(x[offset], x[offset + 1], x[offset + 2])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collision::robot::tests::paper_robot;

    /// The paper robot's state after 0.2 s of `steps` steps by `integrator`, from a tumbling, moving
    /// state with constant inputs (thrust 5 % over the weight, body moments, joint torques).
    fn flown(integrator: Integrator, steps: usize) -> Vec<f64> {
        let model = FloatingBaseModel::new(&paper_robot()).unwrap();
        let weight = model.total_mass() * crate::body::dynamics::GRAVITY;
        let mut plant = Plant::new(model);
        plant.inputs.thrust = 1.05 * weight;
        plant.inputs.moments_body = Vec3::new(0.02, -0.01, 0.005);
        plant.inputs.joint_torques.copy_from_slice(&[0.05, -0.03, 0.02]);
        let orientation = UnitQuat::from_euler_angles(0.1, -0.05, 0.3);
        let mut x = plant.rest_state(Vec3::new(0.0, 0.0, 1.0), orientation, &[0.3, -0.5, 0.8]);
        x[VEL..VEL + 3].copy_from_slice(&[0.4, -0.2, 0.1]);
        x[OMEGA..OMEGA + 3].copy_from_slice(&[0.5, -0.3, 0.2]);
        x[JOINTS + 3..JOINTS + 6].copy_from_slice(&[0.4, -0.2, 0.3]);
        let h = 0.2 / steps as f64;
        for _ in 0..steps {
            plant.step(&mut x, h, integrator).unwrap();
        }
        x
    }

    fn largest_difference(a: &[f64], b: &[f64]) -> f64 {
        a.iter().zip(b).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max)
    }

    /// Two plants of one model stepped together are each bit for bit the plant stepped alone, with
    /// every integrator, through restarts; a lane whose dynamics fail ends its step with the error a
    /// step alone gives, and the other lane goes on unaffected.
    #[test]
    fn plants_stepped_in_lanes_are_each_the_plant_stepped_alone() {
        let model = FloatingBaseModel::new(&paper_robot()).unwrap();
        let weight = model.total_mass() * crate::body::dynamics::GRAVITY;
        let mut a = Plant::new(model);
        a.inputs.thrust = 1.05 * weight;
        a.inputs.moments_body = Vec3::new(0.02, -0.01, 0.005);
        a.inputs.joint_torques.copy_from_slice(&[0.05, -0.03, 0.02]);
        let mut b = a.clone();
        b.inputs.thrust = 0.97 * weight;
        b.inputs.joint_torques.copy_from_slice(&[-0.04, 0.01, 0.03]);
        let xa0 = a.rest_state(
            Vec3::new(0.0, 0.0, 1.0),
            UnitQuat::from_euler_angles(0.1, -0.05, 0.3),
            &[0.3, -0.5, 0.8],
        );
        let mut xb0 = b.rest_state(Vec3::new(0.5, 0.0, 1.2), UnitQuat::identity(), &[-0.2, 0.4, -0.6]);
        xb0[OMEGA..OMEGA + 3].copy_from_slice(&[0.5, -0.3, 0.2]);
        for integrator in [Integrator::PredictedMidpoint, Integrator::Midpoint, Integrator::Rk4] {
            let (mut pair_a, mut pair_b, mut alone_a, mut alone_b) =
                (a.clone(), b.clone(), a.clone(), b.clone());
            let (mut xa, mut xb, mut ya, mut yb) = (xa0.clone(), xb0.clone(), xa0.clone(), xb0.clone());
            for step in 0..300 {
                if step == 150 {
                    for plant in [&mut pair_a, &mut pair_b, &mut alone_a, &mut alone_b] {
                        plant.restart();
                    }
                }
                // The last step shortened in one lane only.
                let hs = if step == 299 { [1e-3, 4e-4] } else { [1e-3, 1e-3] };
                let [ra, rb] =
                    Plant::step_pair([&mut pair_a, &mut pair_b], [&mut xa, &mut xb], hs, integrator);
                ra.unwrap();
                rb.unwrap();
                alone_a.step(&mut ya, hs[0], integrator).unwrap();
                alone_b.step(&mut yb, hs[1], integrator).unwrap();
                let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&xa), bits(&ya), "{integrator:?}, step {step}, lane 0");
                assert_eq!(bits(&xb), bits(&yb), "{integrator:?}, step {step}, lane 1");
            }
            // A lane that cannot be evaluated fails as alone; the other lane is unaffected.
            pair_a.inputs.thrust = f64::NAN;
            alone_a.inputs.thrust = f64::NAN;
            let [ra, rb] =
                Plant::step_pair([&mut pair_a, &mut pair_b], [&mut xa, &mut xb], [1e-3; 2], integrator);
            assert_eq!(ra, alone_a.step(&mut ya, 1e-3, integrator), "{integrator:?}");
            assert!(ra.is_err());
            rb.unwrap();
            alone_b.step(&mut yb, 1e-3, integrator).unwrap();
            assert_eq!(xb, yb, "{integrator:?}");
        }
    }

    /// The predicted midpoint rule's first step (and its first after a restart) is the midpoint rule's
    /// own; later steps take the last step's accelerations, so the two part.
    #[test]
    fn the_predicted_midpoint_rule_starts_as_the_midpoint_rule_and_then_reuses_accelerations() {
        let model = FloatingBaseModel::new(&paper_robot()).unwrap();
        let weight = model.total_mass() * crate::body::dynamics::GRAVITY;
        let mut predicted = Plant::new(model);
        predicted.inputs.thrust = 1.05 * weight;
        predicted.inputs.joint_torques.copy_from_slice(&[0.05, -0.03, 0.02]);
        let mut midpoint = predicted.clone();
        let start = predicted.rest_state(Vec3::new(0.0, 0.0, 1.0), UnitQuat::identity(), &[0.3, -0.5, 0.8]);
        let (mut a, mut b) = (start.clone(), start.clone());
        predicted.step(&mut a, 1e-3, Integrator::PredictedMidpoint).unwrap();
        midpoint.step(&mut b, 1e-3, Integrator::Midpoint).unwrap();
        assert_eq!(a, b, "the first step evaluates both stages");
        predicted.step(&mut a, 1e-3, Integrator::PredictedMidpoint).unwrap();
        midpoint.step(&mut b, 1e-3, Integrator::Midpoint).unwrap();
        let apart = largest_difference(&a, &b);
        assert!(apart > 0.0 && apart < 1e-7, "the second step predicts its first stage: {apart:e}");
        let mut c = start;
        predicted.restart();
        let mut fresh = midpoint.clone();
        fresh.restart();
        let mut d = c.clone();
        predicted.step(&mut c, 1e-3, Integrator::PredictedMidpoint).unwrap();
        fresh.step(&mut d, 1e-3, Integrator::Midpoint).unwrap();
        assert_eq!(c, d, "a restart forgets the last step's accelerations");
    }

    /// Halving the step divides the global error by 2^order: 4 for both midpoint rules, 16 for RK4
    /// (against RK4 at a 64th of the coarsest step).
    #[test]
    fn the_midpoint_rules_are_second_order_and_rk4_fourth() {
        let exact = flown(Integrator::Rk4, 3200);
        let orders =
            [(Integrator::PredictedMidpoint, 2.0), (Integrator::Midpoint, 2.0), (Integrator::Rk4, 4.0)];
        for (integrator, order) in orders {
            let coarse = largest_difference(&flown(integrator, 50), &exact);
            let fine = largest_difference(&flown(integrator, 100), &exact);
            let measured = (coarse / fine).log2();
            assert!(
                (measured - order).abs() < 0.25,
                "{integrator:?}: errors {coarse:.3e} → {fine:.3e}, order {measured:.2}, expected {order}"
            );
        }
    }
}
