//! The simulator's `/diagnostics`: one status per joint driver, one for the
//! command input and one for the episode, each key named once and reached
//! by name.

use std::time::Instant;

use ftc_core::{driver::DriverHealth, physics::NUM_JOINTS};
use ftc_msgs::builtin_interfaces::Time;
use ftc_ros::{
    diagnostics::{KeyId, StatusId},
    DiagnosticsBuilder, Level,
};

use super::{
    command_input::CommandInput,
    faults::{Active, Configured},
    hardware::SimHardware,
    latency::CycleTiming,
    SteppingMode,
};

/// A joint driver's status and its keys.
struct JointStatus {
    status: StatusId,
    position: KeyId,
    velocity: KeyId,
    effort: KeyId,
    target: KeyId,
    fault: KeyId,
}

impl JointStatus {
    const KEYS: [&'static str; 5] = ["position", "velocity", "effort", "target", "fault"];

    fn add(d: &mut DiagnosticsBuilder, joint: &str) -> Self {
        let status = d.add_status(
            &format!("panda_sim: {joint}"),
            &format!("panda/{joint}"),
            &Self::KEYS,
        );
        let [position, velocity, effort, target, fault] = keys(d, status, Self::KEYS);
        Self {
            status,
            position,
            velocity,
            effort,
            target,
            fault,
        }
    }
}

/// The command input's status and its keys.
struct CommandStatus {
    status: StatusId,
    received: KeyId,
    rejected: KeyId,
    watchdog_timeout_s: KeyId,
    sense_to_act_p50_ms: KeyId,
    sense_to_act_max_ms: KeyId,
}

impl CommandStatus {
    const KEYS: [&'static str; 5] = [
        "received",
        "rejected",
        "watchdog_timeout_s",
        "sense_to_act_p50_ms",
        "sense_to_act_max_ms",
    ];

    fn add(d: &mut DiagnosticsBuilder) -> Self {
        let status = d.add_status("panda_sim: commands", "panda_sim", &Self::KEYS);
        let [received, rejected, watchdog_timeout_s, sense_to_act_p50_ms, sense_to_act_max_ms] =
            keys(d, status, Self::KEYS);
        Self {
            status,
            received,
            rejected,
            watchdog_timeout_s,
            sense_to_act_p50_ms,
            sense_to_act_max_ms,
        }
    }
}

/// The episode's status and its keys.
struct EpisodeStatusKeys {
    status: StatusId,
    episode: KeyId,
    step: KeyId,
    seed: KeyId,
    scenario: KeyId,
    next_scenario: KeyId,
    stepping_mode: KeyId,
    control_rate_hz: KeyId,
}

impl EpisodeStatusKeys {
    const KEYS: [&'static str; 7] = [
        "episode",
        "step",
        "seed",
        "scenario",
        "next_scenario",
        "stepping_mode",
        "control_rate_hz",
    ];

    fn add(d: &mut DiagnosticsBuilder) -> Self {
        let status = d.add_status("panda_sim: episode", "panda_sim", &Self::KEYS);
        let [episode, step, seed, scenario, next_scenario, stepping_mode, control_rate_hz] =
            keys(d, status, Self::KEYS);
        Self {
            status,
            episode,
            step,
            seed,
            scenario,
            next_scenario,
            stepping_mode,
            control_rate_hz,
        }
    }
}

/// The ids of `names`, just declared on `status`.
fn keys<const N: usize>(d: &DiagnosticsBuilder, status: StatusId, names: [&str; N]) -> [KeyId; N] {
    names.map(|k| d.key(status, k).expect("declared with the status"))
}

/// What the diagnostics report, borrowed from the simulator's parts.
pub struct SimView<'a> {
    /// The environment and its episode.
    pub hardware: &'a SimHardware,
    /// The command input.
    pub input: &'a CommandInput,
    /// The cycle timing.
    pub timing: &'a CycleTiming,
    /// Simulation time.
    pub stamp: Time,
    /// Wall-clock time of the update.
    pub now: Instant,
    /// How the simulator steps.
    pub mode: SteppingMode,
    /// The control rate shown, Hz.
    pub control_rate_hz: f64,
}

/// The `/diagnostics` array of the simulator, updated in place.
pub struct SimDiagnostics {
    builder: DiagnosticsBuilder,
    joints: [JointStatus; NUM_JOINTS],
    commands: CommandStatus,
    episode: EpisodeStatusKeys,
    scratch: String,
}

impl SimDiagnostics {
    /// The statuses of the arm's `joint_names`, the commands and the episode.
    pub fn new(joint_names: &[String; NUM_JOINTS]) -> Self {
        let mut builder = DiagnosticsBuilder::new();
        let joints = joint_names
            .each_ref()
            .map(|n| JointStatus::add(&mut builder, n));
        let commands = CommandStatus::add(&mut builder);
        let episode = EpisodeStatusKeys::add(&mut builder);
        Self {
            builder,
            joints,
            commands,
            episode,
            scratch: String::with_capacity(256),
        }
    }

    /// The array to publish.
    pub fn builder(&self) -> &DiagnosticsBuilder {
        &self.builder
    }

