//! The amc integration test suite: one binary, one module per area.

mod cli;
mod kinematics;
mod planning;
