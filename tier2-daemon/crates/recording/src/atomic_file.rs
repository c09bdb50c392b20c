//! Output files written safely: into a temporary file beside the target, renamed onto it only
//! when complete, so an interrupted command never leaves half a file under the target's name.
//!
//! The rename never replaces anything but a regular file: a target that is a device, FIFO or
//! socket (`--out /dev/null`, `--out /dev/stdout`) is written through directly, a symlink is
//! followed (the link stays and its target is replaced; a dangling link's relative target is
//! taken from the link's own folder, as the system resolves it), and a directory is refused.
//! The temporary name carries the whole target name and the process id, so two commands
//! writing `a.csv` and `a.bvh` at once never share one, and it is created new: a file or
//! symlink planted under that name is removed (never followed) before it is made. Every
//! command that writes a file goes through here (export, plot, calibrate, fuse, joint, import).

use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Why an output file could not be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The target is a directory.
    #[error("{} is a directory, not a file to write", .0.display())]
    IsDirectory(PathBuf),
    /// An I/O error while creating, writing or renaming.
    #[error("cannot {what} {}: {source}", path.display())]
    Io {
        /// What it was doing.
        what: &'static str,
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
}

/// An output being written; [`Output::commit`] puts it in place.
pub struct Output {
    target: PathBuf,
    /// The temporary file, when the target is (or will be) a regular file.
    temp: Option<PathBuf>,
    writer: BufWriter<File>,
}

impl Output {
    /// Start writing `target` (see the module docs for what it may be).
    pub fn create(target: &Path) -> Result<Output, OutputError> {
        let io = |what, path: &Path| {
            let path = path.to_path_buf();
            move |source| OutputError::Io { what, path, source }
        };
        // Follow a symlink to what it names, so the link itself survives.
        let resolved = match std::fs::symlink_metadata(target) {
            Ok(m) if m.file_type().is_symlink() => match std::fs::canonicalize(target) {
                Ok(p) => p,
                // A dangling link: create what it points to, relative to the link's folder.
                Err(_) => {
                    let to = std::fs::read_link(target).map_err(io("follow", target))?;
                    match target.parent() {
                        Some(dir) if to.is_relative() => dir.join(to),
                        _ => to,
                    }
                }
            },
            _ => target.to_path_buf(),
        };
        match std::fs::metadata(&resolved) {
            Ok(m) if m.is_dir() => return Err(OutputError::IsDirectory(resolved)),
            Ok(m) if !m.is_file() => {
                // A device, FIFO or socket: write through it, never rename over it.
                let file = OpenOptions::new()
                    .write(true)
                    .open(&resolved)
                    .map_err(io("open", &resolved))?;
                return Ok(Output {
                    target: resolved,
                    temp: None,
                    writer: BufWriter::new(file),
                });
            }
            _ => {}
        }
        let name = resolved
            .file_name()
            .map_or_else(|| "output".into(), |n| n.to_string_lossy().into_owned());
        let temp = resolved.with_file_name(format!(".{name}.{}.partial", std::process::id()));
        let create_new = || OpenOptions::new().write(true).create_new(true).open(&temp);
        let file = match create_new() {
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                // Left by a killed run of this pid, or planted: a symlink there would redirect
                // the write. Remove the name itself (a link, not its target) and start anew.
                match std::fs::symlink_metadata(&temp) {
                    Ok(m) if m.is_dir() => return Err(OutputError::IsDirectory(temp)),
                    _ => std::fs::remove_file(&temp).map_err(io("remove the stale", &temp))?,
                }
                create_new()
            }
            other => other,
        }
        .map_err(io("create", &temp))?;
        Ok(Output {
            target: resolved,
            temp: Some(temp),
            writer: BufWriter::new(file),
        })
    }

    /// The file it ends up as.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Flush and put the file in place.
    pub fn commit(mut self) -> Result<PathBuf, OutputError> {
        let target = self.target.clone();
        self.writer.flush().map_err(|source| OutputError::Io {
            what: "write",
            path: target.clone(),
            source,
        })?;
        if let Some(temp) = self.temp.take() {
            std::fs::rename(&temp, &target).map_err(|source| OutputError::Io {
                what: "rename the finished output onto",
                path: target.clone(),
                source,
            })?;
        }
        Ok(target)
    }
}

