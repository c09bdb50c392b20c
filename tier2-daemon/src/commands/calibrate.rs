//! `tier2 calibrate accel|gyro|compass`: the thesis' calibration procedures (sec. 3.4, 5.4) from
//! a recording of still poses — a tier2 MCAP recording (its `/sensor/N/packet` channel, or its
//! `/raw` channel re-decoded) or a raw capture of bridge bytes.
//!
//! 1. The sensor's data packets are split into **still stretches**: samples whose centred
//!    window (`--window`, 1 s) has every 4× gyro output's standard deviation at most
//!    `--gyro-sd` counts (≈1 °/s per count) and every accelerometer axis's at most `--accel-sd`
//!    counts (≈4 mg per count), with no fault flag or saturated axis in it. A run of such
//!    samples at least one window long is one pose.
//! 2. The fit: `accel` — [`AccelCalibration::fit_6`] (or `fit_9` with `--params 9`) on the mean
//!    counts of each pose, then Table 5.4's min / max / mean |a| over every still sample, with
//!    the datasheet values (method A) for comparison; `gyro` —
//!    [`GyroCalibration::fit_zero_rate`] over every still sample, with the residual rates, then
//!    (with a fitted accelerometer entry already in `--out`) the sensitivity per board axis by
//!    [`GyroCalibration::fit_sensitivity`] from the turns between consecutive stretches, each
//!    integrated from half a window inside one to half a window inside the next, the
//!    sensitivities kept when that is not possible; `compass` — [`CompassMisalignment::fit`]
//!    from the level-frame compass words of still full packets against the accelerometer's
//!    gravity direction (calibrated with the accelerometer entry already in `--out`, if any,
//!    else datasheet values: calibrate `accel` first).
//! 3. The result is merged into `--out` (a [`CalibrationSet`] TOML, `[[sensor]]` tables, which the
//!    suit config reads through `[calibration] file = ...`): only this sensor's part is
//!    replaced, other sensors and parts are kept.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use fusion::calibration::{
    AccelCalibration, CalibrationSet, CompassMisalignment, GyroCalibration, GyroScaleFit, GyroTurn,
    MagnitudeStats, SensorCalibration, TurnSample, DATASHEET_SENSITIVITY_MG,
};
use protocol::{CompassWords, GyroCounts, Saturation, SensorId};

use crate::commands::export::recording::{self, PacketSample, Want};
use crate::commands::progress::Progress;

/// What to calibrate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CalibrateKind {
    /// ADXL345 sensitivity and offset per axis.
    Accel,
    /// LPR530AL zero-rate levels, and the sensitivity per board axis from the turns between
    /// the poses (needs `accel` first).
    Gyro,
    /// HMC6343 pitch/roll misalignment against the board.
    Compass,
}

/// Default still window, s (`--window`).
pub const DEFAULT_WINDOW_S: f64 = 1.0;
/// Default largest 4× gyro standard deviation in a still window, counts (`--gyro-sd`).
pub const DEFAULT_GYRO_SD: f64 = 1.5;
/// Default largest accelerometer standard deviation in a still window, counts (`--accel-sd`).
pub const DEFAULT_ACCEL_SD: f64 = 3.0;
/// Default accelerometer model parameters (`--params`).
pub const DEFAULT_PARAMS: u8 = 6;

/// Options of a calibration run.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrateOptions {
    /// What.
    pub kind: CalibrateKind,
    /// The recording or capture.
    pub input: PathBuf,
    /// Sensor id.
    pub sensor: u8,
    /// Calibration file to merge into.
    pub out: PathBuf,
    /// Accelerometer model parameters, 6 or 9.
    pub params: u8,
    /// Still window, s.
    pub window_s: f64,
    /// Largest gyro standard deviation in a still window, counts.
    pub gyro_sd: f64,
    /// Largest accelerometer standard deviation in a still window, counts.
    pub accel_sd: f64,
    /// Packet rate for captures without times, Hz (default: the announced rate, else 60).
    pub rate_hz: Option<f64>,
}

impl CalibrateOptions {
    /// `tier2 calibrate KIND --input INPUT --sensor SENSOR --out OUT` with every other option
    /// at its default.
    pub fn new(kind: CalibrateKind, input: PathBuf, sensor: u8, out: PathBuf) -> CalibrateOptions {
        CalibrateOptions {
            kind,
            input,
            sensor,
            out,
            params: DEFAULT_PARAMS,
            window_s: DEFAULT_WINDOW_S,
            gyro_sd: DEFAULT_GYRO_SD,
            accel_sd: DEFAULT_ACCEL_SD,
            rate_hz: None,
        }
    }
}

/// One data sample of the sensor.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Sample {
    t_s: f64,
    accel: Option<[f64; 3]>,
    gyro: Option<GyroCounts>,
    /// Gyro outputs sent from the 1× output.
    saturation: Saturation,
    compass: Option<(CompassWords, bool)>,
    /// No fault or saturation flag.
    clean: bool,
}

