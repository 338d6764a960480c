//! The runtime's top layer: the plan graph ([`graph`]), its executor ([`executor`]), and the standard
//! pipeline: what each stage of the plan graph computes, from the mission and the artifacts of the
//! stages before it (paper Fig. 3: path planning → trajectory planning → simulation → compensation,
//! then verification and emit).
//!
//! [`Pipeline`] implements [`StageRunner`]: the [`executor`] calls it for every node of a
//! [`graph::PlanGraph`]. Artifacts ([`Artifact`]) are deterministic functions of the mission and
//! their inputs; what is not (timings, whether a wall-clock cap bound) travels as [`Metrics`], which the
//! cache stores but never hashes.

pub mod bag;
mod error;
pub mod executor;
pub mod figures;
pub mod graph;
mod inputs;
mod plan;
pub mod repair;
pub mod report;
mod timing;
pub mod verify;

use std::sync::OnceLock;

use serde::{Deserialize, Serialize};

use crate::base::math::ARM;
use crate::base::model::{Mission, WaypointId};
use crate::collision::{CollisionError, CollisionScene};
use crate::pipeline::executor::{StageRunner, StreamProgress, Streamed};
use crate::pipeline::graph::{ArtifactKind, GraphError, PlanGraph, StageId, StageKind, StageNode};
use crate::stages::compensation::CompensationOutcome;
use crate::stages::planning::{PairStats, PlanOptions, PlannedPath, TaskConstraints};
use crate::stages::sim::SimulatedTrajectory;
use inputs::StageInput;

pub use error::PipelineError;
pub use timing::{LIMIT_TOLERANCE, THRUST_RESERVE, TimedTrajectory, time_path, toppra_key};
pub use verify::VerificationReport;

/// The files of a rosbag2 directory: its name, `metadata.yaml` and the MCAP file.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct BagFiles {
    pub directory_name: String,
    pub metadata_yaml: String,
    pub mcap_file_name: String,
    /// Serialised as one byte string (the same postcard encoding as a sequence of bytes, written at once).
    #[serde(with = "serde_bytes")]
    pub mcap: Vec<u8>,
}

impl BagFiles {
    /// `(file name, bytes)` of each file in the directory.
    pub fn files(&self) -> [(&str, &[u8]); 2] {
        [
            ("metadata.yaml", self.metadata_yaml.as_bytes()),
            (self.mcap_file_name.as_str(), self.mcap.as_slice()),
        ]
    }
}

/// One waypoint pair's path (start and goal waypoints inclusive) with its deterministic statistics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SegmentPath {
    pub points: Vec<Vec<f64>>,
    /// The pair's statistics with the wall-clock fields zeroed (they are in [`Metrics::pair`]).
    pub stats: PairStats,
}

/// The artifact of every stage kind.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Artifact {
    Segment(SegmentPath),
    Path(PlannedPath),
    Trajectory(TimedTrajectory),
    /// The simulation of the plan as planned (the uncompensated executed trajectory).
    Executed(SimulatedTrajectory),
    Compensated(Box<CompensationOutcome>),
    /// One iteration of the repair loop.
    Repaired(Box<repair::RepairOutcome>),
    Verification(VerificationReport),
    Bag(BagFiles),
}

impl Artifact {
    /// The artifact kind of the edge this artifact travels on.
    pub fn kind(&self) -> ArtifactKind {
        match self {
            Artifact::Segment(_) => ArtifactKind::SegmentPath,
            Artifact::Path(_) => ArtifactKind::Path,
            Artifact::Trajectory(_) => ArtifactKind::Trajectory,
            Artifact::Executed(_) => ArtifactKind::ExecutedTrajectory,
            Artifact::Compensated(_) => ArtifactKind::CompensatedTrajectory,
            Artifact::Repaired(_) => ArtifactKind::RepairedFlight,
            Artifact::Verification(_) => ArtifactKind::VerificationReport,
            Artifact::Bag(_) => ArtifactKind::Bag,
        }
    }
}

/// Wall-clock measurements of a planning stage.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct PairTiming {
    pub first_solution_ms: Option<f64>,
    pub elapsed_ms: f64,
    /// The wall-clock cap ended the search before the iteration budget: the result may differ between
    /// runs.
    pub time_capped: bool,
}

/// What a stage measured about its own run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Metrics {
    pub pair: Option<PairTiming>,
    /// In-process time of the TOPP-RA solve (ms).
    pub solve_ms: Option<f64>,
}

