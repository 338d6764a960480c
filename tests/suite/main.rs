//! The amc integration test suite: one binary, one module per area.

mod cli;
mod ik;
mod kinematics;
