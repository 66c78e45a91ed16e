//! [`PandaSim`]: what the `/panda_sim` node does, without DDS.
//!
//! It owns the [`DrawerEnv`] (the physics and the nine joint drivers) and
//! the messages the node publishes, kept in [`SharedBuffer`]s and filled in
//! place every step. The node binary feeds it commands, service requests,
//! parameter changes and wall-clock instants, and publishes its buffers; all
//! the decisions (which targets to apply, the watchdog, the end of an
//! episode, refusals and their reasons) are made here, so they are tested
//! without a ROS graph.

use std::{
    fmt::Write as _,
    sync::Arc,
    time::{Duration, Instant},
};

use ftc_core::{
    config::TaskConfig,
    driver::DriverHealth,
    env::{DrawerEnv, FaultPlan},
    fault::Scenario,
    physics::NUM_JOINTS,
    CoreError,
};
use ftc_msgs::{
    ftc_interfaces::{
        EpisodeStatus, InjectFaultRequest, InjectFaultResponse, LoadScenarioRequest,
        LoadScenarioResponse, ResetEpisodeRequest, ResetEpisodeResponse,
    },
    sensor_msgs::JointState,
    std_srvs::TriggerResponse,
};

use super::{
    command::{CommandError, JointCommand},
    faults::{Active, Configured},
    latency::{LatencyHistogram, LatencyWindow},
};
use crate::{
    diagnostics::{overwrite, KeyId, StatusId},
    faults::{fault_status, parse_inject_fault},
    DiagnosticsBuilder, Level, SharedBuffer, SimClock,
};

/// How long a rejected command keeps the command input's status at WARN, so
/// that a `/diagnostics` reader sees it even if good commands follow at once.
pub const REJECTION_WARN_HOLD: Duration = Duration::from_secs(1);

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

/// A scenario by name (`assets/scenarios/<name>.yaml`) or by path
/// ([`Scenario::resolve`]), validated against the joints. Errors name the
/// file, and the line for a bad entry.
pub fn load_scenario(spec: &str, joint_names: &[&str]) -> Result<Scenario, CoreError> {
    Scenario::resolve(spec, joint_names)
}

/// What a command did, for the binary's log and for tests.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CommandOutcome {
    /// Accepted: these are the targets from now on.
    Accepted,
    /// Refused; the previous targets hold.
    Rejected(CommandError),
}

/// Diagnostics layout: one status per joint driver, one for the command
/// input, one for the episode.
struct DiagIds {
    joints: [StatusId; NUM_JOINTS],
    joint_keys: [[KeyId; 5]; NUM_JOINTS],
    commands: StatusId,
    command_keys: [KeyId; 5],
    episode: StatusId,
    episode_keys: [KeyId; 7],
}

const JOINT_KEYS: [&str; 5] = ["position", "velocity", "effort", "target", "fault"];
const COMMAND_KEYS: [&str; 5] = [
    "received",
    "rejected",
    "watchdog_timeout_s",
    "sense_to_act_p50_ms",
    "sense_to_act_max_ms",
];
const EPISODE_KEYS: [&str; 7] = [
    "episode",
    "step",
    "seed",
    "scenario",
    "next_scenario",
    "stepping_mode",
    "control_rate_hz",
];

/// The simulated Panda with its drivers, and the messages it publishes.
pub struct PandaSim {
    env: DrawerEnv,
    joint_names: [String; NUM_JOINTS],
    clock: SimClock,
    mode: SteppingMode,
    watchdog_timeout: Duration,
    control_rate_hz: f64,
    episode: u32,
    /// Scenario of the current episode.
    scenario: String,
    /// Scenario the next reset applies (the fault plan's name).
    next_scenario: String,
    /// Why the last `scenario` parameter could not be loaded, if it failed.
    scenario_error: Option<String>,
    /// Latest accepted targets of this episode (`None`: hold the start pose).
    latest: Option<[f64; NUM_JOINTS]>,
    last_command_at: Option<Instant>,
    held_by_watchdog: bool,
    /// The episode ended (success, time-out, physics failure): hold.
    over: bool,
    physics_failed: bool,
    /// Something worth a `/diagnostics` message at once happened.
    events: bool,
    received: u64,
    rejected: u64,
    last_rejection: String,
    last_rejected_at: Option<Instant>,
    state_published_at: Option<Instant>,
    latency: LatencyWindow,
    /// Every sense→act latency since start (the benchmark's figures).
    latency_histogram: LatencyHistogram,
    /// Realtime steps taken before any command came for the previous
    /// state, while a controller was commanding.
    missed_cycles: u64,
    /// The last cycle was missed: the next command may be the late answer
    /// to an older state, so its latency is not recorded.
    after_miss: bool,
    /// Missed cycles in a row now, and the longest such run (the real
    /// robot stops after more than 20).
    missed_in_a_row: u64,
    most_missed_in_a_row: u64,
    joint_states: SharedBuffer<JointState>,
    drawer: SharedBuffer<JointState>,
    status: SharedBuffer<EpisodeStatus>,
    /// Joint index of each entry of `status.faults`.
    fault_joints: Vec<usize>,
    diagnostics: DiagnosticsBuilder,
    ids: DiagIds,
    scratch: String,
}

