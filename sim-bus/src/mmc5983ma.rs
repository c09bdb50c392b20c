//! MMC5983MA 3-axis AMR magnetometer, register level (MEMSIC datasheet Rev A: "Register
//! Map", "Register Details", "Electrical Characteristics", "SET and RESET";
//! `firmware_tier1::mmc5983ma`'s module docs list the chip facts this follows).
//!
//! - I²C address 0x30, fixed. A write's first byte sets the register pointer, further bytes go
//!   to consecutive registers; reads auto-increment; a read transaction takes one snapshot.
//! - Outputs `0x00..=0x06`: 18-bit unsigned words (131 072 at zero field, 16 384 counts/G),
//!   bits 17:10 and 9:2 in two bytes per axis, bits 1:0 of all three in `XYZout2`. The field
//!   saturates at ±8 G (0 and 262 143). `Tout` 0x07 reads 128 (25 °C at 200/255 °C per LSB
//!   from −75 °C) after a temperature measurement.
//! - `Status` 0x08: Meas_M_Done (bit 0) set when a measurement completes, cleared by writing 1
//!   to it; Meas_T_Done (bit 1) likewise; OTP_Rd_Done (bit 4) always set (power-up is over at
//!   t = 0).
//! - Internal Control 0–3 (0x09–0x0C) are **write-only**: they read 0x00, as on the part. IC0:
//!   TM_M starts one measurement, done one measurement time later (8 / 4 / 2 / 0.5 ms by BW);
//!   TM_T sets `Tout` and Meas_T_Done at once (its conversion time is not modelled); SET and
//!   RESET flip the sensing direction; Auto_SR_en.
//!   IC1: BW, SW_RST (back to power-up state; the part's 10 ms boot is not modelled). IC2:
//!   Cm_freq and Cmm_en start continuous measurement at `start + k / rate`, k ≥ 1 (a rate the
//!   bandwidth cannot keep up with runs at the bandwidth's pace instead); Prd_set, En_prd_set
//!   are stored and do nothing beyond what Auto_SR_en models.
//! - Offset: the bridge offset [`Mmc5983maErrors::bridge_offset_mg`] is cancelled by automatic
//!   SET/RESET; without it the output is `polarity · H + offset`, polarity +1 after power-up and
//!   SET, −1 after RESET — so a driver can cancel it itself with (SET − RESET) / 2, as the
//!   datasheet describes. The board's hard iron ([`Mmc5983maErrors::hard_iron_ut`]) is part of
//!   the field and SET/RESET cannot remove it.
//! - `Product ID` 0x2F reads 0x30; other registers read 0 and ignore writes.
//!
//! Chip axes are the board's, up to [`Mmc5983maErrors::misalignment`].

use crate::adxl345::small_rotation;
use crate::fault::{FaultKnobs, FaultState};
use crate::math::{Mat3, Vec3};
use crate::rng::{self, Rng};
use crate::truth::BoardInputs;

/// The part's fixed 7-bit address.
pub const ADDRESS: u8 = 0x30;
/// Product ID's fixed value.
pub const PRODUCT_ID: u8 = 0x30;
/// 18-bit output at zero field.
pub const NULL_FIELD: u32 = 1 << 17;
/// Typical 18-bit sensitivity, counts per gauss.
pub const COUNTS_PER_GAUSS: f64 = 16_384.0;

/// Register addresses (datasheet "Register Map").
pub mod reg {
    /// X output bits 17:10 (X0, X1, Y0, Y1, Z0, Z1 follow).
    pub const XOUT0: u8 = 0x00;
    /// Bits 1:0 of X (7:6), Y (5:4), Z (3:2).
    pub const XYZOUT2: u8 = 0x06;
    /// Temperature output.
    pub const TOUT: u8 = 0x07;
    /// Status.
    pub const STATUS: u8 = 0x08;
    /// Internal Control 0 (write-only).
    pub const IC0: u8 = 0x09;
    /// Internal Control 1 (write-only).
    pub const IC1: u8 = 0x0A;
    /// Internal Control 2 (write-only).
    pub const IC2: u8 = 0x0B;
    /// Internal Control 3 (write-only).
    pub const IC3: u8 = 0x0C;
    /// Product ID, reads 0x30.
    pub const PRODUCT_ID: u8 = 0x2F;
}

