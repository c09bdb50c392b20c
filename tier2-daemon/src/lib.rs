//! The Tier-2 daemon of the e-textile garment (thesis sec. 3.2, 4.2–4.8): bridge bytes in,
//! per-sensor orientation, the stick figure and an MCAP recording out.
//!
//! The `tier2` binary: the command line ([`cli`]) and thin commands ([`commands`]) that wire a
//! source to the pipeline to its peers. The work is in the library crates under `crates/`, in
//! the order of the flow: `tier2_pipeline` → `tier2_recording` → `tier2_outlets` →
//! `tier2_tools` → `tier2_sim`. `main.rs` only parses the command line; everything here takes
//! its I/O as arguments so tests drive it with bytes from `sim-bus` and never need a real port.

pub mod cli;
pub mod commands;
pub mod print;

/// Whether `e` comes from writing to a reader that has gone (a closed pipe): not a failure of
/// the command, which `main` then ends quietly.
pub fn is_broken_pipe(e: &anyhow::Error) -> bool {
    let pipe = Some(std::io::ErrorKind::BrokenPipe);
    e.chain().any(|c| {
        // serde_json's writer keeps the I/O error inside its own.
        c.downcast_ref::<std::io::Error>().map(|io| io.kind()) == pipe
            || c.downcast_ref::<serde_json::Error>()
                .and_then(|j| j.io_error_kind())
                == pipe
    })
}

use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use anyhow::{Context, Result};
use cli::{Cli, Command};

/// The log filter to use: `--log` when given (anything but its default `info`), else the
/// `TIER2_LOG` environment variable (the systemd unit sets it), else `info`.
pub fn log_spec(cli_log: &str, env: Option<String>) -> String {
    match env {
        Some(e) if cli_log == "info" && !e.trim().is_empty() => e,
        _ => cli_log.to_string(),
    }
}

/// A flag set by SIGINT or SIGTERM.
pub fn shutdown_flag() -> Result<Arc<AtomicBool>> {
    let flag = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(signal, flag.clone())
            .context("cannot install the signal handler")?;
    }
    Ok(flag)
}

