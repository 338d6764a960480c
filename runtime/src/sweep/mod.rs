//! Sweeps: the compiled trajectory flown N times through aircraft that differ from the planning model,
//! each trial with its own draw of the differences, and how often the mission's requirements hold
//! (issue 21; the paper's insertion-repeatability experiment, Sec. IV-A, in simulation).
//!
//! A trial flies **what the robot is sent**: the bag's UAV trajectory (the planned control-space
//! reference) with the compensated arm trajectory, and separately with the uncompensated (planned)
//! arm trajectory, as open-loop setpoints under the aircraft's own closed-loop controllers, through
//! the simulator with the trial's aircraft ([`flight`]: plant parameters, wind and turbulence, the
//! controller as flown, servos, estimation errors; [`spec`] lists them). Nothing is re-planned or
//! re-compensated. With every difference off ([`SweepSpec::default`]) a trial's flights are the
//! build's own simulations, sample for sample. The two flights of a trial go through the same drawn
//! aircraft in lockstep, their dynamics evaluated together in SIMD lanes
//! ([`crate::stages::sim::Simulator`]'s `fly_pair`); each is bit for bit the flight flown alone.
//!
//! A flight succeeds when every hard requirement holds over it, judged by the build's own verifier
//! ([`crate::pipeline::verify::verify_flight`]) on the flown body poses and the flown (servo) joint
//! positions: no collision with an obstacle, with itself or the world's bounds, the joints within
//! their position limits, every task-space constraint during its span; and the aircraft did not
//! diverge. Its end-effector error is measured against the plan at every sample (as the build's
//! report does). [`stats`] turns the trials into rates, intervals and percentiles.
//!
//! Entry points: [`Sweep::new`] prepares a sweep (once: the collision scene, the planned end
//! effector, the simulator); [`Sweep::run`] flies the trials of a [`Shard`] on the current rayon pool
//! (trial K's draws depend only on the seed and K, so the result does not depend on the threads);
//! [`Sweep::trial`] flies one trial alone, [`Sweep::fly`] returns its flown trajectories too.

pub mod bag;
pub mod draw;
pub mod dryden;
mod flight;
mod servo;
pub mod spec;
pub mod stats;

use std::sync::atomic::{AtomicU64, Ordering};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

pub use draw::{Nominal, TrialDraw, draw_trial};
pub use spec::{Dispersion, Param, SpecProblem, Spread, SweepSpec};
pub use stats::{
    FlightOutcome, FlightSummary, MergeError, Percentiles, Requirement, RequirementCheck, Shard,
    SweepPartial, SweepReport, SweepRequirements, TrialFailure, TrialRecord,
};

use crate::base::math::{DMat, Iso3, Vec3};
use crate::base::model::{AttitudeSource, Mission};
use crate::body::dynamics::{DynamicsError, FloatingBaseModel, GRAVITY};
use crate::body::kinematics;
use crate::collision::{Collision, CollisionScene};
use crate::pipeline::TimedTrajectory;
use crate::pipeline::verify::{FailureKind, FlownSamples, OnCollision, verify_flight};
use crate::stages::compensation::CompensationOutcome;
use crate::stages::planning::TaskConstraints;
use crate::stages::sim::{ArmFeed, SimError, Simulator, TrajectoryFeed};
use amc_toppra::SampledTrajectory;
use flight::{Airframe, AsFlown, Discard, FlownRecorder};

/// The compiled trajectory as the robot is sent it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompiledFlight {
    /// The control-space reference (x, y, z, ψ, q1..qM) at the sample rate: its first four columns are
    /// the bag's UAV trajectory, its arm columns the uncompensated arm trajectory.
    pub reference: SampledTrajectory,
    /// The compensated arm trajectory (M joints at the reference's times); `None` without an arm or
    /// without compensation.
    pub compensated_arm: Option<SampledTrajectory>,
    /// The waypoint pair of every sample.
    pub sample_pairs: Vec<usize>,
}

