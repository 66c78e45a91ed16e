//! `ftc_env.ReportPlan`: `ftc report`'s fault matrix for workers elsewhere
//! (the Ray package's `python -m ftc_ray report`). The cells, their episode
//! counts and the controllers are ftc-core's, built from `ftc report`'s
//! options; a worker runs a range of one cell's episodes for one
//! controller, and the driver joins the outcomes into the report that
//! `ftc report` writes (core's `Report::start` and `Report::add_run`), so
//! the Markdown, CSV and JSON are one implementation.

use std::path::PathBuf;
use std::sync::Arc;

use ftc_core::config::TaskConfig;
use ftc_core::eval::{self, EpisodeOutcome};
use ftc_core::report::{self, Cell, ControllerSpec, ModelChoice, Report};
use pyo3::exceptions::{PyIndexError, PyValueError};
use pyo3::prelude::*;

use crate::{py_err, task_path};

fn json_err(e: serde_json::Error) -> PyErr {
    PyValueError::new_err(format!("outcomes JSON: {e}"))
}

/// The matrix of `ftc report --controllers .. --joints .. --models ..
/// --episodes .. --paper-episodes .. --seed ..` and its controllers.
#[pyclass(module = "ftc_env", unsendable)]
pub struct ReportPlan {
    cfg: Arc<TaskConfig>,
    task_file: PathBuf,
    names: Vec<String>,
    /// Built on first use: a worker loads only the controllers it runs.
    specs: Vec<Option<ControllerSpec<'static>>>,
    cells: Vec<Cell>,
    models: Vec<ModelChoice>,
    episodes: usize,
    paper_episodes: usize,
    seed: u64,
}

impl ReportPlan {
    fn spec(&mut self, c: usize) -> PyResult<&ControllerSpec<'static>> {
        if c >= self.names.len() {
            return Err(PyIndexError::new_err(format!(
                "controller {c} of {}",
                self.names.len()
            )));
        }
        if self.specs[c].is_none() {
            let spec = ftc_policy::controllers::controller_spec(
                &self.cfg,
                &self.task_file,
                &self.names[c],
            )
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
            self.specs[c] = Some(spec);
        }
        Ok(self.specs[c].as_ref().expect("built above"))
    }

    fn episodes_of(&self, k: usize) -> usize {
        self.cells[k].episodes(self.episodes, self.paper_episodes)
    }
}

