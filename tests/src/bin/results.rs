//! Regenerates, or checks, the figures in `docs/results.md` that deterministic commands
//! produce: the seed-1 `tier2 simulate` tables and the `tier2 reproduce` tables. Each lives
//! between `<!-- begin generated: NAME -->` and `<!-- end generated: NAME -->`; the prose around
//! them is the docs' own. CI runs `--check`, which fails when a committed table differs from
//! what the code now produces.
//!
//! ```text
//! cargo run --release -p tests --bin results -- --write docs/results.md
//! cargo run --release -p tests --bin results -- --check docs/results.md
//! ```

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{bail, Context, Result};
use clap::Parser;
use tests::results::{sections, splice, Section};

/// Regenerate or check the generated sections of a results file.
#[derive(Debug, Parser)]
struct Args {
    /// Rewrite the file's generated sections.
    #[arg(long, conflicts_with = "check", required_unless_present = "check")]
    write: bool,
    /// Compare instead, and fail on any difference.
    #[arg(long)]
    check: bool,
    /// The results file.
    file: PathBuf,
}

fn run(args: &Args) -> Result<bool> {
    let text = std::fs::read_to_string(&args.file)
        .with_context(|| format!("reading {}", args.file.display()))?;
    let scratch = std::env::temp_dir().join(format!("tier2-results-{}", std::process::id()));
    std::fs::create_dir_all(&scratch)?;
    let mut fresh = text.clone();
    for Section { name, produce } in sections() {
        eprintln!("results: {name} …");
        let body = produce(&scratch).with_context(|| format!("section {name}"))?;
        fresh = splice(&fresh, name, &body)?;
    }
    let _ = std::fs::remove_dir_all(&scratch);
    if args.check {
        if fresh == text {
            eprintln!("results: {} is current", args.file.display());
            return Ok(true);
        }
        for (i, (old, new)) in text.lines().zip(fresh.lines()).enumerate() {
            if old != new {
                eprintln!("{}:{}: committed: {old}", args.file.display(), i + 1);
                eprintln!("{}:{}: now:       {new}", args.file.display(), i + 1);
                break;
            }
        }
        if text.lines().count() != fresh.lines().count() {
            eprintln!(
                "{}: {} lines committed, {} now",
                args.file.display(),
                text.lines().count(),
                fresh.lines().count()
            );
        }
        eprintln!(
            "results: {} is stale; regenerate with `cargo run --release -p tests --bin results -- --write {}`",
            args.file.display(),
            args.file.display()
        );
        return Ok(false);
    }
    if !args.write {
        bail!("give --write or --check");
    }
    std::fs::write(&args.file, fresh)
        .with_context(|| format!("writing {}", args.file.display()))?;
    Ok(true)
}

fn main() -> ExitCode {
    let args = Args::parse();
    match run(&args) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::FAILURE,
        Err(e) => {
            eprintln!("results: {e:#}");
            ExitCode::from(2)
        }
    }
}
