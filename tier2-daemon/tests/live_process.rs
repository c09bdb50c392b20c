//! `tier2 simulate --live` as a process: a WebSocket client performs the foxglove.websocket.v1
//! handshake, subscribes to the stick figure and receives it at the garment's rate.

use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use tungstenite::client::IntoClientRequest;
use tungstenite::Message;

mod common;
use common::logged_live_address;

#[test]
fn simulate_live_serves_the_stick_figure() {
    let out = std::env::temp_dir().join(format!("tier2-live-proc-{}.mcap", std::process::id()));
    let mut child = Command::new(env!("CARGO_BIN_EXE_tier2"))
        .args([
            "simulate",
            "--duration",
            "5",
            "--real-time",
            "--live",
            "127.0.0.1:0",
            "--out",
        ])
        .arg(&out)
        .env("NO_COLOR", "1")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The daemon logs the address it bound (port 0: the system's choice).
    let mut stderr = BufReader::new(child.stderr.take().unwrap());
    let addr = logged_live_address(&mut stderr);
    std::thread::spawn(move || for _ in stderr.lines() {});

    let mut req = format!("ws://{addr}/").into_client_request().unwrap();
    req.headers_mut().insert(
        "Sec-WebSocket-Protocol",
        "foxglove.websocket.v1".parse().unwrap(),
    );
    let (mut ws, resp) = tungstenite::client(req, TcpStream::connect(&addr).unwrap()).unwrap();
    assert_eq!(
        resp.headers().get("Sec-WebSocket-Protocol").unwrap(),
        "foxglove.websocket.v1"
    );
    ws.get_mut()
        .set_read_timeout(Some(Duration::from_secs(5)))
        .unwrap();
    let mut channel = None;
    while channel.is_none() {
        if let Message::Text(t) = ws.read().unwrap() {
            let v: serde_json::Value = serde_json::from_str(t.as_str()).unwrap();
            for c in v["channels"].as_array().into_iter().flatten() {
                if c["topic"] == "/body/scene" && c["schemaName"] == "foxglove.SceneUpdate" {
                    channel = c["id"].as_u64();
                }
            }
        }
    }
    let sub = serde_json::json!({"op": "subscribe",
        "subscriptions": [{"id": 1, "channelId": channel.unwrap()}]});
    ws.send(Message::text(sub.to_string())).unwrap();
    let start = Instant::now();
    let mut scenes = 0;
    while start.elapsed() < Duration::from_secs(2) {
        if let Message::Binary(b) = ws.read().unwrap() {
            assert_eq!(
                (b[0], u32::from_le_bytes(b[1..5].try_into().unwrap())),
                (1, 1)
            );
            let v: serde_json::Value = serde_json::from_slice(&b[13..]).unwrap();
            assert!(v["entities"][0]["lines"][0]["points"].is_array());
            scenes += 1;
        }
    }
    assert!(
        (96..=144).contains(&scenes),
        "{scenes} scenes in 2 s (60 Hz expected)"
    );
    drop(ws);
    assert!(child.wait().unwrap().success());
}
