//! `tier2 studio`: every suit publishing through Zenoh (or the named ones) into one MCAP
//! recording, topics `/<suit>/…`, and one live view (the Foxglove WebSocket of `--live`) with
//! the performers side by side.
//!
//! Zenoh's callbacks only copy each sample into a bounded queue (full: dropped and counted);
//! this thread records. Suits come and go as they like: a subscription on `etextile/*/**`
//! needs no suit to exist, liveliness tokens tell the studio who is there (logged, counted),
//! and each newcomer is asked for its configuration, which goes into the file as a metadata
//! record `tier2.suit.<suit>`.
//!
//! Times: every message is recorded at its acquisition time (the envelope's, the suit's wall
//! clock), as the suit records it locally; see docs/network.md for how suits' clocks line up.
//!
//! - [`performer`]: one suit's accounting (gaps, restarts, latency);
//! - [`stage`]: a suit's figure renamed and moved to its place.

pub mod performer;
pub mod stage;

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{sync_channel, RecvTimeoutError, SyncSender};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use serde::Serialize;
use serde_json::Value;
use zenoh::Wait;

use crate::cli::StudioArgs;
use performer::{Performer, PerformerSummary};
use tier2_outlets::live::LiveServer;
use tier2_outlets::zenoh::keys::{self, Envelope};
use tier2_outlets::zenoh::publish::session_config;
use tier2_outlets::Fanout;
use tier2_pipeline::Sink;
use tier2_recording::clock::unix_now_ns;
use tier2_recording::schemas;
use tier2_recording::writer::Recorder;

/// Samples that may wait for the recorder: two seconds of a dozen suits.
pub const QUEUE_CAPACITY: usize = 32_768;

/// How long a newcomer's configuration is waited for.
const CONFIG_TIMEOUT: Duration = Duration::from_secs(3);

/// What a studio run did.
#[derive(Debug, Clone, Serialize)]
pub struct StudioSummary {
    /// The recording.
    pub out: String,
    /// Wall seconds it ran.
    pub seconds: f64,
    /// Per suit, in order of first arrival.
    pub performers: Vec<PerformerSummary>,
    /// Samples dropped because the studio's queue was full (the studio behind).
    pub queue_dropped: u64,
    /// Samples refused: a key outside `etextile/<suit>/…`, no or a bad envelope, a schema the
    /// daemon does not know, a payload that is not JSON.
    pub rejected: u64,
    /// Recording thread's own time per recorded message (parse, place, write), µs.
    pub record_us_per_message: Option<f64>,
    /// Process CPU time (all threads: Zenoh's and the recorder's), s; Linux only.
    pub cpu_s: Option<f64>,
    /// Messages per recorded topic.
    pub messages: BTreeMap<String, u64>,
}

enum Event {
    Sample {
        key: String,
        payload: Vec<u8>,
        attachment: Option<Vec<u8>>,
        /// The Zenoh timestamp's time, Unix ns.
        sent_ns: Option<u64>,
        arrived_ns: u64,
    },
    Alive {
        suit: String,
        present: bool,
    },
    Config {
        suit: String,
        json: Vec<u8>,
    },
}

