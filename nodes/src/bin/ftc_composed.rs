//! `ftc_composed`: the simulated arm and a controller in one process, the
//! control loop on one thread, as ROS 2 composition runs nodes in one
//! process (issue 7, the composed mode of the latency benchmark).
//!
//! Each cycle, on the wall clock at `control_rate_hz`: one simulator step
//! with the latest command, the state handed to the controller in memory,
//! its command handed back (validated and timed by the same
//! [`ftc_nodes::sim::PandaSim`] code as a command from DDS), all on this
//! thread with no allocation; only then the state is published on DDS for
//! observers, and services and parameters are served (between steps).
//!
//! Two nodes share the process and its DDS participant:
//! - `/panda_sim`: the simulator, with the standalone node's topics
//!   (`/clock`, `/panda_sim/drawer_state`, `/panda_sim/episode_status`,
//!   `/joint_states`, `/diagnostics`), services (`inject_fault`,
//!   `clear_faults`, `load_scenario`, `reset_episode`) and parameters, less
//!   `stepping_mode` (always realtime). It takes no `/panda_sim/commands`:
//!   its controller is in the process.
//! - `/ik_baseline` (an IK mode) or `/ppo_policy` (a policy file): the
//!   controller, with the read-only parameter `controller` and a
//!   `/diagnostics` status (its name, cycles, late wake-ups).
//!
//! Parameters go to the node that declares them: `controller` to the
//! controller's, the rest to `/panda_sim`.
//!
//! At SIGTERM / Ctrl-C it prints one `ftc_composed latency:` line, with the
//! keys of `panda_sim latency:` (sense→act from handing the state over to
//! taking the command; missed cycles are ticks lost to late wake-ups) and
//! the wake-up lateness of the loop (`wake_*`), which
//! `scripts/bench_latency.sh --composed` reads.
//!
//! ```text
//! ROS_DISTRO=jazzy ROS_DOMAIN_ID=7 target/release/ftc_composed --ros-args \
//!     -p controller:=ik-closed-loop -p control_rate_hz:=1000
//! ```

use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::{bail, Context as _};
use ftc_core::controller::IkMode;
use ftc_nodes::task::{load_task, task_file, TASK};
use ftc_nodes::{
    composed::ComposedLoop,
    control::process_main,
    sim::{
        endpoints::{warn_failed, SimPublishers, SimServices},
        micros,
        params::realtime_parameters,
        LatencyHistogram, LatencyReport, PandaSim, SimSettings,
    },
};
use ftc_ros::{
    diagnostics::{KeyId, StatusId},
    msgs::diagnostic_msgs::DiagnosticArray,
    names::{self, panda_sim},
    qos,
    ros2_client::{NodeOptions, ParameterValue},
    DiagnosticsBuilder, Level, ParamSpec, ParamTable, RosArgs, RosNode, RosPublisher, ShutdownFlag,
};

/// `/diagnostics` at least this often.
const DIAGNOSTICS_PERIOD: Duration = Duration::from_millis(100);
/// Longest sleep without looking at the shutdown flag.
const POLL: Duration = Duration::from_millis(10);
/// The controller parameter.
const CONTROLLER: &str = "controller";
/// Keys of the controller's `/diagnostics` status.
const CONTROLLER_KEYS: [&str; 5] = [
    "controller",
    "cycles",
    "missed_cycles",
    "wake_late_p50_us",
    "wake_late_max_us",
];

fn controller_parameters() -> ParamTable {
    ParamTable::new(vec![ParamSpec::string(CONTROLLER, "ik-closed-loop")
        .check_with(|v| match v {
            ParameterValue::String(s)
                if IkMode::from_name(s).is_ok() || s.ends_with(".onnx") =>
            {
                Ok(())
            }
            other => Err(format!(
                "{other:?} is not an IK mode ({}) or a policy file (*.onnx)",
                IkMode::names()
            )),
        })
        .read_only()
        .describe(format!(
            "the controller: an IK mode ({}) or the path of a trained policy (*.onnx, checked against the task file)",
            IkMode::names()
        ))])
    .expect("the controller parameter table is valid")
}

