//! Inverse kinematics of the arm in its base frame `L0`: position-only or weighted full-pose targets, joint
//! limits always respected, warm-started from the previous trajectory sample, the solution closest to the
//! previous configuration among several (paper Sec. III-C2), and the best approximate solution with its
//! residual when no exact one exists.
//!
//! # Method
//! Box-constrained Levenberg–Marquardt on the weighted task residual (Levenberg 1944, Marquardt 1963; for
//! IK: Sugihara, *Solvability-unconcerned inverse kinematics by the Levenberg–Marquardt method*, IEEE
//! T-RO 2011). With `e = [w_p·(p* − p(q)); w_o·log(R*·R(q)ᵀ)]` (position error in m, orientation error as a
//! rotation vector in rad, both in `L0`) and `J̃` the geometric Jacobian ([`crate::body::kinematics::ArmChain`])
//! with its rows scaled by the same weights, each iteration solves
//! - `(J̃ᵀJ̃ + μI)·Δq = J̃ᵀe` when the arm has no more joints than task rows (M ≤ 3 for a position
//!   target, M ≤ 6 for a pose), i.e. damped Gauss–Newton on `½|e|²`;
//! - `Δq = d + J̃ᵀ(J̃J̃ᵀ + μI)⁻¹(e − J̃d)` with `d = α·(q_prev − q)` when the arm is redundant for the task:
//!   as μ → 0 this is the linearised `min |q + Δq − q_prev|` subject to `J̃Δq = e`, so the iteration
//!   converges to an exact solution that is (locally) the closest to the previous configuration.
//!
//! μ follows Marquardt's rule (÷10 after a step that lowers the cost, ×10 after one that does not), relative
//! to the largest diagonal entry of the normal matrix, so the iteration is Gauss–Newton near a regular
//! solution and gradient descent near singular configurations. Joint limits: the step is projected onto
//! the limit box, and joints at a bound whose step points outward are frozen (removed from the normal
//! equations) for that iteration (an active-set projected method).
//!
//! # Which solution
//! The first start is the previous configuration (clamped into the limits): on a finely sampled
//! trajectory the warm-started Newton iteration converges to the solution branch continuous with the
//! previous sample, which is the closest one. If that start does not reach an exact solution (or
//! [`IkOptions::exhaustive`] is set) up to [`IkOptions::restarts`] further deterministic starts (a Halton
//! sequence over the limit box) are tried, and the answer is: the exact solution closest to the previous
//! configuration if any start found one, else the configuration of least residual cost (ties, within
//! 1e-12 relative, broken by distance to the previous configuration). The report says which.
//!
//! # Hot path
//! [`ArmIk`] is built once per arm; [`ArmIk::solve`] does not allocate (all work buffers live in the
//! solver, so it takes `&mut self`; clone the solver for parallel use).

mod error;

pub use error::IkError;

use crate::base::math::{Iso3, Mat3, Vec3, Vec6, chord};
use crate::base::model::{Arm, JointKind};
use crate::body::kinematics::{ArmChain, MatPose, rotation_vector};

/// An IK target: the desired end-effector pose in the arm base frame `L0` (`ᵈT_L0_ee`, paper eq. 7).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum IkTarget {
    /// Only the end-effector origin `p_L0_ee` (m).
    Position(Vec3),
    /// The full pose `T_L0_ee`, minimising `w_p²·|Δp|² + w_o²·|Δθ|²` where Δp (m) is the position error
    /// and Δθ (rad) the angle of the orientation error; the weights are in 1/m and 1/rad and must be > 0.
    Pose { pose: Iso3, position_weight: f64, orientation_weight: f64 },
}

