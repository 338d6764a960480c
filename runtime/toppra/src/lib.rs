//! TOPP-RA: time-optimal path parameterisation by reachability analysis, the trajectory stage (paper
//! Sec. III-B).
//!
//! Pham & Pham, "A New Approach to Time-Optimal Path Parameterization based on Reachability Analysis",
//! IEEE T-RO 34(3), 2018. Given waypoints in the control space (x, y, z, ψ, q1..qM), the stage fits a cubic
//! spline q(s) through them ([`spline`]), discretises s on N+1 gridpoints ([`grid`]), writes every limit as
//! linear constraints on (u, x) = (s̈, ṡ²) ([`constraints`]), computes the controllable sets backwards and
//! the greedy path velocities forwards (`passes`, each stage an exact 2-D LP, [`lp2d`]), and turns ṡ(s)
//! into time with constant acceleration per interval ([`parameterize`]); [`smooth`] re-times that
//! bang-bang result jerk-limited, on the same path.
//!
//! ```
//! use amc_toppra::{self as toppra, Bounds, Gridpoints, Problem};
//! let mut problem = Problem::new(vec![vec![0.0, 0.0], vec![1.0, 0.5], vec![2.0, 0.0]]);
//! problem.velocity = Some(vec![Bounds::symmetric(1.0); 2]);
//! problem.acceleration = Some(vec![Bounds::symmetric(2.0); 2]);
//! problem.gridpoints = Gridpoints::Uniform(200);
//! let param = toppra::solve(&problem).unwrap();
//! let samples = toppra::sample(&param, 100.0).unwrap();
//! assert_eq!(*samples.t.last().unwrap(), param.duration());
//! ```
//!
//! Units: waypoints in the axes' units (m, rad), limits in those units per s and per s²; the path
//! parameter s is dimensionless unless chosen as chord length. Angular axes come out unwrapped
//! (continuous, possibly beyond ±π); wrap them where a consumer needs it (the runtime's `base::math::wrap_angle`).
//!
//! Limits hold exactly at the gridpoints. Between them the interpolation scheme (the default) deviates by
//! O(Δ²), and [`Gridpoints::Auto`] (the default) refines the grid until the sampled trajectory stays
//! within 0.1 % of every limit. The collocation scheme imposes an interval's acceleration only at its
//! start, so where an axis turns round (q' = 0 at a gridpoint) its acceleration between gridpoints can
//! exceed the limit several-fold; it exists for comparison with toppra, not for flight.

pub mod check;
pub mod constraints;
mod culprit;
pub mod error;
pub mod grid;
pub mod lp2d;
pub mod parameterize;
mod passes;
pub mod smooth;
pub mod spline;
pub mod trajectory;

use serde::{Deserialize, Serialize};

pub use check::{LimitRef, LimitUse, WorstUse, limit_use, worst_limit_use, worst_use};
pub use constraints::{Bounds, MAX_PATH_VELOCITY, STANDARD_GRAVITY, UavLimits};
pub use culprit::Culprit;
pub use error::{AxisRole, Binding, Boundary, ConstraintRef, LimitKind, Side, ToppraError, UavField};
pub use grid::{AutoGrid, Gridpoints};
pub use parameterize::{MAX_SAMPLES, Parameterization, PathState, Timing, sample};
pub use smooth::{Smoothed, smooth_within_limits};
pub use spline::CubicSpline;

pub use trajectory::{SampledTrajectory, TrajectoryError};

/// Boundary condition of the cubic spline through the path.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum SplineBc {
    NotAKnot,
    Clamped,
    Natural,
}

/// TOPP-RA discretisation scheme (toppra's names).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Discretization {
    Collocation,
    Interpolation,
}

