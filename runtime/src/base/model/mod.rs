//! The lowered mission: robots, worlds, constraints, waypoints and settings, in SI units, with no syntax.
//!
//! The compiler builds these values from a checked `.mission` file; tests and benchmarks may build them by
//! hand. Items that a diagnostic may need to point at carry an id ([`ids`]) that the compiler maps back to
//! a source span; the runtime itself never sees spans.

mod ids;
mod keys;
mod mission;
mod robot;
mod settings;
mod world;

pub use ids::{ConstraintId, ObstacleId, WaypointId};
pub use keys::{Axis, AxisLimit, Key, Section, Setting};
pub use mission::{Constraint, ConstraintKind, EeTarget, Mission, Subject, Waypoint, WaypointSpan};
pub use robot::{
    Arm, BodyShape, DhConvention, DhRow, JointKind, JointLimits, Link, Robot, RotorConfig, RotorFrame,
    Rotors, Spin, Uav,
};
pub use settings::{
    AttitudeSource, CompensationSettings, CompensationTask, ControlLimits, ControllerGains, Discretization,
    Disturbances, EmitSettings, Integrator, PlannerSettings, SimulationSettings, SplineBc,
    TrajectorySettings,
};
pub use world::{Aabb, Obstacle, Region, Shape, World};

/// Robots for unit tests, here in the lowest layer so that every layer's tests can use them.
#[cfg(test)]
pub(crate) mod test_robots {
    use super::*;
    use crate::base::math::{Mat3, Vec3};
    use std::f64::consts::PI;

    /// The DH table of the paper's arm (Table I): three revolute joints and the fixed end-effector row.
    pub(crate) fn paper_rows() -> Vec<DhRow> {
        let row = |theta_offset, d, alpha, a, joint| DhRow { theta_offset, d, alpha, a, joint };
        vec![
            row(PI / 2.0, 0.0, 3.0 * PI / 2.0, 0.1365, JointKind::Revolute),
            row(0.0, 0.0, 0.0, 0.0725, JointKind::Revolute),
            row(3.0 * PI / 2.0, 0.0, 3.0 * PI / 2.0, 0.0, JointKind::Revolute),
            row(0.0, 0.4, 0.0, 0.0, JointKind::Fixed),
        ]
    }

    /// The paper's aerial manipulator: a hexarotor carrying a 3-joint arm.
    pub(crate) fn paper_robot() -> Robot {
        let rows = paper_rows();
        let joints = (0..3)
            .map(|i| JointLimits {
                name: format!("q{}", i + 1),
                position: [-PI / 2.0, PI / 2.0],
                velocity: PI,
                acceleration: 2.0 * PI,
                torque: 4.1,
            })
            .collect();
        let links = (0..4)
            .map(|_| Link {
                mass: 0.1,
                com: Vec3::zeros(),
                inertia: Mat3::identity() * 1e-4,
                collision_radius: 0.015,
            })
            .collect();
        Robot {
            name: "test".into(),
            uav: Uav {
                mass: 3.0,
                inertia: Mat3::identity() * 0.05,
                rotors: Rotors {
                    config: RotorConfig::Hexa,
                    frame: RotorFrame::Plus,
                    arm_length: 0.3,
                    spin: vec![],
                    thrust_coefficient: 1e-5,
                    moment_coefficient: 1e-7,
                    max_thrust: 20.0,
                },
                collision: BodyShape::Box { half_extents: Vec3::new(0.25, 0.25, 0.06) },
            },
            arm: Some(Arm {
                name: "paper".into(),
                mount: crate::base::math::pose_from_position_rpy(
                    Vec3::new(0.1, 0.0, 0.07),
                    0.0,
                    PI / 2.0,
                    0.0,
                ),
                convention: DhConvention::Standard,
                rows,
                joints,
                links,
            }),
        }
    }
}
