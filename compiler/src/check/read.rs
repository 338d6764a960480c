//! Typed readers: a field's value as a quantity of a given dimension, a vector of given arity, a count,
//! a word from a list, a direction, a string, a name, an object with a tag. Each reports what is wrong
//! with the value and returns `None`.

use amc_grammar::ast::{self, ExprKind, TextRange, Value};
use amc_runtime::base::math::Vec3;

use super::Checker;
use super::units::Dim;
use super::value::{Q, Val, element_ranges, trailing_unit};
use crate::codes::{names, units as ucodes, values};
use crate::diagnostics::Diagnostic;
use crate::suggest;

/// What a vector's entries must be: one dimension for all, or one per entry.
#[derive(Debug, Clone, Copy)]
pub enum Dims<'a> {
    All(Dim),
    Each(&'a [Dim]),
}

impl Dims<'_> {
    fn at(&self, k: usize) -> Dim {
        match self {
            Dims::All(d) => *d,
            Dims::Each(ds) => ds.get(k).copied().unwrap_or(Dim::NONE),
        }
    }
}

impl Checker<'_> {
    /// The source text of `range` in module `m`.
    pub(crate) fn text(&self, m: usize, range: TextRange) -> String {
        let file = self.modules.get(m).map(|mi| mi.file);
        file.and_then(|f| self.sources.get(f))
            .and_then(|f| f.text.get(range.start..range.end))
            .unwrap_or("")
            .to_string()
    }

    /// The expression of a field, or an error when it is an object.
    pub(crate) fn expr_of<'a>(&mut self, m: usize, value: &'a Value, what: &str) -> Option<&'a ast::Expr> {
        match value {
            Value::Expr(e) => Some(e),
            Value::Object(o) => {
                let span = self.span(m, o.range);
                self.report(
                    Diagnostic::error(&ucodes::WRONG_TYPE, format!("{what} takes a value, not an object"))
                        .at(span, "an object")
                        .with_help("remove the braces"),
                );
                None
            }
        }
    }

    /// Reports that `q` (at `range`, with its unit at `unit_range`) is not of dimension `want`.
    /// Returns true when it fits.
    pub(crate) fn check_dim(
        &mut self,
        m: usize,
        q: &Q,
        want: Dim,
        range: TextRange,
        unit_range: Option<TextRange>,
        what: &str,
    ) -> bool {
        if q.fits(want) {
            return true;
        }
        let span = self.span(m, unit_range.unwrap_or(range));
        if q.dim == Dim::NONE {
            let example = want.spelling();
            let first_unit = example.split('`').nth(1).unwrap_or("").to_string();
            let text = self.text(m, range);
            // `30 %` is a plain number too: the help replaces the `%` rather than adding a unit to it.
            let percent = text.trim_end().strip_suffix('%').map(|t| t.trim_end().to_string());
            let text = percent.clone().unwrap_or(text);
            // An expression in `pi` is in radians; a unit after a sum binds to its last term, so the
            // sum gets parentheses.
            let first_unit =
                if want == Dim::ANGLE && text.contains("pi") { "rad".to_string() } else { first_unit };
            let text = if is_sum(&text) { format!("({text})") } else { text };
            let noun = if percent.is_some() {
                format!("{}, and `%` makes a plain number", want.noun())
            } else {
                want.noun()
            };
            let (help, fix) = if first_unit.is_empty() || text.is_empty() {
                (format!("{what} is {noun}: write {example}"), None)
            } else {
                let fix = format!("{text} {first_unit}");
                (format!("{what} is {noun}: write e.g. `{fix}`"), Some(fix))
            };
            let label =
                if percent.is_some() { "a percentage is a plain number" } else { "this number has no unit" };
            let mut d = Diagnostic::error(
                &ucodes::MISSING_UNIT,
                format!("expected {}, found a plain number", want.noun()),
            )
            .at(span, label)
            .with_help(help);
            if let Some(fix) = fix {
                d = d.with_suggestion(self.span(m, range), fix);
            }
            self.report(d);
        } else {
            let label = if unit_range.is_some() {
                format!("this unit is {}", q.dim.noun())
            } else {
                format!("this is {}", q.dim.noun())
            };
            let help = if want == Dim::NONE {
                format!("{what} is a plain number: remove the unit")
            } else {
                format!("{what} is {}: write {}", want.noun(), want.spelling())
            };
            self.report(
                Diagnostic::error(
                    &ucodes::WRONG_DIMENSION,
                    format!("expected {}, found {}", want.noun(), q.dim.noun()),
                )
                .at(span, label)
                .with_help(help),
            );
        }
        false
    }

    /// A scalar quantity of dimension `want`, in SI.
    pub(crate) fn quantity(&mut self, m: usize, e: &ast::Expr, want: Dim, what: &str) -> Option<f64> {
        match self.eval(m, e)? {
            Val::Num(q) => self.check_dim(m, &q, want, e.range, trailing_unit(e), what).then_some(q.v),
            other => {
                let span = self.span(m, e.range);
                self.report(
                    Diagnostic::error(
                        &ucodes::WRONG_TYPE,
                        format!("{what} is a single number, found {}", other.kind()),
                    )
                    .at(span, "expected one number")
                    .with_help(format!("write one value, e.g. {}", want.spelling())),
                );
                None
            }
        }
    }

    /// A field's value as a quantity.
    pub(crate) fn field_quantity(&mut self, m: usize, f: &ast::Field, want: Dim) -> Option<f64> {
        let what = format!("`{}`", f.key.text);
        let e = self.expr_of(m, &f.value, &what)?;
        self.quantity(m, e, want, &what)
    }

    /// A positive field quantity (`> 0`, or `>= 0` when `allow_zero`).
    pub(crate) fn positive(&mut self, m: usize, f: &ast::Field, want: Dim, allow_zero: bool) -> Option<f64> {
        let v = self.field_quantity(m, f, want)?;
        self.require_positive(m, f.value.range(), v, allow_zero, &format!("`{}`", f.key.text))
    }

    /// As [`Self::positive`], but a value of the right dimension that is not positive is reported and
    /// then replaced by `placeholder`, so that checking goes on past it (the mission has an error and is
    /// never built; its other problems are still reported in the same run).
    pub(crate) fn positive_or(
        &mut self,
        m: usize,
        f: &ast::Field,
        want: Dim,
        placeholder: f64,
    ) -> Option<f64> {
        let v = self.field_quantity(m, f, want)?;
        Some(
            self.require_positive(m, f.value.range(), v, false, &format!("`{}`", f.key.text))
                .unwrap_or(placeholder),
        )
    }

    /// Reports a value that is not positive.
    pub(crate) fn require_positive(
        &mut self,
        m: usize,
        range: TextRange,
        v: f64,
        allow_zero: bool,
        what: &str,
    ) -> Option<f64> {
        let ok = if allow_zero { v >= 0.0 } else { v > 0.0 };
        if ok {
            return Some(v);
        }
        let span = self.span(m, range);
        let bound = if allow_zero { "at least zero" } else { "greater than zero" };
        self.report(
            Diagnostic::error(&values::NOT_POSITIVE, format!("{what} must be {bound}"))
                .at(span, if v == 0.0 { "this is zero" } else { "this is negative" })
                .with_help(format!(
                    "give the real {}",
                    without_article(what.trim_matches('`')).replace('_', " ")
                )),
        );
        None
    }

    /// A vector with `arity` entries (any of `arities` when several are allowed), entries of `dims`.
    pub(crate) fn vector(
        &mut self,
        m: usize,
        e: &ast::Expr,
        arities: &[usize],
        dims: Dims<'_>,
        what: &str,
        arity_help: &str,
    ) -> Option<Vec<f64>> {
        let items = match self.eval(m, e)? {
            Val::Vector(items) => items,
            other => {
                let span = self.span(m, e.range);
                let n = arities.first().copied().unwrap_or(3);
                self.report(
                    Diagnostic::error(
                        &ucodes::WRONG_TYPE,
                        format!("{what} is a vector, found {}", other.kind()),
                    )
                    .at(span, format!("expected [{}]", vec!["…"; n].join(", ")))
                    .with_help(arity_help.to_string()),
                );
                return None;
            }
        };
        if !arities.contains(&items.len()) {
            let span = self.span(m, e.range);
            let wanted: Vec<String> = arities.iter().map(|a| a.to_string()).collect();
            let wanted = match wanted.split_last() {
                Some((last, init)) if !init.is_empty() => format!("{} or {last}", init.join(", ")),
                _ => wanted.join(""),
            };
            self.report(
                Diagnostic::error(
                    &ucodes::WRONG_ARITY,
                    format!("{what} needs {wanted} entries, found {}", items.len()),
                )
                .at(span, format!("{} entries", items.len()))
                .with_help(arity_help.to_string()),
            );
            return None;
        }
        let ranges = element_ranges(e);
        let unit = trailing_unit(e);
        let misfits: Vec<usize> = (0..items.len()).filter(|&k| !items[k].fits(dims.at(k))).collect();
        let Some(&first) = misfits.first() else {
            return Some(items.iter().map(|q| q.v).collect());
        };
        let found = items[first].dim;
        let want = dims.at(first);
        // One shared mistake (`[1.7, 0, 1.25] deg`, `[-90, -30, -60]` without a unit): one diagnostic
        // on the whole vector; otherwise one per wrong entry.
        let shared = misfits.iter().all(|&k| items[k].dim == found && dims.at(k) == want)
            && (0..items.len()).all(|k| misfits.contains(&k) || items[k].bare_zero);
        if shared || ranges.is_none() {
            let unit_range = if found == Dim::NONE { None } else { unit };
            self.check_dim(m, &items[first], want, e.range, unit_range, what);
            return None;
        }
        for k in misfits {
            let range = ranges.as_ref().and_then(|r| r.get(k).copied()).unwrap_or(e.range);
            self.check_dim(
                m,
                &items[k],
                dims.at(k),
                range,
                trailing_unit_of(range, e),
                &format!("{what} (entry {})", k + 1),
            );
        }
        None
    }

    /// A 3-vector of dimension `dim`.
    pub(crate) fn vec3(&mut self, m: usize, f: &ast::Field, dim: Dim) -> Option<Vec3> {
        let what = format!("`{}`", f.key.text);
        let e = self.expr_of(m, &f.value, &what)?;
        let help = format!("write three entries, e.g. `{}: [0, 0, 1] {}`", f.key.text, first_unit(dim));
        let v = self.vector(m, e, &[3], Dims::All(dim), &what, &help)?;
        Some(Vec3::new(v[0], v[1], v[2]))
    }

    /// A 3-vector of dimension `dim` whose entries are all > 0 (`entry` names them in the message).
    pub(crate) fn positive_vec3(
        &mut self,
        m: usize,
        f: &ast::Field,
        dim: Dim,
        entry: &str,
        help: &str,
    ) -> Option<Vec3> {
        let v = self.vec3(m, f, dim)?;
        if v.iter().all(|x| *x > 0.0) {
            return Some(v);
        }
        let span = self.span(m, f.value.range());
        self.report(
            Diagnostic::error(
                &values::NOT_POSITIVE,
                format!("every {entry} of `{}` must be greater than zero", f.key.text),
            )
            .at(span, format!("{} {entry} is zero or negative", indefinite_article(entry)))
            .with_help(help.to_string()),
        );
        None
    }

    /// A whole number in `[min, max]`.
    pub(crate) fn count(&mut self, m: usize, f: &ast::Field, min: u64, max: u64) -> Option<u64> {
        let what = format!("`{}`", f.key.text);
        let e = self.expr_of(m, &f.value, &what)?;
        let v = self.quantity(m, e, Dim::NONE, &what)?;
        let span = self.span(m, e.range);
        // A whole-number literal beyond 2^53 reads as the nearest double, which may be in range
        // (`9007199254740993` reads as 2^53): such a literal is compared as written.
        let literal_beyond = v <= max as f64
            && match &e.kind {
                ExprKind::Number { text, .. } => {
                    let digits: String = text.chars().filter(|c| *c != '_').collect();
                    digits.chars().all(|c| c.is_ascii_digit())
                        && digits.parse::<u128>().is_ok_and(|n| n > u128::from(max))
                }
                _ => false,
            };
        if literal_beyond {
            self.report(
                Diagnostic::error(
                    &ucodes::NOT_AN_INTEGER,
                    format!("{what} is out of range: it is a count from {min} to {max}"),
                )
                .at(span, format!("this is above {max}"))
                .with_help(format!("write a whole number between {min} and {max}")),
            );
            return None;
        }
        if v.fract() != 0.0 || v < min as f64 || v > max as f64 {
            let why = if v.fract() != 0.0 { "is not a whole number" } else { "is out of range" };
            self.report(
                Diagnostic::error(
                    &ucodes::NOT_AN_INTEGER,
                    format!("{what} {why}: it is a count from {min} to {max}"),
                )
                .at(span, format!("this is {}", fmt_si(v)))
                .with_help(format!("write a whole number between {min} and {max}")),
            );
            return None;
        }
        Some(v as u64)
    }

    /// A plain number in `[lo, hi]` (`%` allowed).
    pub(crate) fn fraction(
        &mut self,
        m: usize,
        f: &ast::Field,
        lo: f64,
        hi: f64,
        open_hi: bool,
    ) -> Option<f64> {
        let v = self.field_quantity(m, f, Dim::NONE)?;
        let ok = v >= lo && if open_hi { v < hi } else { v <= hi };
        if !ok {
            let span = self.span(m, f.value.range());
            let close = if open_hi { ")" } else { "]" };
            self.report(
                Diagnostic::error(
                    &values::OUT_OF_RANGE,
                    format!("`{}` must be in [{lo}, {hi}{close}", f.key.text),
                )
                .at(span, format!("this is {}", fmt_si(v)))
                .with_help("a fraction: write e.g. `0.05` or `5 %`"),
            );
            return None;
        }
        Some(v)
    }

    /// One word out of `choices` (index into it).
    pub(crate) fn word(&mut self, m: usize, e: &ast::Expr, choices: &[&str], what: &str) -> Option<usize> {
        let name = match &e.kind {
            ExprKind::Path(p) if p.segments.len() == 1 => p.segments.first()?,
            _ => {
                let span = self.span(m, e.range);
                self.report(
                    Diagnostic::error(
                        &ucodes::WRONG_TYPE,
                        format!("{what} takes one of {}", suggest::one_of(choices)),
                    )
                    .at(span, "not one of the choices"),
                );
                return None;
            }
        };
        if let Some(i) = choices.iter().position(|c| *c == name.text) {
            return Some(i);
        }
        let span = self.span(m, name.range);
        let mut d =
            Diagnostic::error(&names::UNKNOWN_OPTION, format!("`{}` is not an option of {what}", name.text))
                .at(span, "unknown option");
        d = match suggest::closest(&name.text, choices.iter().copied()) {
            Some(s) => d
                .with_help(format!("did you mean `{s}`? ({what} takes {})", suggest::one_of(choices)))
                .with_suggestion(span, s),
            None => d.with_help(format!("{what} takes {}", suggest::one_of(choices))),
        };
        self.report(d);
        None
    }

    /// A field holding one word out of `choices`.
    pub(crate) fn field_word(&mut self, m: usize, f: &ast::Field, choices: &[&str]) -> Option<usize> {
        let what = format!("`{}`", f.key.text);
        let e = self.expr_of(m, &f.value, &what)?;
        self.word(m, e, choices, &what)
    }

    /// `true` or `false`.
    pub(crate) fn boolean(&mut self, m: usize, f: &ast::Field) -> Option<bool> {
        self.field_word(m, f, &["false", "true"]).map(|i| i == 1)
    }

    /// A string.
    pub(crate) fn string(&mut self, m: usize, f: &ast::Field) -> Option<(String, TextRange)> {
        let what = format!("`{}`", f.key.text);
        let e = self.expr_of(m, &f.value, &what)?;
        if let ExprKind::Path(p) = &e.kind
            && p.segments.len() == 1
            && !self.lookup_is_const(m, &p.dotted())
        {
            let span = self.span(m, e.range);
            self.report(
                Diagnostic::error(&ucodes::WRONG_TYPE, format!("{what} is a string, found a name"))
                    .at(span, "expected \"...\"")
                    .with_help(format!("put it in double quotes: `{}: \"{}\"`", f.key.text, p.dotted())),
            );
            return None;
        }
        match self.eval(m, e)? {
            Val::Str(s) => Some((s, e.range)),
            other => {
                let span = self.span(m, e.range);
                self.report(
                    Diagnostic::error(
                        &ucodes::WRONG_TYPE,
                        format!("{what} is a string, found {}", other.kind()),
                    )
                    .at(span, "expected \"...\"")
                    .with_help(format!(
                        "put it in double quotes: `{}: \"{}\"`",
                        f.key.text,
                        self.text(m, e.range)
                    )),
                );
                None
            }
        }
    }

    /// True when `name` is a constant visible in `m` (without marking it used).
    fn lookup_is_const(&self, m: usize, name: &str) -> bool {
        self.modules.get(m).and_then(|mi| mi.scope.get(name)).is_some_and(|e| self.is_const(e.key))
    }

    /// A unit direction: `+x`, `-y`, or a vector of three plain numbers (normalised). An axis written
    /// without its sign (`z`) is an error; checking goes on with `+z`, what it most likely means.
    pub(crate) fn direction(&mut self, m: usize, f: &ast::Field) -> Option<Vec3> {
        let what = format!("`{}`", f.key.text);
        let e = self.expr_of(m, &f.value, &what)?;
        if let Some(axis) = axis_literal(e) {
            if !matches!(e.kind, ExprKind::Signed { .. }) {
                let name = self.text(m, e.range);
                let span = self.span(m, e.range);
                self.report(
                    Diagnostic::error(&ucodes::WRONG_TYPE, format!("the axis `{name}` needs a sign"))
                        .at(span, format!("`+{name}` or `-{name}`?"))
                        .with_help(format!(
                            "a direction is a signed axis or a vector: write `{}: +{name}` (or `-{name}`, or e.g. `[1, 1, 0]`)",
                            f.key.text
                        ))
                        .with_suggestion(span, format!("+{name}")),
                );
            }
            return Some(axis);
        }
        let v = self.vector(
            m,
            e,
            &[3],
            Dims::All(Dim::NONE),
            &what,
            "write `+x`, `-z`, ... or a vector such as `[1, 1, 0]`",
        )?;
        // Scaled by its largest entry first, so that huge entries do not overflow the norm.
        let d = Vec3::new(v[0], v[1], v[2]);
        let scale = d.amax();
        let d = if scale > 0.0 && scale.is_finite() { d / scale } else { d };
        let n = d.norm();
        if scale < 1e-12 || n < 1e-12 || !n.is_finite() {
            let span = self.span(m, e.range);
            self.report(
                Diagnostic::error(&values::ZERO_DIRECTION, format!("{what} has zero length"))
                    .at(span, "zero vector")
                    .with_help("write an axis such as `+x` or a non-zero vector"),
            );
            return None;
        }
        Some(d / n)
    }

    /// A field holding a single name (a reference to an item).
    pub(crate) fn reference<'a>(&mut self, m: usize, f: &'a ast::Field) -> Option<&'a ast::Ident> {
        let what = format!("`{}`", f.key.text);
        let e = self.expr_of(m, &f.value, &what)?;
        match &e.kind {
            ExprKind::Path(p) if p.segments.len() == 1 => p.segments.first(),
            _ => {
                let span = self.span(m, e.range);
                self.report(
                    Diagnostic::error(&ucodes::WRONG_TYPE, format!("{what} takes a name"))
                        .at(span, "expected a name")
                        .with_help(format!(
                            "write the name of the item, e.g. `{}: my_{}`",
                            f.key.text, f.key.text
                        )),
                );
                None
            }
        }
    }

    /// A field whose value must be an object with one of `tags` (`None` in `tags`: untagged). Returns
    /// the index of the tag and the object.
    pub(crate) fn object<'a>(
        &mut self,
        m: usize,
        f: &'a ast::Field,
        tags: &[Option<&str>],
    ) -> Option<(usize, &'a ast::Object)> {
        let what = format!("`{}`", f.key.text);
        let shown: Vec<String> =
            tags.iter().map(|t| t.map_or("{ ... }".to_string(), |t| format!("{t} {{ ... }}"))).collect();
        let shown: Vec<&str> = shown.iter().map(String::as_str).collect();
        let o = match &f.value {
            Value::Object(o) => o,
            Value::Expr(e) => {
                let span = self.span(m, e.range);
                self.report(
                    Diagnostic::error(
                        &ucodes::WRONG_TYPE,
                        format!("{what} takes {}", suggest::one_of(&shown)),
                    )
                    .at(span, "expected an object in braces"),
                );
                return None;
            }
        };
        let tag = o.tag.as_ref().map(|t| t.text.as_str());
        if let Some(i) = tags.iter().position(|t| *t == tag) {
            return Some((i, o));
        }
        let range = o.tag.as_ref().map_or(o.range, |t| t.range);
        let span = self.span(m, range);
        let named: Vec<&str> = tags.iter().flatten().copied().collect();
        let mut d = match tag {
            Some(t) => {
                Diagnostic::error(&names::UNKNOWN_OPTION, format!("`{t}` is not a kind accepted by {what}"))
                    .at(span, "unknown kind")
            }
            None => Diagnostic::error(&ucodes::WRONG_TYPE, format!("{what} needs a kind before the braces"))
                .at(span, "which kind?"),
        };
        d = match tag.and_then(|t| suggest::closest(t, named.iter().copied())) {
            Some(s) => d.with_help(format!("did you mean `{s}`? ({what} takes {})", suggest::one_of(&shown))),
            None => d.with_help(format!("{what} takes {}", suggest::one_of(&shown))),
        };
        self.report(d);
        None
    }
}

