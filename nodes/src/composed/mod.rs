//! The composed mode: the simulated arm ([`PandaSim`]) and a controller
//! ([`Controller`]) in one process and one thread, as ROS 2 composition puts
//! nodes in one process, with the state handed to the controller and its
//! command handed back in memory (no DDS hop, no wake-up of another thread;
//! the hand-over allocates nothing, `nodes/tests/composed_allocations.rs`,
//! though the physics step inside [`PandaSim`] does, in rapier). The `ftc_composed` binary runs a
//! [`ComposedLoop`] on the wall clock and publishes the simulator's messages
//! on DDS for observers after each cycle's command is taken.
//!
//! The simulator's logic is [`PandaSim`]'s, unchanged: a cycle is
//! [`PandaSim::step_realtime`] (the drivers with the latest targets), then
//! [`PandaSim::state_published`] (the state handed over), the controller's
//! update, and [`PandaSim::on_command`] (the command taken, validated as one
//! from DDS would be). So the sense→act latency is measured by the same
//! code, at the same two points, as between processes.

use std::{
    sync::Arc,
    time::{Duration, Instant},
};

use anyhow::Context as _;
use ftc_core::{
    config::TaskConfig,
    controller::{Controller, ControllerInput, IkBaseline, IkBaselineConfig, IkMode},
    driver::DriverHealth,
    physics::NUM_JOINTS,
};

use crate::sim::{CommandOutcome, JointCommand, LatencyHistogram, PandaSim, SimSettings};

/// The controller by name: an IK mode (`ik`, `ik-closed-loop`, ...), or the
/// path of a trained policy (`*.onnx`) checked against the shipped task file
/// and its version. Returns whether it is the fault-aware oracle (which
/// gets the drivers' fault flags).
pub fn controller_by_name(
    cfg: &Arc<TaskConfig>,
    name: &str,
) -> anyhow::Result<(Box<dyn Controller>, bool)> {
    if name.ends_with(".onnx") {
        let task_file = ftc_core::assets::asset("task.yaml");
        let version = ftc_policy::task_version_of_file(&task_file)
            .with_context(|| format!("hashing the task file {}", task_file.display()))?;
        let policy = ftc_policy::OnnxPolicy::load(name, cfg, &version)
            .with_context(|| format!("loading the policy {name:?}"))?;
        let c = ftc_policy::PolicyController::new(policy, Arc::clone(cfg))?;
        return Ok((Box::new(c), false));
    }
    let mode = IkMode::from_name(name)?;
    let c = IkBaseline::new(mode, IkBaselineConfig::shipped()?, Arc::clone(cfg))?;
    Ok((Box::new(c), mode.is_oracle()))
}

/// The simulator and its controller, stepped together.
pub struct ComposedLoop {
    sim: PandaSim,
    controller: Box<dyn Controller>,
    /// The controller is the fault-aware oracle (an analysis yardstick): it
    /// gets the drivers' fault flags, as in-process eval gives them.
    oracle: bool,
    targets: [f64; NUM_JOINTS],
    /// Episode the controller was last reset for.
    episode: Option<u32>,
    /// How late each cycle started after its tick (the loop's wake-up).
    wake_lateness: LatencyHistogram,
    /// Ticks lost to late wake-ups (a cycle that started a whole period or
    /// more late: the robot went that many cycles without a new command).
    missed_cycles: u64,
    most_missed_in_a_row: u64,
    cycles: u64,
    /// Commands the simulator refused (a controller writing a NaN).
    rejected: u64,
}

impl ComposedLoop {
    /// The simulator of `cfg` with `settings`, driven by the controller
    /// named `controller` (see [`controller_by_name`]). Call
    /// [`hand_over`](Self::hand_over) once before the first tick.
    pub fn start(
        cfg: &Arc<TaskConfig>,
        settings: &SimSettings,
        controller: &str,
    ) -> anyhow::Result<Self> {
        let (controller, oracle) = controller_by_name(cfg, controller)?;
        let sim = PandaSim::new(Arc::clone(cfg), settings).with_context(|| {
            format!(
                "starting the simulation with scenario {:?}",
                settings.scenario
            )
        })?;
        Ok(Self::new(sim, controller, oracle))
    }

    /// `controller` driving `sim`. Call [`hand_over`](Self::hand_over)
    /// once before the first tick so the first step already has a command.
    pub fn new(sim: PandaSim, controller: Box<dyn Controller>, oracle: bool) -> Self {
        Self {
            sim,
            controller,
            oracle,
            targets: [0.0; NUM_JOINTS],
            episode: None,
            wake_lateness: LatencyHistogram::default(),
            missed_cycles: 0,
            most_missed_in_a_row: 0,
            cycles: 0,
            rejected: 0,
        }
    }

