//! The emit stage: the pipeline's artifacts as a [`BagContent`], then the rosbag2 bytes.
//!
//! What each topic carries (see [`crate::output::emit::content`] for the topics):
//! - UAV reference: the planned control-space trajectory (position, yaw and their derivatives);
//! - arm trajectory: the compensated joint commands; the uncompensated one: the planned joints;
//! - simulated body pose and `/tf`: the final simulation (flown with the compensated arm), its body pose
//!   and its simulated joints;
//! - end effector: planned (level planned body, planned joints, paper eq. 1), compensated (final
//!   simulation), uncompensated (simulation of the plan as planned).

use crate::base::math::{ControlConfig, Iso3, Vec3};
use crate::base::model::{Aabb, Constraint, ConstraintKind, Mission, Obstacle, Region, Robot, Shape};
use crate::body::kinematics;
use crate::output::emit::{
    self, ArmDescription, ArmSample, BagContent, BagOptions, BagSample, ConstraintRegion, JointSample,
    RegionRole, UavReference,
};
use crate::stages::sim::SimulatedTrajectory;

use super::inputs::EmitInput;
use super::{
    Artifact, BagFiles, PipelineError, final_execution, find_compensated, find_executed, find_path,
    find_trajectory,
};

fn joint_sample(q: &[f64], qd: &[f64], qdd: &[f64]) -> JointSample {
    JointSample { positions: q.to_vec(), velocities: qd.to_vec(), accelerations: qdd.to_vec() }
}

fn simulated_ee(
    arm: &crate::base::model::Arm,
    s: &SimulatedTrajectory,
    k: usize,
) -> Result<Iso3, PipelineError> {
    let body = s
        .body_pose(k)
        .ok_or(PipelineError::MissingInput { stage: "emit".into(), what: "simulated samples" })?;
    let q = s
        .arm_q
        .get(k)
        .ok_or(PipelineError::MissingInput { stage: "emit".into(), what: "simulated joints" })?;
    Ok(kinematics::ee_in_world(&body, arm, q)?)
}

/// The constraint regions to draw: inside/outside regions as they are; body-height bounds as a box over
/// the world's x–y extent between the bounds.
fn constraint_regions(constraints: &[Constraint], bounds: &Aabb) -> Vec<ConstraintRegion> {
    constraints
        .iter()
        .filter_map(|c| match &c.kind {
            ConstraintKind::Inside { region, .. } => Some(ConstraintRegion {
                constraint: c.name.clone(),
                role: RegionRole::KeepInside,
                region: region.clone(),
            }),
            ConstraintKind::Outside { region, .. } => Some(ConstraintRegion {
                constraint: c.name.clone(),
                role: RegionRole::KeepOutside,
                region: region.clone(),
            }),
            ConstraintKind::BodyHeight { min, max } => {
                let b = bounds;
                let lo = min.unwrap_or(b.min.z).max(b.min.z);
                let hi = max.unwrap_or(b.max.z).min(b.max.z);
                (hi > lo).then(|| {
                    let center =
                        Vec3::new(0.5 * (b.min.x + b.max.x), 0.5 * (b.min.y + b.max.y), 0.5 * (lo + hi));
                    let half =
                        Vec3::new(0.5 * (b.max.x - b.min.x), 0.5 * (b.max.y - b.min.y), 0.5 * (hi - lo));
                    ConstraintRegion {
                        constraint: c.name.clone(),
                        role: RegionRole::KeepInside,
                        region: Region {
                            name: c.name.clone(),
                            pose: Iso3::translation(center.x, center.y, center.z),
                            shape: Shape::Box { half_extents: half },
                        },
                    }
                })
            }
            ConstraintKind::Clearance { .. } => None,
        })
        .collect()
}

/// Builds the bag from the artifacts of every earlier stage.
pub(super) fn run(input: &EmitInput<'_>, inputs: &[&Artifact]) -> Result<BagFiles, PipelineError> {
    let content = content_of(input.robot, input.bounds, input.obstacles, input.constraints, inputs)?;
    let mut options = BagOptions::new(input.bag_name.to_string());
    options.topic_prefix = input.topic_prefix.to_string();
    let bag = emit::build_bag(&content, &options)?;
    Ok(BagFiles {
        directory_name: bag.directory_name,
        metadata_yaml: bag.metadata_yaml,
        mcap_file_name: bag.mcap_file_name,
        mcap: bag.mcap,
    })
}

