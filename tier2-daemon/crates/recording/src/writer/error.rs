//! Why a recording could not be written.

use std::path::PathBuf;

/// Why a recording could not be written.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The file could not be created or inspected.
    #[error("cannot create recording {}: {source}", path.display())]
    Create {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A rotating recording's numbers are used up (`MAX_SERIES_NUMBER`).
    #[error(
        "cannot start the next file of {}: its numbers are used up (the highest allowed, \
         {highest}, is taken); move the numbered files away",
        base.display()
    )]
    SeriesFull {
        /// The series' base name.
        base: PathBuf,
        /// The highest number a series file takes.
        highest: usize,
    },
    /// The MCAP writer failed (usually an I/O error: a full disk, a removed device).
    #[error("cannot {what} {}: {source}", path.display())]
    Mcap {
        /// What it was doing.
        what: &'static str,
        /// The file.
        path: PathBuf,
        /// Why.
        source: mcap::McapError,
    },
    /// A message could not be serialised.
    #[error("cannot serialise a message for {topic}: {source}")]
    Serialise {
        /// Its topic.
        topic: String,
        /// Why.
        source: serde_json::Error,
    },
    /// A channel was asked for with a schema the daemon does not define.
    #[error("no schema named {0:?}")]
    UnknownSchema(String),
    /// Too little room on the disk to start a file (and later finish it).
    #[error(
        "cannot start recording {}: {free} bytes free on its disk, at least {needed} needed",
        path.display()
    )]
    NoRoom {
        /// The file that was not created.
        path: PathBuf,
        /// Bytes free.
        free: u64,
        /// Bytes a new file needs.
        needed: u64,
    },
    /// The disk is nearly full: the file was finished (summary and footer written) while it
    /// still could be, and nothing more is recorded. A write that returns this was recorded;
    /// it is the file's last message.
    #[error(
        "recording stopped, disk nearly full: {free} bytes left, {needed} kept to finish {}; \
         that file is finished and complete up to here",
        path.display()
    )]
    DiskNearlyFull {
        /// The finished file.
        path: PathBuf,
        /// Bytes free when it stopped.
        free: u64,
        /// Bytes the reserve asked for.
        needed: u64,
    },
}
