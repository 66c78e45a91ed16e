//! [`PandaSim`]: what the `/panda_sim` node does, without DDS.
//!
//! Its parts are ros2_control's, behind one node:
//! - the hardware ([`SimHardware`]: the [`DrawerEnv`] with the nine joint
//!   drivers, and the episode it runs);
//! - the command input ([`CommandInput`]: targets, refusals, the watchdog);
//! - the state broadcaster ([`StateBroadcaster`]: the published messages,
//!   kept in [`SharedBuffer`](ftc_ros::SharedBuffer)s and filled in place
//!   every step);
//! - the diagnostics ([`SimDiagnostics`], keys by name);
//! - the services (`services.rs`), and the cycle timing ([`CycleTiming`]).
//!
//! The node binary feeds it commands, service requests, parameter changes
//! and wall-clock instants, and publishes its buffers; all the decisions
//! (which targets to apply, the watchdog, the end of an episode, refusals
//! and their reasons) are made here, so they are tested without a ROS graph.

use std::{
    sync::Arc,
    time::{Duration, Instant},
};

use ftc_core::{config::TaskConfig, env::DrawerEnv, physics::NUM_JOINTS, CoreError};
use ftc_msgs::{ftc_interfaces::EpisodeStatus, sensor_msgs::JointState};
use ftc_ros::{DiagnosticsBuilder, SharedBuffer, SimClock};

use super::{
    broadcaster::{EpisodeView, StateBroadcaster},
    command::{CommandError, JointCommand},
    command_input::CommandInput,
    diagnostics::{SimDiagnostics, SimView},
    hardware::SimHardware,
    latency::{CycleTiming, LatencyHistogram, LatencyWindow},
    tf::TfBroadcaster,
};

/// How the simulation advances.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SteppingMode {
    /// One step per period of `control_rate_hz` on the wall clock, with the
    /// latest command.
    Realtime,
    /// One step per command received.
    Lockstep,
}

impl SteppingMode {
    /// From the `stepping_mode` parameter's value.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            EpisodeStatus::REALTIME => Some(Self::Realtime),
            EpisodeStatus::LOCKSTEP => Some(Self::Lockstep),
            _ => None,
        }
    }

    /// The parameter's value.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Realtime => EpisodeStatus::REALTIME,
            Self::Lockstep => EpisodeStatus::LOCKSTEP,
        }
    }
}

/// Start-up settings (the node's parameters).
#[derive(Clone, Debug)]
pub struct SimSettings {
    /// Built-in scenario name or YAML path.
    pub scenario: String,
    /// Seed of the first episode.
    pub seed: u64,
    /// Stepping mode.
    pub mode: SteppingMode,
    /// Hold the arm when no command came for this long (realtime mode).
    pub watchdog_timeout: Duration,
    /// Steps per second of wall-clock time in realtime mode, in Hz (shown in
    /// the diagnostics; the binary paces the loop).
    pub control_rate_hz: f64,
}

/// What a command did, for the binary's log and for tests.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CommandOutcome {
    /// Accepted: these are the targets from now on.
    Accepted,
    /// Refused; the previous targets hold.
    Rejected(CommandError),
}

/// The simulated Panda with its drivers, and the messages it publishes.
pub struct PandaSim {
    hardware: SimHardware,
    input: CommandInput,
    timing: CycleTiming,
    state: StateBroadcaster,
    tf: TfBroadcaster,
    diagnostics: SimDiagnostics,
    clock: SimClock,
    mode: SteppingMode,
    control_rate_hz: f64,
    /// Something worth a `/diagnostics` message at once happened.
    events: bool,
}

impl PandaSim {
    /// The simulator of task `cfg`, first episode reset with `settings.seed`
    /// into `settings.scenario`. Fails if the scenario does not load.
    pub fn new(cfg: Arc<TaskConfig>, settings: &SimSettings) -> Result<Self, CoreError> {
        let dt = cfg.timing.control_dt_s();
        let drawer_joint = cfg.drawer.joint.clone();
        let tf = TfBroadcaster::new(&cfg, &ftc_core::physics::SceneState::default())?;
        let hardware = SimHardware::new(cfg, &settings.scenario)?;
        let names = hardware.joint_names();
        let mut sim = Self {
            state: StateBroadcaster::new(names, &drawer_joint),
            tf,
            diagnostics: SimDiagnostics::new(names),
            hardware,
            input: CommandInput::new(settings.watchdog_timeout),
            timing: CycleTiming::default(),
            clock: SimClock::new(dt),
            mode: settings.mode,
            control_rate_hz: settings.control_rate_hz,
            events: true,
        };
        sim.start_episode(settings.seed);
        Ok(sim)
    }

