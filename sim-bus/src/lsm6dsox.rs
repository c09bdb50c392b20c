//! LSM6DSOX 6-axis IMU, register level (ST datasheet DS12814: sec. 8 register map, sec. 9
//! register description, Table 2 mechanical characteristics; `firmware_tier1::lsm6dsox`'s
//! module docs list the chip facts this follows).
//!
//! - I²C address 0x6A (SDO/SA0 low, the breakout's default) or 0x6B.
//! - A write's first byte sets the register pointer, further bytes go to consecutive registers
//!   while `CTRL3_C.IF_INC` is set (its reset value) and all to the same register when it is
//!   cleared; reads likewise. A read transaction takes one snapshot of the output registers,
//!   as `CTRL3_C.BDU` guarantees on the part (without BDU a real read can straddle an update;
//!   that tearing is not modelled).
//! - Power-up: `WHO_AM_I` 0x6C, `CTRL3_C` 0x04, `CTRL9_XL` 0xE0, both sensors powered down
//!   (ODR code 0) and their outputs 0. Writing a non-zero ODR starts that sensor: samples at
//!   `start + k / ODR`, k ≥ 1; a new ODR or full scale restarts the timing. The gyro's
//!   turn-on settling and the filter chains (LPF1/LPF2, HPF) are not modelled: the output is
//!   the truth at the sample instant plus the errors below, noise over a bandwidth of ODR/2.
//! - ODRs as the part runs them: code 1 = 12.5 Hz, code k = 13·2^(k−1) Hz for k = 2..=10
//!   (26, 52, 104 … 6656 Hz; the datasheet rounds them to 26, 52, 104 … 6.66 kHz); codes
//!   11–15 (low-power-only and reserved) power the sensor down.
//! - `STATUS_REG`: XLDA / GDA set by a new sample, cleared by reading any byte of that sensor's
//!   outputs; TDA set while either sensor runs. `OUT_TEMP` reads 0 (25 °C).
//! - `CTRL3_C.SW_RESET` restores the power-up state; `BOOT` is accepted and self-clears.
//!   `CTRL4_C`…`CTRL10_C`, the FIFO and interrupt control registers (0x01, 0x07–0x0E) and the
//!   event thresholds (0x56–0x5F) are stored and read back but do nothing; all other registers
//!   read 0x00 and ignore writes; read-only registers ignore writes.
//!
//! Chip axes are the board's, up to [`Lsm6dsoxErrors::misalignment`] (the breakout's solder
//! tilt, as the thesis boards' in sec. 3.4.1). Counts saturate at the 16-bit word, which is the
//! full scale (±2 g is 32 767 × 0.061 mg).

use crate::adxl345::small_rotation;
use crate::fault::{FaultKnobs, FaultState};
use crate::math::{Mat3, Vec3};
use crate::rng::{self, Rng};
use crate::truth::{BoardInputs, STANDARD_GRAVITY};

/// 7-bit address with SDO/SA0 low (the breakout as shipped).
pub const ADDRESS: u8 = 0x6A;
/// 7-bit address with SDO/SA0 high.
pub const ADDRESS_ALT: u8 = 0x6B;
/// WHO_AM_I's fixed value.
pub const DEVICE_ID: u8 = 0x6C;

/// Register addresses (datasheet sec. 8).
pub mod reg {
    /// Embedded-functions access (stored).
    pub const FUNC_CFG_ACCESS: u8 = 0x01;
    /// Identification, reads 0x6C.
    pub const WHO_AM_I: u8 = 0x0F;
    /// Accelerometer ODR and full scale.
    pub const CTRL1_XL: u8 = 0x10;
    /// Gyroscope ODR and full scale.
    pub const CTRL2_G: u8 = 0x11;
    /// BOOT, BDU, IF_INC, SW_RESET.
    pub const CTRL3_C: u8 = 0x12;
    /// Last control register (CTRL10_C).
    pub const CTRL10_C: u8 = 0x19;
    /// Data-ready flags (read only).
    pub const STATUS_REG: u8 = 0x1E;
    /// Temperature, low byte (read only).
    pub const OUT_TEMP_L: u8 = 0x20;
    /// Gyro X low byte: 0x22..=0x27 gyro X, Y, Z, then 0x28..=0x2D accel X, Y, Z, little-endian.
    pub const OUTX_L_G: u8 = 0x22;
    /// Accel X low byte.
    pub const OUTX_L_A: u8 = 0x28;
    /// Accel Z high byte, the last output register.
    pub const OUTZ_H_A: u8 = 0x2D;
}

