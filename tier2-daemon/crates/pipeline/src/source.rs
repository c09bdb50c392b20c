//! Where live bridge bytes come from: serial ports. (Capture files and stdin are read whole by
//! `replay` and `decode`; the simulated garment feeds the pipeline directly.)
//!
//! Every live source gets its own reader thread that hands chunks to the pipeline through a
//! bounded queue and never waits on it: when the queue is full the chunk is dropped and counted
//! (the pipeline reports it), so a slow sink can never stall a serial port into overrunning.
//! A serial port that fails is reopened every second until it returns.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use tracing::{info, warn};

/// Chunks a reader may have queued before it starts dropping.
pub const QUEUE_DEPTH: usize = 256;

/// Bytes from one source, stamped with the host time of their arrival.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Chunk {
    /// Index of the source in the order given.
    pub source: usize,
    /// Host time the read returned, ns since the pipeline's epoch.
    pub t_host_ns: u64,
    /// The bytes.
    pub bytes: Vec<u8>,
}

/// What a reader thread tells the pipeline.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SourceEvent {
    /// Bytes arrived.
    Data(Chunk),
    /// The source ended for good (end of file, or shutdown).
    Ended {
        /// Index of the source.
        source: usize,
    },
}

/// Counters a reader shares with the pipeline.
#[derive(Debug, Default)]
pub struct SourceCounters {
    /// Bytes read from the source.
    pub bytes_read: AtomicU64,
    /// Bytes dropped because the queue was full.
    pub bytes_dropped: AtomicU64,
    /// Chunks dropped because the queue was full.
    pub chunks_dropped: AtomicU64,
    /// Times the source was (re)opened.
    pub opens: AtomicU64,
    /// Times the source failed and was scheduled for reopening.
    pub failures: AtomicU64,
}

/// A running reader thread.
pub struct Reader {
    /// Human-readable name (the path, `stdin`, …).
    pub name: String,
    /// Its counters.
    pub counters: Arc<SourceCounters>,
    handle: Option<JoinHandle<()>>,
}

impl Reader {
    /// Wait for the thread to end (it ends at end of input or once shutdown is set).
    pub fn join(mut self) {
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

/// Sends chunks to the pipeline without ever waiting on it.
struct Outlet {
    tx: SyncSender<SourceEvent>,
    counters: Arc<SourceCounters>,
    epoch: Instant,
    source: usize,
}

impl Outlet {
    /// Hand a chunk to the pipeline; false once the pipeline has gone.
    fn send(&self, bytes: &[u8]) -> bool {
        let n = bytes.len() as u64;
        self.counters.bytes_read.fetch_add(n, Ordering::Relaxed);
        let chunk = SourceEvent::Data(Chunk {
            source: self.source,
            t_host_ns: self.epoch.elapsed().as_nanos() as u64,
            bytes: bytes.to_vec(),
        });
        match self.tx.try_send(chunk) {
            Ok(()) => true,
            Err(TrySendError::Full(_)) => {
                self.counters.bytes_dropped.fetch_add(n, Ordering::Relaxed);
                self.counters.chunks_dropped.fetch_add(1, Ordering::Relaxed);
                true
            }
            Err(TrySendError::Disconnected(_)) => false,
        }
    }

    /// Say the source has ended, without waiting: at shutdown the pipeline may have stopped
    /// draining a full queue, and a blocking send would hang the join of this thread forever
    /// (issue 15). A lost `Ended` is harmless: the queue disconnects when the thread ends.
    fn ended(&self) {
        let _ = self.tx.try_send(SourceEvent::Ended {
            source: self.source,
        });
    }
}

/// The queue every reader feeds and the pipeline drains.
pub fn queue() -> (SyncSender<SourceEvent>, Receiver<SourceEvent>) {
    std::sync::mpsc::sync_channel(QUEUE_DEPTH)
}

/// How often a lost serial port is retried.
pub const REOPEN_INTERVAL: Duration = Duration::from_secs(1);

/// Start a reader on a serial port (8N1). It reopens the port every [`REOPEN_INTERVAL`] while
/// it is missing or after it fails, warning each time, until shutdown.
pub fn spawn_serial(
    path: PathBuf,
    baud: u32,
    source: usize,
    tx: SyncSender<SourceEvent>,
    epoch: Instant,
    shutdown: Arc<AtomicBool>,
) -> Reader {
    let counters = Arc::new(SourceCounters::default());
    let outlet = Outlet {
        tx,
        counters: counters.clone(),
        epoch,
        source,
    };
    let name = path.display().to_string();
    let port_name = name.clone();
    let handle = std::thread::Builder::new()
        .name(format!("serial {name}"))
        .spawn(move || {
            serial_loop(&port_name, baud, &outlet, &shutdown);
            outlet.ended();
        })
        .ok();
    Reader {
        name,
        counters,
        handle,
    }
}

fn serial_loop(path: &str, baud: u32, outlet: &Outlet, shutdown: &AtomicBool) {
    let mut buf = vec![0u8; 4096];
    let mut attempt: u64 = 0;
    while !shutdown.load(Ordering::Relaxed) {
        let opened = serialport::new(path, baud)
            .data_bits(serialport::DataBits::Eight)
            .parity(serialport::Parity::None)
            .stop_bits(serialport::StopBits::One)
            .flow_control(serialport::FlowControl::None)
            .timeout(Duration::from_millis(100))
            .open();
        let mut port = match opened {
            Ok(p) => p,
            Err(e) => {
                attempt += 1;
                warn!(port = %path, attempt, error = %e, "serial port unavailable, retrying in 1 s");
                sleep_unless_shutdown(REOPEN_INTERVAL, shutdown);
                continue;
            }
        };
        outlet.counters.opens.fetch_add(1, Ordering::Relaxed);
        info!(port = %path, baud, "serial port open");
        attempt = 0;
        loop {
            if shutdown.load(Ordering::Relaxed) {
                return;
            }
            match port.read(&mut buf) {
                Ok(0) => {
                    // A pty whose other end closed reads 0: treat as lost.
                    warn!(port = %path, "serial port closed, reopening");
                    break;
                }
                Ok(n) => {
                    if !outlet.send(&buf[..n]) {
                        return;
                    }
                }
                Err(e) if e.kind() == std::io::ErrorKind::TimedOut => continue,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => {
                    warn!(port = %path, error = %e, "serial port lost, reopening");
                    break;
                }
            }
        }
        outlet.counters.failures.fetch_add(1, Ordering::Relaxed);
        drop(port);
        sleep_unless_shutdown(REOPEN_INTERVAL, shutdown);
    }
}

fn sleep_unless_shutdown(total: Duration, shutdown: &AtomicBool) {
    let step = Duration::from_millis(50);
    let start = Instant::now();
    while start.elapsed() < total && !shutdown.load(Ordering::Relaxed) {
        std::thread::sleep(step);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_reader_ends_at_shutdown_even_when_the_queue_is_full() {
        let (tx, rx) = queue();
        while tx.try_send(SourceEvent::Ended { source: 9 }).is_ok() {}
        let shutdown = Arc::new(AtomicBool::new(true));
        let reader = spawn_serial(
            PathBuf::from("/nonexistent/tier2-test-port"),
            115_200,
            0,
            tx,
            Instant::now(),
            shutdown,
        );
        let (done_tx, done_rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            reader.join();
            let _ = done_tx.send(());
        });
        let joined = done_rx.recv_timeout(Duration::from_secs(2));
        drop(rx);
        assert!(joined.is_ok(), "the reader thread hung on a full queue");
    }
}
