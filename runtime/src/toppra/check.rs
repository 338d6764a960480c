//! How close a trajectory state comes to the problem's limits: the ratios the verification of a sampled
//! trajectory, and the automatic grid refinement, use.
//!
//! TOPP-RA enforces the limits at the gridpoints only; between them the constant-acceleration trajectory
//! deviates by O(Δ²) (interpolation scheme) or O(Δ) (collocation). These ratios measure it on the true,
//! nonlinear limits (thrust magnitude and tilt angle, not their polyhedral approximation).

use super::Problem;

/// The worst use of each kind of limit: value / limit, so 1.0 is at the limit and 1.005 is 0.5 % over.
/// Kinds without limits in the problem stay 0.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LimitUse {
    /// max over axes of q̇_k / upper_k (q̇_k ≥ 0) or q̇_k / lower_k (q̇_k < 0).
    pub velocity: f64,
    /// The same for q̈.
    pub acceleration: f64,
    /// m |p̈ + g e_z| / T_max.
    pub thrust: f64,
    /// T_min / (m (p̈_z + g)) (∞ when the thrust would have to point down).
    pub min_thrust: f64,
    /// angle(p̈ + g e_z, e_z) / θ_max.
    pub tilt: f64,
}

impl LimitUse {
    /// The largest of the ratios.
    pub fn worst(&self) -> f64 {
        self.velocity.max(self.acceleration).max(self.thrust).max(self.min_thrust).max(self.tilt)
    }

    /// The component-wise maximum.
    pub fn max(self, other: LimitUse) -> LimitUse {
        LimitUse {
            velocity: self.velocity.max(other.velocity),
            acceleration: self.acceleration.max(other.acceleration),
            thrust: self.thrust.max(other.thrust),
            min_thrust: self.min_thrust.max(other.min_thrust),
            tilt: self.tilt.max(other.tilt),
        }
    }
}

/// The limit use of one state (q̇, q̈), each `dof` long.
pub fn limit_use(problem: &Problem, qd: &[f64], qdd: &[f64]) -> LimitUse {
    let ratio = |v: f64, lower: f64, upper: f64| if v >= 0.0 { v / upper } else { v / lower };
    let mut out = LimitUse::default();
    if let Some(limits) = &problem.velocity {
        for (b, &v) in limits.iter().zip(qd) {
            out.velocity = out.velocity.max(ratio(v, b.lower, b.upper));
        }
    }
    if let Some(limits) = &problem.acceleration {
        for (b, &a) in limits.iter().zip(qdd) {
            out.acceleration = out.acceleration.max(ratio(a, b.lower, b.upper));
        }
    }
    if let Some(uav) = &problem.uav {
        let [ax, ay, az] = uav.position_axes;
        let f = [
            qdd.get(ax).copied().unwrap_or(0.0),
            qdd.get(ay).copied().unwrap_or(0.0),
            qdd.get(az).copied().unwrap_or(0.0) + uav.gravity,
        ];
        let norm = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
        out.thrust = uav.mass * norm / uav.max_thrust;
        if uav.min_thrust > 0.0 {
            out.min_thrust = if f[2] > 0.0 { uav.min_thrust / (uav.mass * f[2]) } else { f64::INFINITY };
        }
        let tilt = (f[0] * f[0] + f[1] * f[1]).sqrt().atan2(f[2]);
        out.tilt = tilt / uav.max_tilt;
    }
    out
}

/// The worst limit use over every sample.
pub fn worst_limit_use(problem: &Problem, samples: &super::Samples) -> LimitUse {
    samples
        .qd
        .iter()
        .zip(&samples.qdd)
        .map(|(qd, qdd)| limit_use(problem, qd, qdd))
        .fold(LimitUse::default(), LimitUse::max)
}
