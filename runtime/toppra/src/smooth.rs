//! Jerk-limited timing of a time-optimal parameterisation: its path position averaged over a moving
//! window (an FIR filter on s(t), after Biagiotti & Melchiorri, *Trajectory Planning for Automatic
//! Machines and Robots*, Springer 2008, §4.6 "trajectories via FIR filters").
//!
//! TOPP-RA's result is bang-bang: s̈ is constant per interval and jumps between intervals, so the
//! reference acceleration of every axis steps, and a multirotor, whose tilt follows its acceleration,
//! would have to tilt instantly. With the window τ (s) and s(t) extended by its end values outside
//! `[0, T]` (at rest there),
//!
//! `s̃(t) = (1/τ) ∫_{t−τ}^{t} s(u) du`, `s̃'(t) = (s(t) − s(t − τ))/τ`, `s̃''(t) = (ṡ(t) − ṡ(t − τ))/τ`,
//!
//! for `t ∈ [0, T + τ]`: s̃ is monotone and runs over the same path from rest to rest, its acceleration
//! is continuous, and its jerk `(s̈(t) − s̈(t − τ))/τ` is bounded by `(max s̈ − min s̈)/τ`. The path (the
//! geometry the planner checked) is unchanged; only the timing is. Averaging keeps ṡ and s̈ within their
//! ranges over the window but at other path positions, so the per-axis limits, which TOPP-RA met
//! exactly, are exceeded where the path bends (by 81 % in acceleration on the labyrinth with a 0.8 s
//! window). [`smooth_within_limits`] then caps the path velocity where the average exceeded a limit and
//! solves TOPP-RA again (local slow-downs), and slows what is left over uniformly (t → k·t scales
//! velocities by 1/k and accelerations by 1/k²) until the sampled trajectory meets the limits again.

use super::Problem;
use super::error::ToppraError;
use super::parameterize::{Parameterization, PathState, Timing};
use crate::SampledTrajectory;

/// A parameterisation re-timed by the moving average of its path position over `window` seconds,
/// then slowed uniformly by `stretch` ≥ 1.
#[derive(Debug, Clone, PartialEq)]
pub struct Smoothed {
    base: Parameterization,
    window: f64,
    stretch: f64,
    /// `∫_0^{t_i} s dt` at every gridpoint time.
    integral: Vec<f64>,
}

impl Smoothed {
    /// The moving average of `base` over `window` (s, > 0 and finite; anything else leaves the timing as
    /// it is), without stretch.
    pub fn new(base: Parameterization, window: f64) -> Smoothed {
        let window = if window.is_finite() && window > 0.0 { window } else { 0.0 };
        let mut integral = Vec::with_capacity(base.times.len());
        let mut total = 0.0;
        integral.push(0.0);
        for i in 0..base.sdd.len() {
            total += interval_integral(&base, i, base.times[i + 1] - base.times[i]);
            integral.push(total);
        }
        Smoothed { base, window, stretch: 1.0, integral }
    }

    /// The same timing slowed down by `factor` ≥ 1 (smaller factors are taken as 1).
    pub fn stretched(mut self, factor: f64) -> Smoothed {
        self.stretch = if factor.is_finite() { factor.max(1.0) } else { 1.0 };
        self
    }

    /// The time-optimal parameterisation it was built from.
    pub fn base(&self) -> &Parameterization {
        &self.base
    }

    /// The averaging window (s; 0: the time-optimal timing itself).
    pub fn window(&self) -> f64 {
        self.window
    }

    /// The uniform slow-down applied after averaging.
    pub fn stretch(&self) -> f64 {
        self.stretch
    }

    /// Duration (s): the base's plus the window, times the stretch.
    pub fn duration(&self) -> f64 {
        (self.base.duration() + self.window) * self.stretch
    }

