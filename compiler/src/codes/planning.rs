//! `AMC07xx`: path planning (RRT* in the control space) failures and warnings.

codes! {
    PLAN_WAYPOINT_IN_COLLISION = "AMC0701", "a waypoint is in collision where the planner starts",
"The planner found the robot in collision (with an obstacle, with itself, outside the workspace or
outside a joint limit) at a waypoint. `amc check` catches most of these (AMC0503); this one appears
when the collision depends on something only the planner sees, e.g. an end-effector waypoint whose
solved arm configuration brings another link into an obstacle.

    waypoints { inserted: end_effector { position: [2.05, 0, 1.1] m, pointing: +x } }
    // the end effector is in the tube's bore, but link 2 touches the tube wall

Move the waypoint, or give the arm configuration explicitly with `config { ... }`.";

    PLAN_NO_PATH = "AMC0702", "no path between two waypoints",
"RRT* did not connect two consecutive waypoints within its iteration budget (or before its wall-clock
cap). The message says how close the tree got and what blocked the last attempts: an obstacle, the
robot itself, the workspace bounds, or a task-space constraint.

    plan { max_iterations: 2000 }    // too few for a long detour: try 20000

If the goal is enclosed (no opening between the walls wide enough for the robot), no budget helps:
move the goal or open the way. A constraint that blocks (e.g. `clearance >= 20 cm` in a narrow
corridor) has to be relaxed or limited to fewer waypoints with `during a..b`.";

    PLAN_WAYPOINT_TOO_CLOSE = "AMC0703", "a waypoint is closer to an obstacle than the planner's tolerance",
"The planner checks segments with a tolerance of 1 mm: every robot point must stay at least that far
from every obstacle, so no rounding can hide a collision. A waypoint closer than that can never start
or end a valid segment. Move it a few millimetres away from the obstacle.
`amc check` reports such a waypoint already (AMC0503, with an example); the planner checks again
for the waypoints it is given.";

    PLAN_WAYPOINT_VIOLATES_CONSTRAINT = "AMC0704", "a waypoint violates a constraint active at it",
"A task-space constraint active at this waypoint (its `during` span includes it) is violated at the
waypoint itself, or satisfied with less margin than the planner's 1 mm tolerance, so no segment from
it can be valid.

    constraint in_tube: end_effector inside tube.bore during entry..inserted
    // `entry` puts the end effector 1 mm before the tube's mouth: move it inside

Move the waypoint inside the region (or outside, for `outside`), or start the span one waypoint
later.";

    PLAN_BAD_SETTING = "AMC0705", "a planner setting is invalid",
"A planner setting is out of its range: `range` and `time_budget` must be positive, `goal_bias` between
0 and 1, `goal_tolerance` not negative.

    plan { range: 0 m }    // error: the tree could never grow; try 0.3 m";

    PLAN_TIME_CAPPED = "AMC0706", "the planner's wall-clock cap ended a search",
"A waypoint pair's RRT* search was stopped by `time_budget` before it used its `max_iterations`. The
path is then whatever the search reached in that time on this machine, so building the same mission
with the same seed may give a different path and a different bag.

    plan { max_iterations: 200000, time_budget: 100 ms }   // capped by time: not reproducible
    plan { max_iterations: 3000, time_budget: 2 s }        // stops on iterations: reproducible

Lower `max_iterations` (or raise `time_budget`) so the iteration budget binds first.";

    PLAN_SCENE = "AMC0707", "the collision model of the robot or the world cannot be built",
"The planner builds a collision model from the robot (body shape, one capsule per link) and the
world's obstacles. A shape was degenerate (zero size, a mesh without triangles) or a constraint's
region unusable. The message names the item; fix its dimensions.

    obstacle hair: tube { center: [3, 1, 1] m, inner_radius: 1e-9 m, outer_radius: 2e-9 m, length: 1 m }
                  // error: sector 0 of the tube is degenerate";

    PLAN_MARGIN_DROPPED = "AMC0708", "a pair was planned without the planner's margins",
"The planner keeps two margins for the trajectory as it will fly. When the arm compensates, it keeps
the arm away from its singular poses (`plan { singularity_margin }`): a stretched or folded-flat
elbow leaves the compensation no room against the body's tilt. Beyond every `clearance` constraint
(beyond contact where there is none) it keeps `plan { clearance_margin }` more, for the tracking
error. A pair gives them up in two cases,
and the build warns: its waypoints bend the arm to opposite sides (for a 3-joint arm, the elbow up at
one and down at the other), so every path between them passes a singular pose (the singularity
margin only); or no path within the margins was found in the budget, and the pair was searched again
without them.

    start: config { position: [0, 0, 1.2] m, arm: [-90, -30, -60] deg }
    next:  config { position: [1, 0, 1.2] m, arm: [-90, -30, 30] deg }   // the elbow flips

Compensation near the crossing may then be approximate (AMC0807) or exceed the joints' limits
(AMC0806). Give both waypoints the same elbow side, or raise `plan { max_iterations }`.";
}
