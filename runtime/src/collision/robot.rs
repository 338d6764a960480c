//! The robot as collision geometry: the body shape and one capsule per arm link, their placement for a
//! body pose and joint values, and bounds on how far any of their points can move along a straight
//! control-space segment (the basis of the planner's edge-validity guarantee).
//!
//! Parts: the body (the UAV's [`BodyShape`] at `T_W_B`) and, for every DH row `i` with a positive
//! collision radius, the capsule of radius `r_i` between the origins of frames `L_i` and `L_{i+1}`
//! (`L_0` is the arm base, `T_W_L0 = T_W_B · T_B_L0`, paper eq. 1).
//!
//! Motion bound. Along a control-space segment `q(t) = q_a + t·Δ`, `t ∈ [0, 1]` (yaw difference taken the
//! short way round, roll = pitch = 0), a point `x` of part `k` moves with speed
//! `|dx/dt| ≤ |Δp| + ρ_k·|Δψ| + Σ_j λ_kj·|Δq_j|`, where
//! - `ρ_k` bounds the distance of any point of part `k` from the body z axis (the yaw axis): the body's
//!   horizontal bounding radius, or for a link `|t_B_L0| + Σ_{i≤k} ℓ_i + r_k`;
//! - `λ_kj` bounds the distance of any point of part `k` from the axis of joint `j` (revolute; 1 for a
//!   prismatic joint): `Σ_{i=j..k} ℓ_i + r_k` (+ `|a_j|` for modified DH) when joint `j` precedes link `k`,
//!   else 0;
//! - `ℓ_i = √(a_i² + d_i²)` is the distance between consecutive frame origins (with the largest `|d|` the
//!   joint limits allow for a prismatic row).
//!
//! This is the triangle inequality applied to `x = p + Rz(ψ)·x_B(q)` (Schwarzer, Saha & Latombe, "Adaptive
//! dynamic collision checking for single and multiple articulated robots in complex environments", IEEE
//! T-RO 2005, use the same kind of bound).

use parry3d_f64::bounding_volume::Aabb as ParryAabb;
use parry3d_f64::math::{Pose, Vector};
use parry3d_f64::query;
use parry3d_f64::shape::{Ball, Capsule, Cuboid, Cylinder, Segment, Shape, SharedShape};
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};

use super::convert;
use super::error::CollisionError;
use super::obstacles::y_axis_to_z;
use super::segment;
use crate::base::math::JointAngle;
use crate::base::math::{Iso3, Vec3};
use crate::base::model::{Arm, BodyShape, DhConvention, JointKind, Robot};
use crate::body::kinematics::{ArmChain, MatPose, row_transform};

/// A part of the robot that can collide.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize)]
pub enum RobotPart {
    /// The UAV body.
    Body,
    /// The capsule of DH row `i` (0-based), between the origins of frames `L_i` and `L_{i+1}`.
    Link(usize),
}

/// A link capsule of the model.
#[derive(Debug, Clone)]
pub(crate) struct LinkCapsule {
    /// DH row index.
    pub row: usize,
    pub radius: f64,
    /// `ρ_k`: bound on the distance of the capsule's points from the body z axis (m).
    pub yaw_lever: f64,
    /// `λ_kj` per actuated joint (m per rad, or 1 per m for prismatic joints).
    pub joint_levers: Vec<f64>,
    /// The actuated joints that move the capsule: joints `0..moved_by` (those of rows `0..=row`).
    pub moved_by: usize,
}

/// The robot's collision geometry.
pub(crate) struct RobotGeometry {
    pub body_shape: SharedShape,
    /// Pose of the parry body shape in `B` (identity except for cylinders).
    pub body_in_b: Iso3,
    /// `ρ` of the body: its horizontal bounding radius (m).
    pub body_yaw_lever: f64,
    pub arm: Option<Arm>,
    /// The arm's DH chain with its constants precomputed (placement's forward kinematics).
    chain: Option<ArmChain>,
    pub links: Vec<LinkCapsule>,
    /// Joint position limits `[lower, upper]`, one per actuated joint.
    pub joint_limits: Vec<[f64; 2]>,
    /// `ρ` and `λ_j` of the end-effector origin.
    pub ee_yaw_lever: f64,
    pub ee_joint_levers: Vec<f64>,
    /// Pairs of parts checked for self-collision, as indices into the part list (0 = body, 1 + k = link k).
    pub self_pairs: Vec<(usize, usize)>,
}

/// Where every part of the robot is, for one body pose and joint vector. Reused as a buffer.
#[derive(Debug, Clone)]
pub struct Placement {
    pub(crate) t_world_body: Iso3,
    pub(crate) body_pose: Pose,
    /// Origins of `L_0..L_n` in `W` (empty without an arm).
    pub(crate) frame_origins: Vec<Vec3>,
    pub(crate) t_world_ee: Option<Iso3>,
    /// One capsule per entry of [`RobotGeometry::links`], in world coordinates.
    pub(crate) capsules: Vec<Capsule>,
    /// `T_W_Li` of every DH frame (a work buffer of the forward kinematics).
    frames: Vec<MatPose>,
    /// The joint angles whose sines and cosines the next placements expand around
    /// ([`ArmChain::frames_near_into`]): consecutive placements of a segment check are close.
    joint_angles: Vec<JointAngle>,
}

