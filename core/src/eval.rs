//! In-process evaluation: a controller over fault scenarios, N seeded
//! episodes each, in parallel over the cores; the paper's table with 95 %
//! Wilson intervals, as Markdown, CSV and JSON.

use std::ops::Range;
use std::sync::Arc;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::config::TaskConfig;
use crate::controller::{run_episode, run_episode_perturbed, Controller};
use crate::env::{DrawerEnv, FaultPlan};
use crate::error::Result;
use crate::fault::{derive_seed, FaultModel, Scenario};
use crate::perturb::Perturbation;
use crate::task::EpisodeStats;

/// The outcome of one evaluated episode (JSON both ways: a distributed
/// evaluation's workers send them back to be summarised).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeOutcome {
    /// The episode's reset seed.
    pub seed: u64,
    /// Drawer opened past the threshold.
    pub success: bool,
    /// Time of the first successful step, s.
    pub completion_s: Option<f64>,
    /// Fraction of the drawer's travel with both fingers around the handle.
    pub grasp_travel_fraction: f64,
    /// Peak tool-centre-point speed, m/s.
    pub peak_ee_speed: f64,
    /// Peak joint speed over its limit.
    pub peak_joint_speed_ratio: f64,
    /// The control step at which the episode's fault schedules last change
    /// state ([`DrawerEnv::last_fault_change_step`]: the onset, or the
    /// recovery of `first_half`; `None` without faults).
    pub last_fault_change_step: Option<u32>,
    /// Succeeded within `last_fault_change_step` control steps: the episode
    /// never saw the schedule's last change, so it ran as the `no_fault` or
    /// the `permanent` episode of its seed does and tests nothing the
    /// schedule adds.
    pub finished_before_fault: bool,
    /// The strict success ([`EpisodeStats::success_strict`]): opened past the
    /// threshold by a true grasp, with no reflex.
    pub success_strict: bool,
    /// The reflex that ended the episode, by libfranka's name.
    pub reflex: Option<crate::motion::ReflexKind>,
    /// Peak TCP speed measured at the physics rate, m/s.
    pub peak_tcp_speed: f64,
    /// Peak TCP acceleration measured at the physics rate, m/s².
    pub peak_tcp_acceleration: f64,
    /// Share of physics steps with the TCP within every Cartesian limit.
    pub within_cartesian_limits_fraction: f64,
    /// Highest measured acceleration of a joint not in fault motion, over its limit.
    pub peak_joint_acceleration_ratio: f64,
}

/// A row's strict columns: the strict success with its interval, and the
/// reflexes and Cartesian motion measured at the physics rate.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct StrictSummary {
    /// Episodes with a strict success.
    pub successes_strict: usize,
    /// successes_strict / episodes.
    pub success_strict_rate: f64,
    /// Lower end of its 95 % Wilson interval.
    pub success_strict_ci95_low: f64,
    /// Upper end of its 95 % Wilson interval.
    pub success_strict_ci95_high: f64,
    /// Share of episodes ended by a reflex.
    pub reflex_rate: f64,
    /// Episodes ended by each reflex, by name.
    pub reflexes: std::collections::BTreeMap<String, usize>,
    /// Highest TCP speed over the episodes, m/s.
    pub peak_tcp_speed: f64,
    /// Highest TCP acceleration over the episodes, m/s².
    pub peak_tcp_acceleration: f64,
    /// Mean share of physics steps within the Cartesian limits.
    pub within_cartesian_limits_fraction: f64,
}

