//! Compensation as a stream, and the simulate → compensate iterations run as a wavefront.
//!
//! Compensating sample k needs only the body pose of sample k (paper eq. 7) and the previous sample's
//! solution; the compensated joint velocity and acceleration of sample k (three-point differences, see
//! [`super::differentiate`]) need the joints up to sample k + 1. The simulation of iteration i, at a
//! dynamics step between samples k and k + 1, needs the compensated arm of sample k. So iteration i can
//! fly a sample or two behind iteration i − 1 instead of waiting for its end: each iteration runs on its
//! own thread, reads the body poses iteration i − 1 publishes into a [`BodyStream`] and publishes its
//! own. At most as many iterations run at once as the machine has cores; one that turns out not to be
//! needed (an earlier iteration stopped improving) is cancelled.
//!
//! Every iteration computes exactly what the sequential loop computes — the same IK calls in the same
//! order from the same inputs, the same simulation — so the result does not depend on the thread count
//! or the scheduling.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Condvar, Mutex, MutexGuard};

use super::{
    CompensatedArm, CompensationError, FIRST_SAMPLE_IK, TRACKING_IK, derivative_at, last_sample_read,
    limit_violations, planned_ee,
};
use crate::base::math::{ARM, ControlConfig, Iso3};
use crate::base::model::{Arm, CompensationTask};
use crate::body::ik::{ArmIk, IkOptions, IkTarget};
use crate::stages::sim::{ArmFeed, SimError, SimulatedTrajectory, Simulator, TrajectoryFeed};
use amc_toppra::SampledTrajectory;

/// Poses published between wake-ups of a stream's readers.
const WAKE_EVERY: usize = 16;

/// Body poses `T_W_B` of one simulation, published sample by sample.
pub(crate) struct BodyStream {
    state: Mutex<StreamState>,
    ready: Condvar,
}

struct StreamState {
    poses: Vec<Iso3>,
    /// No more poses will come (the run ended, completely or not).
    closed: bool,
}

impl BodyStream {
    /// An open stream with room for `capacity` poses.
    pub fn open(capacity: usize) -> Self {
        BodyStream {
            state: Mutex::new(StreamState { poses: Vec::with_capacity(capacity), closed: false }),
            ready: Condvar::new(),
        }
    }

    /// A closed stream holding `poses`.
    pub fn complete(poses: Vec<Iso3>) -> Self {
        BodyStream { state: Mutex::new(StreamState { poses, closed: true }), ready: Condvar::new() }
    }

    fn lock(&self) -> MutexGuard<'_, StreamState> {
        // A poisoned lock only means another iteration panicked; its poses are still valid.
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Publishes the next pose; readers are woken every [`WAKE_EVERY`] poses (and at the close), so a
    /// reader close behind does not switch threads at every sample.
    pub fn push(&self, pose: Iso3) {
        let mut state = self.lock();
        state.poses.push(pose);
        let wake = state.poses.len().is_multiple_of(WAKE_EVERY);
        drop(state);
        if wake {
            self.ready.notify_all();
        }
    }

    pub fn close(&self) {
        self.lock().closed = true;
        self.ready.notify_all();
    }

    /// Blocks until the stream is closed.
    pub fn wait_closed(&self) {
        let mut state = self.lock();
        while !state.closed {
            state = self.ready.wait(state).unwrap_or_else(|e| e.into_inner());
        }
    }

    /// Pose `k`, waiting for it; `None` when the stream closes without it or `cancel` is set.
    fn wait(&self, k: usize, cancel: &AtomicBool) -> Option<Iso3> {
        let mut state = self.lock();
        loop {
            if cancel.load(Ordering::Acquire) {
                return None;
            }
            if let Some(pose) = state.poses.get(k) {
                return Some(*pose);
            }
            if state.closed {
                return None;
            }
            state = self.ready.wait(state).unwrap_or_else(|e| e.into_inner());
        }
    }

    /// Wakes every waiter (after a cancel flag was set).
    pub fn wake(&self) {
        let _state = self.lock();
        self.ready.notify_all();
    }
}

/// Closes a stream when dropped, so its readers never wait for a run that ended (even by a panic).
pub(crate) struct CloseOnDrop<'a>(pub &'a BodyStream);

impl Drop for CloseOnDrop<'_> {
    fn drop(&mut self) {
        self.0.close();
    }
}

