//! Collision checking of the aerial manipulator against the mission's world, built on parry3d-f64.
//!
//! [`CollisionScene::new`] turns a [`crate::base::model::Robot`] and [`crate::base::model::World`] into parry shapes
//! once: obstacles become convex pieces (tubes are split into conservative sectors, see [`obstacles`])
//! in a BVH broad phase; the robot becomes its body shape plus one capsule per arm link (see [`robot`]).
//! The scene answers, for a control-space configuration (roll = pitch = 0, planning) or for a full body
//! pose `T_W_B` (simulated attitude, verification):
//! - the first collision ([`Collision`]: obstacle with the robot part, self-collision, bounds, joint
//!   limits);
//! - the clearance ([`Clearance`]: minimum distance, to which obstacle, from which part).
//!
//! nalgebra stays the runtime's math library; `convert` is the only place that builds parry's glam
//! types.

mod convert;
mod error;
mod obstacles;
pub(crate) mod robot;
mod scene;
mod segment;

pub use error::CollisionError;
pub(crate) use robot::unit_f64;
pub use robot::{Placement, RobotPart};
pub(crate) use scene::{CLEAR_OF_CONTACT, SelfDistances};
pub use scene::{Clearance, Collision, CollisionScene};