impl StrictSummary {
    /// The strict columns of `outcomes`.
    pub fn of(outcomes: &[EpisodeOutcome]) -> Self {
        let n = outcomes.len();
        let k = outcomes.iter().filter(|o| o.success_strict).count();
        let (lo, hi) = wilson_interval(k, n);
        let mut reflexes = std::collections::BTreeMap::new();
        for r in outcomes.iter().filter_map(|o| o.reflex) {
            *reflexes.entry(r.name().to_owned()).or_insert(0) += 1;
        }
        let per = |x: usize| if n == 0 { 0.0 } else { x as f64 / n as f64 };
        Self {
            successes_strict: k,
            success_strict_rate: per(k),
            success_strict_ci95_low: lo,
            success_strict_ci95_high: hi,
            reflex_rate: per(reflexes.values().sum()),
            reflexes,
            peak_tcp_speed: outcomes
                .iter()
                .map(|o| o.peak_tcp_speed)
                .fold(0.0, f64::max),
            peak_tcp_acceleration: outcomes
                .iter()
                .map(|o| o.peak_tcp_acceleration)
                .fold(0.0, f64::max),
            within_cartesian_limits_fraction: if n == 0 {
                1.0
            } else {
                outcomes
                    .iter()
                    .map(|o| o.within_cartesian_limits_fraction)
                    .sum::<f64>()
                    / n as f64
            },
        }
    }
}

impl EpisodeOutcome {
    /// `s` is the episode's statistics as [`run_episode`] leaves them (it
    /// stops at the first successful step, so `s.steps` is the completion
    /// step); `last_change` is [`DrawerEnv::last_fault_change_step`].
    fn from_stats(seed: u64, s: &EpisodeStats, last_change: Option<u32>) -> Self {
        Self {
            seed,
            success: s.success,
            completion_s: s.completion_time_s,
            grasp_travel_fraction: s.grasp_travel_fraction(),
            peak_ee_speed: s.peak_ee_speed_mps,
            peak_joint_speed_ratio: s.peak_joint_speed_ratio,
            last_fault_change_step: last_change,
            finished_before_fault: finished_before(s, last_change),
            success_strict: s.success_strict(),
            reflex: s.reflex.map(|r| r.kind),
            peak_tcp_speed: s.motion.peak_tcp_speed,
            peak_tcp_acceleration: s.motion.peak_tcp_acceleration,
            within_cartesian_limits_fraction: s.motion.within_cartesian_limits_fraction(),
            peak_joint_acceleration_ratio: s.motion.peak_joint_acceleration_ratio,
        }
    }
}

/// Whether the episode `s` succeeded before the fault's last change at
/// control step `last_change`: the steps it actuated, `0..s.steps`, all
/// came before it (the fault acts from the actuation of its step on).
fn finished_before(s: &EpisodeStats, last_change: Option<u32>) -> bool {
    s.success && last_change.is_some_and(|c| s.steps <= c)
}

/// How often a set of episodes opened the drawer and how fast: the columns
/// every evaluation reports, in-process ([`ScenarioResult`]) and over the
/// ROS 2 graph (`ftc eval --graph`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SuccessSummary {
    /// Episodes run.
    pub episodes: usize,
    /// Successful episodes.
    pub successes: usize,
    /// successes / episodes (0 without episodes).
    pub success_rate: f64,
    /// Lower end of the 95 % Wilson interval.
    pub ci95_low: f64,
    /// Upper end of the 95 % Wilson interval.
    pub ci95_high: f64,
    /// Mean completion time of the successful episodes, s (NaN if none).
    pub mean_completion_s: f64,
}

impl SuccessSummary {
    /// Of `episodes` episodes, `successes` successful, `completion_s` the
    /// completion times of the successful ones, s.
    pub fn of(episodes: usize, successes: usize, completion_s: &[f64]) -> Self {
        let (ci95_low, ci95_high) = wilson_interval(successes, episodes);
        Self {
            episodes,
            successes,
            success_rate: if episodes == 0 {
                0.0
            } else {
                successes as f64 / episodes as f64
            },
            ci95_low,
            ci95_high,
            mean_completion_s: if completion_s.is_empty() {
                f64::NAN
            } else {
                completion_s.iter().sum::<f64>() / completion_s.len() as f64
            },
        }
    }
}

