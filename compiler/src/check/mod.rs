//! The checker: loads a file and its imports, resolves names, evaluates constants, and lowers robots,
//! worlds and the mission into the runtime model, reporting every problem as a [`Diagnostic`].
//!
//! Phases, in order: `Checker::load` parses the entry file and, breadth first, every file it imports
//! (the stdlib from memory, others through the [`Loader`]); `Checker::build_scopes` collects each
//! file's declarations and imported names; lowering (`robot`, `world`, `mission`, `settings`) converts
//! sections into model values in SI units, filling defaults; `lints` then checks the lowered mission as
//! a whole (limits, workspace, reach, constraints at waypoints, costs, unused definitions).

use std::rc::Rc;
use std::sync::Arc;

use amc_grammar::ast::{self, Item, TextRange};
use amc_grammar::{SyntaxError, SyntaxErrorKind};

use crate::codes::{io as iocodes, names, syntax};
use crate::diagnostics::{Diagnostic, FileId, SourceMap, Span};
use crate::load::{self, LoadError, Loader};
use crate::stdlib;
use crate::suggest;

pub(crate) mod geometry;
pub(crate) mod lints;
pub(crate) mod mesh;
pub(crate) mod mission;
pub(crate) mod read;
pub mod recorded;
pub(crate) mod robot;
pub mod schema;
pub(crate) mod settings;
pub(crate) mod slips;
pub mod sweep;
pub mod units;
pub(crate) mod value;

/// The SI factor and dimension of a unit expression (for tools such as the language server's hover).
pub use value::unit_value;
pub(crate) mod world;

use value::Val;

/// The checker's maps and sets, hashed by foldhash's fast hasher (SipHash was 9 % of checking a file of
/// many names); none is iterated into output unsorted.
pub(crate) type HashMap<K, V> = std::collections::HashMap<K, V, foldhash::fast::RandomState>;
pub(crate) type HashSet<K> = std::collections::HashSet<K, foldhash::fast::RandomState>;

/// Words with a meaning of their own in the language, which no item may take as its name.
const KEYWORDS: &[&str] = &["use", "const", "constraint", "during", "inside", "outside", "true", "false"];

/// At most this many files take part in one check (the entry and everything it imports).
const MAX_MODULES: usize = 256;

/// A top-level item: which module, which item of its syntax tree.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub(crate) struct ItemKey {
    pub module: usize,
    pub item: usize,
}

/// What a top-level declaration declares.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(crate) enum ItemKind {
    Const,
    Uav,
    Arm,
    Robot,
    World,
    Mission,
}

impl ItemKind {
    fn from_keyword(k: &str) -> Option<ItemKind> {
        Some(match k {
            "uav" => ItemKind::Uav,
            "arm" => ItemKind::Arm,
            "robot" => ItemKind::Robot,
            "world" => ItemKind::World,
            "mission" => ItemKind::Mission,
            _ => return None,
        })
    }

    /// With an article: "a uav", "an arm".
    pub fn noun(self) -> &'static str {
        match self {
            ItemKind::Const => "a constant",
            ItemKind::Uav => "a uav",
            ItemKind::Arm => "an arm",
            ItemKind::Robot => "a robot",
            ItemKind::World => "a world",
            ItemKind::Mission => "a mission",
        }
    }

    pub fn keyword(self) -> &'static str {
        match self {
            ItemKind::Const => "const",
            ItemKind::Uav => "uav",
            ItemKind::Arm => "arm",
            ItemKind::Robot => "robot",
            ItemKind::World => "world",
            ItemKind::Mission => "mission",
        }
    }
}

/// A declaration in a module.
#[derive(Debug, Clone)]
pub(crate) struct Decl {
    pub name: String,
    pub name_range: TextRange,
    pub kind: ItemKind,
    pub item: usize,
}

/// A `use` of a module.
#[derive(Debug, Clone)]
pub(crate) struct Import {
    pub range: TextRange,
    /// The module it resolved to, if it did.
    pub module: Option<usize>,
}

/// A name visible in a module.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ScopeEntry {
    pub key: ItemKey,
    /// Index into the module's imports when the name is imported.
    pub via_import: Option<usize>,
}

