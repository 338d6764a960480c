//! What a sweep varies: the differences between the planning model and the aircraft as flown, each
//! off by default, in SI units. The checker fills a [`SweepSpec`] from a mission's `sweep { … }`
//! section (phase 2); [`SweepSpec::default`] is the planning model itself, so a sweep with it flies
//! every trial exactly as the build simulated.
//!
//! Every drawn quantity is a nominal value and a [`Dispersion`]: off, or a relative or absolute
//! [`Spread`], normal (truncated at ±[`NORMAL_TRUNCATION`]σ by drawing again) or uniform. Relative:
//! `x = x₀·(1 + δ)`; absolute: `x = x₀ + δ`, with δ the spread's draw. Each trial draws every
//! quantity afresh ([`crate::sweep::draw`]); a per-rotor or per-link quantity draws once per rotor or
//! link.
//!
//! | field | unit | nominal | typical spread |
//! |---|---|---|---|
//! | `plant.body_mass` | kg | the UAV's mass | relative ±5 % |
//! | `plant.body_com` | m (body axes) | 0 (the base origin) | absolute ±1 cm |
//! | `plant.body_inertia` | kg·m² (principal axes) | the UAV's inertia | relative ±10 % |
//! | `plant.link_mass` | kg | each link's mass | relative ±5 % |
//! | `plant.mount_offset` | m (body axes) | 0 (the mount as modelled) | absolute ±5 mm |
//! | `plant.thrust_coefficient`, `plant.moment_coefficient` | — (ratio to the model's) | 1 | relative ±5 % |
//! | `plant.motor_time_constant` | s | none (instant) | 10–50 ms |
//! | `wind.mean` | m/s (world) | 0 | 0–10 m/s |
//! | `wind.turbulence` | MIL-F-8785C level, or σ (m/s) and L (m) | none | light |
//! | `wind.drag_coefficient` | kg/m, `½ρC_D A` | [`DEFAULT_DRAG_COEFFICIENT`] | relative ±20 % |
//! | `control.rate_loop` | gains in 1/s, 1/s², — | none (the planning law) | |
//! | `control.delay` | s | none | 2–40 ms |
//! | `control.thrust_limit` | share of the rotors' total | none (1) | 0.8–1 |
//! | `servos.lag` | s | [`XM430_LAG`] | |
//! | `servos.deadband` | rad | [`XM430_RESOLUTION`] | |
//! | `servos.velocity_limit`, `servos.acceleration_limit` | rad/s, rad/s² | the joint's limits | |
//! | `servos.feedforward` | — (share of the lag) | 1 (the lag compensated) | 0 (goals as commanded) – 1 |
//! | `estimation.*_noise` | m, m/s, rad, rad/s (σ, white) | 0 | motion capture: 0.5 mm, 0.1° |
//! | `estimation.*_bias` | m, rad (constant per trial) | 0 | VIO: a few cm |

use serde::{Deserialize, Serialize};

use super::dryden::TurbulenceLevel;
use crate::base::math::Vec3;

/// Normal draws beyond this many standard deviations are drawn again.
pub const NORMAL_TRUNCATION: f64 = 4.0;

/// `½·ρ·C_D·A` (kg/m) of a NEO-class hexacopter with its arm: air density 1.225 kg/m³, drag
/// coefficient about 1 and about 0.1 m² of area seen by the wind (our estimate; the AscTec NEO's
/// frame is 0.6 m across). Wind and turbulence act on the body as `F = c·|v_a|·v_a`, `v_a` the air's
/// velocity relative to the body.
pub const DEFAULT_DRAG_COEFFICIENT: f64 = 0.06;

/// Position resolution of the Dynamixel XM430-W350R (rad): 4096 pulses per revolution (ROBOTIS
/// e-manual, XM430-W350 specifications: 0.088°).
pub const XM430_RESOLUTION: f64 = std::f64::consts::TAU / 4096.0;

/// No-load speed of the XM430-W350R at 12 V (rad/s): 46 rev/min (ROBOTIS e-manual).
pub const XM430_NO_LOAD_SPEED: f64 = 46.0 * std::f64::consts::TAU / 60.0;

