//! Reading the sensors a map names from a recording's folder: one CSV per sensor in the
//! format of `tier2 fuse` ([`crate::fuse::imu_log`]), plain or gzip-compressed, on one clock.

use std::io::BufReader;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};

use super::map::{SensorEntry, SensorMap};
use crate::fuse::{read_log, ImuLog, ImuRow, TimeColumn};

/// One sensor's rows.
#[derive(Debug, Clone)]
pub struct SensorLog {
    /// Its map entry.
    pub entry: SensorEntry,
    /// The file read.
    pub path: PathBuf,
    /// Its rows (cut to the length of the shortest file of the recording).
    pub rows: Vec<ImuRow>,
    /// Its time column and unit (from the header, as `tier2 fuse` reads it).
    pub time: Option<TimeColumn>,
}

/// The file of `name` in `dir`: as named, or with `.gz` added, or without it.
fn locate(dir: &Path, name: &str) -> Option<PathBuf> {
    let plain = dir.join(name);
    let mut candidates = vec![plain.clone(), dir.join(format!("{name}.gz"))];
    if let Some(stem) = name.strip_suffix(".gz") {
        candidates.push(dir.join(stem));
    }
    candidates.into_iter().find(|p| p.is_file())
}

/// One CSV file, gunzipped when it is gzip ([`crate::fuse::input::decompressed`]).
pub fn read_log_file(path: &Path) -> Result<ImuLog> {
    let f = std::fs::File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    let name = path.display().to_string();
    let mut reader = crate::fuse::input::decompressed(BufReader::new(f), &name)?;
    // read_log's errors name the line; this names the file.
    read_log(&mut reader, None).with_context(|| format!("in {name}"))
}

/// Every sensor of `map` from `dir`, cut to a common length. The files must share a clock:
/// the same `t` (within half a sample period) on the rows they have in common.
pub fn read_recording(dir: &Path, map: &SensorMap) -> Result<Vec<SensorLog>> {
    if !dir.is_dir() {
        bail!("{} is not a folder", dir.display());
    }
    let mut logs = Vec::with_capacity(map.sensors.len());
    for e in &map.sensors {
        let Some(path) = locate(dir, &e.file) else {
            bail!(
                "the map names `{}` ({}) but {} has no such file (nor `.gz`)",
                e.file,
                e.part.name(),
                dir.display()
            );
        };
        let log = read_log_file(&path)?;
        logs.push(SensorLog {
            entry: e.clone(),
            path,
            rows: log.rows,
            time: log.time,
        });
    }
    let n = logs.iter().map(|l| l.rows.len()).min().unwrap_or(0);
    if n < 2 {
        bail!("a recording needs at least two rows in every file");
    }
    let first = &logs[0];
    for l in &logs {
        if l.rows.len() != n {
            tracing::warn!(
                file = %l.path.display(),
                rows = l.rows.len(),
                kept = n,
                "files of different lengths: every file is cut to the shortest"
            );
        }
        for i in [0, n - 1] {
            let (a, b) = (first.rows[i].t, l.rows[i].t);
            if let (Some(a), Some(b)) = (a, b) {
                let period = first.rows[1].t.unwrap_or(a) - first.rows[0].t.unwrap_or(a);
                if (a - b).abs() > 0.5 * period.abs() {
                    bail!(
                        "{} line {}: t = {b} but {} has t = {a} on that row; the files must share one clock, row by row",
                        l.path.display(),
                        l.rows[i].line,
                        first.path.display()
                    );
                }
            }
        }
    }
    for l in &mut logs {
        l.rows.truncate(n);
    }
    Ok(logs)
}