    // ----------------------------------------------------------------------------------------
    // Inputs

    /// A command arrived at wall-clock `now`. Accepted targets drive the arm
    /// from the next step on (and feed the watchdog); a refused command is
    /// counted, its reason kept for `/diagnostics`, and the previous targets
    /// hold.
    pub fn on_command(&mut self, cmd: &JointCommand, now: Instant) -> CommandOutcome {
        match cmd.targets() {
            Ok(targets) => {
                self.timing.command_accepted(now);
                self.input.accept(targets, now);
                CommandOutcome::Accepted
            }
            Err(e) => {
                self.note_rejection(format_args!("{e}"), now);
                CommandOutcome::Rejected(e)
            }
        }
    }

    /// A command that could not even be decoded (counted as rejected).
    pub fn on_undecodable_command(&mut self, reason: &dyn std::fmt::Display, now: Instant) {
        self.note_rejection(format_args!("undecodable message: {reason}"), now);
    }

    fn note_rejection(&mut self, reason: std::fmt::Arguments<'_>, now: Instant) {
        self.events = true;
        self.input.reject(reason, now);
    }

    /// Records that the state was published at `now` (for the sense→act
    /// latency of the next command).
    pub fn state_published(&mut self, now: Instant) {
        self.timing.state_published(now);
    }

    // ----------------------------------------------------------------------------------------
    // Stepping

    /// One realtime step at wall-clock `now`: the latest command's targets,
    /// or a hold (no command yet this episode, the watchdog tripped, or the
    /// episode is over).
    pub fn step_realtime(&mut self, now: Instant) {
        if self.input.trip_watchdog(now, self.hardware.is_over()) {
            self.events = true;
            self.hardware.env_mut().hold_position();
        }
        // After the end of an episode the arm holds, but a controller that
        // still answers every state still closes the loop: keep counting.
        self.timing.realtime_step(self.input.commanding());
        let targets = self.input.targets();
        self.step(targets.as_ref());
    }

    /// One lockstep step, for a command just given to [`on_command`](Self::on_command):
    /// its targets if accepted, else the previous ones.
    pub fn step_lockstep(&mut self) {
        let targets = self.input.latest();
        self.step(targets.as_ref());
    }

    fn step(&mut self, targets: Option<&[f64; NUM_JOINTS]>) {
        let ended = self.hardware.step(targets);
        self.clock.advance();
        if ended {
            self.events = true;
        }
        self.fill_state();
    }

    /// Starts a new episode with `seed` (the scenario loaded last applies).
    /// The clock goes on (ROS time never runs backwards): the reset takes
    /// one control period of simulated time.
    pub fn reset(&mut self, seed: u64) {
        self.clock.advance();
        self.hardware.next_episode();
        self.start_episode(seed);
    }

    fn start_episode(&mut self, seed: u64) {
        self.hardware.start_episode(seed);
        self.input.start_episode();
        self.timing.start_episode();
        self.events = true;
        self.state.start_episode(seed, self.hardware.scenario());
        self.rebuild_fault_list();
        self.fill_state();
    }

    // ----------------------------------------------------------------------------------------
    // Parameters

    /// A new `scenario` parameter: loaded for the next reset, or the reason
    /// it failed shown on `/diagnostics` (the previous scenario stays).
    pub fn set_scenario_param(&mut self, spec: &str) -> Result<(), String> {
        match self.hardware.set_next_scenario(spec) {
            Ok(_) => {
                self.hardware.set_scenario_error(None);
                Ok(())
            }
            Err(e) => {
                self.events = true;
                self.hardware.set_scenario_error(Some(format!(
                    "scenario parameter '{spec}' not loaded: {e}"
                )));
                Err(e)
            }
        }
    }

    /// Switches the stepping mode (at once).
    pub fn set_mode(&mut self, mode: SteppingMode) {
        self.mode = mode;
        self.fill_state();
    }

    /// A new watchdog timeout (at once).
    pub fn set_watchdog_timeout(&mut self, timeout: Duration) {
        self.input.set_watchdog_timeout(timeout);
    }

