//! The stage inputs: for every stage kind, the one struct that holds what the stage reads of the
//! mission and of the run's options, built from the mission in one place ([`StageInput::of`]). A stage
//! runs on its input and its upstream artifacts alone ([`StageInput::run`] has no mission in reach), and
//! its cache key is the input's serialisation ([`StageInput::key`]): a field a stage reads is a field
//! of its key, or the stage does not compile.
//!
//! A value derived from the mission once and shared by several stages (the collision scene, the
//! compiled task constraints) travels as a [`Built`]: it serialises as the sources it was built from.
//! A new stage adds a [`StageKind`] variant, an input struct (`#[derive(Serialize)]`, borrowing the
//! mission's parts or holding values derived from them), a [`StageInput`] variant built in
//! [`StageInput::of`], and its arm in [`StageInput::run`].

use serde::Serialize;

use crate::base::math::ARM;
use crate::base::model::{
    Aabb, CompensationSettings, Constraint, ControlLimits, Obstacle, Robot, SimulationSettings,
    TrajectorySettings, World,
};
use crate::collision::CollisionScene;
use crate::pipeline::graph::{StageKind, StageNode};
use crate::stages::planning::{self, PairRoute, PairTask, PlanOptions, StraightPair, TaskConstraints};

use super::{
    Artifact, Metrics, Pipeline, PipelineError, final_execution, find_compensated, find_executed, find_path,
    find_repaired, find_trajectory, missing,
};

/// A value built from `S` (a part of the mission) and shared by the stages that read it; it serialises
/// as `S`, so a key holding it holds everything it was built from. Only this module makes one, from
/// exactly the sources it names.
pub struct Built<'a, S, T> {
    source: S,
    value: &'a T,
}

impl<'a, S, T> Built<'a, S, T> {
    pub fn get(&self) -> &'a T {
        self.value
    }

    pub fn source(&self) -> &S {
        &self.source
    }
}

impl<S: Serialize, T> Serialize for Built<'_, S, T> {
    fn serialize<Z: serde::Serializer>(&self, serializer: Z) -> Result<Z::Ok, Z::Error> {
        self.source.serialize(serializer)
    }
}

/// The collision scene of the robot in the world ([`CollisionScene::new`]).
pub type SceneInput<'a> = Built<'a, (&'a Robot, &'a World), CollisionScene>;

/// The task constraints compiled for a mission of so many waypoints whose robot has an arm or not
/// ([`TaskConstraints::compile`]).
pub type ConstraintsInput<'a> = Built<'a, (&'a [Constraint], usize, bool), TaskConstraints>;

/// A waypoint pair whose straight segment is valid ([`planning::route_pair`], decided anew on every
/// run from the whole scene): its path is its two waypoints, whatever the obstacles are, so moving an
/// obstacle re-plans only the pairs it blocks (or blocked).
#[derive(Serialize)]
pub struct StraightInput<'a> {
    pub index: usize,
    pub start: &'a [f64],
    pub goal: &'a [f64],
    /// The mission's planner seed (the statistics record the pair's).
    pub seed: u64,
    pub straight: StraightPair,
}

/// A waypoint pair the planner searches.
#[derive(Serialize)]
pub struct SearchInput<'a> {
    pub task: PairTask<'a>,
    pub scene: SceneInput<'a>,
    pub constraints: ConstraintsInput<'a>,
    pub options: &'a PlanOptions,
}

/// The join of the pairs' paths.
#[derive(Serialize)]
pub struct JoinInput {
    /// The mission's waypoint count (one segment per pair is expected).
    pub waypoints: usize,
}

/// The timing stage ([`super::timing`]).
#[derive(Serialize)]
pub struct TimingInput<'a> {
    pub limits: &'a ControlLimits,
    pub trajectory: &'a TrajectorySettings,
    /// Total mass of the body and the arm's links (kg).
    pub mass: f64,
    pub rotor_count: usize,
    /// A rotor's maximum thrust (N).
    pub max_rotor_thrust: f64,
    /// Every arm joint's position limits (rad or m); empty without an arm.
    pub joint_positions: Vec<[f64; 2]>,
}

impl<'a> TimingInput<'a> {
    pub fn of(m: &'a crate::base::model::Mission) -> TimingInput<'a> {
        let arm = m.robot.arm.as_ref();
        TimingInput {
            limits: &m.limits,
            trajectory: &m.trajectory,
            mass: m.robot.uav.mass + arm.map_or(0.0, |a| a.links.iter().map(|l| l.mass).sum()),
            rotor_count: m.robot.uav.rotors.config.rotor_count(),
            max_rotor_thrust: m.robot.uav.rotors.max_thrust,
            joint_positions: arm.map_or_else(Vec::new, |a| a.joints.iter().map(|j| j.position).collect()),
        }
    }
}

/// The simulation of the plan as planned.
#[derive(Serialize)]
pub struct SimInput<'a> {
    pub robot: &'a Robot,
    pub simulation: &'a SimulationSettings,
    /// `limits { max_tilt }` (rad): the position controller's tilt cap.
    pub max_tilt: f64,
}

