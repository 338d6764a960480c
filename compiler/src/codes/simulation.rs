//! `AMC08xx`: time parameterisation inside a build, simulation, compensation and verification.

codes! {
    TRAJECTORY_FAILED = "AMC0801", "the planned path cannot be time-parameterised",
"TOPP-RA could not find a feasible speed profile along the planned path within the mission's limits:
at some point of the path no admissible path acceleration keeps the velocity, acceleration, thrust
and tilt limits. The message names the binding limit.

    limits { max_tilt: 2 deg }   // too little tilt to accelerate at all

Raise the binding limit, or give the path more room (a gentler corner) by moving waypoints.";

    SIMULATION_FAILED = "AMC0802", "the model-in-the-loop simulation failed",
"Simulating the trajectory through the UAV and arm dynamics failed: the rates do not fit (the dynamics
rate must be a whole multiple of the controller rate), the recorded attitude data is unusable, or the
simulation diverged (the state stopped being finite, or the body turned over), usually because the
rotors cannot follow the trajectory.

    simulate { controller_rate: 100 Hz, dynamics_rate: 250 Hz }   // not a whole multiple

Lower the acceleration or tilt limits so the trajectory stays within the rotors' thrust, or tune the
controller gains in `simulate { gains { ... } }`.";

    COMPENSATION_FAILED = "AMC0803", "null-space compensation failed",
"Compensating the end effector for the simulated attitude could not run: the robot has no arm, or the
inverse kinematics was given an unusable arm (no actuated joint, inverted limits). The message names
the cause.";

    VERIFICATION_COLLISION = "AMC0804", "the flown trajectory collides",
"The final trajectory — the simulated body pose, with the roll and pitch the planner ignored, and the
compensated arm — was checked for collisions at every sample and between samples, and a part of the
robot hits an obstacle, the robot itself, leaves the workspace or a joint limit. No bag is written.

The planner kept the level body `plan { clearance_margin }` (1 cm by default) clear of every obstacle;
the flown body tilts and deviates from the plan by the controller's tracking error. Plan with more
room, or keep a clearance where the path passes close to obstacles:

    plan { clearance_margin: 3 cm }
    constraint margin: clearance >= 10 cm during start..approach

or lower the accelerations, which lowers both the tilt and the tracking error.

When the arm hits the body, the planned arm was clear of it and the compensation moved it there: to
hold the end effector on the plan while the body tilts, the joints swing by about the tilt and more,
fastest where the timing's acceleration steps. Smooth the timing, which removes those steps, or lower
the accelerations:

    trajectory { smoothing: 300 ms }";

    VERIFICATION_CONSTRAINT = "AMC0805", "the flown trajectory violates a constraint",
"A task-space constraint that the planned path keeps is violated by the trajectory as flown: the
simulated attitude and the tracking error move the body or the end effector across the region's
boundary or below the clearance. The warning names the worst time and margin.

    constraint in_tube: end_effector inside tube.bore during entry..inserted
    // the compensated end effector leaves the bore by 2 mm at t = 4.2 s

Lower the accelerations near the constraint (or smooth the timing), or give it more margin: for a
clearance, a larger `plan { clearance_margin }` (the planner keeps that much beyond the clearance,
1 cm by default); for a region, a larger region or a waypoint nearer its middle.";

    COMPENSATION_LIMIT = "AMC0806", "the compensated arm exceeds a joint's velocity or acceleration limit",
"Compensation moves the arm so the end effector stays on the plan while the body tilts; when the
body tilts quickly the arm has to move quickly too. At the named time the compensated joint
trajectory needs more velocity or acceleration than the joint's limit allows, so the real servo would
lag and the end effector leave the plan there.

    joint q2 { position: [-120, 120] deg, velocity: 20 deg/s, acceleration: 300 deg/s^2, torque: 4.1 N*m }
                  // warning where the body tilts faster than this slow servo can follow

