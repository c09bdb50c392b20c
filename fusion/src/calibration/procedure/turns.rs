//! The board turning between two consecutive still stretches, for the gyro sensitivity fit
//! (after Tedaldi et al., ICRA 2014; thesis sec. 3.4.4 for the zero levels).

use alloc::vec::Vec;

use protocol::GyroCounts;

use super::still::mean3;
use super::{CalibrationSample, Stretch};
use crate::calibration::{AccelCalibration, GyroCalibration, GyroTurn, TurnSample};

/// How far inside each still stretch a turn starts and ends, in still windows. The stretch
/// finder lets the first samples of a move into a stretch (their spread is still under the
/// gyro threshold), and a turn that missed them would be short of its rotation; inside the
/// stretch the board is still, so the extra samples add only rate noise.
pub const TURN_MARGIN_WINDOWS: f64 = 0.5;

/// The margin of [`TURN_MARGIN_WINDOWS`] for a still window of `window` samples.
pub fn turn_margin(window: usize) -> usize {
    libm::round(TURN_MARGIN_WINDOWS * window as f64) as usize
}

/// Why the samples between two still stretches were not used as a turn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum TurnSkip {
    /// A gyro chip was flagged faulty (or the packet had no gyro counts).
    GyroFault,
    /// Packets are missing: the packet times, less one period per packet, moved between the
    /// two stretches.
    Gap,
    /// The stretches lie too close for a turn between their still parts.
    Overlap,
}

impl TurnSkip {
    /// A few words for a report.
    pub fn describe(self) -> &'static str {
        match self {
            TurnSkip::GyroFault => "a gyro fault",
            TurnSkip::Gap => "lost packets",
            TurnSkip::Overlap => "stretches too close",
        }
    }
}

/// A turn between two still stretches.
#[derive(Debug, Clone, PartialEq)]
pub struct DetectedTurn {
    /// Samples integrated, `[start, end)`.
    pub range: (usize, usize),
    /// Their gyro counts.
    pub samples: Vec<TurnSample>,
    /// Calibrated accelerometer mean of the still part before, g.
    pub before: [f64; 3],
    /// And after.
    pub after: [f64; 3],
    /// 4× zero levels for this turn: the mean of the two still parts' counts, which follows
    /// the bias random walk better than the whole recording's mean (thesis sec. 3.4.4).
    pub zero_4x: [f64; 4],
}

impl DetectedTurn {
    /// The turn for the fit. Its 1× zero levels follow its 4× ones: the datasheet level would
    /// leave the chip's whole bias in the samples a fast turn sends from 1×; on the simulated
    /// garment that put x's fitted scale 0.25 % high on average (27 boards), 0.15 % this way.
    pub fn gyro_turn(&self, dt_s: f64, cal: &GyroCalibration) -> GyroTurn<'_> {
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
pub fn find_turns(
    samples: &[CalibrationSample],
    stretches: &[Stretch],
    margin: usize,
    rate_hz: f64,
    accel: &AccelCalibration,
) -> (Vec<DetectedTurn>, Vec<TurnSkip>) {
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
            .map(|i| samples[i].t_s * rate_hz - i as f64)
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
        turns.push(DetectedTurn {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibration::procedure::still::still_stretches;
    use crate::calibration::procedure::still::tests::{sample, CRITERIA};

    /// Three still poses (gravity along z, then x, then y) with moves of 40 samples between,
    /// at 60 Hz; `drop` removes that sample (a lost packet: later times keep their place).
    fn three_poses(drop: Option<usize>) -> Vec<CalibrationSample> {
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
        let st = still_stretches(&s, &CRITERIA);
        assert_eq!(st.len(), 3, "{st:?}");
        assert_eq!(turn_margin(60), 30);
        let (turns, skipped) = find_turns(&s, &st, 30, 60.0, &accel);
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
        let (turns, skipped) = find_turns(&faulty, &st, 30, 60.0, &accel);
        assert_eq!(
            (turns.len(), skipped),
            (1, alloc::vec![TurnSkip::GyroFault])
        );
        assert_eq!(turns[0].range, t1.range);
        // One packet lost in the second move: the packet times step by a period there.
        let lost = three_poses(Some(300));
        let st = still_stretches(&lost, &CRITERIA);
        let (turns, skipped) = find_turns(&lost, &st, 30, 60.0, &accel);
        assert_eq!((turns.len(), skipped), (1, alloc::vec![TurnSkip::Gap]));
        assert_eq!(turns[0].range, t0.range);
    }
}
