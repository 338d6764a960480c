//! Null-space compensation of the end-effector pose (paper Sec. III-C2): at every sample, the arm is
//! moved so the end effector stays where the plan put it, given the body pose the simulation produced.
//!
//! Per sample `k` (paper eqs. 1 and 7):
//! - the desired end-effector pose from the planned control-space state with a level body,
//!   `ᵈT_W_ee = T_W_B(x, y, z, ψ) · T_B_L0 · T_L0_ee(q_plan)`;
//! - with the simulated body pose `T_W_B^sim` (position and attitude), the target in the arm base frame,
//!   `ᵈT_L0_ee = (T_B_L0)⁻¹ · (T_W_B^sim)⁻¹ · ᵈT_W_ee` (eq. 7);
//! - inverse kinematics for the arm, warm-started from and closest to the previous sample's solution
//!   (an arm redundant for the task resolves its null space towards the planned joints instead,
//!   [`ArmIk::solve_toward`], so it keeps the plan's null-space motion);
//!   when no exact solution exists, the best approximate one, and the sample is reported. Where the
//!   task has exact solutions wherever the arm reaches (position for M ≥ 3, pose for M ≥ 6), the first
//!   exact sample after approximate (out-of-reach) ones is solved from the plan's joints as well, and
//!   that solution taken when exact: the approximate solutions end in the stretched pose where the
//!   solution branches meet, so continuity cannot choose the branch, and the plan's is the one the arm
//!   must end on.
//!
//! Joint velocities and accelerations of the compensated arm are recomputed by three-point finite
//! differences on the (possibly non-uniform) sample times and checked against the arm's limits.

mod stream;

use std::sync::atomic::AtomicBool;

use serde::{Deserialize, Serialize};

use stream::{BodyStream, Iterations as _, StreamingCompensation};

use crate::base::math::{ControlConfig, Iso3};
use crate::base::model::{Arm, CompensationSettings, CompensationTask, Robot};
use crate::body::ik::{ArmIk, IkError, IkOptions};
use crate::body::kinematics::{self, KinematicsError};
use crate::stages::sim::{SimError, SimulatedTrajectory, Simulator};
use amc_toppra::SampledTrajectory;

/// The compensated arm trajectory and how well each sample reached its target.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct CompensatedArm {
    /// Joint positions, velocities and accelerations (M per sample), at the planned sample times.
    pub arm: SampledTrajectory,
    /// Per sample, the IK position residual (m).
    pub position_residual: Vec<f64>,
    /// Per sample, the IK orientation residual (rad; 0 for position-only compensation).
    pub orientation_residual: Vec<f64>,
    /// Samples whose target had no exact solution (the approximate one was used).
    pub approximate_samples: Vec<usize>,
    /// Every joint velocity or acceleration limit the compensated arm exceeds.
    pub violations: Vec<LimitViolation>,
}

/// Which limit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum LimitKind {
    Velocity,
    Acceleration,
    /// The end effector short of its target by more than the repair loop accepts (m), where the task
    /// has exact solutions wherever the arm reaches (`pipeline::repair`); `joint` is a joint held at a
    /// position limit there (the one the IK could not move past), or the arm's first joint when none
    /// is (the arm stretched out of reach).
    Reach,
}

/// A joint limit exceeded at one sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LimitViolation {
    pub sample: usize,
    /// Time of the sample (s).
    pub t: f64,
    /// Joint index (0-based) and name.
    pub joint: usize,
    pub name: String,
    pub kind: LimitKind,
    pub value: f64,
    pub limit: f64,
}

