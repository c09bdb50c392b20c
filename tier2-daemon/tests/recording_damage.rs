//! Damaged recordings (issue 15 item 4): the reader never trusts a length it has not checked,
//! skips and counts what is damaged, recovers what precedes and follows it, and its memory is
//! bounded by the file's size; `export`, `plot`, `calibrate` and `replay` never abort on one.
//!
//! Peak heap use is measured with a counting allocator (this test binary's only unsafe code:
//! a `GlobalAlloc` that forwards to the system allocator).
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, OnceLock};

use proptest::prelude::*;
use tier2_recording::reader::{self, container, Recording, Want};
use tier2_sim::simulate::MotionChoice;

mod common;

fn dir() -> PathBuf {
    common::scratch_dir("damage")
}

struct Counting;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

// SAFETY: every call forwards to `System` with the caller's layout; the counters only observe.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            let now = LIVE.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
            PEAK.fetch_max(now, Ordering::Relaxed);
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) };
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            if new_size >= layout.size() {
                let grow = new_size - layout.size();
                let now = LIVE.fetch_add(grow, Ordering::Relaxed) + grow;
                PEAK.fetch_max(now, Ordering::Relaxed);
            } else {
                LIVE.fetch_sub(layout.size() - new_size, Ordering::Relaxed);
            }
        }
        p
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// Tests measuring the peak run one at a time (the counters are global).
static MEASURING: Mutex<()> = Mutex::new(());

const ALL: Want = Want {
    orientation: true,
    truth: true,
    packets: true,
    raw: true,
    scene: true,
    calibration: true,
    suit: None,
};

/// `read_bytes` of `bytes`, and the heap it used at its peak beyond what was live before.
fn read_measured(bytes: &[u8]) -> (Option<Recording>, usize) {
    let before = LIVE.load(Ordering::Relaxed);
    PEAK.store(before, Ordering::Relaxed);
    let rec = reader::read_bytes(Path::new("mutated.mcap"), bytes, ALL).ok();
    let peak = PEAK.load(Ordering::Relaxed).saturating_sub(before);
    (rec, peak)
}

/// The most a read of `len` bytes may use: the decoded messages (a few times the file's
/// JSON, which is ~10× the file) and one chunk decompressed at a time (at most
/// `RATIO_FLOOR_BYTES`, or `MAX_RATIO` × its compressed size).
fn memory_bound(len: usize) -> usize {
    container::RATIO_FLOOR_BYTES as usize + (container::MAX_RATIO as usize + 64) * len
}

/// A step through the file: `step` in an optimised build, ten times coarser in a debug one
/// (each read decodes a few thousand JSON messages).
fn sparse(step: usize) -> usize {
    if cfg!(debug_assertions) {
        step * 10 + 1
    } else {
        step
    }
}

/// A real recording: 2.5 s of the simulated garment through the pipeline (chunks closed once
/// a second: three chunks plus the last), every channel recorded.
fn small_recording() -> &'static (PathBuf, Vec<u8>) {
    static R: OnceLock<(PathBuf, Vec<u8>)> = OnceLock::new();
    R.get_or_init(|| {
        let path = dir().join("small.mcap");
        let reads = tests::garment_reads(MotionChoice::Natural, 3, 2.5).unwrap();
        let recorder = tier2_recording::writer::Recorder::create(&path).unwrap();
        let mut config = tier2_pipeline::config::SuitConfig::default();
        config.recording.raw = true;
        config.recording.packets = true;
        let mut pipeline = tier2_pipeline::Pipeline::new(config, 1);
        let mut out = tier2_outlets::Fanout::recording(recorder);
        for chunk in &reads {
            pipeline.feed(chunk, &mut out).unwrap();
        }
        pipeline.finish(&mut out).unwrap();
        out.finish().unwrap();
        let bytes = std::fs::read(&path).unwrap();
        (path, bytes)
    })
}

fn counts(r: &Recording) -> (usize, usize, usize, usize) {
    (
        r.orientation.values().map(|t| t.samples.len()).sum(),
        r.packets.values().map(Vec::len).sum(),
        r.raw.len(),
        r.scene.len(),
    )
}

fn good_counts() -> (usize, usize, usize, usize) {
    static C: OnceLock<(usize, usize, usize, usize)> = OnceLock::new();
    *C.get_or_init(|| {
        counts(&reader::read_bytes(Path::new("good"), &small_recording().1, ALL).unwrap())
    })
}

/// The chunks of a good file: (start offset, length, first and last message time).
fn chunks(bytes: &[u8]) -> Vec<(usize, usize, u64, u64)> {
    let summary = mcap::Summary::read(bytes).unwrap().unwrap();
    summary
        .chunk_indexes
        .iter()
        .map(|c| {
            (
                c.chunk_start_offset as usize,
                c.chunk_length as usize,
                c.message_start_time,
                c.message_end_time,
            )
        })
        .collect()
}

