//! Lowering of a mission's settings sections — `limits`, `plan`, `trajectory`, `simulate`,
//! `compensate`, `emit` — into the runtime's settings structs, with the language's defaults for
//! everything left out (the runtime's `Default` impls, and [`default_limits`] for the control limits).

use amc_grammar::ast::{self, Value};
use amc_runtime::base::model::{
    AttitudeSource, AxisLimit, CompensationSettings, CompensationTask, ControlLimits, ControllerGains,
    Discretization, Disturbances, EmitSettings, Integrator, JointKind, PlannerSettings, Robot, Section,
    Setting, SimulationSettings, SplineBc, TrajectorySettings,
};

use super::Checker;
use super::read::Dims;
use super::schema::{Entries, Spec, opt, setting, setting_sec};
use super::units::Dim;
use crate::codes::values;
use crate::diagnostics::Diagnostic;
use crate::load;
use crate::spans::SettingsSpans;

/// Every settings value of a mission.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    pub limits: ControlLimits,
    pub planner: PlannerSettings,
    pub trajectory: TrajectorySettings,
    pub simulation: SimulationSettings,
    pub compensation: CompensationSettings,
    pub emit: EmitSettings,
}

/// Default per-axis limits of the body axes (x, y, z, yaw): velocity (m/s, m/s, m/s, rad/s) and
/// acceleration (m/s², …, rad/s²); arm entries come from the joints' limits.
pub const DEFAULT_BODY_VELOCITY: [f64; 4] = [1.0, 1.0, 0.5, std::f64::consts::FRAC_PI_2];
pub const DEFAULT_BODY_ACCELERATION: [f64; 4] = [1.0, 1.0, 0.5, std::f64::consts::PI];
/// Default body accelerations of a robot with an arm: the body tilts by about `atan(a/g)` and more
/// while the position loop catches up, and the arm, holding the end effector against that tilt, swings
/// by as much. At 1 m/s² the stdlib aerial manipulator reaching for a shelf swung its end-effector link
/// into the body on every seed tried (AMC0804), and flew at 0.7 m/s² and below; the paper's experiments
/// fly at 0.5 m/s² (`missions/peg_in_hole.mission`, `missions/labyrinth.mission`).
pub const DEFAULT_ARM_BODY_ACCELERATION: [f64; 4] = [0.5, 0.5, 0.3, std::f64::consts::PI];
/// Default maximum tilt: 30°.
pub const DEFAULT_MAX_TILT: f64 = std::f64::consts::PI / 6.0;

/// The control limits a mission gets when it writes no `limits` section.
pub fn default_limits(robot: &Robot) -> ControlLimits {
    let joints = robot.arm.as_ref().map_or(&[][..], |a| a.joints.as_slice());
    ControlLimits {
        velocity: DEFAULT_BODY_VELOCITY.iter().copied().chain(joints.iter().map(|j| j.velocity)).collect(),
        acceleration: if robot.arm.is_some() {
            DEFAULT_ARM_BODY_ACCELERATION
        } else {
            DEFAULT_BODY_ACCELERATION
        }
        .iter()
        .copied()
        .chain(joints.iter().map(|j| j.acceleration))
        .collect(),
        max_tilt: DEFAULT_MAX_TILT,
    }
}

