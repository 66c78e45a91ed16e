//! `/ik_baseline`: the Jacobian pseudo-inverse IK baseline
//! (`ftc_core::controller::IkBaseline`) as a ROS 2 node.
//!
//! - subscribes `/joint_states` (the 9 Panda joints), `/panda_sim/drawer_state`
//!   and `/panda_sim/episode_status`;
//! - in mode `ik-fault-aware-oracle` (an analysis yardstick, not a
//!   controller a robot would have) it also takes which joint drivers have
//!   an active fault, from the `faults` of the episode status of the same
//!   step: exactly what the in-process oracle gets, so lockstep reproduces
//!   it. (The simulator's `/diagnostics` carry the same verdicts but come
//!   after the step's joint state and at most every 100 ms, so an oracle
//!   reading them lags and is not reproducible.) No other mode reads the
//!   faults;
//! - on every `/joint_states` it builds the controller's input from that
//!   measurement, the episode status of the same step (matched by stamp:
//!   step and time of the episode) and the drawer state, and publishes the 9
//!   position targets on `/panda_sim/commands`;
//! - resets its controller on the first message and whenever the episode
//!   counter changes;
//! - publishes `/diagnostics`: its mode, counters and, in the fault-aware
//!   modes, the joints it has declared failed.
//!
//! Parameters: `mode` (`ik` | `ik-closed-loop` | `ik-fault-aware` |
//! `ik-fault-aware-oracle`, read-only: `-p mode:=...` at start),
//! `diagnostics_period_s`.
//!
//! The control path does not allocate once warm: the incoming messages are
//! decoded into fixed-size mirrors (names checked, not stored; the episode
//! status's strings skipped, its faults reduced to one flag per arm joint),
//! the command is a fixed array published by handle, and the diagnostics
//! are rewritten in place. What remains is inside RustDDS (the
//! received and serialized sample buffers).
//!
//! ```text
//! ROS_DISTRO=jazzy ROS_DOMAIN_ID=7 target/release/ik_baseline --ros-args -p mode:=ik-fault-aware
//! ```

use std::{
    fmt,
    marker::PhantomData,
    pin::pin,
    process::ExitCode,
    sync::Arc,
    time::{Duration, Instant},
};

use anyhow::{bail, Context as _};
use ftc_core::{
    config::TaskConfig,
    controller::{Controller, ControllerInput, IkBaseline, IkBaselineConfig, IkMode},
    physics::NUM_JOINTS,
};
use ftc_nodes::{
    diagnostics::{KeyId, StatusId},
    msgs::{builtin_interfaces::Time, diagnostic_msgs::DiagnosticArray},
    names, qos,
    ros2_client::{MessageTypeName, Name, NodeOptions, QosProfile, Subscription},
    sim::{InlineValues, JointCommand},
    DiagnosticsBuilder, Level, ParamSpec, ParamTable, RosArgs, RosNode, SharedBuffer, ShutdownFlag,
};
use serde::{
    de::{DeserializeSeed, SeqAccess, Visitor},
    Deserialize, Deserializer,
};
use smol::{future::FutureExt as _, stream::StreamExt as _};

/// The arm's joints, in `/joint_states` and command order.
const JOINTS: [&str; NUM_JOINTS] = [
    "panda_joint1",
    "panda_joint2",
    "panda_joint3",
    "panda_joint4",
    "panda_joint5",
    "panda_joint6",
    "panda_joint7",
    "panda_finger_joint1",
    "panda_finger_joint2",
];
/// The drawer's joint on `/panda_sim/drawer_state`.
const DRAWER_JOINT: [&str; 1] = ["drawer_top_joint"];
/// A joint state whose episode status has not come yet waits this long for it.
const STATUS_WAIT: Duration = Duration::from_millis(20);
/// A repeated joint state (same stamp) is answered again with the same
/// command only after this long: the simulator waits for a lost command.
const RESEND_AFTER: Duration = Duration::from_millis(100);
/// Episode statuses and drawer states remembered for matching by stamp.
const HISTORY: usize = 16;

fn parameters() -> ParamTable {
    ParamTable::new(vec![
        ParamSpec::string("mode", "ik")
            .one_of(&["ik", "ik-closed-loop", "ik-fault-aware", "ik-fault-aware-oracle"])
            .read_only()
            .describe("which IK controller: the paper's open-loop plan (ik), resolved-rate closed loop, fault-aware (detects a failed joint itself), or fault-aware told the faults by the simulator (oracle: the fault flags of each step's episode status; analysis only)"),
        ParamSpec::double("diagnostics_period_s", 0.5)
            .range(0.01, 60.0)
            .describe("period of the /diagnostics status, in s (wall clock); a change of the declared failed joints is published at once"),
    ])
    .expect("the ik_baseline parameter table is valid")
}

// ---------------------------------------------------------------------------------------------
// Wire mirrors: the fields the controller needs, decoded without allocating.

/// A list of expected joint names.
trait JointSet: 'static {
    const NAMES: &'static [&'static str];
}