/// The unit at the end of the vector entry at `range` inside `vector`, if the entry has one.
fn trailing_unit_of(range: TextRange, vector: &ast::Expr) -> Option<TextRange> {
    fn find(e: &ast::Expr, range: TextRange) -> Option<&ast::Expr> {
        if e.range == range {
            return Some(e);
        }
        match &e.kind {
            ExprKind::Vector(items) => items.iter().find_map(|i| find(i, range)),
            ExprKind::Paren(inner) => find(inner, range),
            ExprKind::Product { first, .. } => find(first, range),
            _ => None,
        }
    }
    find(vector, range).and_then(trailing_unit)
}

/// `+x`, `-y` (and the unsigned `z`, which [`Checker::direction`] reports) as a unit vector.
pub fn axis_literal(e: &ast::Expr) -> Option<Vec3> {
    let (negative, inner) = match &e.kind {
        ExprKind::Signed { negative, operand, .. } => (*negative, operand.as_ref()),
        _ => (false, e),
    };
    let ExprKind::Path(p) = &inner.kind else { return None };
    let [name] = p.segments.as_slice() else { return None };
    let axis = match name.text.as_str() {
        "x" => Vec3::x(),
        "y" => Vec3::y(),
        "z" => Vec3::z(),
        _ => return None,
    };
    Some(if negative { -axis } else { axis })
}