/// A still stretch: sample index range.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Stretch {
    /// First sample.
    pub start: usize,
    /// One past the last.
    pub end: usize,
}

/// The result of a run (also printed).
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationReport {
    /// The new entry for the sensor.
    pub entry: SensorCalibration,
    /// Still stretches found.
    pub stretches: usize,
    /// The text printed.
    pub text: String,
}

/// The sensor's data samples, the packet rate (Hz) from their times (or `--rate`, the
/// announced rate, 60), and the boards' own sample rate for integrating the gyros: `--rate`,
/// else the announced rate when the times agree with it to 2 %, else the packet rate. The
/// announced rate is the board's timer (a crystal, tens of ppm); arrival times carry the
/// bridge's latency, and the packets queued at boot arrive at once, which put the rate from the
/// times 0.06 % high on the simulated garment, as much again on the fitted sensitivities.
fn load_samples(opts: &CalibrateOptions) -> Result<(Vec<Sample>, f64, f64)> {
    let path = &opts.input;
    let is_mcap = crate::commands::run::is_mcap(path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    let (mut packets, source) = if is_mcap {
        let rec = recording::read(
            path,
            Want {
                packets: true,
                raw: true,
                ..Want::default()
            },
        )?;
        if rec.packets.is_empty() {
            if rec.raw.is_empty() {
                bail!(
                    "{} has neither /sensor/N/packet nor /raw messages: nothing to calibrate from",
                    path.display()
                );
            }
            (recording::packets_from_bytes(&rec.raw), "its /raw channel")
        } else {
            (rec.packets, "its /sensor/N/packet channels")
        }
    } else {
        let bytes =
            std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
        (
            recording::packets_from_bytes(&bytes),
            "the raw capture's frames",
        )
    };
    let present: Vec<String> = packets.keys().map(|k| k.to_string()).collect();
    let Some(packets) = packets.remove(&opts.sensor) else {
        bail!(
            "sensor {} is not in {} ({}: sensors present: {})",
            opts.sensor,
            path.display(),
            source,
            if present.is_empty() {
                "none".to_string()
            } else {
                present.join(", ")
            }
        );
    };
    let announced = packets.iter().find_map(|p| p.sample_rate_hz).map(f64::from);
    let data: Vec<&PacketSample> = packets
        .iter()
        .filter(|p| p.kind == "half" || p.kind == "full")
        .collect();
    if data.is_empty() {
        bail!(
            "sensor {} has no data packets in {}",
            opts.sensor,
            path.display()
        );
    }
    let timed = data.iter().any(|p| p.t_ns != 0);
    let rate = match opts.rate_hz {
        Some(r) => r,
        None if timed && data.len() > 1 => {
            let span = recording::secs(data[data.len() - 1].t_ns - data[0].t_ns);
            if span > 0.0 {
                (data.len() - 1) as f64 / span
            } else {
                announced.unwrap_or(60.0)
            }
        }
        None => announced.unwrap_or(60.0),
    };
    if !(rate.is_finite() && rate > 0.0) {
        bail!("packet rate {rate} Hz is not a positive number");
    }
    let samples = data
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let t_s = if timed {
                recording::secs(p.t_ns)
            } else {
                i as f64 / rate
            };
            let accel_ok = !p.faults.iter().any(|f| f == "accel");
            let gyro_ok = !p.faults.iter().any(|f| f.starts_with("gyro"));
            Sample {
                t_s,
                accel: p.accel.filter(|_| accel_ok).map(|a| a.map(f64::from)),
                gyro: p.gyro.filter(|_| gyro_ok).map(|g| GyroCounts {
                    a_x: g[0],
                    a_z: g[1],
                    b_y: g[2],
                    b_z: g[3],
                }),
                saturation: {
                    let sat = |name: &str| p.saturated.iter().any(|s| s == name);
                    Saturation {
                        a_x: sat("a_x"),
                        a_z: sat("a_z"),
                        b_y: sat("b_y"),
                        b_z: sat("b_z"),
                    }
                },
                compass: p
                    .compass
                    .filter(|_| !p.faults.iter().any(|f| f == "compass"))
                    .and_then(|w| {
                        Some((
                            CompassWords {
                                heading: u16::try_from(w[0]).ok()?,
                                pitch: i16::try_from(w[1]).ok()?,
                                roll: i16::try_from(w[2]).ok()?,
                            },
                            p.compass_frame == "level",
                        ))
                    }),
                clean: p.faults.is_empty() && p.saturated.is_empty(),
            }
        })
        .collect();
    let sample_rate = match (opts.rate_hz, announced) {
        (Some(r), _) => r,
        (None, Some(a)) if a > 0.0 && (rate / a - 1.0).abs() <= 0.02 => a,
        _ => rate,
    };
    Ok((samples, rate, sample_rate))
}

