//! HMC6343 commands, EEPROM addresses and response times (datasheet, "Command Protocol" and
//! "EEPROM Registers"; SENSORS.md).

/// Post the three accelerometer words.
pub const POST_ACCEL: u8 = 0x40;
/// Post the three magnetometer words.
pub const POST_MAG: u8 = 0x45;
/// Post heading, pitch and roll.
pub const POST_HEADING: u8 = 0x50;
/// Post pitch, roll and temperature.
pub const POST_TILT: u8 = 0x55;
/// Enter user (hard-iron) calibration: the part tracks each magnetometer axis' extremes.
pub const ENTER_USER_CALIBRATION: u8 = 0x71;
/// Orientation: level, X forward, +Z up.
pub const ORIENT_LEVEL: u8 = 0x72;
/// Orientation: upright sideways, X forward, +Y up.
pub const ORIENT_UPRIGHT_SIDEWAYS: u8 = 0x73;
/// Orientation: upright flat front, Z forward, −X up.
pub const ORIENT_UPRIGHT_FRONT: u8 = 0x74;
/// Exit user calibration: the part stores the extremes' midpoints as its hard-iron offsets
/// (EEPROM 0x0E–0x13) and subtracts them from then on.
pub const EXIT_USER_CALIBRATION: u8 = 0x7E;
/// Reset the processor (reloads the EEPROM settings).
pub const RESET: u8 = 0x82;
/// Read one EEPROM byte: `0xE1 address`, then a one-byte read.
pub const EEPROM_READ: u8 = 0xE1;
/// Write one EEPROM byte: `0xF1 address value`.
pub const EEPROM_WRITE: u8 = 0xF1;

/// EEPROM: the part's own 8-bit I²C write address (0x32): the presence check.
pub const EE_SLAVE_ADDRESS: u8 = 0x00;
/// EEPROM: operational mode register 2; bits 1:0 the measurement rate.
pub const EE_OP_MODE2: u8 = 0x05;
/// What [`EE_SLAVE_ADDRESS`] holds on a part at its factory address.
pub const FACTORY_SLAVE_ADDRESS: u8 = 0x32;

/// A post command's data are ready after 1 ms.
pub const POST_DELAY_US: u32 = 1_000;
/// The orientation commands take 1 ms.
pub const ORIENT_DELAY_US: u32 = 1_000;
/// Entering user calibration takes 1 ms, like the orientation commands (sim-bus models both
/// as its 1 ms `timing::COMMAND_NS`).
pub const ENTER_CALIBRATION_DELAY_US: u32 = 1_000;
/// Exiting user calibration takes 50 ms: the part works out the offsets and writes six EEPROM
/// bytes (datasheet response time; sim-bus models one 10 ms EEPROM write, and the datasheet
/// wins, SENSORS.md).
pub const EXIT_CALIBRATION_DELAY_US: u32 = 50_000;
/// EEPROM reads and writes take 10 ms.
pub const EEPROM_DELAY_US: u32 = 10_000;
/// The processor needs 500 ms after reset (or power-up) before it answers.
pub const RESET_DELAY_US: u32 = 500_000;
