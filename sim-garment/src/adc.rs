//! The firmware's gyro converter trait over the simulated board's ADC. Both sides name the
//! board's ten analog lines with `frames::board::GyroChannel` (thesis fig. 3.1), so a read passes
//! straight through; the wrapper exists because the trait and the ADC live in different crates.

use firmware_tier1::adc::{GyroAdc, GyroChannel};
use sim_bus::lpr530al::SimAdcError;
use sim_bus::GyroPairAdc;

/// A simulated board's gyro ADC as the firmware reads it.
#[derive(Debug, Clone, Copy)]
pub struct BoardAdc<'a>(pub GyroPairAdc<'a>);

impl GyroAdc for BoardAdc<'_> {
    type Error = SimAdcError;
    fn read(&mut self, channel: GyroChannel) -> Result<u16, SimAdcError> {
        self.0.read(channel)
    }
}
