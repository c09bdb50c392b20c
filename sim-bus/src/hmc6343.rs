//! HMC6343 tilt-compensated compass, command level (SENSORS.md; Honeywell HMC6343 datasheet
//! "Command Protocol", "EEPROM registers"; thesis sec. 3.1.3, 3.4.3).
//!
//! The part measures with its own accelerometer and magnetometer at 1, 5 or 10 Hz (EEPROM OP
//! mode 2, bits 1:0; read at power-up and reset only) and computes heading, pitch and roll by
//! tilt compensation — here by calling [`frames::compass::tilt_compensate`] on its simulated,
//! noisy, misaligned, hard-iron-offset readings in the commanded orientation frame, then
//! [`frames::compass::to_words`] (0.1° resolution). So linear acceleration tilts its gravity
//! estimate and corrupts all three angles, a nearby magnet corrupts heading, and near pitch ±90°
//! heading and roll are ill-conditioned, all as on the real part.
//!
//! Protocol, as modelled:
//! - Commands are single written bytes (EEPROM read `0xE1 a`, write `0xF1 a d`). Posts
//!   (`0x40` accel, `0x45` mag, `0x50` heading, `0x55` tilt, `0x65` OP mode 1) prepare a
//!   response from the **latest measurement** (between updates the same result is returned)
//!   that may be read **1 ms after the command** (6 bytes of big-endian words; OP mode 1 is one
//!   byte). EEPROM reads answer after 10 ms; EEPROM writes take 10 ms; reset takes 500 ms;
//!   orientation, mode and calibration commands take 1 ms.
//! - **While a command is being processed the part does not acknowledge its address**: a read
//!   issued too early, or any transaction during the 500 ms after reset, fails with
//!   `NoAcknowledge(Address)`. A read with no response pending (nothing posted, or already read)
//!   is NACKed too. Bytes read beyond the response are 0x00.
//! - Unknown commands and commands missing their argument bytes are acknowledged and ignored.
//! - Run (`0x75`) measures continuously; standby (`0x76`) and sleep (`0x83`) stop measuring and
//!   posts return the last measurement (sleep ignores everything but wake `0x84`, reset and
//!   EEPROM access). Reset (`0x82`) returns to run, level orientation, rate from the EEPROM.
//! - User calibration (`0x71` … `0x7E`): while in calibration mode every measurement updates
//!   the min/max of each magnetometer axis; exit stores the midpoints as the hard-iron offsets
//!   in EEPROM 0x0E–0x13 (signed 16-bit, 0.1 µT) and subtracts them from then on. Axes swept
//!   by less than [`CAL_MIN_SPAN_UT`] (z, when the turns were level) keep their old offset.
//! - The EEPROM deviation and variation words (0x0A–0x0D, tenths of a degree) are added to the
//!   heading, as on the part. The IIR filter (OP mode 1 bit 5) is not modelled.
//! - The EEPROM survives power cycles, as on the part: [`Hmc6343::with_eeprom`] powers a unit
//!   up with an image saved by [`Hmc6343::eeprom`] (e.g. after a user calibration in an earlier
//!   run), [`Hmc6343::new`] with [`FACTORY_EEPROM`]. The image is taken as is, exactly as if its
//!   bytes had been written with `0xF1` and the part reset: rate from OP mode 2, offsets,
//!   deviation and variation from then on; the stored OP mode 1 (0x04) and slave address (0x00)
//!   read back but, as for written ones, do not act — the model always comes up in run mode,
//!   level, answering at [`ADDRESS`] (the datasheet's address change after power-up is not
//!   modelled). Nothing in the image is validated: the datasheet documents no check.
//! - Accel words are mg, mag words 0.1 µT (1 mG), both in the current orientation frame's axes;
//!   tilt data is pitch, roll (0.1°) and temperature (0.1 °C, fixed 25.0 °C).
//!
//! The compass's axes are the board's (level frame = board frame, `docs/frames.md`), up to the
//! breakout's tilt [`Hmc6343Errors::misalignment`] (thesis sec. 3.4.1: the compass sits on its
//! own breakout about an inch above the board).

use crate::adxl345::small_rotation;
use crate::fault::{FaultKnobs, FaultState};
use crate::math::{Mat3, Vec3};
use crate::rng::{self, Rng};
use crate::truth::{BoardInputs, STANDARD_GRAVITY};
use frames::compass::{board_to_frame, tilt_compensate, to_words, HeadingPitchRoll};
use protocol::{CompassFrame, CompassWords};

