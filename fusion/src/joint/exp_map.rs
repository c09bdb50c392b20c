//! The rotation `Exp(v)` of a rotation vector, for the small steps of a 50–100 Hz filter.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// Half-angles up to which the series below is used, rad (a step of 0.3 rad: 15 rad/s at 50 Hz).
const SERIES_UP_TO: f64 = 0.15;

/// `Exp(v) = [cos(θ/2), sin(θ/2) v/θ]`, `θ = |v|`. For a small half-angle `x` both parts are
/// Taylor series in `x²` (both to `x¹⁰`): their first dropped terms, `x¹²/13!` and `x¹²/12!`,
/// are below 3·10⁻¹⁹ at `x = 0.15`, under f64's rounding, and the series needs no square root,
/// division or `sincos`. Larger angles take the library's closed form.
pub fn exp(v: &Vector3<f64>) -> UnitQuaternion<f64> {
    let x2 = 0.25 * v.norm_squared();
    if x2 > SERIES_UP_TO * SERIES_UP_TO {
        return UnitQuaternion::from_scaled_axis(*v);
    }
    // Estrin's scheme (pairs of terms, then `y²` and `y⁴` multiples, the small parts summed
    // first) with the factorials' reciprocals as constants: four multiplications deep instead
    // of Horner's ten, the filter's chain of dependent steps being what it waits on.
    let y = x2;
    let (y2, y4) = (y * y, y * y * (y * y));
    let sinc = (1.0 - y * (1.0 / 6.0))
        + (y2 * (1.0 / 120.0 - y * (1.0 / 5040.0))
            + y4 * (1.0 / 362_880.0 - y * (1.0 / 39_916_800.0)));
    let cos = (1.0 - y * 0.5)
        + (y2 * (1.0 / 24.0 - y * (1.0 / 720.0)) + y4 * (1.0 / 40_320.0 - y * (1.0 / 3_628_800.0)));
    let s = 0.5 * sinc;
    UnitQuaternion::new_unchecked(Quaternion::new(cos, s * v.x, s * v.y, s * v.z))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_closed_form_on_both_sides_of_the_switch() {
        for scale in [0.0, 1e-9, 1e-4, 0.01, 0.1, 0.29, 0.3, 0.31, 1.0, 3.0] {
            let v = Vector3::new(0.6, -0.48, 0.64) * scale;
            let ours = exp(&v);
            let closed = UnitQuaternion::from_scaled_axis(v);
            let d = (ours.into_inner() - closed.into_inner()).norm();
            assert!(d < 4e-16, "|v| = {scale}: {d}");
            assert!((ours.into_inner().norm() - 1.0).abs() < 4e-16);
        }
    }
}