impl PandaSim {
    /// The simulator of task `cfg`, first episode reset with `settings.seed`
    /// into `settings.scenario`. Fails if the scenario does not load.
    pub fn new(cfg: Arc<TaskConfig>, settings: &SimSettings) -> Result<Self, CoreError> {
        let joint_names: [String; NUM_JOINTS] = cfg.joint_names().map(str::to_owned);
        let scenario = load_scenario(&settings.scenario, &cfg.joint_names())?;
        let drawer_joint = cfg.drawer.joint.clone();
        let dt = cfg.timing.control_dt_s();
        let mut env = DrawerEnv::new(cfg)?;
        let scenario_name = scenario.name.clone();
        env.set_fault_plan(FaultPlan::Scenario(scenario));

        let mut diagnostics = DiagnosticsBuilder::new();
        let key = |d: &DiagnosticsBuilder, id, k| d.key(id, k).expect("declared");
        let mut joints = Vec::with_capacity(NUM_JOINTS);
        let mut joint_keys = Vec::with_capacity(NUM_JOINTS);
        for name in &joint_names {
            let id = diagnostics.add_status(
                &format!("panda_sim: {name}"),
                &format!("panda/{name}"),
                &JOINT_KEYS,
            );
            joints.push(id);
            joint_keys.push(JOINT_KEYS.map(|k| key(&diagnostics, id, k)));
        }
        let commands = diagnostics.add_status("panda_sim: commands", "panda_sim", &COMMAND_KEYS);
        let episode = diagnostics.add_status("panda_sim: episode", "panda_sim", &EPISODE_KEYS);
        let ids = DiagIds {
            joints: joints.try_into().expect("nine joints"),
            joint_keys: joint_keys.try_into().expect("nine joints"),
            commands,
            command_keys: COMMAND_KEYS.map(|k| key(&diagnostics, commands, k)),
            episode,
            episode_keys: EPISODE_KEYS.map(|k| key(&diagnostics, episode, k)),
        };

        let mut drawer = JointState::with_names(&[drawer_joint]);
        drawer.effort.clear(); // not measured
        let mut sim = Self {
            env,
            clock: SimClock::new(dt),
            mode: settings.mode,
            watchdog_timeout: settings.watchdog_timeout,
            control_rate_hz: settings.control_rate_hz,
            episode: 0,
            scenario: scenario_name.clone(),
            next_scenario: scenario_name,
            scenario_error: None,
            latest: None,
            last_command_at: None,
            held_by_watchdog: false,
            over: false,
            physics_failed: false,
            events: true,
            received: 0,
            rejected: 0,
            last_rejection: String::with_capacity(128),
            last_rejected_at: None,
            state_published_at: None,
            latency: LatencyWindow::default(),
            latency_histogram: LatencyHistogram::default(),
            missed_cycles: 0,
            after_miss: false,
            missed_in_a_row: 0,
            most_missed_in_a_row: 0,
            joint_states: SharedBuffer::new(JointState::with_names(&joint_names)),
            drawer: SharedBuffer::new(drawer),
            status: SharedBuffer::new(EpisodeStatus {
                completion_time_s: EpisodeStatus::NOT_COMPLETED,
                ..EpisodeStatus::default()
            }),
            fault_joints: Vec::with_capacity(NUM_JOINTS),
            diagnostics,
            ids,
            scratch: String::with_capacity(256),
            joint_names,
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
                self.received += 1;
                // The first command after a state was published answers it
                // (a command carries no stamp to match it exactly); after a
                // missed cycle it may be a late answer, so it is not timed.
                if let Some(at) = self.state_published_at.take() {
                    if !std::mem::take(&mut self.after_miss) {
                        let latency = now.saturating_duration_since(at);
                        self.latency.push(latency);
                        self.latency_histogram.push(latency);
                    }
                }
                self.latest = Some(targets);
                self.last_command_at = Some(now);
                self.held_by_watchdog = false;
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
        self.rejected += 1;
        self.events = true;
        overwrite(&mut self.last_rejection, reason);
        self.last_rejected_at = Some(now);
    }

    /// Records that the state was published at `now` (for the sense→act
    /// latency of the next command).
    pub fn state_published(&mut self, now: Instant) {
        self.state_published_at = Some(now);
    }

    // ----------------------------------------------------------------------------------------
    // Stepping

    /// One realtime step at wall-clock `now`: the latest command's targets,
    /// or a hold (no command yet this episode, the watchdog tripped, or the
    /// episode is over).
    pub fn step_realtime(&mut self, now: Instant) {
        let stale = self
            .last_command_at
            .is_some_and(|t| now.saturating_duration_since(t) > self.watchdog_timeout);
        if stale && !self.held_by_watchdog && !self.over {
            self.held_by_watchdog = true;
            self.events = true;
            self.env.hold_position();
        }
        // After the end of an episode the arm holds, but a controller that
        // still answers every state still closes the loop: keep counting.
        let commanding = self.latest.is_some() && !self.held_by_watchdog;
        if commanding && self.state_published_at.is_some() {
            // No command since the last state: this step goes on with the
            // previous targets (the deadline of that cycle was missed).
            self.missed_cycles += 1;
            self.after_miss = true;
            self.missed_in_a_row += 1;
            self.most_missed_in_a_row = self.most_missed_in_a_row.max(self.missed_in_a_row);
        } else {
            self.missed_in_a_row = 0;
        }
        let targets = if self.held_by_watchdog {
            None
        } else {
            self.latest
        };
        self.step(targets.as_ref());
    }

    /// One lockstep step, for a command just given to [`on_command`](Self::on_command)
    /// (Self::on_command): its targets if accepted, else the previous ones.
    pub fn step_lockstep(&mut self) {
        let targets = self.latest;
        self.step(targets.as_ref());
    }

    fn step(&mut self, targets: Option<&[f64; NUM_JOINTS]>) {
        let result = match targets {
            Some(t) if !self.over => match self.env.step_targets(t) {
                Ok(r) => r,
                // Unreachable: commands are checked on arrival. Hold instead.
                Err(_) => self.env.step_hold(),
            },
            _ => self.env.step_hold(),
        };
        self.clock.advance();
        if result.done && !self.over {
            self.over = true;
            self.physics_failed = result.failed;
            self.events = true;
            self.env.hold_position();
        }
        self.fill_state();
    }

    /// Starts a new episode with `seed` (the scenario loaded last applies).
    /// The clock goes on (ROS time never runs backwards): the reset takes
    /// one control period of simulated time.
    pub fn reset(&mut self, seed: u64) {
        self.clock.advance();
        self.episode += 1;
        self.start_episode(seed);
    }

    fn start_episode(&mut self, seed: u64) {
        // An exact reset: the episode is the in-process one of the same seed
        // (`ftc episode`, `ftc eval`) whatever ran before.
        self.env.reset(seed);
        self.scenario.clone_from(&self.next_scenario);
        self.latest = None;
        self.last_command_at = None;
        self.held_by_watchdog = false;
        self.over = false;
        self.physics_failed = false;
        self.state_published_at = None;
        self.after_miss = false;
        self.events = true;
        let status = self.status.get_mut();
        status.seed = seed;
        overwrite(&mut status.scenario, format_args!("{}", self.scenario));
        self.rebuild_fault_list();
        self.fill_state();
    }

    // ----------------------------------------------------------------------------------------
    // Services

    /// `InjectFault`: a fault on one joint, now, for this episode (a reset
    /// applies the scenario's faults again).
    /// Long answers (a quoted bad value) are cut where they are sent
    /// ([`crate::serve_pending`]).
    pub fn inject_fault(&mut self, req: &InjectFaultRequest) -> InjectFaultResponse {
        let names = self.joint_names.each_ref().map(String::as_str);
        let cmd = match parse_inject_fault(req, &names) {
            Ok(cmd) => cmd,
            Err(e) => {
                return InjectFaultResponse {
                    success: false,
                    message: e.to_string(),
                }
            }
        };
        let fault = cmd.fault;
        if let Err(e) = self.env.set_fault(cmd.joint_index, Some(fault)) {
            return InjectFaultResponse {
                success: false,
                message: e.to_string(),
            };
        }
        self.rebuild_fault_list();
        self.fill_state();
        InjectFaultResponse {
            success: true,
            message: format!(
                "{}: {} from step {} of episode {}, until the next reset",
                cmd.joint,
                Configured {
                    fault: &fault,
                    unit: unit(cmd.joint_index)
                },
                self.env.step_index(),
                self.episode
            ),
        }
    }

    /// `ClearFaults` (`std_srvs/Trigger`): every joint healthy, now.
    pub fn clear_faults(&mut self) -> TriggerResponse {
        let had = self.fault_joints.len();
        self.env.clear_faults();
        self.rebuild_fault_list();
        self.fill_state();
        TriggerResponse {
            success: true,
            message: format!(
                "cleared {had} fault(s) for this episode; scenario '{}' applies its faults again at the next reset",
                self.next_scenario
            ),
        }
    }

    /// `LoadScenario`: the scenario of the following episodes (from the next
    /// reset).
    pub fn load_scenario(&mut self, req: &LoadScenarioRequest) -> LoadScenarioResponse {
        match self.set_next_scenario(&req.scenario) {
            Ok(n) => LoadScenarioResponse {
                success: true,
                message: format!(
                    "loaded scenario '{}' ({n} fault(s)); it applies from the next reset",
                    self.next_scenario
                ),
            },
            Err(e) => LoadScenarioResponse {
                success: false,
                message: e,
            },
        }
    }

    /// `ResetEpisode`: optionally switch scenario, then reset with the seed.
    pub fn reset_episode(&mut self, req: &ResetEpisodeRequest) -> ResetEpisodeResponse {
        if !req.scenario.trim().is_empty() {
            if let Err(e) = self.set_next_scenario(&req.scenario) {
                return ResetEpisodeResponse {
                    success: false,
                    message: format!("not reset: {e}"),
                };
            }
        }
        self.reset(req.seed);
        ResetEpisodeResponse {
            success: true,
            message: format!(
                "episode {} started: seed {}, scenario '{}'",
                self.episode, req.seed, self.scenario
            ),
        }
    }

    /// Loads `spec` as the scenario of the next reset; returns its number of
    /// faults, or the reason (with file and line) it did not load.
    pub fn set_next_scenario(&mut self, spec: &str) -> Result<usize, String> {
        let names = self.joint_names.each_ref().map(String::as_str);
        let scenario = load_scenario(spec, &names).map_err(|e| e.to_string())?;
        let n = scenario.faults.len();
        self.next_scenario.clone_from(&scenario.name);
        self.env.set_fault_plan(FaultPlan::Scenario(scenario));
        Ok(n)
    }

    // ----------------------------------------------------------------------------------------
    // Parameters

    /// A new `scenario` parameter: loaded for the next reset, or the reason
    /// it failed shown on `/diagnostics` (the previous scenario stays).
    pub fn set_scenario_param(&mut self, spec: &str) -> Result<(), String> {
        match self.set_next_scenario(spec) {
            Ok(_) => {
                self.scenario_error = None;
                Ok(())
            }
            Err(e) => {
                self.events = true;
                self.scenario_error = Some(format!("scenario parameter '{spec}' not loaded: {e}"));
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
        self.watchdog_timeout = timeout;
    }

    /// A new control rate (for the diagnostics; the binary paces the loop).
    pub fn set_control_rate(&mut self, hz: f64) {
        self.control_rate_hz = hz;
    }

    // ----------------------------------------------------------------------------------------
    // Outputs

    fn rebuild_fault_list(&mut self) {
        self.events = true;
        self.fault_joints.clear();
        let faults = &mut self.status.get_mut().faults;
        faults.clear();
        for (i, d) in self.env.drivers().iter().enumerate() {
            if let Some(f) = d.fault() {
                faults.push(fault_status(&self.joint_names[i], f, d.is_fault_active()));
                self.fault_joints.push(i);
            }
        }
    }

    /// Fills the state messages (no allocation once warm).
    fn fill_state(&mut self) {
        let stamp = self.clock.now();
        let state = *self.env.state();
        let js = self.joint_states.get_mut();
        js.header.stamp = stamp;
        js.position.copy_from_slice(&state.position);
        js.velocity.copy_from_slice(&state.velocity);
        js.effort.copy_from_slice(&state.effort);

        let dr = self.drawer.get_mut();
        dr.header.stamp = stamp;
        dr.position[0] = state.drawer_position;
        dr.velocity[0] = state.drawer_velocity;

        let stats = self.env.stats();
        let s = self.status.get_mut();
        s.header.stamp = stamp;
        s.episode = self.episode;
        s.step = self.env.step_index();
        s.time_s = self.env.time();
        s.drawer_opening_m = state.drawer_position;
        s.drawer_velocity_mps = state.drawer_velocity;
        s.success = stats.success;
        s.completion_time_s = stats
            .completion_time_s
            .unwrap_or(EpisodeStatus::NOT_COMPLETED);
        if s.stepping_mode != self.mode.as_str() {
            overwrite(&mut s.stepping_mode, format_args!("{}", self.mode.as_str()));
        }
        s.held_by_watchdog = self.held_by_watchdog;
        match self.env.reflex() {
            Some(r) if s.reflex.is_empty() => {
                let names = self.env.config().joint_names();
                overwrite(&mut s.reflex, format_args!("{}", r.display(&names)));
            }
            None if !s.reflex.is_empty() => s.reflex.clear(),
            _ => {}
        }
        for (f, &i) in s.faults.iter_mut().zip(&self.fault_joints) {
            f.active = self.env.drivers()[i].is_fault_active();
        }
    }

    /// Updates the `/diagnostics` array for wall-clock `now`; returns whether
    /// any level changed since the last update (worth publishing at once).
    pub fn update_diagnostics(&mut self, now: Instant) -> bool {
        let before: [u8; NUM_JOINTS + 2] = std::array::from_fn(|i| {
            self.diagnostics
                .array()
                .status
                .get(i)
                .map_or(0, |s| s.level)
        });
        let d = &mut self.diagnostics;
        let ids = &self.ids;
        d.stamp(self.clock.now());
        let state = self.env.state();
        let targets = self.env.targets();
        for (i, &target) in targets.iter().enumerate() {
            let (id, keys) = (ids.joints[i], &ids.joint_keys[i]);
            let u = unit(i);
            d.set_value(id, keys[0], format_args!("{:.4} {u}", state.position[i]));
            d.set_value(id, keys[1], format_args!("{:.4} {u}/s", state.velocity[i]));
            let eu = if i < 7 { "N·m" } else { "N" };
            d.set_value(id, keys[2], format_args!("{:.3} {eu}", state.effort[i]));
            d.set_value(id, keys[3], format_args!("{target:.4} {u}"));
            let driver = &self.env.drivers()[i];
            match driver.fault() {
                Some(f) => d.set_value(id, keys[4], Configured { fault: f, unit: u }),
                None => d.set_value(id, keys[4], "none"),
            }
            match self.env.health(i) {
                DriverHealth::Fault(a) => d.set(
                    id,
                    Level::Error,
                    format_args!("{}", Active { fault: &a, unit: u }),
                ),
                DriverHealth::Ok if driver.fault().is_some() => d.set(
                    id,
                    Level::Ok,
                    format_args!("OK (a fault is configured, inactive at this step)"),
                ),
                DriverHealth::Ok => d.set(id, Level::Ok, format_args!("OK")),
            }
        }

        // The command input.
        let s = &mut self.scratch;
        s.clear();
        let recent_rejection = self
            .last_rejected_at
            .filter(|&t| now.saturating_duration_since(t) <= REJECTION_WARN_HOLD);
        if let Some(t) = recent_rejection {
            let ago = now.saturating_duration_since(t).as_secs_f64();
            let _ = write!(
                s,
                "rejected a command {ago:.2} s ago: {}; the previous targets hold",
                self.last_rejection
            );
        }
        if self.held_by_watchdog {
            let silent = self
                .last_command_at
                .map_or(0.0, |t| now.saturating_duration_since(t).as_secs_f64());
            if !s.is_empty() {
                s.push_str("; ");
            }
            let _ = write!(
                s,
                "watchdog: no command for {silent:.2} s (timeout {:.3} s), every joint holds its position",
                self.watchdog_timeout.as_secs_f64()
            );
        }
        let level = if s.is_empty() { Level::Ok } else { Level::Warn };
        if s.is_empty() {
            s.push_str(if self.over {
                "episode over: holding, commands are not applied until a reset"
            } else if self.mode == SteppingMode::Lockstep {
                "lockstep: one step per command"
            } else if self.latest.is_none() {
                "no command yet this episode: holding the start pose"
            } else {
                "receiving commands"
            });
        }
        d.set(ids.commands, level, format_args!("{s}"));
        let ck = &ids.command_keys;
        d.set_value(ids.commands, ck[0], self.received);
        d.set_value(ids.commands, ck[1], self.rejected);
        d.set_value(ids.commands, ck[2], self.watchdog_timeout.as_secs_f64());
        let (p50, max) = self.latency.p50_max_ms();
        d.set_value(ids.commands, ck[3], format_args!("{p50:.3}"));
        d.set_value(ids.commands, ck[4], format_args!("{max:.3}"));

        // The episode.
        let stats = self.env.stats();
        if self.physics_failed {
            let msg = "the physics went non-finite; reset the episode";
            d.set(ids.episode, Level::Error, format_args!("{msg}"));
        } else if let Some(r) = self.env.reflex() {
            // The Franka's reflex: the arm is braked and held, the episode failed.
            let names = self.env.config().joint_names();
            d.set(
                ids.episode,
                Level::Error,
                format_args!(
                    "{}; the arm is braked and held until a reset",
                    r.display(&names)
                ),
            );
        } else if let Some(e) = &self.scenario_error {
            d.set(ids.episode, Level::Warn, format_args!("{e}"));
        } else {
            let msg = if stats.success {
                "success (drawer open), holding until a reset"
            } else if self.over {
                "timed out, holding until a reset"
            } else {
                "running"
            };
            d.set(ids.episode, Level::Ok, format_args!("{msg}"));
        }
        let ek = &ids.episode_keys;
        d.set_value(ids.episode, ek[0], self.episode);
        d.set_value(ids.episode, ek[1], self.env.step_index());
        d.set_value(ids.episode, ek[2], self.env.seed());
        d.set_value(ids.episode, ek[3], &self.scenario);
        d.set_value(ids.episode, ek[4], &self.next_scenario);
        d.set_value(ids.episode, ek[5], self.mode.as_str());
        d.set_value(ids.episode, ek[6], self.control_rate_hz);

        let after = self.diagnostics.array().status.iter().map(|s| s.level);
        !before.iter().copied().eq(after.take(NUM_JOINTS + 2))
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

    /// `/diagnostics`.
    pub fn diagnostics(&self) -> &DiagnosticsBuilder {
        &self.diagnostics
    }

    /// Simulation time, for `/clock`.
    pub fn clock(&self) -> &SimClock {
        &self.clock
    }

    /// The environment.
    pub fn env(&self) -> &DrawerEnv {
        &self.env
    }

    /// The stepping mode.
    pub fn mode(&self) -> SteppingMode {
        self.mode
    }

    /// Whether the watchdog holds the arm.
    pub fn held_by_watchdog(&self) -> bool {
        self.held_by_watchdog
    }

    /// Whether the episode is over (the arm holds until a reset).
    pub fn is_over(&self) -> bool {
        self.over
    }

    /// Episode counter (0 for the first).
    pub fn episode(&self) -> u32 {
        self.episode
    }

    /// Commands accepted and rejected since start.
    pub fn command_counts(&self) -> (u64, u64) {
        (self.received, self.rejected)
    }

    /// Sense→act latencies (publish of a state → next accepted command) of
    /// the recent commands.
    pub fn latency(&self) -> &LatencyWindow {
        &self.latency
    }

    /// Every sense→act latency since start: from publishing a state to the
    /// first command after it, for the cycles that were not missed (see
    /// [`PandaSim::missed_cycles`]) and did not follow a missed one.
    pub fn latency_histogram(&self) -> &LatencyHistogram {
        &self.latency_histogram
    }

    /// Realtime steps taken while no command had come since the previous
    /// step's state, with a controller commanding: the cycles whose
    /// deadline (one period) the loop missed.
    pub fn missed_cycles(&self) -> u64 {
        self.missed_cycles
    }

    /// The longest run of consecutive missed cycles.
    pub fn most_missed_in_a_row(&self) -> u64 {
        self.most_missed_in_a_row
    }
}

fn unit(joint: usize) -> &'static str {
    if joint < 7 {
        "rad"
    } else {
        "m"
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::node::MAX_RESPONSE_MESSAGE;
    use ftc_msgs::diagnostic_msgs::DiagnosticStatus;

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
    fn long_service_answers_are_cut_so_dds_does_not_fragment_them() {
        use crate::node::BoundedResponse as _;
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