/// The 9 Panda joints.
struct Arm;
impl JointSet for Arm {
    const NAMES: &'static [&'static str] = &JOINTS;
}

/// The drawer's joint.
struct Drawer;
impl JointSet for Drawer {
    const NAMES: &'static [&'static str] = &DRAWER_JOINT;
}

/// A string field, checked for being a string and dropped.
struct Skip;

impl<'de> Deserialize<'de> for Skip {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = Skip;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a string")
            }
            fn visit_str<E>(self, _: &str) -> Result<Skip, E> {
                Ok(Skip)
            }
        }
        d.deserialize_str(V)
    }
}

/// `std_msgs/Header` with the frame id skipped.
#[derive(Deserialize)]
struct HeaderIn {
    stamp: Time,
    #[allow(dead_code)] // read to advance over it
    frame_id: Skip,
}

/// `name` of a `JointState`: whether it is exactly `S::NAMES`, in order.
struct NamesIn<S> {
    matches: bool,
    _set: PhantomData<S>,
}

impl<'de, S: JointSet> Deserialize<'de> for NamesIn<S> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Expect(Option<&'static str>);
        impl<'de> DeserializeSeed<'de> for Expect {
            type Value = bool;
            fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<bool, D::Error> {
                d.deserialize_str(self)
            }
        }
        impl Visitor<'_> for Expect {
            type Value = bool;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a joint name")
            }
            fn visit_str<E>(self, s: &str) -> Result<bool, E> {
                Ok(self.0 == Some(s))
            }
        }
        struct V<S>(PhantomData<S>);
        impl<'de, S: JointSet> Visitor<'de> for V<S> {
            type Value = NamesIn<S>;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a sequence of joint names")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<NamesIn<S>, A::Error> {
                let mut i = 0;
                let mut matches = true;
                while let Some(ok) = seq.next_element_seed(Expect(S::NAMES.get(i).copied()))? {
                    matches &= ok;
                    i += 1;
                }
                Ok(NamesIn {
                    matches: matches && i == S::NAMES.len(),
                    _set: PhantomData,
                })
            }
        }
        d.deserialize_seq(V(PhantomData))
    }
}

/// `sensor_msgs/JointState` of a known joint set.
#[derive(Deserialize)]
#[serde(bound = "")]
struct JointStateIn<S: JointSet> {
    header: HeaderIn,
    name: NamesIn<S>,
    position: InlineValues,
    velocity: InlineValues,
    #[allow(dead_code)] // read to advance over it
    effort: InlineValues,
}

/// Why a joint state is refused where it enters.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
enum StateError {
    #[error("joint names are not {expected:?} in this order")]
    Names { expected: &'static [&'static str] },
    #[error("{field} has {got} values for {want} joints")]
    Length {
        field: &'static str,
        got: usize,
        want: usize,
    },
    #[error("{field}[{index}] is not finite ({value})")]
    NonFinite {
        field: &'static str,
        index: usize,
        value: f64,
    },
}

impl<S: JointSet> JointStateIn<S> {
    /// Positions and velocities, checked: names, lengths, finiteness.
    fn checked<const N: usize>(&self) -> Result<([f64; N], [f64; N]), StateError> {
        debug_assert_eq!(N, S::NAMES.len());
        if !self.name.matches {
            return Err(StateError::Names { expected: S::NAMES });
        }
        let take = |field: &'static str, v: &InlineValues| -> Result<[f64; N], StateError> {
            if v.len() != N {
                return Err(StateError::Length {
                    field,
                    got: v.len(),
                    want: N,
                });
            }
            let mut out = [0.0; N];
            out.copy_from_slice(v.stored());
            if let Some((index, &value)) = out.iter().enumerate().find(|(_, x)| !x.is_finite()) {
                return Err(StateError::NonFinite {
                    field,
                    index,
                    value,
                });
            }
            Ok(out)
        };
        Ok((
            take("position", &self.position)?,
            take("velocity", &self.velocity)?,
        ))
    }
}

/// A joint name: its index among the 7 arm joints, if it is one.
struct ArmJointIndex(Option<usize>);

impl<'de> Deserialize<'de> for ArmJointIndex {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = ArmJointIndex;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a joint name")
            }
            fn visit_str<E>(self, s: &str) -> Result<ArmJointIndex, E> {
                Ok(ArmJointIndex(JOINTS[..7].iter().position(|j| *j == s)))
            }
        }
        d.deserialize_str(V)
    }
}

/// `ftc_interfaces/FaultStatus`: which joint, and whether the fault acts now.
#[derive(Deserialize)]
#[allow(dead_code)] // read to advance over them
struct FaultIn {
    joint: ArmJointIndex,
    model: Skip,
    value: f64,
    schedule: Skip,
    start_step: u32,
    end_step: u32,
    active: bool,
}

/// The `faults` of an episode status, as one flag per arm joint: whether a
/// fault acts on it at this step (the drivers' health, as the in-process
/// oracle sees it).
struct FaultsIn([bool; 7]);