/// Solver settings.
///
/// For a trajectory (the compensation loop) the paper's rule is continuity with the previous sample:
/// solve the first sample with `exhaustive: true` (the exact solution closest to the start configuration
/// among all starts), then the following samples warm-started. Keep `restarts` (default 32) when targets
/// should normally be reachable, so that a warm start stuck in a local minimum still finds an exact
/// solution; set it to 0 when the task is approximate by design (a full-pose target for an arm with fewer
/// than 6 joints), where restarts cost ~30× the time and may jump to another solution branch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkOptions {
    /// Levenberg–Marquardt iterations per start.
    pub max_iterations: usize,
    /// A solution is exact when the end-effector position error is at most this (m)…
    pub position_tolerance: f64,
    /// …and, for pose targets, the orientation error angle at most this (rad).
    pub orientation_tolerance: f64,
    /// Further deterministic starts tried when the warm start does not give an exact solution.
    pub restarts: usize,
    /// Try every start even when the warm start is exact, and return the exact solution closest to the
    /// previous configuration among all found (slower; for the first sample of a trajectory).
    pub exhaustive: bool,
}

impl Default for IkOptions {
    fn default() -> Self {
        IkOptions {
            max_iterations: 100,
            position_tolerance: 1e-10,
            orientation_tolerance: 1e-10,
            restarts: 32,
            exhaustive: false,
        }
    }
}

/// Whether the returned configuration reaches the target.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IkStatus {
    /// Within the tolerances of [`IkOptions`].
    Exact,
    /// No start reached the target within the tolerances: the configuration is the best approximation
    /// found (least weighted residual), and the report's errors say how far it is.
    Approximate,
}

/// What [`ArmIk::solve`] found, besides the configuration it wrote.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkReport {
    pub status: IkStatus,
    /// `|p* − p(q)|` of the returned configuration (m).
    pub position_error: f64,
    /// Angle of `R*·R(q)ᵀ` (rad); 0 for position targets (orientation is free there).
    pub orientation_error: f64,
    /// `|q − q_prev|` (Euclidean, rad or m) of the returned configuration.
    pub distance_to_previous: f64,
    /// Levenberg–Marquardt iterations over all starts.
    pub iterations: usize,
    /// Starts tried (1: the warm start only).
    pub starts: usize,
}

impl IkReport {
    /// True for [`IkStatus::Exact`].
    pub fn is_exact(&self) -> bool {
        self.status == IkStatus::Exact
    }
}

/// The IK target in the solver's internal form.
#[derive(Debug, Clone, Copy)]
struct Goal {
    position: Vec3,
    /// `R*`; `None` for position targets.
    rotation: Option<Mat3>,
    position_weight: f64,
    orientation_weight: f64,
}

impl Goal {
    /// Task rows: 3 (position) or 6 (pose).
    fn rows(&self) -> usize {
        if self.rotation.is_some() { 6 } else { 3 }
    }

    /// Weighted residual `e` (first `rows()` entries), unweighted position and orientation errors.
    fn residual(&self, pose: &MatPose) -> ([f64; 6], f64, f64) {
        let dp = self.position - pose.translation;
        let mut e = [0.0; 6];
        let wp = self.position_weight;
        e[0] = wp * dp.x;
        e[1] = wp * dp.y;
        e[2] = wp * dp.z;
        let mut orientation_error = 0.0;
        if let Some(r_target) = &self.rotation {
            let dr = rotation_vector(&(r_target * pose.rotation.transpose()));
            let wo = self.orientation_weight;
            e[3] = wo * dr.x;
            e[4] = wo * dr.y;
            e[5] = wo * dr.z;
            orientation_error = dr.norm();
        }
        (e, dp.norm(), orientation_error)
    }
}

/// The outcome of one local (single-start) solve.
#[derive(Debug, Clone, Copy)]
struct Local {
    exact: bool,
    cost: f64,
    position_error: f64,
    orientation_error: f64,
    distance: f64,
    iterations: usize,
}

/// Work buffers, sized once for the arm.
#[derive(Debug, Clone)]
struct Workspace {
    columns: Vec<Vec6>,
    columns_trial: Vec<Vec6>,
    q: Vec<f64>,
    q_trial: Vec<f64>,
    q_reference: Vec<f64>,
    /// Where the null-space step of a redundant arm points ([`ArmIk::solve_toward`]); `q_reference`
    /// when `toward_preferred` is false.
    q_preferred: Vec<f64>,
    toward_preferred: bool,
    q_best: Vec<f64>,
    q_seed: Vec<f64>,
    step: Vec<f64>,
    nullspace: Vec<f64>,
    free: Vec<bool>,
    /// n×n row-major normal matrix, n = max(M, 6).
    normal: Vec<f64>,
    rhs: Vec<f64>,
}

