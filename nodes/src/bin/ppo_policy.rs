//! `/ppo_policy`: the trained PPO policy (an ONNX file run with tract,
//! `ftc_policy::PolicyController`) as a ROS 2 node, with the policy swapped
//! and the controller switched at runtime.
//!
//! - subscribes `/joint_states`, `/panda_sim/drawer_state` and
//!   `/panda_sim/episode_status` (for the episode counter and step, matched
//!   by stamp; never `/diagnostics` nor the status's fault flags: the fault
//!   stays hidden from the policy, as in the paper); on every joint state it
//!   builds the observation exactly as the core task does (ftc-core's
//!   `ObservationModel`, inside `PolicyController`), runs the network, maps
//!   the action to 9 joint position targets as the core does (clamped to the
//!   joint limits) and publishes them on `/panda_sim/commands`;
//! - `/ppo_policy/swap_policy` (`ftc_interfaces/SwapPolicy`): loads,
//!   checks (contract, shapes, dtype, probe observations) and warms up the
//!   new policy on a worker thread; the control loop takes it between two
//!   ticks with a pointer move, the new policy continuing from the old
//!   one's joint targets, and hands the old one back to the worker to be
//!   dropped. A refused file gets `success = false` with the loader's
//!   reason, and the running policy continues. The answer comes once the
//!   new policy runs;
//! - `/ppo_policy/active_policy` (`ftc_interfaces/ActivePolicy`, latched):
//!   path, content hash, contract version, since when (wall clock), and
//!   which controller runs (`policy`, an IK mode, or `hold`); published at
//!   start and on every change;
//! - non-finite values in `/joint_states` or the drawer state never reach
//!   the network: the node publishes hold targets instead, which are the
//!   last command it published (what the drives already track, so nothing
//!   jumps; before any command, the last finite measured position), shows
//!   `hold` on `active_policy` and WARN on `/diagnostics` until a finite
//!   state comes;
//! - `/diagnostics`: the controller status (what runs, counters, holds) and
//!   the policy status (file, hash, swaps done and refused).
//!
//! Parameters (`ppo_policy --help`): `policy_path` (default: the shipped
//! `policies/default.onnx`; `ros2 param set /ppo_policy policy_path FILE`
//! swaps, and a file that fails the checks is refused with the loader's
//! reason), `controller` (`policy` | `ik` | `ik-closed-loop` |
//! `ik-fault-aware` | `ik-qp` | `ik-qp-fault-aware`: a switch within one control step, the newcomer reset
//! from the measured state and counting its steps from the switch; the
//! `ik` mode's reset solves its whole plan, ~0.3 s, so it is planned on a
//! thread of its own from the pose measured when asked, while the running
//! controller goes on, and switched in once ready),
//! `diagnostics_period_s`. The file set through `policy_path` is checked
//! where it is set (the SetParameters answer carries the loader's reason)
//! and loaded again by the worker; a swap through the service leaves the
//! parameter as it was, so `active_policy` is what tells which policy runs.
//!
//! ```text
//! ROS_DISTRO=jazzy ROS_DOMAIN_ID=7 target/release/ppo_policy --ros-args -p policy_path:=policies/default.onnx
//! ```

use std::{
    path::PathBuf,
    process::ExitCode,
    sync::{Arc, OnceLock},
    time::{Duration, Instant, SystemTime},
};

use anyhow::{bail, Context as _};
use ftc_core::{
    config::TaskConfig,
    controller::{Controller as _, IkBaseline, IkBaselineConfig, IkMode},
};
use ftc_nodes::{
    control::{
        node_main,
        swap::{active_policy_msg, load_policy},
        Active, CommandOutput, ControlLoop, ControllerInputs, Dispatch, Handled, LoopStatus,
        Prepared, SwapWorker, Switchable, CONTROLLER_CHOICES, JOINTS,
    },
    diagnostics::{KeyId, StatusId},
    msgs::{
        builtin_interfaces::Time,
        diagnostic_msgs::DiagnosticArray,
        ftc_interfaces::{ActivePolicy, SwapPolicy, SwapPolicyRequest, SwapPolicyResponse},
    },
    names::{self, ppo_policy as endpoints},
    qos,
    ros2_client::{NodeOptions, ParameterValue, RmwRequestId},
    DiagnosticsBuilder, Level, ParamSpec, ParamTable, RosArgs, RosNode, SharedBuffer, ShutdownFlag,
};
use smol::{future::FutureExt as _, stream::StreamExt as _};

const POLICY_PATH: &str = "policy_path";
const CONTROLLER: &str = "controller";
const DIAGNOSTICS_PERIOD_S: &str = "diagnostics_period_s";

