//! `amc build MISSION [-o DIR] [--seed N] [--report json] [--no-cache] [--quiet] [--target bag|ros2]`:
//! checks the mission, runs its plan graph (with the `.amc-cache/` beside it) and writes the rosbag2
//! directory, or publishes the trajectories to ROS 2.
//!
//! The bag is written to a temporary directory beside its destination and swapped into place only when
//! complete: a failed build writes nothing, and a previous bag is replaced only by a complete new one.
//!
//! `--report json` prints the build's figures (`"ok": true`, docs/language.md § 11: every warning of the
//! check and the build with its code and span), or for a
//! failed check or build `{"mission", "ok": false, "errors", "warnings", "diagnostics", "total_ms"}` with
//! the diagnostics as `amc check --format json` gives them.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use amc_runtime::pipeline::executor::{Progress, Silent, StageRecord};
use amc_runtime::pipeline::graph::StageNode;

use crate::cache::{DEFAULT_CAPACITY, FileCache};
use crate::check::FsLoader;
use crate::output::{DirOptions, write_dir_atomically};
use crate::{EXIT_FAILURE, EXIT_OK, EXIT_USAGE, Io};
use amc_compiler::build::{BuildOptions, Built, build};
use amc_compiler::codes;
use amc_compiler::diagnostics::{self, Diagnostic, RenderStyle, SourceMap};

/// Where the build goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Target {
    /// A rosbag2 directory (metadata.yaml + MCAP).
    Bag,
    /// Publish the trajectories to ROS 2 (as `amc publish`).
    Ros2,
}

/// `--report` formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ReportFormat {
    Json,
}

/// The flags of every command that builds a mission (`build`, `plot`, `publish`).
#[derive(Debug, Clone, Copy, clap::Args)]
pub struct RunFlags {
    /// Overrides the mission's planner seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Ignore and do not update `.amc-cache/`.
    #[arg(long)]
    pub no_cache: bool,
    /// No progress display.
    #[arg(long, short)]
    pub quiet: bool,
    /// Replace what is at the output path even when amc did not write it (`--force` of `build` and
    /// `plot`; not a flag of its own here).
    #[arg(skip)]
    pub force: bool,
}

#[derive(Debug, clap::Args)]
pub struct BuildArgs {
    /// The mission file.
    #[arg(value_name = "MISSION")]
    pub mission: String,
    /// The bag directory (default: the mission's `emit { bag }`, else `<stem>_bag` beside the mission).
    #[arg(short = 'o', long = "output", value_name = "DIR")]
    pub output: Option<PathBuf>,
    /// Print a report of the build on stdout.
    #[arg(long, value_enum, value_name = "FORMAT")]
    pub report: Option<ReportFormat>,
    #[command(flatten)]
    pub run: RunFlags,
    /// Fail when the build has warnings.
    #[arg(long)]
    pub deny_warnings: bool,
    /// Replace the directory at `-o` even when it is not a bag amc wrote (another recorder's bag, a
    /// directory of other files): it is deleted.
    #[arg(long)]
    pub force: bool,
    /// Write a bag (default) or publish to ROS 2.
    #[arg(long, value_enum, default_value_t = Target::Bag)]
    pub target: Target,
    #[command(flatten)]
    pub ros2: crate::publish::Ros2Args,
}

/// Stage progress on a terminal: one line per stage, a bar while long stages run. Stages report from
/// worker threads; each line is written whole under the process's stderr lock (so lines of parallel
/// stages do not mix), and a failed write (a closed terminal) only loses the line.
struct TerminalProgress;

impl TerminalProgress {
    fn show(&self, line: std::fmt::Arguments<'_>) {
        let mut stderr = std::io::stderr().lock();
        let _ = stderr.write_fmt(line).and_then(|()| stderr.flush());
    }
}

impl Progress for TerminalProgress {
    fn advanced(&self, node: &StageNode, fraction: f64) {
        let filled = ((fraction * 20.0).round() as usize).min(20);
        self.show(format_args!(
            "\r  {:<28} [{}{}] {:3.0}%",
            node.name,
            "#".repeat(filled),
            " ".repeat(20 - filled),
            fraction * 100.0
        ));
    }