/// `CTRL3_C` bits.
const IF_INC: u8 = 1 << 2;
const SW_RESET: u8 = 1 << 0;
const BOOT: u8 = 1 << 7;
/// `STATUS_REG` bits.
const XLDA: u8 = 1 << 0;
const GDA: u8 = 1 << 1;
const TDA: u8 = 1 << 2;

/// Accelerometer sensitivity per FS_XL code (00 ±2 g, 01 ±16 g, 10 ±4 g, 11 ±8 g), mg/LSB
/// (Table 2 LA_So).
const ACCEL_MG_PER_LSB: [f64; 4] = [0.061, 0.488, 0.122, 0.244];
/// Gyro sensitivity per FS_G code (00 ±250, 01 ±500, 10 ±1000, 11 ±2000 °/s), m°/s per LSB
/// (Table 2 G_So); FS_125 overrides with 4.375.
const GYRO_MDPS_PER_LSB: [f64; 4] = [8.75, 17.5, 35.0, 70.0];

/// Distribution of per-unit errors, from which [`Lsm6dsoxErrors::draw`] picks one chip.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lsm6dsoxErrorSpec {
    /// Zero-g offset, 1σ per axis, mg: 20 (Table 2 LA_TyOff ±20 mg typical, taken as 1σ —
    /// ST does not say how many σ its "typ." is), clamped to 3σ.
    pub accel_offset_sd_mg: f64,
    /// Accelerometer sensitivity error, 1σ fraction: 0.01 (an assumption: Table 2 gives the
    /// trimmed typical value only).
    pub accel_scale_sd: f64,
    /// Accelerometer noise density, µg/√Hz: 70 (Table 2 An, high-performance mode, ±2 g; used
    /// for every full scale, where the quantisation at ±16 g is of the same size).
    pub accel_noise_density_ug: f64,
    /// Zero-rate level, 1σ per axis, °/s: 1.0 (Table 2 G_TyOff ±1 °/s typical, as 1σ),
    /// clamped to 3σ.
    pub gyro_zero_rate_sd_dps: f64,
    /// Gyro sensitivity error, 1σ fraction: 0.01 (an assumption, as for the accelerometer).
    pub gyro_scale_sd: f64,
    /// Gyro rate noise density, m°/s/√Hz: 3.8 (Table 2 Rn, high-performance mode, independent
    /// of ODR and full scale).
    pub gyro_noise_density_mdps: f64,
    /// Tilt of the chip (breakout) on the board, 1σ per axis, degrees: 0.5 (thesis sec. 3.4.1's
    /// soldering error; an assumption, not a datasheet figure). One rotation for both sensors:
    /// they share the die.
    pub misalignment_sd_deg: f64,
}

impl Default for Lsm6dsoxErrorSpec {
    fn default() -> Self {
        Lsm6dsoxErrorSpec {
            accel_offset_sd_mg: 20.0,
            accel_scale_sd: 0.01,
            accel_noise_density_ug: 70.0,
            gyro_zero_rate_sd_dps: 1.0,
            gyro_scale_sd: 0.01,
            gyro_noise_density_mdps: 3.8,
            misalignment_sd_deg: 0.5,
        }
    }
}