/// The task and its file's version, for checking a `policy_path` where it
/// is set (the parameter validator has no other context).
static CHECK_AGAINST: OnceLock<(Arc<TaskConfig>, String)> = OnceLock::new();

/// The shipped policy: `policies/` beside the assets folder.
fn default_policy() -> PathBuf {
    let p = ftc_core::assets::assets_dir().join("../policies/default.onnx");
    p.canonicalize().unwrap_or(p)
}

/// A `policy_path` is accepted only if the file loads and passes every
/// check (before the task is known, at table creation, anything is).
fn check_policy_path(value: &ParameterValue) -> Result<(), String> {
    let (ParameterValue::String(path), Some((task, version))) = (value, CHECK_AGAINST.get()) else {
        return Ok(());
    };
    load_policy(std::path::Path::new(path), task, version)
        .map(drop)
        .map_err(|e| format!("refused; the running policy continues: {e}"))
}

fn parameters() -> ParamTable {
    ParamTable::new(vec![
        ParamSpec::string(POLICY_PATH, &default_policy().display().to_string())
            .check_with(check_policy_path)
            .describe("the policy file (ONNX with its contract in the metadata); setting it swaps the policy between two control steps, a file that fails the checks is refused with the reason"),
        ParamSpec::string(CONTROLLER, "policy")
            .one_of(CONTROLLER_CHOICES)
            .describe("which controller drives the arm: the policy or an IK baseline mode; a change switches within one control step, the newcomer reset from the measured state"),
        ParamSpec::double(DIAGNOSTICS_PERIOD_S, 0.5)
            .range(0.01, 60.0)
            .describe("period of the /diagnostics status, in s (wall clock); changes of what runs are published at once"),
    ])
    .expect("the ppo_policy parameter table is valid")
}

/// Who asked for a policy load.
#[derive(Clone, Copy, Debug)]
enum Tag {
    /// A `swap_policy` call, answered when the load is done.
    Service(RmwRequestId),
    /// A change of the `policy_path` parameter (already validated).
    Parameter,
}

/// The wall clock as a ROS time.
fn wall_now() -> Time {
    let d = SystemTime::now()
        .duration_since(SystemTime::UNIX_EPOCH)
        .unwrap_or_default();
    Time::from_nanos(i64::try_from(d.as_nanos()).unwrap_or(i64::MAX))
}

/// The node's `/diagnostics`: the controller status and the policy's.
struct Diagnostics {
    builder: DiagnosticsBuilder,
    controller: LoopStatus,
    policy: StatusId,
    policy_keys: [KeyId; 4],
}

const POLICY_KEYS: [&str; 4] = ["path", "content_hash", "swaps", "swaps_refused"];

impl Diagnostics {
    fn new(node: &str) -> Self {
        let mut builder = DiagnosticsBuilder::new();
        let controller = LoopStatus::new(&mut builder, node, "controller");
        let policy = builder.add_status(&format!("{node}: policy"), node, &POLICY_KEYS);
        let policy_keys = POLICY_KEYS.map(|k| builder.key(policy, k).expect("declared"));
        Self {
            builder,
            controller,
            policy,
            policy_keys,
        }
    }

    fn update(
        &mut self,
        lp: &ControlLoop<Switchable>,
        d: &Dispatch,
        active: &ActivePolicy,
        swaps: (u64, u64),
        last_refusal: &str,
    ) {
        let b = &mut self.builder;
        b.stamp(d.last_stamp);
        self.controller
            .update(b, lp.controller().active().name(), lp, d, d.holding());
        let (id, k) = (self.policy, &self.policy_keys);
        if last_refusal.is_empty() {
            b.set(
                id,
                Level::Ok,
                format_args!("{} ({})", active.path, active.content_hash),
            );
        } else {
            b.set(
                id,
                Level::Ok,
                format_args!(
                    "{} ({}); last swap refused: {last_refusal}",
                    active.path, active.content_hash
                ),
            );
        }
        b.set_value(id, k[0], &active.path);
        b.set_value(id, k[1], &active.content_hash);
        b.set_value(id, k[2], swaps.0);
        b.set_value(id, k[3], swaps.1);
    }
}

enum Event {
    Prepared(Prepared<Tag>),
    Planned(Box<IkBaseline>),
    Input(ftc_nodes::control::Input),
    Swap(Result<(RmwRequestId, SwapPolicyRequest), String>),
    Tick,
}

fn main() -> ExitCode {
    node_main(
        "ppo_policy",
        "the trained policy controller node",
        parameters(),
        run,
    )
}

