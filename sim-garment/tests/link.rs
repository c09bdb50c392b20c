//! The Tier-2 link carrying the real firmware's frames: nine boards at 60 Hz collide and retry,
//! every byte is accounted for, a slow UART overflows the bridge's FIFO, line noise flips single
//! bits, and a seed reproduces the stream bit for bit. (The link on its own, without nodes, is
//! tested in sim-bus.)

use firmware_tier1::node::NodeStats;
use protocol::Decoder;
use sim_bus::link::{LinkConfig, TimedBytes};
use sim_bus::motions::{FullBodySequence, StillPose};
use sim_bus::truth::Motion;
use sim_bus::{Garment, GarmentConfig, SimNode};
use sim_garment::{after_boot, boot_node, garment_node_config, BOOT_NS};

/// Boot the real node on each of the nine boards and run until `end_ns`, in two calls to show a
/// run continues where it stopped.
fn run<M: Motion>(g: &Garment<M, 9>, end_ns: u64) -> (TimedBytes, Vec<NodeStats>) {
    let mut nodes: Vec<_> = (0..9)
        .map(|i| boot_node(g, i, garment_node_config(i)).unwrap())
        .collect();
    let mut out = TimedBytes::default();
    {
        let mut ticking: Vec<_> = nodes
            .iter_mut()
            .map(|n| {
                move || {
                    n.tick();
                }
            })
            .collect();
        let mut refs: Vec<&mut dyn SimNode> =
            ticking.iter_mut().map(|n| n as &mut dyn SimNode).collect();
        g.run_until(end_ns / 2, &mut refs, &mut out);
        g.run_until(end_ns, &mut refs, &mut out);
    }
    (out, nodes.iter().map(|n| *n.stats()).collect())
}

fn garment<M: Motion>(motion: M, config: GarmentConfig<9>) -> Garment<M, 9> {
    Garment::new(motion, after_boot(config))
}

/// Every byte the bridge received went out of the UART, was dropped, or is still queued.
fn assert_books_balance<M: Motion>(g: &Garment<M, 9>) {
    let s = g.link().stats();
    let queued = g.link().fifo_len() as u64 + g.link().staged_len() as u64;
    assert_eq!(
        s.uart_bytes + s.fifo_overflow_bytes + s.staging_overflow_bytes + queued,
        s.bytes_received,
        "{s:?}"
    );
}

/// Packets the decoder accepts from the stream.
fn decoded(bytes: &[u8]) -> u64 {
    let mut d = Decoder::new();
    d.feed(bytes).for_each(drop);
    d.stats().frames_accepted
}

#[test]
fn same_seed_same_bytes_and_times_different_seed_different_noise() {
    let stream = |seed| {
        run(
            &garment(FullBodySequence::default(), GarmentConfig::new(seed)),
            BOOT_NS + 3_000_000_000,
        )
        .0
    };
    let a = stream(11);
    assert!(a.bytes.len() > 9 * 60 * 2 * 20, "{} bytes", a.bytes.len());
    assert_eq!(
        a,
        stream(11),
        "same seed must reproduce the stream bit for bit"
    );
    assert_ne!(a.bytes, stream(12).bytes);
}

