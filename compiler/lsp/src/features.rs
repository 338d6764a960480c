//! The answers to the editor's requests, computed from an [`Analysis`]: diagnostics, hover,
//! definitions and references, completion, the outline, formatting and quick fixes.

use amc_compiler::check::schema::{self, Form, ITEM_KEYWORDS};
use amc_compiler::check::unit_value;
use amc_compiler::check::units::{Dim, UNITS};
use amc_compiler::diagnostics::{Diagnostic, Severity};
use amc_grammar::ast::{self, Entry, Expr, ExprKind, Item, ProductStep, TextRange, Value};
use lsp_types as lsp;

use crate::analysis::{Analysis, Kind, explain_uri};

/// The LSP form of the compiler's diagnostics that point into file `f` of `a` (those that point
/// nowhere count as the document's, file 0).
pub fn diagnostics(a: &Analysis, f: usize) -> Vec<lsp::Diagnostic> {
    a.out
        .diagnostics
        .iter()
        // A diagnostic of no file (none today) belongs to the document, file 0.
        .filter(|d| d.file().map_or(f == 0, |id| id.0 as usize == f))
        .map(|d| to_lsp(a, d))
        .collect()
}

fn location(a: &Analysis, span: amc_compiler::Span) -> Option<lsp::Location> {
    let file = a.files.get(span.file.0 as usize)?;
    Some(lsp::Location { uri: file.uri.clone()?, range: file.lines.range(&file.text, span.start, span.end) })
}

/// One diagnostic: its code (linked to its explanation), message and help, the primary label and
/// the secondary ones as related information.
pub fn to_lsp(a: &Analysis, d: &Diagnostic) -> lsp::Diagnostic {
    let range =
        d.primary.as_ref().and_then(|l| location(a, l.span)).map_or_else(lsp::Range::default, |l| l.range);
    let mut message = d.message.clone();
    if let Some(h) = &d.help {
        message.push_str(&format!("\nhelp: {h}"));
    }
    let mut related = Vec::new();
    for l in d.primary.iter().chain(&d.secondary) {
        if let Some(location) = location(a, l.span)
            && !l.message.is_empty()
        {
            related.push(lsp::DiagnosticRelatedInformation { location, message: l.message.clone() });
        }
    }
    lsp::Diagnostic {
        range,
        severity: Some(match d.severity {
            Severity::Error => lsp::DiagnosticSeverity::ERROR,
            Severity::Warning => lsp::DiagnosticSeverity::WARNING,
            Severity::Advice => lsp::DiagnosticSeverity::INFORMATION,
        }),
        code: Some(lsp::NumberOrString::String(d.code.code.to_string())),
        code_description: explain_uri(d.code.code).map(|href| lsp::CodeDescription { href }),
        source: Some("amc".to_string()),
        message,
        related_information: (!related.is_empty()).then_some(related),
        tags: None,
        data: None,
    }
}

/// Quick fixes: the suggestion of every diagnostic in file `f` whose range meets `range`.
pub fn code_actions(a: &Analysis, f: usize, range: lsp::Range) -> Vec<lsp::CodeActionOrCommand> {
    let Some(file) = a.files.get(f) else { return Vec::new() };
    let Some(uri) = file.uri.clone() else { return Vec::new() };
    let (from, to) = (file.lines.offset(&file.text, range.start), file.lines.offset(&file.text, range.end));
    let mut out = Vec::new();
    for d in &a.out.diagnostics {
        let Some(s) = &d.suggestion else { continue };
        if s.span.file.0 as usize != f {
            continue;
        }
        let Some(primary) = &d.primary else { continue };
        let (p, q) = (primary.span.start.min(s.span.start), primary.span.end.max(s.span.end));
        if q < from || p > to {
            continue;
        }
        let edit = lsp::TextEdit {
            range: file.lines.range(&file.text, s.span.start, s.span.end),
            new_text: s.replacement.clone(),
        };
        let title = if s.span.is_empty() {
            format!("Insert `{}`", s.replacement.trim())
        } else {
            let old = file.text.get(s.span.start..s.span.end).unwrap_or("");
            format!("Replace `{old}` with `{}`", s.replacement)
        };
        out.push(lsp::CodeActionOrCommand::CodeAction(lsp::CodeAction {
            title,
            kind: Some(lsp::CodeActionKind::QUICKFIX),
            diagnostics: Some(vec![to_lsp(a, d)]),
            edit: Some(lsp::WorkspaceEdit {
                changes: Some([(uri.clone(), vec![edit])].into_iter().collect()),
                ..Default::default()
            }),
            is_preferred: Some(true),
            ..Default::default()
        }));
    }
    out
}