/// The arm IK solver: the chain, the limits and the work buffers, built once per arm.
#[derive(Debug, Clone)]
pub struct ArmIk {
    chain: ArmChain,
    lower: Vec<f64>,
    upper: Vec<f64>,
    /// Seed interval per joint (the limits, or ±π / ±1 m around the previous value when unbounded).
    revolute: Vec<bool>,
    primes: Vec<u32>,
    options: IkOptions,
    work: Workspace,
}

/// Relative Levenberg–Marquardt damping: initial, floor, and the ceiling at which a start gives up.
const DAMPING_INITIAL: f64 = 1e-6;
const DAMPING_MIN: f64 = 1e-15;
const DAMPING_MAX: f64 = 1e10;
/// Largest joint change per iteration (rad or m): the step is scaled down to it.
const MAX_JOINT_STEP: f64 = 0.5;

impl ArmIk {
    /// Builds the solver for `arm`. Fails on invalid limits, non-finite DH parameters, an arm without
    /// joints, or an arm whose end effector no joint can move.
    pub fn new(arm: &Arm, options: IkOptions) -> Result<Self, IkError> {
        let chain = ArmChain::new(arm)?;
        let dof = chain.dof();
        if dof == 0 {
            return Err(IkError::NoJoints);
        }
        if arm.joints.len() != dof {
            return Err(IkError::LimitCount { joints: dof, limits: arm.joints.len() });
        }
        check_tolerance("position_tolerance", options.position_tolerance)?;
        check_tolerance("orientation_tolerance", options.orientation_tolerance)?;
        let mut lower = Vec::with_capacity(dof);
        let mut upper = Vec::with_capacity(dof);
        for (joint, limits) in arm.joints.iter().enumerate() {
            let [lo, hi] = limits.position;
            if lo.is_nan() || hi.is_nan() || lo > hi || lo == f64::INFINITY || hi == f64::NEG_INFINITY {
                return Err(IkError::BadLimits { joint, name: limits.name.clone(), lower: lo, upper: hi });
            }
            lower.push(lo);
            upper.push(hi);
        }
        let revolute = arm
            .rows
            .iter()
            .filter(|r| r.joint != JointKind::Fixed)
            .map(|r| r.joint == JointKind::Revolute)
            .collect();
        let n = dof.max(6);
        let work = Workspace {
            columns: vec![Vec6::zeros(); dof],
            columns_trial: vec![Vec6::zeros(); dof],
            q: vec![0.0; dof],
            q_trial: vec![0.0; dof],
            q_reference: vec![0.0; dof],
            q_preferred: vec![0.0; dof],
            toward_preferred: false,
            q_best: vec![0.0; dof],
            q_seed: vec![0.0; dof],
            step: vec![0.0; dof],
            nullspace: vec![0.0; dof],
            free: vec![true; dof],
            normal: vec![0.0; n * n],
            rhs: vec![0.0; n],
        };
        let mut solver = ArmIk { chain, lower, upper, revolute, primes: first_primes(dof), options, work };
        if solver.end_effector_is_immovable() {
            return Err(IkError::DegenerateArm);
        }
        Ok(solver)
    }

    /// The settings in use.
    pub fn options(&self) -> &IkOptions {
        &self.options
    }

    /// Replaces the settings (validated as in [`ArmIk::new`]).
    pub fn set_options(&mut self, options: IkOptions) -> Result<(), IkError> {
        check_tolerance("position_tolerance", options.position_tolerance)?;
        check_tolerance("orientation_tolerance", options.orientation_tolerance)?;
        self.options = options;
        Ok(())
    }

    /// The precomputed chain (for FK of the solution without rebuilding it).
    pub fn chain(&self) -> &ArmChain {
        &self.chain
    }

    /// Number of joints M.
    pub fn dof(&self) -> usize {
        self.chain.dof()
    }

