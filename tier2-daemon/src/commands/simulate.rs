//! `tier2 simulate` from the command line. On the worn whole-body motions it does what a
//! user's garment needs: the boards sewn on crooked (`--mounting random` unless told), the
//! garment calibrated on its wearer first ([`BodyRun::calibration`]: the body-calibration
//! script on the same garment, its alignment put into the configuration as `tier2 calibrate
//! body` would), so the recorded body is the calibrated one. `--uncalibrated` assumes the boards
//! sit as sewn; a configuration whose calibration already aligns the boards is used as it is.

use anyhow::{Context, Result};
use clap::ValueEnum;
use fusion::body::PerSegment;
use fusion::body::Segment;
use fusion::calibration::SegmentAlignment;
use nalgebra::UnitQuaternion;
use sim_bus::{Garment, GarmentConfig};

use sim_garment::stream::GarmentOptions;
use tier2_outlets::Fanout;
use tier2_pipeline::config::SuitConfig;
use tier2_pipeline::control::ControlQueue;
use tier2_recording::writer::Recorder;
use tier2_sim::simulate::body::{BodyOptions, BodyRun, MountingChoice};
use tier2_sim::simulate::calibrated::calibrate_garment;
use tier2_sim::simulate::{placements, simulate, MotionChoice, SimOptions, SimSummary};

use crate::cli::SimulateArgs;
use crate::commands::peers;

/// The stages of the calibration on the wearer `tier2 simulate` does first (on a worn motion,
/// without `--uncalibrated`): the body-calibration script's N-pose, T-pose and functional step.
pub const ON_WEARER_STAGE: &str = "N-pose + T-pose + functional";

/// Put `board_to_segment` (by segment) into `config`'s calibration as a body alignment of
/// `stage`, for the simulated garment's sensor `i` on segment `i`.
fn set_alignment(
    config: &mut SuitConfig,
    board_to_segment: &PerSegment<UnitQuaternion<f32>>,
    stage: &str,
) {
    for (i, s) in Segment::ALL.iter().enumerate() {
        let q = board_to_segment[i];
        config.calibration.insert_alignment(SegmentAlignment {
            id: protocol::SensorId::from_nibble(i as u8),
            name: s.name().to_string(),
            stage: stage.to_string(),
            board_to_segment: [q.w, q.i, q.j, q.k],
        });
    }
}

/// A finished `tier2 simulate` run.
#[derive(Debug, Clone, PartialEq)]
pub struct Simulated {
    /// What it measured.
    pub summary: SimSummary,
    /// With `--calibrated`: where the calibration runs went.
    pub calibration_note: Option<String>,
    /// With `--body`: the garment calibrated on its wearer, joint angles and pelvis scored.
    pub body: Option<tier2_sim::simulate::body::BodyReport>,
    /// With `--body --heading`: the figure's headings per mode.
    pub heading: Option<tier2_sim::simulate::heading::HeadingReport>,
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
                    crate::print::outln!("{:<18} {}", m.name(), help.trim_end_matches('.'))?;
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
        crate::print::outln!("{}", serde_json::to_string(&s)?)?;
        if let Some(b) = &body {
            crate::print::outln!("{}", serde_json::to_string(b)?)?;
        }
        if let Some(h) = &heading {
            crate::print::outln!("{}", serde_json::to_string(h)?)?;
        }
    } else {
        crate::print::out!("{}", s.table(calibration_note.as_deref()))?;
        if let Some(b) = &body {
            crate::print::out!("{}", b.table())?;
        }
        if let Some(h) = &heading {
            crate::print::out!("{}", h.table())?;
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
    let garment = GarmentOptions {
        ideal_sensors: args.ideal_sensors,
        compass_eeproms,
        indoor: args.magnetic.indoor(args.seed),
        ..GarmentOptions::default()
    };
    let worn = args.motion.worn();
    let body = BodyOptions {
        mounting: args.mounting.unwrap_or(if worn {
            MountingChoice::Random
        } else {
            MountingChoice::Nominal
        }),
        wearer_height_m: args.wearer_height,
    };
    let body_run = BodyRun::new(
        args.motion,
        args.seed,
        args.duration,
        body,
        garment,
        config.clone().unwrap_or_default(),
    );
    // The garment calibrated on its wearer, as a user's is (`tier2 calibrate body`): unless
    // asked not to, or the configuration's calibration already aligns the boards.
    if worn && !config.as_ref().is_some_and(SuitConfig::body_aligned) {
        let c = config.get_or_insert_with(SuitConfig::default);
        if args.uncalibrated {
            if body.mounting != MountingChoice::Nominal {
                let sewn = BodyOptions {
                    mounting: MountingChoice::Nominal,
                    ..body
                };
                let motion = sewn.motion(args.motion, args.seed).context("the motion")?;
                let probe = Garment::new(&*motion, GarmentConfig::<9>::new(args.seed));
                let sewn = placements(&probe, 9);
                let mounts = core::array::from_fn(|i| sewn[i].board_to_segment);
                set_alignment(c, &mounts, "mountings as sewn (uncalibrated)");
            }
        } else {
            let (a, _) = body_run.calibration()?;
            set_alignment(c, &a.functional, ON_WEARER_STAGE);
        }
    }
    let mut fanout = Fanout::recording(Recorder::create(&args.out)?);
    let controls = ControlQueue::new();
    let peers = peers::attach(
        &mut fanout,
        config.as_ref().unwrap_or(&SuitConfig::default()),
        peers::PeerArgs {
            live: args.live.as_deref(),
            live_allow_remote: args.live_allow_remote,
            vmc: args.vmc.as_deref(),
            zenoh: &args.zenoh,
        },
        &controls,
    )?;
    if peers.any() && !args.real_time {
        tracing::info!("simulating as fast as the pipeline runs; add --real-time to watch it live");
    }
    let options = SimOptions {
        config,
        filter,
        real_time: args.real_time,
        garment,
        body,
        controls: Some(controls),
    };
    let summary = simulate(args.motion, args.seed, args.duration, options, fanout)?;
    peers.finish();
    let body = if args.body {
        Some(tier2_sim::simulate::body::body_report(&body_run)?)
    } else {
        None
    };
    let heading = if args.body && !args.heading.is_empty() {
        Some(tier2_sim::simulate::heading::heading_report(
            &body_run,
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