/// Tracking lag (s) of the XM430-W350R's position loop with its factory gains: the position P gain
/// 800 of the control table is `K_P = 800/128 = 6.25` PWM units per pulse of error (ROBOTIS
/// e-manual, "Position PID Gain"), PWM 885 is full voltage and full voltage gives the no-load speed,
/// so a position error `e` (rad) drives the horn at `ω = e·(4096/2π)·6.25/885·4.82 rad/s ≈ 22·e`:
/// a first-order lag of `1/22 s ≈ 45 ms` (load and friction ignored; the profile off, the
/// feed-forward gains 0 as shipped). Our derivation; ROBOTIS publishes no bandwidth.
pub const XM430_LAG: f64 = 885.0 / (4096.0 / std::f64::consts::TAU * (800.0 / 128.0) * XM430_NO_LOAD_SPEED);

/// A random deviation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Spread {
    /// Normal with standard deviation `sigma` (truncated at ±[`NORMAL_TRUNCATION`]σ).
    Normal { sigma: f64 },
    /// Uniform on `[−half_width, half_width]`.
    Uniform { half_width: f64 },
}

impl Spread {
    /// The largest deviation it can draw.
    pub fn bound(&self) -> f64 {
        match *self {
            Spread::Normal { sigma } => NORMAL_TRUNCATION * sigma,
            Spread::Uniform { half_width } => half_width,
        }
    }

    fn width(&self) -> f64 {
        match *self {
            Spread::Normal { sigma } => sigma,
            Spread::Uniform { half_width } => half_width,
        }
    }
}

/// How a quantity varies from trial to trial.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub enum Dispersion {
    /// The nominal value in every trial.
    #[default]
    Off,
    /// `x₀·(1 + δ)`.
    Relative(Spread),
    /// `x₀ + δ` (in the quantity's unit).
    Absolute(Spread),
}

impl Dispersion {
    pub fn is_off(&self) -> bool {
        match self {
            Dispersion::Off => true,
            Dispersion::Relative(s) | Dispersion::Absolute(s) => s.width() == 0.0,
        }
    }

    /// The range `[low, high]` a nominal `x0` can be drawn into.
    pub fn range(&self, x0: f64) -> (f64, f64) {
        match self {
            Dispersion::Off => (x0, x0),
            Dispersion::Relative(s) => {
                let (a, b) = (x0 * (1.0 - s.bound()), x0 * (1.0 + s.bound()));
                (a.min(b), a.max(b))
            }
            Dispersion::Absolute(s) => (x0 - s.bound(), x0 + s.bound()),
        }
    }
}

/// A quantity the planning model does not have: its nominal value and how it varies.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Param {
    pub nominal: f64,
    pub dispersion: Dispersion,
}

impl Param {
    pub fn fixed(nominal: f64) -> Param {
        Param { nominal, dispersion: Dispersion::Off }
    }
}

/// The airframe and propulsion as built.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PlantSpec {
    /// The body's mass (kg), nominal the UAV's.
    pub body_mass: Dispersion,
    /// Where the body's centre of mass is (m, body axes) relative to the base origin, at which the
    /// model (and the controller) put it and the rotors' thrust acts. Nominal 0: absolute spreads.
    pub body_com: [Dispersion; 3],
    /// The body's principal moments of inertia (kg·m², body axes x, y, z). Relative: the inertia
    /// becomes `S·I·S` with `S = diag(√(1 + δᵢ))` (each diagonal entry scaled by `1 + δᵢ`, the matrix
    /// still positive definite); absolute: `δᵢ` added to the diagonal entry.
    pub body_inertia: [Dispersion; 3],
    /// Every arm link's mass (kg), each link its own draw; its inertia scales with it.
    pub link_mass: Dispersion,
    /// The arm mount's translation `T_B_L0` (m, body axes), nominal the model's: absolute spreads.
    pub mount_offset: [Dispersion; 3],
    /// Each rotor's thrust coefficient `k_f` as a ratio to the model's (nominal 1), each rotor its
    /// own draw: the rotor gives `k_f·ω²` where the mixer assumed the model's.
    pub thrust_coefficient: Dispersion,
    /// Each rotor's moment coefficient `k_m` as a ratio to the model's (nominal 1), each rotor its
    /// own draw.
    pub moment_coefficient: Dispersion,
    /// First-order lag of each rotor's speed to its command, `ω̇ = (ω_c − ω)/τ_m` (s); `None`: the
    /// rotors follow at once, as in the model.
    pub motor_time_constant: Option<Param>,
}

