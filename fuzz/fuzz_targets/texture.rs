//! Fuzz target `texture`: the body is `footprint_core::fuzzing::texture`, which the regression
//! replay (`core/tests/regression.rs`) runs on every file under `tests/regression/texture/`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| footprint_core::fuzzing::texture(data));
