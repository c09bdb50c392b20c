//! The live view's `npose` service (foxglove.websocket.v1, capability `services`) through a
//! WebSocket client: advertised, a call before the wearer stood still is answered with the
//! refusal's reason, a call after it is refused as no N-pose (the wearer stands with the elbows
//! bent), one with `{"force": true}` re-takes it (the recording marks it, source `live view`,
//! stage forced), an unknown service is a `serviceCallFailure`. Foxglove's own client does the
//! same in `tests/interop/npose_service.mjs` (CI, `tests/interop/run.sh`).

use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use tungstenite::client::IntoClientRequest;
use tungstenite::Message;

mod common;
use common::logged_live_address;

type Ws = tungstenite::WebSocket<TcpStream>;

fn call(ws: &mut Ws, service: u32, call: u32) {
    call_with(ws, service, call, b"{}");
}

fn call_with(ws: &mut Ws, service: u32, call: u32, request: &[u8]) {
    let mut f = vec![2u8];
    f.extend_from_slice(&service.to_le_bytes());
    f.extend_from_slice(&call.to_le_bytes());
    f.extend_from_slice(&4u32.to_le_bytes());
    f.extend_from_slice(b"json");
    f.extend_from_slice(request);
    ws.send(Message::binary(f)).unwrap();
}

/// The next answer to `call_id`: a response's JSON payload, or a failure's message.
fn answer(ws: &mut Ws, call_id: u32) -> Result<serde_json::Value, String> {
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(10) {
        match ws.read().unwrap() {
            Message::Binary(b) if b[0] == 3 => {
                assert_eq!(u32::from_le_bytes(b[1..5].try_into().unwrap()), 1);
                if u32::from_le_bytes(b[5..9].try_into().unwrap()) == call_id {
                    assert_eq!(&b[9..17], b"\x04\x00\x00\x00json");
                    return Ok(serde_json::from_slice(&b[17..]).unwrap());
                }
            }
            Message::Text(t) => {
                let v: serde_json::Value = serde_json::from_str(t.as_str()).unwrap();
                if v["op"] == "serviceCallFailure" && v["callId"] == call_id {
                    return Err(v["message"].as_str().unwrap().to_string());
                }
            }
            _ => {}
        }
    }
    panic!("no answer to call {call_id}");
}

#[test]
fn npose_is_re_taken_through_the_live_views_service() {
    let out = std::env::temp_dir().join(format!("tier2-npose-svc-{}.mcap", std::process::id()));
    let mut child = Command::new(env!("CARGO_BIN_EXE_tier2"))
        .args(["simulate", "--motion", "still", "--duration", "7"])
        .args(["--mounting", "nominal", "--uncalibrated"])
        .args(["--real-time", "--live", "127.0.0.1:0", "--out"])
        .arg(&out)
        .env("NO_COLOR", "1")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = BufReader::new(child.stderr.take().unwrap());
    let addr = logged_live_address(&mut stderr);
    let connected = Instant::now();
    let log = std::thread::spawn(move || stderr.lines().map_while(Result::ok).collect::<Vec<_>>());

    let mut req = format!("ws://{addr}/").into_client_request().unwrap();
    req.headers_mut().insert(
        "Sec-WebSocket-Protocol",
        "foxglove.websocket.v1".parse().unwrap(),
    );
    let (mut ws, _) = tungstenite::client(req, TcpStream::connect(&addr).unwrap()).unwrap();
    ws.get_mut()
        .set_read_timeout(Some(Duration::from_secs(5)))
        .unwrap();
    let (mut capabilities, mut service) = (None, None);
    while service.is_none() {
        if let Message::Text(t) = ws.read().unwrap() {
            let v: serde_json::Value = serde_json::from_str(t.as_str()).unwrap();
            match v["op"].as_str() {
                Some("serverInfo") => capabilities = Some(v["capabilities"].clone()),
                Some("advertiseServices") => service = Some(v["services"][0].clone()),
                _ => {}
            }
        }
    }
    let service = service.unwrap();
    assert_eq!(capabilities.unwrap(), serde_json::json!(["services"]));
    assert_eq!(
        (service["id"].as_u64(), service["name"].as_str()),
        (Some(1), Some("npose"))
    );

    // At once: the simulation has just started, the wearer has not stood for 2 s yet.
    call(&mut ws, 1, 10);
    let early = answer(&mut ws, 10).unwrap();
    assert_eq!(early["retaken"], false, "{early}");
    assert!(
        early["message"].as_str().unwrap().contains("estimates"),
        "{early}"
    );
    // Unknown service: a failure naming it.
    call(&mut ws, 9, 11);
    let e = answer(&mut ws, 11).unwrap_err();
    assert!(e.contains("no service with id 9"), "{e}");
    // After 4 s of standing still (the simulation runs in real time).
    std::thread::sleep(Duration::from_secs(4).saturating_sub(connected.elapsed()));
    call(&mut ws, 1, 12);
    let bent = answer(&mut ws, 12).unwrap();
    assert_eq!(bent["retaken"], false, "{bent}");
    let why = bent["message"].as_str().unwrap();
    assert!(why.starts_with("not an N-pose: "), "{bent}");
    assert!(why.contains("left_forearm 1"), "{bent}");
    call_with(&mut ws, 1, 13, br#"{"force": true}"#);
    let done = answer(&mut ws, 13).unwrap();
    assert_eq!(done["retaken"], true, "{done}");
    assert!(
        done["message"].as_str().unwrap().contains("left_upper_arm"),
        "{done}"
    );
    drop(ws);

    let status = child.wait().unwrap();
    let log = log.join().unwrap().join("\n");
    assert!(status.success(), "{log}");
    let bytes = std::fs::read(&out).unwrap();
    let mut marks: Vec<serde_json::Value> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == "/body/calibration")
        .map(|m| serde_json::from_slice(&m.data).unwrap())
        .collect();
    marks.dedup_by(|a, b| a["taken_at"] == b["taken_at"]);
    assert_eq!(marks.len(), 2, "{marks:?}");
    assert_eq!(marks[1]["source"], "live view");
    assert_eq!(marks[1]["stage"], "N-pose (re-taken, forced)");
    let _ = std::fs::remove_file(&out);
}