/// Why compensation could not run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CompensationError {
    #[error("the robot has no arm, so there is nothing to compensate with")]
    NoArm,
    #[error("the planned and simulated trajectories have {planned} and {simulated} samples")]
    SampleCount { planned: usize, simulated: usize },
    #[error(transparent)]
    Ik(#[from] IkError),
    #[error(transparent)]
    Kinematics(#[from] KinematicsError),
    #[error("re-simulating the compensated trajectory failed: {0}")]
    Simulation(#[from] SimError),
}

/// Max and RMS of the end-effector position error against the plan over a trajectory (m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct ErrorStats {
    pub max: f64,
    pub rms: f64,
}

impl ErrorStats {
    pub fn of(errors: &[f64]) -> ErrorStats {
        let (max, rms) = max_and_rms(errors);
        ErrorStats { max, rms }
    }
}

/// The result of iterated compensation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct CompensationOutcome {
    /// The best compensated arm trajectory found.
    pub compensated: CompensatedArm,
    /// The simulation flown with it (the executed trajectory the bag carries).
    pub executed: SimulatedTrajectory,
    /// Simulate → compensate iterations run.
    pub iterations: usize,
    /// Max end-effector error of the re-simulation after each iteration (m).
    pub max_error_per_iteration: Vec<f64>,
    /// End-effector error of the uncompensated simulation (planned arm).
    pub uncompensated_error: ErrorStats,
    /// End-effector error of `executed` (simulated body and simulated arm following the compensation).
    pub compensated_error: ErrorStats,
    /// Per-sample end-effector errors (m) of the uncompensated and the compensated simulation.
    pub uncompensated_errors: Vec<f64>,
    pub compensated_errors: Vec<f64>,
}

/// Simulated body poses of every sample.
fn body_poses(s: &SimulatedTrajectory) -> impl Iterator<Item = Iso3> + '_ {
    s.body_position.iter().zip(&s.body_orientation).map(|(p, r)| Iso3::from_parts((*p).into(), *r))
}

/// Compensation iterated with re-simulation (beyond the paper): the compensated arm motion changes the
/// dynamics, so the compensated trajectory is simulated again and compensated against the new body
/// motion, until the maximum end-effector error improves by less than `settings.tolerance` or
/// `settings.max_iterations` is reached. The best iteration is kept. Each iteration costs one
/// simulation; on a machine with several cores they overlap (`stream`), with the same result.
/// `uncompensated` is the simulation of the plan with its own arm trajectory.
pub fn compensate_iteratively(
    simulator: &mut Simulator,
    robot: &Robot,
    settings: &CompensationSettings,
    planned: &SampledTrajectory,
    uncompensated: &SimulatedTrajectory,
    progress: &dyn Fn(f64),
) -> Result<CompensationOutcome, CompensationError> {
    compensate_iteratively_on(cores(), simulator, robot, settings, planned, uncompensated, progress)
}

/// The cores the iterations may overlap on.
fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |p| p.get())
}

/// [`compensate_iteratively`] on `cores` cores (1: the iterations one after the other).
pub fn compensate_iteratively_on(
    cores: usize,
    simulator: &mut Simulator,
    robot: &Robot,
    settings: &CompensationSettings,
    planned: &SampledTrajectory,
    uncompensated: &SimulatedTrajectory,
    progress: &dyn Fn(f64),
) -> Result<CompensationOutcome, CompensationError> {
    let arm = robot.arm.as_ref().ok_or(CompensationError::NoArm)?;
    let mut tracker = Tracker::new(arm, planned, settings, progress);
    tracker.begin(uncompensated)?;
    let iterations = tracker.iterations;
    if iterations > 1 && overlaps(cores, simulator, settings, planned) {
        let lanes = stream::lanes_for(iterations, cores);
        let first = stream::First::Flown(uncompensated);
        stream::wavefront(simulator, arm, settings.task, planned, first, iterations, lanes, &mut tracker)?;
    } else {
        let mut ik = compensation_ik(arm)?;
        for i in 0..iterations {
            let body_source = tracker.best.as_ref().map_or(uncompensated, |b| &b.1);
            let compensated = compensate(robot, settings.task, planned, body_source, &mut ik)?;
            let executed = simulator.run(planned, Some(&compensated.arm), &|_| {})?;
            if !tracker.accept(i, compensated, executed)? {
                break;
            }
        }
    }
    Ok(tracker.finish())
}

