//! `tier2 replay`: a raw capture, or the raw channel of a tier2 recording, through the pipeline
//! again — with today's filter and calibration; with `--offline`, every sensor smoothed over
//! the whole recording ([`offline`]).

pub mod offline;

use std::path::Path;

use anyhow::{bail, Context, Result};

use tier2_outlets::Fanout;
use tier2_pipeline::config::SuitConfig;
use tier2_pipeline::source::Chunk;
use tier2_pipeline::{Pipeline, PipelineCounters};
use tier2_recording::reader::{self, Want};
use tier2_recording::writer::{Recorder, RecordingSummary};

use crate::cli::ReplayArgs;

/// Bytes per second of a 115200-baud 8N1 link: the pace assigned to a capture without times.
pub const LINK_BYTES_PER_S: f64 = 11_520.0;

/// Chunks of a raw capture file, timed as if they arrived over 115200 8N1.
pub fn raw_capture_chunks(bytes: &[u8]) -> Vec<Chunk> {
    bytes
        .chunks(256)
        .enumerate()
        .map(|(i, c)| Chunk {
            source: 0,
            t_host_ns: ((i * 256 + c.len()) as f64 / LINK_BYTES_PER_S * 1e9) as u64,
            bytes: c.to_vec(),
        })
        .collect()
}

/// The raw channel of a tier2 MCAP recording, in recorded order ([`tier2_recording::reader`]: a
/// damaged or cut-short file yields what its intact chunks hold). `path` names it in errors.
pub fn mcap_raw_chunks(path: &Path, bytes: &[u8], suit: Option<&str>) -> Result<Vec<Chunk>> {
    let rec = tier2_tools::progress::read_recording_bytes(
        path,
        bytes,
        Want {
            raw: true,
            suit: suit.map(str::to_string),
            ..Want::default()
        },
    )?;
    Ok(rec
        .raw
        .into_iter()
        .map(|c| Chunk {
            source: c.source,
            t_host_ns: c.t_ns,
            bytes: c.bytes,
        })
        .collect())
}

/// What a replay did.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplaySummary {
    /// Pipeline counters.
    pub counters: PipelineCounters,
    /// The new recording.
    pub recording: Option<RecordingSummary>,
}

/// Run a replay.
pub fn replay(args: &ReplayArgs) -> Result<ReplaySummary> {
    let mut config = match &args.config {
        Some(path) => SuitConfig::load(path)?,
        None => SuitConfig::default(),
    };
    if let Some(kind) = args.filter {
        config.filter = kind.with_defaults();
    }
    // `-`: a raw capture (or a recording) on stdin.
    let stdin = args.input.as_os_str() == "-";
    let bytes = if stdin {
        let mut b = Vec::new();
        std::io::Read::read_to_end(&mut std::io::stdin().lock(), &mut b)
            .context("cannot read stdin")?;
        b
    } else {
        std::fs::read(&args.input)
            .with_context(|| format!("cannot read {}", args.input.display()))?
    };
    let from_recording = bytes.starts_with(reader::container::MAGIC);
    let chunks = if from_recording {
        mcap_raw_chunks(&args.input, &bytes, args.suit.as_deref())?
    } else {
        raw_capture_chunks(&bytes)
    };
    if chunks.is_empty() {
        bail!("{} holds no bridge bytes to replay", args.input.display());
    }
    let sources = chunks.iter().map(|c| c.source + 1).max().unwrap_or(1);
    // A recording's times are Unix times already: keep them.
    let recorder = if from_recording {
        // It started when the replayed one's first bytes arrived.
        let started = chunks.iter().map(|c| c.t_host_ns).min().unwrap_or(0);
        Recorder::create_keeping_times(&args.out, started)?
    } else {
        Recorder::create(&args.out)?
    };
    let mut out = Fanout::recording(recorder);
    let pipeline = if args.offline {
        offline::replay_offline(config, sources, &chunks, &mut out)?
    } else {
        let mut pipeline = Pipeline::new(config, sources);
        for chunk in &chunks {
            pipeline.feed(chunk, &mut out)?;
        }
        pipeline
    };
    let counters = *pipeline.counters();
    pipeline.finish(&mut out)?;
    let recording = out.finish()?;
    Ok(ReplaySummary {
        counters,
        recording,
    })
}