/// Turbulence intensity: one of MIL-F-8785C's levels (with the low-altitude intensities and scale
/// lengths at the turbulence altitude), or given directly.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum TurbulenceIntensity {
    Level(TurbulenceLevel),
    /// Intensities σ (m/s) and scale lengths L (m) of the longitudinal, lateral and vertical
    /// components.
    Explicit {
        sigma: Vec3,
        scale_length: Vec3,
    },
}

/// Dryden turbulence ([`crate::sweep::dryden`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TurbulenceSpec {
    pub intensity: TurbulenceIntensity,
    /// Altitude (m) of the low-altitude model; `None`: the trajectory's starting height. The model is
    /// evaluated at 10 ft at least.
    pub altitude: Option<f64>,
    /// The speed (m/s) at which the frozen turbulence field passes the aircraft; `None`: the mean
    /// wind's speed, at least [`MIN_AIRSPEED`].
    pub airspeed: Option<f64>,
}

/// The advection speed of turbulence without a mean wind (m/s).
pub const MIN_AIRSPEED: f64 = 1.0;

/// Wind on the body, through a quadratic drag model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WindSpec {
    /// The mean wind velocity (m/s, world axes) per axis.
    pub mean: [Param; 3],
    pub turbulence: Option<TurbulenceSpec>,
    /// `c = ½ρC_D A` (kg/m): the force on the body is `c·|v_a|·v_a` with `v_a = v_wind − v_body`.
    pub drag_coefficient: Param,
}

impl Default for WindSpec {
    fn default() -> Self {
        WindSpec {
            mean: [Param::fixed(0.0); 3],
            turbulence: None,
            drag_coefficient: Param::fixed(DEFAULT_DRAG_COEFFICIENT),
        }
    }
}

/// The attitude control of a real autopilot: a proportional attitude loop giving a body-rate
/// setpoint, then a PID rate loop (PX4's `mc_att_control` / `mc_rate_control` structure), its torque
/// scaled by the inertia the controller believes. With `rate_i = rate_d = 0` and the default gains it
/// is the planning model's geometric law in cascade form.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RateLoopSpec {
    /// Attitude gain per body axis (1/s); `None`: the mission's `attitude / angular_rate` gains.
    pub attitude_p: Option<Vec3>,
    /// Rate proportional gain per body axis (1/s); `None`: the mission's `angular_rate` gains.
    pub rate_p: Option<Vec3>,
    /// Rate integral gain (1/s²).
    pub rate_i: Vec3,
    /// Rate derivative gain (dimensionless), on the measured rate.
    pub rate_d: Vec3,
    /// Largest angular acceleration (rad/s²) the integral term may command per axis.
    pub integrator_limit: f64,
    /// Spread of every gain, each gain its own draw (relative).
    pub gain_dispersion: Dispersion,
}

impl Default for RateLoopSpec {
    fn default() -> Self {
        RateLoopSpec {
            attitude_p: None,
            rate_p: None,
            rate_i: Vec3::zeros(),
            rate_d: Vec3::zeros(),
            integrator_limit: 50.0,
            gain_dispersion: Dispersion::Off,
        }
    }
}

/// The flight controller as flown.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ControlSpec {
    pub rate_loop: Option<RateLoopSpec>,
    /// Delay (s) between the controller's output and the rotors (estimation, transport, ESC),
    /// rounded to whole dynamics steps.
    pub delay: Option<Param>,
    /// The collective thrust the autopilot commands at most, as a share in (0, 1] of the rotors'
    /// total maximum (PX4's `MPC_THR_MAX`).
    pub thrust_limit: Option<f64>,
}

