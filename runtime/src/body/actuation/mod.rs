//! Multirotor actuation: the allocation matrix K of the paper (Sec. II-B) between the rotor thrusts
//! `f = [f_1 … f_n]` and the body wrench `u_UAV = [u_1 u_2 u_3 u_4] = [T, M_x, M_y, M_z]`, `u = K f`, its
//! pseudo-inverse for forces from commands, and per-rotor saturation.
//!
//! # Geometry and signs
//! Rotor i (0-based) sits in the body x–y plane at `r_i = l·(cos φ_i, sin φ_i, 0)` (l = `arm_length`),
//! numbered counter-clockwise seen from above: `φ_i = 2π·i/n` for `+` frames (rotor 0 on +x_B) and
//! `φ_i = π/n + 2π·i/n` for `x` frames (+x_B halfway between the last and the first rotor). Each rotor
//! pushes along `+z_B`, so its moment is `r_i × f_i e_z = f_i·(l sin φ_i, −l cos φ_i, 0)`. Its drag
//! reaction torque on the body is `−κ f_i e_z` for a counter-clockwise rotor (its spin is `+z_B`, the
//! body feels the opposite) and `+κ f_i e_z` for a clockwise one, κ = k_m/k_f
//! ([`crate::base::model::Rotors::moment_per_thrust`], m). Column i of K is therefore
//! `[1, l sin φ_i, −l cos φ_i, ±κ]ᵀ`.
//!
//! # Forces from commands
//! `f = K⁺ u` with `K⁺ = Kᵀ(K Kᵀ)⁻¹` (the minimum-norm solution; K is 4×n of rank 4), then each force is
//! clipped to `[0, f_max]` and the wrench actually produced, `K f_clipped`, is reported with which rotors
//! saturated (low: clipped to 0, high: clipped to f_max), so the simulator applies what the rotors can
//! give. Everything is on the stack (at most [`MAX_ROTORS`] rotors).

use crate::base::math::{DMat, Vec3};
use crate::base::model::{RotorFrame, Rotors, Spin};
use nalgebra::{Matrix4, Vector4};

/// The largest rotor count the model has (octo).
pub(crate) const MAX_ROTORS: usize = 8;

/// Why an allocation could not be built or evaluated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ActuationError {
    #[error("a {config} frame has {expected} rotors but {got} spin directions are given")]
    SpinCount { config: &'static str, expected: usize, got: usize },
    #[error("rotor `{which}` must be finite and > 0, got {value}")]
    BadParameter { which: &'static str, value: f64 },
    #[error(
        "the rotor layout cannot produce every wrench (rank of K < 4): the spin directions give no yaw \
         authority; alternate clockwise and counter-clockwise rotors"
    )]
    Uncontrollable,
    #[error("{what} has {got} entries, expected {expected}")]
    WrongArity { what: &'static str, expected: usize, got: usize },
    #[error("{what} is not finite")]
    NonFinite { what: &'static str },
}

/// The body wrench of the paper's `u_UAV`: net thrust along `+z_B` (N) and moments about the body axes
/// (N·m).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct UavWrench {
    pub thrust: f64,
    pub moments: Vec3,
}

impl UavWrench {
    fn as_vector(&self) -> Vector4<f64> {
        Vector4::new(self.thrust, self.moments.x, self.moments.y, self.moments.z)
    }
    fn from_vector(v: &Vector4<f64>) -> Self {
        UavWrench { thrust: v[0], moments: Vec3::new(v[1], v[2], v[3]) }
    }
}

/// Whether a rotor's force was clipped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RotorSaturation {
    /// Within `[0, f_max]`.
    #[default]
    None,
    /// The allocation asked for a negative force; the rotor gives 0.
    Low,
    /// The allocation asked for more than `f_max`; the rotor gives `f_max`.
    High,
}

/// The outcome of [`Allocation::forces_from_wrench`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotorForces {
    count: usize,
    commanded: [f64; MAX_ROTORS],
    applied: [f64; MAX_ROTORS],
    saturation: [RotorSaturation; MAX_ROTORS],
    /// The wrench the clipped forces produce, `K · applied` (equals the command when nothing saturated).
    pub achieved: UavWrench,
}

