//! One check of a document and what the editor features read from it: the compiler's output, every
//! file the check read (with its URI, syntax tree and line index), and an index of the declarations
//! (items, waypoints, obstacles, regions, constraints) and of the references to them, resolved as the
//! checker resolves names (a file's own items, then those of the files it `use`s directly).

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::Arc;

use amc_compiler::load::{self, LoadError, Loader};
use amc_compiler::{CheckOutput, stdlib};
use amc_grammar::ast::{self, ConstraintBody, Entry, Expr, ExprKind, Item, Label, TextRange, Value};
use lsp_types::Url;

use crate::text::LineIndex;

/// The URI scheme of the embedded standard library's read-only documents.
pub const STDLIB_SCHEME: &str = "amc-stdlib";
/// The URI scheme of the read-only documents holding `amc explain CODE`'s text.
pub const EXPLAIN_SCHEME: &str = "amc-explain";

/// The URI of the stdlib module `key` (`neo_arm3` → `amc-stdlib:/neo_arm3.mission`).
pub fn stdlib_uri(key: &str) -> Option<Url> {
    Url::parse(&format!("{STDLIB_SCHEME}:/{key}.mission")).ok()
}

/// The URI of the explanation of `code` (`amc-explain:/AMC0303`).
pub fn explain_uri(code: &str) -> Option<Url> {
    Url::parse(&format!("{EXPLAIN_SCHEME}:/{code}")).ok()
}

/// The text of a read-only virtual document: a stdlib module or a code's explanation.
pub fn virtual_text(uri: &Url) -> Option<String> {
    let name = uri.path().trim_start_matches('/');
    match uri.scheme() {
        STDLIB_SCHEME => stdlib::source(name.strip_suffix(".mission")?).map(str::to_string),
        EXPLAIN_SCHEME => amc_compiler::codes::lookup(name)
            .map(|c| format!("{}: {}\n\n{}\n", c.code, c.title, c.explanation.trim_end())),
        _ => None,
    }
}

/// The name the checker gets for a document: its path for `file:` URIs, the stdlib's display name
/// for `amc-stdlib:` ones, the URI itself otherwise (an unsaved, untitled buffer).
pub fn check_name(uri: &Url) -> String {
    if uri.scheme() == "file"
        && let Ok(p) = uri.to_file_path()
    {
        return load::normalize(&p.to_string_lossy());
    }
    if uri.scheme() == STDLIB_SCHEME {
        let key = uri.path().trim_start_matches('/').trim_end_matches(".mission");
        return stdlib::display_name(key);
    }
    uri.to_string()
}

/// The URI of a file named `name` in a check's source map.
pub fn uri_of(name: &str) -> Option<Url> {
    if let Some(key) = name.strip_prefix("stdlib/").and_then(|n| n.strip_suffix(".mission"))
        && stdlib::source(key).is_some()
    {
        return stdlib_uri(key);
    }
    if name.starts_with('/') {
        return Url::from_file_path(name).ok();
    }
    if let Ok(u) = Url::parse(name)
        && u.scheme().len() > 1
    {
        return Some(u);
    }
    let cwd = std::env::current_dir().unwrap_or_else(|_| PathBuf::from("/"));
    Url::from_file_path(cwd.join(name)).ok()
}

/// Reads the documents open in the editor from the editor, everything else through `disk` (the
/// caller's loader: the `amc` binary's file-system loader, which refuses files larger than
/// `MAX_FILE_BYTES`), so that the server itself does no file IO.
pub struct EditorLoader<'a> {
    /// Normalised path → text of every open `file:` document.
    pub open: &'a HashMap<String, String>,
    /// What is not open in the editor.
    pub disk: &'a dyn Loader,
}

impl Loader for EditorLoader<'_> {
    fn read(&self, path: &str) -> Result<Vec<u8>, LoadError> {
        match self.open.get(&load::normalize(path)) {
            Some(text) => Ok(text.as_bytes().to_vec()),
            None => self.disk.read(path),
        }
    }
}

/// What a symbol declares.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Kind {
    Const,
    Uav,
    Arm,
    Robot,
    World,
    Mission,
    Obstacle,
    Region,
    Waypoint,
    Constraint,
}

impl Kind {
    fn of_keyword(k: &str) -> Option<Kind> {
        Some(match k {
            "uav" => Kind::Uav,
            "arm" => Kind::Arm,
            "robot" => Kind::Robot,
            "world" => Kind::World,
            "mission" => Kind::Mission,
            _ => return None,
        })
    }

