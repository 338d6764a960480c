//! The trajectory stage (paper Sec. III-B): TOPP-RA through the planned path in the control space, with
//! the per-axis velocity and acceleration limits and the UAV's flatness-derived thrust and tilt limits,
//! sampled at the controller rate (paper eq. 5); with `trajectory { smoothing }`, re-timed jerk-limited
//! on the same path first ([`toppra::Smoothed`]).
//!
//! The path is the planner's polyline (its blended corners already sampled every few centimetres,
//! [`crate::stages::planning::blend`]). A cubic spline through its vertices alone would swing wide of the
//! polyline at every corner (and into obstacles the planner went around), so a polyline with more than
//! two vertices is first densified: every segment gets intermediate points at most [`DENSIFY_SPACING`]
//! apart. A not-a-knot spline through collinear points is straight to within rounding, and its swing at
//! a corner shrinks with the spacing, so the spline follows the checked polyline closely; the
//! verification stage checks the result. The path parameter is the cumulative chord length over all
//! coordinates (m and rad). (Measured on the aerial-manipulator labyrinth: spacing 0.05 m keeps the body
//! reference within 4 mm of the polyline, 0.1 m within 8 mm, 0.4 m within 58 mm; finer spacing makes
//! the corners sharper and the accelerations more bang-bang.) Next to a sharp corner (a waypoint
//! between two pairs, where the path must pass the waypoint, or a corner whose blend failed its check)
//! the knots are [`CORNER_SPACING`] from it: the swing past such a corner shrinks from 8.5 mm to
//! 1.25 mm on a 90° turn, and the trajectory slows there a little more.

use serde::{Deserialize, Serialize};

use crate::base::math::{ControlConfig, YAW, chord};
use crate::base::model::{Axis, AxisLimit, Key, Mission, Setting};
use crate::stages::planning::PlannedPath;
use amc_toppra::SampledTrajectory;
use amc_toppra::{self as toppra, AutoGrid, Bounds, Gridpoints, PathParameter, Problem, UavLimits, WorstUse};

use super::PipelineError;
use super::inputs::TimingInput;

/// Largest chord between consecutive spline knots on a polyline path (m or rad).
pub const DENSIFY_SPACING: f64 = 0.1;

/// A corner turning the path by more than this (rad) is sharp: the knots next to it are
/// [`CORNER_SPACING`] apart.
pub const SHARP_TURN: f64 = 0.35;

/// Distances from a sharp corner of its first knots on either segment (m or rad): the spline's swing
/// past the corner shrinks with the spacing next to it (measured on a 90° corner of straight
/// segments: 8.5 mm with knots every 10 cm, 1.25 mm with these), while far from the corner the knots
/// stay [`DENSIFY_SPACING`] apart.
pub const CORNER_SPACING: [f64; 2] = [0.01, 0.03];

/// The angle (rad) by which the polyline `a → w → b` turns at `w` (0 when a segment has no length).
fn turn(a: &[f64], w: &[f64], b: &[f64]) -> f64 {
    let (u, v): (Vec<f64>, Vec<f64>) =
        (w.iter().zip(a).map(|(x, y)| x - y).collect(), b.iter().zip(w).map(|(x, y)| x - y).collect());
    let (nu, nv) = (chord(a, w), chord(w, b));
    if !(nu > 0.0 && nv > 0.0) {
        return 0.0;
    }
    let cos = u.iter().zip(&v).map(|(x, y)| x * y).sum::<f64>() / (nu * nv);
    cos.clamp(-1.0, 1.0).acos()
}

/// The interior knots of a segment of length `length` as fractions of it, in order: every
/// [`DENSIFY_SPACING`] at most, and at [`CORNER_SPACING`] from an end that is a sharp corner (when the
/// segment is long enough for them).
fn segment_knots(length: f64, sharp_start: bool, sharp_end: bool) -> Vec<f64> {
    let graded = length > 4.0 * CORNER_SPACING[1];
    let (graded_start, graded_end) = (graded && sharp_start, graded && sharp_end);
    let mut knots = Vec::new();
    if graded_start {
        knots.extend(CORNER_SPACING.iter().map(|d| d / length));
    }
    if graded_end {
        knots.extend(CORNER_SPACING.iter().map(|d| 1.0 - d / length));
    }
    // The rest of the segment, between the corner knots, evenly at most DENSIFY_SPACING apart.
    let lo = if graded_start { CORNER_SPACING[1] } else { 0.0 };
    let hi = if graded_end { length - CORNER_SPACING[1] } else { length };
    let pieces = ((hi - lo) / DENSIFY_SPACING).ceil().max(1.0) as usize;
    knots.extend((1..pieces).map(|k| (lo + (hi - lo) * k as f64 / pieces as f64) / length));
    knots.sort_by(f64::total_cmp);
    knots
}

