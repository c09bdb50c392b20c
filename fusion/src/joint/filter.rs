//! The error-state (multiplicative) Kalman filter behind the joint estimator: the relative
//! orientation `q` (b's frame → a's frame), the two lever arms, the two gyro biases and, when
//! asked for, the two accelerometers' board-fixed offsets: up to 21 error states
//! `[δθ (a frame), δr_a, δr_b, δb_a, δb_b, δo_a, δo_b]` with `q_true = Exp(δθ) ⊗ q` (Markley
//! 2003; Solà 2017, sec. 7). Keeping only the *relative* orientation drops the two absolute
//! headings that MEKF-acc (Weygers & Kok 2020) carries but no measurement reaches, so the
//! filter has nothing unobservable to drift in. Fixed sizes, no allocation.

use nalgebra::{Matrix3, SMatrix, SVector, UnitQuaternion, Vector3};

/// Number of error states.
pub const N: usize = 21;
/// Covariance.
pub type Cov = SMatrix<f64, N, N>;

/// Offsets of the error-state blocks.
pub const THETA: usize = 0;
/// Lever arm a.
pub const LEVER_A: usize = 3;
/// Lever arm b.
pub const LEVER_B: usize = 6;
/// Gyro bias a.
pub const BIAS_A: usize = 9;
/// Gyro bias b.
pub const BIAS_B: usize = 12;
/// Accelerometer offset a (a frame).
pub const ACCEL_A: usize = 15;
/// Accelerometer offset b (b frame).
pub const ACCEL_B: usize = 18;

/// Process noise per step: variances added to each block.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProcessNoise {
    /// Orientation, rad².
    pub orientation: f64,
    /// Each lever-arm component, m² (ignored for known lever arms).
    pub lever: f64,
    /// Each bias component, (rad/s)².
    pub bias: f64,
    /// Each accelerometer-offset component, (m/s²)² (ignored when offsets are not estimated).
    pub accel_offset: f64,
}

/// State and covariance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RelativeFilter {
    /// b's frame → a's frame.
    pub q: UnitQuaternion<f64>,
    /// Lever arm of sensor a (joint centre → sensor, a frame), m.
    pub r_a: Vector3<f64>,
    /// Lever arm of sensor b (b frame), m.
    pub r_b: Vector3<f64>,
    /// Gyro bias of sensor a, rad/s.
    pub bias_a: Vector3<f64>,
    /// Gyro bias of sensor b, rad/s.
    pub bias_b: Vector3<f64>,
    /// Accelerometer offset of sensor a (a frame), m/s²: removed from its specific force.
    pub offset_a: Vector3<f64>,
    /// Accelerometer offset of sensor b (b frame), m/s².
    pub offset_b: Vector3<f64>,
    /// Error covariance.
    pub p: Cov,
    /// The lever arms are given: their states have no variance and stay as they are.
    pub levers_known: bool,
    /// The accelerometer offsets are estimated (else their states stay at zero, no variance).
    pub offsets_estimated: bool,
}

impl RelativeFilter {
    /// Start at `q` with orientation sigma `sigma_rad`, lever-arm sigma `sigma_lever`
    /// (0: the lever arms are known and never change), bias sigma `sigma_bias` and
    /// accelerometer-offset sigma `sigma_offset` (0: offsets not estimated).
    pub fn new(
        q: UnitQuaternion<f64>,
        r_a: Vector3<f64>,
        r_b: Vector3<f64>,
        sigma_rad: f64,
        sigma_lever: f64,
        sigma_bias: f64,
        sigma_offset: f64,
    ) -> RelativeFilter {
        let mut p = Cov::zeros();
        for i in 0..3 {
            p[(THETA + i, THETA + i)] = sigma_rad * sigma_rad;
            p[(LEVER_A + i, LEVER_A + i)] = sigma_lever * sigma_lever;
            p[(LEVER_B + i, LEVER_B + i)] = sigma_lever * sigma_lever;
            p[(BIAS_A + i, BIAS_A + i)] = sigma_bias * sigma_bias;
            p[(BIAS_B + i, BIAS_B + i)] = sigma_bias * sigma_bias;
            p[(ACCEL_A + i, ACCEL_A + i)] = sigma_offset * sigma_offset;
            p[(ACCEL_B + i, ACCEL_B + i)] = sigma_offset * sigma_offset;
        }
        RelativeFilter {
            q,
            r_a,
            r_b,
            bias_a: Vector3::zeros(),
            bias_b: Vector3::zeros(),
            offset_a: Vector3::zeros(),
            offset_b: Vector3::zeros(),
            p,
            levers_known: sigma_lever == 0.0,
            offsets_estimated: sigma_offset > 0.0,
        }
    }

