//! Node unit tests on mocks: the exact device transactions of boot and ticks, the packet
//! pattern, link retries and fault handling. The 60-s runs against the device models are in
//! `sim-garment`'s tests (the crate that puts this firmware on the simulated boards).

use super::*;
use crate::adc::GyroChannel;
use crate::hmc6343::{Heading, Orientation};
use crate::lpr530al::GyroConfig;
use embedded_hal::i2c::{ErrorType, NoAcknowledgeSource, Operation};
use embedded_hal_mock::eh1::i2c::{Mock, Transaction as T};
use protocol::{PacketKind, SensorId};
use std::cell::Cell;
use std::collections::VecDeque;
use std::rc::Rc;

const ACC: u8 = 0x53;
const CMP: u8 = 0x19;
const NACK: ErrorKind = ErrorKind::NoAcknowledge(NoAcknowledgeSource::Address);

/// Gyros at rest: every output at 382 counts (1.23 V on 3.3 V).
struct FlatAdc {
    level: u16,
    fail_chip_a: bool,
}

impl GyroAdc for FlatAdc {
    type Error = ();
    fn read(&mut self, channel: GyroChannel) -> Result<u16, ()> {
        use GyroChannel::*;
        let chip_a = matches!(channel, AX4 | AZ4 | AX1 | AZ1 | AVref);
        if chip_a && self.fail_chip_a {
            Err(())
        } else {
            Ok(self.level)
        }
    }
}

/// The Tier-2 link: answers each write from a script (default: ACK) and keeps what it took.
#[derive(Default)]
struct FakeLink {
    script: VecDeque<Result<(), ErrorKind>>,
    frames: Vec<(u8, Vec<u8>)>,
    writes: usize,
}

impl ErrorType for FakeLink {
    type Error = ErrorKind;
}

