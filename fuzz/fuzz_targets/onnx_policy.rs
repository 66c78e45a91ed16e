//! `cargo fuzz run onnx_policy`: see [`ftc_fuzz::onnx_policy`].
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| ftc_fuzz::onnx_policy(data));
