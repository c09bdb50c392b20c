//! MMC5983MA register map (MEMSIC datasheet Rev A, "Register Map" and "Register Details").
//!
//! The four Internal Control registers are **write-only** (they read back as 0): the driver's
//! shadow [`super::Config`] is the only record of what was written.

/// X output bits 17:10 (0x00..=0x05: X0, X1, Y0, Y1, Z0, Z1, most significant byte first).
pub const XOUT0: u8 = 0x00;
/// The two least significant bits of X, Y and Z: X in bits 7:6, Y in 5:4, Z in 3:2.
pub const XYZOUT2: u8 = 0x06;
/// Temperature output (200/255 °C per LSB, 0 at −75 °C).
pub const TOUT: u8 = 0x07;
/// Status: Meas_M_Done (bit 0), Meas_T_Done (bit 1), OTP_Rd_Done (bit 4).
pub const STATUS: u8 = 0x08;
/// Internal Control 0: TM_M (bit 0), TM_T (1), INT_meas_done_en (2), Set (3), Reset (4),
/// Auto_SR_en (5), OTP_Rd (6).
pub const INTERNAL_CONTROL_0: u8 = 0x09;
/// Internal Control 1: BW (bits 1:0), X_inhibit (2), YZ_inhibit (4:3), SW_RST (7).
pub const INTERNAL_CONTROL_1: u8 = 0x0A;
/// Internal Control 2: Cm_freq (bits 2:0), Cmm_en (3), Prd_set (6:4), En_prd_set (7).
pub const INTERNAL_CONTROL_2: u8 = 0x0B;
/// Internal Control 3: self-test currents and SPI 3-wire mode.
pub const INTERNAL_CONTROL_3: u8 = 0x0C;
/// Product ID register; reads [`PRODUCT_ID`].
pub const PRODUCT_ID_REG: u8 = 0x2F;

/// The value of [`PRODUCT_ID_REG`] on every MMC5983MA.
pub const PRODUCT_ID: u8 = 0x30;

/// `STATUS` bit 0: a magnetic measurement has completed (write 1 to clear).
pub const STATUS_MEAS_M_DONE: u8 = 1 << 0;
/// `INTERNAL_CONTROL_0` bit 0: take one magnetic measurement (self-clearing).
pub const IC0_TM_M: u8 = 1 << 0;
/// `INTERNAL_CONTROL_0` bit 5: automatic SET/RESET, which removes the bridge offset and
/// undoes the magnetisation left by a strong field (datasheet "SET and RESET").
pub const IC0_AUTO_SR_EN: u8 = 1 << 5;
/// `INTERNAL_CONTROL_1` bit 7: software reset (about 10 ms).
pub const IC1_SW_RST: u8 = 1 << 7;
/// `INTERNAL_CONTROL_2` bit 3: continuous measurement mode.
pub const IC2_CMM_EN: u8 = 1 << 3;
/// `INTERNAL_CONTROL_2` bit 7: periodic SET in continuous mode, every `Prd_set` measurements.
pub const IC2_EN_PRD_SET: u8 = 1 << 7;

/// Counts of an 18-bit output at zero field (the output is unsigned, offset binary).
pub const NULL_FIELD_18BIT: u32 = 1 << 17;
/// Typical sensitivity of the 18-bit output: 16384 counts per gauss (0.0625 mG, 6.25 nT per
/// count).
pub const COUNTS_PER_GAUSS_18BIT: u32 = 16_384;
