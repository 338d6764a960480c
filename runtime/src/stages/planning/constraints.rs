//! Task-space constraints of a mission, evaluated on configurations and poses as signed margins.
//!
//! Every constraint becomes a margin `m` (m) that is ≥ 0 when satisfied:
//! - `Inside { subject, region }`: `m = −sd_region(p)`, the depth of the subject point inside the region;
//! - `Outside { subject, region }`: `m = sd_region(p)`;
//! - `BodyHeight { min, max }`: `m = min(z − min, max − z)`;
//! - `Clearance { min_distance }`: `m = clearance − min_distance` (clearance from the collision scene).
//!
//! `sd_region` is the exact signed distance of a box, sphere or cylinder (negative inside; Quílez,
//! "Distance functions", for the box `|max(|p| − h, 0)| + min(max_k(|p_k| − h_k), 0)`, and the same form
//! for the cylinder with the radial and axial excesses). The subject is the end-effector origin
//! (`T_W_ee`, paper eq. 1) or the body origin. Because margins are distances, they change at most as fast
//! as the subject point moves, which is what lets the planner check them along segments with the same
//! conservative advancement as collisions.
//!
//! Spans: a constraint with span `from..=to` applies at the waypoints `from..=to` and on the path between
//! them, i.e. on the waypoint pairs `(i, i+1)` with `from ≤ i` and `i + 1 ≤ to`.

use serde::{Deserialize, Serialize};

use crate::base::math::{Iso3, Vec3};
use crate::base::model::{Constraint, ConstraintId, ConstraintKind, Mission, Region, Shape, Subject};
use crate::collision::{CollisionError, CollisionScene, Placement};

/// Why the constraints of a mission cannot be evaluated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConstraintError {
    #[error("constraint {constraint:?} (`{name}`): {reason}")]
    Invalid { constraint: ConstraintId, name: String, reason: String },
}

/// Which constraints apply.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Scope {
    /// Every constraint, whatever its span.
    All,
    /// The constraints active on the path from waypoint `i` to `i + 1`.
    Pair(usize),
    /// The constraints active at waypoint `i`.
    Waypoint(usize),
}

/// A violated constraint.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Violation {
    pub constraint: ConstraintId,
    /// The signed margin (m): negative, by how much the constraint is violated.
    pub margin: f64,
}

#[derive(Debug, Clone)]
pub(crate) enum CompiledKind {
    Region { end_effector: bool, inside: bool, t_region_world: Iso3, shape: RegionShape },
    Height { min: f64, max: f64 },
    Clearance { min_distance: f64 },
}

#[derive(Debug, Clone, Copy)]
pub(crate) enum RegionShape {
    Box { half_extents: Vec3 },
    Sphere { radius: f64 },
    Cylinder { radius: f64, half_height: f64 },
}

#[derive(Debug, Clone)]
pub(crate) struct CompiledConstraint {
    pub id: ConstraintId,
    /// `(from, to)` waypoint indices, inclusive; `None`: everywhere.
    pub span: Option<(usize, usize)>,
    pub kind: CompiledKind,
}

impl CompiledConstraint {
    fn applies(&self, scope: Scope) -> bool {
        match (scope, self.span) {
            (Scope::All, _) | (_, None) => true,
            (Scope::Pair(i), Some((from, to))) => from <= i && i < to,
            (Scope::Waypoint(i), Some((from, to))) => from <= i && i <= to,
        }
    }

    /// The margin of a placed robot (m). `clearance` gives the robot's clearance on demand.
    pub fn margin(&self, placement: &Placement, clearance: impl FnOnce() -> f64) -> f64 {
        match &self.kind {
            CompiledKind::Region { end_effector, inside, t_region_world, shape } => {
                let p = placement.ee_or_body_position(*end_effector);
                let sd = shape.signed_distance(&t_region_world.transform_point(&p.into()).coords);
                if *inside { -sd } else { sd }
            }
            CompiledKind::Height { min, max } => {
                let z = placement.t_world_body().translation.vector.z;
                (z - min).min(max - z)
            }
            CompiledKind::Clearance { min_distance } => clearance() - min_distance,
        }
    }
}