/// Why [`simulate_and_compensate`] failed: the simulation of the plan as planned, or the compensation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimulateAndCompensateError {
    #[error(transparent)]
    Simulation(SimError),
    /// The simulation of the plan (the first value) succeeded, the compensation did not.
    #[error("{1}")]
    Compensation(Box<SimulatedTrajectory>, CompensationError),
}

/// The simulation of the plan as planned (the uncompensated executed trajectory, as
/// [`Simulator::run`]) and [`compensate_iteratively`] on it, overlapped: on a machine with several
/// cores, the first compensation iteration trails the simulation of the plan sample by sample instead
/// of waiting for its end (`stream`). The results equal those of the two calls one after the other.
pub fn simulate_and_compensate(
    simulator: &mut Simulator,
    robot: &Robot,
    settings: &CompensationSettings,
    planned: &SampledTrajectory,
    simulation_progress: &(dyn Fn(f64) + Sync),
    progress: &dyn Fn(f64),
) -> Result<(SimulatedTrajectory, CompensationOutcome), SimulateAndCompensateError> {
    simulate_and_compensate_on(cores(), simulator, robot, settings, planned, simulation_progress, progress)
}

/// [`simulate_and_compensate`] on `cores` cores (1: one after the other).
pub fn simulate_and_compensate_on(
    cores: usize,
    simulator: &mut Simulator,
    robot: &Robot,
    settings: &CompensationSettings,
    planned: &SampledTrajectory,
    simulation_progress: &(dyn Fn(f64) + Sync),
    progress: &dyn Fn(f64),
) -> Result<(SimulatedTrajectory, CompensationOutcome), SimulateAndCompensateError> {
    use SimulateAndCompensateError as E;
    planned.validate(4 + robot.arm_dof()).map_err(|e| E::Simulation(e.into()))?;
    let overlap = robot.arm.is_some() && overlaps(cores, simulator, settings, planned);
    let Some(arm) = robot.arm.as_ref().filter(|_| overlap) else {
        let flown = simulator.run(planned, None, simulation_progress).map_err(E::Simulation)?;
        return match compensate_iteratively_on(cores, simulator, robot, settings, planned, &flown, progress) {
            Ok(outcome) => Ok((flown, outcome)),
            Err(e) => Err(E::Compensation(Box::new(flown), e)),
        };
    };
    let mut tracker = Tracker::new(arm, planned, settings, progress);
    let iterations = tracker.iterations;
    let lanes = stream::lanes_for(iterations + 1, cores);
    let first = stream::First::Fly(simulation_progress);
    let result =
        stream::wavefront(simulator, arm, settings.task, planned, first, iterations, lanes, &mut tracker);
    let flown = tracker.flown.take();
    match (flown, result) {
        (Some(Ok(flown)), Ok(())) => Ok((flown, tracker.finish())),
        (Some(Ok(flown)), Err(e)) => Err(E::Compensation(Box::new(flown), e)),
        (Some(Err(e)), _) => Err(E::Simulation(e)),
        (None, _) => Err(E::Simulation(SimError::Panicked)),
    }
}

/// Whether runs may overlap, each trailing the one before: several cores, a trajectory long enough to
/// stream, the model flown (recorded attitude data is replayed at once), and, for more than one
/// iteration, a positive tolerance: iteration i trails iteration i − 1, while the sequential loop
/// compensates against the best run so far, and the two are the same run exactly when going on means
/// the last iteration improved (by at least the tolerance).
fn overlaps(
    cores: usize,
    simulator: &Simulator,
    settings: &CompensationSettings,
    planned: &SampledTrajectory,
) -> bool {
    cores > 1
        && planned.len() >= 3
        && simulator.flies_the_model()
        && (settings.max_iterations <= 1 || settings.tolerance > 0.0)
}

