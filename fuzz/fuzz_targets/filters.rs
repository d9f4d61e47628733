//! Fuzz target `filters`: the body is `footprint_core::fuzzing::filters`, which the regression
//! replay (`core/tests/regression.rs`) runs on every file under `tests/regression/filters/`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| footprint_core::fuzzing::filters(data));