/// Options of a pipeline run that are not part of the mission.
#[derive(Debug, Clone, PartialEq)]
pub struct PipelineOptions {
    /// Name of the bag directory (the bag's `metadata.yaml` names it).
    pub bag_name: String,
    pub plan: PlanOptions,
}

/// The stage implementations for one mission.
pub struct Pipeline<'m> {
    mission: &'m Mission,
    options: PipelineOptions,
    scene: OnceLock<Result<CollisionScene, CollisionError>>,
    constraints: OnceLock<Result<TaskConstraints, crate::stages::planning::ConstraintError>>,
}

impl<'m> Pipeline<'m> {
    pub fn new(mission: &'m Mission, options: PipelineOptions) -> Pipeline<'m> {
        Pipeline { mission, options, scene: OnceLock::new(), constraints: OnceLock::new() }
    }

    pub fn mission(&self) -> &Mission {
        self.mission
    }
}

impl StageRunner for Pipeline<'_> {
    type Artifact = Artifact;
    type Metrics = Metrics;
    type Error = PipelineError;

    fn artifact_kind(&self, artifact: &Artifact) -> Option<ArtifactKind> {
        Some(artifact.kind())
    }

    /// The bytes of the stage's input ([`inputs`]): exactly what it reads of the mission.
    fn fingerprint(&self, node: &StageNode) -> Result<Vec<u8>, PipelineError> {
        StageInput::of(self, node)?.key()
    }

    fn run(
        &self,
        node: &StageNode,
        inputs: &[&Artifact],
        progress: &(dyn Fn(f64) + Sync),
    ) -> Result<(Artifact, Metrics), PipelineError> {
        let started = std::time::Instant::now();
        let input = StageInput::of(self, node)?;
        let (artifact, mut metrics) = input.run(node, inputs, progress)?;
        // A pair's time includes the checks that chose its route (a straight pair's is theirs alone).
        if let Some(pair) = metrics.pair.as_mut() {
            pair.elapsed_ms = started.elapsed().as_secs_f64() * 1e3;
            if matches!(input, StageInput::Straight(_)) {
                pair.first_solution_ms = Some(pair.elapsed_ms);
            }
        }
        Ok((artifact, metrics))
    }

    /// The compensation streams from the simulation of the plan: its first iteration trails it
    /// ([`crate::stages::compensation::simulate_and_compensate`]).
    fn streams(&self, producer: &StageNode, consumer: &StageNode) -> bool {
        let m = self.mission;
        matches!((producer.kind, consumer.kind), (StageKind::Simulate, StageKind::Compensate))
            && m.robot.arm.is_some()
            && m.compensation.enabled
    }

    fn run_streamed(
        &self,
        producer: &StageNode,
        producer_inputs: &[&Artifact],
        consumer: &StageNode,
        consumer_inputs: &[&Artifact],
        progress: &StreamProgress<'_>,
    ) -> Streamed<Artifact, Metrics, PipelineError> {
        use crate::stages::compensation::SimulateAndCompensateError as E;
        let (sim, compensate) = match (StageInput::of(self, producer), StageInput::of(self, consumer)) {
            (Ok(StageInput::Simulate(sim)), Ok(StageInput::Compensate(compensate))) => (sim, compensate),
            (Err(e), _) => return Streamed { producer: Err(e), consumer: None },
            (_, Err(e)) => return Streamed { producer: Err(e), consumer: None },
            _ => {
                return Streamed {
                    producer: Err(missing(producer, "a simulation streaming into compensation")),
                    consumer: None,
                };
            }
        };
        let Some(trajectory) = find_trajectory(producer_inputs).or_else(|| find_trajectory(consumer_inputs))
        else {
            return Streamed { producer: Err(missing(producer, "trajectory")), consumer: None };
        };
        let mut simulator = match sim.simulator() {
            Ok(s) => s,
            Err(e) => return Streamed { producer: Err(e), consumer: None },
        };
        // A run reports 1.0 when it has recorded its last sample: the simulation stage ends there.
        let simulation_progress = |f: f64| {
            (progress.producer)(f);
            if f >= 1.0 {
                (progress.producer_done)();
            }
        };
        let result = crate::stages::compensation::simulate_and_compensate(
            &mut simulator,
            compensate.sim.robot,
            compensate.compensation,
            &trajectory.samples,
            &simulation_progress,
            progress.consumer,
        );
        match result {
            Ok((flown, outcome)) => Streamed {
                producer: Ok((Artifact::Executed(flown), Metrics::default())),
                consumer: Some(Ok((Artifact::Compensated(Box::new(outcome)), Metrics::default()))),
            },
            Err(E::Simulation(e)) => Streamed { producer: Err(e.into()), consumer: None },
            Err(E::Compensation(flown, e)) => Streamed {
                producer: Ok((Artifact::Executed(*flown), Metrics::default())),
                consumer: Some(Err(e.into())),
            },
        }
    }
}

