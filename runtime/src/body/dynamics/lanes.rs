//! Two states of one floating-base model in SIMD lanes: the articulated-body algorithm of
//! [`FloatingBaseModel::forward_dynamics_near`] for both at once (a sweep's compensated and
//! uncompensated flights step in lockstep through the same drawn aircraft).
//!
//! Every operation is the scalar algorithm's, in the same order (IEEE addition, multiplication and
//! division per lane, no fused multiply-add), so each lane's result is bit for bit a scalar call's; the
//! tests check that on random states. Lane 0 and lane 1 are the two states; the model's constants are
//! the same in both lanes.

use wide::f64x2;

use super::spatial::{Inertia6, Sym3};

use super::MIN_JOINT_INERTIA;
use super::{Axis, DynamicsError, DynamicsInputs, DynamicsOutput, FloatingBaseModel, FloatingBaseState};
use crate::base::math::{JointAngle, Mat3, Vec3, sin_cos_near};

type L = f64x2;

#[inline(always)]
fn splat(v: f64) -> L {
    f64x2::splat(v)
}

#[inline(always)]
fn pair(a: f64, b: f64) -> L {
    f64x2::new([a, b])
}

/// A 3-vector per lane.
#[derive(Clone, Copy)]
struct V3 {
    x: L,
    y: L,
    z: L,
}

impl V3 {
    const ZERO: V3 = V3 { x: f64x2::ZERO, y: f64x2::ZERO, z: f64x2::ZERO };

    #[inline(always)]
    fn splat(v: &Vec3) -> V3 {
        V3 { x: splat(v.x), y: splat(v.y), z: splat(v.z) }
    }
    #[inline(always)]
    fn pair(a: &Vec3, b: &Vec3) -> V3 {
        V3 { x: pair(a.x, b.x), y: pair(a.y, b.y), z: pair(a.z, b.z) }
    }
    #[inline(always)]
    fn lane(&self, i: usize) -> Vec3 {
        Vec3::new(self.x.to_array()[i], self.y.to_array()[i], self.z.to_array()[i])
    }
    #[inline(always)]
    fn add(&self, o: &V3) -> V3 {
        V3 { x: self.x + o.x, y: self.y + o.y, z: self.z + o.z }
    }
    #[inline(always)]
    fn sub(&self, o: &V3) -> V3 {
        V3 { x: self.x - o.x, y: self.y - o.y, z: self.z - o.z }
    }
    #[inline(always)]
    fn scale(&self, s: L) -> V3 {
        V3 { x: self.x * s, y: self.y * s, z: self.z * s }
    }
    /// nalgebra's `a × b`: `(a_y b_z − a_z b_y, a_z b_x − a_x b_z, a_x b_y − a_y b_x)`.
    #[inline(always)]
    fn cross(&self, b: &V3) -> V3 {
        V3 { x: self.y * b.z - self.z * b.y, y: self.z * b.x - self.x * b.z, z: self.x * b.y - self.y * b.x }
    }
    /// nalgebra's `a · b`: `(a_x b_x + a_y b_y) + a_z b_z`.
    #[inline(always)]
    fn dot(&self, b: &V3) -> L {
        self.x * b.x + self.y * b.y + self.z * b.z
    }
}

/// A 3×3 matrix per lane, by columns.
#[derive(Clone, Copy)]
struct M3 {
    c: [V3; 3],
}

