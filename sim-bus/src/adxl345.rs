//! ADXL345 3-axis accelerometer, register level (SENSORS.md; Analog Devices ADXL345 datasheet
//! rev. E, register map table 19).
//!
//! - I²C address 0x53 (ALT ADDRESS low, the garment's wiring) by default.
//! - A write's first byte sets the register pointer, further bytes go to consecutive registers;
//!   reads auto-increment from the pointer (datasheet "I²C": multi-byte reads of DATAX0..DATAZ1
//!   are the recommended way to get a consistent sample, and here a read transaction takes one
//!   snapshot of the data registers, as the part's read buffer does).
//! - Power-up state: standby (POWER_CTL.Measure = 0), BW_RATE = 0x0A (100 Hz), DATA_FORMAT
//!   = 0x00 (±2 g, 10-bit, right-justified). Data registers read 0 until the first sample after
//!   Measure is set; samples are taken at the output data rate, timed from the Measure write,
//!   and between samples the registers hold the last one.
//! - INT_SOURCE (0x30) reports DATA_READY (bit 7: a sample not yet read) and Overrun (bit 0: a
//!   sample was replaced unread); reading any DATA register clears both, as in bypass mode.
//! - FIFO_CTL is stored; only bypass mode is modelled, so FIFO_STATUS reports 0 entries.
//!   Tap, activity and free-fall thresholds (0x1D, 0x21–0x2A) are stored and read back, but
//!   those events are never raised; self-test (DATA_FORMAT bit 7) does not move the output.
//! - Reserved registers 0x01–0x1C and anything above 0x39 read 0x00 and ignore writes (the
//!   datasheet leaves them undefined); read-only registers ignore writes.
//!
//! Chip axes are the board's axes (the garment's boards mount the ADXL345 square to the board);
//! [`Adxl345Errors::misalignment`] adds the small solder tilt of thesis sec. 3.4.1.

use crate::fault::{FaultKnobs, FaultState};
use crate::math::{Mat3, Vec3};
use crate::rng::{self, Rng};
use crate::truth::{BoardInputs, STANDARD_GRAVITY};

/// 7-bit address with ALT ADDRESS tied low (the garment's boards).
pub const ADDRESS: u8 = 0x53;
/// 7-bit address with ALT ADDRESS tied high.
pub const ADDRESS_ALT: u8 = 0x1D;
/// DEVID's fixed value.
pub const DEVICE_ID: u8 = 0xE5;

/// Register addresses (datasheet table 19).
pub mod reg {
    /// Device ID, reads 0xE5.
    pub const DEVID: u8 = 0x00;
    /// X offset, 15.6 mg/LSB two's complement.
    pub const OFSX: u8 = 0x1E;
    /// Y offset.
    pub const OFSY: u8 = 0x1F;
    /// Z offset.
    pub const OFSZ: u8 = 0x20;
    /// Data rate and power mode.
    pub const BW_RATE: u8 = 0x2C;
    /// Power-saving features control (bit 3 Measure).
    pub const POWER_CTL: u8 = 0x2D;
    /// Interrupt enable.
    pub const INT_ENABLE: u8 = 0x2E;
    /// Interrupt mapping.
    pub const INT_MAP: u8 = 0x2F;
    /// Interrupt source (read only).
    pub const INT_SOURCE: u8 = 0x30;
    /// Data format control.
    pub const DATA_FORMAT: u8 = 0x31;
    /// X data, low byte (0x32..=0x37 hold X, Y, Z little-endian).
    pub const DATAX0: u8 = 0x32;
    /// Z data, high byte.
    pub const DATAZ1: u8 = 0x37;
    /// FIFO control.
    pub const FIFO_CTL: u8 = 0x38;
    /// FIFO status (read only).
    pub const FIFO_STATUS: u8 = 0x39;
}

