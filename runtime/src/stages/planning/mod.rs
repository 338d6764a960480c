//! Path planning in the control space q* = (x, y, z, ψ, q1..qM) (paper Sec. III-A): an obstacle-free,
//! constraint-satisfying path through the mission's waypoints: straight segments, and at the corners of
//! searched pairs, curves sampled into short ones.
//!
//! For every consecutive waypoint pair the planner first tries the straight segment and, when it is
//! valid, keeps the two waypoints as they are (the paper's rule). Otherwise it runs RRT* ([`rrt_star`])
//! until the iteration budget (`PlannerSettings::max_iterations`, what makes results reproducible) or the
//! wall-clock safety cap (`PlannerSettings::budget`), then shortcuts the result and replaces its corners
//! by curvature-continuous blends ([`blend`], `PlannerSettings::corner_blend`), sampled densely so the
//! path stays a polyline for the stages after. Pairs are independent and
//! run in parallel (rayon); each has its own seed, derived from the mission seed and the pair index, so
//! the path is the same bit for bit whatever the thread count — as long as no pair hits the time cap
//! ([`PairStats::time_capped`] says when one did).
//!
//! Validity of a segment ([`validity`]): every configuration on it is collision free (obstacles, self
//! collision, bounds, joint limits) and satisfies the task-space constraints active on the pair
//! ([`constraints`]); the check is conservative advancement with a proven bound, not sampling. When the
//! arm compensates (paper Sec. III-C), the arm also keeps its singularity margin ([`dexterity`]): the
//! planner has no view of the tilt the compensation will meet, and a path through a stretched elbow
//! leaves it nothing to compensate with.
//!
//! Robots whose collisions cannot depend on yaw (no arm, a sphere or upright-cylinder body) plan in
//! (x, y, z) with yaw weight 0; yaw is then interpolated from the start to the goal waypoint in
//! proportion to the path length. In the returned path yaw is continuous: consecutive points differ by
//! the short way round (|Δψ| ≤ π), so values may leave (−π, π].

pub mod blend;
mod constraints;
pub mod dexterity;
mod metric;
mod nn;
mod partial_shortcut;
mod rrt_star;
mod validity;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::base::math::{ControlConfig, YAW, angle_difference, wrap_angle};
use crate::base::model::{ConstraintId, Mission, PlannerSettings, Robot, Setting, WaypointId};
use crate::collision::{Clearance, Collision, CollisionError, CollisionScene};
pub use constraints::{ConstraintError, Scope, TaskConstraints, Violation};
pub use metric::{ControlMetric, MetricWeights};
pub use validity::{Blocker, Scratch, SegmentChecker};

use rrt_star::{SampleBox, Search};

/// Options of a planning run beyond the mission's [`PlannerSettings`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanOptions {
    /// Metric weights; `None` derives them from the robot's geometry (see [`metric`]).
    pub metric: Option<MetricWeights>,
    /// Checking tolerance η (m): segments whose margin falls below threshold + η at a checked parameter
    /// are rejected (see [`validity`]). Also the smallest clearance a waypoint must have.
    pub tolerance: f64,
    /// Stop each pair's search at its first solution (benchmarks of time to first solution).
    pub stop_at_first_solution: bool,
    /// Informed sampling after the first solution.
    pub informed: bool,
    /// Random shortcut attempts on each searched pair's path, followed by a pass that drops redundant
    /// vertices; 0 disables shortcutting.
    pub shortcut_attempts: usize,
    /// Random partial shortcut attempts (yaw or arm joints alone, see [`partial_shortcut`]) after the
    /// shortcutting, which first tries each group over the whole path; 0 disables them.
    pub partial_shortcut_attempts: usize,
    /// Plan the waypoint pairs in parallel on the current rayon pool.
    pub parallel: bool,
}

impl Default for PlanOptions {
    fn default() -> Self {
        PlanOptions {
            metric: None,
            tolerance: 1e-3,
            stop_at_first_solution: false,
            informed: true,
            shortcut_attempts: 200,
            partial_shortcut_attempts: 50,
            parallel: true,
        }
    }
}

