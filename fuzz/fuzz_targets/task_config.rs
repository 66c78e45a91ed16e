//! `cargo fuzz run task_config`: see [`ftc_fuzz::task_config`].
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| ftc_fuzz::task_config(data));
