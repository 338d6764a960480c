//! Checks on the lowered model as a whole: thrust and rotor balance, waypoints against joint limits
//! and the workspace, constraints at the waypoints of their span, constraints and obstacles that can
//! have no effect, unused regions, rate consistency and the cost of the settings.

use amc_runtime::base::math::angle_difference;
use amc_runtime::base::model::{
    Aabb, ConstraintId, ConstraintKind, JointKind, Mission, Robot, Setting, Spin, Subject, Waypoint,
};
use amc_runtime::collision::{Collision, CollisionError, CollisionScene, RobotPart};
use amc_runtime::stages::planning::{PlanOptions, TaskConstraints};

use super::Checker;
use super::geometry::{aabb_distance, robot_reach, shape_aabb};
use super::mission::{LoweredMission, WaypointNote};
use super::read::{fmt_coord, fmt_si};
use super::robot::{LoweredRobot, LoweredUav};
use crate::codes::{geometry as gcodes, names, values};
use crate::diagnostics::Diagnostic;
use crate::spans::ItemSpan;

/// The magnitude of gravity (m/s²) the robot flies in: the simulation's.
pub use amc_runtime::body::dynamics::GRAVITY;
/// Memory a setting may ask for before it is refused (bytes).
pub const MEMORY_LIMIT: f64 = 2.0 * 1024.0 * 1024.0 * 1024.0;
/// Computation time a setting may ask for before it is refused (s).
pub const TIME_LIMIT: f64 = 3600.0;
/// Estimated cost of one integration step (an upper bound: RK4's) of the coupled dynamics with the controller (s).
pub const SIM_STEP_SECONDS: f64 = 2e-6;
/// Hover above this fraction of the total thrust is warned about.
pub const HOVER_THRUST_WARNING: f64 = 0.7;

/// Bytes per TOPP-RA gridpoint for a control space of dimension `n`.
pub fn toppra_bytes_per_gridpoint(n: usize) -> f64 {
    60.0 + 48.0 * n as f64
}

/// Bytes per trajectory sample (planned, simulated, compensated, emitted) for dimension `n`.
pub fn bytes_per_sample(n: usize) -> f64 {
    400.0 + 300.0 * n as f64
}

/// Bytes per RRT* tree node for dimension `n`.
pub fn bytes_per_tree_node(n: usize) -> f64 {
    96.0 + 8.0 * n as f64
}

/// Minimum time (s) to move a distance `d` from rest to rest with speed ≤ `v` and acceleration ≤ `a`
/// (trapezoidal profile; triangular when the distance is short).
pub fn min_time(d: f64, v: f64, a: f64) -> f64 {
    if d <= 0.0 {
        return 0.0;
    }
    if d <= v * v / a { 2.0 * (d / a).sqrt() } else { d / v + v / a }
}

/// A lower bound on the mission's duration: straight segments between consecutive waypoints, each
/// taking at least as long as its slowest axis at its velocity and acceleration limits.
pub fn min_duration(mission: &Mission) -> f64 {
    mission
        .waypoints
        .windows(2)
        .map(|w| {
            (0..w[0].config.len().min(w[1].config.len()))
                .map(|k| {
                    let d = if k == 3 {
                        angle_difference(w[0].config[k], w[1].config[k]).abs()
                    } else {
                        (w[1].config[k] - w[0].config[k]).abs()
                    };
                    let v = mission.limits.velocity.get(k).copied().unwrap_or(1.0);
                    let a = mission.limits.acceleration.get(k).copied().unwrap_or(1.0);
                    min_time(d, v, a)
                })
                .fold(0.0, f64::max)
        })
        .sum()
}

/// `1.2 GiB`, `340 MiB`, `12 KiB`.
fn fmt_bytes(b: f64) -> String {
    let units = [("GiB", 1024.0f64.powi(3)), ("MiB", 1024.0f64.powi(2)), ("KiB", 1024.0)];
    for (name, size) in units {
        if b >= size {
            return format!("{} {name}", fmt_si((b / size * 10.0).round() / 10.0));
        }
    }
    format!("{} bytes", fmt_si(b.round()))
}