impl Checker<'_> {
    /// `v` (SI, of dimension `dim`) in the unit `u` as the file writes it, when `u` has that dimension
    /// (`276 deg/s`, `43 mm`); otherwise in amc's unit for `dim` ([`display_unit`]).
    pub(crate) fn in_unit(&self, m: usize, v: f64, dim: Dim, u: Option<&ast::UnitExpr>) -> String {
        if let Some(u) = u
            && let Some((factor, udim)) = super::value::unit_value(u)
            && udim == dim
            && factor != 0.0
        {
            return format!("{} {}", fmt_si(v / factor), self.text(m, u.range));
        }
        let (name, factor) = display_unit(dim);
        if name.is_empty() { fmt_si(v) } else { format!("{} {name}", fmt_si(v / factor)) }
    }
}

/// The unit amc shows a quantity of dimension `d` in when the file gives none: degrees for angles,
/// named units where there are some, else SI base units (`kg*m/s^2`); "" for plain numbers.
pub fn display_unit(d: Dim) -> (String, f64) {
    let deg = std::f64::consts::PI / 180.0;
    let named = match d {
        Dim::NONE => Some(("", 1.0)),
        Dim::ANGLE => Some(("deg", deg)),
        Dim::ANGULAR_VELOCITY => Some(("deg/s", deg)),
        Dim::ANGULAR_ACCELERATION => Some(("deg/s^2", deg)),
        Dim::FREQUENCY => Some(("Hz", 1.0)),
        Dim::FORCE => Some(("N", 1.0)),
        Dim::TORQUE => Some(("N*m", 1.0)),
        _ => None,
    };
    named.map_or_else(|| (d.formula(), 1.0), |(n, f)| (n.to_string(), f))
}

