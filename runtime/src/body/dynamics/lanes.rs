//! The articulated-body pass of forward dynamics, written once over a lane type: `f64` (one state,
//! [`FloatingBaseModel::forward_dynamics`]) or `f64x2` (two states of one model in SIMD lanes,
//! [`FloatingBaseModel::forward_dynamics_near_pair`]: a sweep's compensated and uncompensated flights
//! step in lockstep through the same drawn aircraft).
//!
//! The pass (Featherstone 2008, Table 7.1, in base coordinates; the recursions are written out at
//! `articulated_pass`) is built from [`super::spatial`]'s lane-generic algebra, whose operations do not
//! depend on the lane type; so each lane of a pair evaluation is bit for bit the evaluation of its state
//! alone (the tests check it). The model's constants are the same in every lane. The joint-torque
//! response ([`FloatingBaseModel::joint_torque_response`]) reuses the one-state pass's quantities.

use super::spatial::{Inertia6, Lanes, M3, Spatial, Sym3, V3, pair, solve_spd_blocks};
use super::{Axis, DynamicsError, DynamicsInputs, DynamicsOutput, FloatingBaseModel, FloatingBaseState};
use super::{MIN_JOINT_INERTIA, finish_output};
use crate::base::math::{JointAngle, Mat3, Vec3, sin_cos_near};

/// One body's inputs (its joint's `(sin q, cos q)`, `q`, `q̇`, `τ`) and pass quantities per lane:
/// the joint motion subspace `S`, the rigid (then articulated) inertia and bias, `U = I_A S`,
/// `1/D`, `u = τ − Sᵀ p_A`, and the result `q̈`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct BodyLanes<T> {
    pub(super) sin_cos: (T, T),
    q: T,
    qd: T,
    tau: T,
    s: Spatial<T>,
    ia: Inertia6<T>,
    pa: Spatial<T>,
    u_vec: Spatial<T>,
    d_inv: T,
    u: T,
    qdd: T,
}

impl<T: Lanes> BodyLanes<T> {
    pub(crate) const ZERO: BodyLanes<T> = BodyLanes {
        sin_cos: (T::ZERO, T::ZERO),
        q: T::ZERO,
        qd: T::ZERO,
        tau: T::ZERO,
        s: Spatial::ZERO,
        ia: Inertia6::ZERO,
        pa: Spatial::ZERO,
        u_vec: Spatial::ZERO,
        d_inv: T::ZERO,
        u: T::ZERO,
        qdd: T::ZERO,
    };
}

/// Why a pass stopped: a joint's articulated inertia `D` (in some lane) is not positive, or the base's
/// articulated inertia is singular.
enum PassError<T> {
    Joint { joint: usize, d: T },
    Base,
}

