//! The recording: what the pipeline's events become on file. In the order of the flow:
//!
//! - [`messages`] — one type per recorded message, serialised to write and deserialised to read;
//! - [`topics`] — every topic, its schema and its message type, in one place;
//! - [`schemas`] — the JSON schemas, derived from the message types (Foxglove's own for
//!   `foxglove.*`);
//! - [`scene`] — the placed body as Foxglove's scene and transforms;
//! - [`writer`] — the MCAP writer (chunked, zstd, rotation, free-space reserve);
//! - [`reader`] — the bounded reader that trusts nothing in the file;
//! - [`recover`] — a SIGKILLed file's readable chunks with a new index;
//! - [`atomic_file`] — a file replaced whole or not at all (exports, calibrations);
//! - [`free_space`], [`clock`] — the disk's room and Unix time.

pub mod atomic_file;
pub mod clock;
pub mod free_space;
pub mod messages;
pub mod reader;
pub mod recover;
pub mod scene;
pub mod schemas;
pub mod topics;
pub mod writer;

/// MCAP files start (and end) with these magic bytes.
pub use reader::container::MAGIC as MCAP_MAGIC;

/// True when `path` starts like an MCAP file.
pub fn is_mcap(path: &std::path::Path) -> std::io::Result<bool> {
    use std::io::Read;
    let mut head = [0u8; 8];
    let mut f = std::fs::File::open(path)?;
    let n = f.read(&mut head)?;
    Ok(n == 8 && head == *MCAP_MAGIC)
}
