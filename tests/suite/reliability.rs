//! Reliability of `amc build` and `amc plot` against a careful user's bad day (issue 25): a damaged
//! cache never gives the wrong bag, and `-o` never replaces data amc did not write. (What needs the
//! real `amc` process — signals, a full stdout, concurrent processes, a crash at each step of the
//! in-place replacement — is in `compiler/cli/tests/reliability.rs`.)

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

use crate::bag::python;
use crate::cli::amc;
use amc_cli::EXIT_USAGE;
use amc_tests::workspace_root;

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// Copies `missions/<name>.mission` into `dir`; returns the copy's path.
fn copy_mission(name: &str, dir: &Path) -> PathBuf {
    let file = dir.join(format!("{name}.mission"));
    fs::copy(workspace_root().join(format!("missions/{name}.mission")), &file).expect("copy the mission");
    file
}

/// Every file under `dir` (names relative to it, symbolic links not followed) with its bytes.
fn tree(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut files = BTreeMap::new();
    for entry in fs::read_dir(dir).expect("read_dir") {
        let entry = entry.expect("entry");
        let name = entry.file_name().to_string_lossy().into_owned();
        if entry.file_type().expect("type").is_dir() {
            for (inner, bytes) in tree(&entry.path()) {
                files.insert(format!("{name}/{inner}"), bytes);
            }
        } else {
            files.insert(name, fs::read(entry.path()).expect("read"));
        }
    }
    files
}

fn build_ok(mission: &Path, out: &Path, extra: &[&str]) {
    let mut args = vec!["build", s(mission), "-o", s(out), "--quiet"];
    args.extend_from_slice(extra);
    let (status, _, stderr) = amc(&args);
    assert_eq!(status, 0, "amc build {} failed:\n{stderr}", mission.display());
}

/// The cache entry holding the bag whose `metadata.yaml` is `metadata` (found by content, whatever the
/// entry format).
fn entry_holding(cache: &Path, metadata: &[u8]) -> PathBuf {
    let found: Vec<PathBuf> = fs::read_dir(cache)
        .expect("the cache")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "bin"))
        .filter(|p| fs::read(p).expect("entry").windows(metadata.len()).any(|w| w == metadata))
        .collect();
    assert_eq!(found.len(), 1, "one bag entry holds {}", String::from_utf8_lossy(metadata));
    found.into_iter().next().expect("one")
}

/// Issue 25.1: one mission's cached bag entry copied over another's. The build of the second mission
/// still writes its own bag (byte-identical to its first build: labyrinth's 16.95 s flight, not
/// peg_in_hole's 5.33 s one), and the copied entry is replaced by the right one.
#[test]
fn a_cached_bag_entry_copied_over_another_missions_gives_the_right_bag() {
    let dir = tempfile::tempdir().expect("tempdir");
    let labyrinth = copy_mission("labyrinth", dir.path());
    let peg = copy_mission("peg_in_hole", dir.path());
    let (l_out, p_out) = (dir.path().join("l"), dir.path().join("p"));
    build_ok(&labyrinth, &l_out, &[]);
    build_ok(&peg, &p_out, &[]);
    let right = tree(&l_out);
    let l_metadata = fs::read(l_out.join("metadata.yaml")).expect("metadata");
    assert!(
        String::from_utf8_lossy(&l_metadata).contains("nanoseconds: 16950000000"),
        "labyrinth flies 16.95 s"
    );
    let cache = dir.path().join(".amc-cache");
    let l_entry = entry_holding(&cache, &l_metadata);
    let p_entry = entry_holding(&cache, &fs::read(p_out.join("metadata.yaml")).expect("metadata"));
    fs::copy(&p_entry, &l_entry).expect("peg_in_hole's bag entry over labyrinth's");

    build_ok(&labyrinth, &l_out, &[]);
    assert_eq!(tree(&l_out), right, "labyrinth's own bag, not peg_in_hole's");
    assert_ne!(fs::read(&l_entry).expect("entry"), fs::read(&p_entry).expect("entry"), "entry rewritten");
    // And the next build hits the repaired entry.
    build_ok(&labyrinth, &l_out, &[]);
    assert_eq!(tree(&l_out), right);
}

