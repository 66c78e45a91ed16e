//! Controllers by name, for the evaluation: an IK mode of ftc-core or a
//! trained policy file (`*.onnx`). The one place that turns `--controller`
//! into something that drives the arm, for `ftc eval`/`report` and the
//! Python binding's evaluation (Ray workers).

use std::path::Path;
use std::sync::{Arc, Mutex};

use ftc_core::config::TaskConfig;
use ftc_core::controller::{Controller, IkBaseline, IkBaselineConfig, IkMode};
use ftc_core::report::ControllerSpec;

use crate::{OnnxPolicy, PolicyController, Result};

/// Whether `name` names a policy file rather than an IK mode.
pub fn is_policy_file(name: &str) -> bool {
    name.ends_with(".onnx")
}

/// The policy at `path`, checked against the task `cfg` read from `task_file`
/// (its version is the parsed task's and both URDFs', as the trainer hashed it).
pub fn policy_controller(
    cfg: &Arc<TaskConfig>,
    task_file: &Path,
    path: &str,
) -> Result<PolicyController> {
    let version = crate::task_version_of_file(task_file)?;
    let policy = OnnxPolicy::load(path, cfg, &version)?;
    PolicyController::new(policy, Arc::clone(cfg))
}

/// A controller for the evaluation. A policy file is loaded and checked once
/// (here), and each worker gets a clone: the shared optimised plan, its own
/// run state. An IK mode is built per worker.
pub fn controller_spec(
    cfg: &Arc<TaskConfig>,
    task_file: &Path,
    name: &str,
) -> Result<ControllerSpec<'static>> {
    if is_policy_file(name) {
        return Ok(policy_spec(name, policy_controller(cfg, task_file, name)?));
    }
    let mode = IkMode::from_name(name)?;
    let ik = IkBaselineConfig::shipped()?;
    let cfg = Arc::clone(cfg);
    Ok(ControllerSpec {
        name: name.to_owned(),
        oracle: mode.is_oracle(),
        make: Box::new(move || {
            Ok(
                Box::new(IkBaseline::new(mode, ik.clone(), Arc::clone(&cfg))?)
                    as Box<dyn Controller>,
            )
        }),
    })
}

/// The evaluation's controller of a loaded policy: per worker, a controller
/// of its own around a clone of the policy (the shared optimised plan).
pub fn policy_spec(name: &str, policy: PolicyController) -> ControllerSpec<'static> {
    let shared = Mutex::new((policy.policy().clone(), policy.task()));
    let file = name.to_owned();
    ControllerSpec {
        name: name.to_owned(),
        oracle: false,
        make: Box::new(move || {
            let (p, task) = &*shared.lock().unwrap_or_else(|e| e.into_inner());
            let c = PolicyController::new(p.clone(), Arc::clone(task)).map_err(|e| {
                ftc_core::CoreError::InvalidValue {
                    field: "policy".into(),
                    value: file.clone(),
                    reason: e.to_string(),
                }
            })?;
            Ok(Box::new(c) as Box<dyn Controller>)
        }),
    }
}
