//! The amc integration test suite: one binary, one module per area.

mod actuation;
mod cli;
mod dynamics;
mod ik;
mod kinematics;
mod retime;
mod sim;
mod toppra;
mod urdf;
