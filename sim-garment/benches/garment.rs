//! The nine-board garment at 60 Hz on the full-body sequence, every board's node reading every
//! part and writing frames over the Tier-2 link: how much faster than real time it simulates.
//! Two node kinds: the stand-in `emitter::FrameEmitter`, and the real `firmware-tier1` node
//! booted through `sim_garment`. Figures: sim-bus/README.md.
#![allow(missing_docs)] // criterion_group! generates undocumented functions

use criterion::{criterion_group, criterion_main, Criterion};
use sim_bus::link::CountingSink;
use sim_bus::motions::FullBodySequence;
use sim_bus::{Garment, GarmentConfig, SimNode};
use sim_garment::{after_boot, boot_node, garment_node_config, BOOT_NS};
use std::time::Duration;

/// Simulated seconds per iteration.
const SIM_S: u64 = 10;

/// The real firmware node on every board: boot, then 10 s of ticks.
fn run_firmware(seed: u64) -> u64 {
    let g = Garment::new(
        FullBodySequence::default(),
        after_boot(GarmentConfig::<9>::new(seed)),
    );
    let mut nodes: Vec<_> = (0..9)
        .map(|i| boot_node(&g, i, garment_node_config(i)).unwrap())
        .collect();
    let mut ticking: Vec<_> = nodes
        .iter_mut()
        .map(|n| {
            move || {
                let _ = n.tick();
            }
        })
        .collect();
    let mut refs: Vec<&mut dyn SimNode> =
        ticking.iter_mut().map(|n| n as &mut dyn SimNode).collect();
    let mut out = CountingSink::default();
    g.run_until(BOOT_NS + SIM_S * 1_000_000_000, &mut refs, &mut out);
    out.bytes
}

/// The real-time factor directly: median of five timed runs.
fn report(name: &str, run: fn(u64) -> u64) {
    let mut times: Vec<f64> = (0..5)
        .map(|k| {
            let t = std::time::Instant::now();
            std::hint::black_box(run(100 + k));
            t.elapsed().as_secs_f64()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    let dt = times[2];
    println!(
        "{name}: {SIM_S} s simulated in {:.1} ms wall (median of 5) = {:.0}x real time",
        dt * 1e3,
        SIM_S as f64 / dt
    );
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("garment");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(8));
    group.bench_function("nine_boards_60hz_10s_firmware", |b| {
        b.iter(|| run_firmware(1))
    });
    group.finish();
    report("firmware nodes", run_firmware);
}

criterion_group!(benches, bench);
criterion_main!(benches);