/// The articulated-body pass: from the base twist `v_base` (body axes), the external wrench on the base
/// `f_ext` and every body's inputs in `bodies`, the base acceleration `a'` (gravity-free, body axes) and
/// every `q̈` (in `bodies`); the base's articulated inertia into `base`.
///
/// Every spatial quantity is in base coordinates: the inertial frame that coincides with B at this
/// instant. Then `v_k = v_{k−1} + S_k q̇_k`, `a_k = a_{k−1} + S_k q̈_k + v_k ×ₘ S_k q̇_k`, and articulated
/// inertias add without frame changes (Featherstone 2008, §7.3 in a common frame).
///
/// Pass 1 (outward): body poses in B, joint axes, velocities, velocity-product accelerations `a_v` (the
/// accelerations with the base acceleration and q̈ zero: `a_v,k = a_v,k−1 + v_k ×ₘ S_k q̇_k`), rigid
/// inertias and bias forces `p = I a_v + v ×* I v`. With the bias taken about `a_v`, the accelerations
/// left, `a' = a − a_v`, obey `a'_k = a'_k−1 + S_k q̈_k` and the recursion needs no `c` terms
/// (Featherstone 2008, §7.3: the bias force of the RNEA with q̈ = 0). `p` is the rate of change of the
/// body's momentum about the (inertial) base origin at `a_v`: with `u = v + ω × c` the velocity and
/// `a_c = a_v,lin + a_v,ang × c + ω × u` the acceleration of the centre of mass c,
/// `p = (Ī a_v,ang + ω × Ī ω + c × m a_c; m a_c)` (Euler's equations about c, shifted to the origin;
/// the shift's rate `u × m u` vanishes).
///
/// Pass 2 (inward): body k's `I_A` and `p_A` are its rigid inertia and bias plus the articulated inertia
/// `I_a` and bias `p_a` its child passes on: `I_a = I_A − U Uᵀ/D`, `p_a = p_A + U u/D` (Featherstone
/// 2008, Table 7.1 with the c terms in the bias), with `U = I_A S`, `D = Sᵀ U`, `u = τ − Sᵀ p_A`.
///
/// Base: `I_A a' = −p_A`. Pass 3 (outward): `q̈_k = (u_k − U_kᵀ a') / D_k`, `a' ← a' + S_k q̈_k`.
#[inline(always)]
fn articulated_pass<T: Lanes>(
    model: &FloatingBaseModel,
    v_base: &Spatial<T>,
    f_ext: &Spatial<T>,
    bodies: &mut [BodyLanes<T>],
    base: &mut Inertia6<T>,
) -> Result<Spatial<T>, PassError<T>> {
    let mut rotation = M3::splat(&Mat3::identity());
    let mut translation = V3::ZERO;
    let mut v = *v_base;
    let mut a_v = Spatial::ZERO;
    for (k, (body, s)) in model.bodies.iter().zip(bodies.iter_mut()).enumerate() {
        let tree_rotation = M3::splat(&body.tree.rotation);
        let tree_translation = V3::splat(&body.tree.translation);
        // T_parent_body(q) = tree · Rz(q) or tree · Tz(q).
        let (local_rotation, local_translation) = match body.axis {
            Axis::RevoluteZ => {
                let (sin, cos) = s.sin_cos;
                let (x, y) = (tree_rotation.c[0], tree_rotation.c[1]);
                let col0 = x.scale(cos).add(&y.scale(sin));
                let col1 = y.scale(cos).sub(&x.scale(sin));
                (M3 { c: [col0, col1, tree_rotation.c[2]] }, tree_translation)
            }
            Axis::PrismaticZ => (tree_rotation, tree_translation.add(&tree_rotation.c[2].scale(s.q))),
        };
        if k == 0 {
            (rotation, translation) = (local_rotation, local_translation);
        } else {
            translation = rotation.mul_vec(&local_translation).add(&translation);
            rotation = rotation.mul(&local_rotation);
        }
        let z = rotation.c[2];
        s.s = match body.axis {
            Axis::RevoluteZ => Spatial { ang: z, lin: translation.cross(&z) },
            Axis::PrismaticZ => Spatial { ang: V3::ZERO, lin: z },
        };
        let vj = Spatial { ang: s.s.ang.scale(s.qd), lin: s.s.lin.scale(s.qd) };
        // v_k ×ₘ S q̇ = v_k−1 ×ₘ S q̇ (S q̇ ×ₘ S q̇ = 0).
        a_v = a_v.add(&v.cross_motion(&vj));
        v = v.add(&vj);
        let com = rotation.mul_vec(&V3::splat(&body.com)).add(&translation);
        let inertia_com = Sym3::splat(&body.inertia_com).rotated(&rotation);
        let u_com = v.lin.add(&v.ang.cross(&com));
        let f = a_v.lin.add(&a_v.ang.cross(&com)).add(&v.ang.cross(&u_com)).scale(T::splat(body.mass));
        let n =
            inertia_com.mul_vec(&a_v.ang).add(&v.ang.cross(&inertia_com.mul_vec(&v.ang))).add(&com.cross(&f));
        s.pa = Spatial { ang: n, lin: f };
        s.ia = Inertia6::rigid(body.mass, &com, &inertia_com);
    }
    let base_inertia = Inertia6::splat(&model.base_inertia);
    let bias = v_base.cross_force(&base_inertia.mul(v_base));

    let mut passed_on: Option<(Inertia6<T>, Spatial<T>)> = None;
    for (k, s) in bodies.iter_mut().enumerate().rev() {
        let (mut ia, mut pa) = (s.ia, s.pa);
        if let Some((child_ia, child_pa)) = &passed_on {
            ia.add_assign(child_ia);
            pa = pa.add(child_pa);
        }
        let u_vec = ia.mul(&s.s);
        let d = s.s.dot(&u_vec);
        // NaN-safe: a NaN D fails the comparison and is reported too.
        if d.any(|d| d.is_nan() || d <= MIN_JOINT_INERTIA) {
            return Err(PassError::Joint { joint: k, d });
        }
        let d_inv = T::splat(1.0) / d;
        let u = s.tau - s.s.dot(&pa);
        s.u_vec = u_vec;
        s.d_inv = d_inv;
        s.u = u;
        let ua_scaled = u_vec.ang.scale(d_inv);
        let ul_scaled = u_vec.lin.scale(d_inv);
        ia.a.sub_outer(&ua_scaled, &u_vec.ang);
        ia.b.sub_outer(&ua_scaled, &u_vec.lin);
        ia.c.sub_outer(&ul_scaled, &u_vec.lin);
        pa = Spatial { ang: pa.ang.add(&ua_scaled.scale(u)), lin: pa.lin.add(&ul_scaled.scale(u)) };
        passed_on = Some((ia, pa));
    }
    *base = base_inertia;
    let mut pa_base = Spatial { ang: bias.ang.sub(&f_ext.ang), lin: bias.lin.sub(&f_ext.lin) };
    if let Some((child_ia, child_pa)) = &passed_on {
        base.add_assign(child_ia);
        pa_base = pa_base.add(child_pa);
    }
    let a_base = solve_spd_blocks(base, &pa_base).ok_or(PassError::Base)?;

    let mut a = a_base;
    for s in bodies.iter_mut() {
        s.qdd = (s.u - s.u_vec.dot(&a)) * s.d_inv;
        a = a.add_scaled(&s.s, s.qdd);
    }
    Ok(a_base)
}