impl CompiledFlight {
    /// From the build's time-parameterised trajectory and its compensation (when it ran).
    pub fn new(trajectory: &TimedTrajectory, compensation: Option<&CompensationOutcome>) -> CompiledFlight {
        let n = trajectory.samples.len();
        CompiledFlight {
            reference: trajectory.samples.clone(),
            compensated_arm: compensation
                .map(|c| c.compensated.arm.clone())
                .filter(|a| a.len() == n && n > 0),
            sample_pairs: (0..n).map(|k| trajectory.pair_of_sample(k)).collect(),
        }
    }
}

/// Why a sweep could not run.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    #[error("the sweep's settings are unusable: {}", .0.iter().map(ToString::to_string).collect::<Vec<_>>().join("; "))]
    Spec(Vec<SpecProblem>),
    #[error("the compiled trajectory is unusable: {0}")]
    Flight(String),
    #[error("a sweep flies the model; the mission replays recorded attitude data")]
    RecordedAttitude,
    #[error("the simulator could not be set up: {0}")]
    Simulator(SimError),
    #[error("trial {trial} drew an aircraft the dynamics reject: {error}")]
    Plant { trial: u64, error: DynamicsError },
    #[error("trial {trial}: {message}")]
    Trial { trial: u64, message: String },
    #[error("the mission's world or constraints are unusable: {0}")]
    World(String),
}

/// One flight's samples as flown.
#[derive(Debug, Clone, PartialEq)]
pub struct FlownTrajectory {
    /// Sample times (s): the reference's, up to where the flight ended.
    pub t: Vec<f64>,
    /// `T_W_B` at every sample.
    pub body: Vec<Iso3>,
    /// The joints at every sample (rad or m).
    pub arm_q: Vec<Vec<f64>>,
    /// The end-effector position error against the plan at every sample (m; the body's without an
    /// arm).
    pub ee_errors: Vec<f64>,
}

/// One trial with its flights in full (to inspect or emit it).
#[derive(Debug, Clone, PartialEq)]
pub struct TrialFlights {
    pub draw: TrialDraw,
    pub record: TrialRecord,
    pub compensated: FlownTrajectory,
    pub uncompensated: Option<FlownTrajectory>,
}

/// What every thread of a sweep keeps from trial to trial.
#[derive(Clone)]
struct Worker {
    simulator: Simulator,
    recorder: FlownRecorder,
    /// The uncompensated flight's simulator and recorder: it flies in lockstep with the compensated
    /// one ([`Simulator::fly_pair`]).
    lane: Simulator,
    lane_recorder: FlownRecorder,
    errors: Vec<f64>,
}

/// A prepared sweep of one mission's compiled trajectory.
pub struct Sweep<'m> {
    mission: &'m Mission,
    flight: CompiledFlight,
    uncompensated_arm: SampledTrajectory,
    spec: SweepSpec,
    sweep_id: String,
    scene: CollisionScene,
    constraints: TaskConstraints,
    /// `ᵈp_W_ee` at every sample (the body's planned position without an arm).
    planned: Vec<Vec3>,
    /// Whether each sample lies on a constrained span.
    on_span: Vec<bool>,
    any_span: bool,
    simulator: Simulator,
    allocation: DMat,
    max_total_thrust: f64,
    /// The hover before the trajectory: the control-space reference and the planned arm, held at their
    /// first sample.
    hold: Option<(SampledTrajectory, SampledTrajectory)>,
}