    pub fn word(self) -> &'static str {
        match self {
            Kind::Const => "const",
            Kind::Uav => "uav",
            Kind::Arm => "arm",
            Kind::Robot => "robot",
            Kind::World => "world",
            Kind::Mission => "mission",
            Kind::Obstacle => "obstacle",
            Kind::Region => "region",
            Kind::Waypoint => "waypoint",
            Kind::Constraint => "constraint",
        }
    }

    /// Declared at the top level of a file.
    pub fn is_item(self) -> bool {
        matches!(self, Kind::Const | Kind::Uav | Kind::Arm | Kind::Robot | Kind::World | Kind::Mission)
    }
}

/// A declaration.
#[derive(Debug, Clone)]
pub struct Symbol {
    pub kind: Kind,
    pub name: String,
    pub file: usize,
    pub name_range: TextRange,
    pub whole: TextRange,
    /// The item a waypoint, obstacle, region or constraint belongs to.
    pub parent: Option<usize>,
}

/// A use of a declared name.
#[derive(Debug, Clone, Copy)]
pub struct Reference {
    pub file: usize,
    pub range: TextRange,
    pub target: usize,
}

/// One file the check read.
#[derive(Debug)]
pub struct FileInfo {
    pub name: String,
    pub uri: Option<Url>,
    pub text: String,
    pub lines: LineIndex,
    pub module: Arc<ast::Module>,
    /// Files this one `use`s, by index.
    pub imports: Vec<usize>,
}

/// A checked document and its index.
#[derive(Debug)]
pub struct Analysis {
    pub out: CheckOutput,
    /// By the source map's `FileId`: the document is file 0.
    pub files: Vec<FileInfo>,
    pub symbols: Vec<Symbol>,
    pub references: Vec<Reference>,
}

impl Analysis {
    /// Checks `text` as the document `name`, reading imports through `loader`.
    pub fn new(name: &str, text: &str, loader: &dyn Loader) -> Analysis {
        let out = amc_compiler::check(name, text.as_bytes(), loader);
        let mut files: Vec<FileInfo> = out
            .sources
            .iter()
            .map(|(_, f)| {
                let stdlib_key = f.name.strip_prefix("stdlib/").and_then(|n| n.strip_suffix(".mission"));
                let module = match stdlib_key.and_then(stdlib::parsed) {
                    Some((m, _)) => m,
                    None => Arc::new(amc_grammar::parse(&f.text).module),
                };
                FileInfo {
                    name: f.name.clone(),
                    uri: uri_of(&f.name),
                    text: f.text.clone(),
                    lines: LineIndex::new(&f.text),
                    module,
                    imports: Vec::new(),
                }
            })
            .collect();
        let by_name: HashMap<String, usize> =
            files.iter().enumerate().map(|(i, f)| (load::normalize(&f.name), i)).collect();
        for f in &mut files {
            let module = Arc::clone(&f.module);
            for item in &module.items {
                let Item::Use(u) = item else { continue };
                let target = match &u.target {
                    ast::UseTarget::Stdlib { segments, .. } => {
                        let key: Vec<&str> = segments.iter().map(|s| s.text.as_str()).collect();
                        stdlib::display_name(&key.join("/"))
                    }
                    ast::UseTarget::File(s) => load::join_relative(&f.name, &s.value),
                };
                if let Some(&i) = by_name.get(&load::normalize(&target)) {
                    f.imports.push(i);
                }
            }
        }
        let mut a = Analysis { out, files, symbols: Vec::new(), references: Vec::new() };
        for f in 0..a.files.len() {
            a.collect_symbols(f);
        }
        for f in 0..a.files.len() {
            a.collect_references(f);
        }
        a
    }

