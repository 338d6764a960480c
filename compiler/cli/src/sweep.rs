//! `amc sweep MISSION`: flies the compiled trajectory (built, or read from the cache) through many
//! aircraft that differ from the planning model (the mission's `sweep { … }` section, issue 21) and
//! reports how often the mission's requirements hold, compensated vs uncompensated; `amc sweep merge
//! PARTS…` joins the partial results of `--shard I/N` runs into the report a single run gives.
//!
//! Outputs: a terminal summary (stdout, or stderr with `--report json`), the JSON report (schema in
//! `docs/language.md`, "`amc sweep`"), and with `-o DIR`: `report.json`, the SVG figures, a shard's
//! `part-I-of-N.json`, or with `--trial K` the trial's bag `trial-K_bag`. Every file is written
//! through a temporary file and a rename ([`crate::output`]); the report and the figures replace files
//! of their names only when the manifest `amc-figures.txt` beside them lists them as amc's, as
//! `amc plot`'s do (or with `--force`). A report or summary that cannot be written to stdout is an
//! error (exit 2). Trials run on rayon's pool; the
//! records depend only on the seed and the trial index, so the report is the same on any number of
//! threads and in shards merged.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use amc_compiler::check::sweep::SweepSection;
use amc_compiler::codes;
use amc_compiler::diagnostics::{Diagnostic, SourceMap};
use amc_runtime::base::model::Mission;
use amc_runtime::pipeline::graph::StageKind;
use amc_runtime::pipeline::{self, Artifact};
use amc_runtime::sweep::{
    CompiledFlight, FlightSummary, Requirement, RequirementCheck, Shard, Sweep, SweepPartial, SweepReport,
    SweepRequirements, SweepSpec,
};
use serde::{Deserialize, Serialize};

use crate::build::{ReportFormat, RunFlags, check_and_build, print_diagnostics};
use crate::check::FsLoader;
use crate::output::{DirOptions, write_dir_atomically, write_figures, write_file_atomically};
use crate::{EXIT_FAILURE, EXIT_OK, EXIT_USAGE, Io};

/// How many of the worst trials a report lists.
pub const WORST_TRIALS: usize = 5;

/// The format tag of a shard's partial result.
pub const PART_FORMAT: &str = "amc-sweep-part/1";
/// The format tag of the report.
pub const REPORT_FORMAT: &str = "amc-sweep-report/1";

#[derive(Debug, clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct SweepArgs {
    #[command(subcommand)]
    pub command: Option<SweepCommand>,
    /// The mission file.
    #[arg(value_name = "MISSION", required = true)]
    pub mission: Option<String>,
    /// Number of trials (default: the mission's `sweep { trials }`, else 1000).
    #[arg(long)]
    pub trials: Option<u64>,
    /// The sweep's seed (default: the mission's `sweep { seed }`, else 0).
    #[arg(long)]
    pub seed: Option<u64>,
    /// The differences to fly when the mission has no `sweep` section (`nominal`: none).
    #[arg(long, value_enum)]
    pub scenario: Option<Scenario>,
    /// Print the JSON report on stdout (the summary then goes to stderr).
    #[arg(long, value_enum, value_name = "FORMAT")]
    pub report: Option<ReportFormat>,
    /// Directory for report.json and the figures (a shard's part, a trial's bag).
    #[arg(short = 'o', long = "output", value_name = "DIR")]
    pub output: Option<PathBuf>,
    /// Fly trial K alone (with `-o`, write its bag).
    #[arg(long, value_name = "K", conflicts_with = "shard")]
    pub trial: Option<u64>,
    /// Fly the trials K ≡ I (mod N) and write a partial result; `env`: I and N from
    /// SLURM_ARRAY_TASK_ID/SLURM_ARRAY_TASK_COUNT or JOB_COMPLETION_INDEX (N from --shard-count or
    /// AMC_SHARD_COUNT).
    #[arg(long, value_name = "I/N|env")]
    pub shard: Option<String>,
    /// The shard count N for `--shard env` under a Kubernetes indexed Job.
    #[arg(long, value_name = "N")]
    pub shard_count: Option<u64>,
    /// Leave the wall time (`total_ms`) out of the report, so that reports compare byte for byte.
    #[arg(long)]
    pub no_timing: bool,
    /// Ignore and do not update `.amc-cache/`.
    #[arg(long)]
    pub no_cache: bool,
    /// No progress display.
    #[arg(long, short)]
    pub quiet: bool,
    /// Overwrite files of the report's and figures' names in `-o DIR` even when amc did not write
    /// them (by default only those its manifest `amc-figures.txt` lists).
    #[arg(long)]
    pub force: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Scenario {
    Nominal,
    Moderate,
}

