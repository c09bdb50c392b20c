//! Relative headings from the magnetometers, used only where the field agrees with itself.
//!
//! Each sensor's 6-axis filter has its own heading. Where two sensors see the same field, the
//! horizontal direction of the field in each filter's earth frame gives their relative heading
//! at every sample, whatever the magnetometer's unit or scale (only its direction is used; the
//! Kiel data are normalised, data README). A disturbed field (iron in the floor, a leg's
//! sensor nearer to it than the pelvis') shows as a relative heading that varies in time and as
//! dip angles that differ between the sensors: then the caller keeps its body-derived anchor.
//! The consistency test follows the idea of magnetic-disturbance rejection by comparing the
//! field's dip with the expected one (Roetenberg et al., IEEE TBME 52(3), 2005; here the other
//! sensor's dip is the reference), applied per recording, not per sample.

use nalgebra::{Matrix3, Vector3};

use super::hinge::wrap;

/// Largest circular spread (rad, RMS about the mean) of the relative heading over the
/// recording that is still taken as one field: 10°, twice the thigh–pelvis heading scatter the
/// body anchor allows for (feet turned out by up to ≈ 10° when standing; Perry, Gait Analysis,
/// 1992). An a-priori bound, not fitted.
pub const MAX_SPREAD: f64 = 10.0 * std::f64::consts::PI / 180.0;

/// Largest RMS difference of the two sensors' dip angles, rad (same reasoning: 10°).
pub const MAX_DIP_DIFF: f64 = 10.0 * std::f64::consts::PI / 180.0;

/// Least share of samples with a usable field in both sensors.
pub const MIN_SHARE: f64 = 0.5;

/// The field in one filter's earth frame: (heading of its horizontal part, dip below the
/// horizontal), rad; `None` without a sample or with a (nearly) vertical field.
fn field_angles(r: &Matrix3<f64>, m: &Option<Vector3<f64>>) -> Option<(f64, f64)> {
    let m = (*m)?;
    let n = m.norm();
    if !n.is_finite() || n <= 0.0 {
        return None;
    }
    let e = r * (m / n);
    let h = e.x.hypot(e.y);
    (h > 0.1).then(|| (e.y.atan2(e.x), (-e.z).atan2(h)))
}

/// What the field says of `b`'s heading relative to `a`'s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RelativeHeading {
    /// `Rz(heading)` turns `b`'s filter frame onto `a`'s, rad.
    pub heading: f64,
    /// RMS circular spread of the per-sample relative heading, rad.
    pub spread: f64,
    /// RMS difference of the dips, rad.
    pub dip_diff: f64,
    /// Share of samples used.
    pub share: f64,
}

impl RelativeHeading {
    /// Whether the field is one field for both sensors ([`MAX_SPREAD`], [`MAX_DIP_DIFF`],
    /// [`MIN_SHARE`]).
    pub fn consistent(&self) -> bool {
        self.spread <= MAX_SPREAD && self.dip_diff <= MAX_DIP_DIFF && self.share >= MIN_SHARE
    }
}

/// `b`'s heading relative to `a`'s from their fields (`r`: sensor → own earth; `m`: field,
/// sensor frame), over every sample both have. `None` when no sample has a usable field.
pub fn relative_heading(
    ra: &[Matrix3<f64>],
    ma: &[Option<Vector3<f64>>],
    rb: &[Matrix3<f64>],
    mb: &[Option<Vector3<f64>>],
) -> Option<RelativeHeading> {
    let n = ra.len().min(ma.len()).min(rb.len()).min(mb.len());
    let mut d = Vec::with_capacity(n);
    let mut dip2 = 0.0;
    for i in 0..n {
        if let (Some((ha, da)), Some((hb, db))) =
            (field_angles(&ra[i], &ma[i]), field_angles(&rb[i], &mb[i]))
        {
            // Rz(δ) turns b's field heading onto a's: δ = ha − hb.
            d.push(wrap(ha - hb));
            dip2 += (da - db).powi(2);
        }
    }
    if d.is_empty() {
        return None;
    }
    let (s, c) = d
        .iter()
        .fold((0.0, 0.0), |(s, c), x| (s + x.sin(), c + x.cos()));
    let mean = s.atan2(c);
    let spread = (d.iter().map(|x| wrap(x - mean).powi(2)).sum::<f64>() / d.len() as f64).sqrt();
    Some(RelativeHeading {
        heading: mean,
        spread,
        dip_diff: (dip2 / d.len() as f64).sqrt(),
        share: d.len() as f64 / n.max(1) as f64,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::import::hinge::rz;

    fn field() -> Vector3<f64> {
        // Earth field: north, dipping 65° (northern Germany).
        Vector3::new(65f64.to_radians().cos(), 0.0, -65f64.to_radians().sin())
    }

    /// Two sensors whose filter frames differ by 30° in heading: the field gives 30° back; a
    /// field disturbed at one of them (turning 60° along the walk) is refused.
    #[test]
    fn recovers_a_relative_heading_and_refuses_a_disturbed_field() {
        let n = 400;
        let (mut ra, mut rb, mut ma, mut mb, mut md) = (vec![], vec![], vec![], vec![], vec![]);
        for k in 0..n {
            let turn = rz(0.01 * k as f64); // the body turning: sensor → true earth
            let a_to_earth = turn; // a's filter frame is the true earth
            let b_off = rz(30f64.to_radians()); // b's filter frame = Rz(−30°)·true earth
            ra.push(a_to_earth);
            rb.push(b_off.transpose() * turn);
            let f = field();
            ma.push(Some(turn.transpose() * f * 0.9));
            mb.push(Some(turn.transpose() * f * 1.7)); // another scale: direction only
            let bent = rz((60.0 * k as f64 / n as f64).to_radians()) * f;
            md.push(Some(turn.transpose() * bent));
        }
        let h = relative_heading(&ra, &ma, &rb, &mb).unwrap();
        assert!((h.heading - 30f64.to_radians()).abs() < 1e-9, "{h:?}");
        assert!(h.consistent(), "{h:?}");
        let bad = relative_heading(&ra, &ma, &rb, &md).unwrap();
        assert!(!bad.consistent(), "{bad:?}");
        let none: Vec<Option<Vector3<f64>>> = vec![None; n];
        assert!(relative_heading(&ra, &ma, &rb, &none).is_none());
    }
}
