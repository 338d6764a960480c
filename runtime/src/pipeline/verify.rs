//! Verification of the final trajectory: the robot as it will fly (the simulated body pose with its roll
//! and pitch, the compensated arm commands) checked for collisions, world bounds, joint limits and the
//! task-space constraints active on each waypoint pair, and its clearance measured.
//!
//! A collision (obstacle, self collision, world bounds, joint limit) fails the stage: no bag is written
//! for a trajectory that hits something. A task-space constraint that the flown trajectory violates (the
//! planner kept it with the level body of the plan; the simulated attitude and tracking error may not)
//! is reported in [`VerificationReport::violations`], once per constraint at its worst margin, for the
//! compiler to turn into a warning.
//!
//! Resolution: every sample is checked. Between samples k and k+1 no robot point moves more than
//! `D = |Δp_B| + R·θ(ΔR_B) + Σ_j λ_j·|Δq_j|` (R bounds every robot point's distance from the body origin,
//! θ is the rotation angle between the two attitudes, λ_j the joint levers of the collision model), so
//! an interval whose two end clearances both exceed D is collision free. Other intervals are bisected
//! (pose interpolated: position and joints linearly, attitude by slerp) down to D below the clearances
//! or [`MAX_BISECTIONS`] levels, and every interpolated pose is checked too.
//!
//! Cost: a pose's exact clearance (narrow phase against every nearby obstacle) is computed only where it
//! can matter: when the bounding boxes alone (a lower bound) are no farther than the smallest clearance
//! found so far (seeded at the sample whose boxes come nearest), than contact, or than a required
//! clearance. Elsewhere the bound stands in, which only makes the bisection more careful; the reported
//! minimum is the exact minimum over the checked poses. Self collision is measured only where the
//! self-pair distances carried from an earlier pose by the joint-lever bound no longer prove every pair
//! apart (`CollisionScene::check_placement_with_clearance`); the answer is the exact test's.

use serde::{Deserialize, Serialize};

use crate::base::math::{Iso3, Vec3};
use crate::base::model::{ConstraintId, JointKind, ObstacleId, Robot};
use crate::collision::{CLEAR_OF_CONTACT, Clearance, Collision, CollisionScene, Placement, SelfDistances};
use crate::stages::planning::{Scope, TaskConstraints};
use crate::stages::sim::SimulatedTrajectory;

use super::inputs::VerifyInput;
use super::{PipelineError, TimedTrajectory};

/// Deepest bisection of one sample interval (2⁸ = 256 sub-steps).
pub(crate) const MAX_BISECTIONS: u32 = 8;

/// Deepest bisection when collisions are recorded ([`OnCollision::Record`], a sweep's trials): 2⁴ = 16
/// sub-steps of a sample interval.
pub const RECORD_BISECTIONS: u32 = 4;

/// What the verification measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VerificationReport {
    /// Smallest distance between robot and obstacles over the trajectory (m); `None` without obstacles.
    pub min_clearance: Option<f64>,
    /// When (s) and to which obstacle.
    pub min_clearance_at: Option<f64>,
    pub min_clearance_obstacle: Option<ObstacleId>,
    /// Largest tilt of the body (rad).
    pub max_tilt: f64,
    /// Poses checked (samples and interpolated poses).
    pub poses_checked: usize,
    /// Task-space constraints the flown trajectory violates: one entry per constraint, at its worst margin.
    pub violations: Vec<VerificationFailure>,
}

/// What went wrong.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum FailureKind {
    Collision(Collision),
    Constraint { constraint: ConstraintId, margin: f64 },
}

/// The first failure found, with its time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, thiserror::Error)]
#[error("at t = {t:.3} s: {kind:?}")]
pub struct VerificationFailure {
    /// Time (s) of the failing pose (possibly between samples).
    pub t: f64,
    /// The sample at or before it.
    pub sample: usize,
    /// The waypoint pair it lies on.
    pub pair: usize,
    pub kind: FailureKind,
}

