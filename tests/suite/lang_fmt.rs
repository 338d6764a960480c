//! `amc fmt`: the bundled files are formatted (the CI check); formatting is idempotent and keeps the
//! meaning (the checked mission and the diagnostics' codes) of the bundled missions, the stdlib, the
//! corpus and of variants of them with whitespace, line breaks and comments perturbed (proptest);
//! snapshots of the layout of representative inputs; the command line (in place, `--check`, `-`,
//! syntax errors, unreadable files).

use std::path::{Path, PathBuf};

use amc_cli::fmt::{FmtArgs, run_with_stdin};
use amc_cli::{EXIT_FAILURE, EXIT_OK, EXIT_USAGE, Io};
use amc_compiler::{LoadError, Loader};
use amc_tests::workspace_root;
use clap::Parser;
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};

use super::cli::amc;

/// Reads paths relative to the workspace root (imports of corpus files resolve as in the corpus test).
struct RootLoader;

impl Loader for RootLoader {
    fn read(&self, path: &str) -> Result<Vec<u8>, LoadError> {
        std::fs::read(workspace_root().join(path)).map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => LoadError::NotFound,
            _ => LoadError::Other(e.to_string()),
        })
    }
}

/// `.mission` files under `dir` (workspace-relative), recursively or not, sorted.
fn mission_files(dir: &str, recursive: bool) -> Vec<String> {
    fn walk(dir: &Path, recursive: bool, out: &mut Vec<PathBuf>) {
        let Ok(entries) = std::fs::read_dir(dir) else { return };
        for p in entries.filter_map(|e| e.ok()).map(|e| e.path()) {
            if p.is_dir() && recursive {
                walk(&p, recursive, out);
            } else if p.extension().is_some_and(|x| x == "mission") {
                out.push(p);
            }
        }
    }
    let root = workspace_root();
    let mut found = Vec::new();
    walk(&root.join(dir), recursive, &mut found);
    let mut out: Vec<String> = found
        .iter()
        .filter_map(|p| p.strip_prefix(&root).ok())
        .map(|p| p.to_string_lossy().into_owned())
        .collect();
    out.sort();
    out
}

fn bundled() -> Vec<String> {
    let mut files = mission_files("missions", true);
    files.extend(mission_files("stdlib", false));
    files.extend(mission_files("tests/user_missions", false));
    files
}

/// Every file the properties run on that parses: bundled, stdlib, corpus, the snapshot inputs.
fn seeds() -> Vec<(String, String)> {
    let mut files = bundled();
    files.extend(mission_files("tests/corpus", true));
    files.extend(mission_files("tests/fmt", false));
    files
        .into_iter()
        .filter_map(|f| {
            let text = String::from_utf8(std::fs::read(workspace_root().join(&f)).ok()?).ok()?;
            amc_grammar::parse(&text).errors.is_empty().then_some((f, text))
        })
        .collect()
}

fn format(text: &str) -> String {
    amc_grammar::format(text).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

/// What a file means: its lowered mission and declarations, and the codes and severities of its
/// diagnostics (their spans move with the layout).
fn meaning(name: &str, text: &str) -> String {
    let out = amc_compiler::check(name, text.as_bytes(), &RootLoader);
    let codes: Vec<(&str, &str)> =
        out.diagnostics.iter().map(|d| (d.code.code, d.severity.as_str())).collect();
    format!("{codes:?}\n{:?}\n{:?}", out.mission.as_ref().map(|m| &m.mission), out.library)
}

#[test]
fn the_bundled_missions_and_the_stdlib_are_formatted() {
    let files: Vec<String> =
        bundled().iter().map(|f| workspace_root().join(f).to_string_lossy().into_owned()).collect();
    assert!(files.len() >= 15, "{files:?}");
    let mut args = vec!["fmt", "--check"];
    args.extend(files.iter().map(String::as_str));
    let (status, out, err) = amc(&args);
    assert_eq!(status, EXIT_OK, "not formatted (run `amc fmt` on them):\n{out}{err}");
    assert!(out.is_empty() && err.is_empty(), "{out}{err}");
}

#[test]
fn formatting_is_idempotent_and_keeps_the_meaning_of_every_seed() {
    let seeds = seeds();
    assert!(seeds.len() > 60, "only {} seeds parse", seeds.len());
    for (name, text) in &seeds {
        let once = format(text);
        assert_eq!(format(&once), once, "{name}: formatting twice changes the text");
        assert_eq!(
            meaning(name, &once),
            meaning(name, text),
            "{name}: the formatted file means something else"
        );
    }
}

/// A seed's gaps: the runs of blanks and line breaks outside comments and strings.
fn gaps(text: &str) -> Vec<(usize, usize)> {
    let bytes = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'/' if bytes.get(i + 1) == Some(&b'/') => {
                i = text[i..].find('\n').map_or(bytes.len(), |n| i + n);
            }
            b'"' => {
                i += 1;
                while i < bytes.len() && bytes[i] != b'"' && bytes[i] != b'\n' {
                    i += if bytes[i] == b'\\' { 2 } else { 1 };
                }
                i += 1;
            }
            b' ' | b'\t' | b'\n' | b'\r' => {
                let start = i;
                while i < bytes.len() && matches!(bytes[i], b' ' | b'\t' | b'\n' | b'\r') {
                    i += 1;
                }
                out.push((start, i));
            }
            _ => i += 1,
        }
    }
    out
}

