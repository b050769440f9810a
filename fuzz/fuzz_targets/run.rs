//! Fuzz target `run`: see `fhsim::fuzz_entry::run`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| fhsim::fuzz_entry::run(data));
