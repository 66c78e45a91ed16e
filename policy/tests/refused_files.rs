//! Every kind of bad policy file is refused at load with its own error, and
//! the valid fixture loads, matches torch and acts deterministically.
//!
//! The fixtures (tests/fixtures/*.onnx) are written by
//! `tests/fixtures/make_fixtures.py`; they carry the fixed task version
//! [`FIXTURE_TASK_VERSION`] so that edits of assets/task.yaml leave them valid.

use std::path::{Path, PathBuf};

use ftc_core::config::TaskConfig;
use ftc_policy::{OnnxPolicy, PolicyError};

/// The task version the fixtures were exported with (make_fixtures.py).
const FIXTURE_TASK_VERSION: &str = "task-fnv1a64:f1x7ure0f1x7ure0";

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

fn load(name: &str) -> Result<OnnxPolicy, PolicyError> {
    let cfg = TaskConfig::shipped().unwrap();
    OnnxPolicy::load(fixture(name), &cfg, FIXTURE_TASK_VERSION)
}

/// Loads `name`, expects an error, and checks its message names the file.
fn refused(name: &str) -> PolicyError {
    let e = load(name).expect_err(name);
    assert!(
        e.to_string().contains(name),
        "{name}: message lacks the file: {e}"
    );
    e
}

#[test]
fn missing_file() {
    assert!(matches!(
        refused("no_such_policy.onnx"),
        PolicyError::Io { .. }
    ));
}

#[test]
fn empty_file() {
    assert!(matches!(refused("empty.onnx"), PolicyError::Empty { .. }));
}

#[test]
fn truncated_file() {
    let e = refused("truncated.onnx");
    // Half of valid.onnx (make_fixtures.py), its length in the error.
    let half = std::fs::metadata(fixture("valid.onnx")).unwrap().len() as usize / 2;
    assert!(
        matches!(e, PolicyError::NotOnnx { len, .. } if len == half),
        "{e}"
    );
}

#[test]
fn random_bytes() {
    let e = refused("random_bytes.onnx");
    assert!(matches!(e, PolicyError::NotOnnx { len: 2048, .. }), "{e}");
}

#[test]
fn no_metadata() {
    let e = refused("no_metadata.onnx");
    assert!(
        matches!(
            e,
            PolicyError::MissingMetadata {
                key: "contract_version",
                ..
            }
        ),
        "{e}"
    );
}

/// A symbolic batch with the wrong width would load and fail only when run
/// (docs/facts.md §7): it must be refused at load, on the declared shape.
#[test]
fn input_width_24() {
    let e = refused("wrong_input_24.onnx");
    match &e {
        PolicyError::Shape {
            what: "input",
            name,
            found,
            ..
        } => {
            assert_eq!(name, "obs");
            assert_eq!(found, "[batch, 24]");
        }
        _ => panic!("{e}"),
    }
}

#[test]
fn output_width_8() {
    let e = refused("wrong_output_8.onnx");
    match &e {
        PolicyError::Shape {
            what: "output",
            found,
            ..
        } => assert_eq!(found, "[batch, 8]"),
        _ => panic!("{e}"),
    }
}

#[test]
fn float64_input() {
    let e = refused("float64_input.onnx");
    assert!(
        matches!(e, PolicyError::DataType { what: "input", ref found, .. } if found == "double"),
        "{e}"
    );
}

