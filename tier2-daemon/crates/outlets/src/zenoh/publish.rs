//! Publishing a suit through Zenoh: everything the suit records, as it records it.
//!
//! The publisher is a peer of the recording in the fan-out ([`crate::Fanout`]), so what goes
//! out is exactly what is written locally — per-sensor packets and orientations, the body (scene and frames), diagnostics,
//! and whatever topics the pipeline adds later (joint angles) — each message's JSON as the
//! payload and an [`Envelope`] (schema, acquisition time, sequence number) as the attachment.
//!
//! Never in the recording's way: the tap only copies the message into a bounded queue
//! ([`QUEUE_CAPACITY`]); when the queue is full (the network is slower than the suit, or gone)
//! the message is dropped and counted, never waited for. One worker thread owns the Zenoh
//! session: it opens it (so a slow or failing open costs the pipeline nothing), declares the
//! suit's liveliness token and its configuration queryable, and puts each message with
//! congestion control `Drop`.

use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender, TrySendError};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use serde::Serialize;
use zenoh::Wait;

use super::describe::SuitDescription;
use super::keys::{self, Envelope};
use tier2_pipeline::config::NetworkOptions;
use tier2_pipeline::SinkError;

use crate::outlet::{Channel, Outlet, Stamped};

/// Messages that may wait for the network: about a second and a half of a nine-sensor suit at
/// 60 Hz with packets, orientations, body and raw chunks (~1300 messages/s).
pub const QUEUE_CAPACITY: usize = 2048;

/// How long the end of a run waits for the queue to drain to the network.
pub const DRAIN_TIMEOUT: Duration = Duration::from_secs(2);

/// Errors starting the publisher (publishing itself never fails; see [`PublishStats`]).
#[derive(Debug, thiserror::Error)]
pub enum PublishError {
    /// A bad name or endpoint (from a flag; the configuration file checks its own).
    #[error("zenoh: {0}")]
    Options(String),
    /// Zenoh refused the configuration.
    #[error("zenoh configuration: {0}")]
    Config(String),
    /// The worker thread could not start.
    #[error("zenoh: cannot start the publisher thread: {0}")]
    Thread(#[from] std::io::Error),
}

/// Where and as whom a suit publishes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ZenohOptions {
    /// Suit name: the key prefix `etextile/<suit>`.
    pub suit: String,
    /// Endpoints to connect to; empty: find peers by multicast scouting.
    pub connect: Vec<String>,
    /// Endpoints to listen on; empty: Zenoh's default.
    pub listen: Vec<String>,
}

impl ZenohOptions {
    /// From the flags (`--zenoh NAME`, `--zenoh-connect`, `--zenoh-listen`), which win, else
    /// the configuration's `[network]`; `None` when neither names the suit.
    pub fn resolve(
        name: Option<&str>,
        connect: &[String],
        listen: &[String],
        network: &NetworkOptions,
    ) -> Result<Option<ZenohOptions>, PublishError> {
        let Some(suit) = name.or(network.zenoh.as_deref()) else {
            return Ok(None);
        };
        keys::check_suit_name(suit).map_err(PublishError::Options)?;
        let pick = |flag: &[String], config: &[String]| {
            if flag.is_empty() {
                config.to_vec()
            } else {
                flag.to_vec()
            }
        };
        let options = ZenohOptions {
            suit: suit.to_string(),
            connect: pick(connect, &network.zenoh_connect),
            listen: pick(listen, &network.zenoh_listen),
        };
        for e in options.connect.iter().chain(&options.listen) {
            keys::check_endpoint(e).map_err(PublishError::Options)?;
        }
        Ok(Some(options))
    }
}