/// Running sums for windowed standard deviations.
struct Prefix {
    sum: Vec<[f64; 7]>,
    sq: Vec<[f64; 7]>,
    bad: Vec<usize>,
}

impl Prefix {
    fn new(samples: &[Sample]) -> Prefix {
        let n = samples.len();
        let mut p = Prefix {
            sum: vec![[0.0; 7]; n + 1],
            sq: vec![[0.0; 7]; n + 1],
            bad: vec![0; n + 1],
        };
        for (i, s) in samples.iter().enumerate() {
            let v = match (s.accel, s.gyro) {
                (Some(a), Some(g)) if s.clean => Some([
                    a[0],
                    a[1],
                    a[2],
                    f64::from(g.a_x),
                    f64::from(g.a_z),
                    f64::from(g.b_y),
                    f64::from(g.b_z),
                ]),
                _ => None,
            };
            let (mut su, mut sq) = (p.sum[i], p.sq[i]);
            if let Some(v) = v {
                for k in 0..7 {
                    su[k] += v[k];
                    sq[k] += v[k] * v[k];
                }
            }
            p.sum[i + 1] = su;
            p.sq[i + 1] = sq;
            p.bad[i + 1] = p.bad[i] + usize::from(v.is_none());
        }
        p
    }

    /// Standard deviations over `[a, b)`, `None` if any sample there is unusable.
    fn sd(&self, a: usize, b: usize) -> Option<[f64; 7]> {
        if self.bad[b] - self.bad[a] > 0 || b <= a + 1 {
            return None;
        }
        let n = (b - a) as f64;
        let mut out = [0.0; 7];
        for (k, o) in out.iter_mut().enumerate() {
            let m = (self.sum[b][k] - self.sum[a][k]) / n;
            let v = (self.sq[b][k] - self.sq[a][k]) / n - m * m;
            *o = v.max(0.0).sqrt();
        }
        Some(out)
    }
}

/// The still stretches of `samples` (see the module docs).
fn still_stretches(samples: &[Sample], window: usize, gyro_sd: f64, accel_sd: f64) -> Vec<Stretch> {
    let n = samples.len();
    let w = window.max(3);
    if n < w {
        return Vec::new();
    }
    let prefix = Prefix::new(samples);
    let half = w / 2;
    let mut still = vec![false; n];
    for (i, s) in still.iter_mut().enumerate() {
        if i < half || i + (w - half) > n {
            continue;
        }
        if let Some(sd) = prefix.sd(i - half, i + (w - half)) {
            *s = sd[..3].iter().all(|v| *v <= accel_sd) && sd[3..].iter().all(|v| *v <= gyro_sd);
        }
    }
    let mut out = Vec::new();
    let mut i = 0;
    while i < n {
        if !still[i] {
            i += 1;
            continue;
        }
        let start = i;
        while i < n && still[i] {
            i += 1;
        }
        // The stretch is the union of the still windows centred in the run (at least one
        // window long).
        out.push(Stretch {
            start: start.saturating_sub(half),
            end: (i + (w - half) - 1).min(n),
        });
    }
    out
}

fn mean3(v: &[[f64; 3]]) -> [f64; 3] {
    let mut s = [0.0; 3];
    for x in v {
        for k in 0..3 {
            s[k] += x[k];
        }
    }
    s.map(|x| x / v.len().max(1) as f64)
}

/// How far inside each still stretch a turn starts and ends, in still windows. The stretch
/// finder lets the first samples of a move into a stretch (their spread is still under
/// `--gyro-sd`), and a turn that missed them would be short of its rotation; inside the
/// stretch the board is still, so the extra samples add only rate noise.
const TURN_MARGIN_WINDOWS: f64 = 0.5;

/// Why the samples between two still stretches were not used as a turn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum TurnSkip {
    /// A gyro chip was flagged faulty (or the packet had no gyro counts).
    GyroFault,
    /// Packets are missing: the packet times, less one period per packet, moved between the
    /// two stretches.
    Gap,
    /// The stretches lie too close for a turn between their still parts.
    Overlap,
}

impl TurnSkip {
    fn describe(self) -> &'static str {
        match self {
            TurnSkip::GyroFault => "a gyro fault",
            TurnSkip::Gap => "lost packets",
            TurnSkip::Overlap => "stretches too close",
        }
    }
}

/// The board turning between two consecutive still stretches (sensitivity fit, after Tedaldi
/// et al., ICRA 2014).
#[derive(Debug, Clone, PartialEq)]
struct TurnData {
    /// Samples integrated, `[start, end)`.
    range: (usize, usize),
    samples: Vec<TurnSample>,
    /// Calibrated accelerometer means of the still parts before and after, g.
    before: [f64; 3],
    after: [f64; 3],
    /// 4× zero levels for this turn: the mean of the two still parts' counts, which follows
    /// the bias random walk better than the whole recording's mean (thesis sec. 3.4.4).
    zero_4x: [f64; 4],
}