impl M3 {
    #[inline(always)]
    fn splat(m: &Mat3) -> M3 {
        let col = |j: usize| V3::splat(&m.column(j).into_owned());
        M3 { c: [col(0), col(1), col(2)] }
    }
    #[inline(always)]
    fn row(&self, i: usize) -> V3 {
        let at = |v: &V3| match i {
            0 => v.x,
            1 => v.y,
            _ => v.z,
        };
        V3 { x: at(&self.c[0]), y: at(&self.c[1]), z: at(&self.c[2]) }
    }
    /// `M v` as nalgebra's gemv sums it: `(c₀ v_x + c₁ v_y) + c₂ v_z`.
    #[inline(always)]
    fn mul_vec(&self, v: &V3) -> V3 {
        self.c[0].scale(v.x).add(&self.c[1].scale(v.y)).add(&self.c[2].scale(v.z))
    }
    /// `Mᵀ v`: one dot product per column.
    #[inline(always)]
    fn tr_mul(&self, v: &V3) -> V3 {
        V3 { x: self.c[0].dot(v), y: self.c[1].dot(v), z: self.c[2].dot(v) }
    }
    /// `M N`, column by column.
    #[inline(always)]
    fn mul(&self, n: &M3) -> M3 {
        M3 { c: [self.mul_vec(&n.c[0]), self.mul_vec(&n.c[1]), self.mul_vec(&n.c[2])] }
    }
    #[inline(always)]
    fn add_assign(&mut self, o: &M3) {
        for (a, b) in self.c.iter_mut().zip(&o.c) {
            *a = a.add(b);
        }
    }
    /// `M −= a bᵀ`.
    #[inline(always)]
    fn sub_outer(&mut self, a: &V3, b: &V3) {
        let bj = [b.x, b.y, b.z];
        for (col, &b) in self.c.iter_mut().zip(&bj) {
            *col = col.sub(&a.scale(b));
        }
    }
}

/// [`Sym3`] per lane.
#[derive(Clone, Copy)]
struct S3 {
    xx: L,
    xy: L,
    xz: L,
    yy: L,
    yz: L,
    zz: L,
}

impl S3 {
    const ZERO: S3 = S3 {
        xx: f64x2::ZERO,
        xy: f64x2::ZERO,
        xz: f64x2::ZERO,
        yy: f64x2::ZERO,
        yz: f64x2::ZERO,
        zz: f64x2::ZERO,
    };

    #[inline(always)]
    fn splat(s: &Sym3) -> S3 {
        S3 {
            xx: splat(s.xx),
            xy: splat(s.xy),
            xz: splat(s.xz),
            yy: splat(s.yy),
            yz: splat(s.yz),
            zz: splat(s.zz),
        }
    }
    #[inline(always)]
    fn mul_vec(&self, v: &V3) -> V3 {
        V3 {
            x: self.xx * v.x + self.xy * v.y + self.xz * v.z,
            y: self.xy * v.x + self.yy * v.y + self.yz * v.z,
            z: self.xz * v.x + self.yz * v.y + self.zz * v.z,
        }
    }
    #[inline(always)]
    fn add(&self, o: &S3) -> S3 {
        S3 {
            xx: self.xx + o.xx,
            xy: self.xy + o.xy,
            xz: self.xz + o.xz,
            yy: self.yy + o.yy,
            yz: self.yz + o.yz,
            zz: self.zz + o.zz,
        }
    }
    #[inline(always)]
    fn sub_outer(&mut self, a: &V3, b: &V3) {
        self.xx -= a.x * b.x;
        self.xy -= a.x * b.y;
        self.xz -= a.x * b.z;
        self.yy -= a.y * b.y;
        self.yz -= a.y * b.z;
        self.zz -= a.z * b.z;
    }
    /// [`Sym3::rotated`]: `R S Rᵀ` by rows of R.
    #[inline(always)]
    fn rotated(&self, r: &M3) -> S3 {
        let (r0, r1, r2) = (r.row(0), r.row(1), r.row(2));
        let (m0, m1, m2) = (self.mul_vec(&r0), self.mul_vec(&r1), self.mul_vec(&r2));
        S3 {
            xx: m0.dot(&r0),
            xy: m0.dot(&r1),
            xz: m0.dot(&r2),
            yy: m1.dot(&r1),
            yz: m1.dot(&r2),
            zz: m2.dot(&r2),
        }
    }
    /// [`Sym3::inverse`]; `None` when a lane's determinant is 0.
    #[inline(always)]
    fn inverse(&self) -> Option<S3> {
        let S3 { xx, xy, xz, yy, yz, zz } = *self;
        let c_xx = yy * zz - yz * yz;
        let c_xy = xz * yz - xy * zz;
        let c_xz = xy * yz - xz * yy;
        let det = xx * c_xx + xy * c_xy + xz * c_xz;
        if det.to_array().contains(&0.0) {
            return None;
        }
        let inv = splat(1.0) / det;
        Some(S3 {
            xx: c_xx * inv,
            xy: c_xy * inv,
            xz: c_xz * inv,
            yy: (xx * zz - xz * xz) * inv,
            yz: (xy * xz - xx * yz) * inv,
            zz: (xx * yy - xy * xy) * inv,
        })
    }
}

