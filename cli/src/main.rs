//! `ftc`: run the drawer task headless, evaluate controllers, show the demo.

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use ftc_core::config::TaskConfig;
use ftc_core::controller::{run_episode, Controller, IkBaseline, IkBaselineConfig, IkMode};
use ftc_core::env::{DrawerEnv, FaultPlan};
use ftc_core::eval;
use ftc_core::fault::{Scenario, PAPER_SCENARIOS};

#[derive(Parser)]
#[command(
    name = "ftc",
    version,
    about = "Fault-tolerant control of a Franka Panda opening a drawer"
)]
struct Cli {
    /// Task file (default: the shipped assets/task.yaml).
    #[arg(long, global = true)]
    task: Option<PathBuf>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Runs one headless episode and prints its outcome.
    Episode {
        /// ik | ik-closed-loop | ik-fault-aware | ik-fault-aware-oracle
        #[arg(long, default_value = "ik")]
        controller: String,
        /// A scenario name from assets/scenarios or a scenario file.
        #[arg(long, default_value = "no_fault")]
        scenario: String,
        /// Reset seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
    /// Evaluates a controller over fault scenarios (the paper's table).
    Eval {
        /// ik | ik-closed-loop | ik-fault-aware | ik-fault-aware-oracle
        #[arg(long, default_value = "ik")]
        controller: String,
        /// `paper` (the five scenarios of the paper) or a comma-separated list of names/files.
        #[arg(long, default_value = "paper")]
        scenarios: String,
        /// Episodes per scenario.
        #[arg(long, default_value_t = 100)]
        episodes: usize,
        /// Base seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Write the results as JSON here.
        #[arg(long)]
        json: Option<PathBuf>,
        /// Write the table as CSV here.
        #[arg(long)]
        csv: Option<PathBuf>,
        /// Write the table as Markdown here.
        #[arg(long)]
        md: Option<PathBuf>,
    },
    /// The paper's finding, headless: the IK opens the drawer, fails with
    /// panda_joint3 stuck, and the fault-aware IK under the same fault.
    Demo {
        /// Reset seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
}

fn task(path: &Option<PathBuf>) -> Result<Arc<TaskConfig>> {
    Ok(Arc::new(match path {
        Some(p) => TaskConfig::from_file(p)?,
        None => TaskConfig::shipped()?,
    }))
}

fn scenario(cfg: &TaskConfig, name: &str) -> Result<Scenario> {
    let names = cfg.joint_names();
    let s = if name.ends_with(".yaml") || name.contains('/') {
        Scenario::load(name, &names)?
    } else {
        Scenario::load_named(name, &names)?
    };
    Ok(s)
}

fn controller(cfg: &Arc<TaskConfig>, name: &str) -> Result<(Box<dyn Controller>, bool)> {
    let mode = IkMode::from_name(name).with_context(|| {
        format!("controller {name:?}: ONNX policies run through the policy node (not built yet); use an IK mode")
    })?;
    let c = IkBaseline::new(mode, IkBaselineConfig::shipped()?, Arc::clone(cfg))?;
    Ok((Box::new(c), mode == IkMode::FaultAwareOracle))
}

fn episode(
    cfg: &Arc<TaskConfig>,
    controller_name: &str,
    scenario_name: &str,
    seed: u64,
) -> Result<ftc_core::task::EpisodeStats> {
    let mut env = DrawerEnv::new(Arc::clone(cfg))?;
    env.set_fault_plan(FaultPlan::Scenario(scenario(cfg, scenario_name)?));
    env.reset(seed);
    let (mut c, oracle) = controller(cfg, controller_name)?;
    Ok(run_episode(&mut env, c.as_mut(), oracle))
}

fn describe(s: &ftc_core::task::EpisodeStats) -> String {
    match s.completion_time_s {
        Some(t) => format!(
            "drawer OPENED at t = {t:.2} s ({:.0} % of its travel grasped, peak hand speed {:.2} m/s)",
            100.0 * s.grasp_travel_fraction(),
            s.peak_ee_speed_mps
        ),
        None => format!("drawer NOT opened in {:.2} s (it moved {:.3} m)", s.steps as f64 / 60.0, s.drawer_travel_m),
    }
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    let cfg = task(&cli.task)?;
    match cli.command {
        Command::Episode {
            controller,
            scenario,
            seed,
        } => {
            let s = episode(&cfg, &controller, &scenario, seed)?;
            println!("{controller} / {scenario} / seed {seed}: {}", describe(&s));
            if !s.success {
                std::process::exit(1);
            }
        }
        Command::Eval {
            controller: name,
            scenarios,
            episodes,
            seed,
            json,
            csv,
            md,
        } => {
            let list: Vec<Scenario> = if scenarios == "paper" {
                PAPER_SCENARIOS
                    .iter()
                    .map(|n| scenario(&cfg, n))
                    .collect::<Result<_>>()?
            } else {
                scenarios
                    .split(',')
                    .map(|n| scenario(&cfg, n.trim()))
                    .collect::<Result<_>>()?
            };
            let (_, oracle) = controller(&cfg, &name)?;
            let started = std::time::Instant::now();
            let make = || -> ftc_core::error::Result<Box<dyn Controller>> {
                let mode = IkMode::from_name(&name)?;
                Ok(Box::new(IkBaseline::new(
                    mode,
                    IkBaselineConfig::shipped()?,
                    Arc::clone(&cfg),
                )?))
            };
            let rows = eval::evaluate(&cfg, &make, oracle, &list, episodes, seed)?;
            let secs = started.elapsed().as_secs_f64();
            let table = eval::to_markdown(&name, &rows);
            print!("{table}");
            println!(
                "{} episodes in {secs:.1} s ({:.1} episodes/s, in-process)",
                episodes * list.len(),
                (episodes * list.len()) as f64 / secs
            );
            if let Some(p) = json {
                let doc = serde_json::json!({ "controller": name, "seed": seed, "episodes": episodes, "scenarios": rows });
                std::fs::write(&p, serde_json::to_string_pretty(&doc)?)
                    .with_context(|| format!("writing {}", p.display()))?;
            }
            if let Some(p) = csv {
                std::fs::write(&p, eval::to_csv(&name, &rows))
                    .with_context(|| format!("writing {}", p.display()))?;
            }
            if let Some(p) = md {
                std::fs::write(&p, table).with_context(|| format!("writing {}", p.display()))?;
            }
        }
        Command::Demo { seed } => {
            println!("ftc demo: a Franka Panda must open a drawer (FACTS: success = drawer open > 0.37 m within 8.3 s).\n");
            let acts = [
                ("1. The paper's IK (trajectory solved with the nominal model, played open loop), no fault", "ik", "no_fault"),
                ("2. The same IK with panda_joint3 stuck at 0 rad (the paper's finding: it fails)", "ik", "permanent"),
                ("3. The fault-aware IK with the failed joint's Jacobian column removed (oracle knowledge)", "ik-fault-aware-oracle", "permanent"),
            ];
            let mut outcomes = Vec::new();
            for (title, c, s) in acts {
                let stats = episode(&cfg, c, s, seed)?;
                println!("{title}\n   → {}\n", describe(&stats));
                outcomes.push(stats.success);
            }
            if !outcomes[0] {
                bail!("the nominal IK failed to open the drawer: the scene or the controller is broken");
            }
        }
    }
    Ok(())
}
