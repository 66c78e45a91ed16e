//! [`ControlLoop`]: a controller between the measured state and the
//! command, without DDS. It matches each joint state with the episode status
//! and drawer state of the same step (by stamp), resets the controller when
//! the episode changes, runs it, and decides what to publish.

use ftc_core::controller::{Controller, ControllerInput};
use ftc_core::physics::NUM_JOINTS;

use super::history::History;
use super::mirrors::StatusSample;
use crate::msgs::builtin_interfaces::Time;

/// One measurement of the arm.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArmSample {
    /// Stamp of the joint state.
    pub stamp: Time,
    /// Joint positions (7 rad, 2 m).
    pub position: [f64; NUM_JOINTS],
    /// Joint velocities (rad/s, m/s).
    pub velocity: [f64; NUM_JOINTS],
}

/// The drawer's joint at one stamp.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DrawerSample {
    /// Stamp of the drawer state.
    pub stamp: Time,
    /// Opening, m (NaN if the message carried a non-finite value).
    pub position: f64,
    /// Speed, m/s (NaN if the message carried a non-finite value).
    pub velocity: f64,
}

impl DrawerSample {
    /// Whether both values are finite.
    pub fn is_finite(&self) -> bool {
        self.position.is_finite() && self.velocity.is_finite()
    }
}

/// What to do with a joint state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Decision {
    /// Publish these targets.
    Command([f64; NUM_JOINTS]),
    /// The input of this step is not usable (non-finite): publish these
    /// hold targets instead of running the controller (see
    /// [`ControlLoop::hold`]).
    Hold([f64; NUM_JOINTS]),
    /// The same stamp as the last one answered: the previous command may
    /// be sent again.
    Repeat,
    /// Its episode status has not arrived (yet), or there is nothing to
    /// hold to.
    NoStatus,
}

/// The controller between the messages and the command.
///
/// The controller sees the step and time since its own start: since the
/// episode began, or since it was switched in mid-episode
/// ([`switched`](Self::switched)), so a newcomer starts its reference from
/// where the arm is, as ros2_control activates a controller.
pub struct ControlLoop<C> {
    controller: C,
    oracle: bool,
    statuses: History<StatusSample>,
    drawers: History<DrawerSample>,
    oracle_faults: [bool; 7],
    episode: Option<u32>,
    step: u32,
    time_s: f64,
    /// Step and time the controller was last reset at.
    epoch: (u32, f64),
    last_stamp: Option<Time>,
    last_out: Option<[f64; NUM_JOINTS]>,
    last_position: Option<[f64; NUM_JOINTS]>,
    /// Commands computed by the controller.
    pub commands: u64,
    /// Joint states answered without their own episode status.
    pub unmatched: u64,
    /// Controller resets (episodes started, switches).
    pub resets: u64,
    /// Hold commands given instead of the controller's (non-finite input).
    pub holds: u64,
}

impl<C: Controller> ControlLoop<C> {
    /// A loop running `controller`; with `oracle`, the controller also gets
    /// the fault flags of each step's episode status (analysis only).
    pub fn new(controller: C, oracle: bool) -> Self {
        Self {
            oracle,
            controller,
            statuses: History::new(),
            drawers: History::new(),
            oracle_faults: [false; 7],
            episode: None,
            step: 0,
            time_s: 0.0,
            epoch: (0, 0.0),
            last_stamp: None,
            last_out: None,
            last_position: None,
            commands: 0,
            unmatched: 0,
            resets: 0,
            holds: 0,
        }
    }

    /// The controller.
    pub fn controller(&self) -> &C {
        &self.controller
    }

    /// The controller, mutably (for a switch: then call
    /// [`switched`](Self::switched)).
    pub fn controller_mut(&mut self) -> &mut C {
        &mut self.controller
    }

    /// Fault flags of the last step (oracle only; all false otherwise).
    pub fn oracle_faults(&self) -> &[bool; 7] {
        &self.oracle_faults
    }

    /// Whether the controller takes the fault flags.
    pub fn is_oracle(&self) -> bool {
        self.oracle
    }

    /// The episode counter of the last step answered.
    pub fn episode(&self) -> Option<u32> {
        self.episode
    }

    /// The step of the last step answered.
    pub fn step(&self) -> u32 {
        self.step
    }

    /// The last finite measured joint positions.
    pub fn last_position(&self) -> Option<&[f64; NUM_JOINTS]> {
        self.last_position.as_ref()
    }

    /// The last targets published (controller's or hold).
    pub fn last_command(&self) -> Option<&[f64; NUM_JOINTS]> {
        self.last_out.as_ref()
    }

    /// Remembers an episode status.
    pub fn on_status(&mut self, s: StatusSample) {
        self.statuses.push(s);
    }

    /// Remembers a drawer state (a non-finite one too: the joint state of
    /// its step is then held).
    pub fn on_drawer(&mut self, d: DrawerSample) {
        self.drawers.push(d);
    }

    /// A controller was switched in: it is reset from the last measured
    /// position (if none yet, it is reset on the first joint state) and
    /// counts steps and time from the current ones.
    pub fn switched(&mut self) {
        match self.last_position {
            Some(q) => {
                self.controller.reset(&q);
                self.epoch = (self.step, self.time_s);
                self.resets += 1;
            }
            None => self.episode = None,
        }
    }