/// One loaded file.
#[derive(Debug)]
pub(crate) struct ModuleInfo {
    pub file: FileId,
    /// The resolved path (`stdlib/x.mission` for the stdlib); relative imports resolve against it.
    pub path: String,
    pub embedded: bool,
    pub ast: Arc<ast::Module>,
    pub imports: Vec<Import>,
    pub decls: Vec<Decl>,
    /// Item index → index into `decls`.
    pub decl_of_item: HashMap<usize, usize>,
    pub scope: HashMap<String, ScopeEntry>,
}

/// State of a constant's evaluation.
#[derive(Debug, Clone)]
enum ConstState {
    InProgress,
    Done(Option<Val>),
}

/// The state of one check run.
pub(crate) struct Checker<'l> {
    loader: &'l dyn Loader,
    pub sources: SourceMap,
    pub diags: Vec<Diagnostic>,
    pub modules: Vec<ModuleInfo>,
    by_path: HashMap<String, usize>,
    consts: HashMap<ItemKey, ConstState>,
    const_depth: usize,
    /// Items referenced from anywhere (for unused-definition warnings).
    pub used: HashSet<ItemKey>,
    /// (module, import index) pairs through which a name was resolved.
    used_imports: HashSet<(usize, usize)>,
    pub lowered: robot::LoweredItems,
    /// Errors among `diags`.
    errors: usize,
    /// Names of the items that failed to parse, in any file.
    broken_names: HashSet<String>,
    /// Name → the first two modules that declare it (not as a mission), in load order: for import
    /// hints (a module's own declaration needs the other).
    declared_in: HashMap<String, (usize, Option<usize>)>,
    /// Per module and kind, the names of that kind in scope, prepared for suggestions.
    scope_names: HashMap<(usize, ItemKind), Rc<suggest::Index>>,
}

impl<'l> Checker<'l> {
    pub fn new(loader: &'l dyn Loader) -> Checker<'l> {
        Checker {
            loader,
            sources: SourceMap::new(),
            diags: Vec::new(),
            modules: Vec::new(),
            by_path: HashMap::default(),
            consts: HashMap::default(),
            const_depth: 0,
            used: HashSet::default(),
            used_imports: HashSet::default(),
            lowered: robot::LoweredItems::default(),
            errors: 0,
            broken_names: HashSet::default(),
            declared_in: HashMap::default(),
            scope_names: HashMap::default(),
        }
    }

    pub fn report(&mut self, d: Diagnostic) {
        if d.severity == crate::diagnostics::Severity::Error {
            self.errors += 1;
        }
        self.diags.push(d);
    }

    /// Whether an item called `name` failed to parse in some file: its syntax errors are reported, and
    /// a reference to it is not reported as unknown too.
    pub(crate) fn is_broken_name(&self, name: &str) -> bool {
        self.broken_names.contains(name)
    }

    /// Errors reported so far.
    pub(crate) fn error_count(&self) -> usize {
        self.errors
    }

    /// `value`, or `placeholder` in its place when it is missing and an error was reported since
    /// `errors_before` (reading it, or the item it belongs to): for values that only the dynamics read
    /// (masses, inertias, rate and torque limits), so that one bad value does not hide the mission's
    /// other problems. The file has an error either way and is never built; a value missing with no
    /// error reported stays missing.
    pub(crate) fn or_placeholder<T>(
        &self,
        errors_before: usize,
        value: Option<T>,
        placeholder: T,
    ) -> Option<T> {
        match value {
            None if self.error_count() > errors_before => Some(placeholder),
            other => other,
        }
    }

    pub fn span(&self, m: usize, r: TextRange) -> Span {
        let file = self.modules.get(m).map_or(FileId(0), |mi| mi.file);
        Span::new(file, r.start, r.end)
    }

    pub fn ast(&self, m: usize) -> Arc<ast::Module> {
        self.modules.get(m).map_or_else(|| Arc::new(ast::Module::default()), |mi| Arc::clone(&mi.ast))
    }

    pub fn loader(&self) -> &'l dyn Loader {
        self.loader
    }

    /// The resolved path of module `m`.
    pub fn module_path(&self, m: usize) -> &str {
        self.modules.get(m).map_or("", |mi| mi.path.as_str())
    }

    // ------------------------------------------------------------------------------------------
    // Loading

