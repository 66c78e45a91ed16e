//! `ftc eval --graph`: the evaluation over the real ROS 2 graph.
//!
//! The simulator (`panda_sim`, lockstep) and the controller node
//! (`ik_baseline` or `ppo_policy`) run as separate processes on a DDS
//! domain of their own; the launcher runs every episode on the same nodes,
//! one after the other, each started with `reset_episode` (an exact reset,
//! so each is the in-process episode of its scenario and seed). Episode `i`
//! of every scenario gets the seed the in-process evaluation gives it
//! (`derive_seed(seed, i)`), so `--compare` can run both and check that
//! every episode has the same outcome and completion time.
//!
//! Over the graph the launcher sees what the episode status says (success,
//! completion time), not the grasp and speed statistics the in-process
//! evaluation computes from the scene; those columns are in-process only.

use std::{path::Path, sync::Arc, time::Instant};

use anyhow::{bail, Context as _, Result};
use ftc_core::{config::TaskConfig, eval::SuccessSummary, fault::derive_seed};
use ftc_launch::{
    self as launch, ControllerChoice, DomainChoice, EpisodeSpec, LaunchOptions, Outcome, Stepping,
};
use ftc_ros::ShutdownFlag;
use serde::Serialize;

use crate::report::{eval_json, write, EvalArgs};

/// One episode over the graph.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GraphEpisode {
    /// Reset seed.
    pub seed: u64,
    /// Drawer opened past the threshold.
    pub success: bool,
    /// Simulated time of success, s.
    pub completion_s: Option<f64>,
}

/// One scenario's row over the graph.
#[derive(Clone, Debug, Serialize)]
pub struct GraphRow {
    /// Scenario name (or file) as the simulator got it.
    pub scenario: String,
    /// Episodes, successes, success rate with its interval, mean completion time.
    #[serde(flatten)]
    pub summary: SuccessSummary,
    /// Every episode.
    pub outcomes: Vec<GraphEpisode>,
}

/// Runs `ftc eval --graph` with the options `a` on the task `cfg` (from the
/// file `task`, `None`: the shipped one, given to the nodes): `scenarios` are the
/// scenario names or files as the simulator takes them, `bin_dir` where the
/// node binaries are. Prints the table (and, with `--compare`, the
/// agreement with the in-process run).
pub fn graph_eval(
    cfg: &Arc<TaskConfig>,
    task: Option<&Path>,
    a: &EvalArgs,
    scenarios: &[String],
    bin_dir: &Path,
) -> Result<Vec<GraphRow>> {
    if a.episodes == 0 || scenarios.is_empty() {
        bail!("nothing to evaluate: --episodes must be > 0 and --scenarios not empty");
    }
    let choice = ControllerChoice::parse(&a.controller)?;
    launch::check_binaries(bin_dir, &choice).context("ftc eval --graph runs the node binaries")?;
    let specs: Vec<EpisodeSpec> = scenarios
        .iter()
        .flat_map(|sc| {
            (0..a.episodes).map(move |i| EpisodeSpec {
                scenario: sc.clone(),
                seed: derive_seed(a.seed, i as u64),
            })
        })
        .collect();
    let mut opts = LaunchOptions::new(
        bin_dir.to_owned(),
        choice,
        &specs[0].scenario,
        specs[0].seed,
    );
    opts.stepping = Stepping::Lockstep;
    opts.domain = DomainChoice::FromEnv;
    opts.episode_steps = cfg.timing.episode_steps;
    opts.live_status = false;
    opts.task = task.map(Path::to_path_buf);
    opts.next_episodes = specs[1..].to_vec();
    let shutdown = ShutdownFlag::install()?;
    let started = Instant::now();
    let report = launch::launch(&opts, &shutdown)?;
    let secs = started.elapsed().as_secs_f64();
    if report.episodes.len() != specs.len() {
        bail!(
            "the graph ran {} of {} episodes ({:?})",
            report.episodes.len(),
            specs.len(),
            report.outcome
        );
    }
    let mut rows = Vec::new();
    for (k, sc) in scenarios.iter().enumerate() {
        let outcomes: Vec<GraphEpisode> = report.episodes[k * a.episodes..(k + 1) * a.episodes]
            .iter()
            .map(|e| GraphEpisode {
                seed: e.spec.seed,
                success: matches!(e.outcome, Outcome::Opened { .. }),
                completion_s: match e.outcome {
                    Outcome::Opened { completion_time_s } => Some(completion_time_s),
                    _ => None,
                },
            })
            .collect();
        let successes = outcomes.iter().filter(|o| o.success).count();
        let times: Vec<f64> = outcomes.iter().filter_map(|o| o.completion_s).collect();
        rows.push(GraphRow {
            scenario: sc.clone(),
            summary: SuccessSummary::of(outcomes.len(), successes, &times),
            outcomes,
        });
    }
    let n = specs.len();
    let mut table = format!(
        "| scenario ({}, over the ROS 2 graph, lockstep) | success % [95 % CI] | completion s |\n|---|---|---|\n",
        a.controller
    );
    for r in &rows {
        let s = &r.summary;
        table.push_str(&format!(
            "| {} | {:.1} [{:.1}, {:.1}] | {:.2} |\n",
            r.scenario,
            100.0 * s.success_rate,
            100.0 * s.ci95_low,
            100.0 * s.ci95_high,
            s.mean_completion_s
        ));
    }
    print!("{table}");
    println!(
        "{n} episodes in {secs:.1} s ({:.2} episodes/s over the graph, domain {}; {:.0} steps/s)",
        n as f64 / secs,
        report.domain_id,
        report.steps_per_s().unwrap_or(0.0)
    );
    if let Some(p) = &a.md {
        write(p, &table)?;
    }
    if let Some(p) = &a.json {
        write(
            p,
            &eval_json(a, Some("ros2-graph-lockstep"), secs, n, &rows)?,
        )?;
    }
    if a.compare {
        compare_with_in_process(cfg, a, scenarios, &rows)?;
    }
    Ok(rows)
}

/// Runs the same episodes (of `scenarios`) in-process and fails on the
/// first one whose outcome or completion time differs.
fn compare_with_in_process(
    cfg: &Arc<TaskConfig>,
    a: &EvalArgs,
    scenarios: &[String],
    rows: &[GraphRow],
) -> Result<()> {
    let scenarios = scenarios
        .iter()
        .map(|s| crate::scenario(cfg, s))
        .collect::<Result<Vec<_>>>()?;
    let spec = crate::report::controller_spec(cfg, &a.controller)?;
    let local = spec.evaluate(cfg, &scenarios, a.episodes, a.seed)?;
    let mut same = 0;
    for (g, l) in rows.iter().zip(&local) {
        for (ge, le) in g.outcomes.iter().zip(&l.outcomes) {
            let agree = ge.seed == le.seed
                && ge.success == le.success
                && match (ge.completion_s, le.completion_s) {
                    (Some(x), Some(y)) => (x - y).abs() < 1e-9,
                    (None, None) => true,
                    _ => false,
                };
            if !agree {
                bail!(
                    "{} seed {}: over the graph {:?}, in-process {:?} (success {})",
                    g.scenario,
                    ge.seed,
                    ge.completion_s,
                    le.completion_s,
                    le.success
                );
            }
            same += 1;
        }
    }
    println!("agreement: {same}/{same} episodes have the in-process outcome and completion time");
    Ok(())
}