/// 7-bit address (0x32 write / 0x33 read as 8-bit bytes).
pub const ADDRESS: u8 = 0x19;

/// Commands (SENSORS.md).
pub mod cmd {
    /// Post accel data.
    pub const POST_ACCEL: u8 = 0x40;
    /// Post mag data.
    pub const POST_MAG: u8 = 0x45;
    /// Post heading data.
    pub const POST_HEADING: u8 = 0x50;
    /// Post tilt data.
    pub const POST_TILT: u8 = 0x55;
    /// Post OP mode 1.
    pub const POST_OP_MODE1: u8 = 0x65;
    /// Enter user calibration.
    pub const ENTER_CAL: u8 = 0x71;
    /// Orientation level.
    pub const LEVEL: u8 = 0x72;
    /// Orientation upright sideways.
    pub const UPRIGHT_SIDEWAYS: u8 = 0x73;
    /// Orientation upright flat front.
    pub const UPRIGHT_FRONT: u8 = 0x74;
    /// Run mode.
    pub const RUN: u8 = 0x75;
    /// Standby mode.
    pub const STANDBY: u8 = 0x76;
    /// Exit user calibration.
    pub const EXIT_CAL: u8 = 0x7E;
    /// Reset.
    pub const RESET: u8 = 0x82;
    /// Sleep.
    pub const SLEEP: u8 = 0x83;
    /// Wake.
    pub const WAKE: u8 = 0x84;
    /// EEPROM read (`0xE1 addr`).
    pub const EEPROM_READ: u8 = 0xE1;
    /// EEPROM write (`0xF1 addr data`).
    pub const EEPROM_WRITE: u8 = 0xF1;
}

/// EEPROM addresses.
pub mod ee {
    /// Slave address (8-bit form, 0x32).
    pub const SLAVE_ADDRESS: u8 = 0x00;
    /// Software version.
    pub const SW_VERSION: u8 = 0x02;
    /// OP mode 1 (power-up orientation and mode).
    pub const OP_MODE1: u8 = 0x04;
    /// OP mode 2 (measurement rate, bits 1:0).
    pub const OP_MODE2: u8 = 0x05;
    /// Deviation angle, LSB (tenths of a degree, signed 16-bit).
    pub const DEVIATION_LSB: u8 = 0x0A;
    /// Variation angle, LSB.
    pub const VARIATION_LSB: u8 = 0x0C;
    /// Hard-iron X offset, LSB (Y at 0x10, Z at 0x12).
    pub const X_OFFSET_LSB: u8 = 0x0E;
}

/// The EEPROM as shipped: address 0x32, software version 0x05, OP mode 1 0x11 (level, run),
/// OP mode 2 0x01 (5 Hz); deviation, variation and hard-iron offsets zero.
pub const FACTORY_EEPROM: [u8; 0x20] = {
    let mut e = [0u8; 0x20];
    e[ee::SLAVE_ADDRESS as usize] = 0x32;
    e[ee::SW_VERSION as usize] = 0x05;
    e[ee::OP_MODE1 as usize] = 0x11;
    e[ee::OP_MODE2 as usize] = 0x01; // 5 Hz, the factory default
    e
};

/// Processing times (datasheet).
pub mod timing {
    /// Post commands and orientation/mode commands, ns (1 ms).
    pub const COMMAND_NS: u64 = 1_000_000;
    /// EEPROM read and write, ns (10 ms).
    pub const EEPROM_NS: u64 = 10_000_000;
    /// Reset and power-up, ns (500 ms).
    pub const RESET_NS: u64 = 500_000_000;
}

/// Smallest min-to-max sweep (µT) of an axis for the user calibration to set its offset.
pub const CAL_MIN_SPAN_UT: f64 = 10.0;