/// Statistics of one waypoint pair.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PairStats {
    pub from: WaypointId,
    pub to: WaypointId,
    /// The straight segment was valid; no search ran.
    pub straight: bool,
    /// The pair's RNG seed.
    pub seed: u64,
    pub iterations: u64,
    pub tree_nodes: usize,
    /// Wall-clock time to the first solution (ms); for a straight pair, the time of its check.
    pub first_solution_ms: Option<f64>,
    pub first_solution_iteration: Option<u64>,
    /// Metric length of the first solution (m).
    pub first_solution_length: Option<f64>,
    /// Metric length of the final path of this pair, after shortcutting and corner blending (m).
    pub path_length: f64,
    /// Length of the body's position path of this pair (m).
    pub path_length_m: f64,
    /// Wall-clock time of the pair (ms).
    pub elapsed_ms: f64,
    /// The wall-clock budget stopped the search before the iteration budget: the result may differ
    /// between runs.
    pub time_capped: bool,
    /// Why the pair's path does not keep the planner's margins, when they are on and it does not.
    pub margin_dropped: Option<MarginDrop>,
    /// Interior corners of the searched path, and how many of them [`blend`] replaced by a curve.
    pub corners: blend::BlendSummary,
}

/// Why a pair was planned without the planner's margins ([`dexterity`], the clearance margin).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MarginDrop {
    /// The waypoints put the arm on opposite branches of its singular set (for three joints, the
    /// determinants of their position Jacobians have opposite signs), so every path between them passes
    /// a singular pose.
    OppositeBranches,
    /// The search within the planner's margins (the singularity margin, the clearance margin) found no
    /// path in its budget; the pair was searched again without them.
    NoPathWithin,
}

/// The planned path.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlannedPath {
    /// Control-space points (length 4 + M each), starting at the first waypoint and ending at the last.
    pub points: Vec<Vec<f64>>,
    /// For every mission waypoint, its index in `points`.
    pub waypoint_indices: Vec<usize>,
    /// One entry per consecutive waypoint pair.
    pub pairs: Vec<PairStats>,
}

impl PlannedPath {
    /// True when some pair hit the wall-clock cap (results may differ between runs).
    pub fn time_capped(&self) -> bool {
        self.pairs.iter().any(|p| p.time_capped)
    }
}

/// Evidence of a failed search, for the diagnostic.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NoPathReport {
    pub from: WaypointId,
    pub to: WaypointId,
    pub iterations: u64,
    pub max_iterations: u64,
    pub elapsed_s: f64,
    pub budget_s: f64,
    pub time_capped: bool,
    pub tree_nodes: usize,
    /// Metric distance (m) from the goal waypoint to the closest tree node.
    pub closest_distance: f64,
    /// That node's configuration.
    pub closest_config: Vec<f64>,
    /// What blocked the last attempts towards the goal, most frequent first, with counts.
    pub blocked_by: Vec<(Blocker, usize)>,
}