pub(crate) const LIMIT_SPECS: &[Spec] = &[
    setting(Setting::LimitsVelocity, "velocity: [1 m/s, 1 m/s, 0.5 m/s, 90 deg/s]"),
    setting(Setting::LimitsAcceleration, "acceleration: [1 m/s^2, 1 m/s^2, 0.5 m/s^2, 180 deg/s^2]"),
    setting(Setting::LimitsMaxTilt, "max_tilt: 30 deg"),
];
pub(crate) const PLAN_SPECS: &[Spec] = &[
    setting(Setting::PlanBudget, "time_budget: 100 ms"),
    setting(Setting::PlanMaxIterations, "max_iterations: 20000"),
    setting(Setting::PlanRange, "range: 0.5 m"),
    setting(Setting::PlanGoalBias, "goal_bias: 5 %"),
    setting(Setting::PlanSeed, "seed: 7"),
    setting(Setting::PlanGoalTolerance, "goal_tolerance: 1 cm"),
    setting(Setting::PlanSingularityMargin, "singularity_margin: 40 %"),
    setting(Setting::PlanClearanceMargin, "clearance_margin: 1 cm"),
    setting(Setting::PlanCornerBlend, "corner_blend: 50 cm"),
];
pub(crate) const TRAJECTORY_SPECS: &[Spec] = &[
    setting(Setting::TrajectoryGridpoints, "gridpoints: 400"),
    setting(Setting::TrajectorySampleRate, "sample_rate: 100 Hz"),
    setting(Setting::TrajectoryDiscretization, "discretization: interpolation"),
    setting(Setting::TrajectorySpline, "spline: not_a_knot"),
    setting(Setting::TrajectorySmoothing, "smoothing: 500 ms"),
    setting(Setting::TrajectoryHold, "hold: 1 s"),
];
pub(crate) const SIMULATE_SPECS: &[Spec] = &[
    setting(Setting::SimulateControllerRate, "controller_rate: 100 Hz"),
    setting(Setting::SimulateDynamicsRate, "dynamics_rate: 1 kHz"),
    setting(Setting::SimulateIntegrator, "integrator: predicted_midpoint"),
    setting_sec(Setting::SimulateGains, "gains { position: [6, 6, 8] 1/s^2 }"),
    setting_sec(Setting::SimulateDisturbances, "disturbances { wind: [1, 0, 0] N }"),
    setting(Setting::SimulateAttitude, "attitude: model"),
];
pub(crate) const GAIN_SPECS: &[Spec] = &[
    setting(Setting::GainsPosition, "position: [6, 6, 8] 1/s^2"),
    setting(Setting::GainsVelocity, "velocity: [4, 4, 5] 1/s"),
    setting(Setting::GainsAttitude, "attitude: [120, 120, 40] 1/s^2"),
    setting(Setting::GainsAngularRate, "angular_rate: [20, 20, 10] 1/s"),
    setting(Setting::GainsJointKp, "joint_kp: 900 1/s^2"),
    setting(Setting::GainsJointKd, "joint_kd: 60 1/s"),
];
pub(crate) const DISTURBANCE_SPECS: &[Spec] = &[
    setting(Setting::DisturbancesWind, "wind: [1, 0, 0] N"),
    setting(Setting::DisturbancesGust, "gust: { force: [0, 2, 0] N, start: 2 s, duration: 0.5 s }"),
    setting(Setting::DisturbancesMassError, "mass_error: 10 %"),
    setting(Setting::DisturbancesInertiaError, "inertia_error: 5 %"),
];
pub(crate) const COMPENSATE_SPECS: &[Spec] = &[
    setting(Setting::CompensateTask, "task: position"),
    setting(Setting::CompensateMaxIterations, "max_iterations: 4"),
    setting(Setting::CompensateTolerance, "tolerance: 0.1 mm"),
    setting(Setting::CompensateEnabled, "enabled: true"),
    setting(Setting::CompensateRepairIterations, "repair_iterations: 6"),
];
pub(crate) const EMIT_SPECS: &[Spec] = &[
    setting(Setting::EmitBag, "bag: \"peg_in_hole_bag\""),
    setting(Setting::EmitTopicPrefix, "topic_prefix: \"/amc\""),
    setting(Setting::EmitRos2, "ros2: false"),
];

/// Default weights of `task: pose`: 1/m for position, 0.4/rad for orientation (an orientation error
/// of 1 rad counts like a position error of 0.4 m, the length of the paper arm's end-effector link).
pub const DEFAULT_POSE_WEIGHTS: (f64, f64) = (1.0, 0.4);

/// Most iterations `compensate { repair_iterations }` may ask for.
pub const MAX_REPAIR_ITERATIONS: u64 = 16;