/// Run one command line.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Decode(args) => {
            let stdout = std::io::stdout();
            let mut out = std::io::BufWriter::new(stdout.lock());
            if args.input == "-" {
                tier2_tools::decode::decode(
                    &mut std::io::stdin().lock(),
                    "-",
                    &mut out,
                    args.json,
                )?;
            } else {
                let mut file = std::fs::File::open(&args.input)
                    .with_context(|| format!("cannot open capture {}", args.input))?;
                tier2_tools::decode::decode(&mut file, &args.input, &mut out, args.json)?;
            }
            std::io::Write::flush(&mut out)?;
            Ok(())
        }
        Command::Run(args) => {
            let shutdown = shutdown_flag()?;
            commands::run::run(&args, shutdown)?;
            Ok(())
        }
        Command::Replay(args) => {
            let progress = tier2_tools::progress::Progress::spinner(&format!(
                "replaying {} into {}",
                args.input.display(),
                args.out.display()
            ));
            let s = commands::replay::replay(&args);
            progress.finish();
            let s = s?;
            eprintln!(
                "replayed {} packets into {} ({} estimates, {} decode errors)",
                s.counters.packets,
                args.out.display(),
                s.counters.estimates,
                s.counters.decode_errors
            );
            Ok(())
        }
        Command::Fuse(args) => {
            let mut filter = args.filter.with_defaults();
            if let Some(path) = &args.quaternion_config {
                let text = std::fs::read_to_string(path)
                    .with_context(|| format!("cannot read {}", path.display()))?;
                let c: fusion::QuaternionConfig =
                    toml::from_str(&text).with_context(|| format!("in {}", path.display()))?;
                if !c.is_valid() {
                    anyhow::bail!("{}: {}", path.display(), fusion::InvalidQuaternionConfig);
                }
                match filter {
                    tier2_pipeline::config::FilterChoice::Quaternion(_) => {
                        filter = tier2_pipeline::config::FilterChoice::Quaternion(c)
                    }
                    _ => anyhow::bail!("--quaternion-config needs --filter quaternion"),
                }
            }
            // A spinner only when the output is a file (not the CSV on stdout).
            let progress = if args.out == "-" {
                tier2_tools::progress::Progress::hidden()
            } else {
                tier2_tools::progress::Progress::spinner(&format!("fusing {}", args.imu))
            };
            let r = tier2_tools::fuse::fuse_command(
                &args.imu,
                &args.out,
                &tier2_tools::fuse::FuseOptions {
                    rate_hz: args.rate,
                    time_unit: args.time_unit,
                    filter,
                    compass_rate_hz: args.compass_rate,
                    offline: args.offline,
                },
            );
            progress.finish();
            r
        }
        Command::Import(args) => commands::import::import(&args),
        Command::Joint(args) => {
            use fusion::joint::{JointDof, LeverArms};
            let dof = match args.dof {
                cli::DofArg::One => JointDof::Hinge,
                cli::DofArg::Two => JointDof::Universal,
                cli::DofArg::Three => JointDof::Ball,
            };
            let levers = args
                .lever_a
                .zip(args.lever_b)
                .map(|(a, b)| LeverArms { a, b });
            tier2_tools::joint::joint_command(
                &args.a,
                &args.b,
                &args.out,
                args.rate,
                dof,
                levers,
                args.time_unit,
            )
        }
        Command::Bench(args) => {
            let progress = tier2_tools::progress::Progress::spinner("bench");
            let figures = commands::bench::bench(args.repeats, &mut |what| {
                if progress.is_visible() {
                    progress.set_message(&format!("bench: {what}"));
                } else {
                    tracing::info!("bench: {what}");
                }
            });
            progress.finish();
            let figures = figures?;
            if args.json {
                crate::print::outln!("{}", serde_json::to_string(&figures)?)?;
            } else {
                for (k, v) in &figures {
                    crate::print::outln!("{k:<32} {v:>16.1}")?;
                }
            }
            Ok(())
        }
        Command::Simulate(args) => commands::simulate::simulate_command(&args),
        Command::Calibrate(args) if args.kind == tier2_tools::calibrate::CalibrateKind::Body => {
            let (_, text) = tier2_tools::calibrate::body::calibrate_body(
                &tier2_tools::calibrate::body::BodyCalibrateOptions {
                    input: args.input,
                    config: args.config,
                    out: args.out,
                    functional: !args.no_functional,
                    still_s: args.still,
                    npose_at: args.npose_at,
                },
            )?;
            crate::print::out!("{text}")?;
            Ok(())
        }
        Command::Calibrate(args) => {
            let sensor = args
                .sensor
                .with_context(|| format!("calibrate {:?} needs --sensor ID", args.kind))?;
            let report =
                tier2_tools::calibrate::calibrate(&tier2_tools::calibrate::CalibrateOptions {
                    kind: args.kind,
                    input: args.input,
                    sensor,
                    out: args.out,
                    params: args.params,
                    window_s: args.window,
                    gyro_sd: args.gyro_sd,
                    accel_sd: args.accel_sd,
                    rate_hz: args.rate,
                })?;
            crate::print::out!("{}", report.text)?;
            Ok(())
        }
        Command::Export(args) if args.format == tier2_tools::export::ExportFormat::Raw => {
            if args.truth || args.config.is_some() {
                anyhow::bail!("export raw takes neither --truth nor --config: it copies the bridge bytes as recorded");
            }
            for c in
                tier2_tools::export::raw::export_raw(&args.input, &args.out, args.suit.as_deref())?
            {
                eprintln!(
                    "exported {} bytes of bridge {} to {} (a raw capture: tier2 decode {})",
                    c.bytes,
                    c.source,
                    c.path.display(),
                    c.path.display()
                );
            }
            Ok(())
        }
        Command::Export(args) => {
            let f = tier2_tools::export::export(
                args.format,
                &args.input,
                &args.out,
                args.config.as_ref(),
                args.truth,
                args.suit.as_deref(),
            )?;
            let st = f.stats;
            eprintln!(
                "exported {} frames at {:.3} Hz to {}: {} estimates, each in one frame but {} \
                 (at the same instant as the next) and {} (a frame early: merged); {} segment \
                 frames hold an earlier estimate",
                f.segments.len(),
                1.0 / f.frame_time,
                args.out.display(),
                st.estimates,
                st.same_instant,
                st.merged,
                st.held
            );
            Ok(())
        }
        Command::Reproduce => {
            let r = tier2_sim::reproduce::reproduce()?;
            crate::print::out!("{}", r.render())?;
            Ok(())
        }
        Command::Recover(args) => {
            let s = tier2_recording::recover::recover(&args.input, &args.output)?;
            eprintln!(
                "recovered {} messages into {}{}",
                s.total(),
                args.output.display(),
                if s.damage.is_none() {
                    String::new()
                } else {
                    format!(" ({})", s.damage)
                }
            );
            Ok(())
        }
        #[cfg(feature = "zenoh")]
        Command::Studio(args) => commands::studio::studio_command(&args, shutdown_flag()?),
        #[cfg(not(feature = "zenoh"))]
        Command::Studio(_) => anyhow::bail!("{}", commands::peers::without_zenoh("tier2 studio")),
        Command::Plot(args) => {
            let s = tier2_tools::plot::plot(
                &args.input,
                &args.out,
                &args.at,
                args.config.as_ref(),
                args.suit.as_deref(),
            )?;
            for f in &s.files {
                crate::print::outln!("{}", f.display())?;
            }
            for (id, rms, max) in &s.errors {
                eprintln!("sensor {id}: error angle rms {rms:.2}°, max {max:.2}°");
            }
            Ok(())
        }
    }
}