/// Why planning failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    #[error("a mission needs at least two waypoints, it has {count}")]
    TooFewWaypoints { count: usize },
    #[error("planner setting {setting:?} is invalid: {value}")]
    BadSetting { setting: Setting, value: f64 },
    /// A [`PlanOptions`] value (not the mission's) is invalid.
    #[error("planner option `{option}` is invalid: {value}")]
    BadOption { option: &'static str, value: f64 },
    #[error("waypoint {waypoint:?}: {source}")]
    BadWaypoint { waypoint: WaypointId, source: CollisionError },
    #[error("waypoint {waypoint:?} is in collision: {collision:?}")]
    WaypointInCollision { waypoint: WaypointId, collision: Collision },
    #[error("waypoint {waypoint:?} is {:.2} mm from an obstacle, closer than the checking tolerance", clearance.distance * 1e3)]
    WaypointTooClose { waypoint: WaypointId, clearance: Clearance, tolerance: f64 },
    /// `margin` < 0: violated by that much; 0 ≤ `margin` < the checking tolerance: too close to the
    /// constraint's boundary for any segment from the waypoint to pass the check.
    #[error("waypoint {waypoint:?} violates constraint {constraint:?} (margin {:.2} mm)", margin * 1e3)]
    WaypointViolatesConstraint { waypoint: WaypointId, constraint: ConstraintId, margin: f64 },
    #[error(
        "no path from waypoint {:?} to {:?} after {} iterations in {:.3} s; the tree got within {:.3} m of the goal",
        .0.from, .0.to, .0.iterations, .0.elapsed_s, .0.closest_distance
    )]
    NoPath(Box<NoPathReport>),
    #[error(transparent)]
    Scene(#[from] CollisionError),
    #[error(transparent)]
    Constraint(#[from] ConstraintError),
}

/// The seed of pair `index`: SplitMix64 (Steele, Lea & Flood, OOPSLA 2014) of the mission seed and the
/// pair index, so that pairs are independent of each other and of the thread count.
pub(crate) fn pair_seed(mission_seed: u64, index: usize) -> u64 {
    let mut z = mission_seed ^ (index as u64).wrapping_add(1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// One waypoint pair to plan, `index → index + 1`: everything the planner reads of the mission for it
/// (beside the collision scene of the robot and the world, and the compiled task constraints).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PairTask<'a> {
    pub index: usize,
    /// The start and goal waypoints' configurations.
    pub start: &'a [f64],
    pub goal: &'a [f64],
    pub settings: &'a PlannerSettings,
    /// The arm compensates (`compensate { enabled }`), so the planner keeps the singularity margin.
    pub compensates: bool,
}

impl<'a> PairTask<'a> {
    /// Pair `index` of `mission`; `None` when the mission has no such pair.
    pub fn of(mission: &'a Mission, index: usize) -> Option<PairTask<'a>> {
        let (Some(start), Some(goal)) = (mission.waypoints.get(index), mission.waypoints.get(index + 1))
        else {
            return None;
        };
        Some(PairTask {
            index,
            start: &start.config,
            goal: &goal.config,
            settings: &mission.planner,
            compensates: mission.compensation.enabled,
        })
    }
}

/// The dexterity measure of the robot's arm when the planner keeps a singularity margin: an arm that
/// compensates and a positive `singularity_margin`.
pub(crate) fn margin_dexterity(
    task: &PairTask<'_>,
    robot: &Robot,
    scene: &CollisionScene,
) -> Option<dexterity::Dexterity> {
    if !(task.compensates && task.settings.singularity_margin > 0.0) {
        return None;
    }
    dexterity::Dexterity::of_robot(robot, scene)
}

/// The segment checker of the pair: collisions, the constraints active on the pair, the clearance
/// margin ([`pair_clearance_margin`]) and, with `dexterity` (from [`margin_dexterity`]), the
/// singularity margin at the pair's threshold ([`dexterity::Dexterity::pair_threshold`]) — unless the
/// pair's waypoints are on opposite branches ([`MarginDrop::OppositeBranches`], returned with the
/// checker).
fn pair_checker<'a>(
    task: &PairTask<'_>,
    scene: &'a CollisionScene,
    metric: &'a ControlMetric,
    constraints: &'a TaskConstraints,
    dexterity: Option<&'a dexterity::Dexterity>,
    tolerance: f64,
) -> (SegmentChecker<'a>, Option<MarginDrop>) {
    let checker = SegmentChecker::new(scene, metric, constraints, Scope::Pair(task.index), tolerance);
    let extra = clearance_margin(task, scene, checker.required_clearance());
    let checker = checker.with_clearance_margin(extra);
    match dexterity {
        Some(dexterity) if task.start.len() >= 4 && task.goal.len() >= 4 => {
            let (qa, qb) = (task.start.arm(), task.goal.arm());
            if dexterity.opposite_branches(qa, qb) {
                return (checker, Some(MarginDrop::OppositeBranches));
            }
            let threshold = dexterity.pair_threshold(task.settings.singularity_margin, qa, qb);
            (checker.with_dexterity(dexterity, threshold), None)
        }
        _ => (checker, None),
    }
}

/// The share of a waypoint's clearance beyond the required one that a pair's clearance margin may use.
pub(crate) const CLEARANCE_MARGIN_SHARE: f64 = 0.8;

/// The clearance margin of pair `index` (m): `min(κ, s·(min(c_a, c_b) − c_req))`, at least 0, with κ the
/// mission's `clearance_margin`, `c_req` the pair's required clearance (`None`, no clearance constraint:
/// 0, contact), `c_a`, `c_b` its waypoints' clearances and `s` = [`CLEARANCE_MARGIN_SHARE`]: the planner
/// keeps κ beyond the clearance the mission asks for (beyond contact where it asks for none), except
/// near a waypoint the mission put closer. A pair the mission does not have gets 0.
pub fn pair_clearance_margin(
    mission: &Mission,
    scene: &CollisionScene,
    required: Option<f64>,
    index: usize,
) -> f64 {
    PairTask::of(mission, index).map_or(0.0, |task| clearance_margin(&task, scene, required))
}

/// [`pair_clearance_margin`] of a pair.
fn clearance_margin(task: &PairTask<'_>, scene: &CollisionScene, required: Option<f64>) -> f64 {
    let margin = task.settings.clearance_margin;
    if margin <= 0.0 {
        return 0.0;
    }
    let required = required.unwrap_or(0.0);
    let clearance = |q: &[f64]| scene.clearance_config(q).ok().map_or(0.0, |c| c.distance);
    let room = clearance(task.start).min(clearance(task.goal)) - required;
    margin.min(CLEARANCE_MARGIN_SHARE * room).max(0.0)
}

/// The default metric weights for a scene (see [`metric`]): yaw weight 0 for yaw-symmetric robots.
pub fn default_weights(scene: &CollisionScene) -> MetricWeights {
    let robot = &scene.robot;
    MetricWeights {
        yaw: if robot.yaw_symmetric() { 0.0 } else { robot.max_yaw_lever() },
        joints: (0..robot.dof()).map(|j| robot.max_joint_lever(j).max(1e-3)).collect(),
    }
}

fn check_settings(settings: &PlannerSettings, options: &PlanOptions) -> Result<(), PlanError> {
    let margin = settings.singularity_margin;
    let checks: [(Setting, f64, bool); 6] = [
        (Setting::PlanBudget, settings.budget, settings.budget > 0.0),
        (Setting::PlanRange, settings.range, settings.range > 0.0 && settings.range.is_finite()),
        (Setting::PlanGoalBias, settings.goal_bias, (0.0..=1.0).contains(&settings.goal_bias)),
        (Setting::PlanGoalTolerance, settings.goal_tolerance, settings.goal_tolerance >= 0.0),
        (Setting::PlanSingularityMargin, margin, (0.0..1.0).contains(&margin)),
        (
            Setting::PlanClearanceMargin,
            settings.clearance_margin,
            settings.clearance_margin >= 0.0 && settings.clearance_margin.is_finite(),
        ),
    ];
    if let Some((setting, value, _)) = checks.into_iter().find(|c| !c.2) {
        return Err(PlanError::BadSetting { setting, value });
    }
    if !(options.tolerance > 0.0 && options.tolerance.is_finite()) {
        return Err(PlanError::BadOption { option: "tolerance", value: options.tolerance });
    }
    Ok(())
}

/// Plans the mission's path. Builds the collision scene and constraints; see [`plan_with_scene`] to
/// reuse a scene.
pub fn plan(mission: &Mission, options: &PlanOptions) -> Result<PlannedPath, PlanError> {
    let scene = CollisionScene::new(&mission.robot, &mission.world)?;
    let constraints = TaskConstraints::new(mission)?;
    plan_with_scene(mission, &scene, &constraints, options)
}

/// Plans the mission's path with a prepared scene and constraints (built from the same mission).
pub fn plan_with_scene(
    mission: &Mission,
    scene: &CollisionScene,
    constraints: &TaskConstraints,
    options: &PlanOptions,
) -> Result<PlannedPath, PlanError> {
    let waypoints = &mission.waypoints;
    if waypoints.len() < 2 {
        return Err(PlanError::TooFewWaypoints { count: waypoints.len() });
    }
    let (_, metric) = prepare_metric(&mission.planner, scene, options)?;
    for (i, waypoint) in waypoints.iter().enumerate() {
        check_waypoint(&waypoint.config, WaypointId(i), scene, constraints, &metric, options)?;
    }
    let pair_count = waypoints.len() - 1;
    let solve = |i: usize| match PairTask::of(mission, i) {
        Some(task) => plan_pair(&task, &mission.robot, scene, constraints, options),
        None => Err(PlanError::TooFewWaypoints { count: waypoints.len() }),
    };
    let results: Vec<Result<PairPath, PlanError>> = if options.parallel {
        (0..pair_count).into_par_iter().map(solve).collect()
    } else {
        (0..pair_count).map(solve).collect()
    };
    let segments = results.into_iter().collect::<Result<Vec<_>, _>>()?;
    Ok(join_segments(segments))
}

/// The metric of a planning run (and its weights): the options' weights or the scene's defaults, checked.
fn prepare_metric(
    settings: &PlannerSettings,
    scene: &CollisionScene,
    options: &PlanOptions,
) -> Result<(MetricWeights, ControlMetric), PlanError> {
    check_settings(settings, options)?;
    let weights = options.metric.clone().unwrap_or_else(|| default_weights(scene));
    let metric = ControlMetric::new(&weights);
    if metric.dim() != scene.control_dim() || !metric.weights().iter().all(|w| w.is_finite() && *w >= 0.0) {
        return Err(PlanError::BadOption { option: "metric", value: metric.dim() as f64 });
    }
    Ok((weights, metric))
}

/// Checks that waypoint `waypoint` (at `config`) is well formed, collision free, clear by the
/// tolerance, and within the constraints active at it.
fn check_waypoint(
    config: &[f64],
    waypoint: WaypointId,
    scene: &CollisionScene,
    constraints: &TaskConstraints,
    metric: &ControlMetric,
    options: &PlanOptions,
) -> Result<(), PlanError> {
    let i = waypoint.0;
    let placement_error = |source| PlanError::BadWaypoint { waypoint, source };
    if let Some(collision) = scene.check_config(config).map_err(placement_error)? {
        return Err(PlanError::WaypointInCollision { waypoint, collision });
    }
    let clearance = scene.clearance_config(config).map_err(placement_error)?;
    if clearance.distance < options.tolerance {
        return Err(PlanError::WaypointTooClose { waypoint, clearance, tolerance: options.tolerance });
    }
    if let Some(v) =
        constraints.evaluate_config(scene, config, Scope::Waypoint(i)).map_err(placement_error)?
    {
        return Err(PlanError::WaypointViolatesConstraint {
            waypoint,
            constraint: v.constraint,
            margin: v.margin,
        });
    }
    let checker = SegmentChecker::new(scene, metric, constraints, Scope::Waypoint(i), options.tolerance);
    if let Err(blocker) = checker.check_config(config, &mut checker.scratch()) {
        return Err(match blocker {
            Blocker::Collision(collision) => PlanError::WaypointInCollision { waypoint, collision },
            Blocker::Constraint(constraint) => {
                // The margin is non-negative but below the checking tolerance.
                let mut placement = scene.placement_buffer();
                scene.place_config(config, &mut placement).map_err(placement_error)?;
                let margin = constraints.margin(scene, &placement, constraint).unwrap_or(0.0);
                PlanError::WaypointViolatesConstraint { waypoint, constraint, margin }
            }
            // A waypoint is where the mission puts it: this checker keeps no singularity margin (pairs
            // lower theirs to their waypoints' dexterity), so it never reports one.
            Blocker::Singularity { .. } => return Ok(()),
        });
    }
    Ok(())
}

/// How a waypoint pair is planned: by its straight segment when that is valid (the paper's rule), else
/// by search.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum PairRoute {
    Straight(StraightPair),
    Search,
}

/// What a straight pair's path and statistics are made of besides its waypoints and seed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub(crate) struct StraightPair {
    /// The metric's weights (the pair's length is measured in it).
    pub weights: MetricWeights,
    /// Why the pair does not keep the planner's margins, when they are on and it does not.
    pub margin_dropped: Option<MarginDrop>,
}