/// A perturbation that keeps the meaning: which gap, and what to do there.
#[derive(Debug, Clone)]
enum Perturbation {
    /// Different blanks, the same number of line breaks.
    Blanks(usize, u8),
    /// A line break added (or, in a gap with several, a blank line added).
    LineBreak(usize),
    /// An own-line or trailing comment added.
    Comment(usize),
}

fn perturbation() -> impl Strategy<Value = Perturbation> {
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(g, k)| Perturbation::Blanks(g, k)),
        any::<usize>().prop_map(Perturbation::LineBreak),
        any::<usize>().prop_map(Perturbation::Comment),
    ]
}

/// Applies `ps` to `text`, gap by gap from the end (so earlier gaps keep their offsets).
fn perturb(text: &str, ps: &[Perturbation]) -> String {
    let gaps = gaps(text);
    if gaps.is_empty() {
        return text.to_string();
    }
    let mut edits: Vec<(usize, usize, String)> = ps
        .iter()
        .map(|p| {
            let (i, k) = match p {
                Perturbation::Blanks(g, k) => (*g % gaps.len(), Some(*k)),
                Perturbation::LineBreak(g) | Perturbation::Comment(g) => (*g % gaps.len(), None),
            };
            let (start, end) = gaps[i];
            let old = &text[start..end];
            // A DH table row is one line (a line break inside it ends the row): gaps inside a row
            // take blanks only.
            let line_start = text[..start].rfind('\n').map_or(0, |n| n + 1);
            let in_row = !old.contains('\n') && text[line_start..start].trim_start().starts_with('|');
            let new = match (p, k) {
                _ if in_row && k.is_none() => old.to_string(),
                (Perturbation::Blanks(..), Some(k)) => {
                    let blanks = ["\t", "   ", " \t ", "      "][k as usize % 4];
                    let breaks = old.matches('\n').count();
                    if breaks == 0 {
                        blanks.to_string()
                    } else {
                        format!("{blanks}{}", "\n".repeat(breaks)) + blanks
                    }
                }
                (Perturbation::LineBreak(_), _) => format!("{old}\n"),
                _ => format!(" // perturbed\n{old}"),
            };
            (start, end, new)
        })
        .collect();
    edits.sort_by_key(|e| std::cmp::Reverse(e.0));
    edits.dedup_by_key(|e| e.0);
    let mut out = text.to_string();
    for (start, end, new) in edits {
        out.replace_range(start..end, &new);
    }
    out
}

#[test]
fn perturbed_seeds_format_idempotently_to_what_they_mean() {
    let seeds = seeds();
    let meanings: Vec<String> = seeds.iter().map(|(n, t)| meaning(n, t)).collect();
    let formatted: Vec<String> = seeds.iter().map(|(_, t)| format(t)).collect();
    // Deterministic by default (192 cases); `AMC_FMT_CASES` and `AMC_FMT_SEED` run other campaigns.
    let env = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<u64>().ok());
    let cases = env("AMC_FMT_CASES").unwrap_or(192) as u32;
    let mut seed_bytes = [7u8; 32];
    seed_bytes[..8].copy_from_slice(&env("AMC_FMT_SEED").unwrap_or(7).to_le_bytes());
    let config = Config { cases, failure_persistence: None, max_shrink_iters: 200, ..Config::default() };
    let rng =
        proptest::test_runner::TestRng::from_seed(proptest::test_runner::RngAlgorithm::ChaCha, &seed_bytes);
    let mut runner = TestRunner::new_with_rng(config, rng);
    let strategy = (0..seeds.len(), prop::collection::vec(perturbation(), 1..8), any::<bool>());
    let result = runner.run(&strategy, |(seed, ps, crlf)| {
        let (name, text) = &seeds[seed];
        let mut variant = perturb(text, &ps);
        if crlf {
            variant = variant.replace('\n', "\r\n");
        }
        prop_assert!(
            amc_grammar::parse(&variant).errors.is_empty(),
            "the perturbation broke {name}:\n{variant}"
        );
        let once = amc_grammar::format(&variant).map_err(|e| TestCaseError::fail(format!("{name}: {e}")))?;
        prop_assert_eq!(&format(&once), &once, "{}: not idempotent", name);
        prop_assert_eq!(&meaning(name, &once), &meanings[seed], "{}: meaning changed\n{}", name, once);
        // Blanks alone never change the layout: the layout is canonical.
        if !crlf && ps.iter().all(|p| matches!(p, Perturbation::Blanks(..))) {
            prop_assert_eq!(&once, &formatted[seed], "{}: blanks changed the layout", name);
        }
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}");
    }
}

