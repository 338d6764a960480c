//! The `amc` binary: hands the process's arguments and streams to [`amc_compiler::cli::run`].

use std::io::IsTerminal;
use std::process::ExitCode;

fn main() -> ExitCode {
    let stdout = std::io::stdout();
    let stderr = std::io::stderr();
    let stderr_is_terminal = stderr.is_terminal();
    let mut out = stdout.lock();
    let mut err = stderr.lock();
    let mut io = amc_compiler::cli::Io { stdout: &mut out, stderr: &mut err, stderr_is_terminal };
    ExitCode::from(amc_compiler::cli::run(std::env::args_os(), &mut io))
}