impl Placement {
    /// `T_W_B`, the body pose.
    pub fn t_world_body(&self) -> &Iso3 {
        &self.t_world_body
    }

    /// `T_W_ee`, the end-effector pose (`None` without an arm).
    pub fn t_world_ee(&self) -> Option<&Iso3> {
        self.t_world_ee.as_ref()
    }

    /// The origins of the DH frames `L_0..L_n` in the world (m); empty without an arm.
    pub fn frame_origins_in_world(&self) -> &[Vec3] {
        &self.frame_origins
    }

    /// The position of a subject point: the body origin or the end-effector origin (falls back to the
    /// body origin without an arm).
    pub(crate) fn ee_or_body_position(&self, end_effector: bool) -> Vec3 {
        match (&self.t_world_ee, end_effector) {
            (Some(ee), true) => ee.translation.vector,
            _ => self.t_world_body.translation.vector,
        }
    }
}

fn positive(value: f64) -> bool {
    value.is_finite() && value > 0.0
}

impl RobotGeometry {
    pub fn new(robot: &Robot) -> Result<Self, CollisionError> {
        let bad_body = |reason: String| CollisionError::BadBodyShape { reason };
        let (body_shape, body_in_b, body_yaw_lever) = match &robot.uav.collision {
            BodyShape::Sphere { radius } => {
                if !positive(*radius) {
                    return Err(bad_body(format!("sphere radius {radius} m must be positive")));
                }
                (SharedShape::new(Ball::new(*radius)), Iso3::identity(), *radius)
            }
            BodyShape::Box { half_extents } => {
                if !half_extents.iter().all(|h| positive(*h)) {
                    return Err(bad_body(format!("box half extents {half_extents:?} must be positive")));
                }
                let lever = half_extents.x.hypot(half_extents.y);
                (SharedShape::new(Cuboid::new(convert::vector(half_extents))), Iso3::identity(), lever)
            }
            BodyShape::Cylinder { radius, half_height } => {
                if !positive(*radius) || !positive(*half_height) {
                    return Err(bad_body(format!(
                        "cylinder radius {radius} m and half height {half_height} m must be positive"
                    )));
                }
                (SharedShape::new(Cylinder::new(*half_height, *radius)), y_axis_to_z(), *radius)
            }
        };
        let mut geometry = RobotGeometry {
            body_shape,
            body_in_b,
            body_yaw_lever,
            arm: robot.arm.clone(),
            chain: None,
            links: Vec::new(),
            joint_limits: Vec::new(),
            ee_yaw_lever: 0.0,
            ee_joint_levers: Vec::new(),
            self_pairs: Vec::new(),
        };
        if let Some(arm) = &robot.arm {
            geometry.add_arm(arm)?;
        }
        Ok(geometry)
    }

