//! `ftc_env`: ftc-core's [`BatchedEnv`] for Python, with numpy buffers.
//!
//! Marshalling only. The dynamics, the observation, the action mapping, the
//! reward, the faults and the success test all live in `ftc-core`; this
//! module turns Python arguments into a [`TaskConfig`] and a [`FaultPlan`],
//! copies numpy arrays in and out, and releases the GIL while the batch steps.
//!
//! ```python
//! import numpy as np, ftc_env
//! env = ftc_env.VecEnv(128, seed=1, faults="paper", reward="paper")
//! obs = env.reset(1)                                  # float32 [128, 23]
//! out = env.step(np.zeros((128, 9), np.float32))      # a StepOut-like tuple
//! stats = env.take_finished()                         # dict of numpy arrays
//! ```
//!
//! The gymnasium classes over it are `training/ftc_gym`; the episode rule
//! (what is `terminated`, what is `truncated`) is stated once, here in
//! [`VecEnv::step`].

mod evaluator;
mod report_plan;

use std::path::PathBuf;
use std::sync::Arc;

use ftc_core::batch::{AutoReset, BatchStep, BatchedEnv, REWARD_TERMS};
use ftc_core::config::{RewardVariant, TaskConfig};
use ftc_core::env::{DrawerEnv, FaultPlan};
use ftc_core::fault::{
    FaultRandomization, Scenario, EVAL_SCENARIOS, PAPER_SCENARIOS, PRIVILEGED_FEATURES,
};
use ftc_core::report::{retarget, ModelChoice};
use ftc_core::task::{ActionInterface, ACTION_DIM, OBS_DIM};
use ftc_core::CoreError;
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Names of the `terms` columns of [`VecEnv::step`], in order (ftc-core's
/// `write_terms`): the unweighted terms, then the weighted total.
const TERM_NAMES: [&str; REWARD_TERMS] = [
    "dist",
    "rot",
    "handle",
    "open",
    "bonus",
    "grasp",
    "overspeed",
    "total",
];

fn py_err(e: CoreError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// The task version of the task file at `path` (ftc-core's
/// `task::task_version_of_file`: the parsed task and both URDFs, so comments
/// do not count; the reward and the success rule are not part of it).
fn task_version_of(path: &std::path::Path) -> PyResult<String> {
    ftc_core::task::task_version_of_file(path).map_err(py_err)
}

fn task_path(task: Option<PathBuf>) -> PathBuf {
    task.unwrap_or_else(|| ftc_core::assets::asset("task.yaml"))
}

fn load_config(task: &std::path::Path, reward: &str) -> PyResult<TaskConfig> {
    let mut cfg = TaskConfig::from_file(task).map_err(py_err)?;
    cfg.reward.variant = match reward {
        "paper" => RewardVariant::Paper,
        "grasp" => RewardVariant::Grasp,
        other => {
            return Err(PyValueError::new_err(format!(
                "reward must be \"paper\" or \"grasp\", got {other:?}"
            )))
        }
    };
    Ok(cfg)
}

/// `"none"`, `"paper"` (the authors' randomisation on panda_joint3), `"all"`
/// (all arm joints, all fault models), a shipped scenario name
/// (`assets/scenarios/<name>.yaml`) or a path to a scenario file (`*.yaml`).
/// `fault_joint` and `fault_model` (`ftc eval`'s names: `paper`, `locked`,
/// `limp`, `weak`, `weak:S`, `stuck_at:V`) move a scenario's faults to that
/// joint and model, as `ftc eval --fault-joint/--fault-model` do.
fn fault_plan(
    faults: &str,
    cfg: &TaskConfig,
    fault_joint: Option<&str>,
    fault_model: Option<&str>,
) -> PyResult<FaultPlan> {
    let names = cfg.joint_names();
    let random = |r| {
        if fault_joint.is_some() || fault_model.is_some() {
            Err(PyValueError::new_err(format!(
                "fault_joint and fault_model move a scenario's faults; {faults:?} is a \
                 randomisation: name a scenario (e.g. \"permanent\") instead"
            )))
        } else {
            Ok(FaultPlan::Random(r))
        }
    };
    match faults {
        "none" => Ok(FaultPlan::None),
        "paper" => random(FaultRandomization::default()),
        "all" => random(FaultRandomization::all_joints_all_models()),
        spec => {
            let s = Scenario::resolve(spec, &names).map_err(py_err)?;
            let model = fault_model
                .map(ModelChoice::parse)
                .transpose()
                .map_err(py_err)?;
            if let Some(j) = fault_joint {
                if !names.contains(&j) {
                    return Err(py_err(CoreError::UnknownJoint {
                        name: j.into(),
                        known: names.join(", "),
                    }));
                }
            }
            let s = retarget(&s, fault_joint, model.as_ref().map(|m| &m.model));
            s.validate(&names).map_err(py_err)?;
            Ok(FaultPlan::Scenario(s))
        }
    }
}

fn autoreset_mode(name: &str) -> PyResult<AutoReset> {
    match name {
        "same_step" => Ok(AutoReset::SameStep),
        "next_step" => Ok(AutoReset::NextStep),
        other => Err(PyValueError::new_err(format!(
            "autoreset must be \"same_step\" or \"next_step\", got {other:?}"
        ))),
    }
}

/// The task's constants, as a dict (see [`task_info`]).
fn info_dict<'py>(
    py: Python<'py>,
    cfg: &TaskConfig,
    env: &DrawerEnv,
    version: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("obs_dim", env.policy_input_dim())?;
    d.set_item("observation_dim", OBS_DIM)?;
    d.set_item("history_frames", env.history_frames())?;
    d.set_item("action_dim", ACTION_DIM)?;
    d.set_item("privileged_dim", PRIVILEGED_FEATURES)?;
    d.set_item("reward_terms", TERM_NAMES.to_vec())?;
    d.set_item("control_dt_s", cfg.timing.control_dt_s())?;
    d.set_item("physics_dt_s", cfg.timing.physics_dt_s)?;
    d.set_item("decimation", cfg.timing.decimation)?;
    d.set_item("episode_steps", cfg.timing.episode_steps)?;
    d.set_item("joint_names", cfg.joint_names().to_vec())?;
    let l = env.limits();
    d.set_item("joint_lower", l.iter().map(|x| x.lower).collect::<Vec<_>>())?;
    d.set_item("joint_upper", l.iter().map(|x| x.upper).collect::<Vec<_>>())?;
    d.set_item(
        "joint_max_velocity",
        l.iter().map(|x| x.max_velocity).collect::<Vec<_>>(),
    )?;
    d.set_item(
        "joint_max_effort",
        l.iter().map(|x| x.max_effort).collect::<Vec<_>>(),
    )?;
    d.set_item("obs_velocity_scale", cfg.observation.velocity_scale)?;
    d.set_item("obs_clip", cfg.observation.clip)?;
    d.set_item("action_clip", cfg.action.clip)?;
    d.set_item("action_scale", cfg.action.action_scale)?;
    d.set_item("arm_speed_scale", cfg.action.arm_speed_scale)?;
    d.set_item("finger_speed_scale", cfg.action.finger_speed_scale)?;
    d.set_item("success_drawer_open_m", cfg.success.drawer_open_m)?;
    d.set_item(
        "reward_variant",
        match cfg.reward.variant {
            RewardVariant::Paper => "paper",
            RewardVariant::Grasp => "grasp",
        },
    )?;
    d.set_item("task_version", version)?;
    d.set_item("paper_scenarios", PAPER_SCENARIOS.to_vec())?;
    Ok(d)
}

/// The task's constants without building a batch: dims, timing, joint names
/// and limits, observation and action scales, reward term names, the paper's
/// scenario names and `task_version` (see the module docs); `obs_dim` is the
/// policy input's length with `history_frames` frames of memory.
#[pyfunction]
#[pyo3(signature = (reward = "paper", task = None, history_frames = 0))]
fn task_info<'py>(
    py: Python<'py>,
    reward: &str,
    task: Option<PathBuf>,
    history_frames: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let path = task_path(task);
    let cfg = Arc::new(load_config(&path, reward)?);
    let mut env = DrawerEnv::new(Arc::clone(&cfg)).map_err(py_err)?;
    env.set_history_frames(history_frames).map_err(py_err)?;
    info_dict(py, &cfg, &env, &task_version_of(&path)?)
}

