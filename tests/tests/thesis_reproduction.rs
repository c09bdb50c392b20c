//! The thesis' ch. 5 reproductions (`tier2 reproduce`), asserted: every rig runs the real
//! firmware node on its simulated boards, the frames cross the bridge and the daemon's decoder,
//! trackers and thesis filter produce the estimates. Bounds are about 1.5× what the current
//! build measures (docs/results.md), so a regression of half as much again fails; where the
//! thesis states a figure, it is asserted too.

use tier2_sim::reproduce::tables;

#[test]
fn table_5_1_bike_wheel() {
    let t = tables::table_5_1().unwrap();
    assert_eq!(t.rows.len(), 7, "0, ±30, ±60, ±90°");
    // Measured 2.61° against the expectation and 2.66° against truth; thesis: under 10°.
    assert!(t.worst_thesis_deg < 4.0, "{:.2}°", t.worst_thesis_deg);
    assert!(t.worst_truth_deg < 4.0, "{:.2}°", t.worst_truth_deg);
    // The starting hold is the reference: no error against itself.
    assert!(t.rows[0].1.err_thesis_deg < 0.05, "{:?}", t.rows[0]);
    for (dp, h) in &t.rows {
        // The measured pitch follows the wheel within the error bound.
        let pitch = h.measured_hpr_deg[1];
        assert!(
            (pitch - dp).abs() < 4.0,
            "Δpitch {dp}: measured {pitch:.2}°"
        );
    }
}

#[test]
fn table_5_2_hinged_joint() {
    let t = tables::table_5_2().unwrap();
    assert_eq!(t.rows.len(), 20, "5 headings × 4 pitches");
    let [[upper_e, upper_t], [lower_e, lower_t]] = t.worst;
    // Measured: upper 2.60° / 3.18°, lower 2.45° / 3.71°. Thesis: upper under 3°, lower 11.4°.
    assert!(upper_e < 3.0, "upper {upper_e:.2}° against the thesis' 3°");
    assert!(upper_t < 4.8, "upper {upper_t:.2}° against truth");
    assert!(lower_e < 3.7, "lower {lower_e:.2}° (thesis 11.4°)");
    assert!(lower_t < 5.6, "lower {lower_t:.2}° against truth");
}

#[test]
fn sec_5_3_kalman_on_and_off() {
    let k = tables::sec_5_3().unwrap();
    assert_eq!(k.len(), 3);
    // Measured limb RMS with the Kalman filter: 2.01°, 3.28°, 1.82°.
    for (effect, bound) in k.iter().zip([3.0, 4.9, 2.7]) {
        for s in [&effect.with_kalman, &effect.without_kalman] {
            assert!(s.samples > 100, "{}: {} samples", effect.test, s.samples);
            assert!(s.max_deg >= s.rms_deg && s.rms_deg >= s.mean_deg && s.mean_deg > 0.0);
            assert!(s.rms_deg < bound, "{}: {:.2}°", effect.test, s.rms_deg);
        }
        // The thesis found the filter improved its own readings by a few percent; on the
        // simulated yardstick it changes them by +2.5 to +5.8 % (docs/results.md): small
        // either way, and reported as measured.
        assert!(
            effect.change_pct().abs() < 9.0,
            "{}: {:+.1} %",
            effect.test,
            effect.change_pct()
        );
    }
}

#[test]
fn table_5_4_accelerometer_calibration_methods() {
    let t = tables::table_5_4().unwrap();
    let names: Vec<&str> = t.methods.iter().map(|m| m.name).collect();
    assert_eq!(names, ["A", "B", "C", "D"]);
    assert!(t.test_samples > 500, "{}", t.test_samples);
    let spread = |i: usize| t.methods[i].magnitude.max - t.methods[i].magnitude.min;
    // What the simulation reproduces of Table 5.4: every fitted method narrows the datasheet's
    // spread around 1 g (measured 0.096 g → 0.023 g) and keeps the mean within 1 % of 1 g, and
    // B and D differ very little. C's penalty is not reproduced: sim-bus' ADXL345 is exactly
    // the 6-parameter model, so slanted poses determine it as well as the extremes do.
    for (i, m) in t.methods.iter().enumerate().skip(1) {
        assert!(
            spread(i) < 0.35 * spread(0),
            "{} {:.4} vs A {:.4}",
            m.name,
            spread(i),
            spread(0)
        );
        assert!((m.magnitude.mean - 1.0).abs() < 0.01);
    }
    assert!((spread(1) / spread(3) - 1.0).abs() < 0.1);
}

#[test]
fn over_the_top_switches_compass_frames_and_stays_bounded() {
    let o = tables::over_the_top().unwrap();
    // The firmware's node switched the HMC6343 to upright front above |pitch| 60° (sec. 4.4):
    // 26 of 140 readings.
    assert!(
        o.upright_readings > 15,
        "{} upright readings",
        o.upright_readings
    );
    assert!(o.upright_readings < o.compass_readings);
    // Measured limb RMS 8.27°, max 23.3°.
    assert!(o.errors.rms_deg < 12.4, "{:.2}°", o.errors.rms_deg);
    assert!(o.errors.max_deg < 35.0, "{:.2}°", o.errors.max_deg);
}