impl RotorForces {
    /// `K⁺ u` before clipping (N), one per rotor.
    pub fn commanded(&self) -> &[f64] {
        self.commanded.get(..self.count).unwrap_or(&[])
    }
    /// The forces the rotors produce, clipped to `[0, f_max]` (N).
    pub fn applied(&self) -> &[f64] {
        self.applied.get(..self.count).unwrap_or(&[])
    }
    /// Per-rotor saturation.
    pub fn saturation(&self) -> &[RotorSaturation] {
        self.saturation.get(..self.count).unwrap_or(&[])
    }
    /// True if any rotor was clipped.
    pub fn is_saturated(&self) -> bool {
        self.saturation().iter().any(|s| *s != RotorSaturation::None)
    }
    /// Indices of the clipped rotors.
    pub fn saturated_rotors(&self) -> impl Iterator<Item = usize> + '_ {
        self.saturation().iter().enumerate().filter(|(_, s)| **s != RotorSaturation::None).map(|(i, _)| i)
    }
}

/// The allocation of one rotor layout, built once from [`Rotors`].
#[derive(Debug, Clone, PartialEq)]
pub struct Allocation {
    count: usize,
    /// K, 4 × count (columns beyond `count` are zero).
    k: nalgebra::SMatrix<f64, 4, MAX_ROTORS>,
    /// K⁺, count × 4.
    k_pinv: nalgebra::SMatrix<f64, MAX_ROTORS, 4>,
    positions: [Vec3; MAX_ROTORS],
    max_thrust: f64,
    thrust_coefficient: f64,
}