    /// Adds the entry file and loads everything it imports. Returns the entry module, or `None` when the
    /// entry is not UTF-8 (reported).
    pub fn load(&mut self, name: &str, bytes: &[u8]) -> Option<usize> {
        let text = match std::str::from_utf8(bytes) {
            Ok(t) => without_bom(t).to_string(),
            Err(e) => {
                let lossy = String::from_utf8_lossy(bytes).into_owned();
                let file = self.sources.add(name, lossy);
                let at = e.valid_up_to();
                self.report(
                    Diagnostic::error(&iocodes::NOT_UTF8, format!("`{name}` is not valid UTF-8"))
                        .at(Span::new(file, at, at), format!("invalid byte at offset {at}"))
                        .with_help("mission files are UTF-8 text; re-save the file as UTF-8"),
                );
                return None;
            }
        };
        let parsed = amc_grammar::parse(&text);
        let entry = self.add_module(
            load::normalize(name),
            name.to_string(),
            text,
            false,
            Arc::new(parsed.module),
            parsed.errors,
        );
        let mut next = entry;
        while next < self.modules.len() {
            self.load_imports(next);
            next += 1;
        }
        self.report_cycles();
        Some(entry)
    }

    fn add_module(
        &mut self,
        path: String,
        display: String,
        text: String,
        embedded: bool,
        ast: Arc<ast::Module>,
        errors: Vec<SyntaxError>,
    ) -> usize {
        let file = self.sources.add(display, text);
        let m = self.modules.len();
        self.by_path.insert(path.clone(), m);
        self.broken_names.extend(ast.broken.iter().filter_map(|b| b.name.clone()));
        self.modules.push(ModuleInfo {
            file,
            path,
            embedded,
            ast,
            imports: Vec::new(),
            decls: Vec::new(),
            decl_of_item: HashMap::default(),
            scope: HashMap::default(),
        });
        for e in errors {
            self.report_syntax(m, e);
        }
        m
    }

    fn report_syntax(&mut self, m: usize, e: SyntaxError) {
        let file = self.modules.get(m).map_or(FileId(0), |mi| mi.file);
        self.report(syntax_diagnostic(file, e));
    }

    fn load_imports(&mut self, m: usize) {
        let ast = self.ast(m);
        for item in &ast.items {
            let Item::Use(u) = item else { continue };
            let module = self.resolve_use(m, u);
            if let Some(mi) = self.modules.get_mut(m) {
                mi.imports.push(Import { range: u.range, module });
            }
        }
    }

    fn resolve_use(&mut self, m: usize, u: &ast::UseItem) -> Option<usize> {
        let importer_embedded = self.modules.get(m).is_some_and(|mi| mi.embedded);
        let (path, embedded_key, target_range) = match &u.target {
            ast::UseTarget::Stdlib { segments, range } => {
                let key: Vec<&str> = segments.iter().map(|s| s.text.as_str()).collect();
                let key = key.join("/");
                (stdlib::display_name(&key), Some(key), *range)
            }
            ast::UseTarget::File(s) => {
                let base = self.module_path(m).to_string();
                let joined = load::join_relative(&base, &s.value);
                if importer_embedded {
                    let key = joined
                        .strip_prefix("stdlib/")
                        .and_then(|k| k.strip_suffix(".mission"))
                        .map(String::from);
                    (joined, key, s.range)
                } else {
                    (joined, None, s.range)
                }
            }
        };
        if let Some(&existing) = self.by_path.get(&path) {
            return Some(existing);
        }
        if self.modules.len() >= MAX_MODULES {
            let span = self.span(m, target_range);
            self.report(
                Diagnostic::error(
                    &names::UNKNOWN_MODULE,
                    format!("more than {MAX_MODULES} files are imported"),
                )
                .at(span, "not loaded"),
            );
            return None;
        }
        if let Some(key) = embedded_key {
            let Some(text) = stdlib::source(&key) else {
                let span = self.span(m, target_range);
                let shown = key.replace('/', "::");
                let mut d =
                    Diagnostic::error(&names::UNKNOWN_MODULE, format!("there is no stdlib module `{shown}`"))
                        .at(span, "not in the standard library");
                d = match suggest::closest(&key, stdlib::modules()) {
                    Some(s) => d
                        .with_help(format!("did you mean `stdlib::{}`?", s.replace('/', "::")))
                        .with_suggestion(span, format!("stdlib::{}", s.replace('/', "::"))),
                    None => d.with_help(format!(
                        "the stdlib modules are {}",
                        suggest::one_of(&stdlib::modules().collect::<Vec<_>>())
                    )),
                };
                self.report(d);
                return None;
            };
            let (module, errors) = stdlib::parsed(&key).unwrap_or_else(|| {
                let p = amc_grammar::parse(text);
                (Arc::new(p.module), p.errors)
            });
            return Some(self.add_module(path.clone(), path, text.to_string(), true, module, errors));
        }
        let span = self.span(m, target_range);
        match self.loader.read(&path) {
            Ok(bytes) => match String::from_utf8(bytes) {
                Ok(text) => {
                    let text = match without_bom(&text) {
                        t if t.len() < text.len() => t.to_string(),
                        _ => text,
                    };
                    let parsed = amc_grammar::parse(&text);
                    Some(self.add_module(
                        path.clone(),
                        path,
                        text,
                        false,
                        Arc::new(parsed.module),
                        parsed.errors,
                    ))
                }
                Err(_) => {
                    self.report(
                        Diagnostic::error(&iocodes::NOT_UTF8, format!("`{path}` is not valid UTF-8"))
                            .at(span, "imported here")
                            .with_help("mission files are UTF-8 text"),
                    );
                    None
                }
            },
            Err(LoadError::NotFound) => {
                self.report(
                    Diagnostic::error(&names::UNKNOWN_MODULE, format!("cannot find `{path}`"))
                        .at(span, "imported here")
                        .with_help("paths in `use` are relative to the file that contains the `use`"),
                );
                None
            }
            Err(LoadError::TooLarge { size, limit }) => {
                self.report(
                    Diagnostic::error(
                        &iocodes::FILE_TOO_LARGE,
                        format!("`{path}` is {size} bytes (limit {limit})"),
                    )
                    .at(span, "imported here"),
                );
                None
            }
            Err(LoadError::Other(why)) => {
                self.report(
                    Diagnostic::error(&iocodes::CANNOT_READ_FILE, format!("cannot read `{path}`: {why}"))
                        .at(span, "imported here"),
                );
                None
            }
        }
    }

