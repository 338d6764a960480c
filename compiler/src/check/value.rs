//! Values of expressions and their evaluation: numbers with dimensions (in SI), vectors, strings.
//!
//! Evaluation follows the grammar's flat sums and products left to right. A unit multiplies
//! everything before it in its product (`3*pi/2 rad` = (3π/2)·1 rad, `[0, 60, -30] deg` converts
//! each entry). The bare literal `0` fits every dimension (zero is zero in every unit), so `[0, 0,
//! 1.2] m` and a DH cell `0` need no unit; any arithmetic result has an ordinary dimension.

use amc_grammar::ast::{self, AddOp, ExprKind, MulOp, ProductStep, TextRange};

use super::Checker;
use super::units::{self, Dim};
use crate::codes::{names, units as ucodes, values};
use crate::diagnostics::Diagnostic;
use crate::suggest;

/// A number with its dimension, in SI units (rad for angles).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Q {
    pub v: f64,
    pub dim: Dim,
    /// The bare literal `0` (possibly signed or parenthesised): compatible with every dimension.
    pub bare_zero: bool,
}

impl Q {
    pub fn new(v: f64, dim: Dim) -> Q {
        Q { v, dim, bare_zero: false }
    }

    /// True when this can stand for a quantity of dimension `d`.
    pub fn fits(&self, d: Dim) -> bool {
        self.dim == d || self.bare_zero
    }
}

/// The value of an expression.
#[derive(Debug, Clone, PartialEq)]
pub enum Val {
    Num(Q),
    Vector(Vec<Q>),
    Str(String),
}

impl Val {
    /// "a number", "a vector of 3", "a string", for messages.
    pub fn kind(&self) -> String {
        match self {
            Val::Num(_) => "a number".to_string(),
            Val::Vector(v) => format!("a vector of {}", v.len()),
            Val::Str(_) => "a string".to_string(),
        }
    }
}

/// Most constants a chain of constants may pass through (`a = b`, `b = c`, ...).
pub const MAX_CONST_DEPTH: usize = 64;