impl Checker<'_> {
    /// Checks a settings section and records its spans under its key and its settings' keys.
    pub(super) fn settings_section<'a>(
        &mut self,
        m: usize,
        section: Option<&'a ast::Section>,
        key: Section,
        specs: &'static [Spec],
        spans: &mut SettingsSpans,
    ) -> Entries<'a> {
        let Some(s) = section else { return Entries::default() };
        let name = crate::keys::section_name(key);
        spans.sections.insert(key, self.span(m, s.range));
        let e = self.entries(m, &s.body, &format!("`{name}`"), s.keyword.range, specs);
        for spec in specs {
            let Some(setting) = spec.setting else { continue };
            if let Some(f) = e.field(spec.name) {
                spans.fields.insert(setting, self.span(m, f.range));
            } else if let Some(s) = e.section(spec.name) {
                spans.fields.insert(setting, self.span(m, s.range));
            }
        }
        e
    }

    /// Lowers every settings section of the mission (`sections` by name). Without a robot (its own
    /// errors reported) every section but `limits`, whose entries depend on the arm, is still checked,
    /// and nothing is lowered.
    pub(crate) fn lower_settings(
        &mut self,
        m: usize,
        sections: &Entries<'_>,
        robot: Option<&Robot>,
        spans: &mut SettingsSpans,
    ) -> Option<Settings> {
        let limits = robot.and_then(|robot| {
            self.limits(m, sections.section(crate::keys::section_name(Section::Limits)), robot, spans)
        });
        let planner = self.planner(m, sections.section(crate::keys::section_name(Section::Plan)), spans);
        let trajectory =
            self.trajectory(m, sections.section(crate::keys::section_name(Section::Trajectory)), spans);
        let sample_rate =
            trajectory.as_ref().map_or(TrajectorySettings::default().sample_rate, |t| t.sample_rate);
        let simulation = self.simulation(
            m,
            sections.section(crate::keys::section_name(Section::Simulate)),
            sample_rate,
            spans,
        );
        let compensation =
            self.compensation(m, sections.section(crate::keys::section_name(Section::Compensate)), spans);
        let emit = self.emit(m, sections.section(crate::keys::section_name(Section::Emit)), spans);
        Some(Settings {
            limits: limits?,
            planner: planner?,
            trajectory: trajectory?,
            simulation: simulation?,
            compensation: compensation?,
            emit: emit?,
        })
    }

    fn limits(
        &mut self,
        m: usize,
        s: Option<&ast::Section>,
        robot: &Robot,
        spans: &mut SettingsSpans,
    ) -> Option<ControlLimits> {
        let e = self.settings_section(m, s, Section::Limits, LIMIT_SPECS, spans);
        let mut limits = default_limits(robot);
        let joints: Vec<(String, JointKind)> = robot
            .arm
            .as_ref()
            .map(|a| {
                let kinds = a.rows.iter().filter(|r| r.joint != JointKind::Fixed).map(|r| r.joint);
                a.joints.iter().map(|j| j.name.clone()).zip(kinds).collect()
            })
            .unwrap_or_default();
        let mut ok = true;
        for (limit, per_second) in [(AxisLimit::Velocity, 1), (AxisLimit::Acceleration, 2)] {
            let setting = limit.setting();
            let field = crate::keys::field_name(setting);
            let Some(f) = e.setting(setting) else { continue };
            let Some(ex) = self.expr_of(m, &f.value, &format!("`{field}`")) else {
                ok = false;
                continue;
            };
            let (lin, ang, lin_j) = if per_second == 1 {
                (Dim::VELOCITY, Dim::ANGULAR_VELOCITY, Dim::VELOCITY)
            } else {
                (Dim::ACCELERATION, Dim::ANGULAR_ACCELERATION, Dim::ACCELERATION)
            };
            let mut dims = vec![lin, lin, lin, ang];
            dims.extend(joints.iter().map(|(_, k)| if *k == JointKind::Prismatic { lin_j } else { ang }));
            let m_dof = joints.len();
            let arities: Vec<usize> = if m_dof == 0 { vec![4] } else { vec![4, 4 + m_dof] };
            let names: Vec<&str> =
                ["x", "y", "z", "yaw"].into_iter().chain(joints.iter().map(|(n, _)| n.as_str())).collect();
            let help = format!(
                "one entry per control-space axis: {}{}",
                names[..4].join(", "),
                if m_dof > 0 {
                    format!(" (and optionally {})", names[4..].join(", "))
                } else {
                    String::new()
                }
            );
            let Some(v) = self.vector(m, ex, &arities, Dims::Each(&dims), &format!("`{field}`"), &help)
            else {
                ok = false;
                continue;
            };
            let ranges = super::value::element_ranges(ex);
            for (k, r) in ranges.iter().flatten().enumerate() {
                spans.elements.insert((setting, k), self.span(m, *r));
            }
            let target = if per_second == 1 { &mut limits.velocity } else { &mut limits.acceleration };
            let mut bad = false;
            for (k, x) in v.iter().enumerate() {
                if *x <= 0.0 {
                    let r = ranges.as_ref().and_then(|r| r.get(k).copied()).unwrap_or(ex.range);
                    let span = self.span(m, r);
                    self.report(
                        Diagnostic::error(
                            &values::NOT_POSITIVE,
                            format!("the {field} limit of `{}` must be greater than zero", names[k]),
                        )
                        .at(span, "not positive")
                        .with_help("limits are symmetric magnitudes: |q̇| ≤ limit"),
                    );
                    bad = true;
                }
            }
            if bad {
                ok = false;
                continue;
            }
            for (k, x) in v.iter().enumerate() {
                if k >= 4 && *x > target[k] * (1.0 + 1e-12) {
                    let r = ranges.as_ref().and_then(|r| r.get(k).copied()).unwrap_or(ex.range);
                    let span = self.span(m, r);
                    self.report(
                        Diagnostic::error(
                            &values::OUT_OF_RANGE,
                            format!("the {field} limit of `{}` exceeds the joint's own limit", names[k]),
                        )
                        .at(span, {
                            let unit = super::value::entry_unit(ex, k);
                            format!(
                                "{} > the joint's {}",
                                self.in_unit(m, *x, dims[k], unit),
                                self.in_unit(m, target[k], dims[k], unit)
                            )
                        })
                        .with_help("the mission may only tighten joint limits; change the arm's `joint` section to raise them"),
                    );
                    bad = true;
                }
            }
            if bad {
                ok = false;
                continue;
            }
            target[..v.len()].copy_from_slice(&v);
        }
        if let Some(f) = e.setting(Setting::LimitsMaxTilt) {
            match self.field_quantity(m, f, Dim::ANGLE) {
                Some(t) if t > 0.0 && t < std::f64::consts::FRAC_PI_2 => limits.max_tilt = t,
                Some(_) => {
                    let span = self.span(m, f.value.range());
                    self.report(
                        Diagnostic::error(
                            &values::OUT_OF_RANGE,
                            "`max_tilt` must be more than 0° and less than 90°",
                        )
                        .at(span, "out of range")
                        .with_help("a multirotor tilted 90° or more produces no lift; 20–35° is typical"),
                    );
                    ok = false;
                }
                None => ok = false,
            }
        }
        ok.then_some(limits)
    }

    fn planner(
        &mut self,
        m: usize,
        s: Option<&ast::Section>,
        spans: &mut SettingsSpans,
    ) -> Option<PlannerSettings> {
        let e = self.settings_section(m, s, Section::Plan, PLAN_SPECS, spans);
        let mut p = PlannerSettings::default();
        let mut ok = true;
        if let Some(f) = e.setting(Setting::PlanBudget) {
            ok &= self.positive(m, f, Dim::TIME, false).map(|v| p.budget = v).is_some();
        }
        if let Some(f) = e.setting(Setting::PlanMaxIterations) {
            ok &= self.count(m, f, 1, 1_000_000_000).map(|v| p.max_iterations = v).is_some();
        }
        if let Some(f) = e.setting(Setting::PlanRange) {
            ok &= self.positive(m, f, Dim::LENGTH, false).map(|v| p.range = v).is_some();
        }
        if let Some(f) = e.setting(Setting::PlanGoalBias) {
            ok &= self.fraction(m, f, 0.0, 1.0, true).map(|v| p.goal_bias = v).is_some();
        }
        if let Some(f) = e.setting(Setting::PlanSeed) {
            ok &= self.count(m, f, 0, 1 << 53).map(|v| p.seed = v).is_some();
        }
        if let Some(f) = e.setting(Setting::PlanGoalTolerance) {
            ok &= self.positive(m, f, Dim::LENGTH, false).map(|v| p.goal_tolerance = v).is_some();
        }
        if let Some(f) = e.setting(Setting::PlanClearanceMargin) {
            ok &= self.positive(m, f, Dim::LENGTH, true).map(|v| p.clearance_margin = v).is_some();
        }
        if let Some(f) = e.setting(Setting::PlanSingularityMargin) {
            ok &= self.fraction(m, f, 0.0, 1.0, true).map(|v| p.singularity_margin = v).is_some();
        }
        if let Some(f) = e.setting(Setting::PlanCornerBlend) {
            ok &= self.positive(m, f, Dim::LENGTH, true).map(|v| p.corner_blend = v).is_some();
        }
        ok.then_some(p)
    }

    fn trajectory(
        &mut self,
        m: usize,
        s: Option<&ast::Section>,
        spans: &mut SettingsSpans,
    ) -> Option<TrajectorySettings> {
        let e = self.settings_section(m, s, Section::Trajectory, TRAJECTORY_SPECS, spans);
        let mut t = TrajectorySettings::default();
        let mut ok = true;
        if let Some(f) = e.setting(Setting::TrajectoryGridpoints) {
            ok &= self.count(m, f, 2, u32::MAX as u64).map(|v| t.gridpoints = v as usize).is_some();
        }
        if let Some(f) = e.setting(Setting::TrajectorySampleRate) {
            ok &= self.positive(m, f, Dim::FREQUENCY, false).map(|v| t.sample_rate = v).is_some();
        }
        if let Some(f) = e.setting(Setting::TrajectorySmoothing) {
            ok &= self.positive(m, f, Dim::TIME, true).map(|v| t.smoothing = v).is_some();
        }
        if let Some(f) = e.setting(Setting::TrajectoryHold) {
            ok &= self.positive(m, f, Dim::TIME, true).map(|v| t.hold = v).is_some();
        }
        if let Some(f) = e.setting(Setting::TrajectoryDiscretization) {
            let choice = self.field_word(m, f, &["collocation", "interpolation"]);
            ok &= choice
                .map(|i| {
                    t.discretization =
                        if i == 0 { Discretization::Collocation } else { Discretization::Interpolation }
                })
                .is_some();
        }
        if let Some(f) = e.setting(Setting::TrajectorySpline) {
            let choice = self.field_word(m, f, &["not_a_knot", "clamped", "natural"]);
            ok &= choice
                .map(|i| {
                    t.spline_bc = match i {
                        0 => SplineBc::NotAKnot,
                        1 => SplineBc::Clamped,
                        _ => SplineBc::Natural,
                    }
                })
                .is_some();
        }
        ok.then_some(t)
    }

    fn simulation(
        &mut self,
        m: usize,
        s: Option<&ast::Section>,
        sample_rate: f64,
        spans: &mut SettingsSpans,
    ) -> Option<SimulationSettings> {
        let e = self.settings_section(m, s, Section::Simulate, SIMULATE_SPECS, spans);
        let mut sim = SimulationSettings { controller_rate: sample_rate, ..SimulationSettings::default() };
        let mut ok = true;
        if let Some(f) = e.setting(Setting::SimulateControllerRate) {
            ok &= self.positive(m, f, Dim::FREQUENCY, false).map(|v| sim.controller_rate = v).is_some();
        }
        if let Some(f) = e.setting(Setting::SimulateDynamicsRate) {
            ok &= self.positive(m, f, Dim::FREQUENCY, false).map(|v| sim.dynamics_rate = v).is_some();
        }
        if let Some(f) = e.setting(Setting::SimulateIntegrator) {
            const CHOICES: [(&str, Integrator); 3] = [
                ("predicted_midpoint", Integrator::PredictedMidpoint),
                ("midpoint", Integrator::Midpoint),
                ("rk4", Integrator::Rk4),
            ];
            let choice = self.field_word(m, f, &CHOICES.map(|(word, _)| word));
            ok &= choice.map(|i| sim.integrator = CHOICES[i].1).is_some();
        }
        let gains = self.settings_section(
            m,
            e.section(crate::keys::field_name(Setting::SimulateGains)),
            Section::Gains,
            GAIN_SPECS,
            spans,
        );
        match self.gains(m, &gains) {
            Some(g) => sim.gains = g,
            None => ok = false,
        }
        let dist = self.settings_section(
            m,
            e.section(crate::keys::field_name(Setting::SimulateDisturbances)),
            Section::Disturbances,
            DISTURBANCE_SPECS,
            spans,
        );
        match self.disturbances(m, &dist) {
            Some(d) => sim.disturbances = d,
            None => ok = false,
        }
        if let Some(f) = e.setting(Setting::SimulateAttitude) {
            match self.attitude(m, f) {
                Some(a) => sim.attitude_source = a,
                None => ok = false,
            }
        }
        ok.then_some(sim)
    }

    fn gains(&mut self, m: usize, e: &Entries<'_>) -> Option<ControllerGains> {
        let mut g = ControllerGains::default();
        let mut ok = true;
        for (key, dim) in [
            (Setting::GainsPosition, Dim::PER_TIME2),
            (Setting::GainsVelocity, Dim::FREQUENCY),
            (Setting::GainsAttitude, Dim::PER_TIME2),
            (Setting::GainsAngularRate, Dim::FREQUENCY),
        ] {
            let Some(f) = e.setting(key) else { continue };
            match self.positive_vec3(
                m,
                f,
                dim,
                "gain",
                "a zero gain switches the controller off on that axis",
            ) {
                Some(v) => match key {
                    Setting::GainsPosition => g.position = v,
                    Setting::GainsVelocity => g.velocity = v,
                    Setting::GainsAttitude => g.attitude = v,
                    _ => g.angular_rate = v,
                },
                None => ok = false,
            }
        }
        if let Some(f) = e.setting(Setting::GainsJointKp) {
            ok &= self.positive(m, f, Dim::PER_TIME2, false).map(|v| g.joint_kp = v).is_some();
        }
        if let Some(f) = e.setting(Setting::GainsJointKd) {
            ok &= self.positive(m, f, Dim::FREQUENCY, false).map(|v| g.joint_kd = v).is_some();
        }
        ok.then_some(g)
    }

    fn relative_error(&mut self, m: usize, f: &ast::Field) -> Option<f64> {
        let v = self.field_quantity(m, f, Dim::NONE)?;
        if v > -1.0 {
            return Some(v);
        }
        let span = self.span(m, f.value.range());
        self.report(
            Diagnostic::error(&values::OUT_OF_RANGE, format!("`{}` must be above -100 %", f.key.text))
                .at(span, "the plant would have no mass")
                .with_help("a relative error: `10 %` makes the simulated plant 10 % heavier than the model"),
        );
        None
    }

    fn disturbances(&mut self, m: usize, e: &Entries<'_>) -> Option<Disturbances> {
        let mut d = Disturbances::default();
        let mut ok = true;
        if let Some(f) = e.setting(Setting::DisturbancesWind) {
            ok &= self.vec3(m, f, Dim::FORCE).map(|v| d.wind_force = v).is_some();
        }
        if let Some(f) = e.setting(Setting::DisturbancesGust) {
            let parsed = self.object(m, f, &[None]).and_then(|(_, o)| {
                let g = self.entries(
                    m,
                    &o.body,
                    "`gust`",
                    f.key.range,
                    &[
                        super::schema::req("force", "force: [0, 2, 0] N"),
                        super::schema::req("start", "start: 2 s"),
                        super::schema::req("duration", "duration: 0.5 s"),
                    ],
                );
                let force = g.field("force").and_then(|f| self.vec3(m, f, Dim::FORCE));
                let start = g.field("start").and_then(|f| self.positive(m, f, Dim::TIME, true));
                let duration = g.field("duration").and_then(|f| self.positive(m, f, Dim::TIME, false));
                Some((force?, start?, duration?))
            });
            match parsed {
                Some((force, start, duration)) => {
                    d.gust_force = force;
                    d.gust_start = start;
                    d.gust_duration = duration;
                }
                None => ok = false,
            }
        }
        if let Some(f) = e.setting(Setting::DisturbancesMassError) {
            ok &= self.relative_error(m, f).map(|v| d.mass_error = v).is_some();
        }
        if let Some(f) = e.setting(Setting::DisturbancesInertiaError) {
            ok &= self.relative_error(m, f).map(|v| d.inertia_error = v).is_some();
        }
        ok.then_some(d)
    }

    fn attitude(&mut self, m: usize, f: &ast::Field) -> Option<AttitudeSource> {
        match &f.value {
            Value::Expr(_) => self.field_word(m, f, &["model"]).map(|_| AttitudeSource::Model),
            Value::Object(_) => {
                let (_, o) = self.object(m, f, &[Some("recorded")])?;
                let header = o.tag.as_ref().map_or(o.range, |t| t.range);
                let e = self.entries(
                    m,
                    &o.body,
                    "`recorded`",
                    header,
                    &[
                        super::schema::req("file", "file: \"flight.csv\""),
                        opt("topic", "topic: \"/uav/pose\""),
                        opt("start", "start: 2 s"),
                    ],
                );
                // Every field is read before giving up, so each one's problem is reported.
                let topic = e.field("topic").map(|f| self.string(m, f));
                let start = e.field("start").map(|f| self.positive(m, f, Dim::TIME, true));
                let file = self.string(m, e.field("file")?);
                let (topic, topic_range) = match topic {
                    None => (None, None),
                    Some(Some((topic, range))) => (Some(topic), Some(range)),
                    Some(None) => return None,
                };
                let start = match start {
                    None => 0.0,
                    Some(start) => start?,
                };
                let (file, range) = file?;
                let path = load::join_relative(self.module_path(m), &file);
                let span = self.span(m, range);
                let bytes = match self.loader().read(&path) {
                    Ok(b) => b,
                    Err(why) => {
                        self.report(
                            Diagnostic::error(
                                &crate::codes::io::CANNOT_READ_FILE,
                                format!("cannot read `{path}`: {why}"),
                            )
                            .at(span, "this file")
                            .with_help("paths are relative to the mission file"),
                        );
                        return None;
                    }
                };
                match super::recorded::parse(&bytes, topic.as_deref()) {
                    Ok(mut r) => {
                        let end = r.t.last().copied().unwrap_or(0.0);
                        if end <= start {
                            let at = e.field("start").map_or(span, |f| self.span(m, f.value.range()));
                            self.report(
                                Diagnostic::error(
                                    &values::BAD_RECORDED_ATTITUDE,
                                    format!("`{path}` ends at {end:.3} s, not after `start` ({start:.3} s)"),
                                )
                                .at(at, "the trajectory would start after the recording")
                                .with_help("`start` is the recording time at which the trajectory begins"),
                            );
                            return None;
                        }
                        r.t.iter_mut().for_each(|t| *t -= start);
                        Some(AttitudeSource::Recorded { t: r.t, roll: r.roll, pitch: r.pitch })
                    }
                    Err(why) => {
                        let topic_span = topic_range.map(|r| self.span(m, r));
                        self.report(recording_diagnostic(&path, &why, span, topic_span));
                        None
                    }
                }
            }
        }
    }

    fn compensation(
        &mut self,
        m: usize,
        s: Option<&ast::Section>,
        spans: &mut SettingsSpans,
    ) -> Option<CompensationSettings> {
        let e = self.settings_section(m, s, Section::Compensate, COMPENSATE_SPECS, spans);
        let mut c = CompensationSettings::default();
        let mut ok = true;
        if let Some(f) = e.setting(Setting::CompensateTask) {
            match &f.value {
                Value::Expr(_) => match self.field_word(m, f, &["position", "pose"]) {
                    Some(0) => c.task = CompensationTask::Position,
                    Some(_) => {
                        let (position_weight, orientation_weight) = DEFAULT_POSE_WEIGHTS;
                        c.task = CompensationTask::Pose { position_weight, orientation_weight };
                    }
                    None => ok = false,
                },
                Value::Object(_) => {
                    let pose = self.object(m, f, &[Some("pose")]).and_then(|(_, o)| {
                        let header = o.tag.as_ref().map_or(o.range, |t| t.range);
                        let w = self.entries(
                            m,
                            &o.body,
                            "`pose`",
                            header,
                            &[
                                opt("position_weight", "position_weight: 1 1/m"),
                                opt("orientation_weight", "orientation_weight: 0.4 1/rad"),
                            ],
                        );
                        let (mut pw, mut ow) = DEFAULT_POSE_WEIGHTS;
                        let mut good = true;
                        if let Some(f) = w.field("position_weight") {
                            good &= self.positive(m, f, Dim::PER_LENGTH, false).map(|v| pw = v).is_some();
                        }
                        if let Some(f) = w.field("orientation_weight") {
                            good &= self.positive(m, f, Dim::PER_ANGLE, false).map(|v| ow = v).is_some();
                        }
                        good.then_some(CompensationTask::Pose { position_weight: pw, orientation_weight: ow })
                    });
                    match pose {
                        Some(t) => c.task = t,
                        None => ok = false,
                    }
                }
            }
        }
        if let Some(f) = e.setting(Setting::CompensateMaxIterations) {
            ok &= self.count(m, f, 1, 100).map(|v| c.max_iterations = v as usize).is_some();
        }
        if let Some(f) = e.setting(Setting::CompensateTolerance) {
            ok &= self.positive(m, f, Dim::LENGTH, false).map(|v| c.tolerance = v).is_some();
        }
        if let Some(f) = e.setting(Setting::CompensateEnabled) {
            ok &= self.boolean(m, f).map(|v| c.enabled = v).is_some();
        }
        if let Some(f) = e.setting(Setting::CompensateRepairIterations) {
            ok &= self
                .count(m, f, 0, MAX_REPAIR_ITERATIONS)
                .map(|v| c.repair_iterations = v as usize)
                .is_some();
        }
        ok.then_some(c)
    }

    fn emit(
        &mut self,
        m: usize,
        s: Option<&ast::Section>,
        spans: &mut SettingsSpans,
    ) -> Option<EmitSettings> {
        let e = self.settings_section(m, s, Section::Emit, EMIT_SPECS, spans);
        let mut out = EmitSettings::default();
        let mut ok = true;
        if let Some(f) = e.setting(Setting::EmitBag) {
            match self.string(m, f) {
                Some((bag, range)) if usable_bag_path(&bag) => {
                    if let Some(stem) = ros1_like_bag_name(&bag) {
                        let span = self.span(m, range);
                        self.report(
                            Diagnostic::warning(
                                &crate::codes::emit::BAG_NAME_LOOKS_ROS1,
                                format!(
                                    "`{bag}` ends in `.bag`, which rosbags and tools built on it read as a \
                                     ROS 1 bag file, not a rosbag2 directory"
                                ),
                            )
                            .at(span, "a rosbag2 directory named like a ROS 1 bag")
                            .with_help(format!("write `bag: \"{stem}_bag\"`")),
                        );
                    }
                    out.bag = Some(bag)
                }
                Some((bag, range)) => {
                    let span = self.span(m, range);
                    let (message, label) = if bag.trim().is_empty() {
                        ("the bag path is empty", "no path")
                    } else if bag.chars().any(char::is_control) {
                        ("the bag path holds a control character", "not a usable directory name")
                    } else {
                        ("the bag path names no directory of its own", "not a usable directory name")
                    };
                    self.report(
                        Diagnostic::error(&values::BAD_OUTPUT_SETTING, message).at(span, label).with_help(
                            "write a directory name such as `\"peg_in_hole_bag\"` (the bag is that directory; \
                             `.`, `..` and `/` are not), or leave `bag` out",
                        ),
                    );
                    ok = false;
                }
                None => ok = false,
            }
        }
        if let Some(f) = e.setting(Setting::EmitTopicPrefix) {
            match self.string(m, f) {
                Some((prefix, range)) => match topic_problem(&prefix) {
                    None => out.topic_prefix = prefix,
                    Some(why) => {
                        let span = self.span(m, range);
                        self.report(
                            Diagnostic::error(
                                &values::BAD_OUTPUT_SETTING,
                                format!("`{prefix}` is not a ROS 2 topic prefix: {why}"),
                            )
                            .at(span, "invalid topic prefix")
                            .with_help("write e.g. `\"/amc\"` or `\"/uav1/amc\"`"),
                        );
                        ok = false;
                    }
                },
                None => ok = false,
            }
        }
        if let Some(f) = e.setting(Setting::EmitRos2) {
            ok &= self.boolean(m, f).map(|v| out.ros2 = v).is_some();
        }
        ok.then_some(out)
    }
}

