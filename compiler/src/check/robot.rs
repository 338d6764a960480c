//! Lowering of `uav`, `arm` and `robot` declarations into [`amc_runtime::base::model::Robot`].
//!
//! Language → model: masses in kg, inertias as 3×3 matrices in kg·m² (3 entries: principal moments;
//! 6 entries: `[ixx, iyy, izz, ixy, ixz, iyz]`, the tensor's entries as in URDF), the mount as
//! `T_B_L0`, the DH table row by row (θ offset, d, α, a in rad and m), one [`JointLimits`] per actuated
//! row, one [`Link`] per row.

use std::collections::HashMap;
use std::rc::Rc;

use amc_grammar::ast::{self, Cell, Entry, Item, Label, TextRange};
use amc_runtime::base::math::{Iso3, Mat3, Translation3, UnitQuat, Vec3, rotation_from_rpy};
use amc_runtime::base::model::{
    Arm, BodyShape, DhConvention, DhRow, JointKind, JointLimits, Link, Robot, RotorConfig, RotorFrame,
    Rotors, Spin, Uav,
};

use super::read::{Dims, fmt_si};
use super::schema::{Form, many, opt, req, req_sec};
use super::units::Dim;
use super::{Checker, ItemKey, ItemKind};
use crate::codes::{names, units as ucodes, values};
use crate::diagnostics::{Diagnostic, Span};
use crate::spans::ItemSpan;
use crate::suggest;

/// A lowered uav and the spans of its parts.
#[derive(Debug, Clone)]
pub struct LoweredUav {
    pub uav: Uav,
    pub span: ItemSpan,
    pub collision: Span,
    /// The `max_thrust` field.
    pub max_thrust: Span,
    /// The `spin` field, or `layout` when spins are the default.
    pub spin: Span,
}

/// A lowered arm and the spans of its parts.
#[derive(Debug, Clone)]
pub struct LoweredArm {
    pub arm: Arm,
    pub span: ItemSpan,
    pub mount: Span,
    pub rows: Vec<Span>,
    pub joints: Vec<ItemSpan>,
    pub links: Vec<ItemSpan>,
}

/// A lowered robot.
#[derive(Debug, Clone)]
pub struct LoweredRobot {
    pub robot: Robot,
    pub span: ItemSpan,
    pub uav: Rc<LoweredUav>,
    pub arm: Option<Rc<LoweredArm>>,
}

/// Memo of lowered items (each is lowered once, so its problems are reported once).
#[derive(Debug, Default)]
pub struct LoweredItems {
    pub uavs: HashMap<ItemKey, Option<Rc<LoweredUav>>>,
    pub arms: HashMap<ItemKey, Option<Rc<LoweredArm>>>,
    pub robots: HashMap<ItemKey, Option<Rc<LoweredRobot>>>,
    pub worlds: HashMap<ItemKey, Option<Rc<super::world::LoweredWorld>>>,
}

pub(crate) const UAV_SPECS: &[super::schema::Spec] = &[
    req("mass", "mass: 3.42 kg"),
    req("inertia", "inertia: [0.035, 0.046, 0.078] kg*m^2"),
    req("collision", "collision: cylinder { radius: 43 cm, length: 10 cm }"),
    req_sec("rotors", "rotors { layout: hexa_x, arm_length: 29 cm, ... }"),
];

pub(crate) const ROTOR_SPECS: &[super::schema::Spec] = &[
    req("layout", "layout: hexa_x"),
    req("arm_length", "arm_length: 28.95 cm"),
    opt("spin", "spin: [ccw, cw, ccw, cw, ccw, cw]"),
    req("thrust_coefficient", "thrust_coefficient: 1.269e-5 N*s^2/rad^2"),
    req("moment_coefficient", "moment_coefficient: 2.126e-7 N*m*s^2/rad^2"),
    req("max_thrust", "max_thrust: 13.9 N"),
];

pub(crate) const ARM_SPECS: &[super::schema::Spec] = &[
    req("mount", "mount: { position: [0.1, 0, 0.07] m, rpy: [0, 90, 0] deg }"),
    req_sec("dh", "dh standard { | theta | d | alpha | a | revolute q1 | }"),
    many(
        "joint",
        Form::Section,
        "joint q1 { position: [-90, 90] deg, velocity: 180 deg/s, acceleration: 360 deg/s^2, torque: 4 N*m }",
    ),
    many(
        "link",
        Form::Section,
        "link 1 { mass: 140 g, com: [0, 0, 0] m, inertia: [2e-5, 2e-4, 2e-4] kg*m^2, radius: 1.5 cm }",
    ),
];

pub(crate) const JOINT_SPECS: &[super::schema::Spec] = &[
    req("position", "position: [-90, 90] deg"),
    req("velocity", "velocity: 180 deg/s"),
    req("acceleration", "acceleration: 360 deg/s^2"),
    req("torque", "torque: 4.1 N*m"),
];

pub(crate) const LINK_SPECS: &[super::schema::Spec] = &[
    req("mass", "mass: 140 g"),
    opt("com", "com: [0, 0, 0] m"),
    req("inertia", "inertia: [2e-5, 2.4e-4, 2.4e-4] kg*m^2"),
    req("radius", "radius: 1.5 cm"),
];

pub(crate) const ROBOT_SPECS: &[super::schema::Spec] =
    &[req("uav", "uav: asctec_neo"), opt("arm", "arm: paper_arm_3dof")];

const ROTOR_LAYOUTS: &[&str] = &["quad_plus", "quad_x", "hexa_plus", "hexa_x", "octo_plus", "octo_x"];