#[test]
fn representative_inputs_match_their_snapshots() {
    let mut settings = insta::Settings::clone_current();
    settings.set_snapshot_path("snapshots/fmt");
    settings.set_prepend_module_to_snapshot(false);
    settings.bind(|| {
        for file in mission_files("tests/fmt", false) {
            let text = std::fs::read_to_string(workspace_root().join(&file)).expect("read");
            let stem =
                Path::new(&file).file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
            insta::assert_snapshot!(stem, format!("{text}\n----- amc fmt -----\n{}", format(&text)));
        }
    });
}

// ----------------------------------------------------------------------------------------------
// The command line

const UNFORMATTED: &str = "robot r {uav:asctec_neo}\n";
const FORMATTED: &str = "robot r { uav: asctec_neo }\n";

/// `amc fmt ARGS...` with `stdin` as standard input: (exit status, stdout, stderr).
fn fmt_cli(args: &[&str], stdin: &[u8]) -> (u8, String, String) {
    let args =
        FmtArgs::try_parse_from(std::iter::once("fmt").chain(args.iter().copied())).expect("arguments");
    let (mut out, mut err) = (Vec::new(), Vec::new());
    let status = {
        let mut io = Io { stdout: &mut out, stderr: &mut err, stderr_is_terminal: false, color: false };
        run_with_stdin(&args, &mut io, &mut &stdin[..])
    };
    (status, String::from_utf8_lossy(&out).into_owned(), String::from_utf8_lossy(&err).into_owned())
}

#[cfg(unix)]
fn mode(path: &Path) -> u32 {
    use std::os::unix::fs::PermissionsExt;
    std::fs::metadata(path).expect("metadata").permissions().mode() & 0o777
}

#[cfg(unix)]
fn inode(path: &Path) -> u64 {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata(path).expect("metadata").ino()
}

#[cfg(unix)]
#[test]
fn files_are_rewritten_in_place_keeping_their_permissions_and_formatted_ones_are_left_alone() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().expect("tempdir");
    let messy = dir.path().join("messy.mission");
    let tidy = dir.path().join("tidy.mission");
    std::fs::write(&messy, UNFORMATTED).expect("write");
    std::fs::write(&tidy, FORMATTED).expect("write");
    std::fs::set_permissions(&messy, std::fs::Permissions::from_mode(0o640)).expect("chmod");
    let tidy_inode = inode(&tidy);
    let (status, out, err) = amc(&["fmt", &messy.to_string_lossy(), &tidy.to_string_lossy()]);
    assert_eq!(status, EXIT_OK, "{err}");
    assert!(out.is_empty() && err.is_empty(), "{out}{err}");
    assert_eq!(std::fs::read_to_string(&messy).expect("read"), FORMATTED);
    assert_eq!(mode(&messy), 0o640, "the rewritten file keeps its permissions");
    assert_eq!(inode(&tidy), tidy_inode, "a formatted file is not rewritten");
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .expect("dir")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), 2, "no temporary is left behind: {names:?}");
}

#[cfg(unix)]
#[test]
fn a_symbolic_link_stays_a_link_and_its_target_is_rewritten() {
    let dir = tempfile::tempdir().expect("tempdir");
    let target = dir.path().join("target.mission");
    let link = dir.path().join("link.mission");
    std::fs::write(&target, UNFORMATTED).expect("write");
    std::os::unix::fs::symlink(&target, &link).expect("symlink");
    let (status, _, err) = amc(&["fmt", &link.to_string_lossy()]);
    assert_eq!(status, EXIT_OK, "{err}");
    assert!(std::fs::symlink_metadata(&link).expect("link").file_type().is_symlink());
    assert_eq!(std::fs::read_to_string(&target).expect("read"), FORMATTED);
}

