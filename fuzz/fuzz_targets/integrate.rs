//! Fuzz target `integrate`: the body is `footprint_core::fuzzing::integrate_rect`, which the
//! regression replay (`core/tests/regression.rs`) runs on every file under
//! `tests/regression/integrate/`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| footprint_core::fuzzing::integrate_rect(data));
