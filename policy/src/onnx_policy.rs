//! [`OnnxPolicy`]: a policy file loaded, checked and optimised with tract,
//! run one observation at a time.
//!
//! What `load` refuses, in order (each with its own [`PolicyError`]):
//! an unreadable, empty, truncated or non-ONNX file; a missing or mismatched
//! contract ([`PolicyContract::check_against`]); a graph whose one input is
//! not float32 `[batch or 1, N]` (N = the contract's input length: 23, or
//! its history's `frames × 32`) or whose one output is not float32
//! `[batch or 1, 9]` (checked on the declared shapes *and* on what tract
//! infers once the input is pinned: a model with a symbolic batch and the
//! wrong width would otherwise load and fail only when run, docs/facts.md §7); a
//! graph with a NaN or infinite weight (initializer or `Constant`, float32 or
//! float64: tract's Tanh turns NaN into a finite value, so the probes alone
//! miss it); and a graph whose action on fixed probe observations is
//! non-finite or outside [-1, 1].
//!
//! `act` refuses non-finite observations itself: tract's `Clip` turns NaN
//! into the lower bound, so a NaN would otherwise come back as a plausible
//! action (docs/facts.md §7).

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use ftc_core::config::TaskConfig;
use ftc_core::task::ACTION_DIM;
use sha2::{Digest, Sha256};
use tract_onnx::pb;
use tract_onnx::prelude::*;

use crate::contract::PolicyContract;
use crate::error::{PolicyError, Result};

/// How far past ±1 a probe's action may go (float rounding of a tanh).
pub const PROBE_TOLERANCE: f32 = 1e-5;

type Plan = TypedRunnableModel;
type State = TypedSimpleState;

/// A checked, optimised policy network: its input (23 observations, or the
/// history of its contract) in, 9 actions in [-1, 1] out, batch 1.
///
/// `Clone` shares the optimised plan and gives the clone its own run state
/// (one per controller; the evaluation runs one per worker thread).
#[derive(Debug)]
pub struct OnnxPolicy {
    path: PathBuf,
    contract: PolicyContract,
    sha256: String,
    load_time: Duration,
    input_name: String,
    output_name: String,
    plan: Arc<Plan>,
    state: State,
    /// The input tensor `[1, N]`, written in place each call while tract
    /// holds no other reference to it.
    input: Arc<Tensor>,
}

impl Clone for OnnxPolicy {
    fn clone(&self) -> Self {
        Self {
            path: self.path.clone(),
            contract: self.contract.clone(),
            sha256: self.sha256.clone(),
            load_time: self.load_time,
            input_name: self.input_name.clone(),
            output_name: self.output_name.clone(),
            plan: Arc::clone(&self.plan),
            state: self.state.clone(),
            input: Arc::new(self.input.as_ref().clone()),
        }
    }
}

/// Runs one tract stage on a file from outside, turning an error or a
/// panic inside tract (its parser and optimiser are not hardened against
/// malformed graphs) into [`PolicyError::Tract`] for `stage`, so a bad file
/// never takes the process down.
fn unpanicked<T>(
    path: &Path,
    stage: &'static str,
    f: impl FnOnce() -> TractResult<T>,
) -> Result<T> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(result) => result.map_err(tract_err(path, stage)),
        Err(payload) => Err(PolicyError::Tract {
            path: path.to_path_buf(),
            stage,
            reason: format!(
                "tract panicked: {}",
                payload
                    .downcast_ref::<String>()
                    .map(String::as_str)
                    .or_else(|| payload.downcast_ref::<&str>().copied())
                    .unwrap_or("(no message)")
            ),
        }),
    }
}

fn tract_err<'a>(
    path: &'a Path,
    stage: &'static str,
) -> impl FnOnce(TractError) -> PolicyError + 'a {
    move |e| PolicyError::Tract {
        path: path.to_path_buf(),
        stage,
        reason: format!("{e:#}"),
    }
}

