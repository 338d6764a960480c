//! The standard library: `.mission` files shipped inside the compiler and imported with
//! `use stdlib::NAME`.
//!
//! The files live in the repository's `stdlib/` directory and are embedded at build time, so checking a
//! mission never depends on where amc is installed. `use stdlib::a::b` names `stdlib/a/b.mission`.

use std::sync::{Arc, OnceLock};

use amc_grammar::SyntaxError;
use amc_grammar::ast::Module;

/// Every embedded file: its module path (`a/b` for `stdlib::a::b`) and its text.
pub static FILES: &[(&str, &str)] = &[
    ("asctec_neo", include_str!("../../stdlib/asctec_neo.mission")),
    ("paper_arm_3dof", include_str!("../../stdlib/paper_arm_3dof.mission")),
    ("neo_arm3", include_str!("../../stdlib/neo_arm3.mission")),
];

/// The text of the module `path` (`"neo_arm3"` or `"a/b"`).
pub fn source(path: &str) -> Option<&'static str> {
    FILES.iter().find(|(p, _)| *p == path).map(|(_, text)| *text)
}

/// The display name of a stdlib module in diagnostics: `stdlib/neo_arm3.mission`.
pub fn display_name(path: &str) -> String {
    format!("stdlib/{path}.mission")
}

/// Every module path, for suggestions.
pub fn modules() -> impl Iterator<Item = &'static str> {
    FILES.iter().map(|(p, _)| *p)
}

/// The syntax tree of a stdlib module, parsed once per process (the files never change at run time,
/// and parsing them is most of the cost of checking a small mission).
pub fn parsed(path: &str) -> Option<(Arc<Module>, Vec<SyntaxError>)> {
    type Entry = (&'static str, Arc<Module>, Vec<SyntaxError>);
    static PARSED: OnceLock<Vec<Entry>> = OnceLock::new();
    let all = PARSED.get_or_init(|| {
        FILES
            .iter()
            .map(|(p, text)| {
                let parsed = amc_grammar::parse(text);
                (*p, Arc::new(parsed.module), parsed.errors)
            })
            .collect()
    });
    all.iter().find(|(p, _, _)| *p == path).map(|(_, m, e)| (Arc::clone(m), e.clone()))
}
