//! `ftc eval`, `ftc episode --trace` and `ftc report`: the in-process
//! evaluation commands (the ROS-graph path lives in `ftc launch`).

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use anyhow::{Context, Result};
use ftc_core::config::TaskConfig;
use ftc_core::controller::IkBaselineConfig;
use ftc_core::eval;
use ftc_core::fault::Scenario;
use ftc_core::perturb::Perturbation;
use ftc_core::report::{self, ControllerSpec, ModelChoice};
use ftc_policy::controllers;

/// A controller for the evaluation (ftc-policy's `controller_spec`); a
/// policy file's load is reported on stderr.
pub fn controller_spec(cfg: &Arc<TaskConfig>, name: &str) -> Result<ControllerSpec<'static>> {
    if controllers::is_policy_file(name) {
        let p = crate::policy_controller(cfg, name)?;
        let pol = p.policy();
        eprintln!(
            "policy {}: sha256 {}, loaded, checked and optimised in {:.1} ms, trained with {}",
            pol.path().display(),
            pol.sha256(),
            pol.load_time().as_secs_f64() * 1e3,
            pol.contract().trained_with
        );
        return Ok(controllers::policy_spec(name, p));
    }
    Ok(controllers::controller_spec(
        cfg,
        &crate::task_file(),
        name,
    )?)
}

/// Options of `ftc eval` (in-process, or over the graph with `--graph`).
#[derive(clap::Args)]
pub struct EvalArgs {
    /// ik | ik-closed-loop | ik-fault-aware | ik-fault-aware-oracle | ik-qp | ik-qp-fault-aware | ik-qp-fault-aware-oracle | a policy file (*.onnx)
    #[arg(long, default_value = "ik")]
    pub controller: String,
    /// `all` (the paper's five scenarios and fault_mid_motion), `paper` (the
    /// paper's five) or a comma-separated list of names/files.
    #[arg(long, default_value = "all")]
    pub scenarios: String,
    /// Move the faults to this joint, a comma-separated list, or `all`
    /// (each scenario once per arm joint); default: as in the scenario files (panda_joint3).
    #[arg(long, visible_alias = "joints")]
    pub fault_joint: Option<String>,
    /// Replace the fault model: paper | locked | limp | weak | weak:S | stuck_at:V.
    #[arg(long)]
    pub fault_model: Option<String>,
    /// Episodes per scenario.
    #[arg(long, default_value_t = 100)]
    pub episodes: usize,
    /// Base seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Write the results as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write the table as CSV here.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Write the table as Markdown here.
    #[arg(long)]
    pub md: Option<PathBuf>,
    /// Run in a world that differs from the task: NAME=VALUE,... of
    /// drawer_friction, drawer_damping, drawer_spring, link_mass,
    /// model_mass, arm_gains (factors), obs_noise (rad), action_delay
    /// (control steps). The controller is still checked against the task;
    /// the results name the perturbation.
    #[arg(long)]
    pub perturb: Option<String>,
    /// Run over the ROS 2 graph instead (panda_sim in lockstep and the
    /// controller node as separate processes, every episode on the same
    /// nodes); success and completion time only.
    #[arg(long)]
    pub graph: bool,
    /// With --graph: also run in-process and fail unless every episode
    /// has the same outcome and completion time.
    #[arg(long, requires = "graph")]
    pub compare: bool,
    /// With --graph: where the node binaries are (default: FTC_BIN_DIR,
    /// else beside `ftc`).
    #[arg(long)]
    pub bin_dir: Option<PathBuf>,
}

/// The JSON document of `ftc eval --json`: the settings, the speed of the
/// run (`n` episodes in `secs` s) and the rows; `via` says how the episodes
/// ran where that is not in-process.
pub fn eval_json(
    a: &EvalArgs,
    via: Option<&str>,
    secs: f64,
    n: usize,
    rows: &impl serde::Serialize,
) -> Result<String> {
    Ok(serde_json::to_string_pretty(&eval::EvalDocument {
        controller: &a.controller,
        via,
        seed: a.seed,
        episodes: a.episodes,
        wall_s: secs,
        episodes_per_s: n as f64 / secs,
        perturbation: a.perturb.as_deref().filter(|p| !p.trim().is_empty()),
        scenarios: rows,
    })?)
}