fn main() -> ExitCode {
    let (sim_table, ctl_table) = (realtime_parameters(), controller_parameters());
    let help = format!(
        "ftc_composed: the simulated Panda and a controller in one process.\n\n\
         Usage: ftc_composed [--ros-args -p NAME:=VALUE ...]\n\n\
         Parameters of the controller's node:\n{}\nParameters of /panda_sim:\n{}",
        ctl_table.help(),
        sim_table.help()
    );
    // Parameter files may address either node by its name.
    let nodes = [
        panda_sim::NODE,
        names::ik_baseline::NODE,
        names::ppo_policy::NODE,
    ];
    process_main("ftc_composed", &nodes, &help, |ros_args| {
        run(sim_table, ctl_table, ros_args)
    })
}

/// The process's two nodes and its loop, until SIGTERM / Ctrl-C.
fn run(sim_table: ParamTable, ctl_table: ParamTable, ros_args: RosArgs) -> anyhow::Result<()> {
    if ros_args.node_name.is_some() {
        bail!("ftc_composed runs two nodes (/panda_sim and its controller's); -r __node:= is not supported");
    }
    let (ctl_overrides, sim_overrides): (Vec<_>, Vec<_>) = ros_args
        .parameters
        .iter()
        .cloned()
        .partition(|(name, _)| ctl_table.spec(name).is_some());
    let (sim_options, sim_params) = sim_table.install(NodeOptions::new(), &sim_overrides)?;
    let (ctl_options, ctl_params) = ctl_table.install(NodeOptions::new(), &ctl_overrides)?;
    let settings = SimSettings::from_params(&sim_params)?;
    let controller_name = ctl_params.string(CONTROLLER).unwrap_or_default();

    let cfg = load_task(&task_file(&sim_params.string(TASK).expect("declared")))?;
    let controller_node_name = if controller_name.ends_with(".onnx") {
        names::ppo_policy::NODE
    } else {
        names::ik_baseline::NODE
    };
    let mut lp = ComposedLoop::start(&cfg, &settings, &controller_name)?;

    let mut sim_node = RosNode::from_env("/", panda_sim::NODE, &ros_args, sim_options)
        .context("creating the /panda_sim node")?;
    let namespace = ros_args.namespace.as_deref().unwrap_or("/");
    let mut ctl_node = sim_node
        .sibling(namespace, controller_node_name, ctl_options)
        .context("creating the controller's node")?;
    let mut out = Outputs {
        sim: SimPublishers::new(&mut sim_node, lp.sim())?,
        controller_diagnostics: ctl_node.publisher(names::DIAGNOSTICS, &qos::realtime_topic())?,
        controller_status: ControllerStatus::new(&ctl_node.fully_qualified_name()),
        last_diagnostics: Instant::now(),
    };
    let services = SimServices::new(&mut sim_node)?;
    sim_node.start_spinner()?;
    ctl_node.start_spinner()?;
    let shutdown = ShutdownFlag::install()?;

    let mut period = settings.period();
    println!(
        "ftc_composed ready: {} and {} ({}) on domain {}, {settings}",
        sim_node.fully_qualified_name(),
        ctl_node.fully_qualified_name(),
        lp.controller().name(),
        sim_node.domain_id(),
    );

    lp.hand_over();
    out.state(lp.sim());
    out.diagnostics(&mut lp, Instant::now());
    let started = Instant::now();
    let mut next_tick = started + period;
    let mut overruns = 0_u64;
    // How long each pass took from its start to the end of its DDS work.
    let mut busy = LatencyHistogram::default();
    while !shutdown.requested() {
        let now = Instant::now();
        if now < next_tick {
            std::thread::sleep((next_tick - now).min(POLL));
            continue;
        }
        let now_start = now;
        // The control path: step, hand over, take the command.
        lp.cycle(next_tick, now, period);
        // Off the control path: observers, diagnostics, services, parameters.
        out.state(lp.sim());
        let now = Instant::now();
        if lp.sim_mut().take_events() || now >= out.last_diagnostics + DIAGNOSTICS_PERIOD {
            out.diagnostics(&mut lp, now);
        }
        let changed = lp.sim_mut().apply_parameters(&sim_params);
        if let Some(new) = changed.period {
            period = new;
        }
        let new_episode = services.serve(lp.sim_mut());
        if changed.publish_state || new_episode {
            lp.hand_over();
            out.state(lp.sim());
        }
        busy.push(now_start.elapsed());
        next_tick += period;
        if next_tick + period < Instant::now() {
            // More than a period behind: skip ahead, do not catch up.
            overruns += 1;
            next_tick = Instant::now() + period;
        }
    }
    report_latency(&lp, &busy, overruns, started.elapsed());
    drop((out, services));
    ctl_node.shutdown();
    sim_node.shutdown();
    Ok(())
}

