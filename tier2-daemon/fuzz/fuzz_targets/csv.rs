//! libFuzzer target `csv` (`cargo +nightly fuzz run csv` in tier2-daemon/); the check is
//! `checks::csv`, the same one tests/fuzz.rs runs on stable.
#![no_main]

#[path = "../checks.rs"]
mod checks;

libfuzzer_sys::fuzz_target!(|data: &[u8]| checks::csv(data));
