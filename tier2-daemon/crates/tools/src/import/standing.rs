//! The standing start of a recording, found from the data: the first window in which every
//! sensor is quiet. Its mean orientations are the static calibration pose (segments' long axes
//! along the vertical, as in any standing calibration, e.g. Roetenberg et al., Xsens MVN, 2009).

use std::ops::Range;

use nalgebra::Vector3;

/// Window length, s: long enough to average the accelerometers' noise, short enough to fit in
/// the ~1 s quiet start of a walking trial.
pub const WINDOW_S: f64 = 0.5;
/// Largest mean angular rate of a sensor in a quiet window, rad/s (≈ 20°/s: standing sway
/// and breathing stay below it, a step does not).
pub const QUIET_RATE: f64 = 0.35;
/// Largest mean deviation of the specific force's norm from g in a quiet window, m/s².
pub const QUIET_ACCEL: f64 = 1.0;
const G: f64 = 9.80665;

/// One sensor's gyro (rad/s) and accelerometer (m/s²) samples.
pub type Motion<'a> = (&'a [Vector3<f64>], &'a [Vector3<f64>]);

/// Where the standing window is and whether it met the thresholds.
#[derive(Debug, Clone, PartialEq)]
pub struct Standing {
    /// Sample range.
    pub range: Range<usize>,
    /// True when every sensor was quiet in it; false when the recording has no such window
    /// and the quietest one was taken.
    pub quiet: bool,
    /// The largest mean rate of any sensor in it, rad/s.
    pub worst_rate: f64,
}

/// Find the standing window in `sensors` (gyro rad/s, accelerometer m/s², one pair of slices
/// per sensor, equal lengths) sampled every `period` s, stepping by a fifth of a window.
pub fn find_standing(sensors: &[Motion<'_>], period: f64) -> Standing {
    let n = sensors.iter().map(|s| s.0.len()).min().unwrap_or(0);
    let len = ((WINDOW_S / period).round() as usize).clamp(1, n.max(1));
    let step = (len / 5).max(1);
    let mut best: Option<Standing> = None;
    let mut start = 0;
    while start + len <= n {
        let r = start..start + len;
        let mut worst_rate = 0.0f64;
        let mut worst_acc = 0.0f64;
        for (gyro, acc) in sensors {
            let rate = gyro[r.clone()].iter().map(|w| w.norm()).sum::<f64>() / len as f64;
            let dev = acc[r.clone()]
                .iter()
                .map(|a| (a.norm() - G).abs())
                .sum::<f64>()
                / len as f64;
            worst_rate = worst_rate.max(rate);
            worst_acc = worst_acc.max(dev);
        }
        if worst_rate < QUIET_RATE && worst_acc < QUIET_ACCEL {
            return Standing {
                range: r,
                quiet: true,
                worst_rate,
            };
        }
        if best.as_ref().is_none_or(|b| worst_rate < b.worst_rate) {
            best = Some(Standing {
                range: r,
                quiet: false,
                worst_rate,
            });
        }
        start += step;
    }
    best.unwrap_or(Standing {
        range: 0..n,
        quiet: false,
        worst_rate: f64::NAN,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_quiet_window_or_the_quietest() {
        let g = Vector3::new(0.0, 0.0, G);
        let acc = vec![g; 400];
        // Moving for 0.6 s, then still.
        let gyro: Vec<Vector3<f64>> = (0..400)
            .map(|i| Vector3::new(if i < 120 { 1.0 } else { 0.01 }, 0.0, 0.0))
            .collect();
        let s = find_standing(&[(&gyro, &acc)], 0.005);
        // The first window whose mean rate is below the threshold: 0.1 s steps from 0, and
        // the one from 100 holds 20 moving samples (mean 0.21 rad/s).
        assert!(s.quiet && s.range.start == 100, "{s:?}");
        assert_eq!(s.range.len(), 100);
        // Never still: the quietest window, flagged.
        let moving: Vec<Vector3<f64>> = (0..400)
            .map(|i| Vector3::new(if i > 300 { 0.5 } else { 1.0 }, 0.0, 0.0))
            .collect();
        let s = find_standing(&[(&moving, &acc)], 0.005);
        assert!(!s.quiet && s.range.start >= 300, "{s:?}");
    }
}
