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
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};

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

/// One trial: its samples, joint type, lever arms and rate.
struct Trial {
    name: String,
    dof: JointDof,
    levers: LeverArms,
    dt: f32,
    pairs: Vec<(SensorSample, SensorSample)>,
}

fn data_dir() -> PathBuf {
    std::env::var_os("JOINT_DATA").map_or_else(
        || Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/joints"),
        PathBuf::from,
    )
}

/// `t,gx,gy,gz,ax,ay,az` rows of a gzipped CSV.
fn read_sensor(path: &Path) -> Result<Vec<SensorSample>, String> {
    let at = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    let file = std::fs::File::open(path).map_err(|e| at(&e))?;
    let mut out = Vec::new();
    for (i, line) in BufReader::new(flate2::read::GzDecoder::new(file))
        .lines()
        .enumerate()
        .skip(1)
    {
        let line = line.map_err(|e| at(&e))?;
        let v: Vec<f32> = line
            .split(',')
            .map(|x| x.trim().parse())
            .collect::<Result<_, _>>()
            .map_err(|e| at(&format!("line {}: {e}", i + 1)))?;
        if v.len() != 7 {
            return Err(at(&format!("line {}: {} fields, not 7", i + 1, v.len())));
        }
        out.push(SensorSample {
            gyro: [v[1], v[2], v[3]],
            accel: [v[4], v[5], v[6]],
        });
    }
    Ok(out)
}

/// The trials of `trials.json`, by name; `Ok(None)` where the data is not on the machine.
fn trials() -> Result<Option<Vec<Trial>>, String> {
    let dir = data_dir();
    let Ok(index) = std::fs::read_to_string(dir.join("trials.json")) else {
        return Ok(None);
    };
    let index: serde_json::Value =
        serde_json::from_str(&index).map_err(|e| format!("trials.json: {e}"))?;
    let Some(index) = index.as_object() else {
        return Err("trials.json: not an object".into());
    };
    let lever = |name: &str, v: &serde_json::Value| -> Result<[f32; 3], String> {
        let bad = || format!("trials.json: {name}: a lever arm is not three numbers");
        let a = v.as_array().filter(|a| a.len() == 3).ok_or_else(bad)?;
        let c = |i: usize| a[i].as_f64().map(|x| x as f32).ok_or_else(bad);
        Ok([c(0)?, c(1)?, c(2)?])
    };
    let mut out = Vec::new();
    for (name, m) in index {
        let dof = m["dof"]
            .as_u64()
            .and_then(|d| JointDof::from_count(u8::try_from(d).ok()?))
            .ok_or_else(|| format!("trials.json: {name}: dof is not 1, 2 or 3"))?;
        let rate = m["rate_hz"]
            .as_f64()
            .filter(|r| *r > 0.0)
            .ok_or_else(|| format!("trials.json: {name}: no positive rate_hz"))?;
        let a = read_sensor(&dir.join(format!("{name}.a.csv.gz")))?;
        let b = read_sensor(&dir.join(format!("{name}.b.csv.gz")))?;
        out.push(Trial {
            name: name.clone(),
            dof,
            levers: LeverArms {
                a: lever(name, &m["r_a_m"])?,
                b: lever(name, &m["r_b_m"])?,
            },
            dt: (1.0 / rate) as f32,
            pairs: a.into_iter().zip(b).collect(),
        });
    }
    out.sort_by(|x, y| x.name.cmp(&y.name));
    Ok(Some(out))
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