    /// Reports each `use` that closes a cycle of imports.
    fn report_cycles(&mut self) {
        // Iterative DFS with colours: 0 new, 1 on the stack, 2 done.
        let n = self.modules.len();
        let mut colour = vec![0u8; n];
        let mut found: Vec<(usize, usize, Vec<usize>)> = Vec::new();
        for root in 0..n {
            if colour[root] != 0 {
                continue;
            }
            let mut stack: Vec<(usize, usize)> = vec![(root, 0)];
            colour[root] = 1;
            while let Some(&mut (m, ref mut next)) = stack.last_mut() {
                let imports: Vec<Option<usize>> = self.modules[m].imports.iter().map(|i| i.module).collect();
                if *next >= imports.len() {
                    colour[m] = 2;
                    stack.pop();
                    continue;
                }
                let idx = *next;
                *next += 1;
                let Some(target) = imports[idx] else { continue };
                match colour[target] {
                    0 => {
                        colour[target] = 1;
                        stack.push((target, 0));
                    }
                    1 => {
                        let start = stack.iter().position(|(s, _)| *s == target).unwrap_or(0);
                        let chain: Vec<usize> =
                            stack[start..].iter().map(|(s, _)| *s).chain([target]).collect();
                        found.push((m, idx, chain));
                    }
                    _ => {}
                }
            }
        }
        for (m, idx, chain) in found {
            let range = self.modules[m].imports[idx].range;
            let names: Vec<String> = chain.iter().map(|c| self.modules[*c].path.clone()).collect();
            let span = self.span(m, range);
            self.report(
                Diagnostic::error(&names::IMPORT_CYCLE, "these files import each other in a cycle")
                    .at(span, "this import closes the cycle")
                    .with_help(format!(
                        "{}; move the shared items into a file both import",
                        names.join(" → ")
                    )),
            );
            // Break the cycle so that name resolution terminates trivially.
            if let Some(i) = self.modules[m].imports.get_mut(idx) {
                i.module = None;
            }
        }
    }

    // ------------------------------------------------------------------------------------------
    // Scopes

    /// Collects every module's declarations, then its visible names (own declarations first, then
    /// the declarations of the modules it imports).
    pub fn build_scopes(&mut self) {
        for m in 0..self.modules.len() {
            self.collect_decls(m);
            for d in self.modules[m].decls.iter().filter(|d| d.kind != ItemKind::Mission) {
                self.declared_in
                    .entry(d.name.clone())
                    .and_modify(|(first, second)| {
                        if *first != m && second.is_none() {
                            *second = Some(m);
                        }
                    })
                    .or_insert((m, None));
            }
        }
        for m in 0..self.modules.len() {
            self.collect_scope(m);
        }
    }

