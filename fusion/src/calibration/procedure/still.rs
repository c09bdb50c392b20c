//! Still stretches (thesis sec. 3.4, 5.4: the board held in one pose): samples whose centred
//! window has every 4× gyro output's standard deviation at most `gyro_sd` counts (≈1 °/s per
//! count) and every accelerometer axis's at most `accel_sd` counts (≈4 mg per count), with no
//! fault flag or saturated axis in it. A run of such samples at least one window long is one
//! pose.

use alloc::vec;
use alloc::vec::Vec;

use super::CalibrationSample;

/// A still stretch: sample index range.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Stretch {
    /// First sample.
    pub start: usize,
    /// One past the last.
    pub end: usize,
}

/// What counts as still.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StillCriteria {
    /// Window, samples (at least 3 are used).
    pub window: usize,
    /// Largest 4× gyro standard deviation in a window, counts.
    pub gyro_sd: f64,
    /// Largest accelerometer standard deviation in a window, counts.
    pub accel_sd: f64,
}

impl StillCriteria {
    /// A window of `window_s` seconds at `rate_hz` (rounded, at least 3 samples).
    pub fn new(window_s: f64, rate_hz: f64, gyro_sd: f64, accel_sd: f64) -> StillCriteria {
        StillCriteria {
            window: libm::round(window_s * rate_hz).max(3.0) as usize,
            gyro_sd,
            accel_sd,
        }
    }
}

/// Running sums for windowed standard deviations.
struct Prefix {
    sum: Vec<[f64; 7]>,
    sq: Vec<[f64; 7]>,
    bad: Vec<usize>,
}

impl Prefix {
    fn new(samples: &[CalibrationSample]) -> Prefix {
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
            *o = libm::sqrt(v.max(0.0));
        }
        Some(out)
    }
}

/// The still stretches of `samples` (see the module docs), in order.
pub fn still_stretches(samples: &[CalibrationSample], criteria: &StillCriteria) -> Vec<Stretch> {
    let n = samples.len();
    let w = criteria.window.max(3);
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
            *s = sd[..3].iter().all(|v| *v <= criteria.accel_sd)
                && sd[3..].iter().all(|v| *v <= criteria.gyro_sd);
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

/// Mean of 3-vectors (zero for none).
pub(crate) fn mean3(v: &[[f64; 3]]) -> [f64; 3] {
    let mut s = [0.0; 3];
    for x in v {
        for k in 0..3 {
            s[k] += x[k];
        }
    }
    s.map(|x| x / v.len().max(1) as f64)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use protocol::{GyroCounts, Saturation};

    pub(crate) fn sample(t: f64, a: [f64; 3], g: u16) -> CalibrationSample {
        CalibrationSample {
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

    pub(crate) const CRITERIA: StillCriteria = StillCriteria {
        window: 60,
        gyro_sd: 1.5,
        accel_sd: 3.0,
    };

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
        let st = still_stretches(&s, &CRITERIA);
        assert_eq!(st.len(), 3, "{st:?}");
        assert_eq!(st[0].start, 0);
        assert!(st[0].end <= 101 && st[0].end >= 95, "{st:?}");
        assert!(st[1].start >= 139 && st[1].end <= 200 && st[2].start > 200);
        assert_eq!(st[2].end, 330);
        assert!(still_stretches(&s[..10], &CRITERIA).is_empty());
        // A window of 1 s at 60 Hz.
        assert_eq!(StillCriteria::new(1.0, 60.0, 1.5, 3.0), CRITERIA);
        assert_eq!(StillCriteria::new(0.01, 60.0, 1.5, 3.0).window, 3);
    }
}
