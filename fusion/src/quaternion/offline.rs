//! Offline (non-causal) smoothing of a whole recording with the quaternion filter.
//!
//! Three passes over the samples: forward (the filter converges: bias, field reference,
//! heading), backward in time from that state (the gyro increments negated and applied in
//! reverse order, each accelerometer/field sample at its own instant), then forward again from
//! the state the backward pass reached at the first sample. Each instant then has two estimates
//! from converged filters, one from the past and one from the future, and their mean is the
//! result. The filter's corrections are first-order low-passes, whose lag has opposite signs in
//! the two directions, so the mean is a zero-phase filter of the same bandwidth (the
//! forward–backward idea of Rauch–Tung–Striebel smoothing, applied to a complementary filter).

use nalgebra::UnitQuaternion;

use super::vecmath::{qnormalise, Quat};
use super::QuaternionFilter;
use crate::estimator::{ImuSample, OrientationEstimator};

impl QuaternionFilter {
    /// Turn the filter round in time: from here on it is fed samples in reverse order with
    /// negated gyro rates (or, after a second turn, forward again). The orientation, the field
    /// reference and the low-pass states carry over; what has a sign in time flips: the gyro
    /// bias (a reversed gyro reads −ω − b), the bias terms of the bias model and the rest
    /// detector's low-passed rate. A half-collected bias period is dropped.
    pub fn reverse_time(&mut self) {
        for b in self.bias.iter_mut() {
            *b = -*b;
        }
        for stage in self.cb_lp.iter_mut() {
            for v in stage.iter_mut() {
                *v = -*v;
            }
        }
        self.hb_lp = -self.hb_lp;
        for g in self.rest_gyro_lp.iter_mut() {
            *g = -*g;
        }
        self.acc_bias = Default::default();
    }
}

/// The smoothed orientation (board → ENU) at every sample of `samples`, one recording without
/// gaps, written to `out` (same length). Samples the filter refuses leave its state as it was,
/// as online. Costs three filter passes.
///
/// # Panics
/// If `out.len() != samples.len()`.
pub fn smooth(
    filter: &mut QuaternionFilter,
    samples: &[ImuSample],
    out: &mut [UnitQuaternion<f32>],
) {
    assert_eq!(samples.len(), out.len(), "one output per sample");
    let n = samples.len();
    if n == 0 {
        return;
    }
    // 1. Forward: converge.
    for s in samples {
        let _ = filter.update(s);
    }
    // 2. Backward: the step from t[i+1] to t[i] turns by −ω[i+1]·dt[i+1]; then sample i's
    //    accelerometer and field, measured at t[i].
    filter.reverse_time();
    store(&mut out[n - 1], filter.q_out);
    for i in (0..n - 1).rev() {
        let next = &samples[i + 1];
        let s = ImuSample {
            dt: next.dt,
            gyro: [-next.gyro[0], -next.gyro[1], -next.gyro[2]],
            ..samples[i]
        };
        let _ = filter.update(&s);
        store(&mut out[i], filter.q_out);
    }
    // 3. Forward again from t[0]; sample 0's step lies before t[0] and was used backwards.
    filter.reverse_time();
    out[0] = mean(out[0], filter.q_out);
    for i in 1..n {
        let _ = filter.update(&samples[i]);
        out[i] = mean(out[i], filter.q_out);
    }
}

fn store(slot: &mut UnitQuaternion<f32>, q: Quat) {
    *slot = super::vecmath::to_unit(q);
}

/// The normalised mean of two close unit quaternions (signs aligned).
fn mean(a: UnitQuaternion<f32>, b: Quat) -> UnitQuaternion<f32> {
    let a = [a.w, a.i, a.j, a.k];
    let s = if a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] < 0.0 {
        -1.0
    } else {
        1.0
    };
    super::vecmath::to_unit(qnormalise([
        a[0] + s * b[0],
        a[1] + s * b[1],
        a[2] + s * b[2],
        a[3] + s * b[3],
    ]))
}