    fn collect_decls(&mut self, m: usize) {
        let ast = self.ast(m);
        let mut decls = Vec::new();
        let mut first_of: HashMap<String, TextRange> = HashMap::default();
        for (i, item) in ast.items.iter().enumerate() {
            let (name, kind) = match item {
                Item::Use(_) => continue,
                Item::Const(c) => (c.name.clone(), ItemKind::Const),
                Item::Section(s) => {
                    let Some(kind) = ItemKind::from_keyword(&s.keyword.text) else {
                        let span = self.span(m, s.keyword.range);
                        let kinds = ["uav", "arm", "robot", "world", "mission"];
                        let mut d = Diagnostic::error(
                            &syntax::UNKNOWN_ITEM_KIND,
                            format!("`{}` is not a kind of item", s.keyword.text),
                        )
                        .at(span, "unknown item kind");
                        d = match suggest::closest(&s.keyword.text, kinds) {
                            Some(k) => d.with_help(format!("did you mean `{k}`?")),
                            None => d.with_help(format!(
                                "a file holds `use`, `const`, {}",
                                suggest::one_of(&kinds)
                            )),
                        };
                        self.report(d);
                        continue;
                    };
                    match &s.label {
                        Some(ast::Label::Name(n)) => (n.clone(), kind),
                        other => {
                            let span = self.span(m, other.as_ref().map_or(s.keyword.range, |l| l.range()));
                            self.report(
                                Diagnostic::error(
                                    &syntax::SYNTAX_ERROR,
                                    format!("{} needs a name", kind.noun()),
                                )
                                .at(span, "expected a name here")
                                .with_help(format!("write `{} my_name {{ ... }}`", kind.keyword())),
                            );
                            continue;
                        }
                    }
                }
            };
            // Keywords name nothing; constants stand for values, so they may not look like a unit or
            // `pi` either.
            let keyword = KEYWORDS.contains(&name.text.as_str());
            if keyword || kind == ItemKind::Const && (name.text == "pi" || units::unit(&name.text).is_some())
            {
                let what = if keyword {
                    "a keyword of the language".to_string()
                } else if name.text == "pi" {
                    "the constant π".to_string()
                } else {
                    format!("the unit `{}`", name.text)
                };
                let span = self.span(m, name.range);
                self.report(
                    Diagnostic::error(
                        &names::RESERVED_NAME,
                        format!("`{}` is reserved: it is {what}", name.text),
                    )
                    .at(span, "reserved name")
                    .with_help("pick another name"),
                );
                continue;
            }
            if let Some(&prev) = first_of.get(name.text.as_str()) {
                let span = self.span(m, name.range);
                let first = self.span(m, prev);
                self.report(
                    Diagnostic::error(&names::DUPLICATE_NAME, format!("`{}` is defined twice", name.text))
                        .at(span, "second definition")
                        .with_label(first, "first defined here")
                        .with_help("names of items must be unique in a file and in the files it imports"),
                );
                continue;
            }
            first_of.insert(name.text.clone(), name.range);
            decls.push(Decl { name: name.text.clone(), name_range: name.range, kind, item: i });
        }
        if let Some(mi) = self.modules.get_mut(m) {
            mi.decl_of_item = decls.iter().enumerate().map(|(k, d)| (d.item, k)).collect();
            mi.decls = decls;
        }
    }

    fn collect_scope(&mut self, m: usize) {
        let mut scope: HashMap<String, ScopeEntry> = HashMap::default();
        let decls = self.modules[m].decls.clone();
        for d in &decls {
            scope.insert(
                d.name.clone(),
                ScopeEntry { key: ItemKey { module: m, item: d.item }, via_import: None },
            );
        }
        let imports = self.modules[m].imports.clone();
        for (idx, imp) in imports.iter().enumerate() {
            let Some(target) = imp.module else { continue };
            let theirs = self.modules[target].decls.clone();
            for d in theirs.iter().filter(|d| d.kind != ItemKind::Mission) {
                let key = ItemKey { module: target, item: d.item };
                if let Some(existing) = scope.get(&d.name) {
                    if existing.key == key {
                        continue;
                    }
                    let span = self.span(m, imp.range);
                    let mut diag = Diagnostic::error(
                        &names::DUPLICATE_NAME,
                        format!(
                            "`{}` is imported from `{}` but is already defined",
                            d.name, self.modules[target].path
                        ),
                    )
                    .at(span, format!("imports another `{}`", d.name));
                    diag = match existing.via_import {
                        None => {
                            let r =
                                decls.iter().find(|x| x.name == d.name).map_or(imp.range, |x| x.name_range);
                            diag.with_label(self.span(m, r), "defined here")
                        }
                        Some(other) => {
                            diag.with_label(self.span(m, imports[other].range), "first imported here")
                        }
                    };
                    self.report(diag.with_help("rename one of them"));
                    continue;
                }
                scope.insert(d.name.clone(), ScopeEntry { key, via_import: Some(idx) });
            }
        }
        if let Some(mi) = self.modules.get_mut(m) {
            mi.scope = scope;
        }
    }

