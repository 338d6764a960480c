//! The collision scene: the world's obstacle pieces in a BVH broad phase, the robot's parts, and the
//! queries the planner, the compiler and the verification stage ask.
//!
//! Queries take either a control-space configuration q* = (x, y, z, ψ, q1..qM) with roll = pitch = 0
//! (planning, paper Sec. III-A; `T_W_B = Trans(x, y, z)·Rz(ψ)`), or a full body pose `T_W_B` (with the
//! simulated roll and pitch) plus the M joint values (verification, paper Sec. III-C). Yes/no questions
//! use parry's `intersection_test`; clearances use `distance`, with a best-first BVH search so that only
//! obstacles whose bounding boxes could beat the best distance so far are measured.

use parry3d_f64::bounding_volume::Aabb as ParryAabb;
use parry3d_f64::math::{Pose, Vector};
use parry3d_f64::partitioning::{Bvh, BvhBuildStrategy, BvhNode};
use parry3d_f64::query::{self, ShapeDistance};
use parry3d_f64::shape::Shape;
use serde::{Deserialize, Serialize};

use super::convert;
use super::error::{CollisionError, check_finite};
use super::obstacles::{Piece, TUBE_SECTORS, world_pieces, y_axis_to_z};
use super::robot::{Placement, RobotGeometry, RobotPart, shape_aabb, shape_distance};
use crate::base::math::{ControlConfig, Iso3};
use crate::base::model::{Aabb, ObstacleId, Robot, Shape as ModelShape, World};
use parry3d_f64::shape::{Cylinder, SharedShape};
use std::ops::Range;

/// The first reason a configuration or pose is not admissible.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Collision {
    /// A robot part overlaps an obstacle.
    Obstacle { obstacle: ObstacleId, part: RobotPart },
    /// Two robot parts overlap (adjacent and structurally overlapping pairs are never reported).
    SelfCollision { part: RobotPart, other: RobotPart },
    /// The body origin leaves the world bounds along `axis` (0 = x, 1 = y, 2 = z), in m.
    OutOfBounds { axis: usize, value: f64, min: f64, max: f64 },
    /// Joint `joint` (0-based) is outside its position limits (rad or m).
    JointLimit { joint: usize, value: f64, min: f64, max: f64 },
}

/// The smallest distance between the robot and the obstacles.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Clearance {
    /// Metres; 0 when a part touches or penetrates an obstacle; `f64::INFINITY` without obstacles.
    pub distance: f64,
    /// The obstacle at that distance (`None` without obstacles).
    pub obstacle: Option<ObstacleId>,
    /// The robot part at that distance (`None` without obstacles).
    pub part: Option<RobotPart>,
}

/// The distance of one robot part to the nearest obstacle, up to a cap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PartDistance {
    /// Metres, at most the cap the query was given.
    pub distance: f64,
    /// The nearest obstacle, when one is closer than the cap.
    pub obstacle: Option<ObstacleId>,
}

/// A robot and a world prepared for collision queries. Built once per mission; cheap to share across
/// threads (`Sync`).
pub struct CollisionScene {
    pub(crate) robot: RobotGeometry,
    pieces: Vec<Piece>,
    /// The world-space bounding box of every piece (the BVH's leaves).
    piece_aabbs: Vec<ParryAabb>,
    /// Broad phase over the pieces (intersection tests).
    bvh: Bvh,
    /// Distance proxies: one per piece, except one per tube (its convex hull, then its sectors).
    proxies: Vec<Proxy>,
    /// Broad phase over the proxies (distance queries).
    proxy_bvh: Bvh,
    bounds: Aabb,
}

/// A group of pieces measured together: a tube's distance is first bounded below by the distance to
/// the solid cylinder that contains all its sectors (one GJK call instead of one per sector); the sectors
/// are measured only when that bound is too small to decide.
///
/// A part inside a tube's bore is inside that cylinder too (the bound is 0 there), so a tube also keeps
/// its [`Bore`], a bound that is not.
struct Proxy {
    hull: Option<(Pose, SharedShape)>,
    bore: Option<Bore>,
    pieces: Range<usize>,
}

