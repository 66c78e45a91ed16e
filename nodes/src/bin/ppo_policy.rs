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
//! and loaded again by the worker. A swap through the service sets
//! `policy_path` to the new file before it answers (one parameter event, no
//! second load), so `ros2 param get` and `active_policy` agree on what runs.
//!
//! ```text
//! ROS_DISTRO=jazzy ROS_DOMAIN_ID=7 target/release/ppo_policy --ros-args -p policy_path:=policies/default.onnx
//! ```

use std::{
    path::PathBuf,
    process::ExitCode,
    sync::{Arc, Mutex, OnceLock},
    time::{Duration, Instant, SystemTime},
};

use anyhow::{bail, Context as _};
use ftc_core::{
    config::TaskConfig,
    controller::{Controller as _, IkBaseline, IkBaselineConfig, IkMode},
};
use ftc_nodes::control::{
    node_main,
    swap::{active_policy_msg, load_policy},
    Active, CommandOutput, ControlLoop, ControllerInputs, Dispatch, Handled, LoopStatus, Prepared,
    SwapWorker, Switchable, CONTROLLER_CHOICES, JOINTS,
};
use ftc_nodes::task::{load_task, task_file_from_overrides, task_param};
use ftc_ros::{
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

/// The file this node has just swapped in through `swap_policy` and is
/// writing to its own `policy_path`: the validator accepts it without a
/// second load (it was loaded and checked a moment ago).
static SWAPPED_IN: Mutex<Option<String>> = Mutex::new(None);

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
    if SWAPPED_IN
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .as_deref()
        == Some(path.as_str())
    {
        return Ok(());
    }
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
        task_param(),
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

/// What `/ppo_policy` does between two events, apart from DDS: the control
/// loop over the switchable controller, the policy loader, the `ik` plans
/// made off the control thread, and the `active_policy` message. Each
/// handler says whether what runs changed (worth announcing at once).
struct PolicyNode {
    lp: ControlLoop<Switchable>,
    worker: SwapWorker<Tag>,
    active_msg: SharedBuffer<ActivePolicy>,
    task: Arc<TaskConfig>,
    ik: IkBaselineConfig,
    /// The `ik` mode's plans, made on a thread of their own.
    planned_tx: smol::channel::Sender<Box<IkBaseline>>,
    /// The controller asked for last (a planned `ik` arrives later).
    wanted: Active,
    /// The last inputs were not finite: hold targets go out.
    holding: bool,
    swaps: u64,
    swaps_refused: u64,
    last_refusal: String,
    /// A `policy_path` this node set itself after a `swap_policy` swap: its
    /// change event is not a request to load the file again.
    own_policy_path: Option<String>,
}

impl PolicyNode {
    /// The node running `first` (the policy is `policy`, checked against
    /// `task` of version `task_version`).
    fn new(
        policy: Box<ftc_policy::PolicyController>,
        first: Active,
        task: Arc<TaskConfig>,
        task_version: String,
        planned_tx: smol::channel::Sender<Box<IkBaseline>>,
    ) -> anyhow::Result<Self> {
        let active_msg = SharedBuffer::new(active_policy_msg(&policy));
        let ik = IkBaselineConfig::shipped().context("loading the IK settings")?;
        let mut controller = Switchable::new(policy, &task, &ik)?;
        controller.select(first);
        let worker = SwapWorker::<Tag>::spawn(Arc::clone(&task), task_version)
            .context("starting the policy loader thread")?;
        let mut node = Self {
            lp: ControlLoop::new(controller, false),
            worker,
            active_msg,
            task,
            ik,
            planned_tx,
            wanted: first,
            holding: false,
            swaps: 0,
            swaps_refused: 0,
            last_refusal: String::new(),
            own_policy_path: None,
        };
        node.stamp_active();
        Ok(node)
    }

    /// Stamps `active_policy` with now and what runs (`hold`, or the
    /// controller's name).
    fn stamp_active(&mut self) {
        let m = self.active_msg.get_mut();
        m.since = wall_now();
        m.controller.clear();
        m.controller.push_str(if self.holding {
            "hold"
        } else {
            self.lp.controller().active().name()
        });
    }

    /// An accepted parameter change.
    fn on_parameter(&mut self, name: &str, value: ParameterValue) -> bool {
        match (name, value) {
            (CONTROLLER, ParameterValue::String(s)) => {
                let Some(a) = Active::parse(&s) else {
                    return false;
                };
                self.wanted = a;
                match (a, self.lp.last_position()) {
                    (Active::Ik(IkMode::Planned), Some(q))
                        if self.lp.controller().active() != a =>
                    {
                        // Plan from the pose measured now, on a thread.
                        let (q, tx) = (*q, self.planned_tx.clone());
                        let (task, ik) = (Arc::clone(&self.task), self.ik.clone());
                        std::thread::spawn(move || {
                            match IkBaseline::new(IkMode::Planned, ik, task) {
                                Ok(mut c) => {
                                    c.reset(&q);
                                    let _ = tx.send_blocking(Box::new(c));
                                }
                                Err(e) => log::error!("the ik mode cannot start: {e}"),
                            }
                        });
                        false
                    }
                    _ => {
                        let switched = self.lp.controller_mut().select(a);
                        if switched {
                            self.lp.switched();
                            log::info!("controller switched to {s}");
                        }
                        switched
                    }
                }
            }
            (POLICY_PATH, ParameterValue::String(path)) => {
                if self.own_policy_path.as_deref() == Some(path.as_str()) {
                    self.own_policy_path = None;
                    return false; // the node's own record of a swap already done
                }
                if let Err((_, e)) = self.worker.request(Tag::Parameter, path) {
                    log::error!("policy_path not loaded: {e}");
                }
                false
            }
            (DIAGNOSTICS_PERIOD_S, _) => false,
            (n, v) => {
                log::debug!("parameter {n} = {v:?}");
                false
            }
        }
    }

    /// The loader finished a request: the swap (a pointer move between two
    /// ticks), or its refusal. Returns whether what runs changed, and the
    /// service answer to send, if a service call asked.
    fn on_prepared(
        &mut self,
        p: Prepared<Tag>,
    ) -> (bool, Option<(RmwRequestId, SwapPolicyResponse)>) {
        let response = p.response;
        let swapped = match (p.controller, p.active) {
            (Some(new), Some(msg)) => {
                let old = self.lp.controller_mut().replace_policy(new);
                self.worker.retire(old);
                *self.active_msg.get_mut() = msg;
                self.stamp_active();
                self.swaps += 1;
                log::info!("{}", response.message);
                true
            }
            _ => {
                self.swaps_refused += 1;
                log::warn!("{}", response.message);
                self.last_refusal.clear();
                self.last_refusal.push_str(&response.message);
                false
            }
        };
        let answer = match p.tag {
            Tag::Service(id) => Some((id, response)),
            Tag::Parameter => None,
        };
        (swapped, answer)
    }

    /// After a `swap_policy` swap, `policy_path` says what runs, as after a
    /// parameter swap (`ros2 param get` and `/parameter_events` see it);
    /// `current` is the parameter's value now. Returns whether it changed.
    fn record_swapped_path(&mut self, node: &ros2_client::Node, current: Option<&str>) -> bool {
        let path = self.active_msg.get().path.clone();
        if current == Some(path.as_str()) {
            return false;
        }
        *SWAPPED_IN.lock().unwrap_or_else(|e| e.into_inner()) = Some(path.clone());
        self.own_policy_path = Some(path.clone());
        let set = node.set_parameter(POLICY_PATH, ParameterValue::String(path));
        *SWAPPED_IN.lock().unwrap_or_else(|e| e.into_inner()) = None;
        match set {
            Ok(()) => true,
            Err(e) => {
                self.own_policy_path = None;
                log::warn!("policy_path not updated after the swap: {e}");
                false
            }
        }
    }

    /// A planned `ik` controller is ready: switched in if still wanted.
    fn on_planned(&mut self, c: Box<IkBaseline>) -> bool {
        if self.wanted != Active::Ik(IkMode::Planned) {
            return false; // another controller was asked for since
        }
        let old = self.lp.controller_mut().install_ik(c);
        self.lp.controller_mut().select(self.wanted);
        self.lp.switched_prepared();
        drop(old);
        log::info!("controller switched to ik");
        true
    }

    /// What the dispatcher did with an input: a hold starting or ending
    /// changes what runs.
    fn on_handled(&mut self, handled: Handled) -> bool {
        match handled {
            Handled::Held if !self.holding => {
                self.holding = true;
                true
            }
            Handled::Commanded if self.holding => {
                self.holding = false;
                true
            }
            _ => false,
        }
    }

    /// A `swap_policy` call: handed to the loader (answered when it is
    /// done), or the refusal to send now if it cannot take the request.
    fn on_swap_request(&mut self, id: RmwRequestId, path: String) -> Option<SwapPolicyResponse> {
        self.worker
            .request(Tag::Service(id), path)
            .err()
            .map(|(_, e)| SwapPolicyResponse {
                success: false,
                message: format!("refused; the running policy continues: {e}"),
                content_hash: String::new(),
            })
    }
}

fn run(table: ParamTable, ros_args: RosArgs) -> anyhow::Result<()> {
    // The task file and version the policies are checked against, read
    // before the table is installed: its checks of `policy_path` need them.
    let task_file = task_file_from_overrides(&ros_args.parameters);
    let task = load_task(&task_file)?;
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
    let (planned_tx, planned_rx) = smol::channel::bounded::<Box<IkBaseline>>(1);
    let mut pn = PolicyNode::new(Box::new(policy), first, task, task_version, planned_tx)?;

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

    if let Err(e) = active_pub.publish(&pn.active_msg) {
        log::warn!("{e}");
    }
    println!(
        "ppo_policy ready: {} on domain {}, {} running policy {} ({})",
        node.fully_qualified_name(),
        node.domain_id(),
        first.name(),
        pn.active_msg.get().path,
        pn.active_msg.get().content_hash
    );

    let mut diag = Diagnostics::new(endpoints::NODE);
    let mut last_diag_at: Option<Instant> = None;
    let mut tick = smol::Timer::interval(Duration::from_millis(100));
    let answer = |id, resp| {
        if let Err(e) = ftc_ros::send_response(&swap, id, resp) {
            log::warn!("could not answer swap_policy: {e}");
        }
    };

    smol::block_on(async {
        while !shutdown.requested() {
            // Parameters, between two ticks.
            let mut announce = false;
            for (name, value) in params.take_changes() {
                announce |= pn.on_parameter(&name, value);
            }

            let prepared = async { Event::Prepared(pn.worker.next().await) };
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
                    let (swapped, reply) = pn.on_prepared(p);
                    announce |= swapped;
                    if let Some((id, resp)) = reply {
                        if swapped {
                            let current = params.string(POLICY_PATH);
                            pn.record_swapped_path(node.node(), current.as_deref());
                        }
                        answer(id, resp);
                    }
                }
                Event::Planned(c) => announce |= pn.on_planned(c),
                Event::Input(i) => {
                    let handled = dispatch.handle(&mut pn.lp, i);
                    announce |= pn.on_handled(handled);
                }
                Event::Swap(Ok((id, req))) => {
                    if let Some(refusal) = pn.on_swap_request(id, req.path) {
                        answer(id, refusal);
                    }
                }
                Event::Swap(Err(e)) => log::warn!("could not read a swap_policy request: {e}"),
                Event::Tick => {}
            }

            if announce {
                pn.stamp_active();
                if let Err(e) = active_pub.publish(&pn.active_msg) {
                    log::warn!("{e}");
                }
            }
            let due = last_diag_at.is_none_or(|t| t.elapsed() >= diag_period);
            if due || announce {
                diag.update(
                    &pn.lp,
                    &dispatch,
                    pn.active_msg.get(),
                    (pn.swaps, pn.swaps_refused),
                    &pn.last_refusal,
                );
                if let Err(e) = diag_pub.publish(diag.builder.buffer()) {
                    log::warn!("{e}");
                }
                last_diag_at = Some(Instant::now());
            }
        }
    });

    println!(
        "ppo_policy stopping: {} commands sent ({} dropped), {} holds, {} swaps ({} refused)",
        dispatch.out.sent(),
        dispatch.out.dropped(),
        pn.lp.holds,
        pn.swaps,
        pn.swaps_refused,
    );
    drop((inputs, dispatch, diag_pub, active_pub, swap));
    drop(pn);
    node.shutdown();
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn node() -> PolicyNode {
        let task_file = ftc_core::assets::asset("task.yaml");
        let task = load_task(&task_file).unwrap();
        let version = ftc_policy::task_version_of_file(&task_file).unwrap();
        let policy = load_policy(&default_policy(), &task, &version).unwrap();
        let (tx, _rx) = smol::channel::bounded(1);
        PolicyNode::new(Box::new(policy), Active::Policy, task, version, tx).unwrap()
    }

    #[test]
    fn a_controller_parameter_switches_and_announces_once() {
        let mut pn = node();
        assert_eq!(pn.active_msg.get().controller, "policy");
        let closed_loop = ParameterValue::String("ik-closed-loop".into());
        assert!(pn.on_parameter(CONTROLLER, closed_loop.clone()));
        assert_eq!(pn.lp.controller().active(), Active::Ik(IkMode::ClosedLoop));
        assert!(
            !pn.on_parameter(CONTROLLER, closed_loop),
            "no change, no announcement"
        );
        assert!(pn.on_parameter(CONTROLLER, ParameterValue::String("policy".into())));
        pn.stamp_active();
        assert_eq!(pn.active_msg.get().controller, "policy");
    }

    #[test]
    fn a_refused_policy_file_is_counted_and_the_policy_runs_on() {
        let mut pn = node();
        let before = pn.active_msg.get().content_hash.clone();
        assert!(!pn.on_parameter(POLICY_PATH, ParameterValue::String("/no/such.onnx".into())));
        let prepared = smol::block_on(pn.worker.next());
        let (swapped, answer) = pn.on_prepared(prepared);
        assert!(
            !swapped && answer.is_none(),
            "a parameter change gets no service answer"
        );
        assert_eq!((pn.swaps, pn.swaps_refused), (0, 1));
        assert!(
            pn.last_refusal.contains("/no/such.onnx"),
            "{}",
            pn.last_refusal
        );
        assert_eq!(pn.active_msg.get().content_hash, before);
    }

    #[test]
    fn a_hold_shows_as_hold_until_commands_resume() {
        let mut pn = node();
        assert!(pn.on_handled(Handled::Held));
        assert!(!pn.on_handled(Handled::Held));
        pn.stamp_active();
        assert_eq!(pn.active_msg.get().controller, "hold");
        assert!(pn.on_handled(Handled::Commanded));
        pn.stamp_active();
        assert_eq!(pn.active_msg.get().controller, "policy");
    }
}