#[derive(Debug, clap::Subcommand)]
pub enum SweepCommand {
    /// Merge the partial results of `amc sweep --shard` into the report of the whole sweep.
    Merge(MergeArgs),
}

#[derive(Debug, clap::Args)]
pub struct MergeArgs {
    /// The partial results (`part-I-of-N.json`).
    #[arg(value_name = "PARTS", required = true)]
    pub parts: Vec<PathBuf>,
    /// Print the JSON report on stdout (the summary then goes to stderr).
    #[arg(long, value_enum, value_name = "FORMAT")]
    pub report: Option<ReportFormat>,
    /// Directory for report.json and the figures.
    #[arg(short = 'o', long = "output", value_name = "DIR")]
    pub output: Option<PathBuf>,
    /// Leave the wall time (`total_ms`) out of the report, so that reports compare byte for byte.
    #[arg(long)]
    pub no_timing: bool,
    /// Overwrite files of the report's and figures' names in `-o DIR` even when amc did not write them.
    #[arg(long)]
    pub force: bool,
}

/// A shard's partial result as written to `part-I-of-N.json`: the records and what the report
/// needs besides them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PartFile {
    pub format: String,
    pub shard: [u64; 2],
    pub context: ReportContext,
    pub partial: SweepPartial,
}

/// Names and requirements of the mission, for the report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReportContext {
    pub mission: String,
    pub waypoints: Vec<String>,
    pub obstacles: Vec<String>,
    pub constraints: Vec<String>,
    pub joints: Vec<String>,
    pub require: SweepRequirements,
}

impl ReportContext {
    fn of(mission: &Mission, require: SweepRequirements) -> ReportContext {
        ReportContext {
            mission: mission.name.clone(),
            waypoints: mission.waypoints.iter().map(|w| w.name.clone()).collect(),
            obstacles: mission.world.obstacles.iter().map(|o| o.name.clone()).collect(),
            constraints: mission.constraints.iter().map(|c| c.name.clone()).collect(),
            joints: mission
                .robot
                .arm
                .as_ref()
                .map_or_else(Vec::new, |a| a.joints.iter().map(|j| j.name.clone()).collect()),
            require,
        }
    }

    /// The requirement's name in the report: `obstacle:NAME`, `constraint:NAME`, `joint_limit:NAME`,
    /// `self_collision`, `world_bounds`, `airborne`.
    fn requirement(&self, r: &Requirement) -> String {
        let name = |names: &[String], i: usize| names.get(i).cloned().unwrap_or_else(|| i.to_string());
        match r {
            Requirement::Obstacle(o) => format!("obstacle:{}", name(&self.obstacles, o.0)),
            Requirement::Constraint(c) => format!("constraint:{}", name(&self.constraints, c.0)),
            Requirement::JointLimit(j) => format!("joint_limit:{}", name(&self.joints, *j)),
            Requirement::SelfCollision => "self_collision".into(),
            Requirement::WorldBounds => "world_bounds".into(),
            Requirement::Airborne => "airborne".into(),
        }
    }

    fn span(&self, pair: usize) -> String {
        match (self.waypoints.get(pair), self.waypoints.get(pair + 1)) {
            (Some(a), Some(b)) => format!("{a}..{b}"),
            _ => format!("pair {pair}"),
        }
    }
}