    fn levels(&self) -> [u8; NUM_JOINTS + 2] {
        std::array::from_fn(|i| self.builder.array().status.get(i).map_or(0, |s| s.level))
    }

    /// Updates every status from `view`; returns whether any level changed
    /// since the last update (worth publishing at once).
    pub fn update(&mut self, view: &SimView<'_>) -> bool {
        let before = self.levels();
        self.builder.stamp(view.stamp);
        self.update_joints(view);
        self.update_commands(view);
        self.update_episode(view);
        before != self.levels()
    }

    fn update_joints(&mut self, view: &SimView<'_>) {
        let d = &mut self.builder;
        let env = view.hardware.env();
        let state = env.state();
        for (i, (&target, j)) in env.targets().iter().zip(&self.joints).enumerate() {
            let u = unit(i);
            d.set_value(
                j.status,
                j.position,
                format_args!("{:.4} {u}", state.position[i]),
            );
            d.set_value(
                j.status,
                j.velocity,
                format_args!("{:.4} {u}/s", state.velocity[i]),
            );
            let eu = if i < 7 { "N·m" } else { "N" };
            d.set_value(
                j.status,
                j.effort,
                format_args!("{:.3} {eu}", state.effort[i]),
            );
            d.set_value(j.status, j.target, format_args!("{target:.4} {u}"));
            let driver = &env.drivers()[i];
            match driver.fault() {
                Some(f) => d.set_value(j.status, j.fault, Configured { fault: f, unit: u }),
                None => d.set_value(j.status, j.fault, "none"),
            }
            match env.health(i) {
                DriverHealth::Fault(a) => d.set(
                    j.status,
                    Level::Error,
                    format_args!("{}", Active { fault: &a, unit: u }),
                ),
                DriverHealth::Ok if driver.fault().is_some() => d.set(
                    j.status,
                    Level::Ok,
                    format_args!("OK (a fault is configured, inactive at this step)"),
                ),
                DriverHealth::Ok => d.set(j.status, Level::Ok, format_args!("OK")),
            }
        }
    }

    fn update_commands(&mut self, view: &SimView<'_>) {
        let s = &mut self.scratch;
        s.clear();
        view.input.write_warnings(view.now, s);
        let level = if s.is_empty() { Level::Ok } else { Level::Warn };
        if s.is_empty() {
            s.push_str(if view.hardware.is_over() {
                "episode over: holding, commands are not applied until a reset"
            } else if view.mode == SteppingMode::Lockstep {
                "lockstep: one step per command"
            } else if view.input.latest().is_none() {
                "no command yet this episode: holding the start pose"
            } else {
                "receiving commands"
            });
        }
        let (d, c) = (&mut self.builder, &self.commands);
        d.set(c.status, level, format_args!("{s}"));
        let (received, rejected) = view.input.counts();
        d.set_value(c.status, c.received, received);
        d.set_value(c.status, c.rejected, rejected);
        let timeout = view.input.watchdog_timeout().as_secs_f64();
        d.set_value(c.status, c.watchdog_timeout_s, timeout);
        let (p50, max) = view.timing.latency().p50_max_ms();
        d.set_value(c.status, c.sense_to_act_p50_ms, format_args!("{p50:.3}"));
        d.set_value(c.status, c.sense_to_act_max_ms, format_args!("{max:.3}"));
    }

    fn update_episode(&mut self, view: &SimView<'_>) {
        let (d, e) = (&mut self.builder, &self.episode);
        let hw = view.hardware;
        let env = hw.env();
        if hw.physics_failed() {
            let msg = "the physics went non-finite; reset the episode";
            d.set(e.status, Level::Error, format_args!("{msg}"));
        } else if let Some(r) = env.reflex() {
            // The Franka's reflex: the arm is braked and held, the episode failed.
            let names = env.config().joint_names();
            d.set(
                e.status,
                Level::Error,
                format_args!(
                    "{}; the arm is braked and held until a reset",
                    r.display(&names)
                ),
            );
        } else if let Some(err) = hw.scenario_error() {
            d.set(e.status, Level::Warn, format_args!("{err}"));
        } else {
            let msg = if env.stats().success {
                "success (drawer open), holding until a reset"
            } else if hw.is_over() {
                "timed out, holding until a reset"
            } else {
                "running"
            };
            d.set(e.status, Level::Ok, format_args!("{msg}"));
        }
        d.set_value(e.status, e.episode, hw.episode());
        d.set_value(e.status, e.step, env.step_index());
        d.set_value(e.status, e.seed, env.seed());
        d.set_value(e.status, e.scenario, hw.scenario());
        d.set_value(e.status, e.next_scenario, hw.next_scenario());
        d.set_value(e.status, e.stepping_mode, view.mode.as_str());
        d.set_value(e.status, e.control_rate_hz, view.control_rate_hz);
    }
}

/// The unit of joint `joint`'s position: the arm's are revolute, the
/// fingers prismatic.
pub fn unit(joint: usize) -> &'static str {
    if joint < 7 {
        "rad"
    } else {
        "m"
    }
}