    /// Solves for the joint values reaching `target` (in `L0`), warm-started from and closest to
    /// `q_previous` (M values; clamped into the limits to start from), writing the answer into `q_out`
    /// (M values, always within the joint limits). Allocation-free.
    ///
    /// Errors only on malformed input (wrong lengths, NaN/∞, non-positive weights); an unreachable target
    /// gives `Ok` with [`IkStatus::Approximate`] and the residual in the report.
    pub fn solve(
        &mut self,
        target: &IkTarget,
        q_previous: &[f64],
        q_out: &mut [f64],
    ) -> Result<IkReport, IkError> {
        self.work.toward_preferred = false;
        self.solve_from(target, q_previous, q_out)
    }

    /// [`Self::solve`] with a secondary objective for a redundant arm (more joints than the task has
    /// rows): warm-started from `q_previous` as before, but the null-space step points at `q_preferred`
    /// (M values, clamped into the limits), `d = α·(q_pref − q)`, so the iteration converges to the
    /// exact solution (locally) closest to `q_preferred` instead of to `q_previous` — for compensation,
    /// the planned joints, so the arm keeps the plan's null-space motion (paper eq. 7 with the
    /// redundancy resolved towards the plan, as in Liégeois' gradient projection, IEEE T-SMC 1977). For
    /// an arm that is not redundant for the target it is [`Self::solve`]. Restarts and the choice
    /// among them still go by the distance to `q_previous` (continuity).
    pub fn solve_toward(
        &mut self,
        target: &IkTarget,
        q_previous: &[f64],
        q_preferred: &[f64],
        q_out: &mut [f64],
    ) -> Result<IkReport, IkError> {
        check_joint_slice("q_preferred", q_preferred, self.dof())?;
        let bounds = self.lower.iter().zip(&self.upper);
        for ((preferred, q), (lo, hi)) in self.work.q_preferred.iter_mut().zip(q_preferred).zip(bounds) {
            *preferred = q.clamp(*lo, *hi);
        }
        self.work.toward_preferred = true;
        let solved = self.solve_from(target, q_previous, q_out);
        self.work.toward_preferred = false;
        solved
    }

    fn solve_from(
        &mut self,
        target: &IkTarget,
        q_previous: &[f64],
        q_out: &mut [f64],
    ) -> Result<IkReport, IkError> {
        let dof = self.dof();
        check_joint_slice("q_previous", q_previous, dof)?;
        if q_out.len() != dof {
            return Err(IkError::WrongJointCount { what: "q_out", expected: dof, got: q_out.len() });
        }
        let goal = goal_from_target(target)?;
        let bounds = self.lower.iter().zip(&self.upper);
        for ((reference, previous), (lo, hi)) in self.work.q_reference.iter_mut().zip(q_previous).zip(bounds)
        {
            *reference = previous.clamp(*lo, *hi);
        }

        // Warm start.
        self.work.q_seed.copy_from_slice(&self.work.q_reference);
        let mut best = self.local_solve(&goal);
        self.work.q_best.copy_from_slice(&self.work.q);
        let mut iterations = best.iterations;
        let mut starts = 1;

        if !best.exact || self.options.exhaustive {
            // A local minimum against the ±π wall of a full-circle revolute joint: the same pose on the
            // other side of the wall is the obvious next start.
            if !best.exact && self.wrapped_seed() {
                let candidate = self.local_solve(&goal);
                iterations += candidate.iterations;
                starts += 1;
                if better(&candidate, &best) {
                    best = candidate;
                    self.work.q_best.copy_from_slice(&self.work.q);
                }
            }
            for k in 0..self.options.restarts {
                if best.exact && !self.options.exhaustive {
                    break;
                }
                self.halton_seed(k);
                let candidate = self.local_solve(&goal);
                iterations += candidate.iterations;
                starts += 1;
                if better(&candidate, &best) {
                    best = candidate;
                    self.work.q_best.copy_from_slice(&self.work.q);
                }
            }
        }

        q_out.copy_from_slice(&self.work.q_best);
        let distance = chord(q_out, q_previous);
        Ok(IkReport {
            status: if best.exact { IkStatus::Exact } else { IkStatus::Approximate },
            position_error: best.position_error,
            orientation_error: best.orientation_error,
            distance_to_previous: distance,
            iterations,
            starts,
        })
    }