fn run(table: ParamTable, ros_args: RosArgs) -> anyhow::Result<()> {
    // The same task file and version as `ftc episode` uses.
    let task_file = ftc_core::assets::asset("task.yaml");
    let task = Arc::new(
        TaskConfig::from_file(&task_file)
            .with_context(|| format!("loading the task {}", task_file.display()))?,
    );
    let task_version = ftc_policy::task_version_of_file(&task_file)?;
    if task.joint_names() != JOINTS {
        bail!(
            "the task's joints {:?} are not the ones this node reads ({JOINTS:?})",
            task.joint_names()
        );
    }
    CHECK_AGAINST
        .set((Arc::clone(&task), task_version.clone()))
        .map_err(|_| anyhow::anyhow!("the policy check was set twice"))?;
    let (options, params) = table.install(NodeOptions::new(), &ros_args.parameters)?;
    let policy_path = params.string(POLICY_PATH).expect("declared");
    let first =
        Active::parse(&params.string(CONTROLLER).expect("declared")).expect("checked by the table");
    let diag_period = Duration::from_secs_f64(params.f64(DIAGNOSTICS_PERIOD_S).expect("declared"));

    let policy = load_policy(std::path::Path::new(&policy_path), &task, &task_version)
        .with_context(|| format!("loading the policy {policy_path}"))?;
    let mut active_msg = SharedBuffer::new(active_policy_msg(&policy));
    let ik = IkBaselineConfig::shipped().context("loading the IK settings")?;
    let mut controller = Switchable::new(Box::new(policy), &task, &ik)?;
    // The `ik` mode's plans, made off the control thread.
    let (planned_tx, planned_rx) = smol::channel::bounded::<Box<IkBaseline>>(1);
    let mut wanted = first;
    controller.select(first);
    let worker = SwapWorker::<Tag>::spawn(Arc::clone(&task), task_version)
        .context("starting the policy loader thread")?;

    let mut node =
        RosNode::from_env("/", endpoints::NODE, &ros_args, options).context("creating the node")?;
    let inputs = ControllerInputs::subscribe(&mut node)?;
    let mut dispatch = Dispatch::new(CommandOutput::new(&mut node)?);
    let mut diag_pub =
        node.publisher::<DiagnosticArray>(names::DIAGNOSTICS, &qos::topic_default())?;
    let mut active_pub =
        node.publisher::<ActivePolicy>(endpoints::ACTIVE_POLICY, &qos::latched())?;
    let swap = node.server::<SwapPolicy>(endpoints::SWAP_POLICY)?;
    node.start_spinner()?;
    let shutdown = ShutdownFlag::install()?;

    {
        let m = active_msg.get_mut();
        m.since = wall_now();
        m.controller.clear();
        m.controller.push_str(first.name());
    }
    if let Err(e) = active_pub.publish(&active_msg) {
        log::warn!("{e}");
    }
    println!(
        "ppo_policy ready: {} on domain {}, {} running policy {} ({})",
        node.fully_qualified_name(),
        node.domain_id(),
        first.name(),
        active_msg.get().path,
        active_msg.get().content_hash
    );

    let node_name = endpoints::NODE;
    let mut lp = ControlLoop::new(controller, false);
    let mut diag = Diagnostics::new(node_name);
    let mut last_diag_at: Option<Instant> = None;
    let mut tick = smol::Timer::interval(Duration::from_millis(100));
    let mut holding = false;
    let (mut swaps, mut swaps_refused) = (0_u64, 0_u64);
    let mut last_refusal = String::new();

    smol::block_on(async {
        while !shutdown.requested() {
            let mut announce = false;
            // Parameters, between two ticks.
            for (name, value) in params.take_changes() {
                match (name.as_str(), value) {
                    (CONTROLLER, ParameterValue::String(s)) => {
                        let Some(a) = Active::parse(&s) else { continue };
                        wanted = a;
                        match (a, lp.last_position()) {
                            (Active::Ik(IkMode::Planned), Some(q))
                                if lp.controller().active() != a =>
                            {
                                // Plan from the pose measured now, on a thread.
                                let (q, tx) = (*q, planned_tx.clone());
                                let (task, ik) = (Arc::clone(&task), ik.clone());
                                std::thread::spawn(move || {
                                    match IkBaseline::new(IkMode::Planned, ik, task) {
                                        Ok(mut c) => {
                                            c.reset(&q);
                                            let _ = tx.send_blocking(Box::new(c));
                                        }
                                        Err(e) => log::error!("the ik mode cannot start: {e}"),
                                    }
                                });
                            }
                            _ => {
                                if lp.controller_mut().select(a) {
                                    lp.switched();
                                    announce = true;
                                    log::info!("controller switched to {s}");
                                }
                            }
                        }
                    }
                    (POLICY_PATH, ParameterValue::String(path)) => {
                        if let Err((_, e)) = worker.request(Tag::Parameter, path) {
                            log::error!("policy_path not loaded: {e}");
                        }
                    }
                    (DIAGNOSTICS_PERIOD_S, _) => {}
                    (n, v) => log::debug!("parameter {n} = {v:?}"),
                }
            }

            let prepared = async { Event::Prepared(worker.next().await) };
            let planned = async {
                match planned_rx.recv().await {
                    Ok(c) => Event::Planned(c),
                    Err(_) => std::future::pending().await,
                }
            };
            let input = async { Event::Input(dispatch.next(&inputs).await) };
            let swap_req = async {
                Event::Swap(
                    swap.async_receive_request()
                        .await
                        .map_err(|e| e.to_string()),
                )
            };
            let tick_next = async {
                tick.next().await;
                Event::Tick
            };
            let event = prepared
                .or(planned)
                .or(input)
                .or(swap_req)
                .or(tick_next)
                .await;

            match event {
                Event::Prepared(p) => {
                    let mut response = p.response;
                    match (p.controller, p.active) {
                        (Some(new), Some(mut msg)) => {
                            // The swap: a pointer move between two ticks.
                            let old = lp.controller_mut().replace_policy(new);
                            worker.retire(old);
                            msg.since = wall_now();
                            msg.controller.clear();
                            msg.controller.push_str(if holding {
                                "hold"
                            } else {
                                lp.controller().active().name()
                            });
                            *active_msg.get_mut() = msg;
                            swaps += 1;
                            announce = true;
                            log::info!("{}", response.message);
                        }
                        _ => {
                            swaps_refused += 1;
                            log::warn!("{}", response.message);
                            last_refusal.clear();
                            last_refusal.push_str(&response.message);
                        }
                    }
                    if let Tag::Service(id) = p.tag {
                        if let Err(e) =
                            ftc_nodes::send_response(&swap, id, std::mem::take(&mut response))
                        {
                            log::warn!("could not answer swap_policy: {e}");
                        }
                    }
                }
                Event::Planned(c) if wanted == Active::Ik(IkMode::Planned) => {
                    // The switch: a pointer move between two ticks.
                    let old = lp.controller_mut().install_ik(c);
                    lp.controller_mut().select(wanted);
                    lp.switched_prepared();
                    announce = true;
                    drop(old);
                    log::info!("controller switched to ik");
                }
                Event::Planned(_) => {} // another controller was asked for since
                Event::Input(i) => match dispatch.handle(&mut lp, i) {
                    Handled::Held if !holding => {
                        holding = true;
                        announce = true;
                    }
                    Handled::Commanded if holding => {
                        holding = false;
                        announce = true;
                    }
                    _ => {}
                },
                Event::Swap(Ok((id, req))) => {
                    // Answered when the worker is done (Event::Prepared), or
                    // now if it cannot take the request.
                    if let Err((_, e)) = worker.request(Tag::Service(id), req.path) {
                        let resp = SwapPolicyResponse {
                            success: false,
                            message: format!("refused; the running policy continues: {e}"),
                            content_hash: String::new(),
                        };
                        if let Err(e) = ftc_nodes::send_response(&swap, id, resp) {
                            log::warn!("could not answer swap_policy: {e}");
                        }
                    }
                }
                Event::Swap(Err(e)) => log::warn!("could not read a swap_policy request: {e}"),
                Event::Tick => {}
            }

            if announce {
                let m = active_msg.get_mut();
                m.since = wall_now();
                m.controller.clear();
                m.controller.push_str(if holding {
                    "hold"
                } else {
                    lp.controller().active().name()
                });
                if let Err(e) = active_pub.publish(&active_msg) {
                    log::warn!("{e}");
                }
            }
            let due = last_diag_at.is_none_or(|t| t.elapsed() >= diag_period);
            if due || announce {
                diag.update(
                    &lp,
                    &dispatch,
                    active_msg.get(),
                    (swaps, swaps_refused),
                    &last_refusal,
                );
                if let Err(e) = diag_pub.publish(diag.builder.buffer()) {
                    log::warn!("{e}");
                }
                last_diag_at = Some(Instant::now());
            }
        }
    });

    println!(
        "ppo_policy stopping: {} commands sent ({} dropped), {} holds, {swaps} swaps ({swaps_refused} refused)",
        dispatch.out.sent(),
        dispatch.out.dropped(),
        lp.holds,
    );
    drop((inputs, dispatch, diag_pub, active_pub, swap));
    drop(worker);
    node.shutdown();
    Ok(())
}
