//! `ftc`: run the drawer task headless, evaluate controllers, launch the
//! ROS 2 graph, show the demo.
//!
//! Exit status: 0 success (drawer opened), 1 drawer not opened, 2 error,
//! 130 interrupted (Ctrl-C during `launch` / `demo`).

mod graph_eval;
mod report;

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use ftc_core::config::TaskConfig;
use ftc_core::controller::{run_episode, Controller, IkBaseline, IkBaselineConfig, IkMode};
use ftc_core::env::{DrawerEnv, FaultPlan};
use ftc_core::fault::Scenario;
use ftc_launch::{
    self as launch, ControllerChoice, DomainChoice, LaunchOptions, LaunchReport, Outcome, Stepping,
};
use ftc_ros::ShutdownFlag;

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
        /// ik | ik-closed-loop | ik-fault-aware | ik-fault-aware-oracle | ik-qp | ik-qp-fault-aware | ik-qp-fault-aware-oracle | a policy file (*.onnx)
        #[arg(long, default_value = "ik")]
        controller: String,
        /// A scenario name from assets/scenarios or a scenario file.
        #[arg(long, default_value = "no_fault")]
        scenario: String,
        /// Reset seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Move the scenario's faults to this joint (e.g. panda_joint5).
        #[arg(long)]
        fault_joint: Option<String>,
        /// Replace the scenario's fault model: paper | locked | limp | weak | weak:S | stuck_at:V.
        #[arg(long)]
        fault_model: Option<String>,
        /// Write every control step as CSV here (joints, targets, TCP from
        /// the kinematics, desired IK path, drawer, fault flags).
        #[arg(long)]
        trace: Option<PathBuf>,
        /// `control` (one row per 60 Hz step, the default) or `physics` (one
        /// row per physics step: positions, filtered commands, pad forces,
        /// hand force, grasp and reflex flags).
        #[arg(long, default_value = "control", value_parser = ["control", "physics"])]
        trace_rate: String,
    },
    /// Evaluates a controller over fault scenarios (the paper's table).
    Eval(report::EvalArgs),
    /// All controllers side by side over the fault matrix (every arm joint
    /// × fault models × the paper's schedules), each cell compared with the
    /// oracle fault-aware IK; writes <out>.md, <out>.csv, <out>.json.
    Report(report::ReportArgs),
    /// The per-cell feasibility bound: from each start pose, with the failed
    /// joint held where its fault holds it (limp: at rest under gravity at
    /// the grasp, held by the bar within the grip during the pull), can the
    /// other six joints grasp the bar (anywhere in the grasp set) and pull
    /// it out? The ceiling any controller can reach in that cell (IK and
    /// statics, offline, full fault knowledge).
    Feasibility {
        /// `all` (the seven arm joints) or a comma-separated list.
        #[arg(long, default_value = "all")]
        joints: String,
        /// Comma-separated fault models: paper | locked | limp | stuck_at:V
        /// (weak still moves and is reported as not checked).
        #[arg(long, default_value = "paper,locked")]
        models: String,
        /// Start poses per cell (those of the evaluation's episodes 0..n).
        #[arg(long, default_value_t = 20)]
        starts: usize,
        /// Base seed (as `ftc eval --seed`).
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Write the cells as JSON here.
        #[arg(long)]
        json: Option<PathBuf>,
    },
    /// The fault campaign: random fault schedules under random actions;
    /// checks NaN, joint and speed limits and clean episode ends.
    Campaign {
        /// Episodes (each with 1–3 random faults).
        #[arg(long, default_value_t = 10_000)]
        episodes: usize,
        /// Base seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
    /// Runs one episode over the ROS 2 graph: the simulator (panda_sim) and
    /// the controller node as separate processes, found next to `ftc`.
    /// Shows a live status line; exits 0 if the drawer opened, 1 if not,
    /// 2 on an error, 130 on Ctrl-C.
    Launch {
        /// ik | ik-closed-loop | ik-fault-aware | ik-fault-aware-oracle | ik-qp | ik-qp-fault-aware | ik-qp-fault-aware-oracle | a
        /// policy file (*.onnx, run by the ppo_policy node)
        #[arg(long, default_value = "ik")]
        controller: String,
        /// A scenario name from assets/scenarios or a scenario file.
        #[arg(long, default_value = "no_fault")]
        scenario: String,
        /// Reset seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// realtime: the simulator steps at 60 Hz on the wall clock;
        /// lockstep: one step per command (as fast as the graph goes, and
        /// the same episode as `ftc episode` for the same seed).
        #[arg(long, value_enum, default_value_t = SteppingArg::Realtime)]
        stepping: SteppingArg,
        /// DDS domain (default: ROS_DOMAIN_ID if set, else a free one).
        #[arg(long)]
        domain_id: Option<u16>,
        /// Where the node binaries are (default: FTC_BIN_DIR, else beside `ftc`).
        #[arg(long)]
        bin_dir: Option<PathBuf>,
        /// Keep the nodes' stdout/stderr here (default: a temporary directory,
        /// removed after a clean run).
        #[arg(long)]
        log_dir: Option<PathBuf>,
        /// Record the run into this rosbag2 bag directory (MCAP; must not
        /// exist): /joint_states, the commands, /diagnostics, the episode
        /// status, the drawer state and the active policy.
        #[arg(long)]
        record: Option<PathBuf>,
        /// Keep the nodes up after the episode, until Ctrl-C: a graph to
        /// inspect with the ros2 CLI, RViz2 or rclpy. Start more episodes with
        /// `ros2 service call /panda_sim/reset_episode ftc_interfaces/srv/ResetEpisode
        /// "{seed: 3, scenario: permanent}"`; the live line follows each.
        #[arg(long)]
        keep_running: bool,
    },
    /// The paper's finding over the ROS 2 graph, in four acts (each a
    /// lockstep `launch` on its own domain): the paper's IK opens the
    /// drawer; the same IK fails with panda_joint3 stuck at 0 rad; the
    /// shipped PPO policy (policies/default.onnx, run by the /ppo_policy
    /// node) opens it under the same fault; and the fault-aware IK, for
    /// comparison, under the same fault.
    Demo {
        /// Reset seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// The headless in-process version (no ROS, no node binaries).
        #[arg(long)]
        in_process: bool,
        /// Where the node binaries are (default: FTC_BIN_DIR, else beside `ftc`).
        #[arg(long)]
        bin_dir: Option<PathBuf>,
    },
}