    /// One Levenberg–Marquardt run from `work.q_seed`; leaves its configuration in `work.q`.
    fn local_solve(&mut self, goal: &Goal) -> Local {
        let dof = self.dof();
        let rows = goal.rows();
        let redundant = dof > rows;
        let tol_p = self.options.position_tolerance;
        let tol_o = self.options.orientation_tolerance;
        let is_exact = |pe: f64, oe: f64| pe <= tol_p && (goal.rotation.is_none() || oe <= tol_o);

        let w = &mut self.work;
        for j in 0..dof {
            w.q[j] = w.q_seed[j].clamp(self.lower[j], self.upper[j]);
        }
        let pose = self.chain.pose_and_jacobian_unchecked(&w.q, &mut w.columns);
        let (mut e, mut pe, mut oe) = goal.residual(&pose);
        let mut cost = half_norm_squared(&e[..rows]);
        let mut damping = DAMPING_INITIAL;
        let mut alpha = 1.0;
        let mut iterations = 0;

        while iterations < self.options.max_iterations {
            let exact = is_exact(pe, oe);
            if exact && !redundant {
                break;
            }
            iterations += 1;
            let solved = self.compute_step(goal, &e, damping, alpha, redundant);
            let w = &mut self.work;
            if !solved {
                damping *= 10.0;
                if damping > DAMPING_MAX {
                    break;
                }
                continue;
            }
            let mut max_step = w.step.iter().fold(0.0_f64, |m, s| m.max(s.abs()));
            if max_step > MAX_JOINT_STEP {
                // Trust region: a Gauss–Newton step near a singularity can be huge; keep its direction.
                let shrink = MAX_JOINT_STEP / max_step;
                w.step.iter_mut().for_each(|s| *s *= shrink);
                max_step = MAX_JOINT_STEP;
            }
            if max_step <= 1e-12 && (!redundant || exact) || (exact && alpha < 1e-6) {
                break;
            }
            for j in 0..dof {
                w.q_trial[j] = (w.q[j] + w.step[j]).clamp(self.lower[j], self.upper[j]);
            }
            let pose_trial = self.chain.pose_and_jacobian_unchecked(&w.q_trial, &mut w.columns_trial);
            let (e_trial, pe_trial, oe_trial) = goal.residual(&pose_trial);
            let cost_trial = half_norm_squared(&e_trial[..rows]);
            let accept = cost_trial < cost || (redundant && is_exact(pe_trial, oe_trial));
            if accept {
                let stationary = !redundant && cost - cost_trial <= 1e-14 * cost;
                std::mem::swap(&mut w.q, &mut w.q_trial);
                std::mem::swap(&mut w.columns, &mut w.columns_trial);
                (e, pe, oe, cost) = (e_trial, pe_trial, oe_trial, cost_trial);
                damping = (damping * 0.1).max(DAMPING_MIN);
                alpha = (alpha * 2.0).min(1.0);
                if stationary {
                    break;
                }
            } else {
                damping *= 10.0;
                alpha *= 0.5;
                if damping > DAMPING_MAX {
                    break;
                }
            }
        }
        let w = &self.work;
        Local {
            exact: is_exact(pe, oe),
            cost,
            position_error: pe,
            orientation_error: oe,
            distance: chord(&w.q, &w.q_reference),
            iterations,
        }
    }

