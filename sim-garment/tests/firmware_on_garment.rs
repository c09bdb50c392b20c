//! The firmware's `Node` on the simulated garment (`sim-bus`): nine boards on the natural
//! full-body motion, the shared Tier-2 link at its default settings, the bridge's UART decoded
//! by `protocol::Decoder`. Boards are wired and booted by `sim_garment`, the one place the
//! firmware meets the simulation.

use protocol::{CompassFrame, Decoder, Packet, PacketKind};
use sim_bus::fault::FaultKnobs;
use sim_bus::motions::FullBodySequence;
use sim_bus::truth::Motion;
use sim_bus::{Garment, GarmentConfig, SimNode};
use sim_garment::{after_boot, boot_node, garment_node_config, FirmwareNode, BOOT_NS};

const BOARDS: usize = 9;
const NS_PER_S: u64 = 1_000_000_000;

type SimTier1<'a> = FirmwareNode<'a>;

/// A garment whose boards tick from `BOOT_NS` on (a factory HMC6343's rate EEPROM is
/// rewritten and the part reset at boot), each with a seeded power-on skew within one period
/// and the sim's seeded oscillator error.
fn garment<M: Motion>(motion: M, seed: u64) -> Garment<M, BOARDS> {
    Garment::new(motion, after_boot(GarmentConfig::<BOARDS>::new(seed)))
}

/// Boot every board (at t = 0 on its own clock, all together, as at power-on).
fn boot<M: Motion>(g: &Garment<M, BOARDS>) -> Vec<SimTier1<'_>> {
    (0..BOARDS)
        .map(|i| {
            let node = boot_node(g, i, garment_node_config(i)).unwrap();
            assert_eq!(node.stats().announces, 1, "board {i}: boot announce");
            assert!(
                node.faults().none(),
                "board {i}: boot faults {:?}",
                node.faults()
            );
            let now = g.node(i).unwrap().clock.now_ns();
            assert!(now < BOOT_NS, "board {i}: boot took {now} ns");
            node
        })
        .collect()
}

/// What the test keeps of each tick: board, tick start, the node's report.
type Log = Vec<(usize, u64, firmware_tier1::node::TickReport)>;