/// A tube's bore as a lower bound on the distance of what lies inside it. Every point of every sector
/// lies at least `R_b = r_i·cos(π/N)` from the axis (the sectors' inner facets are chords of the inner
/// circle, [`super::obstacles`]), so a point at distance `ρ < R_b` from the axis is at least `R_b − ρ`
/// from the tube, and a capsule (segment `p₀p₁`, radius r) whose ends both lie nearer the axis than
/// `R_b − r` at least `R_b − max(ρ(p₀), ρ(p₁)) − r` (the distance from a line is convex along a
/// segment, so its largest value is at an end). Other parts are bounded through their bounding sphere.
#[derive(Debug, Clone, Copy)]
struct Bore {
    /// A point of the axis (the tube's centre) and the axis' unit direction, world coordinates.
    centre: Vector,
    axis: Vector,
    /// `R_b` (m).
    radius: f64,
}

impl Bore {
    /// `ρ(p)`: the distance (m) of `p` from the axis.
    fn axis_distance(&self, p: Vector) -> f64 {
        let r = p - self.centre;
        (r - self.axis * r.dot(self.axis)).length()
    }

    /// The bound (m) for `shape` at `pose`, when the shape lies inside the bore.
    fn bound(&self, shape: &dyn Shape, pose: &Pose) -> Option<f64> {
        let (largest, radius) = match shape.as_capsule() {
            Some(c) => {
                let (a, b) = (pose * c.segment.a, pose * c.segment.b);
                (self.axis_distance(a).max(self.axis_distance(b)), c.radius)
            }
            None => {
                let sphere = shape.compute_bounding_sphere(pose);
                (self.axis_distance(sphere.center()), sphere.radius())
            }
        };
        let bound = self.radius - largest - radius;
        (bound > 0.0).then_some(bound)
    }
}

/// The self-collision pairs' distances (m) at one joint vector, carried from pose to pose by
/// [`CollisionScene::check_placement_with_clearance`] so that nearby poses skip the pairs proved apart.
#[derive(Debug, Clone)]
pub(crate) struct SelfDistances {
    /// The joints (rad or m) the distances were measured at.
    q: Vec<f64>,
    /// Work buffer: the joint change from `q`.
    dq: Vec<f64>,
    /// One per [`RobotGeometry::self_pairs`] entry (0 for a pair that is never skipped).
    distances: Vec<f64>,
    known: bool,
}

/// A clearance (m) at or above which no part can overlap an obstacle, far above the distance queries'
/// rounding (see [`CollisionScene::check_placement_with_clearance`]).
pub(crate) const CLEAR_OF_CONTACT: f64 = 1e-4;

/// Most pieces of one distance proxy ordered by their bounding boxes (a tube has [`TUBE_SECTORS`]).
const MAX_SORTED_PIECES: usize = 64;

fn aabb_gap(a_mins: Vector, a_maxs: Vector, b: &ParryAabb) -> f64 {
    let gap = (b.mins - a_maxs).max(a_mins - b.maxs).max(Vector::ZERO);
    gap.length()
}

impl CollisionScene {
    /// Builds the scene. Fails on malformed geometry, naming the obstacle, link or joint.
    pub fn new(robot: &Robot, world: &World) -> Result<Self, CollisionError> {
        let b = &world.bounds;
        if !(0..3).all(|k| b.min[k].is_finite() && b.max[k].is_finite() && b.min[k] <= b.max[k]) {
            return Err(CollisionError::BadBounds {
                reason: format!("min {:?} and max {:?} must be finite and ordered", b.min, b.max),
            });
        }
        let robot = RobotGeometry::new(robot)?;
        let pieces = world_pieces(world)?;
        let leaves: Vec<ParryAabb> = pieces.iter().map(|p| p.shape.compute_aabb(&p.pose)).collect();
        let bvh = Bvh::from_leaves(BvhBuildStrategy::Binned, &leaves);
        let mut proxies = Vec::new();
        let mut next = 0;
        for (index, obstacle) in world.obstacles.iter().enumerate() {
            let count = pieces[next..].iter().take_while(|p| p.obstacle.0 == index).count();
            match &obstacle.shape {
                ModelShape::Tube { inner_radius, outer_radius, half_height } => {
                    let cos = (std::f64::consts::PI / TUBE_SECTORS as f64).cos();
                    let hull = SharedShape::new(Cylinder::new(*half_height, outer_radius / cos));
                    let pose = convert::pose(&(obstacle.pose * y_axis_to_z()));
                    let bore = Bore {
                        centre: convert::vector(&obstacle.pose.translation.vector),
                        axis: convert::vector(&(obstacle.pose.rotation * nalgebra::Vector3::z())),
                        radius: inner_radius * cos,
                    };
                    proxies.push(Proxy {
                        hull: Some((pose, hull)),
                        bore: Some(bore),
                        pieces: next..next + count,
                    });
                }
                _ => proxies.extend((next..next + count).map(|i| Proxy {
                    hull: None,
                    bore: None,
                    pieces: i..i + 1,
                })),
            }
            next += count;
        }
        let proxy_leaves: Vec<ParryAabb> = proxies
            .iter()
            .map(|p| match &p.hull {
                Some((pose, hull)) => hull.compute_aabb(pose),
                None => leaves.get(p.pieces.start).copied().unwrap_or(ParryAabb::new_invalid()),
            })
            .collect();
        let proxy_bvh = Bvh::from_leaves(BvhBuildStrategy::Binned, &proxy_leaves);
        Ok(CollisionScene {
            robot,
            pieces,
            piece_aabbs: leaves,
            bvh,
            proxies,
            proxy_bvh,
            bounds: world.bounds,
        })
    }