/// One chip's actual errors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lsm6dsoxErrors {
    /// Zero-g offset per axis, mg.
    pub accel_offset_mg: [f64; 3],
    /// Accelerometer gain per axis (1 = the typical sensitivity).
    pub accel_scale: [f64; 3],
    /// Accelerometer noise density, µg/√Hz.
    pub accel_noise_density_ug: f64,
    /// Zero-rate level per axis, °/s.
    pub gyro_zero_rate_dps: [f64; 3],
    /// Gyro gain per axis.
    pub gyro_scale: [f64; 3],
    /// Gyro noise density, m°/s/√Hz.
    pub gyro_noise_density_mdps: f64,
    /// Chip → board rotation (identity for a square chip).
    pub misalignment: Mat3,
}

impl Lsm6dsoxErrors {
    /// A perfect chip: typical sensitivities, no offsets, no noise, square to the board.
    pub fn ideal() -> Lsm6dsoxErrors {
        Lsm6dsoxErrors {
            accel_offset_mg: [0.0; 3],
            accel_scale: [1.0; 3],
            accel_noise_density_ug: 0.0,
            gyro_zero_rate_dps: [0.0; 3],
            gyro_scale: [1.0; 3],
            gyro_noise_density_mdps: 0.0,
            misalignment: Mat3::IDENTITY,
        }
    }

    /// One chip drawn from `spec`.
    pub fn draw(spec: &Lsm6dsoxErrorSpec, rng: &mut Rng) -> Lsm6dsoxErrors {
        let mut e = Lsm6dsoxErrors::ideal();
        for i in 0..3 {
            let a = spec.accel_offset_sd_mg;
            e.accel_offset_mg[i] = rng.normal_clamped(a, 3.0 * a);
            e.accel_scale[i] = 1.0 + rng.normal() * spec.accel_scale_sd;
            let g = spec.gyro_zero_rate_sd_dps;
            e.gyro_zero_rate_dps[i] = rng.normal_clamped(g, 3.0 * g);
            e.gyro_scale[i] = 1.0 + rng.normal() * spec.gyro_scale_sd;
        }
        e.accel_noise_density_ug = spec.accel_noise_density_ug;
        e.gyro_noise_density_mdps = spec.gyro_noise_density_mdps;
        e.misalignment = small_rotation(rng, spec.misalignment_sd_deg);
        e
    }
}

/// Output data rate of an ODR code, Hz (module docs); `None`: powered down.
pub fn odr_hz(code: u8) -> Option<f64> {
    match code {
        1 => Some(12.5),
        2..=10 => Some(13.0 * (1u32 << (code - 1)) as f64),
        _ => None,
    }
}

/// Sample timing of one of the two sensors.
#[derive(Debug, Clone, Copy, Default)]
struct Stream {
    since_ns: Option<u64>,
    period_ns: u64,
    latched: Option<u64>,
}

impl Stream {
    fn start(&mut self, now: u64, code: u8) {
        *self = match odr_hz(code) {
            Some(hz) => Stream {
                since_ns: Some(now),
                period_ns: (1e9 / hz) as u64,
                latched: None,
            },
            None => Stream::default(),
        };
    }
    /// The latest sample index and its instant at `now`, if there is one.
    fn sample(&self, now: u64) -> Option<(u64, u64)> {
        let since = self.since_ns?;
        let k = now.saturating_sub(since) / self.period_ns.max(1);
        (k >= 1).then_some((k, since + k * self.period_ns))
    }
}

/// The LSM6DSOX model.
#[derive(Debug, Clone)]
pub struct Lsm6dsox {
    /// This chip's errors.
    pub errors: Lsm6dsoxErrors,
    /// Fault injection.
    pub faults: FaultState,
    address: u8,
    regs: [u8; 0x80],
    pointer: u8,
    accel: Stream,
    gyro: Stream,
    noise_key: u64,
}

