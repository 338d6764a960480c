//! What one trial draws: every quantity of a [`SweepSpec`] at its concrete value for trial K
//! ([`TrialDraw`]), and the random streams its flights read.
//!
//! Determinism: every quantity has its own stream, a ChaCha8 generator seeded by
//! `BLAKE3("amc sweep v1" ‖ seed ‖ K ‖ name)` (seed and K little-endian), so trial K's draws depend
//! only on the sweep seed and K (not on the thread or shard that flies it, nor on the other trials),
//! and switching one difference on or off leaves every other difference's draws as they were. The
//! time series (turbulence, estimation noise) have their streams too, restarted for each of the
//! trial's flights: the compensated and the uncompensated arm trajectory fly through the same
//! aircraft, wind and noise (a paired comparison).

use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use super::dryden::{DrydenParameters, low_altitude};
use super::spec::{
    Dispersion, MIN_AIRSPEED, NORMAL_TRUNCATION, Param, Spread, SweepSpec, TurbulenceIntensity,
};
use crate::base::math::{Mat3, Vec3};
use crate::base::model::{Robot, SimulationSettings};

/// A standard normal draw (ziggurat, `rand_distr`).
pub fn standard_normal(rng: &mut ChaCha8Rng) -> f64 {
    StandardNormal.sample(rng)
}

/// A uniform draw in `[−1, 1)` from the top 53 bits of a `u64`.
fn symmetric_unit(rng: &mut ChaCha8Rng) -> f64 {
    let u = (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
    2.0 * u - 1.0
}

/// The stream of quantity `name` of trial `trial`.
pub fn stream(seed: u64, trial: u64, name: &str) -> ChaCha8Rng {
    let mut hasher = blake3::Hasher::new();
    hasher.update(b"amc sweep v1");
    hasher.update(&seed.to_le_bytes());
    hasher.update(&trial.to_le_bytes());
    hasher.update(name.as_bytes());
    ChaCha8Rng::from_seed(*hasher.finalize().as_bytes())
}

/// One deviation of `spread`.
fn deviation(spread: &Spread, rng: &mut ChaCha8Rng) -> f64 {
    match *spread {
        Spread::Normal { sigma } => loop {
            let z = standard_normal(rng);
            if z.abs() <= NORMAL_TRUNCATION {
                break sigma * z;
            }
        },
        Spread::Uniform { half_width } => half_width * symmetric_unit(rng),
    }
}

/// `nominal` under `dispersion` (no draw when off).
fn apply(dispersion: &Dispersion, nominal: f64, rng: &mut ChaCha8Rng) -> f64 {
    match dispersion {
        Dispersion::Off => nominal,
        Dispersion::Relative(s) => nominal * (1.0 + deviation(s, rng)),
        Dispersion::Absolute(s) => nominal + deviation(s, rng),
    }
}

/// The airframe of one trial.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlantDraw {
    /// kg.
    pub body_mass: f64,
    /// The body's centre of mass in body axes (m).
    pub body_com: Vec3,
    /// About the body's centre of mass, body axes (kg·m²).
    pub body_inertia: Mat3,
    /// One per link (kg).
    pub link_masses: Vec<f64>,
    /// `T_B_L0`'s translation (m).
    pub mount_translation: Vec3,
    /// Per rotor, `k_f` over the model's.
    pub thrust_scale: Vec<f64>,
    /// Per rotor, `k_m` over the model's.
    pub moment_scale: Vec<f64>,
    /// s.
    pub motor_time_constant: Option<f64>,
}

/// The wind of one trial.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WindDraw {
    /// m/s, world axes.
    pub mean: Vec3,
    /// kg/m.
    pub drag_coefficient: f64,
    /// Dryden parameters and the airspeed (m/s) the field passes at.
    pub turbulence: Option<(DrydenParameters, f64)>,
}

/// The rate loop's gains of one trial (per body axis).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RateGains {
    /// 1/s.
    pub attitude_p: Vec3,
    /// 1/s.
    pub rate_p: Vec3,
    /// 1/s².
    pub rate_i: Vec3,
    pub rate_d: Vec3,
    /// rad/s².
    pub integrator_limit: f64,
}

/// One joint's servo of one trial.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ServoParams {
    /// rad/s (m/s).
    pub velocity_limit: f64,
    /// rad/s² (m/s²).
    pub acceleration_limit: f64,
    /// s.
    pub lag: f64,
    /// rad (m).
    pub deadband: f64,
    /// Share of the lag the goals are led by (`servos.feedforward`).
    pub feedforward: f64,
}

