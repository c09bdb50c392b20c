//! Issue 18's failure classes as single-sensor, BROAD-like simulated trials (285.7 Hz, one IMU
//! with a raw magnetometer, exact truth): slow rotation with small magnetometer calibration
//! errors, magnets attached 3, 4 and 5 cm from the sensor for part of the trial, fast rotation
//! with rest breaks, and translations. Each is run before (main's filter: no online hard-iron
//! fit, `tau_mag` 9 s) and after (the default filter), online and offline, and online with the
//! accelerometer stretch (`accel_trust_max` 4; off by default).
//!
//! `cargo test --release -p fusion --test broad_like -- --nocapture` prints the table.
//!
//! The magnet's board-fixed field is scaled from BROAD's 3-cm trial (a sphere fit over its
//! magnet phase gives |h| ≈ 13.9 µT) with the dipole's 1/d³: 5.9 µT at 4 cm, 3.0 µT at 5 cm.

mod common;

use common::{rms_inclination_error_deg, rms_orientation_error_deg, Gauss};
use fusion::{ImuSample, OrientationEstimator, QuaternionConfig, QuaternionFilter};
use nalgebra::{UnitQuaternion, Vector3};

const RATE: f32 = 2000.0 / 7.0;
const FIELD: f32 = 44.5;
const DIP_DEG: f32 = 65.0;

/// One trial's recipe.
#[derive(Clone, Copy)]
struct Trial {
    name: &'static str,
    duration: f32,
    /// Peak rate per axis, °/s (sum of three sinusoids per axis).
    rate_dps: f32,
    /// Rest for 5 s every this many seconds (0: never).
    rest_every: f32,
    /// Peak linear acceleration, m/s² (0: rotation only).
    accel: f32,
    /// Magnetometer scale errors (per axis, relative) and residual hard iron, µT.
    mag_scale: [f32; 3],
    mag_offset: [f32; 3],
    /// A magnet attached from `magnet_on` to `magnet_off` s with this board-fixed field, µT.
    magnet: [f32; 3],
    magnet_on: f32,
    magnet_off: f32,
}

const CALIBRATED: [f32; 3] = [1.0, 1.0, 1.0];

fn magnet(distance_cm: f32) -> [f32; 3] {
    // The direction BROAD's 3-cm fit found (mostly board z), 13.9 µT at 3 cm.
    let s = 13.9 * (3.0 / distance_cm).powi(3) / 14.09;
    [-2.1 * s, 0.8 * s, 13.9 * s]
}

fn trials() -> Vec<Trial> {
    let base = Trial {
        name: "",
        duration: 150.0,
        rate_dps: 30.0,
        rest_every: 0.0,
        accel: 0.0,
        mag_scale: [1.01, 0.99, 1.0],
        mag_offset: [0.3, -0.2, 0.3],
        magnet: [0.0; 3],
        magnet_on: 0.0,
        magnet_off: 0.0,
    };
    let with_magnet = |name, cm| Trial {
        name,
        rate_dps: 150.0,
        magnet: magnet(cm),
        magnet_on: 40.0,
        magnet_off: 100.0,
        ..base
    };
    vec![
        Trial {
            name: "slow rotation, mag cal. error",
            mag_scale: [1.02, 0.98, 1.01],
            mag_offset: [1.5, -1.0, 1.2],
            ..base
        },
        with_magnet("attached magnet 3 cm", 3.0),
        with_magnet("attached magnet 4 cm", 4.0),
        with_magnet("attached magnet 5 cm", 5.0),
        Trial {
            name: "fast rotation, rest breaks",
            rate_dps: 250.0,
            rest_every: 20.0,
            ..base
        },
        Trial {
            name: "slow translation",
            accel: 3.0,
            ..base
        },
        Trial {
            name: "fast translation",
            rate_dps: 80.0,
            accel: 10.0,
            ..base
        },
        Trial {
            name: "slow rotation, calibrated",
            mag_scale: CALIBRATED,
            mag_offset: [0.0; 3],
            ..base
        },
    ]
}