impl SimInput<'_> {
    pub fn simulator(&self) -> Result<crate::stages::sim::Simulator, PipelineError> {
        Ok(crate::stages::sim::Simulator::new(self.robot, self.simulation, self.max_tilt)?)
    }
}

/// The compensation (re-simulating with the simulation's settings).
#[derive(Serialize)]
pub struct CompensateInput<'a> {
    pub sim: SimInput<'a>,
    pub compensation: &'a CompensationSettings,
}

/// One iteration of the repair loop ([`super::repair`]): the timing, simulation and compensation it
/// runs again, its place in the loop and the loop's length (the last iteration fails the build on what
/// it cannot repair).
#[derive(Serialize)]
pub struct RepairInput<'a> {
    pub timing: TimingInput<'a>,
    pub compensate: CompensateInput<'a>,
    pub iteration: usize,
    pub iterations: usize,
}

/// The verification of the flown trajectory.
#[derive(Serialize)]
pub struct VerifyInput<'a> {
    pub scene: SceneInput<'a>,
    pub constraints: ConstraintsInput<'a>,
}

impl VerifyInput<'_> {
    pub fn robot(&self) -> &Robot {
        self.scene.source().0
    }
}

/// The bag.
#[derive(Serialize)]
pub struct EmitInput<'a> {
    pub robot: &'a Robot,
    /// The world's bounds (a body-height constraint is drawn across them) and obstacles.
    pub bounds: &'a Aabb,
    pub obstacles: &'a [Obstacle],
    pub constraints: &'a [Constraint],
    pub topic_prefix: &'a str,
    pub bag_name: &'a str,
}