    /// Dimension of the control space, 4 + M.
    pub fn control_dim(&self) -> usize {
        4 + self.robot.dof()
    }

    /// Number of actuated arm joints M.
    pub fn arm_dof(&self) -> usize {
        self.robot.dof()
    }

    /// The workspace box the body origin must stay in (m).
    pub fn bounds(&self) -> &Aabb {
        &self.bounds
    }

    /// Joint position limits `[lower, upper]` per actuated joint.
    pub fn joint_limits(&self) -> &[[f64; 2]] {
        &self.robot.joint_limits
    }

    /// The robot parts that can collide, in the order clearances and collisions enumerate them.
    pub fn parts(&self) -> Vec<RobotPart> {
        (0..self.robot.part_count()).map(|i| self.robot.part(i)).collect()
    }

    /// The self-collision pairs that are checked (adjacent pairs and pairs that overlap at every joint
    /// vector are not).
    pub fn self_collision_pairs(&self) -> Vec<(RobotPart, RobotPart)> {
        self.robot.self_pairs.iter().map(|&(a, b)| (self.robot.part(a), self.robot.part(b))).collect()
    }

    /// A placement buffer for [`Self::place_config`] / [`Self::place_pose`].
    pub fn placement_buffer(&self) -> Placement {
        self.robot.empty_placement()
    }

    /// Places the robot at a control-space configuration (roll = pitch = 0).
    pub fn place_config(&self, q: &[f64], out: &mut Placement) -> Result<(), CollisionError> {
        check_finite(q, self.control_dim())?;
        self.robot.place(&q.level_body_pose(), q.arm(), out);
        Ok(())
    }

    /// Places the robot at a full body pose `T_W_B` with joint values `q_arm` (length M).
    pub fn place_pose(
        &self,
        t_world_body: &Iso3,
        q_arm: &[f64],
        out: &mut Placement,
    ) -> Result<(), CollisionError> {
        check_finite(q_arm, self.arm_dof())?;
        let finite = t_world_body.translation.vector.iter().all(|v| v.is_finite())
            && t_world_body.rotation.coords.iter().all(|v| v.is_finite());
        if !finite {
            return Err(CollisionError::NonFinitePose);
        }
        self.robot.place(t_world_body, q_arm, out);
        Ok(())
    }

    /// The first collision of a control-space configuration (roll = pitch = 0), or `None` when it is
    /// free. Checks, in order: world bounds of the body origin, joint limits, obstacles (body first, then
    /// the links in row order), self-collision.
    pub fn check_config(&self, q: &[f64]) -> Result<Option<Collision>, CollisionError> {
        let mut placement = self.placement_buffer();
        self.place_config(q, &mut placement)?;
        Ok(self.check_limits(&placement, q.arm()).or_else(|| self.check_placement(&placement)))
    }

    /// The first collision of a full body pose `T_W_B` (with roll and pitch) and joint values `q_arm`,
    /// checked as [`Self::check_config`].
    pub fn check_pose(
        &self,
        t_world_body: &Iso3,
        q_arm: &[f64],
    ) -> Result<Option<Collision>, CollisionError> {
        let mut placement = self.placement_buffer();
        self.place_pose(t_world_body, q_arm, &mut placement)?;
        Ok(self.check_limits(&placement, q_arm).or_else(|| self.check_placement(&placement)))
    }