pub fn run(args: &SweepArgs, io: &mut Io<'_>) -> u8 {
    if let Some(SweepCommand::Merge(merge)) = &args.command {
        return run_merge(merge, io);
    }
    let Some(mission_path) = args.mission.as_deref() else {
        return usage(io, "amc sweep needs a MISSION (or `merge PARTS…`)");
    };
    let shard = match resolve_shard(args.shard.as_deref(), args.shard_count, &|k| std::env::var(k).ok()) {
        Ok(s) => s,
        Err(message) => return usage(io, &message),
    };
    if shard.is_some() && args.output.is_none() {
        return usage(io, "`--shard` writes its partial result into `-o DIR`");
    }
    let flags = RunFlags { seed: None, no_cache: args.no_cache, quiet: args.quiet, force: false };
    let crate::build::BuiltMission { sources, built, .. } =
        match check_and_build(mission_path, &flags, None, false, io) {
            Ok(parts) => parts,
            Err(failed) => return failed.status,
        };
    // The sweep section (the build keeps only the mission model): checked again, silently (the check
    // above printed its diagnostics and had no errors).
    let section =
        amc_compiler::check_path(mission_path, &FsLoader).ok().and_then(|o| o.mission).and_then(|m| m.sweep);
    let (mut spec, require) = match (section, args.scenario) {
        (Some(SweepSection { spec, require }), None) => (spec, require),
        (_, Some(Scenario::Moderate)) => (SweepSpec::moderate(), SweepRequirements::default()),
        (Some(SweepSection { require, .. }), Some(Scenario::Nominal)) => (SweepSpec::default(), require),
        (None, _) => (SweepSpec::default(), SweepRequirements::default()),
    };
    if let Some(t) = args.trials {
        spec.trials = t;
    }
    if let Some(s) = args.seed {
        spec.seed = s;
    }
    let mission = &built.lowered.mission;
    let (Some(Artifact::Trajectory(trajectory)), compensation) =
        (built.artifact(&StageKind::TimeParameterize), built.artifact(&StageKind::Compensate))
    else {
        return internal(io, "the build has no time-parameterised trajectory", &sources);
    };
    let compensation = match compensation {
        Some(Artifact::Compensated(c)) => Some(c.as_ref()),
        _ => None,
    };
    // The flight the bag carries: the repair loop's last where it changed the flight.
    let (trajectory, compensation) =
        match amc_runtime::pipeline::repaired_flight(&built.lowered.graph, &built.execution) {
            Some(r) => (&r.trajectory, Some(&r.compensated)),
            None => (trajectory, compensation),
        };
    let flight = CompiledFlight::new(trajectory, compensation);
    let sweep = match Sweep::new(mission, flight, spec) {
        Ok(s) => s,
        Err(e) => return sweep_error(io, &e.to_string(), &sources),
    };
    let context = ReportContext::of(mission, require);
    if let Some(k) = args.trial {
        return run_trial(args, io, &sweep, &built, &context, k, &sources);
    }
    let started = std::time::Instant::now();
    let shard_used = shard.unwrap_or(Shard::ALL);
    let to_fly = (0..sweep.spec().trials).filter(|k| shard_used.contains(*k)).count() as u64;
    let show = io.stderr_is_terminal && !args.quiet && std::io::stderr().is_terminal();
    let last_shown = Mutex::new(0u64);
    let progress = |done: u64| {
        if !show {
            return;
        }
        // At most about a hundred redraws.
        let Ok(mut last) = last_shown.lock() else { return };
        if done == to_fly || done >= *last + to_fly.div_ceil(100) {
            *last = done;
            eprint!("\r  sweep: {done}/{to_fly} trials ({} flights each)", 2);
            if done == to_fly {
                eprintln!();
            }
        }
    };
    let partial = match sweep.run(shard_used, &progress) {
        Ok(p) => p,
        Err(e) => return sweep_error(io, &e.to_string(), &sources),
    };
    let total_ms = started.elapsed().as_secs_f64() * 1e3;
    if let Some(shard) = shard {
        let part =
            PartFile { format: PART_FORMAT.into(), shard: [shard.index, shard.count], context, partial };
        let Some(dir) = &args.output else { return EXIT_USAGE };
        let name = format!("part-{}-of-{}.json", shard.index, shard.count);
        let bytes = match serde_json::to_vec(&part) {
            Ok(b) => b,
            Err(e) => return internal(io, &format!("the partial result cannot be written: {e}"), &sources),
        };
        if let Err(e) =
            std::fs::create_dir_all(dir).and_then(|()| write_file_atomically(&dir.join(&name), &bytes))
        {
            return cannot_write(io, dir, &e);
        }
        let report = part.partial.report(WORST_TRIALS);
        let text = summary_text(&report, &part.context, &[], Some(total_ms));
        if args.report.is_some() {
            let _ = write!(io.stderr, "{text}");
        } else if let Err(status) = crate::write_result(io, text.as_bytes()) {
            return status;
        }
        let _ = writeln!(io.stderr, "wrote {}", dir.join(&name).display());
        return EXIT_OK;
    }
    finish(
        io,
        &partial,
        &context,
        (!args.no_timing).then_some(total_ms),
        args.report,
        args.output.as_deref().map(|dir| (dir, args.force)),
        Some(&sweep),
    )
}

