#![allow(missing_docs)]
//! Quaternion-filter updates per second for one sensor with 9-D samples
//! (`cargo bench -p fusion --bench quaternion`).
//!
//! 285.7 Hz (BROAD's rate) samples of a board turning about a slowly wandering axis at up to
//! ≈ 200 °/s in a homogeneous field (every sample takes the full path: strapdown, accelerometer
//! low-pass and correction, bias collection, disturbance checks, heading correction), then the
//! same with the magnetometer removed (6-D), and the offline smoother over the 9-D stream. Each
//! update is followed by `orientation()`, as
//! VQF's `updateBatch` returns one quaternion per sample.
use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use fusion::{ImuSample, OrientationEstimator, QuaternionFilter};
use nalgebra::{UnitQuaternion, Vector3};

fn samples(n: usize) -> Vec<ImuSample> {
    let dt = 0.0035f32;
    let gravity = Vector3::new(0.0, 0.0, 9.81f32);
    let field = Vector3::new(0.0, 20.0, -44.0f32);
    let mut q = UnitQuaternion::<f32>::identity();
    (0..n)
        .map(|i| {
            let t = i as f32 * dt;
            let w = Vector3::new(
                3.0 * (0.7 * t).sin(),
                2.0 * (1.1 * t).cos(),
                1.0 * (0.3 * t).sin(),
            );
            q *= UnitQuaternion::from_scaled_axis(w * dt);
            let a = q.inverse() * gravity;
            let m = q.inverse() * field;
            // A little deterministic "noise" so no branch sees exact zeros.
            let e = 1e-3 * ((i * 7919) % 101) as f32;
            ImuSample {
                dt,
                gyro: [w.x + e, w.y - e, w.z + 0.5 * e],
                accel: [a.x + e, a.y, a.z - e],
                compass: None,
                mag: Some([m.x, m.y + e, m.z]),
            }
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let data = samples(20_000);
    let six: Vec<ImuSample> = data.iter().map(|s| ImuSample { mag: None, ..*s }).collect();
    let mut g = c.benchmark_group("quaternion_filter");
    g.throughput(Throughput::Elements(data.len() as u64));
    for (name, input) in [("9-D", &data), ("6-D", &six)] {
        g.bench_function(name, |b| {
            let mut f = QuaternionFilter::default();
            b.iter(|| {
                // Like updateBatch: one orientation out per sample in.
                for s in input.iter() {
                    let _ = f.update(black_box(s));
                    black_box(f.orientation());
                }
            })
        });
    }
    // Offline: the whole stream smoothed (three filter passes and the mean), per sample.
    g.bench_function("9-D offline", |b| {
        let mut out = vec![UnitQuaternion::identity(); data.len()];
        b.iter(|| {
            let mut f = QuaternionFilter::default();
            fusion::quaternion::smooth(&mut f, black_box(&data), &mut out);
            black_box(out[data.len() / 2]);
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