/// Decides how pair `task` is planned: checks the settings, both waypoints, then the straight segment
/// with the checker the search would use (the one decision the planner and the plan stage share).
pub(crate) fn route_pair(
    task: &PairTask<'_>,
    robot: &Robot,
    scene: &CollisionScene,
    constraints: &TaskConstraints,
    options: &PlanOptions,
) -> Result<PairRoute, PlanError> {
    let (weights, metric) = prepare_metric(task.settings, scene, options)?;
    check_waypoint(task.start, WaypointId(task.index), scene, constraints, &metric, options)?;
    check_waypoint(task.goal, WaypointId(task.index + 1), scene, constraints, &metric, options)?;
    let dexterity = margin_dexterity(task, robot, scene);
    let (checker, margin_dropped) =
        pair_checker(task, scene, &metric, constraints, dexterity.as_ref(), options.tolerance);
    let mut scratch = checker.scratch();
    Ok(if checker.check_segment(task.start, task.goal, &mut scratch).is_ok() {
        PairRoute::Straight(StraightPair { weights, margin_dropped })
    } else {
        PairRoute::Search
    })
}

/// The path and statistics of pair `index` whose straight segment is valid ([`route_pair`]): its two
/// waypoints. `seed` is the mission's planner seed.
pub(crate) fn straight_pair(
    index: usize,
    start: &[f64],
    goal: &[f64],
    seed: u64,
    straight: &StraightPair,
) -> PairPath {
    let started = std::time::Instant::now();
    let metric = ControlMetric::new(&straight.weights);
    let path = vec![start.to_vec(), goal.to_vec()];
    let length = metric.distance(start, goal);
    let ms = started.elapsed().as_secs_f64() * 1e3;
    let stats = PairStats {
        from: WaypointId(index),
        to: WaypointId(index + 1),
        straight: true,
        seed: pair_seed(seed, index),
        iterations: 0,
        tree_nodes: 0,
        first_solution_ms: Some(ms),
        first_solution_iteration: None,
        first_solution_length: Some(length),
        path_length: length,
        path_length_m: body_length(&path),
        elapsed_ms: ms,
        time_capped: false,
        margin_dropped: straight.margin_dropped,
        corners: blend::BlendSummary::default(),
    };
    (path, stats)
}

