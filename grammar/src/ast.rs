//! The typed syntax tree of a `.mission` file: every node keeps the exact byte range it was parsed from.
//!
//! The tree is generic in the same way as the grammar: sections, fields, objects, table rows,
//! constraint sentences and expressions. What each section means is decided by the checker. Comments
//! are kept in [`Module::comments`], in source order, so a formatter can reattach them by position.

use std::ops::Range;

/// A byte range `start..end` in the parsed text.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct TextRange {
    pub start: usize,
    pub end: usize,
}

impl TextRange {
    pub fn new(start: usize, end: usize) -> TextRange {
        TextRange { start, end: end.max(start) }
    }

    /// The smallest range covering both.
    pub fn cover(self, other: TextRange) -> TextRange {
        TextRange::new(self.start.min(other.start), self.end.max(other.end))
    }

    pub fn as_range(self) -> Range<usize> {
        self.start..self.end
    }
}

/// One parsed file.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Module {
    /// Items that parsed, in source order (items with syntax errors are left out).
    pub items: Vec<Item>,
    /// Every `//` comment, in source order (the range includes the `//`).
    pub comments: Vec<Comment>,
    /// The items left out for their syntax errors, in source order.
    pub broken: Vec<BrokenItem>,
}

/// A top-level item that did not parse (its syntax errors are reported on their own): its keyword and
/// name as far as they can be read, so that references to it need not be reported as unknown too.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BrokenItem {
    /// From its first character to where parsing resumed.
    pub range: TextRange,
    /// `uav`, `arm`, `robot`, `world`, `mission` or `const`, when the item starts with one.
    pub keyword: Option<String>,
    /// The name after the keyword, when it reads as one.
    pub name: Option<String>,
}

impl BrokenItem {
    /// The item spanning `range` of `text`: its keyword and name read from the start.
    pub fn read(text: &str, range: TextRange) -> BrokenItem {
        let source = text.get(range.start..range.end).unwrap_or("");
        let mut words = source.split(|c: char| c.is_whitespace() || c == '{' || c == '=');
        let mut next_word = || words.find(|w| !w.is_empty());
        let keyword = next_word()
            .filter(|w| ["uav", "arm", "robot", "world", "mission", "const"].contains(w))
            .map(str::to_string);
        let name = keyword.as_ref().and(next_word()).and_then(|w| {
            let end = w.find(|c: char| !(c.is_ascii_alphanumeric() || c == '_')).unwrap_or(w.len());
            let name = &w[..end];
            let starts_well = name.chars().next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_');
            starts_well.then(|| name.to_string())
        });
        BrokenItem { range, keyword, name }
    }
}

/// A `// ...` comment.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Comment {
    pub range: TextRange,
    /// The text after `//`, without the line break.
    pub text: String,
}

/// An identifier with its range.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Ident {
    pub text: String,
    pub range: TextRange,
}

/// A top-level item.
#[derive(Debug, Clone, PartialEq)]
pub enum Item {
    Use(UseItem),
    Const(ConstItem),
    Section(Section),
}

impl Item {
    pub fn range(&self) -> TextRange {
        match self {
            Item::Use(u) => u.range,
            Item::Const(c) => c.range,
            Item::Section(s) => s.range,
        }
    }
}

/// `use stdlib::neo_arm3` or `use "./arms/my_arm.mission"`.
#[derive(Debug, Clone, PartialEq)]
pub struct UseItem {
    pub range: TextRange,
    pub target: UseTarget,
}

/// What a `use` imports.
#[derive(Debug, Clone, PartialEq)]
pub enum UseTarget {
    /// `stdlib::a::b`: the segments after `stdlib`.
    Stdlib { segments: Vec<Ident>, range: TextRange },
    /// A path relative to the importing file.
    File(StringLit),
}

/// `const name = expr`.
#[derive(Debug, Clone, PartialEq)]
pub struct ConstItem {
    pub range: TextRange,
    pub name: Ident,
    pub value: Expr,
}

