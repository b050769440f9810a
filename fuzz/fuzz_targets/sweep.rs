//! Fuzz target `sweep`: see `fhsim::fuzz_entry::sweep`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| fhsim::fuzz_entry::sweep(data));
