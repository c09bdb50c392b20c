//! The relative heading of two 6-axis orientation estimates across an approximate hinge
//! (knee, elbow), and the hinge's axis, from the gyros while the wearer moves.
//!
//! A 6-axis filter knows "up" but not north: each sensor's earth frame is its own, turned
//! about the vertical by an unknown heading. Across a hinge, the angular velocity of the
//! distal segment relative to the proximal one, seen in the proximal sensor's frame, lies
//! along the hinge axis — for the right relative heading only. So the heading is the one that
//! minimises the energy of that relative rate off its principal axis (the kinematic-constraint
//! idea of Laidig, Müller & Seel, "Automatic anatomical calibration for IMU-based elbow angle
//! measurement in disturbed magnetic fields", Current Directions in Biomedical Engineering
//! 3(2), 2017, and of Laidig et al., ICORR 2017; our own formulation and code). The rate about
//! the distal segment's long axis (tibial rotation, forearm pronation) is not the hinge and is
//! removed first. The principal axis of what is left is the hinge axis (Seel, Raisch & Schauer,
//! "IMU-based joint angle measurement for gait analysis", Sensors 14(4), 2014, sec. 3.1).

use nalgebra::{Matrix3, SymmetricEigen, Vector3};

/// One sensor's motion: orientation (sensor → its own earth frame) and gyro (sensor frame,
/// rad/s) at every sample.
#[derive(Debug, Clone)]
pub struct Track {
    /// Sensor → earth (up = z; heading the filter's own).
    pub r: Vec<Matrix3<f64>>,
    /// Angular rate, sensor frame, rad/s.
    pub gyro: Vec<Vector3<f64>>,
    /// Specific force, sensor frame, m/s².
    pub acc: Vec<Vector3<f64>>,
}

/// What [`fit_hinge`] found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HingeFit {
    /// Heading δ, rad: `Rz(δ)` turns the distal sensor's earth frame onto the proximal one's.
    pub heading: f64,
    /// The hinge axis, unit, in the proximal sensor's frame (sign arbitrary).
    pub axis: Vector3<f64>,
    /// Share of the relative rate's energy along the axis (1: a perfect hinge).
    pub on_axis: f64,
}