/// Distribution of per-unit errors of the compass's internal sensors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hmc6343ErrorSpec {
    /// Internal accelerometer bias, 1σ per axis, g: 0.008 (≈ 0.5° of tilt; sized with the next
    /// two and the misalignment to give the datasheet's typical 1° pitch/roll accuracy).
    pub accel_bias_sd_g: f64,
    /// Internal accelerometer noise per measurement, 1σ per axis, g: 0.006.
    pub accel_noise_sd_g: f64,
    /// Internal accelerometer scale error, 1σ fraction: 0.01.
    pub accel_scale_sd: f64,
    /// Magnetometer noise per measurement, 1σ per axis, µT: 0.3 (with 21 µT of horizontal field
    /// about 0.8° of heading; with the tilt errors about the datasheet's 2° rms heading).
    pub mag_noise_sd_ut: f64,
    /// Uncalibrated hard-iron offset (the board's own magnetised parts), 1σ per axis, µT: 0.7
    /// (assumption; thesis sec. 3.4.3 — removed by the user calibration).
    pub hard_iron_sd_ut: f64,
    /// Tilt of the compass breakout relative to the board, 1σ per axis, degrees: 0.5 (thesis
    /// sec. 3.4.1; an assumption).
    pub misalignment_sd_deg: f64,
}

impl Default for Hmc6343ErrorSpec {
    fn default() -> Self {
        Hmc6343ErrorSpec {
            accel_bias_sd_g: 0.008,
            accel_noise_sd_g: 0.006,
            accel_scale_sd: 0.01,
            mag_noise_sd_ut: 0.3,
            hard_iron_sd_ut: 0.7,
            misalignment_sd_deg: 0.5,
        }
    }
}

/// One unit's errors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hmc6343Errors {
    /// Accelerometer bias per axis, g.
    pub accel_bias_g: [f64; 3],
    /// Accelerometer noise, 1σ g.
    pub accel_noise_sd_g: f64,
    /// Accelerometer scale per axis.
    pub accel_scale: [f64; 3],
    /// Magnetometer noise, 1σ µT.
    pub mag_noise_sd_ut: f64,
    /// Hard-iron offset per axis, µT (compass axes).
    pub hard_iron_ut: [f64; 3],
    /// Compass → board rotation.
    pub misalignment: Mat3,
}

impl Hmc6343Errors {
    /// A perfect compass (its words are then exact up to 0.1° quantisation and f32 maths).
    pub fn ideal() -> Hmc6343Errors {
        Hmc6343Errors {
            accel_bias_g: [0.0; 3],
            accel_noise_sd_g: 0.0,
            accel_scale: [1.0; 3],
            mag_noise_sd_ut: 0.0,
            hard_iron_ut: [0.0; 3],
            misalignment: Mat3::IDENTITY,
        }
    }
    /// One unit drawn from `spec`.
    pub fn draw(spec: &Hmc6343ErrorSpec, rng: &mut Rng) -> Hmc6343Errors {
        let mut e = Hmc6343Errors::ideal();
        for i in 0..3 {
            e.accel_bias_g[i] = rng.normal() * spec.accel_bias_sd_g;
            e.accel_scale[i] = 1.0 + rng.normal() * spec.accel_scale_sd;
            e.hard_iron_ut[i] = rng.normal() * spec.hard_iron_sd_ut;
        }
        e.accel_noise_sd_g = spec.accel_noise_sd_g;
        e.mag_noise_sd_ut = spec.mag_noise_sd_ut;
        e.misalignment = small_rotation(rng, spec.misalignment_sd_deg);
        e
    }
}

/// The part did not acknowledge its address (busy, asleep with nothing to send, or nothing
/// pending to read).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Nack;

/// Measurement mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Hmc6343Mode {
    /// Measuring continuously.
    Run,
    /// Not measuring; answers commands.
    Standby,
    /// Asleep: only wake, reset and EEPROM commands act.
    Sleep,
}

/// One measurement's results.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Hmc6343Measurement {
    /// Heading data words.
    pub words: CompassWords,
    /// Own accelerometer, mg, frame axes.
    pub accel_mg: [i16; 3],
    /// Own magnetometer after the hard-iron correction, 0.1 µT, frame axes.
    pub mag_tenth_ut: [i16; 3],
}

/// The HMC6343 model.
#[derive(Debug, Clone)]
pub struct Hmc6343 {
    /// This unit's errors.
    pub errors: Hmc6343Errors,
    /// Fault injection.
    pub faults: FaultState,
    eeprom: [u8; 0x20],
    frame: CompassFrame,
    mode: Hmc6343Mode,
    busy_until: u64,
    response: [u8; 6],
    response_len: usize,
    response_pending: bool,
    run_since: u64,
    rate_code: u8,
    latest_index: Option<u64>,
    latest: Hmc6343Measurement,
    calibrating: bool,
    cal_min: [f64; 3],
    cal_max: [f64; 3],
    noise_key: u64,
}