/// `2.5 h`, `3 min`, `12 s`.
fn fmt_duration(s: f64) -> String {
    if s >= 3600.0 {
        format!("{} h", fmt_si((s / 360.0).round() / 10.0))
    } else if s >= 60.0 {
        format!("{} min", fmt_si((s / 6.0).round() / 10.0))
    } else {
        format!("{} s", fmt_si(s))
    }
}

impl Checker<'_> {
    /// Rotor balance of a uav (AMC0408).
    pub(crate) fn lint_uav(&mut self, uav: &LoweredUav) {
        let ccw = uav.uav.rotors.spin.iter().filter(|s| **s == Spin::Ccw).count();
        let cw = uav.uav.rotors.spin.len() - ccw;
        if ccw == cw {
            // Balanced counts can still be placed so that the moments cancel (neighbours spinning the
            // same way on a quad): then no wrench allocation exists and nothing can fly.
            if let Err(amc_runtime::body::actuation::ActuationError::Uncontrollable) =
                amc_runtime::body::actuation::Allocation::new(&uav.uav.rotors)
            {
                self.report(
                    Diagnostic::error(
                        &values::UNBALANCED_ROTORS,
                        "with these spin directions the rotors cannot produce every roll, pitch and yaw \
                         moment (the allocation matrix K has rank < 4)",
                    )
                    .at(uav.spin, "spin directions")
                    .with_help(
                        "alternate the directions around the frame, so that neighbouring rotors spin opposite \
                         ways: `spin: [ccw, cw, ccw, cw, ...]`",
                    ),
                );
            }
            return;
        }
        let d = if ccw == 0 || cw == 0 {
            Diagnostic::error(
                &values::UNBALANCED_ROTORS,
                "every rotor spins the same way: yaw cannot be controlled",
            )
        } else {
            Diagnostic::warning(
                &values::UNBALANCED_ROTORS,
                format!(
                    "{ccw} rotors spin counter-clockwise and {cw} clockwise: hover produces a net yaw torque"
                ),
            )
        };
        self.report(
            d.at(uav.spin, "spin directions")
                .with_help("alternate the spin directions, e.g. `spin: [ccw, cw, ccw, cw, ...]`"),
        );
    }

    /// Thrust against weight of a robot (AMC0407).
    pub(crate) fn lint_robot(&mut self, robot: &LoweredRobot) {
        let r = &robot.robot;
        let mass = r.uav.mass + r.arm.as_ref().map_or(0.0, |a| a.links.iter().map(|l| l.mass).sum());
        let weight = mass * GRAVITY;
        let n = r.uav.rotors.config.rotor_count();
        let thrust = n as f64 * r.uav.rotors.max_thrust;
        let detail = format!(
            "{n} × {} N = {} N available, {} kg × {GRAVITY} m/s^2 = {} N needed to hover",
            fmt_si(r.uav.rotors.max_thrust),
            fmt_si(thrust),
            fmt_si(mass),
            fmt_si(weight)
        );
        let reserve = amc_runtime::pipeline::THRUST_RESERVE;
        if thrust <= weight {
            self.report(
                Diagnostic::error(
                    &values::INSUFFICIENT_THRUST,
                    format!("robot `{}` cannot lift itself", r.name),
                )
                .at(robot.uav.max_thrust, detail)
                .with_label(robot.span.name, "this robot")
                .with_help("check `max_thrust` (k_f ω_max²) and the masses"),
            );
        } else if weight >= reserve * thrust {
            // The trajectory stage plans with this share of the thrust at most, keeping the rest for the
            // attitude control: with hover already beyond it, nothing but hovering could be planned.
            self.report(
                Diagnostic::error(
                    &values::INSUFFICIENT_THRUST,
                    format!(
                        "robot `{}` needs {:.0} % of its thrust just to hover; amc plans with at most {:.0} %",
                        r.name,
                        100.0 * weight / thrust,
                        100.0 * reserve
                    ),
                )
                .at(robot.uav.max_thrust, detail)
                .with_label(robot.span.name, "this robot")
                .with_help(format!(
                    "the other {:.0} % of the rotors' thrust is kept for the attitude control and disturbances: \
                     raise `max_thrust` (k_f ω_max²) or lower the masses",
                    100.0 * (1.0 - reserve)
                )),
            );
        } else if weight > HOVER_THRUST_WARNING * thrust {
            self.report(
                Diagnostic::warning(
                    &values::INSUFFICIENT_THRUST,
                    format!(
                        "robot `{}` needs {:.0} % of its thrust just to hover",
                        r.name,
                        100.0 * weight / thrust
                    ),
                )
                .at(robot.uav.max_thrust, detail)
                .with_help("little thrust is left for manoeuvres and for the arm's motion"),
            );
        }
    }
}