/// Relative overshoot of a limit the samples may show between TOPP-RA's gridpoints (0.1 %).
pub const LIMIT_TOLERANCE: f64 = 1e-3;

/// The refined grid has at most this many times the intervals asked for.
pub const MAX_REFINEMENT: usize = 16;

/// Share of the rotors' total maximum thrust the trajectory may ask for; the rest is kept for the
/// attitude controller and disturbances.
pub const THRUST_RESERVE: f64 = 0.8;

/// The time-parameterised trajectory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TimedTrajectory {
    /// Control-space samples (x, y, z, ψ, q1..qM) at the sample rate, the last exactly at the end.
    pub samples: SampledTrajectory,
    /// Path parameter s of every sample.
    pub s: Vec<f64>,
    /// Path parameter s of every mission waypoint.
    pub waypoint_s: Vec<f64>,
    /// The sample and limit where the samples come closest to (or go furthest beyond) a limit; beyond it
    /// by more than [`LIMIT_TOLERANCE`] only where the grid refinement could not hold the limits (the
    /// collocation scheme, or the refinement's caps: [`TimedTrajectory::overshoot`]).
    pub worst_limit: Option<WorstUse>,
    /// TOPP-RA gridpoint intervals used: at least `trajectory { gridpoints }`, more where the refinement
    /// cut the intervals on which the trajectory overshot a limit.
    pub gridpoints: usize,
}

impl TimedTrajectory {
    /// Duration (s).
    pub fn duration(&self) -> f64 {
        self.samples.duration()
    }

    /// The worst limit use when it exceeds its limit by more than [`LIMIT_TOLERANCE`].
    pub fn overshoot(&self) -> Option<&WorstUse> {
        self.worst_limit.as_ref().filter(|w| w.ratio > 1.0 + LIMIT_TOLERANCE)
    }

    /// The waypoint pair sample `k` lies on (pair i joins waypoints i and i + 1).
    pub fn pair_of_sample(&self, k: usize) -> usize {
        let s = self.s.get(k).copied().unwrap_or(0.0);
        let pairs = self.waypoint_s.len().saturating_sub(1);
        // The last waypoint whose s is ≤ the sample's s starts its pair.
        let i = self.waypoint_s.partition_point(|&w| w <= s);
        i.saturating_sub(1).min(pairs.saturating_sub(1))
    }
}

/// Appends `ceil(hold · rate)` samples (at most [`MAX_HOLD_SAMPLES`]) on the sample grid `k / rate`
/// after the last (the first at least half a period after it), each at the last sample's position with
/// zero velocity and acceleration, and the last path parameter: the reference holding still at the
/// goal.
fn append_hold(samples: &mut SampledTrajectory, s: &mut Vec<f64>, hold: f64, rate: f64) {
    let (Some(&t_end), Some(q_end), Some(&s_end)) = (samples.t.last(), samples.q.last().cloned(), s.last())
    else {
        return;
    };
    if !(hold > 0.0 && rate > 0.0 && hold.is_finite() && rate.is_finite()) {
        return;
    }
    let count = ((hold * rate).ceil() as usize).min(MAX_HOLD_SAMPLES);
    let rest = vec![0.0; q_end.len()];
    let first = (t_end * rate + 0.5).ceil();
    for k in 0..count {
        samples.t.push((first + k as f64) / rate);
        samples.q.push(q_end.clone());
        samples.qd.push(rest.clone());
        samples.qdd.push(rest.clone());
        s.push(s_end);
    }
}

/// The trajectory of a mission whose waypoints are all `at`: one sample at rest there and the hold.
fn hover(at: &[f64], m: &TimingInput<'_>, waypoints: usize) -> TimedTrajectory {
    let rest = vec![0.0; at.len()];
    let mut samples =
        SampledTrajectory { t: vec![0.0], q: vec![at.to_vec()], qd: vec![rest.clone()], qdd: vec![rest] };
    let mut s = vec![0.0];
    append_hold(&mut samples, &mut s, m.trajectory.hold, m.trajectory.sample_rate);
    TimedTrajectory { samples, s, waypoint_s: vec![0.0; waypoints], worst_limit: None, gridpoints: 0 }
}

