//! Spatial (6-D) vector algebra in 3×3 blocks, after Featherstone, *Rigid Body Dynamics Algorithms*
//! (Springer 2008), ch. 2, with the `(angular; linear)` ordering: a motion vector is `(ω; v)` (v the
//! velocity of the body-fixed point at the frame origin), a force vector `(n; f)` (n the moment about the
//! origin). Inertias are kept as blocks `[[A, B], [Bᵀ, C]]` so frame changes cost a handful of 3×3
//! products instead of 6×6 ones.
//!
//! Every type is generic over its number type [`Lanes`]: `f64`, or `f64x2` for two states in SIMD lanes
//! ([`super::lanes`]). The operations use only IEEE addition, subtraction, multiplication and division
//! per lane, without fused multiply-add, in an order that does not depend on the number type, so each
//! lane is bit for bit the `f64` computation. Vector and matrix products are summed as nalgebra sums
//! them (`(a₀b₀ + a₁b₁) + a₂b₂`; the columns of a matrix–vector product left to right).

use std::ops::{Add, Div, Mul, Neg, Sub, SubAssign};

use wide::f64x2;

use crate::base::math::{Mat3, Vec3};
use crate::body::kinematics::MatPose;

/// A number per lane: `f64` (one lane) or `f64x2` (two).
pub(crate) trait Lanes:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + SubAssign
{
    const ZERO: Self;
    const COUNT: usize;
    fn splat(v: f64) -> Self;
    fn lane(self, i: usize) -> f64;
    /// Whether `f` holds in any lane.
    #[inline(always)]
    fn any(self, f: impl Fn(f64) -> bool) -> bool {
        (0..Self::COUNT).any(|i| f(self.lane(i)))
    }
}

impl Lanes for f64 {
    const ZERO: f64 = 0.0;
    const COUNT: usize = 1;
    #[inline(always)]
    fn splat(v: f64) -> f64 {
        v
    }
    #[inline(always)]
    fn lane(self, _: usize) -> f64 {
        self
    }
}

impl Lanes for f64x2 {
    const ZERO: f64x2 = f64x2::ZERO;
    const COUNT: usize = 2;
    #[inline(always)]
    fn splat(v: f64) -> f64x2 {
        f64x2::splat(v)
    }
    #[inline(always)]
    fn lane(self, i: usize) -> f64 {
        self.to_array()[i]
    }
}

#[inline(always)]
pub(crate) fn pair(a: f64, b: f64) -> f64x2 {
    f64x2::new([a, b])
}

/// A 3-vector per lane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct V3<T = f64> {
    pub x: T,
    pub y: T,
    pub z: T,
}

impl<T: Lanes> V3<T> {
    pub const ZERO: V3<T> = V3 { x: T::ZERO, y: T::ZERO, z: T::ZERO };

    #[inline(always)]
    pub fn splat(v: &Vec3) -> V3<T> {
        V3 { x: T::splat(v.x), y: T::splat(v.y), z: T::splat(v.z) }
    }
    #[inline(always)]
    pub fn lane(&self, i: usize) -> Vec3 {
        Vec3::new(self.x.lane(i), self.y.lane(i), self.z.lane(i))
    }
    #[inline(always)]
    pub fn add(&self, o: &V3<T>) -> V3<T> {
        V3 { x: self.x + o.x, y: self.y + o.y, z: self.z + o.z }
    }
    #[inline(always)]
    pub fn sub(&self, o: &V3<T>) -> V3<T> {
        V3 { x: self.x - o.x, y: self.y - o.y, z: self.z - o.z }
    }
    #[inline(always)]
    pub fn neg(&self) -> V3<T> {
        V3 { x: -self.x, y: -self.y, z: -self.z }
    }
    #[inline(always)]
    pub fn scale(&self, s: T) -> V3<T> {
        V3 { x: self.x * s, y: self.y * s, z: self.z * s }
    }
    /// `a × b = (a_y b_z − a_z b_y, a_z b_x − a_x b_z, a_x b_y − a_y b_x)`.
    #[inline(always)]
    pub fn cross(&self, b: &V3<T>) -> V3<T> {
        V3 { x: self.y * b.z - self.z * b.y, y: self.z * b.x - self.x * b.z, z: self.x * b.y - self.y * b.x }
    }
    /// `a · b = (a_x b_x + a_y b_y) + a_z b_z`.
    #[inline(always)]
    pub fn dot(&self, b: &V3<T>) -> T {
        self.x * b.x + self.y * b.y + self.z * b.z
    }
}

