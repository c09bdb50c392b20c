//! The two STMicroelectronics LPR530AL dual-axis analog gyroscopes of a Tier-1 board, read
//! through the [`GyroAdc`] trait (thesis sec. 3.1.2; SENSORS.md).
//!
//! Chip A gives the board's x and z rates, chip B (mounted at right angles, thesis fig. 3.1) the
//! board's y and z. Each axis has a 4× output (±300 °/s, 3.33 mV/(°/s)) and a 1× output
//! (±1200 °/s, 0.83 mV/(°/s)); the thesis runs in 4× mode. A fast limb can exceed ±300 °/s, so
//! when a 4× output is at the end of its range the axis is sent from its 1× output and flagged.
//!
//! ```
//! use firmware_tier1::adc::{GyroAdc, GyroChannel};
//! use firmware_tier1::lpr530al::{Chip, GyroConfig, Lpr530alPair};
//!
//! /// Everything at the zero-rate level except chip A's x, spun past 300 °/s.
//! struct Still;
//! impl GyroAdc for Still {
//!     type Error = ();
//!     fn read(&mut self, channel: GyroChannel) -> Result<u16, ()> {
//!         Ok(match channel {
//!             GyroChannel::AX4 => 1023,
//!             GyroChannel::AX1 => 480,
//!             _ => 382,
//!         })
//!     }
//! }
//! let mut gyros = Lpr530alPair::new(Still, GyroConfig::default());
//! let a = gyros.read_chip(Chip::A).unwrap();
//! assert_eq!((a.first, a.first_saturated, a.second, a.vref), (480, true, 382, 382));
//! ```

use crate::adc::{GyroAdc, GyroChannel, ADC_MAX_COUNT};

/// 4× output sensitivity, µV per °/s (datasheet: 3.33 mV/(°/s)).
pub const SENSITIVITY_4X_UV_PER_DPS: u32 = 3_330;
/// 4× full scale, °/s.
pub const FULL_SCALE_4X_DPS: u32 = 300;
/// Counts short of the 4× full scale at which the axis already counts as saturated: about
/// 3 °/s of rate noise and Vref error, so a rate just under full scale is not read as linear
/// while the output is already clipping.
pub const SATURATION_GUARD_COUNTS: u16 = 3;

/// What can go wrong reading the gyros.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Error<E> {
    /// The converter reported an error.
    Adc(E),
    /// The converter returned more than [`ADC_MAX_COUNT`]: a broken board HAL, not a reading.
    OutOfRange(u16),
}

/// Which chip.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Chip {
    /// Chip A: board x and z.
    A,
    /// Chip B: board y and z.
    B,
}

/// Which outputs to send.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum OutputSelect {
    /// 4×, falling back to 1× per axis at saturation (the garment's mode).
    #[default]
    Amplified4xWith1xFallback,
    /// 4× only, clipping at ±300 °/s.
    Amplified4x,
    /// 1× only.
    Normal1x,
}

/// Gyro settings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct GyroConfig {
    /// Output selection.
    pub select: OutputSelect,
    /// ADC reference, mV: turns the 4× full scale into counts.
    pub adc_reference_mv: u16,
}

impl Default for GyroConfig {
    /// 4× with fallback, 3.3 V reference (thesis sec. 3.1.4).
    fn default() -> Self {
        GyroConfig {
            select: OutputSelect::Amplified4xWith1xFallback,
            adc_reference_mv: 3300,
        }
    }
}

impl GyroConfig {
    /// Distance from Vref, in counts, past which a 4× output is saturated: the ±300 °/s swing
    /// (309 counts at 3.3 V) less [`SATURATION_GUARD_COUNTS`].
    pub const fn saturation_counts(&self) -> u16 {
        let mv = if self.adc_reference_mv == 0 {
            1
        } else {
            self.adc_reference_mv as u32
        };
        let swing_uv = FULL_SCALE_4X_DPS * SENSITIVITY_4X_UV_PER_DPS;
        let counts = swing_uv * (ADC_MAX_COUNT as u32 + 1) / (mv * 1000);
        let counts = if counts > ADC_MAX_COUNT as u32 {
            ADC_MAX_COUNT as u32
        } else {
            counts
        };
        (counts as u16).saturating_sub(SATURATION_GUARD_COUNTS)
    }
}

