//! The Tier-2 daemon end to end: the simulated garment (sim-bus boards running the real
//! firmware) → bridge bytes → decoder → trackers → body → MCAP, read back with the `mcap`
//! crate's reader; the same over a real pseudo-terminal; a damaged line; a vanishing port.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Duration;

use tier2_daemon::cli::RunArgs;
use tier2_pipeline::config::FilterKind;
use tier2_recording::writer::Recorder;
use tier2_sim::simulate::{
    simulate, GarmentOptions, LineNoise, MotionChoice, SimOptions, SimSummary,
};

/// Per topic: (schema name, schema encoding, message encoding, count).
type Channels = BTreeMap<String, (String, String, String, u64)>;

fn read_channels(path: &Path, allow_truncated: bool) -> (Channels, Vec<(String, Vec<u8>)>) {
    let bytes = std::fs::read(path).unwrap();
    let options: enumset::EnumSet<mcap::read::Options> = if allow_truncated {
        mcap::read::Options::IgnoreEndMagic.into()
    } else {
        enumset::EnumSet::empty()
    };
    let mut channels = Channels::new();
    let mut samples = Vec::new();
    for m in mcap::MessageStream::new_with_options(&bytes, options).unwrap() {
        let m = match m {
            Ok(m) => m,
            Err(e) if allow_truncated => {
                eprintln!("stream ends: {e}");
                break;
            }
            Err(e) => panic!("{}: {e}", path.display()),
        };
        let schema = m
            .channel
            .schema
            .as_ref()
            .expect("every channel has a schema");
        let entry = channels.entry(m.channel.topic.clone()).or_insert((
            schema.name.clone(),
            schema.encoding.clone(),
            m.channel.message_encoding.clone(),
            0,
        ));
        entry.3 += 1;
        if entry.3 == 1 {
            samples.push((m.channel.topic.clone(), m.data.to_vec()));
        }
    }
    (channels, samples)
}

fn count(channels: &Channels, prefix: &str, suffix: &str) -> u64 {
    channels
        .iter()
        .filter(|(t, _)| t.starts_with(prefix) && t.ends_with(suffix))
        .map(|(_, c)| c.3)
        .sum()
}

fn tmp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("tier2-tests-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn run_sim(motion: MotionChoice, seconds: f64, noise: Option<LineNoise>, out: &Path) -> SimSummary {
    let options = SimOptions {
        garment: GarmentOptions {
            noise,
            ..GarmentOptions::default()
        },
        ..SimOptions::default()
    };
    simulate(
        motion,
        1,
        seconds,
        options,
        tier2_outlets::Fanout::recording(Recorder::create(out).unwrap()),
    )
    .unwrap()
}

fn run_thesis(motion: MotionChoice, seconds: f64, out: &Path) -> SimSummary {
    let options = SimOptions {
        filter: Some(FilterKind::Thesis.with_defaults()),
        ..SimOptions::default()
    };
    let recorder = Recorder::create(out).unwrap();
    simulate(
        motion,
        1,
        seconds,
        options,
        tier2_outlets::Fanout::recording(recorder),
    )
    .unwrap()
}