    /// One control cycle for the tick due at `tick`, started at `now`: one
    /// simulator step with the latest command, then the new state handed to
    /// the controller and its command taken. `period` is the control period
    /// (for counting late starts as missed cycles).
    pub fn cycle(&mut self, tick: Instant, now: Instant, period: Duration) {
        let late = now.saturating_duration_since(tick);
        self.wake_lateness.push(late);
        let missed = (late.as_nanos() / period.as_nanos().max(1)) as u64;
        self.missed_cycles += missed;
        self.most_missed_in_a_row = self.most_missed_in_a_row.max(missed);
        self.sim.step_realtime(now);
        self.cycles += 1;
        self.hand_over();
    }

    /// Hands the current state to the controller and its command to the
    /// simulator (which times it: sense→act). Resets the controller first
    /// when a new episode started. Called by [`cycle`](Self::cycle), and by
    /// the binary after a reset or a change that republished the state.
    pub fn hand_over(&mut self) {
        let episode = self.sim.episode();
        let env = self.sim.env();
        let state = *env.state();
        let (step, time_s) = (env.step_index(), env.time());
        if self.episode != Some(episode) {
            self.controller.reset(&state.position);
            self.episode = Some(episode);
        }
        let faults: [bool; 7] =
            std::array::from_fn(|i| matches!(env.health(i), DriverHealth::Fault(_)));
        self.sim.state_published(Instant::now());
        let input = ControllerInput {
            step,
            time_s,
            position: &state.position,
            velocity: &state.velocity,
            drawer_position: state.drawer_position,
            drawer_velocity: state.drawer_velocity,
            oracle_faults: self.oracle.then_some(&faults),
        };
        self.controller.update(&input, &mut self.targets);
        let command = JointCommand::from_slice(&self.targets);
        if let CommandOutcome::Rejected(e) = self.sim.on_command(&command, Instant::now()) {
            self.rejected += 1;
            if self.rejected <= 3 || self.rejected.is_multiple_of(100) {
                log::warn!(
                    "the controller's command was refused ({} so far): {e}",
                    self.rejected
                );
            }
        }
    }

    /// The simulator.
    pub fn sim(&self) -> &PandaSim {
        &self.sim
    }

    /// The simulator, for services, parameters and publishing.
    pub fn sim_mut(&mut self) -> &mut PandaSim {
        &mut self.sim
    }

    /// The controller.
    pub fn controller(&self) -> &dyn Controller {
        self.controller.as_ref()
    }

    /// How late the cycles started after their ticks.
    pub fn wake_lateness(&self) -> &LatencyHistogram {
        &self.wake_lateness
    }

    /// Ticks lost to late starts, and the most lost at once.
    pub fn missed_cycles(&self) -> (u64, u64) {
        (self.missed_cycles, self.most_missed_in_a_row)
    }

    /// Cycles run.
    pub fn cycles(&self) -> u64 {
        self.cycles
    }

    /// The controller's commands the simulator refused.
    pub fn rejected(&self) -> u64 {
        self.rejected
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// At 1 kHz, with a watchdog long enough for ticks that run ahead of
    /// the wall clock.
    fn composed(mode: IkMode) -> ComposedLoop {
        let settings = SimSettings {
            watchdog_timeout: Duration::from_millis(500),
            control_rate_hz: 1000.0,
            ..SimSettings::default()
        };
        let cfg = Arc::new(TaskConfig::shipped().unwrap());
        ComposedLoop::start(&cfg, &settings, mode.name()).unwrap()
    }

    /// The in-memory loop is the simulator's own: with the closed-loop IK
    /// it opens the drawer, every cycle's command is timed, none is missed.
    #[test]
    fn the_composed_loop_opens_the_drawer_and_times_every_command() {
        let mut lp = composed(IkMode::ClosedLoop);
        lp.hand_over();
        let period = Duration::from_millis(1);
        let t0 = Instant::now();
        let mut steps = 0;
        while !lp.sim().is_over() && steps < 2000 {
            let tick = t0 + period * steps;
            lp.cycle(tick, tick, period);
            steps += 1;
        }
        let status = lp.sim().episode_status().get();
        assert!(status.success, "drawer at {} m", status.drawer_opening_m);
        assert_eq!(lp.rejected(), 0);
        assert_eq!(lp.sim().missed_cycles(), 0);
        assert_eq!(lp.missed_cycles(), (0, 0));
        assert_eq!(lp.sim().latency_histogram().count(), u64::from(steps) + 1);
        assert_eq!(lp.sim().command_counts(), (u64::from(steps) + 1, 0));
    }

    #[test]
    fn a_new_episode_resets_the_controller_and_late_starts_count_as_missed() {
        let mut lp = composed(IkMode::Planned);
        lp.hand_over();
        let period = Duration::from_millis(1);
        let t0 = Instant::now();
        for k in 0..50 {
            lp.cycle(t0 + period * k, t0 + period * k, period);
        }
        lp.sim_mut().reset(4);
        lp.hand_over();
        assert_eq!(lp.sim().episode(), 1);
        // A start 2.5 periods late: two ticks went without a new command.
        lp.cycle(t0, t0 + period * 5 / 2, period);
        assert_eq!(lp.missed_cycles(), (2, 2));
        assert_eq!(lp.sim().episode_status().get().step, 1);
        assert_eq!(lp.controller().name(), "ik");
    }
}