/// Most samples a hold appends (the checker bounds the hold far below).
pub const MAX_HOLD_SAMPLES: usize = 10_000_000;

/// The timing slowed down (by less than one sample period over its duration) so that it ends on the
/// sample grid, and its samples: every sample, the last one too, at `k / rate`, so the samples (and the
/// hold after them) fall on the simulation's steps, the dynamics rate being a multiple of the sample
/// rate. A trajectory ending between two grid times would put its last sample off the grid, and with
/// it every hold sample after; the simulation records a state at the step nearest each sample time, up
/// to half a step from it, and the compensated arm's finite differences there would show accelerations
/// the flight never has. Slowing down by `t → k·t`, `k ≥ 1`, divides velocities by k and accelerations
/// by k²: every limit the timing met still holds.
fn on_the_sample_grid(
    timing: toppra::Smoothed,
    samples: SampledTrajectory,
    rate: f64,
) -> Result<(toppra::Smoothed, SampledTrajectory), PipelineError> {
    let duration = timing.duration();
    let periods = (duration * rate - 1e-9).ceil().max(1.0);
    let on_grid = periods / rate;
    if !(duration > 0.0 && on_grid > duration * (1.0 + 1e-12)) {
        return Ok((timing, samples));
    }
    let stretch = timing.stretch() * on_grid / duration;
    let timing = timing.stretched(stretch);
    let samples = toppra::sample(&timing, rate)?;
    Ok((timing, samples))
}

/// The mission value that set a part of this stage's TOPP-RA problem (`None`: a part the stage derives
/// from the planned path, or leaves at TOPP-RA's default). The problem's axes are the control-space
/// axes, its limits `ControlLimits`, its UAV the robot's mass (body and links), rotor thrust (less
/// [`THRUST_RESERVE`]) and `max_tilt`, its grid from `trajectory { gridpoints }`, its sample rate
/// `trajectory { sample_rate }`.
pub fn toppra_key(culprit: &toppra::Culprit) -> Option<Key> {
    use toppra::{Culprit, LimitKind, UavField};
    let limit = |kind: LimitKind| match kind {
        LimitKind::Velocity => AxisLimit::Velocity,
        LimitKind::Acceleration => AxisLimit::Acceleration,
    };
    match *culprit {
        Culprit::Limits(kind) => Some(Key::Setting(limit(kind).setting())),
        Culprit::Limit { kind, axis, .. } => {
            Some(Key::Limit { limit: limit(kind), axis: Axis::of_index(axis) })
        }
        Culprit::Uav(UavField::Mass) => Some(Key::Mass),
        Culprit::Uav(UavField::MaxThrust | UavField::MinThrust) => Some(Key::RotorThrust),
        Culprit::Uav(UavField::MaxTilt) => Some(Key::Setting(Setting::LimitsMaxTilt)),
        Culprit::Gridpoints => Some(Key::Setting(Setting::TrajectoryGridpoints)),
        Culprit::SampleRate => Some(Key::Setting(Setting::TrajectorySampleRate)),
        Culprit::Uav(_)
        | Culprit::Waypoints
        | Culprit::Waypoint(_)
        | Culprit::Coordinate { .. }
        | Culprit::PathParameters
        | Culprit::PathParameter(_)
        | Culprit::Axes(_)
        | Culprit::BoundaryVelocity(_)
        | Culprit::PathAt(_) => None,
    }
}

/// The stage on its own: the planned path of `m` time-parameterised and sampled.
pub fn time_path(m: &Mission, path: &PlannedPath) -> Result<TimedTrajectory, PipelineError> {
    let input = TimingInput::of(m);
    run(&input, path, &[], input.trajectory.smoothing).map(|(trajectory, _)| trajectory)
}