/// A bound on the distance of every robot point from the body origin (m): the body's extent plus the
/// mount offset plus every DH row's |a| + |d| plus the largest link radius (prismatic joints add their
/// upper limit).
pub fn robot_radius(robot: &Robot) -> f64 {
    let body = robot.uav.collision.extent();
    let Some(arm) = robot.arm.as_ref() else { return body };
    let mut joints = arm.joints.iter();
    let mut reach = arm.mount.translation.vector.norm();
    for row in &arm.rows {
        reach += row.a.abs() + row.d.abs();
        if row.joint == JointKind::Prismatic {
            reach += joints.next().map_or(0.0, |j| j.position[0].abs().max(j.position[1].abs()));
        } else if row.joint == JointKind::Revolute {
            joints.next();
        }
    }
    let radius = arm.links.iter().map(|l| l.collision_radius).fold(0.0, f64::max);
    body.max(reach + radius)
}

/// What a collision does to a verification.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OnCollision {
    /// The first collision ends it with [`PipelineError::Verification`] (the build).
    Stop,
    /// Every collision is recorded (the first of each obstacle, robot part pair, bound or joint) and
    /// the check goes on (a sweep's trial). Only pass or fail matters here, so the clearance is not
    /// reported: it is measured only where a collision or a clearance constraint could depend on it,
    /// and a pose's clearance is first bounded below by the previous pose's minus the displacement
    /// between them (every robot point moves less), so that only poses nearer than that are measured;
    /// where a part lies inside a tube's bore, the bore's bound stands in for the distance to the
    /// tube's sectors whenever it is above everything decisive (contact and the clearances asked for).
    /// The intervals next to a colliding pose are not bisected, the others at most
    /// [`RECORD_BISECTIONS`] levels.
    Record,
}

/// A verification that went on past collisions ([`OnCollision::Record`]).
#[derive(Debug, Clone, PartialEq)]
pub struct FlightVerification {
    pub report: VerificationReport,
    /// The first collision of each obstacle, self-collision pair, bound axis and joint, in the order
    /// found.
    pub collisions: Vec<VerificationFailure>,
}

/// A flown trajectory to verify: per sample its time (s), body pose `T_W_B`, joint values and the
/// waypoint pair it lies on.
pub struct FlownSamples<'a, Q> {
    pub t: &'a [f64],
    pub body: &'a [Iso3],
    pub arm_q: &'a [Q],
    pub pair_of_sample: &'a dyn Fn(usize) -> usize,
}

struct Checker<'p> {
    scene: &'p CollisionScene,
    constraints: &'p TaskConstraints,
    placement: Placement,
    radius: f64,
    levers: Vec<f64>,
    report: VerificationReport,
    on_collision: OnCollision,
    collisions: Vec<VerificationFailure>,
    /// The clearance [`Checker::check`] last found (0 where it found a collision).
    last_clearance: f64,
    /// The self-collision pairs' distances carried from pose to pose.
    self_distances: SelfDistances,
}

/// Whether two collisions are of the same obstacle, part pair, bound axis or joint.
fn same_collision(a: &Collision, b: &Collision) -> bool {
    match (a, b) {
        (Collision::Obstacle { obstacle: x, .. }, Collision::Obstacle { obstacle: y, .. }) => x == y,
        (Collision::SelfCollision { part: p, other: o }, Collision::SelfCollision { part: q, other: r }) => {
            (p, o) == (q, r)
        }
        (Collision::OutOfBounds { axis: x, .. }, Collision::OutOfBounds { axis: y, .. }) => x == y,
        (Collision::JointLimit { joint: x, .. }, Collision::JointLimit { joint: y, .. }) => x == y,
        _ => false,
    }
}

