//! Reproductions of the thesis' ch. 5 results with sim-bus truth: Table 5.1 (one sensor on the
//! bike wheel), Table 5.2 (hinged joint), sec. 5.3 (Kalman filter on/off on the yardstick tests)
//! and Table 5.4 (accelerometer calibration methods A–D). Each test prints the table it checks.
//!
//! The "node" here is a minimal probe that drives sim-bus's device models through embedded-hal
//! exactly as a Tier-1 board would (ADXL345 registers, the ten-channel gyro ADC, HMC6343 posts
//! and its level/upright-front orientation commands with the firmware's 60°/50° hysteresis) and
//! records what it read with the board-clock time of the sample. The records are then
//! calibrated and fed to `fusion::ThesisFilter`, and compared with the exact truth. The default
//! sim-bus error models are used throughout (seeded; one seed per test).

use embedded_hal::delay::DelayNs;
use embedded_hal::i2c::I2c;
use fusion::angles::{convert_frame, limb_vector};
use fusion::calibration::{AccelCalibration, GyroCalibration, SensorCalibration};
use fusion::compass::from_words;
use fusion::metrics::{error_angle, orientation_error};
use fusion::{
    CompassReading, ImuSample, KalmanConfig, OrientationEstimator, ThesisConfig, ThesisFilter,
};
use nalgebra::{Quaternion, UnitQuaternion};
use protocol::{AccelCounts, CompassFrame, CompassWords, Faults, GyroCounts, Saturation};
use sim_bus::clock::{SimClock, SimDelay};
use sim_bus::i2c::SensorBus;
use sim_bus::link::CountingSink;
use sim_bus::lpr530al::GyroChannel;
use sim_bus::math::{Hpr, Mat3, Vec3};
use sim_bus::motions::{
    BikeWheelRig, HingedJointRig, OverTheTop, RigStep, Yardstick, YardstickTest,
};
use sim_bus::truth::{BodyState, Motion, Mount};
use sim_bus::GyroPairAdc;
use sim_bus::{adxl345, hmc6343, Garment, GarmentConfig, NodeHandles, SimNode};

const TICK_HZ: f64 = 60.0;
/// 60 Hz ticks, compass every 6th: the part's 10 Hz (thesis sec. 5.2.2).
const COMPASS_EVERY: u32 = 6;

/// What the probe read on one tick.
#[derive(Debug, Clone, Copy)]
struct Record {
    t_ns: u64,
    accel: AccelCounts,
    gyro: GyroCounts,
    compass: Option<CompassReading>,
}

struct Probe<'a> {
    bus: SensorBus<'a>,
    adc: GyroPairAdc<'a>,
    delay: SimDelay<'a>,
    clock: &'a SimClock,
    ticks: u32,
    initialised: bool,
    frame: CompassFrame,
    switch_frames: bool,
    records: Vec<Record>,
}

