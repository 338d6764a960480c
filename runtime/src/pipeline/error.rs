//! Why a pipeline stage failed: one variant per phase, each carrying the typed error of that phase so
//! the compiler can turn it into a diagnostic pointing at the mission item at fault.

use crate::body::kinematics::KinematicsError;
use crate::body::urdf::UrdfError;
use crate::collision::CollisionError;
use crate::output::emit::EmitError;
use crate::stages::compensation::CompensationError;
use crate::stages::planning::{ConstraintError, PlanError};
use crate::stages::sim::SimError;
use amc_toppra::ToppraError;

use super::verify::VerificationFailure;

#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    #[error("building the collision scene failed: {0}")]
    Scene(CollisionError),
    #[error("the mission's constraints are unusable: {0}")]
    Constraint(#[from] ConstraintError),
    #[error(transparent)]
    Plan(#[from] PlanError),
    #[error("time parameterisation failed: {0}")]
    Toppra(#[from] ToppraError),
    #[error("simulation failed: {0}")]
    Sim(#[from] SimError),
    #[error("compensation failed: {0}")]
    Compensation(#[from] CompensationError),
    #[error("verification of the final trajectory failed: {0}")]
    Verification(Box<VerificationFailure>),
    #[error("the repair loop failed: {0}")]
    Repair(Box<super::repair::RepairFailure>),
    #[error("writing the bag failed: {0}")]
    Emit(#[from] EmitError),
    #[error("the robot description failed: {0}")]
    Urdf(#[from] UrdfError),
    #[error(transparent)]
    Kinematics(#[from] KinematicsError),
    #[error("stage `{stage}` is missing its input {what}")]
    MissingInput { stage: String, what: &'static str },
    #[error("internal error: {message}")]
    Internal { message: String },
}

impl From<CollisionError> for PipelineError {
    fn from(e: CollisionError) -> Self {
        PipelineError::Scene(e)
    }
}
