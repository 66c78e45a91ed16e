//! The `/panda_sim` node's publishers and services on DDS, for every binary
//! that runs the simulator (`panda_sim`, `ftc_composed`): the same topics,
//! QoS and services, published and served in the same order.

use ftc_msgs::{
    diagnostic_msgs::DiagnosticArray,
    ftc_interfaces::{EpisodeStatus, InjectFault, LoadScenario, ResetEpisode},
    sensor_msgs::JointState,
    std_msgs::StringMsg,
    std_srvs::Trigger,
    tf2_msgs::TFMessage,
};
use ros2_client::Server;

use super::PandaSim;
use ftc_ros::{
    names::{self, panda_sim},
    qos, serve_pending, ClockPublisher, RosError, RosNode, RosPublisher,
};

/// A service server of `S`, as ros2-client types it.
type ServerOf<S> =
    Server<<S as ftc_msgs::RosService>::Request, <S as ftc_msgs::RosService>::Response>;

/// The simulator's publishers: `/clock`, `/panda_sim/drawer_state`,
/// `/panda_sim/episode_status`, `/tf`, `/joint_states` and `/diagnostics`,
/// each with [`qos::realtime_topic`]; and, latched, `/tf_static` and
/// `/robot_description`.
pub struct SimPublishers {
    clock: ClockPublisher,
    drawer: RosPublisher<JointState>,
    status: RosPublisher<EpisodeStatus>,
    tf: RosPublisher<TFMessage>,
    joints: RosPublisher<JointState>,
    diagnostics: RosPublisher<DiagnosticArray>,
    // Kept so that late joiners get the latched samples.
    _tf_static: RosPublisher<TFMessage>,
    _description: RosPublisher<StringMsg>,
}

/// What each publish of [`SimPublishers::publish_state`] gave, for
/// [`warn_failed`].
pub type Published = [Result<bool, RosError>; 5];

impl SimPublishers {
    /// The publishers on `node`; `/tf_static` and `/robot_description` of
    /// `sim` go out once, latched.
    pub fn new(node: &mut RosNode, sim: &PandaSim) -> Result<Self, RosError> {
        let mut tf_static = node.publisher(names::TF_STATIC, &qos::latched())?;
        let mut description = node.publisher(names::ROBOT_DESCRIPTION, &qos::latched())?;
        tf_static.publish(sim.tf().fixed())?;
        description.publish(sim.tf().description())?;
        Ok(Self {
            clock: ClockPublisher::new(node)?,
            drawer: node.publisher(panda_sim::DRAWER_STATE, &qos::realtime_topic())?,
            status: node.publisher(panda_sim::EPISODE_STATUS, &qos::realtime_topic())?,
            tf: node.publisher(names::TF, &qos::realtime_topic())?,
            joints: node.publisher(names::JOINT_STATES, &qos::realtime_topic())?,
            diagnostics: node.publisher(names::DIAGNOSTICS, &qos::realtime_topic())?,
            _tf_static: tf_static,
            _description: description,
        })
    }

    /// The state of this step: clock, drawer, episode status, and the joint
    /// states last (controllers trigger on them and may use the others'
    /// latest values). The results come back unlogged, so that a caller
    /// timing the state's hand-over takes its instant before any logging.
    pub fn publish_state(&mut self, sim: &PandaSim) -> Published {
        [
            self.clock.publish(sim.clock().now()),
            self.drawer.publish(sim.drawer_state()),
            self.status.publish(sim.episode_status()),
            self.tf.publish(sim.tf().dynamic()),
            self.joints.publish(sim.joint_states()),
        ]
    }

    /// The simulator's `/diagnostics` as last updated
    /// ([`PandaSim::update_diagnostics`]); a failure is logged.
    pub fn publish_diagnostics(&mut self, sim: &PandaSim) {
        if let Err(e) = self.diagnostics.publish(sim.diagnostics().buffer()) {
            log::warn!("{e}");
        }
    }
}

/// Logs the publishes that failed.
pub fn warn_failed(results: Published) {
    for r in results {
        if let Err(e) = r {
            log::warn!("{e}");
        }
    }
}

/// The simulator's services under `/panda_sim/`: `inject_fault`,
/// `clear_faults`, `load_scenario`, `reset_episode`.
pub struct SimServices {
    inject: ServerOf<InjectFault>,
    clear: ServerOf<Trigger>,
    load: ServerOf<LoadScenario>,
    reset: ServerOf<ResetEpisode>,
}

impl SimServices {
    /// The servers on `node`.
    pub fn new(node: &mut RosNode) -> Result<Self, RosError> {
        Ok(Self {
            inject: node.server::<InjectFault>(panda_sim::INJECT_FAULT)?,
            clear: node.server::<Trigger>(panda_sim::CLEAR_FAULTS)?,
            load: node.server::<LoadScenario>(panda_sim::LOAD_SCENARIO)?,
            reset: node.server::<ResetEpisode>(panda_sim::RESET_EPISODE)?,
        })
    }

    /// Answers every pending request, between steps (never inside one).
    /// Returns whether a new episode started (a reset succeeded): its state
    /// should be published at once.
    pub fn serve(&self, sim: &mut PandaSim) -> bool {
        let mut new_episode = false;
        serve_pending(&self.inject, |req| sim.inject_fault(&req));
        serve_pending(&self.clear, |_| sim.clear_faults());
        serve_pending(&self.load, |req| sim.load_scenario(&req));
        serve_pending(&self.reset, |req| {
            let resp = sim.reset_episode(&req);
            new_episode |= resp.success;
            resp
        });
        new_episode
    }
}
