//! The simulator's hardware, in ros2_control's sense: the environment (the
//! physics and the nine joint drivers, faults included) and the episode it
//! runs: its counter, its scenario and the next one, and whether it is over.

use std::sync::Arc;

use ftc_core::{
    config::TaskConfig,
    env::{DrawerEnv, FaultPlan},
    fault::Scenario,
    physics::NUM_JOINTS,
    CoreError,
};

/// A scenario by name (`assets/scenarios/<name>.yaml`) or by path
/// ([`Scenario::resolve`]), validated against the joints. Errors name the
/// file, and the line for a bad entry.
pub fn load_scenario(spec: &str, joint_names: &[&str]) -> Result<Scenario, CoreError> {
    Scenario::resolve(spec, joint_names)
}

/// The environment and its episode.
pub struct SimHardware {
    env: DrawerEnv,
    joint_names: [String; NUM_JOINTS],
    episode: u32,
    /// Scenario of the current episode.
    scenario: String,
    /// Scenario the next reset applies (the fault plan's name).
    next_scenario: String,
    /// Why the last `scenario` parameter could not be loaded, if it failed.
    scenario_error: Option<String>,
    /// The episode ended (success, time-out, reflex, physics failure): hold.
    over: bool,
    physics_failed: bool,
}

impl SimHardware {
    /// The environment of task `cfg` with `scenario` (a name or a file) as
    /// its fault plan; not reset yet.
    pub fn new(cfg: Arc<TaskConfig>, scenario: &str) -> Result<Self, CoreError> {
        let joint_names: [String; NUM_JOINTS] = cfg.joint_names().map(str::to_owned);
        let scenario = load_scenario(scenario, &cfg.joint_names())?;
        let mut env = DrawerEnv::new(cfg)?;
        let name = scenario.name.clone();
        env.set_fault_plan(FaultPlan::Scenario(scenario));
        Ok(Self {
            env,
            joint_names,
            episode: 0,
            scenario: name.clone(),
            next_scenario: name,
            scenario_error: None,
            over: false,
            physics_failed: false,
        })
    }

    /// One control step toward `targets` (`None`, or an episode that is
    /// over: hold). Returns whether the episode ended at this step; the arm
    /// then holds its position.
    pub fn step(&mut self, targets: Option<&[f64; NUM_JOINTS]>) -> bool {
        let result = match targets {
            Some(t) if !self.over => match self.env.step_targets(t) {
                Ok(r) => r,
                // Unreachable: commands are checked on arrival. Hold instead.
                Err(_) => self.env.step_hold(),
            },
            _ => self.env.step_hold(),
        };
        let ended = result.done && !self.over;
        if ended {
            self.over = true;
            self.physics_failed = result.failed;
            self.env.hold_position();
        }
        ended
    }

    /// Counts one more episode (before [`start_episode`](Self::start_episode)
    /// of a reset).
    pub fn next_episode(&mut self) {
        self.episode += 1;
    }

    /// Resets the environment with `seed` into the scenario loaded last. An
    /// exact reset: the episode is the in-process one of the same seed
    /// (`ftc episode`, `ftc eval`) whatever ran before.
    pub fn start_episode(&mut self, seed: u64) {
        self.env.reset(seed);
        self.scenario.clone_from(&self.next_scenario);
        self.over = false;
        self.physics_failed = false;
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

    /// Keeps (or clears, with `None`) why the `scenario` parameter failed.
    pub fn set_scenario_error(&mut self, error: Option<String>) {
        self.scenario_error = error;
    }

    /// The environment.
    pub fn env(&self) -> &DrawerEnv {
        &self.env
    }

    /// The environment, for faults and holds.
    pub fn env_mut(&mut self) -> &mut DrawerEnv {
        &mut self.env
    }

    /// The arm's joint names, in the task's order.
    pub fn joint_names(&self) -> &[String; NUM_JOINTS] {
        &self.joint_names
    }

    /// Episode counter (0 for the first).
    pub fn episode(&self) -> u32 {
        self.episode
    }

    /// Scenario of the current episode.
    pub fn scenario(&self) -> &str {
        &self.scenario
    }

    /// Scenario of the next reset.
    pub fn next_scenario(&self) -> &str {
        &self.next_scenario
    }

    /// Why the last `scenario` parameter did not load, if it did not.
    pub fn scenario_error(&self) -> Option<&str> {
        self.scenario_error.as_deref()
    }

    /// Whether the episode is over (the arm holds until a reset).
    pub fn is_over(&self) -> bool {
        self.over
    }

    /// Whether the episode ended because the physics went non-finite.
    pub fn physics_failed(&self) -> bool {
        self.physics_failed
    }
}