/// The bookkeeping of the iterations: errors, the best run so far, when to stop.
struct Tracker<'a> {
    arm: &'a Arm,
    planned: &'a SampledTrajectory,
    tolerance: f64,
    iterations: usize,
    progress: &'a dyn Fn(f64),
    best: Option<(CompensatedArm, SimulatedTrajectory, Vec<f64>)>,
    previous_max: f64,
    outcome: CompensationOutcome,
    /// The plan as flown, when the wavefront flew it.
    flown: Option<Result<SimulatedTrajectory, SimError>>,
}

impl<'a> Tracker<'a> {
    fn new(
        arm: &'a Arm,
        planned: &'a SampledTrajectory,
        settings: &CompensationSettings,
        progress: &'a dyn Fn(f64),
    ) -> Self {
        Tracker {
            arm,
            planned,
            tolerance: settings.tolerance,
            iterations: settings.max_iterations.max(1),
            progress,
            best: None,
            previous_max: f64::INFINITY,
            outcome: CompensationOutcome::default(),
            flown: None,
        }
    }

    /// Takes the simulation of the plan as planned (before the first iteration).
    fn begin(&mut self, uncompensated: &SimulatedTrajectory) -> Result<(), CompensationError> {
        let errors =
            ee_position_errors(self.arm, self.planned, body_poses(uncompensated), &uncompensated.arm_q)?;
        let stats = ErrorStats::of(&errors);
        self.previous_max = stats.max;
        self.outcome.uncompensated_error = stats;
        self.outcome.uncompensated_errors = errors;
        Ok(())
    }

    /// The outcome: the best iteration with its errors.
    fn finish(self) -> CompensationOutcome {
        let mut outcome = self.outcome;
        if let Some((compensated, executed, errors)) = self.best {
            outcome.compensated_error = ErrorStats::of(&errors);
            outcome.compensated_errors = errors;
            outcome.compensated = compensated;
            outcome.executed = executed;
        }
        outcome
    }
}

impl stream::Iterations for Tracker<'_> {
    fn flown(&mut self, run: Result<SimulatedTrajectory, SimError>) -> Result<(), CompensationError> {
        let begun = match &run {
            Ok(flown) => self.begin(flown),
            Err(e) => Err(CompensationError::Simulation(e.clone())),
        };
        self.flown = Some(run);
        begun
    }

    /// Takes iteration `i`'s result; whether to go on (it improved the max error by the tolerance).
    fn accept(
        &mut self,
        i: usize,
        compensated: CompensatedArm,
        executed: SimulatedTrajectory,
    ) -> Result<bool, CompensationError> {
        let errors = ee_position_errors(self.arm, self.planned, body_poses(&executed), &executed.arm_q)?;
        let max = ErrorStats::of(&errors).max;
        self.outcome.iterations = i + 1;
        self.outcome.max_error_per_iteration.push(max);
        (self.progress)((i + 1) as f64 / self.iterations as f64);
        let improved = self.best.as_ref().is_none_or(|b| max < ErrorStats::of(&b.2).max);
        if improved {
            self.best = Some((compensated, executed, errors));
        }
        // Stops when the improvement falls below the tolerance (a NaN improvement goes on, as before).
        let go_on = (self.previous_max - max).partial_cmp(&self.tolerance) != Some(std::cmp::Ordering::Less);
        self.previous_max = max;
        Ok(go_on)
    }
}

/// The end-effector pose the plan asks for at sample `k` (level body, planned joints): `ᵈT_W_ee`.
pub fn planned_ee(arm: &Arm, planned: &SampledTrajectory, k: usize) -> Result<Iso3, KinematicsError> {
    let q = &planned.q[k];
    kinematics::ee_in_world(&q.level_body_pose(), arm, q.arm())
}