/// Go to definition: where the name at `offset` is declared.
pub fn definition(a: &Analysis, f: usize, offset: usize) -> Option<lsp::Location> {
    let s = &a.symbols[a.symbol_at(f, offset)?];
    let file = a.files.get(s.file)?;
    Some(lsp::Location {
        uri: file.uri.clone()?,
        range: file.lines.range(&file.text, s.name_range.start, s.name_range.end),
    })
}

/// Find references: every use of the name at `offset` in the files of the check.
pub fn references(a: &Analysis, f: usize, offset: usize, declaration: bool) -> Vec<lsp::Location> {
    let Some(target) = a.symbol_at(f, offset) else { return Vec::new() };
    let mut ranges: Vec<(usize, TextRange)> =
        a.references.iter().filter(|r| r.target == target).map(|r| (r.file, r.range)).collect();
    if declaration {
        let s = &a.symbols[target];
        ranges.insert(0, (s.file, s.name_range));
    }
    ranges
        .into_iter()
        .filter_map(|(file, r)| {
            let info = a.files.get(file)?;
            Some(lsp::Location {
                uri: info.uri.clone()?,
                range: info.lines.range(&info.text, r.start, r.end),
            })
        })
        .collect()
}

/// Hover: the diagnostics' codes explained, a quantity in SI, a name's declaration.
pub fn hover(a: &Analysis, f: usize, offset: usize) -> Option<lsp::Hover> {
    let file = a.files.get(f)?;
    let mut parts: Vec<String> = Vec::new();
    let mut range = None;
    if let Some((r, text)) = quantity_at(&file.module, &file.text, offset) {
        parts.push(text);
        range = Some(r);
    } else if let Some(i) = a.symbol_at(f, offset) {
        let s = &a.symbols[i];
        let decl_file = &a.files[s.file];
        let text = decl_file.text.get(s.whole.start..s.whole.end).unwrap_or("");
        let shown = if s.kind.is_item() && s.kind != Kind::Const {
            text.split('{').next().unwrap_or(text).trim().to_string()
        } else {
            text.split_whitespace().collect::<Vec<_>>().join(" ")
        };
        let shown: String = shown.chars().take(400).collect();
        let lead = match s.kind {
            Kind::Waypoint => "waypoint ",
            Kind::Obstacle | Kind::Region | Kind::Const | Kind::Constraint => "",
            _ => "",
        };
        parts.push(format!(
            "```amc\n{lead}{shown}\n```\n{} `{}`, declared in `{}`",
            s.kind.word(),
            s.name,
            decl_file.name
        ));
        range = a
            .references
            .iter()
            .find(|r| r.file == f && r.range.start <= offset && offset <= r.range.end)
            .map(|r| r.range)
            .or(Some(s.name_range).filter(|_| s.file == f));
    }
    for d in &a.out.diagnostics {
        let Some(p) = &d.primary else { continue };
        if p.span.file.0 as usize == f && p.span.start <= offset && offset <= p.span.end.max(p.span.start + 1)
        {
            parts.push(format!("**{}**: {}\n\n{}", d.code.code, d.code.title, d.code.explanation.trim_end()));
        }
    }
    // A code written in the text (a comment that names one).
    if let Some(code) = word_at(&file.text, offset).filter(|w| w.starts_with("AMC"))
        && let Some(c) = amc_compiler::codes::lookup(code)
    {
        parts.push(format!("**{}**: {}\n\n{}", c.code, c.title, c.explanation.trim_end()));
    }
    if parts.is_empty() {
        return None;
    }
    Some(lsp::Hover {
        contents: lsp::HoverContents::Markup(lsp::MarkupContent {
            kind: lsp::MarkupKind::Markdown,
            value: parts.join("\n\n---\n\n"),
        }),
        range: range.map(|r| file.lines.range(&file.text, r.start, r.end)),
    })
}