/// Distribution of per-unit errors, from which [`Adxl345Errors::draw`] picks one chip.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Adxl345ErrorSpec {
    /// Typical full-resolution scale factor, mg/LSB: 3.9 (datasheet; SENSORS.md).
    pub sensitivity_typ_mg_per_lsb: f64,
    /// Unit-to-unit spread of the scale factor, 1σ mg/LSB: 0.1, clamped to the datasheet's
    /// 3.5–4.3 mg/LSB limits (SENSORS.md, thesis sec. 3.4.2).
    pub sensitivity_sd_mg_per_lsb: f64,
    /// 0 g offset spread, 1σ mg, x and y: 40, clamped to ±150 mg (datasheet limits, thesis 3.4.2).
    pub offset_sd_xy_mg: f64,
    /// 0 g offset spread, 1σ mg, z: 60, clamped to ±250 mg.
    pub offset_sd_z_mg: f64,
    /// Output noise at 100 Hz ODR, LSB rms per axis: 1.0 (SENSORS.md "about 1 LSB rms"); scales
    /// with √(ODR/100 Hz) since the part's bandwidth is ODR/2.
    pub noise_lsb_rms_100hz: f64,
    /// Mounting tilt of the chip on the board, 1σ per axis, degrees: 0.5 (thesis sec. 3.4.1's
    /// soldering error; an assumption, not a datasheet figure).
    pub misalignment_sd_deg: f64,
}

impl Default for Adxl345ErrorSpec {
    fn default() -> Self {
        Adxl345ErrorSpec {
            sensitivity_typ_mg_per_lsb: 3.9,
            sensitivity_sd_mg_per_lsb: 0.1,
            offset_sd_xy_mg: 40.0,
            offset_sd_z_mg: 60.0,
            noise_lsb_rms_100hz: 1.0,
            misalignment_sd_deg: 0.5,
        }
    }
}

/// One chip's actual errors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Adxl345Errors {
    /// Actual full-resolution scale factor per axis, mg/LSB (typ. 3.9).
    pub sensitivity_mg_per_lsb: [f64; 3],
    /// Actual 0 g offset per axis, mg.
    pub offset_mg: [f64; 3],
    /// Noise at 100 Hz ODR per axis, LSB rms.
    pub noise_lsb_rms_100hz: [f64; 3],
    /// Chip → board rotation (identity for a perfectly soldered chip).
    pub misalignment: Mat3,
}

impl Adxl345Errors {
    /// A perfect chip: typical scale factor, no offset, no noise, square to the board.
    pub fn ideal() -> Adxl345Errors {
        Adxl345Errors {
            sensitivity_mg_per_lsb: [3.9; 3],
            offset_mg: [0.0; 3],
            noise_lsb_rms_100hz: [0.0; 3],
            misalignment: Mat3::IDENTITY,
        }
    }
    /// One chip drawn from `spec`.
    pub fn draw(spec: &Adxl345ErrorSpec, rng: &mut Rng) -> Adxl345Errors {
        let mut e = Adxl345Errors::ideal();
        for i in 0..3 {
            e.sensitivity_mg_per_lsb[i] = (spec.sensitivity_typ_mg_per_lsb
                + rng.normal() * spec.sensitivity_sd_mg_per_lsb)
                .clamp(3.5, 4.3);
            let (sd, lim) = if i == 2 {
                (spec.offset_sd_z_mg, 250.0)
            } else {
                (spec.offset_sd_xy_mg, 150.0)
            };
            e.offset_mg[i] = rng.normal_clamped(sd, lim);
            e.noise_lsb_rms_100hz[i] = spec.noise_lsb_rms_100hz;
        }
        e.misalignment = small_rotation(rng, spec.misalignment_sd_deg);
        e
    }
}

/// A small random rotation with `sd_deg` per axis (solder tilt).
pub(crate) fn small_rotation(rng: &mut Rng, sd_deg: f64) -> Mat3 {
    let a = Vec3::new(rng.normal(), rng.normal(), rng.normal()) * sd_deg.to_radians();
    let angle = a.norm();
    if angle == 0.0 {
        Mat3::IDENTITY
    } else {
        Mat3::axis_angle(a * (1.0 / angle), angle)
    }
}

/// The ADXL345 model.
#[derive(Debug, Clone)]
pub struct Adxl345 {
    /// This chip's errors.
    pub errors: Adxl345Errors,
    /// Fault injection.
    pub faults: FaultState,
    address: u8,
    regs: [u8; 0x40],
    pointer: u8,
    measure_since_ns: Option<u64>,
    /// Index of the sample in the data registers (None: none yet).
    latched: Option<u64>,
    /// Index of the last sample a DATA read saw.
    read_index: Option<u64>,
    noise_key: u64,
}

