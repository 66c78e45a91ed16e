//! The side-by-side report beyond the paper: several controllers over a
//! matrix of faults (each of the seven arm joints × fault models × the
//! five fault schedules of [`EVAL_SCENARIOS`]: the paper's four and
//! `fault_mid_motion`, plus no fault), compared cell by cell with
//! the QP differential IK with oracle fault knowledge ([`YARDSTICK`]), the
//! yardstick of what a classical controller does with that joint lost. Markdown, CSV and JSON.
//!
//! **When a controller counts as worse than the yardstick.** Every cell runs
//! the same episodes for every controller (episode `i` has the same start
//! pose and the same fault-schedule draws), so the outcomes are *paired*.
//! A cell is marked when the exact one-sided McNemar test on the discordant
//! pairs rejects "no worse" at the 5 % level: with `b` = episodes only the
//! yardstick opened and `c` = episodes only the controller opened,
//! `P(X ≥ b | X ~ Bin(b + c, ½)) < 0.05`. This uses the pairing (more
//! power than comparing two Wilson intervals) and never marks a cell on a
//! lower point estimate that chance explains (e.g. 19 of 20 against 20 of 20).

pub mod feasibility;
pub mod limp_statics;
mod render;
pub mod trace;

pub use render::rule_text;

use std::sync::Arc;
use std::time::Instant;

use serde::Serialize;

use crate::config::TaskConfig;
use crate::controller::Controller;
use crate::error::{CoreError, Result};
use crate::eval::{evaluate_counts, ScenarioResult, PAPER_TABLE};
use crate::fault::{scenario_set, FaultModel, Scenario, EVAL_SCENARIOS, PAPER_SCENARIOS};

/// The report's yardstick: the QP differential IK told which joint failed.
pub const YARDSTICK: &str = "ik-qp-fault-aware-oracle";

/// The significance level of the "worse than the yardstick" mark.
pub const WORSE_ALPHA: f64 = 0.05;

/// The effort scale of the `weak` fault model when none is given.
pub const DEFAULT_WEAK_SCALE: f64 = 0.3;

/// The joint the paper breaks.
pub const PAPER_JOINT: &str = "panda_joint3";

/// A fault model of the matrix, by its command-line name.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ModelChoice {
    /// The name: `paper`, `locked`, `limp`, `weak`, `weak:0.5`, `stuck_at:0.3`.
    pub name: String,
    /// The fault model.
    #[serde(skip)]
    pub model: FaultModel,
}

impl ModelChoice {
    /// Parses one name: `paper` (the authors' `stuck_at 0` rad), `locked`
    /// (brake at the angle it failed at), `limp` (no torque), `weak` (effort
    /// × [`DEFAULT_WEAK_SCALE`]), `weak:S`, `stuck_at:V`.
    pub fn parse(name: &str) -> Result<Self> {
        let bad = |reason: &str| CoreError::InvalidValue {
            field: "fault model".into(),
            value: name.into(),
            reason: reason.into(),
        };
        let (head, arg) = match name.split_once(':') {
            Some((h, a)) => (h, Some(a)),
            None => (name, None),
        };
        let number = |a: Option<&str>| -> Result<f64> {
            a.ok_or_else(|| bad("needs a value, e.g. stuck_at:0.5"))?
                .trim()
                .parse::<f64>()
                .map_err(|_| bad("the value after ':' must be a number"))
        };
        let model =
            match (head.trim(), arg) {
                ("paper", None) => FaultModel::StuckAt(0.0),
                ("locked", None) => FaultModel::Locked,
                ("limp", None) => FaultModel::Limp,
                ("weak", None) => FaultModel::Weak(DEFAULT_WEAK_SCALE),
                ("weak", a) => FaultModel::Weak(number(a)?),
                ("stuck_at", a) => FaultModel::StuckAt(number(a)?),
                _ => return Err(bad(
                    "expected paper, locked, limp, weak, weak:S (S in [0, 1]) or stuck_at:V (rad)",
                )),
            };
        crate::fault::JointFault {
            model,
            schedule: crate::fault::FaultSchedule::Always,
        }
        .validate()?;
        Ok(Self {
            name: name.trim().to_owned(),
            model,
        })
    }

    /// Parses a comma-separated list.
    pub fn parse_list(list: &str) -> Result<Vec<Self>> {
        list.split(',').map(Self::parse).collect()
    }
}

