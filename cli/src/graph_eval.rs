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

use std::{path::PathBuf, sync::Arc, time::Instant};

use anyhow::{bail, Context as _, Result};
use ftc_core::{config::TaskConfig, eval, fault::derive_seed};
use ftc_nodes::{
    launch::{self, ControllerChoice, DomainChoice, EpisodeSpec, LaunchOptions, Outcome, Stepping},
    ShutdownFlag,
};
use serde::Serialize;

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
    /// Episodes run.
    pub episodes: usize,
    /// Successful episodes.
    pub successes: usize,
    /// successes / episodes.
    pub success_rate: f64,
    /// Lower end of the 95 % Wilson interval.
    pub ci95_low: f64,
    /// Upper end of the 95 % Wilson interval.
    pub ci95_high: f64,
    /// Mean completion time of the successes, s (NaN if none).
    pub mean_completion_s: f64,
    /// Every episode.
    pub outcomes: Vec<GraphEpisode>,
}

/// Options of `ftc eval --graph`.
pub struct GraphEvalArgs {
    pub controller: String,
    /// Scenario names or files, as the simulator takes them.
    pub scenarios: Vec<String>,
    pub episodes: usize,
    pub seed: u64,
    pub bin_dir: PathBuf,
    pub json: Option<PathBuf>,
    pub md: Option<PathBuf>,
    /// Also run in-process and require the same outcome for every episode.
    pub compare: bool,
}

/// Runs the evaluation over the graph; prints the table (and, with
/// `compare`, the agreement with the in-process run).
pub fn graph_eval(cfg: &Arc<TaskConfig>, a: GraphEvalArgs) -> Result<Vec<GraphRow>> {
    if a.episodes == 0 || a.scenarios.is_empty() {
        bail!("nothing to evaluate: --episodes must be > 0 and --scenarios not empty");
    }
    let choice = ControllerChoice::parse(&a.controller)?;
    launch::check_binaries(&a.bin_dir, &choice)
        .context("ftc eval --graph runs the node binaries")?;
    let specs: Vec<EpisodeSpec> = a
        .scenarios
        .iter()
        .flat_map(|sc| {
            (0..a.episodes).map(move |i| EpisodeSpec {
                scenario: sc.clone(),
                seed: derive_seed(a.seed, i as u64),
            })
        })
        .collect();
    let mut opts = LaunchOptions::new(a.bin_dir.clone(), choice, &specs[0].scenario, specs[0].seed);
    opts.stepping = Stepping::Lockstep;
    opts.domain = DomainChoice::FromEnv;
    opts.episode_steps = cfg.timing.episode_steps;
    opts.live_status = false;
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
    for (k, sc) in a.scenarios.iter().enumerate() {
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
        let (lo, hi) = eval::wilson_interval(successes, outcomes.len());
        let times: Vec<f64> = outcomes.iter().filter_map(|o| o.completion_s).collect();
        rows.push(GraphRow {
            scenario: sc.clone(),
            episodes: outcomes.len(),
            successes,
            success_rate: successes as f64 / outcomes.len() as f64,
            ci95_low: lo,
            ci95_high: hi,
            mean_completion_s: if times.is_empty() {
                f64::NAN
            } else {
                times.iter().sum::<f64>() / times.len() as f64
            },
            outcomes,
        });
    }
    let n = specs.len();
    let mut table = format!(
        "| scenario ({}, over the ROS 2 graph, lockstep) | success % [95 % CI] | completion s |\n|---|---|---|\n",
        a.controller
    );
    for r in &rows {
        table.push_str(&format!(
            "| {} | {:.1} [{:.1}, {:.1}] | {:.2} |\n",
            r.scenario,
            100.0 * r.success_rate,
            100.0 * r.ci95_low,
            100.0 * r.ci95_high,
            r.mean_completion_s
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
        std::fs::write(p, &table).with_context(|| format!("writing {}", p.display()))?;
    }
    if let Some(p) = &a.json {
        let doc = serde_json::json!({
            "controller": a.controller,
            "via": "ros2-graph-lockstep",
            "seed": a.seed,
            "episodes": a.episodes,
            "wall_s": secs,
            "episodes_per_s": n as f64 / secs,
            "scenarios": rows,
        });
        std::fs::write(p, serde_json::to_string_pretty(&doc)?)
            .with_context(|| format!("writing {}", p.display()))?;
    }
    if a.compare {
        compare_with_in_process(cfg, &a, &rows)?;
    }
    Ok(rows)
}

/// Runs the same episodes in-process and fails on the first one whose
/// outcome or completion time differs.
fn compare_with_in_process(
    cfg: &Arc<TaskConfig>,
    a: &GraphEvalArgs,
    rows: &[GraphRow],
) -> Result<()> {
    let scenarios = a
        .scenarios
        .iter()
        .map(|s| crate::scenario(cfg, s))
        .collect::<Result<Vec<_>>>()?;
    let spec = crate::report::controller_spec(cfg, &a.controller)?;
    let local = eval::evaluate(
        cfg,
        spec.make.as_ref(),
        spec.oracle,
        &scenarios,
        a.episodes,
        a.seed,
    )?;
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