/// The per-body buffers and the base's articulated inertia of a one-lane evaluation (what
/// [`FloatingBaseModel::joint_torque_response`] reads after [`FloatingBaseModel::forward_dynamics`]).
#[derive(Debug, Clone)]
pub(crate) struct Scratch {
    pub(super) bodies: Vec<BodyLanes<f64>>,
    base: Inertia6<f64>,
    /// Per-body bias of the joint response.
    response: Vec<Spatial<f64>>,
}

impl Scratch {
    pub(super) fn new(dof: usize) -> Scratch {
        Scratch {
            bodies: vec![BodyLanes::ZERO; dof],
            base: Inertia6::ZERO,
            response: vec![Spatial::ZERO; dof],
        }
    }
}

/// What [`FloatingBaseModel::forward_dynamics_near_pair`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum PairEvaluation {
    /// Both outputs hold their state's accelerations.
    Done,
    /// A lane hit a singular or non-finite case: nothing is written, and each state should be
    /// evaluated alone (which reports its error).
    Alone,
}

impl FloatingBaseModel {
    /// The pass for one state with every joint's `(sin q, cos q)` in `out`'s scratch.
    pub(super) fn articulated_body(
        &self,
        state: &FloatingBaseState,
        inputs: &DynamicsInputs,
        out: &mut DynamicsOutput,
    ) -> Result<(), DynamicsError> {
        let r_world_body = *state.orientation.to_rotation_matrix().matrix();
        let force_body =
            Vec3::new(0.0, 0.0, inputs.thrust) + r_world_body.tr_mul(&inputs.external_force_world);
        let v_base = Spatial {
            ang: V3::from_vec(&state.angular_velocity_body),
            lin: V3::from_vec(&state.linear_velocity_body),
        };
        let f_ext = Spatial { ang: V3::from_vec(&inputs.moments_body), lin: V3::from_vec(&force_body) };
        let scratch = &mut out.scratch;
        for (((s, &q), &qd), &tau) in
            scratch.bodies.iter_mut().zip(&state.q).zip(&state.qd).zip(&inputs.joint_torques)
        {
            (s.q, s.qd, s.tau) = (q, qd, tau);
        }
        let a_base = articulated_pass(self, &v_base, &f_ext, &mut scratch.bodies, &mut scratch.base)
            .map_err(|e| match e {
                PassError::Joint { joint, d } => DynamicsError::SingularJointInertia { joint, value: d },
                PassError::Base => DynamicsError::SingularBaseInertia,
            })?;
        for (qdd, s) in out.qdd.iter_mut().zip(&out.scratch.bodies) {
            *qdd = s.qdd;
        }
        let (omega_dot, v_dot, world) =
            finish_output(self, state, &r_world_body, a_base.ang.lane(0), a_base.lin.lane(0));
        out.base_angular_acceleration_body = omega_dot;
        out.base_spatial_linear_acceleration_body = v_dot;
        out.base_linear_acceleration_world = world;
        // A NaN or infinity anywhere makes the sum non-finite (∞ − ∞ is NaN).
        let finite = (omega_dot.sum() + v_dot.sum() + out.qdd.iter().sum::<f64>()).is_finite();
        if !finite {
            return Err(DynamicsError::NonFiniteResult);
        }
        Ok(())
    }