/// `--stepping` of `ftc launch`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum SteppingArg {
    Realtime,
    Lockstep,
}

impl From<SteppingArg> for Stepping {
    fn from(s: SteppingArg) -> Self {
        match s {
            SteppingArg::Realtime => Stepping::Realtime,
            SteppingArg::Lockstep => Stepping::Lockstep,
        }
    }
}

fn task(path: &Option<PathBuf>) -> Result<Arc<TaskConfig>> {
    Ok(Arc::new(match path {
        Some(p) => TaskConfig::from_file(p)?,
        None => TaskConfig::shipped()?,
    }))
}

fn scenario(cfg: &TaskConfig, name: &str) -> Result<Scenario> {
    Ok(Scenario::resolve(name, &cfg.joint_names())?)
}

/// A controller by name: an IK mode, or a trained policy file (`*.onnx`).
fn controller(cfg: &Arc<TaskConfig>, name: &str) -> Result<(Box<dyn Controller>, bool)> {
    if name.ends_with(".onnx") {
        return Ok((Box::new(policy_controller(cfg, name)?), false));
    }
    let mode = ik_mode(name)?;
    let c = IkBaseline::new(mode, IkBaselineConfig::shipped()?, Arc::clone(cfg))?;
    Ok((Box::new(c), mode.is_oracle()))
}

/// The IK mode a controller name that is not a policy file names.
fn ik_mode(name: &str) -> Result<IkMode> {
    IkMode::from_name(name).with_context(|| {
        format!("controller {name:?}: expected an IK mode or a policy file (*.onnx)")
    })
}

/// The policy at `path`, checked against the task `cfg` and its task file's
/// version (the FNV-1a-64 of the file the trainer hashed).
fn policy_controller(cfg: &Arc<TaskConfig>, path: &str) -> Result<ftc_policy::PolicyController> {
    Ok(ftc_policy::controllers::policy_controller(
        cfg,
        &task_file(),
        path,
    )?)
}