impl Checker<'_> {
    /// Evaluates `expr` in module `m`. Problems are reported; `None` means the value is unusable.
    pub(crate) fn eval(&mut self, m: usize, expr: &ast::Expr) -> Option<Val> {
        let v = self.eval_inner(m, expr)?;
        let finite = match &v {
            Val::Num(q) => q.v.is_finite(),
            Val::Vector(items) => items.iter().all(|q| q.v.is_finite()),
            Val::Str(_) => true,
        };
        if !finite {
            let span = self.span(m, expr.range);
            self.report(
                Diagnostic::error(&values::OUT_OF_RANGE, "this value is not finite")
                    .at(span, "evaluates to infinity or NaN")
                    .with_help(
                        "look for a division by zero or a number too large for a double (about 1.8e308)",
                    ),
            );
            return None;
        }
        Some(v)
    }

    fn eval_inner(&mut self, m: usize, expr: &ast::Expr) -> Option<Val> {
        match &expr.kind {
            ExprKind::Number { value, .. } => {
                Some(Val::Num(Q { v: *value, dim: Dim::NONE, bare_zero: *value == 0.0 }))
            }
            ExprKind::String(s) => Some(Val::Str(s.value.clone())),
            ExprKind::Path(p) => self.eval_path(m, p),
            ExprKind::Paren(inner) => self.eval_inner(m, inner),
            ExprKind::Vector(items) => {
                let mut out = Vec::with_capacity(items.len());
                let mut ok = true;
                for item in items {
                    match self.eval_inner(m, item) {
                        Some(Val::Num(q)) => out.push(q),
                        Some(other) => {
                            let span = self.span(m, item.range);
                            self.report(
                                Diagnostic::error(&ucodes::WRONG_TYPE, "vector entries must be numbers")
                                    .at(span, format!("this is {}", other.kind()))
                                    .with_help("vectors hold numbers (with units); vectors do not nest"),
                            );
                            ok = false;
                        }
                        None => ok = false,
                    }
                }
                ok.then_some(Val::Vector(out))
            }
            ExprKind::Signed { negative, operand, .. } => {
                let v = self.eval_inner(m, operand)?;
                if !*negative {
                    return Some(v);
                }
                match v {
                    Val::Num(q) => Some(Val::Num(Q { v: -q.v, ..q })),
                    Val::Vector(items) => {
                        Some(Val::Vector(items.into_iter().map(|q| Q { v: -q.v, ..q }).collect()))
                    }
                    Val::Str(_) => self.type_error(m, expr.range, "a string cannot be negated"),
                }
            }
            ExprKind::Power { base, exponent, exponent_range } => {
                let v = self.eval_inner(m, base)?;
                match v {
                    Val::Num(q) => match q.dim.pow(*exponent) {
                        Some(dim) => Some(Val::Num(Q::new(q.v.powi(*exponent), dim))),
                        None => self.exponent_error(m, *exponent_range),
                    },
                    other => self.type_error(
                        m,
                        base.range,
                        &format!("only numbers have powers, this is {}", other.kind()),
                    ),
                }
            }
            ExprKind::Sum { first, rest } => {
                let mut acc = self.eval_inner(m, first)?;
                let mut acc_range = first.range;
                for (op, term) in rest {
                    let rhs = self.eval_inner(m, term)?;
                    acc = self.add(m, acc, acc_range, rhs, term.range, *op)?;
                    acc_range = acc_range.cover(term.range);
                }
                Some(acc)
            }
            ExprKind::Product { first, rest } => {
                let mut acc = self.eval_inner(m, first)?;
                let mut acc_range = first.range;
                for step in rest {
                    match step {
                        ProductStep::Op { op, operand, .. } => {
                            let rhs = self.eval_inner(m, operand)?;
                            acc = self.multiply(m, acc, acc_range, rhs, operand.range, *op)?;
                            acc_range = acc_range.cover(operand.range);
                        }
                        ProductStep::Unit(u) => {
                            let (factor, dim) = self.eval_unit(m, u)?;
                            acc = self.apply_unit(m, acc, acc_range, factor, dim, u.range)?;
                            acc_range = acc_range.cover(u.range);
                        }
                    }
                }
                Some(acc)
            }
        }
    }

    fn type_error<T>(&mut self, m: usize, range: TextRange, message: &str) -> Option<T> {
        let span = self.span(m, range);
        self.report(Diagnostic::error(&ucodes::WRONG_TYPE, message.to_string()).at(span, "here"));
        None
    }

    fn exponent_error<T>(&mut self, m: usize, range: TextRange) -> Option<T> {
        let span = self.span(m, range);
        self.report(
            Diagnostic::error(
                &values::OUT_OF_RANGE,
                "this power makes a dimension with too large an exponent",
            )
            .at(span, "exponent")
            .with_help(format!("dimensions may have exponents up to ±{}", units::MAX_EXPONENT)),
        );
        None
    }

    fn add(&mut self, m: usize, a: Val, ar: TextRange, b: Val, br: TextRange, op: AddOp) -> Option<Val> {
        let sign = if op == AddOp::Sub { -1.0 } else { 1.0 };
        match (a, b) {
            (Val::Num(x), Val::Num(y)) => Some(Val::Num(self.add_q(m, x, ar, y, br, sign)?)),
            (Val::Vector(x), Val::Vector(y)) if x.len() == y.len() => {
                let mut out = Vec::with_capacity(x.len());
                for (p, q) in x.into_iter().zip(y) {
                    out.push(self.add_q(m, p, ar, q, br, sign)?);
                }
                Some(Val::Vector(out))
            }
            (Val::Vector(x), Val::Vector(y)) => {
                let span = self.span(m, br);
                let first = self.span(m, ar);
                self.report(
                    Diagnostic::error(
                        &ucodes::WRONG_ARITY,
                        format!("cannot add a vector of {} to a vector of {}", y.len(), x.len()),
                    )
                    .at(span, format!("{} entries", y.len()))
                    .with_label(first, format!("{} entries", x.len())),
                );
                None
            }
            (x, y) => {
                let msg = format!("cannot add {} and {}", x.kind(), y.kind());
                self.type_error(m, ar.cover(br), &msg)
            }
        }
    }

    fn add_q(&mut self, m: usize, x: Q, ar: TextRange, y: Q, br: TextRange, sign: f64) -> Option<Q> {
        let dim = if x.bare_zero {
            y.dim
        } else if y.bare_zero || x.dim == y.dim {
            x.dim
        } else {
            let span = self.span(m, br);
            let left = self.span(m, ar);
            self.report(
                Diagnostic::error(
                    &ucodes::INCOMPATIBLE_DIMENSIONS,
                    format!("cannot add {} to {}", y.dim.noun(), x.dim.noun()),
                )
                .at(span, format!("this is {}", y.dim.noun()))
                .with_label(left, format!("this is {}", x.dim.noun()))
                .with_help("both sides of `+` and `-` need the same dimension"),
            );
            return None;
        };
        Some(Q::new(x.v + sign * y.v, dim))
    }

    fn multiply(&mut self, m: usize, a: Val, ar: TextRange, b: Val, br: TextRange, op: MulOp) -> Option<Val> {
        let combine = |x: Q, y: Q| -> Option<Q> {
            match op {
                MulOp::Mul => Some(Q::new(x.v * y.v, x.dim.times(y.dim)?)),
                MulOp::Div => Some(Q::new(x.v / y.v, x.dim.per(y.dim)?)),
            }
        };
        let result = match (a, b) {
            (Val::Num(x), Val::Num(y)) => combine(x, y).map(Val::Num),
            (Val::Vector(xs), Val::Num(y)) => {
                xs.into_iter().map(|x| combine(x, y)).collect::<Option<Vec<_>>>().map(Val::Vector)
            }
            (Val::Num(x), Val::Vector(ys)) if op == MulOp::Mul => {
                ys.into_iter().map(|y| combine(x, y)).collect::<Option<Vec<_>>>().map(Val::Vector)
            }
            (x, y) => {
                let what = if op == MulOp::Mul { "multiply" } else { "divide" };
                let msg = format!("cannot {what} {} by {}", x.kind(), y.kind());
                return self.type_error(m, ar.cover(br), &msg);
            }
        };
        if result.is_none() {
            return self.exponent_error(m, ar.cover(br));
        }
        result
    }

    fn apply_unit(
        &mut self,
        m: usize,
        a: Val,
        ar: TextRange,
        factor: f64,
        dim: Dim,
        ur: TextRange,
    ) -> Option<Val> {
        let scale = |x: Q| -> Option<Q> {
            let d = if x.bare_zero { dim } else { x.dim.times(dim)? };
            Some(Q::new(x.v * factor, d))
        };
        let result = match a {
            Val::Num(x) => scale(x).map(Val::Num),
            Val::Vector(xs) => xs.into_iter().map(scale).collect::<Option<Vec<_>>>().map(Val::Vector),
            Val::Str(_) => return self.type_error(m, ar.cover(ur), "a string cannot have a unit"),
        };
        if result.is_none() {
            return self.exponent_error(m, ur);
        }
        result
    }

    /// The SI factor and dimension of a unit expression.
    pub(crate) fn eval_unit(&mut self, m: usize, u: &ast::UnitExpr) -> Option<(f64, Dim)> {
        let mut factor = 1.0;
        let mut dim = Dim::NONE;
        let mut ok = true;
        for f in &u.factors {
            let Some(name) = &f.name else { continue };
            let Some(unit) = units::unit(&name.text) else {
                let span = self.span(m, name.range);
                let alias = units::ALIASES.iter().find(|(a, _)| *a == name.text).map(|(_, u)| *u);
                let suggestion =
                    alias.or_else(|| suggest::closest(&name.text, units::UNITS.iter().map(|u| u.name)));
                // `1e m`: the number's exponent lost its digits, and `e` became the unit.
                let after_digit = name.range.start > 0
                    && self
                        .text(m, TextRange::new(name.range.start - 1, name.range.start))
                        .ends_with(|c: char| c.is_ascii_digit());
                let help = if let Some(power) = unit_power(&name.text) {
                    format!("did you mean `{power}`? A power of a unit is written with `^`")
                } else if matches!(name.text.as_str(), "e" | "E") && after_digit {
                    "`e` right after a number starts its exponent, which needs digits (`1e3`, `2.5e-4`); a unit is written after a space".to_string()
                } else {
                    match suggestion {
                        Some(s) => format!("did you mean `{s}`?"),
                        None => "units are m, cm, mm, rad, deg, s, ms, us, min, Hz, kHz, MHz, kg, g, N and %, combined with `*`, `/` and `^`".to_string(),
                    }
                };
                let replacement = unit_power(&name.text).or(suggestion.map(str::to_string));
                let mut d = Diagnostic::error(&ucodes::UNKNOWN_UNIT, format!("unknown unit `{}`", name.text))
                    .at(span, "not a unit")
                    .with_help(help);
                if let Some(r) = replacement {
                    d = d.with_suggestion(span, r);
                }
                self.report(d);
                ok = false;
                continue;
            };
            let Some(d) = unit.dim.pow(f.exponent) else {
                return self.exponent_error(m, f.range);
            };
            let next = if f.divide { dim.per(d) } else { dim.times(d) };
            let Some(next) = next else {
                return self.exponent_error(m, f.range);
            };
            dim = next;
            let k = unit.factor.powi(f.exponent);
            factor = if f.divide { factor / k } else { factor * k };
        }
        ok.then_some((factor, dim))
    }

    fn eval_path(&mut self, m: usize, p: &ast::Path) -> Option<Val> {
        let [name] = p.segments.as_slice() else {
            let span = self.span(m, p.range);
            self.report(
                Diagnostic::error(&ucodes::WRONG_TYPE, format!("`{}` is not a value", p.dotted()))
                    .at(span, "a dotted name is a region, not a number")
                    .with_help("values are numbers, vectors, strings and `const` names"),
            );
            return None;
        };
        if name.text == "pi" {
            return Some(Val::Num(Q::new(std::f64::consts::PI, Dim::NONE)));
        }
        match self.lookup(m, &name.text) {
            Some(key) if self.is_const(key) => self.const_value(key, Some((m, name.range))),
            Some(key) => {
                let kind = self.item_kind_name(key);
                let span = self.span(m, name.range);
                self.report(
                    Diagnostic::error(
                        &names::WRONG_KIND_OF_ITEM,
                        format!("`{}` is {kind}, not a value", name.text),
                    )
                    .at(span, "used as a value here")
                    .with_help("only `const` names stand for values"),
                );
                None
            }
            None if self.is_broken_name(&name.text) => None,
            None => {
                let span = self.span(m, name.range);
                let mut d = Diagnostic::error(&names::UNKNOWN_NAME, format!("unknown name `{}`", name.text))
                    .at(span, "not defined here");
                let consts = self.names_of_kind(m, super::ItemKind::Const);
                if let Some(h) = self.import_hint(m, &name.text) {
                    d = d.with_help(h);
                } else if let Some(power) = unit_power(&name.text) {
                    // `deg/s2`: the unit ends at `deg`, and `s2` reads as a name.
                    d = d.with_help(format!("did you mean `{power}`? A power of a unit is written with `^`"));
                } else if let Some(h) = consts.did_you_mean(&name.text) {
                    d = d.with_help(h);
                } else if units::unit(&name.text).is_some() {
                    d = d.with_help(format!(
                        "`{}` is a unit: write it right after a number, e.g. `2 {}`",
                        name.text, name.text
                    ));
                } else if self.is_axis_word(&name.text) {
                    d = d
                        .with_help("axis names such as `+x` are only accepted where a direction is expected");
                }
                self.report(d);
                None
            }
        }
    }

    fn is_axis_word(&self, s: &str) -> bool {
        matches!(s, "x" | "y" | "z")
    }
}