    /// World bounds of the body origin and joint limits.
    pub(crate) fn check_limits(&self, placement: &Placement, q_arm: &[f64]) -> Option<Collision> {
        let p = placement.t_world_body.translation.vector;
        for axis in 0..3 {
            let (min, max) = (self.bounds.min[axis], self.bounds.max[axis]);
            if p[axis] < min || p[axis] > max {
                return Some(Collision::OutOfBounds { axis, value: p[axis], min, max });
            }
        }
        for (joint, (&value, &[min, max])) in q_arm.iter().zip(&self.robot.joint_limits).enumerate() {
            if value < min || value > max {
                return Some(Collision::JointLimit { joint, value, min, max });
            }
        }
        None
    }

    /// The first obstacle or self collision of a placed robot (bounds and limits are not checked).
    pub fn check_placement(&self, placement: &Placement) -> Option<Collision> {
        self.obstacle_hit(placement).or_else(|| {
            self.robot
                .self_pairs
                .iter()
                .find(|&&(a, b)| self.robot.parts_intersect(placement, a, b))
                .map(|&(a, b)| self.self_collision_of(a, b))
        })
    }

    /// The first obstacle a part of a placed robot overlaps (parts in order).
    fn obstacle_hit(&self, placement: &Placement) -> Option<Collision> {
        (0..self.robot.part_count()).find_map(|index| {
            self.part_hit(placement, index)
                .map(|obstacle| Collision::Obstacle { obstacle, part: self.robot.part(index) })
        })
    }

    fn self_collision_of(&self, a: usize, b: usize) -> Collision {
        Collision::SelfCollision { part: self.robot.part(a), other: self.robot.part(b) }
    }

    /// [`Self::check_placement`] when the placement's clearance is known, for a sequence of nearby
    /// poses (a trajectory's samples and their bisections): a robot at least [`CLEAR_OF_CONTACT`] from
    /// every obstacle overlaps none, so only self collision is tested then; and self collision is
    /// skipped while `memo` proves every pair apart ([`SelfDistances`]). The answer is
    /// [`Self::check_placement`]'s.
    pub(crate) fn check_placement_with_clearance(
        &self,
        placement: &Placement,
        q_arm: &[f64],
        clearance: &Clearance,
        memo: &mut SelfDistances,
    ) -> Option<Collision> {
        if clearance.distance < CLEAR_OF_CONTACT
            && let Some(hit) = self.obstacle_hit(placement)
        {
            return Some(hit);
        }
        self.self_collision_memo(placement, q_arm, memo)
    }

    /// A buffer for [`Self::check_placement_with_clearance`]'s self distances, empty.
    pub(crate) fn self_distances_buffer(&self) -> SelfDistances {
        let (m, pairs) = (self.robot.joint_limits.len(), self.robot.self_pairs.len());
        SelfDistances { q: vec![0.0; m], dq: vec![0.0; m], distances: vec![0.0; pairs], known: false }
    }

    /// The first self-colliding pair at joints `q_arm`, as [`Self::check_placement`] finds it. A pair's
    /// distance is Lipschitz in the joints: it changes by at most
    /// [`RobotGeometry::pair_rate`]`(Δq) = Σ_j λ_bj·|Δq_j|` between two joint vectors (only the body
    /// pose and the joints between the two parts move one relative to the other, and no point of the
    /// farther part moves more than its lever per unit joint change). So when every pair's distance at
    /// the memo's joints exceeds that bound, no pair touches and none is computed; otherwise every
    /// pair is measured at `q_arm`, which becomes the memo's joints.
    fn self_collision_memo(
        &self,
        placement: &Placement,
        q_arm: &[f64],
        memo: &mut SelfDistances,
    ) -> Option<Collision> {
        let pairs = &self.robot.self_pairs;
        if memo.known && memo.q.len() == q_arm.len() && memo.distances.len() == pairs.len() {
            for ((d, &q), &q_ref) in memo.dq.iter_mut().zip(q_arm).zip(&memo.q) {
                *d = q - q_ref;
            }
            let apart = pairs
                .iter()
                .zip(&memo.distances)
                .all(|(&(a, b), &d)| d - self.robot.pair_rate(a, b, &memo.dq) > 0.0);
            if apart {
                return None;
            }
        }
        memo.q.clear();
        memo.q.extend_from_slice(q_arm);
        memo.dq.resize(q_arm.len(), 0.0);
        memo.distances.resize(pairs.len(), 0.0);
        memo.known = true;
        let mut first = None;
        for (&(a, b), distance) in pairs.iter().zip(memo.distances.iter_mut()) {
            // Every self pair has a link capsule, whose closed-form distance is 0 exactly at contact
            // (`parts_intersect`); a pair without one is tested by parry and never skipped.
            let touching = if self.robot.pair_has_capsule(placement, a, b) {
                *distance = self.robot.parts_distance(placement, a, b);
                *distance <= 0.0
            } else {
                *distance = 0.0;
                self.robot.parts_intersect(placement, a, b)
            };
            if touching && first.is_none() {
                first = Some(self.self_collision_of(a, b));
            }
        }
        first
    }

