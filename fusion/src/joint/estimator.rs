//! [`JointEstimator`]: the relative orientation of two IMUs across a joint, one sample pair at
//! a time, from gyros and accelerometers only.

use nalgebra::{Matrix3, SMatrix, SVector, UnitQuaternion, Vector3};

use super::centre::{lever_matrix, Kinematics, SensorHistory};
use super::config::{JointConfig, JointDof};
use super::error::{InvalidJointConfig, JointSampleError, Side};
use super::filter::{Block, Jacobian, Measurement, ProcessNoise, RelativeFilter};
use super::hinge::{hinge_measurement, AxisEstimate};
use super::universal::UniversalAxes;
use crate::estimator::{MAX_DT, MAX_RATE};

/// Largest specific force accepted, m/s² (far beyond any accelerometer's range).
const MAX_ACCEL: f32 = 1.0e4;

/// One sensor's sample, its own frame, SI units.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensorSample {
    /// Angular rate, rad/s.
    pub gyro: [f32; 3],
    /// Specific force, m/s².
    pub accel: [f32; 3],
}

/// Where each sensor sits relative to the joint centre: centre → sensor, in that sensor's
/// frame, m (the convention of `dfjimu` and `../shared/data/joints`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LeverArms {
    /// Sensor a, in a's frame.
    pub a: [f32; 3],
    /// Sensor b, in b's frame.
    pub b: [f32; 3],
}

impl LeverArms {
    fn is_valid(&self) -> bool {
        self.a
            .iter()
            .chain(self.b.iter())
            .all(|v| v.is_finite() && v.abs() <= 10.0)
    }
}

/// The estimator. Fixed size (no allocation), bounded work per sample pair: one 9- to 21-state
/// prediction and at most two small updates (3 and 3 or 1 components).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointEstimator {
    config: JointConfig,
    dof: JointDof,
    known_levers: Option<LeverArms>,
    filter: RelativeFilter,
    history_a: SensorHistory,
    history_b: SensorHistory,
    hinge: AxisEstimate,
    universal: UniversalAxes,
    started: bool,
}

fn vec3(v: [f32; 3]) -> Vector3<f64> {
    Vector3::new(v[0] as f64, v[1] as f64, v[2] as f64)
}

fn single(q: &UnitQuaternion<f64>) -> UnitQuaternion<f32> {
    UnitQuaternion::new_unchecked(q.quaternion().cast::<f32>())
}

impl JointEstimator {
    /// A new estimator. `lever_arms`: `Some` when the joint centre is known from each sensor
    /// (measured), `None` to estimate both online.
    pub fn new(
        config: JointConfig,
        dof: JointDof,
        lever_arms: Option<LeverArms>,
    ) -> Result<JointEstimator, InvalidJointConfig> {
        config.validate()?;
        if let Some(l) = lever_arms {
            if !l.is_valid() {
                return Err(InvalidJointConfig::LeverArm);
            }
        }
        Ok(JointEstimator {
            config,
            dof,
            known_levers: lever_arms,
            filter: Self::initial_filter(&config, lever_arms),
            history_a: SensorHistory::default(),
            history_b: SensorHistory::default(),
            hinge: AxisEstimate::default(),
            universal: UniversalAxes::default(),
            started: false,
        })
    }

    fn initial_filter(config: &JointConfig, levers: Option<LeverArms>) -> RelativeFilter {
        let (r_a, r_b, sigma) = match levers {
            Some(l) => (vec3(l.a), vec3(l.b), 0.0),
            None => (Vector3::zeros(), Vector3::zeros(), config.lever_sigma_m),
        };
        RelativeFilter::new(
            UnitQuaternion::identity(),
            r_a,
            r_b,
            config.initial_sigma_rad,
            sigma,
            config.bias_sigma,
            config.accel_offset_sigma,
        )
    }

    /// Forget everything (back to identity, lever arms as given or unknown).
    pub fn reset(&mut self) {
        *self = JointEstimator {
            filter: Self::initial_filter(&self.config, self.known_levers),
            history_a: SensorHistory::default(),
            history_b: SensorHistory::default(),
            hinge: AxisEstimate::default(),
            universal: UniversalAxes::default(),
            started: false,
            ..*self
        };
    }

    /// Start from `q` (b's frame in a's) instead of identity, as when the two boards' own
    /// filters give their relative orientation at the start (the body, `body::heading`). Only
    /// before the first sample pair; the initial sigma is the configuration's.
    pub fn start_from(&mut self, q: UnitQuaternion<f32>) {
        if !self.started {
            self.filter.q = UnitQuaternion::new_normalize(q.into_inner().cast::<f64>());
        }
    }

