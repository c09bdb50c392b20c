//! `tier2 simulate` from the command line.

use anyhow::Result;
use clap::ValueEnum;

use super::{calibrate_garment, simulate, MotionChoice, SimOptions, SimSummary};
use crate::cli::SimulateArgs;
use crate::config::SuitConfig;
use crate::record::Recorder;
use sim_garment::stream::GarmentOptions;

/// A finished `tier2 simulate` run.
#[derive(Debug, Clone, PartialEq)]
pub struct Simulated {
    /// What it measured.
    pub summary: SimSummary,
    /// With `--calibrated`: where the calibration runs went.
    pub calibration_note: Option<String>,
    /// With `--body`: the garment calibrated on its wearer, joint angles and pelvis scored.
    pub body: Option<super::body::BodyReport>,
    /// With `--body --heading`: the figure's headings per mode.
    pub heading: Option<super::heading::HeadingReport>,
}

/// `tier2 simulate` from the command line: run, then print the table (or the JSON).
pub fn simulate_command(args: &SimulateArgs) -> Result<()> {
    if args.motion == MotionChoice::List {
        for m in MotionChoice::value_variants() {
            if let Some(help) = m
                .to_possible_value()
                .and_then(|v| v.get_help().map(|h| h.to_string()))
            {
                if *m != MotionChoice::List {
                    crate::outln!("{:<18} {}", m.name(), help.trim_end_matches('.'))?;
                }
            }
        }
        return Ok(());
    }
    let Simulated {
        summary: s,
        calibration_note,
        body,
        heading,
    } = run(args)?;
    if args.json {
        crate::outln!("{}", serde_json::to_string(&s)?)?;
        if let Some(b) = &body {
            crate::outln!("{}", serde_json::to_string(b)?)?;
        }
        if let Some(h) = &heading {
            crate::outln!("{}", serde_json::to_string(h)?)?;
        }
    } else {
        crate::out!("{}", s.table(calibration_note.as_deref()))?;
        if let Some(b) = &body {
            crate::out!("{}", b.table())?;
        }
        if let Some(h) = &heading {
            crate::out!("{}", h.table())?;
        }
    }
    Ok(())
}

/// Run what `args` asks for (after `--calibrated`'s calibrations, if asked) into `args.out`.
pub fn run(args: &SimulateArgs) -> Result<Simulated> {
    let mut config = match &args.config {
        Some(p) => Some(SuitConfig::load(p)?),
        None => None,
    };
    let mut calibration_note = None;
    let mut compass_eeproms = None;
    if args.calibrated {
        let poses = args.out.with_extension("poses.mcap");
        let file = args.out.with_extension("calib.toml");
        let mut c = config.unwrap_or_default();
        let calibration = calibrate_garment(args.seed, &c, &poses, &file, args.ideal_sensors)?;
        // The sensors' fits replace the calibration; a body alignment stays.
        let segment = std::mem::take(&mut c.calibration.segment);
        c.calibration = calibration.set;
        c.calibration.segment = segment;
        compass_eeproms = Some(calibration.compass_eeproms);
        calibration_note = Some(format!(
            "calibrated on {} (seed {}), calibration in {}",
            poses.display(),
            args.seed,
            file.display()
        ));
        config = Some(c);
    }
    let filter = args.filter.map(|k| k.with_defaults());
    let mut recorder = Recorder::create(&args.out)?;
    let live = crate::live::LiveServer::serve_recording(
        args.live.as_deref(),
        args.live_allow_remote,
        &mut recorder,
    )?;
    let zenoh = crate::network::publish::attach(
        &args.zenoh,
        config.as_ref().unwrap_or(&SuitConfig::default()),
        &mut recorder,
    )?;
    // A VMC peer animates an avatar: it wants the body in real time, as --live does; so do
    // the suit's Zenoh subscribers.
    let vmc = args
        .vmc
        .clone()
        .or_else(|| config.as_ref().and_then(|c| c.network.vmc.clone()));
    let options = SimOptions {
        config,
        filter,
        real_time: live.is_some() || vmc.is_some() || zenoh.is_some(),
        vmc,
        garment: GarmentOptions {
            ideal_sensors: args.ideal_sensors,
            compass_eeproms,
            indoor: args.magnetic.indoor(args.seed),
            ..GarmentOptions::default()
        },
        body: super::body::BodyOptions {
            mounting: args.mounting,
            wearer_height_m: args.wearer_height,
        },
    };
    let body_options = options.body;
    let garment_options = options.garment;
    let body_config = options.config.clone().unwrap_or_default();
    let summary = simulate(
        args.motion,
        args.seed,
        args.duration,
        options,
        Some(recorder),
    )?;
    crate::network::publish::finish(zenoh);
    let body = if args.body {
        Some(super::body::body_report(
            args.motion,
            args.seed,
            args.duration,
            &body_options,
            &garment_options,
            &body_config,
        )?)
    } else {
        None
    };
    let heading = if args.body && !args.heading.is_empty() {
        Some(super::heading::heading_report(
            args.motion,
            args.seed,
            args.duration,
            &body_options,
            &garment_options,
            &body_config,
            &args.heading,
        )?)
    } else {
        None
    };
    Ok(Simulated {
        summary,
        calibration_note,
        body,
        heading,
    })
}
