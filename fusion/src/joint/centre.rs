//! The joint centre's acceleration seen from one sensor (Weygers & Kok 2020, eq. 7; Seel et
//! al. 2012, eq. 4): a sensor at `r` from the joint centre (centre → sensor, its own frame,
//! the convention of `dfjimu` and `../shared/data/joints`), with rate ω and angular
//! acceleration ω̇, measures `a = a_c + ω×(ω×r) + ω̇×r`, so the centre's specific force is
//! `a_c = a − ω×(ω×r) − ω̇×r`. Both sensors see the same centre, so the two values agree once
//! rotated into one frame.

use nalgebra::{Matrix3, Vector3};

/// `K(ω, ω̇) = [ω]×² + [ω̇]×`, so that `K r = ω×(ω×r) + ω̇×r` (linear in the lever arm);
/// `[ω]×² = ω ωᵀ − |ω|² I` (a third of the multiplications of the matrix product).
pub fn lever_matrix(rate: &Vector3<f64>, rate_dot: &Vector3<f64>) -> Matrix3<f64> {
    let mut k = rate * rate.transpose() + rate_dot.cross_matrix();
    let spin = rate.norm_squared();
    for i in 0..3 {
        k[(i, i)] -= spin;
    }
    k
}

/// One sensor's three most recent gyro and accelerometer samples: the estimator works one
/// sample behind the newest, so the angular acceleration at that sample is a central
/// difference (second order, no phase lag) rather than a one-sided one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorHistory {
    /// Rates at k−2, k−1, k (rad/s); `len` of them are valid, newest last.
    rates: [Vector3<f64>; 3],
    /// Specific force at k−1 (m/s²), the sample the measurement is taken at.
    accel_prev: Vector3<f64>,
    /// Specific force at k.
    accel: Vector3<f64>,
    len: usize,
}

impl Default for SensorHistory {
    fn default() -> SensorHistory {
        SensorHistory {
            rates: [Vector3::zeros(); 3],
            accel_prev: Vector3::zeros(),
            accel: Vector3::zeros(),
            len: 0,
        }
    }
}

/// Rate, angular acceleration and specific force of one sensor at one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kinematics {
    /// ω, rad/s.
    pub rate: Vector3<f64>,
    /// ω̇, rad/s².
    pub rate_dot: Vector3<f64>,
    /// Specific force, m/s².
    pub accel: Vector3<f64>,
}

impl Kinematics {
    /// The joint centre's specific force for lever arm `r` (centre → sensor, sensor frame).
    pub fn centre_accel(&self, r: &Vector3<f64>) -> Vector3<f64> {
        self.accel - lever_matrix(&self.rate, &self.rate_dot) * r
    }

    /// The same with a gyro bias removed from the rate (a constant bias leaves ω̇ alone) and
    /// an accelerometer offset from the specific force.
    pub fn unbiased(&self, bias: &Vector3<f64>, accel_offset: &Vector3<f64>) -> Kinematics {
        Kinematics {
            rate: self.rate - bias,
            rate_dot: self.rate_dot,
            accel: self.accel - accel_offset,
        }
    }
}

impl SensorHistory {
    /// Take sample k.
    pub fn push(&mut self, rate: Vector3<f64>, accel: Vector3<f64>) {
        self.rates = [self.rates[1], self.rates[2], rate];
        self.accel_prev = self.accel;
        self.accel = accel;
        self.len = (self.len + 1).min(3);
    }

    /// Kinematics at sample k−1 (`None` before the second sample): ω̇ by the central
    /// difference over k−2…k, one-sided at the start.
    pub fn previous(&self, dt: f64) -> Option<Kinematics> {
        let rate_dot = match self.len {
            3 => (self.rates[2] - self.rates[0]) / (2.0 * dt),
            2 => (self.rates[2] - self.rates[1]) / dt,
            _ => return None,
        };
        Some(Kinematics {
            rate: self.rates[1],
            rate_dot,
            accel: self.accel_prev,
        })
    }

    /// The newest rate (sample k).
    pub fn rate(&self) -> Vector3<f64> {
        self.rates[2]
    }

    /// The rate at k−1.
    pub fn previous_rate(&self) -> Vector3<f64> {
        self.rates[1]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lever_matrix_is_centripetal_plus_tangential() {
        let w = Vector3::new(0.3, -1.2, 2.0);
        let wd = Vector3::new(4.0, 0.5, -1.0);
        let r = Vector3::new(0.1, -0.2, 0.05);
        let expected = w.cross(&w.cross(&r)) + wd.cross(&r);
        assert!((lever_matrix(&w, &wd) * r - expected).norm() < 1e-6);
    }

    #[test]
    fn central_difference_is_exact_for_linear_rates() {
        let mut h = SensorHistory::default();
        let dt = 0.02;
        assert!(h.previous(dt).is_none());
        for k in 0..3 {
            let t = k as f64 * dt;
            h.push(Vector3::new(1.0 + 3.0 * t, -2.0 * t, 0.5), Vector3::z());
        }
        let k = h.previous(dt).unwrap();
        assert!((k.rate_dot - Vector3::new(3.0, -2.0, 0.0)).norm() < 1e-4);
        assert!((k.rate.x - (1.0 + 3.0 * dt)).abs() < 1e-6);
    }
}
