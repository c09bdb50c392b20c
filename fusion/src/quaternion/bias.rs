//! The gyro bias Kalman filter (three states, board axes): measurements at rest (the low-passed
//! gyro), in motion (the inclination correction rate) and from the heading corrections, each
//! with its model run through the same low-pass filter as the measurement.

// Index loops over the 3-vectors and 3×3 matrices read like the maths they implement.
#![allow(clippy::needless_range_loop)]

use super::vecmath::{dot, inv3, mat3_mul, mat3_vec, Quat, Vec3};
use super::{QuaternionFilter, DEG};

/// Accumulated bias measurements of one update period.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(super) struct BiasAccumulator {
    /// Time accumulated, s.
    pub(super) time: f32,
    /// Motion: Σ C (rows 0 and 1 of board → E'), Σ z (= −correction rate, E' x and y), count.
    pub(super) c: [Vec3; 2],
    pub(super) z: [f32; 2],
    /// Σ |ω| over the motion samples, rad/s.
    pub(super) rate: f32,
    pub(super) motion_n: u32,
    /// Rest: Σ low-pass gyro, count.
    pub(super) gyro: Vec3,
    pub(super) rest_n: u32,
    /// Heading: Σ low-passed vertical row of board → E', Σ z (as for `z`), Σ |ω|, count.
    pub(super) c3: Vec3,
    pub(super) z3: f32,
    pub(super) head_rate: f32,
    pub(super) head_n: u32,
}

impl QuaternionFilter {
    /// Low-pass the rows x and y of the rotation board → E' (the bias measurement model).
    pub(super) fn model_step(&mut self, q: Quat, k: f32) {
        let (w, x, y, z) = (q[0], q[1], q[2], q[3]);
        let rows = [
            [
                1.0 - 2.0 * (y * y + z * z),
                2.0 * (x * y - w * z),
                2.0 * (x * z + w * y),
            ],
            [
                2.0 * (x * y + w * z),
                1.0 - 2.0 * (x * x + z * z),
                2.0 * (y * z - w * x),
            ],
        ];
        // The bias the gyro was corrected with, as the drift it removes: R·b̂ (rows x, y).
        let cb = [dot(rows[0], self.bias), dot(rows[1], self.bias)];
        if !self.c_started {
            self.c_started = true;
            self.c_lp = [rows, rows];
            self.cb_lp = [cb, cb];
            return;
        }
        for i in 0..2 {
            for j in 0..3 {
                self.c_lp[0][i][j] += k * (rows[i][j] - self.c_lp[0][i][j]);
                self.c_lp[1][i][j] += k * (self.c_lp[0][i][j] - self.c_lp[1][i][j]);
            }
            self.cb_lp[0][i] += k * (cb[i] - self.cb_lp[0][i]);
            self.cb_lp[1][i] += k * (self.cb_lp[0][i] - self.cb_lp[1][i]);
        }
    }

    /// Collect this sample's bias measurement; apply the period's when it is complete.
    /// `correction`: the inclination correction (rad, E' x and y) and the time it covers, s.
    pub(super) fn bias_collect(
        &mut self,
        correction: Option<([f32; 2], f32)>,
        gyro: Vec3,
        dt: f32,
    ) {
        let acc = &mut self.acc_bias;
        acc.time += dt;
        if self.rest && self.config.rest_bias {
            for j in 0..3 {
                acc.gyro[j] += self.rest_gyro_lp[j];
            }
            acc.rest_n += 1;
        } else if let (Some((r, span)), true) = (
            correction,
            // The low-pass filters' start-up transient is no drift measurement either.
            self.config.motion_bias && self.run_time > self.config.tau_acc,
        ) {
            // The correction rate is the low-passed drift −R e: model it with R through the same
            // low-pass filter, so measurement and model share the filter's delay.
            let c = &self.c_lp[1];
            for j in 0..3 {
                acc.c[0][j] += c[0][j];
                acc.c[1][j] += c[1][j];
            }
            // A residual bias e = b − b̂ turns I at −R e, which the low-pass filter delays: the
            // correction rate is −LP(R b) + LP(R b̂). So z = −rate + LP(R b̂) measures LP(R)·b,
            // consistent however b̂ changed within the filter's memory.
            acc.z[0] += self.cb_lp[1][0] - r[0] / span;
            acc.z[1] += self.cb_lp[1][1] - r[1] / span;
            acc.rate += libm::sqrtf(dot(gyro, gyro));
            acc.motion_n += 1;
        }
        if acc.time >= self.config.bias_update_period {
            let a = *acc;
            self.acc_bias = BiasAccumulator::default();
            self.bias_apply(&a);
        }
    }

