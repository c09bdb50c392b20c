//! ADXL345 register map (datasheet Rev. G, table 19; SENSORS.md).

/// Device ID register; always reads [`DEVICE_ID`].
pub const DEVID: u8 = 0x00;
/// X-axis offset, two's complement, 15.6 mg/LSB.
pub const OFSX: u8 = 0x1E;
/// Data rate and power mode control.
pub const BW_RATE: u8 = 0x2C;
/// Power-saving features control.
pub const POWER_CTL: u8 = 0x2D;
/// Data format control.
pub const DATA_FORMAT: u8 = 0x31;
/// First of the six data registers DATAX0, DATAX1, DATAY0, DATAY1, DATAZ0, DATAZ1.
pub const DATAX0: u8 = 0x32;

/// The value of [`DEVID`] on every ADXL345.
pub const DEVICE_ID: u8 = 0xE5;

/// `POWER_CTL` bit 3: measurement mode (cleared: standby).
pub const POWER_CTL_MEASURE: u8 = 1 << 3;
/// `DATA_FORMAT` bit 3: full resolution, 3.9 mg/LSB on every range.
pub const DATA_FORMAT_FULL_RES: u8 = 1 << 3;
/// `BW_RATE` bit 4: reduced-power operation (more noise).
pub const BW_RATE_LOW_POWER: u8 = 1 << 4;