/// `s^2` for `s2`, `m^3` for `m3`: a unit name run together with its exponent.
fn unit_power(name: &str) -> Option<String> {
    let base = name.trim_end_matches(|c: char| c.is_ascii_digit());
    let digits = &name[base.len()..];
    let exponent: i32 = digits.parse().ok()?;
    (units::unit(base).is_some() && (2..=i32::from(units::MAX_EXPONENT)).contains(&exponent))
        .then(|| format!("{base}^{exponent}"))
}

/// The range of each entry of a vector written as a literal (possibly with a unit after it), for
/// pointing at the one that is wrong; `None` when the vector is computed.
pub fn element_ranges(expr: &ast::Expr) -> Option<Vec<TextRange>> {
    match &expr.kind {
        ExprKind::Vector(items) => Some(items.iter().map(|e| e.range).collect()),
        ExprKind::Paren(inner) => element_ranges(inner),
        ExprKind::Product { first, rest } if rest.iter().all(|s| matches!(s, ProductStep::Unit(_))) => {
            element_ranges(first)
        }
        _ => None,
    }
}

/// The range of the unit written at the end of `expr`, if it ends in one (for pointing at a wrong
/// unit rather than the whole value).
pub fn trailing_unit(expr: &ast::Expr) -> Option<TextRange> {
    match &expr.kind {
        ExprKind::Product { rest, .. } => match rest.last() {
            Some(ProductStep::Unit(u)) => Some(u.range),
            _ => None,
        },
        ExprKind::Signed { operand, .. } => trailing_unit(operand),
        _ => None,
    }
}