impl Allocation {
    /// Builds K and K⁺ for the layout (see the module docs for geometry and signs).
    pub fn new(rotors: &Rotors) -> Result<Self, ActuationError> {
        let count = rotors.config.rotor_count();
        let config = match rotors.config {
            crate::base::model::RotorConfig::Quad => "quad",
            crate::base::model::RotorConfig::Hexa => "hexa",
            crate::base::model::RotorConfig::Octo => "octo",
        };
        if rotors.spin.len() != count {
            return Err(ActuationError::SpinCount { config, expected: count, got: rotors.spin.len() });
        }
        for (which, value) in [
            ("arm_length", rotors.arm_length),
            ("thrust_coefficient", rotors.thrust_coefficient),
            ("moment_coefficient", rotors.moment_coefficient),
            ("max_thrust", rotors.max_thrust),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(ActuationError::BadParameter { which, value });
            }
        }
        let kappa = rotors.moment_per_thrust();
        let l = rotors.arm_length;
        let step = std::f64::consts::TAU / count as f64;
        let first = match rotors.frame {
            RotorFrame::Plus => 0.0,
            RotorFrame::X => 0.5 * step,
        };
        let mut k = nalgebra::SMatrix::<f64, 4, MAX_ROTORS>::zeros();
        let mut positions = [Vec3::zeros(); MAX_ROTORS];
        for (i, (spin, position)) in rotors.spin.iter().zip(positions.iter_mut()).enumerate() {
            let (s, c) = (first + step * i as f64).sin_cos();
            *position = Vec3::new(l * c, l * s, 0.0);
            let yaw = match spin {
                Spin::Ccw => -kappa,
                Spin::Cw => kappa,
            };
            k.set_column(i, &Vector4::new(1.0, l * s, -l * c, yaw));
        }
        // K⁺ = Kᵀ (K Kᵀ)⁻¹; K Kᵀ is 4×4 SPD iff rank K = 4. Reject a near-singular one (relative to its
        // largest entry) rather than amplify rounding.
        let kkt: Matrix4<f64> = k * k.transpose();
        let scale = kkt.abs().max();
        let chol = kkt.cholesky().ok_or(ActuationError::Uncontrollable)?;
        let min_pivot = chol.l_dirty().diagonal().iter().fold(f64::INFINITY, |m, v| m.min(v.abs()));
        if min_pivot * min_pivot < 1e-12 * scale {
            return Err(ActuationError::Uncontrollable);
        }
        let k_pinv = k.transpose() * chol.inverse();
        Ok(Allocation {
            count,
            k,
            k_pinv,
            positions,
            max_thrust: rotors.max_thrust,
            thrust_coefficient: rotors.thrust_coefficient,
        })
    }

    /// Number of rotors n.
    pub fn rotor_count(&self) -> usize {
        self.count
    }

    /// Rotor positions in the body frame (m).
    pub fn rotor_positions(&self) -> &[Vec3] {
        self.positions.get(..self.count).unwrap_or(&[])
    }

    /// Per-rotor force limit f_max (N).
    pub fn max_thrust(&self) -> f64 {
        self.max_thrust
    }

    /// K (4 × n): rows `[T, M_x, M_y, M_z]`, columns rotors.
    pub fn matrix(&self) -> DMat {
        DMat::from_fn(4, self.count, |r, c| self.k[(r, c)])
    }

    /// K⁺ = Kᵀ(KKᵀ)⁻¹ (n × 4).
    pub fn pseudo_inverse(&self) -> DMat {
        DMat::from_fn(self.count, 4, |r, c| self.k_pinv[(r, c)])
    }

    /// `u = K f`: the wrench of the given rotor forces (N), no clipping.
    pub fn wrench_from_forces(&self, forces: &[f64]) -> Result<UavWrench, ActuationError> {
        if forces.len() != self.count {
            return Err(ActuationError::WrongArity {
                what: "rotor forces",
                expected: self.count,
                got: forces.len(),
            });
        }
        if !forces.iter().all(|f| f.is_finite()) {
            return Err(ActuationError::NonFinite { what: "rotor forces" });
        }
        let mut f = nalgebra::SVector::<f64, MAX_ROTORS>::zeros();
        for (dst, src) in f.iter_mut().zip(forces) {
            *dst = *src;
        }
        Ok(UavWrench::from_vector(&(self.k * f)))
    }

    /// Rotor forces for a wrench command: `K⁺ u`, clipped to `[0, f_max]`, with the saturation report and
    /// the achieved wrench. Errors only on a non-finite command.
    pub fn forces_from_wrench(&self, command: &UavWrench) -> Result<RotorForces, ActuationError> {
        let u = command.as_vector();
        if !u.iter().all(|v| v.is_finite()) {
            return Err(ActuationError::NonFinite { what: "wrench command" });
        }
        let f = self.k_pinv * u;
        let mut out = RotorForces {
            count: self.count,
            commanded: [0.0; MAX_ROTORS],
            applied: [0.0; MAX_ROTORS],
            saturation: [RotorSaturation::None; MAX_ROTORS],
            achieved: UavWrench::default(),
        };
        let mut applied = nalgebra::SVector::<f64, MAX_ROTORS>::zeros();
        for i in 0..self.count.min(MAX_ROTORS) {
            let fi = f[i];
            let (clipped, saturation) = if fi < 0.0 {
                (0.0, RotorSaturation::Low)
            } else if fi > self.max_thrust {
                (self.max_thrust, RotorSaturation::High)
            } else {
                (fi, RotorSaturation::None)
            };
            out.commanded[i] = fi;
            out.applied[i] = clipped;
            out.saturation[i] = saturation;
            applied[i] = clipped;
        }
        out.achieved = UavWrench::from_vector(&(self.k * applied));
        Ok(out)
    }

    /// Rotor forces for a wrench command with yaw de-prioritised, as flight-controller mixers do (e.g. PX4's
    /// multirotor mixer): `f = K⁺[T, M_x, M_y, 0]ᵀ + s·K⁺[0, 0, 0, M_z]ᵀ` with the largest `s ∈ [0, 1]`
    /// that keeps every rotor within `[0, f_max]` (0 when thrust, roll and pitch alone already saturate);
    /// what still exceeds the bounds is clipped as in [`Allocation::forces_from_wrench`]. Thrust, roll and
    /// pitch keep the multirotor in the air; the yaw moment only turns it, so it gives way first. A rotor
    /// counts as saturated (`Low`/`High` by the sign of its unreduced force) whenever the yaw moment had
    /// to be reduced.
    pub fn forces_from_wrench_yaw_last(&self, command: &UavWrench) -> Result<RotorForces, ActuationError> {
        let u = command.as_vector();
        if !u.iter().all(|v| v.is_finite()) {
            return Err(ActuationError::NonFinite { what: "wrench command" });
        }
        // The rotor count as a constant for the layouts there are, so that the loops unroll (the
        // allocation runs at every dynamics step); the arithmetic is the same for every count.
        Ok(match self.count {
            4 => self.yaw_last::<4>(&u),
            6 => self.yaw_last::<6>(&u),
            8 => self.yaw_last::<8>(&u),
            n => self.yaw_last_dyn(&u, n.min(MAX_ROTORS)),
        })
    }

    #[inline(always)]
    fn yaw_last<const N: usize>(&self, u: &Vector4<f64>) -> RotorForces {
        self.yaw_last_dyn(u, N)
    }

    /// [`Self::forces_from_wrench_yaw_last`] over the first `n` rotors.
    #[inline(always)]
    fn yaw_last_dyn(&self, u: &Vector4<f64>, n: usize) -> RotorForces {
        // `K⁺[T, M_x, M_y, 0]ᵀ` and `K⁺[0, 0, 0, M_z]ᵀ`, over the rotors there are.
        let (mut base, mut yaw) = ([0.0; MAX_ROTORS], [0.0; MAX_ROTORS]);
        for i in 0..n {
            let row = |c: usize| self.k_pinv[(i, c)];
            base[i] = row(0) * u[0] + row(1) * u[1] + row(2) * u[2];
            yaw[i] = row(3) * u[3];
        }
        // Largest s in [0, 1] with 0 ≤ base_i + s·yaw_i ≤ f_max for every rotor.
        let mut scale: f64 = 1.0;
        for i in 0..n {
            let (b, y) = (base[i], yaw[i]);
            if b < 0.0 || b > self.max_thrust {
                scale = 0.0;
                break;
            }
            if y > 0.0 {
                scale = scale.min((self.max_thrust - b) / y);
            } else if y < 0.0 {
                scale = scale.min(-b / y);
            }
        }
        let scale = scale.clamp(0.0, 1.0);
        let mut out = RotorForces {
            count: self.count,
            commanded: [0.0; MAX_ROTORS],
            applied: [0.0; MAX_ROTORS],
            saturation: [RotorSaturation::None; MAX_ROTORS],
            achieved: UavWrench::default(),
        };
        let reduced = scale < 1.0 - 1e-12;
        let mut achieved = [0.0; 4];
        for i in 0..n {
            let unreduced = base[i] + yaw[i];
            let fi = base[i] + scale * yaw[i];
            let clipped = fi.clamp(0.0, self.max_thrust);
            out.commanded[i] = unreduced;
            out.applied[i] = clipped;
            out.saturation[i] = if unreduced < 0.0 && (reduced || fi < 0.0) {
                RotorSaturation::Low
            } else if unreduced > self.max_thrust && (reduced || fi > self.max_thrust) {
                RotorSaturation::High
            } else if fi < 0.0 {
                RotorSaturation::Low
            } else if fi > self.max_thrust {
                RotorSaturation::High
            } else {
                RotorSaturation::None
            };
            for (r, w) in achieved.iter_mut().enumerate() {
                *w += self.k[(r, i)] * clipped;
            }
        }
        out.achieved =
            UavWrench { thrust: achieved[0], moments: Vec3::new(achieved[1], achieved[2], achieved[3]) };
        out
    }

    /// Rotor speed for a force, `ω = √(f / k_f)` (rad/s); 0 for f ≤ 0.
    pub fn rotor_speed(&self, force: f64) -> f64 {
        if force > 0.0 { (force / self.thrust_coefficient).sqrt() } else { 0.0 }
    }
}
