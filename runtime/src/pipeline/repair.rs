//! The repair loop (beyond the paper): where the compensated arm needs more joint velocity or
//! acceleration than its limits give, the path's accelerations are lowered over that stretch and the
//! timing, the simulation and the compensation run again; a bounded number of iterations, each a stage
//! of the plan graph (`StageKind::Repair`) with its own cache key.
//!
//! Why lowering the accelerations works: the compensated arm follows the body's tilt (paper eq. 7), a
//! multirotor tilts to accelerate (`θ ≈ a/g` for a small tilt), so the arm's joint velocity follows
//! the body's jerk and its acceleration the body's snap. With the moving-average timing of window τ
//! (`trajectory { smoothing }`, [`amc_toppra::Smoothed`]) the jerk is `Δs̈/τ`: scaling the acceleration
//! bounds of every axis by `f` over a stretch ([`amc_toppra::Problem::acceleration_scale`]) scales the
//! accelerations there, and with them about linearly the tilt's rate and the arm's demand, while the
//! rest of the path stays time-optimal. Measured on the greenhouse: the jerk at the stop at
//! `look_south` needs 5635°/s² of `q2` at 150 ms smoothing, independently of the velocity limits
//! (halving them changes it by 1 %), so capping the path velocity would not help; the acceleration
//! steps are what the arm follows.
//!
//! One iteration, from the latest flight (the compensation's, or the previous iteration's):
//! 0. when the flight is timed with less smoothing than [`REPAIR_SMOOTHING`] (the default is none:
//!    TOPP-RA's bang-bang timing, whose acceleration steps are steps however low), the iteration
//!    raises the window to it and does nothing else: a global cost of the window's length (0.3 s),
//!    where lowering accelerations locally would cost seconds without bounding the jerk;
//! 1. otherwise every excess — a joint velocity or acceleration beyond its limit, or a sample the arm
//!    cannot place within [`REACH_TOLERANCE`] although its task is exactly solvable ([`reach_excesses`])
//!    — opens the time window
//!    `[t − W, t + W]`, `W = `[`REPAIR_WINDOW`]` + τ` (the tilt lags the acceleration's change by the
//!    attitude loop and the averaging window); overlapping windows merge into one stretch, whose
//!    ratio is its worst `value / limit`;
//! 2. each stretch multiplies the acceleration scale over its path parameters by
//!    `f = clamp(`[`TARGET_USE`]` / ratio^e, `[`MIN_FACTOR`]`, `[`MAX_FACTOR`]`)` (`e = 1` for an
//!    acceleration or reach excess, `e = 1/2` for a velocity one), with linear ramps of [`RAMP`] of
//!    its length either side. (`e = 1/2` for accelerations too asks for less slowing: measured, 4 %
//!    less flight time over the bundled and the user missions, but an iteration more often leaves more
//!    excesses than it started from, as TOPP-RA's switches move before a stretch is slow enough: the
//!    sharp-cornered labyrinth's first went 86 → 107 with it, 86 → 82 with `e = 1`);
//! 3. TOPP-RA (with the smoothing) runs again under the new scale, then the simulation and the
//!    compensation (overlapped, [`crate::stages::compensation::simulate_and_compensate`]).
//!
//! An iteration that starts from a flight within its limits changes nothing (its artifact holds no
//! flight, so the stages after it read the one before). After the last iteration a flight still beyond
//! a limit fails the build ([`RepairFailure`]), naming the waypoint pair and the joint of its worst
//! excess.

use serde::{Deserialize, Serialize};

use crate::base::model::{Arm, CompensationTask};
use crate::stages::compensation::{CompensatedArm, CompensationOutcome, LimitKind, LimitViolation};
use crate::stages::planning::PlannedPath;
use crate::stages::sim::SimulatedTrajectory;

use super::inputs::RepairInput;
use super::{PipelineError, TimedTrajectory};

/// The averaging window (s) the loop's first iteration times a flight with when it has less: the
/// bundled `peg_in_hole`'s, the shortest that keeps its compensated joints within their limits.
pub const REPAIR_SMOOTHING: f64 = 0.3;

/// Half-width (s) of a violation's time window beyond the smoothing window.
pub const REPAIR_WINDOW: f64 = 0.4;

/// The share of a limit a repaired stretch aims for.
pub const TARGET_USE: f64 = 0.8;

/// The smallest factor one iteration applies to a stretch's accelerations.
pub const MIN_FACTOR: f64 = 0.25;

/// The largest factor one iteration applies (so that every iteration slows a stretch it repairs).
pub const MAX_FACTOR: f64 = 0.9;