/// The whole run's figures, one line on stdout for
/// `scripts/bench_latency.sh --composed`, with the keys of `panda_sim
/// latency:` (in µs, quantiles to 1 µs), the loop's wake-up lateness
/// (`wake_*`) and the time of a whole pass: the cycle, publishing for
/// observers, diagnostics, services and parameters (`pass_*`).
fn report_latency(lp: &ComposedLoop, busy: &LatencyHistogram, overruns: u64, elapsed: Duration) {
    let (missed, most_missed) = lp.missed_cycles();
    let report = LatencyReport {
        sense_act: lp.sim().latency_histogram(),
        missed_cycles: missed,
        most_missed_in_a_row: most_missed,
        steps: lp.cycles(),
        overruns,
        elapsed,
    };
    let w = lp.wake_lateness();
    println!(
        "ftc_composed latency: {report} wake_p50_us {:.0} wake_p99_us {:.0} wake_max_us {:.0} \
         pass_p50_us {:.0} pass_p99_us {:.0} pass_max_us {:.0} rejected {}",
        micros(w.quantile(0.5)),
        micros(w.quantile(0.99)),
        micros(w.max()),
        micros(busy.quantile(0.5)),
        micros(busy.quantile(0.99)),
        micros(busy.max()),
        lp.rejected(),
    );
}

/// The controller node's `/diagnostics` status.
struct ControllerStatus {
    builder: DiagnosticsBuilder,
    id: StatusId,
    keys: [KeyId; 5],
}

impl ControllerStatus {
    fn new(node: &str) -> Self {
        let mut builder = DiagnosticsBuilder::new();
        let name = format!("{}: controller", node.trim_start_matches('/'));
        let id = builder.add_status(&name, "ftc_composed", &CONTROLLER_KEYS);
        let keys = CONTROLLER_KEYS.map(|k| builder.key(id, k).expect("declared"));
        Self { builder, id, keys }
    }

    fn update(&mut self, lp: &ComposedLoop) {
        let (b, id, k) = (&mut self.builder, self.id, &self.keys);
        b.stamp(lp.sim().clock().now());
        let (missed, _) = lp.missed_cycles();
        let level = if lp.rejected() > 0 {
            Level::Warn
        } else {
            Level::Ok
        };
        b.set(
            id,
            level,
            format_args!(
                "composed with /panda_sim: in-memory state and commands ({} refused)",
                lp.rejected()
            ),
        );
        b.set_value(id, k[0], lp.controller().name());
        b.set_value(id, k[1], lp.cycles());
        b.set_value(id, k[2], missed);
        let w = lp.wake_lateness();
        b.set_value(id, k[3], w.quantile(0.5).as_micros());
        b.set_value(id, k[4], w.max().as_micros());
    }
}

/// The publishers, and when `/diagnostics` last went out.
struct Outputs {
    sim: SimPublishers,
    controller_diagnostics: RosPublisher<DiagnosticArray>,
    controller_status: ControllerStatus,
    last_diagnostics: Instant,
}

impl Outputs {
    /// The state of this step for observers: clock, drawer, episode
    /// status, and the joint states last (as `/panda_sim` publishes them).
    fn state(&mut self, sim: &PandaSim) {
        warn_failed(self.sim.publish_state(sim));
    }

    fn diagnostics(&mut self, lp: &mut ComposedLoop, now: Instant) {
        lp.sim_mut().update_diagnostics(now);
        self.controller_status.update(lp);
        self.sim.publish_diagnostics(lp.sim());
        if let Err(e) = self
            .controller_diagnostics
            .publish(self.controller_status.builder.buffer())
        {
            log::warn!("{e}");
        }
        self.last_diagnostics = now;
    }
}