#[pymethods]
impl ReportPlan {
    /// `check_controllers`: build every controller now (a policy file is
    /// loaded and checked), so that a bad name is refused before any worker
    /// starts; workers pass False and build only what they run.
    #[new]
    #[pyo3(signature = (controllers, joints = "all", models = "paper,locked,limp,weak", episodes = 20, paper_episodes = None, seed = 0, task = None, check_controllers = true))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        controllers: &str,
        joints: &str,
        models: &str,
        episodes: usize,
        paper_episodes: Option<usize>,
        seed: u64,
        task: Option<PathBuf>,
        check_controllers: bool,
    ) -> PyResult<Self> {
        let task_file = task_path(task);
        let cfg = Arc::new(TaskConfig::from_file(&task_file).map_err(py_err)?);
        let joints = report::parse_joints(joints, &cfg).map_err(py_err)?;
        let models = ModelChoice::parse_list(models).map_err(py_err)?;
        let cells = report::fault_matrix(&cfg, &joints, &models).map_err(py_err)?;
        let names: Vec<String> = controllers
            .split(',')
            .map(|c| c.trim().to_owned())
            .collect();
        let mut plan = Self {
            cfg,
            task_file,
            specs: names.iter().map(|_| None).collect(),
            names,
            cells,
            models,
            episodes,
            paper_episodes: paper_episodes.unwrap_or(episodes),
            seed,
        };
        if check_controllers {
            for c in 0..plan.names.len() {
                plan.spec(c)?;
            }
        }
        Ok(plan)
    }

    /// The controllers' names, in the report's order.
    #[getter]
    fn controllers(&self) -> Vec<String> {
        self.names.clone()
    }

    /// Episodes of each cell, in cell order (the headline cells run
    /// `paper_episodes`, the others `episodes`).
    #[getter]
    fn cell_episodes(&self) -> Vec<usize> {
        (0..self.cells.len()).map(|k| self.episodes_of(k)).collect()
    }

    /// Each cell as `(scenario, joint, model)` (empty joint and model for no fault).
    #[getter]
    fn cells(&self) -> Vec<(String, String, String)> {
        self.cells
            .iter()
            .map(|c| (c.scenario.clone(), c.joint.clone(), c.model.clone()))
            .collect()
    }

    /// Episodes `start .. start + count` of cell `cell` for controller
    /// `controller` (indices), episode `i` reset with `derive_seed(seed, i)`,
    /// on this machine's cores: a JSON list of their outcomes in episode order.
    fn run(
        &mut self,
        py: Python<'_>,
        controller: usize,
        cell: usize,
        start: usize,
        count: usize,
    ) -> PyResult<String> {
        if cell >= self.cells.len() {
            return Err(PyIndexError::new_err(format!(
                "cell {cell} of {}",
                self.cells.len()
            )));
        }
        self.spec(controller)?;
        let (cfg, seed) = (&self.cfg, self.seed);
        let spec = self.specs[controller].as_ref().expect("built above");
        let plan = [(&self.cells[cell].faults, start..start + count)];
        let mut out = py
            .detach(|| eval::evaluate_episodes(cfg, spec.make.as_ref(), spec.oracle, &plan, seed))
            .map_err(py_err)?;
        serde_json::to_string(&out.pop().unwrap_or_default()).map_err(json_err)
    }

    /// `ftc report`'s Markdown, CSV and JSON (as strings) from the joined
    /// outcomes: `outcomes` is a JSON list, one per controller, of lists,
    /// one per cell, of every episode's outcome in episode order; `wall_s`
    /// is each controller's share of the wall time; `preamble` heads the
    /// Markdown. The feasibility ceiling is computed here, as `ftc report`
    /// does before its first controller.
    fn report(
        &mut self,
        py: Python<'_>,
        outcomes: &str,
        wall_s: Vec<f64>,
        preamble: &str,
    ) -> PyResult<(String, String, String)> {
        let per: Vec<Vec<Vec<EpisodeOutcome>>> =
            serde_json::from_str(outcomes).map_err(json_err)?;
        if per.len() != self.names.len() || wall_s.len() != self.names.len() {
            return Err(PyValueError::new_err(format!(
                "outcomes for {} and wall times for {} controllers, expected {}",
                per.len(),
                wall_s.len(),
                self.names.len()
            )));
        }
        let mut oracle = Vec::with_capacity(self.names.len());
        for c in 0..self.names.len() {
            oracle.push(self.spec(c)?.oracle);
        }
        let (cfg, cells, models) = (&self.cfg, self.cells.clone(), self.models.clone());
        let (episodes, paper_episodes, seed) = (self.episodes, self.paper_episodes, self.seed);
        let mut rep = py
            .detach(|| Report::start(cfg, cells, models, episodes, paper_episodes, seed))
            .map_err(py_err)?;
        rep.ran = Some("over Ray".into());
        for (c, runs) in per.into_iter().enumerate() {
            if runs.len() != self.cells.len() {
                return Err(PyValueError::new_err(format!(
                    "{}: outcomes for {} cells, expected {}",
                    self.names[c],
                    runs.len(),
                    self.cells.len()
                )));
            }
            let rows = self
                .cells
                .iter()
                .zip(runs)
                .map(|(cell, o)| eval::summarise(&cell.faults, o))
                .collect();
            rep.add_run(&self.names[c], oracle[c], rows, wall_s[c])
                .map_err(py_err)?;
        }
        let json = serde_json::to_string_pretty(&rep.to_json()).map_err(json_err)?;
        Ok((rep.to_markdown(preamble), rep.to_csv(), json))
    }
}
