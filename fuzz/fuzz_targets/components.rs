//! Fuzz target `components`: see `fhsim::fuzz_entry::components`, which panics when an invariant breaks.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    fhsim::fuzz_entry::components(data);
});
