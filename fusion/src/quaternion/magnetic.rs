//! Heading from the magnetometer: the first-order heading correction and the magnetic-disturbance
//! detector (field norm and dip against learned references, new-field acceptance, fallback after
//! long disturbances).

use super::vecmath::{dot, qrot, z_rotation, Quat, Vec3};
use super::{QuaternionFilter, DEG};

/// State of the magnetic-disturbance detector.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(super) struct MagState {
    /// A reference norm and dip exist.
    pub(super) have_ref: bool,
    pub(super) ref_norm: f32,
    pub(super) ref_dip: f32,
    /// Low-pass filtered norm and dip of the current field.
    pub(super) norm_lp: f32,
    pub(super) dip_lp: f32,
    /// Heading updates since the last (re)start of the heading estimate (for the 1/n gain).
    pub(super) count: u32,
    /// How long the field has been disturbed, s.
    pub(super) disturbed_time: f32,
    /// Candidate for a new reference: norm, dip, how long it held, rotation seen meanwhile.
    pub(super) cand_norm: f32,
    pub(super) cand_dip: f32,
    pub(super) cand_time: f32,
    pub(super) cand_rotation: f32,
    /// The latest sample was judged disturbed.
    pub(super) disturbed: bool,
}

impl QuaternionFilter {
    /// Heading correction towards the horizontal direction of `field_e` (a field or north
    /// vector in E'), with gain `k` (or the start-up `1/n` if larger).
    pub(super) fn heading_step(&mut self, q6: Quat, field_e: Vec3, k: f32) {
        let qd = self.q_delta;
        // Rotate the horizontal part by q_δ: cos δ = w² − z², sin δ = 2wz.
        let (cd, sd) = (qd[0] * qd[0] - qd[3] * qd[3], 2.0 * qd[0] * qd[3]);
        let mx = cd * field_e[0] - sd * field_e[1];
        let my = sd * field_e[0] + cd * field_e[1];
        if mx * mx + my * my < 1e-12 {
            return;
        }
        // The turn about up that brings the field's horizontal part onto north (+y).
        self.mag.count = self.mag.count.saturating_add(1);
        let steady = k >= 1.0 / self.mag.count as f32;
        let k = k.max(1.0 / self.mag.count as f32);
        let err = if my > 4.0 * mx.abs() {
            // Small error (< 14°), the steady state: atan by its series to x⁷ (error < 1e-6 rad,
            // then scaled by k ≪ 1), cheaper than atan2.
            let x = mx / my;
            let x2 = x * x;
            x * (1.0 - x2 * (1.0 / 3.0 - x2 * (0.2 - x2 / 7.0)))
        } else {
            libm::atan2f(mx, my)
        };
        self.heading_bias_collect(q6, k * err, k, steady);
        // Rotations about z compose like complex numbers (w + i·z).
        let r = z_rotation(k * err);
        let (w, z) = (r[0] * qd[0] - r[3] * qd[3], r[0] * qd[3] + r[3] * qd[0]);
        let n = 1.0 / libm::sqrtf(w * w + z * z);
        self.q_delta = [w * n, 0.0, 0.0, z * n];
    }

    pub(super) fn mag_step(&mut self, q6: Quat, mag: Vec3, gyro: Vec3, dt: f32) {
        let norm = libm::sqrtf(dot(mag, mag));
        if norm <= 1e-6 {
            return;
        }
        let m_e = qrot(q6, mag);
        let dip = libm::atan2f(-m_e[2], libm::sqrtf(m_e[0] * m_e[0] + m_e[1] * m_e[1]));
        let c = self.config;
        let g = self.gains;
        let s = &mut self.mag;
        if !s.have_ref {
            s.have_ref = true;
            s.ref_norm = norm;
            s.ref_dip = dip;
            s.norm_lp = norm;
            s.dip_lp = dip;
            s.cand_norm = norm;
            s.cand_dip = dip;
        } else {
            s.norm_lp += g.mag_detect * (norm - s.norm_lp);
            s.dip_lp += g.mag_detect * (dip - s.dip_lp);
        }
        let th_dip = c.mag_th_dip_deg * DEG;
        let ok = (s.norm_lp - s.ref_norm).abs() < c.mag_th_norm * s.ref_norm
            && (s.dip_lp - s.ref_dip).abs() < th_dip;
        let mut gain = g.mag;
        if ok {
            s.disturbed = false;
            s.disturbed_time = 0.0;
            s.ref_norm += g.mag_ref * (s.norm_lp - s.ref_norm);
            s.ref_dip += g.mag_ref * (s.dip_lp - s.ref_dip);
            s.cand_norm = s.norm_lp;
            s.cand_dip = s.dip_lp;
            s.cand_time = 0.0;
            s.cand_rotation = 0.0;
        } else {
            s.disturbed = true;
            s.disturbed_time += dt;
            // Watch the new field: homogeneous if its norm and dip hold while the board turns.
            if (s.norm_lp - s.cand_norm).abs() < c.mag_th_norm * s.cand_norm
                && (s.dip_lp - s.cand_dip).abs() < th_dip
            {
                s.cand_time += dt;
                s.cand_rotation += libm::sqrtf(dot(gyro, gyro)) * dt;
                s.cand_norm += g.mag_ref * (s.norm_lp - s.cand_norm);
                s.cand_dip += g.mag_ref * (s.dip_lp - s.cand_dip);
            } else {
                s.cand_norm = s.norm_lp;
                s.cand_dip = s.dip_lp;
                s.cand_time = 0.0;
                s.cand_rotation = 0.0;
            }
            if s.cand_time >= c.mag_new_time
                && s.cand_rotation >= c.mag_new_min_gyro_dps * DEG * s.cand_time
            {
                s.ref_norm = s.cand_norm;
                s.ref_dip = s.cand_dip;
                s.disturbed = false;
                s.disturbed_time = 0.0;
            } else if s.disturbed_time >= c.mag_max_rejection_time {
                gain /= c.mag_rejection_factor;
            } else {
                return;
            }
        }
        self.heading_step(q6, m_e, gain);
    }
}