const MEAS_M_DONE: u8 = 1 << 0;
const MEAS_T_DONE: u8 = 1 << 1;
const OTP_RD_DONE: u8 = 1 << 4;

/// Distribution of per-unit errors, from which [`Mmc5983maErrors::draw`] picks one chip.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mmc5983maErrorSpec {
    /// Noise at the 100 Hz bandwidth, mG rms per axis: 0.4 (datasheet "Total RMS noise",
    /// typical); shorter measurements scale it by √(8 ms / measurement time) (an assumption).
    pub noise_mg_rms_bw100: f64,
    /// Sensitivity error, 1σ fraction: 0.01 (an assumption; the datasheet's typical 16 384
    /// counts/G is what it states).
    pub scale_sd: f64,
    /// Bridge offset, 1σ per axis, mG: 10 (an assumption; SET/RESET removes it whatever its
    /// size).
    pub bridge_offset_sd_mg: f64,
    /// The board's own hard iron at the chip, 1σ per axis, µT: 0.7 (as the HMC6343 model's;
    /// an assumption).
    pub hard_iron_sd_ut: f64,
    /// Tilt of the breakout on the board, 1σ per axis, degrees: 0.5 (as the other models').
    pub misalignment_sd_deg: f64,
}

impl Default for Mmc5983maErrorSpec {
    fn default() -> Self {
        Mmc5983maErrorSpec {
            noise_mg_rms_bw100: 0.4,
            scale_sd: 0.01,
            bridge_offset_sd_mg: 10.0,
            hard_iron_sd_ut: 0.7,
            misalignment_sd_deg: 0.5,
        }
    }
}

/// One chip's actual errors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mmc5983maErrors {
    /// Noise at the 100 Hz bandwidth, mG rms.
    pub noise_mg_rms_bw100: f64,
    /// Gain per axis (1 = 16 384 counts/G).
    pub scale: [f64; 3],
    /// Bridge offset per axis, mG (cancelled by SET/RESET).
    pub bridge_offset_mg: [f64; 3],
    /// Hard-iron field per axis, µT, chip axes.
    pub hard_iron_ut: [f64; 3],
    /// Chip → board rotation.
    pub misalignment: Mat3,
}

impl Mmc5983maErrors {
    /// A perfect chip.
    pub fn ideal() -> Mmc5983maErrors {
        Mmc5983maErrors {
            noise_mg_rms_bw100: 0.0,
            scale: [1.0; 3],
            bridge_offset_mg: [0.0; 3],
            hard_iron_ut: [0.0; 3],
            misalignment: Mat3::IDENTITY,
        }
    }

    /// One chip drawn from `spec`.
    pub fn draw(spec: &Mmc5983maErrorSpec, rng: &mut Rng) -> Mmc5983maErrors {
        let mut e = Mmc5983maErrors::ideal();
        for i in 0..3 {
            e.scale[i] = 1.0 + rng.normal() * spec.scale_sd;
            e.bridge_offset_mg[i] = rng.normal() * spec.bridge_offset_sd_mg;
            e.hard_iron_ut[i] = rng.normal() * spec.hard_iron_sd_ut;
        }
        e.noise_mg_rms_bw100 = spec.noise_mg_rms_bw100;
        e.misalignment = small_rotation(rng, spec.misalignment_sd_deg);
        e
    }
}

/// Measurement time per BW code, ns (datasheet "Internal Control 1").
const MEASUREMENT_NS: [u64; 4] = [8_000_000, 4_000_000, 2_000_000, 500_000];
/// Continuous rates per Cm_freq code, Hz (0: off).
const CM_FREQ_HZ: [u32; 8] = [0, 1, 10, 20, 50, 100, 200, 1000];