/// One row of the table.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ScenarioResult {
    /// Scenario name.
    pub scenario: String,
    /// The faulted joints, comma-separated (empty for none).
    pub faulted_joint: String,
    /// The fault models of those joints ([`model_label`]), comma-separated.
    pub fault_model: String,
    /// Episodes, successes, success rate with its interval, mean completion time.
    #[serde(flatten)]
    pub summary: SuccessSummary,
    /// The strict success with its interval, the reflexes, the Cartesian motion.
    #[serde(flatten)]
    pub strict: StrictSummary,
    /// Standard deviation of the completion time, s.
    pub std_completion_s: f64,
    /// Fraction of successes opened by a true grasp (≥ 90 % of the travel grasped).
    pub grasp_fraction: f64,
    /// Highest tool-centre-point speed over all episodes, m/s.
    pub peak_ee_speed: f64,
    /// Highest joint speed over its limit, over all episodes.
    pub peak_joint_speed_ratio: f64,
    /// Episodes that succeeded before the fault schedule's last change of
    /// state ([`EpisodeOutcome::finished_before_fault`]; its onset, or the
    /// recovery of `first_half`). For them the row ran the `no_fault` or the
    /// `permanent` episode again: e.g. a controller done before step 255
    /// makes `works_first_half` the same run as `no_fault`.
    pub finished_before_fault: usize,
    /// `finished_before_fault` / episodes, in [0, 1] (NaN, `null` in JSON,
    /// for a scenario without faults or without episodes).
    pub finished_before_fault_fraction: f64,
    /// Every episode.
    pub outcomes: Vec<EpisodeOutcome>,
}

impl ScenarioResult {
    /// The CSV columns of [`ScenarioResult::csv_values`], comma-separated
    /// (shared by `ftc eval --csv` and the report's CSV).
    pub const CSV_COLUMNS: &'static str = "episodes,successes,success_rate,ci95_low,ci95_high,mean_completion_s,std_completion_s,grasp_fraction,peak_ee_speed,peak_joint_speed_ratio,successes_strict,success_strict_rate,success_strict_ci95_low,success_strict_ci95_high,reflex_rate,peak_tcp_speed,peak_tcp_acceleration,within_cartesian_limits_fraction";

    /// The row's statistics as CSV values in the order of
    /// [`ScenarioResult::CSV_COLUMNS`] (full precision, `NaN` where undefined).
    pub fn csv_values(&self) -> String {
        let s = &self.summary;
        let t = &self.strict;
        format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            s.episodes,
            s.successes,
            s.success_rate,
            s.ci95_low,
            s.ci95_high,
            s.mean_completion_s,
            self.std_completion_s,
            self.grasp_fraction,
            self.peak_ee_speed,
            self.peak_joint_speed_ratio,
            t.successes_strict,
            t.success_strict_rate,
            t.success_strict_ci95_low,
            t.success_strict_ci95_high,
            t.reflex_rate,
            t.peak_tcp_speed,
            t.peak_tcp_acceleration,
            t.within_cartesian_limits_fraction
        )
    }

    /// The completion time for a Markdown table, `mean ± sd` with two
    /// decimals and `unit` appended (`–` without successes).
    pub fn completion_text(&self, unit: &str) -> String {
        if self.summary.mean_completion_s.is_nan() {
            "–".into()
        } else {
            format!(
                "{:.2} ± {:.2}{unit}",
                self.summary.mean_completion_s, self.std_completion_s
            )
        }
    }

    /// `finished_before_fault_fraction` in % for a Markdown table (`–`
    /// without faults).
    pub fn finished_before_fault_percent(&self) -> String {
        if self.finished_before_fault_fraction.is_nan() {
            "–".into()
        } else {
            format!("{:.0}", 100.0 * self.finished_before_fault_fraction)
        }
    }

    /// The grasped share of the successes in % for a Markdown table (`–`
    /// without successes).
    pub fn grasped_percent(&self) -> String {
        if self.grasp_fraction.is_nan() {
            "–".into()
        } else {
            format!("{:.0}", 100.0 * self.grasp_fraction)
        }
    }
}

/// The 95 % Wilson score interval of `k` successes in `n` trials.
pub fn wilson_interval(k: usize, n: usize) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let z = 1.959_963_984_540_054_f64;
    let (k, n) = (k as f64, n as f64);
    let p = k / n;
    let denom = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / denom;
    let half = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / denom;
    // The interval contains p: clamped there too, since rounding put the lower
    // end of 0 successes at 5.6e-17 (above the rate it bounds).
    ((centre - half).clamp(0.0, p), (centre + half).clamp(p, 1.0))
}

