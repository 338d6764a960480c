//! Lowering of a `mission` declaration: its robot and world, its waypoints (control-space
//! configurations, and end-effector targets solved into configurations), its constraints and its
//! settings, into [`amc_runtime::base::model::Mission`] plus the span table.
//!
//! End-effector waypoints are solved with [`amc_runtime::stages::placement::place_end_effector`], seeded with
//! the previous waypoint's configuration (the first waypoint, when it is an end-effector target, starts
//! from the body at the origin, yaw 0 and every joint at the middle of its range), keeping the planner's
//! singularity margin where the target leaves a choice (the settings are lowered first for that). A
//! target is accepted when the solution's residual is below [`EE_POSITION_TOLERANCE`] and
//! [`EE_ORIENTATION_TOLERANCE`].

use std::cell::OnceCell;
use std::collections::{BTreeSet, HashMap};
use std::rc::Rc;

use amc_grammar::ast::{self, Comparison, Entry, Label, TextRange};
use amc_runtime::base::math::rotation_from_rpy;
use amc_runtime::base::model::{
    Aabb, CompensationSettings, Constraint, ConstraintKind, EeTarget, JointKind, Mission, PlannerSettings,
    Region, Shape, Subject, Waypoint, WaypointId, WaypointSpan,
};
use amc_runtime::stages::placement::{self, BodyPlacement, KeepDexterity};
use amc_runtime::stages::planning::dexterity::Dexterity;

use super::lints::WaypointList;
use super::read::{Dims, fmt_si};
use super::robot::{LoweredRobot, header_range, owner_name, section_of};
use super::schema::{Entries, Form, Spec, many, opt, req, req_sec, sec};
use super::units::Dim;
use super::world::LoweredWorld;
use super::{Checker, ItemKey, ItemKind};
use crate::codes::{geometry as gcodes, names, units as ucodes, values};
use crate::diagnostics::{Diagnostic, Span};
use crate::spans::{ItemSpan, MissionSpans, RobotSpans, SettingsSpans};
use crate::suggest;

/// Largest accepted distance between a solved end effector and its target (m).
pub const EE_POSITION_TOLERANCE: f64 = 1e-6;
/// Largest accepted angle between a solved end-effector orientation and its target (rad).
pub const EE_ORIENTATION_TOLERANCE: f64 = 1e-5;

pub(crate) const MISSION_SPECS: &[Spec] = &[
    req("robot", "robot: neo_arm3"),
    req("world", "world: lab"),
    req_sec("waypoints", "waypoints { start: config { position: [0, 0, 1.2] m } ... }"),
    many(
        "constraint",
        Form::Constraint,
        "constraint in_tube: end_effector inside tube.bore during entry..inserted",
    ),
    sec("limits", "limits { velocity: [1 m/s, 1 m/s, 0.5 m/s, 90 deg/s] }"),
    sec("plan", "plan { max_iterations: 20000, seed: 7 }"),
    sec("trajectory", "trajectory { gridpoints: 400, sample_rate: 100 Hz }"),
    sec("simulate", "simulate { dynamics_rate: 1 kHz }"),
    sec("compensate", "compensate { task: position }"),
    sec("emit", "emit { bag: \"mission_bag\" }"),
    sec("sweep", "sweep { scenario: moderate, trials: 1000 }"),
];

pub(crate) const CONFIG_SPECS: &[Spec] = &[
    req("position", "position: [0, 0, 1.2] m"),
    opt("yaw", "yaw: 0 deg"),
    opt("arm", "arm: [-90, -30, -60] deg"),
];

pub(crate) const EE_SPECS: &[Spec] = &[
    req("position", "position: [1.7, 0, 1.1] m"),
    opt("pointing", "pointing: +x"),
    opt("rpy", "rpy: [0, 90, 0] deg"),
    opt("yaw", "yaw: 0 deg"),
    opt("body_position", "body_position: [1.2, 0, 1.2] m"),
];

/// What the lints need to know about a waypoint beyond the model.
#[derive(Debug, Clone)]
pub struct WaypointNote {
    pub span: ItemSpan,
    /// The `position` field's value (the body for `config`, the target for `end_effector`).
    pub position: Span,
    /// The `arm` vector's entries, when written.
    pub arm_entries: Option<Vec<Span>>,
    pub arm: Option<Span>,
    pub end_effector: bool,
}