#[test]
fn check_prints_a_diff_and_exits_one_without_writing() {
    let dir = tempfile::tempdir().expect("tempdir");
    let messy = dir.path().join("messy.mission");
    let tidy = dir.path().join("tidy.mission");
    std::fs::write(&messy, UNFORMATTED).expect("write");
    std::fs::write(&tidy, FORMATTED).expect("write");
    let (m, t) = (messy.to_string_lossy().into_owned(), tidy.to_string_lossy().into_owned());
    let (status, out, err) = amc(&["fmt", "--check", &m, &t]);
    assert_eq!(status, EXIT_FAILURE, "{out}{err}");
    let want = format!("--- {m}\n+++ {m}\n@@ -1 +1 @@\n-{UNFORMATTED}+{FORMATTED}");
    assert_eq!(out, want, "one unified diff, for the unformatted file only");
    assert!(err.contains("1 file is not formatted"), "{err}");
    assert_eq!(std::fs::read_to_string(&messy).expect("read"), UNFORMATTED, "--check writes nothing");
    let (status, out, _) = amc(&["fmt", "--check", &t]);
    assert_eq!((status, out.as_str()), (EXIT_OK, ""));
}

#[test]
fn a_dash_formats_standard_input_to_standard_output() {
    let (status, out, err) = fmt_cli(&["-"], UNFORMATTED.as_bytes());
    assert_eq!(status, EXIT_OK, "{err}");
    assert_eq!(out, FORMATTED);
    let (status, out, _) = fmt_cli(&["--check", "-"], UNFORMATTED.as_bytes());
    assert_eq!(status, EXIT_FAILURE);
    assert!(out.starts_with("--- <stdin>\n+++ <stdin>\n"), "{out}");
    let (status, out, _) = fmt_cli(&["--check", "-"], FORMATTED.as_bytes());
    assert_eq!((status, out.as_str()), (EXIT_OK, ""));
}

#[test]
fn a_file_with_syntax_errors_is_left_unchanged_with_the_diagnostics_of_amc_check() {
    let dir = tempfile::tempdir().expect("tempdir");
    let bad = dir.path().join("bad.mission");
    let text = "\u{feff}uav a {\n  mass = 3 kg\n}\nrobot  r {uav:a}\n";
    std::fs::write(&bad, text).expect("write");
    let path = bad.to_string_lossy().into_owned();
    let (status, out, err) = amc(&["fmt", &path]);
    assert_eq!(status, EXIT_FAILURE, "{err}");
    assert!(out.is_empty(), "{out}");
    assert_eq!(std::fs::read_to_string(&bad).expect("read"), text, "the file is unchanged");
    let (_, _, checked) = amc(&["check", &path]);
    let diagnostics = checked.lines().filter(|l| !l.starts_with("checked ")).collect::<Vec<_>>().join("\n");
    assert!(diagnostics.contains("AMC0101") && diagnostics.contains("bad.mission:2:8"), "{checked}");
    assert!(err.contains(&diagnostics), "amc fmt:\n{err}\namc check:\n{checked}");
    assert!(err.contains("is left unchanged"), "{err}");
    let (status, out, err) = fmt_cli(&["-"], b"uav a {\n  mass = 3 kg\n}\n");
    assert_eq!(status, EXIT_FAILURE);
    assert!(out.is_empty(), "nothing on stdout for an editor to take: {out}");
    assert!(err.contains("AMC0101") && err.contains("<stdin>:2:8"), "{err}");
}

#[test]
fn unreadable_and_non_utf8_files() {
    let dir = tempfile::tempdir().expect("tempdir");
    let missing = dir.path().join("missing.mission");
    let (status, _, err) = amc(&["fmt", &missing.to_string_lossy()]);
    assert_eq!(status, EXIT_USAGE, "{err}");
    assert!(err.contains("AMC0001"), "{err}");
    let latin1 = dir.path().join("latin1.mission");
    std::fs::write(&latin1, b"// caf\xe9\nrobot r {uav:u}\n").expect("write");
    let (status, _, err) = amc(&["fmt", &latin1.to_string_lossy()]);
    assert_eq!(status, EXIT_FAILURE, "{err}");
    assert!(err.contains("AMC0002"), "{err}");
    assert_eq!(std::fs::read(&latin1).expect("read"), b"// caf\xe9\nrobot r {uav:u}\n");
}