impl I2c for FakeLink {
    fn transaction(
        &mut self,
        address: u8,
        operations: &mut [Operation<'_>],
    ) -> Result<(), ErrorKind> {
        assert_eq!(operations.len(), 1, "a frame is one write");
        let Operation::Write(bytes) = &operations[0] else {
            panic!("the link is only written");
        };
        self.writes += 1;
        let result = self.script.pop_front().unwrap_or(Ok(()));
        if result.is_ok() {
            self.frames.push((address, bytes.to_vec()));
        }
        result
    }
}

/// Sums the delays it is asked for and lets that much time pass on `now_ns` (the mocks' bus
/// transfers take no time).
#[derive(Default)]
struct TallyDelay {
    total_ns: u64,
    calls: Vec<u64>,
    now_ns: Rc<Cell<u64>>,
}

impl DelayNs for TallyDelay {
    fn delay_ns(&mut self, ns: u32) {
        self.total_ns += u64::from(ns);
        self.calls.push(u64::from(ns));
        self.now_ns.set(self.now_ns.get() + u64::from(ns));
    }
}

/// The clock the delay advances.
struct FakeClock(Rc<Cell<u64>>);

impl Clock for FakeClock {
    fn now_us(&mut self) -> u32 {
        (self.0.get() / 1_000) as u32
    }
}

fn accel_init() -> Vec<T> {
    vec![
        T::write_read(ACC, vec![0x00], vec![0xE5]),
        T::write(ACC, vec![0x2D, 0x00]),
        T::write(ACC, vec![0x31, 0x0B]),
        T::write(ACC, vec![0x2C, 0x0A]),
        T::write(ACC, vec![0x2D, 0x08]),
    ]
}

fn accel_read(x: i16, y: i16, z: i16) -> T {
    let (x, y, z) = (x.to_le_bytes(), y.to_le_bytes(), z.to_le_bytes());
    T::write_read(ACC, vec![0x32], vec![x[0], x[1], y[0], y[1], z[0], z[1]])
}

/// Boot: presence, rate (already 10 Hz), level, then one heading to pick the frame (level).
fn compass_init() -> Vec<T> {
    vec![
        T::write(CMP, vec![0xE1, 0x00]),
        T::read(CMP, vec![0x32]),
        T::write(CMP, vec![0xE1, 0x05]),
        T::read(CMP, vec![0x12]),
        T::write(CMP, vec![0x72]),
        T::write(CMP, vec![0x50]),
        T::read(CMP, vec![0x00, 0x00, 0x00, 0x00, 0x00, 0x00]),
    ]
}

fn heading(h: u16, p: i16, r: i16) -> [T; 2] {
    let (h, p, r) = (h.to_be_bytes(), p.to_be_bytes(), r.to_be_bytes());
    [
        T::write(CMP, vec![0x50]),
        T::read(CMP, vec![h[0], h[1], p[0], p[1], r[0], r[1]]),
    ]
}

type TestNode = Node<Mock, Mock, FlatAdc, FakeLink, TallyDelay, FakeClock>;

fn node(config: NodeConfig, accel: &[T], compass: &[T]) -> TestNode {
    let delay = TallyDelay::default();
    let clock = FakeClock(delay.now_ns.clone());
    Node::new(
        config,
        Mock::new(accel),
        Mock::new(compass),
        FlatAdc {
            level: 382,
            fail_chip_a: false,
        },
        FakeLink::default(),
        delay,
        clock,
    )
    .unwrap()
}

fn id(n: u8) -> SensorId {
    SensorId::new(n).unwrap()
}

fn decoded(node: &TestNode) -> Vec<Packet> {
    node.link()
        .frames
        .iter()
        .map(|(addr, bytes)| {
            assert_eq!(*addr, DEFAULT_BRIDGE_ADDRESS);
            assert_eq!(bytes.last(), Some(&0), "a frame ends with its delimiter");
            protocol::decode_frame(bytes).unwrap()
        })
        .collect()
}

fn finish(node: TestNode) {
    let (mut a, mut c, _, _, _, _) = node.release();
    a.done();
    c.done();
}

#[test]
fn boot_announces_then_twelve_ticks_follow_the_full_half_pattern() {
    let mut accel = accel_init();
    let mut compass = compass_init();
    for t in 0..12 {
        accel.push(accel_read(t, -t, 256));
        if t % 6 == 0 {
            compass.extend(heading(900 + t as u16, 10, -20));
        }
    }
    let mut n = node(NodeConfig::garment(id(3)), &accel, &compass);
    let reports: Vec<_> = (0..12).map(|_| n.tick()).collect();

    assert!(reports[0].announce.unwrap().sent());
    assert!(reports[1..].iter().all(|r| r.announce.is_none()));
    let kinds: Vec<_> = reports.iter().map(|r| r.kind).collect();
    let (f, h) = (PacketKind::Full, PacketKind::Half);
    assert_eq!(kinds, [f, h, h, h, h, h, f, h, h, h, h, h]);

    let packets = decoded(&n);
    assert_eq!(packets.len(), 13);
    let Packet::Announce(a) = packets[0] else {
        panic!("boot frame {:?}", packets[0])
    };
    assert_eq!(a.header.seq, 0, "the announce names the next data packet");
    assert_eq!(a.announce.sample_rate_hz, 60);
    assert_eq!(a.announce.compass_every, 6);
    assert_eq!(a.announce.accel_range, AccelRange::G16);
    assert!(a.announce.accel_full_resolution);
    assert_eq!((a.announce.vref_a, a.announce.vref_b), (382, 382));
    assert_eq!(a.announce.announce_every, 600);
    for (i, p) in packets[1..].iter().enumerate() {
        assert_eq!(p.header().seq, i as u8);
        assert_eq!(p.header().sensor, id(3));
        assert!(p.header().faults.none());
        match p {
            Packet::Full(full) => {
                assert_eq!(full.compass.heading, 900 + i as u16);
                assert_eq!((full.compass.pitch, full.compass.roll), (10, -20));
                // The two chips' Vref take turns.
                let chip = if i == 0 { GyroChip::A } else { GyroChip::B };
                assert_eq!(full.vref, VrefReading { chip, counts: 382 });
                assert_eq!(
                    full.accel,
                    AccelCounts {
                        x: i as i16,
                        y: -(i as i16),
                        z: 256
                    }
                );
            }
            Packet::Half(half) => {
                assert_eq!(
                    half.accel,
                    AccelCounts {
                        x: i as i16,
                        y: -(i as i16),
                        z: 256
                    }
                );
                assert_eq!(
                    half.gyro,
                    GyroCounts {
                        a_x: 382,
                        a_z: 382,
                        b_y: 382,
                        b_z: 382
                    }
                );
            }
            Packet::Announce(_) => panic!("unexpected announce at {i}"),
        }
    }
    // Boot: 10 ms + 10 ms EEPROM reads, 1 ms orientation, 1 ms frame-choosing heading; each
    // compass tick 1 ms post.
    assert_eq!(n.delay.total_ns, 22_000_000 + 2 * 1_000_000);
    assert!(n.stats().max_busy_us < SampleRate::Hz60.period_us());
    finish(n);
}

#[test]
fn periodic_announce_precedes_its_data_packet() {
    // Sensor 8 of 16 with an announce every 4: phase (1 + 8·4/16) % 4 = 3.
    let mut config = NodeConfig::garment(id(8));
    config.announce_every = 4;
    assert_eq!(config.announce_phase(), 3);
    let mut accel = accel_init();
    let mut compass = compass_init();
    for t in 0..9 {
        accel.push(accel_read(0, 0, 256));
        if t % 6 == 0 {
            compass.extend(heading(0, 0, 0));
        }
    }
    let mut n = node(config, &accel, &compass);
    let announced: Vec<bool> = (0..9).map(|_| n.tick().announce.is_some()).collect();
    assert_eq!(
        announced,
        [true, false, false, true, false, false, false, true, false]
    );
    let kinds: Vec<_> = decoded(&n)
        .iter()
        .map(|p| (p.kind(), p.header().seq))
        .collect();
    // boot announce, 0, 1, 2, announce, 3 …: the announce names the packet after it.
    assert_eq!(kinds[4], (PacketKind::Announce, 3));
    assert_eq!(kinds[5], (PacketKind::Half, 3));
    assert_eq!(n.stats().announces, 3);
    finish(n);
}

#[test]
fn the_garments_announces_fall_on_different_ticks() {
    let phases: Vec<u32> = (0..9)
        .map(|i| NodeConfig::garment(id(i)).announce_phase())
        .collect();
    assert_eq!(phases, [1, 38, 76, 113, 151, 188, 226, 263, 301]);
    let mut c = NodeConfig::garment(id(3));
    c.announce_every = 0;
    assert_eq!(c.announce_phase(), 0);
}

#[test]
fn arbitration_losses_are_retried_with_growing_random_backoff() {
    let mut accel = accel_init();
    accel.push(accel_read(1, 2, 3));
    let mut compass = compass_init();
    compass.extend(heading(0, 0, 0));
    let mut n = node(NodeConfig::garment(id(7)), &accel, &compass);
    n.start();
    let boot_delays = n.delay.calls.len();
    n.link.script.extend([Err(ErrorKind::ArbitrationLoss); 3]);
    let r = n.tick();
    assert_eq!(r.delivery, Delivery::Sent { attempts: 4 });
    assert_eq!(n.stats().retries, 3);
    let waits: Vec<u64> = n.delay.calls[boot_delays..]
        .iter()
        .copied()
        .filter(|&ns| ns != 1_000_000)
        .collect();
    assert_eq!(waits.len(), 3);
    // After loss k the wait is 1..=2^k slots of 400 µs.
    for (k, w) in waits.iter().enumerate() {
        let slots = w / 400_000;
        assert_eq!(w % 400_000, 0);
        assert!(
            (1..=1 << (k + 1)).contains(&slots),
            "wait {k}: {slots} slots"
        );
    }
    assert!(r.busy_us < SampleRate::Hz60.period_us());
    assert_eq!(decoded(&n).len(), 2);
    finish(n);
}

#[test]
fn a_link_that_never_frees_drops_the_packet_inside_the_tick() {
    let mut accel = accel_init();
    accel.extend([accel_read(0, 0, 256), accel_read(0, 0, 256)]);
    let mut compass = compass_init();
    compass.extend(heading(0, 0, 0));
    let mut n = node(NodeConfig::garment(id(2)), &accel, &compass);
    n.start();
    n.link.script.extend([Err(ErrorKind::ArbitrationLoss); 100]);
    let before = n.delay.total_ns;
    let r = n.tick();
    let Delivery::OutOfTime { attempts } = r.delivery else {
        panic!("{:?}", r.delivery)
    };
    assert!(attempts >= 2 && attempts <= NodeConfig::garment(id(2)).backoff.max_attempts);
    let budget_us = SampleRate::Hz60.period_us() * 75 / 100;
    assert!(
        r.busy_us <= budget_us,
        "{} µs used of {budget_us}",
        r.busy_us
    );
    assert!((n.delay.total_ns - before) / 1_000 < u64::from(budget_us));
    assert_eq!(n.stats().dropped_out_of_time, 1);
    // The next packet takes the next sequence number: the daemon sees exactly one gap.
    n.link.script.clear();
    let r2 = n.tick();
    assert_eq!((r.seq, r2.seq), (0, 1));
    assert!(r2.delivery.sent());
    finish(n);
}

#[test]
fn a_bridge_nack_is_not_retried() {
    let mut accel = accel_init();
    accel.push(accel_read(0, 0, 256));
    let mut compass = compass_init();
    compass.extend(heading(0, 0, 0));
    let mut n = node(NodeConfig::garment(id(2)), &accel, &compass);
    n.start();
    let writes = n.link.writes;
    n.link.script.push_back(Err(NACK));
    assert_eq!(n.tick().delivery, Delivery::LinkError(NACK));
    assert_eq!(n.link.writes, writes + 1);
    assert_eq!(n.stats().dropped_link_error, 1);
    finish(n);
}

#[test]
fn a_lost_accelerometer_is_flagged_at_once_and_reinitialised_when_back() {
    let mut accel = accel_init();
    accel.push(accel_read(5, 6, 7));
    accel.push(accel_read(0, 0, 0).with_error(NACK)); // tick 1: lost
    accel.push(T::write_read(ACC, vec![0x00], vec![0x00]).with_error(NACK)); // tick 2: still gone
    accel.extend(accel_init()); // tick 3: back
    accel.push(accel_read(8, 9, 10));
    let mut compass = compass_init();
    compass.extend(heading(0, 0, 0));
    let mut n = node(NodeConfig::garment(id(4)), &accel, &compass);
    let flags: Vec<bool> = (0..4).map(|_| n.tick().faults.accel).collect();
    assert_eq!(flags, [false, true, true, false]);
    let packets = decoded(&n);
    let accel_of = |p: &Packet| match p {
        Packet::Half(h) => h.accel,
        Packet::Full(f) => f.accel,
        Packet::Announce(_) => panic!(),
    };
    // While lost the last good reading stands; the gyros kept being sent.
    assert_eq!(accel_of(&packets[2]), AccelCounts { x: 5, y: 6, z: 7 });
    assert_eq!(accel_of(&packets[4]), AccelCounts { x: 8, y: 9, z: 10 });
    assert_eq!(packets.len(), 5, "every tick still sent its packet");
    assert_eq!((n.stats().device_faults, n.stats().recoveries), (1, 1));
    finish(n);
}

#[test]
fn a_lost_compass_is_recovered_on_a_later_compass_tick() {
    let mut config = NodeConfig::garment(id(5));
    config.compass_every = 3;
    config.sample_rate = SampleRate::Hz30;
    config.compass.rate = None;
    let mut accel = accel_init();
    accel.extend((0..7).map(|_| accel_read(0, 0, 256)));
    let compass = vec![
        // boot without rate check; the frame-choosing heading says a limb hanging down, so
        // the part goes to upright front before the first tick
        T::write(CMP, vec![0xE1, 0x00]),
        T::read(CMP, vec![0x32]),
        T::write(CMP, vec![0x72]),
        T::write(CMP, vec![0x50]),
        T::read(CMP, vec![0x00, 0x00, 0xFC, 0x7C, 0x00, 0x00]),
        T::write(CMP, vec![0x74]),
        // tick 0: NACK on the post
        T::write(CMP, vec![0x50]).with_error(NACK),
        // tick 3: recovery (presence + level) and a reading
        T::write(CMP, vec![0xE1, 0x00]),
        T::read(CMP, vec![0x32]),
        T::write(CMP, vec![0x72]),
        T::write(CMP, vec![0x50]),
        T::read(CMP, vec![0x01, 0x00, 0x00, 0x05, 0x00, 0x06]),
        // tick 6: normal
        T::write(CMP, vec![0x50]),
        T::read(CMP, vec![0x02, 0x00, 0x00, 0x07, 0x00, 0x08]),
    ];
    let mut n = node(config, &accel, &compass);
    let flags: Vec<bool> = (0..7).map(|_| n.tick().faults.compass).collect();
    assert_eq!(flags, [true, true, true, false, false, false, false]);
    let full: Vec<CompassWords> = decoded(&n)
        .iter()
        .filter_map(|p| match p {
            Packet::Full(f) => Some(f.compass),
            _ => None,
        })
        .collect();
    assert_eq!(
        full[1],
        CompassWords {
            heading: 256,
            pitch: 5,
            roll: 6
        }
    );
    assert_eq!(
        full[2],
        CompassWords {
            heading: 512,
            pitch: 7,
            roll: 8
        }
    );
    finish(n);
}

#[test]
fn a_dead_gyro_chip_is_flagged_and_the_other_chip_still_read() {
    let mut accel = accel_init();
    accel.push(accel_read(0, 0, 256));
    let mut compass = compass_init();
    compass.extend(heading(0, 0, 0));
    let mut n = node(NodeConfig::garment(id(6)), &accel, &compass);
    n.gyros = Lpr530alPair::new(
        FlatAdc {
            level: 400,
            fail_chip_a: true,
        },
        GyroConfig::default(),
    );
    let r = n.tick();
    assert!(r.faults.gyro_a && !r.faults.gyro_b);
    let Packet::Full(p) = decoded(&n)[1] else {
        panic!()
    };
    assert_eq!((p.gyro.a_x, p.gyro.b_y), (0, 400));
    finish(n);
}

#[test]
fn steep_pitch_switches_to_upright_front_and_back_with_hysteresis() {
    let mut config = NodeConfig::garment(id(8));
    config.sample_rate = SampleRate::Hz30;
    config.compass_every = 3;
    let ticks = 5;
    let mut accel = accel_init();
    accel.extend((0..ticks * 3).map(|_| accel_read(0, 0, 256)));
    let mut compass = compass_init();
    // level 59.9° → stays; level 61° → upright front; UF words of a board at 55° → stays;
    // UF words of a board at 45° → back to level; level 10° → stays.
    let uf = |board_pitch_deg: f32| -> i16 {
        // roll 0: board |pitch| = asin(cos(pitch_v)) = 90° − |pitch_v|.
        ((90.0 - board_pitch_deg) * 10.0) as i16
    };
    compass.extend(heading(0, 599, 0));
    compass.extend(heading(0, 610, 0));
    compass.push(T::write(CMP, vec![0x74]));
    compass.extend(heading(0, uf(55.0), 0));
    compass.extend(heading(0, uf(45.0), 0));
    compass.push(T::write(CMP, vec![0x72]));
    compass.extend(heading(0, 100, 0));
    let mut n = node(config, &accel, &compass);
    let frames: Vec<CompassFrame> = (0..ticks * 3).map(|_| n.tick().compass_frame).collect();
    use CompassFrame::{Level as L, UprightFront as U};
    // Full packets carry the frame their words were read in; half packets the current one.
    assert_eq!(frames, [L, L, L, L, U, U, U, U, U, U, L, L, L, L, L]);
    assert_eq!(n.stats().frame_switches, 2);
    finish(n);
}

#[test]
fn board_pitch_from_upright_front_words() {
    let h = |p, r| Heading {
        heading: 0,
        pitch: p,
        roll: r,
    };
    // Arm hanging straight down: virtual board level.
    assert_eq!(
        board_pitch_decideg(Orientation::UprightFront, &h(0, 0)),
        900
    );
    // Pointing straight up: level but upside down.
    assert_eq!(
        board_pitch_decideg(Orientation::UprightFront, &h(0, 1800)),
        900
    );
    // Board face vertical: pitch_v ±90° ⇒ the board's x is horizontal.
    assert!(board_pitch_decideg(Orientation::UprightFront, &h(900, 0)) < 2);
    // 60° roll halves cos: asin(0.5) = 30°.
    let p = board_pitch_decideg(Orientation::UprightFront, &h(0, 600));
    assert!((299..=300).contains(&p), "{p}");
    assert_eq!(board_pitch_decideg(Orientation::Level, &h(-700, 0)), 700);
    assert_eq!(
        next_orientation(Orientation::Level, &h(-601, 0)),
        Orientation::UprightFront
    );
    assert_eq!(
        next_orientation(Orientation::Level, &h(600, 0)),
        Orientation::Level
    );
}

#[test]
fn config_refuses_a_compass_faster_than_10_hz() {
    let mut c = NodeConfig::garment(id(0));
    assert_eq!(c.validate(), Ok(()));
    c.compass_every = 5;
    assert_eq!(
        c.validate(),
        Err(ConfigError::CompassTooFast {
            sample_rate_hz: 60,
            compass_every: 5
        })
    );
    c.sample_rate = SampleRate::Hz30;
    c.compass_every = 3;
    assert_eq!(c.validate(), Ok(()));
    c.compass_every = 0;
    assert!(c.validate().is_err());
    let mut c = NodeConfig::garment(id(0));
    c.bridge_address = 0x80;
    assert_eq!(c.validate(), Err(ConfigError::BadAddress));
    let mut c = NodeConfig::garment(id(0));
    c.backoff.max_exponent = 17;
    assert_eq!(c.validate(), Err(ConfigError::BadBackoff));
    c.backoff.max_exponent = 16;
    c.backoff.max_attempts = 0;
    assert_eq!(c.validate(), Err(ConfigError::BadBackoff));
}

#[test]
fn out_of_range_accel_counts_are_clamped_not_fatal() {
    let mut accel = accel_init();
    accel.push(accel_read(i16::MAX, i16::MIN, 0));
    let mut compass = compass_init();
    compass.extend(heading(0, 0, 0));
    let mut n = node(NodeConfig::garment(id(9)), &accel, &compass);
    assert!(n.tick().delivery.sent());
    let Packet::Full(p) = decoded(&n)[1] else {
        panic!()
    };
    assert_eq!((p.accel.x, p.accel.y), (4095, -4096));
    finish(n);
}

/// 60 Hz: the tick timer's period, ns.
const PERIOD_NS: u64 = 16_666_000;

/// Tick `n` `ticks` times as the board's timer would: tick k starts at `t0_ns + k·period`, or
/// when the previous one ended if that was later. Returns each tick's start (ns), its report
/// and whether the calibration was still running after it.
fn timed_ticks(n: &mut TestNode, t0_ns: u64, ticks: u64) -> Vec<(u64, TickReport, bool)> {
    (0..ticks)
        .map(|k| {
            let now = &n.delay.now_ns;
            now.set(now.get().max(t0_ns + k * PERIOD_NS));
            let start = now.get();
            let report = n.tick();
            (start, report, n.hard_iron_calibrating())
        })
        .collect()
}

fn hard_iron_config(ms: u32) -> NodeConfig {
    let mut config = NodeConfig::garment(id(1));
    config.hard_iron_calibration_ms = ms;
    config
}

/// The compass tick the 2 s calibration ends on, booted at t0 with ticks from t0 + 30 ms:
/// boot takes 23 ms (two 10 ms EEPROM reads, level, the frame-choosing post, 0x71), so
/// compass tick k starts 7 ms + k · 16.666 ms into the calibration; k = 114 is at 1907 ms,
/// k = 120 at 2007 ms.
const EXIT_TICK: u64 = 120;

/// Boot at `t0_ns` with a 2 s calibration and run 132 ticks (22 compass readings, the
/// heading word = the tick number) that switch to upright front at tick 60 and back at 66;
/// `exit` follows the post of [`EXIT_TICK`], `then` precedes the next post. Returns the node,
/// the calibration's start (ns) and the ticks.
fn calibrating_run(
    t0_ns: u64,
    exit: T,
    then: &[T],
) -> (TestNode, u64, Vec<(u64, TickReport, bool)>) {
    let ticks = 132;
    let mut accel = accel_init();
    accel.extend((0..ticks).map(|_| accel_read(0, 0, 256)));
    let mut compass = compass_init();
    compass.push(T::write(CMP, vec![0x71]));
    for k in (0..ticks).step_by(6) {
        match k {
            // Level words at 61° → upright front; then upright-front words of a board at 45°
            // (roll 0: board |pitch| = 90° − |pitch_v|) → back to level.
            60 => {
                compass.extend(heading(k as u16, 610, 0));
                compass.push(T::write(CMP, vec![0x74]));
            }
            66 => {
                compass.extend(heading(k as u16, 450, 0));
                compass.push(T::write(CMP, vec![0x72]));
            }
            k if k == EXIT_TICK + 6 => {
                compass.extend_from_slice(then);
                compass.extend(heading(k as u16, 0, 0));
            }
            _ => compass.extend(heading(k as u16, 0, 0)),
        }
        if k == EXIT_TICK {
            compass.push(exit.clone());
        }
    }
    let mut n = node(hard_iron_config(2_000), &accel, &compass);
    n.delay.now_ns.set(t0_ns);
    assert!(n.start().sent());
    assert!(
        n.hard_iron_calibrating(),
        "0x71 right after the compass init"
    );
    let cal_start_ns = n.delay.now_ns.get();
    assert_eq!(cal_start_ns - t0_ns, 23_000_000);
    let log = timed_ticks(&mut n, t0_ns + 30_000_000, ticks);
    (n, cal_start_ns, log)
}

/// The calibration ran until tick [`EXIT_TICK`] and no longer, about 2 s of node clock after
/// it started, while every tick sent its packet and every compass tick read the compass.
fn check_calibrating_run(n: TestNode, cal_start_ns: u64, log: &[(u64, TickReport, bool)]) {
    let calibrating: Vec<bool> = log.iter().map(|(_, _, c)| *c).collect();
    let exit = calibrating.iter().position(|c| !c).unwrap() as u64;
    assert_eq!(exit, EXIT_TICK);
    assert!(
        calibrating[exit as usize..].iter().all(|c| !c),
        "exactly one exit"
    );
    let after_ms = (log[exit as usize].0 - cal_start_ns) / 1_000_000;
    assert!(
        (2_000..2_100).contains(&after_ms),
        "exit {after_ms} ms after entry: the first compass tick past 2 s"
    );
    assert!(log
        .iter()
        .all(|(_, r, _)| r.delivery.sent() && r.faults.none()));
    // The exit is not waited for (50 ms would be three ticks): every tick stays in budget.
    assert!(n.stats().max_busy_us < SampleRate::Hz60.period_us() * 75 / 100);
    let frames: Vec<CompassFrame> = log.iter().map(|(_, r, _)| r.compass_frame).collect();
    use CompassFrame::{Level as L, UprightFront as U};
    assert_eq!(&frames[59..68], [L, L, U, U, U, U, U, U, L]);
    assert_eq!(n.stats().frame_switches, 2);
    let data: Vec<Packet> = decoded(&n)
        .into_iter()
        .filter(|p| p.kind() != PacketKind::Announce)
        .collect();
    assert_eq!(data.len(), log.len(), "a packet every tick");
    for (k, p) in data.iter().enumerate() {
        assert_eq!(p.header().seq, k as u8);
        if let Packet::Full(f) = p {
            assert_eq!(f.compass.heading, k as u16, "tick {k} read the compass");
        } else {
            assert_ne!(k % 6, 0);
        }
    }
    finish(n);
}

#[test]
fn hard_iron_calibration_enters_after_boot_and_exits_once_after_its_time() {
    let (n, start, log) = calibrating_run(0, T::write(CMP, vec![0x7E]), &[]);
    check_calibrating_run(n, start, &log);
}

#[test]
fn hard_iron_calibration_time_is_summed_across_the_clock_wrap() {
    // The µs clock wraps 1 s into the calibration; the time in it must come out the same.
    let t0 = (u64::from(u32::MAX) + 1 - 1_000_000) * 1_000;
    let (n, start, log) = calibrating_run(t0, T::write(CMP, vec![0x7E]), &[]);
    check_calibrating_run(n, start, &log);
}

#[test]
fn without_a_calibration_time_the_compass_never_gets_0x71_or_0x7e() {
    let config = NodeConfig::garment(id(1));
    assert_eq!(config.hard_iron_calibration_ms, 0, "the garment default");
    let ticks = 150;
    let mut accel = accel_init();
    accel.extend((0..ticks).map(|_| accel_read(0, 0, 256)));
    let mut compass = compass_init();
    for k in (0..ticks).step_by(6) {
        compass.extend(heading(k as u16, 0, 0));
    }
    let mut n = node(config, &accel, &compass);
    assert!(!n.hard_iron_calibrating());
    let log = timed_ticks(&mut n, 30_000_000, ticks);
    assert!(log.iter().all(|(_, r, c)| !c && r.delivery.sent()));
    // 2.5 s of ticks, and the compass saw only its init and the posts.
    assert!(log.last().unwrap().0 > 2_500_000_000);
    finish(n);
}

#[test]
fn a_compass_fault_abandons_the_calibration_without_an_exit() {
    let ticks = 150;
    let mut accel = accel_init();
    accel.extend((0..ticks).map(|_| accel_read(0, 0, 256)));
    let mut compass = compass_init();
    compass.push(T::write(CMP, vec![0x71]));
    for k in (0..ticks).step_by(6) {
        match k {
            // Tick 6: the post is refused; tick 12: recovered (presence, level), read.
            6 => compass.push(T::write(CMP, vec![0x50]).with_error(NACK)),
            12 => {
                compass.extend([
                    T::write(CMP, vec![0xE1, 0x00]),
                    T::read(CMP, vec![0x32]),
                    T::write(CMP, vec![0x72]),
                ]);
                compass.extend(heading(k as u16, 0, 0));
            }
            // Past the 2 s mark only posts follow: a 0x7E would not match the script.
            _ => compass.extend(heading(k as u16, 0, 0)),
        }
    }
    let mut n = node(hard_iron_config(2_000), &accel, &compass);
    n.start();
    let log = timed_ticks(&mut n, 30_000_000, ticks);
    let calibrating: Vec<bool> = log.iter().map(|(_, _, c)| *c).collect();
    assert!(calibrating[..6].iter().all(|c| *c));
    assert!(
        calibrating[6..].iter().all(|c| !c),
        "abandoned at the fault"
    );
    let faulty: Vec<bool> = log.iter().map(|(_, r, _)| r.faults.compass).collect();
    assert!(faulty[6..12].iter().all(|f| *f) && faulty[12..].iter().all(|f| !f));
    assert!(log.iter().all(|(_, r, _)| r.delivery.sent()));
    assert!(log.last().unwrap().0 > 2_500_000_000);
    assert_eq!((n.stats().device_faults, n.stats().recoveries), (1, 1));
    finish(n);
}

#[test]
fn a_refused_enter_command_flags_the_compass_and_skips_the_calibration() {
    let ticks = 150;
    let mut accel = accel_init();
    accel.extend((0..ticks).map(|_| accel_read(0, 0, 256)));
    let mut compass = compass_init();
    compass.push(T::write(CMP, vec![0x71]).with_error(NACK));
    // Tick 0 recovers the part; no calibration follows.
    compass.extend([
        T::write(CMP, vec![0xE1, 0x00]),
        T::read(CMP, vec![0x32]),
        T::write(CMP, vec![0x72]),
    ]);
    for k in (0..ticks).step_by(6) {
        compass.extend(heading(k as u16, 0, 0));
    }
    let mut n = node(hard_iron_config(2_000), &accel, &compass);
    n.start();
    assert!(n.faults().compass && !n.hard_iron_calibrating());
    let log = timed_ticks(&mut n, 30_000_000, ticks);
    assert!(log.iter().all(|(_, r, c)| !c && !r.faults.compass));
    assert_eq!((n.stats().device_faults, n.stats().recoveries), (1, 1));
    finish(n);
}

#[test]
fn a_refused_exit_is_a_compass_fault_and_not_sent_again() {
    // The 0x7E is refused; tick 126 recovers the part (presence, level) before its post, and
    // only posts follow.
    let recovery = [
        T::write(CMP, vec![0xE1, 0x00]),
        T::read(CMP, vec![0x32]),
        T::write(CMP, vec![0x72]),
    ];
    let (n, _, log) = calibrating_run(0, T::write(CMP, vec![0x7E]).with_error(NACK), &recovery);
    let calibrating: Vec<bool> = log.iter().map(|(_, _, c)| *c).collect();
    assert_eq!(
        calibrating.iter().position(|c| !c),
        Some(EXIT_TICK as usize)
    );
    assert!(calibrating[EXIT_TICK as usize..].iter().all(|c| !c));
    let faulty: Vec<bool> = log.iter().map(|(_, r, _)| r.faults.compass).collect();
    assert!(faulty[..120].iter().all(|f| !f));
    assert!(faulty[120..126].iter().all(|f| *f) && faulty[126..].iter().all(|f| !f));
    assert!(log.iter().all(|(_, r, _)| r.delivery.sent()));
    assert_eq!((n.stats().device_faults, n.stats().recoveries), (1, 1));
    finish(n);
}