/// The arm's joints as position-controlled servos ([`crate::sweep::servo`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ServoSpec {
    /// Velocity limit (rad/s or m/s); `None`: each joint's `velocity` limit.
    pub velocity_limit: Option<f64>,
    /// Acceleration limit (rad/s² or m/s²); `None`: each joint's `acceleration` limit.
    pub acceleration_limit: Option<f64>,
    /// Spread of both limits (relative), each joint its own draw.
    pub limit_dispersion: Dispersion,
    /// First-order tracking lag (s) of the servo's position loop.
    pub lag: Param,
    /// Position error (rad or m) below which the servo does not move.
    pub deadband: Param,
    /// Share `f` of the lag the goals are led by: the servo receives `q_c + f·τ·q̇_c` for the commanded
    /// `q_c`, `q̇_c` (the trajectory's positions and velocities, both in the bag), so that at `f = 1` a
    /// ramp is followed without the lag's `τ·q̇` behind ([`crate::sweep::servo`]); 0: the goals as
    /// commanded, the servo as shipped (its feed-forward gains 0).
    pub feedforward: f64,
}

impl Default for ServoSpec {
    fn default() -> Self {
        ServoSpec {
            velocity_limit: None,
            acceleration_limit: None,
            limit_dispersion: Dispersion::Off,
            lag: Param::fixed(XM430_LAG),
            deadband: Param::fixed(XM430_RESOLUTION),
            feedforward: 1.0,
        }
    }
}

/// State estimation errors fed to the UAV's controllers (the joints' encoders are exact).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct EstimationSpec {
    /// White position noise (m, σ per axis) at every position-loop update.
    pub position_noise: f64,
    /// White velocity noise (m/s, σ per axis) at every position-loop update.
    pub velocity_noise: f64,
    /// Constant position bias per trial (m, world axes).
    pub position_bias: [Dispersion; 3],
    /// White attitude noise (rad, σ per body axis, a small rotation) at every dynamics step.
    pub attitude_noise: f64,
    /// White angular-rate noise (rad/s, σ per body axis) at every dynamics step.
    pub angular_rate_noise: f64,
    /// Constant attitude bias per trial (rad: roll, pitch, yaw of a small rotation).
    pub attitude_bias: [Dispersion; 3],
}

/// A sweep: how many trials, their seed, and every difference a trial draws.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepSpec {
    pub trials: u64,
    pub seed: u64,
    /// Time (s) the aircraft hovers at the start before the trajectory, so that a perturbed aircraft
    /// starts from its own steady hover (only when some difference is on).
    pub settle: f64,
    pub plant: PlantSpec,
    pub wind: Option<WindSpec>,
    pub control: ControlSpec,
    pub servos: Option<ServoSpec>,
    pub estimation: EstimationSpec,
}

/// Default [`SweepSpec::trials`].
pub const DEFAULT_TRIALS: u64 = 1000;
/// Default [`SweepSpec::settle`] (s): four time constants of the position loop at its default gains
/// (poles at −4 and −5 rad/s), so its start transient decays to 2 %.
pub const DEFAULT_SETTLE: f64 = 1.0;

impl Default for SweepSpec {
    fn default() -> Self {
        SweepSpec {
            trials: DEFAULT_TRIALS,
            seed: 0,
            settle: DEFAULT_SETTLE,
            plant: PlantSpec::default(),
            wind: None,
            control: ControlSpec::default(),
            servos: None,
            estimation: EstimationSpec::default(),
        }
    }
}

impl SweepSpec {
    /// Moderate differences, the scenario of issue 21 (not tuned to any mission): the body's mass
    /// uniform within ±5 %, its centre of mass uniform within ±1 cm per axis, light Dryden
    /// turbulence (MIL-F-8785C, no mean wind, [`DEFAULT_DRAG_COEFFICIENT`]), a 10 ms control delay,
    /// and the arm's joints as XM430-W350R servos ([`ServoSpec::default`]: 45 ms lag, 0.088° deadband,
    /// the joints' velocity and acceleration limits).
    pub fn moderate() -> SweepSpec {
        let cm = Dispersion::Absolute(Spread::Uniform { half_width: 0.01 });
        SweepSpec {
            plant: PlantSpec {
                body_mass: Dispersion::Relative(Spread::Uniform { half_width: 0.05 }),
                body_com: [cm; 3],
                ..PlantSpec::default()
            },
            wind: Some(WindSpec {
                turbulence: Some(TurbulenceSpec {
                    intensity: TurbulenceIntensity::Level(TurbulenceLevel::Light),
                    altitude: None,
                    airspeed: None,
                }),
                ..WindSpec::default()
            }),
            control: ControlSpec { delay: Some(Param::fixed(0.010)), ..ControlSpec::default() },
            servos: Some(ServoSpec::default()),
            ..SweepSpec::default()
        }
    }
}