/// The estimation errors of one trial.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct EstimationDraw {
    pub position_noise: f64,
    pub velocity_noise: f64,
    pub attitude_noise: f64,
    pub angular_rate_noise: f64,
    /// m, world axes.
    pub position_bias: Vec3,
    /// rad (roll, pitch, yaw of a small rotation).
    pub attitude_bias: Vec3,
}

impl EstimationDraw {
    /// Whether the controllers see the true state.
    pub fn is_exact(&self) -> bool {
        *self == EstimationDraw::default()
    }
}

/// Everything trial K flies with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialDraw {
    pub seed: u64,
    pub trial: u64,
    pub plant: PlantDraw,
    pub wind: Option<WindDraw>,
    pub rate_loop: Option<RateGains>,
    /// The control delay in dynamics steps.
    pub delay_steps: usize,
    /// Share of the rotors' total maximum thrust.
    pub thrust_limit: Option<f64>,
    /// One per joint.
    pub servos: Option<Vec<ServoParams>>,
    pub estimation: EstimationDraw,
    /// Time (s) hovered before the trajectory starts (0 when every difference is off).
    pub settle: f64,
}

/// The planning model's values a draw starts from.
#[derive(Debug, Clone, Copy)]
pub struct Nominal<'a> {
    pub robot: &'a Robot,
    pub simulation: &'a SimulationSettings,
    /// Height (m) of the trajectory's first sample (the turbulence altitude by default).
    pub start_height: f64,
}

/// Draws trial `trial` of `spec` (see the module docs for the streams). The spec is expected to have
/// no [`SweepSpec::problems`].
pub fn draw_trial(spec: &SweepSpec, nominal: &Nominal<'_>, trial: u64) -> TrialDraw {
    let seed = spec.seed;
    let rng = |name: &str| stream(seed, trial, name);
    let robot = nominal.robot;
    let p = &spec.plant;
    let uav = &robot.uav;

    let body_mass = apply(&p.body_mass, uav.mass, &mut rng("plant.body_mass"));
    let mut r = rng("plant.body_com");
    let body_com = Vec3::from_fn(|i, _| apply(&p.body_com[i], 0.0, &mut r));
    let mut r = rng("plant.body_inertia");
    let mut body_inertia = uav.inertia;
    for (i, d) in p.body_inertia.iter().enumerate() {
        match d {
            Dispersion::Off => {}
            Dispersion::Relative(s) => {
                // S·I·S with S = diag(1, …, √(1 + δ), …): row and column i scaled by √(1 + δ).
                let scale = (1.0 + deviation(s, &mut r)).max(0.0).sqrt();
                for j in 0..3 {
                    body_inertia[(i, j)] *= scale;
                    body_inertia[(j, i)] *= scale;
                }
            }
            Dispersion::Absolute(s) => body_inertia[(i, i)] += deviation(s, &mut r),
        }
    }
    let links = robot.arm.as_ref().map_or(&[][..], |a| &a.links[..]);
    let mut r = rng("plant.link_mass");
    let link_masses = links.iter().map(|l| apply(&p.link_mass, l.mass, &mut r)).collect();
    let mount = robot.arm.as_ref().map_or(Vec3::zeros(), |a| a.mount.translation.vector);
    let mut r = rng("plant.mount_offset");
    let mount_translation = Vec3::from_fn(|i, _| apply(&p.mount_offset[i], mount[i], &mut r));
    let rotors = uav.rotors.config.rotor_count();
    let mut r = rng("plant.thrust_coefficient");
    let thrust_scale = (0..rotors).map(|_| apply(&p.thrust_coefficient, 1.0, &mut r)).collect();
    let mut r = rng("plant.moment_coefficient");
    let moment_scale = (0..rotors).map(|_| apply(&p.moment_coefficient, 1.0, &mut r)).collect();
    let motor_time_constant =
        p.motor_time_constant.as_ref().map(|t| param(t, &mut rng("plant.motor_time_constant")));

    let wind = spec.wind.as_ref().map(|w| {
        let mut r = rng("wind.mean");
        let mean = Vec3::from_fn(|i, _| param(&w.mean[i], &mut r));
        let drag_coefficient = param(&w.drag_coefficient, &mut rng("wind.drag_coefficient"));
        let turbulence = w.turbulence.as_ref().map(|t| {
            let parameters = match t.intensity {
                TurbulenceIntensity::Level(level) => {
                    low_altitude(level.wind_at_20ft(), t.altitude.unwrap_or(nominal.start_height))
                }
                TurbulenceIntensity::Explicit { sigma, scale_length } => {
                    DrydenParameters { sigma, scale_length }
                }
            };
            let airspeed = t.airspeed.unwrap_or_else(|| mean.norm().max(MIN_AIRSPEED));
            (parameters, airspeed)
        });
        WindDraw { mean, drag_coefficient, turbulence }
    });

    let gains = &nominal.simulation.gains;
    let rate_loop = spec.control.rate_loop.as_ref().map(|l| {
        let mut r = rng("control.rate_loop");
        let mut gain = |v: Vec3| Vec3::from_fn(|i, _| apply(&l.gain_dispersion, v[i], &mut r));
        let default_attitude =
            gains.attitude.zip_map(&gains.angular_rate, |k_r, k_w| if k_w > 0.0 { k_r / k_w } else { 0.0 });
        RateGains {
            attitude_p: gain(l.attitude_p.unwrap_or(default_attitude)),
            rate_p: gain(l.rate_p.unwrap_or(gains.angular_rate)),
            rate_i: gain(l.rate_i),
            rate_d: gain(l.rate_d),
            integrator_limit: l.integrator_limit,
        }
    });
    let delay = spec.control.delay.as_ref().map_or(0.0, |d| param(d, &mut rng("control.delay")));
    let delay_steps = (delay * nominal.simulation.dynamics_rate).round().max(0.0) as usize;

    let servos = spec.servos.as_ref().map(|s| {
        let joints = robot.arm.as_ref().map_or(&[][..], |a| &a.joints[..]);
        let mut r = rng("servos");
        joints
            .iter()
            .map(|j| ServoParams {
                velocity_limit: apply(&s.limit_dispersion, s.velocity_limit.unwrap_or(j.velocity), &mut r),
                acceleration_limit: apply(
                    &s.limit_dispersion,
                    s.acceleration_limit.unwrap_or(j.acceleration),
                    &mut r,
                ),
                lag: param(&s.lag, &mut r),
                deadband: param(&s.deadband, &mut r),
                feedforward: s.feedforward,
            })
            .collect()
    });

    let e = &spec.estimation;
    let mut r = rng("estimation.position_bias");
    let position_bias = Vec3::from_fn(|i, _| apply(&e.position_bias[i], 0.0, &mut r));
    let mut r = rng("estimation.attitude_bias");
    let attitude_bias = Vec3::from_fn(|i, _| apply(&e.attitude_bias[i], 0.0, &mut r));
    let estimation = EstimationDraw {
        position_noise: e.position_noise,
        velocity_noise: e.velocity_noise,
        attitude_noise: e.attitude_noise,
        angular_rate_noise: e.angular_rate_noise,
        position_bias,
        attitude_bias,
    };

    let plant = PlantDraw {
        body_mass,
        body_com,
        body_inertia,
        link_masses,
        mount_translation,
        thrust_scale,
        moment_scale,
        motor_time_constant,
    };
    TrialDraw {
        seed,
        trial,
        plant,
        wind,
        rate_loop,
        delay_steps,
        thrust_limit: spec.control.thrust_limit,
        servos,
        estimation,
        settle: if spec.is_nominal() { 0.0 } else { spec.settle },
    }
}