impl Hmc6343 {
    /// A unit with `errors` and the [`FACTORY_EEPROM`], seeded by `seed`, powered up and ready
    /// at `ready_at_ns` (`0` = powered before the simulation started).
    pub fn new(errors: Hmc6343Errors, faults: FaultKnobs, seed: u64, ready_at_ns: u64) -> Hmc6343 {
        Hmc6343::with_eeprom(errors, faults, seed, ready_at_ns, FACTORY_EEPROM)
    }

    /// As [`Hmc6343::new`], but powering up with `eeprom` as its stored EEPROM (an image from
    /// [`Hmc6343::eeprom`]; taken as is, see the module docs).
    pub fn with_eeprom(
        errors: Hmc6343Errors,
        faults: FaultKnobs,
        seed: u64,
        ready_at_ns: u64,
        eeprom: [u8; 0x20],
    ) -> Hmc6343 {
        let mut h = Hmc6343 {
            errors,
            faults: FaultState::new(faults, rng::derive(seed, 1)),
            eeprom,
            frame: CompassFrame::Level,
            mode: Hmc6343Mode::Run,
            busy_until: 0,
            response: [0; 6],
            response_len: 0,
            response_pending: false,
            run_since: 0,
            rate_code: 1,
            latest_index: None,
            latest: Hmc6343Measurement::default(),
            calibrating: false,
            cal_min: [f64::INFINITY; 3],
            cal_max: [f64::NEG_INFINITY; 3],
            noise_key: rng::derive(seed, 2),
        };
        h.restart(ready_at_ns);
        h
    }

    /// Come out of reset at `t`: state from the EEPROM (the firmware's driver relies on the
    /// orientation falling back to level).
    fn restart(&mut self, t: u64) {
        self.busy_until = t;
        self.frame = CompassFrame::Level;
        self.mode = Hmc6343Mode::Run;
        self.rate_code = self.eeprom[ee::OP_MODE2 as usize] & 0x03;
        self.run_since = t;
        self.latest_index = None;
        self.response_pending = false;
        self.calibrating = false;
    }

    /// Measurement rate in Hz (1, 5 or 10; code 3 is reserved and treated as 10).
    pub fn rate_hz(&self) -> u32 {
        match self.rate_code {
            0 => 1,
            1 => 5,
            _ => 10,
        }
    }

    /// The orientation frame in use.
    pub fn frame(&self) -> CompassFrame {
        self.frame
    }

    /// The mode.
    pub fn mode(&self) -> Hmc6343Mode {
        self.mode
    }

    /// The EEPROM contents.
    pub fn eeprom(&self) -> &[u8; 0x20] {
        &self.eeprom
    }

    /// The latest measurement (what a post would return now).
    pub fn latest(&self) -> Hmc6343Measurement {
        self.latest
    }

    /// When the latest measurement (the one posts report) was taken, ns; `None` before the
    /// first one after power-up, reset, wake or an orientation change. Truth comparisons
    /// should use this instant, not the time of the read: the words are up to one update
    /// period (100 ms at 10 Hz) old.
    pub fn latest_update_ns(&self) -> Option<u64> {
        let period = 1_000_000_000 / self.rate_hz() as u64;
        self.latest_index.map(|k| self.run_since + k * period)
    }

    /// Whether the part acknowledges its address at `now` (not processing a command).
    pub fn ready(&self, now: u64) -> bool {
        now >= self.busy_until
    }

    fn eeprom_i16(&self, lsb: u8) -> i16 {
        let i = lsb as usize;
        i16::from_le_bytes([self.eeprom[i], self.eeprom[i + 1]])
    }

    /// Bring the latest measurement up to date at `now`.
    fn update(&mut self, now: u64, inputs_at: &mut dyn FnMut(u64) -> BoardInputs) {
        if self.mode != Hmc6343Mode::Run || self.faults.knobs.stuck_output || now < self.run_since {
            return;
        }
        let period = 1_000_000_000 / self.rate_hz() as u64;
        let k = (now - self.run_since) / period;
        if self.latest_index == Some(k) {
            return;
        }
        // Calibration sees every measurement; otherwise only the latest one matters.
        let first = match self.latest_index {
            Some(prev) if self.calibrating => (prev + 1).max(k.saturating_sub(600)),
            _ => k,
        };
        for j in first..=k {
            let t = self.run_since + j * period;
            self.latest = self.measure(j, &inputs_at(t));
        }
        self.latest_index = Some(k);
    }