/// The compensation of one planned trajectory against the body poses of a [`BodyStream`], computed on
/// demand: as an [`ArmFeed`] it solves the samples a simulation needs as it goes.
pub(crate) struct StreamingCompensation<'a> {
    arm: &'a Arm,
    task: CompensationTask,
    planned: &'a SampledTrajectory,
    source: &'a BodyStream,
    cancel: &'a AtomicBool,
    ik: &'a mut ArmIk,
    t_l0_body: Iso3,
    previous: Vec<f64>,
    /// Whether the task has exact solutions wherever the arm reaches (a position target for M ≥ 3
    /// joints, a pose for M ≥ 6), so that an approximate sample means out of reach.
    exact_by_design: bool,
    /// Whether the previous sample's solution was exact.
    previous_exact: bool,
    solution: Vec<f64>,
    /// The solution from the plan's configuration where the arm comes back into reach.
    resumed: Vec<f64>,
    out: CompensatedArm,
    /// Samples whose velocity and acceleration are final.
    derived: usize,
    cursor: usize,
    /// Why the feed stopped, for the caller (the simulation only sees [`SimError::ArmReference`]).
    error: Option<CompensationError>,
}

impl<'a> StreamingCompensation<'a> {
    pub fn new(
        arm: &'a Arm,
        task: CompensationTask,
        planned: &'a SampledTrajectory,
        source: &'a BodyStream,
        cancel: &'a AtomicBool,
        ik: &'a mut ArmIk,
    ) -> Self {
        let m = arm.dof();
        StreamingCompensation {
            arm,
            task,
            planned,
            source,
            cancel,
            ik,
            t_l0_body: arm.mount.inverse(),
            previous: planned.q.first().map(|q| q.arm().to_vec()).unwrap_or_default(),
            exact_by_design: match task {
                CompensationTask::Position => m >= 3,
                CompensationTask::Pose { .. } => m >= 6,
            },
            previous_exact: true,
            solution: vec![0.0; m],
            resumed: vec![0.0; m],
            out: CompensatedArm {
                arm: SampledTrajectory {
                    t: planned.t.clone(),
                    q: Vec::with_capacity(planned.len()),
                    qd: Vec::with_capacity(planned.len()),
                    qdd: Vec::with_capacity(planned.len()),
                },
                position_residual: Vec::with_capacity(planned.len()),
                orientation_residual: Vec::with_capacity(planned.len()),
                ..CompensatedArm::default()
            },
            derived: 0,
            cursor: 0,
            error: None,
        }
    }

    /// Solves the next sample (paper eq. 7, IK closest to the previous sample's solution).
    fn solve_next(&mut self) -> Result<(), CompensationError> {
        let k = self.out.arm.q.len();
        let Some(body) = self.source.wait(k, self.cancel) else {
            return Err(CompensationError::Simulation(SimError::ArmReference(format!(
                "the body pose of sample {k} never came"
            ))));
        };
        let desired_world = planned_ee(self.arm, self.planned, k)?;
        let desired_l0 = self.t_l0_body * body.inverse() * desired_world;
        let target = match self.task {
            CompensationTask::Position => IkTarget::Position(desired_l0.translation.vector),
            CompensationTask::Pose { position_weight, orientation_weight } => {
                IkTarget::Pose { pose: desired_l0, position_weight, orientation_weight }
            }
        };
        self.ik.set_options(match k {
            0 => FIRST_SAMPLE_IK,
            _ if self.exact_by_design => TRACKING_IK,
            // No sample is exact, so restarts would run at every one and hop between local minima.
            _ => IkOptions { restarts: 0, ..TRACKING_IK },
        })?;
        // Closest to the previous sample's solution (the paper's rule), also through a stretch the arm
        // cannot reach (it stretches towards the target, continuously). Where the target comes back into
        // reach, though, the previous solution is the stretched pose where the solution branches meet
        // (elbow up and down), and which one a warm start from it converges to is decided by rounding:
        // that first exact sample is solved from the plan's own configuration too, and that solution
        // taken when exact, so the arm resumes on the plan's branch instead of a mirrored elbow it would
        // later have to jump back from. (Not for a task no sample solves exactly, such as a full pose for
        // fewer than 6 joints: there continuity with the previous sample is all there is.)
        // A redundant arm's null space is resolved towards the plan's joints (warm-started from the
        // previous sample): otherwise it drifts from the plan within the null space, sample by sample.
        let mut report = match self.planned.q.get(k) {
            Some(planned) => {
                self.ik.solve_toward(&target, &self.previous, planned.arm(), &mut self.solution)?
            }
            None => self.ik.solve(&target, &self.previous, &mut self.solution)?,
        };
        if report.is_exact()
            && !self.previous_exact
            && self.exact_by_design
            && let Some(planned) = self.planned.q.get(k)
        {
            let from_plan = self.ik.solve(&target, planned.arm(), &mut self.resumed)?;
            if from_plan.is_exact() {
                self.solution.copy_from_slice(&self.resumed);
                report = from_plan;
            }
        }
        self.previous_exact = report.is_exact();
        if !report.is_exact() {
            self.out.approximate_samples.push(k);
        }
        self.out.position_residual.push(report.position_error);
        self.out.orientation_residual.push(report.orientation_error);
        self.out.arm.q.push(self.solution.clone());
        self.previous.copy_from_slice(&self.solution);
        Ok(())
    }

