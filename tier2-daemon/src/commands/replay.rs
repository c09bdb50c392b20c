//! `tier2 replay`: a raw capture, or the raw channel of a tier2 recording, through the pipeline
//! again — with today's filter and calibration.

use anyhow::{bail, Context, Result};

use crate::cli::ReplayArgs;
use crate::commands::run::MCAP_MAGIC;
use crate::config::{FilterChoice, SuitConfig};
use crate::messages::unbase64;
use crate::pipeline::{Pipeline, PipelineCounters};
use crate::record::{topics, Recorder, RecordingSummary};
use crate::source::Chunk;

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

/// The raw channel of a tier2 MCAP recording, in recorded order. A file cut short (a daemon
/// killed mid-recording) yields what its complete chunks hold.
pub fn mcap_raw_chunks(bytes: &[u8]) -> Result<Vec<Chunk>> {
    #[derive(serde::Deserialize)]
    struct Raw {
        source: usize,
        data: String,
    }
    let mut out = Vec::new();
    let options = enumset_options();
    for item in
        mcap::MessageStream::new_with_options(bytes, options).context("not a readable MCAP file")?
    {
        let msg = match item {
            Ok(m) => m,
            // A truncated tail: everything before it is good.
            Err(e) => {
                tracing::warn!(error = %e, "recording ends in a damaged record; replaying what precedes it");
                break;
            }
        };
        if msg.channel.topic != topics::RAW {
            continue;
        }
        let raw: Raw = serde_json::from_slice(&msg.data)
            .with_context(|| format!("raw message {} is not an etextile.RawChunk", msg.sequence))?;
        let data = unbase64(&raw.data)
            .with_context(|| format!("raw message {} has invalid base64 data", msg.sequence))?;
        out.push(Chunk {
            source: raw.source,
            t_host_ns: msg.log_time,
            bytes: data,
        });
    }
    Ok(out)
}

fn enumset_options() -> enumset::EnumSet<mcap::read::Options> {
    mcap::read::Options::IgnoreEndMagic.into()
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
    if let Some(name) = &args.filter {
        config.filter = FilterChoice::by_name(name).with_context(|| {
            format!(
                "unknown filter {name:?}; expected one of {}",
                FilterChoice::NAMES.join(", ")
            )
        })?;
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
    let recording = bytes.starts_with(MCAP_MAGIC);
    let chunks = if recording {
        mcap_raw_chunks(&bytes).with_context(|| format!("in {}", args.input.display()))?
    } else {
        raw_capture_chunks(&bytes)
    };
    if chunks.is_empty() {
        bail!("{} holds no bridge bytes to replay", args.input.display());
    }
    let sources = chunks.iter().map(|c| c.source + 1).max().unwrap_or(1);
    // A recording's times are Unix times already: keep them.
    let recorder = if recording {
        Recorder::create_keeping_times(&args.out)?
    } else {
        Recorder::create(&args.out)?
    };
    let mut pipeline = Pipeline::new(config, sources, Some(recorder));
    for chunk in &chunks {
        pipeline.feed(chunk, &mut |_| {})?;
    }
    let counters = *pipeline.counters();
    let recording = pipeline.finish()?;
    Ok(ReplaySummary {
        counters,
        recording,
    })
}