#[test]
fn the_small_recording_reads_whole() {
    let (_, bytes) = small_recording();
    let (rec, peak) = read_measured(bytes);
    let rec = rec.unwrap();
    assert!(rec.damage.is_none(), "{}", rec.damage);
    let (o, p, raw, scene) = counts(&rec);
    assert!(
        o > 500 && p > 500 && raw > 20 && scene > 50,
        "{:?}",
        counts(&rec)
    );
    assert!(chunks(bytes).len() >= 3, "{:?}", chunks(bytes));
    println!("{} bytes, peak heap {peak} bytes", bytes.len());
}

/// One flipped bit (at every 61st byte) loses at most the chunk that holds it: every message outside that
/// chunk's time range is read (what precedes the damage, and what follows it).
#[test]
fn one_flipped_bit_loses_at_most_its_chunk() {
    let (_, bytes) = small_recording();
    let good = reader::read_bytes(Path::new("good"), bytes, ALL).unwrap();
    let index = chunks(bytes);
    let packets = |r: &Recording, keep: &dyn Fn(u64) -> bool| -> usize {
        r.packets
            .values()
            .flatten()
            .filter(|p| keep(p.t_ns.unwrap()))
            .count()
    };
    let mut damaged = 0;
    for pos in (8..bytes.len()).step_by(sparse(61)) {
        let mut bad = bytes.clone();
        bad[pos] ^= 1 << (pos % 8);
        let rec = reader::read_bytes(Path::new("bad"), &bad, ALL).unwrap();
        let hit = index
            .iter()
            .find(|c| (c.0..c.0 + c.1).contains(&pos))
            .map(|c| (c.2, c.3));
        let outside = |t: u64| hit.is_none_or(|(a, b)| t < a || t > b);
        assert_eq!(
            packets(&rec, &outside),
            packets(&good, &outside),
            "flip at {pos} (chunk {hit:?}): {}",
            rec.damage
        );
        assert!(packets(&rec, &|_| true) <= packets(&good, &|_| true));
        damaged += usize::from(!rec.damage.is_none());
    }
    // Most flips land in chunks (the rest in indexes and the summary, which are not needed).
    assert!(damaged > 0);
}

/// Cut anywhere, a recording yields at least the packets the mcap crate's own reader gives
/// before it stops at the cut.
#[test]
fn a_truncated_recording_keeps_what_precedes_the_cut() {
    let (_, bytes) = small_recording();
    let options: enumset::EnumSet<mcap::read::Options> = mcap::read::Options::IgnoreEndMagic.into();
    for cut in (9..bytes.len()).step_by(sparse(997)) {
        let theirs = mcap::MessageStream::new_with_options(&bytes[..cut], options)
            .unwrap()
            .map_while(Result::ok)
            .filter(|m| m.channel.topic.ends_with("/packet"))
            .count();
        let rec = reader::read_bytes(Path::new("cut"), &bytes[..cut], ALL).unwrap();
        let ours: usize = rec.packets.values().map(Vec::len).sum();
        assert!(
            ours >= theirs,
            "cut at {cut}: {ours} packets, the mcap crate {theirs}"
        );
        assert!(rec.damage.truncated || cut > chunks(bytes).last().map_or(0, |c| c.0 + c.1));
    }
}

/// The abort: a length field reading 3779145061735213880 bytes, and a chunk claiming
/// a terabyte decompressed. Neither is allocated; both are counted.
#[test]
fn crafted_lengths_are_refused_without_allocating() {
    let _one = MEASURING.lock().unwrap_or_else(|e| e.into_inner());
    let (_, bytes) = small_recording();
    let first = chunks(bytes)[0].0;
    // The first chunk's record length.
    let mut bad = bytes.clone();
    bad[first + 1..first + 9].copy_from_slice(&3_779_145_061_735_213_880u64.to_le_bytes());
    let (rec, peak) = read_measured(&bad);
    let rec = rec.unwrap();
    assert!(rec.damage.records >= 1, "{}", rec.damage);
    assert!(peak < memory_bound(bad.len()), "peak {peak}");
    // Its uncompressed size (after opcode, length, two times).
    let mut bad = bytes.clone();
    bad[first + 25..first + 33].copy_from_slice(&(1u64 << 40).to_le_bytes());
    let (rec, peak) = read_measured(&bad);
    let rec = rec.unwrap();
    assert_eq!(rec.damage.chunks, 1, "{}", rec.damage);
    assert!(peak < memory_bound(bad.len()), "peak {peak}");
    // A tiny file: the magic and one message record claiming that length.
    let mut tiny = container::MAGIC.to_vec();
    tiny.push(0x05);
    tiny.extend_from_slice(&3_779_145_061_735_213_880u64.to_le_bytes());
    tiny.extend_from_slice(&[0u8; 800]);
    let (rec, peak) = read_measured(&tiny);
    let rec = rec.unwrap();
    assert!(rec.damage.truncated && counts(&rec) == (0, 0, 0, 0));
    assert!(peak < 64 << 10, "peak {peak}");
}