/// The policy contract a trainer writes into the ONNX `metadata_props` of a
/// policy for the task file `task` (default `assets/task.yaml`):
/// `{key: value}`, every value a string, in the order written.
/// `trained_with` is a JSON object (text) saying how it was trained (reward,
/// faults, env steps, seed, commit, command); it is stored as given. The
/// runtime (`ftc_policy::PolicyContract`) reads the same keys back, so the
/// layout, scales and version are defined once, in Rust. `action_interface`
/// is the trainer's env's (`VecEnv.action_interface`), and `history_frames`
/// its memory (`VecEnv.history_frames`; 0: the observation alone).
#[pyfunction]
#[pyo3(signature = (
    trained_with, reward = "paper", task = None, action_interface = "increment", history_frames = 0
))]
fn policy_contract<'py>(
    py: Python<'py>,
    trained_with: &str,
    reward: &str,
    task: Option<PathBuf>,
    action_interface: &str,
    history_frames: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let interface = ActionInterface::parse(action_interface).map_err(py_err)?;
    let trained_with: serde_json::Value = serde_json::from_str(trained_with)
        .map_err(|e| PyValueError::new_err(format!("trained_with is not JSON: {e}")))?;
    if !trained_with.is_object() {
        return Err(PyValueError::new_err(format!(
            "trained_with must be a JSON object, got {trained_with}"
        )));
    }
    let path = task_path(task);
    let cfg = Arc::new(load_config(&path, reward)?);
    let env = DrawerEnv::new(Arc::clone(&cfg)).map_err(py_err)?;
    let version = task_version_of(&path)?;
    let d = PyDict::new(py);
    let entries = ftc_policy::contract_metadata(
        &cfg,
        env.limits(),
        &version,
        &interface,
        history_frames,
        &trained_with,
    )
    .map_err(|e| PyValueError::new_err(e.to_string()))?;
    for (k, v) in entries {
        d.set_item(k, v)?;
    }
    Ok(d)
}

