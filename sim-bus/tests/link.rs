//! The Tier-2 link: multi-master arbitration, busy-bus waits, NACKs, byte accounting under
//! hostile masters. (With the firmware's frames on it: sim-garment's tests.)

use embedded_hal::i2c::{Error as _, ErrorKind, I2c, NoAcknowledgeSource};
use sim_bus::clock::SimClock;
use sim_bus::link::{LinkConfig, Tier2Link, TimedBytes};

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
