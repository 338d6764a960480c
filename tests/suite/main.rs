//! The amc integration test suite: one binary, one module per area.

mod actuation;
mod bag;
mod cli;
mod dynamics;
mod ik;
mod kinematics;
mod pipeline;
mod planning;
mod plot;
mod retime;
mod ros2;
mod sim;
mod toppra;
mod urdf;