Smooth the timing (`trajectory { smoothing: 500 ms }`: the tilt then changes gradually instead of
stepping with TOPP-RA's bang-bang acceleration), lower the trajectory's accelerations (less tilt), or
raise the joint's limit if the servo can do more.";

    COMPENSATION_APPROXIMATE = "AMC0807", "the arm cannot fully compensate some samples",
"At some samples no arm configuration within the joint limits puts the end effector exactly on the
planned pose (the body tilted or drifted beyond what the arm can reach); the closest configuration
was used, and the warning says how far off it is.

    compensate { task: pose }    // a full pose for the 3-joint arm: approximate at every sample

Lower the accelerations, move the waypoints so the arm works away from its limits, or use
`compensate { task: position }` when a full pose is asked for with too few joints.";

    RECORDING_COVERAGE = "AMC0808", "the recorded attitude does not cover the whole trajectory",
"With `simulate { attitude: recorded { ... } }` every sample of the trajectory takes the roll and
pitch recorded at its time. The recording (shifted by `start`) begins after the trajectory starts or
ends before it ends, so outside the recording the first or last recorded attitude is held: the
compensation there is for an attitude nobody flew.

    attitude: recorded { file: \"flight_0.mcap\", topic: \"/imu\", start: 12 s }
    // the recording ends 3.1 s after `start`; the trajectory lasts 4.0 s

Record a longer flight, move `start` earlier, or slow the trajectory less than the recorded one.";

    TIMING_OVERSHOOT = "AMC0809", "the timed trajectory exceeds a limit between TOPP-RA's gridpoints",
"TOPP-RA holds the velocity, acceleration, thrust and tilt limits at its gridpoints; between them the
trajectory may exceed them by an amount that shrinks with the grid spacing (faster with the
interpolation scheme than with collocation, which holds them at one end of each interval only). The build cuts the intervals where a sample exceeds a limit by more
than 0.1 % and solves again, up to 8 times and 16 times the `gridpoints` asked for; this warning says
that a limit is still exceeded, which one, where and by how much.

    trajectory { discretization: collocation }
    // the acceleration of `y` exceeds its limit by 4.1 % at t = 5.31 s

Use `discretization: interpolation` (the default), or more `gridpoints`.";

    ROTOR_SATURATION = "AMC0810", "the rotors saturate in the flown trajectory",
"TOPP-RA keeps the planned thrust and tilt within the limits, but the flown body has to correct its
tracking errors (and any wind, gust or mass error) on top of the plan. Where that needs more thrust
than a rotor has, or less than none, the mixer clips the rotor: the commanded moments are no longer
met and the body tilts further than planned. The build warns when the rotors saturate for longer
in all than the attitude loop's time constant (1/√k of its roll and pitch gain: 41 ms at the default
600 1/s²), with the total time, the longest stretch, and the tilt planned and flown while they do;
`--report json` gives the total as `saturation_s` in any case.

    limits { acceleration: [8 m/s^2, 8 m/s^2, 4 m/s^2, 180 deg/s^2], max_tilt: 45 deg }
    // the rotors saturate for 0.76 s of the flight (in 8 stretches, the longest t = …)

Lower `limits { acceleration }` or `max_tilt`, smooth the timing (`trajectory { smoothing: 300 ms }`),
so that the plan leaves the controller thrust to spare.";

    WIND_OUT_OF_REACH = "AMC0811", "the trim for the wind puts the end effector out of the arm's reach",
"The flight starts trimmed for the constant disturbances, as a UAV that has been hovering at the
first waypoint: the position loop has no integrator, so a constant wind `F` holds the body off its
reference by `F / (m·k_p)` per axis (and a mass error low), leaning into the wind. The compensation
then moves the arm to keep the end effector on the plan; when the offset is more than the arm can
take up, the compensated arm reaches its joint limits or into the body from the first samples on,
while the plan has hardly moved. Smoothing the timing or lowering the accelerations does not help:
the offset is there at rest.

    simulate { disturbances { wind: [0, 5, 0] N } }   // neo_arm3 hovers 8.1 cm downwind:
    // holding the end effector on the plan from there, the body hits link 2 at t = 0.00 s

Fly in less wind, or stiffen the position loop (`simulate { gains { position } }`): the offset is
F / (m·k_p).";

    WAYPOINT_POINTING = "AMC0813", "the flown end effector misses a waypoint's pointing by more than 2°",
"An `end_effector` waypoint with a `pointing` (or an orientation) asks for the tool's direction there.
The compensation holds the end effector's position on the plan, and its orientation only as far as
the task asks (`task: pose`) and the arm's joints allow: with `task: position` the tool's direction
follows the body's tilt, which is small where the body passes the waypoint slowly. The build measures
the flown tool's direction at the sample nearest each such waypoint (`--report json`: `waypoints`)
and warns when it is more than 2° off.

    look: end_effector { position: [1.5, 1.15, 1.2] m, pointing: +y }
    // the flown end effector points 3.1° away from `look`'s pointing at t = 5.27 s

Ask for the orientation too (`compensate { task: pose }`, with an arm of 6 joints for an exact pose),
or pass the waypoint more slowly (lower `limits`, more `smoothing`), so the body is level there.";

    REPAIR_FAILED = "AMC0812", "the repair loop cannot bring the compensated arm within its joint limits",
"After compensation, where the compensated arm needs more joint velocity or acceleration than its
limits give (AMC0806), or cannot place the end effector within 1 mm of the plan although the task is
exactly solvable for the arm (the tilted body took it out of reach, AMC0807), the build repairs the
flight: it smooths the timing by at least 300 ms, then
lowers the accelerations of the path over each stretch that still exceeds one (the arm follows the body's tilt, and the tilt the body's acceleration), then times,
simulates and compensates it again, for at most `compensate { repair_iterations }` (6 by default)
iterations, each a stage of the plan graph. When the last iteration still leaves a joint beyond its
limit or a sample out of reach, the build fails: the error names the waypoint pair and the joint of
the worst excess that remains (for a sample out of reach: the sample, its residual and the joint held
at its position limit, or the arm stretched), with the flight's duration before and after the repair.

    joint q2 { position: [-120, 120] deg, velocity: 20 deg/s, acceleration: 30 deg/s^2, torque: 4.1 N*m }
    // after 6 repair iterations the compensated joint `q2` still needs 61.3°/s² (limit 30.0°/s²)

Excesses that do not come from the flight's accelerations cannot be repaired this way: a joint
moving between waypoints faster than its limit in the plan itself, or a tilt held at rest (wind, an
offset centre of mass). Raise the joint's limit if its servo can do more, give the waypoints more
room, allow more iterations, or turn the loop off (`repair_iterations: 0`) to build with the excess
reported as a warning.";
}
