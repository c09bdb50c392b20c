//! The accelerometer's board-fixed offset learnt against the compass' tilt (the garment: an
//! ADXL345 with datasheet calibration, an HMC6343 with factory-calibrated tilt).
//!
//! Why not take the compass' tilt as the inclination reference itself: under sustained segment
//! acceleration (a thigh or shin in walking) it is a poor one. It is a *direction* (pitch and
//! roll: the specific force normalised), and the mean of a normalised vector is not the
//! direction of the mean when the force's magnitude varies with its direction, as it does in
//! every step (heel strike pushes up while the leg swings forward); measured on `tier2
//! simulate --motion walk --ideal-sensors`, seed 1, the accelerometer normalised in the same
//! low-pass leaves the thigh's inclination 6.0° off against 1.4° unnormalised. It is also up to
//! one compass period (100 ms) old and sampled at 10 Hz. The accelerometer is neither, but its
//! 0 g offsets (40 mg, ≈ 2.3°, 1σ per axis, ADXL345 datasheet) tilt it. So the accelerometer is
//! the reference, with its offset removed, and the offset is learnt from the compass only at
//! quasi-static moments (gyro and accelerometer steady over the whole compass period), where the
//! compass' direction, however old, is the accelerometer's to within its own accuracy.
//!
//! Only the offset's component perpendicular to the compass' up is observed in one pose (the
//! component along it changes the magnitude, not the tilt, and is confounded with the scale
//! factor); each update moves the estimate in that plane only, so poses held over time fill in
//! the whole vector.

// Index loops over the 3-vectors read like the maths they implement.
#![allow(clippy::needless_range_loop)]

use super::vecmath::{dot, Vec3};

/// Offsets larger than this are no accelerometer error, m/s² (0.2 g, five times the datasheet's
/// 1σ 0 g offset): the estimate is clipped to it.
const MAX_OFFSET: f32 = 2.0;

/// Learnt offset and what one compass period has seen.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(super) struct AccelOffset {
    /// The offset, board axes, m/s².
    pub(super) offset: Vec3,
    /// Σ a·dt, Σ dt over the current compass period.
    sum: Vec3,
    time: f32,
    /// Whether the period so far has been quasi-static.
    still: bool,
    /// Quasi-static readings used (for the start-up gain 1/n).
    count: u32,
    started: bool,
}

impl AccelOffset {
    /// One accelerometer sample (raw, m/s²), time `dt`; `still`: gyro and accelerometer close
    /// to their low-pass values (the rest detector's thresholds; not its limit on the low-passed
    /// rate, which an unlearnt gyro bias of the garment's LPR530ALs, 3 °/s 1σ, would fail).
    pub(super) fn feed(&mut self, accel: Vec3, still: bool, dt: f32) {
        if !self.started {
            self.started = true;
            self.still = true;
        }
        self.still &= still;
        for j in 0..3 {
            self.sum[j] += accel[j] * dt;
        }
        self.time += dt;
    }

    /// A compass reading's up direction (unit, board axes) closes the period; if it was
    /// quasi-static, move the offset towards the mean accelerometer's departure from it with
    /// gain `k`, or 1/n while that is larger (the mean of the first n, as the heading starts).
    pub(super) fn compass_up(&mut self, up: Vec3, k: f32) {
        if self.still && self.time > 0.0 {
            self.count = self.count.saturating_add(1);
            let k = k.max(1.0 / self.count as f32);
            let inv = 1.0 / self.time;
            let a = [
                self.sum[0] * inv - self.offset[0],
                self.sum[1] * inv - self.offset[1],
                self.sum[2] * inv - self.offset[2],
            ];
            // The corrected force's component perpendicular to the compass' up.
            let along = dot(a, up);
            for j in 0..3 {
                let r = a[j] - along * up[j];
                self.offset[j] = (self.offset[j] + k * r).clamp(-MAX_OFFSET, MAX_OFFSET);
            }
        }
        self.sum = [0.0; 3];
        self.time = 0.0;
        self.still = true;
    }

    /// `accel` with the offset removed.
    pub(super) fn correct(&self, accel: Vec3) -> Vec3 {
        [
            accel[0] - self.offset[0],
            accel[1] - self.offset[1],
            accel[2] - self.offset[2],
        ]
    }
}
