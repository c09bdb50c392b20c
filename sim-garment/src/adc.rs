//! The firmware's gyro converter trait over the simulated board's ADC. The world (sim-bus) and
//! the firmware each name the board's ten analog lines (thesis fig. 3.1); this is where one
//! naming meets the other.

use firmware_tier1::adc::{GyroAdc, GyroChannel};
use sim_bus::lpr530al::{GyroChannel as Line, SimAdcError};
use sim_bus::GyroPairAdc;

/// A simulated board's gyro ADC as the firmware reads it.
#[derive(Debug, Clone, Copy)]
pub struct BoardAdc<'a>(pub GyroPairAdc<'a>);

/// The simulated line the firmware's channel is wired to (chip A: board x and z; chip B:
/// board y and z; SENSORS.md).
pub const fn line(channel: GyroChannel) -> Line {
    match channel {
        GyroChannel::AX4 => Line::AX4,
        GyroChannel::AZ4 => Line::AZ4,
        GyroChannel::AX1 => Line::AX1,
        GyroChannel::AZ1 => Line::AZ1,
        GyroChannel::AVref => Line::AVref,
        GyroChannel::BY4 => Line::BY4,
        GyroChannel::BZ4 => Line::BZ4,
        GyroChannel::BY1 => Line::BY1,
        GyroChannel::BZ1 => Line::BZ1,
        GyroChannel::BVref => Line::BVref,
    }
}

impl GyroAdc for BoardAdc<'_> {
    type Error = SimAdcError;
    fn read(&mut self, channel: GyroChannel) -> Result<u16, SimAdcError> {
        self.0.read(line(channel))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_firmware_channel_has_its_own_line() {
        let lines = GyroChannel::ALL.map(line);
        assert_eq!(lines, Line::ALL, "same order on both sides");
        assert_eq!(
            firmware_tier1::adc::ADC_MAX_COUNT,
            sim_bus::lpr530al::ADC_MAX_COUNT
        );
    }
}
