//! The Tier-2 link: multi-master arbitration, busy-bus waits, bridge FIFO overflow, UART timing
//! and byte accounting.

use embedded_hal::i2c::{Error as _, ErrorKind, I2c, NoAcknowledgeSource};
use sim_bus::clock::SimClock;
use sim_bus::emitter::{EmitterStats, FrameEmitter};
use sim_bus::link::{LinkConfig, Tier2Link, TimedBytes};
use sim_bus::motions::{FullBodySequence, StillPose};
use sim_bus::{Garment, GarmentConfig, SimNode};

const BRIDGE: u8 = sim_bus::link::DEFAULT_BRIDGE_ADDRESS;

#[test]
fn two_masters_starting_together_one_loses_and_retries() {
    let link = Tier2Link::new(LinkConfig::at_bitrate(100_000));
    let (c0, c1) = (SimClock::new(), SimClock::new());
    let (mut m0, mut m1) = (link.master(&c0), link.master(&c1));
    let f0 = [0xA5, 0, 7, 1, 0x10];
    let f1 = [0xA5, 1, 7, 1, 0x10];
    m0.write(BRIDGE, &f0).unwrap();
    // 10 µs bit time: START + address + 5 bytes + STOP = 56 bits = 560 µs.
    assert_eq!(c0.now_ns(), 560_000);
    c1.set_ns(5_000); // half a bit later: inside the arbitration window
    let e = m1.write(BRIDGE, &f1).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::ArbitrationLoss);
    // The frames differ first in byte 1's lowest bit: lost at bit 1 + 9 + 9 + 8 = 27.
    assert_eq!(c1.now_ns(), 5_000 + 27 * 10_000);
    // Retry: the bus is busy until 560 µs, then t_BUF (4.7 µs), then its own 560 µs.
    m1.write(BRIDGE, &f1).unwrap();
    assert_eq!(c1.now_ns(), 560_000 + 4_700 + 560_000);
    let s = link.stats();
    assert_eq!(
        (s.arbitration_losses, s.waits, s.frames, s.transactions),
        (1, 1, 2, 2)
    );
    assert_eq!(s.busy_ns, 2 * 560_000);
}

#[test]
fn a_master_starting_after_the_window_waits_instead_of_colliding() {
    let link = Tier2Link::new(LinkConfig::default()); // 400 kHz, 2.5 µs window
    let (c0, c1) = (SimClock::new(), SimClock::new());
    link.master(&c0).write(BRIDGE, &[1, 2, 3]).unwrap();
    c1.set_ns(2_501);
    link.master(&c1).write(BRIDGE, &[4, 5, 6]).unwrap();
    let dur = (2 + 9 + 27) * 2_500;
    assert_eq!(c1.now_ns(), dur + 1_300 + dur);
    assert_eq!(link.stats().arbitration_losses, 0);
    assert_eq!(link.stats().waits, 1);
    // Nothing overlaps: staged arrival times are strictly increasing.
    let mut out = TimedBytes::default();
    link.settle(u64::MAX / 2, &mut out);
    assert_eq!(out.bytes, [1, 2, 3, 4, 5, 6]);
    assert!(out
        .times_ns
        .windows(2)
        .all(|w| w[1] - w[0] >= LinkConfig::default().uart_byte_ns()));
}

#[test]
fn bridge_answers_only_writes_to_its_address() {
    let link = Tier2Link::new(LinkConfig::default());
    let c = SimClock::new();
    let mut m = link.master(&c);
    let nack = ErrorKind::NoAcknowledge(NoAcknowledgeSource::Address);
    assert_eq!(m.write(0x10, &[1, 2]).unwrap_err().kind(), nack);
    let mut b = [0u8; 4];
    assert_eq!(m.read(BRIDGE, &mut b).unwrap_err().kind(), nack);
    assert_eq!(m.write_read(BRIDGE, &[1], &mut b).unwrap_err().kind(), nack);
    m.write(BRIDGE, &[]).unwrap(); // address-only write: acknowledged, no bytes
    let s = link.stats();
    assert_eq!((s.nacks, s.frames, s.bytes_received), (3, 1, 0));
    // A NACKed transaction still occupied the bus for START + address + STOP.
    assert_eq!(s.busy_ns, 3 * 11 * 2_500 + 11 * 2_500);
}

type Emitter<'a> = FrameEmitter<
    sim_bus::i2c::SensorBus<'a>,
    sim_bus::garment::GyroPairAdc<'a>,
    sim_bus::link::LinkBus<'a>,
    sim_bus::clock::SimDelay<'a>,
