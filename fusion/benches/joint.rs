#![allow(missing_docs)]
//! Joint-estimator sample pairs per second (`cargo bench -p fusion --bench joint`), to compare
//! with MEKF-acc (`dfjimu`, compiled Cython) timed in Python on the same machine
//! (`docs/joint.md`).
//!
//! 50 Hz pairs of two segments turning about wandering axes with a flexing joint between them
//! (every sample takes the full path: prediction, joint-centre update, axis update), for the
//! three joint types, lever arms given and estimated.
use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use fusion::joint::{JointConfig, JointDof, JointEstimator, LeverArms, SensorSample};
use nalgebra::{UnitQuaternion, Vector3};

fn pairs(n: usize) -> Vec<(SensorSample, SensorSample)> {
    let dt = 0.02f32;
    let mut qa = UnitQuaternion::<f32>::identity();
    let mut qb = UnitQuaternion::<f32>::identity();
    let g = Vector3::new(0.0, 0.0, 9.81f32);
    (0..n)
        .map(|i| {
            let t = i as f32 * dt;
            let wa = Vector3::new(
                0.8 * (0.7 * t).sin(),
                0.5 * (1.1 * t).cos(),
                0.3 * (0.3 * t).sin(),
            );
            let wb = wa + Vector3::new(0.0, 2.0 * (2.0 * t).cos(), 0.0);
            qa *= UnitQuaternion::from_scaled_axis(wa * dt);
            qb *= UnitQuaternion::from_scaled_axis(wb * dt);
            let e = 1e-3 * ((i * 7919) % 101) as f32;
            let fa = qa.inverse() * g;
            let fb = qb.inverse() * g;
            (
                SensorSample {
                    gyro: [wa.x + e, wa.y, wa.z - e],
                    accel: [fa.x + e, fa.y, fa.z],
                },
                SensorSample {
                    gyro: [wb.x, wb.y + e, wb.z],
                    accel: [fb.x, fb.y - e, fb.z],
                },
            )
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let data = pairs(15_000);
    let levers = LeverArms {
        a: [-0.12, 0.0, 0.02],
        b: [0.15, 0.0, 0.02],
    };
    let mut group = c.benchmark_group("joint");
    group.throughput(Throughput::Elements(data.len() as u64));
    group.sample_size(20);
    for (name, dof, given) in [
        ("hinge, lever arms given", JointDof::Hinge, true),
        ("universal, lever arms given", JointDof::Universal, true),
        ("ball, lever arms given", JointDof::Ball, true),
        ("ball, lever arms estimated", JointDof::Ball, false),
    ] {
        group.bench_function(name, |b| {
            b.iter(|| {
                let mut est =
                    JointEstimator::new(JointConfig::DEFAULT, dof, given.then_some(levers))
                        .unwrap();
                for (sa, sb) in &data {
                    black_box(est.update(0.02, sa, sb).unwrap());
                }
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
