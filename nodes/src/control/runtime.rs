//! The DDS side of a controller node, shared by `/ik_baseline` and
//! `/ppo_policy`: the three input subscriptions, the biased wait for the
//! next input, the command publisher with the lockstep resend rule, and the
//! dispatch of each input through a [`ControlLoop`].

use std::time::{Duration, Instant};

use ftc_core::controller::Controller;
use ftc_core::physics::NUM_JOINTS;
use ros2_client::{MessageTypeName, Name, QosProfile, Subscription};
use smol::future::FutureExt as _;

use super::control_loop::{ArmSample, ControlLoop, Decision, DrawerSample};
use super::mirrors::{Arm, Drawer, JointStateIn, StateError, StatusIn, StatusSample};
use crate::{msgs::builtin_interfaces::Time, sim::JointCommand};
use ftc_ros::{names, qos, RosError, RosNode, RosPublisher, SharedBuffer};

/// A joint state whose episode status has not come yet waits this long for it.
pub const STATUS_WAIT: Duration = Duration::from_millis(20);
/// A repeated joint state (same stamp) is answered again with the same
/// command only after this long: the simulator waits for a lost command.
pub const RESEND_AFTER: Duration = Duration::from_millis(100);

/// A subscription to `topic` decoded as `M` (a mirror of the ROS type
/// `package/name`), with `qos`.
pub fn subscribe_mirror<M: 'static>(
    node: &mut RosNode,
    topic: &str,
    type_name: (&str, &str),
    qos: &QosProfile,
) -> Result<Subscription<M>, RosError> {
    let full = node.resolve(topic)?;
    let create = |reason: String| RosError::Create {
        what: format!("subscription to {full} ({}/{})", type_name.0, type_name.1),
        reason,
    };
    let name = Name::parse(&full).map_err(|e| create(format!("{e:?}")))?;
    let n = node.node_mut();
    let t = n
        .create_topic(&name, MessageTypeName::new(type_name.0, type_name.1), qos)
        .map_err(|e| create(e.to_string()))?;
    n.create_subscription::<M>(&t, Some(qos.clone()))
        .map_err(|e| create(e.to_string()))
}

/// Why an input was refused where it entered.
#[derive(Debug)]
pub enum Refusal {
    /// It decoded but its values are refused (names, lengths, NaN).
    State(StateError),
    /// It did not decode.
    Decode(String),
}

impl std::fmt::Display for Refusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Refusal::State(e) => e.fmt(f),
            Refusal::Decode(e) => f.write_str(e),
        }
    }
}

/// One input of a controller node.
#[derive(Debug)]
pub enum Input {
    /// An episode status.
    Status(StatusSample),
    /// A drawer state (values possibly non-finite: its step is then held).
    Drawer(DrawerSample),
    /// A finite joint state.
    Arm(ArmSample),
    /// A joint state with a non-finite value: the arm is held.
    ArmNonFinite(StateError),
    /// A refused message, on topic `what`.
    Refused {
        /// `joint state`, `drawer state`, `episode status`.
        what: &'static str,
        /// Why.
        why: Refusal,
    },
    /// A joint state waited for its episode status long enough.
    StatusWaitOver,
}

/// The subscriptions of a controller node: `/joint_states`, the drawer
/// state and the episode status, decoded into the fixed mirrors.
pub struct ControllerInputs {
    joints: Subscription<JointStateIn<Arm>>,
    drawer: Subscription<JointStateIn<Drawer>>,
    statuses: Subscription<StatusIn>,
}

impl ControllerInputs {
    /// Subscribes with ROS's default QoS.
    pub fn subscribe(node: &mut RosNode) -> Result<Self, RosError> {
        let q = qos::topic_default();
        Ok(Self {
            joints: subscribe_mirror(node, names::JOINT_STATES, ("sensor_msgs", "JointState"), &q)?,
            drawer: subscribe_mirror(
                node,
                names::panda_sim::DRAWER_STATE,
                ("sensor_msgs", "JointState"),
                &q,
            )?,
            statuses: subscribe_mirror(
                node,
                names::panda_sim::EPISODE_STATUS,
                ("ftc_interfaces", "EpisodeStatus"),
                &q,
            )?,
        })
    }