/// Waypoints with what the lints know of them; `complete` when no waypoint failed to lower.
pub(crate) struct WaypointList<'a> {
    pub waypoints: &'a [Waypoint],
    pub notes: &'a [WaypointNote],
    pub complete: bool,
}

impl Checker<'_> {
    /// Every mission-level check.
    pub(crate) fn lint_mission(&mut self, lm: &LoweredMission) {
        self.lint_waypoints(lm);
        let scene = self.collision_scene(lm);
        if let Some(scene) = &scene {
            self.lint_collisions(lm, scene);
        }
        self.lint_constraints(lm, scene.as_ref());
        self.lint_world(lm);
        self.lint_rates(lm);
        self.lint_costs(lm);
    }

    fn lint_waypoints(&mut self, lm: &LoweredMission) {
        let mission = &lm.mission;
        let list = WaypointList { waypoints: &mission.waypoints, notes: &lm.waypoints, complete: true };
        self.lint_waypoint_list(&list, &mission.world.bounds, &mission.robot, &lm.spans.robot.joints);
    }

    /// Each waypoint inside the workspace and its joints inside their limits; with the whole list,
    /// also no waypoint repeating the one before. Also run on the waypoints that lowered when others
    /// did not (the mission is not lowered then), so their problems are reported in the same run.
    pub(crate) fn lint_waypoint_list(
        &mut self,
        list: &WaypointList<'_>,
        bounds: &Aabb,
        robot: &Robot,
        joint_spans: &[ItemSpan],
    ) {
        for (i, (wp, note)) in list.waypoints.iter().zip(list.notes).enumerate() {
            let body = amc_runtime::base::math::Vec3::new(wp.config[0], wp.config[1], wp.config[2]);
            if let Some(k) =
                (0..3).find(|&k| body[k] < bounds.min[k] - 1e-9 || body[k] > bounds.max[k] + 1e-9)
            {
                let axis = ["x", "y", "z"][k];
                let (lo, hi) = (bounds.min[k], bounds.max[k]);
                let what = if note.end_effector {
                    format!(
                        "reaching this target puts the body at [{}, {}, {}] m",
                        fmt_coord(body.x),
                        fmt_coord(body.y),
                        fmt_coord(body.z)
                    )
                } else {
                    format!("{axis} = {} m", fmt_si(body[k]))
                };
                let d = Diagnostic::error(
                    &gcodes::OUTSIDE_WORKSPACE,
                    format!(
                        "waypoint `{}` is outside the workspace: {axis} must be in [{}, {}] m",
                        wp.name,
                        fmt_si(lo),
                        fmt_si(hi)
                    ),
                )
                .at(note.position, what)
                .with_help("move the waypoint or enlarge `bounds`");
                self.report(d);
            }
            if let Some(arm) = &robot.arm {
                for (j, limits) in arm.joints.iter().enumerate() {
                    let q = wp.config.get(4 + j).copied().unwrap_or(0.0);
                    if note.end_effector
                        || (q >= limits.position[0] - 1e-12 && q <= limits.position[1] + 1e-12)
                    {
                        continue;
                    }
                    let revolute = arm
                        .rows
                        .iter()
                        .filter(|r| r.joint != JointKind::Fixed)
                        .nth(j)
                        .is_none_or(|r| r.joint == JointKind::Revolute);
                    let show = |v: f64| {
                        if revolute {
                            format!("{}°", fmt_si(v.to_degrees()))
                        } else {
                            format!("{} m", fmt_si(v))
                        }
                    };
                    let at = note
                        .arm_entries
                        .as_ref()
                        .and_then(|e| e.get(j).copied())
                        .or(note.arm)
                        .unwrap_or(note.span.whole);
                    let mut d = Diagnostic::error(
                        &values::OUTSIDE_JOINT_LIMITS,
                        format!("waypoint `{}` puts joint `{}` outside its limits", wp.name, limits.name),
                    )
                    .at(
                        at,
                        format!(
                            "{} = {}, limits [{}, {}]",
                            limits.name,
                            show(q),
                            show(limits.position[0]),
                            show(limits.position[1])
                        ),
                    );
                    if let Some(js) = joint_spans.get(j) {
                        d = d.with_label(js.whole, "limits defined here");
                    }
                    self.report(d.with_help(
                        "change the waypoint, or write it as an end-effector target so amc solves the joints",
                    ));
                }
            }
            if list.complete
                && i > 0
                && let Some(prev) = list.waypoints.get(i - 1)
                // Yaw (coordinate 3) is an angle: 360° is 0°.
                && prev.config.iter().zip(&wp.config).enumerate().all(|(k, (a, b))| {
                    let d = if k == 3 { angle_difference(*a, *b) } else { a - b };
                    d.abs() < 1e-9
                })
            {
                let first = list.notes.get(i - 1).map(|n| n.span.name);
                let mut d = Diagnostic::warning(
                    &values::REPEATED_WAYPOINT,
                    format!("waypoint `{}` is the same configuration as `{}`", wp.name, prev.name),
                )
                .at(note.span.name, "zero-length segment");
                if let Some(first) = first {
                    d = d.with_label(first, "same configuration");
                }
                self.report(d.with_help("remove one of them, or move one"));
            }
        }
    }

    /// The runtime's collision scene of the mission (the one the planner uses), or a diagnostic.
    fn collision_scene(&mut self, lm: &LoweredMission) -> Option<CollisionScene> {
        let mission = &lm.mission;
        match CollisionScene::new(&mission.robot, &mission.world) {
            Ok(s) => Some(s),
            Err(why) => {
                let at = match &why {
                    CollisionError::BadObstacle { obstacle, .. } => {
                        lm.spans.obstacle(*obstacle).map(|s| s.name)
                    }
                    CollisionError::BadLink { link, .. } => lm.spans.robot.links.get(*link).map(|s| s.name),
                    CollisionError::BadJoint { joint, .. } => {
                        lm.spans.robot.joints.get(*joint).map(|s| s.name)
                    }
                    CollisionError::BadBodyShape { .. } => lm.spans.robot.body_collision,
                    _ => lm.spans.bounds,
                };
                self.report(
                    Diagnostic::error(
                        &crate::codes::planning::PLAN_SCENE,
                        format!("the collision model cannot be built: {why}"),
                    )
                    .at(at.unwrap_or(lm.spans.mission.name), "here")
                    .with_help("fix the geometry named in the message"),
                );
                None
            }
        }
    }

    /// Waypoints in collision, or closer to an obstacle than the planner's checking tolerance (AMC0503),
    /// with the planner's collision scene (body level, roll = pitch = 0).
    fn lint_collisions(&mut self, lm: &LoweredMission, scene: &CollisionScene) {
        let mission = &lm.mission;
        let tolerance = PlanOptions::default().tolerance;
        for (wp, note) in mission.waypoints.iter().zip(&lm.waypoints) {
            let hit = match scene.check_config(&wp.config) {
                Ok(Some(hit)) => hit,
                Ok(None) => {
                    let Ok(clearance) = scene.clearance_config(&wp.config) else { continue };
                    if clearance.distance >= tolerance {
                        continue;
                    }
                    let obstacle = clearance
                        .obstacle
                        .and_then(|o| mission.world.obstacles.get(o.0))
                        .map_or("an obstacle".to_string(), |o| format!("`{}`", o.name));
                    let part = clearance.part.map_or("the robot".to_string(), part_name);
                    self.report(
                        Diagnostic::error(
                            &gcodes::WAYPOINT_IN_COLLISION,
                            format!("waypoint `{}` touches {obstacle}", wp.name),
                        )
                        .at(
                            note.span.name,
                            format!(
                                "{part} is {} mm from {obstacle}, less than the planner's {} mm tolerance",
                                fmt_si(clearance.distance * 1e3),
                                fmt_si(tolerance * 1e3)
                            ),
                        )
                        .with_help(
                            "no path can leave a configuration this close to an obstacle: move the waypoint",
                        ),
                    );
                    continue;
                }
                // Bounds and joint limits are reported by the waypoint lints.
                Err(_) => continue,
            };
            let (message, label, self_collision) = match hit {
                Collision::Obstacle { obstacle, part } => {
                    let name = mission.world.obstacles.get(obstacle.0).map_or("?", |o| o.name.as_str());
                    (
                        format!("waypoint `{}` is in collision with obstacle `{name}`", wp.name),
                        format!("{} intersects `{name}` here", part_name(part)),
                        false,
                    )
                }
                Collision::SelfCollision { part, other } => (
                    format!("waypoint `{}` is in self-collision", wp.name),
                    format!("{} intersects {}", part_name(part), part_name(other)),
                    true,
                ),
                Collision::OutOfBounds { .. } | Collision::JointLimit { .. } => continue,
            };
            let d = Diagnostic::error(&gcodes::WAYPOINT_IN_COLLISION, message).at(note.span.name, label);
            let help = if self_collision {
                "the arm runs into the robot itself: choose other joint values (or an end-effector target)"
            } else if note.end_effector {
                "amc placed the body for this end-effector target: move the target, or give `yaw` or `body_position`"
            } else {
                "move the waypoint (or its arm joints) away from the obstacle"
            };
            self.report(d.with_help(help));
        }
    }

    /// Constraints at the waypoints of their span (AMC0505), evaluated by the planner's own
    /// [`TaskConstraints`] margins: a margin below the planner's checking tolerance means no path can
    /// start or end there. And constraints that can never bind (AMC0507).
    fn lint_constraints(&mut self, lm: &LoweredMission, scene: Option<&CollisionScene>) {
        let mission = &lm.mission;
        let bounds = mission.world.bounds;
        let reach = robot_reach(&mission.robot);
        let tolerance = PlanOptions::default().tolerance;
        let compiled = TaskConstraints::new(mission).ok();
        for (index, (c, note)) in mission.constraints.iter().zip(&lm.constraints).enumerate() {
            let range = match c.span {
                Some(s) => s.from.0..=s.to.0,
                None => 0..=mission.waypoints.len().saturating_sub(1),
            };
            let mut violations: Vec<(usize, String)> = Vec::new();
            for i in range {
                let (Some(wp), Some(scene), Some(compiled)) = (mission.waypoints.get(i), scene, &compiled)
                else {
                    continue;
                };
                let mut placement = scene.placement_buffer();
                if scene.place_config(&wp.config, &mut placement).is_err() {
                    continue;
                }
                let Some(margin) = compiled.margin(scene, &placement, ConstraintId(index)) else { continue };
                if margin >= tolerance {
                    continue;
                }
                let near = if margin >= 0.0 {
                    format!(
                        " (only {} mm from the boundary; the planner needs {} mm)",
                        fmt_si(margin * 1e3),
                        fmt_si(tolerance * 1e3)
                    )
                } else {
                    String::new()
                };
                let what = match &c.kind {
                    ConstraintKind::Inside { subject, region }
                    | ConstraintKind::Outside { subject, region } => {
                        let (who, t) = match subject {
                            Subject::Body => ("the body", Some(placement.t_world_body())),
                            Subject::EndEffector => ("the end effector", placement.t_world_ee()),
                        };
                        let p = t.map(|t| t.translation.vector).unwrap_or_default();
                        let inside = matches!(c.kind, ConstraintKind::Inside { .. }) == (margin >= 0.0);
                        let place = if inside { "inside" } else { "outside" };
                        format!(
                            "{who} is {place} `{}` at [{}, {}, {}] m{near}",
                            region.name,
                            fmt_coord(p.x),
                            fmt_coord(p.y),
                            fmt_coord(p.z)
                        )
                    }
                    ConstraintKind::BodyHeight { .. } => {
                        format!("the body is at height {} m{near}", fmt_si(wp.config[2]))
                    }
                    ConstraintKind::Clearance { min_distance } => {
                        let clearance = scene.clearance_placement(&placement);
                        let obstacle = clearance
                            .obstacle
                            .and_then(|o| mission.world.obstacles.get(o.0))
                            .map_or("an obstacle".to_string(), |o| format!("`{}`", o.name));
                        let part = clearance.part.map_or("the robot".to_string(), part_name);
                        // Kept, but by less than the checking tolerance: say that the tolerance decides.
                        let within = if margin >= 0.0 {
                            format!(
                                ", within the planner's {} mm checking tolerance of it (it needs at least {} cm)",
                                fmt_si(tolerance * 1e3),
                                fmt_si((min_distance + tolerance) * 100.0)
                            )
                        } else {
                            String::new()
                        };
                        format!(
                            "{part} is {} cm from {obstacle}, the constraint asks for {} cm{within}",
                            fmt_si(clearance.distance * 100.0),
                            fmt_si(min_distance * 100.0)
                        )
                    }
                };
                violations.push((i, what));
            }
            if let Some((first, what)) = violations.first() {
                let names: Vec<String> = violations
                    .iter()
                    .filter_map(|(i, _)| mission.waypoints.get(*i).map(|w| format!("`{}`", w.name)))
                    .collect();
                let at = lm.waypoints.get(*first).map_or(note.span.name, |n| n.span.name);
                let mut d = Diagnostic::error(
                    &gcodes::CONSTRAINT_VIOLATED,
                    format!("constraint `{}` does not hold at waypoint {}", c.name, names.join(", ")),
                )
                .at(at, what.clone());
                for (i, what) in violations.iter().skip(1) {
                    if let Some(n) = lm.waypoints.get(*i) {
                        d = d.with_label(n.span.name, what.clone());
                    }
                }
                d = d.with_label(note.span.whole, "the constraint").with_help(match c.span {
                    Some(_) => "every waypoint of the constraint's span must satisfy it: move the waypoint or change the span",
                    None => "a constraint without `during` holds at every waypoint",
                });
                self.report(d);
            }
            // Constraints that can never bind.
            let vacuous = match &c.kind {
                ConstraintKind::BodyHeight { min, max } => {
                    let lo_ok = min.is_none_or(|lo| lo <= bounds.min.z);
                    let hi_ok = max.is_none_or(|hi| hi >= bounds.max.z);
                    (lo_ok && hi_ok).then(|| {
                        format!(
                            "the workspace bounds already keep the body between {} and {} m",
                            fmt_si(bounds.min.z),
                            fmt_si(bounds.max.z)
                        )
                    })
                }
                ConstraintKind::Clearance { min_distance } if *min_distance == 0.0 => {
                    Some("a clearance of zero is what collision checking already guarantees".to_string())
                }
                ConstraintKind::Outside { region, .. } => {
                    let reachable = aabb_distance(&shape_aabb(&region.pose, &region.shape), &bounds) <= reach;
                    (!reachable)
                        .then(|| format!("the robot can never reach `{}` from the workspace", region.name))
                }
                _ => None,
            };
            if let Some(why) = vacuous {
                self.report(
                    Diagnostic::warning(
                        &gcodes::CONSTRAINT_HAS_NO_EFFECT,
                        format!("constraint `{}` can never be active", c.name),
                    )
                    .at(note.detail, why)
                    .with_help("fix the bound or remove the constraint"),
                );
            }
        }
    }

    fn lint_world(&mut self, lm: &LoweredMission) {
        let world = &lm.mission.world;
        let reach = robot_reach(&lm.mission.robot);
        for (o, span) in world.obstacles.iter().zip(&lm.world.obstacles) {
            let gap = aabb_distance(&shape_aabb(&o.pose, &o.shape), &world.bounds);
            if gap > reach {
                let mut d = Diagnostic::warning(
                    &gcodes::UNREACHABLE_OBSTACLE,
                    format!("obstacle `{}` can never be touched by the robot", o.name),
                )
                .at(
                    span.name,
                    format!("{} m from the workspace, the robot reaches {} m", fmt_si(gap), fmt_si(reach)),
                );
                if let Some(b) = lm.spans.bounds {
                    d = d.with_label(b, "the workspace bounds");
                }
                self.report(d.with_help("check the obstacle's position and units, or remove it"));
            }
        }
        for (i, r) in lm.world.regions.iter().enumerate() {
            if !lm.used_regions.contains(&i) {
                self.report(
                    Diagnostic::warning(
                        &names::UNUSED_REGION,
                        format!("region `{}` is not used by any constraint", r.region.name),
                    )
                    .at(r.span.name, "unused region")
                    .with_help("use it in a constraint (`end_effector inside NAME`) or remove it"),
                );
            }
        }
    }

    fn lint_rates(&mut self, lm: &LoweredMission) {
        let mission = &lm.mission;
        let spans = &lm.spans;
        let sample = mission.trajectory.sample_rate;
        let controller = mission.simulation.controller_rate;
        let dynamics = mission.simulation.dynamics_rate;
        if (controller - sample).abs() > 1e-9 * sample {
            self.report(
                Diagnostic::warning(
                    &values::RATE_MISMATCH,
                    format!(
                        "the trajectory is sampled at {} Hz but the position controller runs at {} Hz",
                        fmt_si(sample),
                        fmt_si(controller)
                    ),
                )
                .at(spans.setting(Setting::SimulateControllerRate), "controller rate")
                .with_label(spans.setting(Setting::TrajectorySampleRate), "sample rate")
                .with_help("the paper samples the trajectory at the controller's rate; make them equal"),
            );
        }
        let ratio = dynamics / controller;
        if ratio < 1.0 - 1e-9 || (ratio - ratio.round()).abs() > 1e-6 * ratio.max(1.0) {
            self.report(
                Diagnostic::error(
                    &values::RATE_MISMATCH,
                    format!(
                        "the dynamics rate ({} Hz) is not a whole multiple of the controller rate ({} Hz)",
                        fmt_si(dynamics),
                        fmt_si(controller)
                    ),
                )
                .at(
                    // The rate written in the mission that sets the ratio: the dynamics rate, else the
                    // controller rate, else the sample rate the controller rate defaults to.
                    spans
                        .written_setting(Setting::SimulateDynamicsRate)
                        .or_else(|| spans.written_setting(Setting::SimulateControllerRate))
                        .or_else(|| spans.written_setting(Setting::TrajectorySampleRate))
                        .unwrap_or_else(|| spans.setting(Setting::SimulateDynamicsRate)),
                    format!("{} dynamics steps per controller step", fmt_si(ratio)),
                )
                .with_help(format!(
                    "use e.g. `dynamics_rate: {} Hz`",
                    fmt_si((ratio.ceil().max(1.0)) * controller)
                )),
            );
        }
    }

    fn lint_costs(&mut self, lm: &LoweredMission) {
        let mission = &lm.mission;
        let spans = &lm.spans;
        let n = mission.robot.control_dim();
        let grid = mission.trajectory.gridpoints as f64;
        let topp = grid * toppra_bytes_per_gridpoint(n);
        if topp > MEMORY_LIMIT {
            self.report(
                Diagnostic::error(
                    &values::ABSURD_COST,
                    format!("{} TOPP-RA gridpoints would need about {}", fmt_si(grid), fmt_bytes(topp)),
                )
                .at(spans.setting(Setting::TrajectoryGridpoints), "too many gridpoints")
                .with_help(
                    "a few hundred to a few thousand gridpoints resolve any mission; the default is 400",
                ),
            );
        }
        // The flight lasts at least the path's minimum time, plus the smoothing window and the hold.
        let (smoothing, hold) = (mission.trajectory.smoothing, mission.trajectory.hold);
        let duration = min_duration(mission) + smoothing + hold;
        let samples = duration * mission.trajectory.sample_rate + 1.0;
        let sample_bytes = samples * bytes_per_sample(n);
        if sample_bytes > MEMORY_LIMIT {
            let mut d = Diagnostic::error(
                &values::ABSURD_COST,
                format!(
                    "the trajectory would have at least {} samples (about {}): the mission lasts at least {} at {} Hz",
                    fmt_si(samples.round()),
                    fmt_bytes(sample_bytes),
                    fmt_duration(duration),
                    fmt_si(mission.trajectory.sample_rate)
                ),
            )
            .with_help(
                "sample at the position controller's rate (100 Hz is typical), check the velocity limits, and \
                 keep `smoothing` and `hold` to seconds",
            );
            // The primary label on what makes the duration: a smoothing window or hold that is most of
            // it, else the sample rate.
            let dominant = [
                (smoothing, Setting::TrajectorySmoothing, "most of the duration is this window"),
                (hold, Setting::TrajectoryHold, "most of the duration is this hold"),
            ]
            .into_iter()
            .filter(|(v, _, _)| *v > 0.5 * duration)
            .find_map(|(_, field, label)| spans.written_setting(field).map(|span| (span, label)));
            d = match dominant {
                Some((span, label)) => {
                    let d = d.at(span, label);
                    match spans.written_setting(Setting::TrajectorySampleRate) {
                        Some(rate) => d.with_label(rate, "sample rate"),
                        None => d,
                    }
                }
                None => d.at(spans.setting(Setting::TrajectorySampleRate), "sample rate"),
            };
            self.report(d);
        }
        let runs = 1.0 + mission.compensation.max_iterations as f64;
        let steps = runs * duration * mission.simulation.dynamics_rate;
        let sim_time = steps * SIM_STEP_SECONDS;
        if sim_time > TIME_LIMIT {
            self.report(
                Diagnostic::error(
                    &values::ABSURD_COST,
                    format!(
                        "simulating would take about {}: {} dynamics steps ({} runs × at least {} × {} Hz)",
                        fmt_duration(sim_time),
                        fmt_si(steps.round()),
                        fmt_si(runs),
                        fmt_duration(duration),
                        fmt_si(mission.simulation.dynamics_rate)
                    ),
                )
                .at(spans.setting(Setting::SimulateDynamicsRate), "dynamics rate")
                .with_help("1 kHz resolves the attitude dynamics of a multirotor; the default is 1 kHz"),
            );
        }
        let nodes = mission.planner.max_iterations as f64;
        let tree = nodes * bytes_per_tree_node(n);
        if tree > MEMORY_LIMIT {
            self.report(
                Diagnostic::error(
                    &values::ABSURD_COST,
                    format!("an RRT* tree of {} nodes would need about {}", fmt_si(nodes), fmt_bytes(tree)),
                )
                .at(spans.setting(Setting::PlanMaxIterations), "iteration budget")
                .with_help(format!(
                    "10^3 to 10^6 iterations are plenty; the default is {}",
                    amc_runtime::base::model::PlannerSettings::default().max_iterations
                )),
            );
        }
        let pairs = mission.waypoints.len().saturating_sub(1) as f64;
        let plan_time = pairs * mission.planner.budget;
        if plan_time > TIME_LIMIT {
            self.report(
                Diagnostic::error(
                    &values::ABSURD_COST,
                    format!(
                        "planning may take up to {} ({} waypoint pairs × {})",
                        fmt_duration(plan_time),
                        fmt_si(pairs),
                        fmt_duration(mission.planner.budget)
                    ),
                )
                .at(spans.setting(Setting::PlanBudget), "time budget per pair")
                .with_help(
                    "the time budget is a safety cap; the iteration budget makes planning deterministic",
                ),
            );
        }
    }
}

/// "the body", "arm link 2".
fn part_name(p: RobotPart) -> String {
    match p {
        RobotPart::Body => "the body".to_string(),
        RobotPart::Link(i) => format!("arm link {}", i + 1),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minimum_times() {
        // Long move: cruise. 10 m at 1 m/s, 1 m/s^2: 10 s cruise-equivalent + 1 s.
        assert!((min_time(10.0, 1.0, 1.0) - 11.0).abs() < 1e-12);
        // Short move: triangle. 0.25 m at a = 1: 2·sqrt(0.25) = 1 s.
        assert!((min_time(0.25, 1.0, 1.0) - 1.0).abs() < 1e-12);
        assert_eq!(min_time(0.0, 1.0, 1.0), 0.0);
        assert_eq!(fmt_bytes(3.0 * 1024.0 * 1024.0 * 1024.0), "3 GiB");
        assert_eq!(fmt_duration(7200.0), "2 h");
    }
}