/// Issue 25.2: a rosbag2 recording another recorder wrote (the `rosbags` writer) at the `-o` path is
/// kept, with an AMC0006 error and exit 2; `--force` replaces it.
#[test]
fn a_recording_amc_did_not_write_survives_o() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mission = copy_mission("peg_in_hole", dir.path());
    let recording = dir.path().join("flight_03");
    let script = workspace_root().join("tests/python/write_recording.py");
    let status = Command::new(python()).arg(script).arg(&recording).status().expect("run the writer");
    assert!(status.success(), "rosbags writes the recording");
    let before = tree(&recording);
    assert!(before.contains_key("metadata.yaml") && before.len() >= 2, "{:?}", before.keys());

    let (status, _, stderr) = amc(&["build", s(&mission), "-o", s(&recording), "--quiet"]);
    assert_eq!(status, EXIT_USAGE, "{stderr}");
    assert!(stderr.contains("AMC0006") && stderr.contains("--force"), "{stderr}");
    assert_eq!(tree(&recording), before, "the recording is untouched");

    build_ok(&mission, &recording, &["--force"]);
    let metadata = fs::read_to_string(recording.join("metadata.yaml")).expect("amc's bag");
    assert!(metadata.contains(&format!("generator: \"amc {}\"", env!("CARGO_PKG_VERSION"))), "{metadata}");
    // amc's own bag is replaced without --force from now on.
    build_ok(&mission, &recording, &[]);
}

/// Issue 25.2: a directory holding the user's own `tilt.svg` keeps it through `amc plot -o`; with
/// `--force` the figure is written; amc's own figures (listed in its manifest) are replaced freely.
#[test]
fn a_users_figure_of_a_figures_name_survives_plot_o() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mission = copy_mission("peg_in_hole", dir.path());
    let figures = dir.path().join("paper");
    fs::create_dir(&figures).expect("mkdir");
    fs::write(figures.join("tilt.svg"), b"<svg>my own tilt</svg>").expect("write");
    fs::write(figures.join("notes.txt"), b"mine").expect("write");

    let (status, _, stderr) = amc(&["plot", s(&mission), "-o", s(&figures), "--quiet"]);
    assert_eq!(status, EXIT_USAGE, "{stderr}");
    assert!(stderr.contains("AMC0006") && stderr.contains("tilt.svg"), "{stderr}");
    assert_eq!(fs::read(figures.join("tilt.svg")).expect("kept"), b"<svg>my own tilt</svg>");
    assert_eq!(tree(&figures).len(), 2, "nothing written: {:?}", tree(&figures).keys());

    let (status, _, stderr) = amc(&["plot", s(&mission), "-o", s(&figures), "--quiet", "--force"]);
    assert_eq!(status, 0, "{stderr}");
    assert!(fs::read_to_string(figures.join("tilt.svg")).expect("tilt").contains("<svg"));
    assert_ne!(fs::read(figures.join("tilt.svg")).expect("tilt"), b"<svg>my own tilt</svg>");
    assert_eq!(fs::read(figures.join("notes.txt")).expect("kept"), b"mine");
    let (status, _, stderr) = amc(&["plot", s(&mission), "-o", s(&figures), "--quiet"]);
    assert_eq!(status, 0, "amc's own figures are replaced: {stderr}");
}

/// Issue 25.2: `-o LINK`, a symbolic link to a directory, writes the bag into the directory and keeps
/// the link (before, the link was replaced by a new directory and the target left stale); a dangling
/// link is refused and kept.
#[cfg(unix)]
#[test]
fn a_symlinked_o_is_written_through_to_its_target() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mission = copy_mission("peg_in_hole", dir.path());
    let target = dir.path().join("bags/peg");
    fs::create_dir_all(&target).expect("mkdir");
    let link = dir.path().join("latest");
    std::os::unix::fs::symlink(&target, &link).expect("symlink");
    build_ok(&mission, &link, &[]);
    assert!(fs::symlink_metadata(&link).expect("link").file_type().is_symlink(), "the link is kept");
    let first = tree(&target);
    assert!(first.contains_key("metadata.yaml"), "the bag is in the target: {:?}", first.keys());
    build_ok(&mission, &link, &[]);
    assert!(fs::symlink_metadata(&link).expect("link").file_type().is_symlink());
    assert_eq!(tree(&target), first, "rebuilt in place, through the link");

    let dangling = dir.path().join("dangling");
    std::os::unix::fs::symlink(dir.path().join("nowhere"), &dangling).expect("symlink");
    let (status, _, stderr) = amc(&["build", s(&mission), "-o", s(&dangling), "--quiet"]);
    assert_eq!(status, EXIT_USAGE, "{stderr}");
    assert!(fs::symlink_metadata(&dangling).expect("kept").file_type().is_symlink());
    assert!(!dir.path().join("nowhere").exists());
}