    /// The first obstacle (lowest id) part `index` overlaps.
    fn part_hit(&self, placement: &Placement, index: usize) -> Option<ObstacleId> {
        let (shape, pose) = self.robot.part_shape(placement, index);
        let aabb = shape_aabb(shape, &pose);
        let mut hit: Option<ObstacleId> = None;
        for leaf in self.bvh.intersect_aabb(&aabb) {
            let Some(piece) = self.pieces.get(leaf as usize) else { continue };
            if hit.is_some_and(|h| h <= piece.obstacle) {
                continue;
            }
            if self.piece_intersects(piece, shape, &pose) {
                hit = Some(piece.obstacle);
            }
        }
        hit
    }

    fn piece_intersects(&self, piece: &Piece, shape: &dyn Shape, pose: &Pose) -> bool {
        let touching = query::intersection_test(&piece.pose, piece.shape.as_ref(), pose, shape)
            .map(|r| r.intersecting)
            .unwrap_or(true);
        touching || (piece.solid_mesh && self.centre_inside_mesh(piece, shape, pose))
    }

    fn centre_inside_mesh(&self, piece: &Piece, shape: &dyn Shape, pose: &Pose) -> bool {
        let centre = shape.compute_aabb(pose).center();
        piece.shape.project_point(&piece.pose, centre, true).is_inside
    }

    /// Distance from part `index` to the nearest obstacle, capped at `cap` (m): obstacles whose bounding
    /// boxes are farther than the cap are not measured, and the cap is returned when none is closer.
    /// Distances at or above `exact_below` may be lower bounds (a tube's hull); below it they are exact.
    pub(crate) fn part_distance(
        &self,
        placement: &Placement,
        index: usize,
        cap: f64,
        exact_below: f64,
    ) -> PartDistance {
        let (shape, pose) = self.robot.part_shape(placement, index);
        let aabb = shape_aabb(shape, &pose);
        let piece_distance = |piece: &Piece| {
            if piece.solid_mesh && self.centre_inside_mesh(piece, shape, &pose) {
                0.0
            } else {
                shape_distance(&piece.pose, piece.shape.as_ref(), &pose, shape)
            }
        };
        let best = self.proxy_bvh.find_best(
            cap,
            |node: &BvhNode, _| aabb_gap(node.mins(), node.maxs(), &aabb),
            |leaf, best| {
                let proxy = self.proxies.get(leaf as usize)?;
                if let Some(bound) = proxy.bore.and_then(|bore| bore.bound(shape, &pose))
                    && (bound >= exact_below || bound >= best)
                {
                    return Some(ShapeDistance::new(bound));
                }
                if let Some((hull_pose, hull)) = &proxy.hull {
                    let bound = shape_distance(hull_pose, hull.as_ref(), &pose, shape);
                    // A bound at or above the best distance so far cannot win: skip the pieces.
                    if bound >= exact_below || bound >= best {
                        return Some(ShapeDistance::new(bound));
                    }
                }
                let range = proxy.pieces.clone();
                let pieces = self.pieces.get(range.clone())?;
                if let [piece] = pieces {
                    return Some(ShapeDistance::new(piece_distance(piece)));
                }
                if pieces.len() > MAX_SORTED_PIECES {
                    return Some(ShapeDistance::new(
                        pieces.iter().map(piece_distance).fold(f64::INFINITY, f64::min),
                    ));
                }
                // The pieces nearest by bounding box first; a piece whose box is at least as far as the
                // nearest piece found (or as the best obstacle so far) cannot be nearer, so the minimum
                // is the same as over all pieces whenever it can win.
                let mut order = [(0.0f64, 0usize); MAX_SORTED_PIECES];
                for (slot, i) in order.iter_mut().zip(range) {
                    let gap = self.piece_aabbs.get(i).map_or(0.0, |b| aabb_gap(aabb.mins, aabb.maxs, b));
                    *slot = (gap, i);
                }
                let order = &mut order[..pieces.len()];
                order.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                let mut nearest = f64::INFINITY;
                for &(gap, i) in order.iter() {
                    if gap >= nearest.min(best) {
                        break;
                    }
                    if let Some(piece) = self.pieces.get(i) {
                        nearest = nearest.min(piece_distance(piece));
                    }
                }
                Some(ShapeDistance::new(nearest))
            },
        );
        match best {
            Some((leaf, d)) if d.distance < cap => PartDistance {
                distance: d.distance,
                obstacle: self
                    .proxies
                    .get(leaf as usize)
                    .and_then(|p| self.pieces.get(p.pieces.start))
                    .map(|p| p.obstacle),
            },
            _ => PartDistance { distance: cap, obstacle: None },
        }
    }

