//! Typed keys of the mission values a runtime error can blame: a setting (its section and field), a
//! control-space axis, a per-axis limit. The runtime knows no syntax, so it names values by these keys;
//! the compiler maps each key to its spelling in the language in one table (`amc_compiler::keys`) and
//! to its span (`amc_compiler::spans`), and its checker's field specs are keyed by them too.

use serde::{Deserialize, Serialize};

/// A settings section of a mission (`gains` and `disturbances` are inside `simulate`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Section {
    Limits,
    Plan,
    Trajectory,
    Simulate,
    Gains,
    Disturbances,
    Compensate,
    Emit,
    /// `sweep { … }` (read by `amc sweep`, not by the build) and its nested sections.
    Sweep,
    SweepPlant,
    SweepWind,
    SweepControl,
    SweepServos,
    SweepEstimation,
    SweepRequire,
}

/// One setting of a mission: a field of a settings [`Section`] (a nested section such as `simulate {
/// gains { … } }` is a setting of its parent too). Each maps to one field of the runtime's settings
/// structs (`base::model::settings`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Setting {
    /// `ControlLimits::velocity`.
    LimitsVelocity,
    /// `ControlLimits::acceleration`.
    LimitsAcceleration,
    /// `ControlLimits::max_tilt`.
    LimitsMaxTilt,
    /// `PlannerSettings::budget`.
    PlanBudget,
    PlanMaxIterations,
    PlanRange,
    PlanGoalBias,
    PlanSeed,
    PlanGoalTolerance,
    PlanSingularityMargin,
    PlanClearanceMargin,
    PlanCornerBlend,
    TrajectoryGridpoints,
    TrajectorySampleRate,
    TrajectoryDiscretization,
    /// `TrajectorySettings::spline_bc`.
    TrajectorySpline,
    TrajectorySmoothing,
    TrajectoryHold,
    SimulateControllerRate,
    SimulateDynamicsRate,
    /// `SimulationSettings::integrator`.
    SimulateIntegrator,
    /// The `gains` section inside `simulate`.
    SimulateGains,
    /// The `disturbances` section inside `simulate`.
    SimulateDisturbances,
    /// `SimulationSettings::attitude_source`.
    SimulateAttitude,
    GainsPosition,
    GainsVelocity,
    GainsAttitude,
    GainsAngularRate,
    GainsJointKp,
    GainsJointKd,
    /// `Disturbances::wind_force`.
    DisturbancesWind,
    /// `Disturbances::gust_*`.
    DisturbancesGust,
    DisturbancesMassError,
    DisturbancesInertiaError,
    CompensateTask,
    CompensateMaxIterations,
    CompensateTolerance,
    CompensateEnabled,
    CompensateRepairIterations,
    EmitBag,
    EmitTopicPrefix,
    EmitRos2,
}

impl Setting {
    /// Every setting, in declaration order.
    pub const ALL: [Setting; 42] = [
        Setting::LimitsVelocity,
        Setting::LimitsAcceleration,
        Setting::LimitsMaxTilt,
        Setting::PlanBudget,
        Setting::PlanMaxIterations,
        Setting::PlanRange,
        Setting::PlanGoalBias,
        Setting::PlanSeed,
        Setting::PlanGoalTolerance,
        Setting::PlanSingularityMargin,
        Setting::PlanClearanceMargin,
        Setting::PlanCornerBlend,
        Setting::TrajectoryGridpoints,
        Setting::TrajectorySampleRate,
        Setting::TrajectoryDiscretization,
        Setting::TrajectorySpline,
        Setting::TrajectorySmoothing,
        Setting::TrajectoryHold,
        Setting::SimulateControllerRate,
        Setting::SimulateDynamicsRate,
        Setting::SimulateIntegrator,
        Setting::SimulateGains,
        Setting::SimulateDisturbances,
        Setting::SimulateAttitude,
        Setting::GainsPosition,
        Setting::GainsVelocity,
        Setting::GainsAttitude,
        Setting::GainsAngularRate,
        Setting::GainsJointKp,
        Setting::GainsJointKd,
        Setting::DisturbancesWind,
        Setting::DisturbancesGust,
        Setting::DisturbancesMassError,
        Setting::DisturbancesInertiaError,
        Setting::CompensateTask,
        Setting::CompensateMaxIterations,
        Setting::CompensateTolerance,
        Setting::CompensateEnabled,
        Setting::CompensateRepairIterations,
        Setting::EmitBag,
        Setting::EmitTopicPrefix,
        Setting::EmitRos2,
    ];

