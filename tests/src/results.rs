//! The deterministic figures of `docs/results.md` and how they are spliced into it (the
//! `results` binary writes and checks them).

use std::path::Path;

use anyhow::{bail, Context, Result};
use clap::Parser;
use tier2_daemon::cli::{Cli, Command};
use tier2_daemon::commands::simulate::run as simulate;
use tier2_sim::reproduce::reproduce;

/// One generated section: its name and what produces its body.
pub struct Section {
    /// Marker name.
    pub name: &'static str,
    /// Produce the body; may write scratch files under the given directory.
    pub produce: fn(&Path) -> Result<String>,
}

/// A `tier2 simulate` run given as its command line (after `tier2 simulate`), rendered as the
/// command and the table it prints.
fn simulate_section(scratch: &Path, args: &str) -> Result<String> {
    let out = scratch.join("suit.mcap");
    let mut argv = vec!["tier2".to_string(), "simulate".into()];
    argv.extend(args.split_whitespace().map(String::from));
    argv.extend(["--out".into(), out.display().to_string()]);
    let cli = Cli::try_parse_from(&argv).with_context(|| format!("parsing {argv:?}"))?;
    let Command::Simulate(a) = cli.command else {
        bail!("{argv:?} is not a simulate command");
    };
    let mut s = simulate(&a)?;
    // The table names the recording; the scratch path is not part of the result.
    s.summary.out = "suit.mcap".into();
    Ok(format!(
        "`tier2 simulate {args}`\n\n```text\n{}```\n",
        s.summary.table(None)
    ))
}

/// The thesis' garment: boards sewn square, the figure not calibrated on its wearer.
const THESIS_GARMENT: &str =
    "--seed 1 --motion natural --duration 60 --mounting nominal --uncalibrated";

/// Every generated section of `docs/results.md`, in file order.
pub fn sections() -> Vec<Section> {
    vec![
        Section {
            name: "simulate",
            produce: |d| simulate_section(d, "--seed 1 --motion natural --duration 60"),
        },
        Section {
            name: "simulate-square",
            produce: |d| simulate_section(d, THESIS_GARMENT),
        },
        Section {
            name: "simulate-thesis",
            produce: |d| simulate_section(d, &format!("{THESIS_GARMENT} --filter thesis")),
        },
        Section {
            name: "simulate-calibrated",
            produce: |d| simulate_section(d, &format!("{THESIS_GARMENT} --calibrated")),
        },
        Section {
            name: "simulate-over-the-top",
            produce: |d| simulate_section(d, "--seed 1 --motion over-the-top --duration 16"),
        },
        Section {
            name: "reproduce",
            produce: |_| Ok(format!("`tier2 reproduce`\n\n{}", reproduce()?.render())),
        },
    ]
}

/// `text` with the section `name`'s body replaced by `body`; the markers must be present.
pub fn splice(text: &str, name: &str, body: &str) -> Result<String> {
    let begin = format!("<!-- begin generated: {name} -->\n");
    let end = format!("<!-- end generated: {name} -->");
    let Some(a) = text.find(&begin) else {
        bail!("no `{}` marker", begin.trim_end());
    };
    let from = a + begin.len();
    let Some(b) = text[from..].find(&end) else {
        bail!("no `{end}` marker after its begin marker");
    };
    Ok(format!("{}{body}{}", &text[..from], &text[from + b..]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splice_replaces_only_between_its_markers() {
        let t = "intro\n<!-- begin generated: a -->\nold\n<!-- end generated: a -->\nafter\n";
        let s = splice(t, "a", "new\n").unwrap();
        assert_eq!(
            s,
            "intro\n<!-- begin generated: a -->\nnew\n<!-- end generated: a -->\nafter\n"
        );
        assert!(splice(t, "b", "x").is_err());
        assert!(splice("<!-- begin generated: a -->\n", "a", "x").is_err());
    }
}