/// Where the waypoints sit on the path parameter s.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum PathParameter {
    /// Uniformly on [0, 1] (toppra's default for a waypoint list).
    #[default]
    Uniform,
    /// Cumulative Euclidean distance between consecutive waypoints over all axes, from 0.
    ChordLength,
    /// These values, one per waypoint, strictly increasing.
    Given(Vec<f64>),
}

/// One time-parameterisation problem.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    /// The path's waypoints: one row of `dof` coordinates each, at least 2.
    pub waypoints: Vec<Vec<f64>>,
    pub path_parameter: PathParameter,
    pub spline_bc: SplineBc,
    /// Axes that are angles (rad), unwrapped before the fit so that the path takes the short way round.
    pub angular_axes: Vec<usize>,
    /// Per-axis velocity limits (`dof` entries), or none.
    pub velocity: Option<Vec<Bounds>>,
    /// Per-axis acceleration limits (`dof` entries), or none.
    pub acceleration: Option<Vec<Bounds>>,
    /// The UAV's thrust and tilt limits on the position axes, or none.
    pub uav: Option<UavLimits>,
    pub gridpoints: Gridpoints,
    pub discretization: Discretization,
    /// Path velocity ṡ at the start and at the end (≥ 0; 0 is rest to rest).
    pub start_sd: f64,
    pub end_sd: f64,
    /// An upper bound on the path velocity ṡ along the path: `[s_j, ṡ_max_j]` with increasing `s_j`,
    /// interpolated linearly between them and held beyond the ends; empty: none. The jerk-limited
    /// re-timing ([`smooth_within_limits`]) sets it where the averaged timing needs a slower pass.
    pub(crate) sd_cap: Vec<[f64; 2]>,
    /// A factor on every axis' acceleration bounds along the path, `[s_j, factor_j]` with increasing
    /// `s_j`, interpolated linearly between them and held beyond the ends (clamped to `[0, 1]`); empty:
    /// 1 everywhere. A repair slows the path's accelerations (and with them the jerk of a moving-average
    /// timing, `Δs̈/τ`) only where a stretch needs it, leaving the rest time-optimal.
    pub acceleration_scale: Vec<[f64; 2]>,
}

impl Problem {
    /// A rest-to-rest problem through `waypoints` with uniform s, a not-a-knot spline, automatic
    /// gridpoints, the interpolation scheme and no limits yet.
    pub fn new(waypoints: Vec<Vec<f64>>) -> Problem {
        Problem {
            waypoints,
            path_parameter: PathParameter::Uniform,
            spline_bc: SplineBc::NotAKnot,
            angular_axes: Vec::new(),
            velocity: None,
            acceleration: None,
            uav: None,
            gridpoints: Gridpoints::default(),
            discretization: Discretization::Interpolation,
            start_sd: 0.0,
            end_sd: 0.0,
            sd_cap: Vec::new(),
            acceleration_scale: Vec::new(),
        }
    }

    /// The path q(s) this problem describes: angular axes unwrapped, s placed, spline fitted.
    pub fn path(&self) -> Result<CubicSpline, ToppraError> {
        let dof = spline::check_waypoints(&self.waypoints)?;
        for &axis in &self.angular_axes {
            if axis >= dof {
                return Err(ToppraError::AxisOutOfRange { axis, dof, role: AxisRole::Angular });
            }
        }
        let mut waypoints = self.waypoints.clone();
        spline::unwrap_angles(&mut waypoints, &self.angular_axes);
        let knots = match &self.path_parameter {
            PathParameter::Uniform => spline::uniform_parameter(waypoints.len()),
            PathParameter::ChordLength => spline::chord_length(&waypoints)?,
            PathParameter::Given(s) => s.clone(),
        };
        CubicSpline::new(&knots, &waypoints, self.spline_bc)
    }