    async fn status(&self) -> Input {
        match self.statuses.async_take().await {
            Ok((s, _)) => Input::Status(s.sample()),
            Err(e) => Input::Refused {
                what: "episode status",
                why: Refusal::Decode(e.to_string()),
            },
        }
    }

    async fn drawer(&self) -> Input {
        match self.drawer.async_take().await {
            Ok((d, _)) => match d.checked::<1>() {
                Ok((q, v)) => Input::Drawer(DrawerSample {
                    stamp: d.header.stamp,
                    position: q[0],
                    velocity: v[0],
                }),
                Err(StateError::NonFinite { .. }) => Input::Drawer(DrawerSample {
                    stamp: d.header.stamp,
                    position: f64::NAN,
                    velocity: f64::NAN,
                }),
                Err(e) => Input::Refused {
                    what: "drawer state",
                    why: Refusal::State(e),
                },
            },
            Err(e) => Input::Refused {
                what: "drawer state",
                why: Refusal::Decode(e.to_string()),
            },
        }
    }

    async fn arm(&self) -> Input {
        match self.joints.async_take().await {
            Ok((js, _)) => match js.checked::<NUM_JOINTS>() {
                Ok((position, velocity)) => Input::Arm(ArmSample {
                    stamp: js.header.stamp,
                    position,
                    velocity,
                }),
                Err(e @ StateError::NonFinite { .. }) => Input::ArmNonFinite(e),
                Err(e) => Input::Refused {
                    what: "joint state",
                    why: Refusal::State(e),
                },
            },
            Err(e) => Input::Refused {
                what: "joint state",
                why: Refusal::Decode(e.to_string()),
            },
        }
    }
}

/// The command topic: one [`JointCommand`] filled in place and published
/// by handle.
pub struct CommandOutput {
    publisher: RosPublisher<JointCommand>,
    command: SharedBuffer<JointCommand>,
    last_sent_at: Option<Instant>,
}

impl CommandOutput {
    /// A publisher on `/panda_sim/commands` that never blocks the loop.
    pub fn new(node: &mut RosNode) -> Result<Self, RosError> {
        Ok(Self {
            publisher: node.publisher(names::panda_sim::COMMANDS, &qos::realtime_topic())?,
            command: SharedBuffer::new(JointCommand::default()),
            last_sent_at: None,
        })
    }

    /// Publishes `targets`.
    pub fn send(&mut self, targets: &[f64; NUM_JOINTS]) {
        *self.command.get_mut() = JointCommand::from_slice(targets);
        self.publish();
    }

    /// Publishes the last command again if it went out at least
    /// [`RESEND_AFTER`] ago.
    pub fn resend_if_due(&mut self) {
        if self
            .last_sent_at
            .is_some_and(|t| t.elapsed() >= RESEND_AFTER)
        {
            self.publish();
        }
    }

    fn publish(&mut self) {
        if let Err(e) = self.publisher.publish(&self.command) {
            log::warn!("{e}");
        }
        self.last_sent_at = Some(Instant::now());
    }

    /// Commands published.
    pub fn sent(&self) -> u64 {
        self.publisher.sent()
    }

    /// Commands dropped (a reader's window was full).
    pub fn dropped(&self) -> u64 {
        self.publisher.dropped()
    }
}

/// What [`Dispatch::handle`] did with an input.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Handled {
    /// Nothing was published.
    Nothing,
    /// The controller's targets were published.
    Commanded,
    /// Hold targets were published (non-finite input).
    Held,
    /// The input was refused.
    Refused,
}

/// Routes inputs through a [`ControlLoop`] to the [`CommandOutput`]: a
/// joint state waits up to [`STATUS_WAIT`] for its episode status; a
/// repeated one gets the last command again after [`RESEND_AFTER`].
pub struct Dispatch {
    /// The command publisher.
    pub out: CommandOutput,
    pending: Option<ArmSample>,
    status_wait: Option<smol::Timer>,
    /// Inputs refused so far.
    pub refused: u64,
    /// Stamp of the last joint state answered.
    pub last_stamp: Time,
    /// The last refused joint or drawer state's reason.
    pub last_refusal: Option<StateError>,
    /// Why the arm is held now (the last joint state was answered with a
    /// hold), if it is.
    hold_reason: Option<StateError>,
}