    /// Computes `work.step` at `work.q` with the current Jacobian columns, freezing joints at a bound whose
    /// step points out of the box. Returns false when the damped normal matrix is not positive definite.
    fn compute_step(&mut self, goal: &Goal, e: &[f64; 6], damping: f64, alpha: f64, redundant: bool) -> bool {
        let dof = self.dof();
        let w = &mut self.work;
        w.free.iter_mut().for_each(|f| *f = true);
        for j in 0..dof {
            let toward = if w.toward_preferred { w.q_preferred[j] } else { w.q_reference[j] };
            w.nullspace[j] = if redundant { alpha * (toward - w.q[j]) } else { 0.0 };
        }
        let weights = row_weights(goal);
        let rows = goal.rows();
        // At most `dof` rounds: each round freezes at least one more joint or stops.
        for _ in 0..=dof {
            let solved = if redundant {
                task_space_step(w, &weights[..rows], e, damping)
            } else {
                joint_space_step(w, &weights[..rows], e, damping)
            };
            if !solved {
                return false;
            }
            let mut newly_frozen = false;
            for j in 0..dof {
                if !w.free[j] {
                    continue;
                }
                let at_lower = w.q[j] <= self.lower[j] && w.step[j] < 0.0;
                let at_upper = w.q[j] >= self.upper[j] && w.step[j] > 0.0;
                if at_lower || at_upper {
                    w.free[j] = false;
                    newly_frozen = true;
                }
            }
            if !newly_frozen {
                return true;
            }
            for j in 0..dof {
                if !w.free[j] {
                    w.nullspace[j] = 0.0;
                }
            }
        }
        true
    }

    /// Seeds `work.q_seed` with `work.q` where each revolute joint resting on a limit is moved by ±2π to
    /// the other side, when its range allows (same pose, other side of the wall). False if none can.
    fn wrapped_seed(&mut self) -> bool {
        let tau = std::f64::consts::TAU;
        let mut any = false;
        for j in 0..self.dof() {
            let q = self.work.q[j];
            let mut seed = q;
            if self.revolute.get(j).copied().unwrap_or(false) {
                if q <= self.lower[j] && q + tau <= self.upper[j] + 1e-12 {
                    seed = (q + tau).min(self.upper[j]);
                } else if q >= self.upper[j] && q - tau >= self.lower[j] - 1e-12 {
                    seed = (q - tau).max(self.lower[j]);
                }
            }
            any |= seed != q;
            self.work.q_seed[j] = seed;
        }
        any
    }

    /// Start `k` of the deterministic restart sequence into `work.q_seed`.
    fn halton_seed(&mut self, k: usize) {
        for j in 0..self.dof() {
            let (lo, hi) = self.seed_interval(j);
            let base = self.primes.get(j).copied().unwrap_or(2);
            self.work.q_seed[j] = lo + halton(k + 1, base) * (hi - lo);
        }
    }

    /// The interval restarts sample for joint `j`: its limits, or ±π (revolute) / ±1 m (prismatic)
    /// around the previous value where a limit is infinite.
    fn seed_interval(&self, j: usize) -> (f64, f64) {
        let span = if self.revolute.get(j).copied().unwrap_or(true) { std::f64::consts::PI } else { 1.0 };
        let centre = self.work.q_reference[j];
        let lo = if self.lower[j].is_finite() { self.lower[j] } else { centre - span };
        let hi = if self.upper[j].is_finite() { self.upper[j] } else { centre + span };
        (lo.min(hi), hi.max(lo))
    }

    /// True when the end-effector position Jacobian vanishes at several spread configurations.
    fn end_effector_is_immovable(&mut self) -> bool {
        let dof = self.dof();
        for j in 0..dof {
            self.work.q_reference[j] = if self.lower[j].is_finite() && self.upper[j].is_finite() {
                0.5 * (self.lower[j] + self.upper[j])
            } else {
                0.0_f64.clamp(self.lower[j], self.upper[j])
            };
        }
        for k in 0..3 {
            if k == 0 {
                self.work.q_seed.copy_from_slice(&self.work.q_reference);
            } else {
                self.halton_seed(k);
            }
            let w = &mut self.work;
            self.chain.pose_and_jacobian_unchecked(&w.q_seed, &mut w.columns);
            let moves = w.columns.iter().any(|c| c[0].abs() + c[1].abs() + c[2].abs() > 1e-12);
            if moves {
                return false;
            }
        }
        true
    }
}

/// One-shot IK with default options (builds a solver: allocates; use [`ArmIk`] in loops).
pub fn solve(arm: &Arm, target: &IkTarget, q_previous: &[f64]) -> Result<(Vec<f64>, IkReport), IkError> {
    let mut solver = ArmIk::new(arm, IkOptions::default())?;
    let mut q = vec![0.0; solver.dof()];
    let report = solver.solve(target, q_previous, &mut q)?;
    Ok((q, report))
}

