//! Thesis-filter updates per second for one sensor (`cargo bench -p fusion`).
//!
//! A 30 Hz stream with a compass reading every third sample (the garment's 10 Hz), the Kalman
//! filter on, and slowly varying rates so roll sweeps all quadrants of eq. 4.5.
use criterion::{black_box, criterion_main, Criterion, Throughput};
use fusion::{
    CompassReading, GyroMapping, ImuSample, OrientationEstimator, ThesisConfig, ThesisFilter,
};
use protocol::{CompassFrame, CompassWords};

fn samples(n: usize) -> Vec<ImuSample> {
    (0..n)
        .map(|i| {
            let t = i as f32 / 30.0;
            let mut s = ImuSample::gyro_only(
                1.0 / 30.0,
                [
                    2.0 * (0.7 * t).sin(),
                    1.5 * (1.1 * t).cos(),
                    0.8 * (0.3 * t).sin(),
                ],
            );
            if i % 3 == 0 {
                s.compass = Some(CompassReading {
                    words: CompassWords {
                        heading: ((i * 37) % 3600) as u16,
                        pitch: ((i * 13) % 1200) as i16 - 600,
                        roll: ((i * 71) % 3600) as i16 - 1800,
                    },
                    frame: if i % 60 < 30 {
                        CompassFrame::Level
                    } else {
                        CompassFrame::UprightFront
                    },
                });
            }
            s
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let data = samples(3000);
    let mut g = c.benchmark_group("thesis_filter");
    g.throughput(Throughput::Elements(data.len() as u64));
    for (name, config, compass) in [
        ("eq4.6+kalman, 10 Hz compass", ThesisConfig::default(), true),
        ("eq4.6+kalman, gyro only", ThesisConfig::default(), false),
        (
            "exact-zyx+kalman, 10 Hz compass",
            ThesisConfig {
                mapping: GyroMapping::ExactZyx,
                ..ThesisConfig::default()
            },
            true,
        ),
    ] {
        let data: Vec<ImuSample> = data
            .iter()
            .map(|s| ImuSample {
                compass: if compass { s.compass } else { None },
                ..*s
            })
            .collect();
        g.bench_function(name, |b| {
            let mut f = ThesisFilter::new(config).unwrap();
            b.iter(|| {
                for s in &data {
                    let _ = f.update(black_box(s));
                }
                black_box(f.heading_pitch_roll())
            })
        });
    }
    g.finish();
}

#[allow(missing_docs)] // the macro's generated fn
mod group {
    criterion::criterion_group!(benches, super::bench);
}
use group::benches;
criterion_main!(benches);