impl<'de> Deserialize<'de> for FaultsIn {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = FaultsIn;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a sequence of FaultStatus")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<FaultsIn, A::Error> {
                let mut active = [false; 7];
                while let Some(f) = seq.next_element::<FaultIn>()? {
                    if let Some(i) = f.joint.0 {
                        active[i] |= f.active;
                    }
                }
                Ok(FaultsIn(active))
            }
        }
        d.deserialize_seq(V)
    }
}

/// `ftc_interfaces/EpisodeStatus`: the episode's counter, step and time.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct StatusSample {
    stamp: Time,
    episode: u32,
    step: u32,
    time_s: f64,
    /// Arm joints with an active fault (for the oracle only).
    faults_active: [bool; 7],
}

/// Wire layout of `ftc_interfaces/EpisodeStatus` (fields in `.msg` order).
#[derive(Deserialize)]
#[allow(dead_code)] // read to advance over them
struct StatusIn {
    header: HeaderIn,
    episode: u32,
    step: u32,
    time_s: f64,
    drawer_opening_m: f64,
    drawer_velocity_mps: f64,
    success: bool,
    completion_time_s: f64,
    scenario: Skip,
    seed: u64,
    stepping_mode: Skip,
    held_by_watchdog: bool,
    faults: FaultsIn,
}

impl StatusIn {
    fn sample(&self) -> StatusSample {
        StatusSample {
            stamp: self.header.stamp,
            episode: self.episode,
            step: self.step,
            time_s: self.time_s,
            faults_active: self.faults.0,
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The control logic, without DDS.

/// One measurement of the arm.
#[derive(Clone, Copy, Debug, PartialEq)]
struct ArmSample {
    stamp: Time,
    position: [f64; NUM_JOINTS],
    velocity: [f64; NUM_JOINTS],
}

/// The drawer's joint at one stamp.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct DrawerSample {
    stamp: Time,
    position: f64,
    velocity: f64,
}

/// The last few samples, looked up by stamp.
#[derive(Clone, Copy, Debug)]
struct History<T: Copy> {
    items: [Option<T>; HISTORY],
    next: usize,
}

impl<T: Copy> History<T> {
    fn new() -> Self {
        Self {
            items: [None; HISTORY],
            next: 0,
        }
    }

    fn push(&mut self, item: T) {
        self.items[self.next] = Some(item);
        self.next = (self.next + 1) % HISTORY;
    }

    fn latest(&self) -> Option<&T> {
        self.items[(self.next + HISTORY - 1) % HISTORY].as_ref()
    }

    fn find(&self, pred: impl Fn(&T) -> bool) -> Option<&T> {
        self.items.iter().flatten().find(|x| pred(x))
    }
}

/// What to do with a joint state.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Decision {
    /// Publish these targets.
    Command([f64; NUM_JOINTS]),
    /// The same stamp as the last one answered: the previous command may
    /// be sent again.
    Repeat,
    /// Its episode status has not arrived (yet).
    NoStatus,
}

/// The controller between the messages and the command.
struct ControlLoop {
    controller: IkBaseline,
    oracle: bool,
    statuses: History<StatusSample>,
    drawers: History<DrawerSample>,
    /// Joints with an active fault at the last step (oracle only).
    oracle_faults: [bool; 7],
    episode: Option<u32>,
    step: u32,
    last_stamp: Option<Time>,
    last_out: [f64; NUM_JOINTS],
    /// Commands computed.
    commands: u64,
    /// Joint states answered without their own episode status.
    unmatched: u64,
    /// Controller resets.
    resets: u64,
}

impl ControlLoop {
    fn new(controller: IkBaseline) -> Self {
        Self {
            oracle: controller.mode() == IkMode::FaultAwareOracle,
            controller,
            statuses: History::new(),
            drawers: History::new(),
            oracle_faults: [false; 7],
            episode: None,
            step: 0,
            last_stamp: None,
            last_out: [0.0; NUM_JOINTS],
            commands: 0,
            unmatched: 0,
            resets: 0,
        }
    }

    fn on_status(&mut self, s: StatusSample) {
        self.statuses.push(s);
    }

    fn on_drawer(&mut self, d: DrawerSample) {
        self.drawers.push(d);
    }

    /// The targets for measurement `arm`. With `allow_unmatched`, a missing
    /// episode status of the same stamp is replaced by the latest one.
    fn on_joint_state(&mut self, arm: &ArmSample, allow_unmatched: bool) -> Decision {
        if self.last_stamp == Some(arm.stamp) {
            return Decision::Repeat;
        }
        let status = match self.statuses.find(|s| s.stamp == arm.stamp) {
            Some(s) => *s,
            None if allow_unmatched => match self.statuses.latest() {
                Some(s) => {
                    self.unmatched += 1;
                    *s
                }
                None => return Decision::NoStatus,
            },
            None => return Decision::NoStatus,
        };
        let drawer = self
            .drawers
            .find(|d| d.stamp == arm.stamp)
            .or(self.drawers.latest())
            .copied()
            .unwrap_or_default();
        if self.oracle {
            self.oracle_faults = status.faults_active;
        }
        if self.episode != Some(status.episode) {
            self.controller.reset(&arm.position);
            self.episode = Some(status.episode);
            self.resets += 1;
        }
        let input = ControllerInput {
            step: status.step,
            time_s: status.time_s,
            position: &arm.position,
            velocity: &arm.velocity,
            drawer_position: drawer.position,
            drawer_velocity: drawer.velocity,
            oracle_faults: self.oracle.then_some(&self.oracle_faults),
        };
        self.controller.update(&input, &mut self.last_out);
        self.step = status.step;
        self.last_stamp = Some(arm.stamp);
        self.commands += 1;
        Decision::Command(self.last_out)
    }

