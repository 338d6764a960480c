//! Limits and stage settings of a mission, with the defaults a mission gets when it says nothing.
//!
//! These `Default` impls are the language's defaults: the compiler fills omitted settings from them, and
//! `docs/language.md` documents them. All values in SI units.

use serde::{Deserialize, Serialize};

use crate::base::math::Vec3;
pub use amc_toppra::{Discretization, SplineBc};

/// Per-axis limits of the control space q* = (x, y, z, ψ, q1..qM), symmetric: `|q̇_k| ≤ velocity[k]`,
/// `|q̈_k| ≤ acceleration[k]`. Length 4 + M; the arm entries come from the robot's joint limits unless the
/// mission overrides them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControlLimits {
    pub velocity: Vec<f64>,
    pub acceleration: Vec<f64>,
    /// Maximum tilt of the body from vertical (rad) for the flatness constraint of the trajectory stage.
    pub max_tilt: f64,
}

/// RRT* settings (paper Sec. III-A).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlannerSettings {
    /// Wall-clock budget per waypoint pair (s).
    pub budget: f64,
    /// Iteration budget per waypoint pair; the planner stops at whichever budget runs out first.
    pub max_iterations: u64,
    /// Steering range in the weighted control-space metric.
    pub range: f64,
    /// Probability of sampling the goal.
    pub goal_bias: f64,
    pub seed: u64,
    /// Distance to the goal at which a tree node counts as reaching it.
    pub goal_tolerance: f64,
    /// The share κ ∈ [0, 1) of the arm's best dexterity it keeps along the path when it compensates
    /// (`stages::planning::dexterity`); 0 turns the margin off.
    pub singularity_margin: f64,
    /// Extra distance (m) the planner keeps beyond every `clearance` constraint (beyond contact where
    /// none is active), for the tracking error and tilt of the flown trajectory, which is verified
    /// against the constraint (or contact) itself; 0 plans at it.
    pub clearance_margin: f64,
    /// Largest distance (m, chord of the control space) from a corner of a searched path at which its
    /// curvature-continuous blend leaves the path (`stages::planning::blend`); 0 keeps the corners.
    pub corner_blend: f64,
}

impl Default for PlannerSettings {
    fn default() -> Self {
        // Deterministic by default: the iteration budget binds (a few hundred iterations find a first
        // solution in the bundled labyrinths; the rest improve it), the wall-clock cap is a safety net.
        PlannerSettings {
            budget: 10.0,
            max_iterations: 5_000,
            range: 0.5,
            goal_bias: 0.05,
            seed: 0,
            goal_tolerance: 0.01,
            singularity_margin: 0.4,
            clearance_margin: 0.01,
            corner_blend: 0.5,
        }
    }
}

/// Time-parameterisation settings (paper Sec. III-B).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrajectorySettings {
    /// Number of TOPP-RA grid intervals N (N + 1 gridpoints).
    pub gridpoints: usize,
    /// Sampling rate of the output trajectory (Hz), the position controller's rate (paper eq. 5).
    pub sample_rate: f64,
    pub discretization: Discretization,
    pub spline_bc: SplineBc,
    /// Window (s) of the moving average that makes the time-optimal timing jerk-limited
    /// ([`amc_toppra::Smoothed`]); 0 keeps TOPP-RA's bang-bang timing.
    pub smoothing: f64,
    /// Time (s) the reference holds the final configuration at rest after arriving, sampled like the
    /// rest, so the simulation sees the body settle (level out, catch up) and the compensation keeps the
    /// end effector on the goal meanwhile; 0 ends the trajectory on arrival.
    pub hold: f64,
}

/// Default [`TrajectorySettings::hold`] (s).
pub const DEFAULT_HOLD: f64 = 1.0;

impl Default for TrajectorySettings {
    fn default() -> Self {
        TrajectorySettings {
            gridpoints: 400,
            sample_rate: 100.0,
            discretization: Discretization::Interpolation,
            spline_bc: SplineBc::NotAKnot,
            smoothing: 0.0,
            hold: DEFAULT_HOLD,
        }
    }
}

/// Gains of the cascaded position / attitude controller and the joint servos.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControllerGains {
    /// Position error gain per axis (1/s²).
    pub position: Vec3,
    /// Velocity error gain per axis (1/s).
    pub velocity: Vec3,
    /// Attitude error gain per body axis (1/s²), scaled by the inertia in the controller.
    pub attitude: Vec3,
    /// Angular-rate error gain per body axis (1/s), scaled by the inertia in the controller.
    pub angular_rate: Vec3,
    /// Joint servo proportional gain (1/s²) and derivative gain (1/s).
    pub joint_kp: f64,
    pub joint_kd: f64,
}

impl Default for ControllerGains {
    fn default() -> Self {
        // Position loop ω ≈ 4 rad/s (x, y) and 4.5 rad/s (z), critically damped; attitude loop
        // ω ≈ 24.5 rad/s (roll, pitch) and 14 rad/s (yaw), ζ ≈ 0.9. Tuned on the stdlib NEO + arm: about
        // 3.5 cm worst tracking error on a time-optimal labyrinth trajectory.
        ControllerGains {
            position: Vec3::new(16.0, 16.0, 20.0),
            velocity: Vec3::new(8.0, 8.0, 9.0),
            attitude: Vec3::new(600.0, 600.0, 200.0),
            angular_rate: Vec3::new(45.0, 45.0, 25.0),
            joint_kp: 900.0,
            joint_kd: 60.0,
        }
    }
}