/// [`Spatial`] per lane.
#[derive(Clone, Copy)]
struct Sp {
    ang: V3,
    lin: V3,
}

impl Sp {
    const ZERO: Sp = Sp { ang: V3::ZERO, lin: V3::ZERO };

    #[inline(always)]
    fn cross_motion(&self, m: &Sp) -> Sp {
        Sp { ang: self.ang.cross(&m.ang), lin: self.ang.cross(&m.lin).add(&self.lin.cross(&m.ang)) }
    }
    #[inline(always)]
    fn cross_force(&self, f: &Sp) -> Sp {
        Sp { ang: self.ang.cross(&f.ang).add(&self.lin.cross(&f.lin)), lin: self.ang.cross(&f.lin) }
    }
    #[inline(always)]
    fn add(&self, o: &Sp) -> Sp {
        Sp { ang: self.ang.add(&o.ang), lin: self.lin.add(&o.lin) }
    }
    #[inline(always)]
    fn dot(&self, o: &Sp) -> L {
        self.ang.dot(&o.ang) + self.lin.dot(&o.lin)
    }
}

/// [`Inertia6`] per lane.
#[derive(Clone, Copy)]
struct I6 {
    a: S3,
    b: M3,
    c: S3,
}

impl I6 {
    const ZERO: I6 = I6 { a: S3::ZERO, b: M3 { c: [V3::ZERO; 3] }, c: S3::ZERO };

    #[inline(always)]
    fn splat(i: &Inertia6) -> I6 {
        I6 { a: S3::splat(&i.a), b: M3::splat(&i.b), c: S3::splat(&i.c) }
    }
    /// [`Inertia6::rigid`] with a lane-independent mass.
    #[inline(always)]
    fn rigid(mass: f64, com: &V3, inertia_com: &S3) -> I6 {
        let m = splat(mass);
        let (x, y, z) = (com.x, com.y, com.z);
        let (mx, my, mz) = (m * x, m * y, m * z);
        let shift = S3 {
            xx: my * y + mz * z,
            xy: -(mx * y),
            xz: -(mx * z),
            yy: mx * x + mz * z,
            yz: -(my * z),
            zz: mx * x + my * y,
        };
        let zero = f64x2::ZERO;
        let b = M3 {
            c: [V3 { x: zero, y: mz, z: -my }, V3 { x: -mz, y: zero, z: mx }, V3 { x: my, y: -mx, z: zero }],
        };
        I6 { a: inertia_com.add(&shift), b, c: S3 { xx: m, xy: zero, xz: zero, yy: m, yz: zero, zz: m } }
    }
    #[inline(always)]
    fn mul(&self, m: &Sp) -> Sp {
        Sp {
            ang: self.a.mul_vec(&m.ang).add(&self.b.mul_vec(&m.lin)),
            lin: self.b.tr_mul(&m.ang).add(&self.c.mul_vec(&m.lin)),
        }
    }
    #[inline(always)]
    fn add_assign(&mut self, o: &I6) {
        self.a = self.a.add(&o.a);
        self.b.add_assign(&o.b);
        self.c = self.c.add(&o.c);
    }
}