/// Angular rate (board axes, rad/s) and linear acceleration (ENU, m/s²) at time t.
fn motion(tr: &Trial, t: f32) -> (Vector3<f32>, Vector3<f32>) {
    let moving = if tr.rest_every > 0.0 {
        let p = t % tr.rest_every;
        p > 5.0
    } else {
        true
    };
    // Quiet at start and end (5 s), like BROAD's rest phases.
    let on = moving && t > 5.0 && t < tr.duration - 5.0;
    let f = |a: f32, b: f32, c: f32, ph: f32| {
        (a * t + ph).sin() * 0.5 + (b * t + 2.0 * ph).sin() * 0.3 + (c * t + 3.0 * ph).sin() * 0.2
    };
    let w = if on {
        tr.rate_dps.to_radians()
            * Vector3::new(
                f(0.7, 1.9, 3.1, 0.0),
                f(0.5, 1.3, 2.7, 1.0),
                f(0.9, 1.7, 3.7, 2.0),
            )
    } else {
        Vector3::zeros()
    };
    // Translation: a bounded back-and-forth (the acceleration of a sinusoidal position).
    let a = if on && tr.accel > 0.0 {
        tr.accel
            * Vector3::new(
                (2.1 * t).sin(),
                (1.7 * t + 1.0).sin(),
                0.5 * (2.9 * t).sin(),
            )
    } else {
        Vector3::zeros()
    };
    (w, a)
}

/// Samples and the truth (board → ENU) at each.
fn simulate(tr: &Trial, seed: u64) -> (Vec<ImuSample>, Vec<UnitQuaternion<f32>>) {
    let mut g = Gauss::new(seed);
    let dt = 1.0 / RATE;
    let n = (tr.duration * RATE) as usize;
    let dip = DIP_DEG.to_radians();
    let m_e = Vector3::new(0.0, FIELD * dip.cos(), -FIELD * dip.sin());
    let bias = Vector3::new(0.4f32, -0.3, 0.5).map(|b| b.to_radians());
    let mut q = UnitQuaternion::from_euler_angles(0.3, -0.2, 1.0);
    let (mut samples, mut truth) = (Vec::with_capacity(n), Vec::with_capacity(n));
    const SUB: usize = 8;
    for i in 0..n {
        let t0 = i as f32 * dt;
        let mut wsum = Vector3::zeros();
        for k in 0..SUB {
            let t = t0 + (k as f32 + 0.5) * dt / SUB as f32;
            let (w, _) = motion(tr, t);
            q *= UnitQuaternion::from_scaled_axis(w * (dt / SUB as f32));
            // Products of unit quaternions drift off unit length in f32.
            q.renormalize();
            wsum += w;
        }
        let t = t0 + dt;
        let (_, a_lin) = motion(tr, t);
        let gyro = wsum / SUB as f32 + bias + g.vec3(0.004);
        let accel = q.inverse() * (Vector3::new(0.0, 0.0, 9.81) + a_lin) + g.vec3(0.05);
        let mut m = q.inverse() * m_e;
        for j in 0..3 {
            m[j] = m[j] * tr.mag_scale[j] + tr.mag_offset[j];
        }
        if t >= tr.magnet_on && t < tr.magnet_off {
            m += Vector3::from(tr.magnet);
        }
        m += g.vec3(0.8);
        samples.push(ImuSample {
            dt,
            gyro: gyro.into(),
            accel: accel.into(),
            compass: None,
            mag: Some(m.into()),
        });
        truth.push(q);
    }
    (samples, truth)
}

/// Total and inclination RMS error (°) after the first 5 s.
fn rms(est: &[UnitQuaternion<f32>], truth: &[UnitQuaternion<f32>]) -> [f32; 2] {
    let skip = (5.0 * RATE) as usize;
    [
        rms_orientation_error_deg(est, truth, skip),
        rms_inclination_error_deg(est, truth, skip),
    ]
}

fn online(config: QuaternionConfig, samples: &[ImuSample]) -> Vec<UnitQuaternion<f32>> {
    let mut f = QuaternionFilter::new(config).unwrap();
    samples
        .iter()
        .map(|s| {
            f.update(s).unwrap();
            f.orientation()
        })
        .collect()
}