/// A peer-mode Zenoh configuration: connect to and listen on the given endpoints; multicast
/// scouting only when no endpoint is named (a LAN without infrastructure; named endpoints are
/// a topology chosen by hand). Timestamping is on: the session keeps a hybrid logical clock.
pub fn session_config(connect: &[String], listen: &[String]) -> Result<zenoh::Config, String> {
    let mut c = zenoh::Config::default();
    let mut set = |key: &str, value: String| {
        c.insert_json5(key, &value)
            .map_err(|e| format!("{key} = {value}: {e}"))
    };
    set("mode", "\"peer\"".into())?;
    set("timestamping/enabled", "true".into())?;
    if !connect.is_empty() {
        set("connect/endpoints", json_list(connect))?;
    }
    if !listen.is_empty() {
        set("listen/endpoints", json_list(listen))?;
    }
    if !(connect.is_empty() && listen.is_empty()) {
        set("scouting/multicast/enabled", "false".into())?;
    }
    Ok(c)
}

fn json_list(items: &[String]) -> String {
    serde_json::to_string(items).unwrap_or_else(|_| "[]".into())
}

/// What the publisher did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, schemars::JsonSchema)]
pub struct PublishStats {
    /// Messages the recorder offered.
    pub offered: u64,
    /// Messages handed to Zenoh.
    pub sent: u64,
    /// Messages dropped because the queue was full (the network behind or gone).
    pub dropped_queue_full: u64,
    /// Messages Zenoh refused, or left in the queue at the end.
    pub send_errors: u64,
}

#[derive(Debug, Default)]
struct Counters {
    offered: AtomicU64,
    sent: AtomicU64,
    dropped: AtomicU64,
    errors: AtomicU64,
}

/// One message on its way out.
#[derive(Debug, Clone)]
pub struct Outgoing {
    /// Its key, `etextile/<suit>/<topic>`.
    pub key: Arc<str>,
    /// The attachment.
    pub envelope: Envelope,
    /// The recorded JSON.
    pub payload: Vec<u8>,
}

/// Where the worker puts messages: the Zenoh session, or a test's stand-in.
pub trait Network: Send + 'static {
    /// Send one message; an error is counted.
    fn put(&mut self, message: &Outgoing) -> Result<(), String>;
}

/// The publisher of one suit.
pub struct SuitPublisher {
    tx: Option<SyncSender<Outgoing>>,
    counters: Arc<Counters>,
    suit: String,
    run: u64,
    worker: Option<JoinHandle<()>>,
}

impl SuitPublisher {
    /// Start publishing as `options` say; the session opens on the worker thread.
    pub fn start(
        options: &ZenohOptions,
        description: &SuitDescription,
    ) -> Result<SuitPublisher, PublishError> {
        let config =
            session_config(&options.connect, &options.listen).map_err(PublishError::Config)?;
        let suit = options.suit.clone();
        let answer = description.to_json();
        SuitPublisher::with_network(&options.suit, QUEUE_CAPACITY, move || {
            ZenohOutlet::open(config, &suit, answer)
        })
    }

    /// A publisher whose worker sends through the outlet `open` makes (on the worker thread).
    pub fn with_network<O: Network, F>(
        suit: &str,
        capacity: usize,
        open: F,
    ) -> Result<SuitPublisher, PublishError>
    where
        F: FnOnce() -> Result<O, String> + Send + 'static,
    {
        let (tx, rx) = sync_channel(capacity);
        let counters = Arc::new(Counters::default());
        let c = counters.clone();
        let name = suit.to_string();
        let worker = std::thread::Builder::new()
            .name("zenoh publish".into())
            .spawn(move || work(open, rx, &c, &name))?;
        Ok(SuitPublisher {
            tx: Some(tx),
            counters,
            suit: suit.to_string(),
            run: tier2_recording::clock::unix_now_ns(),
            worker: Some(worker),
        })
    }

    /// The suit's name.
    pub fn suit(&self) -> &str {
        &self.suit
    }

    /// Its peer for the fan-out: every channel recorded is published under the suit's keys.
    pub fn outlet(&self) -> Box<dyn Outlet> {
        Box::new(PublishTap {
            tx: self.tx.clone(),
            counters: self.counters.clone(),
            suit: self.suit.clone(),
            channels: Vec::new(),
            run: self.run,
            seq: 0,
        })
    }

