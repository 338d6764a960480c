//! The amc integration test suite: one binary, one module per area.

mod cli;
mod dynamics;
mod ik;
mod kinematics;
mod sim;