/// Joins per-pair paths (each from its start waypoint to its goal waypoint, inclusive, in pair order)
/// into one path through every waypoint, with continuous yaw (consecutive points differ by the short way
/// round).
pub(crate) fn join_segments(segments: Vec<(Vec<Vec<f64>>, PairStats)>) -> PlannedPath {
    let mut points: Vec<Vec<f64>> = Vec::new();
    let mut waypoint_indices = vec![0];
    let mut pairs = Vec::with_capacity(segments.len());
    for (segment, stats) in segments {
        let skip = usize::from(!points.is_empty());
        points.extend(segment.into_iter().skip(skip));
        waypoint_indices.push(points.len().saturating_sub(1));
        pairs.push(stats);
    }
    for i in 1..points.len() {
        let previous = points[i - 1].yaw();
        let yaw = points[i].yaw_mut();
        *yaw = previous + angle_difference(previous, *yaw);
    }
    PlannedPath { points, waypoint_indices, pairs }
}

fn body_length(path: &[Vec<f64>]) -> f64 {
    path.windows(2)
        .map(|w| {
            ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2) + (w[1][2] - w[0][2]).powi(2)).sqrt()
        })
        .sum()
}

/// One pair's path (start to goal inclusive) and its statistics.
type PairPath = (Vec<Vec<f64>>, PairStats);

