//! The live view: a server of the Foxglove WebSocket protocol (`foxglove.websocket.v1`), so
//! Foxglove connects to the daemon and shows the same topics as the recording while the garment
//! moves — the modern counterpart of the thesis' OpenGL viewer fed by the Gumstix (sec. 4.8).
//!
//! It is a peer of the recording in the fan-out ([`crate::Fanout`]): every channel is
//! advertised, every message offered to the clients subscribed to it. Offering never
//! blocks: each client has a bounded queue, and a client whose queue is full — it stopped
//! reading — is dropped, so the recording is the same with or without clients.
//!
//! Protocol (foxglove.websocket.v1, as published by Foxglove): the client requests the
//! subprotocol `foxglove.websocket.v1`; the server sends `serverInfo` and `advertise` as JSON
//! text; the client sends `subscribe` / `unsubscribe`; messages go out as binary frames
//! `0x01 | subscription id (u32 LE) | receive time ns (u64 LE) | payload`. A bad request is
//! answered with a `status` message of level error ([`requests`]). With
//! [`LiveServer::offer_npose`] the server also offers the service `npose` (capability
//! `services`, [`service`]): a client re-takes the N-pose as stdin `npose` or SIGUSR1 do.
//!
//! Limits by design, so no client can harm the recording or the daemon: at most
//! [`MAX_CONNECTIONS`] connections (handshaking or served; more are closed at once), a
//! handshake must finish within [`HANDSHAKE_TIMEOUT`], a client message may be at most
//! [`MAX_CLIENT_MESSAGE_BYTES`] (requests are a few hundred bytes), and publishing takes no lock
//! a client request holds for longer than swapping one pointer.

mod requests;
pub mod service;
pub use requests::{handle as handle_request_text, Outcome, Subscriptions, STATUS_ERROR};

use std::collections::{BTreeMap, BTreeSet};
use std::io::ErrorKind;
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use serde_json::json;
use tracing::{info, warn};
use tungstenite::handshake::server::{ErrorResponse, Request, Response};
use tungstenite::{Message, WebSocket};

use tier2_pipeline::control::{source, Controls};
use tier2_pipeline::SinkError;

use crate::outlet::{Channel, Outlet, Stamped};
use crate::Fanout;

/// The subprotocol name.
pub const SUBPROTOCOL: &str = "foxglove.websocket.v1";
/// Default address of `--live`.
pub const DEFAULT_ADDR: &str = "127.0.0.1:8765";
/// Messages a client may have queued before it counts as not reading and is dropped.
pub const CLIENT_QUEUE: usize = 1024;
/// Kernel send buffer per client socket.
pub const SEND_BUFFER_BYTES: usize = 64 * 1024;
/// Opcode of a message-data binary frame.
const OP_MESSAGE_DATA: u8 = 0x01;
/// Most connections at once, handshaking or served: each costs a thread and a descriptor.
pub const MAX_CONNECTIONS: usize = 16;
/// Time a connection has to complete the WebSocket handshake.
pub const HANDSHAKE_TIMEOUT: Duration = Duration::from_secs(5);
/// Largest message or frame a client may send (subscribe requests for every channel of a
/// recording are a few kB).
pub const MAX_CLIENT_MESSAGE_BYTES: usize = 256 * 1024;
/// Refused connections are logged at most this often (a burst is one line with a count).
const REFUSAL_LOG_INTERVAL: Duration = Duration::from_secs(10);

#[derive(Debug, Clone)]
struct Advert {
    id: u32,
    topic: String,
    schema_name: String,
    schema: String,
}

impl Advert {
    fn json(&self) -> serde_json::Value {
        json!({
            "id": self.id,
            "topic": self.topic,
            "encoding": "json",
            "schemaName": self.schema_name,
            "schema": self.schema,
            "schemaEncoding": "jsonschema",
        })
    }
}

enum Out {
    Text(String),
    Binary(Vec<u8>),
}

/// Channel id → the client's subscription ids on it.
type Routes = Arc<BTreeMap<u32, Vec<u32>>>;

struct Client {
    tx: SyncSender<Out>,
    /// What publishing reads; the client's thread replaces it whole after a request, so the
    /// lock is held only to clone or swap the pointer.
    routes: Mutex<Routes>,
    alive: AtomicBool,
}

