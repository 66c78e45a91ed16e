//! `ftc_env.Evaluator`: ftc-core's evaluation of one controller over fault
//! scenarios, a range of episodes at a time, for workers elsewhere (the Ray
//! package `ftc_ray`). Episode `i` of every scenario is reset with
//! `derive_seed(seed, i)`, as `ftc eval` does, so the joined outcomes of any
//! split summarise to `ftc eval`'s rows.

use std::path::PathBuf;
use std::sync::Arc;

use ftc_core::config::TaskConfig;
use ftc_core::controller::IkMode;
use ftc_core::eval::{self, EpisodeOutcome, EvalDocument};
use ftc_core::fault::Scenario;
use ftc_core::report::{eval_scenarios, ControllerSpec};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::{py_err, task_path};

fn json_err(e: serde_json::Error) -> PyErr {
    PyValueError::new_err(format!("outcomes JSON: {e}"))
}

/// A controller (an IK mode or a policy file, loaded and checked once) and
/// its scenarios (`ftc eval`'s `--scenarios`, `--fault-joint`, `--fault-model`).
#[pyclass(module = "ftc_env", unsendable)]
pub struct Evaluator {
    cfg: Arc<TaskConfig>,
    spec: ControllerSpec<'static>,
    scenarios: Vec<Scenario>,
}

impl Evaluator {
    /// Episodes per scenario and the rows of the joined outcomes.
    fn rows(&self, outcomes: &str) -> PyResult<(usize, Vec<eval::ScenarioResult>)> {
        let per: Vec<Vec<EpisodeOutcome>> = serde_json::from_str(outcomes).map_err(json_err)?;
        if per.len() != self.scenarios.len() {
            return Err(PyValueError::new_err(format!(
                "outcomes for {} scenarios, expected {}",
                per.len(),
                self.scenarios.len()
            )));
        }
        let episodes = per.first().map_or(0, Vec::len);
        if per.iter().any(|o| o.len() != episodes) {
            return Err(PyValueError::new_err(
                "every scenario needs the same number of episodes",
            ));
        }
        let rows = self
            .scenarios
            .iter()
            .zip(per)
            .map(|(s, o)| eval::summarise(s, o))
            .collect();
        Ok((episodes, rows))
    }
}

#[pymethods]
impl Evaluator {
    #[new]
    #[pyo3(signature = (controller, scenarios = "all", fault_joint = None, fault_model = None, task = None))]
    fn new(
        controller: &str,
        scenarios: &str,
        fault_joint: Option<&str>,
        fault_model: Option<&str>,
        task: Option<PathBuf>,
    ) -> PyResult<Self> {
        if !ftc_policy::controllers::is_policy_file(controller) {
            // The IK mode's own message ("invalid IK mode: ... expected one of ...").
            IkMode::from_name(controller).map_err(py_err)?;
        }
        let path = task_path(task);
        let cfg = Arc::new(TaskConfig::from_file(&path).map_err(py_err)?);
        let list = eval_scenarios(&cfg, scenarios, fault_joint, fault_model).map_err(py_err)?;
        let spec = ftc_policy::controllers::controller_spec(&cfg, &path, controller)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(Self {
            cfg,
            spec,
            scenarios: list,
        })
    }

    /// The scenarios' names, in the rows' order.
    #[getter]
    fn scenarios(&self) -> Vec<String> {
        self.scenarios.iter().map(|s| s.name.clone()).collect()
    }

    /// The controller's name.
    #[getter]
    fn controller(&self) -> String {
        self.spec.name.clone()
    }

    /// Episodes `start .. start + count` of every scenario from base `seed`,
    /// on this machine's cores; a JSON list (one per scenario) of lists of
    /// episode outcomes, in episode order.
    fn run(&self, py: Python<'_>, seed: u64, start: usize, count: usize) -> PyResult<String> {
        let plan: Vec<(&Scenario, std::ops::Range<usize>)> = self
            .scenarios
            .iter()
            .map(|s| (s, start..start + count))
            .collect();
        let (cfg, spec) = (&self.cfg, &self.spec);
        let out = py
            .detach(|| eval::evaluate_episodes(cfg, spec.make.as_ref(), spec.oracle, &plan, seed))
            .map_err(py_err)?;
        serde_json::to_string(&out).map_err(json_err)
    }

    /// `ftc eval`'s Markdown table of the joined outcomes (as [`Evaluator::document`] reads them).
    fn markdown(&self, outcomes: &str) -> PyResult<String> {
        Ok(eval::to_markdown(&self.spec.name, &self.rows(outcomes)?.1))
    }

    /// `ftc eval --json`'s document from the joined outcomes (a JSON list,
    /// one per scenario, of every episode's outcome in episode order), with
    /// `via` naming how they ran.
    #[pyo3(signature = (outcomes, seed, wall_s, via = None))]
    fn document(
        &self,
        outcomes: &str,
        seed: u64,
        wall_s: f64,
        via: Option<&str>,
    ) -> PyResult<String> {
        let (episodes, rows) = self.rows(outcomes)?;
        let n = episodes * rows.len();
        serde_json::to_string_pretty(&EvalDocument {
            controller: &self.spec.name,
            via,
            seed,
            episodes,
            wall_s,
            episodes_per_s: n as f64 / wall_s,
            perturbation: None,
            scenarios: &rows,
        })
        .map_err(json_err)
    }
}
