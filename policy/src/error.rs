//! [`PolicyError`]: every way a policy file can be refused, at load or while
//! it runs. Each variant carries the offending values (the policy's and the
//! task's side of a mismatch) and, for load-time errors, the file.

use std::path::PathBuf;

/// Why a policy was refused, at load or at a control step.
#[derive(Debug, thiserror::Error)]
pub enum PolicyError {
    // ----------------------------------------------------------------- the file
    /// The file could not be read.
    #[error("policy {path}: cannot read it: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The file is empty (an interrupted copy or export).
    #[error("policy {path}: the file is empty (0 bytes), not an ONNX model")]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// The bytes are not an ONNX `ModelProto` (truncated, or not ONNX at all).
    #[error(
        "policy {path}: not a readable ONNX model ({len} bytes; truncated or not ONNX): {reason}"
    )]
    NotOnnx {
        /// The file.
        path: PathBuf,
        /// Its size in bytes.
        len: usize,
        /// The decoder's complaint.
        reason: String,
    },
    /// tract could not translate, type or optimise the graph.
    #[error("policy {path}: tract failed while {stage}: {reason}")]
    Tract {
        /// The file.
        path: PathBuf,
        /// What was being done (`parsing the graph`, `optimising`, ...).
        stage: &'static str,
        /// tract's error chain.
        reason: String,
    },

    // ---------------------------------------------------------- the metadata
    /// A contract key is missing from the ONNX metadata_props.
    #[error("policy {path}: metadata key {key:?} is missing (present: {present}); exported by an old trainer?")]
    MissingMetadata {
        /// The file.
        path: PathBuf,
        /// The key.
        key: &'static str,
        /// The keys the file does have, comma-separated.
        present: String,
    },
    /// A contract value could not be parsed.
    #[error("policy {path}: metadata {key:?} = {value:?} is malformed: {reason}")]
    BadMetadata {
        /// The file.
        path: PathBuf,
        /// The key.
        key: &'static str,
        /// The value as stored.
        value: String,
        /// Why it is refused.
        reason: String,
    },

    // ------------------------------------------- the contract against the task
    /// The policy speaks another contract version.
    #[error("policy {path}: contract version {policy:?}, this runtime reads {runtime:?}")]
    ContractVersion {
        /// The file.
        path: PathBuf,
        /// The policy's.
        policy: String,
        /// This crate's ([`crate::CONTRACT_VERSION`]).
        runtime: String,
    },
    /// The policy was trained on another task definition.
    #[error("policy {path}: trained on task {policy}, but the task file here is {task} (retrain, or run with the task file it was trained on)")]
    TaskVersion {
        /// The file.
        path: PathBuf,
        /// The policy's `task_version`.
        policy: String,
        /// The version of the task file in use.
        task: String,
    },
    /// A residual policy's base controller runs with other IK settings here.
    #[error("policy {path}: its residual base was trained with IK settings {policy}, but assets/controllers/ik_baseline.yaml here is {here} (retrain, or restore the settings it was trained with)")]
    ResidualBaseConfig {
        /// The file.
        path: PathBuf,
        /// The policy's `residual_base_config`.
        policy: String,
        /// The version of the IK settings in use.
        here: String,
    },
    /// Input length differs.
    #[error(
        "policy {path}: input length {policy}, but the task's observation with the policy's \
         history_frames gives {task}"
    )]
    ObsDim {
        /// The file.
        path: PathBuf,
        /// The policy's.
        policy: usize,
        /// The task's.
        task: usize,
    },
    /// Action length differs.
    #[error("policy {path}: action length {policy}, the task's is {task}")]
    ActionDim {
        /// The file.
        path: PathBuf,
        /// The policy's.
        policy: usize,
        /// The task's.
        task: usize,
    },
    /// Joint names or their order differ.
    #[error("policy {path}: joint order differs at index {index} ({:?} vs the task's {:?}); policy {policy:?}, task {task:?}", at(.policy, *.index), at(.task, *.index))]
    JointNames {
        /// The file.
        path: PathBuf,
        /// First index that differs.
        index: usize,
        /// The policy's whole list.
        policy: Vec<String>,
        /// The task's whole list.
        task: Vec<String>,
    },
    /// Action scale differs.
    #[error("policy {path}: action_scale {policy}, the task's is {task}")]
    ActionScale {
        /// The file.
        path: PathBuf,
        /// The policy's.
        policy: f64,
        /// The task's.
        task: f64,
    },
    /// Control period differs.
    #[error("policy {path}: control period {policy} s, the task's is {task} s")]
    ControlPeriod {
        /// The file.
        path: PathBuf,
        /// The policy's, s.
        policy: f64,
        /// The task's, s.
        task: f64,
    },
    /// Action clip differs (checked when the policy states it).
    #[error("policy {path}: action_clip {policy}, the task's is {task}")]
    ActionClip {
        /// The file.
        path: PathBuf,
        /// The policy's.
        policy: f64,
        /// The task's.
        task: f64,
    },
    /// Per-joint speed scales differ (checked when the policy states them).
    #[error("policy {path}: speed scale of joint {index} is {policy}, the task's is {task}")]
    SpeedScale {
        /// The file.
        path: PathBuf,
        /// Joint index.
        index: usize,
        /// The policy's.
        policy: f64,
        /// The task's.
        task: f64,
    },
    /// The observation layout differs from the task's (term order, sizes, clip, scales).
    #[error("policy {path}: observation layout: {field} is {policy}, the task's is {task}")]
    ObsLayout {
        /// The file.
        path: PathBuf,
        /// Which part (`terms[1].name`, `clip`, ...).
        field: String,
        /// The policy's value.
        policy: String,
        /// The task's value.
        task: String,
    },
    /// A joint's limits used to scale the observation differ from the robot's.
    #[error("policy {path}: joint {joint} was scaled with limits [{policy_lower}, {policy_upper}] in training, the robot's are [{lower}, {upper}]")]
    JointLimits {
        /// The file.
        path: PathBuf,
        /// The joint's name.
        joint: String,
        /// The policy's lower limit.
        policy_lower: f64,
        /// The policy's upper limit.
        policy_upper: f64,
        /// The robot's lower limit.
        lower: f64,
        /// The robot's upper limit.
        upper: f64,
    },

    // --------------------------------------------------------------- the graph
    /// The graph's inputs or outputs are not one tensor each.
    #[error("policy {path}: the graph has {found} {what}, a policy has exactly 1")]
    TensorCount {
        /// The file.
        path: PathBuf,
        /// `inputs` or `outputs`.
        what: &'static str,
        /// How many it has.
        found: usize,
    },
    /// A graph input's or output's declared shape is wrong (e.g. `[batch, 24]`).
    #[error("policy {path}: {what} {name:?} has shape {found}, expected {expected}")]
    Shape {
        /// The file.
        path: PathBuf,
        /// `input` or `output`.
        what: &'static str,
        /// The tensor's name.
        name: String,
        /// Its shape as declared (or as tract inferred it).
        found: String,
        /// The shape required.
        expected: String,
    },
    /// A graph input or output is not float32.
    #[error("policy {path}: {what} {name:?} has element type {found}, expected float32")]
    DataType {
        /// The file.
        path: PathBuf,
        /// `input` or `output`.
        what: &'static str,
        /// The tensor's name.
        name: String,
        /// The type found.
        found: String,
    },
    /// A weight stored in the file (an initializer or a `Constant`) is NaN or
    /// infinite (tract's Tanh would hide a NaN from the probes).
    #[error("policy {path}: weight {tensor:?} holds {value} at index {index}; a network with NaN or infinite weights is refused (did training diverge?)")]
    NonFiniteWeight {
        /// The file.
        path: PathBuf,
        /// The initializer's name (or the `Constant` node's output).
        tensor: String,
        /// Index of the first non-finite value in it (row-major).
        index: usize,
        /// The value.
        value: f64,
    },
    /// A probe observation gave a non-finite or out-of-range action.
    #[error("policy {path}: probe {probe:?} gave action[{index}] = {value} (must be finite and within [-1, 1])")]
    Probe {
        /// The file.
        path: PathBuf,
        /// The probe's name.
        probe: &'static str,
        /// Index of the first bad action value.
        index: usize,
        /// The value.
        value: f32,
    },

    /// ftc-core could not load the task (its file, its URDFs: for the task
    /// version or the observation model).
    #[error("loading the task: {0}")]
    Core(#[from] ftc_core::CoreError),

    // ---------------------------------------------------------- at run time
    /// An observation held a NaN or infinity; it was not passed to the network.
    #[error("observation[{index}] is not finite ({value}); refused before inference")]
    ObservationNotFinite {
        /// Index of the first non-finite value.
        index: usize,
        /// The value.
        value: f32,
    },
    /// An input of another length than the policy takes.
    #[error("the policy takes {expected} input values, got {found}")]
    InputLength {
        /// Values given.
        found: usize,
        /// Values the policy takes.
        expected: usize,
    },
    /// The network returned a NaN or infinity.
    #[error("action[{index}] is not finite ({value})")]
    ActionNotFinite {
        /// Index of the first non-finite value.
        index: usize,
        /// The value.
        value: f32,
    },
    /// tract failed while running the network.
    #[error("inference failed: {reason}")]
    Inference {
        /// tract's error chain.
        reason: String,
    },
}

/// The name at `i`, or "" past the end of the list.
fn at(names: &[String], i: usize) -> &str {
    names.get(i).map_or("", String::as_str)
}

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, PolicyError>;