/// Runs `episodes` episodes of each scenario with a fresh controller from
/// `make` per worker. Episode `i` of every scenario is reset with
/// `derive_seed(seed, i)`, so scenarios (and controllers) are paired by
/// start pose and by the random draws of the fault schedules. All
/// (scenario, episode) pairs form one parallel job list over the cores, so
/// short scenarios do not leave a core idle; every episode depends only on
/// its scenario and seed, so the result does not depend on the split.
pub fn evaluate(
    cfg: &Arc<TaskConfig>,
    make: &(dyn Fn() -> Result<Box<dyn Controller>> + Sync),
    oracle: bool,
    scenarios: &[Scenario],
    episodes: usize,
    seed: u64,
) -> Result<Vec<ScenarioResult>> {
    evaluate_perturbed(
        cfg,
        make,
        oracle,
        scenarios,
        episodes,
        seed,
        &Perturbation::none(),
    )
}

/// [`evaluate`] in the world `perturbation` makes of `cfg`
/// ([`evaluate_episodes_perturbed`]): the same episodes, seeds and faults.
pub fn evaluate_perturbed(
    cfg: &Arc<TaskConfig>,
    make: &(dyn Fn() -> Result<Box<dyn Controller>> + Sync),
    oracle: bool,
    scenarios: &[Scenario],
    episodes: usize,
    seed: u64,
    perturbation: &Perturbation,
) -> Result<Vec<ScenarioResult>> {
    let plan: Vec<(&Scenario, usize)> = scenarios.iter().map(|s| (s, episodes)).collect();
    evaluate_plan(cfg, make, oracle, &plan, seed, perturbation)
}

/// [`evaluate`] with its own episode count per scenario: scenario `k` runs
/// `plan[k].1` episodes, episode `i` reset with `derive_seed(seed, i)` (so
/// the first episodes of a scenario are the same whatever its count).
pub fn evaluate_counts(
    cfg: &Arc<TaskConfig>,
    make: &(dyn Fn() -> Result<Box<dyn Controller>> + Sync),
    oracle: bool,
    plan: &[(&Scenario, usize)],
    seed: u64,
) -> Result<Vec<ScenarioResult>> {
    evaluate_plan(cfg, make, oracle, plan, seed, &Perturbation::none())
}

/// The rows of `plan`'s first episodes of each scenario, run in the world
/// `perturbation` makes of `cfg`: what every `evaluate*` comes down to.
fn evaluate_plan(
    cfg: &Arc<TaskConfig>,
    make: &(dyn Fn() -> Result<Box<dyn Controller>> + Sync),
    oracle: bool,
    plan: &[(&Scenario, usize)],
    seed: u64,
    perturbation: &Perturbation,
) -> Result<Vec<ScenarioResult>> {
    let ranges: Vec<(&Scenario, Range<usize>)> = plan.iter().map(|&(s, n)| (s, 0..n)).collect();
    let outcomes = evaluate_episodes_perturbed(cfg, make, oracle, &ranges, seed, perturbation)?;
    Ok(plan
        .iter()
        .zip(outcomes)
        .map(|(&(sc, _), o)| summarise(sc, o))
        .collect())
}

/// The outcomes of episodes `plan[k].1` of scenario `plan[k].0`, each
/// episode `i` reset with `derive_seed(seed, i)`: a slice of [`evaluate`]'s
/// job list, so that workers elsewhere (a Ray cluster) can each run a range
/// and [`summarise`] makes the same rows from the joined outcomes.
pub fn evaluate_episodes(
    cfg: &Arc<TaskConfig>,
    make: &(dyn Fn() -> Result<Box<dyn Controller>> + Sync),
    oracle: bool,
    plan: &[(&Scenario, Range<usize>)],
    seed: u64,
) -> Result<Vec<Vec<EpisodeOutcome>>> {
    evaluate_episodes_perturbed(cfg, make, oracle, plan, seed, &Perturbation::none())
}

