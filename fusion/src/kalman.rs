//! The per-sensor Kalman filter of thesis sec. 2.2 and 4.6, run on the updated angles.
//!
//! Model, per angle: state x = the angle, A = 1 (random walk), C = 1, process noise Q,
//! measurement noise R; the "measurement" y_k is the angle the gyro step or compass overwrite
//! just produced (sec. 4.6: "the new state information is processed by a Kalman filter").
//!
//! **Correction of eq. 2.2.** The thesis prints the update as
//! `K = P_pred·Cᵀ·(C·P_pred·Cᵀ + R)`, `x_k = x_{k−1} + K(y − C·x_{k−1})`,
//! `P_k = (I − K·C)·P_{k−1}`. That gain lacks the inverse of (C·P·Cᵀ + R), and the update must
//! start from the *predicted* x and P. We implement the standard filter:
//!
//! ```text
//! predict: x⁻ = A·x,           P⁻ = A·P·Aᵀ + Q                 (eq. 2.1)
//! update:  K  = P⁻·Cᵀ·(C·P⁻·Cᵀ + R)⁻¹
//!          x  = x⁻ + K·wrap(y − C·x⁻)                          (eq. 2.2, corrected)
//!          P  = (I − K·C)·P⁻
//! ```
//!
//! with the innovation wrapped to (−π, π] for heading and roll, so 359° → 1° is a 2° step.
//!
//! Because A, C, Q, R and P₀ are the same scalars for all of a sensor's angles, P and K evolve
//! identically for each of them: one [`GainSchedule`] serves all six angles (three per compass
//! frame). This is exact, not an approximation, and it is what makes the filter cheap.
//!
//! The steady-state gain depends only on the ratio R/Q; with it the filter is a first-order
//! low-pass: a larger R/Q gives less noise and more lag (fig. 4.7; see the `kalman_tradeoff`
//! test, which prints and checks the trade-off).

/// Kalman noise parameters (rad²). Only R/Q matters in steady state.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "std", derive(serde::Serialize, serde::Deserialize))]
pub struct KalmanConfig {
    /// Process-noise variance per sample, Q.
    pub q: f32,
    /// Measurement-noise variance, R.
    pub r: f32,
    /// Initial error variance P₀ (large: trust the first measurement).
    pub p0: f32,
}

impl KalmanConfig {
    /// The default, chosen by the measured sweep `kalman_default_sweep` in `tests/kalman.rs`:
    /// R/Q over {0.01, 0.1, 0.3, 1, 3, 10, 30, 100} on a simulated yardstick motion (30 s at
    /// 60 Hz, 10 Hz compass, 3 seeds), minimising the RMS limb-vector error angle. R/Q = 1
    /// (steady-state gain 0.618) gave 1.598° against 1.672° without the filter and 6.68° at
    /// R/Q = 100. Q = 1e−4 rad² only sets the scale; P₀ = 1 rad² trusts the first reading.
    pub const DEFAULT: KalmanConfig = KalmanConfig {
        q: 1e-4,
        r: 1e-4,
        p0: 1.0,
    };

    /// A config with R/Q = `ratio` (Q = 1e−4 rad²).
    pub fn with_ratio(ratio: f32) -> KalmanConfig {
        KalmanConfig {
            q: 1e-4,
            r: 1e-4 * ratio,
            p0: 1.0,
        }
    }

    /// True when Q, R and P₀ are finite, Q ≥ 0, R > 0 and P₀ ≥ 0 (the gain is then in [0, 1]).
    pub fn is_valid(&self) -> bool {
        self.q.is_finite()
            && self.r.is_finite()
            && self.p0.is_finite()
            && self.q >= 0.0
            && self.r > 0.0
            && self.p0 >= 0.0
    }

    /// The steady-state gain K∞ = P⁻/(P⁻ + R) where P⁻ solves P⁻ = P⁻·R/(P⁻ + R) + Q.
    pub fn steady_state_gain(&self) -> f32 {
        let (q, r) = (self.q, self.r);
        // P⁻² − Q·P⁻ − Q·R = 0.
        let pm = 0.5 * (q + libm::sqrtf(q * q + 4.0 * q * r));
        pm / (pm + r)
    }
}

impl Default for KalmanConfig {
    fn default() -> Self {
        KalmanConfig::DEFAULT
    }
}

/// The shared error variance P and gain K of a sensor's scalar angle filters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GainSchedule {
    config: KalmanConfig,
    p: f32,
}

impl GainSchedule {
    /// A fresh schedule at P = P₀.
    pub fn new(config: KalmanConfig) -> GainSchedule {
        GainSchedule {
            config,
            p: config.p0,
        }
    }

    /// One predict + update of P; returns this step's gain K.
    #[inline]
    pub fn step(&mut self) -> f32 {
        let p_pred = self.p + self.config.q; // eq. 2.1b, A = 1
        let k = p_pred / (p_pred + self.config.r); // corrected eq. 2.2a
        self.p = (1.0 - k) * p_pred; // corrected eq. 2.2c
        k
    }

    /// The current error variance P.
    pub fn variance(&self) -> f32 {
        self.p
    }

    /// The configuration.
    pub fn config(&self) -> KalmanConfig {
        self.config
    }

    /// Back to P₀.
    pub fn reset(&mut self) {
        self.p = self.config.p0;
    }
}

/// Corrected eq. 2.2b for one angle with gain `k`: `x + k·wrap(y − x)` where `wrap` maps the
/// innovation to (−π, π] when `periodic` (heading, roll).
#[inline]
pub fn update_angle(x: f32, y: f32, k: f32, periodic: bool) -> f32 {
    let innovation = if periodic {
        crate::angles::wrap_pi(y - x)
    } else {
        y - x
    };
    x + k * innovation
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gain_converges_to_steady_state() {
        for ratio in [0.1f32, 1.0, 10.0, 100.0] {
            let c = KalmanConfig::with_ratio(ratio);
            let mut g = GainSchedule::new(c);
            let mut k = 0.0;
            for _ in 0..2000 {
                k = g.step();
            }
            assert!(
                (k - c.steady_state_gain()).abs() < 1e-4,
                "ratio {ratio}: {k}"
            );
        }
    }

    #[test]
    fn first_step_trusts_measurement() {
        let mut g = GainSchedule::new(KalmanConfig::DEFAULT);
        let k = g.step();
        assert!(k > 0.99);
        assert!((update_angle(0.0, 1.0, k, false) - 1.0).abs() < 0.01);
    }

    #[test]
    fn innovation_wraps() {
        use core::f32::consts::TAU;
        // 359° → 1°: the filtered value moves forward through 0, not back through 180°.
        let x = 359f32.to_radians();
        let y = 1f32.to_radians();
        let out = update_angle(x, y, 0.5, true);
        assert!((crate::angles::wrap_2pi(out) - 0.0).abs() < 1e-4 || (out - TAU).abs() < 1e-4);
    }

    #[test]
    fn corrected_filter_is_not_the_printed_one() {
        // With the printed (uninverted) gain K = P(P + R), a large P gives K > 1 and the
        // estimate overshoots; the corrected gain stays in (0, 1).
        let (p, r) = (1.0f32, 0.5f32);
        let printed = p * (p + r);
        let corrected = p / (p + r);
        assert!(printed > 1.0 && corrected < 1.0 && corrected > 0.0);
    }
}
