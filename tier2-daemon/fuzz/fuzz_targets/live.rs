//! libFuzzer target `live` (`cargo +nightly fuzz run live` in tier2-daemon/); the check is
//! `checks::live`, the same one tests/fuzz.rs runs on stable.
#![no_main]

#[path = "../checks.rs"]
mod checks;

libfuzzer_sys::fuzz_target!(|data: &[u8]| checks::live(data));
