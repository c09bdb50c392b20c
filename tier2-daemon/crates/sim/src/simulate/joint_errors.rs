//! The five ISB joint angles the simulated bodies are scored on (`fusion::body::JointAngles`),
//! their squared errors against truth summed one pose at a time ([`Sums`]) and the rms errors
//! that makes ([`JointAngleErrors`]): the row every body score carries, `--body`'s stages and
//! the default job's body alike.

use fusion::body::JointAngles;
use serde::Serialize;

/// RMS joint-angle errors against truth, degrees. Serialised flat into the score that holds it
/// (`#[serde(flatten)]`): its keys sit beside that score's own.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct JointAngleErrors {
    /// Knee flexion, both knees.
    pub knee_flexion_deg: f64,
    /// Hip flexion, both hips.
    pub hip_flexion_deg: f64,
    /// Elbow flexion, both elbows.
    pub elbow_flexion_deg: f64,
    /// Shoulder elevation, both shoulders.
    pub shoulder_elevation_deg: f64,
    /// Torso inclination.
    pub torso_inclination_deg: f64,
}

/// Squared joint-angle errors, in [`JointAngleErrors`]' order, and the poses summed.
#[derive(Default, Clone, Copy)]
pub(super) struct Sums {
    sq: [f64; 5],
    n: u64,
}

impl Sums {
    /// One pose: the estimated angles against the true; left and right count half each.
    pub(super) fn add(&mut self, est: &JointAngles, truth: &JointAngles) {
        let d = |a: f32, b: f32| f64::from((a - b).to_degrees()).powi(2);
        for k in 0..2 {
            self.sq[0] += d(est.knees[k].flexion, truth.knees[k].flexion) / 2.0;
            self.sq[1] += d(est.hips[k].flexion, truth.hips[k].flexion) / 2.0;
            self.sq[2] += d(est.elbows[k].flexion, truth.elbows[k].flexion) / 2.0;
            self.sq[3] += d(est.shoulders[k].elevation, truth.shoulders[k].elevation) / 2.0;
        }
        self.sq[4] += d(est.torso_inclination, truth.torso_inclination);
        self.n += 1;
    }

    /// The rms errors over the poses summed (zeros if none were).
    pub(super) fn errors(&self) -> JointAngleErrors {
        let rms = |k: usize| (self.sq[k] / self.n.max(1) as f64).sqrt();
        JointAngleErrors {
            knee_flexion_deg: rms(0),
            hip_flexion_deg: rms(1),
            elbow_flexion_deg: rms(2),
            shoulder_elevation_deg: rms(3),
            torso_inclination_deg: rms(4),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each angle lands in its own field; left and right share it; rms over the poses.
    #[test]
    fn errors_are_rms_per_angle_over_sides_and_poses() {
        let truth = JointAngles::default();
        let mut est = JointAngles::default();
        est.knees[0].flexion = 3f32.to_radians();
        est.knees[1].flexion = -3f32.to_radians();
        est.hips[0].flexion = 4f32.to_radians();
        est.elbows[1].flexion = 2f32.to_radians();
        est.shoulders[0].elevation = 6f32.to_radians();
        est.shoulders[1].elevation = 6f32.to_radians();
        est.torso_inclination = 5f32.to_radians();
        let mut s = Sums::default();
        s.add(&est, &truth);
        s.add(&truth, &truth);
        let e = s.errors();
        let close = |got: f64, want: f64| (got - want).abs() < 1e-4;
        // Mean square over the two poses: (3² + 3²)/2 / 2 for the knees, 4²/2 / 2 for a hip.
        assert!(close(e.knee_flexion_deg, (4.5f64).sqrt()), "{e:?}");
        assert!(close(e.hip_flexion_deg, 2.0), "{e:?}");
        assert!(close(e.elbow_flexion_deg, 1.0), "{e:?}");
        assert!(close(e.shoulder_elevation_deg, (18f64).sqrt()), "{e:?}");
        assert!(close(e.torso_inclination_deg, (12.5f64).sqrt()), "{e:?}");
        assert_eq!(Sums::default().errors().knee_flexion_deg, 0.0);
    }
}
