//! Building a checked mission: lowering it into the staged plan graph, executing the graph with the
//! runtime, and turning the runtime's typed failures and findings into diagnostics that point into the
//! mission file. Pure: the caller provides the artifact cache and receives the bag's bytes.

use amc_runtime::base::model::Mission;
use amc_runtime::pipeline::executor::{self, ArtifactCache, ExecError, ExecOptions, Execution, Progress};
use amc_runtime::pipeline::graph::{PlanGraph, StageKind};
use amc_runtime::pipeline::{self, Artifact, BagFiles, Metrics, Pipeline, PipelineOptions, report};
use amc_runtime::stages::planning::PlanOptions;

use crate::codes;
use crate::diagnostics::Diagnostic;
use crate::spans::CheckedMission;

/// The checked mission lowered for the runtime: the model (with the command line's overrides applied)
/// and its plan graph.
#[derive(Debug, Clone, PartialEq)]
pub struct Lowered {
    pub mission: Mission,
    pub graph: PlanGraph,
}

/// Lowers a checked mission into the standard plan graph (see [`pipeline::standard_graph`]); `seed`
/// overrides the mission's planner seed.
pub fn lower(checked: &CheckedMission, seed: Option<u64>) -> Result<Lowered, Box<Diagnostic>> {
    let mut mission = checked.mission.clone();
    if let Some(seed) = seed {
        mission.planner.seed = seed;
    }
    let graph = pipeline::standard_graph(&mission).map_err(|e| {
        Box::new(
            Diagnostic::error(&codes::io::INTERNAL, format!("the plan graph could not be built: {e}"))
                .at(checked.spans.mission.name, "in this mission"),
        )
    })?;
    Ok(Lowered { mission, graph })
}

/// How to build.
pub struct BuildOptions<'a> {
    /// Overrides the mission's planner seed.
    pub seed: Option<u64>,
    /// `None` builds everything afresh (`--no-cache`).
    pub cache: Option<&'a dyn ArtifactCache>,
    pub progress: &'a dyn Progress,
    /// Mixed into every cache key: the identity of this amc build.
    pub salt: &'a [u8],
    /// The bag directory's name (recorded in its `metadata.yaml`).
    pub bag_name: String,
}

/// A successful build.
pub struct Built {
    pub lowered: Lowered,
    pub execution: Execution<Artifact, Metrics>,
    pub summary: report::BuildSummary,
    /// Findings that do not stop the build (constraint margins lost in flight, joint limits the
    /// compensation exceeds, non-reproducible planning).
    pub warnings: Vec<Diagnostic>,
}

impl Built {
    /// The artifact of the first stage of `kind`.
    pub fn artifact(&self, kind: &StageKind) -> Option<&Artifact> {
        self.lowered.graph.find(kind).and_then(|n| self.execution.artifact(n.id))
    }

    /// The bag the emit stage produced.
    pub fn bag(&self) -> Option<&BagFiles> {
        match self.artifact(&StageKind::Emit) {
            Some(Artifact::Bag(bag)) => Some(bag),
            _ => None,
        }
    }
}

/// Lowers and executes `checked`; on failure, the diagnostics say which stage failed and point at the
/// mission item at fault.
pub fn build(checked: &CheckedMission, options: &BuildOptions<'_>) -> Result<Built, Vec<Diagnostic>> {
    let lowered = lower(checked, options.seed).map_err(|d| vec![*d])?;
    let runner = Pipeline::new(
        &lowered.mission,
        PipelineOptions { bag_name: options.bag_name.clone(), plan: PlanOptions::default() },
    );
    let exec_options = ExecOptions { cache: options.cache, progress: options.progress, salt: options.salt };
    let execution = match executor::execute(&lowered.graph, &runner, &exec_options) {
        Ok(execution) => execution,
        Err(ExecError::Stage { id, error, .. }) => {
            let stage = lowered.graph.node(id).map(|n| n.kind);
            return Err(vec![crate::diagnose::failure(checked, &lowered.mission, stage, &error)]);
        }
        Err(e @ ExecError::Serialize { .. }) => {
            return Err(vec![
                Diagnostic::error(&codes::io::INTERNAL, e.to_string())
                    .at(checked.spans.mission.name, "building this mission"),
            ]);
        }
    };
    let summary = report::summarize(&lowered.mission, &lowered.graph, &execution);
    let mut warnings = crate::diagnose::findings(checked, &lowered, &execution);
    warnings.extend(crate::diagnose::waypoint_pointing(checked, &summary));
    Ok(Built { lowered, execution, summary, warnings })
}