/// [`evaluate_episodes`] in the world `perturbation` makes of `cfg`
/// ([`crate::perturb`]); the controllers were made for `cfg` itself.
pub fn evaluate_episodes_perturbed(
    cfg: &Arc<TaskConfig>,
    make: &(dyn Fn() -> Result<Box<dyn Controller>> + Sync),
    oracle: bool,
    plan: &[(&Scenario, Range<usize>)],
    seed: u64,
    perturbation: &Perturbation,
) -> Result<Vec<Vec<EpisodeOutcome>>> {
    let world = if perturbation.is_none() {
        Arc::clone(cfg)
    } else {
        Arc::new(perturbation.apply(cfg))
    };
    let cfg = &world;
    let jobs: Vec<(usize, usize)> = plan
        .iter()
        .enumerate()
        .flat_map(|(k, (_, r))| r.clone().map(move |i| (k, i)))
        .collect();
    let outcomes: Vec<EpisodeOutcome> = jobs
        .into_par_iter()
        .map_init(
            || (make(), DrawerEnv::new(Arc::clone(cfg))),
            |(controller, env), (k, i)| -> Result<EpisodeOutcome> {
                let worker_error = |e: &crate::CoreError| crate::CoreError::InvalidValue {
                    field: "evaluation worker".into(),
                    value: String::new(),
                    reason: e.to_string(),
                };
                let controller = controller.as_mut().map_err(|e| worker_error(e))?;
                // One scene per worker, reset in place: resets are exact, so an
                // episode depends only on its scenario and seed (not on the split
                // of the jobs over the cores) and is the one `ftc episode` and
                // `ftc launch` run.
                let env = env.as_mut().map_err(|e| worker_error(e))?;
                env.set_fault_plan(FaultPlan::Scenario(plan[k].0.clone()));
                let s = derive_seed(seed, i as u64);
                env.reset(s);
                let stats = if perturbation.is_none() {
                    run_episode(env, controller.as_mut(), oracle)
                } else {
                    let mut p = perturbation.episode(s);
                    run_episode_perturbed(env, controller.as_mut(), oracle, &mut p)
                };
                Ok(EpisodeOutcome::from_stats(
                    s,
                    &stats,
                    env.last_fault_change_step(),
                ))
            },
        )
        .collect::<Result<_>>()?;
    let mut outcomes = outcomes.into_iter();
    Ok(plan
        .iter()
        .map(|(_, r)| outcomes.by_ref().take(r.len()).collect())
        .collect())
}

/// The document of `ftc eval --json` (and of the distributed evaluation):
/// the settings, the speed of the run and the rows.
#[derive(Debug, Serialize)]
pub struct EvalDocument<'a, R: Serialize> {
    /// The controller's name (an IK mode or a policy file).
    pub controller: &'a str,
    /// How the episodes ran where that is not in-process
    /// (`ros2-graph-lockstep`, `ray`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub via: Option<&'a str>,
    /// Base seed: episode `i` is reset with `derive_seed(seed, i)`.
    pub seed: u64,
    /// Episodes per scenario.
    pub episodes: usize,
    /// Wall time of the run, s.
    pub wall_s: f64,
    /// Episodes per second of wall time.
    pub episodes_per_s: f64,
    /// The perturbation of the world the episodes ran in (`--perturb`), if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub perturbation: Option<&'a str>,
    /// The rows.
    pub scenarios: &'a R,
}

/// A short label of a scenario's fault models, e.g. `stuck_at 0`,
/// `locked`, `weak 0.3` (empty without faults).
pub fn fault_model_label(scenario: &Scenario) -> String {
    scenario
        .faults
        .iter()
        .map(|f| model_label(&f.model))
        .collect::<Vec<_>>()
        .join("+")
}

/// A short label of a fault model: `stuck_at 0`, `locked`, `limp`, `weak 0.3`.
pub fn model_label(model: &FaultModel) -> String {
    match model {
        FaultModel::Locked => "locked".into(),
        FaultModel::Limp => "limp".into(),
        FaultModel::StuckAt(v) => format!("stuck_at {v}"),
        FaultModel::Weak(s) => format!("weak {s}"),
    }
}

