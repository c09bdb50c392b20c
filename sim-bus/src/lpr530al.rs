//! Two LPR530AL dual-axis analog gyroscopes and the board's 10-bit ADC (thesis sec. 3.1.2,
//! 3.1.4, fig. 3.1; SENSORS.md; ST LPR530AL datasheet).
//!
//! Chip A lies square to the board: its x and z axes are the board's x and z. Chip B is turned
//! +90° about z: its "x" is the board's y, its z the board's z (so z is measured twice). Each
//! chip has five outputs — 1× and 4× for both axes, and Vref — giving the ten
//! [`GyroChannel`]s. Output voltage `V = V_zr + S·ω` (S = 3.33 mV/(°/s) at 4×, 0.83 at 1×,
//! V_zr ≈ Vref ≈ 1.23 V), clamped to the rails `[headroom, supply − headroom]`; so a 4× output
//! is linear to ±300 °/s and then saturates at the rail, while the 1× output reaches ±1200 °/s.
//! The ADC converts `count = ⌊V / V_ref_adc · 1024⌋` clamped to 0..=1023, plus its own noise.
//!
//! Each conversion reads the truth at the board clock's current time and then advances the clock
//! by [`AdcConfig::conversion_ns`]. The chips' power-down and self-test pins are not modelled
//! (the garment ties them inactive); the 140 Hz output low-pass is represented only through the
//! noise bandwidth, not as a phase lag.

use crate::adxl345::small_rotation;
use crate::fault::{FaultKnobs, FaultState};
use crate::math::{Mat3, Vec3};
use crate::rng::{self, Rng};
use crate::truth::BoardInputs;

/// The board's ten gyro lines and the converter range, shared with the firmware.
pub use frames::board::{GyroChannel, ADC_MAX_COUNT};

/// Sensitivity of the 4× outputs, V per °/s (datasheet: 3.33 mV/dps).
pub const SENSITIVITY_4X_V_PER_DPS: f64 = 3.33e-3;
/// Sensitivity of the 1× outputs, V per °/s (datasheet: 0.83 mV/dps).
pub const SENSITIVITY_1X_V_PER_DPS: f64 = 0.83e-3;

/// Distribution of per-chip errors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lpr530ErrorSpec {
    /// Zero-rate level, V: 1.23 (datasheet typ.).
    pub zero_rate_v: f64,
    /// Unit-to-unit zero-rate offset, 1σ, °/s: 3.0. The datasheet gives only the typical level;
    /// this spread is an assumption sized to the biases the thesis removed by still tests (3.4.4).
    pub bias_sd_dps: f64,
    /// Bias random walk, °/s/√s: 0.02 (assumption; MEMS gyros of this class drift a few tenths of
    /// a degree per second over minutes).
    pub bias_walk_dps_per_sqrt_s: f64,
    /// Sensitivity error, 1σ fraction: 0.02 (assumption within the datasheet's initial accuracy).
    pub sensitivity_sd: f64,
    /// Rate noise density, °/s/√Hz: 0.035 (datasheet; SENSORS.md).
    pub noise_density_dps_per_sqrt_hz: f64,
    /// Output bandwidth, Hz: 140 (datasheet maximum; the noise bandwidth is π/2 times it).
    pub bandwidth_hz: f64,
    /// Mounting tilt of each chip on the board, 1σ per axis, degrees: 0.5 (thesis 3.4.1).
    pub misalignment_sd_deg: f64,
    /// Vref output deviation from the zero-rate level, 1σ V: 0.005 (assumption).
    pub vref_sd_v: f64,
}

impl Default for Lpr530ErrorSpec {
    fn default() -> Self {
        Lpr530ErrorSpec {
            zero_rate_v: 1.23,
            bias_sd_dps: 3.0,
            bias_walk_dps_per_sqrt_s: 0.02,
            sensitivity_sd: 0.02,
            noise_density_dps_per_sqrt_hz: 0.035,
            bandwidth_hz: 140.0,
            misalignment_sd_deg: 0.5,
            vref_sd_v: 0.005,
        }
    }
}

/// One chip's actual errors (axis order: the chip's x, then z).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lpr530Errors {
    /// Zero-rate level, V.
    pub zero_rate_v: f64,
    /// Vref output, V.
    pub vref_v: f64,
    /// Zero-rate bias per axis at t = 0, °/s.
    pub bias_dps: [f64; 2],
    /// Bias random walk, °/s/√s.
    pub bias_walk_dps_per_sqrt_s: f64,
    /// Sensitivity scale factor per axis (1.0 = datasheet typical).
    pub scale: [f64; 2],
    /// Rate noise, °/s rms (density × √(π/2 · bandwidth)).
    pub noise_dps_rms: f64,
    /// Correlation time of the rate noise, ns: 1 / (2 · π/2 · bandwidth), the spacing at which
    /// band-limited noise decorrelates. Conversions much closer than this (the 1× and 4×
    /// outputs of one tick) see nearly the same rate noise, as they share the sensing element.
    pub noise_hold_ns: u64,
    /// Chip → board rotation error.
    pub misalignment: Mat3,
}

