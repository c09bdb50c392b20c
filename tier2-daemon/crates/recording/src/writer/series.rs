//! A recording's file series: one file, or numbered files beside it when rotation is on
//! (`suit.mcap` → `suit-0001.mcap`, …), and opening each.

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use super::error::RecordError;
use crate::free_space::{Probe, FLOOR_BYTES};

type Result<T> = std::result::Result<T, RecordError>;

/// The highest number a series file takes: a billion files of a second each is 31 years, so
/// a larger number beside the recording (`suit-18446744073709551615.mcap`) is not one of ours
/// and is passed over; it must not make the next number wrap to 0 and the series start again
/// over its first files (issue 31).
pub const MAX_SERIES_NUMBER: usize = 999_999_999;

/// The number of the next file of the series at `base`: one past the highest present, so a
/// restarted daemon continues the series (never filling a gap left by deleted files, which
/// would put a newer recording before an older one) and never overwrites a recording; `None`
/// when the series is full ([`MAX_SERIES_NUMBER`]).
pub(super) fn next_number(base: &Path, after: usize) -> Option<usize> {
    let highest = series_numbers(base)
        .into_iter()
        .filter(|&n| n <= MAX_SERIES_NUMBER)
        .max()
        .unwrap_or(0);
    Some(highest.max(after) + 1).filter(|&n| n <= MAX_SERIES_NUMBER)
}

/// The numbers of the files `STEM-NNNN.EXT` beside `base`.
pub(super) fn series_numbers(base: &Path) -> Vec<usize> {
    let dir = match base.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let (stem, ext) = stem_and_ext(base);
    let prefix = format!("{stem}-");
    let suffix = format!(".{ext}");
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    entries
        .filter_map(|e| {
            let name = e.ok()?.file_name().into_string().ok()?;
            let digits = name.strip_prefix(&prefix)?.strip_suffix(&suffix)?;
            if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
                return None;
            }
            digits.parse().ok()
        })
        .collect()
}

pub(super) fn stem_and_ext(base: &Path) -> (String, String) {
    let stem = base
        .file_stem()
        .map_or_else(|| "recording".into(), |s| s.to_string_lossy().into_owned());
    let ext = base
        .extension()
        .map_or_else(|| "mcap".into(), |s| s.to_string_lossy().into_owned());
    (stem, ext)
}

pub(super) fn numbered(base: &Path, n: usize) -> PathBuf {
    let (stem, ext) = stem_and_ext(base);
    base.with_file_name(format!("{stem}-{n:04}.{ext}"))
}

/// A new MCAP file at `path`. A file this creates but cannot start (a full disk) is removed
/// again, so a service restarted on failure does not leave an empty file per attempt.
pub(super) fn open_writer(
    path: &Path,
    numbered_file: bool,
    free_space: Probe,
) -> Result<mcap::Writer<BufWriter<File>>> {
    // Room for the header, the first chunks and their summary; a restart on a full disk then
    // refuses at once instead of leaving a file it cannot finish.
    let needed = 2 * FLOOR_BYTES;
    if let Ok(free) = free_space(path) {
        if free < needed {
            return Err(RecordError::NoRoom {
                path: path.to_path_buf(),
                free,
                needed,
            });
        }
    }
    let existed = path.exists();
    let file = if numbered_file {
        // A series file is always new: never truncate one already there (a number taken
        // meanwhile, or one planted ahead of us).
        std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(path)
    } else {
        File::create(path)
    }
    .map_err(|source| RecordError::Create {
        path: path.to_path_buf(),
        source,
    })?;
    let options = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        // zstd level 1: the SBC's core is better spent on fusion than on 10 % smaller files.
        .compression_level(1)
        .compression_threads(0)
        .chunk_size(Some(1 << 20))
        .profile("")
        .library(concat!("tier2 ", env!("CARGO_PKG_VERSION")));
    let started = options
        .create(BufWriter::with_capacity(1 << 16, file))
        .and_then(|mut w| w.flush().map(|()| w));
    started.map_err(|source| {
        if !existed {
            let _ = std::fs::remove_file(path);
        }
        RecordError::Mcap {
            what: "start MCAP in",
            path: path.to_path_buf(),
            source,
        }
    })
}