fn param(p: &Param, rng: &mut ChaCha8Rng) -> f64 {
    apply(&p.dispersion, p.nominal, rng)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_depend_on_seed_trial_and_name_only() {
        let a = stream(7, 3, "plant.body_mass").next_u64();
        assert_eq!(a, stream(7, 3, "plant.body_mass").next_u64());
        assert_ne!(a, stream(7, 4, "plant.body_mass").next_u64());
        assert_ne!(a, stream(8, 3, "plant.body_mass").next_u64());
        assert_ne!(a, stream(7, 3, "plant.body_com").next_u64());
    }

    #[test]
    fn deviations_stay_within_their_bounds_and_have_their_spread() {
        let mut rng = stream(1, 0, "test");
        let n = 200_000;
        let (mut sum, mut sum2, mut max) = (0.0, 0.0, 0.0f64);
        for _ in 0..n {
            let d = deviation(&Spread::Normal { sigma: 0.5 }, &mut rng);
            sum += d;
            sum2 += d * d;
            max = max.max(d.abs());
        }
        let mean = sum / n as f64;
        let sd = (sum2 / n as f64 - mean * mean).sqrt();
        assert!(mean.abs() < 0.005 && (sd - 0.5).abs() < 0.005, "mean {mean} sd {sd}");
        assert!(max <= 2.0);
        let mut min_u = f64::INFINITY;
        let mut max_u = f64::NEG_INFINITY;
        for _ in 0..n {
            let d = deviation(&Spread::Uniform { half_width: 0.1 }, &mut rng);
            min_u = min_u.min(d);
            max_u = max_u.max(d);
        }
        assert!(min_u >= -0.1 && max_u < 0.1 && min_u < -0.099 && max_u > 0.099);
    }
}