/// A field of a [`SweepSpec`] that cannot be used, named by its path (e.g. `plant.body_mass`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, thiserror::Error)]
#[error("sweep field `{field}`: {problem}")]
pub struct SpecProblem {
    pub field: String,
    pub problem: String,
}

impl SweepSpec {
    /// Whether every difference is off: each trial then flies exactly as the build simulated.
    pub fn is_nominal(&self) -> bool {
        let p = &self.plant;
        let e = &self.estimation;
        let off3 = |d: &[Dispersion; 3]| d.iter().all(Dispersion::is_off);
        p.body_mass.is_off()
            && off3(&p.body_com)
            && off3(&p.body_inertia)
            && p.link_mass.is_off()
            && off3(&p.mount_offset)
            && p.thrust_coefficient.is_off()
            && p.moment_coefficient.is_off()
            && p.motor_time_constant.is_none()
            && self.wind.is_none()
            && self.control.rate_loop.is_none()
            && self.control.delay.is_none()
            && self.control.thrust_limit.is_none()
            && self.servos.is_none()
            && e.position_noise == 0.0
            && e.velocity_noise == 0.0
            && e.attitude_noise == 0.0
            && e.angular_rate_noise == 0.0
            && off3(&e.position_bias)
            && off3(&e.attitude_bias)
    }