/// Run `nodes` on `g` until `t_end_ns`, appending UART bytes to `uart` and tick reports to `log`.
fn run<M: Motion>(
    g: &Garment<M, BOARDS>,
    nodes: &mut [SimTier1<'_>],
    t_end_ns: u64,
    uart: &mut Vec<u8>,
    log: &mut Log,
) {
    let log = std::cell::RefCell::new(log);
    let mut ticking: Vec<_> = nodes
        .iter_mut()
        .enumerate()
        .map(|(i, node)| {
            let clock = g.node(i).unwrap().clock;
            let log = &log;
            move || {
                let t = clock.now_ns();
                let report = node.tick();
                log.borrow_mut().push((i, t, report));
            }
        })
        .collect();
    let mut refs: Vec<&mut dyn SimNode> =
        ticking.iter_mut().map(|n| n as &mut dyn SimNode).collect();
    g.run_until(t_end_ns, &mut refs, &mut |_t: u64, b: u8| uart.push(b));
}

/// Let the bridge's FIFO and UART drain with no board sending.
fn drain<M: Motion>(g: &Garment<M, BOARDS>, t_end_ns: u64, uart: &mut Vec<u8>) {
    g.run_until(t_end_ns, &mut [], &mut |_t: u64, b: u8| uart.push(b));
}

/// Decode a capture: data packets and announces per sensor; panics on any decode error.
fn decode(uart: &[u8]) -> (Vec<Vec<Packet>>, [u32; 16], protocol::DecoderStats) {
    let mut decoder = Decoder::new();
    let mut data = vec![Vec::new(); 16];
    let mut announces = [0u32; 16];
    for item in decoder.feed(uart) {
        match item.expect("the stream decodes cleanly") {
            p @ Packet::Announce(_) => announces[p.header().sensor.index()] += 1,
            p => data[p.header().sensor.index()].push(p),
        }
    }
    assert_eq!(decoder.finish(), None, "a frame was left unfinished");
    (data, announces, *decoder.stats())
}

fn s_announces(node: &SimTier1<'_>) -> u32 {
    node.stats().announces
}

/// |pitch| of board `i` at `t`, degrees: the elevation of its x axis (docs/frames.md).
fn true_pitch_deg<M: Motion>(g: &Garment<M, BOARDS>, i: usize, t_ns: u64) -> f64 {
    let x = g.truth(i, t_ns).unwrap().rotation.col(0);
    x.z.clamp(-1.0, 1.0).asin().to_degrees().abs()
}

#[test]
fn sixty_seconds_of_natural_motion() {
    let g = garment(FullBodySequence::default(), 2024);
    let mut nodes = boot(&g);
    let (mut uart, mut log) = (Vec::new(), Log::new());
    let t_end = BOOT_NS + 60 * NS_PER_S;
    run(&g, &mut nodes, t_end, &mut uart, &mut log);
    drain(&g, t_end + NS_PER_S, &mut uart);

    let link = g.link().stats();
    assert_eq!(
        link.fifo_overflow_bytes, 0,
        "bridge FIFO overflowed: {link:?}"
    );
    assert_eq!(link.staging_overflow_bytes, 0, "{link:?}");
    let (data, announces, stats) = decode(&uart);
    assert_eq!(stats.crc_errors, 0);
    assert_eq!(stats.frames_rejected(), 0);
    assert_eq!(stats.lost_packets(), 0, "{:?}", stats.sensors);
    assert_eq!(
        g.boards().iter().map(|b| b.overruns()).sum::<u64>(),
        0,
        "a tick ran past the next"
    );

    for (i, node) in nodes.iter().enumerate() {
        let ticks = g.board(i).unwrap().ticks();
        // 60 s at 60 Hz, give or take the partial period the phase and the ±30 ppm crystal leave.
        assert!((3599..=3601).contains(&ticks), "board {i}: {ticks} ticks");
        let packets = &data[i];
        assert_eq!(
            packets.len() as u64,
            ticks,
            "board {i}: one packet per tick, none lost"
        );
        for (k, p) in packets.iter().enumerate() {
            let want = if k % 6 == 0 {
                PacketKind::Full
            } else {
                PacketKind::Half
            };
            assert_eq!(
                p.kind(),
                want,
                "board {i} packet {k}: every 6th is full (10 Hz compass)"
            );
            assert_eq!(p.header().seq, k as u8, "board {i} packet {k}");
            assert!(
                p.header().faults.none(),
                "board {i} packet {k}: {:?}",
                p.header().faults
            );
        }
        // The boot announce, then one every 600 data packets at the board's phase.
        let phase = u64::from(node.config().announce_phase());
        let periodic = (1..ticks).filter(|n| n % 600 == phase).count() as u32;
        assert_eq!(announces[i], 1 + periodic, "board {i}: announces");
        assert_eq!(s_announces(node), 1 + periodic);
        let s = node.stats();
        assert_eq!(
            (s.dropped_out_of_time, s.dropped_link_error),
            (0, 0),
            "board {i}: {s:?}"
        );
        assert!(
            s.max_busy_us < 16_667,
            "board {i}: longest tick {} µs",
            s.max_busy_us
        );
    }
    // The garment's default load makes collisions; every one was retried.
    let retries: u32 = nodes.iter().map(|n| n.stats().retries).sum();
    assert!(
        link.arbitration_losses > 0,
        "no collision in 60 s: the retry path went untested"
    );
    assert_eq!(u64::from(retries), link.arbitration_losses, "{link:?}");
    eprintln!(
        "link: {} frames, {} arbitration losses (all retried), {} waits, bus busy {:.0} %",
        link.frames,
        link.arbitration_losses,
        link.waits,
        100.0 * link.busy_ns as f64 / (60 * NS_PER_S) as f64
    );

    // Compass frame switches. A decision is made on a compass tick from the part's latest
    // measurement, which is up to one measurement period (100 ms at 10 Hz) old, tilt-
    // compensated from its own accelerometer (so limb acceleration tilts it) and about 2° off
    // when still (SENSORS.md). The truth is therefore taken over that window:
    // - during the slow forward arm raise (36–42 s; the arms' |pitch| sweeps 90° → 0° → 90°)
    //   the switch must follow the truth to within the part's 3°: to level only once the
    //   true |pitch| was below 50° + 3°, to upright front only once it was above 60° − 3°,
    //   and never holding a frame the truth left by more than that;
    // - over the whole minute, walking and squatting included, the same within 15°.
    let mut raise_switches = [0u32; BOARDS];
    for (i, raise_switches) in raise_switches.iter_mut().enumerate() {
        let mine: Vec<_> = log.iter().filter(|(b, _, _)| *b == i).collect();
        let mut frame = CompassFrame::Level;
        for (k, (_, t, r)) in mine.iter().enumerate() {
            if r.kind != PacketKind::Full {
                continue;
            }
            // The next packet's header carries the frame chosen from this tick's words.
            let Some((_, _, next)) = mine.get(k + 1) else {
                break;
            };
            let (lo, hi) = pitch_window(&g, i, *t);
            let in_raise = (1..=4).contains(&i) && (36 * NS_PER_S..42 * NS_PER_S).contains(t);
            let tol = if in_raise { 3.0 } else { 15.0 };
            let at = format!(
                "board {i} at {:.3} s: true |pitch| {lo:.1}°..{hi:.1}°",
                *t as f64 * 1e-9
            );
            let switched = next.compass_frame != frame;
            match (frame, next.compass_frame) {
                (CompassFrame::Level, CompassFrame::UprightFront) => {
                    assert!(hi > 60.0 - tol, "{at}: switched to upright front")
                }
                (CompassFrame::UprightFront, CompassFrame::Level) => {
                    assert!(lo < 50.0 + tol, "{at}: switched to level")
                }
                (CompassFrame::Level, CompassFrame::Level) => {
                    assert!(lo <= 60.0 + tol, "{at}: stayed level")
                }
                (CompassFrame::UprightFront, CompassFrame::UprightFront) => {
                    assert!(hi >= 50.0 - tol, "{at}: stayed upright front")
                }
                (_, other) => panic!("{at}: frame {other:?}"),
            }
            if switched && in_raise {
                *raise_switches += 1;
            }
            frame = next.compass_frame;
        }
    }
    // Each arm board went to level as its arm rose and back to upright front as it fell.
    assert!(
        raise_switches[1..=4].iter().all(|&n| n >= 2),
        "{raise_switches:?}"
    );
}

/// Range of board `i`'s true |pitch| over the compass's last measurement period before `t`.
fn pitch_window<M: Motion>(g: &Garment<M, BOARDS>, i: usize, t_ns: u64) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::MAX, f64::MIN);
    for k in 0..=22 {
        let p = true_pitch_deg(g, i, t_ns.saturating_sub(k * 5_000_000));
        lo = lo.min(p);
        hi = hi.max(p);
    }
    (lo, hi)
}