/// The section of a top-level item.
pub(crate) fn section_of(ast: &ast::Module, key: ItemKey) -> Option<&ast::Section> {
    match ast.items.get(key.item) {
        Some(Item::Section(s)) => Some(s),
        _ => None,
    }
}

/// `keyword name` as written, for messages: "`uav asctec_neo`".
pub(crate) fn owner_name(s: &ast::Section) -> String {
    match &s.label {
        Some(Label::Name(n)) => format!("`{} {}`", s.keyword.text, n.text),
        Some(Label::Index { range: _, value }) => {
            format!("`{} {}`", s.keyword.text, value.map_or("?".to_string(), |v| v.to_string()))
        }
        None => format!("`{}`", s.keyword.text),
    }
}

/// The range of `keyword label`.
pub(crate) fn header_range(s: &ast::Section) -> TextRange {
    s.label.as_ref().map_or(s.keyword.range, |l| s.keyword.range.cover(l.range()))
}

/// Rotation whose local z axis is `axis` (unit): the shortest rotation from +z, or a half turn about x
/// for `-z`.
pub(crate) fn rotation_from_axis(axis: &Vec3) -> UnitQuat {
    UnitQuat::rotation_between(&Vec3::z(), axis)
        .unwrap_or_else(|| UnitQuat::from_axis_angle(&Vec3::x_axis(), std::f64::consts::PI))
}