/// Rotation by `a` rad about the vertical (earth z).
pub fn rz(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// Energy moments of the relative rate for heading `d`: (Σ w wᵀ, w in the proximal frame).
fn moments(
    prox: &Track,
    distal_rate_earth: &[Vector3<f64>],
    distal_long_earth: &[Vector3<f64>],
    d: f64,
) -> Matrix3<f64> {
    let turn = rz(d);
    let mut m = Matrix3::zeros();
    for i in 0..prox.r.len() {
        let rt = prox.r[i].transpose() * turn;
        let mut w = rt * distal_rate_earth[i] - prox.gyro[i];
        let l = rt * distal_long_earth[i];
        w -= l * w.dot(&l);
        m += w * w.transpose();
    }
    m
}

/// The energy off the principal axis, and the principal axis with its share.
fn off_axis(m: &Matrix3<f64>) -> (f64, Vector3<f64>, f64) {
    let e = SymmetricEigen::new(*m);
    let k = e.eigenvalues.imax();
    let total = m.trace().max(1e-300);
    let top = e.eigenvalues[k];
    (total - top, e.eigenvectors.column(k).into(), top / total)
}

/// Fit the heading and axis of the hinge between `prox` and `distal` (same length). `long`
/// is the distal segment's long axis in its sensor frame. `None` when there is too little
/// motion to tell (total relative rate below 0.05 rad/s RMS).
pub fn fit_hinge(prox: &Track, distal: &Track, long: Vector3<f64>) -> Option<HingeFit> {
    let n = prox.r.len().min(distal.r.len());
    if n == 0 {
        return None;
    }
    let rate: Vec<Vector3<f64>> = (0..n).map(|i| distal.r[i] * distal.gyro[i]).collect();
    let long_e: Vec<Vector3<f64>> = (0..n).map(|i| distal.r[i] * long).collect();
    // Horizontal specific force of each sensor in its own earth frame, for telling the two
    // minima apart.
    let horizontal = |t: &Track, i: usize| {
        let a = t.r[i] * t.acc[i];
        Vector3::new(a.x, a.y, 0.0)
    };
    let (mut dot, mut cross) = (0.0, 0.0);
    for i in 0..n {
        let (a, b) = (horizontal(prox, i), horizontal(distal, i));
        dot += a.dot(&b);
        cross += a.x * b.y - a.y * b.x;
    }
    // Σ a·Rz(d) b = cos d Σ a·b − sin d Σ (a × b)_z.
    let agreement = |d: f64| d.cos() * dot - d.sin() * cross;
    let prox = Track {
        r: prox.r[..n].to_vec(),
        gyro: prox.gyro[..n].to_vec(),
        acc: Vec::new(),
    };
    let cost = |d: f64| {
        let m = moments(&prox, &rate, &long_e, d);
        (off_axis(&m).0, m.trace())
    };
    // 1° grid: the cost has two minima about 180° apart (both segments turning about one
    // horizontal axis fit it either way).
    let grid: Vec<(f64, f64, f64)> = (0..360)
        .map(|k| {
            let d = (k as f64 - 180.0).to_radians();
            let (off, total) = cost(d);
            (d, off, total)
        })
        .collect();
    let best = grid.iter().min_by(|a, b| a.1.total_cmp(&b.1))?;
    let far = grid
        .iter()
        .filter(|g| wrap(g.0 - best.0).abs() > std::f64::consts::FRAC_PI_2)
        .min_by(|a, b| a.1.total_cmp(&b.1))?;
    // Of the two, the true one: adjacent segments are carried along together, so their
    // horizontal accelerations agree under the true heading and oppose under the false one.
    let pick = if agreement(best.0) >= agreement(far.0) {
        best
    } else {
        far
    };
    tracing::debug!(
        best_deg = best.0.to_degrees(),
        best_off = best.1 / n as f64,
        best_total = best.2 / n as f64,
        far_deg = far.0.to_degrees(),
        far_off = far.1 / n as f64,
        far_total = far.2 / n as f64,
        best_agree = agreement(best.0) / n as f64,
        far_agree = agreement(far.0) / n as f64,
        "hinge heading minima"
    );
    if pick.2 / (n as f64) < 0.05 * 0.05 {
        return None;
    }
    // Golden-section refinement within ±1°.
    let (mut a, mut b) = (pick.0 - 1f64.to_radians(), pick.0 + 1f64.to_radians());
    let g = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..24 {
        let c = b - g * (b - a);
        let d = a + g * (b - a);
        if cost(c).0 < cost(d).0 {
            b = d;
        } else {
            a = c;
        }
    }
    let heading = wrap((a + b) / 2.0);
    let (_, axis, on_axis) = off_axis(&moments(&prox, &rate, &long_e, heading));
    Some(HingeFit {
        heading,
        axis,
        on_axis,
    })
}

/// An angle wrapped to (−π, π].
pub fn wrap(a: f64) -> f64 {
    let t = a.rem_euclid(std::f64::consts::TAU);
    if t > std::f64::consts::PI {
        t - std::f64::consts::TAU
    } else {
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    /// A thigh swinging about earth x with a shank flexing about the same axis; the shank's
    /// filter reports its own earth frame turned by 70° about the vertical.
    #[test]
    fn finds_the_heading_and_axis_of_a_swinging_hinge() {
        let (dt, n) = (0.005, 1200);
        let mut thigh = Track {
            r: vec![],
            gyro: vec![],
            acc: vec![],
        };
        let mut shank = Track {
            r: vec![],
            gyro: vec![],
            acc: vec![],
        };
        // Sensor mounting: thigh sensor turned 30° about its long axis, shank 100°.
        let mount_t = Rotation3::from_axis_angle(&Vector3::z_axis(), 0.5).into_inner();
        let mount_s = Rotation3::from_axis_angle(&Vector3::z_axis(), 1.7).into_inner();
        let offset = rz(70f64.to_radians());
        for i in 0..n {
            let t = i as f64 * dt;
            let w = std::f64::consts::TAU;
            let (hip, hip_rate) = (0.4 * (w * t).sin(), 0.4 * w * (w * t).cos());
            let (knee, knee_rate) = (0.5 + 0.5 * (w * t).cos(), -0.5 * w * (w * t).sin());
            let rot = |a: f64| Rotation3::from_axis_angle(&Vector3::x_axis(), a).into_inner();
            let rt = rot(hip) * mount_t;
            let rs = rot(hip - knee) * mount_s;
            // Both carried forward and back together (earth y).
            let carried = Vector3::new(0.0, 2.0 * (w * t).sin(), 9.81);
            thigh.acc.push(rt.transpose() * carried);
            shank.acc.push(rs.transpose() * carried);
            thigh.r.push(rt);
            thigh.gyro.push(rt.transpose() * Vector3::x() * hip_rate);
            shank.r.push(offset.transpose() * rs);
            shank
                .gyro
                .push(rs.transpose() * Vector3::x() * (hip_rate - knee_rate));
        }
        let fit = fit_hinge(&thigh, &shank, mount_s.transpose() * Vector3::z()).unwrap();
        assert!(
            wrap(fit.heading - 70f64.to_radians()).abs() < 0.2f64.to_radians(),
            "{fit:?}"
        );
        let axis_true = mount_t.transpose() * Vector3::x();
        assert!(fit.axis.dot(&axis_true).abs() > 0.9999, "{fit:?}");
        assert!(fit.on_axis > 0.999);
        // No motion: no fit.
        let still = Track {
            r: vec![Matrix3::identity(); 100],
            gyro: vec![Vector3::zeros(); 100],
            acc: vec![Vector3::z(); 100],
        };
        assert!(fit_hinge(&still, &still, Vector3::z()).is_none());
    }
}