/// The task version string of a task file (default `assets/task.yaml`):
/// `"task-model-fnv1a64:"` + 16 hex digits (see `task_version_of`).
#[pyfunction]
#[pyo3(signature = (task = None))]
fn task_version(task: Option<PathBuf>) -> PyResult<String> {
    task_version_of(&task_path(task))
}

/// `num_envs` drawer environments stepped together, with automatic resets.
///
/// Arguments: `num_envs`; `seed` (environment i's k-th episode is seeded from
/// `(seed, i, k)`, whatever the thread count); `faults`: `"none"`, `"paper"`
/// (the authors' per-episode randomisation on panda_joint3), `"all"` (every
/// arm joint, every fault model), a shipped scenario name such as
/// `"permanent"`, or a scenario file path; `reward`: `"paper"` or `"grasp"`;
/// `task`: a task file (default the shipped `assets/task.yaml`); `autoreset`:
/// `"same_step"` (an ended episode restarts in the step that ended it) or
/// `"next_step"` (in the next step, whose action is ignored), gymnasium's two
/// modes; `fault_joint`/`fault_model`: see [`VecEnv::set_faults`];
/// `action_interface`: see [`VecEnv::action_interface`]; `history_frames`:
/// the policy's memory (0: the observation alone; k: the last k frames of
/// observation and previous action, newest first, `ftc_core::task::ObservationHistory`).
#[pyclass(module = "ftc_env")]
struct VecEnv {
    env: BatchedEnv,
    out: BatchStep,
    cfg: Arc<TaskConfig>,
    version: String,
    faults: String,
}

impl VecEnv {
    fn n(&self) -> usize {
        self.env.len()
    }

    fn obs_array<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, numpy::PyArray2<f32>>> {
        let dim = self.env.input_dim();
        let mut obs = vec![0.0f32; self.n() * dim];
        self.env.observe(&mut obs).map_err(py_err)?;
        PyArray1::from_vec(py, obs).reshape([self.n(), dim])
    }
}