/// `ftc eval`: prints the table and writes it as JSON/CSV/Markdown.
pub fn eval_command(cfg: &Arc<TaskConfig>, a: EvalArgs) -> Result<()> {
    let list = report::eval_scenarios(
        cfg,
        &a.scenarios,
        a.fault_joint.as_deref(),
        a.fault_model.as_deref(),
    )?;
    let perturbation =
        Perturbation::parse(a.perturb.as_deref().unwrap_or("")).context("--perturb")?;
    let spec = controller_spec(cfg, &a.controller)?;
    let started = Instant::now();
    let rows = spec.evaluate_perturbed(cfg, &list, a.episodes, a.seed, &perturbation)?;
    let secs = started.elapsed().as_secs_f64();
    let mut table = eval::to_markdown(&a.controller, &rows);
    if !perturbation.is_none() {
        table = format!(
            "Perturbed world (not the task the controller was made for): {}\n\n{table}",
            perturbation.text
        );
    }
    print!("{table}");
    let n = a.episodes * list.len();
    println!(
        "{n} episodes in {secs:.1} s ({:.1} episodes/s, in-process, {} threads)",
        n as f64 / secs,
        rayon_threads()
    );
    if let Some(p) = &a.json {
        write(p, &eval_json(&a, None, secs, n, &rows)?)?;
    }
    if let Some(p) = &a.csv {
        write(p, &eval::to_csv(&a.controller, &rows))?;
    }
    if let Some(p) = &a.md {
        write(p, &table)?;
    }
    Ok(())
}

/// Options of `ftc report`.
#[derive(clap::Args)]
pub struct ReportArgs {
    /// Comma-separated controllers (IK modes and policy files).
    #[arg(
        long,
        default_value = "policies/default.onnx,ik,ik-closed-loop,ik-fault-aware,ik-fault-aware-oracle,ik-qp,ik-qp-fault-aware,ik-qp-fault-aware-oracle"
    )]
    pub controllers: String,
    /// `all` (the seven arm joints) or a comma-separated list.
    #[arg(long, default_value = "all")]
    pub joints: String,
    /// Comma-separated fault models: paper | locked | limp | weak | weak:S | stuck_at:V.
    #[arg(long, default_value = "paper,locked,limp,weak")]
    pub models: String,
    /// Episodes per cell.
    #[arg(long, default_value_t = 20)]
    pub episodes: usize,
    /// Episodes per headline cell: the paper's five and fault_mid_motion
    /// with the paper's fault (default: --episodes).
    #[arg(long)]
    pub paper_episodes: Option<usize>,
    /// Base seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output path without extension.
    #[arg(long, default_value = "results/report")]
    pub out: PathBuf,
    /// The machine, in words, for the report's header.
    #[arg(long, default_value = "not stated")]
    pub machine: String,
    /// The command line, for the report's header (set by `main`, not an option).
    #[arg(skip)]
    pub command_line: String,
}

