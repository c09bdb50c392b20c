//! The accelerometer fits against a seeded model of ADXL345 counts: the 6-parameter fit
//! recovers sensitivities within 1 % and offsets within 5 mg from method-D poses (issue 5);
//! the 9-parameter fit recovers cross-axis terms; degenerate inputs are refused.

mod common;

use common::Gauss;
use fusion::calibration::{AccelCalibration, FitError};

/// A part: counts = M⁻¹·(a + o) (the inverse of the calibration model), plus 1 LSB rms noise,
/// rounded, averaged over `n` samples per pose.
struct Part {
    cal: AccelCalibration,
}

impl Part {
    fn counts(&self, g_dir: [f64; 3], noise: &mut Gauss, n: usize) -> [f64; 3] {
        let s = self.cal.sensitivity_mg;
        let k = self.cal.cross_mg;
        let o = self.cal.offset_mg;
        let a = g_dir.map(|v| v * 1000.0);
        // Solve the lower-triangular M·c = a + o.
        let cx = (a[0] + o[0]) / s[0];
        let cy = (a[1] + o[1] - k[0] * cx) / s[1];
        let cz = (a[2] + o[2] - k[1] * cx - k[2] * cy) / s[2];
        let mut sum = [0.0; 3];
        for _ in 0..n {
            for (acc, c) in sum.iter_mut().zip([cx, cy, cz]) {
                *acc += (c + noise.sample()).round();
            }
        }
        sum.map(|v| v / n as f64)
    }
}

fn unit(v: [f64; 3]) -> [f64; 3] {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    v.map(|x| x / n)
}

/// Method B: the six axis extremes. Method C: slanted poses (gravity 30° and 60° from the
/// board plane at eight azimuths, both faces). Method D: B and C in equal numbers.
fn method_b() -> Vec<[f64; 3]> {
    vec![
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
    ]
}

fn method_c() -> Vec<[f64; 3]> {
    let mut v = Vec::new();
    for elev in [30f64, -30.0, 60.0, -60.0] {
        for k in 0..8 {
            let az = (k as f64 * 45.0 + 22.5).to_radians();
            let e = elev.to_radians();
            v.push(unit([e.cos() * az.cos(), e.cos() * az.sin(), e.sin()]));
        }
    }
    v
}

fn method_d() -> Vec<[f64; 3]> {
    // Equal numbers of each kind: the extremes repeated to match the 32 slanted poses... the
    // thesis used equal numbers; here 6 extremes × 5 repeats ≈ 30 against 32 slanted.
    let mut v = Vec::new();
    for _ in 0..5 {
        v.extend(method_b());
    }
    v.extend(method_c());
    v
}

fn part(seed: u64, cross: bool) -> Part {
    let mut g = Gauss::new(seed);
    let mut u =
        |lo: f64, hi: f64| lo + (hi - lo) * (0.5 + 0.5 * (g.sample() / 3.0).clamp(-1.0, 1.0));
    Part {
        cal: AccelCalibration {
            sensitivity_mg: [u(3.5, 4.3), u(3.5, 4.3), u(3.5, 4.3)],
            offset_mg: [u(-150.0, 150.0), u(-150.0, 150.0), u(-250.0, 250.0)],
            cross_mg: if cross {
                [u(-0.08, 0.08), u(-0.08, 0.08), u(-0.08, 0.08)]
            } else {
                [0.0; 3]
            },
        },
    }
}