    /// `∫_0^t s(u) du` of the base, with s held at its end values outside `[0, T]`.
    fn integral_at(&self, t: f64) -> f64 {
        let base = &self.base;
        let n = base.sdd.len();
        let (first, last) = self.ends();
        if t <= 0.0 || n == 0 {
            return first * t.min(0.0);
        }
        let duration = base.duration();
        if t >= duration {
            return self.integral[n] + last * (t - duration);
        }
        let i = base.times.partition_point(|&ti| ti <= t).saturating_sub(1).min(n - 1);
        self.integral[i] + interval_integral(base, i, t - base.times[i])
    }

    /// The path parameter at the start and at the end.
    fn ends(&self) -> (f64, f64) {
        let first = self.base.gridpoints.first().copied().unwrap_or(0.0);
        (first, self.base.gridpoints.last().copied().unwrap_or(first))
    }

    /// The base's state at `t`, at rest at its ends outside `[0, T]`.
    fn extended(&self, t: f64) -> PathState {
        let (first, last) = self.ends();
        if t <= 0.0 {
            PathState { s: first, sd: 0.0, sdd: 0.0 }
        } else if t >= self.base.duration() {
            PathState { s: last, sd: 0.0, sdd: 0.0 }
        } else {
            self.base.path_state(t)
        }
    }

    /// s̃(t), its rate and acceleration (per second of the re-timed trajectory); t clamped to
    /// `[0, duration]`, the end exactly the path's end.
    pub fn path_state(&self, t: f64) -> PathState {
        let k = self.stretch;
        if self.window <= 0.0 {
            let p = self.base.path_state(t / k);
            return PathState { s: p.s, sd: p.sd / k, sdd: p.sdd / (k * k) };
        }
        let (first, last) = self.ends();
        if self.base.sdd.is_empty() || t >= self.duration() || t.is_nan() {
            return PathState { s: last, sd: 0.0, sdd: 0.0 };
        }
        let (u, w) = (t.max(0.0) / k, self.window);
        let (now, before) = (self.extended(u), self.extended(u - w));
        let s = ((self.integral_at(u) - self.integral_at(u - w)) / w).clamp(first, last);
        let sd = ((now.s - before.s) / w).max(0.0);
        let sdd = (now.sd - before.sd) / w;
        PathState { s, sd: sd / k, sdd: sdd / (k * k) }
    }
}

impl Timing for Smoothed {
    fn duration(&self) -> f64 {
        Smoothed::duration(self)
    }

    fn dof(&self) -> usize {
        self.base.dof()
    }

    /// q(t), q̇(t), q̈(t) by the chain rule on the path: `q̇ = q'(s̃) ṡ̃`, `q̈ = q'(s̃) s̈̃ + q''(s̃) ṡ̃²`.
    fn state_at(&self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) {
        self.base.path_state_at(self.path_state(t), q, qd, qdd);
    }
}

/// The timing to fly and its samples at `rate` (Hz): `param` itself without a window; with one, its
/// moving average over `window` (s), brought back within the problem's axis limits where the average
/// exceeds them.
///
/// Averaging keeps ṡ within its range over the window but moves it along the path: where the path bends
/// sharply the average runs faster through the bend than TOPP-RA allowed there (ṡ̃(t) is the mean of ṡ
/// over `[t − τ, t]`, while the bound ṡ_max(s) dips at the bend). So, first, local slow-downs: a sample
/// using `u > 1` of a limit (`u = max(v_use, √a_use, √tilt_use, √thrust_use)`: velocities scale with ṡ,
/// accelerations about with ṡ²) caps ṡ at `ṡ_i/u` on every gridpoint of the path the window averaged
/// there, and TOPP-RA is solved again under those caps ([`Problem`]'s path-velocity cap) and averaged
/// again, for at most [`MAX_LOCAL_ROUNDS`] rounds. What remains over a limit is then removed by slowing
/// the whole trajectory uniformly by `k = max(1, v_use, √a_use)` (velocities scale by 1/k,
/// accelerations by 1/k², and the tilt and thrust a smaller acceleration needs shrink too), repeated on
/// the new samples until they meet the limits.
pub fn smooth_within_limits(
    problem: &Problem,
    param: Parameterization,
    window: f64,
    rate: f64,
) -> Result<(Smoothed, SampledTrajectory), ToppraError> {
    smooth_with_local_rounds(problem, param, window, rate, MAX_LOCAL_ROUNDS)
}