/// Parses a joint list: `all` (the task's seven arm joints, the fingers
/// are not part of the matrix) or comma-separated joint names, each checked
/// against the task's joints.
pub fn parse_joints(list: &str, cfg: &TaskConfig) -> Result<Vec<String>> {
    if list.trim() == "all" {
        return Ok(cfg.robot.arm_joints.to_vec());
    }
    let joint_names = cfg.joint_names();
    list.split(',')
        .map(|j| {
            let j = j.trim();
            if joint_names.contains(&j) {
                Ok(j.to_owned())
            } else {
                Err(CoreError::UnknownJoint {
                    name: j.into(),
                    known: joint_names.join(", "),
                })
            }
        })
        .collect()
}

/// `scenario` with every fault moved to `joint` and given `model`; the
/// schedules stay. The name stays too: it names the schedule.
pub fn retarget(scenario: &Scenario, joint: Option<&str>, model: Option<&FaultModel>) -> Scenario {
    let mut s = scenario.clone();
    for f in &mut s.faults {
        if let Some(j) = joint {
            f.joint = j.to_owned();
        }
        if let Some(m) = model {
            f.model = *m;
        }
    }
    s
}

/// The scenarios of `ftc eval`: a set (`paper`: the paper's five; `all`: those
/// and `fault_mid_motion`) or a list of names/files, with the
/// faults moved to `fault_joint` (a joint, a list, or `all`: each scenario
/// once per arm joint, `no_fault` once) and given `fault_model`.
pub fn eval_scenarios(
    cfg: &TaskConfig,
    scenarios: &str,
    fault_joint: Option<&str>,
    fault_model: Option<&str>,
) -> Result<Vec<Scenario>> {
    let base: Vec<Scenario> = if let Some(set) = scenario_set(scenarios) {
        set.iter()
            .map(|n| Scenario::resolve(n, &cfg.joint_names()))
            .collect::<Result<_>>()?
    } else {
        scenarios
            .split(',')
            .map(|n| Scenario::resolve(n.trim(), &cfg.joint_names()))
            .collect::<Result<_>>()?
    };
    let model = fault_model.map(ModelChoice::parse).transpose()?;
    let names = cfg.joint_names();
    let joints = match fault_joint {
        Some(j) => Some(parse_joints(j, cfg)?),
        None => None,
    };
    let mut out = Vec::new();
    for s in &base {
        match &joints {
            Some(js) if !s.faults.is_empty() => {
                for j in js {
                    out.push(retarget(s, Some(j), model.as_ref().map(|m| &m.model)));
                }
            }
            _ => out.push(retarget(s, None, model.as_ref().map(|m| &m.model))),
        }
    }
    for s in &out {
        s.validate(&names)?;
    }
    Ok(out)
}

/// One cell of the matrix: a schedule, a joint and a fault model.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Cell {
    /// The paper scenario whose schedule it uses (`no_fault`, `permanent`, ...).
    pub scenario: String,
    /// The faulted joint (empty for `no_fault`).
    pub joint: String,
    /// The fault model's name ([`ModelChoice::name`]; empty for `no_fault`).
    pub model: String,
    /// Whether this is one of the paper's five cells (panda_joint3, `paper` model).
    pub paper: bool,
    /// The scenario run.
    #[serde(skip)]
    pub faults: Scenario,
}

impl Cell {
    /// A headline cell: no fault, or the paper's fault (`stuck_at 0` rad on
    /// panda_joint3) under any schedule of [`EVAL_SCENARIOS`]: the paper's
    /// five cells and `fault_mid_motion`'s. They run `paper_episodes` and
    /// make the report's first table.
    pub fn headline(&self) -> bool {
        match self.faults.faults.as_slice() {
            [] => true,
            [f] => f.joint == PAPER_JOINT && f.model == FaultModel::StuckAt(0.0),
            _ => false,
        }
    }

    /// Episodes this cell runs: `paper_episodes` for a headline cell, else
    /// `episodes` (the rule of `ftc report --episodes/--paper-episodes`).
    pub fn episodes(&self, episodes: usize, paper_episodes: usize) -> usize {
        if self.headline() {
            paper_episodes
        } else {
            episodes
        }
    }
}