    /// Every unusable field (empty when the spec can be swept): non-finite or negative spreads, a
    /// relative spread that could make a positive quantity zero or negative, a relative spread of a
    /// quantity whose nominal is zero, bounds out of range.
    pub fn problems(&self) -> Vec<SpecProblem> {
        let mut out = Vec::new();
        let mut bad = |field: &str, problem: String| out.push(SpecProblem { field: field.into(), problem });
        if self.trials == 0 {
            bad("trials", "a sweep needs at least one trial".into());
        }
        if !(self.settle.is_finite() && self.settle >= 0.0) {
            bad("settle", format!("must be a finite time >= 0 s, got {}", self.settle));
        }
        let p = &self.plant;
        check_positive(&mut bad, "plant.body_mass", &p.body_mass);
        for (i, d) in p.body_com.iter().enumerate() {
            check_absolute_of_zero(&mut bad, &format!("plant.body_com[{i}]"), d);
        }
        for (i, d) in p.body_inertia.iter().enumerate() {
            check_positive(&mut bad, &format!("plant.body_inertia[{i}]"), d);
        }
        check_positive(&mut bad, "plant.link_mass", &p.link_mass);
        for (i, d) in p.mount_offset.iter().enumerate() {
            check_absolute_of_zero(&mut bad, &format!("plant.mount_offset[{i}]"), d);
        }
        check_ratio(&mut bad, "plant.thrust_coefficient", &p.thrust_coefficient);
        check_ratio(&mut bad, "plant.moment_coefficient", &p.moment_coefficient);
        if let Some(tau) = &p.motor_time_constant {
            check_param(&mut bad, "plant.motor_time_constant", tau, false);
        }
        if let Some(w) = &self.wind {
            for (i, m) in w.mean.iter().enumerate() {
                check_finite_param(&mut bad, &format!("wind.mean[{i}]"), m);
            }
            check_param(&mut bad, "wind.drag_coefficient", &w.drag_coefficient, false);
            if let Some(t) = &w.turbulence {
                if let TurbulenceIntensity::Explicit { sigma, scale_length } = &t.intensity {
                    if !sigma.iter().all(|s| s.is_finite() && *s >= 0.0) {
                        bad(
                            "wind.turbulence.sigma",
                            format!("intensities must be finite and >= 0 m/s, got {sigma:?}"),
                        );
                    }
                    if !scale_length.iter().all(|l| l.is_finite() && *l > 0.0) {
                        bad(
                            "wind.turbulence.scale_length",
                            format!("scale lengths must be finite and > 0 m, got {scale_length:?}"),
                        );
                    }
                }
                if let Some(h) = t.altitude
                    && !(h.is_finite() && h >= 0.0)
                {
                    bad("wind.turbulence.altitude", format!("must be a finite height >= 0 m, got {h}"));
                }
                if let Some(v) = t.airspeed
                    && !(v.is_finite() && v > 0.0)
                {
                    bad("wind.turbulence.airspeed", format!("must be a finite speed > 0 m/s, got {v}"));
                }
            }
        }
        let c = &self.control;
        if let Some(r) = &c.rate_loop {
            let gains = [
                ("attitude_p", r.attitude_p),
                ("rate_p", r.rate_p),
                ("rate_i", Some(r.rate_i)),
                ("rate_d", Some(r.rate_d)),
            ];
            for (name, g) in gains {
                if let Some(g) = g
                    && !g.iter().all(|v| v.is_finite() && *v >= 0.0)
                {
                    bad(
                        &format!("control.rate_loop.{name}"),
                        format!("gains must be finite and >= 0, got {g:?}"),
                    );
                }
            }
            if !(r.integrator_limit.is_finite() && r.integrator_limit >= 0.0) {
                bad(
                    "control.rate_loop.integrator_limit",
                    format!("must be finite and >= 0 rad/s², got {}", r.integrator_limit),
                );
            }
            check_ratio(&mut bad, "control.rate_loop.gain_dispersion", &r.gain_dispersion);
        }
        if let Some(d) = &c.delay {
            check_param(&mut bad, "control.delay", d, true);
        }
        if let Some(l) = c.thrust_limit
            && !(l.is_finite() && l > 0.0 && l <= 1.0)
        {
            bad("control.thrust_limit", format!("must be a share in (0, 1], got {l}"));
        }
        if let Some(s) = &self.servos {
            for (name, v) in
                [("velocity_limit", s.velocity_limit), ("acceleration_limit", s.acceleration_limit)]
            {
                if let Some(v) = v
                    && !(v.is_finite() && v > 0.0)
                {
                    bad(&format!("servos.{name}"), format!("must be finite and > 0, got {v}"));
                }
            }
            check_ratio(&mut bad, "servos.limit_dispersion", &s.limit_dispersion);
            check_param(&mut bad, "servos.lag", &s.lag, true);
            check_param(&mut bad, "servos.deadband", &s.deadband, true);
            if !(s.feedforward.is_finite() && (0.0..=1.0).contains(&s.feedforward)) {
                bad("servos.feedforward", format!("must be a share in [0, 1], got {}", s.feedforward));
            }
        }
        let e = &self.estimation;
        for (name, v) in [
            ("position_noise", e.position_noise),
            ("velocity_noise", e.velocity_noise),
            ("attitude_noise", e.attitude_noise),
            ("angular_rate_noise", e.angular_rate_noise),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                bad(&format!("estimation.{name}"), format!("a noise level must be finite and >= 0, got {v}"));
            }
        }
        for (i, d) in e.position_bias.iter().enumerate() {
            check_absolute_of_zero(&mut bad, &format!("estimation.position_bias[{i}]"), d);
        }
        for (i, d) in e.attitude_bias.iter().enumerate() {
            check_absolute_of_zero(&mut bad, &format!("estimation.attitude_bias[{i}]"), d);
        }
        out
    }
}

fn spread_ok(s: &Spread) -> Result<(), String> {
    let w = s.width();
    if w.is_finite() && w >= 0.0 { Ok(()) } else { Err(format!("a spread must be finite and >= 0, got {w}")) }
}