impl TurnData {
    /// The turn for the fit. Its 1× zero levels follow its 4× ones: the datasheet level would
    /// leave the chip's whole bias in the samples a fast turn sends from 1×; on the simulated
    /// garment that put x's fitted scale 0.25 % high on average (27 boards), 0.15 % this way.
    fn turn(&self, dt_s: f64, cal: &GyroCalibration) -> GyroTurn<'_> {
        GyroTurn {
            gravity_before: self.before,
            gravity_after: self.after,
            samples: &self.samples,
            dt_s,
            zero_4x: Some(self.zero_4x),
            zero_1x: Some(cal.zero_1x_following(self.zero_4x)),
        }
    }
}

/// The turns between consecutive still stretches: integrated from `margin` samples before the
/// end of one to `margin` after the start of the next, gravity and zero levels from each
/// stretch's still part (the stretch less `margin` at both ends). Turns with a faulted gyro
/// sample or lost packets are skipped, with the reason.
///
/// Lost packets: the recording's packet times arrive in bursts (the bridge and UART batch them,
/// up to ±1.5 periods off the board's even ticks), so one step between packets says little.
/// But `t·rate − index` (`rate` the boards' sample rate) keeps its median over a still part
/// unless packets were lost, when it steps up by one per lost packet; a turn across which it
/// rises by over 0.8 is skipped. The bursts' pattern alone shifts it by up to ±0.63 (once per
/// recording on the simulated garment, as the boards' clocks drift through each other), so a
/// loss hidden by such a shift goes unseen, as does any loss in a raw capture without times:
/// the header's sequence number would show them, but the decoded samples do not carry it.
fn gyro_turns(
    samples: &[Sample],
    stretches: &[Stretch],
    margin: usize,
    rate: f64,
    accel: &AccelCalibration,
) -> (Vec<TurnData>, Vec<TurnSkip>) {
    let still_part = |s: &Stretch| {
        if s.end - s.start > 2 * margin {
            s.start + margin..s.end - margin
        } else {
            s.start..s.end
        }
    };
    let means = |s: &Stretch| {
        let part = &samples[still_part(s)];
        let a: Vec<[f64; 3]> = part.iter().filter_map(|x| x.accel).collect();
        let g: Vec<GyroCounts> = part.iter().filter_map(|x| x.gyro).collect();
        let mut z = [0.0; 4];
        for c in &g {
            for (zk, v) in z.iter_mut().zip([c.a_x, c.a_z, c.b_y, c.b_z]) {
                *zk += f64::from(v) / g.len() as f64;
            }
        }
        (accel.apply_g(mean3(&a)), z)
    };
    let clock_offset = |s: &Stretch| {
        let mut r: Vec<f64> = still_part(s)
            .map(|i| samples[i].t_s * rate - i as f64)
            .collect();
        r.sort_by(f64::total_cmp);
        r[r.len() / 2]
    };
    let (mut turns, mut skipped) = (Vec::new(), Vec::new());
    for pair in stretches.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        let start = a.end.saturating_sub(margin).max(a.start);
        let end = (b.start + margin).min(b.end);
        if end <= start + 1 {
            skipped.push(TurnSkip::Overlap);
            continue;
        }
        let span = &samples[start..end];
        if span.iter().any(|x| x.gyro.is_none()) {
            skipped.push(TurnSkip::GyroFault);
            continue;
        }
        if clock_offset(&b) - clock_offset(&a) > 0.8 {
            skipped.push(TurnSkip::Gap);
            continue;
        }
        let ((before, za), (after, zb)) = (means(&a), means(&b));
        turns.push(TurnData {
            range: (start, end),
            samples: span
                .iter()
                .filter_map(|x| {
                    Some(TurnSample {
                        counts: x.gyro?,
                        saturation: x.saturation,
                    })
                })
                .collect(),
            before,
            after,
            zero_4x: core::array::from_fn(|k| 0.5 * (za[k] + zb[k])),
        });
    }
    (turns, skipped)
}

fn table_5_4(out: &mut String, name: &str, s: &MagnitudeStats) {
    let _ = writeln!(
        out,
        "  {name:<22} {:>8.4} {:>8.4} {:>9.4} {:>10.4}",
        s.min, s.max, s.mean, s.rms_error
    );
}

fn load_set(path: &Path) -> Result<CalibrationSet> {
    if !path.exists() {
        return Ok(CalibrationSet::default());
    }
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read the calibration file {}", path.display()))?;
    let set: CalibrationSet = toml::from_str(&text).with_context(|| {
        format!(
            "{} is not a calibration file ([[sensor]] tables); not overwriting it",
            path.display()
        )
    })?;
    if let Err((i, e)) = set.validate() {
        bail!(
            "{}: sensor entry {i} is invalid ({e}); not overwriting it",
            path.display()
        );
    }
    Ok(set)
}