impl Checker<'_> {
    /// Checks one pose; returns its clearance (m, infinite without obstacles). `known` is a lower
    /// bound of it found otherwise (0 when there is none).
    fn check(
        &mut self,
        t: f64,
        sample: usize,
        pair: usize,
        body: &Iso3,
        q: &[f64],
        known: f64,
    ) -> Result<f64, PipelineError> {
        let (scene, constraints) = (self.scene, self.constraints);
        scene.place_pose(body, q, &mut self.placement)?;
        self.report.poses_checked += 1;
        let fail =
            |kind| PipelineError::Verification(Box::new(VerificationFailure { t, sample, pair, kind }));
        // One distance query serves the clearance report, the constraints and (when clear of contact)
        // the obstacle half of the collision test. It is skipped when the bounding boxes alone put the
        // robot farther than everything the answer could change: the smallest clearance found so far,
        // contact, and the clearance the pair's constraints ask for. Then the bound stands in for the
        // clearance (smaller, so the bisection below is only more careful).
        let lower = scene.clearance_lower_bound(&self.placement).max(known);
        let required = constraints.required_clearance(Scope::Pair(pair)).map_or(0.0, |(_, d)| d);
        let smallest = match self.on_collision {
            OnCollision::Stop => self.report.min_clearance.unwrap_or(f64::INFINITY),
            OnCollision::Record => 0.0,
        };
        let decisive = smallest.max(CLEAR_OF_CONTACT).max(required);
        // The build reports the exact minimum clearance; a sweep's trial asks only pass or fail, so there
        // a bound above everything decisive stands in for the exact distance.
        let exact_below = match self.on_collision {
            OnCollision::Stop => f64::INFINITY,
            OnCollision::Record => decisive,
        };
        let clearance = if lower > decisive {
            Clearance { distance: lower, obstacle: None, part: None }
        } else {
            scene.clearance_placement_exact_below(&self.placement, exact_below)
        };
        let mut collided = false;
        if let Some(c) = scene.check_limits(&self.placement, q).or_else(|| {
            scene.check_placement_with_clearance(&self.placement, q, &clearance, &mut self.self_distances)
        }) {
            if self.on_collision == OnCollision::Stop {
                return Err(fail(FailureKind::Collision(c)));
            }
            collided = true;
            if !self
                .collisions
                .iter()
                .any(|f| matches!(&f.kind, FailureKind::Collision(k) if same_collision(k, &c)))
            {
                self.collisions.push(VerificationFailure {
                    t,
                    sample,
                    pair,
                    kind: FailureKind::Collision(c),
                });
            }
        }
        if let Some(v) = constraints.evaluate_placement_with_clearance(
            &self.placement,
            Scope::Pair(pair),
            clearance.distance,
        ) {
            let kind = FailureKind::Constraint { constraint: v.constraint, margin: v.margin };
            let failure = VerificationFailure { t, sample, pair, kind };
            let same = |f: &VerificationFailure| matches!(f.kind, FailureKind::Constraint { constraint, .. } if constraint == v.constraint);
            match self.report.violations.iter_mut().find(|f| same(f)) {
                Some(existing) => {
                    if let FailureKind::Constraint { margin, .. } = existing.kind
                        && v.margin < margin
                    {
                        *existing = failure;
                    }
                }
                None => self.report.violations.push(failure),
            }
        }
        let smaller = |m: f64| {
            clearance.distance < m
                || (clearance.distance == m && self.report.min_clearance_at.is_some_and(|at| t < at))
        };
        if clearance.obstacle.is_some() && self.report.min_clearance.is_none_or(smaller) {
            self.report.min_clearance = Some(clearance.distance);
            self.report.min_clearance_at = Some(t);
            self.report.min_clearance_obstacle = clearance.obstacle;
        }
        // A colliding pose has failed already: the intervals next to it need no bisection.
        self.last_clearance = if collided { 0.0 } else { clearance.distance };
        Ok(if collided { f64::INFINITY } else { clearance.distance })
    }

    /// In [`OnCollision::Record`] mode, a lower bound of the clearance at pose `b` from the clearance
    /// `c_a` (or a lower bound of it) at pose `a`: no robot point moves farther than their
    /// displacement, so the clearance at `b` is at least `c_a − D(a, b)` (0 in the build, which
    /// measures every clearance it reports).
    fn carried(&self, c_a: f64, a: (&Iso3, &[f64]), b: (&Iso3, &[f64])) -> f64 {
        match self.on_collision {
            OnCollision::Record if c_a.is_finite() => (c_a - self.displacement(a, b)).max(0.0),
            _ => 0.0,
        }
    }

    /// Starts the clearance report at the sample whose bounding boxes come closest to an obstacle (its
    /// exact clearance), so that [`Self::check`] can skip the exact query wherever the boxes are farther.
    /// The report still holds the smallest clearance of every checked pose: a pose nearer than the
    /// report has a bound nearer too, and is measured.
    fn seed_min_clearance<Q: AsRef<[f64]>>(
        &mut self,
        flown: &FlownSamples<'_, Q>,
    ) -> Result<(), PipelineError> {
        let scene = self.scene;
        let mut nearest: Option<(f64, usize)> = None;
        for (k, q) in flown.arm_q.iter().enumerate().take(flown.t.len()) {
            let Some(body) = flown.body.get(k) else { break };
            scene.place_pose(body, q.as_ref(), &mut self.placement)?;
            let lower = scene.clearance_lower_bound(&self.placement);
            if nearest.is_none_or(|(d, _)| lower < d) {
                nearest = Some((lower, k));
            }
        }
        let Some((_, k)) = nearest else { return Ok(()) };
        let (Some(body), Some(q), Some(&t)) = (flown.body.get(k), flown.arm_q.get(k), flown.t.get(k)) else {
            return Ok(());
        };
        scene.place_pose(body, q.as_ref(), &mut self.placement)?;
        let clearance = scene.clearance_placement(&self.placement);
        if clearance.obstacle.is_some() {
            self.report.min_clearance = Some(clearance.distance);
            self.report.min_clearance_at = Some(t);
            self.report.min_clearance_obstacle = clearance.obstacle;
        }
        Ok(())
    }

    /// Largest motion of any robot point between two poses (m).
    fn displacement(&self, a: (&Iso3, &[f64]), b: (&Iso3, &[f64])) -> f64 {
        let dp = (b.0.translation.vector - a.0.translation.vector).norm();
        let dr = a.0.rotation.angle_to(&b.0.rotation);
        let dq: f64 = a.1.iter().zip(b.1).zip(&self.levers).map(|((x, y), l)| l * (x - y).abs()).sum();
        dp + self.radius * dr + dq
    }

    /// Bisects the interval between two checked poses until the motion bound is below both clearances.
    #[allow(clippy::too_many_arguments)]
    fn refine(
        &mut self,
        (t0, body0, q0, c0): (f64, &Iso3, &[f64], f64),
        (t1, body1, q1, c1): (f64, &Iso3, &[f64], f64),
        sample: usize,
        pair: usize,
        depth: u32,
    ) -> Result<(), PipelineError> {
        let deepest = match self.on_collision {
            OnCollision::Stop => MAX_BISECTIONS,
            OnCollision::Record => RECORD_BISECTIONS,
        };
        if depth >= deepest || self.displacement((body0, q0), (body1, q1)) < c0.min(c1) {
            return Ok(());
        }
        let t = 0.5 * (t0 + t1);
        let body = body0.lerp_slerp(body1, 0.5);
        let q: Vec<f64> = q0.iter().zip(q1).map(|(a, b)| 0.5 * (a + b)).collect();
        let known =
            self.carried(c0, (body0, q0), (&body, &q)).max(self.carried(c1, (body1, q1), (&body, &q)));
        let c = self.check(t, sample, pair, &body, &q, known)?;
        self.refine((t0, body0, q0, c0), (t, &body, &q, c), sample, pair, depth + 1)?;
        self.refine((t, &body, &q, c), (t1, body1, q1, c1), sample, pair, depth + 1)
    }
}