    /// Resolves `name` in module `m`, marking it (and the import it came through) as used.
    pub fn lookup(&mut self, m: usize, name: &str) -> Option<ItemKey> {
        let entry = *self.modules.get(m)?.scope.get(name)?;
        if let Some(idx) = entry.via_import {
            self.used_imports.insert((m, idx));
        }
        self.used.insert(entry.key);
        Some(entry.key)
    }

    pub fn decl(&self, key: ItemKey) -> Option<&Decl> {
        let mi = self.modules.get(key.module)?;
        mi.decls.get(*mi.decl_of_item.get(&key.item)?)
    }

    pub fn is_const(&self, key: ItemKey) -> bool {
        self.decl(key).is_some_and(|d| d.kind == ItemKind::Const)
    }

    pub fn item_kind(&self, key: ItemKey) -> Option<ItemKind> {
        self.decl(key).map(|d| d.kind)
    }

    pub fn item_kind_name(&self, key: ItemKey) -> &'static str {
        self.item_kind(key).map_or("an item", ItemKind::noun)
    }

    /// Where `name` is declared in a loaded file that `m` does not import, as an import hint.
    pub fn import_hint(&self, m: usize, name: &str) -> Option<String> {
        let target = match self.declared_in.get(name)? {
            (first, _) if *first != m => *first,
            (_, second) => (*second)?,
        };
        let mi = self.modules.get(target)?;
        let how = match mi.path.strip_prefix("stdlib/").and_then(|p| p.strip_suffix(".mission")) {
            Some(key) if mi.embedded => format!("`use stdlib::{}`", key.replace('/', "::")),
            _ => format!("`use \"{}\"` (relative to this file)", mi.path),
        };
        Some(format!("`{name}` is declared in `{}`, which this file does not import: add {how}", mi.path))
    }

    /// Names of the items of `kind` visible in `m` (sorted, prepared for suggestions; the constants
    /// include `pi`), built once per module and kind: a file with many unknown names costs one pass
    /// over its scope, not one each.
    pub fn names_of_kind(&mut self, m: usize, kind: ItemKind) -> Rc<suggest::Index> {
        if let Some(index) = self.scope_names.get(&(m, kind)) {
            return Rc::clone(index);
        }
        let names: Vec<String> = self.modules.get(m).map_or_else(Vec::new, |mi| {
            mi.scope
                .iter()
                .filter(|(_, e)| self.item_kind(e.key) == Some(kind))
                .map(|(n, _)| n.clone())
                .collect()
        });
        let names = if kind == ItemKind::Const {
            names.into_iter().chain(["pi".to_string()]).collect()
        } else {
            names
        };
        let index = Rc::new(suggest::Index::new(names));
        self.scope_names.insert((m, kind), Rc::clone(&index));
        index
    }

    /// The value of a constant, evaluated once. `use_site` is where it is referenced (for cycles).
    pub fn const_value(&mut self, key: ItemKey, use_site: Option<(usize, TextRange)>) -> Option<Val> {
        match self.consts.get(&key) {
            Some(ConstState::Done(v)) => return v.clone(),
            Some(ConstState::InProgress) => {
                let (m, r) = use_site.unwrap_or((key.module, TextRange::default()));
                let name = self.decl(key).map_or(String::new(), |d| d.name.clone());
                let def = self.decl(key).map(|d| self.span(key.module, d.name_range));
                let mut d = Diagnostic::error(
                    &names::CONSTANT_CYCLE,
                    format!("`{name}` is defined in terms of itself"),
                )
                .at(self.span(m, r), "this reference leads back to the constant being defined");
                if let Some(def) = def {
                    d = d.with_label(def, "defined here");
                }
                self.report(d.with_help("break the cycle by giving one constant a value of its own"));
                return None;
            }
            None => {}
        }
        if self.const_depth >= value::MAX_CONST_DEPTH {
            let (m, r) = use_site.unwrap_or((key.module, TextRange::default()));
            self.report(
                Diagnostic::error(
                    &names::CONSTANT_CYCLE,
                    format!("constants refer to constants more than {} levels deep", value::MAX_CONST_DEPTH),
                )
                .at(self.span(m, r), "too deep"),
            );
            return None;
        }
        self.consts.insert(key, ConstState::InProgress);
        self.const_depth += 1;
        let ast = self.ast(key.module);
        let value = match ast.items.get(key.item) {
            Some(Item::Const(c)) => self.eval(key.module, &c.value),
            _ => None,
        };
        self.const_depth -= 1;
        self.consts.insert(key, ConstState::Done(value.clone()));
        value
    }

    /// Warnings for imports, constants and items of the entry module that nothing uses.
    pub fn report_unused(&mut self, entry: usize) {
        let imports = self.modules[entry].imports.clone();
        for (idx, imp) in imports.iter().enumerate() {
            if imp.module.is_some() && !self.used_imports.contains(&(entry, idx)) {
                let span = self.span(entry, imp.range);
                self.report(
                    Diagnostic::warning(&names::UNUSED_DEFINITION, "nothing from this import is used")
                        .at(span, "unused import")
                        .with_help("remove the `use`"),
                );
            }
        }
        let decls = self.modules[entry].decls.clone();
        for d in decls.iter().filter(|d| d.kind != ItemKind::Mission) {
            if !self.used.contains(&ItemKey { module: entry, item: d.item }) {
                let span = self.span(entry, d.name_range);
                self.report(
                    Diagnostic::warning(
                        &names::UNUSED_DEFINITION,
                        format!("{} `{}` is never used", d.kind.keyword(), d.name),
                    )
                    .at(span, "never used by the mission")
                    .with_help("remove it, or move it into a library file that missions import"),
                );
            }
        }
    }
}