    fn finished(&self, node: &StageNode, record: &StageRecord) {
        let how = if record.cached { "cached".to_string() } else { format!("{:.1} ms", record.ms) };
        self.show(format_args!("\r  {:<28} {how:<36}\n", node.name));
    }
}

/// The identity of this amc build, mixed into every cache key: version, executable size and mtime.
pub fn build_salt() -> Vec<u8> {
    let mut salt = env!("CARGO_PKG_VERSION").as_bytes().to_vec();
    if let Ok(exe) = std::env::current_exe()
        && let Ok(meta) = std::fs::metadata(exe)
    {
        salt.extend_from_slice(&meta.len().to_le_bytes());
        if let Ok(modified) = meta.modified()
            && let Ok(since) = modified.duration_since(std::time::UNIX_EPOCH)
        {
            salt.extend_from_slice(&since.as_nanos().to_le_bytes());
        }
    }
    salt
}

/// Renders diagnostics on stderr in the style `Io` asks for.
pub fn print_diagnostics(io: &mut Io<'_>, diagnostics: &[Diagnostic], sources: &SourceMap) {
    let style = if io.color { RenderStyle::Fancy } else { RenderStyle::Plain };
    let text = diagnostics::render(diagnostics, sources, style);
    let _ = io.stderr.write_all(text.as_bytes());
}

/// A mission checked and built, its diagnostics printed.
pub struct BuiltMission {
    pub sources: SourceMap,
    pub built: Built,
    /// Where its bag goes.
    pub bag_dir: PathBuf,
    /// The check's warnings and then the build's.
    pub warnings: Vec<Diagnostic>,
}

/// Checks and builds a mission file: the shared front half of `build`, `publish` and `plot`. On
/// failure the diagnostics have been printed and the exit status is returned. With `writes_bag`, a
/// bag directory that could never be written fails before the build runs.
pub fn check_and_build(
    mission: &str,
    flags: &RunFlags,
    bag_dir: Option<&Path>,
    writes_bag: bool,
    io: &mut Io<'_>,
) -> Result<BuiltMission, Failed> {
    let RunFlags { seed, no_cache, quiet, force } = *flags;
    let out = match amc_compiler::check_path(mission, &FsLoader) {
        Ok(out) => out,
        Err(why) => {
            let d =
                Diagnostic::error(&codes::io::CANNOT_READ_FILE, format!("cannot read `{mission}`: {why}"));
            let sources = SourceMap::new();
            print_diagnostics(io, std::slice::from_ref(&d), &sources);
            return Err(Failed::new(EXIT_USAGE, vec![d], &sources));
        }
    };
    print_diagnostics(io, &out.diagnostics, &out.sources);
    let Some(checked) = out.mission else {
        let mut all = out.diagnostics.clone();
        if !out.has_errors() {
            let d = Diagnostic::error(
                &codes::values::TOO_FEW_WAYPOINTS,
                format!("`{mission}` holds no mission to build"),
            );
            print_diagnostics(io, std::slice::from_ref(&d), &out.sources);
            all.push(d);
        }
        return Err(Failed::new(EXIT_FAILURE, all, &out.sources));
    };
    let bag_dir = bag_dir.map(Path::to_path_buf).unwrap_or_else(|| PathBuf::from(checked.bag_path()));
    if writes_bag && let Err(e) = crate::output::check_output_dir(&bag_dir, force) {
        let d = Diagnostic::error(e.code(), format!("cannot write `{}`: {e}", bag_dir.display()));
        print_diagnostics(io, std::slice::from_ref(&d), &out.sources);
        return Err(Failed::new(EXIT_USAGE, vec![d], &out.sources));
    }
    let bag_name = bag_dir
        .file_name()
        .map(|n| n.to_string_lossy().trim_end_matches(".bag").to_string())
        .filter(|n| !n.is_empty())
        .unwrap_or_else(|| checked.file.stem().to_string());
    let cache = FileCache::beside(Path::new(mission));
    if !no_cache {
        cache.remove_stale_temporaries();
    }
    // Entries this build stores or loads are newer (a second of slack for the file system's coarser
    // clock), so pruning never drops them.
    let now = std::time::SystemTime::now();
    let build_started = now.checked_sub(std::time::Duration::from_secs(1)).unwrap_or(now);
    let salt = build_salt();
    let show = io.stderr_is_terminal && !quiet && std::io::stderr().is_terminal();
    let progress: &dyn Progress = if show { &TerminalProgress } else { &Silent };
    let options = BuildOptions {
        seed,
        cache: if no_cache { None } else { Some(&cache) },
        progress,
        salt: &salt,
        bag_name,
    };
    let built = build(&checked, &options);
    if !no_cache {
        cache.prune(DEFAULT_CAPACITY, build_started);
    }
    match built {
        Ok(built) => {
            print_diagnostics(io, &built.warnings, &out.sources);
            let warnings = out.diagnostics.iter().chain(&built.warnings).cloned().collect();
            Ok(BuiltMission { sources: out.sources, built, bag_dir, warnings })
        }
        Err(diagnostics) => {
            print_diagnostics(io, &diagnostics, &out.sources);
            let all: Vec<Diagnostic> = out.diagnostics.iter().cloned().chain(diagnostics).collect();
            Err(Failed::new(EXIT_FAILURE, all, &out.sources))
        }
    }
}