/// The ramps either side of a stretch, as a share of its length in path parameter.
pub const RAMP: f64 = 0.25;

/// The end effector's residual (m) the loop accepts at a sample whose task has exact solutions
/// wherever the arm reaches (`position` with 3 joints or more, `pose` with 6); beyond it, the sample
/// is an excess ([`LimitKind::Reach`]): slowing the flight there lowers the tilt that took the target
/// out of reach.
pub const REACH_TOLERANCE: f64 = 1e-3;

/// The samples of `compensated` the arm cannot place within [`REACH_TOLERANCE`] although the task is
/// exactly solvable for it, as excesses.
pub fn reach_excesses(
    arm: &Arm,
    task: CompensationTask,
    compensated: &CompensatedArm,
) -> Vec<LimitViolation> {
    let rows = match task {
        CompensationTask::Position => 3,
        CompensationTask::Pose { .. } => 6,
    };
    if arm.dof() < rows {
        return Vec::new();
    }
    let mut out = Vec::new();
    for &k in &compensated.approximate_samples {
        let residual = compensated.position_residual.get(k).copied().unwrap_or(0.0);
        if residual <= REACH_TOLERANCE {
            continue;
        }
        let q = compensated.arm.q.get(k);
        // The joint held at a position limit, if one is (else the arm is stretched out of reach).
        let blocked = arm.joints.iter().enumerate().find(|(j, limits)| {
            let [lo, hi] = limits.position;
            q.and_then(|q| q.get(*j)).is_some_and(|&v| v <= lo + 1e-9 || v >= hi - 1e-9)
        });
        let (joint, name) = blocked.map_or((0, String::new()), |(j, l)| (j, l.name.clone()));
        out.push(LimitViolation {
            sample: k,
            t: compensated.arm.t.get(k).copied().unwrap_or(f64::NAN),
            joint,
            name,
            kind: LimitKind::Reach,
            value: residual,
            limit: REACH_TOLERANCE,
        });
    }
    out
}

/// Every excess of a flight the loop repairs: its joints' velocity and acceleration limits, and its
/// reach ([`reach_excesses`]).
fn excesses(input: &RepairInput<'_>, compensated: &CompensationOutcome) -> Vec<LimitViolation> {
    let mut all = compensated.compensated.violations.clone();
    if let Some(arm) = input.compensate.sim.robot.arm.as_ref() {
        all.extend(reach_excesses(arm, input.compensate.compensation.task, &compensated.compensated));
    }
    all
}

/// A stretch of the path an iteration slowed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RepairStretch {
    /// The path parameters it covers (without its ramps).
    pub s: [f64; 2],
    /// Its times (s) in the flight it was found in.
    pub t: [f64; 2],
    /// The waypoint pair (`i`: waypoints i → i + 1) of its worst excess.
    pub pair: usize,
    /// Its worst excess.
    pub worst: LimitViolation,
    /// The factor this iteration multiplied the acceleration limits by over the stretch.
    pub factor: f64,
}

/// What one iteration did, for the report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RepairIteration {
    pub iteration: usize,
    /// The averaging window (s) it timed the flight with ([`REPAIR_SMOOTHING`] from the first
    /// iteration on when the mission asks for less).
    pub smoothing_s: f64,
    /// Joint-limit excesses (samples × joints) of the flight it started from.
    pub violations_before: usize,
    /// The worst `value / limit` of the flight it started from.
    pub worst_ratio_before: f64,
    pub stretches: Vec<RepairStretch>,
    /// Excesses and worst ratio of the flight it made (0 and ≤ 1 when repaired).
    pub violations_after: usize,
    pub worst_ratio_after: f64,
    /// Durations (s) of the flight before and after.
    pub duration_before_s: f64,
    pub duration_after_s: f64,
}

/// A flight the repair made: the re-timed trajectory, its simulation as planned, its compensation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RepairedFlight {
    pub trajectory: TimedTrajectory,
    /// The simulation of the re-timed plan with the planned arm (the uncompensated execution).
    pub executed: SimulatedTrajectory,
    pub compensated: CompensationOutcome,
    /// Every stretch slowed so far (this iteration's and the ones before), each with its factor.
    pub stretches: Vec<RepairStretch>,
    /// The averaging window (s) it is timed with.
    pub smoothing: f64,
}

/// The artifact of one iteration: `flight` is `None` when the flight it started from was within its
/// limits (nothing to repair) or the loop is off.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RepairOutcome {
    pub report: Option<RepairIteration>,
    pub flight: Option<RepairedFlight>,
}