    pub(super) fn bias_apply(&mut self, a: &BiasAccumulator) {
        let c = self.config;
        let var0 = (c.bias_sigma_init_dps * DEG) * (c.bias_sigma_init_dps * DEG);
        // Prediction: random walk, variance bounded by the initial one.
        let grow = var0 * a.time / c.bias_forgetting_time;
        for j in 0..3 {
            self.bias_p[j][j] = (self.bias_p[j][j] + grow).min(var0);
        }
        if a.rest_n > 0 {
            let n = a.rest_n as f32;
            let r = (c.bias_sigma_rest_dps * DEG) * (c.bias_sigma_rest_dps * DEG);
            // Direct measurement of b: K = P (P + R I)⁻¹.
            let m = [a.gyro[0] / n, a.gyro[1] / n, a.gyro[2] / n];
            let innov = [
                m[0] - self.bias[0],
                m[1] - self.bias[1],
                m[2] - self.bias[2],
            ];
            let mut s = self.bias_p;
            for (j, row) in s.iter_mut().enumerate() {
                row[j] += r;
            }
            if let Some(si) = inv3(&s) {
                let k = mat3_mul(&self.bias_p, &si);
                let db = mat3_vec(&k, innov);
                let kp = mat3_mul(&k, &self.bias_p);
                for j in 0..3 {
                    self.bias[j] += db[j];
                    for l in 0..3 {
                        self.bias_p[j][l] -= kp[j][l];
                    }
                }
            }
        }
        if a.motion_n > 0 {
            let n = a.motion_n as f32;
            let cm = [
                [a.c[0][0] / n, a.c[0][1] / n, a.c[0][2] / n],
                [a.c[1][0] / n, a.c[1][1] / n, a.c[1][2] / n],
            ];
            let bmax = c.bias_max_dps * DEG;
            // Innovation: measured minus predicted LP(R)·b̂.
            let z = [
                a.z[0] / n - dot(cm[0], self.bias),
                a.z[1] / n - dot(cm[1], self.bias),
            ];
            if z[0].abs() < 4.0 * bmax && z[1].abs() < 4.0 * bmax {
                let sigma = c.bias_sigma_motion_dps
                    * DEG
                    * (1.0 + a.rate / n / (c.bias_motion_rate_ref_dps * DEG));
                let r = sigma * sigma;
                // PCᵀ (3×2), S = C P Cᵀ + R (2×2).
                let p = &self.bias_p;
                let mut pct = [[0.0f32; 2]; 3];
                for (j, row) in pct.iter_mut().enumerate() {
                    for (i, v) in row.iter_mut().enumerate() {
                        *v = dot(p[j], cm[i]);
                    }
                }
                let s00 = dot(cm[0], [pct[0][0], pct[1][0], pct[2][0]]) + r;
                let s01 = dot(cm[0], [pct[0][1], pct[1][1], pct[2][1]]);
                let s10 = dot(cm[1], [pct[0][0], pct[1][0], pct[2][0]]);
                let s11 = dot(cm[1], [pct[0][1], pct[1][1], pct[2][1]]) + r;
                let det = s00 * s11 - s01 * s10;
                if det.is_finite() && det.abs() > 1e-30 {
                    let si = [[s11 / det, -s01 / det], [-s10 / det, s00 / det]];
                    let mut k = [[0.0f32; 2]; 3];
                    for j in 0..3 {
                        for i in 0..2 {
                            k[j][i] = pct[j][0] * si[0][i] + pct[j][1] * si[1][i];
                        }
                    }
                    let mut newp = self.bias_p;
                    for j in 0..3 {
                        self.bias[j] += k[j][0] * z[0] + k[j][1] * z[1];
                        for l in 0..3 {
                            // P −= K C P = K (P Cᵀ)ᵀ.
                            newp[j][l] -= k[j][0] * pct[l][0] + k[j][1] * pct[l][1];
                        }
                    }
                    self.bias_p = newp;
                }
            }
        }
        if a.head_n > 0 && a.rest_n == 0 {
            let n = a.head_n as f32;
            let c3 = [a.c3[0] / n, a.c3[1] / n, a.c3[2] / n];
            let nu = a.z3 / n - dot(c3, self.bias);
            let bmax = c.bias_max_dps * DEG;
            if nu.abs() < 4.0 * bmax {
                let rate = a.head_rate / n;
                let sigma = c.bias_sigma_heading_dps
                    * DEG
                    * (1.0 + rate / (c.bias_motion_rate_ref_dps * DEG));
                let pc = mat3_vec(&self.bias_p, c3);
                let s = dot(c3, pc) + sigma * sigma;
                if s.is_finite() && s > 1e-30 {
                    for j in 0..3 {
                        self.bias[j] += pc[j] / s * nu;
                        for l in 0..3 {
                            self.bias_p[j][l] -= pc[j] * pc[l] / s;
                        }
                    }
                }
            }
        }
        for b in self.bias.iter_mut() {
            *b = b.clamp(-c.bias_max_dps * DEG, c.bias_max_dps * DEG);
        }
        // Keep P symmetric against rounding.
        for j in 0..3 {
            for l in (j + 1)..3 {
                let m = 0.5 * (self.bias_p[j][l] + self.bias_p[l][j]);
                self.bias_p[j][l] = m;
                self.bias_p[l][j] = m;
            }
        }
    }