impl Lsm6dsox {
    /// A chip at `address` with `errors`, noise seeded by `seed`.
    pub fn new(address: u8, errors: Lsm6dsoxErrors, faults: FaultKnobs, seed: u64) -> Lsm6dsox {
        let mut d = Lsm6dsox {
            errors,
            faults: FaultState::new(faults, rng::derive(seed, 1)),
            address,
            regs: [0; 0x80],
            pointer: 0,
            accel: Stream::default(),
            gyro: Stream::default(),
            noise_key: rng::derive(seed, 2),
        };
        d.reset();
        d
    }

    /// Power-on reset values (datasheet sec. 8).
    pub fn reset(&mut self) {
        self.regs = [0; 0x80];
        self.regs[reg::WHO_AM_I as usize] = DEVICE_ID;
        self.regs[reg::CTRL3_C as usize] = IF_INC;
        self.regs[0x18] = 0xE0; // CTRL9_XL: DEN_X, DEN_Y, DEN_Z
        self.pointer = 0;
        self.accel = Stream::default();
        self.gyro = Stream::default();
    }

    /// Its 7-bit I²C address.
    pub fn address(&self) -> u8 {
        self.address
    }

    /// Accelerometer output data rate, Hz (`None`: powered down).
    pub fn accel_rate_hz(&self) -> Option<f64> {
        odr_hz(self.regs[reg::CTRL1_XL as usize] >> 4)
    }

    /// Gyroscope output data rate, Hz (`None`: powered down).
    pub fn gyro_rate_hz(&self) -> Option<f64> {
        odr_hz(self.regs[reg::CTRL2_G as usize] >> 4)
    }

    /// Accelerometer sensitivity at the configured full scale, mg/LSB.
    pub fn accel_mg_per_lsb(&self) -> f64 {
        ACCEL_MG_PER_LSB[((self.regs[reg::CTRL1_XL as usize] >> 2) & 0b11) as usize]
    }

    /// Gyro sensitivity at the configured full scale, m°/s per LSB.
    pub fn gyro_mdps_per_lsb(&self) -> f64 {
        let c = self.regs[reg::CTRL2_G as usize];
        if c & 0b10 != 0 {
            4.375
        } else {
            GYRO_MDPS_PER_LSB[((c >> 2) & 0b11) as usize]
        }
    }

    fn auto_increment(&self) -> bool {
        self.regs[reg::CTRL3_C as usize] & IF_INC != 0
    }

    /// Bring the output registers up to date at `now`, sampling `inputs_at` at each sensor's
    /// sample instant.
    fn update(&mut self, now: u64, inputs_at: &mut dyn FnMut(u64) -> BoardInputs) {
        if self.faults.knobs.stuck_output {
            return;
        }
        if let Some((k, t)) = self.accel.sample(now) {
            if self.accel.latched != Some(k) {
                let counts = self.accel_counts(inputs_at(t).specific_force, k);
                self.store(reg::OUTX_L_A, counts);
                self.regs[reg::STATUS_REG as usize] |= XLDA;
                self.accel.latched = Some(k);
            }
        }
        if let Some((k, t)) = self.gyro.sample(now) {
            if self.gyro.latched != Some(k) {
                let counts = self.gyro_counts(inputs_at(t).angular_rate, k);
                self.store(reg::OUTX_L_G, counts);
                self.regs[reg::STATUS_REG as usize] |= GDA;
                self.gyro.latched = Some(k);
            }
        }
        let running = self.accel.since_ns.is_some() || self.gyro.since_ns.is_some();
        let status = &mut self.regs[reg::STATUS_REG as usize];
        if running {
            *status |= TDA;
        } else {
            *status &= !TDA;
        }
    }

    fn store(&mut self, first: u8, counts: [i16; 3]) {
        for (i, c) in counts.iter().enumerate() {
            let [lo, hi] = c.to_le_bytes();
            self.regs[first as usize + 2 * i] = lo;
            self.regs[first as usize + 2 * i + 1] = hi;
        }
    }

    /// Noise σ of one sample for a density over the ODR/2 bandwidth.
    fn sigma(density: f64, rate_hz: Option<f64>) -> f64 {
        density * libm::sqrt(rate_hz.unwrap_or(0.0) / 2.0)
    }