fn plan_pair(
    task: &PairTask<'_>,
    robot: &Robot,
    scene: &CollisionScene,
    constraints: &TaskConstraints,
    options: &PlanOptions,
) -> Result<PairPath, PlanError> {
    let started = std::time::Instant::now();
    match route_pair(task, robot, scene, constraints, options)? {
        PairRoute::Straight(straight) => {
            let (path, mut stats) =
                straight_pair(task.index, task.start, task.goal, task.settings.seed, &straight);
            // The pair's time is its check's.
            let ms = started.elapsed().as_secs_f64() * 1e3;
            (stats.first_solution_ms, stats.elapsed_ms) = (Some(ms), ms);
            Ok((path, stats))
        }
        PairRoute::Search => search_pair(task, robot, scene, constraints, options),
    }
}

/// Searches pair `task` whose straight segment is not valid ([`route_pair`]): RRT* (again without the
/// margins when it finds no path within them), then the corner blends.
pub(crate) fn search_pair(
    task: &PairTask<'_>,
    robot: &Robot,
    scene: &CollisionScene,
    constraints: &TaskConstraints,
    options: &PlanOptions,
) -> Result<PairPath, PlanError> {
    let started = std::time::Instant::now();
    let settings = task.settings;
    let index = task.index;
    let (from, to) = (WaypointId(index), WaypointId(index + 1));
    let (start, goal_exact) = (task.start, task.goal);
    let (_, metric) = &prepare_metric(settings, scene, options)?;
    let dexterity = margin_dexterity(task, robot, scene);
    let (checker, margin_dropped) =
        pair_checker(task, scene, metric, constraints, dexterity.as_ref(), options.tolerance);
    let seed = pair_seed(settings.seed, index);
    let mut stats = PairStats {
        from,
        to,
        straight: false,
        seed,
        iterations: 0,
        tree_nodes: 0,
        first_solution_ms: None,
        first_solution_iteration: None,
        first_solution_length: None,
        path_length: 0.0,
        path_length_m: 0.0,
        elapsed_ms: 0.0,
        time_capped: false,
        margin_dropped,
        corners: blend::BlendSummary::default(),
    };
    let mut scratch = checker.scratch();
    // Yaw-free robots plan at the start's yaw.
    let yaw_free = metric.weights().yaw() == 0.0;
    let mut goal = goal_exact.to_vec();
    if yaw_free {
        *goal.yaw_mut() = start.yaw();
    }
    let bounds = scene.bounds();
    let mut lo = vec![bounds.min.x, bounds.min.y, bounds.min.z, -std::f64::consts::PI];
    let mut hi = vec![bounds.max.x, bounds.max.y, bounds.max.z, std::f64::consts::PI];
    if yaw_free {
        (lo[YAW], hi[YAW]) = (start.yaw(), start.yaw());
    }
    for &[l, h] in scene.joint_limits() {
        lo.push(l);
        hi.push(h);
    }
    let sample_box = SampleBox { lo, hi };
    let mut search = Search {
        checker: &checker,
        metric,
        start,
        goal: &goal,
        bounds: &sample_box,
        seed,
        max_iterations: settings.max_iterations,
        budget_s: settings.budget,
        range: settings.range,
        goal_bias: settings.goal_bias,
        goal_tolerance: settings.goal_tolerance,
        informed: options.informed,
        stop_at_first_solution: options.stop_at_first_solution,
        shortcut_attempts: options.shortcut_attempts,
        partial_shortcut_attempts: options.partial_shortcut_attempts,
    };
    let mut outcome = search.run();
    let unguarded;
    if outcome.path.is_none() && checker.keeps_margins() {
        // The margins are preferences: a pair that has no path within them is searched again without
        // them (the same seed), and the build says so.
        unguarded = SegmentChecker::new(scene, metric, constraints, Scope::Pair(index), options.tolerance);
        search.checker = &unguarded;
        // Without a path either way, the retry's blockers are the ones that matter.
        outcome = search.run();
        if outcome.path.is_some() {
            stats.margin_dropped = Some(MarginDrop::NoPathWithin);
        }
    }
    let Some(mut path) = outcome.path else {
        return Err(PlanError::NoPath(Box::new(NoPathReport {
            from,
            to,
            iterations: outcome.iterations,
            max_iterations: settings.max_iterations,
            elapsed_s: outcome.elapsed_s,
            budget_s: settings.budget,
            time_capped: outcome.time_capped,
            tree_nodes: outcome.tree_nodes,
            closest_distance: outcome.closest_distance,
            closest_config: outcome.closest_config,
            blocked_by: outcome.blockers,
        })));
    };
    if yaw_free {
        let total = body_length(&path);
        let turn = angle_difference(start.yaw(), goal_exact.yaw());
        let mut travelled = 0.0;
        for i in 0..path.len() {
            if i > 0 {
                travelled += body_length(&path[i - 1..=i]);
            }
            let fraction = if total > 0.0 { travelled / total } else { 1.0 };
            *path[i].yaw_mut() = wrap_angle(start.yaw() + fraction * turn);
        }
    }
    if let Some(last) = path.last_mut() {
        *last = goal_exact.to_vec();
    }
    if let Some(first) = path.first_mut() {
        *first = start.to_vec();
    }
    // The checker that accepted the path (without the margins when they were dropped) checks its blends.
    let (path, corners) = blend::blend_corners(&path, search.checker, settings.corner_blend, &mut scratch);
    stats.corners = corners;
    stats.iterations = outcome.iterations;
    stats.tree_nodes = outcome.tree_nodes;
    stats.first_solution_ms = outcome.first_solution_s.map(|s| s * 1e3);
    stats.first_solution_iteration = outcome.first_solution_iteration;
    stats.first_solution_length = outcome.first_solution_cost;
    stats.path_length = search.length(&path);
    stats.path_length_m = body_length(&path);
    stats.time_capped = outcome.time_capped;
    stats.elapsed_ms = started.elapsed().as_secs_f64() * 1e3;
    let _ = outcome.tree_cost;
    Ok((path, stats))
}
