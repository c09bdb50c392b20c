#![allow(missing_docs)]
//! Joint-estimator sample pairs per second (`cargo bench -p fusion --bench joint`), to compare
//! with MEKF-acc (`dfjimu`, compiled Cython) timed on the same trials in Python on the same
//! machine (`python3 fusion/benches/joint_mekf_acc.py`, `docs/joint.md`).
//!
//! - `joint-trials`: the five real trials of `../shared/data/joints` (or `$JOINT_DATA`), each
//!   with its own joint type, lever arms given (as MEKF-acc has them) and estimated; the
//!   figures the docs quote. Skipped, with a note, where the data is not on the machine.
//! - `joint-synthetic`: 50 Hz pairs of two segments turning about wandering axes, for machines
//!   without the data. Its relative rate is never a clean hinge, so the hinge's axis update is
//!   rarely taken there: it underestimates the hinge's cost.
#[path = "../examples/joint_data/mod.rs"]
mod joint_data;

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use fusion::joint::{JointConfig, JointDof, JointEstimator, LeverArms, SensorSample};
use nalgebra::{UnitQuaternion, Vector3};

fn synthetic(n: usize) -> Vec<(SensorSample, SensorSample)> {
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

/// One pass of the estimator over the pairs (a rejected pair is counted as processed: the
/// trials have none).
fn run(
    dof: JointDof,
    levers: Option<LeverArms>,
    dt: f32,
    pairs: &[(SensorSample, SensorSample)],
) -> usize {
    let Ok(mut est) = JointEstimator::new(JointConfig::DEFAULT, dof, levers) else {
        return 0;
    };
    pairs
        .iter()
        .filter(|(sa, sb)| black_box(est.update(dt, sa, sb)).is_ok())
        .count()
}

use joint_data::{data_dir, trials};

fn bench(c: &mut Criterion) {
    match trials() {
        Ok(Some(trials)) => {
            let mut group = c.benchmark_group("joint-trials");
            group.sample_size(20);
            for t in &trials {
                group.throughput(Throughput::Elements(t.pairs.len() as u64));
                for (mode, levers) in [("given", Some(t.levers)), ("estimated", None)] {
                    let name = format!("{} {:?}, lever arms {mode}", t.name, t.dof);
                    group.bench_function(name, |b| b.iter(|| run(t.dof, levers, t.dt, &t.pairs)));
                }
            }
            group.finish();
        }
        Ok(None) => eprintln!(
            "joint-trials skipped: no {} (set JOINT_DATA)",
            data_dir().join("trials.json").display()
        ),
        Err(e) => eprintln!("joint-trials skipped: {e}"),
    }
    let data = synthetic(15_000);
    let levers = LeverArms {
        a: [-0.12, 0.0, 0.02],
        b: [0.15, 0.0, 0.02],
    };
    let mut group = c.benchmark_group("joint-synthetic");
    group.throughput(Throughput::Elements(data.len() as u64));
    group.sample_size(20);
    for (name, dof, given) in [
        ("hinge, lever arms given", JointDof::Hinge, true),
        ("universal, lever arms given", JointDof::Universal, true),
        ("ball, lever arms given", JointDof::Ball, true),
        ("ball, lever arms estimated", JointDof::Ball, false),
    ] {
        let levers = given.then_some(levers);
        group.bench_function(name, |b| b.iter(|| run(dof, levers, 0.02, &data)));
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