    /// A lower bound (m) on [`Self::clearance_placement`]'s distance, from bounding boxes alone: every
    /// part lies in its box and every piece in its own, so the smallest gap between a part's box and a
    /// piece's box bounds the distance from below (0 when boxes overlap; infinite without obstacles).
    /// A BVH walk and no narrow phase: a fraction of the exact query's cost.
    pub(crate) fn clearance_lower_bound(&self, placement: &Placement) -> f64 {
        let mut best = f64::INFINITY;
        for index in 0..self.robot.part_count() {
            let (shape, pose) = self.robot.part_shape(placement, index);
            let aabb = shape_aabb(shape, &pose);
            let found = self.bvh.find_best(
                best,
                |node: &BvhNode, _| aabb_gap(node.mins(), node.maxs(), &aabb),
                |leaf, _| {
                    let piece = self.piece_aabbs.get(leaf as usize)?;
                    Some(ShapeDistance::new(aabb_gap(aabb.mins, aabb.maxs, piece)))
                },
            );
            if let Some((_, d)) = found {
                best = best.min(d.distance);
            }
        }
        best
    }

    /// The clearance of a control-space configuration (roll = pitch = 0).
    pub fn clearance_config(&self, q: &[f64]) -> Result<Clearance, CollisionError> {
        let mut placement = self.placement_buffer();
        self.place_config(q, &mut placement)?;
        Ok(self.clearance_placement(&placement))
    }

    /// The clearance of a full body pose `T_W_B` and joint values `q_arm`.
    pub fn clearance_pose(&self, t_world_body: &Iso3, q_arm: &[f64]) -> Result<Clearance, CollisionError> {
        let mut placement = self.placement_buffer();
        self.place_pose(t_world_body, q_arm, &mut placement)?;
        Ok(self.clearance_placement(&placement))
    }

    /// The clearance of a placed robot: the minimum over parts of the part-to-obstacle distance.
    pub fn clearance_placement(&self, placement: &Placement) -> Clearance {
        self.clearance_placement_exact_below(placement, f64::INFINITY)
    }