/// Candidate ranking: exact beats approximate; among exact, closer to the previous configuration wins;
/// among approximate, lower cost wins, ties (1e-12 relative) broken by distance.
fn better(candidate: &Local, best: &Local) -> bool {
    match (candidate.exact, best.exact) {
        (true, false) => true,
        (false, true) => false,
        (true, true) => candidate.distance < best.distance - 1e-12,
        (false, false) => {
            let tie = 1e-12 * best.cost.max(1e-300);
            if (candidate.cost - best.cost).abs() <= tie {
                candidate.distance < best.distance - 1e-12
            } else {
                candidate.cost < best.cost
            }
        }
    }
}

/// `(JᵀWJ + μI)·Δq = JᵀW e` over the free joints (frozen joints get Δq = 0). Weighted rows: J̃ = diag(w)·J.
fn joint_space_step(w: &mut Workspace, weights: &[f64], e: &[f64; 6], damping: f64) -> bool {
    let dof = w.columns.len();
    let n = dof;
    let mut scale = 0.0_f64;
    for i in 0..n {
        for j in 0..=i {
            let value = if w.free[i] && w.free[j] {
                weights.iter().enumerate().map(|(r, wr)| wr * wr * w.columns[i][r] * w.columns[j][r]).sum()
            } else if i == j {
                1.0
            } else {
                0.0
            };
            w.normal[i * n + j] = value;
            w.normal[j * n + i] = value;
        }
        if w.free[i] {
            scale = scale.max(w.normal[i * n + i]);
            w.rhs[i] = weights.iter().enumerate().map(|(r, wr)| wr * w.columns[i][r] * e[r]).sum();
        } else {
            w.rhs[i] = 0.0;
        }
    }
    let mu = damping * scale.max(1e-12);
    for i in 0..n {
        if w.free[i] {
            w.normal[i * n + i] += mu;
        }
    }
    if !cholesky_solve(&mut w.normal[..n * n], n, &mut w.rhs[..n]) {
        return false;
    }
    w.step.copy_from_slice(&w.rhs[..n]);
    true
}

/// `Δq = d + J̃ᵀ(J̃J̃ᵀ + μI)⁻¹(e − J̃d)` over the free joints, `d = work.nullspace` (zero for frozen joints).
fn task_space_step(w: &mut Workspace, weights: &[f64], e: &[f64; 6], damping: f64) -> bool {
    let rows = weights.len();
    let dof = w.columns.len();
    let mut scale = 0.0_f64;
    for a in 0..rows {
        for b in 0..=a {
            let mut value = 0.0;
            for j in 0..dof {
                if w.free[j] {
                    value += weights[a] * weights[b] * w.columns[j][a] * w.columns[j][b];
                }
            }
            w.normal[a * rows + b] = value;
            w.normal[b * rows + a] = value;
        }
        scale = scale.max(w.normal[a * rows + a]);
        let mut jd = 0.0;
        for j in 0..dof {
            if w.free[j] {
                jd += weights[a] * w.columns[j][a] * w.nullspace[j];
            }
        }
        w.rhs[a] = e[a] - jd;
    }
    let mu = damping * scale.max(1e-12);
    for a in 0..rows {
        w.normal[a * rows + a] += mu;
    }
    if !cholesky_solve(&mut w.normal[..rows * rows], rows, &mut w.rhs[..rows]) {
        return false;
    }
    for j in 0..dof {
        w.step[j] = if w.free[j] {
            w.nullspace[j] + (0..rows).map(|a| weights[a] * w.columns[j][a] * w.rhs[a]).sum::<f64>()
        } else {
            0.0
        };
    }
    true
}