/// [`smooth_within_limits`] with at most `rounds` local slow-down rounds.
fn smooth_with_local_rounds(
    problem: &Problem,
    param: Parameterization,
    window: f64,
    rate: f64,
    rounds: usize,
) -> Result<(Smoothed, SampledTrajectory), ToppraError> {
    let timing = Smoothed::new(param, window);
    let samples = super::sample(&timing, rate)?;
    if timing.window() <= 0.0 {
        return Ok((timing, samples));
    }
    let (mut timing, mut samples) = (timing, samples);
    let mut capped = problem.clone();
    for _ in 0..rounds {
        let Some(caps) = local_caps(problem, &timing, &samples, &capped.sd_cap) else { break };
        capped.sd_cap = caps;
        // A cap only lowers the bound on ṡ, so the problem stays feasible; should the solve still fail,
        // the uniform slow-down below takes over from the last timing.
        let Ok(param) = super::solve_again(&capped, &timing.base) else { break };
        timing = Smoothed::new(param, window);
        samples = super::sample(&timing, rate)?;
    }
    // The slowed samples fall at other instants of the averaged motion, where it may peak a little
    // higher: slow down again until they meet the limits.
    for _ in 0..MAX_STRETCHES {
        let used = super::worst_limit_use(problem, &samples);
        let needed = used.velocity.max(used.acceleration.sqrt());
        if needed <= 1.0 {
            break;
        }
        // A part per million more, so that the next samples do not peak a rounding error above.
        let stretch = timing.stretch() * needed * (1.0 + 1e-6);
        timing = timing.stretched(stretch);
        samples = super::sample(&timing, rate)?;
    }
    Ok((timing, samples))
}

/// Local slow-down rounds of [`smooth_within_limits`] (measured: the labyrinth with a 0.8 s window and
/// the greenhouse with 150 ms take 3 each).
pub const MAX_LOCAL_ROUNDS: usize = 6;

/// Local slow-downs take a violation this much (relative) or more; smaller ones are left to the uniform
/// stretch, which removes them at a negligible cost in time.
const LOCAL_THRESHOLD: f64 = 1e-3;

/// The path-velocity caps that slow `timing` (unstretched) where its samples exceed a limit, at every
/// gridpoint of its base, combined with the caps `previous` already set; `None` when no sample exceeds
/// a limit by [`LOCAL_THRESHOLD`].
fn local_caps(
    problem: &Problem,
    timing: &Smoothed,
    samples: &SampledTrajectory,
    previous: &[[f64; 2]],
) -> Option<Vec<[f64; 2]>> {
    let base = &timing.base;
    let last = base.gridpoints.len().checked_sub(1)?;
    let mut factor = vec![1.0_f64; base.gridpoints.len()];
    let mut any = false;
    for ((&t, qd), qdd) in samples.t.iter().zip(&samples.qd).zip(&samples.qdd) {
        let used = super::limit_use(problem, qd, qdd);
        let u = used.velocity.max(used.acceleration.sqrt()).max(used.tilt.sqrt()).max(used.thrust.sqrt());
        if u.is_nan() || u <= 1.0 + LOCAL_THRESHOLD {
            continue;
        }
        any = true;
        // The stretch of path the window averaged into this sample, one gridpoint wider on each side.
        let (s_lo, s_hi) = (timing.extended(t - timing.window).s, timing.extended(t).s);
        let lo = base.gridpoints.partition_point(|&s| s < s_lo).saturating_sub(1);
        let hi = base.gridpoints.partition_point(|&s| s <= s_hi).min(last).max(lo);
        for f in &mut factor[lo.min(last)..=hi] {
            *f = f.max(u * (1.0 + LOCAL_THRESHOLD));
        }
    }
    if !any {
        return None;
    }
    let caps = base
        .gridpoints
        .iter()
        .zip(&base.sd)
        .zip(&factor)
        .map(|((&s, &sd), &f)| {
            let before = super::constraints::interpolate_cap(previous, s);
            [s, if f > 1.0 { before.min(sd / f) } else { before }]
        })
        .collect();
    Some(caps)
}