/// Why the loop could not bring the arm within its limits.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "after {iterations} repair iterations an excess remains at t = {:.2} s ({:?} of `{}`: {:.3}, limit {:.3})",
    worst.t, worst.kind, worst.name, worst.value.abs(), worst.limit
)]
pub struct RepairFailure {
    pub iterations: usize,
    /// The waypoint pair of the worst excess.
    pub pair: usize,
    pub worst: LimitViolation,
    /// Excesses left (samples × joints).
    pub remaining: usize,
    /// The flight's duration (s) and the time-optimal one's, before the loop.
    pub duration_s: f64,
    pub duration_before_s: f64,
}

/// The flight an iteration starts from.
pub(super) struct Latest<'a> {
    pub trajectory: &'a TimedTrajectory,
    pub compensated: &'a CompensationOutcome,
    pub stretches: &'a [RepairStretch],
    /// Its averaging window (s).
    pub smoothing: f64,
    /// The time-optimal (unrepaired) flight's duration.
    pub original_duration: f64,
}

/// `value / limit` of an excess.
fn ratio(v: &LimitViolation) -> f64 {
    if v.limit > 0.0 { v.value.abs() / v.limit } else { f64::INFINITY }
}

fn worst_of(violations: &[LimitViolation]) -> Option<&LimitViolation> {
    violations.iter().max_by(|a, b| ratio(a).total_cmp(&ratio(b)))
}

/// The stretches of `violations` in `trajectory`, each with the factor that repairs it.
fn stretches_of(
    trajectory: &TimedTrajectory,
    violations: &[LimitViolation],
    window: f64,
) -> Vec<RepairStretch> {
    let mut sorted: Vec<&LimitViolation> = violations.iter().collect();
    sorted.sort_by(|a, b| a.t.total_cmp(&b.t));
    let mut out: Vec<RepairStretch> = Vec::new();
    let t = &trajectory.samples.t;
    let s_at = |time: f64| -> f64 {
        let k = t.partition_point(|&x| x < time).min(t.len().saturating_sub(1));
        trajectory.s.get(k).copied().unwrap_or(0.0)
    };
    for v in sorted {
        let (t0, t1) = (v.t - window, v.t + window);
        match out.last_mut() {
            Some(last) if t0 <= last.t[1] => {
                last.t[1] = last.t[1].max(t1);
                if ratio(v) > ratio(&last.worst) {
                    last.worst = v.clone();
                    last.pair = trajectory.pair_of_sample(v.sample);
                }
            }
            _ => out.push(RepairStretch {
                s: [0.0, 0.0],
                t: [t0, t1],
                pair: trajectory.pair_of_sample(v.sample),
                worst: v.clone(),
                factor: 1.0,
            }),
        }
    }
    for stretch in &mut out {
        stretch.s = [s_at(stretch.t[0]), s_at(stretch.t[1])];
        let r = ratio(&stretch.worst);
        let exponent = match stretch.worst.kind {
            LimitKind::Acceleration | LimitKind::Reach => 1.0,
            LimitKind::Velocity => 0.5,
        };
        stretch.factor = (TARGET_USE / r.powf(exponent)).clamp(MIN_FACTOR, MAX_FACTOR);
    }
    out
}

/// The factor of one stretch at `s`: `factor` over it, 1 beyond its ramps, linear on them.
fn stretch_factor(stretch: &RepairStretch, s: f64) -> f64 {
    let [lo, hi] = stretch.s;
    let ramp = RAMP * (hi - lo) + 1e-3;
    let f = stretch.factor;
    if s <= lo - ramp || s >= hi + ramp {
        1.0
    } else if s < lo {
        1.0 + (f - 1.0) * (s - (lo - ramp)) / ramp
    } else if s > hi {
        f + (1.0 - f) * (s - hi) / ramp
    } else {
        f
    }
}

/// The acceleration scale of all `stretches` (the product of their factors), as `[s, factor]` points at
/// every corner of every stretch's profile (exact: the product is linear between them only where at
/// most one ramp changes, and the points are dense enough elsewhere for the grid's interpolation).
pub fn acceleration_scale(stretches: &[RepairStretch]) -> Vec<[f64; 2]> {
    let mut points: Vec<f64> = Vec::with_capacity(stretches.len() * 4);
    for st in stretches {
        let ramp = RAMP * (st.s[1] - st.s[0]) + 1e-3;
        points.extend([st.s[0] - ramp, st.s[0], st.s[1], st.s[1] + ramp]);
    }
    points.sort_by(f64::total_cmp);
    points.dedup();
    points.into_iter().map(|s| [s, stretches.iter().map(|st| stretch_factor(st, s)).product()]).collect()
}