    /// [`Self::clearance_placement`], exact where it is below `exact_below` (m); at or above it, the
    /// distance may be a lower bound (a part inside a tube's bore, [`Bore`]).
    pub(crate) fn clearance_placement_exact_below(
        &self,
        placement: &Placement,
        exact_below: f64,
    ) -> Clearance {
        let mut best = Clearance { distance: f64::INFINITY, obstacle: None, part: None };
        for index in 0..self.robot.part_count() {
            let d = self.part_distance(placement, index, best.distance, exact_below);
            if d.obstacle.is_some() && d.distance < best.distance {
                best = Clearance {
                    distance: d.distance,
                    obstacle: d.obstacle,
                    part: Some(self.robot.part(index)),
                };
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::base::math::Mat3;
    use crate::base::math::{Point3, Vec3, pose_from_position_rpy};
    use crate::base::model::{BodyShape, Obstacle, RotorConfig, RotorFrame, Rotors, Shape, Uav};
    use crate::collision::unit_f64;
    use rand_chacha::ChaCha8Rng;
    use rand_chacha::rand_core::SeedableRng;

    fn box_robot(half: Vec3) -> Robot {
        Robot {
            name: "box".into(),
            uav: Uav {
                mass: 1.0,
                inertia: Mat3::identity(),
                rotors: Rotors {
                    config: RotorConfig::Quad,
                    frame: RotorFrame::X,
                    arm_length: 0.2,
                    spin: vec![],
                    thrust_coefficient: 1e-5,
                    moment_coefficient: 1e-7,
                    max_thrust: 10.0,
                },
                collision: BodyShape::Box { half_extents: half },
            },
            arm: None,
        }
    }

    /// Along random joint walks (small steps with jumps between), carrying the self distances from pose
    /// to pose gives [`CollisionScene::check_placement`]'s answer at every pose, self and obstacle
    /// collisions included, while most poses compute no pair.
    #[test]
    fn carried_self_distances_give_the_exact_self_collision_answer() {
        let robot = crate::base::model::test_robots::paper_robot();
        let world = World {
            name: "w".into(),
            bounds: Aabb { min: Vec3::repeat(-10.0), max: Vec3::repeat(10.0) },
            obstacles: vec![Obstacle {
                name: "wall".into(),
                pose: pose_from_position_rpy(Vec3::new(0.0, 0.0, 0.0), 0.0, 0.0, 0.0),
                shape: Shape::Box { half_extents: Vec3::new(1.0, 1.0, 0.05) },
            }],
        };
        let scene = CollisionScene::new(&robot, &world).unwrap();
        assert!(!scene.robot.self_pairs.is_empty(), "the test needs self pairs");
        let mut memo = scene.self_distances_buffer();
        let mut placement = scene.placement_buffer();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let body = pose_from_position_rpy(Vec3::new(0.1, -0.2, 0.3), 0.1, -0.05, 0.7);
        let mut q = vec![0.0; 3];
        let (mut skipped, mut measured, mut self_hits, mut obstacle_hits) = (0, 0, 0, 0);
        for step in 0..6000 {
            let mut r = || 2.0 * unit_f64(&mut rng) - 1.0;
            if step % 500 == 0 {
                q.iter_mut().for_each(|v| *v = 1.6 * r());
            } else {
                q.iter_mut().for_each(|v| *v = (*v + 0.02 * r()).clamp(-1.6, 1.6));
            }
            scene.place_pose(&body, &q, &mut placement).unwrap();
            let clearance = scene.clearance_placement(&placement);
            let before = memo.q.clone();
            let carried = scene.check_placement_with_clearance(&placement, &q, &clearance, &mut memo);
            assert_eq!(carried, scene.check_placement(&placement), "at step {step}, q = {q:?}");
            match carried {
                Some(Collision::SelfCollision { .. }) => self_hits += 1,
                Some(_) => obstacle_hits += 1,
                None => {}
            }
            if memo.known && memo.q == before && memo.q != q {
                skipped += 1;
            } else {
                measured += 1;
            }
        }
        assert!(self_hits > 50 && obstacle_hits > 50, "{self_hits} self and {obstacle_hits} obstacle hits");
        // Poses in or near self contact are measured; the rest (more than half here) skip every pair.
        assert!(skipped > measured, "{skipped} poses skipped, {measured} measured");
    }

    /// A tube's bore bound never exceeds the exact distance to its sectors, for capsules and boxes
    /// anywhere inside the bore (also beyond the tube's ends), and is within the chords' shrink of it
    /// where the part lies along the tube; outside the bore there is no bound.
    #[test]
    fn the_bore_bounds_the_distance_to_a_tube_from_below() {
        use parry3d_f64::shape::{Capsule, Cuboid, Shape as ParryShape};
        let (r_in, r_out, h) = (0.035, 0.04, 0.15);
        let tube_pose = pose_from_position_rpy(Vec3::new(2.0, 0.1, 1.1), 0.3, 1.2, -0.4);
        let world = World {
            name: "w".into(),
            bounds: Aabb { min: Vec3::repeat(-10.0), max: Vec3::repeat(10.0) },
            obstacles: vec![Obstacle {
                name: "tube".into(),
                pose: tube_pose,
                shape: Shape::Tube { inner_radius: r_in, outer_radius: r_out, half_height: h },
            }],
        };
        let scene = CollisionScene::new(&box_robot(Vec3::repeat(0.01)), &world).unwrap();
        let bore = scene.proxies[0].bore.unwrap();
        let exact = |shape: &dyn ParryShape, pose: &Pose| {
            let pieces = scene.pieces.iter();
            pieces
                .map(|p| shape_distance(&p.pose, p.shape.as_ref(), pose, shape))
                .fold(f64::INFINITY, f64::min)
        };
        let chord_shrink = r_in * (1.0 - (std::f64::consts::PI / TUBE_SECTORS as f64).cos());
        let in_tube = |x: f64, y: f64, z: f64| convert::vector(&(tube_pose * Point3::new(x, y, z)).coords);
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let (mut bounded, mut tight) = (0, 0);
        for _ in 0..400 {
            let mut r = || unit_f64(&mut rng);
            let (radius, along) = (0.004 + 0.004 * r(), 0.25 * r());
            let (a, b) =
                (in_tube(0.02 * r(), 0.02 * r(), along), in_tube(0.02 * r(), 0.02 * r(), along + 0.1 * r()));
            let capsule = Capsule::new(a, b, radius);
            let cuboid = Cuboid::new(Vector::new(0.005, 0.004, 0.006));
            let box_pose = Pose::from(pose_from_position_rpy(
                (tube_pose * Point3::new(0.02 * r(), 0.02 * r(), 0.2 * r())).coords,
                r(),
                r(),
                r(),
            ));
            for (shape, pose) in
                [(&capsule as &dyn ParryShape, Pose::IDENTITY), (&cuboid as &dyn ParryShape, box_pose)]
            {
                let d = exact(shape, &pose);
                match bore.bound(shape, &pose) {
                    Some(bound) => {
                        bounded += 1;
                        assert!(bound > 0.0 && bound <= d + 1e-12, "bound {bound} above the distance {d}");
                        let (local_a, local_b) = match shape.as_capsule() {
                            Some(c) => (c.segment.a, c.segment.b),
                            None => (pose.translation, pose.translation),
                        };
                        let axial = |p: Vector| {
                            tube_pose.inverse_transform_point(&Point3::new(p.x, p.y, p.z)).z.abs()
                        };
                        if shape.as_capsule().is_some() && axial(local_a) < h && axial(local_b) < h {
                            tight += 1;
                            assert!(bound >= d - chord_shrink - 1e-9, "bound {bound} loose against {d}");
                        }
                    }
                    None => {}
                }
            }
        }
        assert!(bounded > 300 && tight > 50, "{bounded} bounded, {tight} along the tube");
        // Outside the bore (in the wall or beside the tube): no bound.
        let wall = Capsule::new(in_tube(0.0, 0.0, 0.0), in_tube(0.037, 0.0, 0.0), 0.002);
        assert_eq!(bore.bound(&wall, &Pose::IDENTITY), None);
    }

    /// Box body against a box obstacle, randomly posed: the clearance never exceeds the smallest distance
    /// from a dense grid of body-surface points to the obstacle (an upper bound of the true distance),
    /// and is at most the grid spacing below it.
    #[test]
    fn box_box_clearance_is_exact_to_the_sampling_resolution() {
        let body = Vec3::new(0.25, 0.25, 0.04);
        let wall = Vec3::new(0.05, 1.3, 1.3);
        let world = World {
            name: "w".into(),
            bounds: Aabb { min: Vec3::repeat(-10.0), max: Vec3::repeat(10.0) },
            obstacles: vec![Obstacle {
                name: "wall".into(),
                pose: Iso3::translation(2.4, 0.7, 1.3),
                shape: Shape::Box { half_extents: wall },
            }],
        };
        let scene = CollisionScene::new(&box_robot(body), &world).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let step = 0.005;
        for _ in 0..40 {
            let mut r = || unit_f64(&mut rng);
            let q = [2.0 + 0.1 * r(), -0.9 + 0.4 * r(), 1.4, 3.0 * r()];
            let t_wb = pose_from_position_rpy(Vec3::new(q[0], q[1], q[2]), 0.0, 0.0, q[3]);
            let c = scene.clearance_config(&q).unwrap();
            // Sample the body's faces.
            let mut best = f64::INFINITY;
            let n = |h: f64| (2.0 * h / step).ceil() as usize;
            for axis in 0..3 {
                let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
                for side in [-1.0, 1.0] {
                    for i in 0..=n(body[u]) {
                        for j in 0..=n(body[v]) {
                            let mut p = Vec3::zeros();
                            p[axis] = side * body[axis];
                            p[u] = -body[u] + 2.0 * body[u] * i as f64 / n(body[u]) as f64;
                            p[v] = -body[v] + 2.0 * body[v] * j as f64 / n(body[v]) as f64;
                            let w =
                                world.obstacles[0].pose.inverse_transform_point(&(t_wb * Point3::from(p)));
                            best = best.min((w.coords.abs() - wall).sup(&Vec3::zeros()).norm());
                        }
                    }
                }
            }
            if best > 0.0 {
                assert!(c.distance <= best + 1e-9, "clearance {} above sampled {best}", c.distance);
                assert!(c.distance >= best - step, "clearance {} far below sampled {best}", c.distance);
            }
        }
    }
}