/// The diagnostic of unusable recorded attitude data (AMC0413): at the topic when the topic is at fault,
/// else at the file; the help lists the topics an MCAP file offers.
fn recording_diagnostic(
    path: &str,
    why: &super::recorded::RecordingError,
    file_span: crate::diagnostics::Span,
    topic_span: Option<crate::diagnostics::Span>,
) -> Diagnostic {
    use super::recorded::{RecordingError as E, TopicInfo};
    let listing = |topics: &[TopicInfo]| -> String {
        let usable: Vec<String> = topics
            .iter()
            .filter(|t| t.usable())
            .map(|t| format!("`{}` ({}, {} messages)", t.topic, t.type_name, t.messages))
            .collect();
        if usable.is_empty() {
            let all: Vec<String> =
                topics.iter().map(|t| format!("`{}` ({})", t.topic, t.type_name)).collect();
            format!(
                "no topic of this file carries PoseStamped, Imu, QuaternionStamped or Odometry; it has {}",
                if all.is_empty() { "no messages".to_string() } else { all.join(", ") }
            )
        } else {
            format!("topics with an orientation: {}", usable.join(", "))
        }
    };
    let d = Diagnostic::error(&values::BAD_RECORDED_ATTITUDE, format!("`{path}`: {why}"));
    match why {
        E::TopicRequired { topics } => d
            .at(file_span, "an MCAP recording")
            .with_help(format!("add `topic: \"...\"` next to `file`; {}", listing(topics))),
        E::NoSuchTopic { topic, topics } => {
            let names = topics.iter().filter(|t| t.usable()).map(|t| t.topic.as_str());
            let hint = crate::suggest::did_you_mean(topic, names).map_or(String::new(), |h| format!("{h} "));
            d.at(topic_span.unwrap_or(file_span), "no such topic").with_help(format!("{hint}{}", listing(topics)))
        }
        E::UnsupportedType { topics, .. } => {
            d.at(topic_span.unwrap_or(file_span), "no orientation on this topic").with_help(listing(topics))
        }
        E::Encoding { .. } => d
            .at(topic_span.unwrap_or(file_span), "not CDR")
            .with_help("amc reads ROS 2 recordings (rosbag2 MCAP files), whose messages are CDR"),
        E::TopicInCsv => d
            .at(topic_span.unwrap_or(file_span), "a CSV file has no topics")
            .with_help("remove `topic`, or name an MCAP recording in `file`"),
        E::Mcap { .. } => d
            .at(file_span, "this recording")
            .with_help("a rosbag2 MCAP file (the `.mcap` file inside the bag directory), complete and not truncated"),
        E::Decode { .. }
        | E::NotARotation { .. }
        | E::TooFewMessages { .. }
        | E::MissingStamp { .. }
        | E::RepeatedStamp { .. } => {
            d.at(file_span, "this recording")
        }
        E::NotText
        | E::NotNumbers { .. }
        | E::Columns { .. }
        | E::NotFinite { .. }
        | E::NotIncreasing { .. }
        | E::TooFewRows => d.at(file_span, "this file").with_help(
            "CSV with columns time (s), roll (rad), pitch (rad) and an optional header line, or a rosbag2 MCAP \
             recording with `topic`",
        ),
    }
}

