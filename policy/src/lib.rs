//! Trained PPO policies for ftc, run in-process.
//!
//! A policy is an ONNX file exported by `training/ppo.py` (input `obs`
//! `[batch, 23]` float32, output `action` `[batch, 9]` float32 in [-1, 1])
//! whose `metadata_props` carry its deployment contract: contract and task
//! versions, dimensions, joint order, action scale, control period,
//! observation layout and how it was trained.
//!
//! - [`PolicyContract`]: the contract, parsed, and its check against the task.
//! - [`OnnxPolicy`]: the file loaded with tract, checked (contract, graph
//!   shapes and types, probe observations) and optimised for batch 1.
//! - [`PolicyController`]: an [`ftc_core::controller::Controller`] that
//!   observes through ftc-core's `ObservationModel`, acts, and applies the
//!   task's action mapping to its own joint targets.
//!
//! ```no_run
//! use std::sync::Arc;
//! use ftc_core::config::TaskConfig;
//! use ftc_policy::{task_version_of_file, OnnxPolicy, PolicyController};
//!
//! let task_file = ftc_core::assets::asset("task.yaml");
//! let cfg = Arc::new(TaskConfig::from_file(&task_file)?);
//! let policy = OnnxPolicy::load("policies/best.onnx", &cfg, &task_version_of_file(&task_file)?)?;
//! let controller = PolicyController::new(policy, cfg)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]

mod contract;
mod controller;
pub mod controllers;
mod error;
mod onnx_policy;

pub use contract::{
    action_mapping, contract_metadata, obs_layout, task_version_of_file, ObsLayout, ObsTerm,
    PolicyContract, ACTION_MAPPING, CONTRACT_VERSION, OBS_NORMALIZATION, OBS_TERMS,
    RESIDUAL_ACTION_MAPPING,
};
pub use controller::{PolicyController, StepOutcome};
pub use error::{PolicyError, Result};
pub use ftc_core::task::{task_version, TASK_VERSION_PREFIX};
pub use onnx_policy::{OnnxPolicy, PROBE_TOLERANCE};