/// `keyword label? { entries }`: top-level declarations (`uav neo { ... }`) and nested sections
/// (`joint q1 { ... }`, `link 2 { ... }`, `dh standard { ... }`, `plan { ... }`).
#[derive(Debug, Clone, PartialEq)]
pub struct Section {
    pub range: TextRange,
    pub keyword: Ident,
    pub label: Option<Label>,
    pub body: Block,
}

/// The name or number after a section keyword.
#[derive(Debug, Clone, PartialEq)]
pub enum Label {
    Name(Ident),
    /// An integer label such as the `2` of `link 2`; `value` is `None` when it does not fit a `u64`.
    Index {
        value: Option<u64>,
        range: TextRange,
    },
}

impl Label {
    pub fn range(&self) -> TextRange {
        match self {
            Label::Name(i) => i.range,
            Label::Index { range, .. } => *range,
        }
    }
}

/// `{ entries }`.
#[derive(Debug, Clone, PartialEq)]
pub struct Block {
    /// From `{` to `}` inclusive.
    pub range: TextRange,
    pub entries: Vec<Entry>,
}

/// One entry of a block.
#[derive(Debug, Clone, PartialEq)]
pub enum Entry {
    /// `key: value`
    Field(Field),
    /// `obstacle name: value` / `region name: value`
    Named(NamedField),
    /// A nested section.
    Section(Section),
    /// `| a | b | c |`
    Row(TableRow),
    /// `constraint name: sentence [during a..b]`
    Constraint(ConstraintDecl),
}

impl Entry {
    pub fn range(&self) -> TextRange {
        match self {
            Entry::Field(f) => f.range,
            Entry::Named(n) => n.range,
            Entry::Section(s) => s.range,
            Entry::Row(r) => r.range,
            Entry::Constraint(c) => c.range,
        }
    }
}

/// `key: value`.
#[derive(Debug, Clone, PartialEq)]
pub struct Field {
    pub range: TextRange,
    pub key: Ident,
    pub value: Value,
}

/// `keyword name: value`, e.g. `obstacle tube: tube { ... }`.
#[derive(Debug, Clone, PartialEq)]
pub struct NamedField {
    pub range: TextRange,
    pub keyword: Ident,
    pub name: Ident,
    pub value: Value,
}

/// The right-hand side of a field.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Object(Object),
    Expr(Expr),
}

impl Value {
    pub fn range(&self) -> TextRange {
        match self {
            Value::Object(o) => o.range,
            Value::Expr(e) => e.range,
        }
    }
}

/// `tag? { fields }`, e.g. `box { size: [1, 1, 1] m }` or `{ position: [0, 0, 0] m }`.
#[derive(Debug, Clone, PartialEq)]
pub struct Object {
    pub range: TextRange,
    pub tag: Option<Ident>,
    pub body: Block,
}

/// A row of a table.
#[derive(Debug, Clone, PartialEq)]
pub struct TableRow {
    pub range: TextRange,
    pub cells: Vec<Cell>,
}

/// A table cell.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    Expr(Expr),
    /// `revolute q1`, `prismatic z`, `fixed`.
    Joint(JointCell),
}

impl Cell {
    pub fn range(&self) -> TextRange {
        match self {
            Cell::Expr(e) => e.range,
            Cell::Joint(j) => j.range,
        }
    }
}

/// The joint column of a DH row.
#[derive(Debug, Clone, PartialEq)]
pub struct JointCell {
    pub range: TextRange,
    /// `revolute`, `prismatic` or `fixed`.
    pub kind: Ident,
    pub name: Option<Ident>,
}

/// `constraint name: body [during from..to]`.
#[derive(Debug, Clone, PartialEq)]
pub struct ConstraintDecl {
    pub range: TextRange,
    pub name: Ident,
    pub body: ConstraintBody,
    pub during: Option<During>,
}