impl Lpr530Errors {
    /// A perfect chip.
    pub fn ideal() -> Lpr530Errors {
        Lpr530Errors {
            zero_rate_v: 1.23,
            vref_v: 1.23,
            bias_dps: [0.0; 2],
            bias_walk_dps_per_sqrt_s: 0.0,
            scale: [1.0; 2],
            noise_dps_rms: 0.0,
            noise_hold_ns: 2_273_000,
            misalignment: Mat3::IDENTITY,
        }
    }
    /// One chip drawn from `spec`.
    pub fn draw(spec: &Lpr530ErrorSpec, rng: &mut Rng) -> Lpr530Errors {
        Lpr530Errors {
            zero_rate_v: spec.zero_rate_v,
            vref_v: spec.zero_rate_v + rng.normal() * spec.vref_sd_v,
            bias_dps: [
                rng.normal() * spec.bias_sd_dps,
                rng.normal() * spec.bias_sd_dps,
            ],
            bias_walk_dps_per_sqrt_s: spec.bias_walk_dps_per_sqrt_s,
            scale: [
                1.0 + rng.normal() * spec.sensitivity_sd,
                1.0 + rng.normal() * spec.sensitivity_sd,
            ],
            noise_dps_rms: spec.noise_density_dps_per_sqrt_hz
                * libm::sqrt(core::f64::consts::FRAC_PI_2 * spec.bandwidth_hz),
            noise_hold_ns: (1e9 / (core::f64::consts::PI * spec.bandwidth_hz.max(1e-3))) as u64,
            misalignment: small_rotation(rng, spec.misalignment_sd_deg),
        }
    }
}

/// The board's ADC and analog supply.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdcConfig {
    /// ADC reference, V: 3.3 (thesis: a single 3.3 V supply; one LSB = 3.22 mV ≈ 0.97 °/s at 4×).
    pub reference_v: f64,
    /// Gyro supply, V: 3.3 (the rails outputs saturate at).
    pub supply_v: f64,
    /// How close to each rail an output can swing, V: 0.05 (assumption).
    pub rail_headroom_v: f64,
    /// ADC noise, LSB rms: 0.3 (assumption for a 10-bit SAR converter).
    pub noise_lsb_rms: f64,
    /// Time one conversion takes (clock advance per read), ns: 12 µs (the PIC18's 12 TAD at
    /// TAD = 1 µs, thesis sec. 3.1.4's part).
    pub conversion_ns: u64,
}

impl Default for AdcConfig {
    fn default() -> Self {
        AdcConfig {
            reference_v: 3.3,
            supply_v: 3.3,
            rail_headroom_v: 0.05,
            noise_lsb_rms: 0.3,
            conversion_ns: 12_000,
        }
    }
}

/// Error of a simulated conversion.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SimAdcError {
    /// The chip is absent or has failed ([`FaultKnobs::absent`], [`FaultKnobs::nack_after`]):
    /// the board's converter flags the floating input.
    DeviceFault,
}

impl core::fmt::Display for SimAdcError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("gyro chip not answering (simulated fault)")
    }
}

#[cfg(feature = "std")]
impl std::error::Error for SimAdcError {}

/// One LPR530AL chip's state.
#[derive(Debug, Clone)]
pub struct Lpr530 {
    /// This chip's errors.
    pub errors: Lpr530Errors,
    /// Fault injection (per chip).
    pub faults: FaultState,
    walk: [f64; 2],
    walk_t_ns: u64,
    walk_rng: Rng,
    stuck: Option<[f64; 5]>,
}

impl Lpr530 {
    /// A chip with `errors`, seeded by `seed`.
    pub fn new(errors: Lpr530Errors, faults: FaultKnobs, seed: u64) -> Lpr530 {
        Lpr530 {
            errors,
            faults: FaultState::new(faults, rng::derive(seed, 1)),
            walk: [0.0; 2],
            walk_t_ns: 0,
            walk_rng: Rng::new(rng::derive(seed, 2)),
            stuck: None,
        }
    }

    /// Advance the bias random walk to `now` (one Gaussian step per elapsed interval).
    fn walk_to(&mut self, now: u64) {
        if now <= self.walk_t_ns {
            return;
        }
        let dt = (now - self.walk_t_ns) as f64 * 1e-9;
        let sd = self.errors.bias_walk_dps_per_sqrt_s * libm::sqrt(dt);
        for w in &mut self.walk {
            *w += self.walk_rng.normal() * sd;
        }
        self.walk_t_ns = now;
    }