/// The report, its summary, its files; the exit status (1 when a sweep requirement fails).
fn finish(
    io: &mut Io<'_>,
    partial: &SweepPartial,
    context: &ReportContext,
    total_ms: Option<f64>,
    format: Option<ReportFormat>,
    output: Option<(&Path, bool)>,
    sweep: Option<&Sweep<'_>>,
) -> u8 {
    let report = partial.report(WORST_TRIALS);
    let checks = context.require.check(&report.compensated);
    let json = report_json(&report, context, &checks, total_ms);
    let mut text = match serde_json::to_string_pretty(&json) {
        Ok(t) => t,
        Err(e) => return internal(io, &format!("the report cannot be written: {e}"), &SourceMap::new()),
    };
    text.push('\n');
    let summary = summary_text(&report, context, &checks, total_ms);
    // What goes to stdout is the result: a failed write of it is the command's failure (exit 2).
    let written = if format.is_some() {
        let _ = write!(io.stderr, "{summary}");
        crate::write_result(io, text.as_bytes())
    } else {
        crate::write_result(io, summary.as_bytes())
    };
    if let Err(status) = written {
        return status;
    }
    if let Some((dir, force)) = output {
        let mut files: Vec<(String, Vec<u8>)> = vec![("report.json".into(), text.into_bytes())];
        match figures(&report, partial, sweep) {
            Ok(f) => files.extend(f),
            Err(message) => {
                let d = Diagnostic::warning(
                    &codes::io::INTERNAL,
                    format!("the sweep's figures cannot be drawn: {message}"),
                );
                print_diagnostics(io, &[d], &SourceMap::new());
            }
        }
        // Like `amc plot`'s figures: a file of one of these names is replaced only when the manifest
        // beside it lists it as amc's (or with `--force`).
        let named: Vec<(&str, &[u8])> = files.iter().map(|(n, b)| (n.as_str(), b.as_slice())).collect();
        if let Err(e) = write_figures(dir, &named, force) {
            let d = Diagnostic::error(e.code(), format!("cannot write to `{}`: {e}", dir.display()));
            print_diagnostics(io, &[d], &SourceMap::new());
            return EXIT_USAGE;
        }
        let names: Vec<&str> = files.iter().map(|(n, _)| n.as_str()).collect();
        let _ = writeln!(io.stderr, "wrote {} to {}", names.join(", "), dir.display());
    }
    let failed: Vec<&RequirementCheck> = checks.iter().filter(|c| !c.held).collect();
    if failed.is_empty() {
        return EXIT_OK;
    }
    let d = Diagnostic::error(
        &codes::values::SWEEP_REQUIREMENT_FAILED,
        format!(
            "the sweep misses its requirements: {}",
            failed.iter().map(|c| describe_check(c)).collect::<Vec<_>>().join("; ")
        ),
    );
    print_diagnostics(io, &[d], &SourceMap::new());
    EXIT_FAILURE
}