impl Checker<'_> {
    pub(crate) fn item_span(&self, m: usize, s: &ast::Section) -> ItemSpan {
        let name = match &s.label {
            Some(l) => l.range(),
            None => s.keyword.range,
        };
        ItemSpan { name: self.span(m, name), whole: self.span(m, s.range) }
    }

    /// Resolves a reference to an item of `kind`, reporting unknown names and wrong kinds.
    pub(crate) fn resolve_ref(&mut self, m: usize, name: &ast::Ident, kind: ItemKind) -> Option<ItemKey> {
        let span = self.span(m, name.range);
        match self.lookup(m, &name.text) {
            Some(key) if self.item_kind(key) == Some(kind) => Some(key),
            Some(key) => {
                let found = self.item_kind_name(key);
                let mut d = Diagnostic::error(
                    &names::WRONG_KIND_OF_ITEM,
                    format!("`{}` is {found}, expected {}", name.text, kind.noun()),
                )
                .at(span, format!("this is {found}"));
                if let Some(def) = self.decl(key).map(|d| self.span(key.module, d.name_range)) {
                    d = d.with_label(def, "defined here");
                }
                let candidates = self.names_of_kind(m, kind);
                d = match candidates.names().as_slice() {
                    [] => d.with_help(format!(
                        "declare {} with `{} NAME {{ ... }}`",
                        kind.noun(),
                        kind.keyword()
                    )),
                    list => d.with_help(format!("{} in scope: {}", kind.keyword(), suggest::some_of(list))),
                };
                self.report(d);
                None
            }
            None if self.is_broken_name(&name.text) => None,
            None => {
                let candidates = self.names_of_kind(m, kind);
                let mut d = Diagnostic::error(
                    &names::UNKNOWN_NAME,
                    format!("unknown {} `{}`", kind.keyword(), name.text),
                )
                .at(span, "not defined here");
                let hint = self.import_hint(m, &name.text);
                d = match candidates.closest(&name.text) {
                    _ if hint.is_some() => d.with_help(hint.unwrap_or_default()),
                    Some(s) => d.with_help(format!("did you mean `{s}`?")).with_suggestion(span, s),
                    None if candidates.is_empty() => d.with_help(format!(
                        "no {} is in scope: declare one or import it (e.g. `use stdlib::neo_arm3`)",
                        kind.keyword()
                    )),
                    None => d.with_help(format!(
                        "{} in scope: {}",
                        kind.keyword(),
                        suggest::some_of(&candidates.names())
                    )),
                };
                self.report(d);
                None
            }
        }
    }

    /// An inertia tensor (3 principal moments or 6 tensor entries), physically valid.
    pub(crate) fn inertia(&mut self, m: usize, f: &ast::Field, allow_zero: bool) -> Option<Mat3> {
        let e = self.expr_of(m, &f.value, "`inertia`")?;
        let v = self.vector(
            m,
            e,
            &[3, 6],
            Dims::All(Dim::INERTIA),
            "`inertia`",
            "write the principal moments `[ixx, iyy, izz] kg*m^2`, or `[ixx, iyy, izz, ixy, ixz, iyz] kg*m^2`",
        )?;
        let (ixy, ixz, iyz) = if v.len() == 6 { (v[3], v[4], v[5]) } else { (0.0, 0.0, 0.0) };
        let tensor = Mat3::new(v[0], ixy, ixz, ixy, v[1], iyz, ixz, iyz, v[2]);
        let eig = tensor.symmetric_eigen().eigenvalues;
        let scale = eig.iter().fold(0.0f64, |a, b| a.max(b.abs())).max(1e-300);
        let tol = 1e-9 * scale;
        let span = self.span(m, e.range);
        let min = eig.iter().copied().fold(f64::INFINITY, f64::min);
        let bad_sign = if allow_zero { min < -tol } else { min <= tol };
        if bad_sign {
            let want = if allow_zero { "positive semi-definite" } else { "positive definite" };
            let (factor, unit) = self.inertia_unit(m, e).unwrap_or_else(|| (1.0, "kg*m^2".to_string()));
            self.report(
                Diagnostic::error(&values::INVALID_INERTIA, format!("this inertia is not {want}"))
                    .at(span, format!("smallest principal moment {} {unit}", fmt_si(min / factor)))
                    .with_help(
                        "principal moments of a rigid body are positive (a point mass may have all zero)",
                    ),
            );
            return None;
        }
        // The principal moments of every rigid body obey the triangle inequality: in principal axes
        // I_yy + I_zz − I_xx = 2 ∫ x² dm ≥ 0, and so for each. Values that break it are no body, so an
        // error (MuJoCo, for one, refuses them: "inertia must satisfy A + B >= C").
        let (a, b, c) = (eig[0], eig[1], eig[2]);
        if a + b < c - tol || a + c < b - tol || b + c < a - tol {
            let (factor, unit) = self.inertia_unit(m, e).unwrap_or_else(|| (1.0, "kg*m^2".to_string()));
            let show = |x: f64| fmt_si(x / factor);
            let bound = if v.len() == 3 {
                // Principal moments as written: the largest one is the one above the sum of the others.
                let names = ["ixx", "iyy", "izz"];
                let k = if v[0] >= v[1] && v[0] >= v[2] {
                    0
                } else if v[1] >= v[2] {
                    1
                } else {
                    2
                };
                let (i, j) = ((k + 1) % 3, (k + 2) % 3);
                let (i, j) = (i.min(j), i.max(j));
                format!("{} must be ≤ {} + {} = {} {unit}", names[k], names[i], names[j], show(v[i] + v[j]))
            } else {
                format!(
                    "the largest principal moment ({} {unit}) must be ≤ the sum of the other two = {} {unit}",
                    show(c.max(a).max(b)),
                    show(a + b + c - c.max(a).max(b))
                )
            };
            self.report(
                Diagnostic::error(&values::INVALID_INERTIA, "this inertia violates the triangle inequality")
                    .at(span, format!("principal moments {}, {}, {} {unit}", show(a), show(b), show(c)))
                    .with_help(format!(
                        "{bound}: no rigid body has these moments (each is at most the sum of the other two)"
                    )),
            );
            return None;
        }
        Some(tensor)
    }

    /// The unit written after an inertia vector (`[…] g*cm^2`): its SI factor and text, so messages
    /// quote values as the user wrote them; `None` when there is no single trailing inertia unit.
    fn inertia_unit(&mut self, m: usize, e: &ast::Expr) -> Option<(f64, String)> {
        fn unit_of(e: &ast::Expr) -> Option<&ast::UnitExpr> {
            match &e.kind {
                ast::ExprKind::Product { rest, .. } => match rest.last() {
                    Some(ast::ProductStep::Unit(u)) => Some(u),
                    _ => None,
                },
                ast::ExprKind::Signed { operand, .. } => unit_of(operand),
                _ => None,
            }
        }
        let u = unit_of(e)?;
        let (factor, dim) = self.eval_unit(m, u)?;
        (dim == Dim::INERTIA && factor > 0.0).then(|| (factor, self.text(m, u.range)))
    }

    /// A `T_parent_local` pose from `position` (or `center`) and `rpy` or `axis`.
    pub(crate) fn pose(
        &mut self,
        m: usize,
        entries: &super::schema::Entries<'_>,
        position_key: &str,
    ) -> Option<Iso3> {
        let position = match entries.field(position_key) {
            Some(f) => self.vec3(m, f, Dim::LENGTH),
            None => Some(Vec3::zeros()),
        };
        let rotation = self.orientation(m, entries, "axis")?;
        Some(Iso3::from_parts(Translation3::from(position?), rotation.unwrap_or_else(UnitQuat::identity)))
    }

    /// `rpy: [r, p, y] deg` or `<axis_key>: +x` (not both), `None` when neither is given.
    pub(crate) fn orientation(
        &mut self,
        m: usize,
        entries: &super::schema::Entries<'_>,
        axis_key: &str,
    ) -> Option<Option<UnitQuat>> {
        let rpy = entries.field("rpy");
        let axis = entries.field(axis_key);
        if let (Some(r), Some(a)) = (rpy, axis) {
            let span = self.span(m, a.range);
            let other = self.span(m, r.range);
            self.report(
                Diagnostic::error(
                    &names::CONFLICTING_FIELDS,
                    format!("`rpy` and `{axis_key}` both give the orientation"),
                )
                .at(span, "second orientation")
                .with_label(other, "first orientation")
                .with_help("keep one of them"),
            );
            return None;
        }
        if let Some(r) = rpy {
            let v = self.vec3(m, r, Dim::ANGLE)?;
            return Some(Some(rotation_from_rpy(v.x, v.y, v.z)));
        }
        if let Some(a) = axis {
            let d = self.direction(m, a)?;
            return Some(Some(rotation_from_axis(&d)));
        }
        Some(None)
    }

    // ------------------------------------------------------------------------------------------

    pub(crate) fn lower_uav(&mut self, key: ItemKey) -> Option<Rc<LoweredUav>> {
        if let Some(done) = self.lowered.uavs.get(&key) {
            return done.clone();
        }
        self.lowered.uavs.insert(key, None);
        let m = key.module;
        let ast = self.ast(m);
        let s = section_of(&ast, key)?;
        let owner = owner_name(s);
        let errors_before = self.error_count();
        let e = self.entries(m, &s.body, &owner, header_range(s), UAV_SPECS);
        // A bad mass or inertia is reported; checking goes on with 1 kg or 0.01 kg·m² in its place.
        let mass = e.field("mass").and_then(|f| self.positive_or(m, f, Dim::MASS, 1.0));
        let mass = self.or_placeholder(errors_before, mass, 1.0);
        let inertia = e.field("inertia").and_then(|f| self.inertia(m, f, false));
        let inertia = self.or_placeholder(errors_before, inertia, Mat3::identity() * 0.01);
        // A bad collision shape: a 1 mm ball in its place, which can hide a waypoint's collision
        // warning, never add one.
        let collision = e.field("collision").and_then(|f| self.body_shape(m, f));
        let collision = self.or_placeholder(errors_before, collision, BodyShape::Sphere { radius: 1e-3 });
        let rotors = e.section("rotors").and_then(|r| self.rotors(m, r));
        let rotor_field = |c: &Self, name: &str| -> Span {
            let r = e.section("rotors");
            let f = r.and_then(|r| {
                r.body.entries.iter().find_map(|x| match x {
                    Entry::Field(f) if f.key.text == name => Some(f.range),
                    _ => None,
                })
            });
            c.span(m, f.or(r.map(|r| r.keyword.range)).unwrap_or(s.keyword.range))
        };
        let max_thrust_span = rotor_field(self, "max_thrust");
        let has_spin = e.section("rotors").is_some_and(|r| {
            r.body.entries.iter().any(|x| matches!(x, Entry::Field(f) if f.key.text == "spin"))
        });
        let spin_span = rotor_field(self, if has_spin { "spin" } else { "layout" });
        let collision_span = e.field("collision").map_or(s.keyword.range, |f| f.range);
        let out = Rc::new(LoweredUav {
            uav: Uav { mass: mass?, inertia: inertia?, rotors: rotors?, collision: collision? },
            span: self.item_span(m, s),
            collision: self.span(m, collision_span),
            max_thrust: max_thrust_span,
            spin: spin_span,
        });
        if self.error_count() == errors_before {
            self.check_collision_covers_rotors(m, s, &out.uav);
        }
        self.lowered.uavs.insert(key, Some(Rc::clone(&out)));
        Some(out)
    }

    fn body_shape(&mut self, m: usize, f: &ast::Field) -> Option<BodyShape> {
        let (tag, o) = self.object(m, f, &[Some("sphere"), Some("box"), Some("cylinder")])?;
        let owner = format!("`{}`", o.tag.as_ref().map_or("collision", |t| t.text.as_str()));
        let header = o.tag.as_ref().map_or(o.range, |t| t.range);
        match tag {
            0 => {
                let e = self.entries(m, &o.body, &owner, header, &[req("radius", "radius: 35 cm")]);
                let r = e.field("radius").and_then(|f| self.positive(m, f, Dim::LENGTH, false))?;
                Some(BodyShape::Sphere { radius: r })
            }
            1 => {
                let e = self.entries(m, &o.body, &owner, header, &[req("size", "size: [0.6, 0.6, 0.2] m")]);
                let size =
                    self.positive_vec3(m, e.field("size")?, Dim::LENGTH, "entry", super::world::SIZE_HELP)?;
                Some(BodyShape::Box { half_extents: size / 2.0 })
            }
            _ => {
                let e = self.entries(
                    m,
                    &o.body,
                    &owner,
                    header,
                    &[req("radius", "radius: 43 cm"), req("length", "length: 10 cm")],
                );
                let r = e.field("radius").and_then(|f| self.positive(m, f, Dim::LENGTH, false));
                let l = e.field("length").and_then(|f| self.positive(m, f, Dim::LENGTH, false));
                Some(BodyShape::Cylinder { radius: r?, half_height: l? / 2.0 })
            }
        }
    }

    fn rotors(&mut self, m: usize, s: &ast::Section) -> Option<Rotors> {
        let errors_before = self.error_count();
        let e = self.entries(m, &s.body, "`rotors`", s.keyword.range, ROTOR_SPECS);
        let layout = e.field("layout").and_then(|f| self.field_word(m, f, ROTOR_LAYOUTS));
        let arm_length = e.field("arm_length").and_then(|f| self.positive(m, f, Dim::LENGTH, false));
        let k_f =
            e.field("thrust_coefficient").and_then(|f| self.positive(m, f, Dim::THRUST_COEFFICIENT, false));
        let k_m =
            e.field("moment_coefficient").and_then(|f| self.positive(m, f, Dim::MOMENT_COEFFICIENT, false));
        let max_thrust = e.field("max_thrust").and_then(|f| self.positive(m, f, Dim::FORCE, false));
        // Bad rotor values are reported; checking goes on with placeholders that raise no thrust or
        // allocation problem of their own (a thrust no robot needs, a typical arm and coefficients).
        let arm_length = self.or_placeholder(errors_before, arm_length, 0.25);
        let k_f = self.or_placeholder(errors_before, k_f, 1e-5);
        let k_m = self.or_placeholder(errors_before, k_m, 1e-7);
        let max_thrust = self.or_placeholder(errors_before, max_thrust, 1e6);
        let (config, frame) = match layout? {
            0 => (RotorConfig::Quad, RotorFrame::Plus),
            1 => (RotorConfig::Quad, RotorFrame::X),
            2 => (RotorConfig::Hexa, RotorFrame::Plus),
            3 => (RotorConfig::Hexa, RotorFrame::X),
            4 => (RotorConfig::Octo, RotorFrame::Plus),
            _ => (RotorConfig::Octo, RotorFrame::X),
        };
        let n = config.rotor_count();
        let spin = match e.field("spin") {
            None => (0..n).map(|i| if i % 2 == 0 { Spin::Ccw } else { Spin::Cw }).collect(),
            Some(f) => self.spins(m, f, n)?,
        };
        Some(Rotors {
            config,
            frame,
            arm_length: arm_length?,
            spin,
            thrust_coefficient: k_f?,
            moment_coefficient: k_m?,
            max_thrust: max_thrust?,
        })
    }

    fn spins(&mut self, m: usize, f: &ast::Field, n: usize) -> Option<Vec<Spin>> {
        let e = self.expr_of(m, &f.value, "`spin`")?;
        let ast::ExprKind::Vector(items) = &e.kind else {
            let span = self.span(m, e.range);
            self.report(
                Diagnostic::error(&ucodes::WRONG_TYPE, "`spin` is a list of `ccw` and `cw`, one per rotor")
                    .at(span, "expected [ccw, cw, ...]"),
            );
            return None;
        };
        if items.len() != n {
            let span = self.span(m, e.range);
            self.report(
                Diagnostic::error(
                    &ucodes::WRONG_ARITY,
                    format!("`spin` needs {n} entries, one per rotor, found {}", items.len()),
                )
                .at(span, format!("{} entries", items.len()))
                .with_help("rotors are numbered counter-clockwise seen from above, starting at the front"),
            );
            return None;
        }
        let mut out = Vec::with_capacity(n);
        for item in items {
            out.push(match self.word(m, item, &["ccw", "cw"], "`spin`")? {
                0 => Spin::Ccw,
                _ => Spin::Cw,
            });
        }
        Some(out)
    }

    // ------------------------------------------------------------------------------------------

    pub(crate) fn lower_arm(&mut self, key: ItemKey) -> Option<Rc<LoweredArm>> {
        if let Some(done) = self.lowered.arms.get(&key) {
            return done.clone();
        }
        self.lowered.arms.insert(key, None);
        let m = key.module;
        let ast = self.ast(m);
        let s = section_of(&ast, key)?;
        let owner = owner_name(s);
        let errors_before = self.error_count();
        let e = self.entries(m, &s.body, &owner, header_range(s), ARM_SPECS);
        let mount = e.field("mount").and_then(|f| {
            let (_, o) = self.object(m, f, &[None])?;
            let pe = self.entries(
                m,
                &o.body,
                "`mount`",
                f.key.range,
                &[
                    req("position", "position: [0.1, 0, 0.07] m"),
                    opt("rpy", "rpy: [0, 90, 0] deg"),
                    opt("axis", "axis: +x"),
                ],
            );
            self.pose(m, &pe, "position")
        });
        let dh = e.section("dh").and_then(|d| self.dh_table(m, d));
        let (convention, rows, row_spans, joint_names) = dh?;
        // A second `dh` section is reported as a duplicate; its rows and joints still count for the
        // `joint` and `link` sections, which are checked without follow-on errors, and the arm is
        // not lowered.
        let more_tables: Vec<&ast::Section> = s
            .body
            .entries
            .iter()
            .filter_map(|x| match x {
                Entry::Section(d) if d.keyword.text == "dh" => Some(d),
                _ => None,
            })
            .skip(1)
            .collect();
        let (mut all_rows, mut all_joints) = (rows.clone(), joint_names.clone());
        for d in &more_tables {
            if let Some((_, r, _, j)) = self.dh_table(m, d) {
                all_rows.extend(r);
                all_joints.extend(j);
            }
        }
        let joint_sections = e.all("joint");
        let link_sections = e.all("link");
        // Joints and links are checked both before either's errors end the lowering.
        let joints = self.joints(m, s, &all_rows, &all_joints, &joint_sections);
        let links = self.links(m, s, all_rows.len(), &link_sections);
        if !more_tables.is_empty() {
            return None;
        }
        let ((joints, joint_spans), (links, link_spans)) = (joints?, links?);
        let name = match &s.label {
            Some(Label::Name(n)) => n.text.clone(),
            _ => String::new(),
        };
        let out = Rc::new(LoweredArm {
            arm: Arm { name, mount: mount?, convention, rows, joints, links },
            span: self.item_span(m, s),
            mount: self.span(m, e.field("mount")?.range),
            rows: row_spans,
            joints: joint_spans,
            links: link_spans,
        });
        if self.error_count() == errors_before {
            self.check_link_coms(m, s, &out.arm);
            self.check_holding_torques(m, s, &out.arm);
        }
        self.lowered.arms.insert(key, Some(Rc::clone(&out)));
        Some(out)
    }

    /// The DH table: convention, rows, row spans, and (name, kind, row) of every actuated joint.
    #[allow(clippy::type_complexity)]
    fn dh_table(
        &mut self,
        m: usize,
        d: &ast::Section,
    ) -> Option<(DhConvention, Vec<DhRow>, Vec<Span>, Vec<(ast::Ident, JointKind)>)> {
        let convention = match &d.label {
            Some(Label::Name(n)) if n.text == "standard" => Some(DhConvention::Standard),
            Some(Label::Name(n)) if n.text == "modified" => Some(DhConvention::Modified),
            other => {
                let range = other.as_ref().map_or(d.keyword.range, |l| l.range());
                let span = self.span(m, range);
                let mut diag = Diagnostic::error(
                    &names::UNKNOWN_OPTION,
                    "the DH convention must be `standard` or `modified`",
                )
                .at(span, "which convention?");
                if let Some(Label::Name(n)) = other
                    && let Some(s) = suggest::closest(&n.text, ["standard", "modified"])
                {
                    diag = diag.with_help(format!("did you mean `{s}`?"));
                } else {
                    diag = diag
                        .with_help("write `dh standard { ... }` (Spong) or `dh modified { ... }` (Craig)");
                }
                self.report(diag);
                None
            }
        };
        let mut rows = Vec::new();
        let mut spans = Vec::new();
        let mut joints: Vec<(ast::Ident, JointKind)> = Vec::new();
        let mut ok = true;
        for entry in &d.body.entries {
            let Entry::Row(row) = entry else {
                let span = self.span(m, entry.range());
                self.report(
                    Diagnostic::error(&crate::codes::syntax::WRONG_ENTRY_FORM, "a `dh` section holds only table rows")
                        .at(span, "not a row")
                        .with_help("write rows as `| theta | d | alpha | a | revolute q1 |`; joints and links are sections of the arm"),
                );
                ok = false;
                continue;
            };
            match self.dh_row(m, row, &mut joints) {
                Some(r) => {
                    rows.push(r);
                    spans.push(self.span(m, row.range));
                }
                None => ok = false,
            }
        }
        if ok && rows.is_empty() {
            let span = self.span(m, d.range);
            self.report(
                Diagnostic::error(&names::MISSING_FIELD, "the DH table has no rows")
                    .at(span, "empty table")
                    .with_help("add one row per link: `| theta | d | alpha | a | revolute q1 |`"),
            );
            ok = false;
        }
        if !ok {
            return None;
        }
        Some((convention?, rows, spans, joints))
    }

    fn dh_row(
        &mut self,
        m: usize,
        row: &ast::TableRow,
        joints: &mut Vec<(ast::Ident, JointKind)>,
    ) -> Option<DhRow> {
        let row_span = self.span(m, row.range);
        if row.cells.len() != 5 {
            self.report(
                Diagnostic::error(&ucodes::WRONG_ARITY, format!("a DH row has 5 cells, this one has {}", row.cells.len()))
                    .at(row_span, format!("{} cells", row.cells.len()))
                    .with_help("write `| theta | d | alpha | a | joint |`, e.g. `| 0 | 0 | 0 | 0.0725 m | revolute q2 |`"),
            );
            return None;
        }
        let columns = [("theta", Dim::ANGLE), ("d", Dim::LENGTH), ("alpha", Dim::ANGLE), ("a", Dim::LENGTH)];
        let mut values = [0.0; 4];
        let mut ok = true;
        for (k, (name, dim)) in columns.iter().enumerate() {
            match row.cells.get(k) {
                Some(Cell::Expr(e)) => match self.quantity(m, e, *dim, &format!("the `{name}` column")) {
                    Some(v) => values[k] = v,
                    None => ok = false,
                },
                Some(other) => {
                    let span = self.span(m, other.range());
                    self.report(
                        Diagnostic::error(
                            &ucodes::WRONG_TYPE,
                            format!("the `{name}` column holds {}", dim.noun()),
                        )
                        .at(span, "the joint goes in the last column"),
                    );
                    ok = false;
                }
                None => ok = false,
            }
        }
        let kind = match row.cells.get(4) {
            Some(Cell::Joint(j)) => {
                let kind = match j.kind.text.as_str() {
                    "revolute" => JointKind::Revolute,
                    "prismatic" => JointKind::Prismatic,
                    _ => JointKind::Fixed,
                };
                match (&j.name, kind) {
                    (None, JointKind::Revolute | JointKind::Prismatic) => {
                        let span = self.span(m, j.range);
                        self.report(
                            Diagnostic::error(
                                &names::MISSING_FIELD,
                                format!("a {} joint needs a name", j.kind.text),
                            )
                            .at(span, "name missing")
                            .with_help(format!(
                                "write `{} q1`; its limits go in `joint q1 {{ ... }}`",
                                j.kind.text
                            )),
                        );
                        ok = false;
                    }
                    (Some(name), JointKind::Revolute | JointKind::Prismatic) => {
                        if let Some((first, _)) = joints.iter().find(|(n, _)| n.text == name.text) {
                            let span = self.span(m, name.range);
                            let first = self.span(m, first.range);
                            self.report(
                                Diagnostic::error(
                                    &names::DUPLICATE_NAME,
                                    format!("joint `{}` is defined twice", name.text),
                                )
                                .at(span, "second joint of this name")
                                .with_label(first, "first defined here"),
                            );
                            ok = false;
                        } else {
                            joints.push((name.clone(), kind));
                        }
                    }
                    _ => {}
                }
                kind
            }
            Some(other) => {
                let span = self.span(m, other.range());
                let text = self.text(m, other.range());
                let first_word = text.split_whitespace().next().unwrap_or("");
                let mut d =
                    Diagnostic::error(&ucodes::WRONG_TYPE, "the last column of a DH row is the joint")
                        .at(span, "expected `revolute NAME`, `prismatic NAME` or `fixed`");
                if let Some(kind) = suggest::closest(first_word, ["revolute", "prismatic", "fixed"]) {
                    d = d.with_help(format!("did you mean `{kind}`?"));
                }
                self.report(d);
                return None;
            }
            None => return None,
        };
        ok.then_some(DhRow {
            theta_offset: values[0],
            d: values[1],
            alpha: values[2],
            a: values[3],
            joint: kind,
        })
    }

    #[allow(clippy::type_complexity)]
    fn joints(
        &mut self,
        m: usize,
        arm: &ast::Section,
        rows: &[DhRow],
        names: &[(ast::Ident, JointKind)],
        sections: &[&Entry],
    ) -> Option<(Vec<JointLimits>, Vec<ItemSpan>)> {
        let _ = rows;
        let mut by_name: HashMap<String, &ast::Section> = HashMap::new();
        let mut ok = true;
        for entry in sections {
            let Entry::Section(s) = entry else { continue };
            let Some(Label::Name(n)) = &s.label else {
                let span = self.span(m, header_range(s));
                self.report(
                    Diagnostic::error(
                        &crate::codes::syntax::SYNTAX_ERROR,
                        "a `joint` section needs the joint's name",
                    )
                    .at(span, "which joint?")
                    .with_help("write `joint q1 { ... }` with a name from the DH table"),
                );
                ok = false;
                continue;
            };
            if !names.iter().any(|(j, _)| j.text == n.text) {
                let span = self.span(m, n.range);
                // The joints still without limits are the likely ones (all of them when none is).
                let given = |j: &str| {
                    sections.iter().any(|e| matches!(e, Entry::Section(s) if matches!(&s.label, Some(Label::Name(l)) if l.text == j)))
                };
                let missing: Vec<&str> =
                    names.iter().map(|(j, _)| j.text.as_str()).filter(|j| !given(j)).collect();
                let known: Vec<&str> = if missing.is_empty() {
                    names.iter().map(|(j, _)| j.text.as_str()).collect()
                } else {
                    missing
                };
                let mut d = Diagnostic::error(
                    &names::UNKNOWN_NAME,
                    format!("the DH table has no joint `{}`", n.text),
                )
                .at(span, "unknown joint");
                d = match suggest::closest(&n.text, known.iter().copied()) {
                    Some(s) => d.with_help(format!("did you mean `{s}`?")),
                    None if known.is_empty() => {
                        d.with_help("the DH table has no joints (every row is `fixed`): remove this section")
                    }
                    None => d.with_help(format!("the joints are {}", suggest::one_of(&known))),
                };
                self.report(d);
                ok = false;
                continue;
            }
            if let Some(first) = by_name.get(&n.text) {
                let span = self.span(m, s.range);
                let first = self.span(m, first.range);
                self.report(
                    Diagnostic::error(
                        &names::DUPLICATE_FIELD,
                        format!("joint `{}` has two limit sections", n.text),
                    )
                    .at(span, "second section")
                    .with_label(first, "first section"),
                );
                ok = false;
                continue;
            }
            by_name.insert(n.text.clone(), s);
        }
        let mut joints = Vec::new();
        let mut spans = Vec::new();
        for (name, kind) in names {
            let Some(s) = by_name.get(&name.text).copied() else {
                let span = self.span(m, name.range);
                let arm_name = self.span(m, header_range(arm));
                self.report(
                    Diagnostic::error(&names::MISSING_FIELD, format!("joint `{}` has no limits", name.text))
                        .at(span, "declared here")
                        .with_label(arm_name, "in this arm")
                        .with_help(format!(
                            "add `joint {} {{ position: [-90, 90] deg, velocity: 180 deg/s, acceleration: 360 deg/s^2, torque: 4 N*m }}`",
                            name.text
                        )),
                );
                ok = false;
                continue;
            };
            match self.joint_limits(m, s, &name.text, *kind) {
                Some(j) => {
                    joints.push(j);
                    spans.push(self.item_span(m, s));
                }
                None => ok = false,
            }
        }
        ok.then_some((joints, spans))
    }

    fn joint_limits(
        &mut self,
        m: usize,
        s: &ast::Section,
        name: &str,
        kind: JointKind,
    ) -> Option<JointLimits> {
        let owner = owner_name(s);
        let errors_before = self.error_count();
        let e = self.entries(m, &s.body, &owner, header_range(s), JOINT_SPECS);
        let (pos, vel, acc, eff) = match kind {
            JointKind::Prismatic => (Dim::LENGTH, Dim::VELOCITY, Dim::ACCELERATION, Dim::FORCE),
            _ => (Dim::ANGLE, Dim::ANGULAR_VELOCITY, Dim::ANGULAR_ACCELERATION, Dim::TORQUE),
        };
        let position = e.field("position").and_then(|f| {
            let ex = self.expr_of(m, &f.value, "`position`")?;
            let v = self.vector(
                m,
                ex,
                &[2],
                Dims::All(pos),
                "`position`",
                "write `[lower, upper]`, e.g. `[-90, 90] deg`",
            )?;
            if v[0] >= v[1] {
                let span = self.span(m, ex.range);
                let (message, label) = if v[0] == v[1] {
                    (format!("the position limits of `{name}` are empty"), "lower and upper limit are equal")
                } else {
                    (format!("the position limits of `{name}` are inverted"), "lower limit is not below the upper limit")
                };
                let help = if v[0] == v[1] {
                    "write `[lower, upper]` with lower < upper; a joint that never moves is a `fixed` row of the DH table"
                } else {
                    "write `[lower, upper]` with lower < upper"
                };
                self.report(
                    Diagnostic::error(&values::INVERTED_RANGE, message).at(span, label).with_help(help),
                );
                // Checking goes on with the limits the other way round (the likely slip), unless
                // they are equal and leave no range at all.
                return (v[0] > v[1]).then_some([v[1], v[0]]);
            }
            Some([v[0], v[1]])
        });
        // The rate and torque limits only bound the timing and the dynamics: a bad one is reported and
        // checking goes on with 1 (SI) in its place.
        let velocity = e.field("velocity").and_then(|f| self.positive(m, f, vel, false));
        let acceleration = e.field("acceleration").and_then(|f| self.positive(m, f, acc, false));
        let torque = e.field("torque").and_then(|f| self.positive(m, f, eff, false));
        let velocity = self.or_placeholder(errors_before, velocity, 1.0);
        let acceleration = self.or_placeholder(errors_before, acceleration, 1.0);
        let torque = self.or_placeholder(errors_before, torque, 1.0);
        Some(JointLimits {
            name: name.to_string(),
            position: position?,
            velocity: velocity?,
            acceleration: acceleration?,
            torque: torque?,
        })
    }

    fn links(
        &mut self,
        m: usize,
        arm: &ast::Section,
        rows: usize,
        sections: &[&Entry],
    ) -> Option<(Vec<Link>, Vec<ItemSpan>)> {
        let mut found: Vec<Option<(&ast::Section, TextRange)>> = vec![None; rows];
        let mut ok = true;
        for entry in sections {
            let Entry::Section(s) = entry else { continue };
            let index = match &s.label {
                Some(Label::Index { value: Some(v), range }) if *v >= 1 && (*v as usize) <= rows => {
                    Some((*v as usize - 1, *range))
                }
                other => {
                    let span = self.span(m, other.as_ref().map_or(s.keyword.range, |l| l.range()));
                    self.report(
                        Diagnostic::error(
                            &names::UNKNOWN_NAME,
                            format!("links are numbered 1 to {rows}, one per DH row"),
                        )
                        .at(span, "no such row")
                        .with_help("write `link N { ... }` where N is the row of the DH table the link ends"),
                    );
                    ok = false;
                    None
                }
            };
            let Some((i, r)) = index else { continue };
            if let Some(Some((first, _))) = found.get(i) {
                let span = self.span(m, s.range);
                let first = self.span(m, first.range);
                self.report(
                    Diagnostic::error(&names::DUPLICATE_FIELD, format!("link {} is described twice", i + 1))
                        .at(span, "second description")
                        .with_label(first, "first description"),
                );
                ok = false;
                continue;
            }
            if let Some(slot) = found.get_mut(i) {
                *slot = Some((s, r));
            }
        }
        let mut links = Vec::new();
        let mut spans = Vec::new();
        for (i, slot) in found.iter().enumerate() {
            let Some((s, _)) = slot else {
                let span = self.span(m, header_range(arm));
                self.report(
                    Diagnostic::error(&names::MISSING_FIELD, format!("link {} (DH row {}) is not described", i + 1, i + 1))
                        .at(span, "in this arm")
                        .with_help(format!(
                            "add `link {} {{ mass: 100 g, com: [0, 0, 0] m, inertia: [1e-5, 1e-5, 1e-5] kg*m^2, radius: 1 cm }}`",
                            i + 1
                        )),
                );
                ok = false;
                continue;
            };
            match self.link(m, s) {
                Some(l) => {
                    links.push(l);
                    spans.push(self.item_span(m, s));
                }
                None => ok = false,
            }
        }
        ok.then_some((links, spans))
    }

    fn link(&mut self, m: usize, s: &ast::Section) -> Option<Link> {
        let owner = owner_name(s);
        let errors_before = self.error_count();
        let e = self.entries(m, &s.body, &owner, header_range(s), LINK_SPECS);
        let mass = e.field("mass").and_then(|f| self.positive(m, f, Dim::MASS, true));
        let com = match e.field("com") {
            Some(f) => self.vec3(m, f, Dim::LENGTH),
            None => Some(Vec3::zeros()),
        };
        let inertia = e.field("inertia").and_then(|f| self.inertia(m, f, true));
        let radius = e.field("radius").and_then(|f| self.positive(m, f, Dim::LENGTH, true));
        // A bad inertial value or radius is reported; checking goes on with a massless, thin link in
        // its place (which can hide a collision warning of the waypoints, never add one).
        Some(Link {
            mass: self.or_placeholder(errors_before, mass, 0.0)?,
            com: self.or_placeholder(errors_before, com, Vec3::zeros())?,
            inertia: self.or_placeholder(errors_before, inertia, Mat3::zeros())?,
            collision_radius: self.or_placeholder(errors_before, radius, 0.0)?,
        })
    }

    // ------------------------------------------------------------------------------------------

    pub(crate) fn lower_robot(&mut self, key: ItemKey) -> Option<Rc<LoweredRobot>> {
        if let Some(done) = self.lowered.robots.get(&key) {
            return done.clone();
        }
        self.lowered.robots.insert(key, None);
        let m = key.module;
        let ast = self.ast(m);
        let s = section_of(&ast, key)?;
        let owner = owner_name(s);
        let e = self.entries(m, &s.body, &owner, header_range(s), ROBOT_SPECS);
        let uav = e
            .field("uav")
            .and_then(|f| self.reference(m, f))
            .and_then(|n| self.resolve_ref(m, n, ItemKind::Uav))
            .and_then(|k| self.lower_uav(k));
        let arm = match e.field("arm") {
            None => Some(None),
            Some(f) => self
                .reference(m, f)
                .and_then(|n| self.resolve_ref(m, n, ItemKind::Arm))
                .and_then(|k| self.lower_arm(k))
                .map(Some),
        };
        let (uav, arm) = (uav?, arm?);
        let name = match &s.label {
            Some(Label::Name(n)) => n.text.clone(),
            _ => String::new(),
        };
        let robot = Robot { name, uav: uav.uav.clone(), arm: arm.as_ref().map(|a| a.arm.clone()) };
        let out = Rc::new(LoweredRobot { robot, span: self.item_span(m, s), uav, arm });
        self.lowered.robots.insert(key, Some(Rc::clone(&out)));
        Some(out)
    }
}