    /// A new control rate (for the diagnostics; the binary paces the loop).
    pub fn set_control_rate(&mut self, hz: f64) {
        self.control_rate_hz = hz;
    }

    // ----------------------------------------------------------------------------------------
    // Outputs

    pub(super) fn rebuild_fault_list(&mut self) {
        self.events = true;
        let hw = &self.hardware;
        self.state.rebuild_fault_list(hw.env(), hw.joint_names());
    }

    /// Fills the state messages (no allocation once warm).
    pub(super) fn fill_state(&mut self) {
        let view = EpisodeView {
            episode: self.hardware.episode(),
            mode: self.mode,
            held_by_watchdog: self.input.held_by_watchdog(),
        };
        let stamp = self.clock.now();
        self.state.fill(self.hardware.env(), stamp, view);
        self.tf.fill(self.hardware.env().state(), stamp);
    }

    /// Updates the `/diagnostics` array for wall-clock `now`; returns whether
    /// any level changed since the last update (worth publishing at once).
    pub fn update_diagnostics(&mut self, now: Instant) -> bool {
        let view = SimView {
            hardware: &self.hardware,
            input: &self.input,
            timing: &self.timing,
            stamp: self.clock.now(),
            now,
            mode: self.mode,
            control_rate_hz: self.control_rate_hz,
        };
        self.diagnostics.update(&view)
    }

    // ----------------------------------------------------------------------------------------
    // Accessors

    /// Whether something happened since the last call that `/diagnostics`
    /// should show at once (a rejected command, a fault change, a reset, the
    /// watchdog tripping, the episode ending).
    pub fn take_events(&mut self) -> bool {
        std::mem::take(&mut self.events)
    }

    /// `/joint_states`.
    pub fn joint_states(&self) -> &SharedBuffer<JointState> {
        self.state.joint_states()
    }

    /// `/panda_sim/drawer_state`.
    pub fn drawer_state(&self) -> &SharedBuffer<JointState> {
        self.state.drawer_state()
    }

    /// `/panda_sim/episode_status`.
    pub fn episode_status(&self) -> &SharedBuffer<EpisodeStatus> {
        self.state.episode_status()
    }

    /// `/tf`, `/tf_static` and `/robot_description`.
    pub fn tf(&self) -> &TfBroadcaster {
        &self.tf
    }

    /// `/diagnostics`.
    pub fn diagnostics(&self) -> &DiagnosticsBuilder {
        self.diagnostics.builder()
    }

    /// Simulation time, for `/clock`.
    pub fn clock(&self) -> &SimClock {
        &self.clock
    }

    /// The environment.
    pub fn env(&self) -> &DrawerEnv {
        self.hardware.env()
    }

    /// The stepping mode.
    pub fn mode(&self) -> SteppingMode {
        self.mode
    }

    /// Whether the watchdog holds the arm.
    pub fn held_by_watchdog(&self) -> bool {
        self.input.held_by_watchdog()
    }

    /// Whether the episode is over (the arm holds until a reset).
    pub fn is_over(&self) -> bool {
        self.hardware.is_over()
    }

    /// Episode counter (0 for the first).
    pub fn episode(&self) -> u32 {
        self.hardware.episode()
    }

    /// Commands accepted and rejected since start.
    pub fn command_counts(&self) -> (u64, u64) {
        self.input.counts()
    }

    /// Sense→act latencies (publish of a state → next accepted command) of
    /// the recent commands.
    pub fn latency(&self) -> &LatencyWindow {
        self.timing.latency()
    }

    /// Every sense→act latency since start: from publishing a state to the
    /// first command after it, for the cycles that were not missed (see
    /// [`PandaSim::missed_cycles`]) and did not follow a missed one.
    pub fn latency_histogram(&self) -> &LatencyHistogram {
        self.timing.histogram()
    }

    /// Realtime steps taken while no command had come since the previous
    /// step's state, with a controller commanding: the cycles whose
    /// deadline (one period) the loop missed.
    pub fn missed_cycles(&self) -> u64 {
        self.timing.missed_cycles()
    }

    /// The longest run of consecutive missed cycles.
    pub fn most_missed_in_a_row(&self) -> u64 {
        self.timing.most_missed_in_a_row()
    }

    /// The hardware part (environment and episode), for the services.
    pub(super) fn hardware_mut(&mut self) -> &mut SimHardware {
        &mut self.hardware
    }

