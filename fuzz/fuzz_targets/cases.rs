//! Fuzz target `cases`: see `fhsim::fuzz_entry::cases`, which panics when an invariant breaks.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    fhsim::fuzz_entry::cases(data);
});