    fn collect_symbols(&mut self, f: usize) {
        let module = Arc::clone(&self.files[f].module);
        for item in &module.items {
            match item {
                Item::Const(c) => self.symbols.push(Symbol {
                    kind: Kind::Const,
                    name: c.name.text.clone(),
                    file: f,
                    name_range: c.name.range,
                    whole: c.range,
                    parent: None,
                }),
                Item::Section(s) => {
                    let (Some(kind), Some(Label::Name(name))) = (Kind::of_keyword(&s.keyword.text), &s.label)
                    else {
                        continue;
                    };
                    let parent = self.symbols.len();
                    self.symbols.push(Symbol {
                        kind,
                        name: name.text.clone(),
                        file: f,
                        name_range: name.range,
                        whole: s.range,
                        parent: None,
                    });
                    for e in &s.body.entries {
                        match (kind, e) {
                            (Kind::World, Entry::Named(n)) => {
                                let kind = match n.keyword.text.as_str() {
                                    "obstacle" => Kind::Obstacle,
                                    "region" => Kind::Region,
                                    _ => continue,
                                };
                                self.symbols.push(Symbol {
                                    kind,
                                    name: n.name.text.clone(),
                                    file: f,
                                    name_range: n.name.range,
                                    whole: n.range,
                                    parent: Some(parent),
                                });
                            }
                            (Kind::Mission, Entry::Section(w)) if w.keyword.text == "waypoints" => {
                                for wp in &w.body.entries {
                                    if let Entry::Field(field) = wp {
                                        self.symbols.push(Symbol {
                                            kind: Kind::Waypoint,
                                            name: field.key.text.clone(),
                                            file: f,
                                            name_range: field.key.range,
                                            whole: field.range,
                                            parent: Some(parent),
                                        });
                                    }
                                }
                            }
                            (Kind::Mission, Entry::Constraint(c)) => self.symbols.push(Symbol {
                                kind: Kind::Constraint,
                                name: c.name.text.clone(),
                                file: f,
                                name_range: c.name.range,
                                whole: c.range,
                                parent: Some(parent),
                            }),
                            _ => {}
                        }
                    }
                }
                Item::Use(_) => {}
            }
        }
    }

    /// The top-level symbol `name` visible in file `f`: its own, then those of its direct imports
    /// (missions are not imported).
    pub fn resolve_item(&self, f: usize, name: &str) -> Option<usize> {
        let own = self.symbols.iter().position(|s| s.file == f && s.kind.is_item() && s.name == name);
        own.or_else(|| {
            self.files.get(f)?.imports.iter().find_map(|&i| {
                self.symbols.iter().position(|s| {
                    s.file == i && s.kind.is_item() && s.kind != Kind::Mission && s.name == name
                })
            })
        })
    }

    /// The symbols visible in file `f` at the top level, by kind.
    pub fn visible_items(&self, f: usize) -> Vec<&Symbol> {
        let mut out: Vec<&Symbol> = self.symbols.iter().filter(|s| s.file == f && s.kind.is_item()).collect();
        if let Some(file) = self.files.get(f) {
            for &i in &file.imports {
                out.extend(
                    self.symbols
                        .iter()
                        .filter(|s| s.file == i && s.kind.is_item() && s.kind != Kind::Mission),
                );
            }
        }
        out
    }

    /// The children of symbol `parent` of one kind.
    pub fn children(&self, parent: usize, kind: Kind) -> impl Iterator<Item = (usize, &Symbol)> {
        self.symbols.iter().enumerate().filter(move |(_, s)| s.parent == Some(parent) && s.kind == kind)
    }

    fn collect_references(&mut self, f: usize) {
        let module = Arc::clone(&self.files[f].module);
        for item in &module.items {
            match item {
                Item::Const(c) => self.walk_expr(f, &c.value),
                Item::Section(s) => {
                    let me = match &s.label {
                        Some(Label::Name(n)) => self
                            .symbols
                            .iter()
                            .position(|x| x.file == f && x.kind.is_item() && x.name_range == n.range),
                        _ => None,
                    };
                    let mission = me.filter(|&i| self.symbols[i].kind == Kind::Mission);
                    self.walk_block(f, &s.body, mission);
                }
                Item::Use(_) => {}
            }
        }
    }

    fn push_ref(&mut self, f: usize, range: TextRange, target: Option<usize>) {
        if let Some(target) = target {
            self.references.push(Reference { file: f, range, target });
        }
    }