    fn validate(&self, dof: usize) -> Result<(), ToppraError> {
        if let Some(v) = &self.velocity {
            constraints::validate_limits(LimitKind::Velocity, v, dof)?;
        }
        if let Some(a) = &self.acceleration {
            constraints::validate_limits(LimitKind::Acceleration, a, dof)?;
        }
        if let Some(u) = &self.uav {
            u.validate(dof)?;
        }
        if self.velocity.is_none() && self.acceleration.is_none() && self.uav.is_none() {
            return Err(ToppraError::NoConstraints);
        }
        for (boundary, value) in [(Boundary::Start, self.start_sd), (Boundary::End, self.end_sd)] {
            // Above MAX_PATH_VELOCITY no path velocity is reachable anyway, and ṡ² would overflow to
            // infinity beyond about 1.3e154, where comparisons against it stop meaning anything.
            if !(value.is_finite() && (0.0..=MAX_PATH_VELOCITY).contains(&value)) {
                return Err(ToppraError::InvalidBoundaryVelocity { boundary, value });
            }
        }
        Ok(())
    }
}

/// Solves the problem: the time-optimal ṡ at every gridpoint and its parameterisation in time.
///
/// With [`Gridpoints::Auto`] the grid is refined where the trajectory overshoots a limit between
/// gridpoints (see [`AutoGrid`]; a refined grid that cannot be solved leaves the coarser solution, whose
/// overshoot [`worst_use`] measures); uniform and explicit grids are used as given, as toppra does.
///
/// Errors name the waypoint, axis or limit at fault for bad input, and the gridpoint, s and the binding
/// constraints for infeasible problems.
pub fn solve(problem: &Problem) -> Result<Parameterization, ToppraError> {
    let path = problem.path()?;
    problem.validate(path.dof())?;
    let s = grid::gridpoints(&problem.gridpoints, &path)?;
    solve_from_grid(problem, path, s)
}

/// [`solve`] again for `problem` on the path and grid of `previous`, a solution of the same problem
/// with other path-velocity caps: its grid is already refined where the path needs it, so only the
/// caps' own overshoots are refined further.
pub(crate) fn solve_again(
    problem: &Problem,
    previous: &Parameterization,
) -> Result<Parameterization, ToppraError> {
    solve_from_grid(problem, previous.path.clone(), previous.gridpoints.clone())
}

/// Both passes on the grid `s`, then, for [`Gridpoints::Auto`], its refinement rounds.
fn solve_from_grid(
    problem: &Problem,
    path: CubicSpline,
    s: Vec<f64>,
) -> Result<Parameterization, ToppraError> {
    let refine = match &problem.gridpoints {
        Gridpoints::Auto(cfg) => Some(*cfg),
        _ => None,
    };
    let (xs, sets) = solve_on_grid(problem, &path, &s)?;
    let mut param = Parameterization::from_squared_velocities(path.clone(), s, &xs, sets)?;
    let Some(cfg) = refine else { return Ok(param) };
    for _ in 0..cfg.refinements {
        let over = overshooting_intervals(problem, &param, cfg.max_violation);
        let added: usize = over.iter().map(|c| c.pieces - 1).sum();
        if over.is_empty() || param.gridpoints.len() - 1 + added > cfg.max_intervals {
            break;
        }
        let s = grid::split_intervals(&param.gridpoints, &over);
        // A refinement only improves a solution: where the finer discretisation is not controllable
        // (collocation holds the limits to first order only, and a cut interval next to a long one can
        // leave no admissible path acceleration), the coarser solution stands.
        let Ok((xs, sets)) = solve_on_grid(problem, &path, &s) else { break };
        let Ok(finer) = Parameterization::from_squared_velocities(path.clone(), s, &xs, sets) else { break };
        param = finer;
    }
    Ok(param)
}

/// Both passes on one grid: x = ṡ² at every gridpoint and the controllable sets.
fn solve_on_grid(
    problem: &Problem,
    path: &CubicSpline,
    s: &[f64],
) -> Result<(Vec<f64>, Vec<[f64; 2]>), ToppraError> {
    let data = constraints::StageData::new(path, s, problem);
    let controllable = passes::backward(&data, problem.end_sd * problem.end_sd)?;
    let xs = passes::forward(&data, &controllable, problem.start_sd * problem.start_sd)?;
    Ok((xs, controllable.sets))
}

