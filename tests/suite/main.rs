//! The amc integration test suite: one binary, one module per area.

mod actuation;
mod cli;
mod dynamics;
mod ik;
mod kinematics;
mod planning;
mod retime;
mod toppra;
mod urdf;