/// The probe inputs of `dim` values: each must give a finite action within [-1, 1].
fn probes(cfg: &TaskConfig, dim: usize) -> [(&'static str, Vec<f32>); 5] {
    let clip = cfg.observation.clip as f32;
    let of = |f: &dyn Fn(usize) -> f32| (0..dim).map(f).collect::<Vec<f32>>();
    [
        ("zeros", vec![0.0; dim]),
        ("ones", vec![1.0; dim]),
        ("minus_ones", vec![-1.0; dim]),
        (
            "alternating_clip",
            of(&|i| if i % 2 == 0 { clip } else { -clip }),
        ),
        (
            "ramp",
            of(&|i| -1.0 + 2.0 * i as f32 / (dim.max(2) - 1) as f32),
        ),
    ]
}

/// The declared shape of a graph input or output, e.g. `[batch, 23]`, with
/// `None` for a dimension that is symbolic or unknown.
fn declared(v: &pb::ValueInfoProto) -> (Option<i32>, Option<Vec<Option<i64>>>, String) {
    use pb::tensor_shape_proto::dimension::Value as D;
    let Some(pb::type_proto::Value::TensorType(t)) =
        v.r#type.as_ref().and_then(|t| t.value.as_ref())
    else {
        return (None, None, "(no tensor type)".into());
    };
    let Some(shape) = &t.shape else {
        return (Some(t.elem_type), None, "(no shape)".into());
    };
    let dims: Vec<Option<i64>> = shape
        .dim
        .iter()
        .map(|d| match &d.value {
            Some(D::DimValue(n)) => Some(*n),
            _ => None,
        })
        .collect();
    let text = shape
        .dim
        .iter()
        .map(|d| match &d.value {
            Some(D::DimValue(n)) => n.to_string(),
            Some(D::DimParam(p)) => p.clone(),
            None => "?".into(),
        })
        .collect::<Vec<_>>()
        .join(", ");
    (Some(t.elem_type), Some(dims), format!("[{text}]"))
}

fn elem_type_name(t: i32) -> String {
    pb::tensor_proto::DataType::try_from(t)
        .map(|d| d.as_str_name().to_lowercase())
        .unwrap_or_else(|_| format!("type {t}"))
}

/// Checks a graph input or output: float32, rank 2, batch symbolic or 1,
/// width `width`.
/// The first NaN or infinity among the float weights the file stores
/// (initializers and `Constant` nodes, float32 or float64): the tensor's
/// name, the index in it and the value.
fn first_non_finite_weight(graph: &pb::GraphProto) -> Option<(String, usize, f64)> {
    const FLOAT: i32 = pb::tensor_proto::DataType::Float as i32;
    const DOUBLE: i32 = pb::tensor_proto::DataType::Double as i32;
    let first = |t: &pb::TensorProto| -> Option<(usize, f64)> {
        let values: Box<dyn Iterator<Item = f64>> = match t.data_type {
            FLOAT if t.raw_data.is_empty() => Box::new(t.float_data.iter().map(|&v| f64::from(v))),
            FLOAT => Box::new(
                t.raw_data
                    .chunks_exact(4)
                    .map(|b| f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]]))),
            ),
            DOUBLE if t.raw_data.is_empty() => Box::new(t.double_data.iter().copied()),
            DOUBLE => Box::new(
                t.raw_data
                    .chunks_exact(8)
                    .map(|b| f64::from_le_bytes(std::array::from_fn(|i| b[i]))),
            ),
            _ => return None,
        };
        values.enumerate().find(|(_, v)| !v.is_finite())
    };
    let constants = graph
        .node
        .iter()
        .filter(|n| n.op_type == "Constant")
        .flat_map(|n| {
            n.attribute
                .iter()
                .filter_map(move |a| a.t.as_ref().map(|t| (n, t)))
        })
        .map(|(n, t)| (n.output.first().unwrap_or(&n.name), t));
    graph
        .initializer
        .iter()
        .map(|t| (&t.name, t))
        .chain(constants)
        .find_map(|(name, t)| first(t).map(|(i, v)| (name.clone(), i, v)))
}