/// Counters of the live server.
#[derive(Debug, Default)]
pub struct LiveCounters {
    /// Clients that completed the handshake.
    pub clients_served: AtomicU64,
    /// Clients dropped because they stopped reading.
    pub clients_dropped: AtomicU64,
    /// Messages queued to clients.
    pub messages_sent: AtomicU64,
    /// Connections closed at once because [`MAX_CONNECTIONS`] were open.
    pub connections_refused: AtomicU64,
    /// Connections whose handshake failed or timed out.
    pub handshakes_failed: AtomicU64,
}

struct Shared {
    adverts: Mutex<Vec<Advert>>,
    clients: Mutex<Vec<Arc<Client>>>,
    client_count: AtomicUsize,
    /// Open connections, handshaking or served.
    connections: AtomicUsize,
    stop: AtomicBool,
    counters: LiveCounters,
    /// Rate limit of the warnings about refused or failed connections.
    last_refusal_log: Mutex<Option<Instant>>,
    /// Where `npose` calls go, once offered.
    npose: Mutex<Option<Controls>>,
}

/// A client's call of the `npose` service, answered once the pipeline's thread has made it.
struct NposeCall {
    shared: Arc<Shared>,
    client: Arc<Client>,
    service_id: u32,
    call_id: u32,
}

impl NposeCall {
    /// Answer the caller: the re-take's report, or why it was refused.
    fn answer(self, result: std::result::Result<String, String>) {
        let answer = match result {
            Ok(message) => service::NposeAnswer {
                retaken: true,
                message,
            },
            Err(message) => service::NposeAnswer {
                retaken: false,
                message,
            },
        };
        let frame = service::response(self.service_id, self.call_id, &answer);
        offer(&self.shared, &self.client, Out::Binary(frame));
    }
}

/// A running live server.
pub struct LiveServer {
    shared: Arc<Shared>,
    addr: SocketAddr,
    accept: Option<JoinHandle<()>>,
}

impl LiveServer {
    /// Bind `addr` and start accepting. Anything but a loopback address needs
    /// `allow_remote`: the server has no authentication.
    pub fn bind(addr: &str, allow_remote: bool) -> Result<LiveServer> {
        let parsed: SocketAddr = addr
            .parse()
            .with_context(|| format!("--live {addr:?} is not an ADDRESS:PORT"))?;
        if !parsed.ip().is_loopback() && !allow_remote {
            bail!(
                "--live {addr} would show the wearer's live motion to anyone who can reach that \
                 address (there is no authentication); pass --live-allow-remote to allow it"
            );
        }
        let listener =
            TcpListener::bind(parsed).with_context(|| format!("cannot listen on {addr}"))?;
        listener
            .set_nonblocking(true)
            .context("cannot make the listener non-blocking")?;
        let addr = listener.local_addr().context("listener address")?;
        let shared = Arc::new(Shared {
            adverts: Mutex::new(Vec::new()),
            clients: Mutex::new(Vec::new()),
            client_count: AtomicUsize::new(0),
            connections: AtomicUsize::new(0),
            stop: AtomicBool::new(false),
            counters: LiveCounters::default(),
            last_refusal_log: Mutex::new(None),
            npose: Mutex::new(None),
        });
        let s = shared.clone();
        let accept = std::thread::Builder::new()
            .name("live accept".into())
            .spawn(move || accept_loop(listener, s))
            .context("cannot start the live server thread")?;
        info!(addr = %addr, "live view: Foxglove WebSocket server listening");
        Ok(LiveServer {
            shared,
            addr,
            accept: Some(accept),
        })
    }

    /// The bound address (useful with port 0).
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// `--live ADDR` for a command whose output goes through `fanout`: bind (as
    /// [`LiveServer::bind`]) and add the server as a peer, so the live topics are the
    /// recording's. `None` without an address.
    pub fn serve(
        addr: Option<&str>,
        allow_remote: bool,
        fanout: &mut Fanout,
    ) -> Result<Option<LiveServer>> {
        let Some(addr) = addr else {
            return Ok(None);
        };
        let server = LiveServer::bind(addr, allow_remote)?;
        fanout.add(server.outlet());
        Ok(Some(server))
    }