#[test]
fn other_joint_order() {
    let e = refused("joint_order.onnx");
    match &e {
        PolicyError::JointNames {
            index,
            policy,
            task,
            ..
        } => {
            assert_eq!(*index, 2);
            assert_eq!(policy[2], "panda_joint4");
            assert_eq!(task[2], "panda_joint3");
            assert!(
                e.to_string()
                    .contains(r#"("panda_joint4" vs the task's "panda_joint3")"#),
                "{e}"
            );
        }
        _ => panic!("{e}"),
    }
}

#[test]
fn other_task_version() {
    let e = refused("other_task.onnx");
    match &e {
        PolicyError::TaskVersion { policy, task, .. } => {
            assert_eq!(policy, "task-fnv1a64:0123456789abcdef");
            assert_eq!(task, FIXTURE_TASK_VERSION);
        }
        _ => panic!("{e}"),
    }
}

/// The valid fixture against the real version of the shipped task file:
/// refused, since the fixtures carry a fixed version.
#[test]
fn fixture_against_the_shipped_task_version() {
    let task_file = ftc_core::assets::asset("task.yaml");
    let cfg = TaskConfig::from_file(&task_file).unwrap();
    let v = ftc_policy::task_version_of_file(&task_file).unwrap();
    let prefix = ftc_policy::TASK_VERSION_PREFIX;
    assert!(v.starts_with(prefix) && v.len() == prefix.len() + 16, "{v}");
    let e = OnnxPolicy::load(fixture("valid.onnx"), &cfg, &v).unwrap_err();
    assert!(matches!(e, PolicyError::TaskVersion { .. }), "{e}");
}

#[test]
fn nan_producing_model() {
    let e = refused("nan_output.onnx");
    match &e {
        PolicyError::Probe {
            probe: "zeros",
            value,
            ..
        } => assert!(value.is_nan()),
        _ => panic!("{e}"),
    }
}

#[test]
fn actions_outside_unit_range() {
    let e = refused("out_of_range.onnx");
    match &e {
        PolicyError::Probe { value, .. } => assert!(value.abs() > 1.0, "{e}"),
        _ => panic!("{e}"),
    }
}

#[test]
fn valid_policy_loads_with_its_contract_and_hash() {
    let p = load("valid.onnx").unwrap();
    assert_eq!(p.input_name(), "obs");
    assert_eq!(p.output_name(), "action");
    assert_eq!(p.contract().obs_dim, 23);
    assert_eq!(p.contract().joint_names[2], "panda_joint3");
    assert_eq!(p.contract().trained_with["fixture"], true);
    assert_eq!(p.sha256().len(), 64);
    assert!(p.load_time().as_nanos() > 0);
}

#[derive(serde::Deserialize)]
struct Expected {
    obs: Vec<[f32; 23]>,
    action: Vec<[f32; 9]>,
}

#[test]
fn valid_policy_matches_torch_and_repeats_bit_for_bit() {
    let expected: Expected =
        serde_json::from_str(&std::fs::read_to_string(fixture("valid_expected.json")).unwrap())
            .unwrap();
    let mut a = load("valid.onnx").unwrap();
    let mut b = load("valid.onnx").unwrap();
    let mut c = a.clone();
    for (obs, want) in expected.obs.iter().zip(&expected.action) {
        let (mut x, mut y, mut z) = ([0.0f32; 9], [0.0f32; 9], [0.0f32; 9]);
        a.act(obs, &mut x).unwrap();
        for (got, want) in x.iter().zip(want) {
            assert!((got - want).abs() < 1e-5, "tract {x:?} vs torch {want:?}");
        }
        for _ in 0..3 {
            b.act(obs, &mut y).unwrap();
            c.act(obs, &mut z).unwrap();
            assert_eq!(x.map(f32::to_bits), y.map(f32::to_bits));
            assert_eq!(x.map(f32::to_bits), z.map(f32::to_bits));
        }
    }
}

#[test]
fn non_finite_observations_are_refused_before_inference() {
    let mut p = load("valid.onnx").unwrap();
    let mut out = [7.0f32; 9];
    for (i, v) in [(0, f32::NAN), (21, f32::INFINITY), (22, f32::NEG_INFINITY)] {
        let mut obs = [0.0f32; 23];
        obs[i] = v;
        match p.act(&obs, &mut out) {
            Err(PolicyError::ObservationNotFinite { index, .. }) => assert_eq!(index, i),
            other => panic!("{other:?}"),
        }
        assert_eq!(out, [7.0; 9], "out must be left as it was");
    }
    // And the policy still works afterwards.
    p.act(&[0.0; 23], &mut out).unwrap();
    assert!(out.iter().all(|a| a.abs() <= 1.0));
}