/// The matrix: `no_fault` once, then for each fault schedule of
/// [`EVAL_SCENARIOS`] (the paper's four and `fault_mid_motion`), each model
/// and each joint, a cell. `paper` marks the paper's five (no fault, and the
/// `paper` model on panda_joint3 under the paper's schedules).
pub fn fault_matrix(
    cfg: &TaskConfig,
    joints: &[String],
    models: &[ModelChoice],
) -> Result<Vec<Cell>> {
    let names = cfg.joint_names();
    let mut cells = Vec::new();
    for name in EVAL_SCENARIOS {
        let base = Scenario::load_named(name, &names)?;
        if base.faults.is_empty() {
            cells.push(Cell {
                scenario: name.into(),
                joint: String::new(),
                model: String::new(),
                paper: true,
                faults: base,
            });
            continue;
        }
        for m in models {
            for j in joints {
                let s = retarget(&base, Some(j), Some(&m.model));
                s.validate(&names)?;
                cells.push(Cell {
                    scenario: name.into(),
                    joint: j.clone(),
                    model: m.name.clone(),
                    paper: j == PAPER_JOINT
                        && m.model == FaultModel::StuckAt(0.0)
                        && PAPER_SCENARIOS.contains(&name),
                    faults: s,
                });
            }
        }
    }
    Ok(cells)
}

/// A controller to put in the report.
pub struct ControllerSpec<'a> {
    /// Its name (`ik`, a policy file, ...).
    pub name: String,
    /// Whether it reads the drivers' fault state (the oracle yardstick).
    pub oracle: bool,
    /// Makes one instance per worker.
    pub make: Box<dyn Fn() -> Result<Box<dyn Controller>> + Sync + 'a>,
}

impl ControllerSpec<'_> {
    /// This controller over `scenarios`, `episodes` episodes each from the
    /// base `seed` ([`crate::eval::evaluate`]).
    pub fn evaluate(
        &self,
        cfg: &Arc<TaskConfig>,
        scenarios: &[Scenario],
        episodes: usize,
        seed: u64,
    ) -> Result<Vec<ScenarioResult>> {
        self.evaluate_perturbed(
            cfg,
            scenarios,
            episodes,
            seed,
            &crate::perturb::Perturbation::none(),
        )
    }

    /// [`ControllerSpec::evaluate`] in the world `perturbation` makes of `cfg`.
    pub fn evaluate_perturbed(
        &self,
        cfg: &Arc<TaskConfig>,
        scenarios: &[Scenario],
        episodes: usize,
        seed: u64,
        perturbation: &crate::perturb::Perturbation,
    ) -> Result<Vec<ScenarioResult>> {
        crate::eval::evaluate_perturbed(
            cfg,
            self.make.as_ref(),
            self.oracle,
            scenarios,
            episodes,
            seed,
            perturbation,
        )
    }
}

/// The paired comparison of one controller with the yardstick in one cell.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Comparison {
    /// The yardstick's success rate in this cell.
    pub yardstick_rate: f64,
    /// Episodes only the yardstick opened (`b`).
    pub yardstick_only: usize,
    /// Episodes only this controller opened (`c`).
    pub controller_only: usize,
    /// One-sided exact McNemar p-value of "this controller is no worse".
    pub p_value: f64,
    /// `p_value < WORSE_ALPHA`: marked worse than the yardstick.
    pub worse: bool,
}

/// One controller's results over the matrix.
#[derive(Clone, Debug, Serialize)]
pub struct ControllerRun {
    /// The controller.
    pub controller: String,
    /// Whether it read the drivers' fault state (an oracle).
    #[serde(skip)]
    pub oracle: bool,
    /// Episodes run in all.
    pub episodes_run: usize,
    /// Wall-clock time of its evaluation, s.
    pub wall_s: f64,
    /// Episodes per second (in-process, all cores).
    pub episodes_per_s: f64,
    /// One result per cell, in the order of [`Report::cells`].
    #[serde(skip)]
    pub results: Vec<ScenarioResult>,
    /// One comparison per cell with the yardstick (`None` for the yardstick
    /// itself, or without one).
    #[serde(skip)]
    pub comparisons: Vec<Option<Comparison>>,
}

/// The whole report.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// Base seed.
    pub seed: u64,
    /// Episodes per cell outside the paper's five.
    pub episodes: usize,
    /// Episodes per cell in the paper's five.
    pub paper_episodes: usize,
    /// The fault models.
    pub models: Vec<ModelChoice>,
    /// The cells.
    pub cells: Vec<Cell>,
    /// The controllers, in the order given.
    pub runs: Vec<ControllerRun>,
    /// Index into `runs` of the yardstick (the first oracle controller).
    pub yardstick: Option<usize>,
    /// The feasibility bound per (joint, model) of the matrix, over the
    /// start poses of the matrix's `episodes` ([`feasibility`]).
    pub feasibility: Vec<feasibility::FeasibilityCell>,
    /// The bound for the paper's fault over the headline cells' `paper_episodes` start poses.
    pub headline_feasibility: Option<feasibility::FeasibilityCell>,
    /// Where the episodes ran, for the Markdown's throughput column
    /// (`in-process` unless set, e.g. `over Ray`).
    #[serde(skip)]
    pub ran: Option<String>,
}