fn describe_check(c: &RequirementCheck) -> String {
    if c.name == "success" {
        format!("success {:.1} % (required at least {:.1} %)", 100.0 * c.measured, 100.0 * c.bound)
    } else {
        format!("{} {:.2} mm (required at most {:.2} mm)", c.name, 1e3 * c.measured, 1e3 * c.bound)
    }
}

fn run_merge(args: &MergeArgs, io: &mut Io<'_>) -> u8 {
    let started = std::time::Instant::now();
    let mut parts = Vec::new();
    let mut context: Option<ReportContext> = None;
    for path in &args.parts {
        let part: PartFile = match std::fs::read(path).map_err(|e| e.to_string()).and_then(|b| {
            serde_json::from_slice(&b)
                .map_err(|e| format!("not a partial result of `amc sweep --shard`: {e}"))
        }) {
            Ok(p) => p,
            Err(why) => {
                let d = Diagnostic::error(
                    &codes::io::CANNOT_READ_FILE,
                    format!("cannot read `{}`: {why}", path.display()),
                );
                print_diagnostics(io, &[d], &SourceMap::new());
                return EXIT_USAGE;
            }
        };
        if part.format != PART_FORMAT {
            return usage(
                io,
                &format!("`{}` is of format `{}`, not `{PART_FORMAT}`", path.display(), part.format),
            );
        }
        match &context {
            Some(c) if *c != part.context => {
                return usage(io, &format!("`{}` is a part of another mission's sweep", path.display()));
            }
            _ => context = Some(part.context.clone()),
        }
        parts.push(part.partial);
    }
    let Some(context) = context else { return usage(io, "nothing to merge") };
    let merged = match SweepPartial::merge(&parts) {
        Ok(m) => m,
        Err(e) => return usage(io, &format!("the parts do not merge: {e}")),
    };
    if !merged.is_complete() {
        let _ = writeln!(
            io.stderr,
            "warning: the parts hold {} of the sweep's {} trials; the report covers those",
            merged.records.len(),
            merged.trials
        );
    }
    let total_ms = started.elapsed().as_secs_f64() * 1e3;
    finish(
        io,
        &merged,
        &context,
        (!args.no_timing).then_some(total_ms),
        args.report,
        args.output.as_deref().map(|dir| (dir, args.force)),
        None,
    )
}

/// `--trial K`: fly trial K alone, print its record, and with `-o DIR` write its bag.
fn run_trial(
    args: &SweepArgs,
    io: &mut Io<'_>,
    sweep: &Sweep<'_>,
    built: &amc_compiler::build::Built,
    context: &ReportContext,
    k: u64,
    sources: &SourceMap,
) -> u8 {
    let draw = sweep.draw(k);
    let flights = match sweep.fly(&draw) {
        Ok(f) => f,
        Err(e) => return sweep_error(io, &e.to_string(), sources),
    };
    let describe = |name: &str, f: &amc_runtime::sweep::FlightOutcome| {
        let failed: Vec<String> = f
            .failures
            .iter()
            .map(|x| {
                format!(
                    "{} ({}, t = {:.2} s)",
                    context.requirement(&x.requirement),
                    context.span(x.pair),
                    x.t
                )
            })
            .collect();
        format!(
            "  {name:<13} {}  max end-effector error {:.2} mm{}\n",
            if f.success { "success" } else { "FAILED " },
            1e3 * f.ee_error_max,
            if failed.is_empty() { String::new() } else { format!("; failed: {}", failed.join(", ")) }
        )
    };
    let mut text = format!("trial {k} of sweep seed {}:\n", sweep.spec().seed);
    text.push_str(&describe("compensated", &flights.record.compensated));
    if let Some(u) = &flights.record.uncompensated {
        text.push_str(&describe("uncompensated", u));
    }
    let written = if args.report.is_some() {
        let _ = write!(io.stderr, "{text}");
        let json = serde_json::json!({ "trial": k, "seed": sweep.spec().seed, "record": flights.record });
        let json = format!("{}\n", serde_json::to_string_pretty(&json).unwrap_or_default());
        crate::write_result(io, json.as_bytes())
    } else {
        crate::write_result(io, text.as_bytes())
    };
    if let Err(status) = written {
        return status;
    }
    let Some(dir) = &args.output else { return EXIT_OK };
    let mission = &built.lowered.mission;
    let inputs: Vec<&Artifact> = built.execution.artifacts.iter().collect();
    let name = format!("trial-{k}");
    let bag = pipeline::bag::content(mission, &inputs)
        .map_err(|e| e.to_string())
        .and_then(|c| {
            amc_runtime::sweep::bag::trial_bag_content(mission, c, &flights).map_err(|e| e.to_string())
        })
        .and_then(|c| {
            let mut options = amc_runtime::output::emit::BagOptions::new(name.clone());
            options.topic_prefix = mission.emit.topic_prefix.clone();
            amc_runtime::output::emit::build_bag(&c, &options).map_err(|e| e.to_string())
        });
    let bag = match bag {
        Ok(b) => b,
        Err(e) => return internal(io, &format!("the trial's bag cannot be built: {e}"), sources),
    };
    let dest = dir.join(format!("{name}_bag"));
    if let Err(e) = std::fs::create_dir_all(dir) {
        return cannot_write(io, &dest, &e);
    }
    if let Err(e) = write_dir_atomically(&dest, &bag.files(), DirOptions::default()) {
        let d = Diagnostic::error(e.code(), format!("cannot write `{}`: {e}", dest.display()));
        print_diagnostics(io, &[d], &SourceMap::new());
        return EXIT_USAGE;
    }
    let _ = writeln!(io.stderr, "wrote {}", dest.display());
    EXIT_OK
}