    /// Its peer for the fan-out.
    pub fn outlet(&self) -> Box<dyn Outlet> {
        Box::new(LiveTap {
            shared: self.shared.clone(),
        })
    }

    /// Offer the service `npose` to clients (advertised to those connected and to every one
    /// that connects); its calls are queued on `controls` as re-takes asked by the live view,
    /// and answered when the pipeline's thread has served them.
    pub fn offer_npose(&self, controls: Controls) {
        if let Ok(mut n) = self.shared.npose.lock() {
            *n = Some(controls);
        }
        if let Ok(clients) = self.shared.clients.lock() {
            for c in clients.iter() {
                offer(&self.shared, c, Out::Text(service::advertise()));
            }
        }
    }

    /// Its counters.
    pub fn counters(&self) -> &LiveCounters {
        &self.shared.counters
    }
}

impl Drop for LiveServer {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Relaxed);
        if let Some(h) = self.accept.take() {
            let _ = h.join();
        }
    }
}

struct LiveTap {
    shared: Arc<Shared>,
}

fn channel_id(channel: Channel) -> u32 {
    // Foxglove channel ids: the recorder's channel index, from 1.
    channel.index() as u32 + 1
}

impl Outlet for LiveTap {
    fn advertise(
        &mut self,
        channel: Channel,
        topic: &str,
        schema_name: &'static str,
        schema: &str,
    ) -> Result<(), SinkError> {
        let advert = Advert {
            id: channel_id(channel),
            topic: topic.to_string(),
            schema_name: schema_name.to_string(),
            schema: schema.to_string(),
        };
        let text = json!({"op": "advertise", "channels": [advert.json()]}).to_string();
        if let Ok(mut a) = self.shared.adverts.lock() {
            a.push(advert);
        }
        if let Ok(clients) = self.shared.clients.lock() {
            for c in clients.iter() {
                offer(&self.shared, c, Out::Text(text.clone()));
            }
        }
        Ok(())
    }

    fn publish(&mut self, channel: Channel, m: &Stamped<'_>) -> Result<(), SinkError> {
        let (t_ns, json) = (m.log_ns, m.json);
        if self.shared.client_count.load(Ordering::Relaxed) == 0 {
            return Ok(());
        }
        let id = channel_id(channel);
        let Ok(clients) = self.shared.clients.lock() else {
            return Ok(());
        };
        for c in clients.iter() {
            let Some(routes) = c.routes.lock().ok().map(|r| r.clone()) else {
                continue;
            };
            for &sub in routes.get(&id).into_iter().flatten() {
                let mut frame = Vec::with_capacity(13 + json.len());
                frame.push(OP_MESSAGE_DATA);
                frame.extend_from_slice(&sub.to_le_bytes());
                frame.extend_from_slice(&t_ns.to_le_bytes());
                frame.extend_from_slice(json);
                offer(&self.shared, c, Out::Binary(frame));
            }
        }
        Ok(())
    }
}

/// Queue without waiting; a full queue drops the client.
fn offer(shared: &Shared, client: &Client, out: Out) {
    if !client.alive.load(Ordering::Relaxed) {
        return;
    }
    match client.tx.try_send(out) {
        Ok(()) => {
            shared
                .counters
                .messages_sent
                .fetch_add(1, Ordering::Relaxed);
        }
        Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => {
            if client.alive.swap(false, Ordering::Relaxed) {
                shared
                    .counters
                    .clients_dropped
                    .fetch_add(1, Ordering::Relaxed);
                warn!("live view: a client stopped reading and was dropped");
            }
        }
    }
}

fn accept_loop(listener: TcpListener, shared: Arc<Shared>) {
    while !shared.stop.load(Ordering::Relaxed) {
        match listener.accept() {
            Ok((stream, peer)) => {
                if shared.connections.load(Ordering::Relaxed) >= MAX_CONNECTIONS {
                    // Closed at once: no thread, no descriptor kept.
                    drop(stream);
                    shared
                        .counters
                        .connections_refused
                        .fetch_add(1, Ordering::Relaxed);
                    log_refusal(&shared, &peer, "too many connections");
                    continue;
                }
                shared.connections.fetch_add(1, Ordering::Relaxed);
                let s = shared.clone();
                let spawned = std::thread::Builder::new()
                    .name(format!("live {peer}"))
                    .spawn(move || {
                        serve(stream, peer, &s);
                        s.connections.fetch_sub(1, Ordering::Relaxed);
                    });
                if let Err(e) = spawned {
                    shared.connections.fetch_sub(1, Ordering::Relaxed);
                    warn!(error = %e, "live view: cannot start a client thread");
                }
            }
            Err(e) if e.kind() == ErrorKind::WouldBlock => {
                std::thread::sleep(Duration::from_millis(20));
            }
            Err(e) => {
                warn!(error = %e, "live view: accept failed");
                std::thread::sleep(Duration::from_millis(200));
            }
        }
    }
}