fn offline(config: QuaternionConfig, samples: &[ImuSample]) -> Vec<UnitQuaternion<f32>> {
    let mut f = QuaternionFilter::new(config).unwrap();
    let mut out = vec![UnitQuaternion::identity(); samples.len()];
    fusion::quaternion::smooth(&mut f, samples, &mut out);
    out
}

/// (before online, after online, after offline, after with the accelerometer stretch) per
/// trial, seed 1, each [total, inclination].
fn table() -> Vec<(&'static str, [[f32; 2]; 4])> {
    // Main's filter before issue 18: no hard-iron fit, tau_mag 9 s.
    let before = QuaternionConfig {
        hard_iron: false,
        tau_mag: 9.0,
        ..QuaternionConfig::DEFAULT
    };
    let after = QuaternionConfig::DEFAULT;
    let stretch = QuaternionConfig {
        accel_trust_max: 4.0,
        ..after
    };
    let rows: Vec<_> = trials()
        .iter()
        .map(|tr| {
            let (s, truth) = simulate(tr, 1);
            let r = [
                rms(&online(before, &s), &truth),
                rms(&online(after, &s), &truth),
                rms(&offline(after, &s), &truth),
                rms(&online(stretch, &s), &truth),
            ];
            (tr.name, r)
        })
        .collect();
    println!("total / inclination RMS error after 5 s, °");
    println!(
        "{:32} {:>13} {:>13} {:>13} {:>13}",
        "trial (seed 1)", "before", "after", "offline", "stretch"
    );
    for (n, r) in &rows {
        let f = |e: [f32; 2]| format!("{:5.2} / {:5.2}", e[0], e[1]);
        println!(
            "{n:32} {:>13} {:>13} {:>13} {:>13}",
            f(r[0]),
            f(r[1]),
            f(r[2]),
            f(r[3])
        );
    }
    rows
}

#[test]
fn failure_classes_before_and_after() {
    let rows = table();
    // Total errors: before, after, offline, after with the stretch.
    let get = |name: &str| {
        let r = rows.iter().find(|(n, _)| *n == name).unwrap().1;
        [r[0][0], r[1][0], r[2][0], r[3][0]]
    };
    for (n, r) in &rows {
        let r = [r[0][0], r[1][0], r[2][0], r[3][0]];
        assert!(r.iter().all(|v| v.is_finite()), "{n}: {r:?}");
        // Offline is never much worse than online (3 cm about level; elsewhere better).
        assert!(
            r[2] < 1.5 * r[1],
            "{n}: offline {} vs online {}",
            r[2],
            r[1]
        );
    }
    // Bounds about 1.5x the values measured when this test was written (seed 1).
    // The 4-cm magnet is the class that failed on unseen BROAD trials, and it fails here too
    // without the hard-iron fit (2.16°, against 0.76° at 3 cm, where the gates reject all of it).
    let m4 = get("attached magnet 4 cm");
    assert!(m4[0] > 1.6, "the failure is no longer reproduced: {m4:?}");
    assert!(m4[1] < 1.5 && m4[1] < 0.6 * m4[0], "4 cm: {m4:?}");
    let m5 = get("attached magnet 5 cm");
    assert!(m5[1] < 0.9 && m5[1] < 0.6 * m5[0], "5 cm: {m5:?}");
    let m3 = get("attached magnet 3 cm");
    assert!(m3[1] < 0.75, "3 cm: {m3:?}");
    let calibrated = get("slow rotation, calibrated");
    assert!(calibrated[1] < 0.3, "calibrated: {calibrated:?}");
    let rests = get("fast rotation, rest breaks");
    assert!(rests[1] < 0.6, "rest breaks: {rests:?}");
    // Translations: the low-pass passes ≈ 1/(ωτ)² of a back-and-forth; stretching τ while the
    // body is being accelerated keeps it out (fast 7.85° → 0.90°, slow 1.65° → 0.83°).
    let fast = get("fast translation");
    assert!(
        fast[3] < 1.4 && fast[3] < 0.3 * fast[1],
        "fast translation: {fast:?}"
    );
    let slow = get("slow translation");
    assert!(
        slow[3] < 1.25 && slow[3] < 0.7 * slow[1],
        "slow translation: {slow:?}"
    );
}
