//! libFuzzer target `calibration` (`cargo +nightly fuzz run calibration` in tier2-daemon/); the check is
//! `checks::calibration`, the same one tests/fuzz.rs runs on stable.
#![no_main]

#[path = "../checks.rs"]
mod checks;

libfuzzer_sys::fuzz_target!(|data: &[u8]| checks::calibration(data));