impl V3<f64> {
    pub fn from_vec(v: &Vec3) -> V3<f64> {
        V3::splat(v)
    }
}

impl V3<f64x2> {
    #[inline(always)]
    pub fn pair(a: &Vec3, b: &Vec3) -> V3<f64x2> {
        V3 { x: pair(a.x, b.x), y: pair(a.y, b.y), z: pair(a.z, b.z) }
    }
}

/// A 3×3 matrix per lane, by columns.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct M3<T = f64> {
    pub c: [V3<T>; 3],
}

impl<T: Lanes> M3<T> {
    #[inline(always)]
    pub fn splat(m: &Mat3) -> M3<T> {
        let col = |j: usize| V3::splat(&m.column(j).into_owned());
        M3 { c: [col(0), col(1), col(2)] }
    }
    /// An `f64` matrix in every lane.
    #[inline(always)]
    pub fn broadcast(m: &M3) -> M3<T> {
        let col = |j: usize| V3 { x: T::splat(m.c[j].x), y: T::splat(m.c[j].y), z: T::splat(m.c[j].z) };
        M3 { c: [col(0), col(1), col(2)] }
    }
    #[inline(always)]
    pub fn row(&self, i: usize) -> V3<T> {
        let at = |v: &V3<T>| match i {
            0 => v.x,
            1 => v.y,
            _ => v.z,
        };
        V3 { x: at(&self.c[0]), y: at(&self.c[1]), z: at(&self.c[2]) }
    }
    /// `M v` as a sum of columns, `(c₀ v_x + c₁ v_y) + c₂ v_z` (nalgebra's gemv).
    #[inline(always)]
    pub fn mul_vec(&self, v: &V3<T>) -> V3<T> {
        self.c[0].scale(v.x).add(&self.c[1].scale(v.y)).add(&self.c[2].scale(v.z))
    }
    /// `Mᵀ v`: one dot product per column.
    #[inline(always)]
    pub fn tr_mul(&self, v: &V3<T>) -> V3<T> {
        V3 { x: self.c[0].dot(v), y: self.c[1].dot(v), z: self.c[2].dot(v) }
    }
    /// `M N`, column by column.
    #[inline(always)]
    pub fn mul(&self, n: &M3<T>) -> M3<T> {
        M3 { c: [self.mul_vec(&n.c[0]), self.mul_vec(&n.c[1]), self.mul_vec(&n.c[2])] }
    }
    #[inline(always)]
    pub fn add_assign(&mut self, o: &M3<T>) {
        for (a, b) in self.c.iter_mut().zip(&o.c) {
            *a = a.add(b);
        }
    }
    /// `M −= a bᵀ`.
    #[inline(always)]
    pub fn sub_outer(&mut self, a: &V3<T>, b: &V3<T>) {
        let bj = [b.x, b.y, b.z];
        for (col, &b) in self.c.iter_mut().zip(&bj) {
            *col = col.sub(&a.scale(b));
        }
    }
}

/// A symmetric 3×3 matrix per lane by its upper triangle ([`Sym3`]'s layout).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Sym3<T = f64> {
    pub xx: T,
    pub xy: T,
    pub xz: T,
    pub yy: T,
    pub yz: T,
    pub zz: T,
}

impl<T: Lanes> Sym3<T> {
    pub const ZERO: Sym3<T> =
        Sym3 { xx: T::ZERO, xy: T::ZERO, xz: T::ZERO, yy: T::ZERO, yz: T::ZERO, zz: T::ZERO };