#[pymethods]
impl VecEnv {
    #[new]
    #[pyo3(signature = (
        num_envs, seed = 0, faults = "paper", reward = "paper", task = None,
        autoreset = "same_step", fault_joint = None, fault_model = None,
        action_interface = "increment", history_frames = 0
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        num_envs: usize,
        seed: u64,
        faults: &str,
        reward: &str,
        task: Option<PathBuf>,
        autoreset: &str,
        fault_joint: Option<&str>,
        fault_model: Option<&str>,
        action_interface: &str,
        history_frames: usize,
    ) -> PyResult<Self> {
        if num_envs == 0 {
            return Err(PyValueError::new_err("num_envs must be ≥ 1"));
        }
        let mode = autoreset_mode(autoreset)?;
        let interface = ActionInterface::parse(action_interface).map_err(py_err)?;
        let path = task_path(task);
        let cfg = Arc::new(load_config(&path, reward)?);
        let plan = fault_plan(faults, &cfg, fault_joint, fault_model)?;
        let version = task_version_of(&path)?;
        let c = Arc::clone(&cfg);
        let mut env = py
            .detach(move || {
                let mut env = BatchedEnv::new(c, num_envs, plan, seed)?;
                env.set_action_interface(interface)?;
                env.set_history_frames(history_frames)?;
                Ok::<_, CoreError>(env)
            })
            .map_err(py_err)?;
        env.set_autoreset(mode);
        Ok(Self {
            env,
            out: BatchStep::default(),
            cfg,
            version,
            faults: faults.to_owned(),
        })
    }

    /// Number of environments.
    #[getter]
    fn num_envs(&self) -> usize {
        self.n()
    }

    /// The fault mix of the episodes now (the constructor's, or the last
    /// [`VecEnv::set_faults`]'s).
    #[getter]
    fn faults(&self) -> String {
        self.faults.clone()
    }

    /// How actions become joint targets: `increment` (the authors' mapping)
    /// or `residual:<ik mode>:<arm rad>:<finger m>[:<smoothing>]`
    /// (corrections of that IK controller's targets, low-passed).
    #[getter]
    fn action_interface(&self) -> String {
        self.env.action_interface().spec()
    }

    /// Frames of the policy's memory in each observation (0: the 23
    /// observation values alone; k: `k × 32` values, newest frame first).
    #[getter]
    fn history_frames(&self) -> usize {
        self.env.history_frames()
    }

    /// The autoreset mode: `"same_step"` or `"next_step"`.
    #[getter]
    fn autoreset(&self) -> &'static str {
        match self.env.autoreset() {
            AutoReset::SameStep => "same_step",
            AutoReset::NextStep => "next_step",
        }
    }

    /// Sets the fault mix of every environment (the constructor's `faults`
    /// vocabulary); `fault_joint` and `fault_model` move a scenario's faults
    /// to that joint and model. It applies from each environment's next reset
    /// (call [`VecEnv::reset`] to apply it to all at once).
    #[pyo3(signature = (faults, fault_joint = None, fault_model = None))]
    fn set_faults(
        &mut self,
        faults: &str,
        fault_joint: Option<&str>,
        fault_model: Option<&str>,
    ) -> PyResult<()> {
        let plan = fault_plan(faults, &self.cfg, fault_joint, fault_model)?;
        self.env.set_fault_plan(&plan);
        self.faults = match (fault_joint, fault_model) {
            (None, None) => faults.to_owned(),
            (j, m) => format!(
                "{faults} ({}{})",
                j.unwrap_or(""),
                m.map(|m| format!(" {m}")).unwrap_or_default()
            ),
        };
        Ok(())
    }

    /// The task's constants (as [`task_info`], for this batch's task and reward).
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        info_dict(py, &self.cfg, self.env.env(0), &self.version)
    }

    /// Resets every environment from `seed` (episode counters from 0, pending
    /// statistics dropped); returns the observations, float32 [n, obs_dim]
    /// (`info()["obs_dim"]`: 23, or the history's).
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: u64,
    ) -> PyResult<Bound<'py, numpy::PyArray2<f32>>> {
        let env = &mut self.env;
        py.detach(|| env.reset_all(seed));
        self.obs_array(py)
    }

    /// The current observations, float32 [n, obs_dim].
    fn observe<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, numpy::PyArray2<f32>>> {
        self.obs_array(py)
    }

    /// The critic-only privileged features now (one-hot faulted arm joint,
    /// fault-active flag), float32 [n, 8].
    fn privileged<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, numpy::PyArray2<f32>>> {
        let mut p = vec![0.0f32; self.n() * PRIVILEGED_FEATURES];
        self.env.privileged(&mut p).map_err(py_err)?;
        PyArray1::from_vec(py, p).reshape([self.n(), PRIVILEGED_FEATURES])
    }

    /// One control step of every environment with `actions` (float32 [n, 9],
    /// finite; values beyond ±`info()["action_clip"]` are clipped, as the
    /// task's action mapping documents).
    ///
    /// Returns `(obs, reward, terminated, truncated, success, final_obs,
    /// privileged, terms, reset)`, the project's episode rule:
    /// - `terminated` bool [n]: the episode ended where the value after is
    ///   truly zero: a reflex of the simulated Franka (the arm stopped) or a
    ///   non-finite physics state;
    /// - `truncated` bool [n]: it ended by success or by the time limit. A
    ///   success is not a true terminal (the trainer bootstraps its value, or
    ///   the agent learns to hover and farm the opening reward);
    /// - `success` bool [n]: of those, the ones ended by success;
    /// - obs float32 [n, obs_dim]: after the step (same_step: of the new episode
    ///   where one ended); final_obs float32 [n, obs_dim]: the last observation of
    ///   an ended episode, else equal to obs; reward float32 [n];
    ///   privileged float32 [n, 8] (after the step and any reset); terms
    ///   float32 [n, 8] (columns as `info()["reward_terms"]`);
    /// - `reset` bool [n] (next_step only): the environment was reset instead
    ///   of stepped, its action ignored; its reward is 0 and it ended nothing.
    ///
    /// A non-finite action raises `ValueError` naming its `[env, column]`,
    /// and no environment steps.
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f32>,
    ) -> PyResult<(
        Bound<'py, numpy::PyArray2<f32>>,
        Bound<'py, PyArray1<f32>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, numpy::PyArray2<f32>>,
        Bound<'py, numpy::PyArray2<f32>>,
        Bound<'py, numpy::PyArray2<f32>>,
        Bound<'py, PyArray1<bool>>,
    )> {
        let n = self.n();
        if actions.shape() != [n, ACTION_DIM] {
            return Err(PyValueError::new_err(format!(
                "actions must have shape [{n}, {ACTION_DIM}], got {:?}",
                actions.shape()
            )));
        }
        let a: Vec<f32> = actions
            .as_slice()
            .map_err(|_| PyValueError::new_err("actions must be C-contiguous"))?
            .to_vec();
        let (env, out) = (&mut self.env, &mut self.out);
        py.detach(|| env.step(&a, out)).map_err(|e| match e {
            CoreError::NonFinite { index, value, .. } => PyValueError::new_err(format!(
                "actions[{}, {}] is {value}: actions must be finite (nothing was stepped)",
                index / ACTION_DIM,
                index % ACTION_DIM
            )),
            e => py_err(e),
        })?;
        let o = &self.out;
        let dim = self.env.input_dim();
        let flags = |f: &dyn Fn(usize) -> bool| PyArray1::from_vec(py, (0..n).map(f).collect());
        Ok((
            PyArray1::from_slice(py, &o.obs).reshape([n, dim])?,
            PyArray1::from_slice(py, &o.reward),
            flags(&|i| o.terminated(i)),
            flags(&|i| o.truncated(i)),
            flags(&|i| o.success[i] != 0),
            PyArray1::from_slice(py, &o.final_obs).reshape([n, dim])?,
            PyArray1::from_slice(py, &o.privileged).reshape([n, PRIVILEGED_FEATURES])?,
            PyArray1::from_slice(py, &o.terms).reshape([n, REWARD_TERMS])?,
            flags(&|i| o.reset[i] != 0),
        ))
    }

    /// Statistics of the episodes that ended since the last call, as a dict
    /// of equal-length numpy arrays: `env` (index), `success` (the paper's:
    /// drawer past the threshold), `success_strict` (that, by a true grasp and
    /// with no reflex), `reflex` (its name, `""` for none),
    /// `completion_time_s` (NaN without success), `grasp_travel_fraction`,
    /// `opened_by_grasp`, `peak_ee_speed` (m/s), `peak_joint_speed_ratio`,
    /// `return`, `steps`, `drawer_travel_m`.
    fn take_finished<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let f = self.env.take_finished();
        let d = PyDict::new(py);
        let col = |g: &dyn Fn(&ftc_core::task::EpisodeStats) -> f64| {
            PyArray1::from_vec(py, f.iter().map(|(_, s)| g(s)).collect::<Vec<f64>>())
        };
        d.set_item(
            "env",
            PyArray1::from_vec(py, f.iter().map(|(i, _)| *i as i64).collect::<Vec<_>>()),
        )?;
        d.set_item(
            "success",
            PyArray1::from_vec(py, f.iter().map(|(_, s)| s.success).collect::<Vec<_>>()),
        )?;
        d.set_item(
            "success_strict",
            PyArray1::from_vec(
                py,
                f.iter()
                    .map(|(_, s)| s.success_strict())
                    .collect::<Vec<_>>(),
            ),
        )?;
        d.set_item(
            "reflex",
            f.iter()
                .map(|(_, s)| s.reflex.as_ref().map(|r| r.kind.name()).unwrap_or(""))
                .collect::<Vec<_>>(),
        )?;
        d.set_item(
            "completion_time_s",
            col(&|s| s.completion_time_s.unwrap_or(f64::NAN)),
        )?;
        d.set_item("grasp_travel_fraction", col(&|s| s.grasp_travel_fraction()))?;
        d.set_item(
            "opened_by_grasp",
            PyArray1::from_vec(
                py,
                f.iter()
                    .map(|(_, s)| s.opened_by_grasp())
                    .collect::<Vec<_>>(),
            ),
        )?;
        d.set_item("peak_ee_speed", col(&|s| s.peak_ee_speed_mps))?;
        d.set_item("peak_joint_speed_ratio", col(&|s| s.peak_joint_speed_ratio))?;
        d.set_item("return", col(&|s| s.return_))?;
        d.set_item(
            "steps",
            PyArray1::from_vec(
                py,
                f.iter()
                    .map(|(_, s)| i64::from(s.steps))
                    .collect::<Vec<_>>(),
            ),
        )?;
        d.set_item("drawer_travel_m", col(&|s| s.drawer_travel_m))?;
        Ok(d)
    }

    fn __len__(&self) -> usize {
        self.n()
    }

    fn __repr__(&self) -> String {
        format!(
            "VecEnv(num_envs={}, faults={:?}, task_version={:?})",
            self.n(),
            self.faults,
            self.version
        )
    }
}