/// Verifies the trajectory that will be flown: body poses from `executed`, arm joints `arm_q` (one row
/// per sample; the compensated commands, or the planned joints without compensation).
pub(crate) fn verify(
    input: &VerifyInput<'_>,
    trajectory: &TimedTrajectory,
    executed: &SimulatedTrajectory,
    arm_q: &[Vec<f64>],
) -> Result<VerificationReport, PipelineError> {
    let (scene, constraints) = (input.scene.get(), input.constraints.get());
    let n = executed.t.len();
    let mut body = Vec::with_capacity(n);
    for k in 0..n {
        let (Some(pose), Some(_)) = (executed.body_pose(k), arm_q.get(k)) else {
            return Err(PipelineError::MissingInput { stage: "verify".into(), what: "executed samples" });
        };
        body.push(pose);
    }
    let flown = FlownSamples {
        t: &executed.t,
        body: &body,
        arm_q,
        pair_of_sample: &|k| trajectory.pair_of_sample(k),
    };
    let robot = input.robot();
    verify_flight(scene, constraints, robot, &flown, OnCollision::Stop).map(|v| v.report)
}

/// The verification of [`verify`] on any flown trajectory: collisions (ending it or recorded, as
/// `on_collision` says), world bounds, joint limits and the task-space constraints of each sample's
/// waypoint pair, with the clearance measured, at every sample and between samples (see the module
/// docs).
pub fn verify_flight<Q: AsRef<[f64]>>(
    scene: &CollisionScene,
    constraints: &TaskConstraints,
    robot: &Robot,
    flown: &FlownSamples<'_, Q>,
    on_collision: OnCollision,
) -> Result<FlightVerification, PipelineError> {
    let levers = (0..robot.arm_dof()).map(|j| scene.robot.max_joint_lever(j)).collect();
    let n = flown.t.len();
    if flown.body.len() < n || flown.arm_q.len() < n {
        return Err(PipelineError::MissingInput { stage: "verify".into(), what: "executed samples" });
    }
    let max_tilt = flown.body[..n].iter().map(|b| tilt_of(&b.rotation)).fold(0.0, f64::max);
    let mut checker = Checker {
        scene,
        constraints,
        placement: scene.placement_buffer(),
        radius: robot_radius(robot),
        levers,
        report: VerificationReport {
            min_clearance: None,
            min_clearance_at: None,
            min_clearance_obstacle: None,
            max_tilt,
            poses_checked: 0,
            violations: Vec::new(),
        },
        on_collision,
        collisions: Vec::new(),
        last_clearance: 0.0,
        self_distances: scene.self_distances_buffer(),
    };
    if on_collision == OnCollision::Stop {
        checker.seed_min_clearance(flown)?;
    }
    let mut previous: Option<(f64, Iso3, &[f64], f64)> = None;
    // The clearance (or its lower bound) at the previous sample, colliding poses as 0.
    let mut carried_from = 0.0;
    for k in 0..n {
        let (body, q) = (flown.body[k], flown.arm_q[k].as_ref());
        let t = flown.t[k];
        let pair = (flown.pair_of_sample)(k);
        let known = match &previous {
            Some((_, body0, q0, _)) => checker.carried(carried_from, (body0, q0), (&body, q)),
            None => 0.0,
        };
        let clearance = checker.check(t, k, pair, &body, q, known)?;
        carried_from = checker.last_clearance;
        if let Some((t0, body0, q0, c0)) = &previous {
            checker.refine((*t0, body0, q0, *c0), (t, &body, q, clearance), k.saturating_sub(1), pair, 0)?;
        }
        previous = Some((t, body, q, clearance));
    }
    Ok(FlightVerification { report: checker.report, collisions: checker.collisions })
}

/// Angle between body z and world z (rad), as [`SimulatedTrajectory::max_tilt`] measures it.
fn tilt_of(r: &crate::base::math::UnitQuat) -> f64 {
    (r * Vec3::z()).z.clamp(-1.0, 1.0).acos()
}

/// Extent of a body shape: the largest distance of its points from the body origin (m).
pub trait Extent {
    fn extent(&self) -> f64;
}

impl Extent for crate::base::model::BodyShape {
    fn extent(&self) -> f64 {
        match self {
            crate::base::model::BodyShape::Sphere { radius } => *radius,
            crate::base::model::BodyShape::Box { half_extents } => half_extents.norm(),
            crate::base::model::BodyShape::Cylinder { radius, half_height } => {
                Vec3::new(*radius, 0.0, *half_height).norm()
            }
        }
    }
}