impl RegionShape {
    /// Exact signed distance (m) of a point in the region's frame; negative inside.
    pub fn signed_distance(&self, p: &Vec3) -> f64 {
        match *self {
            RegionShape::Box { half_extents } => {
                let q = p.abs() - half_extents;
                q.sup(&Vec3::zeros()).norm() + q.max().min(0.0)
            }
            RegionShape::Sphere { radius } => p.norm() - radius,
            RegionShape::Cylinder { radius, half_height } => {
                let (dr, dz) = (p.x.hypot(p.y) - radius, p.z.abs() - half_height);
                dr.max(0.0).hypot(dz.max(0.0)) + dr.max(dz).min(0.0)
            }
        }
    }
}

/// The mission's task-space constraints, ready to evaluate.
#[derive(Debug, Clone, Default)]
pub struct TaskConstraints {
    pub(crate) items: Vec<CompiledConstraint>,
}

fn region_shape(region: &Region) -> Result<RegionShape, String> {
    let positive = |v: f64, what: &str| {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(format!("region `{}`: {what} must be positive", region.name))
        }
    };
    match &region.shape {
        Shape::Box { half_extents } => {
            for k in 0..3 {
                positive(half_extents[k], "a half extent")?;
            }
            Ok(RegionShape::Box { half_extents: *half_extents })
        }
        Shape::Sphere { radius } => Ok(RegionShape::Sphere { radius: positive(*radius, "the radius")? }),
        Shape::Cylinder { radius, half_height } => Ok(RegionShape::Cylinder {
            radius: positive(*radius, "the radius")?,
            half_height: positive(*half_height, "the half height")?,
        }),
        Shape::Tube { .. } | Shape::Mesh { .. } => {
            Err(format!("region `{}` must be a box, sphere or cylinder", region.name))
        }
    }
}

impl TaskConstraints {
    /// Compiles the mission's constraints; fails on malformed regions, spans or values.
    pub fn new(mission: &Mission) -> Result<Self, ConstraintError> {
        Self::compile(&mission.constraints, mission.waypoints.len(), mission.robot.arm.is_some())
    }

    /// Compiles `constraints` of a mission with `waypoints` waypoints whose robot has an arm or not:
    /// everything [`Self::new`] reads of the mission.
    pub fn compile(
        constraints: &[Constraint],
        waypoints: usize,
        has_arm: bool,
    ) -> Result<Self, ConstraintError> {
        let mut items = Vec::with_capacity(constraints.len());
        for (index, c) in constraints.iter().enumerate() {
            let id = ConstraintId(index);
            let invalid =
                |reason: String| ConstraintError::Invalid { constraint: id, name: c.name.clone(), reason };
            let span = match c.span {
                None => None,
                Some(s) => {
                    if s.from.0 > s.to.0 || s.to.0 >= waypoints {
                        return Err(invalid(format!(
                            "span {}..{} does not name consecutive waypoints of the {}",
                            s.from.0, s.to.0, waypoints
                        )));
                    }
                    Some((s.from.0, s.to.0))
                }
            };
            let region_kind = |subject: &Subject, region: &Region, inside: bool| {
                let end_effector = *subject == Subject::EndEffector;
                if end_effector && !has_arm {
                    return Err(invalid("an end-effector constraint needs a robot with an arm".into()));
                }
                let finite = region.pose.translation.vector.iter().all(|v| v.is_finite())
                    && region.pose.rotation.coords.iter().all(|v| v.is_finite());
                if !finite {
                    return Err(invalid(format!("region `{}` has a non-finite pose", region.name)));
                }
                Ok(CompiledKind::Region {
                    end_effector,
                    inside,
                    t_region_world: region.pose.inverse(),
                    shape: region_shape(region).map_err(invalid)?,
                })
            };
            let kind = match &c.kind {
                ConstraintKind::Inside { subject, region } => region_kind(subject, region, true)?,
                ConstraintKind::Outside { subject, region } => region_kind(subject, region, false)?,
                ConstraintKind::BodyHeight { min, max } => {
                    let (min, max) = (min.unwrap_or(f64::NEG_INFINITY), max.unwrap_or(f64::INFINITY));
                    if min.is_nan() || max.is_nan() || min > max {
                        return Err(invalid(format!("height bounds [{min}, {max}] must be ordered")));
                    }
                    CompiledKind::Height { min, max }
                }
                ConstraintKind::Clearance { min_distance } => {
                    if !(min_distance.is_finite() && *min_distance >= 0.0) {
                        return Err(invalid(format!("clearance {min_distance} m must be non-negative")));
                    }
                    CompiledKind::Clearance { min_distance: *min_distance }
                }
            };
            items.push(CompiledConstraint { id, span, kind });
        }
        Ok(TaskConstraints { items })
    }