#[test]
fn six_parameter_fit_recovers_part_from_method_d() {
    println!("\n  seed  s_x err%  s_y err%  s_z err%   o_x err  o_y err  o_z err [mg]");
    for seed in 1..=10u64 {
        let p = part(seed, false);
        let mut noise = Gauss::new(100 + seed);
        let poses: Vec<[f64; 3]> = method_d()
            .into_iter()
            .map(|g| p.counts(g, &mut noise, 50))
            .collect();
        let fit = AccelCalibration::fit_6(&poses).unwrap();
        let ds: Vec<f64> = (0..3)
            .map(|i| 100.0 * (fit.sensitivity_mg[i] / p.cal.sensitivity_mg[i] - 1.0))
            .collect();
        let dox: Vec<f64> = (0..3)
            .map(|i| fit.offset_mg[i] - p.cal.offset_mg[i])
            .collect();
        println!(
            "  {seed:<4}  {:>8.3}  {:>8.3}  {:>8.3}  {:>7.2}  {:>7.2}  {:>7.2}",
            ds[0], ds[1], ds[2], dox[0], dox[1], dox[2]
        );
        assert!(ds.iter().all(|d| d.abs() < 1.0), "seed {seed}: {ds:?}");
        assert!(dox.iter().all(|d| d.abs() < 5.0), "seed {seed}: {dox:?}");
    }
}

#[test]
fn nine_parameter_fit_recovers_cross_axis_terms() {
    let p = part(42, true);
    let mut noise = Gauss::new(43);
    let poses: Vec<[f64; 3]> = method_d()
        .into_iter()
        .map(|g| p.counts(g, &mut noise, 50))
        .collect();
    let nine = AccelCalibration::fit_9(&poses).unwrap();
    let six = AccelCalibration::fit_6(&poses).unwrap();
    for i in 0..3 {
        assert!(
            (nine.cross_mg[i] - p.cal.cross_mg[i]).abs() < 0.01,
            "{nine:?} vs {:?}",
            p.cal
        );
        assert!((nine.sensitivity_mg[i] / p.cal.sensitivity_mg[i] - 1.0).abs() < 0.01);
        assert!((nine.offset_mg[i] - p.cal.offset_mg[i]).abs() < 5.0);
    }
    // On a fresh still set the 9-parameter model fits |a| better than the 6-parameter one.
    let test: Vec<[f64; 3]> = method_c()
        .into_iter()
        .chain(method_b())
        .map(|g| p.counts(unit([g[0] + 0.1, g[1] - 0.2, g[2] + 0.05]), &mut noise, 50))
        .collect();
    let e9 = nine.magnitude_stats(&test).unwrap().rms_error;
    let e6 = six.magnitude_stats(&test).unwrap().rms_error;
    println!(
        "\n  rms | |a| − 1 g |: 6-param {:.2} mg, 9-param {:.2} mg",
        e6 * 1e3,
        e9 * 1e3
    );
    assert!(e9 < e6);
}

#[test]
fn degenerate_fits_are_refused() {
    let p = part(5, false);
    let mut noise = Gauss::new(6);
    let one = p.counts([0.0, 0.0, 1.0], &mut noise, 10);
    assert!(matches!(
        AccelCalibration::fit_6(&[one; 3]),
        Err(FitError::TooFewSamples { needed: 6, got: 3 })
    ));
    // Ten samples of one pose cannot separate sensitivity from offset.
    assert!(matches!(
        AccelCalibration::fit_6(&[one; 10]),
        Err(FitError::IllConditioned { .. })
    ));
    // Only ±z: x and y are undetermined.
    let pm_z = [one, p.counts([0.0, 0.0, -1.0], &mut noise, 10)];
    let poses: Vec<[f64; 3]> = pm_z.iter().cycle().take(12).copied().collect();
    assert!(matches!(
        AccelCalibration::fit_6(&poses),
        Err(FitError::IllConditioned { .. })
    ));
    let mut bad = vec![one; 8];
    bad[3][1] = f64::NAN;
    assert_eq!(AccelCalibration::fit_6(&bad), Err(FitError::NonFinite));
    assert!(matches!(
        AccelCalibration::fit_9(
            &method_b()
                .iter()
                .map(|g| p.counts(*g, &mut noise, 5))
                .collect::<Vec<_>>()
        ),
        Err(FitError::TooFewSamples { needed: 9, .. })
    ));
    let zeros = vec![[0.0; 3]; 12];
    assert!(AccelCalibration::fit_6(&zeros).is_err());
}
