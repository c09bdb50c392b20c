//! The printed report of `tier2 calibrate`: what the fit found, per kind, with the thesis'
//! Table 5.4 for the accelerometer and the per-turn errors for the gyro sensitivities.

use std::fmt::Write as _;
use std::path::Path;

use fusion::calibration::procedure::{
    AccelFit, AccelModel, CalibrationSample, CompassFit, GyroFit, KeptSensitivity, KindFit,
    SensitivityOutcome, SensorFit, SensorSeries,
};
use fusion::calibration::{
    AccelCalibration, CalibrationSet, GyroCalibration, MagnitudeStats, SensorCalibration,
    DATASHEET_SENSITIVITY_MG,
};

use super::options::CalibrateOptions;

/// The report of `fit` (everything but the closing "wrote" line).
pub fn text(
    opts: &CalibrateOptions,
    series: &SensorSeries,
    previous: &SensorCalibration,
    fit: &SensorFit,
) -> String {
    let rate = series.packet_rate_hz;
    let still_time: f64 = fit
        .stretches
        .iter()
        .map(|s| (s.end - s.start) as f64 / rate)
        .sum();
    let mut text = String::new();
    let _ = writeln!(
        text,
        "sensor {} in {}: {} samples at {rate:.1} Hz, {} still stretches ({still_time:.1} s)",
        opts.sensor,
        opts.input.display(),
        series.samples.len(),
        fit.stretches.len()
    );
    match &fit.fit {
        KindFit::Accel(a) => accel(
            &mut text,
            &series.samples,
            previous,
            settings_model(opts),
            a,
        ),
        KindFit::Gyro(g) => gyro(&mut text, &series.samples, g),
        KindFit::Compass(c) => compass(&mut text, previous, c),
    }
    text
}

/// The closing line.
pub fn wrote(text: &mut String, sensor: u8, kind: &str, out: &Path, set: &CalibrationSet) {
    let _ = writeln!(
        text,
        "\nwrote sensor {sensor}'s {kind} calibration to {} ({} sensors in the file)",
        out.display(),
        set.sensor.len()
    );
}

fn settings_model(opts: &CalibrateOptions) -> AccelModel {
    AccelModel::with_parameters(opts.params).unwrap_or(AccelModel::SixParameters)
}

fn norm(v: [f64; 3]) -> f64 {
    nalgebra::Vector3::from(v).norm()
}

fn table_5_4(out: &mut String, name: &str, s: &MagnitudeStats) {
    let _ = writeln!(
        out,
        "  {name:<22} {:>8.4} {:>8.4} {:>9.4} {:>10.4}",
        s.min, s.max, s.mean, s.rms_error
    );
}

fn accel(
    text: &mut String,
    samples: &[CalibrationSample],
    previous: &SensorCalibration,
    model: AccelModel,
    a: &AccelFit,
) {
    let fit = a.calibration;
    let nine = model == AccelModel::NineParameters;
    let _ = writeln!(
        text,
        "\n{}-parameter fit (a = M·c − o):",
        model.parameters()
    );
    let _ = writeln!(
        text,
        "  sensitivity {:.4} {:.4} {:.4} mg/LSB (datasheet {DATASHEET_SENSITIVITY_MG})",
        fit.sensitivity_mg[0], fit.sensitivity_mg[1], fit.sensitivity_mg[2]
    );
    let _ = writeln!(
        text,
        "  offset      {:.2} {:.2} {:.2} mg",
        fit.offset_mg[0], fit.offset_mg[1], fit.offset_mg[2]
    );
    if nine {
        let _ = writeln!(
            text,
            "  cross       {:.4} {:.4} {:.4} mg/LSB (k_yx k_zx k_zy)",
            fit.cross_mg[0], fit.cross_mg[1], fit.cross_mg[2]
        );
    }
    let _ = writeln!(
        text,
        "\nposes (mean counts; |a| with datasheet values and with the fit, g):"
    );
    let _ = writeln!(
        text,
        "  {:>3} {:>15} {:>6} {:>27} {:>9} {:>9} {:>10}",
        "#", "t (s)", "n", "counts x y z", "|a| A", "|a| fit", "resid (mg)"
    );
    let mut sq = 0.0;
    for (k, p) in a.poses.iter().enumerate() {
        let (s, m) = (p.stretch, p.counts);
        let ds = norm(AccelCalibration::DATASHEET.apply_g(m));
        let f = norm(fit.apply_g(m));
        sq += (f - 1.0) * (f - 1.0);
        let _ = writeln!(
            text,
            "  {k:>3} {:>7.2}–{:<7.2} {:>6} {:>8.2} {:>8.2} {:>8.2} {ds:>9.4} {f:>9.4} {:>10.2}",
            samples[s.start].t_s,
            samples[s.end - 1].t_s,
            s.end - s.start,
            m[0],
            m[1],
            m[2],
            (f - 1.0) * 1000.0
        );
    }
    let _ = writeln!(
        text,
        "  rms residual of |a| − 1 g over the poses: {:.2} mg",
        (sq / a.poses.len() as f64).sqrt() * 1000.0
    );
    let _ = writeln!(
        text,
        "\nTable 5.4 over all {} still samples (g):\n  {:<22} {:>8} {:>8} {:>9} {:>10}",
        a.still.len(),
        "method",
        "min |a|",
        "max |a|",
        "mean |a|",
        "rms |a|−1"
    );
    if let Some(s) = AccelCalibration::DATASHEET.magnitude_stats(&a.still) {
        table_5_4(text, "A (datasheet)", &s);
    }
    if let Some(s) = previous.accel.magnitude_stats(&a.still) {
        if previous.accel != AccelCalibration::DATASHEET {
            table_5_4(text, "previous entry", &s);
        }
    }
    if let Some(s) = fit.magnitude_stats(&a.still) {
        table_5_4(text, "fit (this run)", &s);
    }
}