#[test]
fn sixty_seconds_of_natural_motion_into_a_complete_recording() {
    let out = tmp("natural.mcap");
    let s = run_sim(MotionChoice::Natural, 60.0, None, &out);
    let (channels, samples) = read_channels(&out, false);

    // Every channel, with its schema and encodings.
    let expect = |topic: &str, schema: &str| {
        let c = channels
            .get(topic)
            .unwrap_or_else(|| panic!("no channel {topic}"));
        assert_eq!(c.0, schema, "{topic}");
        assert_eq!(c.1, "jsonschema", "{topic}");
        assert_eq!(c.2, "json", "{topic}");
    };
    expect("/raw", "etextile.RawChunk");
    expect("/body/scene", "foxglove.SceneUpdate");
    expect("/body/tf", "foxglove.FrameTransforms");
    expect("/truth/body/scene", "foxglove.SceneUpdate");
    expect("/truth/body/tf", "foxglove.FrameTransforms");
    expect("/diagnostics", "etextile.Diagnostics");
    for id in 0..9 {
        expect(&format!("/sensor/{id}/packet"), "etextile.Packet");
        expect(&format!("/sensor/{id}/orientation"), "etextile.Orientation");
        expect(
            &format!("/truth/sensor/{id}/orientation"),
            "etextile.Orientation",
        );
    }

    // Message counts equal what was decoded and estimated.
    let p = &s.packets;
    assert_eq!(p.frames_rejected, 0);
    assert_eq!(p.lost, 0);
    assert_eq!(count(&channels, "/sensor/", "/packet"), p.frames_accepted);
    assert_eq!(
        count(&channels, "/sensor/", "/orientation"),
        p.pipeline.estimates
    );
    assert_eq!(
        count(&channels, "/truth/sensor/", "/orientation"),
        p.pipeline.estimates
    );
    assert_eq!(channels["/body/scene"].3, p.pipeline.body_frames);
    // 60 s at 60 Hz per sensor, plus the packets of the drain tail.
    for (&id, &n) in &p.per_sensor {
        assert!((3600..=3612).contains(&n), "sensor {id}: {n} packets");
    }

    // The stick figure message is what Foxglove's 3D panel draws.
    let scene = samples.iter().find(|(t, _)| t == "/body/scene").unwrap();
    let v: serde_json::Value = serde_json::from_slice(&scene.1).unwrap();
    let e = &v["entities"][0];
    assert_eq!(e["frame_id"], "world");
    assert_eq!(e["cubes"].as_array().unwrap().len(), 1);
    assert_eq!(e["lines"][0]["type"], 2);
    assert_eq!(e["lines"][0]["points"].as_array().unwrap().len(), 16);
    let tf = samples.iter().find(|(t, _)| t == "/body/tf").unwrap();
    let v: serde_json::Value = serde_json::from_slice(&tf.1).unwrap();
    assert_eq!(v["transforms"].as_array().unwrap().len(), 9);

    // Accuracy of the default (quaternion) filter: every segment well inside the 10° of the
    // thesis' static tests (sec. 5.1), walking and squatting included.
    assert_eq!(s.filter, "quaternion");
    for seg in &s.segments {
        assert!(
            seg.rms_deg.is_finite() && seg.rms_deg < 8.0,
            "{}: {:.2}° RMS",
            seg.segment,
            seg.rms_deg
        );
        assert!(seg.samples > 3500);
    }
}

#[test]
fn the_thesis_filter_on_natural_motion_within_its_figures() {
    let s = run_thesis(MotionChoice::Natural, 60.0, &tmp("natural-thesis.mcap"));
    assert_eq!(s.filter, "thesis");
    // The torso and the proximal segments within the 10° of the thesis' static tests
    // (sec. 5.1); the distal ones, whose compass readings walking corrupts with linear
    // acceleration, within 25° RMS (reported, not hidden: tier2-daemon/README.md).
    for seg in &s.segments {
        let bound = match seg.segment {
            "left_forearm" | "right_forearm" | "left_shin" | "right_shin" => 25.0,
            _ => 10.0,
        };
        assert!(
            seg.rms_deg.is_finite() && seg.rms_deg < bound,
            "{}: {:.2}° RMS (bound {bound}°)",
            seg.segment,
            seg.rms_deg
        );
    }
}

#[test]
fn yardstick_pitch_test_within_the_thesis_dynamic_figure() {
    // Thesis sec. 5.2.2: "accurate within 20°" over a 15 s pitch test at 60 Hz.
    let out = tmp("yardstick.mcap");
    let s = run_thesis(MotionChoice::Yardstick, 15.0, &out);
    let seg = &s.segments[0];
    println!(
        "yardstick: {:.2}° RMS, {:.2}° worst",
        seg.rms_deg, seg.max_deg
    );
    assert!(seg.max_deg < 20.0, "{seg:?}");
    assert!(seg.rms_deg < 10.0, "{seg:?}");
}

#[test]
fn a_damaged_line_loses_frames_not_the_pipeline() {
    let clean = run_sim(MotionChoice::Natural, 20.0, None, &tmp("clean.mcap"));
    let noise = LineNoise {
        flip_fraction: 0.01,
        seed: 9,
    };
    let out = tmp("noisy.mcap");
    let noisy = run_sim(MotionChoice::Natural, 20.0, Some(noise), &out);
    let p = &noisy.packets;
    println!(
        "1 % flipped: {} frames decoded, {} rejected ({} CRC), {} lost",
        p.frames_accepted, p.frames_rejected, p.crc_errors, p.lost
    );
    // About one frame in six carries a flipped byte (17–23 bytes at 1 %).
    assert!(p.frames_rejected > p.frames_accepted / 20, "{p:?}");
    assert!(p.lost > 0);
    assert!(p.frames_accepted + p.frames_rejected > clean.packets.frames_accepted * 9 / 10);
    for (c, n) in clean.segments.iter().zip(&noisy.segments) {
        println!(
            "{:<16} clean {:>6.2}°  noisy {:>6.2}°",
            c.segment, c.rms_deg, n.rms_deg
        );
        assert!(
            n.rms_deg.is_finite() && n.rms_deg <= 1.5 * c.rms_deg + 2.0,
            "{}: {:.2}° noisy vs {:.2}° clean",
            c.segment,
            n.rms_deg,
            c.rms_deg
        );
    }
    // The recording is complete and readable.
    let (channels, _) = read_channels(&out, false);
    assert_eq!(count(&channels, "/sensor/", "/packet"), p.frames_accepted);
}

