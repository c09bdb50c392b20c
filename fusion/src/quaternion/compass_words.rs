//! Heading from the HMC6343's compass words (the garment): tilt check, and north recovered from
//! the compass' east axis and the site dip when our own tilt is the better one.

use crate::angles::board_orientation;
use crate::compass::from_words;
use crate::estimator::CompassReading;

use super::vecmath::{conj, dot, qrot, Quat};
use super::{QuaternionFilter, DEG};

impl QuaternionFilter {
    pub(super) fn compass_step(&mut self, q6: Quat, reading: CompassReading) {
        let dt = self.compass_dt;
        self.compass_dt = 0.0;
        let qc = board_orientation(from_words(reading.words), reading.frame);
        let qc = [qc.w, qc.i, qc.j, qc.k];
        // Board axes: the compass' up and north; our up.
        let up_c = qrot(conj(qc), [0.0, 0.0, 1.0]);
        let up = qrot(conj(q6), [0.0, 0.0, 1.0]);
        let cos_max = libm::cosf(self.config.compass_max_tilt_deg * DEG);
        if dot(up_c, up) < cos_max {
            return;
        }
        let tau = if self.config.compass_inclination {
            self.config.tau_compass_own_tilt
        } else {
            self.config.tau_compass
        };
        let k = dt / (tau + dt);
        // The recovery trusts our tilt over the compass'. On the garment's datasheet-calibrated
        // boards (`compass_inclination`) it does not pay: measured on `tier2 simulate --motion
        // walk`, seed 1, the forearm's heading 7.3° off with it against 1.3° without.
        if !self.config.compass_dip_correction || self.config.compass_inclination {
            let north = qrot(conj(qc), [0.0, 1.0, 0.0]);
            self.heading_step(q6, qrot(q6, north), k);
            return;
        }
        // The compass' east axis in E': perpendicular to the field m = cos I·n − sin I·up
        // (its heading is the field's horizontal direction in its own level frame), so with
        // e = ρ·ê + e_z·up and n = cos φ·ê + sin φ·(up × ê): ρ·cos φ = tan I · e_z.
        let e = qrot(q6, qrot(conj(qc), [1.0, 0.0, 0.0]));
        let rho = libm::sqrtf(e[0] * e[0] + e[1] * e[1]);
        if rho < 1e-3 {
            return;
        }
        let cos_phi = self.gains.tan_dip * e[2] / rho;
        // Beyond this the recovery amplifies word noise more than 1.4× (sin φ < 0.7).
        if cos_phi.abs() > 0.7 {
            return;
        }
        let sin_phi = libm::sqrtf(1.0 - cos_phi * cos_phi);
        let (ex, ey) = (e[0] / rho, e[1] / rho);
        let north = [
            cos_phi * ex - sin_phi * ey,
            cos_phi * ey + sin_phi * ex,
            0.0,
        ];
        self.heading_step(q6, north, k);
    }
}