/// The table row of `scenario` from its episodes' outcomes, in episode order.
pub fn summarise(scenario: &Scenario, outcomes: Vec<EpisodeOutcome>) -> ScenarioResult {
    let wins: Vec<&EpisodeOutcome> = outcomes.iter().filter(|o| o.success).collect();
    let k = wins.len();
    let times: Vec<f64> = wins.iter().filter_map(|o| o.completion_s).collect();
    let summary = SuccessSummary::of(outcomes.len(), k, &times);
    let mean = summary.mean_completion_s;
    let var = if times.len() < 2 {
        0.0
    } else {
        times.iter().map(|t| (t - mean).powi(2)).sum::<f64>() / (times.len() - 1) as f64
    };
    let grasped = wins
        .iter()
        .filter(|o| o.grasp_travel_fraction >= 0.9)
        .count();
    let early = outcomes.iter().filter(|o| o.finished_before_fault).count();
    ScenarioResult {
        scenario: scenario.name.clone(),
        faulted_joint: scenario
            .faults
            .iter()
            .map(|f| f.joint.as_str())
            .collect::<Vec<_>>()
            .join(","),
        fault_model: fault_model_label(scenario),
        summary,
        strict: StrictSummary::of(&outcomes),
        std_completion_s: var.sqrt(),
        grasp_fraction: if k == 0 {
            f64::NAN
        } else {
            grasped as f64 / k as f64
        },
        peak_ee_speed: outcomes.iter().map(|o| o.peak_ee_speed).fold(0.0, f64::max),
        peak_joint_speed_ratio: outcomes
            .iter()
            .map(|o| o.peak_joint_speed_ratio)
            .fold(0.0, f64::max),
        finished_before_fault: early,
        finished_before_fault_fraction: if scenario.faults.is_empty() || outcomes.is_empty() {
            f64::NAN
        } else {
            early as f64 / outcomes.len() as f64
        },
        outcomes,
    }
}

/// The paper's success rates (%) and completion times (s), in table order.
pub const PAPER_TABLE: [(&str, f64, f64); 5] = [
    ("no_fault", 98.0, 3.54),
    ("permanent", 96.0, 4.62),
    ("intermittent", 96.0, 3.77),
    ("works_first_half", 96.0, 4.11),
    ("works_second_half", 82.0, 8.02),
];

/// Whether a row has the paper's fault: none, or panda_joint3 stuck at 0 rad.
fn is_paper_fault(r: &ScenarioResult) -> bool {
    r.faulted_joint.is_empty()
        || (r.faulted_joint == "panda_joint3" && r.fault_model == "stuck_at 0")
}

/// The table as Markdown, with the paper's numbers beside ours where the
/// scenario is one of the paper's with the paper's fault.
pub fn to_markdown(controller: &str, rows: &[ScenarioResult]) -> String {
    let mut s = format!(
        "| scenario ({controller}) | fault | strict success % [95 % CI] | success % [95 % CI] | reflex % | completion s (± sd) | grasped % | peak TCP m/s | peak TCP m/s² | within Cartesian limits % | peak joint speed / limit | paper success % | paper time s |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n"
    );
    for r in rows {
        let paper = PAPER_TABLE
            .iter()
            .find(|p| p.0 == r.scenario)
            .filter(|_| is_paper_fault(r));
        let fault = if r.faulted_joint.is_empty() {
            "–".to_owned()
        } else {
            format!("{} {}", r.faulted_joint.replace(',', "+"), r.fault_model)
        };
        s += &format!(
            "| {} | {fault} | {:.1} [{:.1}, {:.1}] | {:.1} [{:.1}, {:.1}] | {:.0}{} | {} | {} | {:.2} | {:.1} | {:.1} | {:.2} | {} | {} |\n",
            r.scenario,
            100.0 * r.strict.success_strict_rate,
            100.0 * r.strict.success_strict_ci95_low,
            100.0 * r.strict.success_strict_ci95_high,
            100.0 * r.summary.success_rate,
            100.0 * r.summary.ci95_low,
            100.0 * r.summary.ci95_high,
            100.0 * r.strict.reflex_rate,
            reflex_names(&r.strict.reflexes),
            r.completion_text(""),
            r.grasped_percent(),
            r.strict.peak_tcp_speed,
            r.strict.peak_tcp_acceleration,
            100.0 * r.strict.within_cartesian_limits_fraction,
            r.peak_joint_speed_ratio,
            paper.map_or("–".into(), |p| format!("{:.0}", p.1)),
            paper.map_or("–".into(), |p| format!("{:.2}", p.2)),
        );
    }
    let early = finished_before_fault_list(rows.iter());
    if !early.is_empty() {
        s += &format!("\nFinished before the fault's last switch (those episodes repeat `no_fault` or `permanent`): {early}.\n");
    }
    s
}