/// The bag's content from the artifacts of the path, trajectory, simulation and (when there is one)
/// compensation stages; the ROS 2 publisher and the plots read the same content.
pub fn content(m: &Mission, inputs: &[&Artifact]) -> Result<BagContent, PipelineError> {
    content_of(&m.robot, &m.world.bounds, &m.world.obstacles, &m.constraints, inputs)
}

/// [`content`] of a robot in a world of these bounds and obstacles, with these constraints.
fn content_of(
    robot: &Robot,
    bounds: &Aabb,
    obstacles: &[Obstacle],
    constraints: &[Constraint],
    inputs: &[&Artifact],
) -> Result<BagContent, PipelineError> {
    let missing = |what| PipelineError::MissingInput { stage: "emit".into(), what };
    let path = find_path(inputs).ok_or_else(|| missing("path"))?;
    let trajectory = find_trajectory(inputs).ok_or_else(|| missing("trajectory"))?;
    let uncompensated = find_executed(inputs).ok_or_else(|| missing("executed trajectory"))?;
    let flown = final_execution(inputs).ok_or_else(|| missing("executed trajectory"))?;
    let compensated = find_compensated(inputs);
    let planned = &trajectory.samples;
    let n = planned.len();
    if flown.t.len() != n || uncompensated.t.len() != n {
        return Err(missing("simulated samples at every planned sample"));
    }
    let arm = robot.arm.as_ref();
    let mut samples = Vec::with_capacity(n);
    for k in 0..n {
        let (q, qd, qdd) = (&planned.q[k], &planned.qd[k], &planned.qdd[k]);
        let uav_reference = UavReference {
            position: q.position(),
            yaw: q.yaw(),
            velocity: qd.position(),
            yaw_rate: qd.yaw(),
            acceleration: qdd.position(),
            yaw_acceleration: qdd.yaw(),
        };
        let body_simulated = flown.body_pose(k).ok_or_else(|| missing("simulated samples"))?;
        let arm_sample = match arm {
            None => None,
            Some(arm) => {
                let command = compensated.map(|c| &c.compensated.arm).filter(|a| a.len() == n);
                let compensated_joints = match command {
                    Some(a) => joint_sample(&a.q[k], &a.qd[k], &a.qdd[k]),
                    None => joint_sample(q.arm(), qd.arm(), qdd.arm()),
                };
                let flown_q = flown.arm_q.get(k).ok_or_else(|| missing("simulated joints"))?;
                Some(ArmSample {
                    compensated: compensated_joints,
                    uncompensated: joint_sample(q.arm(), qd.arm(), qdd.arm()),
                    ee_planned: kinematics::ee_in_world(&q.level_body_pose(), arm, q.arm())?,
                    ee_compensated: simulated_ee(arm, flown, k)?,
                    ee_uncompensated: simulated_ee(arm, uncompensated, k)?,
                    link_frames_in_arm_base: kinematics::link_frames_in_l0(arm, flown_q)?,
                })
            }
        };
        samples.push(BagSample {
            t: planned.t[k] - planned.t[0],
            uav_reference,
            body_simulated,
            arm: arm_sample,
        });
    }
    Ok(BagContent {
        robot_description: crate::body::urdf::robot_description(robot)?,
        arm: arm.map(|a| ArmDescription {
            joint_names: a.joints.iter().map(|j| j.name.clone()).collect(),
            mount: a.mount,
            link_count: a.rows.len(),
            static_frames: crate::body::urdf::static_frames(robot)
                .into_iter()
                .map(|f| (f.parent, f.child, f.t_parent_child))
                .collect(),
        }),
        samples,
        uav_path: path.points.iter().map(|q| q.level_body_pose()).collect(),
        obstacles: obstacles.to_vec(),
        constraint_regions: constraint_regions(constraints, bounds),
    })
}