    fn add_arm(&mut self, arm: &Arm) -> Result<(), CollisionError> {
        let dof = arm.dof();
        if arm.joints.len() != dof {
            return Err(CollisionError::BadJoint {
                joint: arm.joints.len().min(dof),
                reason: format!("{} joint limit entries for {dof} actuated joints", arm.joints.len()),
            });
        }
        if arm.links.len() != arm.rows.len() {
            return Err(CollisionError::BadLink {
                link: arm.links.len().min(arm.rows.len()),
                reason: format!("{} link entries for {} DH rows", arm.links.len(), arm.rows.len()),
            });
        }
        for (j, limits) in arm.joints.iter().enumerate() {
            let [lo, hi] = limits.position;
            if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                return Err(CollisionError::BadJoint {
                    joint: j,
                    reason: format!("position limits [{lo}, {hi}] must be finite and ordered"),
                });
            }
            self.joint_limits.push([lo, hi]);
        }
        // Row lengths ℓ_i and the joint (if any) of every row.
        let mut row_joint = Vec::with_capacity(arm.rows.len());
        let mut lengths = Vec::with_capacity(arm.rows.len());
        let mut next_joint = 0;
        for (i, row) in arm.rows.iter().enumerate() {
            if ![row.theta_offset, row.d, row.alpha, row.a].iter().all(|v| v.is_finite()) {
                return Err(CollisionError::BadLink {
                    link: i,
                    reason: "DH parameters must be finite".into(),
                });
            }
            let d_max = match row.joint {
                JointKind::Prismatic => {
                    let [lo, hi] = self.joint_limits.get(next_joint).copied().unwrap_or([0.0, 0.0]);
                    (row.d + lo).abs().max((row.d + hi).abs())
                }
                _ => row.d.abs(),
            };
            lengths.push(row.a.hypot(d_max));
            if row.joint == JointKind::Fixed {
                row_joint.push(None);
            } else {
                row_joint.push(Some(next_joint));
                next_joint += 1;
            }
        }
        let mount_distance = arm.mount.translation.vector.norm();
        let modified = arm.convention == DhConvention::Modified;
        // λ for a point at distance `extra` beyond the origin of L_{k+1}, for every joint.
        let levers = |k: usize, extra: f64| -> Vec<f64> {
            let mut out = vec![0.0; dof];
            for (i, joint) in row_joint.iter().enumerate().take(k + 1) {
                if let Some(j) = *joint {
                    out[j] = match arm.rows[i].joint {
                        JointKind::Prismatic => 1.0,
                        _ => {
                            let chain: f64 = lengths[i..=k].iter().sum();
                            chain + extra + if modified { arm.rows[i].a.abs() } else { 0.0 }
                        }
                    };
                }
            }
            out
        };
        for (i, link) in arm.links.iter().enumerate() {
            let r = link.collision_radius;
            if !(r.is_finite() && r >= 0.0) {
                return Err(CollisionError::BadLink {
                    link: i,
                    reason: format!("collision radius {r} m must be finite and non-negative"),
                });
            }
            if r > 0.0 {
                let reach: f64 = mount_distance + lengths[..=i].iter().sum::<f64>() + r;
                self.links.push(LinkCapsule {
                    row: i,
                    radius: r,
                    yaw_lever: reach,
                    joint_levers: levers(i, r),
                    moved_by: row_joint[..=i].iter().flatten().count(),
                });
            }
        }
        let last = arm.rows.len().saturating_sub(1);
        self.ee_yaw_lever = mount_distance + lengths.iter().sum::<f64>();
        self.ee_joint_levers = if arm.rows.is_empty() { Vec::new() } else { levers(last, 0.0) };
        self.chain =
            Some(ArmChain::new(arm).map_err(|e| CollisionError::BadLink { link: 0, reason: e.to_string() })?);
        self.self_pairs = self.allowed_self_pairs(arm);
        Ok(())
    }

    /// Self-collision pairs: the body against every link but the first row's (adjacent to the body), and
    /// links whose rows are at least two apart. Pairs in contact at every one of 256 seeded random joint
    /// vectors overlap by construction (a link inside the body, links joined by zero-length rows) and are
    /// excluded too, as a generated allowed-collision matrix does.
    fn allowed_self_pairs(&self, arm: &Arm) -> Vec<(usize, usize)> {
        let mut candidates = Vec::new();
        for (k, link) in self.links.iter().enumerate() {
            if link.row >= 1 {
                candidates.push((0, 1 + k));
            }
            for (m, other) in self.links.iter().enumerate().skip(k + 1) {
                if other.row >= link.row + 2 {
                    candidates.push((1 + k, 1 + m));
                }
            }
        }
        if candidates.is_empty() {
            return candidates;
        }
        let mut rng = ChaCha8Rng::seed_from_u64(0x5e1f_c011);
        let mut always = vec![true; candidates.len()];
        let mut placement = self.empty_placement();
        let mut q = vec![0.0; arm.dof()];
        for _ in 0..256 {
            for (value, [lo, hi]) in q.iter_mut().zip(&self.joint_limits) {
                *value = lo + (hi - lo) * unit_f64(&mut rng);
            }
            self.place(&Iso3::identity(), &q, &mut placement);
            for (c, &(a, b)) in candidates.iter().enumerate() {
                if always[c] && !self.parts_intersect(&placement, a, b) {
                    always[c] = false;
                }
            }
        }
        candidates.into_iter().zip(always).filter(|(_, always)| !always).map(|(pair, _)| pair).collect()
    }

    /// Number of parts (body + link capsules).
    pub fn part_count(&self) -> usize {
        1 + self.links.len()
    }

    /// The part behind part index `index` (0 = body).
    pub fn part(&self, index: usize) -> RobotPart {
        match index.checked_sub(1).and_then(|k| self.links.get(k)) {
            Some(link) => RobotPart::Link(link.row),
            None => RobotPart::Body,
        }
    }

    pub fn dof(&self) -> usize {
        self.joint_limits.len()
    }

    pub fn empty_placement(&self) -> Placement {
        let frames = self.arm.as_ref().map_or(0, |a| a.rows.len() + 1);
        Placement {
            t_world_body: Iso3::identity(),
            body_pose: Pose::IDENTITY,
            frame_origins: Vec::with_capacity(frames),
            t_world_ee: None,
            capsules: Vec::with_capacity(self.links.len()),
            frames: vec![MatPose::identity(); frames],
            joint_angles: vec![JointAngle::new(f64::NAN); self.arm.as_ref().map_or(0, |a| a.dof())],
        }
    }

    /// Places every part for the body pose `T_W_B` and joint values `q` (length M; the public entry points
    /// validate it, a missing value would count as 0).
    pub fn place(&self, t_world_body: &Iso3, q: &[f64], out: &mut Placement) {
        out.t_world_body = *t_world_body;
        out.body_pose = convert::pose(&(t_world_body * self.body_in_b));
        out.frame_origins.clear();
        out.capsules.clear();
        out.t_world_ee = None;
        let Some(arm) = &self.arm else { return };
        let t_world_l0 = self.chain.as_ref().map(|c| MatPose::from_iso(t_world_body).compose(c.mount()));
        if let (Some(chain), Some(t_world_l0)) = (&self.chain, t_world_l0)
            && chain.frames_near_into(&t_world_l0, q, &mut out.frames, &mut out.joint_angles).is_ok()
        {
            // Rotation matrices with the rows' constants precomputed: one sine and cosine per joint.
            out.frame_origins.extend(out.frames.iter().map(|frame| frame.translation));
            out.t_world_ee = out.frames.last().map(MatPose::to_iso);
        } else {
            self.place_chain_by_rows(arm, t_world_body, q, out);
        }
        for link in &self.links {
            let (a, b) = (out.frame_origins[link.row], out.frame_origins[link.row + 1]);
            out.capsules.push(Capsule::new(convert::vector(&a), convert::vector(&b), link.radius));
        }
    }

    /// The frame origins and end effector row by row (a missing joint value counts as 0).
    fn place_chain_by_rows(&self, arm: &Arm, t_world_body: &Iso3, q: &[f64], out: &mut Placement) {
        let mut t = t_world_body * arm.mount;
        out.frame_origins.push(t.translation.vector);
        let mut next_joint = 0;
        for row in &arm.rows {
            let qi = if row.joint == JointKind::Fixed {
                0.0
            } else {
                next_joint += 1;
                q.get(next_joint - 1).copied().unwrap_or(0.0)
            };
            t *= row_transform(arm.convention, row, qi);
            out.frame_origins.push(t.translation.vector);
        }
        out.t_world_ee = Some(t);
    }

    /// Part `index` of a placement as a parry shape and pose.
    pub fn part_shape<'a>(&'a self, placement: &'a Placement, index: usize) -> (&'a dyn Shape, Pose) {
        match index.checked_sub(1).and_then(|k| placement.capsules.get(k)) {
            Some(capsule) => (capsule as &dyn Shape, Pose::IDENTITY),
            None => (self.body_shape.as_ref(), placement.body_pose),
        }
    }

    /// Whether parts `a` and `b` touch or overlap. Pairs with a link capsule (every self-collision pair)
    /// by the closed-form distances of [`shape_distance`], which are 0 exactly then (and cheaper than a
    /// GJK intersection test); others by parry's intersection test.
    pub fn parts_intersect(&self, placement: &Placement, a: usize, b: usize) -> bool {
        let (sa, pa) = self.part_shape(placement, a);
        let (sb, pb) = self.part_shape(placement, b);
        if sa.as_capsule().is_some() || sb.as_capsule().is_some() {
            return shape_distance(&pa, sa, &pb, sb) <= 0.0;
        }
        query::intersection_test(&pa, sa, &pb, sb).map(|r| r.intersecting).unwrap_or(true)
    }

    /// Whether part `a` or `b` is a link capsule (then [`Self::parts_intersect`] is
    /// [`Self::parts_distance`]` <= 0`).
    pub fn pair_has_capsule(&self, placement: &Placement, a: usize, b: usize) -> bool {
        let (sa, _) = self.part_shape(placement, a);
        let (sb, _) = self.part_shape(placement, b);
        sa.as_capsule().is_some() || sb.as_capsule().is_some()
    }

    pub fn parts_distance(&self, placement: &Placement, a: usize, b: usize) -> f64 {
        let (sa, pa) = self.part_shape(placement, a);
        let (sb, pb) = self.part_shape(placement, b);
        shape_distance(&pa, sa, &pb, sb)
    }

    /// Speed bound (m per unit segment parameter) of every point of part `index` for a control-space step
    /// with absolute position change `dp` (m), yaw change `dyaw` (rad) and joint changes `dq`.
    pub fn part_rate(&self, index: usize, dp: f64, dyaw: f64, dq: &[f64]) -> f64 {
        match index.checked_sub(1).and_then(|k| self.links.get(k)) {
            Some(link) => {
                dp + link.yaw_lever * dyaw
                    + link.joint_levers.iter().zip(dq).map(|(l, d)| l * d.abs()).sum::<f64>()
            }
            None => dp + self.body_yaw_lever * dyaw,
        }
    }

    /// Speed bound of the distance between parts `a` and `b` (a self-collision pair) for joint changes
    /// `dq`: the speed of the farther part's points relative to the nearer part. The distance is
    /// invariant under the joints that move both parts rigidly together (those before the nearer one)
    /// and under the base motion, so only the joints between them count:
    /// `L = Σ_{j moves b, not a} λ_bj·|Δq_j|` (the body is moved by no joint). Tighter than the sum of
    /// the two parts' rates in the body frame.
    pub fn pair_rate(&self, a: usize, b: usize, dq: &[f64]) -> f64 {
        let link = |index: usize| index.checked_sub(1).and_then(|k| self.links.get(k));
        let (near, far) = if a <= b { (a, b) } else { (b, a) };
        let Some(far) = link(far) else { return 0.0 };
        let skip = link(near).map_or(0, |l| l.moved_by);
        far.joint_levers.iter().zip(dq).skip(skip).map(|(l, d)| l * d.abs()).sum()
    }

    /// Speed bound of the end-effector origin (or the body origin when `end_effector` is false).
    pub fn point_rate(&self, end_effector: bool, dp: f64, dyaw: f64, dq: &[f64]) -> f64 {
        if end_effector && self.arm.is_some() {
            dp + self.ee_yaw_lever * dyaw
                + self.ee_joint_levers.iter().zip(dq).map(|(l, d)| l * d.abs()).sum::<f64>()
        } else {
            dp
        }
    }

    /// Largest yaw lever of any part: how far (m) a robot point can be from the yaw axis.
    pub fn max_yaw_lever(&self) -> f64 {
        self.links.iter().map(|l| l.yaw_lever).fold(self.body_yaw_lever, f64::max)
    }

    /// Largest joint lever of joint `j` over all parts and the end effector (m/rad).
    pub fn max_joint_lever(&self, j: usize) -> f64 {
        self.links
            .iter()
            .filter_map(|l| l.joint_levers.get(j))
            .chain(self.ee_joint_levers.get(j))
            .fold(0.0, |a, &b| a.max(b))
    }

    /// True when neither collisions nor any part depend on yaw: a sphere or upright cylinder body and
    /// no arm.
    pub fn yaw_symmetric(&self) -> bool {
        self.arm.is_none() && (self.body_shape.as_ball().is_some() || self.body_shape.as_cylinder().is_some())
    }
}