/// The input of one stage.
#[derive(Serialize)]
pub enum StageInput<'a> {
    Straight(StraightInput<'a>),
    Search(SearchInput<'a>),
    Join(JoinInput),
    Timing(TimingInput<'a>),
    Simulate(SimInput<'a>),
    Compensate(CompensateInput<'a>),
    Repair(RepairInput<'a>),
    Verify(VerifyInput<'a>),
    Emit(EmitInput<'a>),
}

impl<'p> Pipeline<'p> {
    /// The collision scene, built once and shared by every stage that reads it.
    fn scene_input(&self) -> Result<SceneInput<'_>, PipelineError> {
        let m = self.mission;
        let source = (&m.robot, &m.world);
        let scene = self
            .scene
            .get_or_init(|| CollisionScene::new(source.0, source.1))
            .as_ref()
            .map_err(|e| PipelineError::Scene(e.clone()))?;
        Ok(Built { source, value: scene })
    }

    fn constraints_input(&self) -> Result<ConstraintsInput<'_>, PipelineError> {
        let m = self.mission;
        let source = (m.constraints.as_slice(), m.waypoints.len(), m.robot.arm.is_some());
        let constraints = self
            .constraints
            .get_or_init(|| TaskConstraints::compile(source.0, source.1, source.2))
            .as_ref()
            .map_err(|e| PipelineError::Constraint(e.clone()))?;
        Ok(Built { source, value: constraints })
    }
}

impl<'a> StageInput<'a> {
    /// The input of `node`: the one place where a stage's view of the mission is made.
    pub fn of(p: &'a Pipeline<'_>, node: &StageNode) -> Result<StageInput<'a>, PipelineError> {
        let m = p.mission;
        Ok(match node.kind {
            StageKind::PlanSegment { from, .. } => {
                let task = PairTask::of(m, from.0).ok_or_else(|| PipelineError::Internal {
                    message: format!("no waypoint pair {}", from.0),
                })?;
                let (scene, constraints) = (p.scene_input()?, p.constraints_input()?);
                let options = &p.options.plan;
                match planning::route_pair(&task, &m.robot, scene.get(), constraints.get(), options)? {
                    PairRoute::Straight(straight) => StageInput::Straight(StraightInput {
                        index: task.index,
                        start: task.start,
                        goal: task.goal,
                        seed: task.settings.seed,
                        straight,
                    }),
                    PairRoute::Search => {
                        StageInput::Search(SearchInput { task, scene, constraints, options })
                    }
                }
            }
            StageKind::JoinPath => StageInput::Join(JoinInput { waypoints: m.waypoints.len() }),
            StageKind::TimeParameterize => StageInput::Timing(TimingInput::of(m)),
            StageKind::Simulate => StageInput::Simulate(SimInput {
                robot: &m.robot,
                simulation: &m.simulation,
                max_tilt: m.limits.max_tilt,
            }),
            StageKind::Compensate => StageInput::Compensate(CompensateInput {
                sim: SimInput { robot: &m.robot, simulation: &m.simulation, max_tilt: m.limits.max_tilt },
                compensation: &m.compensation,
            }),
            StageKind::Repair { iteration } => StageInput::Repair(RepairInput {
                timing: TimingInput::of(m),
                compensate: CompensateInput {
                    sim: SimInput { robot: &m.robot, simulation: &m.simulation, max_tilt: m.limits.max_tilt },
                    compensation: &m.compensation,
                },
                iteration: iteration as usize,
                iterations: m.compensation.repair_iterations,
            }),
            StageKind::Verify => StageInput::Verify(VerifyInput {
                scene: p.scene_input()?,
                constraints: p.constraints_input()?,
            }),
            StageKind::Emit => StageInput::Emit(EmitInput {
                robot: &m.robot,
                bounds: &m.world.bounds,
                obstacles: &m.world.obstacles,
                constraints: &m.constraints,
                topic_prefix: &m.emit.topic_prefix,
                bag_name: &p.options.bag_name,
            }),
        })
    }

    /// The stage's cache key material: its input's bytes.
    pub fn key(&self) -> Result<Vec<u8>, PipelineError> {
        postcard::to_stdvec(self).map_err(|e| PipelineError::Internal { message: e.to_string() })
    }

    /// Runs the stage on its input and the artifacts of the stages before it.
    pub fn run(
        &self,
        node: &StageNode,
        inputs: &[&Artifact],
        progress: &(dyn Fn(f64) + Sync),
    ) -> Result<(Artifact, Metrics), PipelineError> {
        match self {
            StageInput::Straight(input) => Ok(super::plan::run_straight(input)),
            StageInput::Search(input) => super::plan::run_search(input),
            StageInput::Join(input) => {
                let segments = inputs
                    .iter()
                    .filter_map(|a| match a {
                        Artifact::Segment(s) => Some((s.points.clone(), s.stats.clone())),
                        _ => None,
                    })
                    .collect::<Vec<_>>();
                if segments.len() + 1 != input.waypoints {
                    return Err(missing(node, "segment paths"));
                }
                Ok((Artifact::Path(planning::join_segments(segments)), Metrics::default()))
            }
            StageInput::Timing(input) => {
                let path = find_path(inputs).ok_or_else(|| missing(node, "path"))?;
                let (trajectory, solve_ms) =
                    super::timing::run(input, path, &[], input.trajectory.smoothing)?;
                Ok((
                    Artifact::Trajectory(trajectory),
                    Metrics { solve_ms: Some(solve_ms), ..Metrics::default() },
                ))
            }
            StageInput::Simulate(input) => {
                let trajectory = find_trajectory(inputs).ok_or_else(|| missing(node, "trajectory"))?;
                let executed = input.simulator()?.run(&trajectory.samples, None, progress)?;
                Ok((Artifact::Executed(executed), Metrics::default()))
            }
            StageInput::Compensate(input) => {
                let trajectory = find_trajectory(inputs).ok_or_else(|| missing(node, "trajectory"))?;
                let executed = find_executed(inputs).ok_or_else(|| missing(node, "executed trajectory"))?;
                let outcome = super::compensate_stage(input, trajectory, executed, progress)?;
                Ok((Artifact::Compensated(Box::new(outcome)), Metrics::default()))
            }
            StageInput::Repair(input) => {
                let path = find_path(inputs).ok_or_else(|| missing(node, "path"))?;
                let original = inputs
                    .iter()
                    .find_map(|a| if let Artifact::Trajectory(t) = a { Some(t) } else { None })
                    .ok_or_else(|| missing(node, "trajectory"))?;
                let repaired = find_repaired(inputs);
                let latest = super::repair::Latest {
                    trajectory: find_trajectory(inputs).ok_or_else(|| missing(node, "trajectory"))?,
                    compensated: find_compensated(inputs)
                        .ok_or_else(|| missing(node, "compensated trajectory"))?,
                    stretches: repaired.map_or(&[], |r| r.stretches.as_slice()),
                    smoothing: repaired.map_or(input.timing.trajectory.smoothing, |r| r.smoothing),
                    original_duration: original.duration(),
                };
                let outcome = super::repair::run(input, path, latest, progress)?;
                Ok((Artifact::Repaired(Box::new(outcome)), Metrics::default()))
            }
            StageInput::Verify(input) => {
                let trajectory = find_trajectory(inputs).ok_or_else(|| missing(node, "trajectory"))?;
                let final_run =
                    final_execution(inputs).ok_or_else(|| missing(node, "executed trajectory"))?;
                let dof = input.robot().arm_dof();
                let arm_q: Vec<Vec<f64>> = match find_compensated(inputs) {
                    Some(c) if c.compensated.arm.len() == trajectory.samples.len() => {
                        c.compensated.arm.q.clone()
                    }
                    _ => trajectory.samples.q.iter().map(|q| q[ARM..ARM + dof].to_vec()).collect(),
                };
                let report = super::verify::verify(input, trajectory, final_run, &arm_q)?;
                Ok((Artifact::Verification(report), Metrics::default()))
            }
            StageInput::Emit(input) => {
                Ok((Artifact::Bag(super::bag::run(input, inputs)?), Metrics::default()))
            }
        }
    }
}
