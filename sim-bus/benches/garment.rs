//! The nine-board garment at 60 Hz on the full-body sequence, with stand-in nodes reading every
//! part and writing frames over the Tier-2 link: how much faster than real time it simulates.
//! Figures: sim-bus/README.md.
#![allow(missing_docs)] // criterion_group! generates undocumented functions

use criterion::{criterion_group, criterion_main, Criterion};
use sim_bus::emitter::FrameEmitter;
use sim_bus::link::CountingSink;
use sim_bus::motions::FullBodySequence;
use sim_bus::{Garment, GarmentConfig, SimNode};
use std::time::Duration;

/// Simulated seconds per iteration.
const SIM_S: u64 = 10;

fn run_garment(seed: u64) -> u64 {
    let g = Garment::new(FullBodySequence::default(), GarmentConfig::<9>::new(seed));
    let bridge = g.link().config().bridge_address;
    let mut nodes = core::array::from_fn::<_, 9, _>(|i| {
        let h = g.node(i).unwrap();
        FrameEmitter::new(
            i as u8,
            h.sensor_bus,
            h.gyro_adc,
            h.link_bus,
            h.delay,
            bridge,
            6,
        )
    });
    let mut refs: [&mut dyn SimNode; 9] = nodes.each_mut().map(|n| n as &mut dyn SimNode);
    let mut out = CountingSink::default();
    // Start after the emitters' 0.5 s compass reset so the measured span is steady state.
    g.run_until(SIM_S * 1_000_000_000, &mut refs, &mut out);
    out.bytes
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("garment");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(8));
    group.bench_function("nine_boards_60hz_10s_full_body", |b| {
        b.iter(|| run_garment(1))
    });
    group.finish();
    // Report the real-time factor directly too (one timed run, after criterion's warm-up).
    let t = std::time::Instant::now();
    let bytes = run_garment(2);
    let dt = t.elapsed().as_secs_f64();
    println!(
        "garment: {SIM_S} s simulated in {:.3} s wall = {:.0}x real time ({bytes} bridge bytes)",
        dt,
        SIM_S as f64 / dt
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