    /// Accel counts for specific force `f` (board axes, m/s²) on sample `k`.
    fn accel_counts(&self, f: Vec3, k: u64) -> [i16; 3] {
        let chip = self.errors.misalignment.tmul_vec(f);
        let lsb = self.accel_mg_per_lsb();
        let sd_mg = Self::sigma(self.errors.accel_noise_density_ug, self.accel_rate_hz()) * 1e-3;
        let mut out = [0i16; 3];
        for (i, o) in out.iter_mut().enumerate() {
            let noise = rng::normal_at(self.noise_key ^ i as u64, k) * sd_mg;
            let mg = chip.get(i) / STANDARD_GRAVITY * 1000.0 * self.errors.accel_scale[i]
                + self.errors.accel_offset_mg[i]
                + noise;
            *o = saturate(mg / lsb);
        }
        out
    }

    /// Gyro counts for angular rate `w` (board axes, rad/s) on sample `k`.
    fn gyro_counts(&self, w: Vec3, k: u64) -> [i16; 3] {
        let chip = self.errors.misalignment.tmul_vec(w);
        let lsb = self.gyro_mdps_per_lsb();
        let sd_mdps = Self::sigma(self.errors.gyro_noise_density_mdps, self.gyro_rate_hz());
        let mut out = [0i16; 3];
        for (i, o) in out.iter_mut().enumerate() {
            let noise = rng::normal_at(self.noise_key ^ (0x10 + i as u64), k) * sd_mdps;
            let mdps = (chip.get(i).to_degrees() * self.errors.gyro_scale[i]
                + self.errors.gyro_zero_rate_dps[i])
                * 1000.0
                + noise;
            *o = saturate(mdps / lsb);
        }
        out
    }

    /// An I²C write (after the address was acknowledged).
    pub fn write(&mut self, now: u64, bytes: &[u8], inputs_at: &mut dyn FnMut(u64) -> BoardInputs) {
        self.update(now, inputs_at);
        let Some((&first, rest)) = bytes.split_first() else {
            return;
        };
        self.pointer = first & 0x7F;
        for &b in rest {
            let r = self.pointer;
            self.write_register(now, r, b);
            if self.auto_increment() {
                self.pointer = (self.pointer + 1) & 0x7F;
            }
        }
    }

    fn write_register(&mut self, now: u64, r: u8, v: u8) {
        match r {
            reg::CTRL1_XL => {
                self.regs[r as usize] = v & 0xFE; // bit 0 reads 0
                self.accel.start(now, v >> 4);
            }
            reg::CTRL2_G => {
                self.regs[r as usize] = v & 0xFE;
                self.gyro.start(now, v >> 4);
            }
            reg::CTRL3_C => {
                if v & SW_RESET != 0 {
                    self.reset();
                } else {
                    self.regs[r as usize] = v & !(BOOT | SW_RESET);
                }
            }
            0x13..=reg::CTRL10_C | reg::FUNC_CFG_ACCESS | 0x07..=0x0E | 0x56..=0x5F => {
                self.regs[r as usize] = v
            }
            _ => {} // WHO_AM_I, STATUS, outputs are read only; reserved ignored
        }
    }

    /// An I²C read (after the address was acknowledged): from the pointer, auto-incrementing
    /// while IF_INC is set.
    pub fn read(
        &mut self,
        now: u64,
        buf: &mut [u8],
        inputs_at: &mut dyn FnMut(u64) -> BoardInputs,
    ) {
        self.update(now, inputs_at);
        let (mut gyro_read, mut accel_read) = (false, false);
        for b in buf.iter_mut() {
            let r = self.pointer;
            *b = self.regs[r as usize];
            gyro_read |= (reg::OUTX_L_G..reg::OUTX_L_A).contains(&r);
            accel_read |= (reg::OUTX_L_A..=reg::OUTZ_H_A).contains(&r);
            if self.auto_increment() {
                self.pointer = (self.pointer + 1) & 0x7F;
            }
        }
        let status = &mut self.regs[reg::STATUS_REG as usize];
        if gyro_read {
            *status &= !GDA;
        }
        if accel_read {
            *status &= !XLDA;
        }
        self.faults.corrupt(buf);
    }