/// The world-axis bounding box of a placed shape. A cylinder's in closed form: with its axis `a` (unit,
/// world axes; parry's cylinders run along local y), half height h and radius r, the extent along world
/// axis i is `h·|a_i| + r·√(1 − a_i²)` (the end discs' extent plus the axis's), the same box parry's
/// support-map construction finds with six support queries; other shapes ask parry.
pub(crate) fn shape_aabb(shape: &dyn Shape, pose: &Pose) -> ParryAabb {
    let Some(cylinder) = shape.as_cylinder() else { return shape.compute_aabb(pose) };
    let axis = pose.rotation * Vector::Y;
    let (h, r) = (cylinder.half_height, cylinder.radius);
    let extent = |a: f64| h * a.abs() + r * (1.0 - a * a).max(0.0).sqrt();
    let half = Vector::new(extent(axis.x), extent(axis.y), extent(axis.z));
    ParryAabb::new(pose.translation - half, pose.translation + half)
}

/// The distance (m) between two placed shapes, 0 when they touch or overlap.
///
/// parry 0.31's dispatcher measures box–box distances from the closest features its separating-axis
/// search finds, which can overestimate the distance (we measured 0.21 m for boxes 0.06 m apart), and an
/// overestimate would break the planner's conservative advancement (reported upstream as
/// dimforge/parry#431, see also #436; our regression test is
/// `box_box_clearance_is_exact_to_the_sampling_resolution`).
/// Box pairs therefore go through GJK
/// (`distance_support_map_support_map`), like every other convex pair; the rest uses the dispatcher.
pub(crate) fn shape_distance(pose1: &Pose, shape1: &dyn Shape, pose2: &Pose, shape2: &dyn Shape) -> f64 {
    // Capsule–box, the most frequent pair (links against walls and the body), in closed form.
    if let (Some(capsule), Some(cuboid)) = (shape1.as_capsule(), shape2.as_cuboid()) {
        return capsule_box_distance(pose2, cuboid, pose1, capsule);
    }
    if let (Some(cuboid), Some(capsule)) = (shape1.as_cuboid(), shape2.as_capsule()) {
        return capsule_box_distance(pose1, cuboid, pose2, capsule);
    }
    // The level body's cylinder against upright boxes (walls, stands), in closed form when aligned.
    if let (Some(cylinder), Some(cuboid)) = (shape1.as_cylinder(), shape2.as_cuboid())
        && let Some(d) = aligned_cylinder_box_distance(pose1, cylinder, pose2, cuboid)
    {
        return d;
    }
    if let (Some(cuboid), Some(cylinder)) = (shape1.as_cuboid(), shape2.as_cylinder())
        && let Some(d) = aligned_cylinder_box_distance(pose2, cylinder, pose1, cuboid)
    {
        return d;
    }
    if let (Some(c1), Some(c2)) = (shape1.as_cuboid(), shape2.as_cuboid()) {
        let pos12 = pose1.inv_mul(pose2);
        return query::details::distance_support_map_support_map(&pos12, c1, c2);
    }
    // Capsules against capsules, balls, cylinders and other convex shapes through their segments.
    if let Some(capsule) = shape1.as_capsule() {
        return capsule_distance(pose1, capsule, pose2, shape2);
    }
    if let Some(capsule) = shape2.as_capsule() {
        return capsule_distance(pose2, capsule, pose1, shape1);
    }
    query::distance(pose1, shape1, pose2, shape2).map(|r| r.distance).unwrap_or(0.0)
}