/// Most slow-downs [`smooth_within_limits`] applies after the local rounds.
const MAX_STRETCHES: usize = 4;

/// `∫ s dt` over the first `tau` seconds of interval i: `s_i τ + ṡ_i τ²/2 + s̈_i τ³/6`.
fn interval_integral(base: &Parameterization, i: usize, tau: f64) -> f64 {
    base.gridpoints[i] * tau + 0.5 * base.sd[i] * tau * tau + base.sdd[i] * tau * tau * tau / 6.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate as toppra;
    use crate::{Bounds, Gridpoints, Problem};

    fn problem() -> Problem {
        let mut problem = Problem::new(vec![vec![0.0, 0.0], vec![1.0, 0.5], vec![2.0, 0.0], vec![2.5, 1.0]]);
        problem.velocity = Some(vec![Bounds::symmetric(1.0); 2]);
        problem.acceleration = Some(vec![Bounds::symmetric(2.0); 2]);
        problem.gridpoints = Gridpoints::Uniform(200);
        problem
    }

    fn time_optimal() -> Parameterization {
        toppra::solve(&problem()).unwrap()
    }

    /// Whatever the window and the rate, the samples meet the axis limits with the uniform slow-down
    /// alone (no local rounds), which is repeated where the slowed samples fall on higher peaks of the
    /// averaged motion than the first ones.
    #[test]
    fn the_uniformly_slowed_samples_meet_the_limits() {
        let problem = problem();
        let mut slowed_again = 0;
        for window in [0.05, 0.1, 0.2, 0.3, 0.45, 0.8] {
            for rate in [37.0, 50.0, 100.0, 250.0] {
                let (timing, samples) =
                    smooth_with_local_rounds(&problem, time_optimal(), window, rate, 0).unwrap();
                let used = toppra::worst_limit_use(&problem, &samples);
                assert!(
                    used.velocity <= 1.0 && used.acceleration <= 1.0,
                    "{window} s at {rate} Hz: {used:?}"
                );
                let once = Smoothed::new(time_optimal(), window);
                let first = toppra::worst_limit_use(&problem, &toppra::sample(&once, rate).unwrap());
                if timing.stretch() > first.velocity.max(first.acceleration.sqrt()).max(1.0) {
                    slowed_again += 1;
                }
            }
        }
        assert!(slowed_again > 0, "one slow-down sufficed everywhere: the repetition is untested");
    }

    /// With the local slow-downs (capping ṡ only where the average exceeds a limit, and solving
    /// again) the samples meet the limits too, and the trajectory is never longer than when slowed
    /// uniformly: for the wider windows, whose averages cut the path's corners most, the time the
    /// slow-down adds (beyond the time-optimal duration plus the window) is less than 70 % of the
    /// uniform slow-down's (measured 32 % to 58 %).
    #[test]
    fn local_slow_downs_meet_the_limits_in_less_time_than_a_uniform_one() {
        let problem = problem();
        for window in [0.05, 0.1, 0.2, 0.3, 0.45, 0.8] {
            for rate in [37.0, 50.0, 100.0, 250.0] {
                let (local, samples) = smooth_within_limits(&problem, time_optimal(), window, rate).unwrap();
                let used = toppra::worst_limit_use(&problem, &samples);
                assert!(
                    used.velocity <= 1.0 && used.acceleration <= 1.0,
                    "{window} s at {rate} Hz: {used:?}"
                );
                let (uniform, _) =
                    smooth_with_local_rounds(&problem, time_optimal(), window, rate, 0).unwrap();
                let (t_local, t_uniform) = (local.duration(), uniform.duration());
                assert!(
                    t_local <= t_uniform * (1.0 + 1e-9),
                    "{window} s at {rate} Hz: {t_local} s > {t_uniform} s"
                );
                // The slow-down's cost: the time beyond the time-optimal duration plus the window.
                let floor = time_optimal().duration() + window;
                let (cost_local, cost_uniform) = (t_local - floor, t_uniform - floor);
                if window >= 0.2 {
                    assert!(
                        cost_local < 0.7 * cost_uniform,
                        "{window} s: {cost_local} s vs {cost_uniform} s"
                    );
                }
                // The local rounds leave at most a rounding-level stretch.
                assert!(local.stretch() < 1.01, "{window} s at {rate} Hz: stretch {}", local.stretch());
            }
        }
    }

    /// A path-velocity cap bounds ṡ at every gridpoint, interpolated between its points, and leaves the
    /// solution alone where it does not bind.
    #[test]
    fn a_path_velocity_cap_bounds_the_path_velocity_where_it_is_set() {
        let free = time_optimal();
        let peak = free.sd.iter().copied().fold(0.0, f64::max);
        let mut capped = problem();
        // Half the peak over s ∈ [0.4, 0.6] (the path runs over s ∈ [0, 1]), ramping from no cap at
        // 0.2 and back at 0.8.
        let (none, half) = (10.0 * peak, 0.5 * peak);
        capped.sd_cap = vec![[0.2, none], [0.4, half], [0.6, half], [0.8, none]];
        let slow = toppra::solve(&capped).unwrap();
        for (&s, &sd) in slow.gridpoints.iter().zip(&slow.sd) {
            let cap = crate::constraints::interpolate_cap(&capped.sd_cap, s);
            assert!(sd <= cap * (1.0 + 1e-9), "ṡ({s}) = {sd} above the cap {cap}");
        }
        let at = |p: &Parameterization, s: f64| p.sd[p.gridpoints.partition_point(|&g| g < s)];
        assert!(at(&free, 0.5) > half * 1.01, "the cap must bind in this test");
        assert!((at(&slow, 0.5) - half).abs() < 1e-9 * peak);
        assert!(slow.duration() > free.duration());
        // Before the ramp the cap does not bind: the start accelerates as fast as without it.
        assert_eq!(at(&slow, 0.02), at(&free, 0.02));
        // Out-of-range points hold their end values; NaN and negative caps mean standing still.
        assert_eq!(crate::constraints::interpolate_cap(&capped.sd_cap, -1.0), none);
        assert_eq!(crate::constraints::interpolate_cap(&[[0.0, f64::NAN]], 0.0), 0.0);
        assert_eq!(crate::constraints::interpolate_cap(&[[0.0, -1.0]], 0.0), 0.0);
        assert_eq!(crate::constraints::interpolate_cap(&[], 0.0), crate::MAX_PATH_VELOCITY);
    }

    /// An acceleration scale lowers every axis' acceleration bounds where it is set (here to half over
    /// s ∈ [0.3, 0.7], ramping from 1 at 0.2 and back at 0.8), and leaves the timing alone before it.
    #[test]
    fn an_acceleration_scale_lowers_the_acceleration_limits_where_it_is_set() {
        let free = time_optimal();
        let mut scaled = problem();
        scaled.acceleration_scale = vec![[0.2, 1.0], [0.3, 0.5], [0.7, 0.5], [0.8, 1.0]];
        let slow = toppra::solve(&scaled).unwrap();
        let worst_inside = |p: &Parameterization| {
            let samples = toppra::sample(p, 2000.0).unwrap();
            let mut worst: f64 = 0.0;
            for (k, &t) in samples.t.iter().enumerate() {
                let s = p.path_state(t).s;
                if (0.3..=0.7).contains(&s) {
                    worst = samples.qdd[k].iter().fold(worst, |w, a| w.max(a.abs()));
                }
            }
            worst
        };
        let (before, after) = (worst_inside(&free), worst_inside(&slow));
        assert!(before > 1.5, "the limit (2) must bind inside in this test: {before}");
        assert!(after <= 1.0 * 1.02, "half the limit inside: {after}");
        assert!(slow.duration() > free.duration());
        let at = |p: &Parameterization, s: f64| p.sd[p.gridpoints.partition_point(|&g| g < s)];
        assert_eq!(at(&slow, 0.02), at(&free, 0.02), "before the scale the start is as fast");
        // Out of range: the end values held; NaN counts as no change, the factors clamped to [0, 1].
        assert_eq!(crate::constraints::interpolate_scale(&scaled.acceleration_scale, 5.0), 1.0);
        assert_eq!(crate::constraints::interpolate_scale(&[[0.0, f64::NAN]], 0.0), 1.0);
        assert_eq!(crate::constraints::interpolate_scale(&[[0.0, 3.0]], 0.0), 1.0);
        assert_eq!(crate::constraints::interpolate_scale(&[[0.0, -1.0]], 0.0), 0.0);
        assert_eq!(crate::constraints::interpolate_scale(&[], 0.0), 1.0);
        assert!(
            (crate::constraints::interpolate_scale(&scaled.acceleration_scale, 0.25) - 0.75).abs() < 1e-12
        );
    }

    fn times(duration: f64, n: usize) -> impl Iterator<Item = f64> {
        (0..=n).map(move |k| duration * k as f64 / n as f64)
    }

    #[test]
    fn the_average_runs_the_path_from_rest_to_rest_with_continuous_acceleration_and_bounded_jerk() {
        let base = time_optimal();
        let window = 0.3;
        let (lo, hi) = base.sdd.iter().fold((0.0f64, 0.0f64), |(lo, hi), &a| (lo.min(a), hi.max(a)));
        let jerk_bound = (hi - lo) / window;
        let smooth = Smoothed::new(base.clone(), window);
        assert!((smooth.duration() - base.duration() - window).abs() < 1e-12);
        let (start, end) = (smooth.path_state(0.0), smooth.path_state(smooth.duration()));
        assert_eq!((start.s, start.sd, start.sdd), (0.0, 0.0, 0.0));
        assert_eq!((end.s, end.sd, end.sdd), (*base.gridpoints.last().unwrap(), 0.0, 0.0));
        let h = 1e-6;
        let mut previous = smooth.path_state(0.0);
        for t in times(smooth.duration(), 4000).skip(1) {
            let p = smooth.path_state(t);
            assert!(p.s >= previous.s && p.sd >= 0.0, "monotone at t = {t}");
            previous = p;
            if t + h >= smooth.duration() {
                continue;
            }
            let (before, after) = (smooth.path_state(t - h), smooth.path_state(t + h));
            // The closed-form rate and acceleration are the derivatives of the position and the rate.
            assert!(((after.s - before.s) / (2.0 * h) - p.sd).abs() < 1e-6, "ṡ at t = {t}");
            assert!(((after.sd - before.sd) / (2.0 * h) - p.sdd).abs() < 1e-5, "s̈ at t = {t}");
            // No acceleration step: over 2h it changes by at most the jerk bound times 2h.
            assert!((after.sdd - before.sdd).abs() <= jerk_bound * 2.0 * h + 1e-9, "jerk at t = {t}");
        }
        // The time-optimal timing itself steps (what the average removes).
        let steps = base.sdd.windows(2).map(|w| (w[1] - w[0]).abs()).fold(0.0, f64::max);
        assert!(steps > jerk_bound * 2.0 * h + 1e-9);
    }

    #[test]
    fn no_window_is_the_time_optimal_timing_and_a_stretch_slows_it_uniformly() {
        let base = time_optimal();
        let plain = Smoothed::new(base.clone(), 0.0);
        for t in times(base.duration(), 97) {
            assert_eq!(plain.path_state(t), base.path_state(t));
        }
        let smooth = Smoothed::new(base.clone(), 0.25);
        let slow = smooth.clone().stretched(2.0);
        assert!((slow.duration() - 2.0 * smooth.duration()).abs() < 1e-12);
        for t in times(smooth.duration(), 101) {
            let (a, b) = (smooth.path_state(t), slow.path_state(2.0 * t));
            assert!((a.s - b.s).abs() < 1e-12);
            assert!((a.sd - 2.0 * b.sd).abs() < 1e-12 && (a.sdd - 4.0 * b.sdd).abs() < 1e-12);
        }
        assert_eq!(smooth.clone().stretched(0.5).stretch(), 1.0);
        assert_eq!(Smoothed::new(base, f64::NAN).window(), 0.0);
    }
}
