//! The `gearc` command line (see `gearc --help`).

#![forbid(unsafe_code)]
#![warn(clippy::too_many_lines)]

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = match gearc::cli::Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            // --help and --version print and succeed; anything else is a usage error
            // (exit 1, the documented code for a problem in the arguments).
            let code = if e.use_stderr() { 1 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    gearc::cli::run(cli).into()
}
