//! The simulator's state broadcaster (ros2_control's joint state
//! broadcaster, plus the drawer and the episode): the messages `/panda_sim`
//! publishes, filled in place from the environment every step.

use ftc_core::{env::DrawerEnv, physics::NUM_JOINTS};
use ftc_msgs::{builtin_interfaces::Time, ftc_interfaces::EpisodeStatus, sensor_msgs::JointState};
use ftc_ros::{diagnostics::overwrite, SharedBuffer};

use super::SteppingMode;
use crate::faults::fault_status;

/// `/joint_states`, `/panda_sim/drawer_state` and
/// `/panda_sim/episode_status`, each in a [`SharedBuffer`] the publisher
/// reads.
pub struct StateBroadcaster {
    joint_states: SharedBuffer<JointState>,
    drawer: SharedBuffer<JointState>,
    status: SharedBuffer<EpisodeStatus>,
    /// Joint index of each entry of the status's `faults`.
    fault_joints: Vec<usize>,
}

/// What the episode status says beyond the environment's state.
#[derive(Clone, Copy, Debug)]
pub struct EpisodeView {
    /// Episode counter.
    pub episode: u32,
    /// How the simulator steps.
    pub mode: SteppingMode,
    /// Whether the watchdog holds the arm.
    pub held_by_watchdog: bool,
}

impl StateBroadcaster {
    /// Messages for the arm's `joint_names` and the drawer's joint.
    pub fn new(joint_names: &[String; NUM_JOINTS], drawer_joint: &str) -> Self {
        let mut drawer = JointState::with_names(&[drawer_joint.to_owned()]);
        drawer.effort.clear(); // not measured
        Self {
            joint_states: SharedBuffer::new(JointState::with_names(joint_names)),
            drawer: SharedBuffer::new(drawer),
            status: SharedBuffer::new(EpisodeStatus {
                completion_time_s: EpisodeStatus::NOT_COMPLETED,
                ..EpisodeStatus::default()
            }),
            fault_joints: Vec::with_capacity(NUM_JOINTS),
        }
    }

    /// A new episode with `seed` in `scenario`.
    pub fn start_episode(&mut self, seed: u64, scenario: &str) {
        let status = self.status.get_mut();
        status.seed = seed;
        overwrite(&mut status.scenario, format_args!("{scenario}"));
    }

    /// Lists the faults configured on `env`'s drivers in the status.
    pub fn rebuild_fault_list(&mut self, env: &DrawerEnv, joint_names: &[String; NUM_JOINTS]) {
        self.fault_joints.clear();
        let faults = &mut self.status.get_mut().faults;
        faults.clear();
        for (i, d) in env.drivers().iter().enumerate() {
            if let Some(f) = d.fault() {
                faults.push(fault_status(&joint_names[i], f, d.is_fault_active()));
                self.fault_joints.push(i);
            }
        }
    }

    /// Number of faults listed.
    pub fn fault_count(&self) -> usize {
        self.fault_joints.len()
    }

    /// Fills the messages from `env` at `stamp` (no allocation once warm).
    pub fn fill(&mut self, env: &DrawerEnv, stamp: Time, view: EpisodeView) {
        let state = *env.state();
        let js = self.joint_states.get_mut();
        js.header.stamp = stamp;
        js.position.copy_from_slice(&state.position);
        js.velocity.copy_from_slice(&state.velocity);
        js.effort.copy_from_slice(&state.effort);

        let dr = self.drawer.get_mut();
        dr.header.stamp = stamp;
        dr.position[0] = state.drawer_position;
        dr.velocity[0] = state.drawer_velocity;

        let stats = env.stats();
        let s = self.status.get_mut();
        s.header.stamp = stamp;
        s.episode = view.episode;
        s.step = env.step_index();
        s.time_s = env.time();
        s.drawer_opening_m = state.drawer_position;
        s.drawer_velocity_mps = state.drawer_velocity;
        s.success = stats.success;
        s.completion_time_s = stats
            .completion_time_s
            .unwrap_or(EpisodeStatus::NOT_COMPLETED);
        if s.stepping_mode != view.mode.as_str() {
            overwrite(&mut s.stepping_mode, format_args!("{}", view.mode.as_str()));
        }
        s.held_by_watchdog = view.held_by_watchdog;
        match env.reflex() {
            Some(r) if s.reflex.is_empty() => {
                let names = env.config().joint_names();
                overwrite(&mut s.reflex, format_args!("{}", r.display(&names)));
            }
            None if !s.reflex.is_empty() => s.reflex.clear(),
            _ => {}
        }
        for (f, &i) in s.faults.iter_mut().zip(&self.fault_joints) {
            f.active = env.drivers()[i].is_fault_active();
        }
    }

    /// `/joint_states`.
    pub fn joint_states(&self) -> &SharedBuffer<JointState> {
        &self.joint_states
    }

    /// `/panda_sim/drawer_state`.
    pub fn drawer_state(&self) -> &SharedBuffer<JointState> {
        &self.drawer
    }

    /// `/panda_sim/episode_status`.
    pub fn episode_status(&self) -> &SharedBuffer<EpisodeStatus> {
        &self.status
    }
}
