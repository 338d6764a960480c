//! The amc integration test suite: one binary, one module per area.

mod cli;
mod kinematics;
mod lang_cli;
mod lang_constructs;
mod lang_corpus;
mod lang_fuzz;
mod lang_missions;
