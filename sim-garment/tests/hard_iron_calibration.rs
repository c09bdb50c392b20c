//! The node's hard-iron user calibration (thesis sec. 3.4.3; SENSORS.md) on one simulated
//! board: a biased HMC6343 is turned steadily twice, level, while the node calibrates, and the
//! part's EEPROM offsets and its headings are checked afterwards. `sim-bus`'s model keeps each
//! magnetometer axis' extremes between 0x71 and 0x7E and stores their midpoints on 0x7E.

use core::f64::consts::FRAC_PI_2;

use protocol::{Decoder, Packet};
use sim_bus::math::{Mat3, Vec3};
use sim_bus::truth::{Ang, BodyState, Motion, Mount};
use sim_bus::{Garment, GarmentConfig, SimNode};
use sim_garment::{after_boot, boot_node, garment_node_config};

const NS_PER_S: u64 = 1_000_000_000;
/// The board's own magnetised parts, µT per compass axis: shifts heading by up to ~20° in the
/// 21 µT horizontal field of `sim-bus`'s default site.
const HARD_IRON_UT: [f64; 3] = [6.0, -4.0, 3.0];
/// Still until 2 s, two level turns clockwise at 36 °/s (2–22 s), still again.
const TURN_START_S: f64 = 2.0;
const TURN_END_S: f64 = 22.0;
const TURN_RATE_DEG_S: f64 = 36.0;
/// The calibration runs from boot (≈ 0.55 s) past the turns' end.
const CALIBRATION_MS: u32 = 22_000;
const RUN_END_NS: u64 = 26 * NS_PER_S;

/// One board turning about the vertical, level, heading 0 (north) at rest.
struct SteadyTurns;

impl Motion for SteadyTurns {
    fn body_count(&self) -> usize {
        1
    }
    fn body(&self, _body: usize, t: f64) -> BodyState {
        let rate = TURN_RATE_DEG_S.to_radians();
        let (heading, heading_rate) = if t < TURN_START_S {
            (0.0, 0.0)
        } else if t < TURN_END_S {
            ((t - TURN_START_S) * rate, rate)
        } else {
            ((TURN_END_S - TURN_START_S) * rate, 0.0)
        };
        // Board → ENU is a turn of π/2 − heading about up (docs/frames.md, `Mat3::from_hpr`).
        let about_up = Ang {
            v: FRAC_PI_2 - heading,
            d: -heading_rate,
            dd: 0.0,
        };
        BodyState::at_rest(Mat3::IDENTITY, Vec3::new(0.0, 0.0, 1.0)).then_axis(Vec3::Z, about_up)
    }
    fn default_mount(&self, _body: usize) -> Mount {
        Mount::at(Vec3::ZERO)
    }
    fn duration(&self) -> f64 {
        RUN_END_NS as f64 / NS_PER_S as f64
    }
}

/// What a run left: the part's hard-iron offsets (EEPROM 0x0E–0x13, 0.1 µT), the ticks' start
/// times with whether the node was calibrating after each, and the decoded data packets.
struct Run {
    offsets: [i16; 3],
    ticks: Vec<(u64, bool)>,
    packets: Vec<Packet>,
    calibrating_at_boot: bool,
    /// Board clock when the boot (0x71 near its end) was over.
    booted_ns: u64,
}

