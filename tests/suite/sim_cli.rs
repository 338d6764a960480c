//! `amc build` of simulation and compensation findings through the in-process CLI: joint limits the
//! compensated arm exceeds (AMC0806), collisions of the flown trajectory (AMC0804), and the metrics of
//! `--report json`.

/// Rendered diagnostics as one line: box-drawing margins and line wraps removed, whitespace collapsed.
pub fn flatten(rendered: &str) -> String {
    rendered.replace(['│', '·'], " ").split_whitespace().collect::<Vec<_>>().join(" ")
}