/// The unit written at the end of `e`, if it ends in one (`43 mm`, `[1, 2] deg/s`).
pub fn trailing_unit_expr(e: &ast::Expr) -> Option<&ast::UnitExpr> {
    match &e.kind {
        ExprKind::Product { rest, .. } => match rest.last() {
            Some(ProductStep::Unit(u)) => Some(u),
            _ => None,
        },
        ExprKind::Signed { operand, .. } => trailing_unit_expr(operand),
        _ => None,
    }
}

/// The unit entry `k` of the vector `e` is written in: its own (`[1 m/s, 90 deg/s]`), else the one
/// after the whole vector (`[1, 2] m`).
pub fn entry_unit(e: &ast::Expr, k: usize) -> Option<&ast::UnitExpr> {
    fn items(e: &ast::Expr) -> Option<&Vec<ast::Expr>> {
        match &e.kind {
            ExprKind::Vector(items) => Some(items),
            ExprKind::Paren(inner) => items(inner),
            ExprKind::Product { first, rest } if rest.iter().all(|s| matches!(s, ProductStep::Unit(_))) => {
                items(first)
            }
            _ => None,
        }
    }
    items(e).and_then(|v| v.get(k)).and_then(trailing_unit_expr).or_else(|| trailing_unit_expr(e))
}

/// The SI factor and dimension of a unit expression whose every name is a unit (no reports).
pub fn unit_value(u: &ast::UnitExpr) -> Option<(f64, Dim)> {
    let mut factor = 1.0;
    let mut dim = Dim::NONE;
    for f in &u.factors {
        let Some(name) = &f.name else { continue };
        let unit = units::unit(&name.text)?;
        let d = unit.dim.pow(f.exponent)?;
        let k = unit.factor.powi(f.exponent);
        if f.divide {
            dim = dim.per(d)?;
            factor /= k;
        } else {
            dim = dim.times(d)?;
            factor *= k;
        }
    }
    Some((factor, dim))
}
