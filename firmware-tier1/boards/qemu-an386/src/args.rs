//! The firmware's arguments, read from the host through semihosting (`SYS_GET_CMDLINE`):
//! QEMU passes `-semihosting-config enable=on,arg=...` (or `-append`) through.

use core::cell::UnsafeCell;

/// How to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Args {
    /// `ticks=N`: run each node N ticks as fast as possible, print a summary, exit.
    /// Absent: run forever, paced in real time.
    pub ticks: Option<u32>,
    /// `seed=S`: the garment's seed.
    pub seed: u64,
}

/// Default seed: the one the e2e test and the README's examples use.
pub const DEFAULT_SEED: u64 = 2010;

/// Why the arguments were refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ArgError {
    /// An argument the firmware does not know (the first bytes of it).
    Unknown([u8; 16]),
    /// A number that does not parse.
    BadNumber,
}

impl Args {
    /// Parse a command line: words separated by spaces; the first (the program) is skipped.
    pub fn parse(cmdline: &[u8]) -> Result<Args, ArgError> {
        let mut args = Args {
            ticks: None,
            seed: DEFAULT_SEED,
        };
        for word in cmdline
            .split(|&b| b == b' ')
            .filter(|w| !w.is_empty())
            .skip(1)
        {
            if let Some(n) = word.strip_prefix(b"ticks=") {
                let n = u32::try_from(number(n)?).map_err(|_| ArgError::BadNumber)?;
                args.ticks = Some(n);
            } else if let Some(n) = word.strip_prefix(b"seed=") {
                args.seed = number(n)?;
            } else if word == b"realtime" {
                args.ticks = None;
            } else {
                let mut w = [0u8; 16];
                let n = word.len().min(16);
                w[..n].copy_from_slice(&word[..n]);
                return Err(ArgError::Unknown(w));
            }
        }
        Ok(args)
    }
}

fn number(digits: &[u8]) -> Result<u64, ArgError> {
    if digits.is_empty() || digits.len() > 19 {
        return Err(ArgError::BadNumber);
    }
    let mut v = 0u64;
    for &d in digits {
        if !d.is_ascii_digit() {
            return Err(ArgError::BadNumber);
        }
        v = v * 10 + u64::from(d - b'0');
    }
    Ok(v)
}

/// The host's command line, in `buf`; empty if the host has none.
pub fn cmdline(buf: &mut [u8; 256]) -> &[u8] {
    // SYS_GET_CMDLINE (ARM semihosting spec, 0x15): the host writes the line into the buffer
    // and its length into the block's second word, so the block must be writable memory.
    let block = UnsafeCell::new([buf.as_mut_ptr() as usize, buf.len()]);
    // SAFETY: the block points at a live, writable buffer of the stated length; the host
    // writes at most that many bytes. QEMU must run with semihosting enabled (the runner and
    // the e2e test do); without it the BKPT would fault.
    let status =
        unsafe { cortex_m_semihosting::syscall(cortex_m_semihosting::nr::GET_CMDLINE, &block) };
    // SAFETY: the host has finished writing.
    let len = unsafe { (*block.get())[1] };
    if status != 0 {
        return &[];
    }
    &buf[..len.min(buf.len())]
}