>;

fn emitters<M: sim_bus::truth::Motion>(g: &Garment<M, 9>) -> [Emitter<'_>; 9] {
    let bridge = g.link().config().bridge_address;
    core::array::from_fn(|i| {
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
    })
}

fn run<M: sim_bus::truth::Motion>(
    g: &Garment<M, 9>,
    seconds: u64,
) -> (TimedBytes, [EmitterStats; 9]) {
    let mut nodes = emitters(g);
    let mut out = TimedBytes::default();
    {
        let mut refs: [&mut dyn SimNode; 9] = nodes.each_mut().map(|n| n as &mut dyn SimNode);
        g.run_until(seconds * 1_000_000_000, &mut refs, &mut out);
    }
    (out, nodes.map(|n| n.stats))
}

/// Split the emitters' stream into frames and check each one's checksum.
fn frames(bytes: &[u8]) -> usize {
    let mut i = 0;
    let mut n = 0;
    while i + 5 <= bytes.len() {
        assert_eq!(bytes[i], 0xA5, "frame start at {i}");
        let len = bytes[i + 4] as usize;
        let end = i + 5 + len;
        if end >= bytes.len() {
            break;
        }
        let x = bytes[i..end].iter().fold(0u8, |a, b| a ^ b);
        assert_eq!(x, bytes[end], "checksum of frame at {i}");
        i = end + 1;
        n += 1;
    }
    n
}

#[test]
fn nine_boards_at_60_hz_collide_sometimes_and_every_byte_is_accounted_for() {
    let g = Garment::new(FullBodySequence::default(), GarmentConfig::<9>::new(2024));
    let (out, stats) = run(&g, 20);
    let s = g.link().stats();
    let sent: u64 = stats.iter().map(|e| e.bytes_sent).sum();
    let frames_sent: u64 = stats.iter().map(|e| e.frames_sent).sum();
    let losses: u64 = stats.iter().map(|e| e.arbitration_losses).sum();
    let dropped: u64 = stats.iter().map(|e| e.frames_dropped).sum();
    println!("link over 20 s: {s:?}; emitter losses {losses}, dropped {dropped}");
    assert!(stats.iter().all(|e| e.sensor_errors == 0), "{stats:?}");
    // Phases drift through each other (oscillator errors): real collisions happen, retries work.
    assert!(s.arbitration_losses > 0 && s.waits > 0, "{s:?}");
    assert_eq!(losses, s.arbitration_losses);
    assert_eq!(dropped, 0);
    // Every tick produced a frame (9 boards × 60 Hz × 20 s, less the 0.51 s init of each).
    assert!(
        frames_sent > 9 * 60 * 19 && frames_sent <= 9 * 60 * 20 + 9,
        "{frames_sent}"
    );
    // Bytes: what the masters sent = what the bridge received = UART + dropped + still queued.
    assert_eq!(s.frames, frames_sent);
    assert_eq!(s.bytes_received, sent);
    assert_eq!(
        s.uart_bytes
            + s.fifo_overflow_bytes
            + g.link().fifo_len() as u64
            + g.link().staged_len() as u64
            + s.staging_overflow_bytes,
        sent
    );
    assert_eq!(s.staging_overflow_bytes, 0);
    assert_eq!(out.bytes.len() as u64, s.uart_bytes);
    assert_eq!(
        s.fifo_overflow_bytes, 0,
        "115200 baud carries the stand-in's 11.3 kB/s"
    );
    // Bus time: each granted frame is START + address + 9 bits per byte + STOP at 400 kHz.
    assert_eq!(s.busy_ns, (frames_sent * 11 + sent * 9) * 2_500);
    // The UART never sends two bytes closer than one byte time, and the stream is whole frames.
    let byte_ns = LinkConfig::default().uart_byte_ns();
    assert!(out.times_ns.windows(2).all(|w| w[1] >= w[0] + byte_ns));
    assert!(frames(&out.bytes) as u64 >= frames_sent - 9);
}