/// The first unit of a dimension's spelling (`m` for lengths), for examples.
pub fn first_unit(d: Dim) -> String {
    d.spelling().split('`').nth(1).unwrap_or("").to_string()
}

/// An angle (rad) for messages, in degrees: `-120°`.
pub fn in_degrees(v: f64) -> String {
    format!("{}°", fmt_si(v.to_degrees()))
}

/// A coordinate (m) for messages: as [`fmt_si`], with anything below a nanometre shown as 0.
pub fn fmt_coord(v: f64) -> String {
    fmt_si(if v.abs() < 1e-9 { 0.0 } else { v })
}

/// A number for messages: up to 6 significant digits, no trailing zeros.
pub fn fmt_si(v: f64) -> String {
    if v == 0.0 {
        return "0".to_string();
    }
    if !v.is_finite() {
        return format!("{v}");
    }
    let mag = v.abs().log10().floor();
    if !(-4.0..9.0).contains(&mag) {
        return format!("{v:.4e}");
    }
    let decimals = (5.0 - mag).clamp(0.0, 10.0) as usize;
    let s = format!("{v:.decimals$}");
    if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s }
}

/// Whether expression text is a sum or difference at some level: a `+` or `-` that is neither the
/// leading sign nor an exponent's (`1e-3`).
fn is_sum(text: &str) -> bool {
    let body = text.trim_start().trim_start_matches('-');
    let bytes = body.as_bytes();
    bytes.iter().enumerate().any(|(i, &c)| {
        (c == b'+' || c == b'-')
            && !(i > 0 && matches!(bytes[i - 1], b'e' | b'E') && i > 1 && bytes[i - 2].is_ascii_digit())
    })
}

/// `what` without a leading "a " or "an " ("a clearance" → "clearance").
fn without_article(what: &str) -> &str {
    what.strip_prefix("a ").or_else(|| what.strip_prefix("an ")).unwrap_or(what)
}

/// "an" before a vowel, else "a".
fn indefinite_article(word: &str) -> &'static str {
    if word.starts_with(['a', 'e', 'i', 'o', 'u']) { "an" } else { "a" }
}

#[cfg(test)]
mod tests {
    #[test]
    fn sums_are_told_from_signs_and_exponents() {
        for (text, sum) in [
            ("0 + 0", true),
            ("2-1", true),
            ("-5", false),
            ("1e-3", false),
            ("3*pi/2", false),
            ("-2 - x", true),
        ] {
            assert_eq!(super::is_sum(text), sum, "{text}");
        }
    }

    use super::*;

    #[test]
    fn number_formatting() {
        assert_eq!(fmt_si(0.1), "0.1");
        assert_eq!(fmt_si(1.0 / 3.0), "0.333333");
        assert_eq!(fmt_si(-120.0), "-120");
        assert_eq!(fmt_si(2.5e10), "2.5000e10");
        assert_eq!(fmt_si(13.9161), "13.9161");
    }
}