    /// The joint accelerations' response to the joint torques at the state of the last
    /// [`Self::forward_dynamics`] call on `out`: `A = ∂q̈/∂τ` (M×M, row-major into `response`, s²/kg·m²
    /// for revolute joints), so that `q̈(τ) = q̈(0) + A·τ` with everything else held. It is the inverse of
    /// the joint-space inertia of the floating system with the base free (the Schur complement of the
    /// base block of the mass matrix).
    ///
    /// `q̈` is affine in `τ` and the velocity products, gravity and base inputs only enter its constant
    /// part, so column j is the articulated-body recursion of the unit torque `e_j` alone (Featherstone
    /// 2008, Table 7.1 with `v = 0`, `p^A = 0`, `c = 0`), reusing that call's `U_k`, `D_k` and articulated
    /// inertias: inward `u_k = δ_kj − S_kᵀ p_k`, `p_parent += p_k + U_k u_k / D_k`; at the base
    /// `I^A_0 a_0 = −p_0`; outward `q̈_k = (u_k − U_kᵀ a) / D_k`, `a ← a + S_k q̈_k`. Costs a fraction of a
    /// forward-dynamics call per column.
    pub fn joint_torque_response(
        &self,
        out: &mut DynamicsOutput,
        response: &mut [f64],
    ) -> Result<(), DynamicsError> {
        let n = self.dof();
        let scratch = &mut out.scratch;
        if response.len() != n * n
            || scratch.bodies.len() != n
            || scratch.response.len() != n
            || out.response_u.len() != n
        {
            return Err(DynamicsError::WrongArity { what: "response", expected: n * n, got: response.len() });
        }
        let u = &mut out.response_u;
        for j in 0..n {
            scratch.response.iter_mut().for_each(|p| *p = Spatial::ZERO);
            let mut p_base = Spatial::ZERO;
            for k in (0..n).rev() {
                let s = &scratch.bodies[k];
                let p = scratch.response[k];
                u[k] = if k == j { 1.0 } else { 0.0 } - s.s.dot(&p);
                let up = p.add_scaled(&s.u_vec, u[k] * s.d_inv);
                match k.checked_sub(1) {
                    Some(parent) => scratch.response[parent] = scratch.response[parent].add(&up),
                    None => p_base = p_base.add(&up),
                }
            }
            let mut a = solve_spd_blocks(&scratch.base, &p_base).ok_or(DynamicsError::SingularBaseInertia)?;
            for (k, s) in scratch.bodies.iter().enumerate() {
                let qdd = (u[k] - s.u_vec.dot(&a)) * s.d_inv;
                response[k * n + j] = qdd;
                a = a.add_scaled(&s.s, qdd);
            }
        }
        if !response.iter().all(|v| v.is_finite()) {
            return Err(DynamicsError::NonFiniteResult);
        }
        Ok(())
    }