fn word_at(text: &str, offset: usize) -> Option<&str> {
    let is_word = |c: char| c.is_ascii_alphanumeric() || c == '_';
    let offset = offset.min(text.len());
    if !text.is_char_boundary(offset) {
        return None;
    }
    let start =
        text[..offset].char_indices().rfind(|(_, c)| !is_word(*c)).map_or(0, |(i, c)| i + c.len_utf8());
    let end = text[offset..].find(|c: char| !is_word(c)).map_or(text.len(), |i| offset + i);
    (start < end).then(|| &text[start..end])
}

/// Every expression of a module, outermost first.
fn exprs(module: &ast::Module) -> Vec<&Expr> {
    fn block<'a>(b: &'a ast::Block, out: &mut Vec<&'a Expr>) {
        for e in &b.entries {
            match e {
                Entry::Field(f) => value(&f.value, out),
                Entry::Named(n) => value(&n.value, out),
                Entry::Section(s) => block(&s.body, out),
                Entry::Row(r) => r.cells.iter().for_each(|c| {
                    if let ast::Cell::Expr(e) = c {
                        out.push(e);
                    }
                }),
                Entry::Constraint(c) => match &c.body {
                    ast::ConstraintBody::Height { bound, .. } => out.push(bound),
                    ast::ConstraintBody::Clearance { min, .. } => out.push(min),
                    ast::ConstraintBody::Region { .. } => {}
                },
            }
        }
    }
    fn value<'a>(v: &'a Value, out: &mut Vec<&'a Expr>) {
        match v {
            Value::Object(o) => block(&o.body, out),
            Value::Expr(e) => out.push(e),
        }
    }
    let mut out = Vec::new();
    for item in &module.items {
        match item {
            Item::Const(c) => out.push(&c.value),
            Item::Section(s) => block(&s.body, &mut out),
            Item::Use(_) => {}
        }
    }
    out
}

fn children(e: &Expr) -> Vec<&Expr> {
    match &e.kind {
        ExprKind::Vector(items) => items.iter().collect(),
        ExprKind::Paren(inner) => vec![inner],
        ExprKind::Sum { first, rest } => {
            std::iter::once(first.as_ref()).chain(rest.iter().map(|(_, t)| t)).collect()
        }
        ExprKind::Product { first, rest } => std::iter::once(first.as_ref())
            .chain(rest.iter().filter_map(|s| match s {
                ProductStep::Op { operand, .. } => Some(operand),
                ProductStep::Unit(_) => None,
            }))
            .collect(),
        ExprKind::Signed { operand, .. } => vec![operand],
        ExprKind::Power { base, .. } => vec![base],
        _ => Vec::new(),
    }
}

/// A literal number (possibly signed).
fn literal(e: &Expr) -> Option<f64> {
    match &e.kind {
        ExprKind::Number { value, .. } => Some(*value),
        ExprKind::Signed { negative, operand, .. } => {
            literal(operand).map(|v| if *negative { -v } else { v })
        }
        ExprKind::Paren(inner) => literal(inner),
        _ => None,
    }
}

/// Up to 12 significant digits, trailing zeros dropped.
fn number(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let digits = (11 - v.abs().log10().floor() as i32).clamp(0, 20) as usize;
    let s = format!("{v:.digits$}");
    if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s }
}

