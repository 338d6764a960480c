//! How the language spells the runtime's typed keys ([`Section`], [`Setting`], [`Axis`]): the one table
//! from key to source text. The checker's field specs (`check::settings`) are built from it, the span
//! table (`spans`) is indexed by the keys, and the diagnostics of runtime errors name values with it.

use amc_runtime::base::model::{Axis, Mission, Section, Setting};

/// The section's keyword.
pub const fn section_name(section: Section) -> &'static str {
    match section {
        Section::Limits => "limits",
        Section::Plan => "plan",
        Section::Trajectory => "trajectory",
        Section::Simulate => "simulate",
        Section::Gains => "gains",
        Section::Disturbances => "disturbances",
        Section::Compensate => "compensate",
        Section::Emit => "emit",
        Section::Sweep => "sweep",
        Section::SweepPlant => "plant",
        Section::SweepWind => "wind",
        Section::SweepControl => "control",
        Section::SweepServos => "servos",
        Section::SweepEstimation => "estimation",
        Section::SweepRequire => "require",
    }
}

/// The setting's field name inside its section.
pub const fn field_name(setting: Setting) -> &'static str {
    use Setting::*;
    match setting {
        LimitsVelocity => "velocity",
        LimitsAcceleration => "acceleration",
        LimitsMaxTilt => "max_tilt",
        PlanBudget => "time_budget",
        PlanMaxIterations => "max_iterations",
        PlanRange => "range",
        PlanGoalBias => "goal_bias",
        PlanSeed => "seed",
        PlanGoalTolerance => "goal_tolerance",
        PlanSingularityMargin => "singularity_margin",
        PlanClearanceMargin => "clearance_margin",
        PlanCornerBlend => "corner_blend",
        TrajectoryGridpoints => "gridpoints",
        TrajectorySampleRate => "sample_rate",
        TrajectoryDiscretization => "discretization",
        TrajectorySpline => "spline",
        TrajectorySmoothing => "smoothing",
        TrajectoryHold => "hold",
        SimulateControllerRate => "controller_rate",
        SimulateDynamicsRate => "dynamics_rate",
        SimulateIntegrator => "integrator",
        SimulateGains => "gains",
        SimulateDisturbances => "disturbances",
        SimulateAttitude => "attitude",
        GainsPosition => "position",
        GainsVelocity => "velocity",
        GainsAttitude => "attitude",
        GainsAngularRate => "angular_rate",
        GainsJointKp => "joint_kp",
        GainsJointKd => "joint_kd",
        DisturbancesWind => "wind",
        DisturbancesGust => "gust",
        DisturbancesMassError => "mass_error",
        DisturbancesInertiaError => "inertia_error",
        CompensateTask => "task",
        CompensateMaxIterations => "max_iterations",
        CompensateTolerance => "tolerance",
        CompensateEnabled => "enabled",
        CompensateRepairIterations => "repair_iterations",
        EmitBag => "bag",
        EmitTopicPrefix => "topic_prefix",
        EmitRos2 => "ros2",
    }
}

/// The setting as a user writes it in a message: `plan { time_budget }`.
pub fn written(setting: Setting) -> String {
    format!("{} {{ {} }}", section_name(setting.section()), field_name(setting))
}

/// The name of a control-space axis of `mission`: x, y, z, yaw, then the arm joints' names (`q{k}`
/// for a joint the robot does not have).
pub fn axis_name(mission: &Mission, axis: Axis) -> String {
    match axis {
        Axis::X => "x".into(),
        Axis::Y => "y".into(),
        Axis::Z => "z".into(),
        Axis::Yaw => "yaw".into(),
        Axis::Joint(j) => mission
            .robot
            .arm
            .as_ref()
            .and_then(|a| a.joints.get(j))
            .map_or_else(|| format!("q{}", j + 1), |joint| joint.name.clone()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_two_settings_of_a_section_share_a_spelling() {
        for a in Setting::ALL {
            for b in Setting::ALL {
                if a != b && a.section() == b.section() {
                    assert_ne!(field_name(a), field_name(b), "{a:?} and {b:?}");
                }
            }
        }
    }
}