fn save_set(path: &Path, set: &CalibrationSet) -> Result<()> {
    let text = toml::to_string(set).context("cannot serialise the calibration")?;
    let header = "# Sensor calibration written by `tier2 calibrate` (fusion::calibration::CalibrationSet).\n\
                  # Read by the suit config with [calibration] file = \"<this file>\".\n";
    let tmp = path.with_extension("toml.tmp");
    std::fs::write(&tmp, format!("{header}{text}"))
        .with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("cannot replace {}", path.display()))
}

/// Run a calibration: fit, print, merge into `opts.out`.
pub fn calibrate(opts: &CalibrateOptions) -> Result<CalibrationReport> {
    let id = SensorId::new(opts.sensor)
        .with_context(|| format!("--sensor {} is not a sensor id 0..=15", opts.sensor))?;
    if !(opts.window_s.is_finite() && opts.window_s > 0.0) {
        bail!("--window must be a positive number of seconds");
    }
    if !(opts.params == 6 || opts.params == 9) {
        bail!("--params must be 6 or 9, got {}", opts.params);
    }
    // Read (and check) the file first: a bad --out is reported before any work.
    let mut set = load_set(&opts.out)?;
    let previous = set.get_or_datasheet(id);
    let (samples, rate, sample_rate) = load_samples(opts)?;
    let window = (opts.window_s * rate).round().max(3.0) as usize;
    let progress = Progress::spinner("finding still stretches");
    let stretches = still_stretches(&samples, window, opts.gyro_sd, opts.accel_sd);
    progress.finish();
    let file = opts.input.display();
    if stretches.is_empty() {
        bail!(
            "no still stretches found for sensor {} in {file} ({} samples at {rate:.1} Hz): no \
             {:.1} s window with gyro sd <= {} counts and accel sd <= {} counts; hold each pose \
             still longer, or raise --gyro-sd/--accel-sd",
            opts.sensor,
            samples.len(),
            opts.window_s,
            opts.gyro_sd,
            opts.accel_sd
        );
    }
    let still_time: f64 = stretches
        .iter()
        .map(|s| (s.end - s.start) as f64 / rate)
        .sum();
    let mut text = String::new();
    let _ = writeln!(
        text,
        "sensor {} in {file}: {} samples at {rate:.1} Hz, {} still stretches ({still_time:.1} s)",
        opts.sensor,
        samples.len(),
        stretches.len()
    );
    let mut entry = previous;
    match opts.kind {
        CalibrateKind::Accel => {
            let poses: Vec<(Stretch, [f64; 3])> = stretches
                .iter()
                .map(|s| {
                    let v: Vec<[f64; 3]> = samples[s.start..s.end]
                        .iter()
                        .filter_map(|x| x.accel)
                        .collect();
                    (*s, mean3(&v))
                })
                .collect();
            let means: Vec<[f64; 3]> = poses.iter().map(|p| p.1).collect();
            let needed = usize::from(opts.params);
            if means.len() < needed {
                bail!(
                    "too few poses for sensor {} in {file}: {} still stretches found, the \
                     {}-parameter fit needs at least {needed} (thesis method D: the six axis \
                     extremes and slanted poses)",
                    opts.sensor,
                    means.len(),
                    opts.params
                );
            }
            let fit = if opts.params == 9 {
                AccelCalibration::fit_9(&means)
            } else {
                AccelCalibration::fit_6(&means)
            }
            .map_err(|e| {
                anyhow::anyhow!(
                    "the accelerometer fit for sensor {} in {file} failed: {e}",
                    opts.sensor
                )
            })?;
            let _ = writeln!(text, "\n{}-parameter fit (a = M·c − o):", opts.params);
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
            if opts.params == 9 {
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
            for (k, (s, m)) in poses.iter().enumerate() {
                let a = nalgebra::Vector3::from(AccelCalibration::DATASHEET.apply_g(*m)).norm();
                let f = nalgebra::Vector3::from(fit.apply_g(*m)).norm();
                sq += (f - 1.0) * (f - 1.0);
                let _ = writeln!(
                    text,
                    "  {k:>3} {:>7.2}–{:<7.2} {:>6} {:>8.2} {:>8.2} {:>8.2} {a:>9.4} {f:>9.4} {:>10.2}",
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
                (sq / poses.len() as f64).sqrt() * 1000.0
            );
            let all: Vec<[f64; 3]> = stretches
                .iter()
                .flat_map(|s| samples[s.start..s.end].iter().filter_map(|x| x.accel))
                .collect();
            let _ = writeln!(
                text,
                "\nTable 5.4 over all {} still samples (g):\n  {:<22} {:>8} {:>8} {:>9} {:>10}",
                all.len(),
                "method",
                "min |a|",
                "max |a|",
                "mean |a|",
                "rms |a|−1"
            );
            if let Some(s) = AccelCalibration::DATASHEET.magnitude_stats(&all) {
                table_5_4(&mut text, "A (datasheet)", &s);
            }
            if let Some(s) = previous.accel.magnitude_stats(&all) {
                if previous.accel != AccelCalibration::DATASHEET {
                    table_5_4(&mut text, "previous entry", &s);
                }
            }
            if let Some(s) = fit.magnitude_stats(&all) {
                table_5_4(&mut text, "fit (this run)", &s);
            }
            entry.accel = fit;
        }
        CalibrateKind::Gyro => {
            let still: Vec<GyroCounts> = stretches
                .iter()
                .flat_map(|s| {
                    samples[s.start..s.end]
                        .iter()
                        .filter(|x| x.clean)
                        .filter_map(|x| x.gyro)
                })
                .collect();
            let fit = previous.gyro.fit_zero_rate(&still).map_err(|e| {
                anyhow::anyhow!(
                    "the gyro fit for sensor {} in {file} failed: {e}",
                    opts.sensor
                )
            })?;
            let names = ["A x", "A z", "B y", "B z"];
            let _ = writeln!(
                text,
                "\nzero-rate levels of the 4× outputs from {} still samples:",
                still.len()
            );
            let _ = writeln!(
                text,
                "  {:<5} {:>10} {:>11} {:>13} {:>15} {:>16}",
                "out", "zero", "datasheet", "bias (°/s)", "resid sd (°/s)", "pose spread (°/s)"
            );
            for (k, name) in names.iter().enumerate() {
                let get = |c: &GyroCounts| f64::from([c.a_x, c.a_z, c.b_y, c.b_z][k]);
                let z = f64::from(fit.zero_4x[k]);
                let sens = f64::from(fit.sens_4x[k]);
                let ds = f64::from(GyroCalibration::DATASHEET.zero_4x[k]);
                let var = still.iter().map(|c| (get(c) - z).powi(2)).sum::<f64>()
                    / still.len().max(1) as f64;
                // Spread of the per-pose means: drift (or residual motion) across the recording.
                let pose_means: Vec<f64> = stretches
                    .iter()
                    .filter_map(|s| {
                        let v: Vec<f64> = samples[s.start..s.end]
                            .iter()
                            .filter(|x| x.clean)
                            .filter_map(|x| x.gyro.as_ref().map(get))
                            .collect();
                        (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
                    })
                    .collect();
                let spread = pose_means.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
                    - pose_means.iter().cloned().fold(f64::INFINITY, f64::min);
                let dps = |counts: f64| (counts / sens).to_degrees().abs();
                let _ = writeln!(
                    text,
                    "  {name:<5} {z:>10.2} {ds:>11.2} {:>13.2} {:>15.3} {:>16.3}",
                    (z - ds) / sens * 180.0 / std::f64::consts::PI,
                    dps(var.sqrt()),
                    dps(spread)
                );
            }
            entry.gyro = fit;
            let _ = writeln!(
                text,
                "\nsensitivities from the turns between the still poses:"
            );
            let ds = GyroCalibration::DATASHEET;
            let kept = if (fit.sens_4x, fit.sens_1x) == (ds.sens_4x, ds.sens_1x) {
                "datasheet values kept"
            } else {
                "the previous entry's values kept"
            };
            // The fit starts from the datasheet, so its result depends on this recording only.
            let start = GyroCalibration {
                sens_4x: ds.sens_4x,
                sens_1x: ds.sens_1x,
                ..fit
            };
            if previous.accel == AccelCalibration::DATASHEET {
                let _ = writeln!(
                    text,
                    "  {kept} (run `tier2 calibrate accel` first: the turns need the \
                     accelerometer's gravity direction)"
                );
            } else {
                let margin = (TURN_MARGIN_WINDOWS * window as f64).round() as usize;
                let (turns, skipped) =
                    gyro_turns(&samples, &stretches, margin, sample_rate, &previous.accel);
                let skip_note = if skipped.is_empty() {
                    String::new()
                } else {
                    let mut why: Vec<&str> = skipped.iter().map(|s| s.describe()).collect();
                    why.sort_unstable();
                    why.dedup();
                    format!(", {} skipped ({})", skipped.len(), why.join(", "))
                };
                let dt = 1.0 / sample_rate;
                let gyro_turns: Vec<GyroTurn> = turns.iter().map(|t| t.turn(dt, &start)).collect();
                match start.fit_sensitivity(&gyro_turns) {
                    Ok(scale_fit) => {
                        sensitivity_report(
                            &mut text,
                            &samples,
                            &turns,
                            &gyro_turns,
                            &start,
                            &scale_fit,
                            &skip_note,
                        );
                        entry.gyro = scale_fit.calibration;
                    }
                    Err(e) => {
                        let _ = writeln!(text, "  {kept}: {e} ({} turns{skip_note})", turns.len());
                    }
                }
            }
        }
        CalibrateKind::Compass => {
            let accel_cal = previous.accel;
            let using = if accel_cal == AccelCalibration::DATASHEET {
                "datasheet values (run `tier2 calibrate accel` first for a better gravity direction)"
            } else {
                "the accel entry of the calibration file"
            };
            let mut pairs = Vec::new();
            let mut upright = 0usize;
            for s in &stretches {
                for x in &samples[s.start..s.end] {
                    if let (Some(a), Some((w, level))) = (x.accel, x.compass) {
                        if !level {
                            upright += 1;
                            continue;
                        }
                        let g = accel_cal.apply_g(a);
                        pairs.push(([g[0] as f32, g[1] as f32, g[2] as f32], w));
                    }
                }
            }
            let fit = CompassMisalignment::fit(&pairs).map_err(|e| {
                anyhow::anyhow!(
                    "the compass fit for sensor {} in {file} failed: {e} ({} level-frame still \
                     compass readings with |pitch| <= 60°, {upright} in another frame)",
                    opts.sensor,
                    pairs.len()
                )
            })?;
            // Residuals: per-reading offsets about the fitted mean.
            let (mut sp, mut sr, mut n) = (0.0f64, 0.0f64, 0usize);
            for (a, w) in &pairs {
                let [ax, ay, az] = *a;
                let pitch = ax.atan2((ay * ay + az * az).sqrt());
                if pitch.abs() > 60f32.to_radians() {
                    continue;
                }
                let roll = ay.atan2(az);
                let c = fusion::compass::from_words(*w);
                let dp = f64::from(c.pitch - pitch - fit.pitch);
                let dr = f64::from(fusion::angles::wrap_pi(c.roll - roll - fit.roll));
                sp += dp * dp;
                sr += dr * dr;
                n += 1;
            }
            let n = n.max(1) as f64;
            let _ = writeln!(
                text,
                "\ncompass misalignment from {} level-frame still readings (accelerometer: {using}):",
                pairs.len()
            );
            let _ = writeln!(
                text,
                "  pitch offset {:+.3}°, roll offset {:+.3}°; rms residual pitch {:.3}°, roll {:.3}°",
                fit.pitch.to_degrees(),
                fit.roll.to_degrees(),
                (sp / n).sqrt().to_degrees(),
                (sr / n).sqrt().to_degrees()
            );
            entry.compass = fit;
        }
    }
    entry.validate().map_err(|e| {
        anyhow::anyhow!(
            "the fitted calibration of sensor {} is invalid: {e}",
            opts.sensor
        )
    })?;
    set.insert(entry);
    save_set(&opts.out, &set)?;
    let _ = writeln!(
        text,
        "\nwrote sensor {}'s {} calibration to {} ({} sensors in the file)",
        opts.sensor,
        match opts.kind {
            CalibrateKind::Accel => "accel",
            CalibrateKind::Gyro => "gyro",
            CalibrateKind::Compass => "compass",
        },
        opts.out.display(),
        set.sensor.len()
    );
    Ok(CalibrationReport {
        entry,
        stretches: stretches.len(),
        text,
    })
}

/// The sensitivity fit's part of the report: per turn, per axis, and the rms prediction errors.
fn sensitivity_report(
    text: &mut String,
    samples: &[Sample],
    turns: &[TurnData],
    gyro_turns: &[GyroTurn],
    datasheet: &GyroCalibration,
    fit: &GyroScaleFit,
    skip_note: &str,
) {
    let angle = |a: [f64; 3], b: [f64; 3]| {
        let (a, b) = (nalgebra::Vector3::from(a), nalgebra::Vector3::from(b));
        a.cross(&b).norm().atan2(a.dot(&b)).to_degrees()
    };
    let _ = writeln!(
        text,
        "  {:>3} {:>15} {:>6} {:>14} {:>11} {:>11}",
        "#", "t (s)", "n", "gravity (°)", "err ds (°)", "err fit (°)"
    );
    for (k, (t, g)) in turns.iter().zip(gyro_turns).enumerate() {
        let err = |c: &GyroCalibration| {
            c.gravity_prediction_error(g)
                .map_or(f64::NAN, f64::to_degrees)
        };
        let _ = writeln!(
            text,
            "  {k:>3} {:>7.2}–{:<7.2} {:>6} {:>14.1} {:>11.2} {:>11.2}",
            samples[t.range.0].t_s,
            samples[t.range.1 - 1].t_s,
            t.range.1 - t.range.0,
            angle(t.before, t.after),
            err(datasheet),
            err(&fit.calibration)
        );
    }
    let _ = writeln!(
        text,
        "  {:<12} {:>16} {:>13} {:>8} {:>13}",
        "axis", "LSB per °/s (4×)", "vs datasheet", "± 1σ", "seen through"
    );
    // Board axis → its 4× output (z: both chips share one scale; only their mean is seen).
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
        "  rms gravity-prediction error over {} turns{skip_note}: {:.3}° with datasheet \
         sensitivities, {:.3}° fitted",
        fit.turns,
        fit.rms_start_rad.to_degrees(),
        fit.rms_fit_rad.to_degrees()
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(t: f64, a: [f64; 3], g: u16) -> Sample {
        Sample {
            t_s: t,
            accel: Some(a),
            gyro: Some(GyroCounts {
                a_x: g,
                a_z: g,
                b_y: g,
                b_z: g,
            }),
            saturation: Saturation::default(),
            compass: None,
            clean: true,
        }
    }

    #[test]
    fn stretches_split_at_motion_and_faults() {
        let mut s = Vec::new();
        for i in 0..330 {
            let t = i as f64 / 60.0;
            let moving = (100..140).contains(&i);
            let g = if moving {
                380 + (i % 7) as u16 * 5
            } else {
                380
            };
            s.push(sample(t, [0.0, 0.0, 256.0 + (i % 2) as f64], g));
        }
        s[200].clean = false;
        let st = still_stretches(&s, 60, 1.5, 3.0);
        assert_eq!(st.len(), 3, "{st:?}");
        assert_eq!(st[0].start, 0);
        assert!(st[0].end <= 101 && st[0].end >= 95, "{st:?}");
        assert!(st[1].start >= 139 && st[1].end <= 200 && st[2].start > 200);
        assert_eq!(st[2].end, 330);
        assert!(still_stretches(&s[..10], 60, 1.5, 3.0).is_empty());
    }

    /// Three still poses (gravity along z, then x, then y) with moves of 40 samples between,
    /// at 60 Hz; `drop` removes that sample (a lost packet: later times keep their place).
    fn three_poses(drop: Option<usize>) -> Vec<Sample> {
        let mut s = Vec::new();
        for i in 0..440usize {
            if Some(i) == drop {
                continue;
            }
            let t = i as f64 / 60.0;
            let (a, g) = match i {
                0..=119 => ([0.0, 0.0, 256.0], 380),
                120..=159 => ([0.0, 128.0, 128.0], 420 + (i % 5) as u16 * 9),
                160..=279 => ([256.0, 0.0, 0.0], 381),
                280..=319 => ([128.0, 128.0, 0.0], 340 + (i % 5) as u16 * 9),
                _ => ([0.0, 256.0, 0.0], 380),
            };
            s.push(sample(t, a, g));
        }
        s
    }

    #[test]
    fn turns_lie_between_stretches_and_skip_faults_and_lost_packets() {
        let accel = AccelCalibration::DATASHEET;
        let s = three_poses(None);
        let st = still_stretches(&s, 60, 1.5, 3.0);
        assert_eq!(st.len(), 3, "{st:?}");
        let (turns, skipped) = gyro_turns(&s, &st, 30, 60.0, &accel);
        assert!(skipped.is_empty(), "{skipped:?}");
        assert_eq!(turns.len(), 2);
        // Each turn reaches half a window into both stretches and covers the whole move.
        let (t0, t1) = (&turns[0], &turns[1]);
        assert_eq!(t0.range, (st[0].end - 30, st[1].start + 30));
        assert!(t0.range.0 < 120 && t0.range.1 > 160, "{:?}", t0.range);
        assert_eq!(t0.samples.len(), t0.range.1 - t0.range.0);
        // Gravity and zero levels from the still parts.
        assert!(t0.before[2] > 0.9 && t0.after[0] > 0.9 && t1.after[1] > 0.9);
        for z in t0.zero_4x {
            assert!((z - 380.5).abs() < 1e-9, "{:?}", t0.zero_4x);
        }
        // A gyro fault in the first move skips that turn.
        let mut faulty = s.clone();
        faulty[140].gyro = None;
        let (turns, skipped) = gyro_turns(&faulty, &st, 30, 60.0, &accel);
        assert_eq!((turns.len(), skipped), (1, vec![TurnSkip::GyroFault]));
        assert_eq!(turns[0].range, t1.range);
        // One packet lost in the second move: the packet times step by a period there.
        let lost = three_poses(Some(300));
        let st = still_stretches(&lost, 60, 1.5, 3.0);
        let (turns, skipped) = gyro_turns(&lost, &st, 30, 60.0, &accel);
        assert_eq!((turns.len(), skipped), (1, vec![TurnSkip::Gap]));
        assert_eq!(turns[0].range, t0.range);
    }
}
