//! `cargo fuzz run joint_command`: see [`ftc_fuzz::joint_command`].
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| ftc_fuzz::joint_command(data));