/// The standard plan graph of a mission: one planning stage per waypoint pair, the join, time
/// parameterisation, simulation, compensation (only for a robot with an arm and compensation enabled),
/// then verification and emit, independent of each other.
pub fn standard_graph(mission: &Mission) -> Result<PlanGraph, GraphError> {
    let mut nodes: Vec<StageNode> = Vec::new();
    let mut add = |kind: StageKind, name: String, inputs: Vec<StageId>, output: ArtifactKind| -> StageId {
        let id = StageId(nodes.len());
        nodes.push(StageNode { id, kind, name, inputs, output });
        id
    };
    let names: Vec<&str> = mission.waypoints.iter().map(|w| w.name.as_str()).collect();
    let mut segments = Vec::new();
    for i in 0..mission.waypoints.len().saturating_sub(1) {
        let kind = StageKind::PlanSegment { from: WaypointId(i), to: WaypointId(i + 1) };
        segments.push(add(
            kind,
            format!("plan {}→{}", names[i], names[i + 1]),
            vec![],
            ArtifactKind::SegmentPath,
        ));
    }
    let join = add(StageKind::JoinPath, "join path".into(), segments, ArtifactKind::Path);
    let timed =
        add(StageKind::TimeParameterize, "time-parameterize".into(), vec![join], ArtifactKind::Trajectory);
    let sim = add(StageKind::Simulate, "simulate".into(), vec![timed], ArtifactKind::ExecutedTrajectory);
    let flown = if mission.robot.arm.is_some() && mission.compensation.enabled {
        Some(add(
            StageKind::Compensate,
            "compensate".into(),
            vec![timed, sim],
            ArtifactKind::CompensatedTrajectory,
        ))
    } else {
        None
    };
    // The repair loop's iterations, each reading the latest flight (the compensation's or the last
    // repaired one: `find_trajectory` and the others take a repaired flight over the stages before it).
    let mut repairs: Vec<StageId> = Vec::new();
    if let Some(compensated) = flown {
        for iteration in 1..=mission.compensation.repair_iterations {
            let mut inputs = vec![join, timed, sim, compensated];
            inputs.extend(&repairs);
            repairs.push(add(
                StageKind::Repair { iteration: iteration as u32 },
                format!("repair {iteration}"),
                inputs,
                ArtifactKind::RepairedFlight,
            ));
        }
    }
    let mut verify_inputs = vec![timed, flown.unwrap_or(sim)];
    verify_inputs.extend(&repairs);
    add(StageKind::Verify, "verify".into(), verify_inputs, ArtifactKind::VerificationReport);
    // Emit reads nothing of the verification, so the two run side by side; a bag leaves the build only
    // when every stage, verification included, succeeded.
    let mut emit_inputs = vec![join, timed, sim];
    emit_inputs.extend(flown);
    emit_inputs.extend(&repairs);
    add(StageKind::Emit, "emit".into(), emit_inputs, ArtifactKind::Bag);
    PlanGraph::new(nodes)
}

fn missing(node: &StageNode, what: &'static str) -> PipelineError {
    PipelineError::MissingInput { stage: node.name.clone(), what }
}

pub(crate) fn find_path<'a>(inputs: &[&'a Artifact]) -> Option<&'a PlannedPath> {
    inputs.iter().find_map(|a| if let Artifact::Path(p) = a { Some(p) } else { None })
}

/// The flight of the last repair iteration of an execution of `graph` that made one (`None`: the loop
/// changed nothing, or did not run).
pub fn repaired_flight<'a>(
    graph: &PlanGraph,
    execution: &'a executor::Execution<Artifact, Metrics>,
) -> Option<&'a repair::RepairedFlight> {
    let artifacts: Vec<&Artifact> = graph
        .nodes()
        .iter()
        .filter(|n| matches!(n.kind, StageKind::Repair { .. }))
        .filter_map(|n| execution.artifact(n.id))
        .collect();
    find_repaired(&artifacts)
}

