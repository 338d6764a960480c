//! Spatial (6-D) vector algebra in 3×3 blocks, after Featherstone, *Rigid Body Dynamics Algorithms*
//! (Springer 2008), ch. 2, with the `(angular; linear)` ordering: a motion vector is `(ω; v)` (v the
//! velocity of the body-fixed point at the frame origin), a force vector `(n; f)` (n the moment about the
//! origin). Inertias are kept as blocks `[[A, B], [Bᵀ, C]]` so frame changes cost a handful of 3×3
//! products instead of 6×6 ones.

use crate::kinematics::MatPose;
use crate::math::{Mat3, Vec3};

/// A spatial motion or force vector, `(angular; linear)`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Spatial {
    pub ang: Vec3,
    pub lin: Vec3,
}

impl Spatial {
    pub fn new(ang: Vec3, lin: Vec3) -> Self {
        Spatial { ang, lin }
    }

    /// Motion cross product `self ×ₘ m = (ω × m_ω; ω × m_v + v × m_ω)` (Featherstone eq. 2.31).
    #[inline(always)]
    pub fn cross_motion(&self, m: &Spatial) -> Spatial {
        Spatial { ang: self.ang.cross(&m.ang), lin: self.ang.cross(&m.lin) + self.lin.cross(&m.ang) }
    }

    /// Force cross product `self ×* f = (ω × f_n + v × f_f; ω × f_f)` (Featherstone eq. 2.32).
    #[inline(always)]
    pub fn cross_force(&self, f: &Spatial) -> Spatial {
        Spatial { ang: self.ang.cross(&f.ang) + self.lin.cross(&f.lin), lin: self.ang.cross(&f.lin) }
    }

    #[inline(always)]
    pub fn add(&self, o: &Spatial) -> Spatial {
        Spatial { ang: self.ang + o.ang, lin: self.lin + o.lin }
    }

    #[inline(always)]
    pub fn dot(&self, o: &Spatial) -> f64 {
        self.ang.dot(&o.ang) + self.lin.dot(&o.lin)
    }
}

/// Motion vector from parent to child coordinates, the child frame being `pose = T_parent_child = (R, p)`:
/// `ω_c = Rᵀω`, `v_c = Rᵀ(v + ω × p)` (Featherstone eq. 2.24 with E = Rᵀ, r = p).
#[inline(always)]
pub(crate) fn motion_to_child(pose: &MatPose, m: &Spatial) -> Spatial {
    let rt = pose.rotation.transpose();
    Spatial { ang: rt * m.ang, lin: rt * (m.lin + m.ang.cross(&pose.translation)) }
}

/// `R · S · Rᵀ` for a symmetric S (the result is symmetric; only its upper triangle is computed).
#[inline(always)]
pub(crate) fn rotate_symmetric(r: &Mat3, s: &Mat3) -> Mat3 {
    let m = s * r.transpose();
    let e = |i: usize, j: usize| r[(i, 0)] * m[(0, j)] + r[(i, 1)] * m[(1, j)] + r[(i, 2)] * m[(2, j)];
    let (xx, xy, xz, yy, yz, zz) = (e(0, 0), e(0, 1), e(0, 2), e(1, 1), e(1, 2), e(2, 2));
    Mat3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz)
}

/// The skew-symmetric matrix `[x]×` with `[x]× y = x × y`.
#[inline(always)]
pub(crate) fn skew(x: &Vec3) -> Mat3 {
    Mat3::new(0.0, -x.z, x.y, x.z, 0.0, -x.x, -x.y, x.x, 0.0)
}

/// A spatial (rigid or articulated) inertia `[[A, B], [Bᵀ, C]]`: `(n; f) = (A ω + B v; Bᵀ ω + C v)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Inertia6 {
    pub a: Mat3,
    pub b: Mat3,
    pub c: Mat3,
}

impl Default for Inertia6 {
    fn default() -> Self {
        Inertia6::zero()
    }
}

impl Inertia6 {
    pub fn zero() -> Self {
        Inertia6 { a: Mat3::zeros(), b: Mat3::zeros(), c: Mat3::zeros() }
    }

    /// Rigid body of mass m (kg) with centre of mass `com` (m) and inertia `inertia_com` about the centre
    /// of mass (kg·m², frame axes): `A = Ī_c + m·[c]×[c]×ᵀ`, `B = m·[c]×`, `C = m·1` (Featherstone
    /// eq. 2.63).
    #[inline(always)]
    pub fn rigid(mass: f64, com: &Vec3, inertia_com: &Mat3) -> Self {
        // m·[c]×[c]×ᵀ = m·(|c|²·1 − c cᵀ), written out.
        let (x, y, z) = (com.x, com.y, com.z);
        let (mx, my, mz) = (mass * x, mass * y, mass * z);
        let shift = Mat3::new(
            my * y + mz * z,
            -mx * y,
            -mx * z,
            -mx * y,
            mx * x + mz * z,
            -my * z,
            -mx * z,
            -my * z,
            mx * x + my * y,
        );
        Inertia6 {
            a: inertia_com + shift,
            b: Mat3::new(0.0, -mz, my, mz, 0.0, -mx, -my, mx, 0.0),
            c: Mat3::from_diagonal_element(mass),
        }
    }

    /// `I · m`.
    #[inline(always)]
    pub fn mul(&self, m: &Spatial) -> Spatial {
        Spatial { ang: self.a * m.ang + self.b * m.lin, lin: self.b.tr_mul(&m.ang) + self.c * m.lin }
    }

    #[inline(always)]
    pub fn add_assign(&mut self, o: &Inertia6) {
        self.a += o.a;
        self.b += o.b;
        self.c += o.c;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{Mat6, Vec6};

    fn pose() -> MatPose {
        MatPose::from_iso(&crate::math::pose_from_position_rpy(Vec3::new(0.3, -0.2, 0.5), 0.4, -0.7, 1.1))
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
        Vec6::new(s.ang.x, s.ang.y, s.ang.z, s.lin.x, s.lin.y, s.lin.z)
    }

    #[test]
    fn motion_transform_equals_the_6x6_formula() {
        let pose = pose();
        let x = motion_matrix(&pose);
        let m = Spatial::new(Vec3::new(0.1, -0.4, 0.3), Vec3::new(1.0, 0.5, -0.2));
        assert!((to6(&motion_to_child(&pose, &m)) - x * to6(&m)).norm() < 1e-14);
    }

    #[test]
    fn rigid_inertia_gives_momentum_of_a_point_mass() {
        // A point mass m at c: h = m·v_c, moment about the origin c × h.
        let (m, c) = (2.0, Vec3::new(0.3, 0.1, -0.2));
        let inertia = Inertia6::rigid(m, &c, &Mat3::zeros());
        let twist = Spatial::new(Vec3::new(0.5, -0.1, 0.2), Vec3::new(0.1, 0.2, 0.3));
        let vc = twist.lin + twist.ang.cross(&c);
        let h = inertia.mul(&twist);
        assert!((h.lin - m * vc).norm() < 1e-15);
        assert!((h.ang - c.cross(&(m * vc))).norm() < 1e-15);
    }
}