impl<'m> Sweep<'m> {
    /// Prepares the sweep of `flight` (compiled from `mission`) under `spec`.
    pub fn new(
        mission: &'m Mission,
        flight: CompiledFlight,
        spec: SweepSpec,
    ) -> Result<Sweep<'m>, SweepError> {
        let problems = spec.problems();
        if !problems.is_empty() {
            return Err(SweepError::Spec(problems));
        }
        if matches!(mission.simulation.attitude_source, AttitudeSource::Recorded { .. }) {
            return Err(SweepError::RecordedAttitude);
        }
        let robot = &mission.robot;
        let m = robot.arm_dof();
        let reference = &flight.reference;
        let n = reference.len();
        reference.validate(4 + m).map_err(|e| SweepError::Flight(e.to_string()))?;
        if flight.sample_pairs.len() != n {
            return Err(SweepError::Flight(format!(
                "{} waypoint pairs for {n} samples",
                flight.sample_pairs.len()
            )));
        }
        if let Some(arm) = &flight.compensated_arm {
            arm.validate(m).map_err(|e| SweepError::Flight(format!("compensated arm: {e}")))?;
            if arm.t != reference.t {
                return Err(SweepError::Flight("the compensated arm has other sample times".into()));
            }
        }
        let simulator = Simulator::new(robot, &mission.simulation, mission.limits.max_tilt)
            .map_err(SweepError::Simulator)?;
        let scene =
            CollisionScene::new(robot, &mission.world).map_err(|e| SweepError::World(e.to_string()))?;
        let constraints = TaskConstraints::new(mission).map_err(|e| SweepError::World(e.to_string()))?;
        let planned = (0..n)
            .map(|k| match &robot.arm {
                Some(arm) => {
                    crate::stages::compensation::planned_ee(arm, reference, k).map(|p| p.translation.vector)
                }
                None => Ok(Vec3::new(reference.q[k][0], reference.q[k][1], reference.q[k][2])),
            })
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| SweepError::Flight(e.to_string()))?;
        let spanned = |pair: usize| {
            mission.constraints.iter().any(|c| c.span.is_some_and(|s| s.from.0 <= pair && pair < s.to.0))
        };
        let on_span: Vec<bool> = flight.sample_pairs.iter().map(|&p| spanned(p)).collect();
        let any_span = mission.constraints.iter().any(|c| c.span.is_some());
        let rotors = &robot.uav.rotors;
        let uncompensated_arm = reference.columns(4..4 + m);
        let h = simulator.step_length();
        let settle_steps = (spec.settle / h).round();
        let hold = (!spec.is_nominal() && settle_steps >= 1.0).then(|| {
            let t0 = reference.t[0];
            let hold_of = |q: &[f64]| SampledTrajectory {
                t: vec![t0 - settle_steps * h, t0],
                q: vec![q.to_vec(), q.to_vec()],
                qd: vec![vec![0.0; q.len()]; 2],
                qdd: vec![vec![0.0; q.len()]; 2],
            };
            (hold_of(&reference.q[0]), hold_of(&reference.q[0][4..]))
        });
        let sweep_id = sweep_id(mission, &flight, &spec);
        Ok(Sweep {
            mission,
            uncompensated_arm,
            spec,
            sweep_id,
            scene,
            constraints,
            planned,
            on_span,
            any_span,
            allocation: simulator.allocation().matrix(),
            max_total_thrust: rotors.max_thrust * rotors.config.rotor_count() as f64,
            simulator,
            hold,
            flight,
        })
    }

    pub fn spec(&self) -> &SweepSpec {
        &self.spec
    }

    /// Identifies the sweep: a BLAKE3 of the mission, the compiled trajectory and the spec without its
    /// trial count (hex).
    pub fn sweep_id(&self) -> &str {
        &self.sweep_id
    }

    /// What trial `trial` draws.
    pub fn draw(&self, trial: u64) -> TrialDraw {
        let nominal = Nominal {
            robot: &self.mission.robot,
            simulation: &self.mission.simulation,
            start_height: self.flight.reference.q[0][2],
        };
        draw_trial(&self.spec, &nominal, trial)
    }

    fn worker(&self) -> Worker {
        let n = self.flight.reference.len();
        Worker {
            simulator: self.simulator.clone(),
            recorder: FlownRecorder::new(n, self.mission.robot.arm_dof()),
            lane: self.simulator.clone(),
            lane_recorder: FlownRecorder::new(n, self.mission.robot.arm_dof()),
            errors: Vec::with_capacity(n),
        }
    }

    /// Flies the trials of `shard` (of `0..spec.trials`) on the current rayon thread pool; `progress`
    /// is called with the number of trials done. The result is the same on any number of threads.
    pub fn run(&self, shard: Shard, progress: &(dyn Fn(u64) + Sync)) -> Result<SweepPartial, SweepError> {
        let done = AtomicU64::new(0);
        let trials: Vec<u64> = (0..self.spec.trials).filter(|k| shard.contains(*k)).collect();
        let records = trials
            .into_par_iter()
            .map_init(
                || self.worker(),
                |worker, k| {
                    let draw = self.draw(k);
                    let record = self.trial_with(worker, &draw, None);
                    progress(done.fetch_add(1, Ordering::Relaxed) + 1);
                    record
                },
            )
            .collect::<Result<Vec<_>, _>>()?;
        Ok(SweepPartial {
            sweep_id: self.sweep_id.clone(),
            seed: self.spec.seed,
            trials: self.spec.trials,
            records,
        })
    }

    /// Flies trial `trial` alone (the same record as in [`Self::run`]).
    pub fn trial(&self, trial: u64) -> Result<TrialRecord, SweepError> {
        self.trial_with(&mut self.worker(), &self.draw(trial), None)
    }

    /// Flies the trial of `draw` (any draw, e.g. [`Self::draw`]'s edited) and returns its flights in
    /// full.
    pub fn fly(&self, draw: &TrialDraw) -> Result<TrialFlights, SweepError> {
        let mut flown = Vec::new();
        let record = self.trial_with(&mut self.worker(), draw, Some(&mut flown))?;
        let mut flights = flown.into_iter();
        let compensated = flights
            .next()
            .ok_or_else(|| SweepError::Trial { trial: draw.trial, message: "no flight".into() })?;
        Ok(TrialFlights { draw: draw.clone(), record, compensated, uncompensated: flights.next() })
    }

    /// The planned and flown end-effector positions of a trial's flights (the body's without an arm),
    /// over the samples both flights reached: the worst trial's figure.
    pub fn ee_traces(
        &self,
        flights: &TrialFlights,
    ) -> Result<crate::output::plot::EeTrajectories, SweepError> {
        let trial = flights.draw.trial;
        let robot = &self.mission.robot;
        let ee = |f: &FlownTrajectory, n: usize| -> Result<Vec<Vec3>, SweepError> {
            (0..n)
                .map(|k| match &robot.arm {
                    Some(arm) => kinematics::ee_in_world(&f.body[k], arm, &f.arm_q[k])
                        .map(|p| p.translation.vector)
                        .map_err(|e| SweepError::Trial { trial, message: e.to_string() }),
                    None => Ok(f.body[k].translation.vector),
                })
                .collect()
        };
        let c = &flights.compensated;
        let n = flights.uncompensated.as_ref().map_or(c.t.len(), |u| u.t.len().min(c.t.len()));
        let t0 = self.flight.reference.t.first().copied().unwrap_or(0.0);
        Ok(crate::output::plot::EeTrajectories {
            point: if robot.arm.is_some() {
                crate::output::plot::TrackedPoint::EndEffector
            } else {
                crate::output::plot::TrackedPoint::Body
            },
            t: c.t[..n].iter().map(|t| t - t0).collect(),
            planned: self.planned[..n].to_vec(),
            compensated: ee(c, n)?,
            uncompensated: match &flights.uncompensated {
                Some(u) => ee(u, n)?,
                None => ee(c, n)?,
            },
        })
    }

    /// The trial's plant: the mission's robot with the draw's body, links and mount (and the mission's
    /// own simulated mass and inertia errors on top, as the build's plant has them).
    fn plant_model(&self, draw: &TrialDraw) -> Result<FloatingBaseModel, DynamicsError> {
        let mut robot = self.mission.robot.clone();
        let d = &self.mission.simulation.disturbances;
        let p = &draw.plant;
        robot.uav.mass = p.body_mass * (1.0 + d.mass_error);
        robot.uav.inertia = p.body_inertia * (1.0 + d.inertia_error);
        if let Some(arm) = robot.arm.as_mut() {
            for (link, &mass) in arm.links.iter_mut().zip(&p.link_masses) {
                if link.mass > 0.0 {
                    link.inertia *= mass / link.mass;
                }
                link.mass = mass;
            }
            arm.mount.translation.vector = p.mount_translation;
        }
        FloatingBaseModel::with_body_com(&robot, Vec3::new(0.0, 0.0, -GRAVITY), p.body_com)
    }

    fn trial_with(
        &self,
        worker: &mut Worker,
        draw: &TrialDraw,
        mut keep: Option<&mut Vec<FlownTrajectory>>,
    ) -> Result<TrialRecord, SweepError> {
        let trial = draw.trial;
        let model = self.plant_model(draw).map_err(|error| SweepError::Plant { trial, error })?;
        if self.flight.compensated_arm.is_some() {
            worker.lane.replace_plant(model.clone()).map_err(SweepError::Simulator)?;
        }
        worker.simulator.replace_plant(model).map_err(SweepError::Simulator)?;
        let airframe = Airframe {
            allocation: &self.allocation,
            thrust_coefficient: self.mission.robot.uav.rotors.thrust_coefficient,
            max_total_thrust: self.max_total_thrust,
            h: worker.simulator.step_length(),
        };
        let hooks =
            AsFlown::new(draw, &airframe).map_err(|e| SweepError::Trial { trial, message: e.to_string() })?;
        // The hover before the trajectory, from the trimmed hover at its start, flown once for both
        // flights (with the planned arm: the compensated arm's first sample differs from it by the
        // IK's tolerance). Both flights then go on from its end, their hooks' states (delay line,
        // integrators, motor speeds, turbulence, noise streams) cloned from it.
        let settled = match &self.hold {
            Some((hold, hold_arm)) if draw.settle > 0.0 => {
                let mut hooks = hooks;
                let mut feed = self.feed(hold_arm, draw);
                let flown =
                    worker.simulator.fly(hold, feed.as_mut(), &mut hooks, &mut Discard(0), &|_| {}, None);
                match flown {
                    Ok(x) => Ok((Some(x), hooks)),
                    Err(SimError::Diverged { t, .. }) => Err(t),
                    Err(e) => return Err(SweepError::Trial { trial, message: e.to_string() }),
                }
            }
            _ => Ok((None, hooks)),
        };
        let (start, hooks) = match &settled {
            Ok((start, hooks)) => (start.as_deref(), hooks),
            Err(t) => {
                let (rec, errors) = (&worker.recorder, &mut worker.errors);
                let compensated = self.judge(rec, errors, 0, Some(*t), trial, keep.as_deref_mut())?;
                let uncompensated = match self.flight.compensated_arm {
                    Some(_) => Some(self.judge(rec, errors, 0, Some(*t), trial, keep)?),
                    None => None,
                };
                return Ok(TrialRecord { trial, compensated, uncompensated });
            }
        };
        let reference = &self.flight.reference;
        let Some(compensated_arm) = &self.flight.compensated_arm else {
            let compensated = self.planned_arm_flight(worker, draw, hooks.clone(), start, keep)?;
            return Ok(TrialRecord { trial, compensated, uncompensated: None });
        };
        // Both arm trajectories through the same drawn aircraft, in lockstep: their dynamics share
        // the SIMD lanes of one evaluation (each flight bit for bit as flown alone).
        worker.recorder.count = 0;
        worker.lane_recorder.count = 0;
        let (mut feed, mut lane_feed) =
            (self.feed(compensated_arm, draw), self.feed(&self.uncompensated_arm, draw));
        let (mut flight_hooks, mut lane_hooks) = (hooks.clone(), hooks.clone());
        let [flown, lane_flown] = worker.simulator.fly_pair(
            &mut worker.lane,
            reference,
            [feed.as_mut(), lane_feed.as_mut()],
            [&mut flight_hooks, &mut lane_hooks],
            [&mut worker.recorder, &mut worker.lane_recorder],
            start,
        );
        let (diverged, lane_diverged) = (divergence(flown, trial)?, divergence(lane_flown, trial)?);
        let count = worker.recorder.count.min(reference.len());
        let compensated =
            self.judge(&worker.recorder, &mut worker.errors, count, diverged, trial, keep.as_deref_mut())?;
        let count = worker.lane_recorder.count.min(reference.len());
        let uncompensated =
            Some(self.judge(&worker.lane_recorder, &mut worker.errors, count, lane_diverged, trial, keep)?);
        Ok(TrialRecord { trial, compensated, uncompensated })
    }

    /// The arm reference of a flight: `trajectory` through the trial's servos, or as is.
    fn feed<'a>(&self, trajectory: &'a SampledTrajectory, draw: &'a TrialDraw) -> Box<dyn ArmFeed + 'a> {
        match draw.servos.as_deref() {
            Some(params) => Box::new(servo::ServoFeed::new(TrajectoryFeed::new(trajectory), params)),
            None => Box::new(TrajectoryFeed::new(trajectory)),
        }
    }

    /// The one flight of a mission without compensation: the planned arm trajectory.
    fn planned_arm_flight(
        &self,
        worker: &mut Worker,
        draw: &TrialDraw,
        mut hooks: AsFlown,
        start: Option<&[f64]>,
        keep: Option<&mut Vec<FlownTrajectory>>,
    ) -> Result<FlightOutcome, SweepError> {
        let trial = draw.trial;
        let reference = &self.flight.reference;
        worker.recorder.count = 0;
        let mut feed = self.feed(&self.uncompensated_arm, draw);
        let flown =
            worker.simulator.fly(reference, feed.as_mut(), &mut hooks, &mut worker.recorder, &|_| {}, start);
        let diverged = divergence(flown, trial)?;
        let count = worker.recorder.count.min(reference.len());
        self.judge(&worker.recorder, &mut worker.errors, count, diverged, trial, keep)
    }

    /// The outcome of a flight of `count` recorded samples (`diverged`: when it diverged).
    fn judge(
        &self,
        rec: &FlownRecorder,
        errors: &mut Vec<f64>,
        count: usize,
        diverged: Option<f64>,
        trial: u64,
        keep: Option<&mut Vec<FlownTrajectory>>,
    ) -> Result<FlightOutcome, SweepError> {
        let robot = &self.mission.robot;
        errors.clear();
        for k in 0..count {
            let actual = match &robot.arm {
                Some(arm) => {
                    kinematics::ee_in_world(&rec.body[k], arm, &rec.arm_q[k])
                        .map_err(|e| SweepError::Trial { trial, message: e.to_string() })?
                        .translation
                        .vector
                }
                None => rec.body[k].translation.vector,
            };
            errors.push((actual - self.planned[k]).norm());
        }
        let t = &self.flight.reference.t[..count];
        let pairs = &self.flight.sample_pairs;
        let flown = FlownSamples {
            t,
            body: &rec.body[..count],
            arm_q: &rec.arm_q[..count],
            pair_of_sample: &|k| pairs[k],
        };
        let verification = verify_flight(&self.scene, &self.constraints, robot, &flown, OnCollision::Record)
            .map_err(|e| SweepError::Trial { trial, message: e.to_string() })?;
        let mut failures = Vec::new();
        for f in verification.collisions.iter().chain(&verification.report.violations) {
            let (requirement, part, margin) = match &f.kind {
                FailureKind::Collision(Collision::Obstacle { obstacle, part }) => {
                    (Requirement::Obstacle(*obstacle), Some(*part), None)
                }
                FailureKind::Collision(Collision::SelfCollision { part, .. }) => {
                    (Requirement::SelfCollision, Some(*part), None)
                }
                FailureKind::Collision(Collision::OutOfBounds { .. }) => {
                    (Requirement::WorldBounds, None, None)
                }
                FailureKind::Collision(Collision::JointLimit { joint, .. }) => {
                    (Requirement::JointLimit(*joint), None, None)
                }
                FailureKind::Constraint { constraint, margin } => {
                    (Requirement::Constraint(*constraint), None, Some(*margin))
                }
            };
            if !failures.iter().any(|x: &TrialFailure| x.requirement == requirement) {
                failures.push(TrialFailure { requirement, pair: f.pair, t: f.t, part, margin });
            }
        }
        if let Some(t) = diverged {
            let pair = pairs.get(count.saturating_sub(1)).copied().unwrap_or(0);
            failures.push(TrialFailure {
                requirement: Requirement::Airborne,
                pair,
                t,
                part: None,
                margin: None,
            });
        }
        let max = |it: &mut dyn Iterator<Item = f64>| it.fold(0.0, f64::max);
        let ee_error_max = if diverged.is_some() { f64::INFINITY } else { max(&mut errors.iter().copied()) };
        let ee_error_span_max = self.any_span.then(|| {
            if diverged.is_some() {
                f64::INFINITY
            } else {
                max(&mut errors.iter().zip(&self.on_span).filter(|(_, on)| **on).map(|(e, _)| *e))
            }
        });
        if let Some(keep) = keep {
            keep.push(FlownTrajectory {
                t: t.to_vec(),
                body: rec.body[..count].to_vec(),
                arm_q: rec.arm_q[..count].to_vec(),
                ee_errors: errors.clone(),
            });
        }
        Ok(FlightOutcome { success: failures.is_empty(), failures, ee_error_max, ee_error_span_max })
    }
}

