//! Which entries a section or object accepts: unknown, misplaced, duplicate and missing entries.
//!
//! Each lowering function describes its block with a list of [`Spec`]s and calls
//! [`Checker::entries`], which reports every entry that does not fit (with a "did you mean") and returns
//! the entries by name for the typed readers in [`super::read`].

use amc_grammar::ast::{self, Entry, TextRange};
use amc_runtime::base::model::Setting;

use super::Checker;
use crate::codes::{names, syntax};
use crate::diagnostics::Diagnostic;
use crate::suggest;

/// The form an entry must have.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Form {
    /// `name: value`
    Field,
    /// `name label? { ... }`
    Section,
    /// `name label: value` (obstacles, regions)
    Named,
    /// `| ... |`
    Row,
    /// `constraint name: ...`
    Constraint,
}

impl Form {
    fn describe(self) -> &'static str {
        match self {
            Form::Field => "a field (`name: value`)",
            Form::Section => "a section (`name { ... }`)",
            Form::Named => "a named entry (`obstacle name: shape { ... }`)",
            Form::Row => "a table row",
            Form::Constraint => "a constraint",
        }
    }
}

/// One entry a block accepts.
#[derive(Debug, Clone, Copy)]
pub struct Spec {
    pub name: &'static str,
    pub form: Form,
    pub required: bool,
    /// May appear more than once (joints, links, obstacles, rows, constraints).
    pub repeated: bool,
    /// How the entry is written, for help texts (`mass: 3.42 kg`).
    pub example: &'static str,
    /// The runtime's key of a settings entry (its name is that key's spelling, [`crate::keys`]).
    pub setting: Option<Setting>,
}

/// A required field.
pub const fn req(name: &'static str, example: &'static str) -> Spec {
    Spec { name, form: Form::Field, required: true, repeated: false, example, setting: None }
}

/// An optional field.
pub const fn opt(name: &'static str, example: &'static str) -> Spec {
    Spec { name, form: Form::Field, required: false, repeated: false, example, setting: None }
}

/// An optional section.
pub const fn sec(name: &'static str, example: &'static str) -> Spec {
    Spec { name, form: Form::Section, required: false, repeated: false, example, setting: None }
}

/// A required section.
pub const fn req_sec(name: &'static str, example: &'static str) -> Spec {
    Spec { name, form: Form::Section, required: true, repeated: false, example, setting: None }
}

/// An optional settings field, named by its key.
pub const fn setting(key: Setting, example: &'static str) -> Spec {
    Spec { setting: Some(key), ..opt(crate::keys::field_name(key), example) }
}

/// An optional settings section inside a settings section (`simulate { gains { … } }`), named by its key.
pub const fn setting_sec(key: Setting, example: &'static str) -> Spec {
    Spec { setting: Some(key), ..sec(crate::keys::field_name(key), example) }
}

/// A repeated entry of the given form.
pub const fn many(name: &'static str, form: Form, example: &'static str) -> Spec {
    Spec { name, form, required: false, repeated: true, example, setting: None }
}

/// The keywords that start a top-level item.
pub const ITEM_KEYWORDS: &[&str] = &["use", "const", "uav", "arm", "robot", "world", "mission"];

/// The specs of the block reached by `path` from the top level: section keywords, and for an object
/// value its tag (`["world", "box"]` for an obstacle's shape, `["mission", "waypoints", "config"]`,
/// `["mission", "simulate", "gains"]`). The same lists the checker checks the blocks against, for
/// editors (`amc lsp`'s completion); `None` for a block with no fixed entries.
pub fn specs_at(path: &[&str]) -> Option<&'static [Spec]> {
    use super::{mission as mi, robot as ro, settings as se, sweep as sw, world as wo};
    Some(match path {
        ["uav"] => ro::UAV_SPECS,
        ["uav", "rotors"] => ro::ROTOR_SPECS,
        ["arm"] => ro::ARM_SPECS,
        ["arm", "joint"] => ro::JOINT_SPECS,
        ["arm", "link"] => ro::LINK_SPECS,
        ["robot"] => ro::ROBOT_SPECS,
        ["world"] => wo::WORLD_SPECS,
        ["world", "box"] => wo::BOX_SPECS,
        ["world", "sphere"] => wo::SPHERE_SPECS,
        ["world", "cylinder"] => wo::CYLINDER_SPECS,
        ["world", "tube"] => wo::TUBE_SPECS,
        ["world", "mesh"] => wo::MESH_SPECS,
        ["mission"] => mi::MISSION_SPECS,
        ["mission", "waypoints", "config"] => mi::CONFIG_SPECS,
        ["mission", "waypoints", "end_effector"] => mi::EE_SPECS,
        ["mission", "limits"] => se::LIMIT_SPECS,
        ["mission", "plan"] => se::PLAN_SPECS,
        ["mission", "trajectory"] => se::TRAJECTORY_SPECS,
        ["mission", "simulate"] => se::SIMULATE_SPECS,
        ["mission", "simulate", "gains"] => se::GAIN_SPECS,
        ["mission", "simulate", "disturbances"] => se::DISTURBANCE_SPECS,
        ["mission", "compensate"] => se::COMPENSATE_SPECS,
        ["mission", "emit"] => se::EMIT_SPECS,
        ["mission", "sweep"] => sw::SWEEP_SPECS,
        ["mission", "sweep", "plant"] => sw::PLANT_SPECS,
        ["mission", "sweep", "wind"] => sw::WIND_SPECS,
        ["mission", "sweep", "control"] => sw::CONTROL_SPECS,
        ["mission", "sweep", "servos"] => sw::SERVO_SPECS,
        ["mission", "sweep", "estimation"] => sw::ESTIMATION_SPECS,
        ["mission", "sweep", "require"] => sw::REQUIRE_SPECS,
        _ => return None,
    })
}

