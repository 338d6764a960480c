//! Rendering diagnostics as text with miette's graphical report handler.

use std::fmt;

use miette::{GraphicalReportHandler, GraphicalTheme, LabeledSpan, NamedSource, SourceSpan};

use super::{Diagnostic, Severity, SourceMap};

/// How to draw diagnostics.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RenderStyle {
    /// Unicode box drawing and ANSI colours, for a terminal.
    Fancy,
    /// Unicode box drawing without colour: for pipes, logs and snapshot tests.
    Plain,
}

/// Renders every diagnostic, in order, separated by blank lines. Many diagnostics are rendered in
/// chunks on the rayon pool and joined in order (the text is the sequential one).
pub fn render(diagnostics: &[Diagnostic], sources: &SourceMap, style: RenderStyle) -> String {
    use rayon::prelude::*;
    /// Diagnostics per task: enough to outweigh a task's cost, few enough to share out a long list.
    const CHUNK: usize = 256;
    let chunk = |ds: &[Diagnostic]| {
        let handler = handler(style);
        let mut out = String::new();
        for d in ds {
            render_with(&handler, d, sources, &mut out);
        }
        out
    };
    if diagnostics.len() <= CHUNK {
        return chunk(diagnostics);
    }
    diagnostics.par_chunks(CHUNK).map(chunk).collect::<Vec<String>>().concat()
}

/// Renders one diagnostic.
pub fn render_one(diagnostic: &Diagnostic, sources: &SourceMap, style: RenderStyle) -> String {
    let mut out = String::new();
    render_with(&handler(style), diagnostic, sources, &mut out);
    out
}

fn handler(style: RenderStyle) -> GraphicalReportHandler {
    let theme = match style {
        RenderStyle::Fancy => GraphicalTheme::unicode(),
        RenderStyle::Plain => GraphicalTheme::unicode_nocolor(),
    };
    GraphicalReportHandler::new_themed(theme).with_width(100).with_links(false)
}

/// Appends `diagnostic`, rendered by `handler`, and a blank line to `out`.
fn render_with(
    handler: &GraphicalReportHandler,
    diagnostic: &Diagnostic,
    sources: &SourceMap,
    out: &mut String,
) {
    let view = View::new(diagnostic, sources);
    let start = out.len();
    if handler.render_report(out, &view).is_err() {
        // Rendering into a String cannot fail short of a formatter bug; fall back to one line.
        out.truncate(start);
        out.push_str(&format!(
            "{}[{}]: {}\n",
            diagnostic.severity.as_str(),
            diagnostic.code.code,
            diagnostic.message
        ));
    }
    if !out.ends_with('\n') {
        out.push('\n');
    }
    out.push('\n');
}

/// A [`Diagnostic`] seen through miette's trait.
struct View<'a> {
    diagnostic: &'a Diagnostic,
    source: Option<CharColumns>,
    labels: Vec<LabeledSpan>,
}

/// A named source whose columns count characters, not bytes (miette counts bytes), so the rendered
/// `file:line:column` agrees with the JSON report and with editors on non-ASCII lines.
///
/// It holds only the lines around the labels (miette reads a source from its start for every span,
/// and a file with many diagnostics would cost its length for each): `text` starts at line
/// `first_line` of the file, and spans are relative to it.
struct CharColumns {
    named: NamedSource<String>,
    text: String,
    first_line: usize,
}

/// Lines of context kept around the labels: more than the handler draws (one).
const CONTEXT_LINES: usize = 3;

impl miette::SourceCode for CharColumns {
    fn read_span<'a>(
        &'a self,
        span: &SourceSpan,
        context_lines_before: usize,
        context_lines_after: usize,
    ) -> Result<Box<dyn miette::SpanContents<'a> + 'a>, miette::MietteError> {
        let contents = self.named.read_span(span, context_lines_before, context_lines_after)?;
        let start = contents.span().offset().min(self.text.len());
        let line_start = self.text[..start].rfind('\n').map_or(0, |i| i + 1);
        let column = self.text.get(line_start..start).map_or(contents.column(), |t| t.chars().count());
        Ok(Box::new(miette::MietteSpanContents::new_named(
            contents.name().unwrap_or_default().to_string(),
            contents.data(),
            *contents.span(),
            contents.line() + self.first_line,
            column,
            // miette counts the lines from the start of its source to the end of the span (and
            // merges labels' snippets by it): from the start of the file, as without the window.
            contents.line_count() + self.first_line,
        )))
    }
}