impl Adxl345 {
    /// A chip at `address` with `errors`, noise seeded by `seed`.
    pub fn new(address: u8, errors: Adxl345Errors, faults: FaultKnobs, seed: u64) -> Adxl345 {
        let mut a = Adxl345 {
            errors,
            faults: FaultState::new(faults, rng::derive(seed, 1)),
            address,
            regs: [0; 0x40],
            pointer: 0,
            measure_since_ns: None,
            latched: None,
            read_index: None,
            noise_key: rng::derive(seed, 2),
        };
        a.reset();
        a
    }

    /// Power-on reset values (datasheet table 19).
    pub fn reset(&mut self) {
        self.regs = [0; 0x40];
        self.regs[reg::DEVID as usize] = DEVICE_ID;
        self.regs[reg::BW_RATE as usize] = 0x0A;
        self.regs[reg::INT_SOURCE as usize] = 0x02;
        self.pointer = 0;
        self.measure_since_ns = None;
        self.latched = None;
        self.read_index = None;
    }

    /// Its 7-bit I²C address.
    pub fn address(&self) -> u8 {
        self.address
    }

    /// Output data rate configured in BW_RATE, Hz: 3200 / 2^(15 − code) (datasheet table 7).
    pub fn output_rate_hz(&self) -> f64 {
        let code = (self.regs[reg::BW_RATE as usize] & 0x0F) as u32;
        3200.0 / (1u32 << (15 - code)) as f64
    }

    fn period_ns(&self) -> u64 {
        (1e9 / self.output_rate_hz()) as u64
    }

    /// Whether Measure is set.
    pub fn measuring(&self) -> bool {
        self.measure_since_ns.is_some()
    }

    /// Index of the latest sample at `now` (samples at `since + k·period`, k ≥ 1).
    fn sample_index(&self, now: u64) -> Option<u64> {
        let since = self.measure_since_ns?;
        let k = now.saturating_sub(since) / self.period_ns();
        (k >= 1).then_some(k)
    }

    /// Bring the data registers up to date at `now`, sampling `inputs_at` at the sample instant.
    fn update(&mut self, now: u64, inputs_at: &mut dyn FnMut(u64) -> BoardInputs) {
        if self.faults.knobs.stuck_output {
            return;
        }
        let Some(k) = self.sample_index(now) else {
            return;
        };
        if self.latched == Some(k) {
            return;
        }
        let Some(since) = self.measure_since_ns else {
            return;
        };
        let t = since + k * self.period_ns();
        let inputs = inputs_at(t);
        let counts = self.convert(inputs.specific_force, k);
        for (i, c) in counts.iter().enumerate() {
            let [lo, hi] = c.to_le_bytes();
            self.regs[reg::DATAX0 as usize + 2 * i] = lo;
            self.regs[reg::DATAX0 as usize + 2 * i + 1] = hi;
        }
        // Overrun: a sample was replaced unread (the latched one, or ones skipped entirely).
        let skipped = self.latched.is_some_and(|l| k > l + 1);
        let unread = self.latched.is_some() && self.latched != self.read_index;
        let src = &mut self.regs[reg::INT_SOURCE as usize];
        if skipped || unread {
            *src |= 0x01;
        }
        *src |= 0x80;
        self.latched = Some(k);
    }