/// In-place Cholesky factorisation `A = LLᵀ` of the n×n row-major SPD matrix `a` (lower triangle read) and
/// solution of `A x = b` into `b`. False when a pivot is not positive (A not positive definite).
fn cholesky_solve(a: &mut [f64], n: usize, b: &mut [f64]) -> bool {
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        if d.is_nan() || d <= 0.0 {
            return false;
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / d;
        }
    }
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= a[i * n + k] * b[k];
        }
        b[i] = s / a[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= a[k * n + i] * b[k];
        }
        b[i] = s / a[i * n + i];
    }
    true
}

fn row_weights(goal: &Goal) -> [f64; 6] {
    let (p, o) = (goal.position_weight, goal.orientation_weight);
    [p, p, p, o, o, o]
}

fn half_norm_squared(e: &[f64]) -> f64 {
    0.5 * e.iter().map(|v| v * v).sum::<f64>()
}

/// The radical inverse of `index` in `base` (the Halton sequence), in [0, 1).
fn halton(mut index: usize, base: u32) -> f64 {
    let b = base as usize;
    let mut f = 1.0;
    let mut r = 0.0;
    while index > 0 {
        f /= base as f64;
        r += f * (index % b) as f64;
        index /= b;
    }
    r
}

fn first_primes(count: usize) -> Vec<u32> {
    let mut primes = Vec::with_capacity(count);
    let mut candidate = 2u32;
    while primes.len() < count {
        if primes.iter().take_while(|p| *p * *p <= candidate).all(|p| !candidate.is_multiple_of(*p)) {
            primes.push(candidate);
        }
        candidate += 1;
    }
    primes
}

fn check_tolerance(which: &'static str, value: f64) -> Result<(), IkError> {
    if value.is_finite() && value > 0.0 { Ok(()) } else { Err(IkError::BadTolerance { which, value }) }
}

fn check_joint_slice(what: &'static str, q: &[f64], dof: usize) -> Result<(), IkError> {
    if q.len() != dof {
        return Err(IkError::WrongJointCount { what, expected: dof, got: q.len() });
    }
    match q.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(IkError::NonFiniteJoint { what, index, value: q[index] }),
        None => Ok(()),
    }
}

fn goal_from_target(target: &IkTarget) -> Result<Goal, IkError> {
    match target {
        IkTarget::Position(p) => {
            if !p.iter().all(|v| v.is_finite()) {
                return Err(IkError::NonFiniteTarget);
            }
            Ok(Goal { position: *p, rotation: None, position_weight: 1.0, orientation_weight: 0.0 })
        }
        IkTarget::Pose { pose, position_weight, orientation_weight } => {
            let finite = pose.translation.vector.iter().all(|v| v.is_finite())
                && pose.rotation.coords.iter().all(|v| v.is_finite());
            if !finite {
                return Err(IkError::NonFiniteTarget);
            }
            for (which, value) in [("position", *position_weight), ("orientation", *orientation_weight)] {
                if !(value.is_finite() && value > 0.0) {
                    return Err(IkError::BadWeight { which, value });
                }
            }
            let pose = MatPose::from_iso(pose);
            Ok(Goal {
                position: pose.translation,
                rotation: Some(pose.rotation),
                position_weight: *position_weight,
                orientation_weight: *orientation_weight,
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_solves_a_small_spd_system() {
        let mut a = [4.0, 2.0, 0.6, 2.0, 5.0, 1.0, 0.6, 1.0, 3.0];
        let original = a;
        let mut b = [1.0, -2.0, 0.5];
        let rhs = b;
        assert!(cholesky_solve(&mut a, 3, &mut b));
        for i in 0..3 {
            let row: f64 = (0..3).map(|k| original[i * 3 + k] * b[k]).sum();
            assert!((row - rhs[i]).abs() < 1e-14);
        }
        let mut singular = [1.0, 1.0, 1.0, 1.0];
        assert!(!cholesky_solve(&mut singular, 2, &mut [1.0, 1.0]));
    }

    #[test]
    fn halton_and_primes_are_the_textbook_sequences() {
        assert_eq!(first_primes(5), vec![2, 3, 5, 7, 11]);
        assert_eq!(halton(1, 2), 0.5);
        assert_eq!(halton(3, 2), 0.75);
        assert!((halton(2, 3) - 2.0 / 3.0).abs() < 1e-15);
    }
}