    #[inline(always)]
    pub fn splat(s: &Sym3) -> Sym3<T> {
        Sym3 {
            xx: T::splat(s.xx),
            xy: T::splat(s.xy),
            xz: T::splat(s.xz),
            yy: T::splat(s.yy),
            yz: T::splat(s.yz),
            zz: T::splat(s.zz),
        }
    }
    #[inline(always)]
    pub fn mul_vec(&self, v: &V3<T>) -> V3<T> {
        V3 {
            x: self.xx * v.x + self.xy * v.y + self.xz * v.z,
            y: self.xy * v.x + self.yy * v.y + self.yz * v.z,
            z: self.xz * v.x + self.yz * v.y + self.zz * v.z,
        }
    }
    #[inline(always)]
    pub fn add(&self, o: &Sym3<T>) -> Sym3<T> {
        Sym3 {
            xx: self.xx + o.xx,
            xy: self.xy + o.xy,
            xz: self.xz + o.xz,
            yy: self.yy + o.yy,
            yz: self.yz + o.yz,
            zz: self.zz + o.zz,
        }
    }
    /// `S ← S − a bᵀ` for `a bᵀ` symmetric: its upper triangle.
    #[inline(always)]
    pub fn sub_outer(&mut self, a: &V3<T>, b: &V3<T>) {
        self.xx -= a.x * b.x;
        self.xy -= a.x * b.y;
        self.xz -= a.x * b.z;
        self.yy -= a.y * b.y;
        self.yz -= a.y * b.z;
        self.zz -= a.z * b.z;
    }
    /// `R S Rᵀ` (a frame change of an inertia): `M_i = S·R_i` for the rows `R_i`, then
    /// `(R S Rᵀ)_ij = M_i · R_j`.
    #[inline(always)]
    pub fn rotated(&self, r: &M3<T>) -> Sym3<T> {
        let (r0, r1, r2) = (r.row(0), r.row(1), r.row(2));
        let (m0, m1, m2) = (self.mul_vec(&r0), self.mul_vec(&r1), self.mul_vec(&r2));
        Sym3 {
            xx: m0.dot(&r0),
            xy: m0.dot(&r1),
            xz: m0.dot(&r2),
            yy: m1.dot(&r1),
            yz: m1.dot(&r2),
            zz: m2.dot(&r2),
        }
    }
    /// `S⁻¹ = adj(S) / det S` by cofactors (the adjugate of a symmetric matrix is symmetric: six
    /// cofactors); `None` when a lane's determinant is 0 (NaN entries give a NaN inverse).
    #[inline(always)]
    pub fn inverse(&self) -> Option<Sym3<T>> {
        let Sym3 { xx, xy, xz, yy, yz, zz } = *self;
        let c_xx = yy * zz - yz * yz;
        let c_xy = xz * yz - xy * zz;
        let c_xz = xy * yz - xz * yy;
        let det = xx * c_xx + xy * c_xy + xz * c_xz;
        if det.any(|d| d == 0.0) {
            return None;
        }
        let inv = T::splat(1.0) / det;
        Some(Sym3 {
            xx: c_xx * inv,
            xy: c_xy * inv,
            xz: c_xz * inv,
            yy: (xx * zz - xz * xz) * inv,
            yz: (xy * xz - xx * yz) * inv,
            zz: (xx * yy - xy * xy) * inv,
        })
    }
}

/// A spatial vector `(angular; linear)` per lane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Spatial<T = f64> {
    pub ang: V3<T>,
    pub lin: V3<T>,
}

impl<T: Lanes> Spatial<T> {
    pub const ZERO: Spatial<T> = Spatial { ang: V3::ZERO, lin: V3::ZERO };