/// `P(X ≥ b)` for `X ~ Bin(b + c, ½)`: the exact one-sided McNemar p-value
/// that the first of two paired methods is not better than the second,
/// given `b` pairs only the first won and `c` only the second won.
pub fn mcnemar_one_sided(b: usize, c: usize) -> f64 {
    let n = b + c;
    if b == 0 {
        return 1.0;
    }
    // ln C(n, k) by running sums; ½ⁿ in log space (n may exceed 1000).
    let ln_half_n = n as f64 * 0.5f64.ln();
    let mut ln_choose = 0.0; // ln C(n, 0)
    let mut p = 0.0;
    for k in 0..=n {
        if k > 0 {
            ln_choose += ((n - k + 1) as f64).ln() - (k as f64).ln();
        }
        if k >= b {
            p += (ln_choose + ln_half_n).exp();
        }
    }
    p.min(1.0)
}

/// Compares `ours` with `yardstick` (the same cell: paired by episode).
pub fn compare(ours: &ScenarioResult, yardstick: &ScenarioResult) -> Comparison {
    let (mut b, mut c) = (0, 0);
    for (o, y) in ours.outcomes.iter().zip(&yardstick.outcomes) {
        debug_assert_eq!(o.seed, y.seed);
        match (o.success_strict, y.success_strict) {
            (false, true) => b += 1,
            (true, false) => c += 1,
            _ => {}
        }
    }
    let p_value = mcnemar_one_sided(b, c);
    Comparison {
        yardstick_rate: yardstick.strict.success_strict_rate,
        yardstick_only: b,
        controller_only: c,
        p_value,
        worse: p_value < WORSE_ALPHA,
    }
}

/// Runs every controller over every cell: the headline cells
/// ([`Cell::headline`]) with `paper_episodes` episodes, the others with
/// `episodes`. After each
/// controller, `progress` gets the report so far (the controllers done, in
/// the order given; marks once the yardstick has run), so a long run can be
/// written out as it goes. ([`Report::start`] and [`Report::add_run`] are
/// the same steps for episodes run elsewhere, e.g. on a Ray cluster.)
#[allow(clippy::too_many_arguments)]
pub fn run_report(
    cfg: &Arc<TaskConfig>,
    controllers: &[ControllerSpec],
    cells: Vec<Cell>,
    models: Vec<ModelChoice>,
    episodes: usize,
    paper_episodes: usize,
    seed: u64,
    progress: &mut dyn FnMut(&Report),
) -> Result<Report> {
    let mut report = Report::start(cfg, cells, models, episodes, paper_episodes, seed)?;
    for spec in controllers {
        let started = Instant::now();
        let plan = report.plan();
        let results = evaluate_counts(cfg, spec.make.as_ref(), spec.oracle, &plan, seed)?;
        report.add_run(
            &spec.name,
            spec.oracle,
            results,
            started.elapsed().as_secs_f64(),
        )?;
        progress(&report);
    }
    Ok(report)
}

impl Report {
    /// A report with no controller run yet: the cells, their episode counts
    /// (`paper_episodes` for the headline cells, `episodes` for the others)
    /// and the feasibility ceiling, which needs no controller.
    pub fn start(
        cfg: &Arc<TaskConfig>,
        cells: Vec<Cell>,
        models: Vec<ModelChoice>,
        episodes: usize,
        paper_episodes: usize,
        seed: u64,
    ) -> Result<Self> {
        let mut report = Report {
            seed,
            episodes,
            paper_episodes,
            models,
            cells,
            runs: Vec::new(),
            yardstick: None,
            feasibility: Vec::new(),
            headline_feasibility: None,
            ran: None,
        };
        let ik = crate::controller::IkBaselineConfig::shipped()?;
        let mut joints: Vec<String> = Vec::new();
        for c in &report.cells {
            if !c.joint.is_empty() && !joints.contains(&c.joint) {
                joints.push(c.joint.clone());
            }
        }
        report.feasibility =
            feasibility::feasibility_table(cfg, &ik, &joints, &report.models, episodes, seed)?;
        if report
            .cells
            .iter()
            .any(|c| c.headline() && !c.joint.is_empty())
        {
            let paper = ModelChoice::parse("paper")?;
            report.headline_feasibility = feasibility::feasibility_table(
                cfg,
                &ik,
                &[PAPER_JOINT.to_string()],
                &[paper],
                paper_episodes,
                seed,
            )?
            .pop();
        }
        Ok(report)
    }