    /// Makes samples `0..=k` final: joints, velocities and accelerations.
    fn ensure(&mut self, k: usize) -> Result<(), CompensationError> {
        let n = self.planned.len();
        let k = k.min(n.saturating_sub(1));
        let needed = if n < 3 { n.saturating_sub(1) } else { last_sample_read(n, k) };
        while self.out.arm.q.len() <= needed {
            self.solve_next()?;
        }
        let m = self.arm.dof();
        while self.derived <= k && self.derived < n {
            let (mut qd, mut qdd) = (vec![0.0; m], vec![0.0; m]);
            if n >= 3 {
                derivative_at(&self.out.arm.t, &self.out.arm.q, n, self.derived, &mut qd, &mut qdd);
            }
            self.out.arm.qd.push(qd);
            self.out.arm.qdd.push(qdd);
            self.derived += 1;
        }
        Ok(())
    }

    /// The stopping error, if the feed stopped.
    pub fn take_error(&mut self) -> Option<CompensationError> {
        self.error.take()
    }

    /// Every sample solved; the compensated arm with its limit violations.
    pub fn finish(mut self) -> Result<CompensatedArm, CompensationError> {
        let n = self.planned.len();
        if n > 0 {
            self.ensure(n - 1)?;
        }
        if n == 2 {
            // As `differentiate`: one constant velocity from the two samples.
            let (t, q) = (&self.out.arm.t, &self.out.arm.q);
            let h = t[1] - t[0];
            let v: Vec<f64> = q[1].iter().zip(&q[0]).map(|(b, a)| (b - a) / h).collect();
            self.out.arm.qd = vec![v.clone(), v];
        }
        self.out.violations = limit_violations(self.arm, &self.out.arm);
        Ok(self.out)
    }
}

impl ArmFeed for StreamingCompensation<'_> {
    fn evaluate(&mut self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) -> Result<(), SimError> {
        let k = self.out.arm.advance_cursor(t, &mut self.cursor);
        if let Err(e) = self.ensure(k) {
            let reason = e.to_string();
            self.error = Some(e);
            return Err(SimError::ArmReference(reason));
        }
        self.out.arm.evaluate_sample(k, t, q, qd, qdd);
        Ok(())
    }
}

