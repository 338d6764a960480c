//! The `amc` command line, run in-process: exit statuses and outputs of the general commands.

use std::path::PathBuf;

use amc_cli::{self as cli, EXIT_OK, EXIT_USAGE, Io};

/// Runs `amc ARGS...` in-process and returns (exit status, stdout, stderr).
pub fn amc(args: &[&str]) -> (u8, String, String) {
    let mut out = Vec::new();
    let mut err = Vec::new();
    let status = {
        let mut io = Io { stdout: &mut out, stderr: &mut err, stderr_is_terminal: false, color: false };
        cli::run(std::iter::once("amc").chain(args.iter().copied()), &mut io)
    };
    (status, String::from_utf8_lossy(&out).into_owned(), String::from_utf8_lossy(&err).into_owned())
}

/// The `amc` binary `cargo test --workspace` builds beside this suite binary (`target/<profile>/amc`).
pub fn amc_binary() -> PathBuf {
    let exe = std::env::current_exe().expect("the suite binary");
    let amc = exe.parent().and_then(|deps| deps.parent()).map(|dir| dir.join("amc")).expect("target dir");
    assert!(amc.is_file(), "{} is missing: build it first (`cargo build -p amc-cli`)", amc.display());
    amc
}

#[test]
fn explain_prints_the_registered_explanation() {
    let (status, out, _) = amc(&["explain", "amc0002"]);
    assert_eq!(status, EXIT_OK);
    assert!(out.starts_with("AMC0002: a source file is not valid UTF-8"), "{out}");
    assert!(out.contains("iconv"), "{out}");
}

#[test]
fn explain_of_an_unknown_code_is_a_usage_error() {
    let (status, _, err) = amc(&["explain", "AMC9999"]);
    assert_eq!(status, EXIT_USAGE);
    assert!(err.contains("AMC9999"), "{err}");
}

#[test]
fn unknown_subcommand_is_a_usage_error() {
    let (status, _, err) = amc(&["frobnicate"]);
    assert_eq!(status, EXIT_USAGE);
    assert!(err.contains("frobnicate"), "{err}");
}

#[test]
fn explain_list_names_every_code() {
    let (status, out, _) = amc(&["explain", "--list"]);
    assert_eq!(status, EXIT_OK);
    for c in amc_compiler::codes::all() {
        assert!(out.contains(c.code), "{} missing from --list", c.code);
    }
}