/// Warn about a refused or failed connection, at most once per [`REFUSAL_LOG_INTERVAL`]
/// (with the totals so far), so a burst of connections is a line, not thousands.
fn log_refusal(shared: &Shared, peer: &SocketAddr, why: &str) {
    let Ok(mut last) = shared.last_refusal_log.lock() else {
        return;
    };
    if last.is_some_and(|t| t.elapsed() < REFUSAL_LOG_INTERVAL) {
        return;
    }
    *last = Some(Instant::now());
    let c = &shared.counters;
    warn!(
        peer = %peer,
        why,
        refused_total = c.connections_refused.load(Ordering::Relaxed),
        failed_handshakes_total = c.handshakes_failed.load(Ordering::Relaxed),
        "live view: connection refused (further refusals within 10 s are only counted)"
    );
}

fn serve(stream: TcpStream, peer: SocketAddr, shared: &Arc<Shared>) {
    // The handshake runs blocking, within HANDSHAKE_TIMEOUT; afterwards reads poll so queued
    // messages go out promptly.
    let _ = stream.set_nonblocking(false);
    let _ = stream.set_read_timeout(Some(HANDSHAKE_TIMEOUT));
    let _ = stream.set_write_timeout(Some(HANDSHAKE_TIMEOUT));
    let _ = stream.set_nodelay(true);
    // A small kernel send buffer: a client that stops reading then backs up into its queue
    // within a fraction of a second and is dropped, instead of hiding megabytes in the socket.
    let _ = socket2::SockRef::from(&stream).set_send_buffer_size(SEND_BUFFER_BYTES);
    let callback = |req: &Request, mut resp: Response| -> Result<Response, ErrorResponse> {
        let offered = req
            .headers()
            .get_all("Sec-WebSocket-Protocol")
            .iter()
            .filter_map(|v| v.to_str().ok())
            .flat_map(|v| v.split(','))
            .any(|p| p.trim() == SUBPROTOCOL);
        if !offered {
            let mut refuse = ErrorResponse::new(Some(format!(
                "this server speaks only the {SUBPROTOCOL} subprotocol"
            )));
            *refuse.status_mut() = tungstenite::http::StatusCode::BAD_REQUEST;
            return Err(refuse);
        }
        resp.headers_mut().insert(
            "Sec-WebSocket-Protocol",
            tungstenite::http::HeaderValue::from_static(SUBPROTOCOL),
        );
        Ok(resp)
    };
    let config = tungstenite::protocol::WebSocketConfig::default()
        .max_message_size(Some(MAX_CLIENT_MESSAGE_BYTES))
        .max_frame_size(Some(MAX_CLIENT_MESSAGE_BYTES));
    let mut ws = match tungstenite::accept_hdr_with_config(stream, callback, Some(config)) {
        Ok(ws) => ws,
        Err(e) => {
            shared
                .counters
                .handshakes_failed
                .fetch_add(1, Ordering::Relaxed);
            tracing::debug!(peer = %peer, error = %e, "live view: handshake refused");
            log_refusal(shared, &peer, "handshake failed or timed out");
            return;
        }
    };
    let _ = ws
        .get_ref()
        .set_read_timeout(Some(Duration::from_millis(10)));
    let _ = ws.get_ref().set_write_timeout(Some(Duration::from_secs(2)));
    let (tx, rx) = sync_channel(CLIENT_QUEUE);
    let client = Arc::new(Client {
        tx,
        routes: Mutex::new(Arc::new(BTreeMap::new())),
        alive: AtomicBool::new(true),
    });
    // Greet and advertise under the clients lock, so no advertise slips between.
    {
        let Ok(mut clients) = shared.clients.lock() else {
            return;
        };
        let services = shared.npose.lock().is_ok_and(|n| n.is_some());
        let info = json!({
            "op": "serverInfo",
            "name": concat!("tier2 ", env!("CARGO_PKG_VERSION")),
            "capabilities": if services { vec!["services"] } else { vec![] },
            "supportedEncodings": if services { vec![service::ENCODING] } else { vec![] },
            "metadata": {},
            "sessionId": format!("{}", std::process::id()),
        });
        let adverts: Vec<_> = shared
            .adverts
            .lock()
            .map(|a| a.iter().map(Advert::json).collect())
            .unwrap_or_default();
        let _ = client.tx.try_send(Out::Text(info.to_string()));
        let _ = client.tx.try_send(Out::Text(
            json!({"op": "advertise", "channels": adverts}).to_string(),
        ));
        if services {
            let _ = client.tx.try_send(Out::Text(service::advertise()));
        }
        clients.push(client.clone());
        shared.client_count.store(clients.len(), Ordering::Relaxed);
    }
    shared
        .counters
        .clients_served
        .fetch_add(1, Ordering::Relaxed);
    info!(peer = %peer, "live view: client connected");
    client_loop(&mut ws, &client, &rx, shared);
    if let Ok(mut clients) = shared.clients.lock() {
        clients.retain(|c| !Arc::ptr_eq(c, &client));
        shared.client_count.store(clients.len(), Ordering::Relaxed);
    }
    let _ = ws.close(None);
    info!(peer = %peer, "live view: client gone");
}