/// `ftc report`: all controllers over the fault matrix; writes
/// `<out>.md`, `<out>.csv`, `<out>.json` and prints the Markdown.
pub fn report_command(cfg: &Arc<TaskConfig>, a: ReportArgs) -> Result<()> {
    let joints = report::parse_joints(&a.joints, cfg)?;
    let models = ModelChoice::parse_list(&a.models)?;
    let cells = report::fault_matrix(cfg, &joints, &models)?;
    let specs: Vec<ControllerSpec> = a
        .controllers
        .split(',')
        .map(|c| controller_spec(cfg, c.trim()))
        .collect::<Result<_>>()?;
    if !specs.iter().any(|s| s.oracle) {
        eprintln!("ftc report: no oracle IK ({}) among the controllers: no cell will be marked against the yardstick", report::YARDSTICK);
    }
    let paper_episodes = a.paper_episodes.unwrap_or(a.episodes);
    let total: usize = cells
        .iter()
        .map(|c| c.episodes(a.episodes, paper_episodes))
        .sum();
    eprintln!(
        "ftc report: {} cells × {} controllers, {total} episodes per controller, {} threads",
        cells.len(),
        specs.len(),
        rayon_threads()
    );
    let started = Instant::now();
    let write_all = |rep: &report::Report, done: bool| -> Result<String> {
        let secs = started.elapsed().as_secs_f64();
        let n: usize = rep.runs.iter().map(|r| r.episodes_run).sum();
        let preamble = format!(
            "Command: `{}`\n\nMachine: {}. Wall clock {secs:.0} s for {n} episodes ({:.1} episodes/s in-process, {} threads).{}\n",
            a.command_line,
            a.machine,
            n as f64 / secs,
            rayon_threads(),
            if done {
                String::new()
            } else {
                format!(
                    "\n\n**Partial report**: {} of {} controllers done so far.",
                    rep.runs.len(),
                    specs.len()
                )
            }
        );
        let md = rep.to_markdown(&preamble);
        let mut json = rep.to_json();
        if let Some(o) = json.as_object_mut() {
            o.insert("command".into(), a.command_line.clone().into());
            o.insert("machine".into(), a.machine.clone().into());
            o.insert("wall_s".into(), secs.into());
            o.insert("complete".into(), done.into());
        }
        write(&with_ext(&a.out, "md"), &md)?;
        write(&with_ext(&a.out, "csv"), &rep.to_csv())?;
        write(
            &with_ext(&a.out, "json"),
            &serde_json::to_string_pretty(&json)?,
        )?;
        Ok(md)
    };
    if let Some(dir) = a.out.parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
    }
    let mut failed: Option<anyhow::Error> = None;
    let rep = report::run_report(
        cfg,
        &specs,
        cells,
        models,
        a.episodes,
        paper_episodes,
        a.seed,
        &mut |rep| {
            let run = rep.runs.last().expect("a run");
            eprintln!(
                "  {}: {} episodes in {:.1} s ({:.1} episodes/s)",
                run.controller, run.episodes_run, run.wall_s, run.episodes_per_s
            );
            if let Err(e) = write_all(rep, false) {
                failed.get_or_insert(e);
            }
        },
    )?;
    if let Some(e) = failed {
        return Err(e);
    }
    let md = write_all(&rep, true)?;
    print!("{md}");
    eprintln!("wrote {}.{{md,csv,json}}", a.out.display());
    Ok(())
}

/// `ftc episode --trace`: one episode, every step written as CSV.
pub fn trace_command(
    cfg: &Arc<TaskConfig>,
    controller: &str,
    scenario: &Scenario,
    seed: u64,
    path: &Path,
    physics_rate: bool,
) -> Result<ftc_core::task::EpisodeStats> {
    let spec = controller_spec(cfg, controller)?;
    let mut c = (spec.make)()?;
    let mut env = crate::scenario_env(cfg, scenario, seed)?;
    if physics_rate {
        let (stats, rows) = report::trace::trace_physics_episode(&mut env, c.as_mut(), spec.oracle);
        write(path, &report::trace::physics_trace_to_csv(&rows))?;
        eprintln!(
            "trace: {} physics steps written to {}",
            rows.len(),
            path.display()
        );
        return Ok(stats);
    }
    let ik = IkBaselineConfig::shipped()?;
    let start = env.state().position;
    let planned = report::trace::desired_path(&env, &start, &ik)?;
    let (stats, rows) = report::trace::trace_episode(&mut env, c.as_mut(), spec.oracle, &ik)?;
    write(path, &report::trace::trace_to_csv(&rows))?;
    let path_file = path.with_extension("path.csv");
    write(&path_file, &report::trace::path_to_csv(&planned))?;
    eprintln!(
        "trace: {} rows written to {} (desired IK path: {})",
        rows.len(),
        path.display(),
        path_file.display()
    );
    Ok(stats)
}

fn with_ext(base: &Path, ext: &str) -> PathBuf {
    let mut s = base.as_os_str().to_owned();
    s.push(".");
    s.push(ext);
    PathBuf::from(s)
}

/// Writes `text` to `path`; the error names the file.
pub fn write(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))
}

/// The evaluation's worker threads (rayon's global pool: one per core
/// unless RAYON_NUM_THREADS says otherwise).
fn rayon_threads() -> usize {
    std::env::var("RAYON_NUM_THREADS")
        .ok()
        .and_then(|v| v.parse().ok())
        .filter(|&n: &usize| n > 0)
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
}
