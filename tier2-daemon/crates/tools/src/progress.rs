//! Progress bars on stderr for the long-running subcommands (indicatif). Hidden when stderr is
//! not a terminal (pipes, CI, tests): indicatif's stderr target hides itself there, and we check
//! `IsTerminal` as well so that nothing is ever drawn into a log file.

use std::io::IsTerminal;
use std::time::Duration;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// A bar or spinner, or nothing when stderr is not a terminal.
#[derive(Debug)]
pub struct Progress(Option<ProgressBar>);

fn target() -> Option<ProgressDrawTarget> {
    std::io::stderr()
        .is_terminal()
        .then(ProgressDrawTarget::stderr)
}

impl Progress {
    /// A bar of `len` steps labelled `msg`.
    pub fn bar(len: u64, msg: &str) -> Progress {
        Progress(target().map(|t| {
            let b = ProgressBar::with_draw_target(Some(len), t);
            if let Ok(style) =
                ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} ({elapsed}, eta {eta})")
            {
                b.set_style(style.progress_chars("=> "));
            }
            b.set_message(msg.to_string());
            b
        }))
    }

    /// A spinner with a running count, labelled `msg`.
    pub fn spinner(msg: &str) -> Progress {
        Progress(target().map(|t| {
            let b = ProgressBar::with_draw_target(None, t);
            if let Ok(style) = ProgressStyle::with_template("{spinner} {msg} {pos} ({elapsed})") {
                b.set_style(style);
            }
            b.set_message(msg.to_string());
            b.enable_steady_tick(Duration::from_millis(120));
            b
        }))
    }

    /// A hidden one (for library callers that draw their own).
    pub fn hidden() -> Progress {
        Progress(None)
    }

    /// True when something is drawn.
    pub fn is_visible(&self) -> bool {
        self.0.as_ref().is_some_and(|b| !b.is_hidden())
    }

    /// Set the position.
    pub fn set_position(&self, pos: u64) {
        if let Some(b) = &self.0 {
            b.set_position(pos);
        }
    }

    /// Advance by `n`.
    pub fn inc(&self, n: u64) {
        if let Some(b) = &self.0 {
            b.inc(n);
        }
    }

    /// Change the label.
    pub fn set_message(&self, msg: &str) {
        if let Some(b) = &self.0 {
            b.set_message(msg.to_string());
        }
    }

    /// Remove the bar from the terminal.
    pub fn finish(&self) {
        if let Some(b) = &self.0 {
            b.finish_and_clear();
        }
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        if let Some(b) = &self.0 {
            if !b.is_finished() {
                b.finish_and_clear();
            }
        }
    }
}

/// Read a recording (`tier2_recording::reader::read`) with a spinner counting its messages.
pub fn read_recording(
    path: &std::path::Path,
    want: tier2_recording::reader::Want,
) -> Result<tier2_recording::reader::Recording, tier2_recording::reader::RecordingError> {
    let progress = Progress::spinner(&format!("reading {}, messages:", path.display()));
    let r =
        tier2_recording::reader::read_with_progress(path, want, &mut |n| progress.set_position(n));
    progress.finish();
    r
}

/// As [`read_recording`], of bytes read already.
pub fn read_recording_bytes(
    path: &std::path::Path,
    bytes: &[u8],
    want: tier2_recording::reader::Want,
) -> Result<tier2_recording::reader::Recording, tier2_recording::reader::RecordingError> {
    let progress = Progress::spinner(&format!("reading {}, messages:", path.display()));
    let r = tier2_recording::reader::read_bytes_with_progress(path, bytes, want, &mut |n| {
        progress.set_position(n)
    });
    progress.finish();
    r
}
