//! `amc build` on a terminal: its stderr a pseudo-terminal, as when a user runs it by hand. The stages
//! report progress from worker threads, so this is the run where a stream lock held for the whole run
//! (or any other lock shared with the main thread) would hang the build; tests elsewhere run the CLI
//! with captured streams, where no progress is drawn.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::fs::{File, OpenOptions};
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use rustix::pty::{OpenptFlags, grantpt, openpt, ptsname, unlockpt};

/// How long the build may take before it counts as hung (a debug build of peg_in_hole takes well under
/// a second).
const DEADLINE: Duration = Duration::from_secs(120);

/// A pseudo-terminal: the controlling side (read by the test) and the terminal side (the child's stderr).
fn pseudo_terminal() -> (File, File) {
    let controller = openpt(OpenptFlags::RDWR | OpenptFlags::NOCTTY).expect("open a pseudo-terminal");
    grantpt(&controller).expect("grantpt");
    unlockpt(&controller).expect("unlockpt");
    let name = ptsname(&controller, Vec::new()).expect("ptsname");
    let terminal = OpenOptions::new()
        .read(true)
        .write(true)
        .open(name.to_str().expect("a UTF-8 terminal name"))
        .expect("open the terminal side");
    (File::from(controller), terminal)
}

/// Runs `amc build` of peg_in_hole flown time-optimally (`smoothing: 0 s`) with the repair loop off, so
/// that it warns AMC0806,
/// with a pseudo-terminal as stderr (and `env` set): its exit status, everything it drew on the terminal
/// and the bag directory (inside `out`).
fn build_on_a_terminal(out: &Path, env: &[(&str, &str)]) -> (std::process::ExitStatus, String, PathBuf) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).ancestors().nth(2).unwrap();
    let source = std::fs::read_to_string(root.join("missions/peg_in_hole.mission")).unwrap();
    let time_optimal = source
        .replace("smoothing: 300 ms", "smoothing: 0 s")
        .replace("compensate { task: position }", "compensate { task: position, repair_iterations: 0 }");
    assert_ne!(source, time_optimal, "peg_in_hole smooths its timing by 300 ms");
    let mission = out.join("peg.mission");
    std::fs::write(&mission, time_optimal).unwrap();
    let bag = out.join("peg.bag");
    let (mut controller, terminal) = pseudo_terminal();
    let mut child = Command::new(env!("CARGO_BIN_EXE_amc"))
        .current_dir(root)
        .arg("build")
        .arg(&mission)
        .args(["--no-cache", "-o"])
        .arg(&bag)
        .env_remove("NO_COLOR")
        .envs(env.iter().copied())
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(terminal)
        .spawn()
        .expect("start amc");
    // The terminal's buffer is small: read it while the build runs, or a full buffer blocks the writer.
    let reader = std::thread::spawn(move || {
        let mut seen = Vec::new();
        let mut chunk = [0u8; 4096];
        // Ends with an error (EIO) once the child, the last holder of the terminal side, has exited.
        while let Ok(n) = controller.read(&mut chunk) {
            if n == 0 {
                break;
            }
            seen.extend_from_slice(&chunk[..n]);
        }
        String::from_utf8_lossy(&seen).into_owned()
    });
    let started = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if started.elapsed() > DEADLINE {
            child.kill().unwrap();
            child.wait().unwrap();
            panic!("`amc build` on a terminal did not finish within {DEADLINE:?}: it hangs");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    (status, reader.join().unwrap(), bag)
}

#[test]
fn a_build_on_a_terminal_draws_its_progress_and_finishes() {
    let out = tempfile::tempdir().unwrap();
    let (status, shown, bag) = build_on_a_terminal(out.path(), &[]);
    assert!(status.success(), "amc build failed ({status}):\n{shown}");
    for stage in ["plan start→approach", "time-parameterize", "simulate", "compensate", "verify", "emit"] {
        assert!(
            shown.lines().any(|l| l.contains(stage) && l.trim_end().ends_with("ms")),
            "no finished line for stage `{stage}` on the terminal:\n{shown}"
        );
    }
    assert!(shown.contains("] 100%"), "no progress bar reached 100%:\n{shown}");
    assert!(bag.join("metadata.yaml").is_file() && bag.join("peg_0.mcap").is_file(), "no bag at {bag:?}");
    // peg_in_hole's warnings (AMC0806), in colour.
    assert!(shown.contains("AMC0806") && shown.contains("\u{1b}["), "coloured warnings:\n{shown}");
}

#[test]
fn no_color_keeps_the_progress_and_drops_the_colours() {
    let out = tempfile::tempdir().unwrap();
    let (status, shown, _) = build_on_a_terminal(out.path(), &[("NO_COLOR", "1")]);
    assert!(status.success(), "amc build failed ({status}):\n{shown}");
    assert!(shown.contains("] 100%"), "the progress is still drawn:\n{shown}");
    assert!(shown.contains("AMC0806") && shown.contains('⚠'), "the warnings, box drawing and all:\n{shown}");
    assert!(!shown.contains('\u{1b}'), "no escape sequence under NO_COLOR:\n{shown:?}");
}