    /// Motion cross product `self ×ₘ m = (ω × m_ω; ω × m_v + v × m_ω)` (Featherstone eq. 2.31).
    #[inline(always)]
    pub fn cross_motion(&self, m: &Spatial<T>) -> Spatial<T> {
        Spatial { ang: self.ang.cross(&m.ang), lin: self.ang.cross(&m.lin).add(&self.lin.cross(&m.ang)) }
    }
    /// Force cross product `self ×* f = (ω × f_n + v × f_f; ω × f_f)` (Featherstone eq. 2.32).
    #[inline(always)]
    pub fn cross_force(&self, f: &Spatial<T>) -> Spatial<T> {
        Spatial { ang: self.ang.cross(&f.ang).add(&self.lin.cross(&f.lin)), lin: self.ang.cross(&f.lin) }
    }
    #[inline(always)]
    pub fn add(&self, o: &Spatial<T>) -> Spatial<T> {
        Spatial { ang: self.ang.add(&o.ang), lin: self.lin.add(&o.lin) }
    }
    /// `self + m·s`.
    #[inline(always)]
    pub fn add_scaled(&self, m: &Spatial<T>, s: T) -> Spatial<T> {
        Spatial { ang: self.ang.add(&m.ang.scale(s)), lin: self.lin.add(&m.lin.scale(s)) }
    }
    #[inline(always)]
    pub fn dot(&self, o: &Spatial<T>) -> T {
        self.ang.dot(&o.ang) + self.lin.dot(&o.lin)
    }
}

/// A spatial inertia `[[A, B], [Bᵀ, C]]` per lane ([`Inertia6`]'s layout).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Inertia6<T = f64> {
    pub a: Sym3<T>,
    pub b: M3<T>,
    pub c: Sym3<T>,
}

impl<T: Lanes> Inertia6<T> {
    pub const ZERO: Inertia6<T> = Inertia6 { a: Sym3::ZERO, b: M3 { c: [V3::ZERO; 3] }, c: Sym3::ZERO };

    #[inline(always)]
    pub fn splat(i: &Inertia6) -> Inertia6<T> {
        Inertia6 { a: Sym3::splat(&i.a), b: M3::broadcast(&i.b), c: Sym3::splat(&i.c) }
    }
    /// Rigid body of mass m at `com` with `inertia_com` about it: `A = Ī_c + m·[c]×[c]×ᵀ`,
    /// `B = m·[c]×`, `C = m·1` (Featherstone eq. 2.63; [`Inertia6::rigid`]).
    #[inline(always)]
    pub fn rigid(mass: f64, com: &V3<T>, inertia_com: &Sym3<T>) -> Inertia6<T> {
        let m = T::splat(mass);
        let (x, y, z) = (com.x, com.y, com.z);
        let (mx, my, mz) = (m * x, m * y, m * z);
        let shift = Sym3 {
            xx: my * y + mz * z,
            xy: -(mx * y),
            xz: -(mx * z),
            yy: mx * x + mz * z,
            yz: -(my * z),
            zz: mx * x + my * y,
        };
        let zero = T::ZERO;
        let b = M3 {
            c: [V3 { x: zero, y: mz, z: -my }, V3 { x: -mz, y: zero, z: mx }, V3 { x: my, y: -mx, z: zero }],
        };
        Inertia6 {
            a: inertia_com.add(&shift),
            b,
            c: Sym3 { xx: m, xy: zero, xz: zero, yy: m, yz: zero, zz: m },
        }
    }
    /// `I · m`.
    #[inline(always)]
    pub fn mul(&self, m: &Spatial<T>) -> Spatial<T> {
        Spatial {
            ang: self.a.mul_vec(&m.ang).add(&self.b.mul_vec(&m.lin)),
            lin: self.b.tr_mul(&m.ang).add(&self.c.mul_vec(&m.lin)),
        }
    }
    #[inline(always)]
    pub fn add_assign(&mut self, o: &Inertia6<T>) {
        self.a = self.a.add(&o.a);
        self.b.add_assign(&o.b);
        self.c = self.c.add(&o.c);
    }
}