/// One chip's two axes, as sent: 10-bit counts of the selected output.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct ChipReading {
    /// Chip A: board x; chip B: board y.
    pub first: u16,
    /// The first axis was sent from its 1× output.
    pub first_saturated: bool,
    /// Board z (both chips).
    pub second: u16,
    /// The second axis was sent from its 1× output.
    pub second_saturated: bool,
    /// The chip's reference (zero-rate) voltage, counts.
    pub vref: u16,
}

/// The two LPR530AL chips behind one ADC.
#[derive(Debug)]
pub struct Lpr530alPair<ADC> {
    adc: ADC,
    config: GyroConfig,
    saturation_counts: u16,
}

impl<ADC: GyroAdc> Lpr530alPair<ADC> {
    /// The pair on `adc`.
    pub fn new(adc: ADC, config: GyroConfig) -> Self {
        Lpr530alPair {
            adc,
            config,
            saturation_counts: config.saturation_counts(),
        }
    }

    /// The settings.
    pub fn config(&self) -> GyroConfig {
        self.config
    }

    /// Convert all five outputs of `chip` (constant work per tick, whatever the motion) and
    /// pick, per axis, the output [`OutputSelect`] asks for.
    pub fn read_chip(&mut self, chip: Chip) -> Result<ChipReading, Error<ADC::Error>> {
        use GyroChannel::*;
        let [first4, second4, first1, second1, vref] = match chip {
            Chip::A => [AX4, AZ4, AX1, AZ1, AVref],
            Chip::B => [BY4, BZ4, BY1, BZ1, BVref],
        };
        let vref = self.convert(vref)?;
        let (first, first_saturated) = self.axis(first4, first1, vref)?;
        let (second, second_saturated) = self.axis(second4, second1, vref)?;
        Ok(ChipReading {
            first,
            first_saturated,
            second,
            second_saturated,
            vref,
        })
    }

    /// Give the ADC back.
    pub fn release(self) -> ADC {
        self.adc
    }

    fn axis(
        &mut self,
        x4: GyroChannel,
        x1: GyroChannel,
        vref: u16,
    ) -> Result<(u16, bool), Error<ADC::Error>> {
        let amplified = self.convert(x4)?;
        let normal = self.convert(x1)?;
        Ok(match self.config.select {
            OutputSelect::Normal1x => (normal, false),
            OutputSelect::Amplified4x => (amplified, false),
            OutputSelect::Amplified4xWith1xFallback => {
                // Saturated when the 4× output is as far from Vref as its full scale, or at
                // either ADC rail (an output pinned to a rail says nothing about the rate).
                let at_rail = amplified <= SATURATION_GUARD_COUNTS
                    || amplified >= ADC_MAX_COUNT - SATURATION_GUARD_COUNTS;
                if at_rail || amplified.abs_diff(vref) >= self.saturation_counts {
                    (normal, true)
                } else {
                    (amplified, false)
                }
            }
        })
    }