#[test]
fn nacking_devices_are_flagged_within_a_tick_and_cleared_after_recovery() {
    let g = garment(FullBodySequence::default(), 7);
    let mut nodes = boot(&g);
    let (mut uart, mut log) = (Vec::new(), Log::new());
    let s = |x: f64| BOOT_NS + (x * NS_PER_S as f64) as u64;

    run(&g, &mut nodes, s(1.0), &mut uart, &mut log);
    // Board 2 loses its accelerometer, board 4 its compass, board 6 gyro chip B.
    let lost = FaultKnobs {
        absent: true,
        ..FaultKnobs::default()
    };
    g.board(2).unwrap().adxl.borrow_mut().faults.knobs = lost;
    g.board(4).unwrap().compass.borrow_mut().faults.knobs = lost;
    g.board(6).unwrap().gyros.borrow_mut().b.faults.knobs = lost;
    let fault_at = log.len();
    run(&g, &mut nodes, s(2.0), &mut uart, &mut log);
    g.board(2).unwrap().adxl.borrow_mut().faults.knobs = FaultKnobs::default();
    g.board(4).unwrap().compass.borrow_mut().faults.knobs = FaultKnobs::default();
    g.board(6).unwrap().gyros.borrow_mut().b.faults.knobs = FaultKnobs::default();
    let clear_at = log.len();
    run(&g, &mut nodes, s(3.0), &mut uart, &mut log);
    drain(&g, s(4.0), &mut uart);

    let flags =
        |board: usize, range: std::ops::Range<usize>| -> Vec<(PacketKind, protocol::Faults)> {
            log[range]
                .iter()
                .filter(|(b, _, _)| *b == board)
                .map(|(_, _, r)| (r.kind, r.faults))
                .collect()
        };
    // Accelerometer: read every tick, so the first tick after the loss is flagged, and so is
    // every one until it answers again; the first tick after that re-initialises and clears.
    let during = flags(2, fault_at..clear_at);
    assert!(
        during
            .iter()
            .all(|(_, f)| f.accel && !f.compass && !f.gyro_a && !f.gyro_b),
        "{during:?}"
    );
    let after = flags(2, clear_at..log.len());
    assert!(after.iter().all(|(_, f)| f.none()), "{:?}", &after[..3]);
    // Compass: read on full-packet ticks; flagged from the first of those after the loss.
    let during = flags(4, fault_at..clear_at);
    let first_full = during
        .iter()
        .position(|(k, _)| *k == PacketKind::Full)
        .unwrap();
    assert!(during[..first_full].iter().all(|(_, f)| f.none()));
    assert!(
        during[first_full..]
            .iter()
            .all(|(_, f)| f.compass && !f.accel),
        "{during:?}"
    );
    let after = flags(4, clear_at..log.len());
    let first_full = after
        .iter()
        .position(|(k, _)| *k == PacketKind::Full)
        .unwrap();
    assert!(
        after[first_full..].iter().all(|(_, f)| f.none()),
        "compass not recovered: {after:?}"
    );
    // Gyro chip B: its ADC channels fail on the next tick.
    let during = flags(6, fault_at..clear_at);
    assert!(
        during.iter().all(|(_, f)| f.gyro_b && !f.gyro_a),
        "{during:?}"
    );
    assert!(flags(6, clear_at..log.len()).iter().all(|(_, f)| f.none()));
    // Nobody else noticed, and every packet still went out.
    for board in [0, 1, 3, 5, 7, 8] {
        assert!(
            flags(board, 0..log.len()).iter().all(|(_, f)| f.none()),
            "board {board}"
        );
    }
    let (data, _, stats) = decode(&uart);
    assert_eq!(stats.lost_packets(), 0);
    for (i, packets) in data.iter().enumerate().take(BOARDS) {
        assert_eq!(
            packets.len() as u64,
            g.board(i).unwrap().ticks(),
            "board {i}"
        );
    }
    // The headers on the wire say the same as the reports.
    let on_wire: Vec<bool> = data[2].iter().map(|p| p.header().faults.accel).collect();
    let reported: Vec<bool> = log
        .iter()
        .filter(|(b, _, _)| *b == 2)
        .map(|(_, _, r)| r.faults.accel)
        .collect();
    assert_eq!(on_wire, reported);
}

