//! The live view: a WebSocket client speaks foxglove.websocket.v1 to `simulate --live`, and a
//! client that stops reading leaves the recording unchanged.

use std::collections::BTreeMap;
use std::net::TcpStream;
use std::time::{Duration, Instant};

use tier2_outlets::live::{LiveServer, SUBPROTOCOL};
use tier2_recording::writer::Recorder;
use tier2_sim::simulate::{simulate, MotionChoice, SimOptions};
use tungstenite::client::IntoClientRequest;
use tungstenite::{Message, WebSocket};

fn tmp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("tier2-live-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn connect(addr: std::net::SocketAddr) -> WebSocket<TcpStream> {
    connect_over(addr, TcpStream::connect(addr).unwrap())
}

/// A client whose kernel receive buffer is small: when it stops reading, what the server sends
/// backs up into the server's queue within a second, instead of into a loopback buffer the
/// kernel may grow to megabytes (which made the stalled-client test depend on the machine).
fn connect_small_buffer(addr: std::net::SocketAddr) -> WebSocket<TcpStream> {
    let socket = socket2::Socket::new(
        socket2::Domain::for_address(addr),
        socket2::Type::STREAM,
        None,
    )
    .unwrap();
    socket.set_recv_buffer_size(4096).unwrap();
    socket.connect(&addr.into()).unwrap();
    connect_over(addr, socket.into())
}

fn connect_over(addr: std::net::SocketAddr, stream: TcpStream) -> WebSocket<TcpStream> {
    let mut req = format!("ws://{addr}/").into_client_request().unwrap();
    req.headers_mut()
        .insert("Sec-WebSocket-Protocol", SUBPROTOCOL.parse().unwrap());
    let (ws, resp) = tungstenite::client(req, stream).unwrap();
    assert_eq!(
        resp.headers().get("Sec-WebSocket-Protocol").unwrap(),
        SUBPROTOCOL,
        "server must choose the subprotocol"
    );
    ws
}

/// Run a paced simulation with the recorder tapped by `server`, in a thread.
fn paced_sim(
    server: &LiveServer,
    out: &std::path::Path,
    seconds: f64,
) -> std::thread::JoinHandle<tier2_sim::simulate::SimSummary> {
    let mut fanout = tier2_outlets::Fanout::recording(Recorder::create(out).unwrap());
    fanout.add(server.outlet());
    std::thread::spawn(move || {
        let options = SimOptions {
            real_time: true,
            ..SimOptions::default()
        };
        simulate(MotionChoice::Natural, 2, seconds, options, fanout).unwrap()
    })
}

fn topic_counts(path: &std::path::Path) -> BTreeMap<String, u64> {
    let bytes = std::fs::read(path).unwrap();
    let mut counts = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        *counts.entry(m.unwrap().channel.topic.clone()).or_insert(0) += 1;
    }
    counts
}