/// Disturbances for robustness studies; all zero by default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Disturbances {
    /// Constant wind force on the body in `W` (N).
    pub wind_force: Vec3,
    /// Gust: extra force amplitude (N) in `W`, applied as a half-sine of `gust_duration` starting at
    /// `gust_start` (s).
    pub gust_force: Vec3,
    pub gust_start: f64,
    pub gust_duration: f64,
    /// Relative error of the body mass seen by the plant (0.1 = plant is 10 % heavier than the model).
    pub mass_error: f64,
    /// Relative error of the body inertia seen by the plant.
    pub inertia_error: f64,
}

/// Where the simulated attitude comes from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum AttitudeSource {
    /// The model-in-the-loop simulation (paper Sec. III-C1).
    Model,
    /// Recorded flight data: time (s), roll, pitch (rad), interpolated at the sample times.
    Recorded { t: Vec<f64>, roll: Vec<f64>, pitch: Vec<f64> },
}

/// The integration scheme of the simulated plant, one step per dynamics period with the inputs held
/// (Hairer, Nørsett & Wanner, *Solving Ordinary Differential Equations I*, §II.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum Integrator {
    /// The explicit midpoint rule whose first stage takes its accelerations from the last step's
    /// midpoint: with the state split into configuration `c` and velocity `u` (`ċ = g(c, u)` the
    /// kinematic rows, `u̇ = a(c, u)` the dynamics), `c½ = c + h/2·g(c, u)`,
    /// `u½ = u + h/2·a_prev`, then `x ← x + h·f(c½, u½)` and `a_prev ← a(c½, u½)`; the first step of a
    /// flight evaluates `a(c, u)` instead of `a_prev`. One dynamics evaluation per step. The predicted
    /// stage is off by `h/2·(a_prev − a(c, u)) = O(h²)`, so the local error stays O(h³) and the method
    /// second order (tested); with the inputs held over a step, a jump of an input puts an error of
    /// `h²/2` times the jump of the acceleration into that step, which does not accumulate. Measured on
    /// the bundled missions at 1 kHz, its flown end effector is within 4.8 µm of the fourth-order
    /// method's (body within 1.5 µm, attitude within 29 µrad), at 0.7 of the midpoint rule's cost.
    #[default]
    PredictedMidpoint,
    /// The explicit midpoint rule, second order, two dynamics evaluations per step:
    /// `x ← x + h·f(x + h/2·f(x))`. Measured on the bundled missions at 1 kHz, its flown end effector is
    /// within 1.3 µm of the fourth-order method's (body within 0.7 µm, attitude within 2.3 µrad).
    Midpoint,
    /// The classical fourth-order Runge–Kutta method, four evaluations per step.
    Rk4,
}

/// Model-in-the-loop simulation settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimulationSettings {
    /// Position controller rate (Hz); the trajectory is sampled at this rate.
    pub controller_rate: f64,
    /// Dynamics integration and attitude controller rate (Hz).
    pub dynamics_rate: f64,
    /// How the plant is integrated over one dynamics period.
    pub integrator: Integrator,
    pub gains: ControllerGains,
    pub disturbances: Disturbances,
    pub attitude_source: AttitudeSource,
}

impl Default for SimulationSettings {
    fn default() -> Self {
        SimulationSettings {
            controller_rate: 100.0,
            dynamics_rate: 1000.0,
            integrator: Integrator::PredictedMidpoint,
            gains: ControllerGains::default(),
            disturbances: Disturbances::default(),
            attitude_source: AttitudeSource::Model,
        }
    }
}

/// What the null-space compensation keeps on the plan.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum CompensationTask {
    /// End-effector position only.
    Position,
    /// Full pose, weighting position error (1/m) against orientation error (1/rad).
    Pose { position_weight: f64, orientation_weight: f64 },
}

/// Null-space compensation settings (paper Sec. III-C2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompensationSettings {
    pub task: CompensationTask,
    /// Upper bound on simulate → compensate iterations.
    pub max_iterations: usize,
    /// Stop iterating when the max end-effector error improves by less than this (m).
    pub tolerance: f64,
    /// Whether compensation runs at all.
    pub enabled: bool,
    /// Most iterations of the repair loop (`pipeline::repair`): where the compensated arm exceeds a
    /// joint's velocity or acceleration limit, the path is slowed there and timed, simulated and
    /// compensated again; 0 turns the loop off (the excess is then a warning, AMC0806).
    pub repair_iterations: usize,
}

impl Default for CompensationSettings {
    fn default() -> Self {
        CompensationSettings {
            task: CompensationTask::Position,
            max_iterations: 4,
            tolerance: 1e-4,
            enabled: true,
            repair_iterations: 6,
        }
    }
}

/// Output targets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EmitSettings {
    /// rosbag2 directory, relative to the mission file; `None`: `<mission stem>_bag`.
    pub bag: Option<String>,
    /// Prefix of every published and recorded topic.
    pub topic_prefix: String,
    /// Whether `amc build` also publishes to ROS 2.
    pub ros2: bool,
}

impl Default for EmitSettings {
    fn default() -> Self {
        EmitSettings { bag: None, topic_prefix: "/amc".to_string(), ros2: false }
    }
}