fn run_daemon(
    port: &Path,
    out: &Path,
    seconds: f64,
) -> std::thread::JoinHandle<tier2_daemon::commands::run::RunSummary> {
    let args = RunArgs {
        ports: vec![port.to_path_buf()],
        baud: 115_200,
        config: None,
        out: Some(out.to_path_buf()),
        duration: Some(seconds),
        rotate_mib: None,
        rotate_minutes: None,
        live: None,
        live_allow_remote: false,
        vmc: None,
        zenoh: Default::default(),
    };
    std::thread::spawn(move || {
        tier2_daemon::commands::run::run(&args, Arc::new(AtomicBool::new(false))).unwrap()
    })
}

#[test]
fn the_same_over_a_real_serial_path() {
    let reads = tests::garment_reads(MotionChoice::Natural, 3, 4.0).unwrap();
    let sent_bytes: usize = reads.iter().map(|c| c.bytes.len()).sum();
    let mut decoder = protocol::Decoder::new();
    let frames = reads
        .iter()
        .map(|c| decoder.feed(&c.bytes).filter(|r| r.is_ok()).count())
        .sum::<usize>() as u64;

    let mut pty = tests::pty::Pty::open().unwrap();
    let out = tmp("serial.mcap");
    let daemon = run_daemon(&pty.path, &out, 8.0);
    std::thread::sleep(Duration::from_millis(300)); // let it open the port
    assert_eq!(pty.play(&reads).unwrap(), sent_bytes);
    let s = daemon.join().unwrap();
    assert_eq!(s.bytes_dropped, 0);
    assert_eq!(s.opens, vec![1]);
    assert_eq!(
        s.counters.packets, frames,
        "every frame written came through"
    );
    assert_eq!(s.counters.decode_errors, 0);
    let (channels, _) = read_channels(&out, false);
    assert_eq!(count(&channels, "/sensor/", "/packet"), frames);
    assert_eq!(
        count(&channels, "/sensor/", "/orientation"),
        s.counters.estimates
    );
    assert!(channels.contains_key("/body/scene"));
}

#[test]
fn a_port_that_vanishes_is_reopened() {
    let reads = tests::garment_reads(MotionChoice::Still, 4, 2.0).unwrap();
    let dir = tmp("vanish");
    std::fs::create_dir_all(&dir).unwrap();
    let link = dir.join("bridge");
    let _ = std::fs::remove_file(&link);

    let mut first = tests::pty::Pty::open().unwrap();
    std::os::unix::fs::symlink(&first.path, &link).unwrap();
    let out = tmp("vanish.mcap");
    let daemon = run_daemon(&link, &out, 9.0);
    std::thread::sleep(Duration::from_millis(300));
    first.play(&reads).unwrap();
    std::thread::sleep(Duration::from_millis(300));
    // Unplug: the device goes away and its path with it.
    drop(first);
    std::fs::remove_file(&link).unwrap();
    std::thread::sleep(Duration::from_millis(2500));
    // Plug back in (a new device behind the same path).
    let mut second = tests::pty::Pty::open().unwrap();
    std::os::unix::fs::symlink(&second.path, &link).unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    second.play(&reads).unwrap();
    let s = daemon.join().unwrap();
    assert_eq!(s.opens, vec![2], "opened, lost, reopened");
    let mut decoder = protocol::Decoder::new();
    let per_play = reads
        .iter()
        .map(|c| decoder.feed(&c.bytes).filter(|r| r.is_ok()).count())
        .sum::<usize>() as u64;
    assert_eq!(s.counters.packets, 2 * per_play, "both plays came through");
}