/// [`super::solve_spd_blocks`] per lane; `None` when a lane's blocks are singular.
#[inline(always)]
fn solve_spd_blocks(inertia: &I6, bias: &Sp) -> Option<Sp> {
    let c_inv = inertia.c.inverse()?;
    let b = &inertia.b;
    let (b0, b1, b2) = (b.row(0), b.row(1), b.row(2));
    let (g0, g1, g2) = (c_inv.mul_vec(&b0), c_inv.mul_vec(&b1), c_inv.mul_vec(&b2));
    let a = &inertia.a;
    let schur = S3 {
        xx: a.xx - g0.dot(&b0),
        xy: a.xy - g0.dot(&b1),
        xz: a.xz - g0.dot(&b2),
        yy: a.yy - g1.dot(&b1),
        yz: a.yz - g1.dot(&b2),
        zz: a.zz - g2.dot(&b2),
    };
    let schur_inv = schur.inverse()?;
    let f = &bias.lin;
    let rhs = V3 { x: g0.dot(f), y: g1.dot(f), z: g2.dot(f) }.sub(&bias.ang);
    let alpha = schur_inv.mul_vec(&rhs);
    let neg_f = V3 { x: -f.x, y: -f.y, z: -f.z };
    let beta = c_inv.mul_vec(&neg_f.sub(&b.tr_mul(&alpha)));
    Some(Sp { ang: alpha, lin: beta })
}

/// One body's pass-1 and pass-2 quantities, per lane (kept in the first lane's [`DynamicsOutput`]).
#[derive(Clone, Copy)]
pub(crate) struct BodyLanes {
    s: Sp,
    ia: I6,
    pa: Sp,
    u_vec: Sp,
    d_inv: L,
    u: L,
}

impl BodyLanes {
    pub(crate) const ZERO: BodyLanes = BodyLanes {
        s: Sp::ZERO,
        ia: I6::ZERO,
        pa: Sp::ZERO,
        u_vec: Sp::ZERO,
        d_inv: f64x2::ZERO,
        u: f64x2::ZERO,
    };
}

impl std::fmt::Debug for BodyLanes {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("BodyLanes")
    }
}

