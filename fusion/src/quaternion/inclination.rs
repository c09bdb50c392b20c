//! Strapdown integration of the gyro and the inclination correction: the accelerometer low-pass
//! filtered in the almost-inertial frame I, `q_inc` turned so that it points up.

// Index loops over the 3-vectors read like the maths they implement.
#![allow(clippy::needless_range_loop)]

use super::vecmath::{dot, qmul, qnormalise, qrot, rotvec_quat, Vec3};
use super::QuaternionFilter;

impl QuaternionFilter {
    pub(super) fn gyro_step(&mut self, gyro: Vec3, dt: f32) {
        let w = [
            gyro[0] - self.bias[0],
            gyro[1] - self.bias[1],
            gyro[2] - self.bias[2],
        ];
        let d = rotvec_quat([w[0] * dt, w[1] * dt, w[2] * dt]);
        self.q_gyr = qnormalise(qmul(self.q_gyr, d));
    }

    /// Low-pass the specific force in I and turn `q_inc` so that it points up. `k` is the gain
    /// at the configured time constant; the gain used (the time constant stretched by up to
    /// `max_stretch` while the body is being accelerated) is left in `acc_gain`. Returns the
    /// correction as a rotation vector in E' (x, y), rad.
    pub(super) fn accel_step(&mut self, accel: Vec3, k: f32, max_stretch: f32) -> Option<[f32; 2]> {
        if dot(accel, accel) < 1e-6 {
            return None;
        }
        let a_i = qrot(self.q_gyr, accel);
        let first = !self.initialised;
        if first {
            self.acc_lp = [a_i, a_i];
            self.initialised = true;
            self.acc_gain = k;
        } else {
            let k = if max_stretch > 1.0 {
                // Linear acceleration: what the specific force has beyond the filtered gravity.
                let d = [
                    a_i[0] - self.acc_lp[1][0],
                    a_i[1] - self.acc_lp[1][1],
                    a_i[2] - self.acc_lp[1][2],
                ];
                self.lin_acc_ms += self.gains.accel_activity * (dot(d, d) - self.lin_acc_ms);
                let rms = libm::sqrtf(self.lin_acc_ms);
                k / (1.0 + rms / self.config.accel_trust_ref).min(max_stretch)
            } else {
                k
            };
            self.acc_gain = k;
            for j in 0..3 {
                self.acc_lp[0][j] += k * (a_i[j] - self.acc_lp[0][j]);
                self.acc_lp[1][j] += k * (self.acc_lp[0][j] - self.acc_lp[1][j]);
            }
        }
        let a_e = qrot(self.q_inc, self.acc_lp[1]);
        let n2 = dot(a_e, a_e);
        if n2 < 1e-6 {
            return None;
        }
        let inv = 1.0 / libm::sqrtf(n2);
        let (ax, ay, az) = (a_e[0] * inv, a_e[1] * inv, a_e[2] * inv);
        // Shortest arc from a to +z: q ∝ [1 + a·z, a × z] (a × z = (a_y, −a_x, 0)).
        let w = 1.0 + az;
        if w < 1e-6 {
            // Filtered gravity exactly down (only possible at start-up): turn about x by π.
            self.q_inc = qnormalise(qmul([0.0, 1.0, 0.0, 0.0], self.q_inc));
            return None;
        }
        let corr = qnormalise([w, ay, -ax, 0.0]);
        self.q_inc = qnormalise(qmul(corr, self.q_inc));
        if first {
            // The initial alignment is no drift measurement.
            return None;
        }
        // Rotation vector ≈ 2·(x, y)/w for the small corrections of steady operation.
        Some([2.0 * corr[1] / corr[0], 2.0 * corr[2] / corr[0]])
    }
}
