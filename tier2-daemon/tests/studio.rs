//! `tier2 studio` with three simulated suits as processes on loopback: all three recorded into
//! one file and live, one suit killed and restarted mid-run rejoins without restarting the
//! studio, and no suit's local recording loses anything to the network.
//!
//! Needs the `zenoh` feature (`cargo test -p tier2-daemon --features zenoh`; CI runs it).

#![cfg(feature = "zenoh")]

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use tungstenite::client::IntoClientRequest;
use tungstenite::Message;

mod common;
use common::{free_port, scratch_dir};

fn tmp(name: &str) -> PathBuf {
    scratch_dir("studio").join(name)
}

fn suit(name: &str, seconds: f64, endpoint: &str) -> Child {
    Command::new(env!("CARGO_BIN_EXE_tier2"))
        .args([
            "simulate",
            "--json",
            "--real-time",
            "--duration",
            &seconds.to_string(),
        ])
        .args(["--zenoh", name, "--zenoh-connect", endpoint])
        .arg("--out")
        .arg(tmp(&format!("{name}-{seconds}.mcap")))
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

fn summary(out: Output) -> serde_json::Value {
    assert!(out.status.success(), "{out:?}");
    serde_json::from_slice(&out.stdout).unwrap()
}

/// The same simulation without the network: what every suit must have recorded locally.
fn offline(seconds: f64) -> serde_json::Value {
    summary(
        Command::new(env!("CARGO_BIN_EXE_tier2"))
            .args([
                "simulate",
                "--json",
                "--real-time",
                "--duration",
                &seconds.to_string(),
            ])
            .arg("--out")
            .arg(tmp(&format!("offline-{seconds}.mcap")))
            .output()
            .unwrap(),
    )
}

fn topic_counts(path: &Path) -> BTreeMap<String, u64> {
    let bytes = std::fs::read(path).unwrap();
    let mut counts = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        *counts.entry(m.unwrap().channel.topic.clone()).or_insert(0) += 1;
    }
    counts
}

fn sum_matching(counts: &BTreeMap<String, u64>, prefix: &str, suffix: &str) -> u64 {
    counts
        .iter()
        .filter(|(t, _)| t.starts_with(prefix) && t.ends_with(suffix))
        .map(|(_, n)| n)
        .sum()
}

