//! libFuzzer target `frames` (`cargo +nightly fuzz run frames` in tier2-daemon/); the check is
//! `checks::frames`, the same one tests/fuzz.rs runs on stable.
#![no_main]

#[path = "../checks.rs"]
mod checks;

libfuzzer_sys::fuzz_target!(|data: &[u8]| checks::frames(data));
