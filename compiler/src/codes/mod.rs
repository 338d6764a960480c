//! The registry of diagnostic codes: every code, its one-line title and the long explanation that
//! `amc explain CODE` prints.
//!
//! Codes are stable: never renumber or reuse one. Ranges by phase:
//! `AMC00xx` files and usage · `AMC01xx` syntax · `AMC02xx` names · `AMC03xx` units, types, arity ·
//! `AMC04xx` values, limits, cost · `AMC05xx` geometry (reach, collision, workspace) ·
//! `AMC06xx` trajectory (TOPP-RA, `amc retime`) · `AMC07xx` path planning · `AMC08xx` simulation,
//! compensation, verification · `AMC09xx` build, cache, emit, ROS 2.

/// Declares the codes of one range and the `CODES` list of that range.
macro_rules! codes {
    ($( $name:ident = $code:literal, $title:literal, $explanation:literal; )*) => {
        $(
            #[doc = $title]
            pub static $name: $crate::codes::CodeInfo =
                $crate::codes::CodeInfo { code: $code, title: $title, explanation: $explanation };
        )*
        /// Every code of this range.
        pub static CODES: &[&$crate::codes::CodeInfo] = &[$(&$name),*];
    };
}

pub mod emit;
pub mod geometry;
pub mod io;
pub mod names;
pub mod planning;
pub mod simulation;
pub mod syntax;
pub mod trajectory;
pub mod units;
pub mod values;

/// One diagnostic code.
#[derive(Debug, PartialEq, Eq)]
pub struct CodeInfo {
    /// `AMC` and four digits.
    pub code: &'static str,
    /// One line, lower case, no full stop.
    pub title: &'static str,
    /// Paragraphs of explanation with an example of the problem and its fix (plain text).
    pub explanation: &'static str,
}

/// Every range's codes.
pub static ALL: &[&[&CodeInfo]] = &[
    io::CODES,
    syntax::CODES,
    names::CODES,
    units::CODES,
    values::CODES,
    geometry::CODES,
    trajectory::CODES,
    planning::CODES,
    simulation::CODES,
    emit::CODES,
];

/// Looks a code up, case-insensitively (`amc0101` finds `AMC0101`).
pub fn lookup(code: &str) -> Option<&'static CodeInfo> {
    ALL.iter().flat_map(|range| range.iter().copied()).find(|c| c.code.eq_ignore_ascii_case(code))
}

/// Every code, in registry order.
pub fn all() -> impl Iterator<Item = &'static CodeInfo> {
    ALL.iter().flat_map(|range| range.iter().copied())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    #[test]
    fn codes_are_unique_well_formed_and_explained() {
        let mut seen = HashSet::new();
        for c in all() {
            assert!(seen.insert(c.code), "duplicate code {}", c.code);
            assert!(c.code.len() == 7 && c.code.starts_with("AMC"), "bad code {}", c.code);
            assert!(c.code[3..].chars().all(|ch| ch.is_ascii_digit()), "bad code {}", c.code);
            assert!(!c.title.is_empty() && !c.title.ends_with('.'), "bad title for {}", c.code);
            assert!(c.explanation.len() > 40, "{} needs a real explanation", c.code);
        }
    }

    #[test]
    fn lookup_ignores_case() {
        assert_eq!(lookup("amc0001").map(|c| c.code), Some("AMC0001"));
        assert!(lookup("AMC9999").is_none());
    }
}