// ----------------------------------------------------------------------------------------------
// The whole run

/// Everything a check produces; see [`crate::check`].
pub(crate) struct RunOutput {
    pub sources: SourceMap,
    pub diagnostics: Vec<Diagnostic>,
    pub mission: Option<mission::LoweredMission>,
    pub library: crate::Library,
}

impl Checker<'_> {
    /// Checks the entry file `name` with contents `bytes`.
    pub(crate) fn run(mut self, name: &str, bytes: &[u8]) -> RunOutput {
        let mut lowered_mission = None;
        let mut library = crate::Library::default();
        if let Some(entry) = self.load(name, bytes) {
            self.build_scopes();
            let missions: Vec<Decl> =
                self.modules[entry].decls.iter().filter(|d| d.kind == ItemKind::Mission).cloned().collect();
            for extra in missions.iter().skip(1) {
                let span = self.span(entry, extra.name_range);
                let first = missions.first().map(|f| self.span(entry, f.name_range));
                let mut d = Diagnostic::error(&names::MISPLACED_MISSION, "a file holds at most one mission")
                    .at(span, "second mission");
                if let Some(first) = first {
                    d = d.with_label(first, "first mission");
                }
                self.report(d.with_help("put each mission in its own file"));
            }
            for m in 0..self.modules.len() {
                if m == entry {
                    continue;
                }
                let decls = self.modules[m].decls.clone();
                for d in decls.iter().filter(|d| d.kind == ItemKind::Mission) {
                    let span = self.span(m, d.name_range);
                    self.report(
                        Diagnostic::error(&names::MISPLACED_MISSION, "an imported file cannot hold a mission")
                            .at(span, "mission in an imported file")
                            .with_help("imported files are libraries of robots, worlds and constants; move the mission out"),
                    );
                }
            }
            if let Some(first) = missions.first() {
                let key = ItemKey { module: entry, item: first.item };
                lowered_mission = self.lower_mission(key);
                if let Some(lm) = &lowered_mission {
                    self.lint_mission(lm);
                }
            }
            // Everything the entry file declares is checked, used or not (and is its library); so is
            // everything the files it imports declare (the embedded stdlib is known to check).
            let imported = (0..self.modules.len()).filter(|&m| m != entry && !self.modules[m].embedded);
            for m in std::iter::once(entry).chain(imported.collect::<Vec<_>>()) {
                let decls = self.modules[m].decls.clone();
                let own = m == entry;
                for d in &decls {
                    let key = ItemKey { module: m, item: d.item };
                    match d.kind {
                        ItemKind::Const => {
                            let _ = self.const_value(key, None);
                        }
                        ItemKind::Uav => {
                            if let Some(u) = self.lower_uav(key).filter(|_| own) {
                                library.uavs.push((d.name.clone(), u.uav.clone()));
                            }
                        }
                        ItemKind::Arm => {
                            if let Some(a) = self.lower_arm(key).filter(|_| own) {
                                library.arms.push(a.arm.clone());
                            }
                        }
                        ItemKind::Robot => {
                            if let Some(r) = self.lower_robot(key).filter(|_| own) {
                                library.robots.push(r.robot.clone());
                            }
                        }
                        ItemKind::World => {
                            if let Some(w) = self.lower_world(key).filter(|_| own) {
                                library.worlds.push(w.world.clone());
                            }
                        }
                        ItemKind::Mission => {}
                    }
                }
            }
            let mut uavs: Vec<(ItemKey, Rc<robot::LoweredUav>)> =
                self.lowered.uavs.iter().filter_map(|(k, v)| v.clone().map(|v| (*k, v))).collect();
            uavs.sort_by_key(|(k, _)| *k);
            for (_, u) in uavs {
                self.lint_uav(&u);
            }
            let mut robots: Vec<(ItemKey, Rc<robot::LoweredRobot>)> =
                self.lowered.robots.iter().filter_map(|(k, v)| v.clone().map(|v| (*k, v))).collect();
            robots.sort_by_key(|(k, _)| *k);
            for (_, r) in robots {
                self.lint_robot(&r);
            }
            // Usage is only known for sure when everything resolved.
            let has_errors = self.diags.iter().any(|d| d.severity == crate::diagnostics::Severity::Error);
            if !missions.is_empty() && !has_errors {
                self.report_unused(entry);
            }
        }
        // Warnings inside the embedded stdlib are not repeated for every mission that imports it
        // (checking the stdlib file itself shows them).
        let embedded: HashSet<FileId> = self.modules.iter().filter(|m| m.embedded).map(|m| m.file).collect();
        self.diags.retain(|d| {
            d.severity != crate::diagnostics::Severity::Warning
                || d.file().is_none_or(|f| !embedded.contains(&f))
        });
        let mut diagnostics = std::mem::take(&mut self.diags);
        diagnostics
            .sort_by_key(|d| d.primary.as_ref().map_or((u32::MAX, 0), |l| (l.span.file.0, l.span.start)));
        RunOutput { sources: self.sources, diagnostics, mission: lowered_mission, library }
    }
}