/// The sentence of a constraint.
#[derive(Debug, Clone, PartialEq)]
pub enum ConstraintBody {
    /// `end_effector inside tube.bore`, `body outside keep_out`.
    Region { range: TextRange, subject: Ident, relation: Ident, region: Path },
    /// `body height <= 1.2 m`, `body height >= 0.5 m`, `body height in [0.5, 1.2] m`.
    Height { range: TextRange, comparison: Comparison, comparison_range: TextRange, bound: Expr },
    /// `clearance >= 5 cm`.
    Clearance { range: TextRange, min: Expr },
}

impl ConstraintBody {
    pub fn range(&self) -> TextRange {
        match self {
            ConstraintBody::Region { range, .. }
            | ConstraintBody::Height { range, .. }
            | ConstraintBody::Clearance { range, .. } => *range,
        }
    }
}

/// The comparison of a height constraint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Comparison {
    AtMost,
    AtLeast,
    Within,
}

/// `during from..to`.
#[derive(Debug, Clone, PartialEq)]
pub struct During {
    pub range: TextRange,
    pub from: Ident,
    pub to: Ident,
}

/// A dotted name: `tube`, `tube.bore`.
#[derive(Debug, Clone, PartialEq)]
pub struct Path {
    pub range: TextRange,
    pub segments: Vec<Ident>,
}

impl Path {
    /// `a.b.c`.
    pub fn dotted(&self) -> String {
        let parts: Vec<&str> = self.segments.iter().map(|s| s.text.as_str()).collect();
        parts.join(".")
    }
}

/// A string literal; `value` has escapes resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct StringLit {
    pub range: TextRange,
    pub value: String,
}

/// An expression.
#[derive(Debug, Clone, PartialEq)]
pub struct Expr {
    pub range: TextRange,
    pub kind: ExprKind,
}

/// Expression forms. Sums and products are flat lists (not nested binary nodes), so a long
/// expression never makes a deep tree.
#[derive(Debug, Clone, PartialEq)]
pub enum ExprKind {
    /// A number literal; `value` may be infinite when the literal overflows `f64`.
    Number {
        value: f64,
        text: String,
    },
    String(StringLit),
    Path(Path),
    Vector(Vec<Expr>),
    Paren(Box<Expr>),
    /// `first (± term)*`.
    Sum {
        first: Box<Expr>,
        rest: Vec<(AddOp, Expr)>,
    },
    /// `first (*|/ factor | unit)*`, applied left to right.
    Product {
        first: Box<Expr>,
        rest: Vec<ProductStep>,
    },
    /// `-x`, `+x`, `- -x`: a chain of signs (`sign_range` covers them all) with its parity.
    Signed {
        negative: bool,
        sign_range: TextRange,
        operand: Box<Expr>,
    },
    /// `base ^ exponent`.
    Power {
        base: Box<Expr>,
        exponent: i32,
        exponent_range: TextRange,
    },
}

/// `+` or `-`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AddOp {
    Add,
    Sub,
}

/// `*` or `/`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MulOp {
    Mul,
    Div,
}

/// One step of a product.
#[derive(Debug, Clone, PartialEq)]
pub enum ProductStep {
    Op {
        op: MulOp,
        op_range: TextRange,
        operand: Expr,
    },
    /// A unit multiplying everything before it.
    Unit(UnitExpr),
}

/// `m`, `deg/s`, `N*s^2/rad^2`, `1/s`.
#[derive(Debug, Clone, PartialEq)]
pub struct UnitExpr {
    pub range: TextRange,
    pub factors: Vec<UnitFactor>,
}

/// One factor of a unit expression.
#[derive(Debug, Clone, PartialEq)]
pub struct UnitFactor {
    pub range: TextRange,
    /// `None` for the leading `1` of `1/s`.
    pub name: Option<Ident>,
    pub exponent: i32,
    /// True when the factor divides (`/s`).
    pub divide: bool,
}
