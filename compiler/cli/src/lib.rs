//! The `amc` command line: argument parsing, one module per subcommand, and the ROS 2 publisher.
//!
//! This crate is the only one of amc that touches the file system or the network: `amc-compiler` and
//! `amc-runtime` do not depend on clap, rustix, futures or ros2-client, and take their input as bytes
//! through a `Loader`. [`run`] takes its arguments and output streams as parameters so the whole CLI can
//! be tested in-process; `main.rs` only wires it to the real process. [`ros2`] is the one module that
//! talks to the network.

use std::ffi::OsString;
use std::io::Write;

use clap::{Parser, Subcommand};

pub mod build;
pub mod cache;
pub mod check;
pub mod explain;
pub mod fmt;
pub mod graph;
pub mod output;
pub mod plot;
pub mod publish;
pub mod retime;
pub mod ros2;
pub mod sweep;
pub mod temporaries;

/// Exit status: success.
pub const EXIT_OK: u8 = 0;
/// Exit status: the input has errors (diagnostics were printed).
pub const EXIT_FAILURE: u8 = 1;
/// Exit status: usage error or an IO error.
pub const EXIT_USAGE: u8 = 2;

/// Where a command writes, and how: progress on a terminal, colours in diagnostics.
pub struct Io<'a> {
    pub stdout: &'a mut dyn Write,
    pub stderr: &'a mut dyn Write,
    /// stderr is a terminal: stage progress is drawn there.
    pub stderr_is_terminal: bool,
    /// Diagnostics and usage errors in ANSI colours ([`wants_color`]).
    pub color: bool,
}

/// Writes a command's result to stdout and flushes it. A failed write (a full disk, a closed pipe)
/// is the command's failure: the message (AMC0007) goes to stderr and `Err` holds the exit status,
/// [`EXIT_USAGE`], so that no script mistakes a lost result for an empty one.
pub fn write_result(io: &mut Io<'_>, text: &[u8]) -> Result<(), u8> {
    match io.stdout.write_all(text).and_then(|()| io.stdout.flush()) {
        Ok(()) => Ok(()),
        Err(e) => {
            let d = amc_compiler::diagnostics::Diagnostic::error(
                &amc_compiler::codes::io::CANNOT_WRITE_STDOUT,
                format!("cannot write the result to standard output: {e}"),
            );
            build::print_diagnostics(io, &[d], &amc_compiler::diagnostics::SourceMap::new());
            Err(EXIT_USAGE)
        }
    }
}

/// Whether to colour the output for a terminal: only on a terminal, and not when the `NO_COLOR`
/// environment variable is set to anything but the empty string (<https://no-color.org>).
pub fn wants_color(stderr_is_terminal: bool, no_color: Option<&std::ffi::OsStr>) -> bool {
    stderr_is_terminal && no_color.is_none_or(|v| v.is_empty())
}

#[derive(Debug, Parser)]
#[command(name = "amc", version, about = "The aerial mission compiler", propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Compile a mission into a flight-ready rosbag2 bag (or publish it to ROS 2).
    Build(build::BuildArgs),
    /// Check mission and library files and report every problem.
    Check(check::CheckArgs),
    /// Print the long explanation of a diagnostic code, with an example.
    Explain(explain::ExplainArgs),
    /// Lay mission files out in the canonical layout (`--check`: print a diff instead).
    Fmt(fmt::FmtArgs),
    /// Serve the mission language to an editor: a language server over stdin/stdout.
    Lsp(LspArgs),
    /// Print a mission's staged plan graph (dot or JSON).
    Graph(graph::GraphArgs),
    /// Build a mission and write the paper's figures as SVG.
    Plot(plot::PlotArgs),
    /// Build a mission and publish its trajectories to ROS 2.
    Publish(publish::PublishArgs),
    /// Time-optimal parameterisation (TOPP-RA) of a path given as waypoints in a JSON file.
    Retime(retime::RetimeArgs),
    /// Fly the compiled trajectory through many perturbed aircraft and report how often it works.
    Sweep(sweep::SweepArgs),
}

/// `amc lsp [--stdio]`: the language server always speaks over stdin/stdout; `--stdio` is accepted
/// because editors' clients (vscode-languageclient) pass it.
#[derive(Debug, clap::Args)]
struct LspArgs {
    /// Speak over stdin/stdout (the only transport; accepted for editors that pass it).
    #[arg(long)]
    stdio: bool,
}

/// Runs `amc` with `args` (including the program name) and returns the process exit status.
pub fn run<I, T>(args: I, io: &mut Io<'_>) -> u8
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) => {
            let text = if io.color { e.render().ansi().to_string() } else { e.render().to_string() };
            let code = u8::try_from(e.exit_code()).unwrap_or(EXIT_USAGE);
            if !e.use_stderr() {
                // `--help`, `--version`: the result, which a full stdout loses.
                return write_result(io, text.as_bytes()).map_or_else(|status| status, |()| code);
            }
            // An error message that cannot be written has nowhere else to go.
            let _ = io.stderr.write_all(text.as_bytes());
            return code;
        }
    };
    // The commands that write files remove their temporaries on SIGINT/SIGTERM (`amc publish` handles
    // the signals itself).
    if matches!(cli.command, Command::Build(_) | Command::Plot(_) | Command::Fmt(_) | Command::Retime(_)) {
        temporaries::remove_on_signals_if_enabled();
    }
    match cli.command {
        Command::Build(args) => build::run(&args, io),
        Command::Check(args) => check::run(&args, io),
        Command::Graph(args) => graph::run(&args, io),
        Command::Plot(args) => plot::run(&args, io),
        Command::Publish(args) => publish::run(&args, io),
        Command::Explain(args) => explain::run(&args, io),
        Command::Fmt(args) => fmt::run(&args, io),
        Command::Retime(args) => retime::run(&args, io),
        Command::Sweep(args) => sweep::run(&args, io),
        Command::Lsp(_) => {
            u8::try_from(amc_lsp::run_stdio(Box::new(check::FsLoader))).unwrap_or(EXIT_FAILURE)
        }
    }
}

#[cfg(test)]
mod tests {
    use std::ffi::OsStr;

    use super::wants_color;

    #[test]
    fn colour_only_on_a_terminal_and_not_under_a_non_empty_no_color() {
        assert!(wants_color(true, None));
        assert!(wants_color(true, Some(OsStr::new(""))), "an empty NO_COLOR does not count");
        assert!(!wants_color(true, Some(OsStr::new("1"))));
        assert!(!wants_color(false, None));
    }
}