/// IK settings along a trajectory after the first sample: warm-started from the previous sample, a few
/// restarts only (an approximate sample would otherwise cost the full restart set and could jump to
/// another solution branch).
const TRACKING_IK: IkOptions = IkOptions {
    max_iterations: 100,
    position_tolerance: 1e-9,
    orientation_tolerance: 1e-9,
    restarts: 2,
    exhaustive: false,
};

/// IK settings of the first sample: every restart, so the solution closest to the planned arm is found
/// among all branches.
const FIRST_SAMPLE_IK: IkOptions = IkOptions { restarts: 32, exhaustive: true, ..TRACKING_IK };

/// Builds the IK solver compensation uses.
pub fn compensation_ik(arm: &Arm) -> Result<ArmIk, IkError> {
    ArmIk::new(arm, TRACKING_IK)
}

/// Compensates the planned trajectory for the body motion of `executed` (see the module docs).
pub fn compensate(
    robot: &Robot,
    task: CompensationTask,
    planned: &SampledTrajectory,
    executed: &SimulatedTrajectory,
    ik: &mut ArmIk,
) -> Result<CompensatedArm, CompensationError> {
    let arm = robot.arm.as_ref().ok_or(CompensationError::NoArm)?;
    let n = planned.len();
    if executed.body_position.len() != n || executed.body_orientation.len() != n {
        return Err(CompensationError::SampleCount { planned: n, simulated: executed.body_position.len() });
    }
    let source = BodyStream::complete(body_poses(executed).collect());
    let never = AtomicBool::new(false);
    StreamingCompensation::new(arm, task, planned, &source, &never, ik).finish()
}

/// Three-point finite differences on non-uniform times (the derivatives of the quadratic through
/// samples k−1, k, k+1; Fornberg, *Math. Comp.* 51, 1988): with `h₁ = t_k − t_{k−1}`, `h₂ = t_{k+1} − t_k`,
/// `q̇_k = [h₁²·q_{k+1} − h₂²·q_{k−1} + (h₂² − h₁²)·q_k] / (h₁h₂(h₁+h₂))`,
/// `q̈_k = 2·[h₁·q_{k+1} − (h₁+h₂)·q_k + h₂·q_{k−1}] / (h₁h₂(h₁+h₂))`; at the two ends the same
/// quadratic through the first (last) three samples is differentiated at the end point.
pub fn differentiate(t: &[f64], q: &[Vec<f64>]) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let n = t.len().min(q.len());
    let m = q.first().map_or(0, Vec::len);
    let mut qd = vec![vec![0.0; m]; n];
    let mut qdd = vec![vec![0.0; m]; n];
    if n < 2 {
        return (qd, qdd);
    }
    if n == 2 {
        let h = t[1] - t[0];
        for j in 0..m {
            let v = (q[1][j] - q[0][j]) / h;
            qd[0][j] = v;
            qd[1][j] = v;
        }
        return (qd, qdd);
    }
    for k in 0..n {
        derivative_at(t, q, n, k, &mut qd[k], &mut qdd[k]);
    }
    (qd, qdd)
}

/// The last sample [`derivative_at`] reads for sample `k` of `n ≥ 3`.
pub(crate) fn last_sample_read(n: usize, k: usize) -> usize {
    k.clamp(1, n - 2) + 1
}

/// [`differentiate`] at one sample `k` of `n ≥ 3` (reads samples up to [`last_sample_read`]).
pub(crate) fn derivative_at(t: &[f64], q: &[Vec<f64>], n: usize, k: usize, qd: &mut [f64], qdd: &mut [f64]) {
    // Quadratic through (t0, f0), (t1, f1), (t2, f2): first derivative at `at`, second derivative.
    let quadratic = |ts: [f64; 3], fs: [f64; 3], at: f64| -> (f64, f64) {
        let [t0, t1, t2] = ts;
        let [f0, f1, f2] = fs;
        let d01 = (f1 - f0) / (t1 - t0);
        let d12 = (f2 - f1) / (t2 - t1);
        let second = 2.0 * (d12 - d01) / (t2 - t0);
        // Newton form: p(x) = f0 + d01 (x − t0) + ½ second (x − t0)(x − t1).
        let first = d01 + 0.5 * second * ((at - t0) + (at - t1));
        (first, second)
    };
    let c = k.clamp(1, n - 2);
    let ts = [t[c - 1], t[c], t[c + 1]];
    for (j, (v, a)) in qd.iter_mut().zip(qdd.iter_mut()).enumerate() {
        let (first, second) = quadratic(ts, [q[c - 1][j], q[c][j], q[c + 1][j]], t[k]);
        *v = first;
        *a = second;
    }
}