/// The task file `cfg` came from. TaskConfig does not record which file it
/// was read from; until it does, it is taken from the same command line.
fn task_file() -> PathBuf {
    Cli::parse()
        .task
        .unwrap_or_else(|| ftc_core::assets::asset("task.yaml"))
}

fn episode(
    cfg: &Arc<TaskConfig>,
    controller_name: &str,
    scenario_name: &str,
    seed: u64,
) -> Result<ftc_core::task::EpisodeStats> {
    episode_in(cfg, controller_name, &scenario(cfg, scenario_name)?, seed)
}

/// One episode of an already built scenario.
fn episode_in(
    cfg: &Arc<TaskConfig>,
    controller_name: &str,
    scenario: &Scenario,
    seed: u64,
) -> Result<ftc_core::task::EpisodeStats> {
    let mut env = scenario_env(cfg, scenario, seed)?;
    let (mut c, oracle) = controller(cfg, controller_name)?;
    Ok(run_episode(&mut env, c.as_mut(), oracle))
}

/// A scene running `scenario`, reset with `seed`.
fn scenario_env(cfg: &Arc<TaskConfig>, scenario: &Scenario, seed: u64) -> Result<DrawerEnv> {
    let mut env = DrawerEnv::new(Arc::clone(cfg))?;
    env.set_fault_plan(FaultPlan::Scenario(scenario.clone()));
    env.reset(seed);
    Ok(env)
}

fn describe(s: &ftc_core::task::EpisodeStats, cfg: &TaskConfig) -> String {
    let strict = if s.success_strict() {
        "strict success"
    } else {
        "no strict success"
    };
    let mut text = match s.completion_time_s {
        Some(t) => format!(
            "drawer OPENED at t = {t:.2} s ({strict}: {:.0} % of its travel grasped, peak TCP {:.2} m/s)",
            100.0 * s.grasp_travel_fraction(),
            s.motion.peak_tcp_speed
        ),
        None => format!(
            "drawer NOT opened in {:.2} s (it moved {:.3} m)",
            s.steps as f64 * cfg.timing.control_dt_s(),
            s.drawer_travel_m
        ),
    };
    if let Some(r) = &s.reflex {
        text += &format!("; {}", r.describe(&cfg.joint_names()));
    }
    text
}

fn main() -> ExitCode {
    match run() {
        Ok(code) => code,
        Err(e) => {
            eprintln!("ftc: error: {e:#}");
            ExitCode::from(launch::EXIT_ERROR as u8)
        }
    }
}

fn exit_code(code: i32) -> ExitCode {
    ExitCode::from(u8::try_from(code).unwrap_or(launch::EXIT_ERROR as u8))
}