/// The diagnostic of a syntax error in `file` (ranges into the text without its byte-order mark): the one
/// place a [`SyntaxError`] gets its code, for `amc check` and `amc fmt` alike.
pub fn syntax_diagnostic(file: FileId, e: SyntaxError) -> Diagnostic {
    let code = match e.kind {
        SyntaxErrorKind::Unexpected => &syntax::SYNTAX_ERROR,
        SyntaxErrorKind::TooDeep => &syntax::NESTING_TOO_DEEP,
        SyntaxErrorKind::UnterminatedString => &syntax::UNTERMINATED_STRING,
        SyntaxErrorKind::BadNumber => &syntax::BAD_NUMBER,
        SyntaxErrorKind::Unclosed => &syntax::UNCLOSED_DELIMITER,
        SyntaxErrorKind::BadEscape => &syntax::BAD_ESCAPE,
    };
    let span = |r: TextRange| Span::new(file, r.start, r.end);
    let mut d = Diagnostic::error(code, e.message).at(span(e.range), e.label);
    for (r, l) in e.secondary {
        d = d.with_label(span(r), l);
    }
    if let Some(h) = e.help {
        d = d.with_help(h);
    }
    if let Some((r, replacement)) = e.fix {
        d = d.with_suggestion(span(r), replacement);
    }
    d
}

/// `text` without a leading UTF-8 byte-order mark, which editors do not count as a column: spans,
/// lines and columns then start at the first real character.
fn without_bom(text: &str) -> &str {
    text.strip_prefix('\u{feff}').unwrap_or(text)
}
