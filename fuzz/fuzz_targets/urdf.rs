//! `cargo fuzz run urdf`: see [`ftc_fuzz::urdf`].
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| ftc_fuzz::urdf(data));
