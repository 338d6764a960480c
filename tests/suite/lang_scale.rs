//! The front end's cost grows linearly with the file: a guard against quadratic regressions on 1 MB
//! files of constants, unknown names and obstacles (checked and rendered as `amc check` prints them).
//! The bound is generous, for the dev profile on a loaded machine; the figures are measured by the
//! criterion benchmark `compiler/benches/check.rs`. Also: suggestions and listings stay useful in
//! scopes of many thousands of names.

use std::time::{Duration, Instant};

use amc_compiler::diagnostics::{RenderStyle, render};
use amc_compiler::{CheckOutput, MemoryLoader, check};

#[path = "../../compiler/benches/support/large_files.rs"]
mod large_files;

/// Quadratic costs took minutes at 1 MB (a 5 MB file of constants took 467 s in release); linear
/// ones take well under a second.
const BOUND: Duration = Duration::from_secs(20);

fn check_and_render(text: &str) -> (CheckOutput, String, Duration) {
    let start = Instant::now();
    let out = check("large.mission", text.as_bytes(), &MemoryLoader::new());
    let rendered = render(&out.diagnostics, &out.sources, RenderStyle::Plain);
    (out, rendered, start.elapsed())
}

#[test]
fn a_megabyte_of_constants_checks_in_linear_time() {
    let text = large_files::constants(1_000_000);
    let (out, _, took) = check_and_render(&text);
    assert!(out.diagnostics.is_empty(), "{:?}", out.diagnostics.first());
    assert!(took < BOUND, "1 MB of constants took {took:?}");
}

#[test]
fn a_megabyte_of_unknown_names_checks_in_linear_time_and_keeps_its_suggestions() {
    let text = large_files::unknown_names(1_000_000);
    let (out, rendered, took) = check_and_render(&text);
    let lines = text.lines().count();
    assert_eq!(out.diagnostics.len(), lines);
    assert!(out.diagnostics.iter().all(|d| d.code.code == "AMC0201"));
    // `u012345` is one edit from `k012345`, among 35,000 constants.
    let d = &out.diagnostics[12345];
    assert_eq!(d.message, "unknown name `u012345`");
    assert_eq!(d.help.as_deref(), Some("did you mean `k012345`?"));
    // The rendered report names the right line of the file far from its start.
    assert!(rendered.contains(&format!("large.mission:{lines}:17")), "{}", &rendered[rendered.len() - 600..]);
    assert!(took < BOUND, "1 MB of unknown names took {took:?}");
    // Rendered in parallel chunks, the text is the diagnostics' one by one, in order.
    let one_by_one: String = out
        .diagnostics
        .iter()
        .map(|d| amc_compiler::diagnostics::render_one(d, &out.sources, RenderStyle::Plain))
        .collect();
    assert!(rendered == one_by_one, "the parallel rendering differs from the sequential one");
}

#[test]
fn a_megabyte_of_obstacles_checks_in_linear_time() {
    let text = large_files::obstacles(1_000_000);
    let (out, _, took) = check_and_render(&text);
    assert!(out.diagnostics.is_empty(), "{:?}", out.diagnostics.first());
    let mission = out.mission.expect("mission");
    assert!(mission.mission.world.obstacles.len() > 10_000);
    assert!(took < BOUND, "1 MB of obstacles took {took:?}");
}

/// A typo of one of thousands of names still gets its did-you-mean, also in the first letter or
/// two edits away; the list of what is in scope is cut short.
#[test]
fn suggestions_in_a_scope_of_thousands_of_names() {
    let mut text = large_files::constants(200_000);
    text.push_str("const wall_height = 3 m\n");
    text.push_str("const a = wal_heihgt + 1 m\nconst b = c0000123x\nconst d = x0000456\n");
    text.push_str("uav u { mass: 1 kg }\n");
    text.push_str(&(0..30).map(|i| format!("robot r{i:02} {{ uav: u }}\n")).collect::<String>());
    text.push_str("mission m { robot: zzzz, world: w }\n");
    let out = check("m.mission", text.as_bytes(), &MemoryLoader::new());
    let help = |needle: &str| {
        out.diagnostics
            .iter()
            .find(|d| d.message.contains(needle))
            .and_then(|d| d.help.clone())
            .unwrap_or_else(|| panic!("no diagnostic about {needle}"))
    };
    assert_eq!(help("`wal_heihgt`"), "did you mean `wall_height`?");
    assert_eq!(help("`c0000123x`"), "did you mean `c0000123`?");
    assert_eq!(help("`x0000456`"), "did you mean `c0000456`?");
    // Thirty robots in scope and none like `zzzz`: the first few are listed, the rest counted.
    assert_eq!(
        help("unknown robot `zzzz`"),
        "robot in scope: `r00`, `r01`, `r02`, `r03`, `r04`, `r05`, `r06`, `r07` and 22 more"
    );
}