impl<'a> Probe<'a> {
    fn new(h: NodeHandles<'a>, switch_frames: bool) -> Probe<'a> {
        Probe {
            bus: h.sensor_bus,
            adc: h.gyro_adc,
            delay: h.delay,
            clock: h.clock,
            ticks: 0,
            initialised: false,
            frame: CompassFrame::Level,
            switch_frames,
            records: Vec::new(),
        }
    }

    fn init(&mut self) {
        let a = adxl345::ADDRESS;
        // ±16 g full resolution, 100 Hz, measure.
        let _ = self.bus.write(a, &[adxl345::reg::DATA_FORMAT, 0x0B]);
        let _ = self.bus.write(a, &[adxl345::reg::BW_RATE, 0x0A]);
        let _ = self.bus.write(a, &[adxl345::reg::POWER_CTL, 0x08]);
        // Compass at 10 Hz (OP mode 2), applied by a reset.
        let _ = self.bus.write(
            hmc6343::ADDRESS,
            &[hmc6343::cmd::EEPROM_WRITE, hmc6343::ee::OP_MODE2, 0x02],
        );
        self.delay.delay_ms(10);
        let _ = self.bus.write(hmc6343::ADDRESS, &[hmc6343::cmd::RESET]);
        self.delay.delay_ms(500);
    }

    fn compass(&mut self) -> Option<CompassReading> {
        let mut w = [0u8; 6];
        self.bus
            .write(hmc6343::ADDRESS, &[hmc6343::cmd::POST_HEADING])
            .ok()?;
        self.delay.delay_ms(1);
        self.bus.read(hmc6343::ADDRESS, &mut w).ok()?;
        let words = CompassWords {
            heading: u16::from_be_bytes([w[0], w[1]]),
            pitch: i16::from_be_bytes([w[2], w[3]]),
            roll: i16::from_be_bytes([w[4], w[5]]),
        };
        let reading = CompassReading {
            words,
            frame: self.frame,
        };
        // Firmware rule (thesis sec. 3.1.3 / 4.4): upright front above |pitch| 60°, back to level
        // below 50° (firmware-tier1's hysteresis), judged on the board's own pitch.
        let board_pitch = convert_frame(from_words(words), self.frame, CompassFrame::Level)
            .pitch
            .to_degrees()
            .abs();
        let next = match self.frame {
            CompassFrame::UprightFront if board_pitch < 50.0 => CompassFrame::Level,
            CompassFrame::UprightFront => CompassFrame::UprightFront,
            _ if board_pitch > 60.0 => CompassFrame::UprightFront,
            f => f,
        };
        if self.switch_frames && next != self.frame {
            let cmd = match next {
                CompassFrame::UprightFront => hmc6343::cmd::UPRIGHT_FRONT,
                _ => hmc6343::cmd::LEVEL,
            };
            if self.bus.write(hmc6343::ADDRESS, &[cmd]).is_ok() {
                self.frame = next;
            }
        }
        Some(reading)
    }
}

impl SimNode for Probe<'_> {
    fn tick(&mut self) {
        if !self.initialised {
            self.init();
            self.initialised = true;
            return;
        }
        let t_ns = self.clock.now_ns();
        let mut b = [0u8; 6];
        let _ = self
            .bus
            .write_read(adxl345::ADDRESS, &[adxl345::reg::DATAX0], &mut b);
        let accel = AccelCounts {
            x: i16::from_le_bytes([b[0], b[1]]),
            y: i16::from_le_bytes([b[2], b[3]]),
            z: i16::from_le_bytes([b[4], b[5]]),
        };
        let mut ch = |c| self.adc.read(c).unwrap_or(0);
        let gyro = GyroCounts {
            a_x: ch(GyroChannel::AX4),
            a_z: ch(GyroChannel::AZ4),
            b_y: ch(GyroChannel::BY4),
            b_z: ch(GyroChannel::BZ4),
        };
        let compass = if self.ticks % COMPASS_EVERY == 0 {
            self.compass()
        } else {
            None
        };
        self.ticks += 1;
        self.records.push(Record {
            t_ns,
            accel,
            gyro,
            compass,
        });
    }
}

/// Run `motion` for its whole duration with a probe on each of the first `N` boards.
fn record<M: Motion, const N: usize>(motion: M, seed: u64) -> (Garment<M, N>, [Vec<Record>; N]) {
    record_with(motion, seed, true)
}

/// As [`record`], choosing whether the probes switch compass frames.
fn record_with<M: Motion, const N: usize>(
    motion: M,
    seed: u64,
    switch_frames: bool,
) -> (Garment<M, N>, [Vec<Record>; N]) {
    let mut cfg = GarmentConfig::<N>::new(seed);
    cfg.tick_hz = TICK_HZ;
    let end = ((motion.duration() + 0.5) * 1e9) as u64;
    let g = Garment::new(motion, cfg);
    let records = {
        let mut probes: Vec<Probe> = (0..N)
            .map(|i| Probe::new(g.node(i).unwrap(), switch_frames))
            .collect();
        let mut nodes: Vec<&mut dyn SimNode> =
            probes.iter_mut().map(|p| p as &mut dyn SimNode).collect();
        g.run_until(end, &mut nodes, &mut CountingSink::default());
        drop(nodes);
        let mut out: [Vec<Record>; N] = core::array::from_fn(|_| Vec::new());
        for (o, p) in out.iter_mut().zip(probes) {
            *o = p.records;
        }
        out
    };
    (g, records)
}