#[test]
fn three_suits_recorded_and_live_one_restarted_nothing_lost_locally() {
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let out = tmp("studio.mcap");
    let id = std::process::id();
    let [a, b, c] = [0, 1, 2].map(|i| format!("s{i}-{id}"));
    let mut studio = Command::new(env!("CARGO_BIN_EXE_tier2"))
        .args([
            "studio",
            "--json",
            "--listen",
            &endpoint,
            "--live",
            "127.0.0.1:0",
        ])
        .arg("--out")
        .arg(&out)
        .env("NO_COLOR", "1")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The live server logs its address, then the studio logs that it records.
    let mut stderr = BufReader::new(studio.stderr.take().unwrap());
    let (mut live, mut line) = (None, String::new());
    while stderr.read_line(&mut line).unwrap() > 0 {
        if live.is_none() {
            if let Some(i) = line.find("127.0.0.1:") {
                let rest = &line[i..];
                let end = rest.find(|c: char| !(c.is_ascii_digit() || c == '.' || c == ':'));
                live = Some(rest[..end.unwrap_or(rest.len())].to_string());
            }
        }
        if line.contains("studio: recording") {
            break;
        }
        line.clear();
    }
    let live = live.expect("the studio logs its live address");
    let log = std::thread::spawn(move || stderr.lines().map_while(Result::ok).collect::<Vec<_>>());

    let seconds = 8.0;
    let sa = suit(&a, seconds, &endpoint);
    let mut sb = suit(&b, seconds, &endpoint);
    let sc = suit(&c, seconds, &endpoint);

    // Live: every performer's figure is advertised and arrives, side by side.
    let mut req = format!("ws://{live}/").into_client_request().unwrap();
    req.headers_mut().insert(
        "Sec-WebSocket-Protocol",
        "foxglove.websocket.v1".parse().unwrap(),
    );
    let (mut ws, _) = tungstenite::client(req, TcpStream::connect(&live).unwrap()).unwrap();
    ws.get_mut()
        .set_read_timeout(Some(Duration::from_secs(5)))
        .unwrap();
    let mut scene_channels: BTreeMap<u64, String> = BTreeMap::new();
    let mut seen_live: BTreeMap<String, (u64, f64)> = BTreeMap::new();
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(3) && seen_live.len() < 3 {
        match ws.read().unwrap() {
            Message::Text(t) => {
                let v: serde_json::Value = serde_json::from_str(t.as_str()).unwrap();
                let mut subs = Vec::new();
                for ch in v["channels"].as_array().into_iter().flatten() {
                    let topic = ch["topic"].as_str().unwrap_or_default();
                    if let Some(name) = topic.strip_suffix("/body/scene") {
                        if !name.contains("truth") {
                            let cid = ch["id"].as_u64().unwrap();
                            scene_channels.insert(cid, name.trim_start_matches('/').into());
                            subs.push(serde_json::json!({"id": cid, "channelId": cid}));
                        }
                    }
                }
                if !subs.is_empty() {
                    let m = serde_json::json!({"op": "subscribe", "subscriptions": subs});
                    ws.send(Message::text(m.to_string())).unwrap();
                }
            }
            Message::Binary(bin) => {
                let sub = u64::from(u32::from_le_bytes(bin[1..5].try_into().unwrap()));
                let v: serde_json::Value = serde_json::from_slice(&bin[13..]).unwrap();
                let x = v["entities"][0]["lines"][0]["pose"]["position"]["x"]
                    .as_f64()
                    .unwrap();
                let e = seen_live
                    .entry(scene_channels[&sub].clone())
                    .or_insert((0, x));
                e.0 += 1;
            }
            _ => {}
        }
    }
    drop(ws);
    assert_eq!(seen_live.len(), 3, "live figures: {seen_live:?}");
    let mut places: Vec<f64> = seen_live.values().map(|v| v.1).collect();
    places.sort_by(f64::total_cmp);
    assert_eq!(places, [0.0, 1.5, 3.0], "side by side, 1.5 m apart");

    // Kill one suit mid-run and start it again under the same name.
    std::thread::sleep(Duration::from_secs(1));
    sb.kill().unwrap();
    sb.wait().unwrap();
    std::thread::sleep(Duration::from_millis(500));
    let again = 3.0;
    let sb2 = suit(&b, again, &endpoint);
    let [sa, sb2, sc] = [sa, sb2, sc].map(|c| summary(c.wait_with_output().unwrap()));
    std::thread::sleep(Duration::from_millis(500));
    // SIGINT: the studio finishes its file and prints its summary.
    let sent = Command::new("kill")
        .args(["-INT", &studio.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
    let s = summary(studio.wait_with_output().unwrap());
    let log = log.join().unwrap();
    eprintln!("studio summary: {s}");

    // Nothing lost locally: each suit recorded what the same simulation records offline.
    let full = offline(seconds);
    assert_eq!(sa["packets"], full["packets"]);
    assert_eq!(sc["packets"], full["packets"]);
    assert_eq!(sb2["packets"], offline(again)["packets"]);

    // All three in one file, topics per suit.
    let counts = topic_counts(&out);
    let perf: BTreeMap<String, &serde_json::Value> = s["performers"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| (p["suit"].as_str().unwrap().to_string(), p))
        .collect();
    assert_eq!(perf.len(), 3, "{s}");
    for (name, local) in [(&a, &sa), (&c, &sc)] {
        let p = perf[name];
        let estimates = local["packets"]["pipeline"]["estimates"].as_u64().unwrap();
        let recorded = sum_matching(&counts, &format!("/{name}/sensor/"), "/orientation");
        // The suit publishes from its start; the link to the studio takes a moment to come up.
        assert!(
            recorded <= estimates && recorded as f64 >= estimates as f64 - 9.0 * 60.0 * 0.5,
            "{name}: {recorded} of {estimates} orientations; {p}"
        );
        assert_eq!(p["restarts"], 0, "{p}");
        assert!(p["configs"].as_u64().unwrap() >= 1, "{p}");
        // Once connected, nothing is missed on loopback: what is missing is the start.
        assert!(p["missed"].as_u64().unwrap() < 60 * 25, "{p}");
    }
    let pb = perf[&b];
    assert_eq!(pb["restarts"], 1, "{pb}");
    assert!(pb["joins"].as_u64().unwrap() >= 2, "{pb} {log:?}");
    assert!(pb["leaves"].as_u64().unwrap() >= 1, "{pb}");
    let b_after = sb2["packets"]["pipeline"]["estimates"].as_u64().unwrap();
    let b_recorded = sum_matching(&counts, &format!("/{b}/sensor/"), "/orientation");
    assert!(
        b_recorded as f64 > b_after as f64 + 9.0 * 60.0 * 1.0,
        "{b}: {b_recorded} orientations recorded over both runs ({b_after} in the second)"
    );
    assert_eq!(s["queue_dropped"], 0, "{s}");
    assert_eq!(s["rejected"], 0, "{s}");
    // Each suit's configuration is in the file.
    let bytes = std::fs::read(&out).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let names: Vec<String> = summary
        .metadata_indexes
        .iter()
        .map(|m| m.name.clone())
        .collect();
    for n in [&a, &b, &c] {
        assert!(names.contains(&format!("tier2.suit.{n}")), "{names:?}");
    }
    // The recording started when the studio did (issue 27: it said 1970).
    let index = summary
        .metadata_indexes
        .iter()
        .find(|m| m.name == "tier2.recording")
        .unwrap();
    let meta = mcap::read::metadata(&bytes, index).unwrap().metadata;
    let start: u64 = meta["recording_start_unix_ns"].parse().unwrap();
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos() as u64;
    assert!(
        start < now && now - start < 600_000_000_000,
        "recording_start_unix_ns {start}, now {now}: {meta:?}"
    );
    // Each suit exports on its own; without --suit the export names them.
    let csv = tmp("studio-a.csv");
    let export = |suit: Option<&str>| {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_tier2"));
        cmd.args(["export", "csv"]).arg(&out).arg("--out").arg(&csv);
        if let Some(suit) = suit {
            cmd.args(["--suit", suit]);
        }
        cmd.output().unwrap()
    };
    let e = export(Some(&a));
    assert!(e.status.success(), "{}", String::from_utf8_lossy(&e.stderr));
    let rows = std::fs::read_to_string(&csv).unwrap().lines().count();
    assert!(rows > 9 * 60, "{a}: {rows} rows");
    let e = export(None);
    let err = String::from_utf8_lossy(&e.stderr);
    assert!(!e.status.success() && err.contains("--suit"), "{err}");
    for n in [&a, &b, &c] {
        assert!(err.contains(n.as_str()), "{n} not offered: {err}");
    }
}

#[test]
fn a_network_nobody_answers_costs_the_local_recording_nothing() {
    // Connect to a port nobody listens on: the suit keeps trying in the background.
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let seconds = 2.0;
    let start = Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_tier2"))
        .args([
            "simulate",
            "--json",
            "--real-time",
            "--duration",
            &seconds.to_string(),
        ])
        .args(["--zenoh", "alone", "--zenoh-connect", &endpoint])
        .arg("--out")
        .arg(tmp("alone.mcap"))
        .output()
        .unwrap();
    let wall = start.elapsed();
    let s = summary(out);
    assert_eq!(s["packets"], offline(seconds)["packets"]);
    // Paced in real time, plus start-up and the bounded drain at the end.
    assert!(wall < Duration::from_secs_f64(seconds + 4.0), "{wall:?}");
}
