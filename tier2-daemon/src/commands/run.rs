//! `tier2 run`: the live daemon. One reader thread per serial port feeds a bounded queue; the
//! pipeline drains it into the fan-out: the recording, the status line and any peers. SIGINT/SIGTERM (or `--duration`)
//! stop the readers, the queue is drained, the recording finished, and the exit is clean.
//!
//! Re-taking the N-pose without a restart (the garment slipped, or was put on again): the line
//! `npose` on stdin, SIGUSR1 (`systemctl kill -s USR1 tier2`), or a call of the live view's
//! service `npose` (`--live`) queue the same request ([`tier2_pipeline::control`]); the loop
//! serves it between chunks ([`Pipeline::retake_npose`]), the recording marks it on
//! `/body/calibration` with who asked, and a refusal (someone moved) is logged with the reason.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::RecvTimeoutError;
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::Result;
use tracing::info;

use tier2_outlets::status::StatusLine;
use tier2_outlets::Fanout;
use tier2_pipeline::config::SuitConfig;
use tier2_pipeline::control::ControlQueue;
use tier2_pipeline::source::{self, SourceEvent};
use tier2_pipeline::{Pipeline, PipelineCounters};
use tier2_recording::writer::{Recorder, RecordingSummary};

use crate::cli::RunArgs;
use crate::commands::peers;

/// What a finished run did.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSummary {
    /// Pipeline counters.
    pub counters: PipelineCounters,
    /// The recording's contents.
    pub recording: Option<RecordingSummary>,
    /// Bytes dropped because the queue was full.
    pub bytes_dropped: u64,
    /// Port (re)opens, per port.
    pub opens: Vec<u64>,
}

/// Longest the queue is drained for at shutdown; what is still queued then is dropped (and
/// logged).
pub const SHUTDOWN_DRAIN: Duration = Duration::from_millis(500);

/// Run the live daemon until `shutdown` is set or `args.duration` passes.
pub fn run(args: &RunArgs, shutdown: Arc<AtomicBool>) -> Result<RunSummary> {
    let config = match &args.config {
        Some(path) => SuitConfig::load(path)?,
        None => SuitConfig::default(),
    };
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| config.recording.out.clone());
    let mut rotation = config.recording.rotation;
    if let Some(mib) = args.rotate_mib {
        if !(mib.is_finite() && mib >= 1.0) {
            anyhow::bail!("--rotate-mib {mib}: a file must be allowed at least 1 MiB");
        }
        rotation.max_bytes = Some((mib * 1024.0 * 1024.0) as u64);
    }
    if let Some(min) = args.rotate_minutes {
        if !(min.is_finite() && min >= 1.0 / 60.0) {
            anyhow::bail!("--rotate-minutes {min}: a file must span at least one second");
        }
        rotation.max_duration_ns = Some((min * 60e9) as u64);
    }
    let recorder = Recorder::with_rotation(&out, rotation)?;
    info!(out = %recorder.path().display(), ports = args.ports.len(), "recording");
    let mut fanout = Fanout::recording(recorder);
    fanout.add(Box::new(StatusLine::new()));
    let controls = ControlQueue::new();
    let peers = peers::attach(
        &mut fanout,
        &config,
        peers::PeerArgs {
            live: args.live.as_deref(),
            live_allow_remote: args.live_allow_remote,
            vmc: args.vmc.as_deref(),
            zenoh: &args.zenoh,
        },
        &controls,
    )?;
    crate::commands::requests::listen(controls.controls())?;
    let mut pipeline = Pipeline::new(config, args.ports.len());

    let epoch = Instant::now();
    let (tx, rx) = source::queue();
    let reader_stop = Arc::new(AtomicBool::new(false));
    let readers: Vec<_> = args
        .ports
        .iter()
        .enumerate()
        .map(|(i, path)| {
            source::spawn_serial(
                path.clone(),
                args.baud,
                i,
                tx.clone(),
                epoch,
                reader_stop.clone(),
            )
        })
        .collect();
    drop(tx);

    let deadline = args
        .duration
        .map(|s| epoch + Duration::from_secs_f64(s.max(0.0)));
    loop {
        let stop =
            shutdown.load(Ordering::Relaxed) || deadline.is_some_and(|d| Instant::now() >= d);
        if stop {
            break;
        }
        controls.serve(&mut pipeline, &mut fanout);
        match rx.recv_timeout(Duration::from_millis(100)) {
            Ok(SourceEvent::Data(chunk)) => pipeline.feed(&chunk, &mut fanout)?,
            Ok(SourceEvent::Ended { .. }) => {}
            Err(RecvTimeoutError::Timeout) => pipeline.tick_idle(&mut fanout)?,
            Err(RecvTimeoutError::Disconnected) => break,
        }
        pipeline.source_bytes_dropped = readers
            .iter()
            .map(|r| r.counters.bytes_dropped.load(Ordering::Relaxed))
            .sum();
    }

    // Drain: stop the readers, take what they had queued, then close the file.
    reader_stop.store(true, Ordering::Relaxed);
    let opens: Vec<u64> = readers
        .iter()
        .map(|r| r.counters.opens.load(Ordering::Relaxed))
        .collect();
    let dropped: u64 = readers
        .iter()
        .map(|r| r.counters.bytes_dropped.load(Ordering::Relaxed))
        .sum();
    for r in readers {
        r.join();
    }
    // Bounded: a queue filled by a flood holds seconds of work, and a stop must finish well
    // inside systemd's stop timeout (issue 15: exit within 2 s under a flood).
    let drain_until = Instant::now() + SHUTDOWN_DRAIN;
    let (mut unprocessed, mut unprocessed_bytes) = (0u64, 0usize);
    while let Ok(event) = rx.try_recv() {
        if let SourceEvent::Data(chunk) = event {
            if Instant::now() < drain_until {
                pipeline.feed(&chunk, &mut fanout)?;
            } else {
                unprocessed += 1;
                unprocessed_bytes += chunk.bytes.len();
            }
        }
    }
    if unprocessed > 0 {
        tracing::warn!(
            reads = unprocessed,
            bytes = unprocessed_bytes,
            "shutdown: queued reads not processed (the drain is bounded to {SHUTDOWN_DRAIN:?})"
        );
    }
    let counters = *pipeline.counters();
    pipeline.finish(&mut fanout)?;
    let recording = fanout.finish()?;
    peers.finish();
    info!(
        packets = counters.packets,
        estimates = counters.estimates,
        out = %out.display(),
        "recording finished"
    );
    Ok(RunSummary {
        counters,
        recording,
        bytes_dropped: dropped,
        opens,
    })
}