/// Thesis sec. 3.4.4: zero-rate levels from still records (between `t0` and `t1` s).
fn gyro_calibration(records: &[Record], t0: f64, t1: f64) -> GyroCalibration {
    let still: Vec<GyroCounts> = records
        .iter()
        .filter(|r| (t0..t1).contains(&(r.t_ns as f64 * 1e-9)))
        .map(|r| r.gyro)
        .collect();
    GyroCalibration::DATASHEET.fit_zero_rate(&still).unwrap()
}

struct Estimate {
    t_ns: u64,
    limb: [f32; 3],
    level: fusion::HeadingPitchRoll,
    q: UnitQuaternion<f32>,
}

fn run_filter(records: &[Record], gyro: GyroCalibration, config: ThesisConfig) -> Vec<Estimate> {
    let cal = SensorCalibration {
        gyro,
        ..SensorCalibration::datasheet(protocol::SensorId::new(0).unwrap())
    };
    let mut f = ThesisFilter::new(config).unwrap();
    let mut last = None;
    let mut out = Vec::with_capacity(records.len());
    for r in records {
        let dt = last.map_or(1.0 / TICK_HZ, |l: u64| (r.t_ns - l) as f64 * 1e-9) as f32;
        last = Some(r.t_ns);
        let rates = cal
            .gyro
            .rates(&r.gyro, &Saturation::default(), &Faults::default())
            .unwrap();
        let s = ImuSample {
            dt,
            gyro: rates,
            accel: cal.accel.apply(r.accel),
            compass: r.compass,
            mag: None,
        };
        f.update(&s).unwrap();
        let a = f.heading_pitch_roll();
        out.push(Estimate {
            t_ns: r.t_ns,
            limb: f.limb_vector(),
            level: convert_frame(a.angles, a.frame, CompassFrame::Level),
            q: f.orientation(),
        });
    }
    out
}

/// The estimate at the end of a rig hold (the last sample inside it).
fn at_end_of_hold<'e>(est: &'e [Estimate], step: &RigStep) -> &'e Estimate {
    est.iter()
        .rev()
        .find(|e| (e.t_ns as f64 * 1e-9) <= step.end_s)
        .unwrap()
}

fn hpr_limb(h: Hpr) -> [f32; 3] {
    limb_vector(h.heading as f32, h.pitch as f32)
}

fn deg(e: Option<f32>) -> f64 {
    e.unwrap().to_degrees() as f64
}

fn quat(m: &Mat3) -> UnitQuaternion<f32> {
    let q = m.to_quat();
    UnitQuaternion::from_quaternion(Quaternion::new(
        q.w as f32, q.x as f32, q.y as f32, q.z as f32,
    ))
}

fn v3(v: [f32; 3]) -> String {
    format!("{:6.3} {:6.3} {:6.3}", v[0], v[1], v[2])
}