/// Runs one iteration from `latest`.
pub(super) fn run(
    input: &RepairInput<'_>,
    path: &PlannedPath,
    latest: Latest<'_>,
    progress: &(dyn Fn(f64) + Sync),
) -> Result<RepairOutcome, PipelineError> {
    let violations = &excesses(input, latest.compensated);
    if violations.is_empty() || input.iterations == 0 {
        return Ok(RepairOutcome { report: None, flight: None });
    }
    let worst_before = worst_of(violations).map_or(0.0, ratio);
    let mut stretches = latest.stretches.to_vec();
    let (smoothing, new) = if latest.smoothing < REPAIR_SMOOTHING {
        (REPAIR_SMOOTHING, Vec::new())
    } else {
        let window = REPAIR_WINDOW + latest.smoothing;
        (latest.smoothing, stretches_of(latest.trajectory, violations, window))
    };
    stretches.extend(new.iter().cloned());
    let scale = acceleration_scale(&stretches);
    let (trajectory, _) = super::timing::run(&input.timing, path, &scale, smoothing)?;
    let mut simulator = input.compensate.sim.simulator()?;
    let half = |f: f64| progress(0.5 * f);
    let rest = |f: f64| progress(0.5 + 0.5 * f);
    let (executed, compensated) = crate::stages::compensation::simulate_and_compensate(
        &mut simulator,
        input.compensate.sim.robot,
        input.compensate.compensation,
        &trajectory.samples,
        &half,
        &rest,
    )
    .map_err(|e| match e {
        crate::stages::compensation::SimulateAndCompensateError::Simulation(e) => PipelineError::Sim(e),
        crate::stages::compensation::SimulateAndCompensateError::Compensation(_, e) => {
            PipelineError::Compensation(e)
        }
    })?;
    let after = &excesses(input, &compensated);
    let report = RepairIteration {
        iteration: input.iteration,
        smoothing_s: smoothing,
        violations_before: violations.len(),
        worst_ratio_before: worst_before,
        stretches: new,
        violations_after: after.len(),
        worst_ratio_after: worst_of(after).map_or(0.0, ratio),
        duration_before_s: latest.trajectory.duration(),
        duration_after_s: trajectory.duration(),
    };
    if let Some(worst) = worst_of(after).filter(|_| input.iteration >= input.iterations) {
        return Err(PipelineError::Repair(Box::new(RepairFailure {
            iterations: input.iterations,
            pair: trajectory.pair_of_sample(worst.sample),
            worst: worst.clone(),
            remaining: after.len(),
            duration_s: trajectory.duration(),
            duration_before_s: latest.original_duration,
        })));
    }
    Ok(RepairOutcome {
        report: Some(report),
        flight: Some(RepairedFlight { trajectory, executed, compensated, stretches, smoothing }),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stretch(s: [f64; 2], factor: f64) -> RepairStretch {
        RepairStretch {
            s,
            t: [0.0, 1.0],
            pair: 0,
            worst: LimitViolation {
                sample: 0,
                t: 0.5,
                joint: 0,
                name: "q1".into(),
                kind: LimitKind::Acceleration,
                value: 2.0,
                limit: 1.0,
            },
            factor,
        }
    }

    /// Approximate samples beyond 1 mm are reach excesses when the task is exactly solvable (here a
    /// position with 3 joints), naming the joint held at a position limit (none: the arm stretched);
    /// a pose with 3 joints is approximate by design and gives none.
    #[test]
    fn approximate_samples_beyond_a_millimetre_are_reach_excesses_for_an_exact_task() {
        let arm = crate::collision::robot::tests::paper_robot().arm.expect("an arm");
        let q = |v: [f64; 3]| v.to_vec();
        let [lo, _] = arm.joints[0].position;
        let compensated = CompensatedArm {
            arm: amc_toppra::SampledTrajectory {
                t: vec![0.0, 0.01, 0.02],
                q: vec![q([-1.5, 0.0, 0.0]), q([lo, 0.1, 0.2]), q([-1.5, 0.3, 0.0])],
                qd: vec![vec![0.0; 3]; 3],
                qdd: vec![vec![0.0; 3]; 3],
            },
            position_residual: vec![0.0, 5e-3, 2e-3],
            orientation_residual: vec![0.0; 3],
            approximate_samples: vec![1, 2],
            violations: Vec::new(),
        };
        let found = reach_excesses(&arm, CompensationTask::Position, &compensated);
        assert_eq!(found.len(), 2, "{found:?}");
        assert_eq!((found[0].sample, found[0].kind, found[0].name.as_str()), (1, LimitKind::Reach, "q1"));
        assert!((found[0].value - 5e-3).abs() < 1e-15 && found[0].limit == REACH_TOLERANCE);
        assert_eq!(found[1].name, "", "no joint at a limit: the arm stretched");
        let pose = CompensationTask::Pose { position_weight: 1.0, orientation_weight: 0.4 };
        assert!(reach_excesses(&arm, pose, &compensated).is_empty());
        let within = CompensatedArm { position_residual: vec![0.0, 9e-4, 1e-3], ..compensated };
        assert!(reach_excesses(&arm, CompensationTask::Position, &within).is_empty());
    }

    #[test]
    fn the_scale_is_each_stretchs_factor_over_it_and_one_beyond_its_ramps() {
        let a = stretch([1.0, 2.0], 0.5);
        let b = stretch([1.5, 3.0], 0.4);
        let scale = acceleration_scale(&[a.clone(), b.clone()]);
        let at = |s: f64| {
            let j = scale.partition_point(|p| p[0] <= s).clamp(1, scale.len() - 1);
            let ([s0, f0], [s1, f1]) = (scale[j - 1], scale[j]);
            f0 + (f1 - f0) * (s - s0) / (s1 - s0)
        };
        assert!((at(1.05) - 0.5).abs() < 1e-12);
        assert!((at(1.75) - 0.2).abs() < 1e-12, "overlapping stretches multiply");
        assert!((at(2.7) - 0.4).abs() < 1e-12);
        assert_eq!(scale.first().map(|p| p[1]), Some(1.0));
        assert_eq!(scale.last().map(|p| p[1]), Some(1.0));
        assert!(scale.windows(2).all(|w| w[0][0] < w[1][0]));
    }

    #[test]
    fn a_stretch_factor_aims_at_the_target_use_within_its_bounds() {
        let mut t = TimedTrajectory {
            samples: amc_toppra::SampledTrajectory {
                t: (0..100).map(|k| k as f64 * 0.01).collect(),
                q: vec![vec![0.0]; 100],
                qd: vec![vec![0.0]; 100],
                qdd: vec![vec![0.0]; 100],
            },
            s: (0..100).map(|k| k as f64 * 0.02).collect(),
            waypoint_s: vec![0.0, 2.0],
            worst_limit: None,
            gridpoints: 0,
        };
        t.s[99] = 2.0;
        let v = |time: f64, value: f64, kind| LimitViolation {
            sample: (time * 100.0) as usize,
            t: time,
            joint: 1,
            name: "q2".into(),
            kind,
            value,
            limit: 1.0,
        };
        // Two excesses 0.15 s apart merge (windows of ±0.1 s); one far from them stands alone.
        let found = stretches_of(
            &t,
            &[
                v(0.3, 1.6, LimitKind::Acceleration),
                v(0.45, -2.0, LimitKind::Acceleration),
                v(0.9, 9.0, LimitKind::Velocity),
            ],
            0.1,
        );
        assert_eq!(found.len(), 2, "{found:?}");
        assert!((found[0].factor - 0.4).abs() < 1e-12, "0.8 / 2 for the worst of the merged pair");
        assert_eq!(found[0].worst.t, 0.45);
        assert!(
            (found[0].t[0] - 0.2).abs() < 1e-12 && (found[0].t[1] - 0.55).abs() < 1e-12,
            "{:?}",
            found[0].t
        );
        // The path parameters of the samples at the window's ends (s = 2 t here, one sample apart).
        assert!(
            (found[0].s[0] - 0.4).abs() < 0.021 && (found[0].s[1] - 1.1).abs() < 0.021,
            "{:?}",
            found[0].s
        );
        assert!((found[1].factor - (0.8f64 / 3.0)).abs() < 1e-12, "a velocity excess of 9× asks for 0.8/√9");
        // A sample 2 mm out of reach (2 × the tolerance) asks for the linear 0.8/2.
        let reach = stretches_of(&t, &[v(0.5, 2.0, LimitKind::Reach)], 0.1);
        assert!((reach[0].factor - 0.4).abs() < 1e-12, "{reach:?}");
        let huge = stretches_of(&t, &[v(0.5, 100.0, LimitKind::Acceleration)], 0.1);
        assert_eq!(huge[0].factor, MIN_FACTOR);
    }
}