/// Distance (m) between a capsule and another shape: the distance from the capsule's segment minus its
/// radius (see [`super::segment`]); closed form against capsules and balls, a root-finding bound
/// against cylinders (below the exact value by at most 1e-10 m), GJK on the
/// segment against other convex shapes, the dispatcher otherwise.
fn capsule_distance(capsule_pose: &Pose, capsule: &Capsule, other_pose: &Pose, other: &dyn Shape) -> f64 {
    let to_other = other_pose.inv_mul(capsule_pose);
    let (a, b) = (to_other.transform_point(capsule.segment.a), to_other.transform_point(capsule.segment.b));
    let from_segment = if let Some(c) = other.as_capsule() {
        segment::segment_segment_distance(a, b, c.segment.a, c.segment.b) - c.radius
    } else if let Some(ball) = other.as_ball() {
        segment::point_segment_distance(Vector::ZERO, a, b) - ball.radius
    } else if let Some(cylinder) = other.as_cylinder() {
        segment::segment_cylinder_distance(a, b, cylinder.radius, cylinder.half_height)
    } else if let Some(support) = other.as_support_map() {
        let segment = Segment::new(a, b);
        query::details::distance_support_map_support_map(&Pose::IDENTITY, support, &segment)
    } else {
        return query::distance(capsule_pose, capsule, other_pose, other).map(|r| r.distance).unwrap_or(0.0);
    };
    (from_segment - capsule.radius).max(0.0)
}

/// Off-axis components (of a unit axis in the box frame) below which a cylinder counts as aligned with
/// a box axis: the closed form is then exact to below 1e-11 m for shapes of metres.
const ALIGNED: f64 = 1e-12;

