//! Diagnostics: the one data model every phase reports problems in, and the one place they are rendered.
//!
//! Phases (parse, resolve, check, lower, runtime stages) return typed errors; each converts to
//! [`Diagnostic`] values (code, severity, message, labelled spans, help). [`render`] turns them into text
//! (miette's graphical handler, with or without colour) and [`json::report`] into the `--format json`
//! object. Nothing else prints diagnostics.

pub mod json;
mod render;
mod source;

pub use render::{RenderStyle, render, render_one};
pub use source::{FileId, SourceFile, SourceMap, Span};

use crate::codes::CodeInfo;

/// How bad a problem is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Severity {
    /// Informational; never fails a run.
    Advice,
    /// Suspicious but compilable; fails only with `--deny-warnings`.
    Warning,
    /// The mission cannot be compiled.
    Error,
}

impl Severity {
    pub fn as_str(self) -> &'static str {
        match self {
            Severity::Advice => "advice",
            Severity::Warning => "warning",
            Severity::Error => "error",
        }
    }
}

/// A message attached to a span of source.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Label {
    pub span: Span,
    pub message: String,
}

impl Label {
    pub fn new(span: Span, message: impl Into<String>) -> Label {
        Label { span, message: message.into() }
    }
}

/// A machine-applicable fix: replace the text of `span` with `replacement` (an empty span inserts).
/// Editors offer it as a quick fix (`amc lsp`'s code actions).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Suggestion {
    pub span: Span,
    pub replacement: String,
}

/// One reported problem.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Diagnostic {
    pub code: &'static CodeInfo,
    pub severity: Severity,
    pub message: String,
    /// The exact span at fault; `None` for problems with no source location (IO, usage).
    pub primary: Option<Label>,
    pub secondary: Vec<Label>,
    pub help: Option<String>,
    /// The fix the help text proposes, when it is one edit of the source.
    pub suggestion: Option<Suggestion>,
}

impl Diagnostic {
    /// An error with the given code and message, at no location yet.
    pub fn error(code: &'static CodeInfo, message: impl Into<String>) -> Diagnostic {
        Diagnostic {
            code,
            severity: Severity::Error,
            message: message.into(),
            primary: None,
            secondary: Vec::new(),
            help: None,
            suggestion: None,
        }
    }

    /// A warning with the given code and message, at no location yet.
    pub fn warning(code: &'static CodeInfo, message: impl Into<String>) -> Diagnostic {
        Diagnostic { severity: Severity::Warning, ..Diagnostic::error(code, message) }
    }

    /// Sets the primary label.
    pub fn at(mut self, span: Span, label: impl Into<String>) -> Diagnostic {
        self.primary = Some(Label::new(span, label));
        self
    }

    /// Adds a secondary label.
    pub fn with_label(mut self, span: Span, label: impl Into<String>) -> Diagnostic {
        self.secondary.push(Label::new(span, label));
        self
    }

    /// Sets the help text.
    pub fn with_help(mut self, help: impl Into<String>) -> Diagnostic {
        self.help = Some(help.into());
        self
    }

    /// Sets the machine-applicable fix: `replacement` in place of `span`.
    pub fn with_suggestion(mut self, span: Span, replacement: impl Into<String>) -> Diagnostic {
        self.suggestion = Some(Suggestion { span, replacement: replacement.into() });
        self
    }

    /// The file this diagnostic points into, if any.
    pub fn file(&self) -> Option<FileId> {
        self.primary.as_ref().map(|l| l.span.file)
    }
}

/// Error and warning counts of a set of diagnostics.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Counts {
    pub errors: usize,
    pub warnings: usize,
}

impl Counts {
    pub fn of(diagnostics: &[Diagnostic]) -> Counts {
        let mut c = Counts::default();
        for d in diagnostics {
            match d.severity {
                Severity::Error => c.errors += 1,
                Severity::Warning => c.warnings += 1,
                Severity::Advice => {}
            }
        }
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::codes::io::CANNOT_READ_FILE;

    #[test]
    fn plain_rendering_shows_code_span_label_and_help() {
        let mut sources = SourceMap::new();
        let file = sources.add("m.mission", "waypoint a: [1, 2] deg\n");
        let d = Diagnostic::error(&CANNOT_READ_FILE, "expected a length, found an angle")
            .at(Span::new(file, 19, 22), "this unit is an angle")
            .with_help("write `m`");
        let text = render_one(&d, &sources, RenderStyle::Plain);
        assert!(text.contains("AMC0001"), "{text}");
        assert!(text.contains("m.mission:1:20"), "{text}");
        assert!(text.contains("this unit is an angle"), "{text}");
        assert!(text.contains("help: write `m`"), "{text}");
        assert!(!text.contains('\u{1b}'), "plain output has no ANSI escapes: {text}");

        let json = serde_json::to_value(json::report(1, &[d], &sources)).expect("json");
        assert_eq!(json["errors"], 1);
        assert_eq!(json["diagnostics"][0]["line"], 1);
        assert_eq!(json["diagnostics"][0]["column"], 20);
        assert_eq!(json["diagnostics"][0]["end_column"], 23);
    }
}
