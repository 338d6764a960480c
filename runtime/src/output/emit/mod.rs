//! Emitters: the mission's result as a rosbag2 (MCAP) bag, and the ROS 2 messages the publisher sends.
//!
//! Everything here is pure: functions return bytes and messages; the CLI writes files and talks to the
//! network. [`content::BagContent`] is the plain-data input the pipeline fills, [`content::build_bag`]
//! turns it into a [`rosbag2::Rosbag2`] (`metadata.yaml` text + one `.mcap` file), [`msgs`] holds the
//! ROS 2 message structs shared with the publisher, [`cdr`] their wire format, [`schema`] the schema
//! texts' parser and type hashes.

pub mod cdr;
pub mod content;
mod convert;
mod error;
mod markers;
pub mod msgs;
mod rosbag2;
mod schema;

pub use content::{
    ArmDescription, ArmSample, ArmTrajectoryKind, BagContent, BagOptions, BagSample, JointSample, TopicNames,
    UavReference, arm_trajectory_message, build_bag, link_frame_names, uav_trajectory_message,
};
pub use error::EmitError;
pub use markers::{ConstraintRegion, RegionRole};
pub use rosbag2::{Durability, GENERATOR, OfferedQos, Reliability, Rosbag2, Rosbag2Writer, generator_of};

/// The RIHS01 type hash of message type `M` (REP 2011: `RIHS01_` and the SHA-256 of its type
/// description's canonical JSON), as the bag's metadata records it and as ROS 2 Jazzy's rmw announces
/// it in each endpoint's discovery USER_DATA (`typehash=RIHS01_…;`).
pub fn type_hash_of<M: msgs::RosMessage>() -> Result<String, EmitError> {
    schema::type_hash(M::TYPE_NAME, M::SCHEMA)
        .map_err(|source| EmitError::Schema { type_name: M::TYPE_NAME, source })
}