/// Table 5.1: one sensor on the bike wheel, pitched 0, +30, +60, +90, −30, −60, −90°.
/// Error angle between the measured limb vector and (a) the thesis' expected vector (start
/// reading + nominal Δpitch), (b) the exact truth. Thesis: worst case under 10°.
#[test]
fn table_5_1_bike_wheel() {
    let rig = BikeWheelRig::default();
    let steps: Vec<RigStep> = rig.steps().to_vec();
    let (_g, [rec]) = record::<_, 1>(rig, 51);
    let gyro = gyro_calibration(&rec, 1.0, steps[0].end_s);
    let est = run_filter(&rec, gyro, ThesisConfig::default());
    let start = at_end_of_hold(&est, &steps[0]).level;
    let mut worst = (0.0f64, 0.0f64);
    println!("\nTable 5.1 (sim): Δpitch | measured h p r [deg] | measured vector (E N U) | expected (thesis) | err thesis | err truth");
    for s in &steps {
        let e = at_end_of_hold(&est, s);
        let expected = limb_vector(
            start.heading,
            start.pitch + (s.delta_pitch_deg as f32).to_radians(),
        );
        let truth = hpr_limb(s.expected[0]);
        let (et, ex) = (
            deg(error_angle(e.limb, expected)),
            deg(error_angle(e.limb, truth)),
        );
        println!(
            "  {:>5} | {:7.2} {:6.2} {:7.2} | {} | {} | {:6.2} | {:6.2}",
            s.delta_pitch_deg,
            e.level.heading.to_degrees(),
            e.level.pitch.to_degrees(),
            e.level.roll.to_degrees(),
            v3(e.limb),
            v3(expected),
            et,
            ex
        );
        if s.delta_pitch_deg != 0.0 {
            worst.0 = worst.0.max(et);
        }
        worst.1 = worst.1.max(ex);
    }
    println!(
        "  worst: {:.2}° against the thesis' expectation, {:.2}° against truth (thesis: < 10°)",
        worst.0, worst.1
    );
    assert!(worst.0.is_finite() && worst.1.is_finite());
    assert!(
        worst.0 < 10.0,
        "worst error against the thesis' expectation {:.2}°",
        worst.0
    );
    assert!(worst.1 < 10.0, "worst error against truth {:.2}°", worst.1);
}

/// Table 5.2: upper limb turned in heading 0…45°, lower limb pitched 0…90° on top of it.
/// Thesis: upper < 3°, lower worst 11.4° (typically < 6°).
#[test]
fn table_5_2_hinged_joint() {
    let rig = HingedJointRig::default();
    let steps: Vec<RigStep> = rig.steps().to_vec();
    let dir = rig.heading_direction as f32;
    let (_g, rec) = record::<_, 2>(rig, 52);
    let est: Vec<Vec<Estimate>> = rec
        .iter()
        .map(|r| {
            run_filter(
                r,
                gyro_calibration(r, 1.0, steps[0].end_s),
                ThesisConfig::default(),
            )
        })
        .collect();
    let start = [
        at_end_of_hold(&est[0], &steps[0]).level,
        at_end_of_hold(&est[1], &steps[0]).level,
    ];
    println!("\nTable 5.2 (sim): Δh Δp | upper h p r | err thesis / truth | lower h p r | err thesis / truth [deg]");
    let mut worst = [[0.0f64; 2]; 2];
    for s in &steps {
        let dh = dir * (s.delta_heading_deg as f32).to_radians();
        let dp = (s.delta_pitch_deg as f32).to_radians();
        let mut cells = Vec::new();
        for b in 0..2 {
            let e = at_end_of_hold(&est[b], s);
            // heading_direction −1 turns the block counter-clockwise: heading falls by Δ.
            let expected = limb_vector(
                start[b].heading + dh,
                start[b].pitch + if b == 1 { dp } else { 0.0 },
            );
            let et = deg(error_angle(e.limb, expected));
            let ex = deg(error_angle(e.limb, hpr_limb(s.expected[b])));
            if s.delta_heading_deg != 0.0 || s.delta_pitch_deg != 0.0 {
                worst[b][0] = worst[b][0].max(et);
            }
            worst[b][1] = worst[b][1].max(ex);
            cells.push(format!(
                "{:7.2} {:6.2} {:7.2} | {:5.2} / {:5.2}",
                e.level.heading.to_degrees(),
                e.level.pitch.to_degrees(),
                e.level.roll.to_degrees(),
                et,
                ex
            ));
        }
        println!(
            "  {:>2} {:>2} | {} | {}",
            s.delta_heading_deg, s.delta_pitch_deg, cells[0], cells[1]
        );
    }
    println!(
        "  worst: upper {:.2}° / {:.2}°, lower {:.2}° / {:.2}° (thesis / truth; thesis worst 11.4°)",
        worst[0][0], worst[0][1], worst[1][0], worst[1][1]
    );
    for b in worst {
        for w in b {
            assert!(w.is_finite() && w < 11.4, "worst {w:.2}°");
        }
    }
}

