//! The body calibration a wearer performs, scripted: an N-pose (standing straight, arms
//! hanging), a T-pose, then the functional step — a bow, arm movements with elbow flexion, and a
//! swing of each leg with knee bends — so a calibration can find each board's rotation to its
//! segment from gravity and the hinge axes from the gyros (Seel et al., "IMU-based joint angle
//! measurement for gait analysis", Sensors 14, 2014: the limbs must move in varied directions
//! for both of a hinge's axes to be identifiable, so the proximal segment moves too).
//!
//! Times below are after [`SETTLE_S`] of standing in the N-pose first, which lets the
//! orientation filters converge (their compass correction has a 5 s time constant) before the
//! pose is used.
//!
//! | window (s, after the settle) | what |
//! |---|---|
//! | 0–4 | N-pose |
//! | 4–6, 6–9, 9–11 | arms up sideways, T-pose held, down |
//! | 11–15 | a bow: the torso bends 40° forward and back |
//! | 15–25 | both arms: shoulders swing (flexion, abduction, twist), elbows bend 0–92° |
//! | 25–33, 33–41 | left, then right leg: the hip swings and turns, the knee bends 0–57° (standing on the other) |
//! | 41–45 | N-pose |

use crate::skeleton::{Pose, Skeleton};
use crate::truth::Ang;
use crate::wearer::Wearer;

const DEG: f64 = core::f64::consts::PI / 180.0;

/// The scripted calibration (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyCalibrationPoses {
    /// The wearer's skeleton.
    pub skeleton: Skeleton,
    /// Facing, clockwise from north, rad (default 25°).
    pub heading: f64,
}

impl Default for BodyCalibrationPoses {
    fn default() -> Self {
        BodyCalibrationPoses::for_wearer(&Wearer::mean(1.75))
    }
}

/// Where each part of the calibration is, s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrationWindows {
    /// Still in the N-pose.
    pub npose: (f64, f64),
    /// Still in the T-pose.
    pub tpose: (f64, f64),
    /// The bow.
    pub bow: (f64, f64),
    /// Arm movements.
    pub arms: (f64, f64),
    /// Left leg, then right leg movements.
    pub legs: [(f64, f64); 2],
}

/// Standing in the N-pose before the script, s.
pub const SETTLE_S: f64 = 8.0;

/// The windows of [`BodyCalibrationPoses`], from its start (the still ones shrunk by 0.5 s at
/// each end).
pub const WINDOWS: CalibrationWindows = CalibrationWindows {
    npose: (SETTLE_S + 0.5, SETTLE_S + 3.5),
    tpose: (SETTLE_S + 6.5, SETTLE_S + 8.5),
    bow: (SETTLE_S + 11.0, SETTLE_S + 15.0),
    arms: (SETTLE_S + 15.0, SETTLE_S + 25.0),
    legs: [
        (SETTLE_S + 25.0, SETTLE_S + 33.0),
        (SETTLE_S + 33.0, SETTLE_S + 41.0),
    ],
};

impl BodyCalibrationPoses {
    /// The calibration for a wearer.
    pub fn for_wearer(w: &Wearer) -> BodyCalibrationPoses {
        BodyCalibrationPoses {
            skeleton: w.skeleton(),
            heading: 25.0 * DEG,
        }
    }

    /// The pose at `t`.
    pub fn pose(&self, t: f64) -> Pose {
        let t = t - SETTLE_S;
        let mut p = self.skeleton.standing(self.heading);
        let inf = f64::INFINITY;
        let window = |a: f64, b: f64| {
            Ang::min_jerk(t, a, a + 1.0, 0.0, 1.0).plus(Ang::min_jerk(t, b - 1.0, b, 0.0, -1.0))
        };
        let t_pose = Ang::keyframes(
            t,
            &[
                (0.0, 3.0),
                (4.0, 3.0),
                (6.0, 90.0),
                (9.0, 90.0),
                (11.0, 3.0),
            ],
            inf,
        )
        .deg();
        p.lean = Ang::keyframes(
            t,
            &[(0.0, 0.0), (11.0, 0.0), (13.0, 40.0), (15.0, 0.0)],
            inf,
        )
        .deg();
        let arms = window(15.0, 25.0);
        for (k, arm) in [&mut p.left_arm, &mut p.right_arm].into_iter().enumerate() {
            let ph = k as f64 * 1.3;
            arm.abduction = t_pose.plus(Ang::sine(t, 0.3, 0.45, ph, 0.3).times(arms));
            arm.flexion = Ang::sine(t, 0.5, 0.3, ph, 0.0).times(arms);
            arm.twist = Ang::sine(t, 0.3, 0.25, ph, 0.0).times(arms);
            arm.distal_flexion =
                Ang::sine(t, 0.8, 0.55, -0.5 * core::f64::consts::PI, 0.8).times(arms);
        }
        for (k, leg) in [&mut p.left_leg, &mut p.right_leg].into_iter().enumerate() {
            let (a, b) = WINDOWS.legs[k];
            let e = window(a - SETTLE_S, b - SETTLE_S);
            // The hip turning about the thigh too: with flexion alone the thigh would turn
            // about the knee's own axis, which leaves that axis unidentifiable in the thigh.
            leg.flexion = Ang::sine(t, 0.4, 0.4, 0.0, 0.1).times(e);
            leg.abduction = Ang::sine(t, 0.25, 0.55, 0.0, 0.25).times(e);
            leg.twist = Ang::sine(t, 0.3, 0.3, 0.7, 0.0).times(e);
            leg.distal_flexion =
                Ang::sine(t, 0.5, 0.65, -0.5 * core::f64::consts::PI, 0.5).times(e);
        }
        p
    }
}

crate::motions::skeletal_motion!(BodyCalibrationPoses, |_| SETTLE_S + 45.0);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::truth::Motion;

    #[test]
    fn poses_are_still_where_the_windows_say() {
        let m = BodyCalibrationPoses::default();
        for (a, b) in [WINDOWS.npose, WINDOWS.tpose, (0.0, SETTLE_S), (49.5, 52.5)] {
            for k in 0..20 {
                let t = a + (b - a) * k as f64 / 19.0;
                for s in 0..9 {
                    assert!(m.body(s, t).omega.norm() < 1e-12, "t={t} body {s}");
                }
            }
        }
        // N-pose: limbs hang (x down), the torso stands (x up).
        let t = WINDOWS.npose.0;
        assert!(m.body(0, t).rotation.col(0).z > 0.999);
        for s in 1..9 {
            assert!(m.body(s, t).rotation.col(0).z < -0.99, "{s}");
        }
        // T-pose: upper arms horizontal.
        assert!(m.body(1, WINDOWS.tpose.0).rotation.col(0).z.abs() < 1e-9);
        // The functional step moves what it should.
        let (arms, legs) = (WINDOWS.arms.0 + 5.0, WINDOWS.legs[0].0 + 4.0);
        assert!(m.body(2, arms).omega.norm() > 0.1 && m.body(6, legs).omega.norm() > 0.1);
    }
}