/// A BLAKE3 (hex) of what a sweep's records depend on, except the trial count: shards and runs of
/// different lengths of one sweep merge.
fn sweep_id(mission: &Mission, flight: &CompiledFlight, spec: &SweepSpec) -> String {
    let mut hasher = blake3::Hasher::new();
    hasher.update(b"amc sweep id v1");
    let spec_without_trials = SweepSpec { trials: 0, ..spec.clone() };
    for part in [
        postcard::to_stdvec(mission).unwrap_or_default(),
        postcard::to_stdvec(flight).unwrap_or_default(),
        postcard::to_stdvec(&spec_without_trials).unwrap_or_default(),
    ] {
        hasher.update(&(part.len() as u64).to_le_bytes());
        hasher.update(&part);
    }
    hasher.finalize().to_hex().to_string()
}

/// Prepares and runs a sweep in one call: the trials of `shard` on the current rayon pool.
pub fn run_sweep(
    mission: &Mission,
    flight: CompiledFlight,
    spec: SweepSpec,
    shard: Shard,
) -> Result<SweepPartial, SweepError> {
    Sweep::new(mission, flight, spec)?.run(shard, &|_| {})
}

/// A flight's divergence time (`None` when it flew to the end); other simulator errors end the trial.
fn divergence(flown: Result<Vec<f64>, SimError>, trial: u64) -> Result<Option<f64>, SweepError> {
    match flown {
        Ok(_) => Ok(None),
        Err(SimError::Diverged { t, .. }) => Ok(Some(t)),
        Err(e) => Err(SweepError::Trial { trial, message: e.to_string() }),
    }
}
