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