fn run(calibration_ms: u32) -> Run {
    let g = Garment::new(SteadyTurns, after_boot(GarmentConfig::<1>::new(77)));
    g.board(0).unwrap().compass.borrow_mut().errors.hard_iron_ut = HARD_IRON_UT;
    let mut config = garment_node_config(0);
    config.hard_iron_calibration_ms = calibration_ms;
    let mut node = boot_node(&g, 0, config).unwrap();
    let calibrating_at_boot = node.hard_iron_calibrating();
    let clock = g.node(0).unwrap().clock;
    let booted_ns = clock.now_ns();
    let mut ticks = Vec::new();
    let mut uart = Vec::new();
    {
        let mut tick = || {
            let t = clock.now_ns();
            let report = node.tick();
            assert!(report.delivery.sent() && report.faults.none(), "{report:?}");
            ticks.push((t, node.hard_iron_calibrating()));
        };
        let mut nodes: [&mut dyn SimNode; 1] = [&mut tick];
        g.run_until(RUN_END_NS, &mut nodes, &mut |_t: u64, b: u8| uart.push(b));
    }
    g.run_until(RUN_END_NS + NS_PER_S, &mut [], &mut |_t: u64, b: u8| {
        uart.push(b)
    });
    let packets: Vec<Packet> = Decoder::new()
        .feed(&uart)
        .map(|item| item.expect("the stream decodes"))
        .filter(|p| !matches!(p, Packet::Announce(_)))
        .collect();
    assert_eq!(packets.len(), ticks.len(), "a packet every tick, none lost");
    let e = *g.board(0).unwrap().compass.borrow().eeprom();
    let offsets = core::array::from_fn(|i| i16::from_le_bytes([e[0x0E + 2 * i], e[0x0F + 2 * i]]));
    Run {
        offsets,
        ticks,
        packets,
        calibrating_at_boot,
        booted_ns,
    }
}

/// Mean heading error, degrees, of the compass words sent in ticks starting inside
/// `[from_s, to_s)`: the board is still at heading 0 then, so the words' age does not matter,
/// and the mean leaves the bias a hard-iron offset causes with the part's noise averaged out.
fn mean_heading_error_deg(run: &Run, from_s: f64, to_s: f64) -> f64 {
    let window = (from_s * 1e9) as u64..(to_s * 1e9) as u64;
    let errors: Vec<f64> = run
        .ticks
        .iter()
        .zip(&run.packets)
        .filter(|((t, _), _)| window.contains(t))
        .filter_map(|(_, p)| match p {
            Packet::Full(f) => {
                let h = f64::from(f.compass.heading) / 10.0;
                Some(if h > 180.0 { h - 360.0 } else { h })
            }
            _ => None,
        })
        .collect();
    assert!(
        errors.len() >= 10,
        "{} readings in the window",
        errors.len()
    );
    errors.iter().sum::<f64>() / errors.len() as f64
}

#[test]
fn two_steady_turns_while_calibrating_store_the_hard_iron_offsets() {
    let r = run(CALIBRATION_MS);
    assert!(r.calibrating_at_boot);
    let exit = r.ticks.iter().position(|(_, c)| !c).unwrap();
    assert!(r.ticks[exit..].iter().all(|(_, c)| !c), "one exit");
    // On the first compass tick (10 Hz) 22 s after 0x71, which was sent within the boot's
    // last milliseconds.
    let after_s = (r.ticks[exit].0 - r.booted_ns) as f64 / 1e9;
    assert!(
        (21.99..22.11).contains(&after_s),
        "exit {after_s} s after boot"
    );

    // x and y were swept through ±21 µT: their midpoints are the hard iron, in 0.1 µT, give or
    // take 1 µT of the 45 µT vertical field that the breakout's tilt (sim-bus: 0.5° σ, thesis
    // sec. 3.4.1) leaks into them as a constant, which the offsets rightly take in. z stayed
    // put (level turns), so the part kept its old offset there.
    let [x, y, z] = r.offsets;
    assert!((x - 60).abs() <= 10 && (y + 40).abs() <= 10, "x {x} y {y}");
    assert_eq!(z, 0);

    // Before: the hard iron skews the heading; after: the part subtracts the offsets and is
    // within its typical 2° (SENSORS.md).
    let before = mean_heading_error_deg(&r, 0.6, TURN_START_S);
    let after = mean_heading_error_deg(&r, 23.0, 26.0);
    assert!(before.abs() > 5.0, "uncalibrated heading bias {before}°");
    assert!(after.abs() < 2.0, "calibrated heading bias {after}°");
}

#[test]
fn without_calibration_the_offsets_stay_and_the_heading_stays_skewed() {
    let r = run(0);
    assert!(!r.calibrating_at_boot);
    assert!(r.ticks.iter().all(|(_, c)| !c));
    assert_eq!(r.offsets, [0, 0, 0]);
    assert!(mean_heading_error_deg(&r, 23.0, 26.0).abs() > 5.0);
}