/// What every repair iteration of an execution of `graph` did, in order (iterations with nothing to
/// repair left out).
pub fn repair_iterations(
    graph: &PlanGraph,
    execution: &executor::Execution<Artifact, Metrics>,
) -> Vec<repair::RepairIteration> {
    graph
        .nodes()
        .iter()
        .filter_map(|n| match execution.artifact(n.id) {
            Some(Artifact::Repaired(r)) => r.report.clone(),
            _ => None,
        })
        .collect()
}

/// The flight of the last repair iteration among `inputs` that made one.
pub(crate) fn find_repaired<'a>(inputs: &[&'a Artifact]) -> Option<&'a repair::RepairedFlight> {
    inputs.iter().rev().find_map(|a| if let Artifact::Repaired(r) = a { r.flight.as_ref() } else { None })
}

/// The trajectory to fly: the last repaired one, else the timing stage's.
pub(crate) fn find_trajectory<'a>(inputs: &[&'a Artifact]) -> Option<&'a TimedTrajectory> {
    find_repaired(inputs)
        .map(|r| &r.trajectory)
        .or_else(|| inputs.iter().find_map(|a| if let Artifact::Trajectory(t) = a { Some(t) } else { None }))
}

/// The simulation of the plan as planned: the last repaired flight's, else the simulation stage's.
pub(crate) fn find_executed<'a>(inputs: &[&'a Artifact]) -> Option<&'a SimulatedTrajectory> {
    find_repaired(inputs)
        .map(|r| &r.executed)
        .or_else(|| inputs.iter().find_map(|a| if let Artifact::Executed(e) = a { Some(e) } else { None }))
}

/// The compensation: the last repaired flight's, else the compensation stage's.
pub(crate) fn find_compensated<'a>(inputs: &[&'a Artifact]) -> Option<&'a CompensationOutcome> {
    find_repaired(inputs).map(|r| &r.compensated).or_else(|| {
        inputs.iter().find_map(|a| if let Artifact::Compensated(c) = a { Some(c.as_ref()) } else { None })
    })
}

/// The trajectory that will be flown: the compensated execution when there is one, else the
/// uncompensated.
pub(crate) fn final_execution<'a>(inputs: &[&'a Artifact]) -> Option<&'a SimulatedTrajectory> {
    find_compensated(inputs).map(|c| &c.executed).or_else(|| find_executed(inputs))
}

/// The compensation stage: iterated compensation for robots with an arm and compensation enabled; a
/// pass-through (the planned arm, the uncompensated execution) otherwise.
fn compensate_stage(
    input: &inputs::CompensateInput<'_>,
    trajectory: &TimedTrajectory,
    executed: &SimulatedTrajectory,
    progress: &(dyn Fn(f64) + Sync),
) -> Result<CompensationOutcome, PipelineError> {
    let planned = &trajectory.samples;
    let Some(arm) = input.sim.robot.arm.as_ref() else {
        return Ok(CompensationOutcome { executed: executed.clone(), ..CompensationOutcome::default() });
    };
    if !input.compensation.enabled {
        let errors = crate::stages::compensation::ee_position_errors(
            arm,
            planned,
            (0..executed.t.len()).filter_map(|k| executed.body_pose(k)),
            &executed.arm_q,
        )?;
        let stats = crate::stages::compensation::ErrorStats::of(&errors);
        return Ok(CompensationOutcome {
            compensated: crate::stages::compensation::CompensatedArm {
                arm: planned.columns(ARM..ARM + arm.dof()),
                ..Default::default()
            },
            executed: executed.clone(),
            uncompensated_error: stats,
            compensated_error: stats,
            uncompensated_errors: errors.clone(),
            compensated_errors: errors,
            ..CompensationOutcome::default()
        });
    }
    let mut simulator = input.sim.simulator()?;
    let outcome = crate::stages::compensation::compensate_iteratively(
        &mut simulator,
        input.sim.robot,
        input.compensation,
        planned,
        executed,
        progress,
    )?;
    // Joint velocity or acceleration limits exceeded by the compensation are reported with the outcome
    // (the compiler turns them into warnings naming the time and joint); positions are always within
    // their limits (the IK enforces them).
    Ok(outcome)
}