    /// The five output voltages (x4, z4, x1, z1, vref) for chip-axis rates (°/s).
    fn voltages(&self, rates_dps: [f64; 2], noise: [f64; 2], adc: &AdcConfig) -> [f64; 5] {
        let lo = adc.rail_headroom_v;
        let hi = adc.supply_v - adc.rail_headroom_v;
        let mut v = [0.0; 5];
        for i in 0..2 {
            let r = (rates_dps[i] + self.errors.bias_dps[i] + self.walk[i]) * self.errors.scale[i]
                + noise[i];
            v[i] = (self.errors.zero_rate_v + SENSITIVITY_4X_V_PER_DPS * r).clamp(lo, hi);
            v[2 + i] = (self.errors.zero_rate_v + SENSITIVITY_1X_V_PER_DPS * r).clamp(lo, hi);
        }
        v[4] = self.errors.vref_v;
        v
    }
}

/// Both gyro chips and the ADC of one board.
#[derive(Debug, Clone)]
pub struct Lpr530Pair {
    /// Chip A (board x and z).
    pub a: Lpr530,
    /// Chip B (board y and z).
    pub b: Lpr530,
    /// The converter.
    pub adc: AdcConfig,
    noise_key: u64,
    conversions: u64,
}

/// Chip B's mounting: its x axis along the board's y (turned +90° about z, thesis fig. 3.1).
fn chip_b_mount() -> Mat3 {
    Mat3::rot_z(core::f64::consts::FRAC_PI_2)
}

impl Lpr530Pair {
    /// Two chips and an ADC.
    pub fn new(a: Lpr530, b: Lpr530, adc: AdcConfig, seed: u64) -> Lpr530Pair {
        Lpr530Pair {
            a,
            b,
            adc,
            noise_key: rng::derive(seed, 3),
            conversions: 0,
        }
    }

    /// Conversions done so far.
    pub fn conversions(&self) -> u64 {
        self.conversions
    }

    /// Convert `channel` at time `now` for board inputs `inputs` (angular rate in board axes).
    pub fn convert(
        &mut self,
        now: u64,
        channel: GyroChannel,
        inputs: &BoardInputs,
    ) -> Result<u16, SimAdcError> {
        use GyroChannel::*;
        let is_a = matches!(channel, AX4 | AZ4 | AX1 | AZ1 | AVref);
        let index = self.conversions;
        self.conversions += 1;
        let adc = self.adc;
        let key = self.noise_key;
        let chip_key = rng::derive(key, if is_a { 0xA } else { 0xB });
        let chip = if is_a { &mut self.a } else { &mut self.b };
        if !chip.faults.admit() {
            return Err(SimAdcError::DeviceFault);
        }
        chip.walk_to(now);
        let w = inputs.angular_rate * (180.0 / core::f64::consts::PI);
        // Board → chip axes: undo the chip's mounting and its solder tilt.
        let board_to_chip = |v: Vec3, mount: &Mat3, mis: &Mat3| mis.tmul_vec(mount.tmul_vec(v));
        let cv = if is_a {
            board_to_chip(w, &Mat3::IDENTITY, &chip.errors.misalignment)
        } else {
            board_to_chip(w, &chip_b_mount(), &chip.errors.misalignment)
        };
        // Band-limited noise: independent values every hold period, interpolated between them
        // (and rescaled to keep the variance) so nearby conversions see nearly the same noise.
        let hold = chip.errors.noise_hold_ns.max(1);
        let (k, f) = (now / hold, (now % hold) as f64 / hold as f64);
        let norm = 1.0 / libm::sqrt((1.0 - f) * (1.0 - f) + f * f);
        let (n0, n1) = (
            rng::normal_pair_at(chip_key, k),
            rng::normal_pair_at(chip_key, k + 1),
        );
        let scale = norm * chip.errors.noise_dps_rms;
        let noise = [
            ((1.0 - f) * n0.0 + f * n1.0) * scale,
            ((1.0 - f) * n0.1 + f * n1.1) * scale,
        ];
        let volts = match chip.stuck {
            Some(v) if chip.faults.knobs.stuck_output => v,
            _ => {
                let v = chip.voltages([cv.x, cv.z], noise, &adc);
                chip.stuck = if chip.faults.knobs.stuck_output {
                    Some(v)
                } else {
                    None
                };
                v
            }
        };
        let slot = match channel {
            AX4 | BY4 => 0,
            AZ4 | BZ4 => 1,
            AX1 | BY1 => 2,
            AZ1 | BZ1 => 3,
            AVref | BVref => 4,
        };
        let adc_noise = rng::normal_at(key ^ 0xADC, index) * adc.noise_lsb_rms;
        let count = libm::floor(volts[slot] / adc.reference_v * 1024.0 + adc_noise)
            .clamp(0.0, ADC_MAX_COUNT as f64) as u16;
        Ok(chip.faults.corrupt_count(count))
    }
}
