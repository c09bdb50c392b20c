//! Consistent Overhead Byte Stuffing (Cheshire & Baker, 1999): removes every 0x00 from a frame so
//! that 0x00 can end it. Overhead is one byte per started 254 bytes; our frames are shorter than
//! that, so exactly one byte.

/// Bytes COBS needs for `len` input bytes (without the trailing 0x00 delimiter).
pub const fn max_encoded_len(len: usize) -> usize {
    len + len / 254 + 1
}

/// Encode `input` into `out`; returns the encoded length, or `None` if `out` is too short.
pub fn encode(input: &[u8], out: &mut [u8]) -> Option<usize> {
    if out.len() < max_encoded_len(input.len()) {
        return None;
    }
    let mut code_at = 0;
    let mut write = 1;
    let mut code: u8 = 1;
    for &b in input {
        if b == 0 {
            out[code_at] = code;
            code_at = write;
            write += 1;
            code = 1;
        } else {
            out[write] = b;
            write += 1;
            code += 1;
            if code == 0xFF {
                out[code_at] = code;
                code_at = write;
                write += 1;
                code = 1;
            }
        }
    }
    out[code_at] = code;
    Some(write)
}

/// Why a COBS block could not be decoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CobsError {
    /// A code byte was 0x00 (the delimiter cannot occur inside a frame).
    ZeroCode {
        /// Offset of the bad byte within the frame.
        at: usize,
    },
    /// A code byte pointed past the end of the frame.
    Overrun {
        /// Offset of the code byte within the frame.
        at: usize,
    },
}

/// Decode one frame `src` (without its 0x00 delimiter) into `dst`; returns the decoded length.
/// `dst` must be at least `src.len()` bytes long (decoding never grows a frame).
pub fn decode(src: &[u8], dst: &mut [u8]) -> Result<usize, CobsError> {
    let len = src.len();
    if dst.len() < len {
        return Err(CobsError::Overrun { at: 0 });
    }
    let mut read = 0;
    let mut write = 0;
    while read < len {
        let code = src[read];
        if code == 0 {
            return Err(CobsError::ZeroCode { at: read });
        }
        let run = usize::from(code) - 1;
        let start = read + 1;
        let end = start + run;
        if end > len {
            return Err(CobsError::Overrun { at: read });
        }
        let block = &src[start..end];
        if let Some(z) = block.iter().position(|&b| b == 0) {
            return Err(CobsError::ZeroCode { at: start + z });
        }
        dst[write..write + run].copy_from_slice(block);
        write += run;
        read = end;
        if code != 0xFF && read < len {
            dst[write] = 0;
            write += 1;
        }
    }
    Ok(write)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn round_trip(data: &[u8]) {
        let mut enc = [0u8; 600];
        let n = encode(data, &mut enc).unwrap();
        assert!(
            enc[..n].iter().all(|&b| b != 0),
            "encoded form contains 0x00"
        );
        let mut dec = [0u8; 600];
        let m = decode(&enc[..n], &mut dec).unwrap();
        assert_eq!(&dec[..m], data);
    }

    #[test]
    fn known_vectors() {
        // From the COBS paper / Wikipedia examples.
        let mut out = [0u8; 16];
        let n = encode(&[0x11, 0x22, 0x00, 0x33], &mut out).unwrap();
        assert_eq!(&out[..n], &[0x03, 0x11, 0x22, 0x02, 0x33]);
        let n = encode(&[0x00], &mut out).unwrap();
        assert_eq!(&out[..n], &[0x01, 0x01]);
        let n = encode(&[], &mut out).unwrap();
        assert_eq!(&out[..n], &[0x01]);
    }

    #[test]
    fn round_trips_including_long_runs() {
        round_trip(&[]);
        round_trip(&[0, 0, 0]);
        let long: [u8; 300] = core::array::from_fn(|i| (i % 255) as u8 + 1);
        round_trip(&long);
        let mixed: [u8; 520] = core::array::from_fn(|i| if i % 97 == 0 { 0 } else { i as u8 | 1 });
        round_trip(&mixed);
    }

    #[test]
    fn rejects_bad_codes() {
        let mut dst = [0u8; 8];
        assert_eq!(
            decode(&[0x05, 1, 2], &mut dst),
            Err(CobsError::Overrun { at: 0 })
        );
        assert_eq!(
            decode(&[0x02, 1, 0x00], &mut dst),
            Err(CobsError::ZeroCode { at: 2 })
        );
        assert_eq!(
            decode(&[0x03, 0x00, 1], &mut dst),
            Err(CobsError::ZeroCode { at: 1 })
        );
    }
}
