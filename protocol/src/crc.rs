//! CRC-16/IBM-3740 (also called CRC-16/CCITT-FALSE): polynomial 0x1021, initial value 0xFFFF,
//! no reflection, no final XOR; check value 0x29B1 over "123456789". A CRC-16 catches every
//! error burst of up to 16 bits, which covers a flipped, dropped or inserted byte inside one
//! of our short frames.

/// Polynomial x¹⁶ + x¹² + x⁵ + 1.
pub const POLYNOMIAL: u16 = 0x1021;
/// Register value before the first byte.
pub const INITIAL: u16 = 0xFFFF;

/// Byte-at-a-time lookup table (512 bytes of flash), built at compile time.
const TABLE: [u16; 256] = {
    let mut table = [0u16; 256];
    let mut i = 0;
    while i < 256 {
        let mut crc = (i as u16) << 8;
        let mut bit = 0;
        while bit < 8 {
            crc = if crc & 0x8000 != 0 {
                (crc << 1) ^ POLYNOMIAL
            } else {
                crc << 1
            };
            bit += 1;
        }
        table[i] = crc;
        i += 1;
    }
    table
};

/// CRC-16/IBM-3740 of `bytes`.
pub fn crc16(bytes: &[u8]) -> u16 {
    let mut crc = INITIAL;
    for &b in bytes {
        crc = (crc << 8) ^ TABLE[usize::from((crc >> 8) as u8 ^ b)];
    }
    crc
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn check_value_matches_the_catalogue() {
        assert_eq!(crc16(b"123456789"), 0x29B1);
        assert_eq!(crc16(&[]), 0xFFFF);
    }
}