/// The shard of `--shard` (`I/N`, or `env`: from the scheduler's environment, read through `env`).
pub fn resolve_shard(
    flag: Option<&str>,
    count_flag: Option<u64>,
    env: &dyn Fn(&str) -> Option<String>,
) -> Result<Option<Shard>, String> {
    let Some(flag) = flag else { return Ok(None) };
    let number = |what: &str, v: &str| {
        v.trim().parse::<u64>().map_err(|_| format!("{what} is not a whole number: `{v}`"))
    };
    let (index, count) = if flag == "env" {
        if let Some(id) = env("SLURM_ARRAY_TASK_ID") {
            // Arrays may start anywhere (`--array=1-8`): the index counts from the array's first task.
            let id = number("SLURM_ARRAY_TASK_ID", &id)?;
            let min = env("SLURM_ARRAY_TASK_MIN")
                .map(|v| number("SLURM_ARRAY_TASK_MIN", &v))
                .transpose()?
                .unwrap_or(0);
            let count = match count_flag {
                Some(c) => c,
                None => number(
                    "SLURM_ARRAY_TASK_COUNT",
                    &env("SLURM_ARRAY_TASK_COUNT").ok_or("SLURM_ARRAY_TASK_COUNT is not set")?,
                )?,
            };
            (id.checked_sub(min).ok_or("SLURM_ARRAY_TASK_ID is below SLURM_ARRAY_TASK_MIN")?, count)
        } else if let Some(i) = env("JOB_COMPLETION_INDEX") {
            let count = match count_flag {
                Some(c) => c,
                None => number(
                    "AMC_SHARD_COUNT",
                    &env("AMC_SHARD_COUNT").ok_or("JOB_COMPLETION_INDEX is set: give the shard count with --shard-count N or AMC_SHARD_COUNT")?,
                )?,
            };
            (number("JOB_COMPLETION_INDEX", &i)?, count)
        } else {
            return Err("`--shard env`: neither SLURM_ARRAY_TASK_ID nor JOB_COMPLETION_INDEX is set".into());
        }
    } else {
        let (i, n) =
            flag.split_once('/').ok_or_else(|| format!("`--shard {flag}`: write I/N, e.g. 0/4, or env"))?;
        (number("the shard index", i)?, number("the shard count", n)?)
    };
    Shard::new(index, count)
        .map(Some)
        .ok_or_else(|| format!("shard {index} of {count}: the index must be below the count"))
}

