//! `tier2 run`: the live daemon. One reader thread per serial port feeds a bounded queue; the
//! pipeline drains it, records, and redraws the status line. SIGINT/SIGTERM (or `--duration`)
//! stop the readers, the queue is drained, the recording finished, and the exit is clean.
//!
//! Re-taking the N-pose without a restart (the garment slipped, or was put on again): the line
//! `npose` on stdin, SIGUSR1 (`systemctl kill -s USR1 tier2`), or a call of the live view's
//! service `npose` (`--live`, [`crate::live::service`]) makes the pipeline take the
//! last two seconds as an N-pose ([`Pipeline::retake_npose`]); the recording marks it on
//! `/body/calibration`, and a refusal (someone moved) is logged with the reason.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::RecvTimeoutError;
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::Result;
use tracing::info;

use crate::cli::RunArgs;
use crate::config::SuitConfig;
use crate::pipeline::{Pipeline, PipelineCounters};
use crate::record::{Recorder, RecordingSummary};
use crate::source::{self, SourceEvent};
use crate::status::StatusLine;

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
    let mut recorder = Recorder::with_rotation(&out, rotation)?;
    let live = crate::live::LiveServer::serve_recording(
        args.live.as_deref(),
        args.live_allow_remote,
        &mut recorder,
    )?;
    let npose_service = live.as_ref().map(crate::live::LiveServer::offer_npose);
    let zenoh = crate::network::publish::attach(&args.zenoh, &config, &mut recorder)?;
    info!(out = %recorder.path().display(), ports = args.ports.len(), "recording");
    let vmc = crate::network::vmc::open(args.vmc.as_deref(), &config.network)?;
    let mut pipeline = Pipeline::new(config, args.ports.len(), Some(recorder));
    if let Some(sink) = vmc {
        info!(target = %sink.target(), "sending VMC");
        pipeline.set_vmc(sink);
    }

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
    let mut status = StatusLine::new();
    let mut on_estimate = |_: &crate::tracker::Estimate| {};
    let requests = npose_requests()?;
    loop {
        let stop =
            shutdown.load(Ordering::Relaxed) || deadline.is_some_and(|d| Instant::now() >= d);
        if stop {
            break;
        }
        for source in requests.take() {
            let _logged = retake_npose(&mut pipeline, source);
        }
        answer_npose_calls(npose_service.as_ref(), &mut pipeline);
        match rx.recv_timeout(Duration::from_millis(100)) {
            Ok(SourceEvent::Data(chunk)) => pipeline.feed(&chunk, &mut on_estimate)?,
            Ok(SourceEvent::Ended { .. }) => {}
            Err(RecvTimeoutError::Timeout) => pipeline.tick_idle()?,
            Err(RecvTimeoutError::Disconnected) => break,
        }
        pipeline.source_bytes_dropped = readers
            .iter()
            .map(|r| r.counters.bytes_dropped.load(Ordering::Relaxed))
            .sum();
        status.maybe_show(&pipeline);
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
                pipeline.feed(&chunk, &mut on_estimate)?;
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
    status.finish();
    let counters = *pipeline.counters();
    if let Some(v) = pipeline.vmc_stats() {
        info!(?v, "VMC out");
    }
    let recording = pipeline.finish()?;
    crate::network::publish::finish(zenoh);
    drop(live);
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

/// Re-take the N-pose for `source`, logging what came of it.
pub fn retake_npose(pipeline: &mut Pipeline, source: &str) -> std::result::Result<String, String> {
    let result = pipeline.retake_npose(source);
    match &result {
        Ok(done) => info!(source, "{done}"),
        Err(why) => tracing::warn!(source, "N-pose not re-taken: {why}"),
    }
    result
}

/// Make the live view's `npose` calls made since the last look, and answer each.
pub fn answer_npose_calls(service: Option<&crate::live::NposeService>, pipeline: &mut Pipeline) {
    for call in service.into_iter().flat_map(|s| s.calls()) {
        call.answer(retake_npose(pipeline, NPOSE_LIVE_SOURCE));
    }
}

/// What `/body/calibration` names as the source of a re-take asked for in the live view.
pub const NPOSE_LIVE_SOURCE: &str = "live view";

/// Requests to re-take the N-pose: SIGUSR1, and `npose` lines on stdin.
pub struct NposeRequests {
    signal: Arc<AtomicBool>,
    stdin: Arc<AtomicBool>,
}

impl NposeRequests {
    /// The sources that asked since the last call.
    pub fn take(&self) -> Vec<&'static str> {
        let mut out = Vec::new();
        if self.signal.swap(false, Ordering::Relaxed) {
            out.push("SIGUSR1");
        }
        if self.stdin.swap(false, Ordering::Relaxed) {
            out.push("stdin");
        }
        out
    }
}

/// Listen for N-pose requests. The stdin reader is a detached thread that ends at end of
/// input (a service's stdin is /dev/null); other lines are answered with a warning.
pub fn npose_requests() -> Result<NposeRequests> {
    let signal = Arc::new(AtomicBool::new(false));
    signal_hook::flag::register(signal_hook::consts::SIGUSR1, signal.clone())?;
    let stdin = Arc::new(AtomicBool::new(false));
    let flag = stdin.clone();
    std::thread::Builder::new()
        .name("stdin commands".into())
        .spawn(move || {
            use std::io::BufRead;
            for line in std::io::stdin().lock().lines() {
                let Ok(line) = line else { break };
                match line.trim() {
                    "npose" | "n-pose" => flag.store(true, Ordering::Relaxed),
                    "" => {}
                    other => tracing::warn!(
                        "unknown command {:?} on stdin (known: npose)",
                        other.chars().take(40).collect::<String>()
                    ),
                }
            }
        })?;
    Ok(NposeRequests { signal, stdin })
}

/// MCAP files start with these magic bytes.
pub const MCAP_MAGIC: &[u8] = b"\x89MCAP0\r\n";

/// True when `path` starts like an MCAP file.
pub fn is_mcap(path: &Path) -> std::io::Result<bool> {
    use std::io::Read;
    let mut head = [0u8; 8];
    let mut f = std::fs::File::open(path)?;
    let n = f.read(&mut head)?;
    Ok(n == 8 && head == MCAP_MAGIC)
}