    /// Episodes of cell `k`: `paper_episodes` for a headline cell, else `episodes`.
    pub fn episodes_of(&self, k: usize) -> usize {
        self.cells[k].episodes(self.episodes, self.paper_episodes)
    }

    /// Every cell's scenario and episode count, in cell order: what each
    /// controller runs ([`crate::eval::evaluate_counts`]).
    pub fn plan(&self) -> Vec<(&Scenario, usize)> {
        (0..self.cells.len())
            .map(|k| (&self.cells[k].faults, self.episodes_of(k)))
            .collect()
    }

    /// Adds one controller's rows (one per cell, in cell order, each with
    /// [`Report::episodes_of`] outcomes from the report's seed), run in
    /// `wall_s` seconds, and compares every run with the yardstick: the QP
    /// oracle when it has run, else the first oracle controller.
    pub fn add_run(
        &mut self,
        controller: &str,
        oracle: bool,
        results: Vec<ScenarioResult>,
        wall_s: f64,
    ) -> Result<()> {
        let refused = |reason: String| CoreError::InvalidValue {
            field: "report run".into(),
            value: controller.into(),
            reason,
        };
        if results.len() != self.cells.len() {
            return Err(refused(format!(
                "{} rows for {} cells",
                results.len(),
                self.cells.len()
            )));
        }
        for (k, r) in results.iter().enumerate() {
            let want = self.episodes_of(k);
            if r.outcomes.len() != want {
                return Err(refused(format!(
                    "cell {k} ({} {} {}) has {} episodes, expected {want}",
                    self.cells[k].scenario,
                    self.cells[k].joint,
                    self.cells[k].model,
                    r.outcomes.len()
                )));
            }
        }
        let episodes_run = results.iter().map(|r| r.outcomes.len()).sum();
        self.runs.push(ControllerRun {
            controller: controller.to_owned(),
            oracle,
            episodes_run,
            wall_s,
            episodes_per_s: episodes_run as f64 / wall_s.max(1e-9),
            results,
            comparisons: Vec::new(),
        });
        self.yardstick = self
            .runs
            .iter()
            .position(|r| r.controller == YARDSTICK)
            .or_else(|| self.runs.iter().position(|r| r.oracle));
        self.compare_all();
        Ok(())
    }
}

impl Report {
    /// (Re)computes every run's comparisons with the yardstick.
    fn compare_all(&mut self) {
        let reference = self.yardstick.map(|y| self.runs[y].results.clone());
        let y = self.yardstick;
        for (k, run) in self.runs.iter_mut().enumerate() {
            run.comparisons = match &reference {
                Some(yr) => run
                    .results
                    .iter()
                    .zip(yr)
                    .map(|(r, y_r)| (Some(k) != y).then(|| compare(r, y_r)))
                    .collect(),
                None => vec![None; run.results.len()],
            };
        }
    }

    fn cell_index(&self, scenario: &str, joint: &str, model: &str) -> Option<usize> {
        self.cells
            .iter()
            .position(|c| c.scenario == scenario && c.joint == joint && c.model == model)
    }

    /// The paper's five cells, in table order (those present).
    pub fn paper_cells(&self) -> Vec<usize> {
        PAPER_SCENARIOS
            .iter()
            .filter_map(|s| self.cells.iter().position(|c| c.paper && c.scenario == *s))
            .collect()
    }