    pub(crate) fn in_scope(&self, scope: Scope) -> impl Iterator<Item = &CompiledConstraint> {
        self.items.iter().filter(move |c| c.applies(scope))
    }

    /// The largest minimum clearance (m) required in `scope`, with the constraint asking for it.
    pub(crate) fn required_clearance(&self, scope: Scope) -> Option<(ConstraintId, f64)> {
        self.in_scope(scope)
            .filter_map(|c| match c.kind {
                CompiledKind::Clearance { min_distance } => Some((c.id, min_distance)),
                _ => None,
            })
            .fold(None, |best: Option<(ConstraintId, f64)>, x| match best {
                Some(b) if b.1 >= x.1 => Some(b),
                _ => Some(x),
            })
    }

    /// The most violated constraint of a placed robot in `scope` (`None` when all hold).
    pub fn evaluate_placement(
        &self,
        scene: &CollisionScene,
        placement: &Placement,
        scope: Scope,
    ) -> Option<Violation> {
        let mut clearance = None;
        self.evaluate_with_clearance(placement, scope, || {
            *clearance.get_or_insert_with(|| scene.clearance_placement(placement).distance)
        })
    }

    /// [`Self::evaluate_placement`] when the robot's clearance (m, from
    /// [`CollisionScene::clearance_placement`] of the same placement) is already known.
    pub fn evaluate_placement_with_clearance(
        &self,
        placement: &Placement,
        scope: Scope,
        clearance: f64,
    ) -> Option<Violation> {
        self.evaluate_with_clearance(placement, scope, || clearance)
    }

    fn evaluate_with_clearance(
        &self,
        placement: &Placement,
        scope: Scope,
        mut clearance: impl FnMut() -> f64,
    ) -> Option<Violation> {
        let mut worst: Option<Violation> = None;
        for c in self.in_scope(scope) {
            let margin = c.margin(placement, &mut clearance);
            if margin < 0.0 && worst.is_none_or(|w| margin < w.margin) {
                worst = Some(Violation { constraint: c.id, margin });
            }
        }
        worst
    }

    /// The margin (m) of constraint `id` for a placed robot, `None` when there is no such constraint.
    pub fn margin(&self, scene: &CollisionScene, placement: &Placement, id: ConstraintId) -> Option<f64> {
        let c = self.items.iter().find(|c| c.id == id)?;
        Some(c.margin(placement, || scene.clearance_placement(placement).distance))
    }

    /// The most violated constraint at a control-space configuration (roll = pitch = 0).
    pub fn evaluate_config(
        &self,
        scene: &CollisionScene,
        q: &[f64],
        scope: Scope,
    ) -> Result<Option<Violation>, CollisionError> {
        let mut placement = scene.placement_buffer();
        scene.place_config(q, &mut placement)?;
        Ok(self.evaluate_placement(scene, &placement, scope))
    }

    /// The most violated constraint at a full body pose `T_W_B` (with roll and pitch) and joints `q_arm`.
    pub fn evaluate_pose(
        &self,
        scene: &CollisionScene,
        t_world_body: &Iso3,
        q_arm: &[f64],
        scope: Scope,
    ) -> Result<Option<Violation>, CollisionError> {
        let mut placement = scene.placement_buffer();
        scene.place_pose(t_world_body, q_arm, &mut placement)?;
        Ok(self.evaluate_placement(scene, &placement, scope))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn signed_distances_are_exact() {
        let b = RegionShape::Box { half_extents: Vec3::new(1.0, 2.0, 3.0) };
        assert!((b.signed_distance(&Vec3::new(0.5, 0.0, 0.0)) + 0.5).abs() < 1e-12);
        assert!((b.signed_distance(&Vec3::new(4.0, 6.0, 0.0)) - 5.0).abs() < 1e-12);
        let c = RegionShape::Cylinder { radius: 0.035, half_height: 0.15 };
        assert!((c.signed_distance(&Vec3::new(0.01, 0.0, 0.1)) + 0.025).abs() < 1e-12);
        assert!((c.signed_distance(&Vec3::new(0.0, 0.0, 0.2)) - 0.05).abs() < 1e-12);
        assert!((c.signed_distance(&Vec3::new(0.035 + 0.03, 0.0, 0.15 + 0.04)) - 0.05).abs() < 1e-12);
        let s = RegionShape::Sphere { radius: 1.0 };
        assert!((s.signed_distance(&Vec3::new(0.0, 2.0, 0.0)) - 1.0).abs() < 1e-12);
    }
}