fn check_spread(bad: &mut impl FnMut(&str, String), field: &str, d: &Dispersion) -> bool {
    match d {
        Dispersion::Off => true,
        Dispersion::Relative(s) | Dispersion::Absolute(s) => match spread_ok(s) {
            Ok(()) => true,
            Err(e) => {
                bad(field, e);
                false
            }
        },
    }
}

/// A positive quantity of the model (mass, inertia): a relative spread must stay below 100 %.
fn check_positive(bad: &mut impl FnMut(&str, String), field: &str, d: &Dispersion) {
    if check_spread(bad, field, d)
        && let Dispersion::Relative(s) = d
        && s.bound() >= 1.0
    {
        bad(
            field,
            format!("a relative spread of ±{:.0} % could make it zero or negative", 100.0 * s.bound()),
        );
    }
}

/// A ratio to the model (nominal 1, positive).
fn check_ratio(bad: &mut impl FnMut(&str, String), field: &str, d: &Dispersion) {
    if check_spread(bad, field, d) {
        let (low, _) = d.range(1.0);
        if low <= 0.0 {
            bad(field, format!("the spread could make the ratio {low} <= 0"));
        }
    }
}

/// A quantity whose nominal is 0: only an absolute spread moves it.
fn check_absolute_of_zero(bad: &mut impl FnMut(&str, String), field: &str, d: &Dispersion) {
    if check_spread(bad, field, d)
        && let Dispersion::Relative(s) = d
        && s.width() > 0.0
    {
        bad(field, "its nominal is 0, so a relative spread draws nothing: give an absolute one".into());
    }
}

fn check_finite_param(bad: &mut impl FnMut(&str, String), field: &str, p: &Param) {
    if !p.nominal.is_finite() {
        bad(field, format!("must be finite, got {}", p.nominal));
    }
    check_spread(bad, field, &p.dispersion);
}

/// A parameter that must stay > 0 (`zero_ok`: ≥ 0) over its whole range.
fn check_param(bad: &mut impl FnMut(&str, String), field: &str, p: &Param, zero_ok: bool) {
    if !(p.nominal.is_finite() && (p.nominal > 0.0 || (zero_ok && p.nominal == 0.0))) {
        bad(field, format!("must be finite and {}, got {}", if zero_ok { ">= 0" } else { "> 0" }, p.nominal));
        return;
    }
    if check_spread(bad, field, &p.dispersion) {
        let (low, _) = p.dispersion.range(p.nominal);
        if low < 0.0 || (!zero_ok && low <= 0.0) {
            bad(field, format!("the spread reaches {low}, below the smallest value it may take"));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_spec_is_the_planning_model_and_valid() {
        let spec = SweepSpec::default();
        assert!(spec.is_nominal());
        assert!(spec.problems().is_empty());
        let mut delayed = spec.clone();
        delayed.control.delay = Some(Param::fixed(0.01));
        assert!(!delayed.is_nominal());
        assert!(delayed.problems().is_empty());
    }

    #[test]
    fn unusable_fields_are_named() {
        let mut spec = SweepSpec::default();
        spec.plant.body_mass = Dispersion::Relative(Spread::Uniform { half_width: 1.5 });
        spec.plant.body_com[1] = Dispersion::Relative(Spread::Normal { sigma: 0.1 });
        spec.control.delay = Some(Param {
            nominal: 0.005,
            dispersion: Dispersion::Absolute(Spread::Uniform { half_width: 0.01 }),
        });
        spec.control.thrust_limit = Some(1.2);
        spec.estimation.attitude_noise = f64::NAN;
        let fields: Vec<String> = spec.problems().into_iter().map(|p| p.field).collect();
        assert_eq!(
            fields,
            [
                "plant.body_mass",
                "plant.body_com[1]",
                "control.delay",
                "control.thrust_limit",
                "estimation.attitude_noise"
            ]
        );
    }

    #[test]
    fn the_servo_lag_follows_from_the_control_table() {
        // 885 / (651.9 · 6.25 · 4.817) s.
        assert!((XM430_LAG - 0.0451).abs() < 5e-4, "{XM430_LAG}");
        assert!((XM430_RESOLUTION.to_degrees() - 0.0879).abs() < 1e-4);
    }
}