fn client_loop(
    ws: &mut WebSocket<TcpStream>,
    client: &Arc<Client>,
    rx: &Receiver<Out>,
    shared: &Arc<Shared>,
) {
    let mut subscriptions = Subscriptions::default();
    while client.alive.load(Ordering::Relaxed) && !shared.stop.load(Ordering::Relaxed) {
        while let Ok(out) = rx.try_recv() {
            let msg = match out {
                Out::Text(t) => Message::text(t),
                Out::Binary(b) => Message::binary(b),
            };
            if ws.send(msg).is_err() {
                return;
            }
        }
        match ws.read() {
            Ok(Message::Text(text)) => {
                request(client, shared, &mut subscriptions, text.as_str());
            }
            Ok(Message::Binary(frame)) => call(client, shared, &frame),
            Ok(Message::Close(_)) => return,
            Ok(_) => {}
            Err(tungstenite::Error::Io(e))
                if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {}
            Err(_) => return,
        }
    }
}

/// One binary request: a service call, passed to the pipeline's thread, or its failure.
fn call(client: &Arc<Client>, shared: &Arc<Shared>, frame: &[u8]) {
    let controls = shared.npose.lock().ok().and_then(|n| n.clone());
    let refusal = match (service::parse_call(frame), controls) {
        (Ok(c), Some(controls)) => {
            let call = NposeCall {
                shared: shared.clone(),
                client: client.clone(),
                service_id: c.service_id,
                call_id: c.call_id,
            };
            controls.retake_npose(
                source::LIVE_VIEW,
                c.force,
                Some(Box::new(move |r| call.answer(r))),
            );
            return;
        }
        (Ok(c), None) => service::failure(
            c.service_id,
            c.call_id,
            "this server offers no services (capability services not offered)",
        ),
        (Err(e), _) => match e.ids {
            Some((service, call)) => service::failure(service, call, &e.message),
            None => {
                json!({"op": "status", "level": STATUS_ERROR, "message": e.message}).to_string()
            }
        },
    };
    offer(shared, client, Out::Text(refusal));
}

/// One text request: apply it to the client's own subscriptions (no shared lock held), then
/// publish the new routes with one pointer swap, and queue the status replies.
fn request(client: &Client, shared: &Shared, subscriptions: &mut Subscriptions, text: &str) {
    let channels: BTreeSet<u32> = shared
        .adverts
        .lock()
        .map(|a| a.iter().map(|c| c.id).collect())
        .unwrap_or_default();
    let outcome = requests::handle(text, subscriptions, &channels);
    if outcome.changed {
        let routes = Arc::new(subscriptions.by_channel());
        if let Ok(mut r) = client.routes.lock() {
            *r = routes;
        }
    }
    for status in outcome.status {
        offer(shared, client, Out::Text(status));
    }
}
