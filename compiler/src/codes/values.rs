//! `AMC04xx`: values, limits and cost — numbers that are well-typed but physically or practically wrong.

codes! {
    NOT_POSITIVE = "AMC0401", "a value must be positive",
"Masses, lengths of shapes, limits, rates, coefficients and budgets must be greater than zero (or,
where the message says so, at least zero: a link may be massless, a collision radius 0 disables a
link's capsule).

    joint q1 { position: [-90, 90] deg, velocity: 0 deg/s, ... }     // error: nothing could move

Fix: give the real limit, e.g. `velocity: 180 deg/s`.";

    INVERTED_RANGE = "AMC0402", "a range is inverted or empty",
"A `[lower, upper]` pair (joint position limits, a height band) or a min/max pair (workspace
bounds, a tube's inner and outer radius) has its lower end at or above its upper end.

    joint q2 { position: [120, -120] deg, ... }      // error

Fix: `position: [-120, 120] deg`.";

    OUTSIDE_JOINT_LIMITS = "AMC0403", "a waypoint is outside the joint limits",
"A control-space waypoint sets a joint to a value outside that joint's `position` limits, so the
arm can never be there.

    joint q1 { position: [-90, 90] deg, ... }
    ...
    start: config { position: [0, 0, 1.2] m, arm: [120, 0, 0] deg }    // q1 = 120° > 90°

Fix the waypoint or, if the arm really can go there, the limit. End-effector waypoints are solved
within the limits and never produce this error.";

    OUT_OF_RANGE = "AMC0404", "a value is out of its allowed range",
"The value is outside the range its field allows: a probability outside [0, 1], a tilt limit of
90° or more, a relative error of -100 % or less, or a value that is not finite (a division by zero,
or a number such as `1e400` that overflows).

    plan { goal_bias: 1.5 }       // error: a probability

Fix: `goal_bias: 5 %` (or `0.05`).";

    ABSURD_COST = "AMC0405", "a setting would need absurd memory or time",
"amc estimates the size of what a setting asks the later stages to build and refuses settings that
would need more than 2 GiB of memory or more than an hour of computation, so that no mission can
make amc exhaust the machine. The estimates are lower bounds:

- TOPP-RA keeps about (60 + 48 (4 + M)) bytes per gridpoint;
- the sampled trajectory keeps about (400 + 300 (4 + M)) bytes per sample (planned, simulated,
  compensated and emitted), over at least the mission's minimum duration (every axis at its
  velocity and acceleration limits on the straight path);
- the simulation integrates (1 + compensate.max_iterations) × duration × dynamics_rate steps at
  about 2 µs each;
- the planner keeps about (96 + 8 (4 + M)) bytes per tree node and at most max_iterations nodes,
  and may run for time_budget per waypoint pair.

    trajectory { sample_rate: 10 MHz }     // a 20 s mission: 2e8 samples ≈ 466 GiB, an error