fn gyro(text: &mut String, samples: &[CalibrationSample], g: &GyroFit) {
    let _ = writeln!(
        text,
        "\nzero-rate levels of the 4× outputs from {} still samples:",
        g.still_samples
    );
    let _ = writeln!(
        text,
        "  {:<5} {:>10} {:>11} {:>13} {:>15} {:>16}",
        "out", "zero", "datasheet", "bias (°/s)", "resid sd (°/s)", "pose spread (°/s)"
    );
    for (name, o) in ["A x", "A z", "B y", "B z"].iter().zip(&g.outputs) {
        let _ = writeln!(
            text,
            "  {name:<5} {:>10.2} {:>11.2} {:>13.2} {:>15.3} {:>16.3}",
            o.zero, o.datasheet, o.bias_dps, o.resid_sd_dps, o.pose_spread_dps
        );
    }
    let _ = writeln!(
        text,
        "\nsensitivities from the turns between the still poses:"
    );
    let kept = match g.kept {
        KeptSensitivity::Datasheet => "datasheet values kept",
        KeptSensitivity::Previous => "the previous entry's values kept",
    };
    let skip_note = |skipped: &[fusion::calibration::procedure::TurnSkip]| {
        if skipped.is_empty() {
            return String::new();
        }
        let mut why: Vec<&str> = skipped.iter().map(|s| s.describe()).collect();
        why.sort_unstable();
        why.dedup();
        format!(", {} skipped ({})", skipped.len(), why.join(", "))
    };
    match &g.sensitivity {
        SensitivityOutcome::NeedsAccel => {
            let _ = writeln!(
                text,
                "  {kept} (run `tier2 calibrate accel` first: the turns need the \
                 accelerometer's gravity direction)"
            );
        }
        SensitivityOutcome::Refused {
            turns,
            skipped,
            error,
        } => {
            let _ = writeln!(
                text,
                "  {kept}: {error} ({turns} turns{})",
                skip_note(skipped)
            );
        }
        SensitivityOutcome::Fitted {
            turns,
            skipped,
            dt_s,
            start,
            fit,
        } => {
            let angle = |a: [f64; 3], b: [f64; 3]| {
                let (a, b) = (nalgebra::Vector3::from(a), nalgebra::Vector3::from(b));
                a.cross(&b).norm().atan2(a.dot(&b)).to_degrees()
            };
            let _ = writeln!(
                text,
                "  {:>3} {:>15} {:>6} {:>14} {:>11} {:>11}",
                "#", "t (s)", "n", "gravity (°)", "err ds (°)", "err fit (°)"
            );
            for (k, t) in turns.iter().enumerate() {
                let turn = t.gyro_turn(*dt_s, start);
                let err = |c: &GyroCalibration| {
                    c.gravity_prediction_error(&turn)
                        .map_or(f64::NAN, f64::to_degrees)
                };
                let _ = writeln!(
                    text,
                    "  {k:>3} {:>7.2}–{:<7.2} {:>6} {:>14.1} {:>11.2} {:>11.2}",
                    samples[t.range.0].t_s,
                    samples[t.range.1 - 1].t_s,
                    t.range.1 - t.range.0,
                    angle(t.before, t.after),
                    err(start),
                    err(&fit.calibration)
                );
            }
            let _ = writeln!(
                text,
                "  {:<12} {:>16} {:>13} {:>8} {:>13}",
                "axis", "LSB per °/s (4×)", "vs datasheet", "± 1σ", "seen through"
            );
            // Board axis → its 4× output (z: both chips share one scale; only their mean is
            // seen).
            for (j, (name, out)) in [("x (A x)", 0), ("y (B y)", 2), ("z (A z, B z)", 1)]
                .iter()
                .enumerate()
            {
                let _ = writeln!(
                    text,
                    "  {name:<12} {:>16.4} {:>+12.3} % {:>6.3} % {:>12.0}°",
                    f64::from(fit.calibration.sens_4x[*out]).to_radians(),
                    (fit.scale[j] - 1.0) * 100.0,
                    fit.scale_sd[j] * 100.0,
                    fit.observed_rad[j].to_degrees()
                );
            }
            let _ = writeln!(
                text,
                "  rms gravity-prediction error over {} turns{}: {:.3}° with datasheet \
                 sensitivities, {:.3}° fitted",
                fit.turns,
                skip_note(skipped),
                fit.rms_start_rad.to_degrees(),
                fit.rms_fit_rad.to_degrees()
            );
        }
    }
}

fn compass(text: &mut String, previous: &SensorCalibration, c: &CompassFit) {
    let using = if previous.accel == AccelCalibration::DATASHEET {
        "datasheet values (run `tier2 calibrate accel` first for a better gravity direction)"
    } else {
        "the accel entry of the calibration file"
    };
    let _ = writeln!(
        text,
        "\ncompass misalignment from {} level-frame still readings (accelerometer: {using}):",
        c.readings
    );
    let _ = writeln!(
        text,
        "  pitch offset {:+.3}°, roll offset {:+.3}°; rms residual pitch {:.3}°, roll {:.3}°",
        c.misalignment.pitch.to_degrees(),
        c.misalignment.roll.to_degrees(),
        c.rms_pitch_rad.to_degrees(),
        c.rms_roll_rad.to_degrees()
    );
}