/// The MMC5983MA model.
#[derive(Debug, Clone)]
pub struct Mmc5983ma {
    /// This chip's errors.
    pub errors: Mmc5983maErrors,
    /// Fault injection.
    pub faults: FaultState,
    out: [u8; 8],
    status: u8,
    pointer: u8,
    /// The write-only control registers, as last written (not readable on the bus).
    control: [u8; 4],
    polarity: f64,
    one_shot_done_at: Option<u64>,
    one_shot_index: u64,
    continuous_since: Option<u64>,
    continuous_period_ns: u64,
    latched: Option<u64>,
    noise_key: u64,
}

impl Mmc5983ma {
    /// A chip with `errors`, noise seeded by `seed`.
    pub fn new(errors: Mmc5983maErrors, faults: FaultKnobs, seed: u64) -> Mmc5983ma {
        let mut m = Mmc5983ma {
            errors,
            faults: FaultState::new(faults, rng::derive(seed, 1)),
            out: [0; 8],
            status: OTP_RD_DONE,
            pointer: 0,
            control: [0; 4],
            polarity: 1.0,
            one_shot_done_at: None,
            one_shot_index: 0,
            continuous_since: None,
            continuous_period_ns: 0,
            latched: None,
            noise_key: rng::derive(seed, 2),
        };
        m.reset();
        m
    }

    /// Power-up state: outputs at zero, idle, SET polarity.
    pub fn reset(&mut self) {
        self.out = [0; 8];
        self.status = OTP_RD_DONE;
        self.pointer = 0;
        self.control = [0; 4];
        self.polarity = 1.0;
        self.one_shot_done_at = None;
        self.continuous_since = None;
        self.latched = None;
    }

    /// The control registers as last written (IC0..IC3; the bus cannot read them).
    pub fn control(&self) -> [u8; 4] {
        self.control
    }

    fn measurement_ns(&self) -> u64 {
        MEASUREMENT_NS[(self.control[1] & 0b11) as usize]
    }

    fn auto_set_reset(&self) -> bool {
        self.control[0] & (1 << 5) != 0
    }

    /// Continuous-mode rate, Hz (`None`: not continuous).
    pub fn continuous_rate_hz(&self) -> Option<u32> {
        let hz = CM_FREQ_HZ[(self.control[2] & 0b111) as usize];
        (self.control[2] & (1 << 3) != 0 && hz != 0).then_some(hz)
    }

    fn update(&mut self, now: u64, inputs_at: &mut dyn FnMut(u64) -> BoardInputs) {
        if self.faults.knobs.stuck_output {
            return;
        }
        if let Some(done) = self.one_shot_done_at {
            if now >= done {
                let index = self.one_shot_index;
                self.measure(inputs_at(done).field, index);
                self.one_shot_done_at = None;
            }
        }
        if let Some(since) = self.continuous_since {
            let k = now.saturating_sub(since) / self.continuous_period_ns.max(1);
            if k >= 1 && self.latched != Some(k) {
                let t = since + k * self.continuous_period_ns;
                // Continuous samples take indices above any one-shot's.
                self.measure(inputs_at(t).field, (1 << 40) + k);
                self.latched = Some(k);
            }
        }
    }