/// Sec. 5.3: RMS error angle with and without the Kalman filter on the yardstick tests, reported
/// whichever way it falls. Checks that the numbers are finite and consistent (max ≥ RMS ≥ mean).
#[test]
fn sec_5_3_kalman_on_off_yardstick() {
    println!(
        "\nSec. 5.3 (sim): error angle of the limb vector vs truth, and BROAD total error [deg]"
    );
    println!("  test              filter            RMS    mean    max   | total RMS");
    for (i, test) in [
        YardstickTest::PitchSweep,
        YardstickTest::HeadingSweeps,
        YardstickTest::HeadingThenPitch,
    ]
    .into_iter()
    .enumerate()
    {
        let (g, [rec]) = record::<_, 1>(Yardstick::new(test), 53 + i as u64);
        let gyro = gyro_calibration(&rec, 0.7, 1.9);
        let mut results = Vec::new();
        for (name, kalman) in [
            ("with Kalman", Some(KalmanConfig::DEFAULT)),
            ("without Kalman", None),
        ] {
            let est = run_filter(
                &rec,
                gyro,
                ThesisConfig {
                    kalman,
                    ..ThesisConfig::default()
                },
            );
            let (mut sq, mut sum, mut max, mut n, mut tot) = (0.0, 0.0, 0.0f64, 0.0, 0.0);
            for e in est.iter().filter(|e| e.t_ns > 1_000_000_000) {
                let truth: BodyState = g.truth(0, e.t_ns).unwrap();
                let x = truth.rotation.col(0);
                let err = deg(error_angle(e.limb, [x.x as f32, x.y as f32, x.z as f32]));
                let total = orientation_error(&e.q, &quat(&truth.rotation))
                    .unwrap()
                    .total
                    .to_degrees();
                sq += err * err;
                sum += err;
                max = max.max(err);
                tot += total * total;
                n += 1.0;
            }
            let (rms, mean, total_rms) = ((sq / n).sqrt(), sum / n, (tot / n).sqrt());
            println!(
                "  {:<17} {:<15} {:6.2} {:6.2} {:7.2}   | {:6.2}",
                format!("{test:?}"),
                name,
                rms,
                mean,
                max,
                total_rms
            );
            assert!(rms.is_finite() && total_rms.is_finite() && n > 100.0);
            assert!(max >= rms && rms >= mean && mean >= 0.0);
            results.push(rms);
        }
        let change = 100.0 * (results[0] / results[1] - 1.0);
        println!(
            "  {:<17} Kalman changes RMS by {change:+.1} %",
            format!("{test:?}")
        );
    }
}

/// A board held still in a sequence of poses, `hold_s` each, for Table 5.4.
struct Poses {
    poses: Vec<Mat3>,
    hold_s: f64,
}

impl Motion for Poses {
    fn body_count(&self) -> usize {
        1
    }
    fn body(&self, _body: usize, t: f64) -> BodyState {
        let i = ((t / self.hold_s).max(0.0) as usize).min(self.poses.len() - 1);
        BodyState::at_rest(self.poses[i], Vec3::new(0.0, 0.0, 1.0))
    }
    fn default_mount(&self, _body: usize) -> Mount {
        Mount::default()
    }
    fn duration(&self) -> f64 {
        self.poses.len() as f64 * self.hold_s
    }
}

fn pose(h: f64, p: f64, r: f64) -> Mat3 {
    Mat3::from_hpr(h.to_radians(), p.to_radians(), r.to_radians())
}

