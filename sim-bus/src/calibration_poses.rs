//! Still calibration poses (thesis sec. 3.4.2 and 5.4, method D): every board of the garment
//! laid on a jig and turned through the six axis extremes (level, upside down, nose up and
//! down, either side up) and twelve slanted poses, held still at each — the recording that
//! `tier2 calibrate` fits the ADXL345 sensitivities and offsets, the LPR530AL zero rates and
//! the compass misalignment from.
//!
//! Each of the nine bodies runs the same sequence of [`CALIBRATION_POSES_DEG`] with its heading
//! turned a further 40° per body (so the compasses see different headings) and its own place on
//! the jig, 0.3 m apart. A pose is held for [`CalibrationPoses::hold_s`], then the boards move to
//! the next over [`CalibrationPoses::move_s`] along minimum-jerk heading/pitch/roll paths (exact
//! angular velocity, as every motion here).
//!
//! ```
//! use sim_bus::calibration_poses::{CalibrationPoses, CALIBRATION_POSES_DEG};
//! use sim_bus::truth::Motion;
//!
//! let m = CalibrationPoses::default();
//! assert_eq!(m.body_count(), 9);
//! let (t0, t1) = m.hold(3); // nose down
//! let s = m.body(0, 0.5 * (t0 + t1));
//! assert!(s.omega.norm() == 0.0);
//! let f = s.specific_force_body();
//! assert!((f.x + 9.80665).abs() < 1e-9); // x (forward) points down: reads −g
//! assert_eq!(CALIBRATION_POSES_DEG.len(), 18);
//! ```

use crate::math::Vec3;
use crate::truth::{Ang, BodyState, Motion, Mount};

const DEG: f64 = core::f64::consts::PI / 180.0;

/// The poses, (heading, pitch, roll) in degrees (docs/frames.md): the six extremes of method B,
/// then twelve slanted poses of method C.
pub const CALIBRATION_POSES_DEG: [[f64; 3]; 18] = [
    [0.0, 0.0, 0.0],
    [0.0, 0.0, 180.0],
    [0.0, 90.0, 0.0],
    [0.0, -90.0, 0.0],
    [0.0, 0.0, 90.0],
    [0.0, 0.0, -90.0],
    [0.0, 30.0, 20.0],
    [17.0, -24.0, 90.0],
    [40.0, 45.0, -40.0],
    [57.0, -36.0, 30.0],
    [80.0, -30.0, 60.0],
    [97.0, 24.0, 130.0],
    [120.0, -50.0, -25.0],
    [137.0, 40.0, 45.0],
    [160.0, 20.0, 135.0],
    [177.0, -16.0, -155.0],
    [200.0, -35.0, -150.0],
    [217.0, 28.0, -80.0],
];

/// The calibration-pose script (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrationPoses {
    /// Hold per pose, s (default 3).
    pub hold_s: f64,
    /// Move between poses, s (default 1).
    pub move_s: f64,
    /// Extra heading per body, rad (default 40°).
    pub heading_step: f64,
    /// Bodies (boards on the jig), 1..=9 (default 9).
    pub bodies: usize,
}

impl Default for CalibrationPoses {
    fn default() -> Self {
        CalibrationPoses {
            hold_s: 3.0,
            move_s: 1.0,
            heading_step: 40.0 * DEG,
            bodies: 9,
        }
    }
}

impl CalibrationPoses {
    /// The still window of pose `i`, s: `(start, end)`.
    pub fn hold(&self, i: usize) -> (f64, f64) {
        let start = i as f64 * (self.hold_s + self.move_s);
        (start, start + self.hold_s)
    }

    fn angle(&self, t: f64, k: usize) -> Ang {
        let step = self.hold_s + self.move_s;
        let mut keys = [(0.0, 0.0); CALIBRATION_POSES_DEG.len()];
        for (i, p) in CALIBRATION_POSES_DEG.iter().enumerate() {
            keys[i] = (i as f64 * step, p[k]);
        }
        Ang::keyframes(t, &keys, self.move_s).deg()
    }
}

impl Motion for CalibrationPoses {
    fn body_count(&self) -> usize {
        self.bodies.clamp(1, 9)
    }
    fn body(&self, body: usize, t: f64) -> BodyState {
        let t = t.clamp(0.0, self.duration());
        let b = body.min(self.body_count() - 1);
        let h = self
            .angle(t, 0)
            .plus(Ang::constant(b as f64 * self.heading_step));
        // R(h, p, r) = Rz(π/2 − h) · Ry(−p) · Rx(r) (docs/frames.md).
        BodyState::at_rest(
            crate::math::Mat3::IDENTITY,
            Vec3::new(0.3 * b as f64, 0.0, 0.8),
        )
        .then_axis(
            Vec3::Z,
            h.scale(-1.0)
                .plus(Ang::constant(core::f64::consts::FRAC_PI_2)),
        )
        .then_axis(Vec3::Y, self.angle(t, 1).scale(-1.0))
        .then_axis(Vec3::X, self.angle(t, 2))
    }
    fn default_mount(&self, _body: usize) -> Mount {
        Mount::default()
    }
    fn duration(&self) -> f64 {
        CALIBRATION_POSES_DEG.len() as f64 * (self.hold_s + self.move_s) - self.move_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::truth::STANDARD_GRAVITY;

    #[test]
    fn holds_are_still_at_the_listed_attitudes() {
        let m = CalibrationPoses::default();
        for (i, p) in CALIBRATION_POSES_DEG.iter().enumerate() {
            let (t0, t1) = m.hold(i);
            for t in [t0 + 0.01, 0.5 * (t0 + t1), t1 - 0.01] {
                for b in [0, 8] {
                    let s = m.body(b, t);
                    assert_eq!(s.omega.norm(), 0.0, "pose {i} body {b} at {t}");
                    let f = s.specific_force_body();
                    assert!((f.norm() - STANDARD_GRAVITY).abs() < 1e-9);
                    // Gravity along the board's x is g·sin(pitch).
                    assert!((f.x - STANDARD_GRAVITY * (p[1] * DEG).sin()).abs() < 1e-9);
                }
            }
        }
        // Between holds the boards move.
        let (_, t1) = m.hold(0);
        assert!(m.body(0, t1 + 0.5 * m.move_s).omega.norm() > 0.1);
        assert!((m.duration() - 71.0).abs() < 1e-12);
    }
}