#[test]
fn fast_motion_sends_the_1x_output_of_saturated_axes() {
    use sim_bus::motions::FastSequence;
    let g = garment(FastSequence::default(), 11);
    let mut nodes = boot(&g);
    let (mut uart, mut log) = (Vec::new(), Log::new());
    let t_end = BOOT_NS + 12 * NS_PER_S;
    run(&g, &mut nodes, t_end, &mut uart, &mut log);
    drain(&g, t_end + NS_PER_S, &mut uart);
    let (data, _, stats) = decode(&uart);
    assert_eq!(stats.lost_packets(), 0);

    // 1× sensitivity in counts per °/s on the 3.3 V, 10-bit ADC (SENSORS.md).
    let counts_per_dps_1x = 0.83e-3 / (3.3 / 1024.0);
    let (mut flagged, mut checked) = (0, 0);
    for (i, packets) in data.iter().enumerate().take(BOARDS) {
        let ticks: Vec<u64> = log
            .iter()
            .filter(|(b, _, _)| *b == i)
            .map(|(_, t, _)| *t)
            .collect();
        let mut vref = [None, None];
        for (p, &t) in packets.iter().zip(&ticks) {
            let (gyro, sat) = match p {
                Packet::Half(h) => (h.gyro, h.header.saturation),
                Packet::Full(f) => {
                    vref[f.vref.chip as usize] = Some(f.vref.counts);
                    (f.gyro, f.header.saturation)
                }
                Packet::Announce(_) => unreachable!(),
            };
            // The conversions follow the accelerometer read: about 0.5 ms into the tick.
            let s = g.truth(i, t + 500_000).unwrap();
            let w = s.rotation.tmul_vec(s.omega);
            let board_dps = [w.x.to_degrees(), w.y.to_degrees(), w.z.to_degrees()];
            // (axis flag, count sent, board axis, chip)
            for (flag, count, axis, chip) in [
                (sat.a_x, gyro.a_x, 0, 0),
                (sat.a_z, gyro.a_z, 2, 0),
                (sat.b_y, gyro.b_y, 1, 1),
                (sat.b_z, gyro.b_z, 2, 1),
            ] {
                let rate = board_dps[axis].abs();
                // The node switches at the 4× full scale, 300 °/s less its 3-count guard; the
                // margins cover the chips' sensitivity and zero-rate spread.
                if rate > 330.0 {
                    assert!(
                        flag,
                        "board {i} at {t} ns: |rate| {rate:.0}°/s on axis {axis} not flagged"
                    );
                } else if rate < 260.0 {
                    assert!(
                        !flag,
                        "board {i} at {t} ns: |rate| {rate:.0}°/s on axis {axis} flagged"
                    );
                }
                if flag {
                    flagged += 1;
                    // The slot holds the 1× count: read back at 1× sensitivity it is the rate.
                    if let Some(v) = vref[chip] {
                        let sent = (f64::from(count) - f64::from(v)).abs() / counts_per_dps_1x;
                        assert!(
                            (sent - rate).abs() < 0.1 * rate + 20.0,
                            "board {i} at {t} ns: axis {axis} sent {sent:.0}°/s, true {rate:.0}°/s"
                        );
                        checked += 1;
                    }
                }
            }
        }
    }
    eprintln!("{flagged} saturated samples, {checked} read back");
    // The throws and kicks go well past 300 °/s (FastSequence: 430–860 °/s peaks).
    assert!(
        flagged > 100 && checked > 100,
        "{flagged} saturated samples, {checked} checked"
    );
}