/// Why `prefix` is not a valid ROS 2 topic prefix, if it is not.
fn topic_problem(prefix: &str) -> Option<&'static str> {
    if !prefix.starts_with('/') {
        return Some("it must start with `/`");
    }
    if prefix.len() > 1 && prefix.ends_with('/') {
        return Some("it must not end with `/`");
    }
    if prefix.contains("//") {
        return Some("it contains `//`");
    }
    if !prefix.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '/') {
        return Some("only letters, digits, `_` and `/` are allowed");
    }
    if prefix.split('/').any(|seg| seg.chars().next().is_some_and(|c| c.is_ascii_digit())) {
        return Some("a name segment cannot start with a digit");
    }
    None
}

/// Whether `bag` can name the bag directory: not blank, no control characters, and a last component
/// of its own (not `.`, `..` or a root, which name directories that already exist).
/// For a bag path whose last component ends in `.bag` (any case), the path without it: what rosbags
/// (`AnyReader`, `rosbags-convert`) reads as a ROS 1 bag file.
fn ros1_like_bag_name(bag: &str) -> Option<&str> {
    let name = std::path::Path::new(bag).file_name()?.to_str()?;
    let cut = bag.len().checked_sub(4)?;
    (name.len() > 4 && bag.is_char_boundary(cut) && bag[cut..].eq_ignore_ascii_case(".bag"))
        .then(|| &bag[..cut])
}

