//! `tier2`: the Tier-2 daemon. A thin main: parse, set up logging, run, exit code.

use std::process::ExitCode;

use clap::Parser;
use tier2_daemon::cli::Cli;

fn main() -> ExitCode {
    let cli = Cli::parse();
    use std::io::IsTerminal;
    let spec = tier2_daemon::log_spec(&cli.log, std::env::var("TIER2_LOG").ok());
    let filter = tracing_subscriber::EnvFilter::try_new(&spec)
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        // Colour codes only for a terminal: the journal and log files get plain text.
        .with_ansi(std::io::stderr().is_terminal())
        .with_target(false)
        .init();
    match tier2_daemon::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        // `tier2 decode capture.bin | head`: the reader left, nothing it wanted was lost.
        Err(e) if tier2_daemon::is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("tier2: {e:#}");
            ExitCode::FAILURE
        }
    }
}