    /// The raw register file (for tests and debugging).
    pub fn registers(&self) -> &[u8; 0x80] {
        &self.regs
    }
}

/// Round to the 16-bit output word, saturating at the full scale.
fn saturate(lsb: f64) -> i16 {
    (libm::round(lsb) as i64).clamp(i16::MIN as i64, i16::MAX as i64) as i16
}

#[cfg(test)]
mod tests {
    use super::*;

    const G: f64 = STANDARD_GRAVITY;

    fn still(t: u64) -> BoardInputs {
        let _ = t;
        BoardInputs {
            specific_force: Vec3::new(0.0, 0.0, G),
            angular_rate: Vec3::new(1.0, -0.5, 0.0),
            field: Vec3::new(20.0, 0.0, -40.0),
        }
    }

    fn ideal() -> Lsm6dsox {
        Lsm6dsox::new(ADDRESS, Lsm6dsoxErrors::ideal(), FaultKnobs::default(), 1)
    }

    fn read_words(d: &mut Lsm6dsox, now: u64) -> [i16; 6] {
        let mut b = [0u8; 12];
        d.write(now, &[reg::OUTX_L_G], &mut still);
        d.read(now, &mut b, &mut still);
        core::array::from_fn(|i| i16::from_le_bytes([b[2 * i], b[2 * i + 1]]))
    }

    #[test]
    fn powers_up_with_who_am_i_and_sensors_off() {
        let mut d = ideal();
        let mut id = [0u8];
        d.write(0, &[reg::WHO_AM_I], &mut still);
        d.read(0, &mut id, &mut still);
        assert_eq!(id, [0x6C]);
        assert_eq!(d.registers()[reg::CTRL3_C as usize], 0x04);
        assert_eq!(read_words(&mut d, 1_000_000_000), [0; 6]);
    }

    #[test]
    fn configured_ranges_give_table_2_counts() {
        let mut d = ideal();
        d.write(0, &[reg::CTRL1_XL, 0x44, 0x4C], &mut still); // 104 Hz, ±16 g / ±2000 °/s
        assert!(read_words(&mut d, 5_000_000).iter().all(|&w| w == 0)); // no sample yet
        let w = read_words(&mut d, 20_000_000);
        assert_eq!(w[5], libm::round(1000.0 / 0.488) as i16);
        assert_eq!(w[0], libm::round(1f64.to_degrees() * 1000.0 / 70.0) as i16);
        assert_eq!(
            w[1],
            libm::round(-0.5f64.to_degrees() * 1000.0 / 70.0) as i16
        );
        // ±2 g and ±250 °/s: 1 rad/s = 57.3 °/s fits, 1 g is 16 393 counts.
        d.write(20_000_000, &[reg::CTRL1_XL, 0x40, 0x40], &mut still);
        let w = read_words(&mut d, 40_000_000);
        assert_eq!(w[5], libm::round(1000.0 / 0.061) as i16);
        assert_eq!(w[0], libm::round(1f64.to_degrees() * 1000.0 / 8.75) as i16);
        // ±125 °/s (FS_125) then a 3 rad/s turn saturates it.
        d.write(40_000_000, &[reg::CTRL2_G, 0x42], &mut still);
        let mut fast = |_t: u64| BoardInputs {
            angular_rate: Vec3::new(3.0, 0.0, 0.0),
            ..still(0)
        };
        let mut b = [0u8; 2];
        d.write(60_000_000, &[reg::OUTX_L_G], &mut fast);
        d.read(60_000_000, &mut b, &mut fast);
        assert_eq!(i16::from_le_bytes(b), i16::MAX);
    }