fn usable_bag_path(bag: &str) -> bool {
    !bag.trim().is_empty()
        && !bag.chars().any(char::is_control)
        && std::path::Path::new(bag).file_name().is_some()
        && !bag.ends_with('/')
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every runtime setting is accepted in exactly one place: a spec of its own section, spelled by
    /// `keys::field_name`; so a key a runtime error names always has a field a user can write.
    #[test]
    fn every_setting_has_one_spec_in_its_section() {
        let lists: [(Section, &[Spec]); 8] = [
            (Section::Limits, LIMIT_SPECS),
            (Section::Plan, PLAN_SPECS),
            (Section::Trajectory, TRAJECTORY_SPECS),
            (Section::Simulate, SIMULATE_SPECS),
            (Section::Gains, GAIN_SPECS),
            (Section::Disturbances, DISTURBANCE_SPECS),
            (Section::Compensate, COMPENSATE_SPECS),
            (Section::Emit, EMIT_SPECS),
        ];
        for key in Setting::ALL {
            let homes: Vec<Section> = lists
                .iter()
                .filter(|(_, specs)| specs.iter().any(|s| s.setting == Some(key)))
                .map(|(section, _)| *section)
                .collect();
            assert_eq!(homes, [key.section()], "{key:?}");
        }
        for (_, specs) in lists {
            for spec in specs {
                let key = spec.setting.expect("every settings spec has a key");
                assert_eq!(spec.name, crate::keys::field_name(key));
            }
        }
    }

    #[test]
    fn bag_names_ending_in_dot_bag_look_like_ros1_files() {
        assert_eq!(ros1_like_bag_name("peg.bag"), Some("peg"));
        assert_eq!(ros1_like_bag_name("out/peg.BAG"), Some("out/peg"));
        assert_eq!(ros1_like_bag_name("peg_bag"), None);
        assert_eq!(ros1_like_bag_name(".bag"), None);
        assert_eq!(ros1_like_bag_name("peg.bagged"), None);
    }

    #[test]
    fn topic_prefixes() {
        assert_eq!(topic_problem("/amc"), None);
        assert_eq!(topic_problem("/uav1/amc"), None);
        assert!(topic_problem("amc").is_some());
        assert!(topic_problem("/amc/").is_some());
        assert!(topic_problem("/a//b").is_some());
        assert!(topic_problem("/a-b").is_some());
        assert!(topic_problem("/1a").is_some());
    }
}