    /// What it has done so far.
    pub fn stats(&self) -> PublishStats {
        let c = &self.counters;
        PublishStats {
            offered: c.offered.load(Ordering::Relaxed),
            sent: c.sent.load(Ordering::Relaxed),
            dropped_queue_full: c.dropped.load(Ordering::Relaxed),
            send_errors: c.errors.load(Ordering::Relaxed),
        }
    }

    /// Stop: let the worker send what is queued for up to `timeout` (once every tap is gone,
    /// i.e. the recorder is finished), then close the session.
    pub fn finish(mut self, timeout: Duration) -> PublishStats {
        self.tx = None;
        let deadline = Instant::now() + timeout;
        if let Some(w) = self.worker.take() {
            while !w.is_finished() && Instant::now() < deadline {
                std::thread::sleep(Duration::from_millis(5));
            }
            if w.is_finished() {
                let _ = w.join();
            }
            // Else the worker is stuck in the network: leave it; the process is ending.
        }
        self.stats()
    }
}

fn work<O: Network, F: FnOnce() -> Result<O, String>>(
    open: F,
    rx: Receiver<Outgoing>,
    counters: &Counters,
    suit: &str,
) {
    let mut outlet = match open() {
        Ok(o) => o,
        Err(e) => {
            tracing::error!(suit, error = %e, "zenoh session did not open: nothing is published");
            // Keep draining so the queue never fills against a closed door; count it all.
            for _ in rx {
                counters.errors.fetch_add(1, Ordering::Relaxed);
            }
            return;
        }
    };
    for message in rx {
        match outlet.put(&message) {
            Ok(()) => {
                counters.sent.fetch_add(1, Ordering::Relaxed);
            }
            Err(e) => {
                if counters.errors.fetch_add(1, Ordering::Relaxed) == 0 {
                    tracing::warn!(suit, error = %e, "zenoh put failed (counting further failures)");
                }
            }
        }
    }
}

struct PublishTap {
    tx: Option<SyncSender<Outgoing>>,
    counters: Arc<Counters>,
    suit: String,
    /// Per recorder channel: its key and schema.
    channels: Vec<Option<(Arc<str>, String)>>,
    run: u64,
    seq: u64,
}

impl Outlet for PublishTap {
    fn advertise(
        &mut self,
        channel: Channel,
        topic: &str,
        schema_name: &'static str,
        _schema: &str,
    ) -> Result<(), SinkError> {
        let i = channel.index();
        if self.channels.len() <= i {
            self.channels.resize(i + 1, None);
        }
        self.channels[i] = Some((
            Arc::from(keys::data_key(&self.suit, topic)),
            schema_name.to_string(),
        ));
        Ok(())
    }

    fn publish(&mut self, channel: Channel, m: &Stamped<'_>) -> Result<(), SinkError> {
        let (acquired_ns, json) = (m.publish_ns, m.json);
        let Some(Some((key, schema))) = self.channels.get(channel.index()) else {
            return Ok(());
        };
        let Some(tx) = &self.tx else { return Ok(()) };
        let seq = self.seq;
        self.seq += 1;
        self.counters.offered.fetch_add(1, Ordering::Relaxed);
        let message = Outgoing {
            key: key.clone(),
            envelope: Envelope {
                schema: schema.clone(),
                acquired_ns,
                run: self.run,
                seq,
            },
            payload: json.to_vec(),
        };
        match tx.try_send(message) {
            Ok(()) => {}
            Err(TrySendError::Full(_)) => {
                if self.counters.dropped.fetch_add(1, Ordering::Relaxed) == 0 {
                    tracing::warn!(suit = %self.suit, "zenoh queue full: dropping (counted) while the network is behind");
                }
            }
            Err(TrySendError::Disconnected(_)) => {
                self.counters.errors.fetch_add(1, Ordering::Relaxed);
            }
        }
        Ok(())
    }
}