    /// [`Self::forward_dynamics_near`] for two states of this model at once (their inputs, outputs and
    /// reference angles), each lane bit for bit the one-lane evaluation. Writes the accelerations of
    /// both outputs (not the pass quantities [`Self::joint_torque_response`] reads: call
    /// [`Self::forward_dynamics`] before that). [`PairEvaluation::Alone`] when a lane needs the
    /// one-lane path's error (a singular joint or base inertia, a non-finite result).
    pub(crate) fn forward_dynamics_near_pair(
        &self,
        states: [&FloatingBaseState; 2],
        inputs: [&DynamicsInputs; 2],
        outs: [&mut DynamicsOutput; 2],
        near: [&[JointAngle]; 2],
    ) -> Result<PairEvaluation, DynamicsError> {
        for lane in 0..2 {
            self.check_sizes(states[lane], inputs[lane], &*outs[lane], near[lane].len())?;
        }
        let r_world_body = [0, 1].map(|i| *states[i].orientation.to_rotation_matrix().matrix());
        let force_body = [0, 1].map(|i| {
            Vec3::new(0.0, 0.0, inputs[i].thrust) + r_world_body[i].tr_mul(&inputs[i].external_force_world)
        });
        let [out0, out1] = outs;
        let bodies = &mut out0.lanes;
        bodies.resize(self.bodies.len(), BodyLanes::ZERO);
        for (k, s) in bodies.iter_mut().enumerate() {
            let (s0, c0) = sin_cos_near(states[0].q[k], &near[0][k]);
            let (s1, c1) = sin_cos_near(states[1].q[k], &near[1][k]);
            s.sin_cos = (pair(s0, s1), pair(c0, c1));
            s.q = pair(states[0].q[k], states[1].q[k]);
            s.qd = pair(states[0].qd[k], states[1].qd[k]);
            s.tau = pair(inputs[0].joint_torques[k], inputs[1].joint_torques[k]);
        }
        let v_base = Spatial {
            ang: V3::pair(&states[0].angular_velocity_body, &states[1].angular_velocity_body),
            lin: V3::pair(&states[0].linear_velocity_body, &states[1].linear_velocity_body),
        };
        let f_ext = Spatial {
            ang: V3::pair(&inputs[0].moments_body, &inputs[1].moments_body),
            lin: V3::pair(&force_body[0], &force_body[1]),
        };
        let mut base = Inertia6::ZERO;
        let Ok(a_base) = articulated_pass(self, &v_base, &f_ext, bodies, &mut base) else {
            return Ok(PairEvaluation::Alone);
        };
        let mut finite = true;
        let mut results = [(Vec3::zeros(), Vec3::zeros(), Vec3::zeros()); 2];
        for (lane, result) in results.iter_mut().enumerate() {
            *result = finish_output(
                self,
                states[lane],
                &r_world_body[lane],
                a_base.ang.lane(lane),
                a_base.lin.lane(lane),
            );
            let (omega_dot, v_dot, _) = *result;
            let qdd_sum = bodies.iter().map(|s| s.qdd.lane(lane)).sum::<f64>();
            finite &= (omega_dot.sum() + v_dot.sum() + qdd_sum).is_finite();
        }
        if !finite {
            return Ok(PairEvaluation::Alone);
        }
        for (k, s) in out0.lanes.iter().enumerate() {
            out0.qdd[k] = s.qdd.lane(0);
            out1.qdd[k] = s.qdd.lane(1);
        }
        for (lane, out) in [out0, out1].into_iter().enumerate() {
            let (omega_dot, v_dot, world) = results[lane];
            out.base_angular_acceleration_body = omega_dot;
            out.base_spatial_linear_acceleration_body = v_dot;
            out.base_linear_acceleration_world = world;
        }
        Ok(PairEvaluation::Done)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::base::math::UnitQuat;
    use crate::base::model::test_robots::paper_robot;
    use rand_chacha::ChaCha8Rng;
    use rand_chacha::rand_core::{Rng, SeedableRng};

    fn uniform(rng: &mut ChaCha8Rng, scale: f64) -> f64 {
        scale * (2.0 * (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64 - 1.0)
    }

    /// Each lane of the pair evaluation equals a scalar evaluation of its state bit for bit, on random
    /// states, inputs and reference angles (the expansions of `sin_cos_near` included), for revolute
    /// and prismatic arms and for two different states as well as one state twice.
    #[test]
    fn each_lane_is_bit_for_bit_the_scalar_evaluation() {
        let mut robots = vec![paper_robot()];
        let mut prismatic = paper_robot();
        if let Some(arm) = prismatic.arm.as_mut() {
            arm.rows[1].joint = crate::base::model::JointKind::Prismatic;
        }
        robots.push(prismatic);
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        for robot in &robots {
            let model = FloatingBaseModel::with_body_com(
                robot,
                Vec3::new(0.0, 0.0, -9.81),
                Vec3::new(0.01, -0.02, 0.005),
            )
            .unwrap();
            let m = model.dof();
            for _ in 0..300 {
                let mut lane_state = || {
                    let mut s = model.new_state();
                    let mut r = |scale| uniform(&mut rng, scale);
                    s.position_world = Vec3::new(r(2.0), r(2.0), r(2.0));
                    s.orientation = UnitQuat::from_euler_angles(r(0.5), r(0.5), r(3.0));
                    s.linear_velocity_body = Vec3::new(r(2.0), r(2.0), r(2.0));
                    s.angular_velocity_body = Vec3::new(r(3.0), r(3.0), r(3.0));
                    s.q.iter_mut().for_each(|q| *q = r(1.5));
                    s.qd.iter_mut().for_each(|q| *q = r(4.0));
                    let mut i = model.new_inputs();
                    i.thrust = 20.0 + r(10.0);
                    i.moments_body = Vec3::new(r(1.0), r(1.0), r(0.3));
                    i.joint_torques.iter_mut().for_each(|t| *t = r(0.5));
                    i.external_force_world = Vec3::new(r(3.0), r(3.0), r(3.0));
                    let near: Vec<JointAngle> = s.q.iter().map(|&q| JointAngle::new(q + r(0.002))).collect();
                    (s, i, near)
                };
                let (a, b) = (lane_state(), lane_state());
                for (first, second) in [(&a, &b), (&a, &a)] {
                    let (mut pair_a, mut pair_b) = (model.new_output(), model.new_output());
                    let done = model
                        .forward_dynamics_near_pair(
                            [&first.0, &second.0],
                            [&first.1, &second.1],
                            [&mut pair_a, &mut pair_b],
                            [&first.2, &second.2],
                        )
                        .unwrap();
                    assert_eq!(done, PairEvaluation::Done);
                    for ((state, inputs, near), got) in [(first, &pair_a), (second, &pair_b)] {
                        let mut alone = model.new_output();
                        model.forward_dynamics_near(state, inputs, &mut alone, near).unwrap();
                        let bits = |v: &Vec3| v.map(f64::to_bits);
                        assert_eq!(
                            bits(&got.base_angular_acceleration_body),
                            bits(&alone.base_angular_acceleration_body)
                        );
                        assert_eq!(
                            bits(&got.base_spatial_linear_acceleration_body),
                            bits(&alone.base_spatial_linear_acceleration_body)
                        );
                        assert_eq!(
                            bits(&got.base_linear_acceleration_world),
                            bits(&alone.base_linear_acceleration_world)
                        );
                        let qdd_bits = |q: &[f64]| q.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                        assert_eq!(qdd_bits(&got.qdd), qdd_bits(&alone.qdd), "M = {m}");
                    }
                }
            }
        }
    }

    /// A lane the scalar path would reject sends both states to it.
    #[test]
    fn a_singular_lane_sends_both_to_the_scalar_path() {
        let robot = paper_robot();
        let mut model = FloatingBaseModel::new(&robot).unwrap();
        let (state, inputs) = (model.new_state(), model.new_inputs());
        let mut bad = inputs.clone();
        bad.thrust = f64::NAN;
        let (mut a, mut b) = (model.new_output(), model.new_output());
        let near = vec![JointAngle::new(0.0); model.dof()];
        let result = model.forward_dynamics_near_pair(
            [&state, &state],
            [&inputs, &bad],
            [&mut a, &mut b],
            [&near, &near],
        );
        assert_eq!(result, Ok(PairEvaluation::Alone));
        model.bodies.truncate(0);
        let empty = (model.new_state(), model.new_inputs());
        let (mut a, mut b) = (model.new_output(), model.new_output());
        let result = model.forward_dynamics_near_pair(
            [&empty.0, &empty.0],
            [&empty.1, &empty.1],
            [&mut a, &mut b],
            [&[], &[]],
        );
        assert_eq!(result, Ok(PairEvaluation::Done), "a model without an arm is evaluated too");
    }
}