    /// The joints the controller treats as failed: the detector's verdicts
    /// (`ik-fault-aware`) or the simulator's (oracle); `None` for the modes
    /// that assume a healthy arm.
    fn failed(&self) -> Option<&[bool; 7]> {
        match self.controller.mode() {
            IkMode::FaultAware => Some(self.controller.detector().failed()),
            IkMode::FaultAwareOracle => Some(&self.oracle_faults),
            IkMode::Planned | IkMode::ClosedLoop => None,
        }
    }
}

/// `panda_joint3, panda_joint5` or `none`.
struct JointList<'a>(&'a [bool; 7]);

impl fmt::Display for JointList<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut first = true;
        for (i, _) in self.0.iter().enumerate().filter(|(_, x)| **x) {
            if !first {
                f.write_str(", ")?;
            }
            f.write_str(JOINTS[i])?;
            first = false;
        }
        if first {
            f.write_str("none")?;
        }
        Ok(())
    }
}

/// `panda_joint3@12`, the steps the detector declared each joint failed at.
struct DetectedAt<'a>(&'a IkBaseline);

impl fmt::Display for DetectedAt<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let d = self.0.detector();
        let mut first = true;
        for (i, joint) in JOINTS[..7].iter().enumerate() {
            if let Some(step) = d.detected_at_step(i) {
                if !first {
                    f.write_str(", ")?;
                }
                write!(f, "{joint}@{step}")?;
                first = false;
            }
        }
        if first {
            f.write_str("-")?;
        }
        Ok(())
    }
}

/// The node's `/diagnostics`.
struct Diagnostics {
    builder: DiagnosticsBuilder,
    controller: StatusId,
    controller_keys: [KeyId; 7],
    detector: Option<(StatusId, [KeyId; 2])>,
    shown_failed: [bool; 7],
}

const CONTROLLER_KEYS: [&str; 7] = [
    "mode",
    "episode",
    "step",
    "commands_sent",
    "commands_dropped",
    "refused_inputs",
    "unmatched_status",
];
const DETECTOR_KEYS: [&str; 2] = ["failed_joints", "detected_at_step"];

impl Diagnostics {
    fn new(node: &str, mode: IkMode) -> Self {
        let mut builder = DiagnosticsBuilder::new();
        let key = |b: &DiagnosticsBuilder, id, k| b.key(id, k).expect("declared");
        let controller = builder.add_status(&format!("{node}: controller"), node, &CONTROLLER_KEYS);
        let controller_keys = CONTROLLER_KEYS.map(|k| key(&builder, controller, k));
        let detector = matches!(mode, IkMode::FaultAware | IkMode::FaultAwareOracle).then(|| {
            let id = builder.add_status(&format!("{node}: fault detector"), node, &DETECTOR_KEYS);
            (id, DETECTOR_KEYS.map(|k| key(&builder, id, k)))
        });
        Self {
            builder,
            controller,
            controller_keys,
            detector,
            shown_failed: [false; 7],
        }
    }

    /// Whether the failed joints changed since the last [`update`](Self::update).
    fn failed_changed(&self, lp: &ControlLoop) -> bool {
        lp.failed().is_some_and(|f| *f != self.shown_failed)
    }