    fn convert(&mut self, channel: GyroChannel) -> Result<u16, Error<ADC::Error>> {
        let counts = self.adc.read(channel).map_err(Error::Adc)?;
        if counts > ADC_MAX_COUNT {
            Err(Error::OutOfRange(counts))
        } else {
            Ok(counts)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use GyroChannel::*;

    /// A scripted converter: a value (or an error) per channel; records the order of reads.
    struct ScriptedAdc {
        values: [Result<u16, &'static str>; 10],
        reads: Vec<GyroChannel>,
    }

    impl ScriptedAdc {
        fn still(level: u16) -> Self {
            ScriptedAdc {
                values: [Ok(level); 10],
                reads: Vec::new(),
            }
        }
        fn set(mut self, channel: GyroChannel, value: Result<u16, &'static str>) -> Self {
            let i = GyroChannel::ALL.iter().position(|c| *c == channel).unwrap();
            self.values[i] = value;
            self
        }
    }

    impl GyroAdc for ScriptedAdc {
        type Error = &'static str;
        fn read(&mut self, channel: GyroChannel) -> Result<u16, Self::Error> {
            self.reads.push(channel);
            let i = GyroChannel::ALL.iter().position(|c| *c == channel).unwrap();
            self.values[i]
        }
    }

    #[test]
    fn saturation_threshold_at_3v3_is_the_300_dps_swing() {
        // 0.999 V / (3.3 V / 1024) = 309.99, so 309 counts, less the guard.
        assert_eq!(GyroConfig::default().saturation_counts(), 306);
        let five_volt = GyroConfig {
            adc_reference_mv: 5000,
            ..GyroConfig::default()
        };
        assert_eq!(five_volt.saturation_counts(), 201);
    }

    #[test]
    fn reads_vref_then_4x_and_1x_of_each_axis() {
        let mut pair = Lpr530alPair::new(ScriptedAdc::still(382), GyroConfig::default());
        let b = pair.read_chip(Chip::B).unwrap();
        assert_eq!(
            b,
            ChipReading {
                first: 382,
                first_saturated: false,
                second: 382,
                second_saturated: false,
                vref: 382
            }
        );
        assert_eq!(pair.release().reads, vec![BVref, BY4, BY1, BZ4, BZ1]);
    }

    #[test]
    fn just_inside_full_scale_sends_4x_just_outside_sends_1x() {
        let adc = ScriptedAdc::still(382)
            .set(AX4, Ok(382 + 305))
            .set(AX1, Ok(460))
            .set(AZ4, Ok(382 - 306))
            .set(AZ1, Ok(305));
        let mut pair = Lpr530alPair::new(adc, GyroConfig::default());
        let a = pair.read_chip(Chip::A).unwrap();
        assert_eq!((a.first, a.first_saturated), (687, false));
        assert_eq!((a.second, a.second_saturated), (305, true));
    }

    #[test]
    fn a_4x_output_pinned_to_a_rail_is_saturated() {
        let adc = ScriptedAdc::still(512)
            .set(BZ4, Ok(0))
            .set(BZ1, Ok(400))
            .set(BY4, Ok(1023))
            .set(BY1, Ok(600));
        let mut pair = Lpr530alPair::new(adc, GyroConfig::default());
        let b = pair.read_chip(Chip::B).unwrap();
        assert_eq!(
            (b.first, b.first_saturated, b.second, b.second_saturated),
            (600, true, 400, true)
        );
    }

    #[test]
    fn fixed_output_modes_never_flag() {
        let adc = || ScriptedAdc::still(382).set(AX4, Ok(1023)).set(AX1, Ok(700));
        let mut only4 = Lpr530alPair::new(
            adc(),
            GyroConfig {
                select: OutputSelect::Amplified4x,
                ..GyroConfig::default()
            },
        );
        let a = only4.read_chip(Chip::A).unwrap();
        assert_eq!((a.first, a.first_saturated), (1023, false));
        let mut only1 = Lpr530alPair::new(
            adc(),
            GyroConfig {
                select: OutputSelect::Normal1x,
                ..GyroConfig::default()
            },
        );
        let a = only1.read_chip(Chip::A).unwrap();
        assert_eq!((a.first, a.first_saturated, a.second), (700, false, 382));
    }

    #[test]
    fn converter_errors_and_impossible_counts_are_errors() {
        let mut pair = Lpr530alPair::new(
            ScriptedAdc::still(382).set(AZ1, Err("timeout")),
            GyroConfig::default(),
        );
        assert_eq!(pair.read_chip(Chip::A), Err(Error::Adc("timeout")));
        // Chip B does not share chip A's channels, so it still reads.
        assert!(pair.read_chip(Chip::B).is_ok());
        let mut pair = Lpr530alPair::new(
            ScriptedAdc::still(382).set(BVref, Ok(1024)),
            GyroConfig::default(),
        );
        assert_eq!(pair.read_chip(Chip::B), Err(Error::OutOfRange(1024)));
    }
}