impl Dispatch {
    /// A dispatcher publishing on `out`.
    pub fn new(out: CommandOutput) -> Self {
        Self {
            out,
            pending: None,
            status_wait: None,
            refused: 0,
            last_stamp: Time::default(),
            last_refusal: None,
            hold_reason: None,
        }
    }

    /// Why the arm is held, while the last answer was a hold.
    pub fn holding(&self) -> Option<&dyn std::fmt::Display> {
        self.hold_reason
            .as_ref()
            .map(|e| e as &dyn std::fmt::Display)
    }

    /// The next input. Biased: statuses and drawer states first, so that
    /// the episode status of a step is in before its joint state.
    pub async fn next(&mut self, inputs: &ControllerInputs) -> Input {
        let wait = async {
            match self.status_wait.as_mut() {
                Some(t) => {
                    t.await;
                    Input::StatusWaitOver
                }
                None => std::future::pending().await,
            }
        };
        inputs
            .status()
            .or(inputs.drawer())
            .or(inputs.arm())
            .or(wait)
            .await
    }

    /// Handles `input`.
    pub fn handle<C: Controller>(&mut self, lp: &mut ControlLoop<C>, input: Input) -> Handled {
        let mut arm = None;
        let mut allow_unmatched = false;
        match input {
            Input::Status(s) => {
                lp.on_status(s);
                // A joint state waiting for this status goes now.
                if self.pending.is_some_and(|p| p.stamp == s.stamp) {
                    arm = self.pending.take();
                }
            }
            Input::Drawer(d) => lp.on_drawer(d),
            Input::Arm(a) => {
                if let Some(p) = self.pending.take() {
                    // Superseded before its status came: answer the newer one.
                    log::debug!("joint state at {:?} superseded", p.stamp);
                }
                arm = Some(a);
            }
            Input::ArmNonFinite(e) => {
                self.refused += 1;
                self.last_refusal = Some(e);
                if self.refused.is_power_of_two() {
                    log::warn!(
                        "joint state #{} refused, holding the arm: {e}",
                        self.refused
                    );
                }
                return match lp.hold() {
                    Some(t) => {
                        self.hold_reason = Some(e);
                        self.out.send(&t);
                        Handled::Held
                    }
                    None => Handled::Refused,
                };
            }
            Input::Refused { what, why } => {
                self.refused += 1;
                if let Refusal::State(e) = why {
                    self.last_refusal = Some(e);
                }
                if self.refused.is_power_of_two() {
                    log::warn!("refused input #{}: {what}: {why}", self.refused);
                }
                return Handled::Refused;
            }
            Input::StatusWaitOver => {
                arm = self.pending.take();
                allow_unmatched = true;
            }
        }
        let Some(a) = arm else {
            return Handled::Nothing;
        };
        self.status_wait = None;
        self.last_stamp = a.stamp;
        match lp.on_joint_state(&a, allow_unmatched) {
            Decision::Command(targets) => {
                self.hold_reason = None;
                self.out.send(&targets);
                Handled::Commanded
            }
            Decision::Hold(targets) => {
                self.hold_reason = Some(StateError::NonFinite {
                    field: "drawer state",
                    index: 0,
                    value: f64::NAN,
                });
                self.out.send(&targets);
                Handled::Held
            }
            Decision::Repeat => {
                self.out.resend_if_due();
                Handled::Nothing
            }
            Decision::NoStatus if !allow_unmatched => {
                self.pending = Some(a);
                self.status_wait = Some(smol::Timer::after(STATUS_WAIT));
                Handled::Nothing
            }
            Decision::NoStatus => {
                log::debug!("joint state without any episode status yet; not answered");
                Handled::Nothing
            }
        }
    }
}