    /// Give the lever arms anew (the boards' alignment to their segments was re-taken, so the
    /// joint centre sits elsewhere in their frames): used from the next sample pair on, the
    /// state and covariance otherwise kept. An estimator that estimates its lever arms keeps
    /// its own estimate and ignores them.
    pub fn set_lever_arms(&mut self, lever_arms: LeverArms) -> Result<(), InvalidJointConfig> {
        if !lever_arms.is_valid() {
            return Err(InvalidJointConfig::LeverArm);
        }
        if self.known_levers.is_some() {
            self.known_levers = Some(lever_arms);
            self.filter.r_a = vec3(lever_arms.a);
            self.filter.r_b = vec3(lever_arms.b);
        }
        Ok(())
    }

    /// The joint type this estimator constrains.
    pub fn dof(&self) -> JointDof {
        self.dof
    }

    /// b's frame in a's frame (`v_a = q * v_b`), after the latest sample pair.
    pub fn relative_orientation(&self) -> UnitQuaternion<f32> {
        single(&self.filter.q)
    }

    /// The accelerometer offsets removed (a in a's frame, b in b's, m/s²): zero unless the
    /// configuration estimates them.
    pub fn accel_offsets(&self) -> ([f32; 3], [f32; 3]) {
        let r = |v: Vector3<f64>| [v.x as f32, v.y as f32, v.z as f32];
        (r(self.filter.offset_a), r(self.filter.offset_b))
    }

    /// The lever arms in use (as given, or the current estimate).
    pub fn lever_arms(&self) -> LeverArms {
        let r = |v: Vector3<f64>| [v.x as f32, v.y as f32, v.z as f32];
        LeverArms {
            a: r(self.filter.r_a),
            b: r(self.filter.r_b),
        }
    }

    /// Take one pair of simultaneous samples, `dt` s after the previous pair, and return the
    /// updated relative orientation. The first pair only starts the clock (identity).
    pub fn update(
        &mut self,
        dt: f32,
        a: &SensorSample,
        b: &SensorSample,
    ) -> Result<UnitQuaternion<f32>, JointSampleError> {
        check(dt, a, b)?;
        let dt = dt as f64;
        self.history_a.push(vec3(a.gyro), vec3(a.accel));
        self.history_b.push(vec3(b.gyro), vec3(b.accel));
        if !self.started {
            self.started = true;
            return Ok(single(&self.filter.q));
        }
        // Correct at k−1, where the central difference gives ω̇ (the joint centre, then the
        // axis at the corrected estimate), then predict to k.
        if let (Some(ka), Some(kb)) = (self.history_a.previous(dt), self.history_b.previous(dt)) {
            let rot: Matrix3<f64> = self.filter.q.to_rotation_matrix().into_inner();
            match self.centre_measurement(&ka, &kb, &rot) {
                CentreMeasurement::Full(centre) => self.filter.update(&centre),
                CentreMeasurement::Across(centre) => self.filter.update(&centre),
            };
            let rot = self.filter.q.to_rotation_matrix().into_inner();
            match self.dof {
                JointDof::Hinge => {
                    if let Some(axis) = self.hinge_measurement(&ka, &kb, &rot, dt) {
                        self.filter.update(&axis);
                    }
                }
                JointDof::Universal => {
                    if let Some(axis) = self.universal_measurement(&ka, &kb, &rot, dt) {
                        self.filter.update(&axis);
                    }
                }
                JointDof::Ball => {}
            }
        }
        let rate_a = self.history_a.rate();
        let rate_b = self.history_b.rate();
        let c = &self.config;
        let noise = ProcessNoise {
            orientation: c.orientation_walk * c.orientation_walk * dt,
            lever: if self.known_levers.is_some() {
                0.0
            } else {
                c.lever_walk * c.lever_walk * dt
            },
            bias: c.bias_walk * c.bias_walk * dt,
            accel_offset: c.accel_offset_walk * c.accel_offset_walk * dt,
        };
        self.filter.predict(&rate_a, &rate_b, dt, &noise);
        Ok(single(&self.filter.q))
    }