fn percentiles_json(p: &Option<amc_runtime::sweep::Percentiles>) -> serde_json::Value {
    match p {
        Some(p) => serde_json::json!({ "p50": p.p50, "p95": p.p95, "p99": p.p99, "max": p.max }),
        None => serde_json::Value::Null,
    }
}

fn summary_json(s: &FlightSummary, c: &ReportContext) -> serde_json::Value {
    serde_json::json!({
        "trials": s.trials,
        "successes": s.successes,
        "success_rate": s.success_rate,
        "success_ci95": s.success_ci95,
        "ee_error_m": percentiles_json(&s.ee_error_m),
        "ee_error_span_m": percentiles_json(&s.ee_error_span_m),
        "failures": s.failures.iter().map(|f| serde_json::json!({
            "requirement": c.requirement(&f.requirement),
            "trials": f.trials,
            "spans": f.by_pair.iter().map(|(pair, n)| serde_json::json!({ "span": c.span(*pair), "trials": n })).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
        "worst": s.worst.iter().map(|w| serde_json::json!({
            "trial": w.trial,
            "success": w.success,
            "ee_error_max_m": w.ee_error_max,
            "failed": w.failed.iter().map(|r| c.requirement(r)).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
    })
}

/// The JSON report (`total_ms`: the wall time, left out when `None`).
pub fn report_json(
    report: &SweepReport,
    context: &ReportContext,
    checks: &[RequirementCheck],
    total_ms: Option<f64>,
) -> serde_json::Value {
    let mut v = serde_json::json!({
        "format": REPORT_FORMAT,
        "mission": context.mission,
        "sweep_id": report.sweep_id,
        "trials": report.trials,
        "seed": report.seed,
        "complete": report.complete,
        "compensated": summary_json(&report.compensated, context),
        "uncompensated": report.uncompensated.as_ref().map(|u| summary_json(u, context)),
        "requirements": checks.iter().map(|c| serde_json::json!({
            "name": c.name, "bound": c.bound, "measured": c.measured, "held": c.held,
        })).collect::<Vec<_>>(),
        "passed": checks.iter().all(|c| c.held),
    });
    if let (Some(ms), Some(map)) = (total_ms, v.as_object_mut()) {
        map.insert("total_ms".into(), serde_json::json!((ms * 10.0).round() / 10.0));
    }
    v
}

fn summary_text(
    report: &SweepReport,
    c: &ReportContext,
    checks: &[RequirementCheck],
    total_ms: Option<f64>,
) -> String {
    let mut t = format!(
        "sweep of `{}`: {} trials, seed {}{}\n",
        c.mission,
        report.trials,
        report.seed,
        total_ms.map_or(String::new(), |ms| format!(", {:.2} s", ms / 1e3))
    );
    let line = |name: &str, s: &FlightSummary| {
        let mut l = format!(
            "  {name:<13} success {:5.1} % [{:.1}, {:.1}] ({}/{})",
            100.0 * s.success_rate,
            100.0 * s.success_ci95[0],
            100.0 * s.success_ci95[1],
            s.successes,
            s.trials
        );
        if let Some(p) = &s.ee_error_m {
            l.push_str(&format!(
                "  ee error p50 {:.2} p95 {:.2} p99 {:.2} max {:.2} mm",
                1e3 * p.p50,
                1e3 * p.p95,
                1e3 * p.p99,
                1e3 * p.max
            ));
        }
        l.push('\n');
        for f in &s.failures {
            let spans: Vec<String> = f.by_pair.iter().map(|(p, n)| format!("{} ×{n}", c.span(*p))).collect();
            l.push_str(&format!(
                "    failed {} in {} trials ({})\n",
                c.requirement(&f.requirement),
                f.trials,
                spans.join(", ")
            ));
        }
        let worst: Vec<String> =
            s.worst.iter().map(|w| format!("{} ({:.2} mm)", w.trial, 1e3 * w.ee_error_max)).collect();
        if !worst.is_empty() {
            l.push_str(&format!("    worst trials: {}\n", worst.join(", ")));
        }
        l
    };
    t.push_str("  (success rate with its 95 % Wilson interval; end-effector error: each trial's largest)\n");
    t.push_str(&line("compensated", &report.compensated));
    if let Some(u) = &report.uncompensated {
        t.push_str(&line("uncompensated", u));
    }
    for check in checks {
        t.push_str(&format!(
            "  require {}: {}\n",
            describe_check(check),
            if check.held { "held" } else { "FAILED" }
        ));
    }
    t
}

/// The sweep's SVG figures (file name, bytes): `sweep_success.svg`, `sweep_ee_error_cdf.svg`, and
/// with the sweep at hand (not after a merge) the worst compensated trial's end-effector coordinates
/// against the plan, `sweep_worst_trial_ee_{x,y,z}.svg` (flown again: its records hold no traces).
fn figures(
    report: &SweepReport,
    partial: &SweepPartial,
    sweep: Option<&Sweep<'_>>,
) -> Result<Vec<(String, Vec<u8>)>, String> {
    use amc_runtime::output::plot::{self, Axis, SuccessBar};
    let mut bars = vec![SuccessBar {
        label: "compensated".into(),
        rate: report.compensated.success_rate,
        ci95: report.compensated.success_ci95,
    }];
    if let Some(u) = &report.uncompensated {
        bars.push(SuccessBar { label: "uncompensated".into(), rate: u.success_rate, ci95: u.success_ci95 });
    }
    let mut out =
        vec![("sweep_success.svg".to_string(), plot::success_svg(&bars).map_err(|e| e.to_string())?)];
    let compensated: Vec<f64> = partial.records.iter().map(|r| r.compensated.ee_error_max).collect();
    let uncompensated: Vec<f64> =
        partial.records.iter().filter_map(|r| r.uncompensated.as_ref().map(|u| u.ee_error_max)).collect();
    let mut sets: Vec<(&str, &[f64])> = vec![("compensated", &compensated)];
    if !uncompensated.is_empty() {
        sets.push(("uncompensated", &uncompensated));
    }
    out.push(("sweep_ee_error_cdf.svg".into(), plot::error_cdf_svg(&sets).map_err(|e| e.to_string())?));
    if let (Some(sweep), Some(worst)) = (sweep, report.compensated.worst.first()) {
        let flights = sweep.fly(&sweep.draw(worst.trial)).map_err(|e| e.to_string())?;
        let traces = sweep.ee_traces(&flights).map_err(|e| e.to_string())?;
        for (axis, name) in [(Axis::X, "x"), (Axis::Y, "y"), (Axis::Z, "z")] {
            let svg = plot::ee_coordinate_svg(&traces, axis).map_err(|e| e.to_string())?;
            out.push((format!("sweep_worst_trial_ee_{name}.svg"), svg));
        }
    }
    Ok(out.into_iter().map(|(n, s)| (n, s.into_bytes())).collect())
}

/// A usage error: the message on stderr, exit status 2 (as clap's).
fn usage(io: &mut Io<'_>, message: &str) -> u8 {
    let _ = writeln!(io.stderr, "error: {message}");
    EXIT_USAGE
}

fn internal(io: &mut Io<'_>, message: &str, sources: &SourceMap) -> u8 {
    let d = Diagnostic::error(&codes::io::INTERNAL, message.to_string());
    print_diagnostics(io, &[d], sources);
    EXIT_FAILURE
}

fn sweep_error(io: &mut Io<'_>, message: &str, sources: &SourceMap) -> u8 {
    let d = Diagnostic::error(&codes::values::BAD_SWEEP, format!("the sweep cannot run: {message}"));
    print_diagnostics(io, &[d], sources);
    EXIT_FAILURE
}

fn cannot_write(io: &mut Io<'_>, dest: &Path, e: &std::io::Error) -> u8 {
    let d =
        Diagnostic::error(&codes::io::CANNOT_WRITE_OUTPUT, format!("cannot write `{}`: {e}", dest.display()));
    print_diagnostics(io, &[d], &SourceMap::new());
    EXIT_USAGE
}
