//! Model-in-the-loop simulation of the aerial manipulator (paper Sec. III-C1): the planned trajectory is
//! flown through the coupled UAV + arm dynamics under a position and attitude controller, to learn the
//! roll and pitch the planner ignored.

pub mod controller;
