//! Wearers of different proportions: a [`Skeleton`] from a stature, with each segment's
//! fraction of stature drawn per seed around the anthropometric means.
//!
//! Means are Winter's (the table in `frames::anthropometry`, shared with the estimator's
//! figure; widths as the default [`Skeleton`]'s). The spread is an assumption: 4 % coefficient of variation per segment
//! fraction, independent, clamped at ±2 SD — the order of the variation of segment-length
//! ratios in adult samples (the table gives means only).

use crate::rng::{self, Rng};
use crate::skeleton::Skeleton;

pub use frames::anthropometry::{Proportions, WINTER};

/// Coefficient of variation of each fraction (assumption, module docs).
pub const FRACTION_CV: f64 = 0.04;

/// A wearer: stature and proportions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wearer {
    /// Stature, m.
    pub height_m: f64,
    /// Segment fractions of stature.
    pub proportions: Proportions,
}

impl Wearer {
    /// A wearer of Winter's mean proportions.
    pub fn mean(height_m: f64) -> Wearer {
        Wearer {
            height_m,
            proportions: WINTER,
        }
    }

    /// A wearer of `height_m` whose fractions are drawn from `seed` (the same seed gives the
    /// same person at any height).
    pub fn drawn(seed: u64, height_m: f64) -> Wearer {
        let mut r = Rng::new(rng::derive(seed, 0x3EA7E7));
        let mut f = |mean: f64| mean * (1.0 + r.normal_clamped(FRACTION_CV, 2.0 * FRACTION_CV));
        let w = WINTER;
        Wearer {
            height_m,
            proportions: Proportions {
                torso: f(w.torso),
                upper_arm: f(w.upper_arm),
                forearm: f(w.forearm),
                thigh: f(w.thigh),
                shin: f(w.shin),
                shoulder_width: f(w.shoulder_width),
                hip_width: f(w.hip_width),
                ankle_height: f(w.ankle_height),
            },
        }
    }

    /// The skeleton: segment lengths = fractions × stature; boards on the surface as in the
    /// default skeleton, scaled with stature.
    pub fn skeleton(&self) -> Skeleton {
        let (h, p) = (self.height_m, &self.proportions);
        let scale = h / 1.75;
        let d = Skeleton::default();
        Skeleton {
            torso_length: p.torso * h,
            upper_arm_length: p.upper_arm * h,
            forearm_length: p.forearm * h,
            thigh_length: p.thigh * h,
            shin_length: p.shin * h,
            shoulder_width: p.shoulder_width * h,
            hip_width: p.hip_width * h,
            pelvis_height: (p.thigh + p.shin + p.ankle_height) * h,
            surface_offset: [
                d.surface_offset[0] * scale,
                d.surface_offset[1] * scale,
                d.surface_offset[2] * scale,
            ],
        }
    }

    /// Height of the ankle joint above the sole, m.
    pub fn ankle_height(&self) -> f64 {
        self.proportions.ankle_height * self.height_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_wearer_is_near_the_default_skeleton() {
        let s = Wearer::mean(1.75).skeleton();
        let d = Skeleton::default();
        for (a, b) in [
            (s.torso_length, d.torso_length),
            (s.upper_arm_length, d.upper_arm_length),
            (s.forearm_length, d.forearm_length),
            (s.thigh_length, d.thigh_length),
            (s.shin_length, d.shin_length),
            (s.shoulder_width, d.shoulder_width),
            (s.hip_width, d.hip_width),
        ] {
            assert!((a - b).abs() < 0.01, "{a} vs {b}");
        }
    }

    #[test]
    fn drawn_wearers_differ_within_the_spread() {
        let a = Wearer::drawn(1, 1.75);
        let b = Wearer::drawn(2, 1.75);
        assert_ne!(a, b);
        assert_eq!(a, Wearer::drawn(1, 1.75));
        let r = a.proportions.thigh / WINTER.thigh;
        assert!((r - 1.0).abs() <= 2.0 * FRACTION_CV + 1e-12);
        // Stature scales every length.
        let tall = Wearer::drawn(1, 1.95).skeleton();
        let s = a.skeleton();
        assert!((tall.thigh_length / s.thigh_length - 1.95 / 1.75).abs() < 1e-12);
    }
}