/// Distance (m) between a cylinder and a box one of whose axes is the cylinder's (to [`ALIGNED`]), e.g.
/// the level UAV body against an upright wall; `None` otherwise. Along that axis both are prisms, a disc
/// × an interval and a rectangle × an interval, and the distance between two such products is
/// `√(d⊥² + d∥²)`: `d⊥ = max(0, dist(c⊥, rectangle) − r)` between the disc (centre c⊥, radius r) and the
/// rectangle in the cross-section, `d∥ = max(0, |c∥| − h_c − h_b)` between the intervals (box frame,
/// half heights h). 0 when they overlap, as parry's distance.
fn aligned_cylinder_box_distance(
    cylinder_pose: &Pose,
    cylinder: &Cylinder,
    box_pose: &Pose,
    cuboid: &Cuboid,
) -> Option<f64> {
    let in_box = box_pose.inv_mul(cylinder_pose);
    // parry's cylinders run along their local y axis.
    let axis = in_box.rotation * Vector::Y;
    let along = (0..3).find(|&k| (0..3).all(|i| i == k || axis[i].abs() <= ALIGNED))?;
    let (h, c) = (cuboid.half_extents, in_box.translation);
    let axial = (c[along].abs() - cylinder.half_height - h[along]).max(0.0);
    let outside = |i: usize| (c[i].abs() - h[i]).max(0.0);
    let (u, v) = ((along + 1) % 3, (along + 2) % 3);
    let across = ((outside(u).powi(2) + outside(v).powi(2)).sqrt() - cylinder.radius).max(0.0);
    Some((across * across + axial * axial).sqrt())
}

/// Distance (m) between a capsule and a box, exactly: in the box frame the squared distance from the
/// axis point `x(t) = a + t·(b − a)` to the box, `f(t) = Σ_k max(0, |x_k(t)| − h_k)²`, is convex and
/// piecewise quadratic with breakpoints where `|x_k(t)| = h_k`; its minimum over `[0, 1]` is the minimum
/// of the per-piece minima. The capsule's distance is `√min f − r` (0 when they overlap).
fn capsule_box_distance(box_pose: &Pose, cuboid: &Cuboid, capsule_pose: &Pose, capsule: &Capsule) -> f64 {
    let to_box = box_pose.inv_mul(capsule_pose);
    let a = to_box.transform_point(capsule.segment.a);
    let d = to_box.transform_point(capsule.segment.b) - a;
    let h = cuboid.half_extents;
    let mut breaks = [0.0f64; 8];
    breaks[1] = 1.0;
    let mut n = 2;
    for k in 0..3 {
        if d[k] != 0.0 {
            for bound in [-h[k], h[k]] {
                let t = (bound - a[k]) / d[k];
                if t > 0.0 && t < 1.0 {
                    breaks[n] = t;
                    n += 1;
                }
            }
        }
    }
    let breaks = &mut breaks[..n];
    breaks.sort_by(f64::total_cmp);
    let f = |t: f64| -> f64 { (0..3).map(|k| ((a[k] + t * d[k]).abs() - h[k]).max(0.0).powi(2)).sum() };
    let mut best = f(0.0).min(f(1.0));
    for w in breaks.windows(2) {
        let (t0, t1) = (w[0], w[1]);
        let mid = 0.5 * (t0 + t1);
        // On this piece every axis term is 0 or (x_k − s·h_k)² with a fixed sign s.
        let (mut qa, mut qb) = (0.0, 0.0);
        for k in 0..3 {
            let x = a[k] + mid * d[k];
            let offset = if x > h[k] {
                a[k] - h[k]
            } else if x < -h[k] {
                a[k] + h[k]
            } else {
                continue;
            };
            qa += d[k] * d[k];
            qb += 2.0 * d[k] * offset;
        }
        if qa > 0.0 {
            let t = (-qb / (2.0 * qa)).clamp(t0, t1);
            best = best.min(f(t));
        }
    }
    (best.sqrt() - capsule.radius).max(0.0)
}