#[test]
fn rotation_splits_a_recording_into_complete_files() {
    let plain = tmp("plain.mcap");
    run_sim(MotionChoice::Still, 12.0, None, &plain);
    let base = tmp("rotated.mcap");
    let rotation = tier2_pipeline::config::Rotation {
        max_bytes: None,
        max_duration_ns: Some(5_000_000_000),
    };
    let options = SimOptions::default();
    let recorder = Recorder::with_rotation(&base, rotation).unwrap();
    simulate(
        MotionChoice::Still,
        1,
        12.0,
        options,
        tier2_outlets::Fanout::recording(recorder),
    )
    .unwrap();
    let mut total: BTreeMap<String, u64> = BTreeMap::new();
    let mut files = 0;
    for n in 1.. {
        let f = base.with_file_name(format!("rotated-{n:04}.mcap"));
        if !f.exists() {
            break;
        }
        // Each file is complete on its own: read without leniency, with every channel.
        let (channels, _) = read_channels(&f, false);
        assert!(channels.contains_key("/body/scene"), "{}", f.display());
        for (topic, c) in channels {
            *total.entry(topic).or_insert(0) += c.3;
        }
        files += 1;
    }
    // 12.7 s of recorded time in files of at most 5 s (closed at chunk boundaries).
    assert_eq!(files, 3);
    // A second run continues the series rather than overwriting it.
    let recorder = Recorder::with_rotation(&base, rotation).unwrap();
    assert_eq!(
        recorder.path(),
        base.with_file_name("rotated-0004.mcap"),
        "a restart must not overwrite earlier files"
    );
    drop(recorder.finish().unwrap());
    let (whole, _) = read_channels(&plain, false);
    let whole: BTreeMap<String, u64> = whole.into_iter().map(|(t, c)| (t, c.3)).collect();
    assert_eq!(total, whole, "rotation loses and duplicates nothing");
}

#[test]
fn two_bridges_at_once() {
    // Split the garment's stream by frame: sensors 0–4 behind one bridge, 5–8 behind another.
    let reads = tests::garment_reads(MotionChoice::Natural, 6, 3.0).unwrap();
    let mut halves: [Vec<tier2_pipeline::source::Chunk>; 2] = [Vec::new(), Vec::new()];
    let mut counts = [0u64; 2];
    for c in &reads {
        let mut parts = [Vec::new(), Vec::new()];
        let mut start = 0;
        for (i, &b) in c.bytes.iter().enumerate() {
            if b == 0 {
                let frame = &c.bytes[start..=i];
                start = i + 1;
                // The id is the low nibble of the first unstuffed byte (SPEC.md).
                let Ok(p) = protocol::decode_frame(frame) else {
                    continue;
                };
                let side = usize::from(p.header().sensor.get() >= 5);
                parts[side].extend_from_slice(frame);
                counts[side] += 1;
            }
        }
        for (side, bytes) in parts.into_iter().enumerate() {
            if !bytes.is_empty() {
                halves[side].push(tier2_pipeline::source::Chunk { bytes, ..c.clone() });
            }
        }
    }
    let mut a = tests::pty::Pty::open().unwrap();
    let mut b = tests::pty::Pty::open().unwrap();
    let out = tmp("two.mcap");
    let args = RunArgs {
        ports: vec![a.path.clone(), b.path.clone()],
        baud: 115_200,
        config: None,
        out: Some(out.clone()),
        duration: Some(6.0),
        rotate_mib: None,
        rotate_minutes: None,
        live: None,
        live_allow_remote: false,
        vmc: None,
        zenoh: Default::default(),
    };
    let daemon = std::thread::spawn(move || {
        tier2_daemon::commands::run::run(&args, Arc::new(AtomicBool::new(false))).unwrap()
    });
    std::thread::sleep(Duration::from_millis(300));
    let [ha, hb] = halves;
    // The writer hands its pty back: closing a master discards what the daemon has not read.
    let writer = std::thread::spawn(move || {
        b.play(&hb).unwrap();
        b
    });
    a.play(&ha).unwrap();
    let _b = writer.join().unwrap();
    let s = daemon.join().unwrap();
    assert_eq!(s.opens, vec![1, 1]);
    assert_eq!(
        s.counters.packets,
        counts[0] + counts[1],
        "both bridges' packets"
    );
    let (channels, _) = read_channels(&out, false);
    for id in 0..9 {
        assert!(
            channels.contains_key(&format!("/sensor/{id}/orientation")),
            "sensor {id}"
        );
    }
}
