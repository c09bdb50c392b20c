//! Load for `tier2 studio`: N suits replaying one suit's recording through Zenoh in real time,
//! each with its own session, keys, envelope and sequence numbers, as `tier2 simulate --zenoh`
//! publishes them — without simulating N garments (which would need the CPU being measured).
//! The simulation's ground-truth topics are left out: a real suit has none.
//!
//! ```sh
//! tier2 simulate --duration 20 --out one.mcap          # the recording to replay
//! cargo run --release -p tier2-daemon --example suit_swarm -- one.mcap tcp/127.0.0.1:7447 12 20
//! ```
//!
//! Arguments: recording, endpoint to connect to, suits, seconds. Prints one JSON line: puts,
//! put errors, and how far behind its schedule the swarm fell (its own CPU limit).

use std::time::{Duration, Instant};

use tier2_outlets::zenoh::keys::{self, Envelope};
use tier2_outlets::zenoh::publish::session_config;
use tier2_recording::clock::unix_now_ns;
use zenoh::Wait;

struct Message {
    at_ns: u64,
    topic: String,
    schema: String,
    data: Vec<u8>,
}

fn main() -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [file, endpoint, suits, seconds] = args.as_slice() else {
        return Err("usage: suit_swarm RECORDING ENDPOINT SUITS SECONDS".into());
    };
    let suits: usize = suits.parse()?;
    let seconds: f64 = seconds.parse()?;
    let bytes = std::fs::read(file)?;
    let mut messages = Vec::new();
    for m in mcap::MessageStream::new(&bytes)? {
        let m = m?;
        // A garment has no ground truth to send: what `tier2 run` would publish.
        if m.channel.topic.starts_with("/truth/") {
            continue;
        }
        let schema = m
            .channel
            .schema
            .as_ref()
            .map(|s| s.name.clone())
            .unwrap_or_default();
        messages.push(Message {
            at_ns: m.publish_time,
            topic: m.channel.topic.clone(),
            schema,
            data: m.data.into_owned(),
        });
    }
    messages.sort_by_key(|m| m.at_ns);
    let first = messages.first().ok_or("empty recording")?.at_ns;
    let mut sessions = Vec::new();
    for i in 0..suits {
        let s = zenoh::open(session_config(std::slice::from_ref(endpoint), &[])?).wait()?;
        let name = format!("swarm{i}");
        let token = s
            .liveliness()
            .declare_token(keys::alive_key(&name))
            .wait()?;
        sessions.push((s, name, token, std::collections::HashMap::new(), 0u64));
    }
    let run = unix_now_ns();
    let start = Instant::now();
    let (mut puts, mut errors, mut worst_lag) = (0u64, 0u64, Duration::ZERO);
    'replay: for m in &messages {
        let due = Duration::from_nanos(m.at_ns - first);
        if due.as_secs_f64() > seconds {
            break 'replay;
        }
        match due.checked_sub(start.elapsed()) {
            Some(wait) => std::thread::sleep(wait),
            None => worst_lag = worst_lag.max(start.elapsed() - due),
        }
        let acquired_ns = unix_now_ns();
        for (s, name, _, publishers, seq) in &mut sessions {
            let key = keys::data_key(name, &m.topic);
            if !publishers.contains_key(&key) {
                let p = s
                    .declare_publisher(key.clone())
                    .congestion_control(zenoh::qos::CongestionControl::Drop)
                    .wait()?;
                publishers.insert(key.clone(), p);
            }
            let envelope = Envelope {
                schema: m.schema.clone(),
                acquired_ns,
                run,
                seq: *seq,
            };
            *seq += 1;
            let put = publishers[&key]
                .put(m.data.clone())
                .attachment(serde_json::to_vec(&envelope)?)
                .timestamp(s.new_timestamp())
                .wait();
            match put {
                Ok(()) => puts += 1,
                Err(_) => errors += 1,
            }
        }
    }
    // Let the last samples leave before the sessions close.
    std::thread::sleep(Duration::from_millis(500));
    println!(
        "{{\"suits\":{suits},\"puts\":{puts},\"put_errors\":{errors},\"worst_lag_ms\":{:.1},\"seconds\":{:.1}}}",
        worst_lag.as_secs_f64() * 1e3,
        start.elapsed().as_secs_f64()
    );
    Ok(())
}