/// The innermost quantity literal around `offset` (`3.5 cm`, `[0, 0, 1.2] m`) and its hover text,
/// `3.5 cm = 0.035 m`.
pub fn quantity_at(module: &ast::Module, text: &str, offset: usize) -> Option<(TextRange, String)> {
    let mut best: Option<(TextRange, String)> = None;
    let mut stack = exprs(module);
    while let Some(e) = stack.pop() {
        if offset < e.range.start || offset > e.range.end {
            continue;
        }
        if let ExprKind::Product { first, rest } = &e.kind
            && let [ProductStep::Unit(u)] = rest.as_slice()
            && let Some((factor, dim)) = unit_value(u)
        {
            let values: Option<Vec<f64>> = match &first.kind {
                ExprKind::Vector(items) => items.iter().map(literal).collect(),
                _ => literal(first).map(|v| vec![v]),
            };
            if let Some(values) = values {
                let si: Vec<String> = values.iter().map(|v| number(v * factor)).collect();
                let si = if matches!(first.kind, ExprKind::Vector(_)) {
                    format!("[{}]", si.join(", "))
                } else {
                    si.join("")
                };
                let unit = if dim == Dim::NONE { String::new() } else { format!(" {}", dim.formula()) };
                let written = text.get(e.range.start..e.range.end).unwrap_or("");
                let hover = format!("`{written} = {si}{unit}` ({})", dim.noun());
                if best.as_ref().is_none_or(|(r, _)| r.end - r.start > e.range.end - e.range.start) {
                    best = Some((e.range, hover));
                }
            }
        }
        stack.extend(children(e));
    }
    best
}

/// The outline: items with their waypoints, obstacles, regions and constraints.
#[allow(deprecated)] // `DocumentSymbol::deprecated` has no replacement in the struct literal
pub fn document_symbols(a: &Analysis, f: usize) -> Vec<lsp::DocumentSymbol> {
    let Some(file) = a.files.get(f) else { return Vec::new() };
    let make = |i: usize, children: Option<Vec<lsp::DocumentSymbol>>| {
        let s = &a.symbols[i];
        lsp::DocumentSymbol {
            name: s.name.clone(),
            detail: Some(s.kind.word().to_string()),
            kind: match s.kind {
                Kind::Const => lsp::SymbolKind::CONSTANT,
                Kind::Uav | Kind::Arm | Kind::Robot => lsp::SymbolKind::STRUCT,
                Kind::World => lsp::SymbolKind::NAMESPACE,
                Kind::Mission => lsp::SymbolKind::MODULE,
                Kind::Obstacle | Kind::Region => lsp::SymbolKind::OBJECT,
                Kind::Waypoint => lsp::SymbolKind::FIELD,
                Kind::Constraint => lsp::SymbolKind::PROPERTY,
            },
            tags: None,
            deprecated: None,
            range: file.lines.range(&file.text, s.whole.start, s.whole.end),
            selection_range: file.lines.range(&file.text, s.name_range.start, s.name_range.end),
            children,
        }
    };
    a.symbols
        .iter()
        .enumerate()
        .filter(|(_, s)| s.file == f && s.parent.is_none())
        .map(|(i, _)| {
            let kids: Vec<lsp::DocumentSymbol> = a
                .symbols
                .iter()
                .enumerate()
                .filter(|(_, s)| s.parent == Some(i))
                .map(|(j, _)| make(j, None))
                .collect();
            make(i, (!kids.is_empty()).then_some(kids))
        })
        .collect()
}

/// Formatting: `amc fmt`'s layout as one edit, nothing for a file with syntax errors (their
/// diagnostics are published) or one already formatted.
pub fn formatting(text: &str, lines: &crate::text::LineIndex) -> Vec<lsp::TextEdit> {
    match amc_grammar::format(text) {
        Ok(formatted) if formatted != text => {
            vec![lsp::TextEdit { range: lines.range(text, 0, text.len()), new_text: formatted }]
        }
        _ => Vec::new(),
    }
}