    fn measure(&mut self, k: u64, inputs: &BoardInputs) -> Hmc6343Measurement {
        let e = &self.errors;
        let key = self.noise_key;
        let n = |axis: u64| rng::normal_at(key, 8 * k + axis);
        let a_chip = e.misalignment.tmul_vec(inputs.specific_force) * (1.0 / STANDARD_GRAVITY);
        let m_chip = e.misalignment.tmul_vec(inputs.field);
        let mut a = [0.0f64; 3];
        let mut m = [0.0f64; 3];
        for i in 0..3 {
            a[i] = a_chip.get(i) * e.accel_scale[i]
                + e.accel_bias_g[i]
                + n(i as u64) * e.accel_noise_sd_g;
            m[i] = m_chip.get(i) + e.hard_iron_ut[i] + n(3 + i as u64) * e.mag_noise_sd_ut;
        }
        if self.calibrating {
            for (i, mi) in m.iter().enumerate() {
                self.cal_min[i] = self.cal_min[i].min(*mi);
                self.cal_max[i] = self.cal_max[i].max(*mi);
            }
        }
        for (i, mi) in m.iter_mut().enumerate() {
            *mi -= self.eeprom_i16(ee::X_OFFSET_LSB + 2 * i as u8) as f64 * 0.1;
        }
        let a32 = Vec3::from_array(a).to_f32();
        let m32 = Vec3::from_array(m).to_f32();
        let words = match tilt_compensate(a32, m32, self.frame) {
            Some(hpr) => {
                let offset_tenths = self.eeprom_i16(ee::DEVIATION_LSB) as f32
                    + self.eeprom_i16(ee::VARIATION_LSB) as f32;
                let mut h = hpr.heading + (offset_tenths / 10.0).to_radians();
                let tau = core::f32::consts::TAU;
                h -= libm::floorf(h / tau) * tau;
                if h >= tau {
                    h -= tau;
                }
                to_words(HeadingPitchRoll { heading: h, ..hpr })
            }
            // Free fall or no field: the part's arithmetic has nothing to work with.
            None => CompassWords::default(),
        };
        let af = board_to_frame(a32, self.frame);
        let mf = board_to_frame(m32, self.frame);
        let q = |v: f32, k: f32| libm::roundf(v * k).clamp(i16::MIN as f32, i16::MAX as f32) as i16;
        Hmc6343Measurement {
            words,
            accel_mg: [q(af[0], 1000.0), q(af[1], 1000.0), q(af[2], 1000.0)],
            mag_tenth_ut: [q(mf[0], 10.0), q(mf[1], 10.0), q(mf[2], 10.0)],
        }
    }

    fn respond(&mut self, now: u64, bytes: &[u8]) {
        let n = bytes.len().min(6);
        self.response = [0; 6];
        self.response[..n].copy_from_slice(&bytes[..n]);
        self.response_len = n;
        self.response_pending = true;
        self.busy_until = now + timing::COMMAND_NS;
    }

    fn words_response(&mut self, now: u64, w: [i16; 3]) {
        let mut b = [0u8; 6];
        for i in 0..3 {
            b[2 * i..2 * i + 2].copy_from_slice(&w[i].to_be_bytes());
        }
        self.respond(now, &b);
    }

    fn op_mode1(&self) -> u8 {
        let frame = match self.frame {
            CompassFrame::Level => 0x01,
            CompassFrame::UprightSideways => 0x02,
            CompassFrame::UprightFront => 0x04,
        };
        let mode = match self.mode {
            Hmc6343Mode::Run => 0x10,
            Hmc6343Mode::Standby => 0x08,
            Hmc6343Mode::Sleep => 0x00,
        };
        frame | mode | if self.calibrating { 0x40 } else { 0 }
    }