    /// The 3-state blocks that carry variance: known lever arms (zero variance, never
    /// changed) drop out, which makes the filter a 9-state one when they are given; so do
    /// accelerometer offsets that are not estimated.
    fn blocks(&self) -> &'static [usize] {
        match (self.levers_known, self.offsets_estimated) {
            (true, false) => &[THETA, BIAS_A, BIAS_B],
            (false, false) => &[THETA, LEVER_A, LEVER_B, BIAS_A, BIAS_B],
            (true, true) => &[THETA, BIAS_A, BIAS_B, ACCEL_A, ACCEL_B],
            (false, true) => &[THETA, LEVER_A, LEVER_B, BIAS_A, BIAS_B, ACCEL_A, ACCEL_B],
        }
    }

    /// Propagate over one step with both sensors' measured rates (biases removed here):
    /// `q ← Exp(−ω_a dt) ⊗ q ⊗ Exp(ω_b dt)`. The a-frame error turns with a's frame and picks
    /// up the bias errors: `δθ ← Aᵀ δθ + dt (δb_a − q δb_b)`.
    pub fn predict(
        &mut self,
        rate_a: &Vector3<f64>,
        rate_b: &Vector3<f64>,
        dt: f64,
        noise: &ProcessNoise,
    ) {
        let step_a = UnitQuaternion::from_scaled_axis((rate_a - self.bias_a) * dt);
        let step_b = UnitQuaternion::from_scaled_axis((rate_b - self.bias_b) * dt);
        let rot: Matrix3<f64> = self.q.to_rotation_matrix().into_inner();
        self.q = step_a.inverse() * self.q * step_b;
        let at: Matrix3<f64> = step_a.to_rotation_matrix().into_inner().transpose();
        // P ← F P Fᵀ where F is the identity but for the δθ rows `[Aᵀ, 0, 0, dt I, −dt q]`:
        // only the δθ rows and columns change, and only in the blocks that carry variance.
        // P is column-major, so each column's three δθ (or bias) rows are contiguous.
        let blocks = self.blocks();
        let mut t = SMatrix::<f64, 3, N>::zeros();
        for &b in blocks {
            for c in b..b + 3 {
                let col = |r: usize| self.p.fixed_view::<3, 1>(r, c).into_owned();
                let v = at * col(THETA) + (col(BIAS_A) - rot * col(BIAS_B)) * dt;
                t.set_column(c, &v);
            }
        }
        let cols = |i: usize| t.fixed_view::<3, 3>(0, i).into_owned();
        let corner =
            cols(THETA) * at.transpose() + (cols(BIAS_A) - cols(BIAS_B) * rot.transpose()) * dt;
        for &b in blocks {
            let tb = t.fixed_view::<3, 3>(0, b).into_owned();
            self.p.fixed_view_mut::<3, 3>(THETA, b).copy_from(&tb);
            self.p
                .fixed_view_mut::<3, 3>(b, THETA)
                .copy_from(&tb.transpose());
        }
        self.p
            .fixed_view_mut::<3, 3>(THETA, THETA)
            .copy_from(&corner);
        for i in 0..3 {
            self.p[(THETA + i, THETA + i)] += noise.orientation;
            self.p[(BIAS_A + i, BIAS_A + i)] += noise.bias;
            self.p[(BIAS_B + i, BIAS_B + i)] += noise.bias;
        }
        if noise.lever > 0.0 && !self.levers_known {
            for i in LEVER_A..BIAS_A {
                self.p[(i, i)] += noise.lever;
            }
        }
        if self.offsets_estimated {
            for i in ACCEL_A..N {
                self.p[(i, i)] += noise.accel_offset;
            }
        }
    }

    /// A measurement `y = H δx + v`, `v ~ N(0, diag(var))`, of `M` components; `innovation` is
    /// the measured minus the predicted value. `P ← P − K (H P)`, symmetrised (f64 keeps it
    /// positive; the Joseph form would cost four times the multiplications). Returns false
    /// (state unchanged) if the innovation covariance is singular.
    pub fn update<const M: usize>(
        &mut self,
        h: &SMatrix<f64, M, N>,
        innovation: &SVector<f64, M>,
        var: &SVector<f64, M>,
    ) -> bool {
        let blocks = self.blocks();
        // P Hᵀ and H P Hᵀ over the blocks with variance and H's non-zero blocks only.
        let mut ph = SMatrix::<f64, N, M>::zeros();
        for &hb in blocks {
            let hbt = h.fixed_view::<M, 3>(0, hb).transpose();
            if hbt.iter().all(|v| *v == 0.0) {
                continue;
            }
            for &rb in blocks {
                let add = self.p.fixed_view::<3, 3>(rb, hb) * hbt;
                let mut dst = ph.fixed_view_mut::<3, M>(rb, 0);
                dst += add;
            }
        }
        let mut s = SMatrix::<f64, M, M>::zeros();
        for &b in blocks {
            s += h.fixed_view::<M, 3>(0, b) * ph.fixed_view::<3, M>(b, 0);
        }
        for i in 0..M {
            s[(i, i)] += var[i];
        }
        let Some(s_inv) = s.try_inverse() else {
            return false;
        };
        let k = ph * s_inv;
        let dx = k * innovation;
        if !dx.iter().all(|v| v.is_finite()) {
            return false;
        }
        // P ← P − K (P Hᵀ)ᵀ block by block over the blocks with variance: the upper blocks
        // computed, the lower mirrored (symmetric by construction, half the work).
        for (bj, &cb) in blocks.iter().enumerate() {
            let phc = ph.fixed_view::<3, M>(cb, 0).transpose();
            for &rb in &blocks[..=bj] {
                let d = k.fixed_view::<3, M>(rb, 0) * phc;
                let mut upper = self.p.fixed_view_mut::<3, 3>(rb, cb);
                upper -= d;
                if rb != cb {
                    let u = self.p.fixed_view::<3, 3>(rb, cb).transpose();
                    self.p.fixed_view_mut::<3, 3>(cb, rb).copy_from(&u);
                }
            }
        }
        let block = |i: usize| Vector3::new(dx[i], dx[i + 1], dx[i + 2]);
        self.q = UnitQuaternion::from_scaled_axis(block(THETA)) * self.q;
        if !self.levers_known {
            self.r_a += block(LEVER_A);
            self.r_b += block(LEVER_B);
        }
        self.bias_a += block(BIAS_A);
        self.bias_b += block(BIAS_B);
        if self.offsets_estimated {
            self.offset_a += block(ACCEL_A);
            self.offset_b += block(ACCEL_B);
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn predict_composes_both_rates() {
        let mut f = RelativeFilter::new(
            UnitQuaternion::identity(),
            Vector3::zeros(),
            Vector3::zeros(),
            0.1,
            0.0,
            0.0,
            0.0,
        );
        let none = ProcessNoise {
            orientation: 0.0,
            lever: 0.0,
            bias: 0.0,
            accel_offset: 0.0,
        };
        // Both sensors turning together about the same axis: the relative orientation stays.
        let w = Vector3::new(0.0, 0.0, 1.0);
        for _ in 0..100 {
            f.predict(&w, &w, 0.01, &none);
        }
        assert!(f.q.angle() < 1e-5);
        // Only b turning: b's frame turns in a's by the same angle.
        f.predict(&Vector3::zeros(), &(w * 50.0), 0.01, &none);
        assert!((f.q.angle() - 0.5).abs() < 1e-5);
    }
}