/// Where the cursor is, read from the text alone (it is often broken while being typed): the
/// enclosing blocks' keywords or object tags, and the text of the line before the cursor.
#[derive(Debug, Default, PartialEq)]
pub struct Context {
    pub path: Vec<String>,
    /// The part of the current entry before the cursor (after the last `{`, `,` or line break).
    pub before: String,
}

/// Reads the [`Context`] at byte `offset`: comments and strings are skipped; each `{` opens a block
/// named by the object tag before it (`config {`) or else by the first word of its header
/// (`joint q1 {`, `waypoints {`).
pub fn context(text: &str, offset: usize) -> Context {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let src = &text[..offset];
    let mut path: Vec<String> = Vec::new();
    let mut header = String::new();
    let mut brackets = 0usize;
    let mut chars = src.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '/' if chars.peek() == Some(&'/') => {
                for c in chars.by_ref() {
                    if c == '\n' {
                        break;
                    }
                }
                header.clear();
            }
            '"' => {
                let mut escaped = false;
                for c in chars.by_ref() {
                    if c == '"' && !escaped || c == '\n' {
                        break;
                    }
                    escaped = c == '\\' && !escaped;
                }
                header.push_str("\"\"");
            }
            '{' => {
                let words: Vec<&str> = header
                    .split(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
                    .filter(|w| !w.is_empty())
                    .collect();
                let name = if header.contains(':') { words.last() } else { words.first() };
                path.push(name.map_or_else(String::new, |w| w.to_string()));
                header.clear();
            }
            '}' => {
                path.pop();
                header.clear();
            }
            '[' => {
                brackets += 1;
                header.push(c);
            }
            ']' => {
                brackets = brackets.saturating_sub(1);
                header.push(c);
            }
            // A comma inside a vector stays in the entry: `velocity: [1 m/s, 2 `.
            ',' if brackets > 0 => header.push(c),
            ',' | '\n' => {
                brackets = 0;
                header.clear();
            }
            _ => header.push(c),
        }
    }
    Context { path, before: header }
}

/// The block path the checker's specs are addressed by ([`schema::specs_at`]): object tags stay,
/// untagged objects and labels drop out.
fn spec_path(ctx: &Context) -> Vec<&str> {
    ctx.path.iter().map(String::as_str).collect()
}

/// Units whose dimension is `dim`: the named ones, then `a/b`, `a/b^2` and `a*b` of named ones.
pub fn units_of(dim: Dim) -> Vec<String> {
    let mut out: Vec<String> =
        UNITS.iter().filter(|u| u.dim == dim && u.name != "%").map(|u| u.name.to_string()).collect();
    for a in UNITS.iter().filter(|u| u.name != "%") {
        for b in UNITS.iter().filter(|u| u.name != "%") {
            let combos = [
                (format!("{}/{}", a.name, b.name), a.dim.per(b.dim)),
                (format!("{}/{}^2", a.name, b.name), b.dim.pow(2).and_then(|b2| a.dim.per(b2))),
                (format!("{}*{}", a.name, b.name), a.dim.times(b.dim)),
            ];
            for (name, d) in combos {
                if d == Some(dim) && a.dim != b.dim && !out.contains(&name) {
                    out.push(name);
                }
            }
        }
    }
    out
}

/// The dimension of a spec's example value (`mass: 3.42 kg` → mass), from its unit, and the unit as
/// written; for a vector whose entries have units of their own, entry `index`'s.
fn example_dim(example: &str, index: usize) -> Option<(Dim, String)> {
    let value = example.split_once(':')?.1;
    let parsed = amc_grammar::parse(&format!("const x = {value}"));
    let Some(Item::Const(c)) = parsed.module.items.first() else { return None };
    let mut e = &c.value;
    if let ExprKind::Vector(items) = &e.kind {
        e = items.get(index).or(items.last())?;
    }
    let ExprKind::Product { rest, .. } = &e.kind else { return None };
    let Some(ProductStep::Unit(u)) = rest.last() else { return None };
    let written = value.get(u.range.start.checked_sub(10)?..u.range.end.checked_sub(10)?)?.to_string();
    unit_value(u).map(|(_, d)| (d, written))
}

