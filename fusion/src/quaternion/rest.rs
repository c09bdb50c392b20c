//! Rest detection: gyro and accelerometer close to their low-pass values, and the field
//! direction unturned, for long enough (the at-rest bias measurement needs it).

// Index loops over the 3-vectors read like the maths they implement.
#![allow(clippy::needless_range_loop)]

use super::vecmath::{dot, Vec3};
use super::{QuaternionFilter, DEG};

impl QuaternionFilter {
    pub(super) fn rest_step(&mut self, gyro: Vec3, accel: Vec3, dt: f32) {
        let c = &self.config;
        let k = self.gains.rest;
        if !self.rest_started {
            self.rest_started = true;
            self.rest_gyro_lp = gyro;
            self.rest_acc_lp = accel;
        }
        let mut dg = 0.0;
        let mut da = 0.0;
        let mut glp = 0.0;
        for j in 0..3 {
            self.rest_gyro_lp[j] += k * (gyro[j] - self.rest_gyro_lp[j]);
            self.rest_acc_lp[j] += k * (accel[j] - self.rest_acc_lp[j]);
            dg += (gyro[j] - self.rest_gyro_lp[j]) * (gyro[j] - self.rest_gyro_lp[j]);
            da += (accel[j] - self.rest_acc_lp[j]) * (accel[j] - self.rest_acc_lp[j]);
            glp += self.rest_gyro_lp[j] * self.rest_gyro_lp[j];
        }
        let thg = c.rest_th_gyro_dps * DEG;
        let bmax = c.bias_max_dps * DEG;
        let steady = dg < thg * thg && da < c.rest_th_acc * c.rest_th_acc;
        self.rest_steady = steady;
        let still = steady && glp < bmax * bmax;
        if still && self.rest_time == 0.0 {
            self.rest_field_anchor = self.rest_field_lp;
        }
        let (f, a) = (self.rest_field_lp, self.rest_field_anchor);
        // cos ∠(f, a) ≥ cos th, squared to avoid the root (th < 90°, so the dot must be > 0).
        let fa = dot(f, a);
        let cth = self.gains.rest_field_cos;
        let field_still =
            !self.rest_field_valid || (fa > 0.0 && fa * fa >= cth * cth * dot(f, f) * dot(a, a));
        if still && field_still {
            self.rest_time += dt;
            self.rest = self.rest_time >= c.rest_min_time;
        } else {
            self.rest_time = 0.0;
            self.rest = false;
        }
    }

    /// Low-pass the field direction (unit, board axes) for the rest detector.
    pub(super) fn rest_field_step(&mut self, dir: Vec3, k: f32) {
        if !self.rest_field_valid {
            self.rest_field_valid = true;
            self.rest_field_lp = dir;
            self.rest_field_anchor = dir;
            return;
        }
        for j in 0..3 {
            self.rest_field_lp[j] += k * (dir[j] - self.rest_field_lp[j]);
        }
    }
}
