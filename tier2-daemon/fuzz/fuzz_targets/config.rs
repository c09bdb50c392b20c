//! libFuzzer target `config` (`cargo +nightly fuzz run config` in tier2-daemon/); the check is
//! `checks::config`, the same one tests/fuzz.rs runs on stable.
#![no_main]

#[path = "../checks.rs"]
mod checks;

libfuzzer_sys::fuzz_target!(|data: &[u8]| checks::config(data));