/// Every sample and joint whose |q̇| or |q̈| exceeds the joint's limit (by more than 1e-9 relative).
pub fn limit_violations(arm: &Arm, trajectory: &SampledTrajectory) -> Vec<LimitViolation> {
    let mut out = Vec::new();
    for (k, (qd, qdd)) in trajectory.qd.iter().zip(&trajectory.qdd).enumerate() {
        for (j, limits) in arm.joints.iter().enumerate() {
            let checks = [
                (LimitKind::Velocity, qd.get(j).copied().unwrap_or(0.0), limits.velocity),
                (LimitKind::Acceleration, qdd.get(j).copied().unwrap_or(0.0), limits.acceleration),
            ];
            for (kind, value, limit) in checks {
                if value.abs() > limit * (1.0 + 1e-9) {
                    out.push(LimitViolation {
                        sample: k,
                        t: trajectory.t.get(k).copied().unwrap_or(f64::NAN),
                        joint: j,
                        name: limits.name.clone(),
                        kind,
                        value,
                        limit,
                    });
                }
            }
        }
    }
    out
}

/// Per-sample distance between the end effector of a body pose + arm configuration and the planned end
/// effector (m): `|p(T_W_B^k · T_B_L0 · T_L0_ee(q^k)) − p(ᵈT_W_ee^k)|`.
pub fn ee_position_errors(
    arm: &Arm,
    planned: &SampledTrajectory,
    body_poses: impl Iterator<Item = Iso3>,
    arm_q: &[Vec<f64>],
) -> Result<Vec<f64>, KinematicsError> {
    let mut errors = Vec::with_capacity(planned.len());
    for (k, (body, q)) in body_poses.zip(arm_q).enumerate() {
        let desired = planned_ee(arm, planned, k)?;
        let actual = kinematics::ee_in_world(&body, arm, q)?;
        errors.push((actual.translation.vector - desired.translation.vector).norm());
    }
    Ok(errors)
}

/// Max and root-mean-square of a list of errors (0 for an empty list).
pub fn max_and_rms(errors: &[f64]) -> (f64, f64) {
    if errors.is_empty() {
        return (0.0, 0.0);
    }
    let max = errors.iter().copied().fold(0.0, f64::max);
    let rms = (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt();
    (max, rms)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finite_differences_are_exact_on_quadratics_with_uneven_steps() {
        let t = vec![0.0, 0.1, 0.25, 0.3, 0.5];
        let f = |x: f64| 3.0 - 2.0 * x + 4.0 * x * x;
        let q: Vec<Vec<f64>> = t.iter().map(|&x| vec![f(x)]).collect();
        let (qd, qdd) = differentiate(&t, &q);
        for (k, &x) in t.iter().enumerate() {
            assert!((qd[k][0] - (-2.0 + 8.0 * x)).abs() < 1e-9, "qd at {x}: {}", qd[k][0]);
            assert!((qdd[k][0] - 8.0).abs() < 1e-8, "qdd at {x}: {}", qdd[k][0]);
        }
    }

    #[test]
    fn max_and_rms_of_errors() {
        let (max, rms) = max_and_rms(&[3.0, 4.0]);
        assert_eq!(max, 4.0);
        assert!((rms - (12.5f64).sqrt()).abs() < 1e-15);
        assert_eq!(max_and_rms(&[]), (0.0, 0.0));
    }
}