#[test]
fn corrupted_device_bytes_never_stop_a_board() {
    // A marginal sensor bus on every board: each byte or count read flips a bit with 2 %
    // probability. Readings are wrong, some compass words out of range (flagged), but every
    // tick still sends a well-formed packet.
    let mut config = after_boot(GarmentConfig::<BOARDS>::new(99));
    let noisy = FaultKnobs {
        corrupt_byte_rate: 0.02,
        ..FaultKnobs::default()
    };
    for b in config.boards.iter_mut() {
        b.faults.accel = noisy;
        b.faults.compass = noisy;
        b.faults.gyro_a = noisy;
        b.faults.gyro_b = noisy;
    }
    let g = Garment::new(FullBodySequence::default(), config);
    let mut nodes: Vec<_> = (0..BOARDS)
        .map(|i| boot_node(&g, i, garment_node_config(i)).unwrap())
        .collect();
    let (mut uart, mut log) = (Vec::new(), Log::new());
    let t_end = BOOT_NS + 10 * NS_PER_S;
    run(&g, &mut nodes, t_end, &mut uart, &mut log);
    drain(&g, t_end + NS_PER_S, &mut uart);
    let (data, _, stats) = decode(&uart);
    assert_eq!(stats.lost_packets(), 0);
    for (i, packets) in data.iter().enumerate().take(BOARDS) {
        assert_eq!(
            packets.len() as u64,
            g.board(i).unwrap().ticks(),
            "board {i}"
        );
    }
    let compass_faults = log.iter().filter(|(_, _, r)| r.faults.compass).count();
    assert!(
        compass_faults > 0,
        "2 % bit flips never produced an impossible compass word"
    );
}

#[test]
fn thirty_hertz_with_the_compass_every_third_packet() {
    // The thesis' other rate (sec. 4.1): 30 Hz, the compass still at 10 Hz.
    let mut config = GarmentConfig::<BOARDS>::new(30);
    config.tick_hz = 30.0;
    let g = Garment::new(FullBodySequence::default(), after_boot(config));
    let mut nodes: Vec<_> = (0..BOARDS)
        .map(|i| {
            let mut c = garment_node_config(i);
            c.sample_rate = firmware_tier1::SampleRate::Hz30;
            c.compass_every = 3;
            c.announce_every = 300;
            boot_node(&g, i, c).unwrap()
        })
        .collect();
    let (mut uart, mut log) = (Vec::new(), Log::new());
    let t_end = BOOT_NS + 20 * NS_PER_S;
    run(&g, &mut nodes, t_end, &mut uart, &mut log);
    drain(&g, t_end + NS_PER_S, &mut uart);
    let (data, announces, stats) = decode(&uart);
    assert_eq!(stats.lost_packets(), 0);
    for (i, packets) in data.iter().enumerate().take(BOARDS) {
        let ticks = g.board(i).unwrap().ticks();
        assert!(
            (599..=601).contains(&ticks),
            "board {i}: {ticks} ticks in 20 s"
        );
        assert_eq!(packets.len() as u64, ticks, "board {i}");
        for (k, p) in packets.iter().enumerate() {
            let want = if k % 3 == 0 {
                PacketKind::Full
            } else {
                PacketKind::Half
            };
            assert_eq!(p.kind(), want, "board {i} packet {k}");
        }
        assert_eq!(
            announces[i], 3,
            "board {i}: boot and two periodic announces"
        );
        assert_eq!(nodes[i].stats().dropped_out_of_time, 0);
    }
}