    /// The heading correction `angle` (rad, about up, gain `k`) as a measurement of the
    /// vertical bias component, modelled like the inclination's: a residual bias `e` turns the
    /// heading at −r₃·e (r₃ the vertical row of board → E'), and the first-order correction
    /// filter passes it as `angle / Δt = −LP(r₃·e)`, so `LP(r₃·b̂) − angle/Δt` measures
    /// `LP(r₃)·b`. Without it the vertical bias is observed only at rest, and the heading lags
    /// its drift by bias · `tau_compass` (tens of degrees with datasheet-calibrated gyros).
    pub(super) fn heading_bias_collect(&mut self, q6: Quat, angle: f32, k: f32, steady: bool) {
        let (w, x, y, z) = (q6[0], q6[1], q6[2], q6[3]);
        let r3 = [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ];
        let rb = dot(r3, self.bias);
        if !self.h_started {
            self.h_started = true;
            self.h_lp = r3;
            self.hb_lp = rb;
        } else {
            for j in 0..3 {
                self.h_lp[j] += k * (r3[j] - self.h_lp[j]);
            }
            self.hb_lp += k * (rb - self.hb_lp);
        }
        let span = self.head_dt;
        self.head_dt = 0.0;
        let c = &self.config;
        if steady && c.heading_bias && self.run_time > c.tau_acc && span > 0.0 {
            let a = &mut self.acc_bias;
            for j in 0..3 {
                a.c3[j] += self.h_lp[j];
            }
            a.z3 += self.hb_lp - angle / span;
            a.head_rate += self.rate_now;
            a.head_n += 1;
        }
    }
}
