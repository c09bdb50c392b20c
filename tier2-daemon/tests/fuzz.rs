//! Mutation fuzzing of everything that reads outside input (issue 15): the frame decoder, the
//! IMU CSV reader, the suit-config and calibration loaders, the live server's request handling
//! and the recording reader (with `recover`). libFuzzer (cargo-fuzz, `fuzz/fuzz_targets/`)
//! needs a nightly compiler this project does not build with, so on stable each target is a
//! seeded mutation loop over the committed corpus (`tier2-daemon/fuzz/corpus/TARGET/`): bit
//! flips, byte writes, inserted and deleted runs, splices of two seeds, truncation. Both run
//! the same checks (`fuzz/checks.rs`). A target fails on a panic (the input is saved to
//! `target/fuzz-failures/`) or on a broken invariant.
//!
//! `cargo test` runs a few hundred inputs per target; `FUZZ_SECONDS=60` runs each for a minute
//! (CI), `FUZZ_SECONDS=3600 FUZZ_SEED=7 cargo test --release -p tier2-daemon --test fuzz`
//! for a long run (docs/hardening.md).

#[path = "../fuzz/checks.rs"]
mod checks;

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn corpus(target: &str) -> Vec<Vec<u8>> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fuzz/corpus")
        .join(target);
    let mut seeds: Vec<(PathBuf, Vec<u8>)> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| {
            let p = e.unwrap().path();
            let b = std::fs::read(&p).unwrap();
            (p, b)
        })
        .collect();
    seeds.sort();
    assert!(!seeds.is_empty(), "no seeds in {}", dir.display());
    seeds.into_iter().map(|(_, b)| b).collect()
}

fn mutate(rng: &mut ChaCha8Rng, seeds: &[Vec<u8>]) -> Vec<u8> {
    let mut b = seeds[rng.gen_range(0..seeds.len())].clone();
    for _ in 0..rng.gen_range(1..8) {
        let len = b.len();
        match rng.gen_range(0..7) {
            0 if len > 0 => {
                let i = rng.gen_range(0..len);
                b[i] ^= 1 << rng.gen_range(0..8);
            }
            1 if len > 0 => {
                let i = rng.gen_range(0..len);
                // Interesting bytes: limits and format characters.
                const BYTES: &[u8] = &[0, 0xff, 0x7f, 0x80, b',', b'\n', b'"', b'[', b'{', b'='];
                b[i] = if rng.gen_bool(0.5) {
                    BYTES[rng.gen_range(0..BYTES.len())]
                } else {
                    rng.gen()
                };
            }
            2 => {
                let i = rng.gen_range(0..=len);
                let n = rng.gen_range(1..64);
                let run: Vec<u8> = (0..n).map(|_| rng.gen()).collect();
                b.splice(i..i, run);
            }
            3 if len > 1 => {
                let i = rng.gen_range(0..len);
                let j = rng.gen_range(i..=len.min(i + 256));
                b.drain(i..j);
            }
            4 if len > 1 => {
                let i = rng.gen_range(0..len);
                let j = rng.gen_range(i..=len.min(i + 256));
                let copy = b[i..j].to_vec();
                let k = rng.gen_range(0..=b.len());
                b.splice(k..k, copy);
            }
            5 => {
                let other = &seeds[rng.gen_range(0..seeds.len())];
                let cut = rng.gen_range(0..=b.len());
                let from = rng.gen_range(0..=other.len());
                b.truncate(cut);
                b.extend_from_slice(&other[from..]);
            }
            6 if len > 0 => b.truncate(rng.gen_range(0..len)),
            _ => {}
        }
    }
    b
}

/// Run `check` on the seeds, then on mutants until the budget is spent; returns inputs run.
fn fuzz(target: &str, default_cases: u64, check: impl Fn(&[u8])) -> u64 {
    let seeds = corpus(target);
    let seed: u64 = std::env::var("FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    let budget = std::env::var("FUZZ_SECONDS")
        .ok()
        .and_then(|s| s.parse::<f64>().ok())
        .map(Duration::from_secs_f64);
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ target.len() as u64);
    let start = Instant::now();
    let mut n = 0u64;
    loop {
        let input = if (n as usize) < seeds.len() {
            seeds[n as usize].clone()
        } else {
            mutate(&mut rng, &seeds)
        };
        if catch_unwind(AssertUnwindSafe(|| check(&input))).is_err() {
            let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/fuzz-failures");
            std::fs::create_dir_all(&dir).unwrap();
            let file = dir.join(format!("{target}-seed{seed}-{n}.bin"));
            std::fs::write(&file, &input).unwrap();
            panic!("{target}: input {n} failed; saved to {}", file.display());
        }
        n += 1;
        let done = match budget {
            Some(b) => start.elapsed() >= b,
            None => n >= default_cases,
        };
        if done {
            break;
        }
    }
    eprintln!(
        "fuzz {target}: {n} inputs in {:.1} s (seed {seed})",
        start.elapsed().as_secs_f64()
    );
    n
}

#[test]
fn fuzz_frame_decoder() {
    fuzz("frames", 3000, checks::frames);
}

#[test]
fn fuzz_imu_csv_reader() {
    fuzz("csv", 3000, checks::csv);
}

#[test]
fn fuzz_config_and_calibration_loaders() {
    fuzz("config", 2000, checks::config);
    fuzz("calibration", 2000, checks::calibration);
}

#[test]
fn fuzz_live_requests() {
    fuzz("live", 5000, checks::live);
}

#[test]
fn fuzz_recording_reader() {
    fuzz("recording", 300, checks::recording);
}
