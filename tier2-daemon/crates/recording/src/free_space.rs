//! Room to finish a recording. A file cut off by a full disk keeps its closed chunks but has no
//! summary section or footer (MCAP spec: Summary, Footer), so readers must scan it and `tier2
//! recover` has to mend it. The recorder therefore finishes its file while the disk still holds
//! what finishing writes: the open chunk, the chunk indexes, the statistics, the summary's copy
//! of the schemas and channels, and the footer. It looks at each chunk close (about once a
//! second), with `statvfs`.

use std::path::Path;

/// How many bytes an unprivileged writer may still put on the disk holding `path`.
pub type Probe = fn(&Path) -> std::io::Result<u64>;

/// Kept free beyond the estimate: filesystem metadata, the next file's header after a
/// rotation, and a margin for the estimate itself.
pub const FLOOR_BYTES: u64 = 64 * 1024;

/// The free space of the filesystem holding `path` (its directory, so the file need not exist):
/// `f_bavail` blocks of `f_frsize` bytes, what a non-root writer may use.
pub fn available(path: &Path) -> std::io::Result<u64> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let s = rustix::fs::statvfs(dir)?;
    Ok(s.f_bavail.saturating_mul(s.f_frsize))
}

/// What the file being written still needs, as it stands now.
#[derive(Debug, Clone, Copy, Default)]
pub struct FileShape {
    /// Schemas in the file.
    pub schemas: u64,
    /// Bytes of schema text added to the file (the summary repeats them).
    pub schema_bytes: u64,
    /// Channels in the file.
    pub channels: u64,
    /// Bytes of topic names (the summary repeats the channel records).
    pub topic_bytes: u64,
    /// Chunks closed in this file (one chunk index record each).
    pub chunks: u64,
    /// Bytes the file grew by since the last check: the next interval may write as much again
    /// before the next check, and finishing writes the open chunk.
    pub last_interval_bytes: u64,
}

impl FileShape {
    /// Bytes that must stay free so the file can still be finished after one more interval.
    /// Record sizes from the MCAP spec: a chunk index is 73 bytes plus 10 per channel in the
    /// chunk; a channel record about 40 plus its topic; statistics 10 per channel; the footer,
    /// summary offsets and magic under 200. Rounded up, and the interval counted twice.
    pub fn reserve(&self) -> u64 {
        let chunk_indexes = self.chunks.saturating_mul(96 + 12 * self.channels);
        let summary = self.schema_bytes + self.topic_bytes + 64 * self.channels + 512;
        FLOOR_BYTES + summary + chunk_indexes + 2 * self.last_interval_bytes
    }
}

/// A fresh scratch directory for the unit tests.
#[cfg(test)]
pub(crate) fn tests_dir(tag: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("tier2-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn this_machine_reports_free_space_for_a_file_not_yet_created() {
        let path = std::env::temp_dir().join("tier2-free-space-probe.mcap");
        let free = available(&path).unwrap();
        assert!(free > 0, "{free}");
        // A bare file name is in the working directory.
        assert!(available(Path::new("suit.mcap")).is_ok());
    }

    #[test]
    fn the_reserve_grows_with_the_chunks_and_the_last_interval() {
        let empty = FileShape::default().reserve();
        assert!(empty >= FLOOR_BYTES);
        let hour = FileShape {
            schemas: 10,
            schema_bytes: 20_000,
            channels: 40,
            topic_bytes: 800,
            chunks: 3600,
            last_interval_bytes: 30_000,
        };
        // An hour of 1-s chunks over 40 channels: ~2 MB of indexes.
        let r = hour.reserve();
        assert!((2_000_000..3_000_000).contains(&r), "{r}");
        let busier = FileShape {
            last_interval_bytes: 1 << 20,
            ..hour
        };
        assert_eq!(busier.reserve() - r, 2 * ((1 << 20) - 30_000));
    }
}