/// The rows with episodes that succeeded before the fault's last switch,
/// as `works_first_half 100 %, works_second_half 35 %` (empty if none).
pub fn finished_before_fault_list<'a>(
    rows: impl IntoIterator<Item = &'a ScenarioResult>,
) -> String {
    rows.into_iter()
        .filter(|r| r.finished_before_fault > 0)
        .map(|r| format!("{} {} %", r.scenario, r.finished_before_fault_percent()))
        .collect::<Vec<_>>()
        .join(", ")
}

/// ` (joint_velocity_violation 3, cartesian_reflex 1)`, or nothing without reflexes.
fn reflex_names(reflexes: &std::collections::BTreeMap<String, usize>) -> String {
    if reflexes.is_empty() {
        return String::new();
    }
    let names: Vec<String> = reflexes.iter().map(|(k, n)| format!("{k} {n}")).collect();
    format!(" ({})", names.join(", "))
}

/// The table as CSV (one line per scenario).
pub fn to_csv(controller: &str, rows: &[ScenarioResult]) -> String {
    let mut s = format!(
        "controller,scenario,faulted_joint,fault_model,{}\n",
        ScenarioResult::CSV_COLUMNS
    );
    for r in rows {
        s += &format!(
            "{controller},{},{},{},{}\n",
            r.scenario,
            r.faulted_joint.replace(',', "+"),
            r.fault_model,
            r.csv_values()
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_interval_of_no_successes_starts_at_zero() {
        for n in [1, 3, 10, 100, 1000] {
            let (lo, hi) = wilson_interval(0, n);
            assert_eq!(lo, 0.0, "n = {n}");
            assert!(hi > 0.0);
            let (lo, hi) = wilson_interval(n, n);
            assert_eq!(hi, 1.0, "n = {n}");
            assert!(lo < 1.0);
        }
    }

    #[test]
    fn wilson_interval_matches_known_values() {
        // 98 of 100: [0.9300, 0.9945] (standard tables).
        let (lo, hi) = wilson_interval(98, 100);
        assert!(
            (lo - 0.9300).abs() < 1e-3 && (hi - 0.9945).abs() < 1e-3,
            "{lo} {hi}"
        );
        let (lo, hi) = wilson_interval(0, 10);
        assert_eq!(lo, 0.0);
        assert!((hi - 0.2775).abs() < 1e-3);
    }

    #[test]
    fn success_summary_of_no_success_and_of_no_episode() {
        let s = SuccessSummary::of(4, 2, &[3.0, 5.0]);
        assert_eq!((s.episodes, s.successes), (4, 2));
        assert_eq!(s.success_rate, 0.5);
        assert_eq!(s.mean_completion_s, 4.0);
        assert_eq!((s.ci95_low, s.ci95_high), wilson_interval(2, 4));
        let none = SuccessSummary::of(3, 0, &[]);
        assert_eq!(none.success_rate, 0.0);
        assert!(none.mean_completion_s.is_nan());
        assert_eq!(SuccessSummary::of(0, 0, &[]).success_rate, 0.0);
    }

    fn stats(success: bool, steps: u32) -> EpisodeStats {
        EpisodeStats {
            success,
            steps,
            completion_time_s: success.then_some(f64::from(steps) / 60.0),
            ..Default::default()
        }
    }

    #[test]
    fn finished_before_fault_counts_successes_within_the_last_switch() {
        // Done after 200 steps: before the half-episode switch at 255.
        assert!(finished_before(&stats(true, 200), Some(255)));
        assert!(finished_before(&stats(true, 255), Some(255)));
        assert!(!finished_before(&stats(true, 256), Some(255)));
        // `always` changes at step 0: no success precedes it.
        assert!(!finished_before(&stats(true, 1), Some(0)));
        assert!(!finished_before(&stats(false, 100), Some(255)));
        assert!(!finished_before(&stats(true, 100), None));
        let cfg = crate::config::TaskConfig::shipped().unwrap();
        let sc = Scenario::load_named("works_first_half", &cfg.joint_names()).unwrap();
        let outcomes = vec![
            EpisodeOutcome::from_stats(0, &stats(true, 200), Some(255)),
            EpisodeOutcome::from_stats(1, &stats(true, 300), Some(255)),
            EpisodeOutcome::from_stats(2, &stats(false, 500), Some(255)),
            EpisodeOutcome::from_stats(3, &stats(true, 100), Some(255)),
        ];
        let row = summarise(&sc, outcomes);
        assert_eq!(row.finished_before_fault, 2);
        assert_eq!(row.finished_before_fault_fraction, 0.5);
        assert_eq!(row.finished_before_fault_percent(), "50");
        assert_eq!(finished_before_fault_list([&row]), "works_first_half 50 %");
        let json = serde_json::to_value(&row).unwrap();
        assert_eq!(json["finished_before_fault"], 2);
        assert_eq!(json["finished_before_fault_fraction"], 0.5);
        assert_eq!(json["outcomes"][0]["finished_before_fault"], true);
        assert_eq!(json["outcomes"][0]["last_fault_change_step"], 255);
        // Without faults there is nothing to finish before: null in JSON.
        let none = Scenario::load_named("no_fault", &cfg.joint_names()).unwrap();
        let row = summarise(
            &none,
            vec![EpisodeOutcome::from_stats(0, &stats(true, 200), None)],
        );
        assert_eq!(row.finished_before_fault, 0);
        assert!(row.finished_before_fault_fraction.is_nan());
        assert!(serde_json::to_value(&row).unwrap()["finished_before_fault_fraction"].is_null());
        assert_eq!(row.finished_before_fault_percent(), "–");
    }

    /// The step the evaluation records as the fault's last change is the
    /// step at which the driver's fault starts acting in the episode.
    #[test]
    fn fault_mid_motion_strikes_at_the_recorded_step() {
        let cfg = Arc::new(crate::config::TaskConfig::shipped().unwrap());
        let sc = Scenario::load_named("fault_mid_motion", &cfg.joint_names()).unwrap();
        let mut env = DrawerEnv::new(Arc::clone(&cfg)).unwrap();
        env.set_fault_plan(FaultPlan::Scenario(sc));
        let mut onsets = Vec::new();
        for seed in 0..3 {
            env.reset(derive_seed(0, seed));
            let onset = env.last_fault_change_step().unwrap();
            assert!((10..=150).contains(&onset), "{onset}");
            let hold = env.state().position;
            let first = (0..=150u32).find(|_| {
                env.step_targets(&hold).unwrap();
                matches!(env.health(2), crate::driver::DriverHealth::Fault(_))
            });
            assert_eq!(first, Some(onset), "seed {seed}");
            onsets.push(onset);
        }
        assert!(onsets.iter().any(|&t| t != onsets[0]), "{onsets:?}");
        env.set_fault_plan(FaultPlan::None);
        env.reset(0);
        assert_eq!(env.last_fault_change_step(), None);
    }

    #[test]
    fn csv_values_fill_the_csv_columns() {
        let cfg = crate::config::TaskConfig::shipped().unwrap();
        let sc = Scenario::load_named("no_fault", &cfg.joint_names()).unwrap();
        let row = summarise(&sc, Vec::new());
        assert_eq!(
            row.csv_values().split(',').count(),
            ScenarioResult::CSV_COLUMNS.split(',').count()
        );
        assert_eq!(row.completion_text(" s"), "–");
        assert_eq!(row.grasped_percent(), "–");
        let csv = to_csv("ik", &[row]);
        let mut lines = csv.lines();
        let header = lines.next().unwrap().split(',').count();
        assert_eq!(lines.next().unwrap().split(',').count(), header);
    }
}
