//! `cargo fuzz run scenario_yaml`: see [`ftc_fuzz::scenario_yaml`].
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| ftc_fuzz::scenario_yaml(data));