    /// Both accelerometers see the joint centre (Weygers & Kok 2020, MEKF-acc's measurement,
    /// here on the relative orientation): `ã_a − q ã_b = 0`, `ã = a − o − K(ω, ω̇) r`. An
    /// accelerometer offset `o` fixed in its board is told from a tilt of `q` by the boards
    /// turning against gravity (the offset turns with its board, gravity does not).
    fn centre_measurement(
        &self,
        ka: &Kinematics,
        kb: &Kinematics,
        rot: &Matrix3<f64>,
    ) -> CentreMeasurement {
        let f = &self.filter;
        let (ka, kb) = (
            ka.unbiased(&f.bias_a, &f.offset_a),
            kb.unbiased(&f.bias_b, &f.offset_b),
        );
        let lever_a = lever_matrix(&ka.rate, &ka.rate_dot);
        let lever_b = lever_matrix(&kb.rate, &kb.rate_dot);
        let centre_a = ka.accel - lever_a * f.r_a;
        let u = rot * (kb.accel - lever_b * f.r_b);
        let innovation = u - centre_a;
        // The mismatch grows with the lever terms: a centimetre of lever-arm error (or skin
        // motion) costs `|K| · 1 cm`.
        let spin = |k: &Kinematics| k.rate.norm_squared() + k.rate_dot.norm();
        let sigma =
            self.config.accel_sigma + self.config.accel_sigma_per_lever * spin(&ka).max(spin(&kb));
        let var = sigma * sigma;
        if !f.estimates(Block::LeverA) && !f.estimates(Block::AccelA) {
            return CentreMeasurement::Across(across(&u, &innovation, var));
        }
        let mut h = Jacobian::<3>::default();
        h.set(Block::Theta, u.cross_matrix());
        if f.estimates(Block::LeverA) {
            h.set(Block::LeverA, -lever_a);
            h.set(Block::LeverB, rot * lever_b);
        }
        if f.estimates(Block::AccelA) {
            h.set(Block::AccelA, -Matrix3::identity());
            h.set(Block::AccelB, *rot);
        }
        CentreMeasurement::Full(Measurement {
            h,
            innovation,
            var: SVector::<f64, 3>::repeat(var),
        })
    }

    /// The relative rate `w = q ω_b − ω_a` (a frame, biases removed) and `u = q ω_b`, with
    /// `rot` = q as a rotation matrix.
    fn relative_rate(
        &self,
        ka: &Kinematics,
        kb: &Kinematics,
        rot: &Matrix3<f64>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let f = &self.filter;
        let u = rot * (kb.rate - f.bias_b);
        (u - (ka.rate - f.bias_a), u)
    }

    /// The bias columns of a rate measurement `projection · w`: with `ω_true = ω − b̂ − δb`,
    /// `w` changes by `δb_a − q δb_b`.
    fn add_bias_columns<const M: usize>(
        h: &mut Jacobian<M>,
        projection: &SMatrix<f64, M, 3>,
        rot: &Matrix3<f64>,
    ) {
        h.set(Block::BiasA, *projection);
        h.set(Block::BiasB, -projection * rot);
    }

    fn rate_var(&self, w: &Vector3<f64>) -> f64 {
        let s = self.config.rate_sigma + self.config.rate_sigma_rel * w.norm();
        s * s
    }

    /// The hinge's measurement, once its axis is known well enough. It is taken with the
    /// axis learnt from the samples before this one, which then learns from this one: the
    /// axis' normalisation stays off the chain of dependent steps the filter waits on.
    fn hinge_measurement(
        &mut self,
        ka: &Kinematics,
        kb: &Kinematics,
        rot: &Matrix3<f64>,
        dt: f64,
    ) -> Option<Measurement<2>> {
        let (w, u) = self.relative_rate(ka, kb, rot);
        let confident = self
            .hinge
            .is_confident(self.config.axis_min_energy, self.config.axis_confidence);
        let axis = self.hinge.axis();
        self.hinge.update(&w, dt / self.config.axis_tau_s);
        if !confident {
            return None;
        }
        let (mut h, innovation, var, et) = hinge_measurement(&axis, &w, &u, self.rate_var(&w));
        Self::add_bias_columns(&mut h, &et, rot);
        Some(Measurement { h, innovation, var })
    }

    /// The universal joint's measurement, once both axes are known well enough; as the
    /// hinge's, with the axes learnt before this sample, which they then learn from.
    fn universal_measurement(
        &mut self,
        ka: &Kinematics,
        kb: &Kinematics,
        rot: &Matrix3<f64>,
        dt: f64,
    ) -> Option<Measurement<1>> {
        let (w, u) = self.relative_rate(ka, kb, rot);
        let normal = self.universal.normal(rot);
        let confident = self
            .universal
            .is_confident(self.config.axis_min_energy, self.config.axis_confidence);
        self.universal
            .update(&w, rot, normal.as_ref(), dt / self.config.axis_tau_s);
        if !confident {
            return None;
        }
        let (mut h, innovation, var, c) =
            self.universal
                .measurement(&w, &u, &normal?, self.rate_var(&w));
        Self::add_bias_columns(&mut h, &c.transpose(), rot);
        Some(Measurement {
            h,
            innovation,
            var: SVector::<f64, 1>::new(var),
        })
    }
}

