//! Fuzz target `gltf`: the body is `footprint_core::fuzzing::gltf`, which the regression
//! replay (`core/tests/regression.rs`) runs on every file under `tests/regression/gltf/`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| footprint_core::fuzzing::gltf(data));
