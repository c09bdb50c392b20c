//! What a simulation run reports: per-segment accuracy against truth and the link's counters,
//! as JSON (`--json`) or as the table `tier2 simulate` prints.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use serde::Serialize;

use tier2_pipeline::PipelineCounters;

/// Estimates before this time (boot plus the first compass readings) are not scored.
pub const SCORE_FROM_NS: u64 = sim_garment::BOOT_NS + 200_000_000;

/// One segment's accuracy.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct SegmentAccuracy {
    /// Sensor id.
    pub sensor: u8,
    /// Segment name.
    pub segment: &'static str,
    /// Estimates scored.
    pub samples: u64,
    /// RMS error angle between estimated and true limb vector, degrees.
    pub rms_deg: f64,
    /// Worst error angle, degrees.
    pub max_deg: f64,
    /// Estimates scored while the true limb was within 15° of vertical (board x straight up
    /// or down: pitch ±90°, the thesis' gimbal-lock case, sec. 4.2.3).
    pub vertical_samples: u64,
    /// RMS error angle over those, degrees (NaN, `null` in JSON, without any).
    pub vertical_rms_deg: f64,
    /// RMS error angle over the others, degrees (NaN without any).
    pub other_rms_deg: f64,
    /// RMS angle of the rotation between estimated and true board orientation (all three
    /// axes, heading included), degrees: the filter's own error.
    pub orientation_rms_deg: f64,
}

/// |limb z| above this counts as near vertical: sin 75°.
pub(super) const NEAR_VERTICAL_Z: f32 = 0.965_925_8;

/// Running sums of one segment's error angles.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Score {
    pub(super) sq: f64,
    pub(super) max: f64,
    pub(super) n: u64,
    pub(super) vertical_sq: f64,
    pub(super) vertical_n: u64,
    pub(super) orientation_sq: f64,
    pub(super) orientation_n: u64,
}

pub(super) fn rms(sq: f64, n: u64) -> f64 {
    if n > 0 {
        (sq / n as f64).sqrt()
    } else {
        f64::NAN
    }
}

/// Link and decoder counters of the run.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct SimPackets {
    /// Bytes out of the bridge's UART.
    pub bytes: u64,
    /// Frames decoded.
    pub frames_accepted: u64,
    /// Frames rejected.
    pub frames_rejected: u64,
    /// CRC errors.
    pub crc_errors: u64,
    /// Packets lost per sequence numbers.
    pub lost: u64,
    /// Data packets per sensor.
    pub per_sensor: BTreeMap<u8, u64>,
    /// Bytes the bridge's FIFO dropped.
    pub bridge_overflow_bytes: u64,
    /// Pipeline counters.
    pub pipeline: PipelineCounters,
}

/// What a simulation run reports (`--json` prints exactly this).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct SimSummary {
    /// Motion name.
    pub motion: String,
    /// Seed.
    pub seed: u64,
    /// Filter name.
    pub filter: &'static str,
    /// Simulated seconds.
    pub duration_s: f64,
    /// Sensors the configuration carries a calibration for (`--calibrated`: all of them);
    /// the others run on datasheet values.
    pub calibrated_sensors: Vec<u8>,
    /// Perfect sensors (`--ideal-sensors`).
    pub ideal_sensors: bool,
    /// Per segment.
    pub segments: Vec<SegmentAccuracy>,
    /// The worn whole-body motions: the recorded body scored (`null` on jigs and single boards).
    pub body: Option<super::body_score::BodySummary>,
    /// Counters.
    pub packets: SimPackets,
    /// The recording.
    pub out: String,
}

impl Score {
    /// One estimate's error angle, degrees, and whether the true limb was near vertical.
    pub(super) fn add(&mut self, d: f64, vertical: bool) {
        self.sq += d * d;
        self.max = self.max.max(d);
        self.n += 1;
        if vertical {
            self.vertical_sq += d * d;
            self.vertical_n += 1;
        }
    }

    /// One estimate's board-orientation error angle, degrees.
    pub(super) fn add_orientation(&mut self, d: f64) {
        self.orientation_sq += d * d;
        self.orientation_n += 1;
    }
}

impl SimSummary {
    /// The table `tier2 simulate` prints, with an optional note under its title line.
    pub fn table(&self, note: Option<&str>) -> String {
        let mut t = String::new();
        writeln!(
            t,
            "{} s of `{}` (seed {}), filter `{}`, recorded to {}",
            self.duration_s, self.motion, self.seed, self.filter, self.out
        )
        .ok();
        if let Some(note) = note {
            writeln!(t, "{note}").ok();
        }
        writeln!(
            t,
            "{:<3} {:<16} {:>8} {:>9} {:>9}   {:>8} {:>6} {:>6} {:>7}",
            "id", "segment", "samples", "rms (°)", "max (°)", "vert. n", "rms", "other", "orient."
        )
        .ok();
        for seg in &self.segments {
            let angle = |v: f64| {
                if v.is_finite() {
                    format!("{v:>6.2}")
                } else {
                    format!("{:>6}", "-")
                }
            };
            let vertical = format!(
                "{:>8} {} {}",
                seg.vertical_samples,
                angle(seg.vertical_rms_deg),
                angle(seg.other_rms_deg)
            );
            writeln!(
                t,
                "{:<3} {:<16} {:>8} {:>9.2} {:>9.2}   {vertical}  {}",
                seg.sensor,
                seg.segment,
                seg.samples,
                seg.rms_deg,
                seg.max_deg,
                angle(seg.orientation_rms_deg)
            )
            .ok();
        }
        writeln!(
            t,
            "vert.: estimates while the true limb was within 15° of straight up or down, rms over \
             them and over the others; orient.: rms angle between estimated and true board \
             orientation"
        )
        .ok();
        let p = &self.packets;
        writeln!(t,
            "link: {} bytes, {} frames decoded, {} rejected ({} CRC), {} lost, bridge overflow {} B",
            p.bytes,
            p.frames_accepted,
            p.frames_rejected,
            p.crc_errors,
            p.lost,
            p.bridge_overflow_bytes
        ).ok();
        if let Some(b) = &self.body {
            t.push_str(&b.table());
        }
        t
    }
}