fn item(
    label: String,
    kind: lsp::CompletionItemKind,
    detail: Option<String>,
    insert: Option<String>,
) -> lsp::CompletionItem {
    lsp::CompletionItem { label, kind: Some(kind), detail, insert_text: insert, ..Default::default() }
}

/// Completion at byte `offset` of file `f`.
pub fn completion(a: &Analysis, f: usize, offset: usize) -> Vec<lsp::CompletionItem> {
    let Some(file) = a.files.get(f) else { return Vec::new() };
    let ctx = context(&file.text, offset);
    let before = ctx.before.trim_start();
    let path = spec_path(&ctx);
    let mut out = Vec::new();
    // `during a..b`: the mission's waypoints.
    let words: Vec<&str> = before.split_whitespace().collect();
    if let Some(i) = words.iter().rposition(|w| *w == "during")
        && words.len() <= i + 2
    {
        for w in waypoint_names(&file.text) {
            out.push(item(w, lsp::CompletionItemKind::ENUM_MEMBER, Some("waypoint".to_string()), None));
        }
        return out;
    }
    // `inside` / `outside`: the obstacles and regions of the visible worlds.
    if matches!(words.last(), Some(&"inside") | Some(&"outside"))
        || (words.len() >= 2
            && matches!(words[words.len() - 2], "inside" | "outside")
            && !before.ends_with(' '))
    {
        for s in a.symbols.iter().filter(|s| matches!(s.kind, Kind::Obstacle | Kind::Region)) {
            out.push(item(
                s.name.clone(),
                lsp::CompletionItemKind::VARIABLE,
                Some(s.kind.word().to_string()),
                None,
            ));
        }
        return out;
    }
    match before.split_once(':') {
        None if !before.contains(char::is_whitespace) || before.is_empty() => {
            // An entry's name.
            if path.is_empty() {
                for k in ITEM_KEYWORDS {
                    out.push(item(k.to_string(), lsp::CompletionItemKind::KEYWORD, None, None));
                }
            } else if let Some(specs) = schema::specs_at(&path) {
                for s in specs {
                    let insert = match s.form {
                        Form::Field => format!("{}: ", s.name),
                        Form::Section => format!("{} {{ }}", s.name),
                        _ => format!("{} ", s.name),
                    };
                    let detail =
                        if s.required { format!("required · {}", s.example) } else { s.example.to_string() };
                    out.push(item(
                        s.name.to_string(),
                        lsp::CompletionItemKind::FIELD,
                        Some(detail),
                        Some(insert),
                    ));
                }
            }
        }
        None => {}
        Some((key, value)) => {
            let key = key.split_whitespace().last().unwrap_or("");
            let spec = schema::specs_at(&path).and_then(|specs| specs.iter().find(|s| s.name == key));
            let value = value.trim_start();
            // After a number (or a closing bracket): the units of the field's dimension.
            let after_number = value.ends_with(' ')
                && value.trim_end().ends_with(|c: char| c.is_ascii_digit() || c == ']' || c == ')');
            let in_unit = !value.is_empty()
                && value
                    .trim_end_matches(|c: char| c.is_ascii_alphanumeric() || matches!(c, '/' | '*' | '^'))
                    .ends_with(' ')
                && value.split_whitespace().count() >= 2;
            if after_number || in_unit {
                // Which entry of a vector: the commas outside nested brackets.
                let mut depth = 0i32;
                let mut index = 0usize;
                for c in value.chars() {
                    match c {
                        '[' | '(' => depth += 1,
                        ']' | ')' => depth -= 1,
                        ',' if depth == 1 => index += 1,
                        _ => {}
                    }
                }
                if let Some((dim, written)) = spec.and_then(|s| example_dim(s.example, index)) {
                    let mut names = vec![written];
                    for u in units_of(dim) {
                        if !names.contains(&u) {
                            names.push(u);
                        }
                    }
                    for u in names {
                        out.push(item(u, lsp::CompletionItemKind::UNIT, Some(dim.noun()), None));
                    }
                    return out;
                }
            }
            let wanted = match (path.as_slice(), key) {
                (["mission"], "robot") => Some(Kind::Robot),
                (["mission"], "world") => Some(Kind::World),
                (["robot"], "uav") => Some(Kind::Uav),
                (["robot"], "arm") => Some(Kind::Arm),
                _ => None,
            };
            for s in a.visible_items(f) {
                if wanted.is_none_or(|k| k == s.kind) && (wanted.is_some() || s.kind == Kind::Const) {
                    let decl = &a.files[s.file].name;
                    out.push(item(
                        s.name.clone(),
                        lsp::CompletionItemKind::VARIABLE,
                        Some(format!("{} in {decl}", s.kind.word())),
                        None,
                    ));
                }
            }
        }
    }
    out
}