/// Runs the stage; returns the trajectory and the in-process solve time (ms). `acceleration_scale`
/// (`[s, factor]` points, [`Problem::acceleration_scale`]) lowers the acceleration limits along
/// stretches of the path and `smoothing` (s) is the averaging window (the repair loop's,
/// [`super::repair`]); for the timing stage itself no scale and `trajectory { smoothing }`.
pub(super) fn run(
    m: &TimingInput<'_>,
    path: &PlannedPath,
    acceleration_scale: &[[f64; 2]],
    smoothing: f64,
) -> Result<(TimedTrajectory, f64), PipelineError> {
    let started = std::time::Instant::now();
    // Drop repeated vertices (a pair whose waypoints coincide), keeping the waypoint mapping.
    let mut vertices: Vec<Vec<f64>> = Vec::with_capacity(path.points.len());
    let mut new_index = Vec::with_capacity(path.points.len());
    for p in &path.points {
        if vertices.last().is_none_or(|last| chord(last, p) > 1e-12) {
            vertices.push(p.clone());
        }
        new_index.push(vertices.len() - 1);
    }
    if vertices.len() < 2 {
        // Every waypoint is the same configuration: nothing to fly but the hold, a hover.
        return match vertices.first() {
            Some(at) if m.trajectory.hold > 0.0 => {
                Ok((hover(at, m, path.waypoint_indices.len()), started.elapsed().as_secs_f64() * 1e3))
            }
            _ => Err(PipelineError::Toppra(toppra::ToppraError::TooFewWaypoints { count: vertices.len() })),
        };
    }
    // Densify polylines, finer next to sharp corners; remember where each vertex lands.
    let mut knots: Vec<Vec<f64>> = Vec::new();
    let mut vertex_knot = Vec::with_capacity(vertices.len());
    let densify = vertices.len() > 2;
    let sharp: Vec<bool> = (0..vertices.len())
        .map(|i| {
            i > 0
                && i + 1 < vertices.len()
                && turn(&vertices[i - 1], &vertices[i], &vertices[i + 1]) > SHARP_TURN
        })
        .collect();
    for (i, v) in vertices.iter().enumerate() {
        if i > 0 && densify {
            let a = &vertices[i - 1];
            for f in segment_knots(chord(a, v), sharp[i - 1], sharp[i]) {
                knots.push(a.iter().zip(v).map(|(x, y)| x + f * (y - x)).collect());
            }
        }
        vertex_knot.push(knots.len());
        knots.push(v.clone());
    }
    let mut s = Vec::with_capacity(knots.len());
    let mut total = 0.0;
    for (i, k) in knots.iter().enumerate() {
        if i > 0 {
            total += chord(&knots[i - 1], k);
        }
        s.push(total);
    }
    let waypoint_s: Vec<f64> = path.waypoint_indices.iter().map(|&i| s[vertex_knot[new_index[i]]]).collect();

    let max_thrust = THRUST_RESERVE * m.max_rotor_thrust * m.rotor_count as f64;
    let intervals = m.trajectory.gridpoints.max(4 * (knots.len() - 1));
    // TOPP-RA holds the limits at the gridpoints; the refinement cuts the intervals between which the
    // trajectory overshoots one by more than 0.1 % (on the labyrinth a uniform grid of 400 overshoots
    // the acceleration limits by 13 % between gridpoints; refined, by less than 0.1 %).
    let grid = AutoGrid {
        min_intervals: intervals,
        max_intervals: intervals.saturating_mul(MAX_REFINEMENT).max(AutoGrid::default().min_intervals),
        max_violation: LIMIT_TOLERANCE,
        ..AutoGrid::default()
    };
    let mut problem = Problem::new(knots);
    problem.path_parameter = PathParameter::Given(s);
    problem.spline_bc = m.trajectory.spline_bc;
    problem.angular_axes = vec![YAW];
    problem.velocity = Some(m.limits.velocity.iter().map(|&v| Bounds::symmetric(v)).collect());
    problem.acceleration = Some(m.limits.acceleration.iter().map(|&a| Bounds::symmetric(a)).collect());
    // The thrust and tilt limits under the gravity the simulation flies in.
    problem.uav = Some(UavLimits {
        gravity: crate::body::dynamics::GRAVITY,
        ..UavLimits::new(m.mass, max_thrust, m.limits.max_tilt)
    });
    problem.gridpoints = Gridpoints::Auto(grid);
    problem.discretization = m.trajectory.discretization;
    problem.acceleration_scale = acceleration_scale.to_vec();
    let param = toppra::solve(&problem)?;
    let rate = m.trajectory.sample_rate;
    let (timing, samples) = toppra::smooth_within_limits(&problem, param, smoothing, rate)?;
    let (timing, mut samples) = on_the_sample_grid(timing, samples, rate)?;
    let param = &timing;
    // The spline may overshoot a joint limit between knots where the path runs along the limit (by
    // rounding-level amounts: the densified path is straight between corners); keep the samples inside.
    if !m.joint_positions.is_empty() {
        for q in &mut samples.q {
            for (v, [lo, hi]) in q.arm_mut().iter_mut().zip(&m.joint_positions) {
                *v = v.clamp(*lo, *hi);
            }
        }
    }
    let worst_limit = toppra::worst_use(&problem, &samples);
    let mut s_of_samples: Vec<f64> = samples.t.iter().map(|&t| param.path_state(t).s).collect();
    append_hold(&mut samples, &mut s_of_samples, m.trajectory.hold, m.trajectory.sample_rate);
    let solve_ms = started.elapsed().as_secs_f64() * 1e3;
    let trajectory = TimedTrajectory {
        samples,
        s: s_of_samples,
        waypoint_s,
        worst_limit,
        gridpoints: param.base().gridpoints.len() - 1,
    };
    Ok((trajectory, solve_ms))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arrival() -> (SampledTrajectory, Vec<f64>) {
        let samples = SampledTrajectory {
            t: vec![0.0, 0.01, 0.02],
            q: vec![vec![0.0, 1.0], vec![0.1, 1.0], vec![0.15, 1.0]],
            qd: vec![vec![0.0, 0.0], vec![5.0, 0.0], vec![0.0, 0.0]],
            qdd: vec![vec![500.0, 0.0], vec![-500.0, 0.0], vec![-500.0, 0.0]],
        };
        (samples, vec![0.0, 0.5, 1.0])
    }

    #[test]
    #[allow(clippy::needless_range_loop)] // k indexes five parallel sample vectors
    fn a_hold_appends_samples_at_rest_on_the_goal_at_the_rate() {
        let (mut samples, mut s) = arrival();
        append_hold(&mut samples, &mut s, 0.035, 100.0);
        // ceil(0.035 · 100) = 4 samples, 10 ms apart after the last.
        assert_eq!((samples.t.len(), s.len()), (7, 7));
        for (k, s_k) in s.iter().enumerate().skip(3) {
            assert_eq!(samples.t[k], k as f64 / 100.0);
            assert_eq!(samples.q[k], vec![0.15, 1.0]);
            assert_eq!((samples.qd[k].clone(), samples.qdd[k].clone()), (vec![0.0; 2], vec![0.0; 2]));
            assert_eq!(*s_k, 1.0);
        }
    }

    #[test]
    fn a_hold_after_an_end_between_grid_times_stays_on_the_grid() {
        let (mut samples, mut s) = arrival();
        // The end 2.5 ms past a grid time, and 0.3 ms before one: the hold starts on the grid, at
        // least half a period after the end.
        for (end, first) in [(0.0225, 0.03), (0.0297, 0.04)] {
            samples.t[2] = end;
            samples.t.truncate(3);
            samples.q.truncate(3);
            samples.qd.truncate(3);
            samples.qdd.truncate(3);
            s.truncate(3);
            append_hold(&mut samples, &mut s, 0.02, 100.0);
            assert_eq!(&samples.t[3..], &[first, first + 0.01], "end {end}");
        }
    }

    #[test]
    fn knots_are_close_next_to_sharp_corners_only() {
        let at = |knots: &[f64], length: f64| knots.iter().map(|f| f * length).collect::<Vec<f64>>();
        // 1 m, sharp at its end: every 10 cm at most, then 3 cm and 1 cm before the corner.
        let d = at(&segment_knots(1.0, false, true), 1.0);
        assert!((d[d.len() - 1] - 0.99).abs() < 1e-12 && (d[d.len() - 2] - 0.97).abs() < 1e-12, "{d:?}");
        let mut all = vec![0.0];
        all.extend(&d);
        all.push(1.0);
        assert!(all.windows(2).all(|w| w[1] > w[0] && w[1] - w[0] <= DENSIFY_SPACING + 1e-12), "{all:?}");
        // Not sharp: evenly spaced. Too short for corner knots: evenly spaced too.
        assert_eq!(segment_knots(0.3, false, false).len(), 2);
        assert_eq!(segment_knots(0.1, true, true), Vec::<f64>::new());
        assert!((turn(&[0.0, 0.0], &[1.0, 0.0], &[1.0, -1.0]) - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }

    #[test]
    fn no_hold_or_no_rate_appends_nothing() {
        for (hold, rate) in [(0.0, 100.0), (f64::NAN, 100.0), (1.0, 0.0), (f64::INFINITY, 100.0)] {
            let (mut samples, mut s) = arrival();
            append_hold(&mut samples, &mut s, hold, rate);
            assert_eq!((samples.t.len(), s.len()), (3, 3), "hold {hold} at {rate} Hz");
        }
    }
}
