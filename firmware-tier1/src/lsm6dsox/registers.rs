//! LSM6DSOX register map (ST datasheet DS12814, sec. 8 "Register mapping" and sec. 9
//! "Register description"; the same addresses as the LSM6DSO, DS12140).

/// Identification register; reads [`DEVICE_ID`].
pub const WHO_AM_I: u8 = 0x0F;
/// Accelerometer control 1: ODR_XL (bits 7:4), FS_XL (bits 3:2), LPF2_XL_EN (bit 1).
pub const CTRL1_XL: u8 = 0x10;
/// Gyroscope control 2: ODR_G (bits 7:4), FS_G (bits 3:2), FS_125 (bit 1).
pub const CTRL2_G: u8 = 0x11;
/// Control 3: BOOT, BDU, H_LACTIVE, PP_OD, SIM, IF_INC, —, SW_RESET (bits 7..0).
pub const CTRL3_C: u8 = 0x12;
/// Control 9: DEN settings (bits 7:5, reset 111), I3C_disable (bit 1).
pub const CTRL9_XL: u8 = 0x18;
/// Status: TDA (bit 2), GDA (bit 1), XLDA (bit 0).
pub const STATUS_REG: u8 = 0x1E;
/// Temperature, low byte (0x20..=0x21, 256 LSB/°C, 0 at 25 °C).
pub const OUT_TEMP_L: u8 = 0x20;
/// First of the twelve output registers: gyro X, Y, Z then accel X, Y, Z, each low byte first.
pub const OUTX_L_G: u8 = 0x22;
/// First accelerometer output register (X low byte).
pub const OUTX_L_A: u8 = 0x28;

/// The value of [`WHO_AM_I`] on an LSM6DSOX (and an LSM6DSO: the two cannot be told apart by it).
pub const DEVICE_ID: u8 = 0x6C;

/// `CTRL3_C` bit 6: block data update, so a word's two bytes always come from one sample.
pub const CTRL3_C_BDU: u8 = 1 << 6;
/// `CTRL3_C` bit 2: register address auto-increment on multi-byte access (set after reset).
pub const CTRL3_C_IF_INC: u8 = 1 << 2;
/// `CTRL3_C` bit 0: software reset (self-clearing).
pub const CTRL3_C_SW_RESET: u8 = 1 << 0;
/// `CTRL9_XL` reset value (DEN_X, DEN_Y, DEN_Z set).
pub const CTRL9_XL_RESET: u8 = 0xE0;
/// `CTRL9_XL` bit 1: disable the MIPI I3C interface, as ST advises on a plain I²C bus.
pub const CTRL9_XL_I3C_DISABLE: u8 = 1 << 1;
/// `STATUS_REG` bit 0: a new accelerometer sample.
pub const STATUS_XLDA: u8 = 1 << 0;
/// `STATUS_REG` bit 1: a new gyroscope sample.
pub const STATUS_GDA: u8 = 1 << 1;