    /// Counts (as the DATA registers hold them) for specific force `f` (board axes, m/s²).
    fn convert(&self, f: Vec3, k: u64) -> [i16; 3] {
        let fmt = self.regs[reg::DATA_FORMAT as usize];
        let range = (fmt & 0x03) as u32; // 0: ±2 g … 3: ±16 g
        let full_res = fmt & 0x08 != 0;
        let left = fmt & 0x04 != 0;
        let chip = self.errors.misalignment.tmul_vec(f);
        let low_power = self.regs[reg::BW_RATE as usize] & 0x10 != 0;
        // Noise bandwidth is ODR/2; low-power mode is noisier (datasheet: about 1.5×).
        let noise_scale =
            libm::sqrt(self.output_rate_hz() / 100.0) * if low_power { 1.5 } else { 1.0 };
        let mut out = [0i16; 3];
        for (i, o) in out.iter_mut().enumerate() {
            let ofs_reg = self.regs[reg::OFSX as usize + i] as i8 as f64;
            let mg =
                chip.get(i) / STANDARD_GRAVITY * 1000.0 + self.errors.offset_mg[i] + ofs_reg * 15.6;
            let sens = self.errors.sensitivity_mg_per_lsb[i];
            // 10-bit mode: the scale factor doubles with each range step; full resolution keeps
            // 3.9 mg/LSB and grows the word (10 + range bits).
            let (lsb, bits) = if full_res {
                (sens, 10 + range)
            } else {
                (sens * (1u32 << range) as f64, 10)
            };
            let noise = rng::normal_at(self.noise_key ^ i as u64, k)
                * self.errors.noise_lsb_rms_100hz[i]
                * noise_scale
                * (sens / lsb);
            let max = (1i32 << (bits - 1)) - 1;
            let v =
                (libm::round(mg / lsb + noise) as i64).clamp(-(max as i64) - 1, max as i64) as i32;
            *o = if left {
                (v << (16 - bits)) as i16
            } else {
                v as i16
            };
        }
        out
    }

    /// An I²C write (after the address was acknowledged).
    pub fn write(&mut self, now: u64, bytes: &[u8], inputs_at: &mut dyn FnMut(u64) -> BoardInputs) {
        self.update(now, inputs_at);
        let Some((&first, rest)) = bytes.split_first() else {
            return;
        };
        self.pointer = first & 0x3F;
        for &b in rest {
            self.write_register(now, self.pointer, b);
            self.pointer = (self.pointer + 1) & 0x3F;
        }
    }

    fn write_register(&mut self, now: u64, r: u8, v: u8) {
        match r {
            reg::OFSX | reg::OFSY | reg::OFSZ | reg::INT_ENABLE | reg::INT_MAP | reg::FIFO_CTL => {
                self.regs[r as usize] = v
            }
            0x1D | 0x21..=0x2A => self.regs[r as usize] = v, // tap/activity/free-fall settings
            reg::BW_RATE => {
                self.regs[r as usize] = v & 0x1F;
                if self.measure_since_ns.is_some() {
                    // A new rate restarts the sample timing.
                    self.measure_since_ns = Some(now);
                    self.latched = None;
                }
            }
            reg::DATA_FORMAT => self.regs[r as usize] = v & 0xEF, // bit 4 reads 0
            reg::POWER_CTL => {
                let was = self.regs[r as usize] & 0x08 != 0;
                self.regs[r as usize] = v & 0x3F;
                let now_measuring = v & 0x08 != 0 && v & 0x04 == 0; // Sleep stops sampling
                if now_measuring && !was {
                    self.measure_since_ns = Some(now);
                    self.latched = None;
                    self.read_index = None;
                } else if !now_measuring {
                    self.measure_since_ns = None;
                }
            }
            _ => {} // DEVID, INT_SOURCE, DATA, FIFO_STATUS are read only; reserved ignored
        }
    }

    /// An I²C read (after the address was acknowledged): auto-incrementing from the pointer.
    pub fn read(
        &mut self,
        now: u64,
        buf: &mut [u8],
        inputs_at: &mut dyn FnMut(u64) -> BoardInputs,
    ) {
        self.update(now, inputs_at);
        let mut touched_data = false;
        for b in buf.iter_mut() {
            let r = self.pointer;
            *b = match r {
                0x01..=0x1C | 0x3A..=0x3F => 0,
                reg::FIFO_STATUS => 0,
                _ => self.regs[r as usize],
            };
            if (reg::DATAX0..=reg::DATAZ1).contains(&r) {
                touched_data = true;
            }
            self.pointer = (self.pointer + 1) & 0x3F;
        }
        if touched_data {
            self.regs[reg::INT_SOURCE as usize] &= !0x81;
            self.read_index = self.latched;
        }
        self.faults.corrupt(buf);
    }

    /// The raw register file (for tests and debugging).
    pub fn registers(&self) -> &[u8; 0x40] {
        &self.regs
    }
}