    /// A controller that was reset already (off the control thread, from an
    /// earlier measurement) was switched in: it counts steps and time from
    /// the current ones.
    pub fn switched_prepared(&mut self) {
        self.epoch = (self.step, self.time_s);
        self.resets += 1;
    }

    /// The targets that hold the arm: the last command published (what the
    /// drives already track, so nothing jumps), else the last finite
    /// measured position; `None` before any measurement. Counted as a hold.
    pub fn hold(&mut self) -> Option<[f64; NUM_JOINTS]> {
        let targets = self.last_out.or(self.last_position)?;
        self.last_out = Some(targets);
        self.holds += 1;
        Some(targets)
    }

    /// The targets for measurement `arm` (finite: checked where it entered).
    /// With `allow_unmatched`, a missing episode status of the same stamp is
    /// replaced by the latest one.
    pub fn on_joint_state(&mut self, arm: &ArmSample, allow_unmatched: bool) -> Decision {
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
        self.last_position = Some(arm.position);
        let drawer = self
            .drawers
            .find(|d| d.stamp == arm.stamp)
            .or(self.drawers.latest())
            .copied()
            .unwrap_or_default();
        if !drawer.is_finite() {
            self.last_stamp = Some(arm.stamp);
            return match self.hold() {
                Some(t) => Decision::Hold(t),
                None => Decision::NoStatus,
            };
        }
        if self.oracle {
            self.oracle_faults = status.faults_active;
        }
        if self.episode != Some(status.episode) {
            self.controller.reset(&arm.position);
            self.episode = Some(status.episode);
            self.epoch = (status.step, status.time_s);
            self.resets += 1;
        }
        let input = ControllerInput {
            step: status.step.saturating_sub(self.epoch.0),
            time_s: status.time_s - self.epoch.1,
            position: &arm.position,
            velocity: &arm.velocity,
            drawer_position: drawer.position,
            drawer_velocity: drawer.velocity,
            oracle_faults: self.oracle.then_some(&self.oracle_faults),
        };
        let mut out = [0.0; NUM_JOINTS];
        self.controller.update(&input, &mut out);
        self.last_out = Some(out);
        self.step = status.step;
        self.time_s = status.time_s;
        self.last_stamp = Some(arm.stamp);
        self.commands += 1;
        Decision::Command(out)
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use ftc_core::config::TaskConfig;
    use ftc_core::controller::{IkBaseline, IkBaselineConfig, IkMode};

    use super::*;

    fn control_loop(mode: IkMode) -> ControlLoop<IkBaseline> {
        let task = Arc::new(TaskConfig::shipped().unwrap());
        let c = IkBaseline::new(mode, IkBaselineConfig::shipped().unwrap(), task).unwrap();
        ControlLoop::new(c, mode.is_oracle())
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
    fn a_switched_in_controller_starts_from_the_measured_pose_and_its_own_step_zero() {
        let mut lp = control_loop(IkMode::Planned);
        let q = start_pose();
        for k in 0..10 {
            lp.on_status(StatusSample {
                stamp: stamp(k),
                step: k,
                time_s: f64::from(k) / 60.0,
                ..StatusSample::default()
            });
            assert!(matches!(
                lp.on_joint_state(&arm(k, q), false),
                Decision::Command(_)
            ));
        }
        let mut q2 = q;
        q2[1] += 0.05;
        lp.on_status(StatusSample {
            stamp: stamp(10),
            step: 10,
            time_s: 10.0 / 60.0,
            ..StatusSample::default()
        });
        // Step 10 is answered (measured q2), then the switch happens between
        // two ticks: the newcomer plans from q2 and plays its own step 1 next.
        assert!(matches!(
            lp.on_joint_state(&arm(10, q2), false),
            Decision::Command(_)
        ));
        lp.switched();
        lp.on_status(StatusSample {
            stamp: stamp(11),
            step: 11,
            time_s: 11.0 / 60.0,
            ..StatusSample::default()
        });
        let Decision::Command(got) = lp.on_joint_state(&arm(11, q2), false) else {
            panic!("no command");
        };
        let mut reference = control_loop(IkMode::Planned).controller;
        reference.reset(&q2);
        assert_eq!(got, reference.plan()[1]);
    }

    #[test]
    fn a_non_finite_drawer_state_holds_the_last_command() {
        let mut lp = control_loop(IkMode::ClosedLoop);
        let q = start_pose();
        // Nothing measured yet: nothing to hold to.
        assert_eq!(lp.hold(), None);
        lp.on_status(StatusSample {
            stamp: stamp(0),
            ..StatusSample::default()
        });
        let Decision::Command(first) = lp.on_joint_state(&arm(0, q), false) else {
            panic!("no command");
        };
        lp.on_status(StatusSample {
            stamp: stamp(1),
            step: 1,
            ..StatusSample::default()
        });
        lp.on_drawer(DrawerSample {
            stamp: stamp(1),
            position: f64::NAN,
            velocity: 0.0,
        });
        assert_eq!(lp.on_joint_state(&arm(1, q), false), Decision::Hold(first));
        assert_eq!(lp.holds, 1);
        assert_eq!(lp.commands, 1);
    }
}
