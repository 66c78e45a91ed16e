//! `OnnxPolicy::load` on the committed fuzz seeds (`fuzz/seeds/onnx_policy/`,
//! copies of the fixtures) and 1,200 seeded mutations of them, plus every
//! truncation of the valid fixture at 64-byte steps: each file loads (and
//! then acts) or is refused with an error naming the file, never a panic.
//!
//! The stable-Rust, CI-sized counterpart of `cargo fuzz run onnx_policy`
//! (`fuzz/`, same check as `fuzz/src/lib.rs`).

use std::path::{Path, PathBuf};

use ftc_core::{
    config::TaskConfig,
    task::{ACTION_DIM, OBS_DIM},
};
use ftc_policy::OnnxPolicy;

#[path = "../../fuzz/mutate.rs"]
mod mutate;

/// The task version the fixtures were exported with (make_fixtures.py).
const FIXTURE_TASK_VERSION: &str = "task-fnv1a64:f1x7ure0f1x7ure0";
const INPUTS: usize = 1200;

fn seeds() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz/seeds/onnx_policy")
}

/// Loads `bytes` as the policy file `path`; an accepted policy acts on a
/// zero observation. Returns whether it loaded.
fn load_or_refuse(path: &Path, bytes: &[u8], cfg: &TaskConfig) -> bool {
    std::fs::write(path, bytes).unwrap();
    match OnnxPolicy::load(path, cfg, FIXTURE_TASK_VERSION) {
        Ok(mut policy) => {
            let mut act = [0.0_f32; ACTION_DIM];
            if let Err(e) = policy.act(&[0.0; OBS_DIM], &mut act) {
                assert!(!e.to_string().trim().is_empty());
            }
            true
        }
        Err(e) => {
            let msg = e.to_string();
            let name = path.file_name().unwrap().to_string_lossy();
            assert!(
                msg.contains(name.as_ref()),
                "error does not name the file: {msg}"
            );
            false
        }
    }
}

#[test]
fn mutated_policy_files_load_or_are_refused_naming_the_file() {
    let cfg = TaskConfig::shipped().unwrap();
    let dir = std::env::temp_dir().join(format!("ftc-onnx-replay-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("fuzz_policy.onnx");
    let (mut loaded, mut refused) = (0, 0);
    mutate::replay(&seeds(), INPUTS, 0x0ae1, &dir.join("failures"), |data| {
        if load_or_refuse(&path, data, &cfg) {
            loaded += 1;
        } else {
            refused += 1;
        }
    });
    // The seeds include the valid fixture: at least it loads.
    assert!(
        loaded >= 1 && refused > INPUTS / 2,
        "{loaded} loaded, {refused} refused"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn every_truncation_of_a_valid_policy_is_refused() {
    let cfg = TaskConfig::shipped().unwrap();
    let valid = std::fs::read(seeds().join("valid.onnx")).unwrap();
    let dir = std::env::temp_dir().join(format!("ftc-onnx-trunc-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("truncated_policy.onnx");
    for len in (0..valid.len()).step_by(64) {
        let caught = std::panic::catch_unwind(|| load_or_refuse(&path, &valid[..len], &cfg));
        match caught {
            Ok(loaded) => assert!(!loaded, "the first {len} bytes loaded as a policy"),
            Err(_) => panic!(
                "the first {len} of {} bytes panicked the loader",
                valid.len()
            ),
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Found by `cargo fuzz run onnx_policy`: a graph whose output no node
/// produces made tract panic while parsing; it is refused now.
#[test]
fn a_graph_output_that_nothing_produces_is_refused() {
    let cfg = TaskConfig::shipped().unwrap();
    let path = seeds().join("regression_output_produced_by_nothing.onnx");
    let e = OnnxPolicy::load(&path, &cfg, FIXTURE_TASK_VERSION).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("regression_output_produced_by_nothing.onnx")
            && msg.contains("is produced by no node, input or initializer"),
        "{msg}"
    );
}