/// The Zenoh session of a suit, with its token and queryable (kept alive while it is).
struct ZenohOutlet {
    session: zenoh::Session,
    publishers: HashMap<Arc<str>, zenoh::pubsub::Publisher<'static>>,
    _alive: zenoh::liveliness::LivelinessToken,
    _config: zenoh::query::Queryable<()>,
}

impl ZenohOutlet {
    fn open(config: zenoh::Config, suit: &str, answer: Vec<u8>) -> Result<ZenohOutlet, String> {
        let session = zenoh::open(config).wait().map_err(|e| e.to_string())?;
        let key = keys::config_key(suit);
        let config = session
            .declare_queryable(key.clone())
            .callback(move |query| {
                if let Err(e) = query.reply(key.clone(), answer.clone()).wait() {
                    tracing::debug!(error = %e, "configuration query not answered");
                }
            })
            .wait()
            .map_err(|e| e.to_string())?;
        let alive = session
            .liveliness()
            .declare_token(keys::alive_key(suit))
            .wait()
            .map_err(|e| e.to_string())?;
        tracing::info!(suit, zid = %session.zid(), "zenoh: publishing under etextile/{suit}/");
        Ok(ZenohOutlet {
            session,
            publishers: HashMap::new(),
            _alive: alive,
            _config: config,
        })
    }
}

impl Network for ZenohOutlet {
    fn put(&mut self, m: &Outgoing) -> Result<(), String> {
        if !self.publishers.contains_key(&m.key) {
            let p = self
                .session
                .declare_publisher(m.key.to_string())
                .congestion_control(zenoh::qos::CongestionControl::Drop)
                .wait()
                .map_err(|e| e.to_string())?;
            self.publishers.insert(m.key.clone(), p);
        }
        let publisher = &self.publishers[&m.key];
        let attachment = serde_json::to_vec(&m.envelope).map_err(|e| e.to_string())?;
        publisher
            .put(m.payload.clone())
            .attachment(attachment)
            .timestamp(self.session.new_timestamp())
            .wait()
            .map_err(|e| e.to_string())
    }
}

/// `--zenoh NAME`, `--zenoh-connect`, `--zenoh-listen` (else `[network]`) for a command
/// recording `config` through `fanout`: start the publisher and add it as a peer. `None`
/// when the suit is not to be published.
pub fn attach(
    (name, connect, listen): (Option<&str>, &[String], &[String]),
    config: &tier2_pipeline::config::SuitConfig,
    fanout: &mut crate::Fanout,
) -> Result<Option<SuitPublisher>, PublishError> {
    let Some(options) = ZenohOptions::resolve(name, connect, listen, &config.network)? else {
        return Ok(None);
    };
    let publisher = SuitPublisher::start(&options, &SuitDescription::of(&options.suit, config))?;
    fanout.add(publisher.outlet());
    Ok(Some(publisher))
}