    fn update(&mut self, lp: &ControlLoop, stamp: Time, sent: u64, dropped: u64, refused: u64) {
        let b = &mut self.builder;
        b.stamp(stamp);
        let mode = lp.controller.mode();
        let (id, k) = (self.controller, &self.controller_keys);
        match lp.episode {
            None => b.set(
                id,
                Level::Warn,
                format_args!(
                    "{}: waiting for /joint_states and the episode status",
                    mode.name()
                ),
            ),
            Some(_) if refused > 0 || dropped > 0 => b.set(
                id,
                Level::Warn,
                format_args!(
                    "{}: running; {refused} input(s) refused, {dropped} command(s) dropped",
                    mode.name()
                ),
            ),
            Some(_) => b.set(id, Level::Ok, format_args!("{}: running", mode.name())),
        }
        b.set_value(id, k[0], mode.name());
        match lp.episode {
            Some(e) => b.set_value(id, k[1], e),
            None => b.set_value(id, k[1], "-"),
        }
        b.set_value(id, k[2], lp.step);
        b.set_value(id, k[3], sent);
        b.set_value(id, k[4], dropped);
        b.set_value(id, k[5], refused);
        b.set_value(id, k[6], lp.unmatched);
        if let (Some((id, k)), Some(failed)) = (self.detector, lp.failed()) {
            let source = if mode == IkMode::FaultAwareOracle {
                "oracle: the simulator's fault state"
            } else {
                "detected"
            };
            if failed.iter().any(|x| *x) {
                b.set(
                    id,
                    Level::Warn,
                    format_args!("failed joints ({source}): {}", JointList(failed)),
                );
            } else {
                b.set(
                    id,
                    Level::Ok,
                    format_args!("no joint declared failed ({source})"),
                );
            }
            b.set_value(id, k[0], JointList(failed));
            if mode == IkMode::FaultAware {
                b.set_value(id, k[1], DetectedAt(&lp.controller));
            } else {
                b.set_value(id, k[1], "-");
            }
            self.shown_failed = *failed;
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The node.

/// A subscription to `topic` decoded as `M` (a mirror of the ROS type
/// `package/name`), with `qos`.
fn subscribe<M: 'static>(
    node: &mut RosNode,
    topic: &str,
    type_name: (&str, &str),
    qos: &QosProfile,
) -> anyhow::Result<Subscription<M>> {
    let full = node.resolve(topic)?;
    let name = Name::parse(&full).map_err(|e| anyhow::anyhow!("topic {full}: {e:?}"))?;
    let node = node.node_mut();
    let t = node
        .create_topic(&name, MessageTypeName::new(type_name.0, type_name.1), qos)
        .with_context(|| format!("topic {full}"))?;
    node.create_subscription::<M>(&t, Some(qos.clone()))
        .with_context(|| format!("subscription to {full}"))
}

enum Event {
    Status(StatusSample),
    Drawer(DrawerSample),
    Arm(ArmSample),
    Refused(String),
    StatusWaitOver,
    Tick,
}

fn main() -> ExitCode {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("ik_baseline: error: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn run() -> anyhow::Result<()> {
    let (own_args, ros_args) = RosArgs::from_process()?;
    let table = parameters();
    if own_args.iter().skip(1).any(|a| a == "--help" || a == "-h") {
        println!(
            "ik_baseline: the IK baseline controller node\n\nusage: ik_baseline [--ros-args -p NAME:=VALUE ...]\n\nparameters:\n{}",
            table.help()
        );
        return Ok(());
    }
    if own_args.len() > 1 {
        bail!(
            "unexpected arguments {:?}; use --ros-args -p NAME:=VALUE",
            &own_args[1..]
        );
    }
    let (options, params) = table.install(NodeOptions::new(), &ros_args.parameters)?;
    let mode = IkMode::from_name(&params.string("mode").expect("declared"))?;
    let diag_period =
        Duration::from_secs_f64(params.f64("diagnostics_period_s").expect("declared"));

    let task = Arc::new(TaskConfig::shipped().context("loading the task")?);
    if task.joint_names() != JOINTS {
        bail!(
            "the task's joints {:?} are not the ones this node reads ({JOINTS:?})",
            task.joint_names()
        );
    }
    let controller = IkBaseline::new(
        mode,
        IkBaselineConfig::shipped().context("loading the IK settings")?,
        Arc::clone(&task),
    )
    .context("building the IK controller")?;

    let mut node = RosNode::from_env("/", names::ik_baseline::NODE, &ros_args, options)
        .context("creating the node")?;
    let topic_qos = qos::topic_default();
    let joints = subscribe::<JointStateIn<Arm>>(
        &mut node,
        names::JOINT_STATES,
        ("sensor_msgs", "JointState"),
        &topic_qos,
    )?;
    let drawer = subscribe::<JointStateIn<Drawer>>(
        &mut node,
        names::panda_sim::DRAWER_STATE,
        ("sensor_msgs", "JointState"),
        &topic_qos,
    )?;
    let statuses = subscribe::<StatusIn>(
        &mut node,
        names::panda_sim::EPISODE_STATUS,
        ("ftc_interfaces", "EpisodeStatus"),
        &topic_qos,
    )?;
    let mut commands =
        node.publisher::<JointCommand>(names::panda_sim::COMMANDS, &qos::realtime_topic())?;
    let mut diag_pub = node.publisher::<DiagnosticArray>(names::DIAGNOSTICS, &topic_qos)?;
    node.start_spinner()?;
    let shutdown = ShutdownFlag::install()?;
    println!(
        "ik_baseline ready: {} ({}) on domain {}",
        node.fully_qualified_name(),
        mode.name(),
        node.domain_id()
    );

    let node_name = names::ik_baseline::NODE;
    let mut lp = ControlLoop::new(controller);
    let mut diag = Diagnostics::new(node_name, mode);
    let mut command = SharedBuffer::new(JointCommand::default());
    let mut refused = 0_u64;
    let mut pending: Option<ArmSample> = None;
    let mut last_sent_at: Option<Instant> = None;
    let mut last_diag_at: Option<Instant> = None;
    let mut last_stamp = Time::default();

    let joints_stream = joints.async_stream();
    let drawer_stream = drawer.async_stream();
    let status_stream = statuses.async_stream();
    let mut joints_stream = pin!(joints_stream);
    let mut drawer_stream = pin!(drawer_stream);
    let mut status_stream = pin!(status_stream);
    let mut tick = smol::Timer::interval(Duration::from_millis(100));
    let mut status_wait: Option<smol::Timer> = None;

    smol::block_on(async {
        while !shutdown.requested() {
            // Biased: statuses and drawer states first, so that the
            // episode status of a step is in before its joint state.
            let status_next = async {
                match status_stream.next().await {
                    Some(Ok((s, _))) => Event::Status(s.sample()),
                    Some(Err(e)) => Event::Refused(format!("episode status: {e}")),
                    None => std::future::pending().await,
                }
            };
            let drawer_next = async {
                match drawer_stream.next().await {
                    Some(Ok((d, _))) => match d.checked::<1>() {
                        Ok((q, v)) => Event::Drawer(DrawerSample {
                            stamp: d.header.stamp,
                            position: q[0],
                            velocity: v[0],
                        }),
                        Err(e) => Event::Refused(format!("drawer state: {e}")),
                    },
                    Some(Err(e)) => Event::Refused(format!("drawer state: {e}")),
                    None => std::future::pending().await,
                }
            };
            let joints_next = async {
                match joints_stream.next().await {
                    Some(Ok((js, _))) => match js.checked::<NUM_JOINTS>() {
                        Ok((position, velocity)) => Event::Arm(ArmSample {
                            stamp: js.header.stamp,
                            position,
                            velocity,
                        }),
                        Err(e) => Event::Refused(format!("joint state: {e}")),
                    },
                    Some(Err(e)) => Event::Refused(format!("joint state: {e}")),
                    None => std::future::pending().await,
                }
            };
            let wait_over = async {
                match status_wait.as_mut() {
                    Some(t) => {
                        t.await;
                        Event::StatusWaitOver
                    }
                    None => std::future::pending().await,
                }
            };
            let tick_next = async {
                tick.next().await;
                Event::Tick
            };
            let event = status_next
                .or(drawer_next)
                .or(joints_next)
                .or(wait_over)
                .or(tick_next)
                .await;

            let mut arm = None;
            let mut allow_unmatched = false;
            match event {
                Event::Status(s) => {
                    lp.on_status(s);
                    // A joint state waiting for this status goes now.
                    if pending.is_some_and(|p| p.stamp == s.stamp) {
                        arm = pending.take();
                    }
                }
                Event::Drawer(d) => lp.on_drawer(d),
                Event::Arm(a) => {
                    if let Some(p) = pending.take() {
                        // Superseded before its status came: answer the newer one.
                        log::debug!("joint state at {:?} superseded", p.stamp);
                    }
                    arm = Some(a);
                }
                Event::Refused(reason) => {
                    refused += 1;
                    if refused.is_power_of_two() {
                        log::warn!("refused input #{refused}: {reason}");
                    }
                }
                Event::StatusWaitOver => {
                    arm = pending.take();
                    allow_unmatched = true;
                }
                Event::Tick => {}
            }
            if let Some(a) = arm {
                status_wait = None;
                last_stamp = a.stamp;
                match lp.on_joint_state(&a, allow_unmatched) {
                    Decision::Command(targets) => {
                        *command.get_mut() = JointCommand::from_slice(&targets);
                        if let Err(e) = commands.publish(&command) {
                            log::warn!("{e}");
                        }
                        last_sent_at = Some(Instant::now());
                    }
                    Decision::Repeat => {
                        if last_sent_at.is_some_and(|t| t.elapsed() >= RESEND_AFTER) {
                            if let Err(e) = commands.publish(&command) {
                                log::warn!("{e}");
                            }
                            last_sent_at = Some(Instant::now());
                        }
                    }
                    Decision::NoStatus if !allow_unmatched => {
                        pending = Some(a);
                        status_wait = Some(smol::Timer::after(STATUS_WAIT));
                    }
                    Decision::NoStatus => {
                        log::debug!("joint state without any episode status yet; not answered");
                    }
                }
            }
            let due = last_diag_at.is_none_or(|t| t.elapsed() >= diag_period);
            if due || diag.failed_changed(&lp) {
                diag.update(
                    &lp,
                    last_stamp,
                    commands.sent(),
                    commands.dropped(),
                    refused,
                );
                if let Err(e) = diag_pub.publish(diag.builder.buffer()) {
                    log::warn!("{e}");
                }
                last_diag_at = Some(Instant::now());
            }
        }
    });

    println!(
        "ik_baseline stopping: {} commands sent ({} dropped), {} episodes",
        commands.sent(),
        commands.dropped(),
        lp.resets
    );
    node.shutdown();
    Ok(())
}

#[cfg(test)]
mod tests {
    use ftc_nodes::msgs::{
        diagnostic_msgs::DiagnosticStatus,
        ftc_interfaces::{EpisodeStatus, FaultStatus},
        sensor_msgs::JointState,
    };

    use super::*;

    /// CDR round trip through the codec RustDDS uses.
    fn via_cdr<T: serde::Serialize, U: for<'de> Deserialize<'de>>(msg: &T) -> U {
        let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(msg).unwrap();
        let (value, _) = cdr_encoding::from_bytes::<U, byteorder::LittleEndian>(&bytes).unwrap();
        value
    }

    fn arm_state() -> JointState {
        let mut js = JointState::with_names(&JOINTS);
        js.header.stamp = Time {
            sec: 3,
            nanosec: 500,
        };
        js.header.frame_id = "world".into();
        for i in 0..NUM_JOINTS {
            js.position[i] = 0.1 * i as f64;
            js.velocity[i] = -0.01 * i as f64;
            js.effort[i] = 1.0;
        }
        js
    }

    #[test]
    fn a_standard_joint_state_decodes_into_the_fixed_mirror() {
        let js = arm_state();
        let m: JointStateIn<Arm> = via_cdr(&js);
        assert_eq!(m.header.stamp, js.header.stamp);
        let (q, v) = m.checked::<NUM_JOINTS>().unwrap();
        assert_eq!(q.to_vec(), js.position);
        assert_eq!(v.to_vec(), js.velocity);

        let mut drawer = JointState::with_names(&DRAWER_JOINT);
        drawer.position[0] = 0.2;
        drawer.effort.clear();
        let d: JointStateIn<Drawer> = via_cdr(&drawer);
        assert_eq!(d.checked::<1>().unwrap().0, [0.2]);
    }

    #[test]
    fn joint_states_with_other_names_lengths_or_nan_are_refused() {
        let mut js = arm_state();
        js.name.swap(0, 1);
        let m: JointStateIn<Arm> = via_cdr(&js);
        assert!(matches!(
            m.checked::<NUM_JOINTS>(),
            Err(StateError::Names { .. })
        ));

        let mut js = arm_state();
        js.name.pop();
        js.position.pop();
        let m: JointStateIn<Arm> = via_cdr(&js);
        assert!(m.checked::<NUM_JOINTS>().is_err());

        let mut js = arm_state();
        js.velocity.clear();
        let m: JointStateIn<Arm> = via_cdr(&js);
        let err = m.checked::<NUM_JOINTS>().unwrap_err();
        assert_eq!(
            err,
            StateError::Length {
                field: "velocity",
                got: 0,
                want: 9
            }
        );

        let mut js = arm_state();
        js.position[4] = f64::NAN;
        let m: JointStateIn<Arm> = via_cdr(&js);
        let err = m.checked::<NUM_JOINTS>().unwrap_err().to_string();
        assert!(err.contains("position[4]") && err.contains("NaN"), "{err}");
    }

    #[test]
    fn an_episode_status_decodes_with_its_faults_as_flags() {
        let status = EpisodeStatus {
            header: ftc_nodes::msgs::std_msgs::Header {
                stamp: Time { sec: 7, nanosec: 9 },
                frame_id: String::new(),
            },
            episode: 4,
            step: 123,
            time_s: 2.05,
            drawer_opening_m: 0.1,
            success: true,
            completion_time_s: 2.0,
            scenario: "permanent".into(),
            seed: 42,
            stepping_mode: "lockstep".into(),
            faults: vec![
                FaultStatus {
                    joint: "panda_joint3".into(),
                    model: "stuck_at".into(),
                    schedule: "always".into(),
                    active: true,
                    ..FaultStatus::default()
                },
                FaultStatus {
                    joint: "panda_joint5".into(),
                    model: "limp".into(),
                    schedule: "second_half".into(),
                    active: false,
                    ..FaultStatus::default()
                },
                FaultStatus {
                    joint: "panda_finger_joint1".into(),
                    model: "locked".into(),
                    schedule: "always".into(),
                    active: true,
                    ..FaultStatus::default()
                },
            ],
            ..EpisodeStatus::default()
        };
        let m: StatusIn = via_cdr(&status);
        assert_eq!(
            m.sample(),
            StatusSample {
                stamp: Time { sec: 7, nanosec: 9 },
                episode: 4,
                step: 123,
                time_s: 2.05,
                faults_active: [false, false, true, false, false, false, false],
            }
        );
        assert_eq!(m.seed, 42);
        assert!(m.success && !m.held_by_watchdog);
    }

    fn control_loop(mode: IkMode) -> ControlLoop {
        let task = Arc::new(TaskConfig::shipped().unwrap());
        let c = IkBaseline::new(mode, IkBaselineConfig::shipped().unwrap(), task).unwrap();
        ControlLoop::new(c)
    }

    fn stamp(k: u32) -> Time {
        Time::from_nanos(i64::from(k) * 16_666_667)
    }

    fn arm(k: u32, position: [f64; NUM_JOINTS]) -> ArmSample {
        ArmSample {
            stamp: stamp(k),
            position,
            velocity: [0.0; NUM_JOINTS],
        }
    }

    fn start_pose() -> [f64; NUM_JOINTS] {
        TaskConfig::shipped().unwrap().robot.default_pose
    }

    #[test]
    fn a_joint_state_waits_for_the_status_of_its_own_step() {
        let mut lp = control_loop(IkMode::ClosedLoop);
        let q = start_pose();
        assert_eq!(lp.on_joint_state(&arm(0, q), false), Decision::NoStatus);
        assert_eq!(lp.on_joint_state(&arm(0, q), true), Decision::NoStatus);
        lp.on_status(StatusSample {
            stamp: stamp(0),
            ..StatusSample::default()
        });
        assert!(matches!(
            lp.on_joint_state(&arm(0, q), false),
            Decision::Command(_)
        ));
        assert_eq!(lp.on_joint_state(&arm(0, q), false), Decision::Repeat);
        // A state whose status is late is answered with the latest one only when told.
        assert_eq!(lp.on_joint_state(&arm(1, q), false), Decision::NoStatus);
        assert!(matches!(
            lp.on_joint_state(&arm(1, q), true),
            Decision::Command(_)
        ));
        assert_eq!(lp.unmatched, 1);
    }

    #[test]
    fn the_controller_resets_when_the_episode_changes_and_matches_in_process() {
        // The planned IK is a pure function of the start pose and the step:
        // the loop must give exactly what the controller gives in-process.
        let mut lp = control_loop(IkMode::Planned);
        let mut reference = control_loop(IkMode::Planned).controller;
        let q = start_pose();
        reference.reset(&q);
        let mut want = [0.0; NUM_JOINTS];
        for k in 0..5 {
            lp.on_status(StatusSample {
                stamp: stamp(k),
                step: k,
                time_s: f64::from(k) / 60.0,
                ..StatusSample::default()
            });
            let Decision::Command(got) = lp.on_joint_state(&arm(k, q), false) else {
                panic!("no command at step {k}");
            };
            let input = ControllerInput {
                step: k,
                time_s: f64::from(k) / 60.0,
                position: &q,
                velocity: &[0.0; NUM_JOINTS],
                drawer_position: 0.0,
                drawer_velocity: 0.0,
                oracle_faults: None,
            };
            reference.update(&input, &mut want);
            assert_eq!(got, want, "step {k}");
        }
        assert_eq!(lp.resets, 1);
        // A new episode starts from another pose: the plan is made again.
        let mut q2 = q;
        q2[0] += 0.1;
        lp.on_status(StatusSample {
            stamp: stamp(6),
            episode: 1,
            ..StatusSample::default()
        });
        let Decision::Command(got) = lp.on_joint_state(&arm(6, q2), false) else {
            panic!("no command");
        };
        assert_eq!(lp.resets, 2);
        reference.reset(&q2);
        let input = ControllerInput {
            step: 0,
            time_s: 0.0,
            position: &q2,
            velocity: &[0.0; NUM_JOINTS],
            drawer_position: 0.0,
            drawer_velocity: 0.0,
            oracle_faults: None,
        };
        reference.update(&input, &mut want);
        assert_eq!(got, want);
    }

    #[test]
    fn only_the_oracle_takes_the_fault_flags_of_its_step() {
        let q = start_pose();
        let mut faults = [false; 7];
        faults[2] = true;
        for mode in [
            IkMode::FaultAwareOracle,
            IkMode::FaultAware,
            IkMode::Planned,
        ] {
            let mut lp = control_loop(mode);
            lp.on_status(StatusSample {
                stamp: stamp(0),
                faults_active: faults,
                ..StatusSample::default()
            });
            assert!(matches!(
                lp.on_joint_state(&arm(0, q), false),
                Decision::Command(_)
            ));
            match mode {
                IkMode::FaultAwareOracle => assert_eq!(lp.failed(), Some(&faults)),
                // The detector has not seen the joint lag yet.
                IkMode::FaultAware => assert_eq!(lp.failed(), Some(&[false; 7])),
                _ => assert!(lp.failed().is_none()),
            }
            assert_eq!(
                lp.oracle_faults,
                if lp.oracle { faults } else { [false; 7] }
            );
        }
        assert_eq!(JointList(&faults).to_string(), "panda_joint3");
        assert_eq!(JointList(&[false; 7]).to_string(), "none");
    }

    #[test]
    fn the_diagnostics_name_the_failed_joints() {
        let mut lp = control_loop(IkMode::FaultAwareOracle);
        let mut d = Diagnostics::new("ik_baseline", IkMode::FaultAwareOracle);
        d.update(&lp, Time::default(), 0, 0, 0);
        assert!(!d.failed_changed(&lp));
        lp.oracle_faults[2] = true;
        assert!(d.failed_changed(&lp));
        d.update(&lp, Time::default(), 10, 0, 0);
        let detector = &d.builder.array().status[1];
        assert_eq!(detector.name, "ik_baseline: fault detector");
        assert_eq!(detector.level, DiagnosticStatus::WARN);
        assert!(
            detector.message.contains("panda_joint3"),
            "{}",
            detector.message
        );
        assert_eq!(detector.values[0].value, "panda_joint3");
        let d = Diagnostics::new("ik_baseline", IkMode::Planned);
        assert_eq!(d.builder.array().status.len(), 1);
    }
}