Fix: use a realistic value (the paper samples at the position controller's 100 Hz).";

    INVALID_INERTIA = "AMC0406", "an inertia is not physically possible",
"An inertia tensor must be symmetric positive definite (a link may have a zero inertia, a point
mass), and its principal moments must satisfy the triangle inequality: each is at most the sum of
the other two (I_xx + I_yy >= I_zz, ...), because in principal axes I_xx + I_yy - I_zz = 2 ∫ z² dm.
Every rigid body satisfies it; a flat multirotor is close to equality (I_zz ≈ I_xx + I_yy). Both are
errors, for the body and for every link of the arm: values that break them are no body, and
physics engines refuse them (MuJoCo: \"inertia must satisfy A + B >= C\"), so the bag's
`/robot_description` would not load. The help gives the bound, in the unit written.

Published simulation models sometimes break it: RotorS' Firefly gives I_zz = 0.0977 kg*m^2 with
I_xx + I_yy = 0.0806 kg*m^2 (its NEO: 0.1489 against 0.1297). The stdlib `asctec_neo` keeps the
Firefly's I_xx and I_yy and uses I_zz = 0.0780 kg*m^2, as amc's dynamics reference does.

    inertia: [0.01, 0.01, 0.05] kg*m^2     // error: izz must be ≤ ixx + iyy = 0.02 kg*m^2
    inertia: [0.01, -0.01, 0.01] kg*m^2    // error: not positive definite

Fix the values; `[ixx, iyy, izz]` are principal moments about the centre of mass and
`[ixx, iyy, izz, ixy, ixz, iyz]` a full tensor (its entries, as in URDF).";

    INSUFFICIENT_THRUST = "AMC0407", "the rotors cannot carry the robot",
"The rotors' total maximum thrust (rotor count × max_thrust) is at most the weight of the robot
(body mass plus every link of the arm, times g = 9.81 m/s^2): it cannot take off, let alone
manoeuvre. The trajectory stage plans with at most 80 % of the thrust, keeping the rest for the
attitude control and disturbances, so hover needing 80 % or more is an error too; a warning is given
when hover already needs more than 70 %, which leaves little margin for the arm's motion.

    rotors { layout: quad_x, max_thrust: 5 N, ... }    // 4 × 5 N = 20 N < 3.84 kg × 9.81 m/s^2

Fix max_thrust (k_f ω_max^2 for the motor's top speed), or the masses.";

    UNBALANCED_ROTORS = "AMC0408", "rotor spin directions are unbalanced",
"A multirotor controls yaw with the difference of the drag torques of its clockwise and
counter-clockwise rotors. With unequal numbers of each, hover itself produces a net yaw torque;
with all rotors turning the same way yaw cannot be controlled at all (an error).

    rotors { layout: quad_x, spin: [ccw, ccw, ccw, cw], ... }     // warning: 3 ccw, 1 cw

Fix: alternate them, `spin: [ccw, cw, ccw, cw]` (the default).";

    RATE_MISMATCH = "AMC0409", "the rates of the stages do not fit together",
"The trajectory is sampled at the position controller's rate (paper eq. 5), which runs inside the
dynamics integration. So `simulate.controller_rate` must equal `trajectory.sample_rate` (warning
otherwise: the simulator resamples), and the dynamics rate must be an integer multiple of it, at
least as fast (error otherwise).

    trajectory { sample_rate: 100 Hz }
    simulate   { dynamics_rate: 150 Hz }     // error: 1.5 dynamics steps per controller step

Fix: `dynamics_rate: 1 kHz`.";

    TOO_FEW_WAYPOINTS = "AMC0410", "a mission needs at least two waypoints",
"The planner connects consecutive waypoints (paper Sec. III-A: m >= 2 waypoints), so a mission
needs a start and at least one more.

    waypoints {
      start: config { position: [0, 0, 1] m }
    }

Add a goal waypoint.";

    REPEATED_WAYPOINT = "AMC0411", "two consecutive waypoints are the same configuration",
"Two waypoints in a row resolve to the same control-space configuration, so the segment between
them has zero length. It is allowed (the robot pauses) but usually a copy-paste slip.

    a: config { position: [1, 0, 1] m }
    b: config { position: [1, 0, 1] m }     // warning";

    ZERO_DIRECTION = "AMC0412", "a direction has zero length",
"Axes and pointing directions are unit vectors after normalisation, so they cannot be zero.

    obstacle pipe: cylinder { center: [1, 0, 1] m, axis: [0, 0, 0], ... }    // error

Write an axis such as `+x`, `-z` or a non-zero vector `[1, 1, 0]`.";

    BAD_RECORDED_ATTITUDE = "AMC0413", "recorded attitude data is unusable",
"`simulate { attitude: recorded { file: \"...\" } }` replaces the simulated roll and pitch by
recorded flight data (paper Sec. III-C1). A CSV file needs three columns: time (s), roll (rad),
pitch (rad), an optional header line, at least two rows, finite values and strictly increasing
times.

    t,roll,pitch
    0.00,0.000,0.000
    0.01,0.002,-0.004
    ...

An MCAP file (a rosbag2 recording) needs a `topic` carrying geometry_msgs/msg/PoseStamped,
sensor_msgs/msg/Imu, geometry_msgs/msg/QuaternionStamped or nav_msgs/msg/Odometry in CDR, with at
least two messages, distinct time stamps and unit orientation quaternions (an IMU without an
orientation estimate sends zeros).

    attitude: recorded { file: \"flight_0.mcap\", topic: \"/mavros/imu/data\" }

The message names the line or message at fault; for a missing topic it lists the topics of the file
that carry an orientation. `start` must lie before the end of the recording.";

    BAD_OUTPUT_SETTING = "AMC0414", "an output setting is malformed",
"Emit settings must be usable as they are: the bag path is a non-empty relative or absolute
directory path, and the topic prefix is a ROS 2 name (it starts with `/`, holds letters, digits,
`_` and `/`, and has no `//` and no trailing `/`).

    emit { topic_prefix: \"amc\" }     // error

Fix: `topic_prefix: \"/amc\"`.";

    ROTORS_OUTSIDE_COLLISION = "AMC0415", "the body's collision shape leaves the rotors outside it",
"The uav's `collision` shape is what the planner keeps clear of obstacles, so it must enclose the
rotors and their propellers. A shape that does not reach the rotor hubs (`arm_length` from the
centre, in the body's x-y plane) is almost always a unit slip: a radius in `mm` meant as `cm`.

    collision: cylinder { radius: 43 mm, length: 10 cm }     // warning: the rotors are 28.95 cm out
    rotors { arm_length: 28.95 cm, ... }

Fix: `radius: 43 cm` (the arm length plus a propeller's radius).";

    COM_OUTSIDE_LINK = "AMC0416", "a link's centre of mass lies far outside the link",
"A link's `com` is given in its DH frame L_N. amc warns when it lies farther from the link (the
segment between the origins of L_{N-1} and L_N, with the joints at the middle of their ranges) than
the whole arm is long (at least 10 cm): a centre of mass in `m` meant as `cm`, or in the wrong frame.

    link 1 { mass: 140 g, com: [-6.82, 0, 0] m, ... }       // warning: 6.68 m from a 13.65 cm link

Fix: `com: [-6.82, 0, 0] cm`.";

    JOINT_CANNOT_HOLD_ARM = "AMC0417", "a joint's torque limit cannot hold the arm against gravity",
"The static gravity load of the links a joint carries exceeds its `torque` limit (its force limit for
a prismatic joint) somewhere in the joints' ranges, so the arm would sag there whatever the planner
does. The load is the weight of every link beyond the joint times its lever about the joint's axis,
in the worst case over a grid of the joints' ranges (their limits included) with the body level or
tilted by 30° (the default `max_tilt`) forward, back or sideways; the joints' own accelerations
come on top.

    joint q2 { ..., torque: 0.05 N*m }      // warning: links 2 to 4 need up to 0.37 N*m

Fix: the actuator's real limit (for the paper's Dynamixel XM430, `torque: 4.1 N*m`), or lighter
links.";

    BAD_SWEEP = "AMC0418", "a sweep's settings cannot be flown",
"The `sweep { ... }` section's fields are each in range, but together they describe aircraft the
sweep cannot fly: a relative spread of a quantity whose nominal value is zero, or one that could draw
a mass, inertia or coefficient of zero or below (a normal spread reaches 4 sigma). The message names
the field.

    sweep { plant { body_mass: normal { sigma: 30 % } } }   // 4 sigma = 120 %: a negative mass

Fix: a smaller spread, or a uniform one (`body_mass: 5 %` is uniform within +-5 %).";

    SWEEP_REQUIREMENT_FAILED = "AMC0419", "a sweep misses the mission's own requirements",
"`amc sweep` flew the compiled trajectory through the sweep's aircraft and the compensated flights
miss a requirement of `sweep { require { ... } }`: the success rate is below `success`, or the
95th/99th percentile of the trials' largest end-effector errors is above `ee_error_p95` /
`ee_error_p99`. `amc sweep` exits with status 1, so a CI job or a pre-flight script can gate on it.

    sweep { scenario: moderate, require { success: 95 % } }   // 812 of 1000 trials succeeded

The report lists the failures per requirement (collision with which obstacle, which constraint on
which waypoint span) and the worst trials; `amc sweep MISSION --trial K -o DIR` flies trial K alone
and writes its bag to look at in Foxglove.";
}
