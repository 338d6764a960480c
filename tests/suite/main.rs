//! The amc integration test suite: one binary, one module per area.

mod bag;
mod cli;
mod kinematics;
mod plot;
mod ros2;