/// A uniform `f64` in `[0, 1)` from the top 53 bits of a `u64`.
pub(crate) fn unit_f64(rng: &mut impl Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::base::math::body_pose_level;
    use std::f64::consts::PI;

    pub(crate) use crate::base::model::test_robots::paper_robot;

    /// The motion bound holds: for random segments, no frame origin or capsule surface point moves
    /// farther between two parameters than the bound times their distance.
    #[test]
    fn part_rates_bound_the_motion_of_every_point() {
        let robot = paper_robot();
        let geometry = RobotGeometry::new(&robot).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let (mut pa, mut pb) = (geometry.empty_placement(), geometry.empty_placement());
        for _ in 0..500 {
            let mut r = || 2.0 * unit_f64(&mut rng) - 1.0;
            let a: Vec<f64> = (0..7).map(|k| if k < 4 { r() * 2.0 } else { r() * PI }).collect();
            let delta: Vec<f64> = (0..7).map(|_| r() * 0.3).collect();
            let at = |t: f64| -> Vec<f64> { a.iter().zip(&delta).map(|(x, d)| x + t * d).collect() };
            let dp = Vec3::new(delta[0], delta[1], delta[2]).norm();
            let (t0, t1) = (0.2, 0.7);
            let (qa, qb) = (at(t0), at(t1));
            geometry.place(&body_pose_level(qa[0], qa[1], qa[2], qa[3]), &qa[4..], &mut pa);
            geometry.place(&body_pose_level(qb[0], qb[1], qb[2], qb[3]), &qb[4..], &mut pb);
            for (k, link) in geometry.links.iter().enumerate() {
                let bound = geometry.part_rate(1 + k, dp, delta[3].abs(), &delta[4..]) * (t1 - t0);
                for end in [link.row, link.row + 1] {
                    let moved = (pa.frame_origins[end] - pb.frame_origins[end]).norm();
                    assert!(moved <= bound + 1e-12, "link {k} end {end}: moved {moved} > bound {bound}");
                }
            }
            let ee = (pa.t_world_ee.unwrap().translation.vector - pb.t_world_ee.unwrap().translation.vector)
                .norm();
            let bound = geometry.point_rate(true, dp, delta[3].abs(), &delta[4..]) * (t1 - t0);
            assert!(ee <= bound + 1e-12);
            // Body corners.
            for corner in [Vec3::new(0.25, 0.25, 0.06), Vec3::new(-0.25, 0.25, -0.06)] {
                let moved = (pa.t_world_body * crate::base::math::Point3::from(corner)
                    - pb.t_world_body * crate::base::math::Point3::from(corner))
                .norm();
                let bound = geometry.part_rate(0, dp, delta[3].abs(), &delta[4..]) * (t1 - t0);
                assert!(moved <= bound + 1e-12);
            }
        }
    }

    /// Self-pair distances change no faster than the pair rate along random joint segments, and the
    /// joints the rate leaves out (those moving both parts of a link pair) indeed leave the distance alone.
    #[test]
    fn pair_rates_bound_the_change_of_self_distances() {
        let robot = paper_robot();
        let geometry = RobotGeometry::new(&robot).unwrap();
        assert!(geometry.self_pairs.iter().any(|&(a, _)| a > 0), "the test needs a link-link pair");
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let (mut pa, mut pb) = (geometry.empty_placement(), geometry.empty_placement());
        let body = Iso3::identity();
        for _ in 0..500 {
            let mut r = || 2.0 * unit_f64(&mut rng) - 1.0;
            let a: Vec<f64> = (0..3).map(|_| r() * PI / 2.0).collect();
            let b: Vec<f64> = (0..3).map(|_| r() * PI / 2.0).collect();
            let dq: Vec<f64> = a.iter().zip(&b).map(|(x, y)| y - x).collect();
            let at = |t: f64| -> Vec<f64> { a.iter().zip(&dq).map(|(x, d)| x + t * d).collect() };
            for k in 0..8 {
                let (t0, t1) = (k as f64 / 8.0, (k + 1) as f64 / 8.0);
                geometry.place(&body, &at(t0), &mut pa);
                geometry.place(&body, &at(t1), &mut pb);
                for &(p, o) in &geometry.self_pairs {
                    let change =
                        (geometry.parts_distance(&pa, p, o) - geometry.parts_distance(&pb, p, o)).abs();
                    let bound = geometry.pair_rate(p, o, &dq) * (t1 - t0);
                    assert!(change <= bound + 1e-9, "pair ({p}, {o}): distance changed {change} > {bound}");
                }
            }
            // Only the joints before both parts move: a link pair's distance stays.
            for &(p, o) in geometry.self_pairs.iter().filter(|&&(p, _)| p > 0) {
                let shared = geometry.links[p - 1].moved_by;
                let mut moved = a.clone();
                moved.iter_mut().take(shared).for_each(|q| *q += 0.7);
                geometry.place(&body, &a, &mut pa);
                geometry.place(&body, &moved, &mut pb);
                let change = (geometry.parts_distance(&pa, p, o) - geometry.parts_distance(&pb, p, o)).abs();
                assert!(change < 1e-9, "pair ({p}, {o}) changed by {change} under the shared joints");
                let shared_dq: Vec<f64> = (0..3).map(|j| if j < shared { 0.7 } else { 0.0 }).collect();
                assert_eq!(geometry.pair_rate(p, o, &shared_dq), 0.0);
            }
        }
    }

    /// The closed-form cylinder box equals parry's support-map box.
    #[test]
    fn cylinder_aabb_equals_the_support_map_one() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let cylinder = Cylinder::new(0.07, 0.43);
        for _ in 0..500 {
            let mut r = || 2.0 * unit_f64(&mut rng) - 1.0;
            let pose = convert::pose(&crate::base::math::pose_from_position_rpy(
                Vec3::new(r(), r(), r()),
                r() * PI,
                r(),
                r() * PI,
            ));
            let (ours, parry) = (shape_aabb(&cylinder, &pose), cylinder.compute_aabb(&pose));
            assert!((ours.mins - parry.mins).abs().max_element() < 1e-12);
            assert!((ours.maxs - parry.maxs).abs().max_element() < 1e-12);
        }
        let level = convert::pose(&(Iso3::translation(1.0, 2.0, 3.0) * y_axis_to_z()));
        let aabb = shape_aabb(&cylinder, &level);
        assert!((aabb.maxs - Vector::new(1.43, 2.43, 3.07)).abs().max_element() < 1e-12);
    }

    #[test]
    fn capsule_box_distance_matches_gjk() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let cuboid = Cuboid::new(parry3d_f64::math::Vector::new(0.3, 0.1, 0.5));
        for _ in 0..2000 {
            let mut r = || 2.0 * unit_f64(&mut rng) - 1.0;
            let v = |x: f64, y: f64, z: f64| parry3d_f64::math::Vector::new(x, y, z);
            let capsule = Capsule::new(v(r(), r(), r()), v(r(), r(), r()), 0.05 * (1.0 + r()));
            let box_pose = convert::pose(&crate::base::math::pose_from_position_rpy(
                Vec3::new(r(), r(), r()) * 0.3,
                r(),
                r(),
                r(),
            ));
            let exact = capsule_box_distance(&box_pose, &cuboid, &Pose::IDENTITY, &capsule);
            let pos12 = box_pose.inv_mul(&Pose::IDENTITY);
            let gjk = query::details::distance_support_map_support_map(&pos12, &cuboid, &capsule);
            // Reference: ternary search of the convex point-to-box distance along the axis.
            let to_box = box_pose.inverse();
            let at = |t: f64| {
                let p =
                    to_box.transform_point(capsule.segment.a + (capsule.segment.b - capsule.segment.a) * t);
                (p.abs() - cuboid.half_extents).max(parry3d_f64::math::Vector::ZERO).length()
            };
            let (mut lo, mut hi) = (0.0, 1.0);
            for _ in 0..200 {
                let (m1, m2) = (lo + (hi - lo) / 3.0, hi - (hi - lo) / 3.0);
                if at(m1) <= at(m2) { hi = m2 } else { lo = m1 }
            }
            let reference = (at(0.5 * (lo + hi)) - capsule.radius).max(0.0);
            assert!((exact - reference).abs() < 1e-9, "closed form {exact} vs reference {reference}");
            // GJK agrees to its own tolerance (it converges from above).
            assert!(gjk >= exact - 1e-9 && gjk - exact < 1e-4, "closed form {exact} vs GJK {gjk}");
        }
    }

    #[test]
    fn aligned_cylinder_box_distance_matches_gjk_and_hand_cases() {
        let v = parry3d_f64::math::Vector::new;
        let cuboid = Cuboid::new(v(0.05, 2.35, 1.5));
        let cylinder = Cylinder::new(0.05, 0.43);
        let upright = |x: f64, y: f64, z: f64| convert::pose(&(Iso3::translation(x, y, z) * y_axis_to_z()));
        // Beside the wall, above it, and off its corner (wall at the origin, 0.1 m thick, 4.7 m long).
        let cases = [
            ((1.0, 0.0, 0.0), 1.0 - 0.05 - 0.43),
            ((0.0, 0.0, 2.0), 2.0 - 1.5 - 0.05),
            ((1.05, 3.35, 0.0), (2.0f64.sqrt() - 0.43)),
            ((0.2, 0.0, 0.0), 0.0),
        ];
        for ((x, y, z), expected) in cases {
            let d = aligned_cylinder_box_distance(&upright(x, y, z), &cylinder, &Pose::IDENTITY, &cuboid);
            assert!(d.is_some_and(|d| (d - expected).abs() < 1e-12), "{x} {y} {z}: {d:?} vs {expected}");
        }
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for _ in 0..2000 {
            let mut r = || 2.0 * unit_f64(&mut rng) - 1.0;
            // The box turned about the world z axis only (an upright wall), the cylinder's axis along z.
            let box_pose = convert::pose(&crate::base::math::pose_from_position_rpy(
                Vec3::new(r(), r(), r()),
                0.0,
                0.0,
                3.0 * r(),
            ));
            let cylinder_pose = upright(2.0 * r(), 2.0 * r(), 2.0 * r());
            let exact = aligned_cylinder_box_distance(&cylinder_pose, &cylinder, &box_pose, &cuboid)
                .expect("upright shapes are aligned");
            let gjk =
                query::distance(&cylinder_pose, &cylinder, &box_pose, &cuboid).expect("distance").distance;
            // GJK converges from above, to its own tolerance on the curved side.
            assert!(gjk >= exact - 1e-9 && gjk - exact < 1e-4, "closed form {exact} vs GJK {gjk}");
            assert_eq!(shape_distance(&box_pose, &cuboid, &cylinder_pose, &cylinder), exact);
        }
        // A tilted body is not aligned: the caller falls back to GJK.
        let tilted = convert::pose(&crate::base::math::pose_from_position_rpy(
            Vec3::new(1.0, 0.0, 0.0),
            0.1,
            0.0,
            0.0,
        ));
        assert!(aligned_cylinder_box_distance(&tilted, &cylinder, &Pose::IDENTITY, &cuboid).is_none());
    }

    #[test]
    fn self_pairs_exclude_adjacent_and_structural_overlaps() {
        let geometry = RobotGeometry::new(&paper_robot()).unwrap();
        // Body against link of row 0 is adjacent; link rows 1 and 3 touch through the zero-length row 2.
        for &(a, b) in &geometry.self_pairs {
            assert_ne!((geometry.part(a), geometry.part(b)), (RobotPart::Body, RobotPart::Link(0)));
            assert_ne!((geometry.part(a), geometry.part(b)), (RobotPart::Link(1), RobotPart::Link(3)));
        }
        // The peg (row 3) can swing into the body, so that pair is checked.
        assert!(
            geometry
                .self_pairs
                .iter()
                .any(|&(a, b)| geometry.part(a) == RobotPart::Body && geometry.part(b) == RobotPart::Link(3))
        );
    }
}