/// The intervals where the trajectory exceeds a limit by more than `tolerance` (relative), each with
/// the number of parts to cut it into ([`AutoGrid`]).
///
/// On interval i (constant path acceleration u = s̈ᵢ, so ṡ² = xᵢ + 2u·σ with σ = s − sᵢ) and within one
/// spline segment (τ = s − s_k = σ + δ, q' = 3c₃τ² + 2c₂τ + c₁, q'' = 6c₃τ + 2c₂), each axis'
/// acceleration q̈ = q''·ṡ² + q'·u is a quadratic in σ, with its vertex where
/// dq̈/dσ = 6c₃xᵢ + 30c₃uσ + 18c₃uδ + 6c₂u = 0, i.e. σ* = −(c₃xᵢ + 3c₃uδ + c₂u)/(5c₃u). Checking the
/// piece ends and every axis' vertex therefore finds the exact acceleration maximum; velocities (and the
/// UAV limits, functions of q̈) are also checked at seven interior points of each piece.
fn overshooting_intervals(problem: &Problem, param: &Parameterization, tolerance: f64) -> Vec<grid::Split> {
    let dof = param.dof();
    let (mut q, mut qd, mut qdd) = (vec![0.0; dof], vec![0.0; dof], vec![0.0; dof]);
    let mut candidates = Vec::new();
    let mut out = Vec::new();
    let knots = param.path.knots();
    for i in 0..param.sdd.len() {
        let (s0, s1) = (param.gridpoints[i], param.gridpoints[i + 1]);
        let (x0, u) = (param.sd[i] * param.sd[i], param.sdd[i]);
        candidates.clear();
        // Pieces of [s0, s1] between the spline's knots.
        let mut piece_start = s0;
        let inner = knots.iter().copied().filter(|&k| k > s0 && k < s1);
        for piece_end in inner.chain(std::iter::once(s1)) {
            let k = param.path.segment(0.5 * (piece_start + piece_end));
            let knot = knots.get(k).copied().unwrap_or(s0);
            candidates.push(piece_start);
            for f in 1..8 {
                candidates.push(piece_start + f as f64 / 8.0 * (piece_end - piece_start));
            }
            for j in 0..dof {
                let Some([c3, c2, _, _]) = param.path.coefficients(k, j) else { continue };
                let delta = s0 - knot;
                let denominator = 5.0 * c3 * u;
                if denominator.abs() > 1e-300 {
                    let sigma = -(c3 * x0 + 3.0 * c3 * u * delta + c2 * u) / denominator;
                    let s = s0 + sigma;
                    if s > piece_start && s < piece_end {
                        candidates.push(s);
                    }
                }
            }
            piece_start = piece_end;
        }
        candidates.push(s1);
        let worst = candidates.iter().fold(0.0_f64, |worst, &s| {
            let x = (x0 + 2.0 * u * (s - s0)).max(0.0);
            param.path.eval(s, &mut q, &mut qd, &mut qdd);
            for (d1, d2) in qd.iter_mut().zip(qdd.iter_mut()) {
                *d2 = *d1 * u + *d2 * x;
                *d1 *= x.sqrt();
            }
            worst.max(check::limit_use(problem, &qd, &qdd).worst())
        });
        if worst > 1.0 + tolerance {
            // ⌈excess / tolerance⌉ parts: the overshoot shrinks about linearly with the length.
            let parts = ((worst - 1.0) / tolerance).ceil();
            let pieces =
                if parts < grid::MAX_PIECES as f64 { (parts as usize).max(2) } else { grid::MAX_PIECES };
            out.push(grid::Split { interval: i, pieces });
        }
    }
    out
}