/// What the lints need to know about a constraint.
#[derive(Debug, Clone)]
pub struct ConstraintNote {
    pub span: ItemSpan,
    /// The region, bound or distance as written.
    pub detail: Span,
}

/// A lowered mission before the lints.
#[derive(Debug, Clone)]
pub struct LoweredMission {
    pub mission: Mission,
    pub spans: MissionSpans,
    pub waypoints: Vec<WaypointNote>,
    pub constraints: Vec<ConstraintNote>,
    pub world: Rc<LoweredWorld>,
    /// Regions declared in the world and used by a constraint (by index into `world.regions`).
    pub used_regions: BTreeSet<usize>,
    /// The `sweep { … }` section, when written.
    pub sweep: Option<super::sweep::SweepSection>,
}

impl Checker<'_> {
    pub(crate) fn lower_mission(&mut self, key: ItemKey) -> Option<LoweredMission> {
        let m = key.module;
        let ast = self.ast(m);
        let s = section_of(&ast, key)?;
        let owner = owner_name(s);
        let e = self.entries(m, &s.body, &owner, header_range(s), MISSION_SPECS);
        let robot = e
            .field("robot")
            .and_then(|f| self.reference(m, f))
            .and_then(|n| self.resolve_ref(m, n, ItemKind::Robot))
            .and_then(|k| self.lower_robot(k));
        let world = e
            .field("world")
            .and_then(|f| self.reference(m, f))
            .and_then(|n| self.resolve_ref(m, n, ItemKind::World))
            .and_then(|k| self.lower_world(k));

        let mut settings_spans = SettingsSpans::default();
        let settings = self.lower_settings(m, &e, robot.as_ref().map(|r| &r.robot), &mut settings_spans);
        let sweep = self.lower_sweep(m, e.section("sweep"), &mut settings_spans);
        // End-effector waypoints keep the planner's singularity margin where the target leaves a choice
        // (the defaults when the settings have errors of their own).
        let keep = robot.as_ref().map(|r| {
            let (planner, compensation) = settings.as_ref().map_or_else(
                || (PlannerSettings::default(), CompensationSettings::default()),
                |s| (s.planner.clone(), s.compensation.clone()),
            );
            let margin = if compensation.enabled { planner.singularity_margin } else { 0.0 };
            MarginKeeper { robot: &r.robot, margin, measure: OnceCell::new() }
        });
        let waypoints = match (&robot, e.section("waypoints")) {
            (Some(r), Some(w)) => {
                let bounds = world.as_ref().map(|w| w.world.bounds);
                self.waypoints(m, w, r, keep.as_ref(), bounds.as_ref())
            }
            _ => None,
        };
        let waypoint_names: Vec<(String, Span)> = match (&waypoints, e.section("waypoints")) {
            (Some((wps, notes)), _) => {
                wps.iter().zip(notes).map(|(w, n)| (w.name.clone(), n.span.name)).collect()
            }
            _ => Vec::new(),
        };
        let constraints = match &world {
            Some(w) => {
                let armless = robot.as_deref().filter(|r| r.robot.arm.is_none());
                self.constraints(m, &e, w, &waypoint_names, waypoints.is_some(), armless)
            }
            None => None,
        };

        // Constraints or settings with errors stop the lowering, and with it the mission's lints: the
        // waypoints are still checked against the workspace and the joint limits.
        if let (Some(r), Some(w), Some((wps, notes))) = (&robot, &world, &waypoints)
            && (constraints.is_none() || settings.is_none())
        {
            let joint_spans = r.arm.as_ref().map_or(&[][..], |a| &a.joints[..]);
            let list = WaypointList { waypoints: wps, notes, complete: true };
            self.lint_waypoint_list(&list, &w.world.bounds, &r.robot, joint_spans);
        }
        let (robot, world) = (robot?, world?);
        let (waypoints, waypoint_notes) = waypoints?;
        let (constraints, constraint_notes, used_regions) = constraints?;
        let settings = settings?;
        let sweep = sweep?;
        let name = match &s.label {
            Some(Label::Name(n)) => n.text.clone(),
            _ => String::new(),
        };
        let mission = Mission {
            name,
            robot: robot.robot.clone(),
            world: world.world.clone(),
            waypoints,
            constraints,
            limits: settings.limits,
            planner: settings.planner,
            trajectory: settings.trajectory,
            simulation: settings.simulation,
            compensation: settings.compensation,
            emit: settings.emit,
        };
        let robot_spans = RobotSpans {
            robot: Some(robot.span),
            uav: Some(robot.uav.span),
            arm: robot.arm.as_ref().map(|a| a.span),
            mount: robot.arm.as_ref().map(|a| a.mount),
            dh_rows: robot.arm.as_ref().map_or_else(Vec::new, |a| a.rows.clone()),
            joints: robot.arm.as_ref().map_or_else(Vec::new, |a| a.joints.clone()),
            links: robot.arm.as_ref().map_or_else(Vec::new, |a| a.links.clone()),
            body_collision: Some(robot.uav.collision),
        };
        let spans = MissionSpans {
            mission: self.item_span(m, s),
            robot_field: e.field("robot").map(|f| self.span(m, f.range)),
            world_field: e.field("world").map(|f| self.span(m, f.range)),
            world: Some(world.span),
            bounds: Some(world.bounds),
            waypoints: waypoint_notes.iter().map(|n| n.span).collect(),
            obstacles: world.obstacles.clone(),
            constraints: constraint_notes.iter().map(|n| n.span).collect(),
            robot: robot_spans,
            settings: settings_spans,
        };
        Some(LoweredMission {
            mission,
            spans,
            waypoints: waypoint_notes,
            constraints: constraint_notes,
            world,
            used_regions,
            sweep,
        })
    }

    // ------------------------------------------------------------------------------------------

    #[allow(clippy::type_complexity)]
    fn waypoints(
        &mut self,
        m: usize,
        w: &ast::Section,
        robot: &LoweredRobot,
        keep: Option<&MarginKeeper<'_>>,
        bounds: Option<&Aabb>,
    ) -> Option<(Vec<Waypoint>, Vec<WaypointNote>)> {
        let mut out: Vec<Waypoint> = Vec::new();
        let mut notes: Vec<WaypointNote> = Vec::new();
        let mut ok = true;
        let mut seen: HashMap<&str, TextRange> = HashMap::new();
        for entry in &w.body.entries {
            let Entry::Field(f) = entry else {
                let span = self.span(m, entry.range());
                self.report(
                    Diagnostic::error(
                        &crate::codes::syntax::WRONG_ENTRY_FORM,
                        "`waypoints` holds `name: config { ... }` or `name: end_effector { ... }` entries",
                    )
                    .at(span, "not a waypoint")
                    .with_help("write e.g. `start: config { position: [0, 0, 1.2] m }`"),
                );
                ok = false;
                continue;
            };
            if let Some(first) = seen.get(f.key.text.as_str()) {
                let span = self.span(m, f.key.range);
                let first = self.span(m, *first);
                self.report(
                    Diagnostic::error(
                        &names::DUPLICATE_NAME,
                        format!("waypoint `{}` is defined twice", f.key.text),
                    )
                    .at(span, "second definition")
                    .with_label(first, "first defined here")
                    .with_help("waypoint names must be unique in a mission"),
                );
                ok = false;
                continue;
            }
            seen.insert(f.key.text.as_str(), f.key.range);
            // The previous waypoint's configuration, unless its joints are outside their limits (an
            // error of its own): then the neutral one, as for a first waypoint, so that the next
            // target is not solved on a branch the user never meant.
            let seed = match out.last() {
                Some(w) if within_joint_limits(&robot.robot, &w.config) => w.config.clone(),
                _ => neutral_config(&robot.robot),
            };
            match self.waypoint(m, f, robot, &seed, keep) {
                Some((wp, note)) => {
                    out.push(wp);
                    notes.push(note);
                }
                None => ok = false,
            }
        }

        if ok && out.len() < 2 {
            let span = self.span(m, w.keyword.range);
            self.report(
                Diagnostic::error(
                    &values::TOO_FEW_WAYPOINTS,
                    format!("a mission needs at least two waypoints, found {}", out.len()),
                )
                .at(span, "here")
                .with_help("add a goal: the planner connects consecutive waypoints"),
            );
            ok = false;
        }
        if !ok {
            // The mission is not lowered, so its lints do not run: the waypoints that did lower are
            // still checked against the workspace and the joint limits.
            if let Some(bounds) = bounds {
                let joint_spans = robot.arm.as_ref().map_or(&[][..], |a| &a.joints[..]);
                let list = WaypointList { waypoints: &out, notes: &notes, complete: false };
                self.lint_waypoint_list(&list, bounds, &robot.robot, joint_spans);
            }
            return None;
        }
        Some((out, notes))
    }

    fn waypoint(
        &mut self,
        m: usize,
        f: &ast::Field,
        robot: &LoweredRobot,
        seed: &[f64],
        keep: Option<&MarginKeeper<'_>>,
    ) -> Option<(Waypoint, WaypointNote)> {
        let span = ItemSpan { name: self.span(m, f.key.range), whole: self.span(m, f.range) };
        let (tag, o) = self.object(m, f, &[Some("config"), Some("end_effector")])?;
        let header = o.tag.as_ref().map_or(o.range, |t| t.range);
        let owner = format!("waypoint `{}`", f.key.text);
        let dof = robot.robot.arm_dof();
        if tag == 0 {
            let e = self.entries(m, &o.body, &owner, header, CONFIG_SPECS);
            let position = e.field("position").and_then(|p| self.vec3(m, p, Dim::LENGTH));
            let yaw = match e.field("yaw") {
                Some(y) => self.field_quantity(m, y, Dim::ANGLE),
                None => Some(0.0),
            };
            let (arm, arm_note) = self.waypoint_arm(m, &e, robot, header, &f.key.text)?;
            let (position, yaw) = (position?, yaw?);
            let mut config = vec![position.x, position.y, position.z, yaw];
            config.extend_from_slice(&arm);
            debug_assert_eq!(config.len(), 4 + dof);
            let note = WaypointNote {
                span,
                position: self.span(m, e.field("position")?.value.range()),
                arm_entries: arm_note.as_ref().and_then(|(_, entries)| entries.clone()),
                arm: arm_note.map(|(s, _)| s),
                end_effector: false,
            };
            return Some((Waypoint { name: f.key.text.clone(), config, ee_target: None }, note));
        }
        // An end-effector target.
        let e = self.entries(m, &o.body, &owner, header, EE_SPECS);
        if robot.robot.arm.is_none() {
            let span = self.span(m, header);
            self.report(
                Diagnostic::error(
                    &ucodes::WRONG_TYPE,
                    format!("robot `{}` has no arm, so it has no end effector", robot.robot.name),
                )
                .at(span, "end-effector waypoint")
                .with_label(robot.span.name, "this robot has no `arm`")
                .with_help("write the waypoint as `config { position: [...] m, yaw: ... }`"),
            );
            return None;
        }
        let position = e.field("position").and_then(|p| self.vec3(m, p, Dim::LENGTH));
        let (orientation, pointing) = match (e.field("rpy"), e.field("pointing")) {
            (Some(r), Some(p)) => {
                let span = self.span(m, p.range);
                let other = self.span(m, r.range);
                self.report(
                    Diagnostic::error(&names::CONFLICTING_FIELDS, "`rpy` and `pointing` both give the end effector's orientation")
                        .at(span, "second orientation")
                        .with_label(other, "first orientation")
                        .with_help("`rpy` fixes the whole orientation; `pointing` only the direction of the end effector's z axis"),
                );
                (None, None)
            }
            (Some(r), None) => {
                (self.vec3(m, r, Dim::ANGLE).map(|v| Some(rotation_from_rpy(v.x, v.y, v.z))), Some(None))
            }
            (None, Some(p)) => (Some(None), self.direction(m, p).map(Some)),
            (None, None) => (Some(None), Some(None)),
        };
        let yaw = match e.field("yaw") {
            Some(y) => self.field_quantity(m, y, Dim::ANGLE).map(Some),
            None => Some(None),
        };
        let body = match e.field("body_position") {
            Some(b) => self.vec3(m, b, Dim::LENGTH).map(Some),
            None => Some(None),
        };
        let (position, orientation, pointing, yaw, body) = (position?, orientation?, pointing?, yaw?, body?);
        let target = EeTarget { position, orientation, pointing };
        let placement_mode = match body {
            Some(p) => {
                BodyPlacement::Fixed { position: p, yaw: yaw.unwrap_or(seed.get(3).copied().unwrap_or(0.0)) }
            }
            None => BodyPlacement::Free { yaw },
        };
        let target_span = self.span(m, e.field("position")?.value.range());
        // Only a target that makes amc solve the arm leaves it a choice: a position alone keeps the
        // previous waypoint's arm and moves the body.
        let solves_arm = target.orientation.is_some() || target.pointing.is_some() || body.is_some();
        let keep = keep.filter(|_| solves_arm).and_then(MarginKeeper::get);
        let placed =
            match placement::place_end_effector(&robot.robot, &target, placement_mode, seed, keep.as_ref()) {
                Ok(p) => p,
                Err(why) => {
                    self.report(
                        Diagnostic::error(
                            &gcodes::OUT_OF_REACH,
                            format!("cannot solve waypoint `{}`: {why}", f.key.text),
                        )
                        .at(target_span, "this target"),
                    );
                    return None;
                }
            };
        if placed.position_error > EE_POSITION_TOLERANCE
            || placed.orientation_error > EE_ORIENTATION_TOLERANCE
        {
            let mut d = Diagnostic::error(
                &gcodes::OUT_OF_REACH,
                format!("the end effector cannot reach waypoint `{}`", f.key.text),
            )
            .at(
                target_span,
                format!(
                    "best reach misses by {} mm and {}°",
                    fmt_si(placed.position_error * 1e3),
                    fmt_si(placed.orientation_error.to_degrees())
                ),
            );
            if let Some(b) = e.field("body_position") {
                d = d.with_label(self.span(m, b.range), "the body is pinned here");
            }
            let help = if body.is_some() {
                "with `body_position` only the arm moves: move the body closer, or remove `body_position` so amc places the body"
            } else {
                "the arm cannot produce this orientation within its joint limits: relax `pointing`/`rpy` or change `yaw`"
            };
            self.report(d.with_help(help));
            return None;
        }
        let note =
            WaypointNote { span, position: target_span, arm_entries: None, arm: None, end_effector: true };
        Some((Waypoint { name: f.key.text.clone(), config: placed.config, ee_target: Some(target) }, note))
    }

    /// The `arm` entry of a config waypoint: its values, and (span, entry spans) when written.
    #[allow(clippy::type_complexity)]
    fn waypoint_arm(
        &mut self,
        m: usize,
        e: &Entries<'_>,
        robot: &LoweredRobot,
        header: TextRange,
        name: &str,
    ) -> Option<(Vec<f64>, Option<(Span, Option<Vec<Span>>)>)> {
        let dof = robot.robot.arm_dof();
        let Some(f) = e.field("arm") else {
            if dof == 0 {
                return Some((Vec::new(), None));
            }
            let span = self.span(m, header);
            self.report(
                Diagnostic::error(
                    &names::MISSING_FIELD,
                    format!("waypoint `{name}` is missing the field `arm`"),
                )
                .at(span, format!("needs {dof} joint values"))
                .with_help(format!(
                    "a control-space waypoint of `{}` has 4 + {dof} coordinates: add `arm: [{}] deg`",
                    robot.robot.name,
                    vec!["0"; dof].join(", ")
                )),
            );
            return None;
        };
        let ex = self.expr_of(m, &f.value, "`arm`")?;
        if dof == 0 {
            let span = self.span(m, f.range);
            self.report(
                Diagnostic::error(
                    &ucodes::WRONG_ARITY,
                    format!("robot `{}` has no arm joints", robot.robot.name),
                )
                .at(span, "no joints to set")
                .with_help(
                    "a control-space waypoint of a plain multirotor has 4 coordinates: position and yaw",
                ),
            );
            return None;
        }
        let arm = robot.robot.arm.as_ref()?;
        let dims: Vec<Dim> = arm
            .rows
            .iter()
            .filter(|r| r.joint != JointKind::Fixed)
            .map(|r| if r.joint == JointKind::Prismatic { Dim::LENGTH } else { Dim::ANGLE })
            .collect();
        let joint_names: Vec<&str> = arm.joints.iter().map(|j| j.name.as_str()).collect();
        let help = format!(
            "a control-space waypoint of `{}` has 4 + {dof} = {} coordinates (x, y, z, yaw, {}): `arm` holds the {dof} joint values",
            robot.robot.name,
            4 + dof,
            joint_names.join(", ")
        );
        let values = self.vector(m, ex, &[dof], Dims::Each(&dims), "`arm`", &help)?;
        let entries = super::value::element_ranges(ex).map(|r| r.iter().map(|x| self.span(m, *x)).collect());
        Some((values, Some((self.span(m, ex.range), entries))))
    }

    // ------------------------------------------------------------------------------------------

    #[allow(clippy::type_complexity)]
    fn constraints(
        &mut self,
        m: usize,
        e: &Entries<'_>,
        world: &LoweredWorld,
        waypoints: &[(String, Span)],
        waypoints_ok: bool,
        armless: Option<&LoweredRobot>,
    ) -> Option<(Vec<Constraint>, Vec<ConstraintNote>, BTreeSet<usize>)> {
        let mut out = Vec::new();
        let mut notes = Vec::new();
        let mut used_regions = BTreeSet::new();
        let mut seen: HashMap<&str, TextRange> = HashMap::new();
        let waypoints = &WaypointNames::new(waypoints);
        let mut ok = true;
        for entry in e.all("constraint") {
            let Entry::Constraint(c) = entry else { continue };
            if let Some(first) = seen.get(c.name.text.as_str()) {
                let span = self.span(m, c.name.range);
                let first = self.span(m, *first);
                self.report(
                    Diagnostic::error(
                        &names::DUPLICATE_NAME,
                        format!("constraint `{}` is defined twice", c.name.text),
                    )
                    .at(span, "second definition")
                    .with_label(first, "first defined here"),
                );
                ok = false;
                continue;
            }
            seen.insert(c.name.text.as_str(), c.name.range);
            if let (Some(robot), ast::ConstraintBody::Region { subject, .. }) = (armless, &c.body)
                && subject.text != "body"
            {
                let span = self.span(m, subject.range);
                self.report(
                    Diagnostic::error(
                        &ucodes::WRONG_TYPE,
                        format!(
                            "constraint `{}` is on the end effector, but robot `{}` has no arm",
                            c.name.text, robot.robot.name
                        ),
                    )
                    .at(span, "no end effector")
                    .with_label(robot.span.name, "this robot has no `arm`")
                    .with_help("constrain the `body` instead, or give the robot an arm"),
                );
                ok = false;
                // Still checked (its span and region), but not lowered.
                let _ = c.during.as_ref().filter(|_| waypoints_ok).map(|d| self.during(m, d, waypoints));
                let _ = self.constraint_kind(m, c, world, &mut used_regions);
                continue;
            }
            let span = match c.during.as_ref() {
                None => Some(None),
                Some(d) if waypoints_ok => self.during(m, d, waypoints).map(Some),
                Some(_) => None,
            };
            let kind = self.constraint_kind(m, c, world, &mut used_regions);
            match (span, kind) {
                (Some(span), Some((kind, detail))) => {
                    out.push(Constraint { name: c.name.text.clone(), span, kind });
                    notes.push(ConstraintNote {
                        span: ItemSpan { name: self.span(m, c.name.range), whole: self.span(m, c.range) },
                        detail: self.span(m, detail),
                    });
                }
                _ => ok = false,
            }
        }
        ok.then_some((out, notes, used_regions))
    }

    fn during(&mut self, m: usize, d: &ast::During, waypoints: &WaypointNames<'_>) -> Option<WaypointSpan> {
        let find = |c: &mut Self, id: &ast::Ident| -> Option<usize> {
            if let Some(i) = waypoints.index.get(id.text.as_str()) {
                return Some(*i);
            }
            let span = c.span(m, id.range);
            let mut diag =
                Diagnostic::error(&names::UNKNOWN_NAME, format!("there is no waypoint `{}`", id.text))
                    .at(span, "unknown waypoint");
            let ordered: Vec<&str> = waypoints.list.iter().map(|(n, _)| n.as_str()).collect();
            let index = waypoints
                .names
                .get_or_init(|| suggest::Index::new(ordered.iter().map(|n| n.to_string()).collect()));
            diag = match index.closest(&id.text) {
                Some(s) => diag.with_help(format!("did you mean `{s}`?")).with_suggestion(span, s),
                None => diag.with_help(format!("the waypoints are {}", suggest::some_of(&ordered))),
            };
            c.report(diag);
            None
        };
        let from = find(self, &d.from);
        let to = find(self, &d.to);
        let (from, to) = (from?, to?);
        if from >= to {
            let span = self.span(m, d.range);
            let what = if from == to { "is empty" } else { "runs backwards" };
            self.report(
                Diagnostic::error(
                    &names::BACKWARDS_SPAN,
                    format!("the span `{}..{}` {what}", d.from.text, d.to.text),
                )
                .at(span, "span")
                .with_help(if from == to {
                    "a span needs two different waypoints: the constraint holds on the path between them"
                        .to_string()
                } else {
                    format!(
                        "write `during {}..{}`: spans follow the order of `waypoints`",
                        d.to.text, d.from.text
                    )
                }),
            );
            return None;
        }
        Some(WaypointSpan { from: WaypointId(from), to: WaypointId(to) })
    }

    #[allow(clippy::type_complexity)]
    fn constraint_kind(
        &mut self,
        m: usize,
        c: &ast::ConstraintDecl,
        world: &LoweredWorld,
        used_regions: &mut BTreeSet<usize>,
    ) -> Option<(ConstraintKind, TextRange)> {
        match &c.body {
            ast::ConstraintBody::Region { subject, relation, region, .. } => {
                let subject = if subject.text == "body" { Subject::Body } else { Subject::EndEffector };
                let r = self.region(m, region, world, used_regions)?;
                let kind = if relation.text == "inside" {
                    ConstraintKind::Inside { subject, region: r }
                } else {
                    ConstraintKind::Outside { subject, region: r }
                };
                Some((kind, region.range))
            }
            ast::ConstraintBody::Height { comparison, bound, .. } => {
                let kind = match comparison {
                    Comparison::AtMost => ConstraintKind::BodyHeight {
                        min: None,
                        max: Some(self.quantity(m, bound, Dim::LENGTH, "a height bound")?),
                    },
                    Comparison::AtLeast => ConstraintKind::BodyHeight {
                        min: Some(self.quantity(m, bound, Dim::LENGTH, "a height bound")?),
                        max: None,
                    },
                    Comparison::Within => {
                        let v = self.vector(
                            m,
                            bound,
                            &[2],
                            Dims::All(Dim::LENGTH),
                            "a height band",
                            "write `[lowest, highest] m`",
                        )?;
                        if v[0] >= v[1] {
                            let span = self.span(m, bound.range);
                            self.report(
                                Diagnostic::error(&values::INVERTED_RANGE, "the height band is empty")
                                    .at(span, "lowest is not below highest")
                                    .with_help("write `body height in [lowest, highest] m`"),
                            );
                            return None;
                        }
                        ConstraintKind::BodyHeight { min: Some(v[0]), max: Some(v[1]) }
                    }
                };
                Some((kind, bound.range))
            }
            ast::ConstraintBody::Clearance { min, .. } => {
                let d = self.quantity(m, min, Dim::LENGTH, "a clearance")?;
                let d = self.require_positive(m, min.range, d, true, "a clearance")?;
                Some((ConstraintKind::Clearance { min_distance: d }, min.range))
            }
        }
    }

    /// Resolves `name` or `tube.bore` in the world.
    fn region(
        &mut self,
        m: usize,
        path: &ast::Path,
        world: &LoweredWorld,
        used: &mut BTreeSet<usize>,
    ) -> Option<Region> {
        let span = self.span(m, path.range);
        let segments: Vec<&str> = path.segments.iter().map(|s| s.text.as_str()).collect();
        if segments.first().is_some_and(|first| world.broken.contains(*first)) {
            // Left out of the world for its own errors, reported already.
            return None;
        }
        let unknown = |c: &mut Self, message: String, label: &str| {
            let dotted = path.dotted();
            let candidates = world.region_names();
            let mut d = Diagnostic::error(&names::UNKNOWN_REGION, message).at(span, label.to_string());
            d = match candidates.closest(&dotted) {
                Some(s) => d.with_help(format!("did you mean `{s}`?")).with_suggestion(span, s),
                None if candidates.is_empty() => d.with_help(format!(
                    "world `{}` has no regions: declare one with `region NAME: box {{ ... }}`, or use a tube's `.bore`",
                    world.world.name
                )),
                None => d.with_help(format!("the regions of world `{}` are {}", world.world.name, suggest::some_of(&candidates.names()))),
            };
            c.report(d);
        };
        match segments.as_slice() {
            [name] => {
                if let Some(i) = world.region_index(name) {
                    used.insert(i);
                    return world.regions.get(i).map(|r| r.region.clone());
                }
                if let Some((_, o)) = world.obstacle(name) {
                    let hint = if matches!(o.shape, Shape::Tube { .. }) {
                        format!("`{name}` is an obstacle; its free inside is the region `{name}.bore`")
                    } else {
                        format!("`{name}` is an obstacle, not a region")
                    };
                    unknown(self, hint, "an obstacle");
                    return None;
                }
                unknown(
                    self,
                    format!("world `{}` has no region `{name}`", world.world.name),
                    "unknown region",
                );
                None
            }
            [name, "bore"] => match world.obstacle(name) {
                Some((_, o)) => match o.shape {
                    Shape::Tube { inner_radius, half_height, .. } => Some(Region {
                        name: format!("{name}.bore"),
                        pose: o.pose,
                        shape: Shape::Cylinder { radius: inner_radius, half_height },
                    }),
                    _ => {
                        unknown(
                            self,
                            format!("`{name}` is not a tube, so it has no bore"),
                            "only tubes have a `.bore`",
                        );
                        None
                    }
                },
                None => {
                    unknown(
                        self,
                        format!("world `{}` has no obstacle `{name}`", world.world.name),
                        "unknown obstacle",
                    );
                    None
                }
            },
            _ => {
                unknown(self, format!("`{}` is not a region", path.dotted()), "unknown region");
                None
            }
        }
    }
}