    /// The section the setting is a field of.
    pub const fn section(self) -> Section {
        use Setting::*;
        match self {
            LimitsVelocity | LimitsAcceleration | LimitsMaxTilt => Section::Limits,
            PlanBudget
            | PlanMaxIterations
            | PlanRange
            | PlanGoalBias
            | PlanSeed
            | PlanGoalTolerance
            | PlanSingularityMargin
            | PlanClearanceMargin
            | PlanCornerBlend => Section::Plan,
            TrajectoryGridpoints
            | TrajectorySampleRate
            | TrajectoryDiscretization
            | TrajectorySpline
            | TrajectorySmoothing
            | TrajectoryHold => Section::Trajectory,
            SimulateControllerRate
            | SimulateDynamicsRate
            | SimulateIntegrator
            | SimulateGains
            | SimulateDisturbances
            | SimulateAttitude => Section::Simulate,
            GainsPosition | GainsVelocity | GainsAttitude | GainsAngularRate | GainsJointKp
            | GainsJointKd => Section::Gains,
            DisturbancesWind | DisturbancesGust | DisturbancesMassError | DisturbancesInertiaError => {
                Section::Disturbances
            }
            CompensateTask
            | CompensateMaxIterations
            | CompensateTolerance
            | CompensateEnabled
            | CompensateRepairIterations => Section::Compensate,
            EmitBag | EmitTopicPrefix | EmitRos2 => Section::Emit,
        }
    }
}

/// An axis of the control space q* = (x, y, z, ψ, q1..qM) (paper Sec. III-A), by role rather than by
/// index: `Joint(j)` is the arm's actuated joint `j` (0-based, row `4 + j`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Axis {
    X,
    Y,
    Z,
    Yaw,
    Joint(usize),
}

impl Axis {
    /// The axis of control-space row `index`.
    pub const fn of_index(index: usize) -> Axis {
        match index {
            0 => Axis::X,
            1 => Axis::Y,
            2 => Axis::Z,
            3 => Axis::Yaw,
            k => Axis::Joint(k - 4),
        }
    }

    /// The control-space row of the axis.
    pub const fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
            Axis::Yaw => 3,
            Axis::Joint(j) => 4 + j,
        }
    }
}

/// A per-axis limit of [`ControlLimits`](super::ControlLimits).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum AxisLimit {
    Velocity,
    Acceleration,
}

impl AxisLimit {
    /// The setting that holds the limit's list.
    pub const fn setting(self) -> Setting {
        match self {
            AxisLimit::Velocity => Setting::LimitsVelocity,
            AxisLimit::Acceleration => Setting::LimitsAcceleration,
        }
    }
}

/// A mission value that a runtime error blames.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Key {
    Setting(Setting),
    /// One axis's entry of a per-axis limit (from the `limits` section, or an arm joint's own limit).
    Limit {
        limit: AxisLimit,
        axis: Axis,
    },
    /// The robot's mass (body and arm links).
    Mass,
    /// The rotors' thrust.
    RotorThrust,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_round_trip_their_index() {
        for k in 0..10 {
            assert_eq!(Axis::of_index(k).index(), k);
        }
    }

    #[test]
    fn every_setting_is_listed_once() {
        let mut all = Setting::ALL.to_vec();
        all.sort();
        all.dedup();
        assert_eq!(all.len(), Setting::ALL.len());
    }
}
