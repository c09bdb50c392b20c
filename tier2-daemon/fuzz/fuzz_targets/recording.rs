//! libFuzzer target `recording` (`cargo +nightly fuzz run recording` in tier2-daemon/); the check is
//! `checks::recording`, the same one tests/fuzz.rs runs on stable.
#![no_main]

#[path = "../checks.rs"]
mod checks;

libfuzzer_sys::fuzz_target!(|data: &[u8]| checks::recording(data));
