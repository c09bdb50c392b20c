//! `tier2 export raw FILE.mcap --out capture.bin`: the bridge bytes a recording carries on
//! `/raw`, in the order they arrived, as the serial port gave them — a raw capture, the input
//! of `tier2 decode`, `tier2 replay` and `tier2 calibrate`. A capture is one port's stream, so
//! a recording of several bridges (`run --port A --port B`) gives one file per bridge,
//! `capture.0.bin`, `capture.1.bin`, ….

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use tier2_recording::reader::Want;

/// One capture written: its file, bridge (source index) and size.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Capture {
    /// The file.
    pub path: PathBuf,
    /// The bridge's source index in the recording.
    pub source: usize,
    /// Bytes written.
    pub bytes: u64,
}

/// The file of bridge `source` of `sources`: `out` itself for one, `name.N.ext` for several.
pub fn capture_path(out: &Path, source: usize, sources: usize) -> PathBuf {
    if sources <= 1 {
        return out.to_path_buf();
    }
    let stem = out.file_stem().unwrap_or_default().to_string_lossy();
    let name = match out.extension() {
        Some(ext) => format!("{stem}.{source}.{}", ext.to_string_lossy()),
        None => format!("{stem}.{source}"),
    };
    out.with_file_name(name)
}

/// Write the bridge bytes of `input` (of its suit `suit`, a studio's recording) to `out` (one
/// file per bridge).
pub fn export_raw(input: &Path, out: &Path, suit: Option<&str>) -> Result<Vec<Capture>> {
    let rec = crate::progress::read_recording(
        input,
        Want {
            raw: true,
            suit: suit.map(str::to_string),
            ..Want::default()
        },
    )?;
    if rec.raw.is_empty() {
        bail!(
            "{} has no /raw messages: it was recorded without the bridge bytes \
             ([recording] raw = false)",
            input.display()
        );
    }
    let sources = rec.raw.iter().map(|c| c.source + 1).max().unwrap_or(1);
    let mut written = Vec::with_capacity(sources);
    for source in 0..sources {
        let path = capture_path(out, source, sources);
        let mut w = tier2_recording::atomic_file::Output::create(&path)?;
        let mut bytes = 0u64;
        for c in rec.raw.iter().filter(|c| c.source == source) {
            std::io::Write::write_all(&mut w, &c.bytes)
                .with_context(|| format!("cannot write {}", path.display()))?;
            bytes += c.bytes.len() as u64;
        }
        let path = w.commit()?;
        written.push(Capture {
            path,
            source,
            bytes,
        });
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn several_bridges_get_numbered_files() {
        let out = Path::new("dir/capture.bin");
        assert_eq!(capture_path(out, 0, 1), out);
        assert_eq!(capture_path(out, 1, 2), Path::new("dir/capture.1.bin"));
        assert_eq!(capture_path(Path::new("cap"), 0, 2), Path::new("cap.0"));
    }
}