impl<'a> View<'a> {
    fn new(diagnostic: &'a Diagnostic, sources: &SourceMap) -> View<'a> {
        let file = diagnostic.file().and_then(|id| sources.get(id));
        let mut spans = Vec::new();
        if let Some(primary) = &diagnostic.primary {
            spans.push((true, &primary.message, primary.span.start, primary.span.end));
            // miette draws labels from one source; secondary labels in other files are left out.
            for l in diagnostic.secondary.iter().filter(|l| l.span.file == primary.span.file) {
                spans.push((false, &l.message, l.span.start, l.span.end));
            }
        }
        let Some(f) = file else { return View { diagnostic, source: None, labels: Vec::new() } };
        let len = f.text.len();
        let first = spans.iter().map(|s| s.2.min(len)).min().unwrap_or(0);
        let last = spans.iter().map(|s| s.3.min(len)).max().unwrap_or(0);
        let first_line = f.line_col(first).0 - 1;
        let first_line = first_line.saturating_sub(CONTEXT_LINES);
        let window = f.lines(first_line, f.line_col(last).0 - 1 + CONTEXT_LINES);
        // Raw control characters (a NUL, an escape) would be invisible or garble the terminal: each
        // is shown as `?`, one byte for one, so the spans still fit.
        let text: String = f
            .text
            .get(window.clone())
            .unwrap_or("")
            .chars()
            .map(|c| if c.is_ascii_control() && !matches!(c, '\t' | '\n' | '\r') { '?' } else { c })
            .collect();
        let labels = spans
            .iter()
            .map(|(primary, message, start, end)| {
                let (start, end) = (
                    start.min(&len).saturating_sub(window.start),
                    end.min(&len).saturating_sub(window.start),
                );
                let span = clamp(start, end, text.len());
                if *primary {
                    LabeledSpan::new_primary_with_span(non_empty(message), span)
                } else {
                    LabeledSpan::new_with_span(non_empty(message), span)
                }
            })
            .collect();
        let source =
            Some(CharColumns { named: NamedSource::new(f.name.clone(), text.clone()), text, first_line });
        View { diagnostic, source, labels }
    }
}

fn non_empty(s: &str) -> Option<String> {
    (!s.is_empty()).then(|| s.to_string())
}

fn clamp(start: usize, end: usize, len: usize) -> SourceSpan {
    let start = start.min(len);
    let end = end.clamp(start, len);
    SourceSpan::new(start.into(), end - start)
}

impl fmt::Debug for View<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(self.diagnostic, f)
    }
}

impl fmt::Display for View<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.diagnostic.message)
    }
}

impl std::error::Error for View<'_> {}

impl miette::Diagnostic for View<'_> {
    fn code<'b>(&'b self) -> Option<Box<dyn fmt::Display + 'b>> {
        Some(Box::new(self.diagnostic.code.code))
    }

    fn severity(&self) -> Option<miette::Severity> {
        Some(match self.diagnostic.severity {
            Severity::Error => miette::Severity::Error,
            Severity::Warning => miette::Severity::Warning,
            Severity::Advice => miette::Severity::Advice,
        })
    }

    fn help<'b>(&'b self) -> Option<Box<dyn fmt::Display + 'b>> {
        self.diagnostic.help.as_ref().map(|h| Box::new(h.as_str()) as Box<dyn fmt::Display>)
    }

    fn source_code(&self) -> Option<&dyn miette::SourceCode> {
        self.source.as_ref().map(|s| s as &dyn miette::SourceCode)
    }

    fn labels(&self) -> Option<Box<dyn Iterator<Item = LabeledSpan> + '_>> {
        if self.labels.is_empty() { None } else { Some(Box::new(self.labels.iter().cloned())) }
    }
}