    /// An I²C write to the part. [`Nack`] means the address was not acknowledged.
    pub fn write(
        &mut self,
        now: u64,
        bytes: &[u8],
        inputs_at: &mut dyn FnMut(u64) -> BoardInputs,
    ) -> Result<(), Nack> {
        if !self.ready(now) {
            return Err(Nack);
        }
        self.update(now, inputs_at);
        let Some(&c) = bytes.first() else {
            return Ok(()); // an address-only write (bus scan): acknowledged
        };
        let asleep = self.mode == Hmc6343Mode::Sleep;
        let busy = |s: &mut Self, ns: u64| s.busy_until = now + ns;
        match c {
            cmd::EEPROM_READ => {
                if let Some(&a) = bytes.get(1) {
                    let v = self.eeprom.get(a as usize).copied().unwrap_or(0);
                    self.respond(now, &[v]);
                    busy(self, timing::EEPROM_NS);
                }
            }
            cmd::EEPROM_WRITE => {
                if let (Some(&a), Some(&d)) = (bytes.get(1), bytes.get(2)) {
                    if let Some(slot) = self.eeprom.get_mut(a as usize) {
                        *slot = d;
                    }
                    busy(self, timing::EEPROM_NS);
                }
            }
            cmd::RESET => self.restart(now + timing::RESET_NS),
            cmd::WAKE if asleep => {
                self.mode = Hmc6343Mode::Run;
                self.run_since = now;
                self.latest_index = None;
                busy(self, timing::COMMAND_NS);
            }
            _ if asleep => {}
            cmd::POST_HEADING => {
                let w = self.latest.words;
                self.words_response(now, [w.heading as i16, w.pitch, w.roll]);
            }
            cmd::POST_TILT => {
                let w = self.latest.words;
                self.words_response(now, [w.pitch, w.roll, 250]);
            }
            cmd::POST_ACCEL => self.words_response(now, self.latest.accel_mg),
            cmd::POST_MAG => self.words_response(now, self.latest.mag_tenth_ut),
            cmd::POST_OP_MODE1 => {
                let v = self.op_mode1();
                self.respond(now, &[v]);
            }
            cmd::LEVEL | cmd::UPRIGHT_SIDEWAYS | cmd::UPRIGHT_FRONT => {
                self.frame = match c {
                    cmd::LEVEL => CompassFrame::Level,
                    cmd::UPRIGHT_SIDEWAYS => CompassFrame::UprightSideways,
                    _ => CompassFrame::UprightFront,
                };
                // The next post reports in the new frame: re-measure from the next update.
                self.latest_index = None;
                busy(self, timing::COMMAND_NS);
            }
            cmd::RUN => {
                if self.mode != Hmc6343Mode::Run {
                    self.mode = Hmc6343Mode::Run;
                    self.run_since = now;
                    self.latest_index = None;
                }
                busy(self, timing::COMMAND_NS);
            }
            cmd::STANDBY => {
                self.mode = Hmc6343Mode::Standby;
                busy(self, timing::COMMAND_NS);
            }
            cmd::SLEEP => {
                self.mode = Hmc6343Mode::Sleep;
                busy(self, timing::COMMAND_NS);
            }
            cmd::ENTER_CAL => {
                self.calibrating = true;
                self.cal_min = [f64::INFINITY; 3];
                self.cal_max = [f64::NEG_INFINITY; 3];
                busy(self, timing::COMMAND_NS);
            }
            cmd::EXIT_CAL => {
                if self.calibrating && self.cal_min[0].is_finite() {
                    for i in 0..3 {
                        // An axis the turns did not sweep (z, for level turns) has no usable
                        // midpoint: keep its stored offset.
                        if self.cal_max[i] - self.cal_min[i] < CAL_MIN_SPAN_UT {
                            continue;
                        }
                        let mid = 0.5 * (self.cal_min[i] + self.cal_max[i]);
                        let v = libm::round(mid * 10.0).clamp(-32768.0, 32767.0) as i16;
                        let [lo, hi] = v.to_le_bytes();
                        let at = (ee::X_OFFSET_LSB + 2 * i as u8) as usize;
                        self.eeprom[at] = lo;
                        self.eeprom[at + 1] = hi;
                    }
                    self.latest_index = None;
                }
                self.calibrating = false;
                busy(self, timing::EEPROM_NS);
            }
            _ => {} // unknown command: acknowledged, ignored
        }
        Ok(())
    }

    /// An I²C read from the part. [`Nack`] means the address was not acknowledged.
    pub fn read(&mut self, now: u64, buf: &mut [u8]) -> Result<(), Nack> {
        if !self.ready(now) || !self.response_pending {
            return Err(Nack);
        }
        for (i, b) in buf.iter_mut().enumerate() {
            *b = if i < self.response_len {
                self.response[i]
            } else {
                0
            };
        }
        self.response_pending = false;
        self.faults.corrupt(buf);
        Ok(())
    }
}