/// The end of a run: drain (up to [`DRAIN_TIMEOUT`]) and log what went out.
pub fn finish(publisher: Option<SuitPublisher>) -> Option<PublishStats> {
    let p = publisher?;
    let suit = p.suit().to_string();
    let s = p.finish(DRAIN_TIMEOUT);
    tracing::info!(
        suit,
        offered = s.offered,
        sent = s.sent,
        dropped_queue_full = s.dropped_queue_full,
        send_errors = s.send_errors,
        "zenoh out"
    );
    Some(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::{Condvar, Mutex};
    use tier2_pipeline::{Event, Sink};
    use tier2_recording::writer::Recorder;

    /// An outlet that takes one message and then hangs until released: the network gone.
    struct Stalled {
        gate: Arc<(Mutex<(bool, bool)>, Condvar)>,
    }

    impl Network for Stalled {
        fn put(&mut self, _: &Outgoing) -> Result<(), String> {
            let (lock, cv) = &*self.gate;
            let mut g = lock.lock().unwrap();
            g.0 = true; // entered
            cv.notify_all();
            while !g.1 {
                g = cv.wait(g).unwrap();
            }
            Ok(())
        }
    }

    #[test]
    fn a_stalled_network_drops_and_counts_and_the_recording_keeps_everything() {
        let gate = Arc::new((Mutex::new((false, false)), Condvar::new()));
        let g = gate.clone();
        let capacity = 64;
        let publisher =
            SuitPublisher::with_network("test", capacity, move || Ok(Stalled { gate: g })).unwrap();
        let dir = std::env::temp_dir().join(format!("zenoh-stall-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let recorder = Recorder::create(&dir.join("stall.mcap")).unwrap();
        let mut fanout = crate::Fanout::recording(recorder);
        fanout.add(publisher.outlet());
        let diag = tier2_pipeline::Pipeline::new(Default::default(), 1).diagnostics(0);
        // One message into the worker, which then hangs in the "network".
        fanout.emit(Event::Diagnostics(&diag)).unwrap();
        {
            let (lock, cv) = &*gate;
            let mut s = lock.lock().unwrap();
            while !s.0 {
                s = cv.wait(s).unwrap();
            }
        }
        let n = 5000u64;
        let start = Instant::now();
        for i in 1..=n {
            let d = tier2_pipeline::Diagnostics {
                t_ns: i * 1_000_000,
                ..diag.clone()
            };
            fanout.emit(Event::Diagnostics(&d)).unwrap();
        }
        let elapsed = start.elapsed();
        let summary = fanout.finish().unwrap().unwrap();
        assert_eq!(
            summary.messages[tier2_recording::topics::DIAGNOSTICS],
            n + 1
        );
        let s = publisher.stats();
        assert_eq!(s.offered, n + 1);
        // One in the stalled put, `capacity` queued, the rest dropped at once.
        assert_eq!(s.dropped_queue_full, n - capacity as u64, "{s:?}");
        assert_eq!(s.sent, 0);
        // Not stalled: 5000 diagnostics messages recorded in well under a second.
        assert!(elapsed < Duration::from_secs(2), "{elapsed:?}");
        // Release the network: what was queued goes out.
        {
            let (lock, cv) = &*gate;
            lock.lock().unwrap().1 = true;
            cv.notify_all();
        }
        let s = publisher.finish(Duration::from_secs(5));
        assert_eq!(s.sent, capacity as u64 + 1, "{s:?}");
        assert_eq!(s.send_errors, 0);
    }

    #[test]
    fn options_come_from_the_flags_else_the_config_and_are_checked() {
        let mut net = NetworkOptions {
            zenoh: Some("cfg".into()),
            zenoh_connect: vec!["tcp/10.0.0.1:7447".into()],
            ..Default::default()
        };
        let o = ZenohOptions::resolve(None, &[], &[], &net)
            .unwrap()
            .unwrap();
        assert_eq!((o.suit.as_str(), o.connect.len()), ("cfg", 1));
        let o = ZenohOptions::resolve(Some("flag"), &["tcp/h:1".into()], &[], &net)
            .unwrap()
            .unwrap();
        assert_eq!(
            (o.suit.as_str(), o.connect[0].as_str()),
            ("flag", "tcp/h:1")
        );
        let e = ZenohOptions::resolve(Some("a/b"), &[], &[], &net)
            .unwrap_err()
            .to_string();
        assert!(e.contains("a/b"), "{e}");
        let e = ZenohOptions::resolve(None, &["udp/h:1".into()], &[], &net)
            .unwrap_err()
            .to_string();
        assert!(e.contains("udp/h:1"), "{e}");
        net.zenoh = None;
        assert!(ZenohOptions::resolve(None, &[], &[], &net)
            .unwrap()
            .is_none());
        session_config(&["tcp/127.0.0.1:7447".into()], &["tcp/127.0.0.1:0".into()]).unwrap();
    }
}