/// Most arm bodies the lockstep evaluation handles (longer arms take the scalar path).
pub(crate) const MAX_LANE_BODIES: usize = 8;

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
    /// [`Self::forward_dynamics_near`] for two states of this model at once (their inputs, outputs and
    /// reference angles), each lane bit for bit the scalar evaluation. Writes the accelerations of
    /// both outputs (not the pass quantities [`Self::joint_torque_response`] reads: call
    /// [`Self::forward_dynamics`] before that). [`PairEvaluation::Alone`] when a lane needs the
    /// scalar path's error (a singular joint or base inertia, a non-finite result) or the arm is longer
    /// than [`MAX_LANE_BODIES`].
    pub(crate) fn forward_dynamics_near_pair(
        &self,
        states: [&FloatingBaseState; 2],
        inputs: [&DynamicsInputs; 2],
        outs: [&mut DynamicsOutput; 2],
        near: [&[JointAngle]; 2],
    ) -> Result<PairEvaluation, DynamicsError> {
        let m = self.bodies.len();
        if m > MAX_LANE_BODIES {
            return Ok(PairEvaluation::Alone);
        }
        for lane in 0..2 {
            self.check_sizes(states[lane], inputs[lane], &*outs[lane], near[lane].len())?;
        }
        // The lane-wise entry quantities, computed per lane exactly as the scalar algorithm does.
        let r_world_body = [0, 1].map(|i| *states[i].orientation.to_rotation_matrix().matrix());
        let force_body = [0, 1].map(|i| {
            Vec3::new(0.0, 0.0, inputs[i].thrust) + r_world_body[i].tr_mul(&inputs[i].external_force_world)
        });
        let mut sin_cos = [(f64x2::ZERO, f64x2::ZERO); MAX_LANE_BODIES];
        let (mut q, mut qd, mut tau) =
            ([f64x2::ZERO; MAX_LANE_BODIES], [f64x2::ZERO; MAX_LANE_BODIES], [f64x2::ZERO; MAX_LANE_BODIES]);
        for k in 0..m {
            let (s0, c0) = sin_cos_near(states[0].q[k], &near[0][k]);
            let (s1, c1) = sin_cos_near(states[1].q[k], &near[1][k]);
            sin_cos[k] = (pair(s0, s1), pair(c0, c1));
            q[k] = pair(states[0].q[k], states[1].q[k]);
            qd[k] = pair(states[0].qd[k], states[1].qd[k]);
            tau[k] = pair(inputs[0].joint_torques[k], inputs[1].joint_torques[k]);
        }
        let omega = V3::pair(&states[0].angular_velocity_body, &states[1].angular_velocity_body);
        let v_base = Sp {
            ang: omega,
            lin: V3::pair(&states[0].linear_velocity_body, &states[1].linear_velocity_body),
        };
        let f_ext = Sp {
            ang: V3::pair(&inputs[0].moments_body, &inputs[1].moments_body),
            lin: V3::pair(&force_body[0], &force_body[1]),
        };

        // Pass 1 (outward), as in `articulated_body`.
        let [out0, out1] = outs;
        let scratch = &mut out0.lanes;
        scratch.resize(m, BodyLanes::ZERO);
        let mut rotation = M3::splat(&Mat3::identity());
        let mut translation = V3::ZERO;
        let mut v = v_base;
        let mut a_v = Sp::ZERO;
        for (k, body) in self.bodies.iter().enumerate() {
            let tree_rotation = M3::splat(&body.tree.rotation);
            let tree_translation = V3::splat(&body.tree.translation);
            let (local_rotation, local_translation) = match body.axis {
                Axis::RevoluteZ => {
                    let (s, c) = sin_cos[k];
                    let (x, y) = (tree_rotation.c[0], tree_rotation.c[1]);
                    let col0 = x.scale(c).add(&y.scale(s));
                    let col1 = y.scale(c).sub(&x.scale(s));
                    (M3 { c: [col0, col1, tree_rotation.c[2]] }, tree_translation)
                }
                Axis::PrismaticZ => (tree_rotation, tree_translation.add(&tree_rotation.c[2].scale(q[k]))),
            };
            if k == 0 {
                (rotation, translation) = (local_rotation, local_translation);
            } else {
                translation = rotation.mul_vec(&local_translation).add(&translation);
                rotation = rotation.mul(&local_rotation);
            }
            let z = rotation.c[2];
            let s = match body.axis {
                Axis::RevoluteZ => Sp { ang: z, lin: translation.cross(&z) },
                Axis::PrismaticZ => Sp { ang: V3::ZERO, lin: z },
            };
            let vj = Sp { ang: s.ang.scale(qd[k]), lin: s.lin.scale(qd[k]) };
            a_v = a_v.add(&v.cross_motion(&vj));
            v = v.add(&vj);
            let com = rotation.mul_vec(&V3::splat(&body.com)).add(&translation);
            let inertia_com = S3::splat(&body.inertia_com).rotated(&rotation);
            let u_com = v.lin.add(&v.ang.cross(&com));
            let f = a_v.lin.add(&a_v.ang.cross(&com)).add(&v.ang.cross(&u_com)).scale(splat(body.mass));
            let n = inertia_com
                .mul_vec(&a_v.ang)
                .add(&v.ang.cross(&inertia_com.mul_vec(&v.ang)))
                .add(&com.cross(&f));
            scratch[k].s = s;
            scratch[k].pa = Sp { ang: n, lin: f };
            scratch[k].ia = I6::rigid(body.mass, &com, &inertia_com);
        }
        let base_inertia = I6::splat(&self.base_inertia);
        let bias = v_base.cross_force(&base_inertia.mul(&v_base));

        // Pass 2 (inward).
        let mut passed_on: Option<(I6, Sp)> = None;
        for k in (0..m).rev() {
            let s = &mut scratch[k];
            let (mut ia, mut pa) = (s.ia, s.pa);
            if let Some((child_ia, child_pa)) = &passed_on {
                ia.add_assign(child_ia);
                pa = pa.add(child_pa);
            }
            let u_vec = ia.mul(&s.s);
            let d = s.s.dot(&u_vec);
            if d.to_array().iter().any(|d| d.is_nan() || *d <= MIN_JOINT_INERTIA) {
                return Ok(PairEvaluation::Alone);
            }
            let d_inv = splat(1.0) / d;
            let u = tau[k] - s.s.dot(&pa);
            s.u_vec = u_vec;
            s.d_inv = d_inv;
            s.u = u;
            let ua_scaled = u_vec.ang.scale(d_inv);
            let ul_scaled = u_vec.lin.scale(d_inv);
            ia.a.sub_outer(&ua_scaled, &u_vec.ang);
            ia.b.sub_outer(&ua_scaled, &u_vec.lin);
            ia.c.sub_outer(&ul_scaled, &u_vec.lin);
            pa = Sp { ang: pa.ang.add(&ua_scaled.scale(u)), lin: pa.lin.add(&ul_scaled.scale(u)) };
            passed_on = Some((ia, pa));
        }
        let mut ia_base = base_inertia;
        let mut pa_base = Sp { ang: bias.ang.sub(&f_ext.ang), lin: bias.lin.sub(&f_ext.lin) };
        if let Some((child_ia, child_pa)) = &passed_on {
            ia_base.add_assign(child_ia);
            pa_base = pa_base.add(child_pa);
        }
        let Some(a_base) = solve_spd_blocks(&ia_base, &pa_base) else {
            return Ok(PairEvaluation::Alone);
        };

        // Pass 3 (outward).
        let mut qdd = [f64x2::ZERO; MAX_LANE_BODIES];
        let mut a = a_base;
        for (s, qdd) in scratch.iter().zip(qdd.iter_mut()).take(m) {
            *qdd = (s.u - s.u_vec.dot(&a)) * s.d_inv;
            a = Sp { ang: a.ang.add(&s.s.ang.scale(*qdd)), lin: a.lin.add(&s.s.lin.scale(*qdd)) };
        }

        // The lane-wise outputs, as the scalar algorithm forms them.
        let mut finite = true;
        let mut results = [(Vec3::zeros(), Vec3::zeros(), Vec3::zeros()); 2];
        for (lane, result) in results.iter_mut().enumerate() {
            let omega_dot = a_base.ang.lane(lane);
            let v_dot = a_base.lin.lane(lane) + r_world_body[lane].tr_mul(&self.gravity_world);
            let world = r_world_body[lane]
                * (v_dot + states[lane].angular_velocity_body.cross(&states[lane].linear_velocity_body));
            let qdd_sum = qdd.iter().take(m).map(|v| v.to_array()[lane]).sum::<f64>();
            finite &= (omega_dot.sum() + v_dot.sum() + qdd_sum).is_finite();
            *result = (omega_dot, v_dot, world);
        }
        if !finite {
            return Ok(PairEvaluation::Alone);
        }
        for (lane, out) in [out0, out1].into_iter().enumerate() {
            let (omega_dot, v_dot, world) = results[lane];
            out.base_angular_acceleration_body = omega_dot;
            out.base_spatial_linear_acceleration_body = v_dot;
            out.base_linear_acceleration_world = world;
            for (dst, v) in out.qdd.iter_mut().zip(&qdd) {
                *dst = v.to_array()[lane];
            }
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