    /// Convert field `b` (board axes, µT) into the output registers (sample `index`'s noise).
    fn measure(&mut self, b: Vec3, index: u64) {
        let chip = self.errors.misalignment.tmul_vec(b);
        let noise_mg = self.errors.noise_mg_rms_bw100
            * libm::sqrt(MEASUREMENT_NS[0] as f64 / self.measurement_ns() as f64);
        let (polarity, offset_on) = if self.auto_set_reset() {
            (1.0, 0.0)
        } else {
            (self.polarity, 1.0)
        };
        let mut words = [0u32; 3];
        for (i, w) in words.iter_mut().enumerate() {
            let field_mg = (chip.get(i) + self.errors.hard_iron_ut[i]) * 10.0; // 1 µT = 10 mG
            let mg = polarity * field_mg * self.errors.scale[i]
                + offset_on * self.errors.bridge_offset_mg[i]
                + rng::normal_at(self.noise_key ^ i as u64, index) * noise_mg;
            let counts = NULL_FIELD as f64 + mg * 1e-3 * COUNTS_PER_GAUSS;
            *w = (libm::round(counts) as i64).clamp(0, (1 << 18) - 1) as u32;
        }
        for (i, w) in words.iter().enumerate() {
            self.out[2 * i] = (w >> 10) as u8;
            self.out[2 * i + 1] = (w >> 2) as u8;
        }
        self.out[6] = (((words[0] & 3) << 6) | ((words[1] & 3) << 4) | ((words[2] & 3) << 2)) as u8;
        self.status |= MEAS_M_DONE;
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
            reg::STATUS => self.status &= !(v & (MEAS_M_DONE | MEAS_T_DONE)),
            reg::IC0 => {
                // Self-clearing commands are not kept; Auto_SR_en (bit 5) is.
                self.control[0] = v & 0x24; // Auto_SR_en and INT_meas_done_en
                if v & (1 << 3) != 0 {
                    self.polarity = 1.0; // SET
                }
                if v & (1 << 4) != 0 {
                    self.polarity = -1.0; // RESET
                }
                if v & 1 != 0 {
                    self.one_shot_index += 1;
                    self.one_shot_done_at = Some(now + self.measurement_ns());
                }
                if v & 2 != 0 {
                    self.out[reg::TOUT as usize] = 128; // 25 °C
                    self.status |= MEAS_T_DONE;
                }
            }
            reg::IC1 => {
                if v & 0x80 != 0 {
                    self.reset();
                } else {
                    self.control[1] = v;
                }
            }
            reg::IC2 => {
                self.control[2] = v;
                self.continuous_since = None;
                self.latched = None;
                if let Some(hz) = self.continuous_rate_hz() {
                    let period = 1_000_000_000 / hz as u64;
                    self.continuous_period_ns = period.max(self.measurement_ns());
                    self.continuous_since = Some(now);
                }
            }
            reg::IC3 => self.control[3] = v,
            _ => {} // outputs and product ID are read only; reserved ignored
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
        for b in buf.iter_mut() {
            *b = match self.pointer {
                r @ 0x00..=0x07 => self.out[r as usize],
                reg::STATUS => self.status,
                reg::PRODUCT_ID => PRODUCT_ID,
                _ => 0, // the control registers are write-only
            };
            self.pointer = (self.pointer + 1) & 0x3F;
        }
        self.faults.corrupt(buf);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field(t: u64) -> BoardInputs {
        let _ = t;
        BoardInputs {
            specific_force: Vec3::ZERO,
            angular_rate: Vec3::ZERO,
            field: Vec3::new(20.0, -5.0, -40.0),
        }
    }

    fn words(m: &mut Mmc5983ma, now: u64) -> [i64; 3] {
        let mut d = [0u8; 7];
        m.write(now, &[reg::XOUT0], &mut field);
        m.read(now, &mut d, &mut field);
        let w = |i: usize, s: u8| {
            (((d[2 * i] as u32) << 10) | ((d[2 * i + 1] as u32) << 2) | ((d[6] >> s) & 3) as u32)
                as i64
                - NULL_FIELD as i64
        };
        [w(0, 6), w(1, 4), w(2, 2)]
    }

    fn status(m: &mut Mmc5983ma, now: u64) -> u8 {
        let mut s = [0u8];
        m.write(now, &[reg::STATUS], &mut field);
        m.read(now, &mut s, &mut field);
        s[0]
    }

    #[test]
    fn product_id_and_write_only_controls() {
        let mut m = Mmc5983ma::new(Mmc5983maErrors::ideal(), FaultKnobs::default(), 1);
        m.write(0, &[reg::IC0, 0x20, 0x00, 0x0D], &mut field);
        let mut b = [0u8; 5];
        m.write(0, &[reg::STATUS], &mut field);
        m.read(0, &mut b, &mut field);
        assert_eq!(b, [OTP_RD_DONE, 0, 0, 0, 0]);
        assert_eq!(m.control(), [0x20, 0x00, 0x0D, 0x00]);
        let mut id = [0u8];
        m.write(0, &[reg::PRODUCT_ID], &mut field);
        m.read(0, &mut id, &mut field);
        assert_eq!(id, [0x30]);
    }

    #[test]
    fn one_shot_measurement_is_done_after_its_time() {
        let mut m = Mmc5983ma::new(Mmc5983maErrors::ideal(), FaultKnobs::default(), 1);
        m.write(0, &[reg::IC0, 0x21], &mut field); // Auto_SR_en | TM_M
        assert_eq!(status(&mut m, 7_000_000) & MEAS_M_DONE, 0);
        assert_eq!(status(&mut m, 8_000_000) & MEAS_M_DONE, 1);
        // 20 µT = 0.2 G = 3276.8 counts
        assert_eq!(words(&mut m, 8_000_000), [3277, -819, -6554]);
        m.write(8_000_000, &[reg::STATUS, 0x01], &mut field);
        assert_eq!(status(&mut m, 8_000_000) & MEAS_M_DONE, 0);
    }

    #[test]
    fn continuous_mode_follows_cm_freq_and_saturates_at_8_gauss() {
        let mut m = Mmc5983ma::new(Mmc5983maErrors::ideal(), FaultKnobs::default(), 1);
        m.write(0, &[reg::IC0, 0x20, 0x00, 0x0D], &mut field); // 100 Hz continuous
        assert_eq!(m.continuous_rate_hz(), Some(100));
        assert_eq!(words(&mut m, 9_000_000), [-131_072; 3]); // nothing measured yet: zeros
        assert_eq!(words(&mut m, 10_000_000)[0], 3277);
        let mut strong = |_t: u64| BoardInputs {
            field: Vec3::new(1000.0, -1000.0, 0.0), // 10 G
            ..field(0)
        };
        let mut d = [0u8; 7];
        m.write(20_000_000, &[reg::XOUT0], &mut strong);
        m.read(20_000_000, &mut d, &mut strong);
        assert_eq!(&d[..4], &[0xFF, 0xFF, 0x00, 0x00]);
        assert_eq!(d[6] >> 4, 0b1100);
    }

    #[test]
    fn without_auto_set_reset_the_offset_shows_and_set_minus_reset_cancels_it() {
        let mut e = Mmc5983maErrors::ideal();
        e.bridge_offset_mg = [50.0, -30.0, 10.0];
        let mut m = Mmc5983ma::new(e, FaultKnobs::default(), 1);
        m.write(0, &[reg::IC0, 0x08 | 0x01], &mut field); // SET, measure
        let set = words(&mut m, 10_000_000);
        m.write(10_000_000, &[reg::IC0, 0x10 | 0x01], &mut field); // RESET, measure
        let reset = words(&mut m, 20_000_000);
        assert_eq!(set[0], 3277 + 819); // +50 mG = 819 counts
                                        // (SET − RESET) / 2 is the offset-free field, to the rounding of the two words.
        let expected = [3276.8, -819.2, -6553.6];
        for i in 0..3 {
            let half = (set[i] - reset[i]) as f64 / 2.0;
            assert!((half - expected[i]).abs() <= 1.0, "axis {i}: {half}");
        }
    }

    #[test]
    fn noise_is_the_datasheets_at_bw_100() {
        let mut e = Mmc5983maErrors::ideal();
        e.noise_mg_rms_bw100 = 0.4;
        let mut m = Mmc5983ma::new(e, FaultKnobs::default(), 5);
        m.write(0, &[reg::IC0, 0x20, 0x00, 0x0D], &mut field);
        let (mut s, mut s2, n) = (0.0, 0.0, 1000);
        for k in 1..=n {
            let x = words(&mut m, k * 10_000_000)[0] as f64 / 16.384; // mG
            s += x;
            s2 += x * x;
        }
        let mean = s / n as f64;
        let sd = libm::sqrt(s2 / n as f64 - mean * mean);
        assert!((0.35..0.45).contains(&sd), "noise {sd} mG");
        assert!((mean - 200.0).abs() < 0.1, "mean {mean} mG");
    }
}