/// The names of the waypoints of the `waypoints { ... }` block in `text` (read lexically, so that a
/// mission being edited, with syntax errors, still offers them).
pub fn waypoint_names(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let Some(start) = text.find("waypoints") else { return out };
    let rest = &text[start..];
    let Some(open) = rest.find('{') else { return out };
    let mut depth = 0usize;
    for line in rest[open + 1..].lines() {
        let code = line.split("//").next().unwrap_or("");
        if depth == 0 {
            let head = code.trim_start();
            let name: String = head.chars().take_while(|c| c.is_ascii_alphanumeric() || *c == '_').collect();
            if !name.is_empty() && head[name.len()..].trim_start().starts_with(':') {
                out.push(name);
            }
        }
        for c in code.chars() {
            match c {
                '{' => depth += 1,
                '}' if depth == 0 => return out,
                '}' => depth -= 1,
                _ => {}
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn context_names_the_enclosing_blocks() {
        let text = "mission m {\n  waypoints {\n    a: config { position: [0, 0, 1] m, ya";
        let ctx = context(text, text.len());
        assert_eq!(ctx.path, ["mission", "waypoints", "config"]);
        assert_eq!(ctx.before.trim(), "ya");
        let text = "world w {\n  obstacle t: tube { // a { in a comment\n    center: \"{\", len";
        assert_eq!(context(text, text.len()).path, ["world", "tube"]);
    }

    #[test]
    fn units_fit_the_dimension() {
        assert!(units_of(Dim::LENGTH).iter().any(|u| u == "cm"));
        assert!(units_of(Dim::VELOCITY).iter().any(|u| u == "m/s"));
        assert!(units_of(Dim::ANGULAR_ACCELERATION).iter().any(|u| u == "deg/s^2"));
        assert!(!units_of(Dim::LENGTH).iter().any(|u| u == "kg"));
        assert_eq!(example_dim("mass: 3.42 kg", 0).map(|d| d.0), Some(Dim::MASS));
        assert_eq!(example_dim("velocity: 180 deg/s", 0), Some((Dim::ANGULAR_VELOCITY, "deg/s".to_string())));
        let v = "velocity: [1 m/s, 1 m/s, 0.5 m/s, 90 deg/s]";
        assert_eq!(example_dim(v, 0).map(|d| d.0), Some(Dim::VELOCITY));
        assert_eq!(example_dim(v, 3).map(|d| d.0), Some(Dim::ANGULAR_VELOCITY));
        assert_eq!(example_dim("position: [0, 0, 1.2] m", 2).map(|d| d.0), Some(Dim::LENGTH));
    }

    #[test]
    fn numbers_have_twelve_significant_digits() {
        assert_eq!(number(3.5 * 0.01), "0.035");
        assert_eq!(number(1000.0), "1000");
        assert_eq!(number(30.0 * std::f64::consts::PI / 180.0), "0.523598775598");
    }
}