/// The mission's waypoint names: by name, and prepared for suggestions on the first unknown one.
struct WaypointNames<'w> {
    list: &'w [(String, Span)],
    index: HashMap<&'w str, usize>,
    names: OnceCell<suggest::Index>,
}

impl<'w> WaypointNames<'w> {
    fn new(list: &'w [(String, Span)]) -> WaypointNames<'w> {
        // The first of a repeated name (reported as a duplicate) is the one spans refer to.
        let mut index = HashMap::new();
        for (i, (n, _)) in list.iter().enumerate() {
            index.entry(n.as_str()).or_insert(i);
        }
        WaypointNames { list, index, names: OnceCell::new() }
    }
}

/// Whether every joint of `config` is inside its position limits.
fn within_joint_limits(robot: &amc_runtime::base::model::Robot, config: &[f64]) -> bool {
    robot.arm.as_ref().is_none_or(|arm| {
        config.iter().skip(4).zip(&arm.joints).all(|(v, l)| *v >= l.position[0] && *v <= l.position[1])
    })
}

/// The seed of a first end-effector waypoint: body at the origin, yaw 0, every joint at the middle of
/// its range.
pub fn neutral_config(robot: &amc_runtime::base::model::Robot) -> Vec<f64> {
    let mut q = vec![0.0; 4];
    if let Some(arm) = &robot.arm {
        q.extend(arm.joints.iter().map(|j| 0.5 * (j.position[0] + j.position[1])));
    }
    q
}

/// The singularity margin end-effector waypoints keep (0: none), with its dexterity measure built on
/// first use: only a target that makes amc solve the arm needs it.
struct MarginKeeper<'r> {
    robot: &'r amc_runtime::base::model::Robot,
    margin: f64,
    measure: OnceCell<Option<(Dexterity, f64)>>,
}

impl MarginKeeper<'_> {
    fn get(&self) -> Option<KeepDexterity<'_>> {
        if self.margin <= 0.0 {
            return None;
        }
        let measure = self.measure.get_or_init(|| {
            let dexterity = Dexterity::of_robot_alone(self.robot)?;
            let min_sigma = self.margin * dexterity.best();
            Some((dexterity, min_sigma))
        });
        measure.as_ref().map(|(dexterity, min_sigma)| KeepDexterity { dexterity, min_sigma: *min_sigma })
    }
}