    fn walk_block(&mut self, f: usize, block: &ast::Block, mission: Option<usize>) {
        for e in &block.entries {
            match e {
                Entry::Field(field) => self.walk_value(f, &field.value, mission),
                Entry::Named(n) => self.walk_value(f, &n.value, mission),
                Entry::Section(s) => self.walk_block(f, &s.body, mission),
                Entry::Row(r) => {
                    for c in &r.cells {
                        if let ast::Cell::Expr(e) = c {
                            self.walk_expr(f, e);
                        }
                    }
                }
                Entry::Constraint(c) => {
                    match &c.body {
                        ConstraintBody::Region { region, .. } => {
                            if let Some(first) = region.segments.first() {
                                let target = self.resolve_region(f, mission, &first.text);
                                self.push_ref(f, first.range, target);
                            }
                        }
                        ConstraintBody::Height { bound, .. } => self.walk_expr(f, bound),
                        ConstraintBody::Clearance { min, .. } => self.walk_expr(f, min),
                    }
                    if let (Some(d), Some(m)) = (&c.during, mission) {
                        for id in [&d.from, &d.to] {
                            let target = self
                                .children(m, Kind::Waypoint)
                                .find(|(_, s)| s.name == id.text)
                                .map(|(i, _)| i);
                            self.push_ref(f, id.range, target);
                        }
                    }
                }
            }
        }
    }

    /// The obstacle or region `name` of the mission's world (or of any world visible in `f`).
    fn resolve_region(&self, f: usize, mission: Option<usize>, name: &str) -> Option<usize> {
        let world = mission.and_then(|m| self.world_of(m));
        let worlds: Vec<usize> = match world {
            Some(w) => vec![w],
            None => self
                .visible_items(f)
                .iter()
                .filter(|s| s.kind == Kind::World)
                .filter_map(|s| self.symbols.iter().position(|x| std::ptr::eq(x, *s)))
                .collect(),
        };
        worlds.into_iter().find_map(|w| {
            self.symbols.iter().position(|s| {
                s.parent == Some(w) && matches!(s.kind, Kind::Obstacle | Kind::Region) && s.name == name
            })
        })
    }

    /// The world a mission names in its `world:` field.
    pub fn world_of(&self, mission: usize) -> Option<usize> {
        let m = self.symbols.get(mission)?;
        let module = &self.files.get(m.file)?.module;
        let section = module.items.iter().find_map(|i| match i {
            Item::Section(s) if s.range == m.whole => Some(s),
            _ => None,
        })?;
        let name = section.body.entries.iter().find_map(|e| match e {
            Entry::Field(field) if field.key.text == "world" => match &field.value {
                Value::Expr(Expr { kind: ExprKind::Path(p), .. }) => {
                    p.segments.first().map(|s| s.text.clone())
                }
                _ => None,
            },
            _ => None,
        })?;
        self.resolve_item(m.file, &name).filter(|&w| self.symbols[w].kind == Kind::World)
    }

    fn walk_value(&mut self, f: usize, v: &Value, mission: Option<usize>) {
        match v {
            Value::Object(o) => self.walk_block(f, &o.body, mission),
            Value::Expr(e) => self.walk_expr(f, e),
        }
    }

    fn walk_expr(&mut self, f: usize, e: &Expr) {
        match &e.kind {
            ExprKind::Path(p) => {
                if let Some(first) = p.segments.first() {
                    let target = self.resolve_item(f, &first.text);
                    self.push_ref(f, first.range, target);
                }
            }
            ExprKind::Vector(items) => items.iter().for_each(|i| self.walk_expr(f, i)),
            ExprKind::Paren(inner) => self.walk_expr(f, inner),
            ExprKind::Sum { first, rest } => {
                self.walk_expr(f, first);
                rest.iter().for_each(|(_, t)| self.walk_expr(f, t));
            }
            ExprKind::Product { first, rest } => {
                self.walk_expr(f, first);
                for step in rest {
                    if let ast::ProductStep::Op { operand, .. } = step {
                        self.walk_expr(f, operand);
                    }
                }
            }
            ExprKind::Signed { operand, .. } => self.walk_expr(f, operand),
            ExprKind::Power { base, .. } => self.walk_expr(f, base),
            ExprKind::Number { .. } | ExprKind::String(_) => {}
        }
    }

    /// The symbol at byte `offset` of file `f`: the one declared or referenced there.
    pub fn symbol_at(&self, f: usize, offset: usize) -> Option<usize> {
        let inside = |r: &TextRange| r.start <= offset && offset <= r.end;
        self.references
            .iter()
            .find(|r| r.file == f && inside(&r.range))
            .map(|r| r.target)
            .or_else(|| self.symbols.iter().position(|s| s.file == f && inside(&s.name_range)))
    }

    /// The file index of `uri` among the files read.
    pub fn file_of(&self, uri: &Url) -> Option<usize> {
        self.files.iter().position(|f| f.uri.as_ref() == Some(uri))
    }
}