/// A check or build that failed: its exit status and every diagnostic it printed (for the failure's
/// `--report json`).
#[derive(Debug)]
pub struct Failed {
    pub status: u8,
    pub report: amc_compiler::diagnostics::json::Report,
}

impl Failed {
    fn new(status: u8, diagnostics: Vec<Diagnostic>, sources: &SourceMap) -> Failed {
        Failed { status, report: amc_compiler::diagnostics::json::report(1, &diagnostics, sources) }
    }
}

/// The `--report json` object; `warnings` are the check's and the build's (as `--deny-warnings` counts
/// them), listed as `amc check --format json` lists diagnostics.
fn report_json(
    mission: &str,
    built: &Built,
    warnings: &[Diagnostic],
    sources: &SourceMap,
    total_ms: f64,
    bag: Option<&Path>,
) -> serde_json::Value {
    let s = &built.summary;
    let listed = amc_compiler::diagnostics::json::report(1, warnings, sources);
    let value = serde_json::json!({
        "mission": mission,
        "ok": true,
        "seed": built.lowered.mission.planner.seed,
        "duration_s": s.duration_s,
        "samples": s.samples,
        "stages": s.stages,
        "ee_error_m": s.ee_error_m,
        "planner": s.planner,
        "max_tilt_rad": s.max_tilt_rad,
        "min_clearance_m": s.min_clearance_m,
        "iterations": s.iterations,
        "saturation_s": s.saturation_s,
        "repair": s.repair,
        "waypoints": s.waypoints,
        "warnings": listed.warnings,
        "diagnostics": listed.diagnostics,
        "total_ms": total_ms,
        "bag": bag.map(|b| b.display().to_string()),
    });
    value
}