fn check_declared(
    path: &Path,
    what: &'static str,
    v: &pb::ValueInfoProto,
    width: usize,
) -> Result<()> {
    let (elem, dims, text) = declared(v);
    let shape_err = || PolicyError::Shape {
        path: path.to_path_buf(),
        what,
        name: v.name.clone(),
        found: text.clone(),
        expected: format!("[batch or 1, {width}]"),
    };
    match elem {
        Some(1) => {}
        Some(t) => {
            return Err(PolicyError::DataType {
                path: path.to_path_buf(),
                what,
                name: v.name.clone(),
                found: elem_type_name(t),
            })
        }
        None => return Err(shape_err()),
    }
    match dims.as_deref() {
        Some([batch, Some(w)]) if *w == width as i64 && matches!(batch, None | Some(1)) => Ok(()),
        _ => Err(shape_err()),
    }
}

/// The file's bytes and their SHA-256 (hex), or why it cannot be read.
fn read_policy_file(path: &Path) -> Result<(Vec<u8>, String)> {
    let bytes = std::fs::read(path).map_err(|source| PolicyError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    if bytes.is_empty() {
        return Err(PolicyError::Empty {
            path: path.to_path_buf(),
        });
    }
    let sha256 = Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    Ok((bytes, sha256))
}

/// The ONNX model in `bytes`, refused unless it decodes to a graph with
/// nodes.
fn decode_model(path: &Path, onnx: &tract_onnx::Onnx, bytes: &[u8]) -> Result<pb::ModelProto> {
    let not_onnx = |reason: String| PolicyError::NotOnnx {
        path: path.to_path_buf(),
        len: bytes.len(),
        reason,
    };
    let proto = onnx
        .proto_model_for_read(&mut &bytes[..])
        .map_err(|e| not_onnx(format!("{e:#}")))?;
    match &proto.graph {
        Some(g) if proto.ir_version > 0 && !g.node.is_empty() => Ok(proto),
        _ => Err(not_onnx(format!(
            "decodes to no model (ir_version {}, {} graph nodes)",
            proto.ir_version,
            proto.graph.as_ref().map_or(0, |g| g.node.len())
        ))),
    }
}

/// The graph's one input `[batch, input_dim]` and one output `[batch, 9]`
/// of f32, as declared, by name; also refuses an output nothing produces and
/// a non-finite weight.
fn check_interface(
    path: &Path,
    graph: &pb::GraphProto,
    input_dim: usize,
) -> Result<(String, String)> {
    // The declared inputs and outputs (older exporters list the
    // initializers among the inputs too).
    let inits: std::collections::HashSet<&str> =
        graph.initializer.iter().map(|t| t.name.as_str()).collect();
    let inputs: Vec<&pb::ValueInfoProto> = graph
        .input
        .iter()
        .filter(|v| !inits.contains(v.name.as_str()))
        .collect();
    for (what, n) in [("inputs", inputs.len()), ("outputs", graph.output.len())] {
        if n != 1 {
            return Err(PolicyError::TensorCount {
                path: path.to_path_buf(),
                what,
                found: n,
            });
        }
    }
    check_declared(path, "input", inputs[0], input_dim)?;
    check_declared(path, "output", &graph.output[0], ACTION_DIM)?;
    let input_name = inputs[0].name.clone();
    let output_name = graph.output[0].name.clone();

    // tract indexes its name table with the graph's output and panics if
    // nothing produces it (found by `cargo fuzz run onnx_policy`).
    let produced = graph
        .node
        .iter()
        .flat_map(|n| &n.output)
        .chain(graph.input.iter().map(|v| &v.name))
        .chain(graph.initializer.iter().map(|t| &t.name))
        .any(|name| *name == output_name);
    if !produced {
        return Err(PolicyError::Tract {
            path: path.to_path_buf(),
            stage: "parsing the graph",
            reason: format!(
                "the graph's output {output_name:?} is produced by no node, input or initializer"
            ),
        });
    }
    // tract's Tanh (like its Clip) turns NaN into a finite value, so a
    // network with NaN weights gives plausible actions on the probes.
    if let Some((tensor, index, value)) = first_non_finite_weight(graph) {
        return Err(PolicyError::NonFiniteWeight {
            path: path.to_path_buf(),
            tensor,
            index,
            value,
        });
    }
    Ok((input_name, output_name))
}

/// tract's plan of the model, typed with its input pinned to `[1, input_dim]`,
/// refused unless what tract infers for the output is f32 `[1, 9]`.
fn plan_model(
    path: &Path,
    onnx: &tract_onnx::Onnx,
    proto: &pb::ModelProto,
    output_name: &str,
    input_dim: usize,
) -> Result<Arc<Plan>> {
    let dir = path.parent().and_then(Path::to_str);
    let parsed = unpanicked(path, "parsing the graph", || onnx.parse(proto, dir))?;
    if !parsed.unresolved_inputs.is_empty() {
        return Err(PolicyError::Tract {
            path: path.to_path_buf(),
            stage: "parsing the graph",
            reason: format!("unresolved inputs {:?}", parsed.unresolved_inputs),
        });
    }
    let typed = unpanicked(
        path,
        "typing the graph with its input pinned to [1, N]",
        || {
            parsed
                .model
                .with_input_fact(0, f32::fact([1, input_dim]).into())?
                .into_typed()
        },
    )?;
    // What tract infers, whatever the file declared.
    let out = typed
        .output_fact(0)
        .map_err(tract_err(path, "reading the output's type"))?;
    if out.datum_type != f32::datum_type() {
        return Err(PolicyError::DataType {
            path: path.to_path_buf(),
            what: "output",
            name: output_name.to_owned(),
            found: format!("{:?}", out.datum_type),
        });
    }
    if out.shape.as_concrete() != Some(&[1, ACTION_DIM][..]) {
        return Err(PolicyError::Shape {
            path: path.to_path_buf(),
            what: "output",
            name: output_name.to_owned(),
            found: format!("{:?} (inferred for input [1, {input_dim}])", out.shape),
            expected: format!("[1, {ACTION_DIM}]"),
        });
    }
    unpanicked(path, "optimising and planning", || {
        typed.into_optimized()?.into_runnable()
    })
}

impl OnnxPolicy {
    /// Loads, checks and optimises the policy at `path` for the task `cfg`,
    /// whose task file has version `task_version`
    /// ([`crate::task_version_of_file`]). See the module docs for what is
    /// refused. The stages: read the file, decode the model, check its
    /// contract against the task, check the graph's interface, plan it with
    /// tract, and run the probe observations.
    pub fn load(path: impl AsRef<Path>, cfg: &TaskConfig, task_version: &str) -> Result<Self> {
        let started = Instant::now();
        let path = path.as_ref();
        let (bytes, sha256) = read_policy_file(path)?;
        // With value_info ignored, exports of torch's dynamo exporter pin
        // cleanly too (docs/facts.md §7); the graph's inputs and outputs still count.
        let onnx = tract_onnx::onnx().with_ignore_value_info(true);
        let proto = decode_model(path, &onnx, &bytes)?;
        let contract = PolicyContract::from_metadata(
            path,
            proto
                .metadata_props
                .iter()
                .map(|e| (e.key.clone(), e.value.clone())),
        )?;
        contract.check_against(cfg, task_version)?;
        let graph = proto.graph.as_ref().expect("checked by decode_model");
        let input_dim = contract.input_dim();
        let (input_name, output_name) = check_interface(path, graph, input_dim)?;
        let plan = plan_model(path, &onnx, &proto, &output_name, input_dim)?;
        let state = plan
            .spawn()
            .map_err(tract_err(path, "creating the run state"))?;
        let input = Arc::new(
            Tensor::zero::<f32>(&[1, input_dim])
                .map_err(tract_err(path, "allocating the input"))?,
        );
        let mut policy = Self {
            path: path.to_path_buf(),
            contract,
            sha256,
            load_time: Duration::ZERO,
            input_name,
            output_name,
            plan,
            state,
            input,
        };
        policy.run_probes(cfg)?;
        policy.load_time = started.elapsed();
        Ok(policy)
    }

    /// Runs the probe observations of `cfg`: each action must be finite and
    /// within [-1, 1] (a tolerance for float rounding).
    fn run_probes(&mut self, cfg: &TaskConfig) -> Result<()> {
        let mut action = [0.0f32; ACTION_DIM];
        let path = self.path.clone();
        for (probe, obs) in probes(cfg, self.input_dim()) {
            let bad = |index: usize, value: f32| PolicyError::Probe {
                path: path.clone(),
                probe,
                index,
                value,
            };
            match self.act(&obs, &mut action) {
                Ok(()) => {}
                Err(PolicyError::ActionNotFinite { index, value }) => {
                    return Err(bad(index, value))
                }
                Err(PolicyError::Inference { reason }) => {
                    return Err(PolicyError::Tract {
                        path: path.clone(),
                        stage: "running a probe observation",
                        reason,
                    })
                }
                Err(e) => return Err(e),
            }
            if let Some(i) = action.iter().position(|a| a.abs() > 1.0 + PROBE_TOLERANCE) {
                return Err(bad(i, action[i]));
            }
        }
        Ok(())
    }

    /// Length of the input [`OnnxPolicy::act`] takes: 23, or the history's.
    pub fn input_dim(&self) -> usize {
        self.contract.input_dim()
    }

    /// Runs the network on one input ([`OnnxPolicy::input_dim`] values: the
    /// observation, or the history ending with it), writing the action (in
    /// [-1, 1] for a policy that passed `load`'s probes) into `out`.
    ///
    /// An input of another length is refused ([`PolicyError::InputLength`]).
    /// A non-finite observation is refused before it reaches tract
    /// ([`PolicyError::ObservationNotFinite`]); a non-finite action is
    /// refused too ([`PolicyError::ActionNotFinite`]). On an error `out` is
    /// left as it was.
    ///
    /// Allocation: the input tensor is reused (written in place); tract
    /// still allocates each operator's output tensor and its `Arc` on every
    /// run (for the 23→512→256→9 MLP a handful of small buffers; see the
    /// crate's `allocations` test for the count).
    pub fn act(&mut self, obs: &[f32], out: &mut [f32; ACTION_DIM]) -> Result<()> {
        if obs.len() != self.input_dim() {
            return Err(PolicyError::InputLength {
                found: obs.len(),
                expected: self.input_dim(),
            });
        }
        if let Some(index) = obs.iter().position(|v| !v.is_finite()) {
            return Err(PolicyError::ObservationNotFinite {
                index,
                value: obs[index],
            });
        }
        let inference = |e: TractError| PolicyError::Inference {
            reason: format!("{e:#}"),
        };
        if Arc::get_mut(&mut self.input).is_none() {
            // tract kept a reference from the last run: start a fresh buffer.
            let dim = self.input_dim();
            self.input = Arc::new(Tensor::zero::<f32>(&[1, dim]).map_err(inference)?);
        }
        let input = Arc::get_mut(&mut self.input).expect("the input tensor is exclusive here");
        input
            .try_as_plain_ram_mut()
            .and_then(|mut v| {
                v.as_slice_mut::<f32>()?.copy_from_slice(obs);
                Ok(())
            })
            .map_err(inference)?;
        let outputs = self
            .state
            .run(tvec![TValue::from_const(Arc::clone(&self.input))])
            .map_err(inference)?;
        let view = outputs[0].try_as_plain_ram().map_err(inference)?;
        let action = view.as_slice::<f32>().map_err(inference)?;
        if action.len() != ACTION_DIM {
            return Err(PolicyError::Inference {
                reason: format!(
                    "the output has {} values, expected {ACTION_DIM}",
                    action.len()
                ),
            });
        }
        if let Some(index) = action.iter().position(|v| !v.is_finite()) {
            return Err(PolicyError::ActionNotFinite {
                index,
                value: action[index],
            });
        }
        out.copy_from_slice(action);
        Ok(())
    }

    /// The file it was loaded from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Its deployment contract.
    pub fn contract(&self) -> &PolicyContract {
        &self.contract
    }

    /// SHA-256 of the file's bytes, lower-case hex (what `sha256sum` prints).
    pub fn sha256(&self) -> &str {
        &self.sha256
    }

    /// Wall-clock time `load` took: read, parse, check, optimise, probe.
    pub fn load_time(&self) -> Duration {
        self.load_time
    }

    /// The graph input's name (`obs` from the trainer).
    pub fn input_name(&self) -> &str {
        &self.input_name
    }

    /// The graph output's name (`action` from the trainer).
    pub fn output_name(&self) -> &str {
        &self.output_name
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fixtures' task version (policy/tests/fixtures/make_fixtures.py).
    const FIXTURE_TASK_VERSION: &str = "task-fnv1a64:f1x7ure0f1x7ure0";

    /// `valid.onnx` with `value` written into its last layer's bias
    /// (`net.2.bias`, raw float32 data) at `index`.
    fn valid_with_bias(value: f32, index: usize) -> Vec<u8> {
        let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures");
        let mut bytes = std::fs::read(fixtures.join("valid.onnx")).unwrap();
        let proto = tract_onnx::onnx()
            .proto_model_for_read(&mut bytes.as_slice())
            .unwrap();
        let bias = &proto.graph.as_ref().unwrap().initializer;
        let raw = &bias
            .iter()
            .find(|t| t.name == "net.2.bias")
            .unwrap()
            .raw_data;
        assert_eq!(raw.len(), 4 * ACTION_DIM);
        let at = bytes.windows(raw.len()).position(|w| w == raw).unwrap();
        bytes[at + 4 * index..at + 4 * index + 4].copy_from_slice(&value.to_le_bytes());
        bytes
    }

    /// Found by tests/ros/test_malformed_policies.py: NaN weights before the
    /// final Tanh gave finite actions on every probe and the file loaded.
    #[test]
    fn a_network_with_nan_or_infinite_weights_is_refused() {
        let cfg = TaskConfig::shipped().unwrap();
        let dir = std::env::temp_dir().join(format!("ftc-nan-weights-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for (value, index) in [(f32::NAN, 0), (f32::NAN, 8), (f32::INFINITY, 3)] {
            let path = dir.join("nan_weights.onnx");
            std::fs::write(&path, valid_with_bias(value, index)).unwrap();
            let e = OnnxPolicy::load(&path, &cfg, FIXTURE_TASK_VERSION).unwrap_err();
            assert!(
                matches!(&e, PolicyError::NonFiniteWeight { tensor, index: i, .. }
                    if tensor == "net.2.bias" && *i == index),
                "{e}"
            );
            let msg = e.to_string();
            assert!(
                msg.contains("nan_weights.onnx") && msg.contains("NaN or infinite"),
                "{msg}"
            );
        }
        // A finite change of the same weight still loads.
        let path = dir.join("finite_weights.onnx");
        std::fs::write(&path, valid_with_bias(0.25, 0)).unwrap();
        OnnxPolicy::load(&path, &cfg, FIXTURE_TASK_VERSION).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
    }
}