/// The entries of a block that fit its specs, by name (first occurrence for repeated ones: use
/// [`Entries::all`]).
#[derive(Debug, Default)]
pub struct Entries<'a> {
    items: Vec<(&'static str, &'a Entry)>,
}

impl<'a> Entries<'a> {
    /// The field `name`, if present.
    pub fn field(&self, name: &str) -> Option<&'a ast::Field> {
        self.items.iter().find_map(|(n, e)| match e {
            Entry::Field(f) if *n == name => Some(f),
            _ => None,
        })
    }

    /// The settings field `key`, if present.
    pub fn setting(&self, key: Setting) -> Option<&'a ast::Field> {
        self.field(crate::keys::field_name(key))
    }

    /// The section `name`, if present.
    pub fn section(&self, name: &str) -> Option<&'a ast::Section> {
        self.items.iter().find_map(|(n, e)| match e {
            Entry::Section(s) if *n == name => Some(s),
            _ => None,
        })
    }

    /// Every accepted entry called `name`, in order.
    pub fn all(&self, name: &str) -> Vec<&'a Entry> {
        self.items.iter().filter(|(n, _)| *n == name).map(|(_, e)| *e).collect()
    }
}

/// The name and form of an entry as written.
fn entry_key(e: &Entry) -> (&str, Form, TextRange) {
    match e {
        Entry::Field(f) => (f.key.text.as_str(), Form::Field, f.key.range),
        Entry::Section(s) => (s.keyword.text.as_str(), Form::Section, s.keyword.range),
        Entry::Named(n) => (n.keyword.text.as_str(), Form::Named, n.keyword.range),
        Entry::Row(r) => ("|", Form::Row, r.range),
        Entry::Constraint(c) => ("constraint", Form::Constraint, c.range),
    }
}

impl Checker<'_> {
    /// Checks the entries of `block` (in module `m`) against `specs`. `owner` names the block in
    /// messages ("`uav asctec_neo`") and `owner_range` is where missing entries are reported.
    pub(crate) fn entries<'a>(
        &mut self,
        m: usize,
        block: &'a ast::Block,
        owner: &str,
        owner_range: TextRange,
        specs: &[Spec],
    ) -> Entries<'a> {
        let mut out = Entries::default();
        // Names suggested for misspelt entries: not reported again as missing.
        let mut suggested: Vec<&str> = Vec::new();
        for e in &block.entries {
            let (name, form, range) = entry_key(e);
            let span = self.span(m, range);
            let Some(spec) = specs.iter().find(|s| s.name == name) else {
                let mut fix = None;
                let candidates: Vec<&str> = specs.iter().map(|s| s.name).collect();
                let (code, message, help) = match form {
                    Form::Row => (
                        &syntax::WRONG_ENTRY_FORM,
                        format!("a table row is not allowed in {owner}"),
                        "table rows belong in a `dh standard { ... }` section".to_string(),
                    ),
                    Form::Constraint => (
                        &syntax::WRONG_ENTRY_FORM,
                        format!("a constraint is not allowed in {owner}"),
                        "constraints belong in the `mission` section".to_string(),
                    ),
                    _ => {
                        if let Some(c) = suggest::closest(name, candidates.iter().copied()) {
                            suggested.push(c);
                            fix = Some(c);
                        }
                        let help =
                            suggest::did_you_mean(name, candidates.iter().copied()).unwrap_or_else(|| {
                                let all: Vec<&str> = specs.iter().map(|s| s.name).collect();
                                if all.is_empty() {
                                    format!("{owner} takes no entries")
                                } else {
                                    format!("{owner} accepts {}", suggest::one_of(&all))
                                }
                            });
                        (&names::UNKNOWN_FIELD, format!("{owner} has no entry `{name}`"), help)
                    }
                };
                let mut d = Diagnostic::error(code, message).at(span, "unknown here").with_help(help);
                if let Some(c) = fix {
                    d = d.with_suggestion(span, c);
                }
                self.report(d);
                continue;
            };
            if spec.form != form {
                // Reported here: not reported again as missing.
                suggested.push(spec.name);
                self.report(
                    Diagnostic::error(
                        &syntax::WRONG_ENTRY_FORM,
                        format!("`{name}` is {}, not {}", spec.form.describe(), form.describe()),
                    )
                    .at(self.span(m, e.range()), "written in the wrong form")
                    .with_help(format!("write it as `{}`", spec.example)),
                );
                continue;
            }
            if !spec.repeated
                && let Some((_, first)) = out.items.iter().find(|(n, _)| *n == name)
            {
                let first = self.span(m, first.range());
                self.report(
                    Diagnostic::error(&names::DUPLICATE_FIELD, format!("`{name}` is given twice in {owner}"))
                        .at(self.span(m, e.range()), "second occurrence")
                        .with_label(first, "first given here")
                        .with_help("delete one of them"),
                );
                continue;
            }
            out.items.push((spec.name, e));
        }
        for spec in specs.iter().filter(|s| s.required && !suggested.contains(&s.name)) {
            if !out.items.iter().any(|(n, _)| *n == spec.name) {
                let span = self.span(m, owner_range);
                let what = if spec.form == Form::Section { "section" } else { "field" };
                self.report(
                    Diagnostic::error(
                        &names::MISSING_FIELD,
                        format!("{owner} is missing the {what} `{}`", spec.name),
                    )
                    .at(span, format!("needs `{}`", spec.name))
                    .with_help(format!("add `{}`", spec.example)),
                );
            }
        }
        out
    }
}
