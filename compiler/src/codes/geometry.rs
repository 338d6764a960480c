//! `AMC05xx`: geometry — workspace, reach, collision and constraints evaluated at the waypoints.

codes! {
    OUTSIDE_WORKSPACE = "AMC0501", "a waypoint is outside the workspace bounds",
"The world's `bounds` box confines the body origin (the UAV's centre of gravity) during the whole
mission; this waypoint puts it outside. For end-effector waypoints the body position is the one
amc solved for the target.

    bounds: { min: [-1, -2, 0] m, max: [4, 2, 3] m }
    ...
    goal: config { position: [5, 0, 1] m }     // x = 5 m > 4 m

Move the waypoint or enlarge the bounds.";

    OUT_OF_REACH = "AMC0502", "an end-effector target is out of reach",
"amc solves every end-effector waypoint for a control-space configuration (body position and yaw
plus arm joints within their limits), starting from the previous waypoint. This target could not be
reached: with a pinned body (`body_position`) the target is farther from the arm's base than the
arm reaches; with a free body the requested orientation or pointing direction cannot be produced by
the arm within its joint limits. The message gives the remaining position and orientation error.

    approach: end_effector { position: [2, 0, 1.25] m, body_position: [0, 0, 1.2] m }   // 2 m away

Fix: let the body move (remove `body_position`), move the target, or relax the orientation.";

    WAYPOINT_IN_COLLISION = "AMC0503", "a waypoint is in collision",
"At this waypoint some part of the robot (the body's collision shape or an arm link's capsule)
intersects an obstacle, or the arm intersects the body (self-collision), or it is closer to an
obstacle than the planner's checking tolerance (1 mm), from where no path can leave. amc checks with
the same collision scene the planner uses (body level, roll = pitch = 0). No collision-free path can start or
end at such a waypoint, so this is an error rather than a warning: planning would only fail later,
with a less precise message.

    obstacle stand: box { center: [2, 0, 0.6] m, size: [0.2, 0.2, 1.2] m }
    ...
    goal: config { position: [2, 0, 1] m }     // the body is inside the stand

Move the waypoint away from the obstacle named in the message.";

    UNREACHABLE_OBSTACLE = "AMC0504", "an obstacle can never be touched",
"The obstacle lies entirely farther from the workspace bounds than the robot can reach (the body's
collision shape, or the arm at full extension around the body). The planner can never collide with
it, so it has no effect: usually its position is wrong (a unit slip such as `cm` for `m`) or the
bounds are too small.

    bounds: { min: [0, 0, 0] m, max: [4, 4, 3] m }
    obstacle wall: box { center: [20, 0, 1] m, size: [0.2, 4, 2] m }    // warning

Fix the obstacle's position or remove it.";

    CONSTRAINT_VIOLATED = "AMC0505", "a constraint is violated at a waypoint",
"A task-space constraint must hold on every configuration of the path while it is active, so in
particular at the waypoints of its span (all waypoints when it has no span). At this waypoint it
does not hold, or holds by less than the planner's checking tolerance (1 mm), so no path can satisfy
it. amc evaluates it with the planner's own constraint margins.

    entry:    end_effector { position: [1.8, 0, 1.25] m, pointing: +x }   // in front of the tube
    inserted: end_effector { position: [2.05, 0, 1.25] m, pointing: +x }
    constraint in_tube: end_effector inside tube.bore during entry..inserted   // error at entry

Fix: start the span at a waypoint that satisfies it (here, one just inside the tube mouth).";

    BAD_MESH = "AMC0506", "a mesh file is unusable",
"Mesh obstacles load triangle meshes from STL (binary or ASCII) or Wavefront OBJ files (`v` and `f`
lines; faces with more than three vertices are fanned into triangles). The file could not be read
as such, has no triangles, or has a face referring to a missing vertex.

    obstacle rock: mesh { file: \"rock.stl\" }

The message names the problem and, for text formats, the line.";

    CONSTRAINT_HAS_NO_EFFECT = "AMC0507", "a constraint can never be active",
"The constraint is always satisfied whatever the robot does, so it constrains nothing: a body
height bound outside the workspace bounds' z range, a clearance of zero, or an `outside` region the
robot can never reach. It is usually a unit slip or a stale constraint.

    bounds: { min: [0, 0, 0] m, max: [4, 4, 3] m }
    constraint low: body height <= 5 m     // warning: the bounds already keep it below 3 m

Fix the bound or remove the constraint.";
}