/// A mutation of a recording.
#[derive(Debug, Clone)]
enum Mutation {
    /// Flip these bits (positions as fractions of the file).
    Flip(Vec<(f64, u8)>),
    /// Cut the file here.
    Truncate(f64),
    /// Overwrite 8 bytes with a little-endian u64 (a length, a size, a time).
    Word(f64, u64),
    /// Delete `n` bytes here (everything after shifts).
    Delete(f64, usize),
    /// Insert bytes here.
    Insert(f64, Vec<u8>),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let at = 0.0..1.0f64;
    prop_oneof![
        prop::collection::vec((at.clone(), 0u8..8), 1..8).prop_map(Mutation::Flip),
        at.clone().prop_map(Mutation::Truncate),
        (
            at.clone(),
            prop_oneof![
                Just(3_779_145_061_735_213_880u64),
                Just(u64::MAX),
                Just(1u64 << 32),
                0u64..100_000,
                any::<u64>()
            ]
        )
            .prop_map(|(a, w)| Mutation::Word(a, w)),
        (at.clone(), 1usize..64).prop_map(|(a, n)| Mutation::Delete(a, n)),
        (at, prop::collection::vec(any::<u8>(), 1..64)).prop_map(|(a, b)| Mutation::Insert(a, b)),
    ]
}

fn apply(bytes: &[u8], m: &Mutation) -> Vec<u8> {
    let pos = |f: f64| ((f * bytes.len() as f64) as usize).min(bytes.len() - 1);
    let mut out = bytes.to_vec();
    match m {
        Mutation::Flip(bits) => {
            for (f, b) in bits {
                out[pos(*f)] ^= 1 << b;
            }
        }
        Mutation::Truncate(f) => out.truncate(pos(*f)),
        Mutation::Word(f, w) => {
            let p = pos(*f).min(bytes.len() - 8);
            out[p..p + 8].copy_from_slice(&w.to_le_bytes());
        }
        Mutation::Delete(f, n) => {
            let p = pos(*f);
            out.drain(p..(p + n).min(bytes.len()));
        }
        Mutation::Insert(f, b) => {
            let p = pos(*f);
            out.splice(p..p, b.iter().copied());
        }
    }
    out
}

/// Cases for the mutation test: 10,000 in an optimised build (`cargo test --release`, about
/// 90 s on 2 cores), 300 in a debug one; `PROPTEST_CASES` overrides.
fn cases() -> u32 {
    let default = if cfg!(debug_assertions) { 300 } else { 10_000 };
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: cases(),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// No mutated recording panics or aborts the reader; its heap stays within the bound; it
    /// never yields more than the recording holds; an error only for a file that lost its magic.
    #[test]
    fn mutated_recordings_read_without_panic_in_bounded_memory(m in mutation()) {
        let _one = MEASURING.lock().unwrap_or_else(|e| e.into_inner());
        let (_, bytes) = small_recording();
        let good = good_counts();
        let bad = apply(bytes, &m);
        let (rec, peak) = read_measured(&bad);
        prop_assert!(peak < memory_bound(bad.len()), "peak {} for {} bytes", peak, bad.len());
        match rec {
            Some(rec) => {
                let got = counts(&rec);
                prop_assert!(got.0 <= good.0 && got.1 <= good.1 && got.2 <= good.2 && got.3 <= good.3,
                    "{:?} from {:?}", got, good);
            }
            None => prop_assert!(!bad.starts_with(container::MAGIC)),
        }
    }
}

/// The commands on damaged recordings: a clear error or a result, never a signal or a panic.
#[test]
fn commands_survive_damaged_recordings() {
    let (_, bytes) = small_recording();
    let d = dir();
    let mut runs = 0;
    for k in 0..12usize {
        let m = match k % 4 {
            0 => Mutation::Flip(vec![(k as f64 / 12.0 + 0.01, (k % 8) as u8)]),
            1 => Mutation::Truncate(k as f64 / 12.0 + 0.02),
            2 => Mutation::Word(k as f64 / 12.0 + 0.03, 3_779_145_061_735_213_880),
            _ => Mutation::Delete(k as f64 / 12.0, 5),
        };
        let file = d.join(format!("bad{k}.mcap"));
        std::fs::write(&file, apply(bytes, &m)).unwrap();
        let f = file.to_str().unwrap();
        let out = |ext: &str| d.join(format!("out{k}.{ext}"));
        for args in [
            vec!["export", "csv", f, "--out", out("csv").to_str().unwrap()],
            vec!["plot", f, "--out", out("plots").to_str().unwrap()],
            vec![
                "calibrate",
                "gyro",
                "--input",
                f,
                "--sensor",
                "0",
                "--out",
                out("toml").to_str().unwrap(),
                "--window",
                "0.3",
            ],
            vec!["replay", f, "--out", out("mcap").to_str().unwrap()],
        ] {
            let r = Command::new(env!("CARGO_BIN_EXE_tier2"))
                .args(&args)
                .stdin(Stdio::null())
                .output()
                .unwrap();
            let err = String::from_utf8_lossy(&r.stderr);
            // `None`: killed by a signal (SIGABRT was the issue); 101: a panic.
            assert!(
                r.status.code().is_some() && r.status.code() != Some(101),
                "tier2 {args:?} on {m:?}: {:?} {err}",
                r.status
            );
            runs += 1;
        }
    }
    assert_eq!(runs, 48);
}