/// The Python module (`ftc_env._ftc_env`, re-exported by the `ftc_env` package).
#[pymodule]
fn _ftc_env(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<VecEnv>()?;
    m.add_class::<evaluator::Evaluator>()?;
    m.add_class::<report_plan::ReportPlan>()?;
    m.add_function(wrap_pyfunction!(task_info, m)?)?;
    m.add_function(wrap_pyfunction!(task_version, m)?)?;
    m.add_function(wrap_pyfunction!(policy_contract, m)?)?;
    m.add("CONTRACT_VERSION", ftc_policy::CONTRACT_VERSION)?;
    m.add("OBS_DIM", OBS_DIM)?;
    m.add("ACTION_DIM", ACTION_DIM)?;
    m.add("PRIVILEGED_DIM", PRIVILEGED_FEATURES)?;
    m.add("REWARD_TERMS", TERM_NAMES.to_vec())?;
    m.add("PAPER_SCENARIOS", PAPER_SCENARIOS.to_vec())?;
    // The evaluation's default set: the paper's five and fault_mid_motion.
    m.add("EVAL_SCENARIOS", EVAL_SCENARIOS.to_vec())?;
    m.add("TASK_VERSION_PREFIX", ftc_core::task::TASK_VERSION_PREFIX)?;
    Ok(())
}