/// Run the studio until `shutdown` is set or `args.duration` passes.
pub fn studio(args: &StudioArgs, shutdown: Arc<AtomicBool>) -> Result<StudioSummary> {
    for s in &args.suits {
        keys::check_suit_name(s).map_err(|e| anyhow::anyhow!("--suit: {e}"))?;
    }
    for e in args.connect.iter().chain(&args.listen) {
        keys::check_endpoint(e).map_err(|e| anyhow::anyhow!("studio: {e}"))?;
    }
    if !(args.spacing.is_finite() && args.spacing >= 0.0) {
        anyhow::bail!(
            "--spacing {}: metres between performers, a finite number ≥ 0",
            args.spacing
        );
    }
    let mut recorder = Fanout::recording(Recorder::create_keeping_times(
        &args.out,
        tier2_recording::clock::unix_now_ns(),
    )?);
    let live = LiveServer::serve(args.live.as_deref(), args.live_allow_remote, &mut recorder)?;
    let config =
        session_config(&args.connect, &args.listen).map_err(|e| anyhow::anyhow!("zenoh: {e}"))?;
    let session = zenoh::open(config)
        .wait()
        .map_err(|e| anyhow::anyhow!("zenoh session: {e}"))?;
    let (tx, rx) = sync_channel::<Event>(QUEUE_CAPACITY);
    let dropped = Arc::new(AtomicU64::new(0));
    let patterns: Vec<String> = if args.suits.is_empty() {
        vec![format!("{}/*", keys::PREFIX)]
    } else {
        args.suits.iter().map(|s| keys::alive_key(s)).collect()
    };
    let mut subscribers = Vec::new();
    let mut watchers = Vec::new();
    for p in &patterns {
        let (t, d) = (tx.clone(), dropped.clone());
        let sub = session
            .declare_subscriber(format!("{p}/**"))
            .callback(move |sample| {
                let event = Event::Sample {
                    key: sample.key_expr().as_str().to_string(),
                    payload: sample.payload().to_bytes().into_owned(),
                    attachment: sample.attachment().map(|a| a.to_bytes().into_owned()),
                    sent_ns: sample.timestamp().and_then(|t| {
                        let d = t
                            .get_time()
                            .to_system_time()
                            .duration_since(std::time::UNIX_EPOCH);
                        d.ok().map(|d| d.as_nanos() as u64)
                    }),
                    arrived_ns: unix_now_ns(),
                };
                offer(&t, &d, event);
            })
            .wait()
            .map_err(|e| anyhow::anyhow!("zenoh subscriber on {p}/**: {e}"))?;
        subscribers.push(sub);
        let (t, d) = (tx.clone(), dropped.clone());
        let watch = session
            .liveliness()
            .declare_subscriber(p.clone())
            .history(true)
            .callback(move |sample| {
                let key = sample.key_expr().as_str();
                if let Some(suit) = key
                    .strip_prefix(keys::PREFIX)
                    .and_then(|k| k.strip_prefix('/'))
                {
                    let present = sample.kind() == zenoh::sample::SampleKind::Put;
                    offer(
                        &t,
                        &d,
                        Event::Alive {
                            suit: suit.to_string(),
                            present,
                        },
                    );
                }
            })
            .wait()
            .map_err(|e| anyhow::anyhow!("zenoh liveliness subscriber on {p}: {e}"))?;
        watchers.push(watch);
    }
    tracing::info!(zid = %session.zid(), patterns = ?patterns, out = %args.out.display(), "studio: recording every suit it sees");

    let start = Instant::now();
    let deadline = args
        .duration
        .map(|s| start + Duration::from_secs_f64(s.max(0.0)));
    let mut performers: BTreeMap<String, Performer> = BTreeMap::new();
    let mut rejected = 0u64;
    let mut record_time = Duration::ZERO;
    let mut recorded = 0u64;
    let mut last_t = 0u64;
    loop {
        if shutdown.load(Ordering::Relaxed) || deadline.is_some_and(|d| Instant::now() >= d) {
            break;
        }
        let event = match rx.recv_timeout(Duration::from_millis(100)) {
            Ok(e) => e,
            Err(RecvTimeoutError::Timeout) => {
                recorder.emit(tier2_pipeline::Event::Idle { t_ns: last_t })?;
                continue;
            }
            Err(RecvTimeoutError::Disconnected) => break,
        };
        let begun = Instant::now();
        match event {
            Event::Sample {
                key,
                payload,
                attachment,
                sent_ns,
                arrived_ns,
            } => {
                let Some(m) = Incoming::read(&key, &payload, attachment.as_deref()) else {
                    if rejected == 0 {
                        tracing::warn!(key, "studio: sample refused (counting further ones)");
                    }
                    rejected += 1;
                    continue;
                };
                let slot = performers.len();
                let p = performers
                    .entry(m.suit.to_string())
                    .or_insert_with(|| Performer::new(m.suit, slot));
                p.arrived(
                    m.envelope.run,
                    m.envelope.seq,
                    payload.len(),
                    sent_ns.map(|sent| {
                        let us = |a: u64, b: u64| (a as f64 - b as f64) * 1e-3;
                        (us(arrived_ns, sent), us(sent, m.envelope.acquired_ns))
                    }),
                );
                let offset = [p.slot as f64 * f64::from(args.spacing), 0.0, 0.0];
                let topic = format!("/{}/{}", m.suit, m.topic);
                let channel = recorder.channel(&topic, m.schema)?;
                let t = m.envelope.acquired_ns;
                last_t = last_t.max(t);
                // Only the figures are rewritten (renamed and moved onto the stage); every
                // other sample is recorded as the suit sent it, already checked to be JSON.
                if m.schema == schemas::SCENE_UPDATE || m.schema == schemas::FRAME_TRANSFORMS {
                    let Ok(mut json) = serde_json::from_slice::<Value>(&payload) else {
                        rejected += 1;
                        continue;
                    };
                    if m.schema == schemas::SCENE_UPDATE {
                        stage::place_scene(&mut json, m.suit, offset);
                    } else {
                        stage::place_transforms(&mut json, m.suit, offset);
                    }
                    recorder.write_to(channel, t, &json)?;
                } else {
                    recorder.write_json(channel, t, &payload)?;
                }
                recorded += 1;
                record_time += begun.elapsed();
            }
            Event::Alive { suit, present } => {
                let slot = performers.len();
                let p = performers
                    .entry(suit.clone())
                    .or_insert_with(|| Performer::new(&suit, slot));
                p.alive(present);
                tracing::info!(
                    suit,
                    present,
                    "studio: suit {}",
                    if present { "here" } else { "gone" }
                );
                if present {
                    ask_config(&session, &suit, &tx, &dropped);
                }
            }
            Event::Config { suit, json } => {
                if let Some(p) = performers.get_mut(&suit) {
                    p.configured();
                }
                let text = String::from_utf8_lossy(&json).into_owned();
                let mut metadata = BTreeMap::new();
                metadata.insert("config".to_string(), text);
                metadata.insert("received_unix_ns".to_string(), unix_now_ns().to_string());
                recorder.metadata(&format!("tier2.suit.{suit}"), &metadata)?;
            }
        }
    }
    drop(subscribers);
    drop(watchers);
    let _ = session.close().wait();
    let recording = recorder
        .finish()?
        .context("the studio's recording was not kept")?;
    drop(live);
    let mut performers: Vec<PerformerSummary> =
        performers.values().map(Performer::summary).collect();
    performers.sort_by_key(|p| p.slot);
    Ok(StudioSummary {
        out: args.out.display().to_string(),
        seconds: start.elapsed().as_secs_f64(),
        performers,
        queue_dropped: dropped.load(Ordering::Relaxed),
        rejected,
        record_us_per_message: (recorded > 0)
            .then(|| record_time.as_secs_f64() * 1e6 / recorded as f64),
        cpu_s: process_cpu_s(),
        messages: recording.messages,
    })
}