pub fn run(args: &BuildArgs, io: &mut Io<'_>) -> u8 {
    let started = Instant::now();
    if args.target == Target::Ros2 && args.output.is_some() {
        let _ = writeln!(
            io.stderr,
            "error: `-o` names the bag directory, but `--target ros2` writes no bag: drop `-o`, or write the \
             bag with `--target bag` (and publish it too with `emit {{ ros2: true }}`)"
        );
        return EXIT_USAGE;
    }
    let report_failure = |failed: Failed, io: &mut Io<'_>| -> u8 {
        if args.report == Some(ReportFormat::Json) {
            // The failure as JSON too: what a script reads instead of the stderr text.
            let json = serde_json::json!({
                "mission": args.mission,
                "ok": false,
                "errors": failed.report.errors,
                "warnings": failed.report.warnings,
                "diagnostics": failed.report.diagnostics,
                "total_ms": started.elapsed().as_secs_f64() * 1e3,
            });
            let text = serde_json::to_string_pretty(&json).unwrap_or_default() + "\n";
            if let Err(status) = crate::write_result(io, text.as_bytes()) {
                return status;
            }
        }
        failed.status
    };
    let flags = RunFlags { force: args.force, ..args.run };
    let BuiltMission { sources, built, bag_dir, warnings } = match check_and_build(
        &args.mission,
        &flags,
        args.output.as_deref(),
        args.target == Target::Bag,
        io,
    ) {
        Ok(parts) => parts,
        Err(failed) => return report_failure(failed, io),
    };
    // Warnings denied fail the build before anything is written or published.
    if args.deny_warnings && !warnings.is_empty() {
        let _ = writeln!(
            io.stderr,
            "error: {} warning(s) and `--deny-warnings`: nothing written or published",
            warnings.len()
        );
        return report_failure(Failed::new(EXIT_FAILURE, warnings, &sources), io);
    }
    let written = match args.target {
        Target::Bag => {
            let Some(bag) = built.bag() else {
                let d = Diagnostic::error(&codes::io::INTERNAL, "the build produced no bag".to_string());
                print_diagnostics(io, &[d], &sources);
                return EXIT_FAILURE;
            };
            let options = DirOptions { force: args.force, ..DirOptions::default() };
            if let Err(e) = write_dir_atomically(&bag_dir, &bag.files(), options) {
                let d = Diagnostic::error(e.code(), format!("cannot write `{}`: {e}", bag_dir.display()));
                print_diagnostics(io, &[d], &sources);
                return EXIT_USAGE;
            }
            if built.lowered.mission.emit.ros2
                && let Err(status) = crate::publish::publish_built(&built, &args.ros2, io)
            {
                return status;
            }
            Some(bag_dir.as_path())
        }
        Target::Ros2 => {
            if let Err(status) = crate::publish::publish_built(&built, &args.ros2, io) {
                return status;
            }
            None
        }
    };
    let total_ms = started.elapsed().as_secs_f64() * 1e3;
    match args.report {
        Some(ReportFormat::Json) => {
            let json = report_json(&args.mission, &built, &warnings, &sources, total_ms, written);
            let text = serde_json::to_string_pretty(&json).unwrap_or_default() + "\n";
            if let Err(status) = crate::write_result(io, text.as_bytes()) {
                return status;
            }
        }
        None if !args.run.quiet => {
            let s = &built.summary;
            let ee = s.ee_error_m.map_or(String::new(), |e| {
                format!(
                    ", end effector off the plan by {:.1} mm (uncompensated {:.1} mm)",
                    e.compensated_max * 1e3,
                    e.uncompensated_max * 1e3
                )
            });
            if let (Some(first), Some(last)) = (s.repair.first(), s.repair.last()) {
                // The repair loop: the excesses after each iteration and what it cost in flight time.
                let counts: Vec<String> = std::iter::once(first.violations_before)
                    .chain(s.repair.iter().map(|i| i.violations_after))
                    .map(|n| n.to_string())
                    .collect();
                let plural = if s.repair.len() == 1 { "" } else { "s" };
                let _ = writeln!(
                    io.stderr,
                    "repaired in {} iteration{plural}: {} joint-limit excesses, {:.2} s → {:.2} s",
                    s.repair.len(),
                    counts.join(" → "),
                    first.duration_before_s,
                    last.duration_after_s
                );
            }
            let target = written
                .map_or_else(|| "published to ROS 2".to_string(), |b| format!("wrote {}", b.display()));
            let _ = writeln!(
                io.stderr,
                "{target}: {:.2} s trajectory, {} samples{ee} ({total_ms:.0} ms)",
                s.duration_s, s.samples
            );
        }
        None => {}
    }
    EXIT_OK
}
