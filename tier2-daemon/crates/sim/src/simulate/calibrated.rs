//! `tier2 simulate --calibrated`: the thesis' calibrations (sec. 3.4, 5.4) on simulated jigs
//! with the same seed, before the motion runs on those boards.

use anyhow::{bail, Context, Result};

use sim_bus::truth::Motion;

use super::{run_garment, simulate, MotionChoice, SimOptions};
use sim_garment::stream::{CompassEeproms, GarmentOptions};
use tier2_pipeline::config::SuitConfig;
use tier2_recording::writer::Recorder;

/// What [`calibrate_garment`] leaves: the calibration file's contents, and the boards'
/// HMC6343 EEPROMs holding their new hard-iron offsets (the parts keep them; a later run
/// powers its parts up with them through [`GarmentOptions::compass_eeproms`]).
#[derive(Debug, Clone, PartialEq)]
pub struct GarmentCalibration {
    /// Accelerometer, gyro and compass-misalignment fits per board.
    pub set: fusion::calibration::CalibrationSet,
    /// The compasses' EEPROMs after their hard-iron calibration.
    pub compass_eeproms: CompassEeproms,
}

/// Margin after the jig's last turn before the firmware ends the hard-iron calibration, s
/// (the jig is holding still then).
const HARD_IRON_EXIT_MARGIN_S: f64 = 1.0;

/// The simulated garment of `seed` calibrated as the thesis prescribes (sec. 3.4, 5.4):
/// 1. the HMC6343s' hard-iron user calibration (sec. 3.4.3): every node runs it from boot
///    (`NodeConfig::hard_iron_calibration_ms`) while sim-bus' `HardIronTurns` jig gives the
///    datasheet's two steady turns, and the parts store their offsets;
/// 2. with those EEPROMs, the calibration-poses jig recorded to `poses` (with `config`'s
///    placements and filter, which the fits do not use);
/// 3. every board's accelerometer (6 parameters), gyro zero rates and sensitivities and
///    compass misalignment fitted from one read of `poses`, in memory, as `tier2 calibrate` with
///    its defaults would, in that order (the gyro and compass fits use the accelerometer's),
///    written to a fresh `file`.
///
/// `ideal_sensors` as for [`GarmentOptions`].
pub fn calibrate_garment(
    seed: u64,
    config: &SuitConfig,
    poses: &std::path::Path,
    file: &std::path::Path,
    ideal_sensors: bool,
) -> Result<GarmentCalibration> {
    let turns = sim_bus::hard_iron_turns::HardIronTurns::default();
    // The nodes enter calibration at boot (after the compass' 500 ms reset), before the first
    // turn starts; they leave it in the still hold after the last.
    let (first, last) = turns.turns_window();
    if sim_garment::BOOT_NS as f64 * 1e-9 >= first {
        bail!("the hard-iron jig starts turning before the boards have booted");
    }
    let exit_s = last + HARD_IRON_EXIT_MARGIN_S;
    let hard_iron = GarmentOptions {
        ideal_sensors,
        hard_iron_calibration_ms: (exit_s * 1e3) as u32,
        ..GarmentOptions::default()
    };
    let run = run_garment(&turns, seed, turns.duration(), &hard_iron, &mut |_, _| {
        Ok(())
    })
    .context("the hard-iron calibration run")?;
    let compass_eeproms = run.compass_eeproms;

    let motion = sim_bus::calibration_poses::CalibrationPoses::default();
    let recorder = Recorder::create(poses)?;
    let options = SimOptions {
        config: Some(config.clone()),
        garment: GarmentOptions {
            ideal_sensors,
            compass_eeproms: Some(compass_eeproms),
            ..GarmentOptions::default()
        },
        ..SimOptions::default()
    };
    simulate(
        MotionChoice::CalibrationPoses,
        seed,
        motion.duration(),
        options,
        tier2_outlets::Fanout::recording(recorder),
    )?;
    // One read of the recording; the fits run in memory.
    let (packets, _) = tier2_tools::calibrate::read_packets(poses)?;
    let sensors = 0..motion.body_count().min(9) as u8;
    let set = tier2_tools::calibrate::calibrate_set(&packets, sensors)
        .context("calibrating the garment for --calibrated")?;
    tier2_tools::calibrate::save_set(file, &set)?;
    Ok(GarmentCalibration {
        set,
        compass_eeproms,
    })
}
