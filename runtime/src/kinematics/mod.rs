//! Kinematics of the aerial manipulator: DH joint transforms, forward kinematics of the arm and the full
//! chain `T_W_ee = T_W_B · T_B_L0 · T_L0_ee` (paper eq. 1).

pub mod chain;
pub mod dh;
mod error;

pub use chain::{ee_in_l0, ee_in_world, link_frames_in_l0};
pub use dh::row_transform;
pub use error::KinematicsError;
