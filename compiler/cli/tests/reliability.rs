//! Reliability of the real `amc` process (issue 25), what an in-process run cannot show: a report to a
//! full stdout fails, SIGTERM/SIGINT leave no temporaries and a killed run's are removed by the next,
//! concurrent builds into one new output all succeed, and a crash at any step of the replacement used
//! where the file system has no atomic directory exchange leaves a complete bag at the path.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR")).ancestors().nth(2).unwrap()
}

/// `amc ARGS` run from the workspace root, stdin closed.
fn amc(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_amc"));
    c.current_dir(root()).args(args).stdin(Stdio::null()).env_remove("AMC_TEST_NO_EXCHANGE");
    c.env_remove("AMC_TEST_STOP_AFTER_STEP").env_remove("AMC_TEST_HOLD_TEMPORARY_MS");
    c
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A copy of `missions/<name>.mission` in `dir`.
fn mission(name: &str, dir: &Path) -> PathBuf {
    let file = dir.join(format!("{name}.mission"));
    fs::copy(root().join(format!("missions/{name}.mission")), &file).unwrap();
    file
}

fn succeed(c: &mut Command) {
    let out = c.stdout(Stdio::null()).stderr(Stdio::piped()).output().unwrap();
    assert!(out.status.success(), "{c:?}: {}", String::from_utf8_lossy(&out.stderr));
}

/// The names in `dir` that are amc's temporaries.
fn temporaries(dir: &Path) -> Vec<String> {
    let Ok(listing) = fs::read_dir(dir) else { return Vec::new() };
    listing
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".amc-tmp-"))
        .collect()
}

/// The complete bag at `dir`: `metadata.yaml` and every file it lists (name → bytes), or `None` when
/// the metadata or a listed file is missing. An interim copy that amc's in-place replacement lists
/// while it renames the files (`".amc-new-NAME"`) counts under its final name, `NAME`, as a reader
/// sees the same bag through either.
fn complete_bag(dir: &Path) -> Option<BTreeMap<String, Vec<u8>>> {
    let mut metadata = fs::read_to_string(dir.join("metadata.yaml")).ok()?;
    let mut bag = BTreeMap::new();
    let listed: Vec<String> = metadata
        .lines()
        .skip_while(|l| l.trim() != "relative_file_paths:")
        .skip(1)
        .map_while(|l| l.trim().strip_prefix("- ").map(|n| n.trim_matches('"').to_string()))
        .collect();
    for name in listed {
        let bytes = fs::read(dir.join(&name)).ok()?;
        let final_name = match name.strip_prefix(".amc-new") {
            Some(rest) => {
                rest.trim_start_matches(|c: char| c.is_ascii_digit()).strip_prefix('-')?.to_string()
            }
            None => name.clone(),
        };
        metadata = metadata.replace(&format!("\"{name}\""), &final_name);
        bag.insert(final_name, bytes);
    }
    if bag.is_empty() {
        return None;
    }
    bag.insert("metadata.yaml".into(), metadata.into_bytes());
    Some(bag)
}

/// Issue 25.4: a report or diagnostics as JSON that cannot be written (stdout is /dev/full) is an
/// error: exit 2 and AMC0007 on stderr, never exit 0 with the report lost.
#[test]
fn a_report_to_a_full_stdout_exits_2() {
    let dir = tempfile::tempdir().unwrap();
    let peg = mission("peg_in_hole", dir.path());
    let out = dir.path().join("out");
    let runs: [&[&str]; 7] = [
        &["check", "--format", "json", s(&peg)],
        &["build", s(&peg), "-o", s(&out), "--quiet", "--report", "json"],
        &["graph", s(&peg)],
        &["explain", "--list"],
        &["sweep", s(&peg), "--trials", "2", "--quiet", "--report", "json"],
        &["sweep", s(&peg), "--trials", "2", "--quiet"],
        &["sweep", s(&peg), "--trial", "1", "--quiet", "--report", "json"],
    ];
    for args in runs {
        let full = fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
        let run = amc(args).stdout(full).stderr(Stdio::piped()).output().unwrap();
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(2), "amc {args:?} > /dev/full: {stderr}");
        assert!(stderr.contains("AMC0007") && stderr.contains("standard output"), "{args:?}: {stderr}");
    }
}

/// Starts `amc build MISSION -o OUT --no-cache` holding each finished temporary for a minute, and
/// waits until the output's temporary exists (the build is then between writing its bag and renaming
/// it into place).
fn build_held_at_its_temporary(peg: &Path, out: &Path) -> std::process::Child {
    let mut child = amc(&["build", s(peg), "-o", s(out), "--no-cache", "--quiet"])
        .env("AMC_TEST_HOLD_TEMPORARY_MS", "60000")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let started = Instant::now();
    while temporaries(out.parent().unwrap()).is_empty() {
        assert!(child.try_wait().unwrap().is_none(), "the build ended before writing its temporary");
        assert!(started.elapsed() < Duration::from_secs(120), "no temporary within 120 s");
        std::thread::sleep(Duration::from_millis(20));
    }
    child
}