#[test]
fn a_client_subscribes_to_the_stick_figure_and_receives_it_at_the_garment_rate() {
    let server = LiveServer::bind("127.0.0.1:0", false).unwrap();
    let addr = server.local_addr();
    let sim = paced_sim(&server, &tmp("live.mcap"), 4.0);

    let mut ws = connect(addr);
    ws.get_mut()
        .set_read_timeout(Some(Duration::from_secs(5)))
        .unwrap();
    let first: serde_json::Value = match ws.read().unwrap() {
        Message::Text(t) => serde_json::from_str(t.as_str()).unwrap(),
        other => panic!("expected serverInfo, got {other:?}"),
    };
    assert_eq!(first["op"], "serverInfo");

    // Channels are advertised as the pipeline creates them.
    let mut scene_channel = None;
    let deadline = Instant::now() + Duration::from_secs(5);
    while scene_channel.is_none() && Instant::now() < deadline {
        if let Message::Text(t) = ws.read().unwrap() {
            let v: serde_json::Value = serde_json::from_str(t.as_str()).unwrap();
            assert_eq!(v["op"], "advertise");
            for c in v["channels"].as_array().unwrap() {
                assert_eq!(c["encoding"], "json");
                assert_eq!(c["schemaEncoding"], "jsonschema");
                if c["topic"] == "/body/scene" {
                    assert_eq!(c["schemaName"], "foxglove.SceneUpdate");
                    let schema: serde_json::Value =
                        serde_json::from_str(c["schema"].as_str().unwrap()).unwrap();
                    assert_eq!(schema["title"], "foxglove.SceneUpdate");
                    scene_channel = c["id"].as_u64();
                }
            }
        }
    }
    let channel = scene_channel.expect("/body/scene advertised");
    let sub = json_text(serde_json::json!({
        "op": "subscribe",
        "subscriptions": [{"id": 42, "channelId": channel}],
    }));
    ws.send(sub).unwrap();

    // Count scene messages over two seconds of wall-clock (the simulation is paced).
    let start = Instant::now();
    let mut scenes = 0u32;
    let mut last_t = 0u64;
    while start.elapsed() < Duration::from_secs(2) {
        match ws.read().unwrap() {
            Message::Binary(b) => {
                assert_eq!(b[0], 0x01, "message-data opcode");
                let sub_id = u32::from_le_bytes(b[1..5].try_into().unwrap());
                assert_eq!(sub_id, 42);
                let t = u64::from_le_bytes(b[5..13].try_into().unwrap());
                assert!(t >= last_t, "timestamps in order");
                last_t = t;
                let v: serde_json::Value = serde_json::from_slice(&b[13..]).unwrap();
                let e = &v["entities"][0];
                assert_eq!(e["cubes"].as_array().unwrap().len(), 1);
                assert_eq!(e["lines"][0]["points"].as_array().unwrap().len(), 16);
                scenes += 1;
            }
            Message::Text(_) => {} // later advertisements
            other => panic!("unexpected {other:?}"),
        }
    }
    // The torso reports at 60 Hz: one figure per torso packet.
    assert!((96..=144).contains(&scenes), "{scenes} scenes in 2 s");
    drop(ws);
    let s = sim.join().unwrap();
    assert_eq!(
        server
            .counters()
            .clients_served
            .load(std::sync::atomic::Ordering::Relaxed),
        1
    );
    assert!(s.packets.frames_accepted > 0);
}

fn json_text(v: serde_json::Value) -> Message {
    Message::text(v.to_string())
}

#[test]
fn a_client_that_stops_reading_does_not_change_the_recording() {
    // Without a client.
    let quiet = LiveServer::bind("127.0.0.1:0", false).unwrap();
    let a = tmp("quiet.mcap");
    paced_sim(&quiet, &a, 3.0).join().unwrap();

    // With a client that subscribes to everything advertised, then never reads again.
    let server = LiveServer::bind("127.0.0.1:0", false).unwrap();
    let b = tmp("stalled.mcap");
    let sim = paced_sim(&server, &b, 3.0);
    let mut ws = connect_small_buffer(server.local_addr());
    ws.get_mut()
        .set_read_timeout(Some(Duration::from_millis(1500)))
        .unwrap();
    let mut subs = Vec::new();
    let deadline = Instant::now() + Duration::from_millis(1500);
    while Instant::now() < deadline {
        match ws.read() {
            Ok(Message::Text(t)) => {
                let v: serde_json::Value = serde_json::from_str(t.as_str()).unwrap();
                for c in v["channels"].as_array().into_iter().flatten() {
                    let id = c["id"].as_u64().unwrap();
                    subs.push(serde_json::json!({"id": id, "channelId": id}));
                }
            }
            Ok(_) => {}
            Err(_) => break,
        }
    }
    ws.send(json_text(
        serde_json::json!({"op": "subscribe", "subscriptions": subs}),
    ))
    .unwrap();
    // …and now it stops reading.
    let s = sim.join().unwrap();
    assert!(s.packets.frames_accepted > 0);
    assert_eq!(
        topic_counts(&a),
        topic_counts(&b),
        "same messages with a stalled client"
    );
    assert_eq!(
        server
            .counters()
            .clients_dropped
            .load(std::sync::atomic::Ordering::Relaxed),
        1,
        "the stalled client was dropped"
    );
    drop(ws);
}

#[test]
fn binding_beyond_loopback_needs_the_flag() {
    let e = LiveServer::bind("0.0.0.0:0", false)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("--live-allow-remote"), "{e}");
    assert!(LiveServer::bind("0.0.0.0:0", true).is_ok());
    assert!(LiveServer::bind("not-an-address", false).is_err());
}