    /// The hardware part.
    pub(super) fn hardware(&self) -> &SimHardware {
        &self.hardware
    }

    /// Number of faults listed in the episode status.
    pub(super) fn fault_count(&self) -> usize {
        self.state.fault_count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::REJECTION_WARN_HOLD;
    use ftc_msgs::diagnostic_msgs::DiagnosticStatus;
    use ftc_msgs::ftc_interfaces::{InjectFaultRequest, LoadScenarioRequest, ResetEpisodeRequest};
    use ftc_ros::MAX_RESPONSE_MESSAGE;

    fn settings(mode: SteppingMode) -> SimSettings {
        SimSettings {
            scenario: "no_fault".into(),
            seed: 3,
            mode,
            watchdog_timeout: Duration::from_millis(100),
            control_rate_hz: 60.0,
        }
    }

    fn sim(mode: SteppingMode) -> PandaSim {
        PandaSim::new(Arc::new(TaskConfig::shipped().unwrap()), &settings(mode)).unwrap()
    }

    fn offset_targets(sim: &PandaSim, joint: usize, delta: f64) -> JointCommand {
        let mut t = *sim.env().targets();
        t[joint] += delta;
        JointCommand::from_slice(&t)
    }

    fn status_of<'a>(sim: &'a PandaSim, name: &str) -> &'a DiagnosticStatus {
        sim.diagnostics()
            .array()
            .status
            .iter()
            .find(|s| s.name == name)
            .unwrap()
    }

    #[test]
    fn a_command_moves_its_joint() {
        let mut s = sim(SteppingMode::Realtime);
        let q0 = s.env().state().position[0];
        let now = Instant::now();
        let cmd = offset_targets(&s, 0, 0.3);
        assert_eq!(s.on_command(&cmd, now), CommandOutcome::Accepted);
        for _ in 0..30 {
            s.step_realtime(now);
        }
        assert!(s.env().state().position[0] > q0 + 0.1);
        assert_eq!(
            s.joint_states().get().position[0],
            s.env().state().position[0]
        );
    }

    #[test]
    fn malformed_commands_are_rejected_with_a_warn_and_the_targets_hold() {
        let mut s = sim(SteppingMode::Realtime);
        let now = Instant::now();
        let good = offset_targets(&s, 1, 0.1);
        s.on_command(&good, now);
        s.step_realtime(now);
        let before = *s.env().targets();
        let short = JointCommand::from_slice(&[0.0; 3]);
        assert!(matches!(
            s.on_command(&short, now),
            CommandOutcome::Rejected(CommandError::Length { got: 3 })
        ));
        let mut bad = good.targets().unwrap();
        bad[2] = f64::NAN;
        let nan = JointCommand::from_slice(&bad);
        assert!(matches!(
            s.on_command(&nan, now),
            CommandOutcome::Rejected(CommandError::NonFinite { index: 2, .. })
        ));
        s.step_realtime(now);
        assert_eq!(*s.env().targets(), before);
        assert_eq!(s.command_counts(), (1, 2));
        assert!(s.update_diagnostics(now));
        let st = status_of(&s, "panda_sim: commands");
        assert_eq!(st.level, DiagnosticStatus::WARN);
        assert!(
            st.message.contains("value 2 is not finite (NaN)"),
            "{}",
            st.message
        );
        // The WARN fades once rejections stop.
        s.update_diagnostics(now + REJECTION_WARN_HOLD + Duration::from_millis(10));
        let st = status_of(&s, "panda_sim: commands");
        assert_eq!(st.level, DiagnosticStatus::OK, "{}", st.message);
    }

    #[test]
    fn the_watchdog_holds_the_current_position_until_commands_resume() {
        let mut s = sim(SteppingMode::Realtime);
        let t0 = Instant::now();
        s.on_command(&offset_targets(&s, 0, 0.5), t0);
        for i in 0..5 {
            s.step_realtime(t0 + Duration::from_millis(16 * i));
        }
        assert!(!s.held_by_watchdog());
        let late = t0 + Duration::from_millis(200);
        s.step_realtime(late);
        assert!(s.held_by_watchdog());
        assert!(s.episode_status().get().held_by_watchdog);
        // Holding where it was when the watchdog tripped, not the last target.
        let held = *s.env().targets();
        assert!((held[0] - s.env().state().position[0]).abs() < 0.05);
        s.update_diagnostics(late);
        let st = status_of(&s, "panda_sim: commands");
        assert_eq!(st.level, DiagnosticStatus::WARN);
        assert!(st.message.contains("watchdog"), "{}", st.message);
        s.on_command(&offset_targets(&s, 0, 0.1), late);
        s.step_realtime(late);
        assert!(!s.held_by_watchdog());
    }

    #[test]
    fn sense_to_act_latency_is_recorded_for_answers_and_late_ones_count_as_missed() {
        let mut s = sim(SteppingMode::Realtime);
        let t0 = Instant::now();
        let ms = Duration::from_millis;
        let us = Duration::from_micros;
        let cmd = offset_targets(&s, 0, 0.1);
        // Before any controller commands, unanswered states are not misses.
        s.state_published(t0);
        s.step_realtime(t0 + ms(1));
        assert_eq!(s.missed_cycles(), 0);
        // Publish, answer 300 µs later: one latency; a second command in the
        // same cycle is not timed.
        s.state_published(t0 + ms(1));
        s.on_command(&cmd, t0 + ms(1) + us(300));
        s.on_command(&cmd, t0 + ms(1) + us(350));
        s.step_realtime(t0 + ms(2));
        s.state_published(t0 + ms(2));
        assert_eq!(s.latency_histogram().count(), 1);
        assert_eq!(s.latency_histogram().max(), us(300));
        // The next state goes unanswered for its cycle: a missed cycle; the
        // first command after it may be the late answer, so it is not timed.
        s.step_realtime(t0 + ms(3));
        s.state_published(t0 + ms(3));
        assert_eq!(s.missed_cycles(), 1);
        s.on_command(&cmd, t0 + ms(3) + us(100));
        s.on_command(&cmd, t0 + ms(3) + us(200));
        assert_eq!(s.latency_histogram().count(), 1);
        // Back in step: the next cycles are timed again, none missed.
        for k in 4..10 {
            s.step_realtime(t0 + ms(k));
            s.state_published(t0 + ms(k));
            s.on_command(&cmd, t0 + ms(k) + us(400));
        }
        assert_eq!(s.missed_cycles(), 1);
        assert_eq!(s.most_missed_in_a_row(), 1);
        assert_eq!(s.latency_histogram().count(), 7);
        assert_eq!(s.latency_histogram().max(), us(400));
        assert_eq!(s.command_counts(), (10, 0));
    }

    #[test]
    fn long_service_answers_are_cut_and_say_how_long_they_were() {
        use ftc_ros::BoundedResponse as _;
        let mut s = sim(SteppingMode::Realtime);
        let joint = "é".repeat(3000);
        let mut resp = s.inject_fault(&InjectFaultRequest {
            joint: joint.clone(),
            model: "locked".into(),
            schedule: "always".into(),
            ..InjectFaultRequest::default()
        });
        // As serve_pending sends it (the cut itself is tested in crate::node).
        resp.bound();
        let m = &resp.message;
        assert!(!resp.success && m.len() <= MAX_RESPONSE_MESSAGE, "{m}");
        assert!(
            m.starts_with("unknown joint \"éé") && m.ends_with(" bytes in all)"),
            "{m}"
        );
        let path = format!("/tmp/{}/x.yaml", "d".repeat(2000));
        let mut resp = s.load_scenario(&LoadScenarioRequest { scenario: path });
        resp.bound();
        assert!(!resp.success && resp.message.len() <= MAX_RESPONSE_MESSAGE);
    }

    #[test]
    fn before_the_first_command_the_arm_holds_its_start_pose() {
        let mut s = sim(SteppingMode::Realtime);
        let start = *s.env().targets();
        let now = Instant::now();
        for i in 0..60 {
            s.step_realtime(now + Duration::from_secs(i));
        }
        assert_eq!(*s.env().targets(), start);
        assert!(!s.held_by_watchdog());
    }

    #[test]
    fn an_injected_fault_shows_on_diagnostics_and_in_the_status() {
        let mut s = sim(SteppingMode::Lockstep);
        let resp = s.inject_fault(&InjectFaultRequest {
            joint: "panda_joint3".into(),
            model: "stuck_at".into(),
            value: 0.0,
            schedule: "always".into(),
            ..Default::default()
        });
        assert!(resp.success, "{}", resp.message);
        let now = Instant::now();
        s.on_command(&offset_targets(&s, 2, 0.5), now);
        for _ in 0..3 {
            s.step_lockstep();
        }
        s.update_diagnostics(now);
        let st = status_of(&s, "panda_sim: panda_joint3");
        assert_eq!(st.level, DiagnosticStatus::ERROR);
        assert!(
            st.message.starts_with("stuck_at 0.00 rad since t="),
            "{}",
            st.message
        );
        let faults = &s.episode_status().get().faults;
        assert_eq!(faults.len(), 1);
        assert!(faults[0].active && faults[0].joint == "panda_joint3");

        let bad = s.inject_fault(&InjectFaultRequest {
            joint: "elbow".into(),
            model: "locked".into(),
            schedule: "always".into(),
            ..Default::default()
        });
        assert!(
            !bad.success && bad.message.contains("elbow"),
            "{}",
            bad.message
        );

        assert!(s.clear_faults().success);
        s.update_diagnostics(now);
        assert_eq!(
            status_of(&s, "panda_sim: panda_joint3").level,
            DiagnosticStatus::OK
        );
        assert!(s.episode_status().get().faults.is_empty());
    }

    #[test]
    fn a_scenario_applies_from_the_next_reset_and_bad_files_name_their_line() {
        let mut s = sim(SteppingMode::Lockstep);
        let r = s.load_scenario(&LoadScenarioRequest {
            scenario: "permanent".into(),
        });
        assert!(r.success, "{}", r.message);
        assert!(s.episode_status().get().faults.is_empty());
        assert_eq!(s.episode_status().get().scenario, "no_fault");
        let r = s.reset_episode(&ResetEpisodeRequest {
            seed: 9,
            scenario: String::new(),
        });
        assert!(r.success, "{}", r.message);
        let st = s.episode_status().get();
        assert_eq!(
            (st.scenario.as_str(), st.seed, st.episode),
            ("permanent", 9, 1)
        );
        assert_eq!(st.faults.len(), 1);

        let dir = std::env::temp_dir().join(format!("ftc-sim-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("bad.yaml");
        std::fs::write(
            &path,
            "name: bad\nfaults:\n  - joint: panda_joint3\n    model: { weak: 2.0 }\n    schedule: always\n",
        )
        .unwrap();
        let r = s.load_scenario(&LoadScenarioRequest {
            scenario: path.display().to_string(),
        });
        assert!(!r.success);
        assert!(r.message.contains("bad.yaml:4:"), "{}", r.message);
        let r = s.load_scenario(&LoadScenarioRequest {
            scenario: "no_such_scenario".into(),
        });
        assert!(
            !r.success && r.message.contains("no_such_scenario"),
            "{}",
            r.message
        );
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn lockstep_replays_bit_identically_after_a_reset() {
        let mut s = sim(SteppingMode::Lockstep);
        let now = Instant::now();
        let run = |s: &mut PandaSim| {
            s.reset_episode(&ResetEpisodeRequest {
                seed: 5,
                scenario: String::new(),
            });
            let mut out = Vec::new();
            for k in 0..40 {
                let cmd = offset_targets(s, k % 7, 0.02);
                s.on_command(&cmd, now);
                s.step_lockstep();
                out.push(s.joint_states().get().position.clone());
            }
            out
        };
        let a = run(&mut s);
        let b = run(&mut s);
        assert_eq!(a, b);
    }

    #[test]
    fn the_clock_never_runs_backwards_across_resets() {
        let mut s = sim(SteppingMode::Lockstep);
        s.step_lockstep();
        let before = s.clock().now();
        s.reset(1);
        assert!(s.clock().now() > before);
        assert_eq!(s.episode_status().get().step, 0);
        assert_eq!(s.joint_states().get().header.stamp, s.clock().now());
    }

    #[test]
    fn a_warm_step_does_not_reallocate_the_messages() {
        let mut s = sim(SteppingMode::Realtime);
        let now = Instant::now();
        s.on_command(&offset_targets(&s, 0, 0.1), now);
        s.step_realtime(now);
        s.update_diagnostics(now);
        let p = s.joint_states().get().position.as_ptr();
        let m = s.diagnostics().array().status[0].message.as_ptr();
        for _ in 0..20 {
            drop(s.joint_states().share());
            s.step_realtime(now);
            s.update_diagnostics(now);
        }
        assert_eq!(s.joint_states().get().position.as_ptr(), p);
        assert_eq!(s.diagnostics().array().status[0].message.as_ptr(), m);
    }
}