#[test]
fn nine_boards_at_60_hz_collide_sometimes_and_every_byte_is_accounted_for() {
    let g = garment(FullBodySequence::default(), GarmentConfig::new(2024));
    let (out, stats) = run(&g, BOOT_NS + 20_000_000_000);
    let s = g.link().stats();
    let delivered: u64 = stats.iter().map(|n| u64::from(n.delivered)).sum();
    let retries: u64 = stats.iter().map(|n| u64::from(n.retries)).sum();
    let dropped: u64 = stats
        .iter()
        .map(|n| u64::from(n.dropped_out_of_time + n.dropped_link_error))
        .sum();
    assert!(stats.iter().all(|n| n.device_faults == 0), "{stats:?}");
    // Phases drift through each other (oscillator errors): real collisions happen, retries work.
    assert!(s.arbitration_losses > 0 && s.waits > 0, "{s:?}");
    assert!(retries >= s.arbitration_losses, "{retries} retries, {s:?}");
    assert_eq!(dropped, 0);
    // Every tick delivered a packet: 9 boards × 60 Hz × 20 s, plus the boot announces.
    let data: u64 = stats.iter().map(|n| u64::from(n.data_packets)).sum();
    assert!(data > 9 * 60 * 20 - 9 && data <= 9 * 60 * 20 + 9, "{data}");
    let announces: u64 = stats.iter().map(|n| u64::from(n.announces)).sum();
    assert_eq!(announces, 9 * 3, "at boot, 10 s and 20 s");
    assert_eq!(s.frames, delivered + announces);
    assert_books_balance(&g);
    assert_eq!(
        s.staging_overflow_bytes + s.fifo_overflow_bytes,
        0,
        "115200 baud carries the garment"
    );
    assert_eq!(out.bytes.len() as u64, s.uart_bytes);
    // Bus time: each granted frame is START + address + 9 bits per byte + STOP at 400 kHz.
    assert_eq!(s.busy_ns, (s.frames * 11 + s.bytes_received * 9) * 2_500);
    // The UART never sends two bytes closer than one byte time; every frame out decodes.
    let byte_ns = LinkConfig::default().uart_byte_ns();
    assert!(out.times_ns.windows(2).all(|w| w[1] >= w[0] + byte_ns));
    assert!(
        decoded(&out.bytes) >= delivered - 9,
        "{} of {delivered}",
        decoded(&out.bytes)
    );
}

#[test]
fn too_low_a_baud_rate_overflows_the_bridge_fifo() {
    let mut cfg = GarmentConfig::<9>::new(5);
    cfg.link.baud = 9_600;
    cfg.link.fifo_capacity = 128;
    let g = garment(StillPose::default(), cfg);
    let (out, _) = run(&g, BOOT_NS + 5_000_000_000);
    let s = g.link().stats();
    // 960 bytes/s out against ~10 kB/s in.
    assert!(s.fifo_overflow_bytes > s.bytes_received / 2, "{s:?}");
    assert_eq!(s.fifo_high_water, 128);
    assert_books_balance(&g);
    // The UART ran flat out: about 960 bytes per second after the first frame arrived.
    let secs = (out.times_ns.last().unwrap() - out.times_ns[0]) as f64 * 1e-9;
    let rate = out.bytes.len() as f64 / secs;
    assert!((rate - 960.0).abs() < 10.0, "{rate} B/s");
}

#[test]
fn uart_line_noise_flips_single_bits_at_the_configured_rate() {
    let mut cfg = GarmentConfig::<9>::new(8);
    cfg.link.uart_corrupt_byte_rate = 0.01;
    let noisy = garment(StillPose::default(), cfg);
    let clean = garment(StillPose::default(), GarmentConfig::new(8));
    let (a, _) = run(&noisy, BOOT_NS + 3_000_000_000);
    let (b, _) = run(&clean, BOOT_NS + 3_000_000_000);
    assert_eq!(a.times_ns, b.times_ns, "noise changes bytes, not timing");
    let flipped: Vec<u8> = a
        .bytes
        .iter()
        .zip(&b.bytes)
        .map(|(x, y)| x ^ y)
        .filter(|d| *d != 0)
        .collect();
    assert!(flipped.iter().all(|d| d.count_ones() == 1));
    assert_eq!(
        noisy.link().stats().uart_corrupted_bytes,
        flipped.len() as u64
    );
    let rate = flipped.len() as f64 / a.bytes.len() as f64;
    assert!((0.006..0.014).contains(&rate), "{rate}");
    assert!(
        decoded(&a.bytes) < decoded(&b.bytes),
        "damaged frames are refused"
    );
}