impl Write for Output {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.writer.write(buf)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.writer.flush()
    }
}

impl Drop for Output {
    fn drop(&mut self) {
        // Not committed: the partial file goes.
        if let Some(temp) = self.temp.take() {
            let _ = std::fs::remove_file(temp);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("tier2-output-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn writes_beside_the_target_and_renames_when_committed() {
        let d = dir("plain");
        let target = d.join("a.csv");
        let mut out = Output::create(&target).unwrap();
        out.write_all(b"x\n").unwrap();
        assert!(!target.exists(), "nothing under the name until complete");
        out.commit().unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), b"x\n");
        assert_eq!(
            std::fs::read_dir(&d).unwrap().count(),
            1,
            "no partial file left"
        );
        // Dropped without commit: no file, no partial.
        let mut out = Output::create(&d.join("b.csv")).unwrap();
        out.write_all(b"half").unwrap();
        drop(out);
        assert_eq!(std::fs::read_dir(&d).unwrap().count(), 1);
    }

    #[test]
    fn two_outputs_with_one_stem_do_not_share_a_temporary() {
        let d = dir("stem");
        let a = Output::create(&d.join("a.csv")).unwrap();
        let b = Output::create(&d.join("a.bvh")).unwrap();
        assert_ne!(a.temp, b.temp);
    }

    #[test]
    fn a_device_is_written_through_and_a_symlink_kept() {
        let out = Output::create(Path::new("/dev/null")).unwrap();
        assert!(out.temp.is_none());
        out.commit().unwrap();
        let m = std::fs::metadata("/dev/null").unwrap();
        assert!(!m.is_file(), "/dev/null is still a device");

        let d = dir("link");
        let real = d.join("real.csv");
        std::fs::write(&real, "old").unwrap();
        let link = d.join("link.csv");
        std::os::unix::fs::symlink(&real, &link).unwrap();
        let mut out = Output::create(&link).unwrap();
        out.write_all(b"new").unwrap();
        out.commit().unwrap();
        assert!(std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink());
        assert_eq!(std::fs::read_to_string(&real).unwrap(), "new");
        assert!(matches!(
            Output::create(&d),
            Err(OutputError::IsDirectory(_))
        ));
    }

    #[test]
    fn a_planted_temporary_is_never_followed() {
        // A symlink where the temporary will be (issue 31: it redirected the write).
        let d = dir("planted");
        let victim = d.join("victim");
        std::fs::write(&victim, "keep").unwrap();
        let target = d.join("calib.toml");
        let temp = d.join(format!(".calib.toml.{}.partial", std::process::id()));
        std::os::unix::fs::symlink(&victim, &temp).unwrap();
        let mut out = Output::create(&target).unwrap();
        out.write_all(b"written").unwrap();
        out.commit().unwrap();
        assert_eq!(std::fs::read_to_string(&victim).unwrap(), "keep");
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "written");
    }

    #[test]
    fn a_dangling_relative_link_is_resolved_from_its_own_folder() {
        let d = dir("dangling");
        let link = d.join("out.csv");
        std::os::unix::fs::symlink("made.csv", &link).unwrap();
        let mut out = Output::create(&link).unwrap();
        out.write_all(b"x").unwrap();
        assert_eq!(out.commit().unwrap(), d.join("made.csv"));
        assert_eq!(std::fs::read_to_string(d.join("made.csv")).unwrap(), "x");
        assert!(
            !Path::new("made.csv").exists(),
            "nothing in the current directory"
        );
    }
}