fn run() -> Result<ExitCode> {
    let cli = Cli::parse();
    let cfg = task(&cli.task)?;
    match cli.command {
        Command::Episode {
            controller,
            scenario,
            seed,
            fault_joint,
            fault_model,
            trace,
            trace_rate,
        } => {
            let s = if fault_joint.is_some() || fault_model.is_some() || trace.is_some() {
                let sc = ftc_core::report::eval_scenarios(
                    &cfg,
                    &scenario,
                    fault_joint.as_deref(),
                    fault_model.as_deref(),
                )?;
                let sc = sc.first().context("no scenario")?;
                match &trace {
                    Some(path) => report::trace_command(
                        &cfg,
                        &controller,
                        sc,
                        seed,
                        path,
                        trace_rate == "physics",
                    )?,
                    None => episode_in(&cfg, &controller, sc, seed)?,
                }
            } else {
                episode(&cfg, &controller, &scenario, seed)?
            };
            let fault = match (&fault_joint, &fault_model) {
                (None, None) => String::new(),
                (j, m) => format!(
                    " ({}{})",
                    j.as_deref().unwrap_or(""),
                    m.as_deref().map(|m| format!(" {m}")).unwrap_or_default()
                ),
            };
            println!(
                "{controller} / {scenario}{fault} / seed {seed}: {}",
                describe(&s, &cfg)
            );
            if !s.success {
                return Ok(ExitCode::from(1));
            }
        }
        Command::Eval(a) if a.graph => {
            if a.fault_joint.is_some() || a.fault_model.is_some() || a.csv.is_some() {
                bail!("--graph runs the scenarios as the simulator loads them: no --fault-joint, --fault-model or --csv (use scenario files)");
            }
            if a.perturb.is_some() {
                bail!("--perturb runs in-process only: the simulator node runs the task as its file declares it");
            }
            let names: Vec<String> = if let Some(set) = ftc_core::fault::scenario_set(&a.scenarios)
            {
                set.iter().map(|s| (*s).to_owned()).collect()
            } else {
                a.scenarios
                    .split(',')
                    .map(|s| scenario_for_nodes(&cfg, s.trim()))
                    .collect::<Result<_>>()?
            };
            let bin_dir = node_bin_dir(a.bin_dir.clone())?;
            graph_eval::graph_eval(&cfg, cli.task.as_deref(), &a, &names, &bin_dir)?;
        }
        Command::Eval(a) => report::eval_command(&cfg, a)?,
        Command::Report(mut a) => {
            a.command_line = std::env::args()
                .map(|a| {
                    let a = a.replace('\'', "");
                    if a.contains(' ') {
                        format!("'{a}'")
                    } else {
                        a
                    }
                })
                .collect::<Vec<_>>()
                .join(" ");
            report::report_command(&cfg, a)?;
        }
        Command::Feasibility {
            joints,
            models,
            starts,
            seed,
            json,
        } => {
            use ftc_core::report::feasibility;
            let joints = ftc_core::report::parse_joints(&joints, &cfg)?;
            let models = ftc_core::report::ModelChoice::parse_list(&models)?;
            let ik = ftc_core::controller::IkBaselineConfig::shipped()?;
            let started = std::time::Instant::now();
            let cells = feasibility::feasibility_table(&cfg, &ik, &joints, &models, starts, seed)?;
            println!("{}", feasibility::feasibility_markdown(&cells));
            eprintln!(
                "{} cells × {starts} start poses in {:.1} s",
                cells.len(),
                started.elapsed().as_secs_f64()
            );
            if let Some(p) = json {
                std::fs::write(&p, serde_json::to_string_pretty(&cells)?)
                    .with_context(|| format!("writing {}", p.display()))?;
            }
        }
        Command::Campaign { episodes, seed } => {
            let started = std::time::Instant::now();
            let r = ftc_core::campaign::run_campaign(&cfg, episodes, seed)?;
            println!("{}", serde_json::to_string_pretty(&r)?);
            println!(
                "{} episodes, {} steps in {:.1} s",
                r.episodes,
                r.steps,
                started.elapsed().as_secs_f64()
            );
            if !r.passed() {
                bail!("the fault campaign found violations");
            }
        }
        Command::Launch {
            controller,
            scenario,
            seed,
            stepping,
            domain_id,
            bin_dir,
            log_dir,
            record,
            keep_running,
        } => {
            let controller_choice = ControllerChoice::parse(&controller)?;
            let scenario_param = scenario_for_nodes(&cfg, &scenario)?;
            let bin_dir = node_bin_dir(bin_dir)?;
            launch::check_binaries(&bin_dir, &controller_choice)
                .context("ftc launch runs the node binaries")?;
            let mut opts = LaunchOptions::new(bin_dir, controller_choice, &scenario_param, seed);
            opts.stepping = stepping.into();
            opts.domain = domain_id.map_or(DomainChoice::FromEnv, DomainChoice::Fixed);
            opts.episode_steps = cfg.timing.episode_steps;
            opts.log_dir = log_dir;
            opts.record.clone_from(&record);
            opts.task.clone_from(&cli.task);
            opts.keep_running = keep_running;
            let shutdown = ShutdownFlag::install()?;
            let report = launch::launch(&opts, &shutdown)?;
            if let Some(bag) = &record {
                println!("recorded into {} (rosbag2, MCAP)", bag.display());
            }
            if keep_running {
                // Ctrl-C is how a kept graph ends: the episodes it ran are the result.
                let opened = report
                    .episodes
                    .iter()
                    .filter(|e| matches!(e.outcome, Outcome::Opened { .. }))
                    .count();
                println!(
                    "{controller}: {} episode(s) ended, {opened} opened; the graph ran until Ctrl-C",
                    report.episodes.len()
                );
                return Ok(ExitCode::SUCCESS);
            }
            println!(
                "{controller} / {scenario} / seed {seed}: {}\n   {}",
                describe_graph(&report),
                graph_summary(&report, opts.stepping)
            );
            return Ok(exit_code(report.outcome.exit_code()));
        }
        Command::Demo {
            seed,
            in_process: true,
            ..
        } => {
            println!(
                "ftc demo: a Franka Panda must open a drawer ({}).\n",
                success_rule(&cfg)
            );
            let mut outcomes = Vec::new();
            for (title, c, s) in DEMO_ACTS {
                let stats = episode(&cfg, &demo_controller(c), s, seed)?;
                println!("{title}\n   → {}\n", describe(&stats, &cfg));
                outcomes.push(stats.success);
            }
            demo_verdict(&outcomes, seed)?;
        }
        Command::Demo {
            seed,
            in_process: false,
            bin_dir,
        } => {
            return demo_graph(&cfg, cli.task.as_deref(), seed, bin_dir);
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// The acts of the demo: title, controller (`policy`: the shipped
/// policy, see [`demo_controller`]), scenario.
const DEMO_ACTS: [(&str, &str, &str); 4] = [
    (
        "1. The paper's IK (trajectory solved with the nominal model, played open loop), no fault",
        "ik",
        "no_fault",
    ),
    (
        "2. The same IK with panda_joint3 stuck at 0 rad (the paper's finding: it fails)",
        "ik",
        "permanent",
    ),
    (
        "3. The shipped PPO policy (policies/default.onnx: corrections of the QP IK's targets, with a memory of its last 4 observations and actions, trained with faults on every joint; the fault stays hidden from it), same fault",
        "policy",
        "permanent",
    ),
    (
        "4. For comparison, the policy's base alone: the QP IK with its own fault detector (finds the stuck joint from its tracking error and plans the grasp without it), same fault",
        "ik-qp-fault-aware",
        "permanent",
    ),
];

/// A demo act's controller as `ftc episode` / `launch` take it: `policy` is
/// the shipped policy file, `policies/default.onnx` beside the assets.
fn demo_controller(c: &str) -> String {
    if c != "policy" {
        return c.to_owned();
    }
    let p = ftc_core::assets::assets_dir().join("../policies/default.onnx");
    p.canonicalize().unwrap_or(p).display().to_string()
}

/// The task's success rule in words, from the task config.
fn success_rule(cfg: &TaskConfig) -> String {
    format!(
        "success = drawer open > {:.2} m within {:.1} s",
        cfg.success.drawer_open_m,
        f64::from(cfg.timing.episode_steps) * cfg.timing.control_dt_s()
    )
}

/// `ftc demo`: the four acts ([`DEMO_ACTS`]), each a lockstep launch of the
/// graph on a domain of its own.
fn demo_graph(
    cfg: &Arc<TaskConfig>,
    task: Option<&Path>,
    seed: u64,
    bin_dir: Option<PathBuf>,
) -> Result<ExitCode> {
    let bin_dir = node_bin_dir(bin_dir)?;
    for (_, c, _) in DEMO_ACTS {
        launch::check_binaries(&bin_dir, &ControllerChoice::parse(&demo_controller(c))?).context(
            "ftc demo runs the ROS 2 graph: build the node binaries first (`cargo build --release --bins`), or run `ftc demo --in-process`",
        )?;
    }
    println!(
        "ftc demo: a Franka Panda must open a drawer ({}).\n\
         Each act runs the ROS 2 graph: panda_sim and the controller as separate processes, in lockstep.\n",
        success_rule(cfg)
    );
    let shutdown = ShutdownFlag::install()?;
    let mut next_domain = 40;
    let mut opened = Vec::new();
    for (title, c, s) in DEMO_ACTS {
        println!("{title}");
        let controller = ControllerChoice::parse(&demo_controller(c))?;
        let mut opts = LaunchOptions::new(bin_dir.clone(), controller, s, seed);
        opts.stepping = Stepping::Lockstep;
        opts.domain = DomainChoice::FreeFrom(next_domain);
        opts.episode_steps = cfg.timing.episode_steps;
        opts.task = task.map(Path::to_path_buf);
        let report = launch::launch(&opts, &shutdown)?;
        next_domain = report.domain_id + 1;
        println!(
            "   → {}  [{}]\n",
            describe_graph(&report),
            graph_summary(&report, Stepping::Lockstep)
        );
        if report.outcome == Outcome::Interrupted {
            return Ok(exit_code(report.outcome.exit_code()));
        }
        opened.push(matches!(report.outcome, Outcome::Opened { .. }));
    }
    demo_verdict(&opened, seed)?;
    Ok(ExitCode::SUCCESS)
}

/// What the demo's outcomes (one per act of [`DEMO_ACTS`]) show; an error
/// if the nominal IK (act 1) failed, which only a broken scene or
/// controller explains.
fn demo_verdict(opened: &[bool], seed: u64) -> Result<()> {
    if !opened[0] {
        bail!("the nominal IK failed to open the drawer: the scene or the controller is broken");
    }
    match (opened[1], opened[2]) {
        (false, true) => println!("The paper's finding holds: with panda_joint3 stuck the paper's IK fails, and the PPO policy still opens the drawer."),
        (false, false) => println!("With panda_joint3 stuck the paper's IK fails, as the paper found; the PPO policy did not open the drawer either with this seed (`ftc episode --controller policies/default.onnx --scenario permanent --seed {seed}` runs the same episode in-process; README, Results, has its success rates)."),
        (true, _) => println!("Unexpected: the paper's IK opened the drawer with panda_joint3 stuck (the paper found it cannot)."),
    }
    if opened[3] {
        println!("The QP IK with its own fault detector, the base the policy corrects, opens it.");
    } else {
        println!("The QP IK with its own fault detector did not open it with this seed.");
    }
    Ok(())
}

/// The node binaries' directory: `--bin-dir`, else FTC_BIN_DIR, else beside `ftc`.
fn node_bin_dir(arg: Option<PathBuf>) -> Result<PathBuf> {
    Ok(match arg {
        Some(d) => d,
        None => launch::default_bin_dir()?,
    })
}

/// The scenario as the simulator node should get it: checked here first
/// (so a typo fails before anything starts), a file as an absolute path.
fn scenario_for_nodes(cfg: &TaskConfig, name: &str) -> Result<String> {
    scenario(cfg, name)?;
    if Scenario::is_file_spec(name) {
        let path = Path::new(name.trim())
            .canonicalize()
            .with_context(|| format!("scenario file {name}"))?;
        return Ok(path.display().to_string());
    }
    Ok(name.to_owned())
}

/// The outcome of a launch in the words of [`describe`].
fn describe_graph(r: &LaunchReport) -> String {
    let last = r.last_status.as_ref();
    let opening = launch::millimetres(last.map_or(0.0, |s| s.drawer_opening_m));
    let time = last.map_or(0.0, |s| s.time_s);
    let mut text = match r.outcome {
        Outcome::Opened { completion_time_s } => {
            format!("drawer OPENED at t = {completion_time_s:.2} s")
        }
        Outcome::NotOpened => {
            format!("drawer NOT opened in {time:.2} s (it is open {opening:.3} m)")
        }
        Outcome::Interrupted => {
            format!("interrupted at t = {time:.2} s (drawer open {opening:.3} m)")
        }
    };
    if let Some(s) = last.filter(|s| !s.reflex.is_empty()) {
        text += &format!("; {}", s.reflex);
    }
    text
}

/// `graph: domain 40, lockstep, 309 steps, 2019 steps/s`.
fn graph_summary(r: &LaunchReport, stepping: Stepping) -> String {
    let steps = r.last_status.as_ref().map_or(0, |s| s.step);
    let mut out = format!(
        "graph: domain {}, {}, {steps} steps",
        r.domain_id,
        stepping.as_str()
    );
    if let Some(rate) = r.steps_per_s() {
        out.push_str(&format!(", {rate:.0} steps/s"));
    }
    out
}