/// Table 5.4: min/max/mean |a| on a separate set of still poses for calibration methods
/// A (datasheet), B (axis extremes), C (slanted poses), D (both, equal numbers).
#[test]
fn table_5_4_accelerometer_calibration_methods() {
    // B: the six extremes; C: twelve slanted poses; D: B twice + C (12 + 12); test: 20 others.
    let b: Vec<Mat3> = vec![
        pose(0.0, 0.0, 0.0),
        pose(0.0, 0.0, 180.0),
        pose(0.0, 89.0, 0.0),
        pose(0.0, -89.0, 0.0),
        pose(0.0, 0.0, 90.0),
        pose(0.0, 0.0, -90.0),
    ];
    let mut c = Vec::new();
    for (k, (p, r)) in [
        (30.0, 20.0),
        (45.0, -40.0),
        (-30.0, 60.0),
        (-50.0, -25.0),
        (20.0, 135.0),
        (-35.0, -150.0),
    ]
    .into_iter()
    .enumerate()
    {
        c.push(pose(40.0 * k as f64, p, r));
        c.push(pose(40.0 * k as f64 + 17.0, -p * 0.8, r + 70.0));
    }
    let mut test = Vec::new();
    for k in 0..20 {
        let k = k as f64;
        test.push(pose(k * 37.0, -75.0 + k * 7.9, -170.0 + k * 23.0));
    }
    let mut all = b.clone();
    all.extend(c.iter().copied());
    all.extend(test.iter().copied());
    let hold = 1.0;
    let n_b = b.len();
    let n_c = c.len();
    let (_g, [rec]) = record::<_, 1>(
        Poses {
            poses: all,
            hold_s: hold,
        },
        54,
    );
    // Mean counts per pose, from the middle of each hold.
    let mean_counts = |i: usize| -> [f64; 3] {
        let (t0, t1) = (i as f64 * hold + 0.3, (i + 1) as f64 * hold - 0.1);
        let v: Vec<&Record> = rec
            .iter()
            .filter(|r| (t0..t1).contains(&(r.t_ns as f64 * 1e-9)))
            .collect();
        assert!(v.len() > 20, "pose {i}: {} samples", v.len());
        let s = v.iter().fold([0.0; 3], |a, r| {
            [
                a[0] + r.accel.x as f64,
                a[1] + r.accel.y as f64,
                a[2] + r.accel.z as f64,
            ]
        });
        s.map(|x| x / v.len() as f64)
    };
    let set_b: Vec<[f64; 3]> = (0..n_b).map(mean_counts).collect();
    let set_c: Vec<[f64; 3]> = (n_b..n_b + n_c).map(mean_counts).collect();
    let mut set_d = set_b.clone();
    set_d.extend(set_b.iter().copied());
    set_d.extend(set_c.iter().copied());
    // The test set: every individual still sample (not means), as the thesis' plots.
    let test_samples: Vec<[f64; 3]> = rec
        .iter()
        .filter(|r| {
            let t = r.t_ns as f64 * 1e-9;
            let i = (t / hold) as usize;
            i >= n_b + n_c && t - i as f64 * hold > 0.3 && (i + 1) as f64 * hold - t > 0.1
        })
        .map(|r| [r.accel.x as f64, r.accel.y as f64, r.accel.z as f64])
        .collect();
    assert!(test_samples.len() > 500);
    let methods = [
        ("A", AccelCalibration::DATASHEET),
        ("B", AccelCalibration::fit_6(&set_b).unwrap()),
        ("C", AccelCalibration::fit_6(&set_c).unwrap()),
        ("D", AccelCalibration::fit_6(&set_d).unwrap()),
    ];
    println!("\nTable 5.3/5.4 (sim): method | s x y z [mg/LSB] | o x y z [mg] | max |a| | min |a| | mean |a| [g]");
    let mut stats = Vec::new();
    for (name, cal) in &methods {
        let s = cal.magnitude_stats(&test_samples).unwrap();
        println!(
            "  {name} | {:.3} {:.3} {:.3} | {:7.2} {:7.2} {:7.2} | {:.4} | {:.4} | {:.4}",
            cal.sensitivity_mg[0],
            cal.sensitivity_mg[1],
            cal.sensitivity_mg[2],
            cal.offset_mg[0],
            cal.offset_mg[1],
            cal.offset_mg[2],
            s.max,
            s.min,
            s.mean
        );
        stats.push(s);
    }
    println!("  thesis: A 1.079/0.9153/1.002, B 1.024/0.9722/1.001, C 1.071/0.9342/1.004, D 1.027/0.9748/0.9996");
    // The shape of Table 5.4 that the simulation reproduces: every fitted method narrows A's
    // spread around 1 g and keeps the mean within 1 % of 1 g, and B and D differ very little.
    // What it does not reproduce is C's penalty: sim-bus's ADXL345 is exactly the 6-parameter
    // model (per-axis scale and offset, a rotation, white noise), so slanted poses determine it
    // as well as the extremes do. The real part's C result points at errors the model lacks.
    let spread = |s: &fusion::calibration::MagnitudeStats| s.max - s.min;
    for s in &stats[1..] {
        assert!(
            spread(s) < 0.75 * spread(&stats[0]),
            "{s:?} vs A {:?}",
            stats[0]
        );
        assert!((s.mean - 1.0).abs() < 0.01);
    }
    assert!((spread(&stats[1]) / spread(&stats[3]) - 1.0).abs() < 0.1);
    println!(
        "  spread max−min: A {:.4}, B {:.4}, C {:.4}, D {:.4} g (C's thesis penalty not reproduced: see comment)",
        spread(&stats[0]),
        spread(&stats[1]),
        spread(&stats[2]),
        spread(&stats[3])
    );
}