/// Solves `[[A, B], [Bᵀ, C]]·(α; β) = −(p_n; p_f)` for a symmetric positive-definite block matrix by the
/// Schur complement of C: `β = C⁻¹(−p_f − Bᵀα)`, `(A − B C⁻¹ Bᵀ)·α = −p_n + B C⁻¹ p_f`, with the symmetric
/// inverses by cofactors and only the upper triangle of the symmetric `B C⁻¹ Bᵀ`. `None` when C or the
/// complement is not invertible in a lane (the matrix is singular).
#[inline(always)]
pub(crate) fn solve_spd_blocks<T: Lanes>(inertia: &Inertia6<T>, bias: &Spatial<T>) -> Option<Spatial<T>> {
    let c_inv = inertia.c.inverse()?;
    let b = &inertia.b;
    // Rows of B and of B C⁻¹ (C⁻¹ symmetric, so row_i(B C⁻¹) = C⁻¹ row_i(B)).
    let (b0, b1, b2) = (b.row(0), b.row(1), b.row(2));
    let (g0, g1, g2) = (c_inv.mul_vec(&b0), c_inv.mul_vec(&b1), c_inv.mul_vec(&b2));
    let a = &inertia.a;
    let schur = Sym3 {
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
    let beta = c_inv.mul_vec(&f.neg().sub(&b.tr_mul(&alpha)));
    Some(Spatial { ang: alpha, lin: beta })
}

impl Sym3 {
    /// The upper triangle of `m` (for a symmetric `m`).
    pub fn from_upper(m: &Mat3) -> Self {
        Sym3 { xx: m[(0, 0)], xy: m[(0, 1)], xz: m[(0, 2)], yy: m[(1, 1)], yz: m[(1, 2)], zz: m[(2, 2)] }
    }

    /// The full matrix.
    pub fn to_mat(self) -> Mat3 {
        Mat3::new(self.xx, self.xy, self.xz, self.xy, self.yy, self.yz, self.xz, self.yz, self.zz)
    }
}

#[cfg(test)]
impl M3 {
    /// The full matrix.
    pub fn to_mat(&self) -> Mat3 {
        Mat3::from_columns(&[self.c[0].lane(0), self.c[1].lane(0), self.c[2].lane(0)])
    }
}

impl Spatial {
    pub fn new(ang: &Vec3, lin: &Vec3) -> Spatial {
        Spatial { ang: V3::splat(ang), lin: V3::splat(lin) }
    }
}

impl Default for Spatial {
    fn default() -> Self {
        Spatial::ZERO
    }
}

impl Default for Sym3 {
    fn default() -> Self {
        Sym3::ZERO
    }
}

/// Motion vector from parent to child coordinates, the child frame being `pose = T_parent_child = (R, p)`:
/// `ω_c = Rᵀω`, `v_c = Rᵀ(v + ω × p)` (Featherstone eq. 2.24 with E = Rᵀ, r = p).
#[inline(always)]
pub(crate) fn motion_to_child(pose: &MatPose, m: &Spatial) -> Spatial {
    let r = M3::splat(&pose.rotation);
    Spatial { ang: r.tr_mul(&m.ang), lin: r.tr_mul(&m.lin.add(&m.ang.cross(&V3::splat(&pose.translation)))) }
}

/// The skew-symmetric matrix `[x]×` with `[x]× y = x × y`.
#[inline(always)]
pub(crate) fn skew(x: &Vec3) -> Mat3 {
    Mat3::new(0.0, -x.z, x.y, x.z, 0.0, -x.x, -x.y, x.x, 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::base::math::{Mat6, Vec6};

    fn pose() -> MatPose {
        MatPose::from_iso(&crate::base::math::pose_from_position_rpy(
            Vec3::new(0.3, -0.2, 0.5),
            0.4,
            -0.7,
            1.1,
        ))
    }

    /// The 6×6 motion transform parent → child (Featherstone eq. 2.24).
    fn motion_matrix(pose: &MatPose) -> Mat6 {
        let e = pose.rotation.transpose();
        let mut x = Mat6::zeros();
        x.fixed_view_mut::<3, 3>(0, 0).copy_from(&e);
        x.fixed_view_mut::<3, 3>(3, 3).copy_from(&e);
        x.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-e * skew(&pose.translation)));
        x
    }

    fn to6(s: &Spatial) -> Vec6 {
        let (a, l) = (s.ang.lane(0), s.lin.lane(0));
        Vec6::new(a.x, a.y, a.z, l.x, l.y, l.z)
    }

    #[test]
    fn motion_transform_equals_the_6x6_formula() {
        let pose = pose();
        let x = motion_matrix(&pose);
        let m = Spatial::new(&Vec3::new(0.1, -0.4, 0.3), &Vec3::new(1.0, 0.5, -0.2));
        assert!((to6(&motion_to_child(&pose, &m)) - x * to6(&m)).norm() < 1e-14);
    }

    #[test]
    fn rigid_inertia_gives_momentum_of_a_point_mass() {
        // A point mass m at c: h = m·v_c, moment about the origin c × h.
        let (m, c) = (2.0, Vec3::new(0.3, 0.1, -0.2));
        let inertia = Inertia6::rigid(m, &V3::splat(&c), &Sym3::ZERO);
        let twist = Spatial::new(&Vec3::new(0.5, -0.1, 0.2), &Vec3::new(0.1, 0.2, 0.3));
        let vc = twist.lin.lane(0) + twist.ang.lane(0).cross(&c);
        let h = inertia.mul(&twist);
        assert!((h.lin.lane(0) - m * vc).norm() < 1e-15);
        assert!((h.ang.lane(0) - c.cross(&(m * vc))).norm() < 1e-15);
    }

    #[test]
    fn matrix_products_and_symmetric_rotation_and_inverse_equal_the_dense_formulas() {
        let dense = Mat3::new(0.5, 0.02, -0.01, 0.02, 0.6, 0.03, -0.01, 0.03, 0.4);
        let sym = Sym3::from_upper(&dense);
        assert_eq!(sym.to_mat(), dense);
        let r = pose().rotation;
        let rl = M3::splat(&r);
        assert!((sym.rotated(&rl).to_mat() - r * dense * r.transpose()).abs().max() < 1e-15);
        let inverse = sym.inverse().unwrap().to_mat();
        assert!((inverse - dense.try_inverse().unwrap()).abs().max() < 1e-13);
        let v = Vec3::new(0.3, -1.2, 0.7);
        let vl = V3::splat(&v);
        assert!((sym.mul_vec(&vl).lane(0) - dense * v).norm() < 1e-15);
        assert_eq!(rl.mul_vec(&vl).lane(0), r * v, "summed as nalgebra sums");
        assert_eq!(rl.tr_mul(&vl).lane(0), r.tr_mul(&v));
        assert_eq!(rl.mul(&M3::splat(&dense)).to_mat(), r * dense);
        assert_eq!(vl.cross(&V3::splat(&r.column(0).into_owned())).lane(0), v.cross(&r.column(0)));
        let mut updated = sym;
        updated.sub_outer(&vl.scale(0.5), &vl);
        assert!((updated.to_mat() - (dense - 0.5 * v * v.transpose())).abs().max() < 1e-15);
        assert!(Sym3::<f64>::ZERO.inverse().is_none());
    }

    #[test]
    fn block_schur_solve_equals_a_dense_6x6_solve() {
        let b = Mat3::new(0.0, -0.3, 0.2, 0.3, 0.0, -0.1, -0.2, 0.1, 0.05);
        let inertia = Inertia6 {
            a: Sym3::from_upper(&Mat3::new(0.5, 0.02, -0.01, 0.02, 0.6, 0.03, -0.01, 0.03, 0.4)),
            b: M3::splat(&b),
            c: Sym3::from_upper(&Mat3::new(4.0, 0.1, 0.0, 0.1, 3.8, -0.2, 0.0, -0.2, 4.2)),
        };
        let mut dense = Mat6::zeros();
        dense.fixed_view_mut::<3, 3>(0, 0).copy_from(&inertia.a.to_mat());
        dense.fixed_view_mut::<3, 3>(0, 3).copy_from(&b);
        dense.fixed_view_mut::<3, 3>(3, 0).copy_from(&b.transpose());
        dense.fixed_view_mut::<3, 3>(3, 3).copy_from(&inertia.c.to_mat());
        let bias = Spatial::new(&Vec3::new(0.3, -1.0, 0.2), &Vec3::new(2.0, 0.5, -9.0));
        let got = solve_spd_blocks(&inertia, &bias).unwrap();
        let expected = dense.lu().solve(&-Vec6::new(0.3, -1.0, 0.2, 2.0, 0.5, -9.0)).unwrap();
        assert!((to6(&got) - expected).norm() < 1e-13 * expected.norm());
        assert!(solve_spd_blocks(&Inertia6::ZERO, &bias).is_none());
    }
}