#[test]
fn too_low_a_baud_rate_overflows_the_bridge_fifo() {
    let mut cfg = GarmentConfig::<9>::new(5);
    cfg.link.baud = 9_600;
    cfg.link.fifo_capacity = 128;
    let g = Garment::new(StillPose::default(), cfg);
    let (out, stats) = run(&g, 5);
    let s = g.link().stats();
    let sent: u64 = stats.iter().map(|e| e.bytes_sent).sum();
    println!("9600 baud: {s:?}");
    // 960 bytes/s out against ~11 kB/s in.
    assert!(s.fifo_overflow_bytes > sent / 2, "{s:?}");
    assert_eq!(s.fifo_high_water, 128);
    assert_eq!(
        s.uart_bytes
            + s.fifo_overflow_bytes
            + g.link().fifo_len() as u64
            + g.link().staged_len() as u64
            + s.staging_overflow_bytes,
        sent
    );
    assert_eq!(s.staging_overflow_bytes, 0);
    // The UART ran flat out: about 960 bytes per second after the first frame arrived.
    let secs = (out.times_ns.last().unwrap() - out.times_ns[0]) as f64 * 1e-9;
    let rate = out.bytes.len() as f64 / secs;
    assert!((rate - 960.0).abs() < 10.0, "{rate} B/s");
}

#[test]
fn uart_line_noise_flips_single_bits_at_the_configured_rate() {
    let mut cfg = GarmentConfig::<9>::new(8);
    cfg.link.uart_corrupt_byte_rate = 0.01;
    let noisy = Garment::new(StillPose::default(), cfg);
    let clean = Garment::new(StillPose::default(), GarmentConfig::<9>::new(8));
    let (a, _) = run(&noisy, 3);
    let (b, _) = run(&clean, 3);
    assert_eq!(a.times_ns, b.times_ns, "noise changes bytes, not timing");
    let flipped: Vec<u8> = a
        .bytes
        .iter()
        .zip(&b.bytes)
        .map(|(x, y)| x ^ y)
        .filter(|d| *d != 0)
        .collect();
    assert!(flipped.iter().all(|d| d.count_ones() == 1));
    let s = noisy.link().stats();
    assert_eq!(s.uart_corrupted_bytes, flipped.len() as u64);
    let rate = flipped.len() as f64 / a.bytes.len() as f64;
    assert!((0.006..0.014).contains(&rate), "{rate}");
}

#[test]
fn hostile_masters_never_panic_and_the_books_still_balance() {
    use embedded_hal::i2c::Operation;
    let link = Tier2Link::new(LinkConfig {
        fifo_capacity: 64,
        baud: 57_600,
        ..LinkConfig::default()
    });
    let clocks = [SimClock::new(), SimClock::new(), SimClock::new()];
    let mut r = sim_bus::rng::Rng::new(3);
    let mut sent = 0u64;
    let mut out = TimedBytes::default();
    let big = vec![0x5Au8; 5000]; // longer than the staging area
    for i in 0..3000u64 {
        let m = (r.next_u64() % 3) as usize;
        let c = &clocks[m];
        // Jumps forwards, sometimes backwards (a caller breaking the scheduler's contract).
        let jump = r.next_u64() % 2_000_000;
        if r.next_u64() % 10 == 0 {
            c.set_ns(c.now_ns().saturating_sub(jump));
        } else {
            c.advance_ns(jump);
        }
        let addr = if r.next_u64() % 5 == 0 {
            (r.next_u64() % 128) as u8
        } else {
            BRIDGE
        };
        let len = (r.next_u64() % 40) as usize;
        let data: Vec<u8> = (0..len).map(|_| r.next_u64() as u8).collect();
        let mut rd = [0u8; 3];
        let mut bus = link.master(c);
        let result = match r.next_u64() % 4 {
            0 => bus.transaction(
                addr,
                &mut [Operation::Write(&data), Operation::Write(&data)],
            ),
            1 => bus.transaction(
                addr,
                &mut [Operation::Write(&data), Operation::Read(&mut rd)],
            ),
            2 if i % 500 == 0 => bus.write(addr, &big),
            _ => bus.write(addr, &data),
        };
        if result.is_ok() {
            sent = link.stats().bytes_received;
        }
        if r.next_u64() % 7 == 0 {
            let horizon = clocks.iter().map(|c| c.now_ns()).min().unwrap();
            link.settle(horizon, &mut out);
        }
    }
    link.settle(u64::MAX / 4, &mut out);
    let s = link.stats();
    assert!(s.bytes_received >= sent);
    assert_eq!(
        s.uart_bytes + s.fifo_overflow_bytes + s.staging_overflow_bytes,
        s.bytes_received
    );
    assert_eq!(out.bytes.len() as u64, s.uart_bytes);
    assert!(s.staging_overflow_bytes > 0 && s.fifo_overflow_bytes > 0 && s.nacks > 0);
}