/// Beyond the thesis' tables: a board swung over the top (pitch through +90° and −90°), with the
/// compass switching to upright front above |pitch| 60° (sec. 4.4) and, for comparison, left in
/// the level frame. Printed both ways; asserted: with switching the error stays bounded and
/// both compass frames were used.
#[test]
fn over_the_top_frame_switching() {
    println!("\nOver the top (sim): limb error angle vs truth [deg]");
    println!(
        "  compass frames         RMS     max  | total orientation RMS | readings in upright front"
    );
    let mut rms_by_mode = Vec::new();
    for switch in [true, false] {
        let (g, [rec]) = record_with::<_, 1>(OverTheTop::default(), 55, switch);
        let gyro = gyro_calibration(&rec, 0.6, 1.0);
        let est = run_filter(&rec, gyro, ThesisConfig::default());
        let upright = rec
            .iter()
            .filter_map(|r| r.compass)
            .filter(|c| c.frame == CompassFrame::UprightFront)
            .count();
        let (mut sq, mut max, mut n, mut tot) = (0.0, 0.0f64, 0.0, 0.0);
        for e in est.iter().filter(|e| e.t_ns > 1_000_000_000) {
            let truth = g.truth(0, e.t_ns).unwrap();
            let x = truth.rotation.col(0);
            let err = deg(error_angle(e.limb, [x.x as f32, x.y as f32, x.z as f32]));
            let total = orientation_error(&e.q, &quat(&truth.rotation))
                .unwrap()
                .total
                .to_degrees();
            tot += total * total;
            sq += err * err;
            max = max.max(err);
            n += 1.0;
        }
        let rms = (sq / n).sqrt();
        let total_rms = (tot / n).sqrt();
        let mode = if switch {
            "level + upright front"
        } else {
            "level only"
        };
        println!("  {mode:<22} {rms:6.2} {max:7.2}  | {total_rms:21.2} | {upright}");
        assert!(rms.is_finite() && total_rms.is_finite() && max >= rms);
        if switch {
            assert!(upright > 10, "the compass never switched frames");
            assert!(rms < 10.0, "RMS {rms:.2}° with frame switching");
        } else {
            assert_eq!(upright, 0);
        }
        rms_by_mode.push((rms, total_rms));
    }
    println!(
        "  frame switching changes limb RMS by {:+.1} %, total orientation RMS by {:+.1} %",
        100.0 * (rms_by_mode[0].0 / rms_by_mode[1].0 - 1.0),
        100.0 * (rms_by_mode[0].1 / rms_by_mode[1].1 - 1.0)
    );
}