fn offer(tx: &SyncSender<Event>, dropped: &AtomicU64, event: Event) {
    if tx.try_send(event).is_err() && dropped.fetch_add(1, Ordering::Relaxed) == 0 {
        tracing::warn!("studio queue full: dropping samples (counted)");
    }
}

/// Ask `suit` for its configuration; the answer comes back as an event.
fn ask_config(
    session: &zenoh::Session,
    suit: &str,
    tx: &SyncSender<Event>,
    dropped: &Arc<AtomicU64>,
) {
    let (t, d, name) = (tx.clone(), dropped.clone(), suit.to_string());
    let asked = session
        .get(keys::config_key(suit))
        .timeout(CONFIG_TIMEOUT)
        .callback(move |reply| match reply.result() {
            Ok(sample) => offer(
                &t,
                &d,
                Event::Config {
                    suit: name.clone(),
                    json: sample.payload().to_bytes().into_owned(),
                },
            ),
            Err(e) => tracing::warn!(suit = %name, error = ?e, "configuration query failed"),
        })
        .wait();
    if let Err(e) = asked {
        tracing::warn!(suit, error = %e, "configuration query not sent");
    }
}

/// One sample, read: whose, which topic, what schema, when; its payload checked to be JSON.
struct Incoming<'a> {
    suit: &'a str,
    topic: &'a str,
    schema: &'static str,
    envelope: Envelope,
}

impl<'a> Incoming<'a> {
    fn read(key: &'a str, payload: &[u8], attachment: Option<&[u8]>) -> Option<Incoming<'a>> {
        let (suit, topic) = keys::split_key(key)?;
        let envelope: Envelope = serde_json::from_slice(attachment?).ok()?;
        let schema = schemas::ALL.into_iter().find(|s| *s == envelope.schema)?;
        // Checked without building it: most samples are recorded as they came.
        serde_json::from_slice::<serde::de::IgnoredAny>(payload).ok()?;
        Some(Incoming {
            suit,
            topic,
            schema,
            envelope,
        })
    }
}

/// User + system CPU time of this process, s (`/proc/self/stat`, clock ticks of 100 Hz).
fn process_cpu_s() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the command name (which may hold spaces) close with ')'.
    let rest = stat.rsplit_once(')')?.1;
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| fields.get(i)?.parse::<f64>().ok();
    // utime, stime are fields 14 and 15 of stat(5); here 11 and 12 (from the state field, 3).
    Some((ticks(11)? + ticks(12)?) / 100.0)
}

/// `tier2 studio` on the command line: run, then print the summary.
pub fn studio_command(args: &StudioArgs, shutdown: Arc<AtomicBool>) -> Result<()> {
    let s = studio(args, shutdown)?;
    if args.json {
        crate::print::outln!("{}", serde_json::to_string(&s).context("summary as JSON")?)?;
        return Ok(());
    }
    for p in &s.performers {
        crate::print::outln!(
            "{:<16} {:>8} messages  {:>6} missed  {} restarts  network p50 {} µs p99 {} µs",
            p.suit,
            p.messages,
            p.missed,
            p.restarts,
            p.network_p50_us.map_or("-".into(), |v| format!("{v:.0}")),
            p.network_p99_us.map_or("-".into(), |v| format!("{v:.0}"))
        )?;
    }
    crate::print::outln!(
        "{} into {} ({} dropped by the studio, {} refused)",
        s.messages.values().sum::<u64>(),
        s.out,
        s.queue_dropped,
        s.rejected
    )?;
    Ok(())
}