fn wait_at_most(child: &mut std::process::Child, limit: Duration) -> ExitStatus {
    let started = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return status;
        }
        if started.elapsed() > limit {
            child.kill().unwrap();
            panic!("amc did not end within {limit:?} of the signal");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Issue 25.6: SIGTERM or SIGINT to a build that holds a temporary of its bag removes it before the
/// process ends (by that signal); a SIGKILLed build's temporary is removed by the next build.
#[cfg(unix)]
#[test]
fn signals_leave_no_temporaries_and_a_killed_runs_are_removed_next_time() {
    use std::os::unix::process::ExitStatusExt;
    let dir = tempfile::tempdir().unwrap();
    let peg = mission("peg_in_hole", dir.path());
    let out = dir.path().join("out");
    for (signal, number) in [("-TERM", 15), ("-INT", 2)] {
        let mut child = build_held_at_its_temporary(&peg, &out);
        succeed(Command::new("kill").args([signal, &child.id().to_string()]));
        let status = wait_at_most(&mut child, Duration::from_secs(30));
        assert_eq!(status.signal(), Some(number), "ended by the signal: {status:?}");
        assert_eq!(temporaries(dir.path()), Vec::<String>::new(), "after {signal}");
        assert!(!out.exists(), "no output either");
    }
    let mut child = build_held_at_its_temporary(&peg, &out);
    child.kill().unwrap();
    child.wait().unwrap();
    let left = temporaries(dir.path());
    assert_eq!(left.len(), 1, "SIGKILL leaves its temporary: {left:?}");
    succeed(&mut amc(&["build", s(&peg), "-o", s(&out), "--no-cache", "--quiet"]));
    assert_eq!(temporaries(dir.path()), Vec::<String>::new(), "the next build removed {left:?}");
    assert!(complete_bag(&out).is_some());
}

/// Issue 25.5: 20 pairs of concurrent builds, each pair into one new output, all succeed and leave a
/// complete bag (one build's whole) and no temporaries.
#[test]
fn concurrent_builds_into_one_new_output_all_succeed() {
    let dir = tempfile::tempdir().unwrap();
    let peg = mission("peg_in_hole", dir.path());
    // A warm cache, so that each build is mostly the write of its bag.
    let reference = dir.path().join("reference");
    succeed(&mut amc(&["build", s(&peg), "-o", s(&reference), "--quiet"]));
    for pair in 0..20 {
        let out = dir.path().join(format!("out{pair}"));
        let children: Vec<_> = (0..2)
            .map(|_| {
                amc(&["build", s(&peg), "-o", s(&out), "--quiet"])
                    .stdout(Stdio::null())
                    .stderr(Stdio::piped())
                    .spawn()
                    .unwrap()
            })
            .collect();
        for child in children {
            let run = child.wait_with_output().unwrap();
            assert!(run.status.success(), "pair {pair}: {}", String::from_utf8_lossy(&run.stderr));
        }
        let bag = complete_bag(&out).unwrap_or_else(|| panic!("pair {pair}: no complete bag"));
        assert_eq!(bag.len(), 2, "pair {pair}: metadata and one MCAP file");
        assert!(temporaries(dir.path()).is_empty(), "pair {pair}: {:?}", temporaries(dir.path()));
    }
}

/// Issue 25.3: with the atomic exchange unavailable (forced by AMC_TEST_NO_EXCHANGE, as on NFS, SMB,
/// 9p, FUSE), a build replacing a bag and killed after any step of the in-place replacement
/// (AMC_TEST_STOP_AFTER_STEP ends the process there, cleaning nothing up) leaves a complete bag at the path, the old one
/// or the new one, never a mix; and the next build completes the new one.
#[test]
fn without_the_exchange_a_crash_at_every_step_leaves_a_complete_bag() {
    let dir = tempfile::tempdir().unwrap();
    let (peg, labyrinth) = (mission("peg_in_hole", dir.path()), mission("labyrinth", dir.path()));
    // The old bag (peg_in_hole) and the new one (labyrinth) under one output name, as references.
    let refs = |m: &Path, name: &str| {
        let out = dir.path().join(name).join("out");
        fs::create_dir_all(out.parent().unwrap()).unwrap();
        succeed(&mut amc(&["build", s(m), "-o", s(&out), "--quiet"]));
        complete_bag(&out).unwrap()
    };
    let (old, new) = (refs(&peg, "old"), refs(&labyrinth, "new"));
    assert_eq!(old.keys().collect::<Vec<_>>(), new.keys().collect::<Vec<_>>(), "same file names");
    let out = dir.path().join("out");
    let (mut crashes, mut saw_new_after_crash) = (0, false);
    for step in 1.. {
        assert!(step < 50, "the replacement never finished");
        let _ = fs::remove_dir_all(&out);
        succeed(&mut amc(&["build", s(&peg), "-o", s(&out), "--quiet"]));
        let run = amc(&["build", s(&labyrinth), "-o", s(&out), "--quiet"])
            .env("AMC_TEST_NO_EXCHANGE", "1")
            .env("AMC_TEST_STOP_AFTER_STEP", step.to_string())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .unwrap();
        let bag = complete_bag(&out).unwrap_or_else(|| panic!("no complete bag after step {step}"));
        assert!(bag == old || bag == new, "after step {step}: a mix of the two bags");
        if run.success() {
            assert_eq!(bag, new, "a finished write leaves the new bag");
            break;
        }
        assert_eq!(run.code(), Some(86), "stopped after step {step}");
        crashes += 1;
        saw_new_after_crash |= bag == new;
        // The next build (without the exchange, no crash) finishes the job.
        let next = amc(&["build", s(&labyrinth), "-o", s(&out), "--quiet"])
            .env("AMC_TEST_NO_EXCHANGE", "1")
            .output();
        let next = next.unwrap();
        let stderr = String::from_utf8_lossy(&next.stderr);
        assert!(
            next.status.success(),
            "the build after a crash at step {step}: {}",
            &stderr[stderr.len().saturating_sub(600)..]
        );
        assert_eq!(complete_bag(&out).as_ref(), Some(&new), "after a crash at step {step}, the next build");
        let mut names: Vec<String> = fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        assert_eq!(names, new.keys().cloned().collect::<Vec<_>>(), "nothing but the bag's files");
    }
    assert!(crashes >= 3, "{crashes} steps crashed");
    assert!(saw_new_after_crash, "the new bag is complete before the last step");
}