    /// The headline cells ([`Cell::headline`]) in the order of
    /// [`EVAL_SCENARIOS`]: the paper's five, then `fault_mid_motion`'s.
    pub fn headline_cells(&self) -> Vec<usize> {
        EVAL_SCENARIOS
            .iter()
            .filter_map(|s| {
                self.cells
                    .iter()
                    .position(|c| c.headline() && c.scenario == *s)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mcnemar_matches_binomial_tails() {
        // b = 5, c = 0: ½⁵ = 0.03125 (the smallest b that is significant alone).
        assert!((mcnemar_one_sided(5, 0) - 0.03125).abs() < 1e-12);
        assert!(mcnemar_one_sided(4, 0) > WORSE_ALPHA);
        // b = 1, c = 0 (19 of 20 against 20 of 20): p = 0.5, not marked.
        assert!((mcnemar_one_sided(1, 0) - 0.5).abs() < 1e-12);
        // b = 0: p = 1; symmetric b = c: p > ½.
        assert_eq!(mcnemar_one_sided(0, 7), 1.0);
        assert!(mcnemar_one_sided(6, 6) > 0.5);
        // b = 8, c = 2: P(X ≥ 8 | Bin(10, ½)) = 56/1024.
        assert!((mcnemar_one_sided(8, 2) - 56.0 / 1024.0).abs() < 1e-12);
        // Large n stays finite and in [0, 1].
        let p = mcnemar_one_sided(700, 600);
        assert!(p.is_finite() && p > 0.0 && p < 0.01, "{p}");
    }

    #[test]
    fn model_names_parse_and_bad_ones_carry_the_value() {
        assert_eq!(
            ModelChoice::parse("paper").unwrap().model,
            FaultModel::StuckAt(0.0)
        );
        assert_eq!(
            ModelChoice::parse("locked").unwrap().model,
            FaultModel::Locked
        );
        assert_eq!(ModelChoice::parse("limp").unwrap().model, FaultModel::Limp);
        assert_eq!(
            ModelChoice::parse("weak").unwrap().model,
            FaultModel::Weak(DEFAULT_WEAK_SCALE)
        );
        assert_eq!(
            ModelChoice::parse("weak:0.5").unwrap().model,
            FaultModel::Weak(0.5)
        );
        assert_eq!(
            ModelChoice::parse("stuck_at:-0.4").unwrap().model,
            FaultModel::StuckAt(-0.4)
        );
        for bad in ["frozen", "weak:2", "weak:x", "stuck_at"] {
            let e = ModelChoice::parse(bad).unwrap_err().to_string();
            assert!(
                e.contains(bad.split(':').next_back().unwrap()),
                "{bad}: {e}"
            );
        }
    }

    #[test]
    fn joints_parse() {
        let cfg = TaskConfig::shipped().unwrap();
        let all = parse_joints("all", &cfg).unwrap();
        assert_eq!(all.len(), 7);
        assert_eq!(all[0], "panda_joint1");
        assert_eq!(all[6], "panda_joint7");
        assert_eq!(
            parse_joints("panda_joint2, panda_joint5", &cfg).unwrap(),
            vec!["panda_joint2", "panda_joint5"]
        );
        let e = parse_joints("panda_joint9", &cfg).unwrap_err().to_string();
        assert!(e.contains("panda_joint9"), "{e}");
    }

    #[test]
    fn controller_tables_get_one_column_per_controller() {
        let run = |name: &str| ControllerRun {
            controller: name.into(),
            oracle: false,
            episodes_run: 0,
            wall_s: 0.0,
            episodes_per_s: 0.0,
            results: Vec::new(),
            comparisons: Vec::new(),
        };
        let report = Report {
            seed: 0,
            episodes: 0,
            paper_episodes: 0,
            models: Vec::new(),
            cells: Vec::new(),
            runs: vec![run("ik"), run("ik-fault-aware")],
            yardstick: None,
            feasibility: Vec::new(),
            headline_feasibility: None,
            ran: None,
        };
        let mut s = String::new();
        report.controller_table_header(&mut s, &["schedule", "joint"]);
        assert_eq!(
            s,
            "| schedule | joint | `ik` | `ik-fault-aware` |\n|---|---|---|---|\n"
        );
        s.clear();
        report.controller_table_header(&mut s, &[]);
        assert_eq!(s, "| `ik` | `ik-fault-aware` |\n|---|---|\n");
    }

    /// A result of `cell` with `early` of its 10 episodes done before the
    /// fault's last switch.
    fn fake_result(cell: &Cell, early: usize) -> ScenarioResult {
        ScenarioResult {
            scenario: cell.scenario.clone(),
            faulted_joint: cell.joint.clone(),
            fault_model: crate::eval::fault_model_label(&cell.faults),
            strict: Default::default(),
            summary: crate::eval::SuccessSummary::of(10, 10, &[3.0; 10]),
            std_completion_s: 0.0,
            grasp_fraction: 1.0,
            peak_ee_speed: 0.5,
            peak_joint_speed_ratio: 0.5,
            finished_before_fault: early,
            finished_before_fault_fraction: if cell.faults.faults.is_empty() {
                f64::NAN
            } else {
                early as f64 / 10.0
            },
            outcomes: Vec::new(),
        }
    }

    #[test]
    fn markdown_names_the_rows_finished_before_the_fault_switch_per_controller() {
        let cfg = TaskConfig::shipped().unwrap();
        let joints = vec![PAPER_JOINT.to_owned()];
        let models = ModelChoice::parse_list("paper").unwrap();
        let cells = fault_matrix(&cfg, &joints, &models).unwrap();
        let early = |c: &Cell| match c.scenario.as_str() {
            "works_first_half" => 10,
            "works_second_half" => 4,
            _ => 0,
        };
        let run = |name: &str, fast: bool| ControllerRun {
            controller: name.into(),
            oracle: false,
            episodes_run: 0,
            wall_s: 1.0,
            episodes_per_s: 0.0,
            results: cells
                .iter()
                .map(|c| fake_result(c, if fast { early(c) } else { 0 }))
                .collect(),
            comparisons: vec![None; cells.len()],
        };
        let report = Report {
            seed: 0,
            episodes: 10,
            paper_episodes: 10,
            models,
            cells: cells.clone(),
            runs: vec![run("ik", true), run("slow", false)],
            yardstick: None,
            feasibility: Vec::new(),
            headline_feasibility: None,
            ran: None,
        };
        assert_eq!(report.headline_cells().len(), 6);
        let md = report.to_markdown("");
        assert!(
            md.contains("- `ik`: works_first_half 100 %, works_second_half 40 %\n"),
            "{md}"
        );
        assert!(md.contains("- `slow`: none\n"), "{md}");
        assert!(
            md.contains("- `ik`: works_first_half panda_joint3 100 %, works_second_half panda_joint3 40 %\n"),
            "{md}"
        );
        assert!(md.contains("| fault_mid_motion |"), "{md}");
        let json = report.to_json();
        let c = &json["cells"][4];
        assert_eq!(c["scenario"], "works_second_half");
        assert_eq!(c["results"]["ik"]["finished_before_fault"], 4);
        assert_eq!(c["results"]["ik"]["finished_before_fault_fraction"], 0.4);
        assert_eq!(json["cells"][5]["headline_cell"], true);
        assert_eq!(json["cells"][5]["paper_cell"], false);
    }

    #[test]
    fn a_run_that_does_not_fit_the_cells_is_refused() {
        let cfg = TaskConfig::shipped().unwrap();
        let models = ModelChoice::parse_list("paper").unwrap();
        let cells = fault_matrix(&cfg, &[PAPER_JOINT.to_owned()], &models).unwrap();
        let mut report = Report {
            seed: 0,
            episodes: 10,
            paper_episodes: 10,
            models,
            cells: cells.clone(),
            runs: Vec::new(),
            yardstick: None,
            feasibility: Vec::new(),
            headline_feasibility: None,
            ran: None,
        };
        let rows: Vec<ScenarioResult> = cells.iter().map(|c| fake_result(c, 0)).collect();
        let e = report
            .add_run("ik", false, rows[1..].to_vec(), 1.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("5 rows for 6 cells"), "{e}");
        // The fake rows hold no outcomes: 0 episodes where 10 were planned.
        let e = report
            .add_run("ik", false, rows, 1.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("expected 10"), "{e}");
        assert!(report.runs.is_empty());
    }

    #[test]
    fn matrix_has_every_joint_model_and_schedule_once() {
        let cfg = TaskConfig::shipped().unwrap();
        let joints = parse_joints("all", &cfg).unwrap();
        let models = ModelChoice::parse_list("paper,locked,limp,weak").unwrap();
        let cells = fault_matrix(&cfg, &joints, &models).unwrap();
        assert_eq!(cells.len(), 1 + 5 * 4 * 7);
        assert_eq!(cells.iter().filter(|c| c.paper).count(), 5);
        // The paper's five and fault_mid_motion's paper-fault cell.
        let headline: Vec<&str> = cells
            .iter()
            .filter(|c| c.headline())
            .map(|c| c.scenario.as_str())
            .collect();
        assert_eq!(headline, EVAL_SCENARIOS);
        let mid = cells
            .iter()
            .find(|c| {
                c.scenario == "fault_mid_motion" && c.joint == "panda_joint2" && c.model == "locked"
            })
            .unwrap();
        assert_eq!(
            mid.faults.faults[0].schedule,
            crate::fault::FaultSchedule::onset()
        );
        assert!(!mid.headline() && !mid.paper);
        let c = cells
            .iter()
            .find(|c| {
                c.scenario == "works_second_half" && c.joint == "panda_joint6" && c.model == "limp"
            })
            .unwrap();
        assert_eq!(c.faults.faults.len(), 1);
        assert_eq!(c.faults.faults[0].joint, "panda_joint6");
        assert_eq!(c.faults.faults[0].model, FaultModel::Limp);
        assert_eq!(
            c.faults.faults[0].schedule,
            crate::fault::FaultSchedule::FirstHalf { switch: 255 }
        );
    }
}

#[cfg(test)]
mod episode_tests {
    use super::*;
    use crate::controller::{run_episode, IkBaseline, IkBaselineConfig, IkMode};
    use crate::env::{DrawerEnv, FaultPlan};
    use crate::fault::derive_seed;

    fn ik(cfg: &Arc<TaskConfig>, mode: IkMode) -> Result<Box<dyn Controller>> {
        Ok(Box::new(IkBaseline::new(
            mode,
            IkBaselineConfig::shipped()?,
            Arc::clone(cfg),
        )?))
    }

    /// Regression: outcomes depended on how the episodes were split over
    /// the worker threads (a reused scene after an episode with contacts
    /// differs from a fresh one). Each episode must equal the one a fresh
    /// `ftc episode` runs, with any number of threads.
    #[test]
    fn evaluation_is_the_same_episode_whatever_the_thread_split() {
        let cfg = Arc::new(TaskConfig::shipped().unwrap());
        let names = cfg.joint_names();
        let scenarios: Vec<Scenario> = ["works_second_half", "permanent"]
            .iter()
            .map(|n| Scenario::load_named(n, &names).unwrap())
            .collect();
        let make = || ik(&cfg, IkMode::FaultAware);
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| crate::eval::evaluate(&cfg, &make, false, &scenarios, 3, 0).unwrap())
        };
        let one = run(1);
        let two = run(2);
        for (a, b) in one.iter().zip(&two) {
            assert_eq!(a.outcomes, b.outcomes, "{}", a.scenario);
        }
        // And each is the fresh single episode.
        for (sc, row) in scenarios.iter().zip(&one) {
            for (i, o) in row.outcomes.iter().enumerate() {
                let mut env = DrawerEnv::new(Arc::clone(&cfg)).unwrap();
                env.set_fault_plan(FaultPlan::Scenario(sc.clone()));
                let s = derive_seed(0, i as u64);
                env.reset(s);
                let mut c = make().unwrap();
                let stats = run_episode(&mut env, c.as_mut(), false);
                assert_eq!(o.success, stats.success, "{} episode {i}", sc.name);
                assert_eq!(
                    o.completion_s, stats.completion_time_s,
                    "{} episode {i}",
                    sc.name
                );
            }
        }
    }

    /// The traced episode is the same episode as `run_episode`'s, and the
    /// trace starts at the TCP's start pose on the desired path.
    #[test]
    fn trace_is_the_same_episode_and_starts_on_the_path() {
        let cfg = Arc::new(TaskConfig::shipped().unwrap());
        let names = cfg.joint_names();
        let sc = Scenario::load_named("permanent", &names).unwrap();
        let fresh = || {
            let mut env = DrawerEnv::new(Arc::clone(&cfg)).unwrap();
            env.set_fault_plan(FaultPlan::Scenario(sc.clone()));
            env.reset(7);
            env
        };
        let mut env = fresh();
        let mut c = ik(&cfg, IkMode::FaultAwareOracle).unwrap();
        let plain = run_episode(&mut env, c.as_mut(), true);
        let mut env = fresh();
        let mut c = ik(&cfg, IkMode::FaultAwareOracle).unwrap();
        let (traced, rows) = trace::trace_episode(
            &mut env,
            c.as_mut(),
            true,
            &IkBaselineConfig::shipped().unwrap(),
        )
        .unwrap();
        assert_eq!(plain, traced);
        assert_eq!(rows.len() as u32, traced.steps + 1);
        let first = rows[0];
        for k in 0..3 {
            assert!((first.tcp[k] - first.desired[k]).abs() < 1e-9, "{first:?}");
        }
        // The TCP from the kinematics matches the physics' TCP in the world.
        let p = env.scene().tcp_pose().translation.vector;
        let last = rows.last().unwrap();
        for k in 0..3 {
            assert!((last.tcp[k] - p[k]).abs() < 5e-3, "{:?} vs {p:?}", last.tcp);
        }
        // Row 0 is the reset state, before any step: no fault has acted yet.
        assert!(rows[1..].iter().all(|r| r.fault_active[2]));
        let csv = trace::trace_to_csv(&rows);
        assert_eq!(csv.lines().count(), rows.len() + 1);
        assert_eq!(
            csv.lines().next().unwrap().split(',').count(),
            csv.lines().nth(1).unwrap().split(',').count()
        );
    }
}
