//! The `nebulon` binary: command-line parsing and dispatch live in `cli`.

mod cli;
mod quiet_pipe;

use std::io::Write as _;
use std::process::ExitCode;

use clap::Parser as _;

fn main() -> ExitCode {
    env_logger::Builder::from_env(
        env_logger::Env::default().default_filter_or("info,wgpu=warn,naga=warn"),
    )
    .format_timestamp(None)
    .init();
    let args = cli::Cli::parse();
    if !args.opens_a_window() {
        quiet_pipe::end_on_closed_pipe();
    }
    match cli::run(args) {
        Ok(code) => code,
        Err(e) => {
            // Not `eprintln!`: it panics when stderr is a closed pipe (the window's case).
            let _ = writeln!(std::io::stderr(), "error: {e:#}");
            ExitCode::from(1)
        }
    }
}
