//! A pseudo-terminal pair: the test writes bridge bytes into the master, the daemon opens the
//! slave's path as its serial port — the real serial path, no mocks.

use std::fs::File;
use std::io::Write;
use std::os::fd::{FromRawFd, OwnedFd};
use std::path::PathBuf;
use std::time::{Duration, Instant};

use tier2_pipeline::source::Chunk;

/// An open pty pair. Dropping it closes both ends (the daemon then sees its port vanish).
pub struct Pty {
    /// The master side, written by the test.
    pub master: File,
    /// The slave side, kept open so the line stays configured until the daemon opens it.
    _slave: OwnedFd,
    /// The slave's device path (`/dev/pts/N`).
    pub path: PathBuf,
}

impl Pty {
    /// Open a pair with the slave in raw mode (no echo, no line editing, 8-bit clean).
    pub fn open() -> std::io::Result<Pty> {
        let mut master: libc::c_int = -1;
        let mut slave: libc::c_int = -1;
        let mut name = [0 as libc::c_char; 128];
        // SAFETY: openpty writes two fds and a NUL-terminated name into the buffers given;
        // the name buffer is larger than any pts path.
        #[allow(unsafe_code)]
        let rc = unsafe {
            libc::openpty(
                &mut master,
                &mut slave,
                name.as_mut_ptr(),
                std::ptr::null(),
                std::ptr::null(),
            )
        };
        if rc != 0 {
            return Err(std::io::Error::last_os_error());
        }
        // SAFETY: both fds were just returned by openpty and are owned by nobody else.
        #[allow(unsafe_code)]
        let (master, slave) = unsafe { (File::from_raw_fd(master), OwnedFd::from_raw_fd(slave)) };
        // SAFETY: `name` was NUL-terminated by openpty.
        #[allow(unsafe_code)]
        let path = unsafe { std::ffi::CStr::from_ptr(name.as_ptr()) }
            .to_string_lossy()
            .into_owned();
        {
            use std::os::fd::AsRawFd;
            // SAFETY: termios is plain data; tcgetattr fills it for a valid tty fd.
            #[allow(unsafe_code)]
            unsafe {
                let mut t: libc::termios = std::mem::zeroed();
                if libc::tcgetattr(slave.as_raw_fd(), &mut t) == 0 {
                    libc::cfmakeraw(&mut t);
                    libc::tcsetattr(slave.as_raw_fd(), libc::TCSANOW, &t);
                }
            }
        }
        Ok(Pty {
            master,
            _slave: slave,
            path: PathBuf::from(path),
        })
    }

    /// Write `reads` into the master at their recorded pace (times relative to the first),
    /// starting now. Returns bytes written.
    pub fn play(&mut self, reads: &[Chunk]) -> std::io::Result<usize> {
        let start = Instant::now();
        let t0 = reads.first().map_or(0, |c| c.t_host_ns);
        let mut n = 0;
        for c in reads {
            let due = Duration::from_nanos(c.t_host_ns - t0);
            if let Some(wait) = due.checked_sub(start.elapsed()) {
                std::thread::sleep(wait);
            }
            self.master.write_all(&c.bytes)?;
            n += c.bytes.len();
        }
        self.master.flush()?;
        Ok(n)
    }
}