/// Where iteration 0's body poses come from.
pub(crate) enum First<'a> {
    /// The simulation of the plan as planned, already flown.
    Flown(&'a SimulatedTrajectory),
    /// To be flown by the wavefront itself, as its lead run (iteration 0 trails it); its progress goes
    /// to the function.
    Fly(&'a (dyn Fn(f64) + Sync)),
}

/// What the wavefront hands back, in order.
pub(crate) trait Iterations {
    /// The lead run's result ([`First::Fly`] only), before any iteration. An error stops the wavefront.
    fn flown(&mut self, run: Result<SimulatedTrajectory, SimError>) -> Result<(), CompensationError>;
    /// Iteration `i`'s result (in iteration order); whether to go on.
    fn accept(
        &mut self,
        i: usize,
        compensated: CompensatedArm,
        executed: SimulatedTrajectory,
    ) -> Result<bool, CompensationError>;
}

/// How many of `runs` queued runs fly at once on `cores` cores: all of them, up to two per core plus one
/// (so a long iteration budget that stops early does not starve the iterations that count). A run
/// trailing another one only takes the CPU its predecessor leaves, so more runs than cores keep every
/// core busy to the end instead of leaving the last run alone on one: measured on 2 cores, the
/// labyrinth's simulation of the plan and 4 iterations take 105–118 ms five at a time against 120–171 ms
/// two at a time (the machine was noisy; medians 117 and 165 ms).
pub(crate) fn lanes_for(runs: usize, cores: usize) -> usize {
    runs.min(2 * cores.max(1) + 1).max(1)
}

/// Runs up to `iterations` compensate → simulate iterations as a wavefront (module docs), at most `lanes`
/// runs at once (counting a lead run); iteration 0 compensates against `first`, iteration i against
/// iteration i − 1. `events` sees the lead's result first, then the iterations' in order; when it says
/// stop (or an iteration fails), the later iterations are cancelled and their results dropped.
#[allow(clippy::too_many_arguments)]
pub(crate) fn wavefront(
    simulator: &Simulator,
    arm: &Arm,
    task: CompensationTask,
    planned: &SampledTrajectory,
    first: First<'_>,
    iterations: usize,
    lanes: usize,
    events: &mut dyn Iterations,
) -> Result<(), CompensationError> {
    // sources[0]: the plan as flown; sources[i + 1]: what iteration i flew.
    let mut sources: Vec<BodyStream> = Vec::with_capacity(iterations + 1);
    sources.push(match &first {
        First::Flown(flown) => BodyStream::complete(super::body_poses(flown).collect()),
        First::Fly(_) => BodyStream::open(planned.len()),
    });
    sources.extend((0..iterations).map(|_| BodyStream::open(planned.len())));
    let sources = &sources;
    let cancel: Vec<AtomicBool> = (0..iterations).map(|_| AtomicBool::new(false)).collect();
    let lanes = lanes.max(1);
    std::thread::scope(|scope| {
        let lead = match first {
            First::Flown(_) => None,
            First::Fly(progress) => {
                let mut simulator = simulator.clone();
                Some(scope.spawn(move || {
                    let _close = CloseOnDrop(&sources[0]);
                    let planned_arm = planned.columns(ARM..ARM + arm.dof());
                    let mut feed = TrajectoryFeed::new(&planned_arm);
                    simulator.run_with(planned, &mut feed, progress, &mut publish_into(&sources[0]))
                }))
            }
        };
        let mut handles = Vec::with_capacity(iterations);
        for i in 0..iterations {
            let (source, sink) = (&sources[i], &sources[i + 1]);
            let gate = (i + 1).checked_sub(lanes).map(|j| &sources[j]);
            let cancelled = &cancel[i];
            let mut simulator = simulator.clone();
            handles.push(scope.spawn(move || {
                let _close = CloseOnDrop(sink);
                if let Some(gate) = gate {
                    gate.wait_closed();
                }
                if cancelled.load(Ordering::Acquire) {
                    return Err(stopped("cancelled"));
                }
                let mut ik = super::compensation_ik(arm)?;
                let mut feed = StreamingCompensation::new(arm, task, planned, source, cancelled, &mut ik);
                match simulator.run_with(planned, &mut feed, &|_| {}, &mut publish_into(sink)) {
                    Ok(executed) => Ok((feed.finish()?, executed)),
                    Err(e) => match feed.take_error() {
                        Some(stop) => Err(stop),
                        // The sequential loop compensates every sample before it simulates: a failing
                        // compensation is the error it would report first.
                        None => Err(feed.finish().err().unwrap_or(CompensationError::Simulation(e))),
                    },
                }
            }));
        }
        let stop_all = || {
            cancel.iter().for_each(|flag| flag.store(true, Ordering::Release));
            sources.iter().for_each(BodyStream::wake);
        };
        let mut result = Ok(());
        let mut going_on = true;
        if let Some(lead) = lead {
            let run = lead.join().unwrap_or(Err(SimError::Panicked));
            if let Err(e) = events.flown(run) {
                going_on = false;
                stop_all();
                result = Err(e);
            }
        }
        for (i, handle) in handles.into_iter().enumerate() {
            let joined = handle.join();
            if !going_on {
                continue;
            }
            let step = match joined {
                Ok(Ok((compensated, executed))) => events.accept(i, compensated, executed),
                Ok(Err(e)) => Err(e),
                Err(_) => Err(stopped("a compensation iteration panicked")),
            };
            match step {
                Ok(true) => {}
                Ok(false) | Err(_) => {
                    going_on = false;
                    for flag in cancel.iter().skip(i + 1) {
                        flag.store(true, Ordering::Release);
                    }
                    sources.iter().for_each(BodyStream::wake);
                    if let Err(e) = step {
                        result = Err(e);
                    }
                }
            }
        }
        result
    })
}

/// A run's `on_record` that publishes each new sample's body pose into `sink`.
fn publish_into(sink: &BodyStream) -> impl FnMut(&SimulatedTrajectory) + '_ {
    move |out: &SimulatedTrajectory| {
        if let Some(pose) = out.body_position.len().checked_sub(1).and_then(|k| out.body_pose(k)) {
            sink.push(pose);
        }
    }
}

fn stopped(reason: &str) -> CompensationError {
    CompensationError::Simulation(SimError::ArmReference(reason.to_string()))
}

#[cfg(test)]
mod tests {
    use super::lanes_for;

    #[test]
    fn every_run_flies_at_once_up_to_two_per_core_and_one() {
        assert_eq!(lanes_for(4, 2), 4);
        assert_eq!(lanes_for(5, 2), 5);
        assert_eq!(lanes_for(101, 2), 5);
        assert_eq!(lanes_for(1, 8), 1);
        assert_eq!(lanes_for(0, 2), 1);
        assert_eq!(lanes_for(5, 0), 3);
    }
}