/// The joint-centre measurement: all three components, or (when only the orientation and
/// the biases are estimated) the two across `u`.
enum CentreMeasurement {
    Full(Measurement<3>),
    Across(Measurement<2>),
}

/// The centre measurement `y = [u]× δθ + v`, `v ~ N(0, var I)`, when θ is the only block it
/// reaches: its component along `u` has a zero row (`uᵀ [u]× = 0`) and, the noise being
/// isotropic, is independent of the other two, so it carries nothing and is dropped. The
/// other two are taken along `e₁ = u × x̂ₖ` (`x̂ₖ` the axis `u` is least along) and
/// `e₂ = u × e₁`: orthogonal, so their noise stays diagonal (variances `var |eᵢ|²`), and
/// with rows `eᵢᵀ [u]× = (eᵢ × u)ᵀ`, i.e. `−e₂ᵀ` and `|u|² e₁ᵀ`. No square root or division:
/// the update is the three-row one, with two rows' work and a 2 × 2 inverse.
fn across(u: &Vector3<f64>, innovation: &Vector3<f64>, var: f64) -> Measurement<2> {
    let (x, y, z) = (u.x.abs(), u.y.abs(), u.z.abs());
    let e1 = if x <= y && x <= z {
        Vector3::new(0.0, u.z, -u.y)
    } else if y <= z {
        Vector3::new(-u.z, 0.0, u.x)
    } else {
        Vector3::new(u.y, -u.x, 0.0)
    };
    let e2 = u.cross(&e1);
    let (uu, e1e1) = (u.norm_squared(), e1.norm_squared());
    let mut h = Jacobian::<2>::default();
    h.set(
        Block::Theta,
        SMatrix::<f64, 2, 3>::from_rows(&[-e2.transpose(), (e1 * uu).transpose()]),
    );
    Measurement {
        h,
        innovation: SVector::<f64, 2>::new(e1.dot(innovation), e2.dot(innovation)),
        var: SVector::<f64, 2>::new(var * e1e1, var * e1e1 * uu),
    }
}

fn check(dt: f32, a: &SensorSample, b: &SensorSample) -> Result<(), JointSampleError> {
    if !(dt.is_finite() && dt > 0.0 && dt <= MAX_DT) {
        return Err(JointSampleError::BadDt);
    }
    for (s, side) in [(a, Side::A), (b, Side::B)] {
        if !s.gyro.iter().all(|g| g.is_finite() && g.abs() <= MAX_RATE) {
            return Err(JointSampleError::BadGyro(side));
        }
        if !s
            .accel
            .iter()
            .all(|v| v.is_finite() && v.abs() <= MAX_ACCEL)
        {
            return Err(JointSampleError::BadAccel(side));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_two_rows_across_u_update_as_the_three() {
        let noise = ProcessNoise {
            orientation: 1e-4,
            lever: 0.0,
            bias: 1e-6,
            accel_offset: 0.0,
        };
        let mut filter = RelativeFilter::new(
            UnitQuaternion::from_scaled_axis(Vector3::new(0.2, -0.4, 0.1)),
            Vector3::zeros(),
            Vector3::zeros(),
            0.5,
            0.0,
            0.01,
            0.0,
        );
        // Correlate θ with the biases, as a running filter has them.
        for _ in 0..50 {
            let (wa, wb) = (Vector3::new(0.3, -0.2, 0.5), Vector3::new(-0.1, 0.9, 0.2));
            filter.predict(&wa, &wb, 0.01, &noise);
        }
        let y = Vector3::new(0.3, -0.2, 0.45);
        // u least along x, y and z in turn (the three choices of e₁).
        for u in [
            Vector3::new(0.1, -9.5, 2.0),
            Vector3::new(3.0, 0.2, -8.0),
            Vector3::new(-6.0, 7.0, 0.5),
        ] {
            let mut h = Jacobian::<3>::default();
            h.set(Block::Theta, u.cross_matrix());
            let mut three = filter;
            assert!(three.update(&Measurement {
                h,
                innovation: y,
                var: SVector::<f64, 3>::repeat(0.09),
            }));
            let mut two = filter;
            assert!(two.update(&across(&u, &y, 0.09)));
            assert!(three.q.angle_to(&filter.q) > 1e-3, "the update moves q");
            assert!(two.q.angle_to(&three.q) < 1e-12);
            assert!((two.bias_a - three.bias_a).norm() < 1e-12);
            assert!((two.bias_b - three.bias_b).norm() < 1e-12);
            for block in [Block::Theta, Block::BiasA, Block::BiasB] {
                let (v2, v3) = (two.variance(block), three.variance(block));
                assert!(
                    (v2 - v3).norm() <= 1e-9 * v3.norm(),
                    "{block:?}: {v2} vs {v3}"
                );
            }
        }
    }
}