    #[test]
    fn status_flags_follow_samples_and_reads() {
        let mut d = ideal();
        d.write(0, &[reg::CTRL1_XL, 0x40, 0x40], &mut still);
        let mut s = [0u8];
        d.write(10_000_000, &[reg::STATUS_REG], &mut still);
        d.read(10_000_000, &mut s, &mut still);
        assert_eq!(s[0], TDA | GDA | XLDA);
        let mut acc = [0u8; 6];
        d.write(10_000_000, &[reg::OUTX_L_A], &mut still);
        d.read(10_000_000, &mut acc, &mut still);
        d.write(10_000_000, &[reg::STATUS_REG], &mut still);
        d.read(10_000_000, &mut s, &mut still);
        assert_eq!(s[0], TDA | GDA);
    }

    #[test]
    fn without_if_inc_a_burst_rereads_one_register() {
        let mut d = ideal();
        d.write(0, &[reg::CTRL1_XL, 0x40, 0x40, 0x40], &mut still); // CTRL3_C = 0x40: BDU, no IF_INC
        let mut b = [0u8; 3];
        d.write(0, &[reg::WHO_AM_I], &mut still);
        d.read(0, &mut b, &mut still);
        assert_eq!(b, [0x6C; 3]);
        d.write(0, &[reg::CTRL3_C, SW_RESET], &mut still);
        assert_eq!(d.registers()[reg::CTRL3_C as usize], IF_INC);
        assert_eq!(d.accel_rate_hz(), None);
    }

    #[test]
    fn odr_codes_are_the_parts_rates() {
        assert_eq!(odr_hz(0), None);
        assert_eq!(odr_hz(1), Some(12.5));
        assert_eq!(odr_hz(4), Some(104.0));
        assert_eq!(odr_hz(10), Some(6656.0));
        assert_eq!(odr_hz(11), None);
    }

    #[test]
    fn drawn_errors_give_offset_and_noise_of_the_datasheets_size() {
        let spec = Lsm6dsoxErrorSpec::default();
        let mut rng = Rng::new(3);
        let (mut zr, mut off) = (0.0, 0.0);
        let n = 400;
        for _ in 0..n {
            let e = Lsm6dsoxErrors::draw(&spec, &mut rng);
            zr += e.gyro_zero_rate_dps[0] * e.gyro_zero_rate_dps[0];
            off += e.accel_offset_mg[2] * e.accel_offset_mg[2];
        }
        let (zr, off) = (libm::sqrt(zr / n as f64), libm::sqrt(off / n as f64));
        assert!((0.85..1.15).contains(&zr), "zero-rate rms {zr}");
        assert!((17.0..23.0).contains(&off), "offset rms {off}");
        // Noise of one unit at 104 Hz: 3.8 m°/s/√Hz × √52 Hz ≈ 27 m°/s rms.
        let mut e = Lsm6dsoxErrors::ideal();
        e.gyro_noise_density_mdps = 3.8;
        let mut d = Lsm6dsox::new(ADDRESS, e, FaultKnobs::default(), 9);
        d.write(0, &[reg::CTRL1_XL, 0x40, 0x4C], &mut still);
        let mut zero = |_t: u64| BoardInputs {
            angular_rate: Vec3::ZERO,
            ..still(0)
        };
        let (mut s2, m) = (0.0, 2000);
        for k in 1..=m {
            let t = k * 9_615_385 + 1000;
            let mut b = [0u8; 2];
            d.write(t, &[reg::OUTX_L_G], &mut zero);
            d.read(t, &mut b, &mut zero);
            let mdps = i16::from_le_bytes(b) as f64 * 70.0;
            s2 += mdps * mdps;
        }
        let rms = libm::sqrt(s2 / m as f64);
        // 70 m°/s quantisation adds about 20 m°/s rms on top of the 27.
        assert!((20.0..45.0).contains(&rms), "gyro noise rms {rms} m°/s");
    }
}
